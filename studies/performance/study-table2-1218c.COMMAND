# 2026-12-18 04:56-05:04 UTC, binary of 1671241 (results revision 3), 2 cores, nothing else running.
scmflow bench --study table2 --json --peer-dir /tmp/study-table2-1218c > study-table2-1218c.json   # 449 s (7.5 min), 20 runs
# Against study-table2-1218.json (revision 2, 480 s, 16 runs): the calibration took 9 trials instead of 5 and
# ends at f_s = 85.124 Pa (85.422 at revision 2), so the calibrated rows are other realisations. The paper's
# values give the same spreads, except the disintegrated pipe 4 (main body 9-11 % of the elements): it now
# arrests at 6.6 s with d1 = 1047 mm, where it ran to its 8 s limit with d1 = 1131 mm.
