#!/bin/bash
# abx-run.sh BINARY SEGMENT "CASE ARGS" THREADS REPS: the in-process ABBA alternation's new/old speed per run.
bin=$1; seg=$2; c=$3; t=$4; reps=$5
echo -n "$c threads=$t segment=$seg:"
for r in $(seq 1 $reps); do
  SCMFLOW_ABX=$seg $bin bench --cases $c --threads $t 2>&1 | awk '/^ABX/ { for(i=1;i<=NF;i++) if ($i=="speed") s=$(i+1) } /threads=/ && /digest/ { dg=$NF } END { printf " %s", s; d=dg } END { printf "(%s)", dg }'
done
echo
