#!/bin/bash
# ab2bin-rt.sh REPS THREADS CASE DIVIDE BIN_X BIN_Y : two binaries alternated (x then y), bench --json;
# prints ns per particle-step, the stage breakdown (integrate/rebuild/pairs/elements/checks),
# the core round trips before/after and the digest of each run.
R=$1; T=$2; C=$3; D=$4; X=$5; Y=$6
for r in $(seq $R); do
  line="$r"
  for B in $X $Y; do
    v=$($B bench --cases $C --divide $D --threads $T --json 2>/dev/null | python3 -c "
import json,sys; r=json.load(sys.stdin)['cases'][0]; print('%.2f'%r['ns_per_particle_step'], '[' + '/'.join('%.1f'%x for x in r['stage_ns']) + ']', 'rt=' + '/'.join('%.0f'%x for x in (r['core_round_trip_ns'] or [])), r['state_digest'])")
    line="$line $(basename $B)=$v"
  done
  echo "$line"
done
