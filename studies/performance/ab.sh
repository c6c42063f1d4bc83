#!/bin/bash
# In-process A/B of two forms of a pass (studies/performance/ab-harness.patch applied and the
# variant put behind crate::model::ab()), both phases: one run with the variant on the odd
# 100-step chunks (SCMFLOW_AB=1) and one on the even ones (SCMFLOW_AB=even). B's trajectory
# puts more rebuilds in the odd chunks, which read B 2-4 % against the variant; the geometric
# mean of the two phases' AB1/AB0 cancels that to within 0.6 % (reverse-chunks-1223.txt).
# usage (from the repository root): studies/performance/ab.sh CASE REPEATS [OUTDIR]
#   SCMFLOW_NULL=1 studies/performance/ab.sh B 2   # the harness against itself (no variant)
set -u
case=$1; reps=$2; out=${3:-/tmp/scmflow-ab}
bin=${SCMFLOW_BIN:-target/release/scmflow}
mkdir -p "$out"
for r in $(seq 1 "$reps"); do
  for ph in 1 even; do
    SCMFLOW_AB=$ph taskset -c 0 "$bin" bench --cases "$case" --threads 1 --json \
      > "$out/$case-$ph-$r.json" 2> "$out/$case-$ph-$r.err"
  done
  python3 - "$out" "$case" "$r" <<'PY'
import json, re, sys
out, case, r = sys.argv[1:4]
def stages(f):
    got = {}
    for line in open(f):
        m = re.match(r'AB(\d) total (\S+) int (\S+) reb (\S+) pair (\S+) el (\S+)', line)
        if m:
            got[int(m.group(1))] = [float(x) for x in m.groups()[1:]]
    return got
odd, even = (stages(f'{out}/{case}-{p}-{r}.err') for p in ('1', 'even'))
digests = {json.load(open(f'{out}/{case}-{p}-{r}.json'))['cases'][0]['state_digest'] for p in ('1', 'even')}
cols = []
for k, name in enumerate(['total', 'int', 'reb', 'pair', 'el']):
    g = ((odd[1][k] / odd[0][k]) * (even[1][k] / even[0][k])) ** 0.5
    cols.append(f'{name} {odd[0][k]:.2f}/{odd[1][k]:.2f} {even[0][k]:.2f}/{even[1][k]:.2f} x{g:.3f}')
print(case, r, ' '.join(cols), 'digest', ','.join(sorted(digests)))
PY
done
