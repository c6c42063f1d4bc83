#!/bin/bash
# abr.sh with each two-thread run's state digest: abd.sh OLD NEW CASES THREADS REPS DIVIDE
DIGEST=1 exec "$(dirname "$0")/../rebuild-lay-1224f/abr.sh" "$@"
