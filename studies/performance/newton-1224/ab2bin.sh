#!/bin/bash
# ab2bin.sh REPS THREADS CASE DIVIDE : old (c256) vs new, alternated, pinned when 1 thread
R=$1; T=$2; C=$3; D=$4
pin=""; [ "$T" = 1 ] && pin="taskset -c 0"
for r in $(seq $R); do
  line="$r"
  for B in c256 new; do
    v=$($pin /tmp/w/scmflow-$B bench --cases $C --divide $D --threads $T --json 2>/dev/null | python3 -c "
import json,sys; r=json.load(sys.stdin)['cases'][0]; print('%.2f'%r['ns_per_particle_step'], '[' + '/'.join('%.1f'%x for x in r['stage_ns']) + ']')")
    line="$line $B=$v"
  done
  echo "$line"
done
