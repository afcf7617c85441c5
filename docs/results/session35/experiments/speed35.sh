#!/usr/bin/env bash
# Session 35: the speed suite before (.gpu/s35b, HEAD) and with the hue maps (the working tree), once each.
ROOT=$PWD; n=$(cat .whlparts/NAME)
if [ ! -d /tmp/site/warp ]; then
  cp .whlparts/part_0[2-9] /tmp/wparts/ 2>/dev/null; cat /tmp/wparts/part_* > /tmp/$n
  python3 -m pip install -q --no-index --no-deps --no-compile --target /tmp/site /tmp/$n .whl/*.whl
fi
rm -rf /tmp/proj; python3 -m pip install -q --no-index --no-deps --no-build-isolation --target /tmp/proj .
D=$OUT/sp; mkdir -p $D; cd /tmp; export PYTHONUNBUFFERED=1 OMP_NUM_THREADS=1
nvidia-smi --query-gpu=name,memory.total --format=csv > $D/card.txt
for v in before hue; do
  if [ $v = before ]; then P=$ROOT/.gpu/s35b:/tmp/site; else P=/tmp/proj:/tmp/site; fi
  PYTHONPATH=$P timeout 250 python3 -m warptex.cli bench --suite speed --size paper --device cuda:0 --quiet --out $D/speed_$v$((++k)).json > $D/speed_$v$k.log 2>&1
  echo "$v rc $?" >> $D/rc.txt
done
tar czf $OUT/sp.tgz -C $OUT sp && rm -rf $D
