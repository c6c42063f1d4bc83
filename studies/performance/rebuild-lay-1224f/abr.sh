#!/bin/bash
# usage: [DIGEST=1] abr.sh OLD NEW CASES THREADS REPS DIVIDE  -> one line per run
# (DIGEST=1 adds each two-thread run's state digest at the end of its line: pair-scratch-1224h/abd.sh)
old=$1; new=$2; cases=$3; thr=$4; reps=$5; div=${6:-1}; digest=${DIGEST:-0}
for r in $(seq 1 $reps); do
  if (( r % 2 )); then order="old new"; else order="new old"; fi
  for w in $order; do
    bin=$old; [ $w = new ] && bin=$new
    $bin bench --cases $cases --threads $thr --divide $div 2>&1 | awk -v w=$w -v r=$r -v dgon=$digest '
      /threads=/ { c=$1; t=$4; sub("threads=","",t); ms=$7; for(i=1;i<=NF;i++) if ($i ~ /^[0-9.]+\/[0-9.]+\/[0-9.]+\/[0-9.]+\/[0-9.]+,?$/) st=$i; dg=$NF }
      /core round trip/ { if (dgon == 1) printf "%s r%d %s t%s %s M/s stages %s rt %s/%s %s\n", w, r, c, t, ms, st, $4, $6, dg; else printf "%s r%d %s t%s %s M/s stages %s rt %s/%s\n", w, r, c, t, ms, st, $4, $6 }
      /threads=1 / { printf "%s r%d %s t1 %s M/s stages %s\n", w, r, c, ms, st }'
  done
done
