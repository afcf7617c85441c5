#!/bin/bash
# Runs a jobs file, two at a time: each line "OVERRIDES<TAB>ARGS..." -> one JSON line of SCRIPT
# (default starts.py) appended to LOG. Env SITE: the frozen code copy on PYTHONPATH.
# Usage: run_jobs.sh JOBS LOG [SCRIPT]
cd "$(dirname "$0")/../../../.." || exit 1
export PYTHONPATH=${SITE:-/tmp/site36} OMP_NUM_THREADS=1 JOBLOG=$2 JOBSCRIPT=${3:-docs/results/session36/experiments/starts.py}
grep -v '^#' "$1" | tr '\n' '\0' | xargs -0 -P 2 -n 1 bash -c '
  IFS=$'"'"'\t'"'"' read -r o rest <<< "$0"
  OVERRIDES="$o" python "$JOBSCRIPT" $rest >> "$JOBLOG" 2>>"$JOBLOG.err"'
