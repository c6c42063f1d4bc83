#!/bin/bash
# abx-run.sh BINARY SEGMENT "CASE ARGS" THREADS REPS: as ../session-1225q/abx-run.sh, with
# each run's core placement (n near, f far, m moved) and its hand-back share after the speed.
bin=$1; seg=$2; c=$3; t=$4; reps=$5
echo -n "$c threads=$t segment=$seg:"
for r in $(seq 1 $reps); do
  SCMFLOW_ABX=$seg $bin bench --cases $c --threads $t 2>&1 | awk '
    /^ABX/ { for(i=1;i<=NF;i++) if ($i=="speed") s=$(i+1) }
    /cores near/ { p="n" } /cores far/ { p="f" } /moved the cores/ { p="m" }
    /handing it back/ { for(i=1;i<=NF;i++) if ($(i+1)=="%" && $(i+2)=="handing") h=$i }
    END { printf " %s[%s %s]", s, p, h }'
done
echo
