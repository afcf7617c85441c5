#!/bin/sh
# One line of a jobs file, "LOG|OVERRIDES-JSON|cast_oracle.py args" (session 33's script; session 35's castjob.sh, SITE default /tmp/site36):
# appends its JSON lines to logs/LOG.jsonl. Run: grep -v '^#' JOBS | xargs -P 2 -d '\n' -n 1 sh castjob.sh
IFS='|' read -r log over args <<E
$1
E
cd "$(dirname "$0")"; S33=../../session33/experiments
OVERRIDES="$over" PYTHONPATH=${SITE:-/tmp/site36} OMP_NUM_THREADS=1 \
  python $S33/cast_oracle.py $args >> "logs/$log.jsonl" 2>> "logs/$log.err"
