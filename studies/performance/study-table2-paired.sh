#!/bin/bash
# The Table 2 study, old and new binaries at once, one core each (fresh caches)
O=/tmp/pstudy; rm -rf $O; mkdir -p $O
for v in base new3; do
  c=$([ $v = base ] && echo 0 || echo 1)
  ( s=$(date +%s.%N); taskset -c $c /tmp/scm-$v reproduce --no-validation --runs $O/$v/runs --out $O/$v/out > $O/$v.log 2>&1; echo "$v core$c exit $? $(echo "$(date +%s.%N) - $s" | bc)" >> $O/times.txt ) &
done
wait
echo done >> $O/times.txt
