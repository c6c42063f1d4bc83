#!/bin/bash
# A session's closing measurements of issue 16, in order, each written as it ends (resumable by
# hand: a step whose output exists is skipped): the binary before the session and this tree's
# alternated (DIR/ab.txt), the peers (peers-TAG.log), A against B (sizes-TAG.txt, `bench
# --sizes` pinned to core 0; a-vs-b-TAG.txt before session 25) and both reference studies
# (study-table2-TAG/, study-gap-TAG/).
# usage (from the repository root, after `cargo build --release`):
#   studies/performance/session-measurements.sh BASE_BINARY BASE_REV TAG DIR
# BASE_BINARY is the scmflow built at BASE_REV, the commit before the session's changes.
set -u
base=$1; base_rev=$2; tag=$3; d=$4; new=target/release/scmflow; p=studies/performance
log() { echo "# $(date -u +%T) $*" >&2; }
if [ ! -s $d/ab.txt ]; then
  log "alternated binaries"
  { echo "# $(date -u "+%F %T"), base = $base_rev, new = $(git rev-parse --short HEAD); scmflow bench --cases A,B --threads 1,2, five alternated repetitions"
    for r in 1 2 3 4 5; do for b in $base $new; do
      out=$($b bench --cases A,B --threads 1,2 2>&1)
      rt=$(echo "$out" | grep -o "round trip [0-9]* / [0-9]*" | sed 's/round trip //' | tr '\n' ',')
      tag_b=$([ $b = $base ] && echo base || echo new)
      echo "$out" | awk -v b=$tag_b -v rt="$rt" '/^(A|B) +coulomb /{printf "%s %s t=%s %s M/s %s  ", b, $1, $4, $7, $NF} END{print " rt(A2, B2) " rt}'
    done; done; } > $d/ab.tmp && mv $d/ab.tmp $d/ab.txt
fi
if [ ! -s $p/peers-$tag.log ]; then
  log "peers"
  $new bench --peers --cases A,B --threads 1,2 --repeat 3 > $p/peers-$tag.tmp 2> $p/peers-$tag.runs.log && mv $p/peers-$tag.tmp $p/peers-$tag.log
fi
if [ ! -s $p/sizes-$tag.txt ]; then
  log "sizes (A against B)"
  { echo "# $(date -u "+%F %T"), HEAD $(git rev-parse --short HEAD): taskset -c 0 scmflow bench --sizes --cases A,A-tall,B-short,B --repeat 3"
    taskset -c 0 $new bench --sizes --cases A,A-tall,B-short,B --repeat 3 2>&1; } > $p/sizes-$tag.tmp && mv $p/sizes-$tag.tmp $p/sizes-$tag.txt
fi
for s in table2 gap; do
  o=$p/study-$s-$tag
  if [ ! -s $o/bench.json ]; then
    log "study $s"
    w=/tmp/scmflow-$s-work-$tag
    rm -rf $w; mkdir -p $o
    /usr/bin/time -v $new bench --study $s --json --peer-dir $w > $o/bench.tmp 2> $o/bench.err && mv $o/bench.tmp $o/bench.json
    cp $w/$s/out/*.md $o/ 2>/dev/null; cp $w/$s/study.log $o/ 2>/dev/null
  fi
done
log done
