#!/bin/bash
# The Table 2 study (`scmflow reproduce --no-validation`) with two binaries at once, each pinned
# to one core with a fresh run cache, so that both see the same load from the machine.
# usage: studies/performance/study-table2-paired.sh OLD_BINARY NEW_BINARY [OUT_DIR]
# (2026-12-17: OLD = afe150d, NEW = d2d324c, OUT = /tmp/pstudy; the logs and times beside this
# script are that run's.)
set -u
old=$1; new=$2; O=${3:-/tmp/pstudy}
rm -rf "$O"; mkdir -p "$O"
for v in base new; do
  if [ $v = base ]; then b=$old; c=0; else b=$new; c=1; fi
  ( s=$(date +%s.%N); taskset -c $c "$b" reproduce --no-validation --runs "$O/$v/runs" --out "$O/$v/out" > "$O/$v.log" 2>&1
    echo "$v core$c exit $? $(echo "$(date +%s.%N) - $s" | bc)" >> "$O/times.txt" ) &
done
wait
echo done >> "$O/times.txt"
