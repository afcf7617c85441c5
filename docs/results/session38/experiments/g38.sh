#!/usr/bin/env bash
# Session 38, call 4: the speed suite with the session's starting code (.gpu/s38old, 5ae62af) and
# the working tree, one after the other; then the vase's hue casts at 24 x 512^2 (session 36's
# jobs_w36e) until the deadline.
ROOT=$PWD; n=$(cat .whlparts/NAME); T0=$(date +%s)
if [ ! -d /tmp/site/warp ]; then
  cp .whlparts/part_0[2-9] /tmp/wparts/ 2>/dev/null; cat /tmp/wparts/part_* > /tmp/$n
  python3 -m pip install -q --no-index --no-deps --no-compile --target /tmp/site /tmp/$n .whl/*.whl
fi
rm -rf /tmp/proj; python3 -m pip install -q --no-index --no-deps --no-build-isolation --target /tmp/proj .
D=$OUT/g38; mkdir -p $D; cd /tmp; export PYTHONUNBUFFERED=1 OMP_NUM_THREADS=1
nvidia-smi --query-gpu=name,memory.total --format=csv > $D/card.txt
for v in old new; do
  if [ $v = old ]; then P=$ROOT/.gpu/s38old:/tmp/site; else P=/tmp/proj:/tmp/site; fi
  PYTHONPATH=$P timeout 200 python3 -m warptex.cli bench --suite speed --size paper --device cuda:0 --quiet --out $D/speed_$v.json > $D/speed_$v.log 2>&1
  echo "$v rc $? at $(( $(date +%s) - T0 )) s" >> $D/rc.txt
done
tar czf $OUT/g38.tgz -C $OUT g38
left=$(( 540 - ($(date +%s) - T0) ))
if [ $left -gt 150 ]; then
  cd $ROOT; NOWARM=1 DEADLINE=$left bash .gpu/s31.sh w36e .gpu/jobs_w36e.txt 4
fi
