#!/bin/sh
# One line of a jobs file, "LOG|OVERRIDES-JSON|cast_oracle.py args" (session 33's script):
# appends its JSON lines to logs/LOG.jsonl. Run: grep -v '^#' JOBS | xargs -P 2 -d '\n' -n 1 sh castjob.sh
IFS='|' read -r log over args <<E
$1
E
cd "$(dirname "$0")"
OVERRIDES="$over" PYTHONPATH=${SITE:-/tmp/site35} OMP_NUM_THREADS=1 \
  python ../../session33/experiments/cast_oracle.py $args >> "logs/$log.jsonl" 2>> "logs/$log.err"
