#!/bin/bash
# ab-env.sh REPS THREADS CASE DIVIDE BIN VAR : BIN alternated without and with the environment
# variable VAR=1 (an in-binary experiment switch); prints ns per particle-step, the stage
# breakdown (integrate/rebuild/pairs/elements/checks), the core round trips before/after and
# the digest of each run.
R=$1; T=$2; C=$3; D=$4; BIN=$5; VAR=$6
for r in $(seq $R); do
  line="$r"
  for mode in off on; do
    if [ $mode = on ]; then e="env $VAR=1"; else e="env"; fi
    v=$($e $BIN bench --cases $C --divide $D --threads $T --json 2>/dev/null | python3 -c "
import json,sys; r=json.load(sys.stdin)['cases'][0]; print('%.2f'%r['ns_per_particle_step'], '[' + '/'.join('%.1f'%x for x in r['stage_ns']) + ']', 'rt=' + '/'.join('%.0f'%x for x in r['core_round_trip_ns']), r['state_digest'])")
    line="$line $mode=$v"
  done
  echo "$line"
done
