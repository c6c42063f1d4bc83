#!/usr/bin/env bash
# Hostile-input probes of issue 17: each runs with a wall-clock limit and prints one row
# (probe id, exit code, seconds, first line of stderr). rc 124 = killed by the limit (a hang),
# rc 134 = SIGABRT, rc 139 = SIGSEGV.
#   studies/reliability/probes.sh [BINARY] > studies/reliability/probes-<label>.tsv
set -u
BIN=${1:-target/release/scmflow}
LIMIT=${LIMIT:-20}
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
probe() {
  local id=$1; shift
  local t0=$(date +%s.%N)
  ( ulimit -v 8000000; timeout -s KILL "$LIMIT" "$@" >"$TMP/out" 2>"$TMP/err" </dev/null ) 2>/dev/null
  local rc=$?
  local t1=$(date +%s.%N)
  local msg=$(grep -v '^\s*$' "$TMP/err" | grep -v 'RUST_BACKTRACE' | head -1 | cut -c1-160)
  printf '%s\t%s\t%.1f\t%s\n' "$id" "$rc" "$(echo "$t1 - $t0" | bc)" "$msg"
}
printf 'probe\trc\tseconds\tstderr (first line)\n'
probe 1a-dt-huge          "$BIN" run mortar-cone --set numerics.dt=0.02 --until 0.01 -q
probe 1b-output-interval  "$BIN" run mortar-cone --set procedure.output_interval=1e-12 --until 0.01 -q
probe 1c-density-huge     "$BIN" run mortar-cone --set material.density=1e300 --until 0.01 -q
probe 1d-frame-interval   "$BIN" run mortar-cone --frame-interval 1e-300 --record "$TMP/f.mcap" --until 0.01 -q
probe 2a-huge-model       "$BIN" run pipe-2 --set apparatus.height=2 --set material.radius=0.0001 --set symmetry=full -q
probe 2b-huge-bins        "$BIN" run mortar-cone --set metrics.bins=1000000000 --until 0.01 -q
probe 2c-dev-zero         "$BIN" run /dev/zero -q
probe 6a-height-1e300     "$BIN" run mortar-cone --set apparatus.height=1e300 -q
probe 6b-gravity-1e300    "$BIN" run mortar-cone --set numerics.gravity=1e300 --until 0.05 -q

# A pipe whose reader is gone before the first write (deterministic, unlike `| true`).
probe 9b-broken-pipe      python3 -c 'import os,subprocess,sys
r,w=os.pipe(); os.close(r)
p=subprocess.run([sys.argv[1],"scenarios"],stdout=w,stderr=subprocess.PIPE)
sys.stderr.write(p.stderr.decode()); sys.exit(p.returncode if p.returncode>=0 else 128-p.returncode)' "$BIN"
probe 9c-watch-nan        "$BIN" watch --instance probe-none --timeout nan
probe 9d-ctl-no-engine    "$BIN" ctl --instance probe-none status
probe 9e-gate-on-cone     "$BIN" run mortar-cone --set procedure.gate_opening=0.5 --until 0.01 -q
# 5: a second engine under a name a running engine holds (rc of the second).
two_engines() {
  "$BIN" serve mortar-cone --instance probe-dup --paused --linger --frame-interval 0 >/dev/null 2>&1 &
  local first=$!
  sleep 2
  timeout -s KILL 10 "$BIN" serve mortar-cone --instance probe-dup --paused --linger --frame-interval 0 >/dev/null 2>"$TMP/dup.err" &
  local second=$!
  sleep 3
  # Still running after 3 s: it took the name as well.
  if kill -0 $second 2>/dev/null; then echo "second engine running" >&2; kill -9 $second; kill -9 $first; return 99; fi
  wait $second; local rc=$?
  grep -i error "$TMP/dup.err" >&2
  kill -9 $first 2>/dev/null
  return $rc
}
probe 5-two-engines       bash -c "$(declare -f two_engines); BIN='$BIN' TMP='$TMP' two_engines"
# 8: SIGTERM to `run --record` after 3 s: rc, then whether the file is finalised.
sigterm_run() {
  "$BIN" run pipe-2 --record "$TMP/sig.mcap" -q >/dev/null 2>&1 &
  local p=$!
  sleep 3; kill -TERM $p; wait $p; local rc=$?
  "$BIN" inspect "$TMP/sig.mcap" 2>&1 | grep '^state' >&2
  return $rc
}
probe 8-run-record-sigterm bash -c "$(declare -f sigterm_run); BIN='$BIN' TMP='$TMP' sigterm_run"
