#!/bin/bash
# The measurements of docs/performance.md, one after the other on a quiet machine.
# usage: studies/performance/run.sh NEW_BINARY OLD_BINARY   (from the repository root)
set -u
new=${1:-target/release/scmflow}; old=${2:-}
out=studies/performance
echo "start $(date -u +%FT%TZ) load $(cut -d' ' -f1-3 /proc/loadavg)" > $out/run.log
$new bench --peers --cases A,B --threads 1,2 --peer-dir /tmp/scmflow-peers --json > $out/peers.json 2>> $out/run.log
echo "peers done $(date -u +%FT%TZ)" >> $out/run.log
$new bench --law paper --cases A,B --threads 1,2 --json > $out/after-paper.json 2>> $out/run.log
echo "after done $(date -u +%FT%TZ)" >> $out/run.log
if [ -n "$old" ]; then
  $old bench --cases A,B --threads 1,2 --json > $out/before-paper.json 2>> $out/run.log
  echo "before done $(date -u +%FT%TZ)" >> $out/run.log
fi
$new bench --study table2 --peer-dir /tmp/scmflow-studies --json > $out/study-table2.json 2>> $out/run.log
echo "study done $(date -u +%FT%TZ)" >> $out/run.log
