#!/bin/bash
# Two forms of the engine on the runs the studies are made of: the same binary with the
# harness (ab-harness.patch; `run` reads SCMFLOW_AB), HEAD's form (X) and the variant (Y) run
# at once pinned one per core, then with the cores swapped; prints Y/X of the wall time and
# whether every other output field is identical.
# usage (from the repository root): studies/performance/pinned-pair.sh REPEATS SCENARIO [run args...]
#   the gap study's first cone run: ... pinned-pair.sh 3 pipe-3 $(cat studies/performance/gap-cone.args)
# Two binaries instead of the harness: X_BIN=old/scmflow Y_BIN=target/release/scmflow pinned-pair.sh ...
set -u
reps=$1; scen=$2; shift 2
bin=${SCMFLOW_BIN:-target/release/scmflow}; out=${OUT:-/tmp/scmflow-pinned}
xbin=${X_BIN:-$bin}; ybin=${Y_BIN:-$bin}
mkdir -p "$out"
for r in $(seq 1 "$reps"); do
  taskset -c 0 env -u SCMFLOW_AB "$xbin" run "$scen" "$@" --threads 1 -q --json > "$out/px$r.json" 2>/dev/null &
  taskset -c 1 env SCMFLOW_AB=all "$ybin" run "$scen" "$@" --threads 1 -q --json > "$out/py$r.json" 2>/dev/null &
  wait
  taskset -c 1 env -u SCMFLOW_AB "$xbin" run "$scen" "$@" --threads 1 -q --json > "$out/qx$r.json" 2>/dev/null &
  taskset -c 0 env SCMFLOW_AB=all "$ybin" run "$scen" "$@" --threads 1 -q --json > "$out/qy$r.json" 2>/dev/null &
  wait
  python3 - "$out" "$r" <<'PY'
import json, sys
out, r = sys.argv[1:3]
def strip(d):
    if isinstance(d, dict):
        return {k: strip(v) for k, v in d.items() if k not in ('wall_time_s', 'steps_per_s')}
    if isinstance(d, list):
        return [strip(v) for v in d]
    return d
def wall(d):
    if 'wall_time_s' in d:
        return d['wall_time_s']
    for v in d.values():
        if isinstance(v, dict) and 'wall_time_s' in v:
            return v['wall_time_s']
for tag in 'pq':
    x, y = (json.load(open(f'{out}/{tag}{s}{r}.json')) for s in 'xy')
    print(tag, r, 'X %.2f Y %.2f Y/X %.3f identical %s' % (wall(x), wall(y), wall(y) / wall(x), strip(x) == strip(y)))
PY
done
