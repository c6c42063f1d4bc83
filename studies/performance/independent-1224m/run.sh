#!/bin/bash
# The ceiling of any decomposition of bench A over two threads: two independent one-thread runs
# of A at once, pinned one to each core (nothing shared but the machine), against one alone and
# against A at two threads, alternated REPS times (default 6). Each line: M particle-steps/s of
# A alone on core 0, of the two copies run at once (core 0, core 1), and of A at two threads
# with the round trip after that run (ns: < 100 the cores near, > 300 far apart).
# CASE (default A) and DIVIDE (default 1) choose another case and a shorter run (session 26
# ran C, studies/performance/formwork-1224p/ceiling.txt).
# usage (from the repository root): [REPS=N] [CASE=C] [DIVIDE=K] studies/performance/independent-1224m/run.sh [BINARY] > studies/performance/independent-1224m/runs.txt
set -u
b=${1:-target/release/scmflow}; n=${REPS:-6}; c=${CASE:-A}; d=${DIVIDE:-1}; t=$(mktemp -d)
m() { awk -v c="$c" '$1 == c && $2 == "coulomb" && $4 ~ /^[0-9]+$/ {print $7; exit}' "$1"; }
echo "# $(date -u "+%F %T"), HEAD $(git rev-parse --short HEAD), scmflow bench --cases $c --divide $d, $n repetitions"
for r in $(seq 1 $n); do
  taskset -c 0 $b bench --cases $c --divide $d --threads 1 > $t/solo 2>&1
  taskset -c 0 $b bench --cases $c --divide $d --threads 1 > $t/c0 2>&1 & taskset -c 1 $b bench --cases $c --divide $d --threads 1 > $t/c1 2>&1; wait
  $b bench --cases $c --divide $d --threads 2 > $t/two 2>&1
  rt=$(grep -o "round trip [0-9]* / [0-9]*" $t/two | sed 's/round trip //')
  echo "rep $r alone $(m $t/solo) together $(m $t/c0) $(m $t/c1) two-threads $(m $t/two) rt $rt"
done
rm -rf $t
