#!/bin/bash
# Session 21's measurements of the parallel rebuild tail (they ran as this script's steps,
# written out in full then; the same steps now live in ../session-measurements.sh, which wrote
# to /tmp/w/$s-work-f where it now writes to /tmp/scmflow-$s-work-1224f).
# usage: studies/performance/rebuild-lay-1224f/run-all.sh BASE_BINARY   (from the repository
# root; BASE_BINARY is d098372's scmflow, the binary before session 21)
exec studies/performance/session-measurements.sh "$1" d098372 1224f studies/performance/rebuild-lay-1224f
