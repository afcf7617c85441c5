#!/usr/bin/env bash
# usage (repo root on the device): bash .gpu/s28.sh TAG JOBFILE [PARALLEL]
# Install preamble as .gpu/s28.sh; then every line of JOBFILE (a shell command run from /tmp with
# $ROOT, $E, $D and the asset variables set) in PARALLEL processes, each line's output to $D/jobNN.txt.
ROOT=$PWD; TAG=$1; JOBS=$ROOT/$2; PAR=${3:-15}; START=$(date +%s)
n=$(cat .whlparts/NAME)
if [ ! -d /tmp/site/warp ]; then
  cp .whlparts/part_0[2-9] /tmp/wparts/ 2>/dev/null; cat /tmp/wparts/part_* > /tmp/$n
  python3 -m pip install -q --no-index --no-deps --no-compile --target /tmp/site /tmp/$n .whl/*.whl
fi
rm -rf /tmp/proj; python3 -m pip install -q --no-index --no-deps --no-build-isolation --target /tmp/proj .
D=$OUT/$TAG; mkdir -p $D; cd /tmp; export PYTHONUNBUFFERED=1 PYTHONPATH=/tmp/proj:/tmp/site OMP_NUM_THREADS=1
nproc > $D/cpu.txt; lscpu | grep "Model name" >> $D/cpu.txt
export ROOT D E=$ROOT/docs/results X=$ROOT/docs/results/session28/experiments Y=$ROOT/docs/results/session29/experiments
export SPOT=$ROOT/.assets/spot/spot.obj SUZ=$ROOT/.assets/suzanne/Suzanne.gltf TOR=$ROOT/.assets/torus/torus.obj VASE=$ROOT/.assets/vase/vase.obj
# Warp's kernel cache, filled once before the parallel jobs (they would all compile at once).
python3 -c "import warptex.kernels, warp as wp; wp.init()" > /dev/null 2>&1
[ -n "$NOWARM" ] || OVERRIDES='{"steps": 20}' python3 $X/quick_std.py 0 default > $D/warm.txt 2>&1
# Jobs in file order (longest first), each limited to what is left of DEADLINE seconds (default
# 540) since the script started (the install included), so that the tar below always runs inside the call.
DEADLINE=${DEADLINE:-540}
i=0
while IFS= read -r line; do
  i=$((i+1)); f=$D/job$(printf %02d $i).txt
  left=$((START + DEADLINE - $(date +%s)))
  [ $left -lt 30 ] && { echo "not started: $line" >> $D/skipped.txt; continue; }
  ( echo "$(date +%T) $line" > $f; timeout $left bash -c "$line" >> $f 2>&1 < /dev/null; echo "$(date +%T) end rc $?" >> $f ) &
  while [ $(jobs -rp | wc -l) -ge $PAR ]; do sleep 1; done
done < $JOBS
wait
tar czf $OUT/$TAG.tgz -C $OUT $TAG && rm -rf $OUT/$TAG
