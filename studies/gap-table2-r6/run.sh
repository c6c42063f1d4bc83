#!/bin/sh
# Issue 16 follow-up (session 28): docs/gap-table2 and docs/gap-table2-viscous remade at
# results revision 6 (they were revision 3's). Resumable: the runs are cached in runs/.
# Run from the repository root with a release build of the commit named in README.md.
set -e
BIN=${BIN:-target/release/scmflow}
D=studies/gap-table2-r6
$BIN gap examples/lab/paper-table2.toml --f-s 100 --which recalibrate \
    --candidates plastic_viscosity,rolling_resistance,mould_adhesion,surface_tension \
    --set effects.plastic_viscosity=0 --runs $D/runs --out $D/viscous-out > $D/viscous.out 2> $D/viscous.log
$BIN gap examples/lab/paper-table2.toml --f-s 100 --which recalibrate \
    --candidates rolling_resistance,mould_adhesion,surface_tension \
    --set effects.plastic_viscosity=0 --runs $D/runs --out $D/base-out --offline > $D/base.out 2> $D/base.log
