#!/bin/bash
# Since session 25 `taskset -c 0 scmflow bench --sizes --cases A,A-tall,B-short,B` makes the same
# comparison in one command (src/bench/size.rs); this script made a-vs-b-*.txt before it.
# A against B over the same 0.1 s of collapse (issue 16's ±10 % target): one thread pinned to
# core 0, the Coulomb law, A at --divide 4 (5,000 steps, as B), with A-tall and B-short beside
# them to separate B's height from its footprint. REPS interleaved repetitions (default 3).
# usage: [REPS=N] studies/performance/a-vs-b.sh [BINARY] > studies/performance/a-vs-b-MMDDx.txt   (from the repository root)
set -u
b=${1:-target/release/scmflow}; n=${REPS:-3}
echo "# $(date -u +%F), HEAD $(git rev-parse --short HEAD), one thread pinned to core 0, Coulomb law, 0.1 s (5000 steps) of each case; $n interleaved repetitions"
echo "# $($b bench --cases A --divide 10000 --threads 1 2>&1 >/dev/null | grep '^machine:')"
echo "# commands: taskset -c 0 scmflow bench --json --cases A --divide 4 --threads 1 ; taskset -c 0 scmflow bench --json --cases A-tall,B-short,B --threads 1"
for rep in $(seq 1 $n); do
  { taskset -c 0 $b bench --json --cases A --divide 4 --threads 1
    taskset -c 0 $b bench --json --cases A-tall,B-short,B --threads 1; } 2>/dev/null \
    | python3 studies/performance/a-vs-b.py $rep
done
