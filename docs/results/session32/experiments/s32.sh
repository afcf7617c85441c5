#!/usr/bin/env bash
# usage (repo root on the device): [HEAVY_PAR=2] [DEADLINE=540] [NOWARM=1] bash s31.sh TAG JOBFILE [PARALLEL]
# Session 29's s29.sh (install, warm the kernel cache, run JOBFILE's lines in PARALLEL processes
# until DEADLINE, tar $OUT/TAG.tgz) with one change: a line starting "HEAVY " (a paper-size job,
# about 10-15 GB of GPU memory each) waits until fewer than HEAVY_PAR heavy lines run. In session
# 31 five paper-size sweeps at once ran out of an H100's 80 GB after their first fit.
ROOT=$PWD; TAG=$1; JOBS=$ROOT/$2; PAR=${3:-15}; HEAVY_PAR=${HEAVY_PAR:-2}; START=$(date +%s)
n=$(cat .whlparts/NAME)
if [ ! -d /tmp/site/warp ]; then
  cp .whlparts/part_0[2-9] /tmp/wparts/ 2>/dev/null; cat /tmp/wparts/part_* > /tmp/$n
  python3 -m pip install -q --no-index --no-deps --no-compile --target /tmp/site /tmp/$n .whl/*.whl
fi
rm -rf /tmp/proj; python3 -m pip install -q --no-index --no-deps --no-build-isolation --target /tmp/proj .
D=$OUT/$TAG; mkdir -p $D $D/.heavy; cd /tmp; export PYTHONUNBUFFERED=1 PYTHONPATH=/tmp/proj:/tmp/site OMP_NUM_THREADS=1
nproc > $D/cpu.txt; lscpu | grep "Model name" >> $D/cpu.txt; nvidia-smi --query-gpu=name,memory.total --format=csv > $D/card.txt
export ROOT D E=$ROOT/docs/results X=$ROOT/docs/results/session28/experiments Y=$ROOT/docs/results/session29/experiments
export SPOT=$ROOT/.assets/spot/spot.obj SUZ=$ROOT/.assets/suzanne/Suzanne.gltf TOR=$ROOT/.assets/torus/torus.obj VASE=$ROOT/.assets/vase/vase.obj
python3 -c "import warptex.kernels, warp as wp; wp.init()" > /dev/null 2>&1
[ -n "$NOWARM" ] || OVERRIDES='{"steps": 20}' python3 $X/quick_std.py 0 default > $D/warm.txt 2>&1
DEADLINE=${DEADLINE:-540}
i=0
while IFS= read -r line; do
  i=$((i+1)); f=$D/job$(printf %02d $i).txt; heavy=
  case "$line" in HEAVY\ *) heavy=$D/.heavy/$i; line=${line#HEAVY };; esac
  while [ -n "$heavy" ] && [ $(ls $D/.heavy | wc -l) -ge $HEAVY_PAR ]; do sleep 1; done
  left=$((START + DEADLINE - $(date +%s)))
  [ $left -lt 30 ] && { echo "not started: $line" >> $D/skipped.txt; continue; }
  [ -n "$heavy" ] && touch $heavy
  ( echo "$(date +%T) $line" > $f; timeout $left bash -c "$line" >> $f 2>&1 < /dev/null; echo "$(date +%T) end rc $?" >> $f
    [ -n "$heavy" ] && rm -f $heavy ) &
  while [ $(jobs -rp | wc -l) -ge $PAR ]; do sleep 1; done
done < $JOBS
wait
rmdir $D/.heavy 2>/dev/null
true
