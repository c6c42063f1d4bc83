#!/bin/bash
# Session 21's measurements of the parallel rebuild tail, in order,
# each written as it ends (resumable by hand: a step whose output exists is skipped).
# usage: studies/performance/rebuild-lay-1224f/run-all.sh BASE_BINARY   (from the repository root;
# BASE_BINARY is d098372's scmflow, the binary before session 21)
set -u
base=$1; new=target/release/scmflow; d=studies/performance/rebuild-lay-1224f; p=studies/performance
log() { echo "# $(date -u +%T) $*" >&2; }
if [ ! -s $d/ab.txt ]; then
  log "alternated binaries"
  { echo "# $(date -u "+%F %T"), base = d098372, new = $(git rev-parse --short HEAD); scmflow bench --cases A,B --threads 1,2, five alternated repetitions"
    for r in 1 2 3 4 5; do for b in $base $new; do
      out=$($b bench --cases A,B --threads 1,2 2>&1)
      rt=$(echo "$out" | grep -o "round trip [0-9]* / [0-9]*" | sed 's/round trip //' | tr '\n' ',')
      tag=$([ $b = $base ] && echo base || echo new)
      echo "$out" | awk -v b=$tag -v rt="$rt" '/^(A|B) +coulomb /{printf "%s %s t=%s %s M/s %s  ", b, $1, $4, $7, $NF} END{print " rt(A2, B2) " rt}'
    done; done; } > $d/ab.tmp && mv $d/ab.tmp $d/ab.txt
fi
if [ ! -s $p/peers-1224f.log ]; then
  log "peers"
  $new bench --peers --cases A,B --threads 1,2 --repeat 3 > $p/peers-1224f.tmp 2> $p/peers-1224f.runs.log && mv $p/peers-1224f.tmp $p/peers-1224f.log
fi
if [ ! -s $p/a-vs-b-1224f.txt ]; then
  log "a-vs-b"
  REPS=3 $p/a-vs-b.sh $new > $p/a-vs-b-1224f.tmp && mv $p/a-vs-b-1224f.tmp $p/a-vs-b-1224f.txt
fi
for s in table2 gap; do
  o=$p/study-$s-1224f
  if [ ! -s $o/bench.json ]; then
    log "study $s"
    rm -rf /tmp/w/$s-work-f; mkdir -p $o
    /usr/bin/time -v $new bench --study $s --json --peer-dir /tmp/w/$s-work-f > $o/bench.tmp 2> $o/bench.err && mv $o/bench.tmp $o/bench.json
    cp /tmp/w/$s-work-f/$s/out/*.md $o/ 2>/dev/null; cp /tmp/w/$s-work-f/$s/study.log $o/ 2>/dev/null
  fi
done
log done
