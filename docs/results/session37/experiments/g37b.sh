#!/usr/bin/env bash
# Session 37, second loan: ab.py (fresh-engine runs alternating the pool's release threshold) with
# the working tree, then with the session's starting code (.gpu/s37old).
ROOT=$PWD; n=$(cat .whlparts/NAME); T0=$(date +%s)
if [ ! -d /tmp/site/warp ]; then
  cp .whlparts/part_0[2-9] /tmp/wparts/ 2>/dev/null; cat /tmp/wparts/part_* > /tmp/$n
  python3 -m pip install -q --no-index --no-deps --no-compile --target /tmp/site /tmp/$n .whl/*.whl
fi
rm -rf /tmp/proj; python3 -m pip install -q --no-index --no-deps --no-build-isolation --target /tmp/proj .
D=$OUT/g37b; mkdir -p $D; cd /tmp; export PYTHONUNBUFFERED=1 OMP_NUM_THREADS=1
nvidia-smi --query-gpu=name,memory.total --format=csv > $D/card.txt
PYTHONPATH=/tmp/proj:/tmp/site timeout 270 python3 $ROOT/.gpu/ab.py cuda:0 3 > $D/ab_new.txt 2>&1; echo "new rc $? at $(( $(date +%s) - T0 )) s" >> $D/rc.txt
PYTHONPATH=$ROOT/.gpu/s37old:/tmp/site timeout 250 python3 $ROOT/.gpu/ab.py cuda:0 3 > $D/ab_old.txt 2>&1; echo "old rc $? at $(( $(date +%s) - T0 )) s" >> $D/rc.txt
tar czf $OUT/g37b.tgz -C $OUT g37b
