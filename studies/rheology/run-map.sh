#!/bin/sh
# The map (f_s, h, eta_p target, reading) -> (tau0, eta_p) of docs/rheology.md.
# Default cell (8 x 8 x 7 FCC cubes, 1,792 elements), rates (20 ... 1 1/s) and pressure (100 Pa);
# one folder per point under map/; finished folders are skipped (resumable). One point at a time.
# Usage: BIN=path/to/scmflow studies/rheology/run-map.sh
BIN=${BIN:-scmflow}
cd "$(dirname "$0")"
point() {
  d=map/$1; shift
  [ -f $d/flow-curve.json ] && return
  $BIN rheometer "$@" --threads 1 --out $d -q || echo "point $d failed"
}
point fs7-h0.5 --set material.f_s=7
point fs7-h0.5-eta14 --set material.f_s=7 --set effects.plastic_viscosity=14
point fs10-h0.5 --set material.f_s=10
point fs10-h0.5-eta10 --set material.f_s=10 --set effects.plastic_viscosity=10
point fs10-h0.5-eta30 --set material.f_s=10 --set effects.plastic_viscosity=30
point fs40-h0.5 --set material.f_s=40
point fs93-h0.5 --set material.f_s=93
point fs93-h0.5-eta10 --set material.f_s=93 --set effects.plastic_viscosity=10
point fs7-h0.1-eta14 --set material.f_s=7 --set material.h=0.1 --set effects.plastic_viscosity=14
point fs7-h0.9-eta14 --set material.f_s=7 --set material.h=0.9 --set effects.plastic_viscosity=14
point fs93-parallel-h0.5 --set material.f_s=93 --set model.shear_dashpot=parallel
point fs93-parallel-h0.05 --set material.f_s=93 --set material.h=0.05 --set model.shear_dashpot=parallel
point fs7-h0.5-eta14-p400 --set material.f_s=7 --set effects.plastic_viscosity=14 --pressure 400
