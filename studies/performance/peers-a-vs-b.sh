#!/bin/bash
# The ±10 % target of issue 16 against the peers' own A-to-B cost: every code, ours and the
# peers on PATH, over the same 0.1 s of collapse (A at --divide 4, 5,000 steps, and B, 5,000
# steps), one thread / one rank pinned to core 0, the Coulomb law (the peers' law). REPS
# interleaved repetitions (default 3), each A then B. The JSON documents go to DIR/runs.json
# as they come (a stopped study keeps its finished repetitions), the summary to stdout.
# usage: [REPS=N] studies/performance/peers-a-vs-b.sh DIR [BINARY] > DIR/summary.txt   (from the repository root)
set -eu
dir=$1; b=${2:-target/release/scmflow}; n=${REPS:-3}
mkdir -p "$dir"; work=$(mktemp -d)   # the peers' decks, data and logs: not kept
trap 'rm -rf "$work"' EXIT
echo "[REPS=$n] studies/performance/peers-a-vs-b.sh $dir $b   # HEAD $(git rev-parse --short HEAD), $(date -u '+%F %H:%M') UTC" > "$dir/COMMAND"
: > "$dir/runs.json"
for rep in $(seq 1 "$n"); do
  for c in "A --divide 4" "B"; do
    # shellcheck disable=SC2086
    taskset -c 0 "$b" bench --peers --json --cases $c --threads 1 --repeat 1 \
      --peer-dir "$work" 2>>"$dir/bench.log" >>"$dir/runs.json"
    echo "rep $rep: $c done $(date -u +%H:%M:%S)" >&2
  done
done
grep -m1 '^machine:' "$dir/bench.log" | sed 's/^/# /'
python3 studies/performance/peers-a-vs-b.py "$dir/runs.json"
