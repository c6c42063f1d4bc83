#!/bin/bash
# Instruction counts of the step loop, before and after (docs/performance.md), load-independent.
# usage: studies/performance/callgrind.sh OLD_BINARY NEW_BINARY   (from the repository root)
# The LAMMPS count needs a data file written by `scmflow bench --peers --peer-dir DIR` in DIR.
set -u
old=$1; new=$2; peers=${PEERS:-/tmp/scmflow-peers}
valgrind --tool=callgrind --callgrind-out-file=/tmp/cg.before $old bench --cases A --threads 1 --divide 10 > /dev/null 2>&1 &
valgrind --tool=callgrind --callgrind-out-file=/tmp/cg.after $new bench --cases A --threads 1 --divide 10 --law paper > /dev/null 2>&1
wait
valgrind --tool=callgrind --callgrind-out-file=/tmp/cg.coul $new bench --cases A --threads 1 --divide 10 --law coulomb > /dev/null 2>&1 &
(cd $peers && valgrind --tool=callgrind --callgrind-out-file=/tmp/cg.lmp lmp -in in.lammps_collapse -var data data_A.lmp -var nsteps 2000 -log /tmp/cg-lmp.log -screen none > /dev/null 2>&1)
wait
for f in before after coul; do
  echo "== $f"; callgrind_annotate --inclusive=yes /tmp/cg.$f | grep -E "world/mod.rs:scmflow::model::world::World::step$|pairs.rs:.*pair_pass$|elements.rs:.*element_pass$|neighbor.rs:.*rebuild$|enumerate.rs:scmflow::model::world::World::step$"
done
echo "== lammps"; callgrind_annotate --inclusive=yes /tmp/cg.lmp | grep -E "Verlet::run|PairGranHookeHistory::compute|FixWallGran::post_force|FixNVESphere|Neighbor::build"
