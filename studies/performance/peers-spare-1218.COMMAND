# 2026-12-18 01:35-02:00 UTC, binary of ce71dd5 (rebuild into reused buffers), 2 cores.
scmflow bench --peers --cases A,B --threads 1,2 --repeat 3 --json --peer-dir /tmp/peers-spare \
    > studies/performance/peers-spare-1218.json
# medians of 3 interleaved repetitions, M particle-steps/s (Coulomb law):
# A 1: scmflow 10.51 (10.17, 10.51, 10.56)  LAMMPS 8.40 (8.40, 8.62, 6.79)   LIGGGHTS 6.24  ratio 1.25
# A 2: scmflow 11.98 (18.45, 11.90, 11.98)  LAMMPS 15.76 (16.45, 13.69, 15.76) LIGGGHTS 11.09 ratio 0.76
# B 1: scmflow 10.22 (10.22, 10.85, 9.98)   LAMMPS 7.78 (8.84, 7.78, 7.70)   LIGGGHTS 6.25  ratio 1.31
# B 2: scmflow 16.95 (16.92, 18.23, 16.95)  LAMMPS 17.06 (17.06, 15.30, 17.42) LIGGGHTS 12.33 ratio 0.99
