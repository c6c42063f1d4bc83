# 2026-12-18 01:55-02:03 UTC, binary of f6ba433 (thread counts interleaved per repetition), 2 cores.
scmflow bench --cases B --law paper,coulomb --threads 1,2 --repeat 5 --json > studies/performance/scaling-b-1218.json
# "scaling": paper 1 -> 2 threads median 1.80x (1.538, 1.611, 1.805, 1.800, 2.154)
#            coulomb            median 1.69x (1.492, 1.786, 1.678, 1.693, 2.063)
