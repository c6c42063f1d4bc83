# 2026-12-18, back to back on an otherwise idle machine, 2 cores:
#   02:37-02:45 UTC  after  (binary of da6042b: the rebuild keeps its buffers)
scmflow bench --study table2 --json --peer-dir /tmp/study-t2-1218 > study-table2-1218.json          # 480 s (8.0 min)
#   02:55-03:04 UTC  before (binary of 540bcee)
scmflow bench --study table2 --json --peer-dir /tmp/study-t2-old > study-table2-1218-before.json    # 8.8 min
# The runs' logs: study-table2-1218.runs.log and study-table2-1218-before.runs.log (the same 16
# runs, the same spreads; the sum of the runs' times 1,002 s before and 917 s after, 1.09x;
# pipe 2 with the paper's values 187 -> 155 s, with the calibrated f_s 319 -> 279 s).
