#!/bin/bash
# Session 20's measurements of the one-run passes and the cut across the spread (they ran as
# this script's steps, written out in full then; the same steps now live in
# ../session-measurements.sh, which wrote to /tmp/w/$s-work-e where it now writes to
# /tmp/scmflow-$s-work-1224e).
# usage: studies/performance/cut-1224e/run-all.sh BASE_BINARY   (from the repository root;
# BASE_BINARY is 3f76836's scmflow, the binary before the session)
exec studies/performance/session-measurements.sh "$1" 3f76836 1224e studies/performance/cut-1224e
