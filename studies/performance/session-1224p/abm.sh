#!/bin/bash
# (session 26: OLD NEW "CASE [--divide K]" THREADS REPS; the case argument is passed as is, so "C --divide 4" works)
# abm.sh OLD NEW CASE THREADS REPS -> "w rN Mps rtA rtB moves idle digest"
old=$1; new=$2; c=$3; t=$4; reps=$5
for r in $(seq 1 $reps); do
  if (( r % 2 )); then order="old new"; else order="new old"; fi
  for w in $order; do
    bin=$old; [ $w = new ] && bin=$new
    $bin bench --cases $c --threads $t 2>&1 | awk -v w=$w -v r=$r '
      /threads=/ && /digest/ { for(i=1;i<=NF;i++) if ($i=="M") ms=$(i-1); dg=$NF }
      /core round trip/ { rta=$4; rtb=$6 }
      /threads. time/ { for(i=1;i<=NF;i++) { if ($i=="idle") idle=$(i-2); if ($i=="after") mv=$(i+1) } }
      END { printf "%s r%d %s %s %s %s %s %s\n", w, r, ms, rta, rtb, mv, idle, dg }'
  done
done
