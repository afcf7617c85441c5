#!/usr/bin/env bash
# Session 38, call 6: the speed suite with the order of call 4 reversed: the working tree first,
# the starting code (.gpu/s38old) second.
ROOT=$PWD; T0=$(date +%s)
D=$OUT/g38c; mkdir -p $D; cd /tmp; export PYTHONUNBUFFERED=1 OMP_NUM_THREADS=1
for v in new old; do
  if [ $v = old ]; then P=$ROOT/.gpu/s38old:/tmp/site; else P=/tmp/proj:/tmp/site; fi
  PYTHONPATH=$P timeout 200 python3 -m warptex.cli bench --suite speed --size paper --device cuda:0 --quiet --out $D/speed_$v.json > $D/speed_$v.log 2>&1
  echo "$v rc $? at $(( $(date +%s) - T0 )) s" >> $D/rc.txt
done
tar czf $OUT/g38c.tgz -C $OUT g38c
