#!/bin/bash
# A against B over the same 0.1 s of collapse (issue 16's ±10 % target): one thread pinned to
# core 0, the Coulomb law, A at --divide 4 (5,000 steps, as B), with A-tall and B-short beside
# them to separate B's height from its footprint. Three interleaved repetitions.
# usage: studies/performance/a-vs-b.sh [BINARY] > studies/performance/a-vs-b-MMDDx.txt   (from the repository root)
set -u
b=${1:-target/release/scmflow}
echo "# $(date -u +%F), HEAD $(git rev-parse --short HEAD), one thread pinned to core 0, Coulomb law, 0.1 s (5000 steps) of each case; three interleaved repetitions"
echo "# commands: taskset -c 0 scmflow bench --json --cases A --divide 4 --threads 1 ; taskset -c 0 scmflow bench --json --cases A-tall,B-short,B --threads 1"
for rep in 1 2 3; do
  { taskset -c 0 $b bench --json --cases A --divide 4 --threads 1
    taskset -c 0 $b bench --json --cases A-tall,B-short,B --threads 1; } 2>/dev/null \
    | python3 studies/performance/a-vs-b.py $rep
done
