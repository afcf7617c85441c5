#!/bin/sh
# One line of a jobs file, "LOG|OVERRIDES-JSON|METHOD|hal.py args": appends hal.py's JSON line
# to logs/LOG.jsonl. Run: grep -v '^#' JOBS | xargs -P 2 -d '\n' -n 1 sh job.sh
IFS='|' read -r log over method args <<E
$1
E
cd "$(dirname "$0")"
OVERRIDES="$over" METHOD="$method" PYTHONPATH=${SITE:-/tmp/site35} OMP_NUM_THREADS=1 \
  python hal.py $args >> "logs/$log.jsonl" 2>> "logs/$log.err"
