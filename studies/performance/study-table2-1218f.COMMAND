# 2026-12-18 14:00-14:07 UTC, binary of 3dc7f13 (session 6: a pair apart writes nothing; the slider's divisions
# skipped when no lane slides), 2 cores, nothing else running.
scmflow bench --study table2 --json --peer-dir /tmp/study-table2-1218f > study-table2-1218f.json   # 397 s (6.6 min), 20 runs
# Against study-table2-1218c (results revision 3, 449 s = 7.5 min, 04:56 UTC): the same 20 runs with the same
# results (spreads, funnel times, the calibration's 9 trials to f_s = 85.124 Pa). The runs' own seconds summed:
# 843 -> 739 (1.14x); the pipes 1.10-1.23x. Another hour of a shared machine, so not a controlled comparison:
# the pinned pairs of pinned-pairs-1218f.txt are.
