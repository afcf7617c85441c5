#!/usr/bin/env bash
# Session 33: the speed suite (paper size) with the fix only (.gpu/s33b, a frozen copy) and with
# the fill's one-field trust (the working tree, installed), one after the other, twice each.
ROOT=$PWD; n=$(cat .whlparts/NAME)
if [ ! -d /tmp/site/warp ]; then
  cp .whlparts/part_0[2-9] /tmp/wparts/ 2>/dev/null; cat /tmp/wparts/part_* > /tmp/$n
  python3 -m pip install -q --no-index --no-deps --no-compile --target /tmp/site /tmp/$n .whl/*.whl
fi
rm -rf /tmp/proj; python3 -m pip install -q --no-index --no-deps --no-build-isolation --target /tmp/proj .
D=$OUT/sp; mkdir -p $D; cd /tmp; export PYTHONUNBUFFERED=1 OMP_NUM_THREADS=1
nvidia-smi --query-gpu=name,memory.total --format=csv > $D/card.txt
for v in fix mem; do
  if [ $v = fix ]; then P=$ROOT/.gpu/s33b:/tmp/site; else P=/tmp/proj:/tmp/site; fi
  PYTHONPATH=$P timeout 200 python3 -m warptex.cli bench --suite speed --size paper --device cuda:0 --quiet --out $D/speed_$v.json > $D/speed_$v.log 2>&1
  echo "$v rc $?" >> $D/rc.txt
done
tar czf $OUT/sp.tgz -C $OUT sp && rm -rf $D
