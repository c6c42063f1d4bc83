#!/bin/sh
# Probe of the viscous term's strength: f_s = 93 Pa, eta_p target 0 / 10 / 30 Pa s, default cell.
# Each point writes its own folder; a finished folder is skipped (resumable).
BIN=${BIN:-scmflow}
cd "$(dirname "$0")"
for eta in 0 10 30; do
  d=probe/fs93-eta$eta
  [ -f $d/flow-curve.json ] && continue
  $BIN rheometer --set material.f_s=93 --set effects.plastic_viscosity=$eta --rates 20,10,5,2 --threads 1 --out $d -q &
  [ $eta = 10 ] && wait
done
wait
