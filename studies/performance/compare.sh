#!/bin/bash
# Before/after on scmflow's own law, interleaved (old, new, old, new, ...) so that the machine's
# drift falls on both alike; medians are taken by tables.py.
# usage: studies/performance/compare.sh OLD_BINARY NEW_BINARY [REPEATS]   (from the repository root)
#   OUT=DIR writes the two files and the log there (default: studies/performance);
#   COULOMB=1 also runs the new binary with the peers' law (after-coulomb.jsonl);
#   python3 studies/performance/tables.py DIR prints their tables.
set -u
old=$1; new=$2; n=${3:-3}
out=${OUT:-studies/performance}
mkdir -p "$out"
: > $out/before-paper.jsonl; : > $out/after-paper.jsonl
[ -n "${COULOMB:-}" ] && : > $out/after-coulomb.jsonl
# One JSON line per case of a `bench --json` document.
rows() { python3 -c 'import json,sys; [print(json.dumps(c)) for c in json.load(sys.stdin)["cases"]]'; }
for rep in $(seq 1 $n); do
  for c in A B; do
    for t in 1 2; do
      $old bench --cases $c --threads $t --json 2>/dev/null | rows >> $out/before-paper.jsonl
      $new bench --law paper --cases $c --threads $t --json 2>/dev/null | rows >> $out/after-paper.jsonl
      if [ -n "${COULOMB:-}" ]; then
        $new bench --law coulomb --cases $c --threads $t --json 2>/dev/null | rows >> $out/after-coulomb.jsonl
      fi
    done
  done
  echo "repeat $rep done $(date -u +%FT%TZ) load $(cut -d' ' -f1-3 /proc/loadavg)" >> $out/compare.log
done
