#!/usr/bin/env bash
# usage (repo root on the device): bash .gpu/s24.sh TAG JOB...   JOB: speed | rm:ASSET | mm:ASSET  (ASSET: default|spot|suzanne)
ROOT=$PWD; TAG=$1; shift
n=$(cat .whlparts/NAME)
if [ ! -d /tmp/site/warp ]; then
  cp .whlparts/part_0[2-9] /tmp/wparts/ 2>/dev/null; cat /tmp/wparts/part_* > /tmp/$n
  python3 -m pip install -q --no-index --no-deps --no-compile --target /tmp/site /tmp/$n .whl/*.whl
fi
rm -rf /tmp/proj; python3 -m pip install -q --no-index --no-deps --no-build-isolation --target /tmp/proj .
D=$OUT/$TAG; mkdir -p $D; cd /tmp; export PYTHONUNBUFFERED=1 PYTHONPATH=/tmp/proj:/tmp/site
nvidia-smi --query-gpu=name --format=csv,noheader | tee $D/card.txt
asset() { case $1 in default) echo "";; spot) echo $ROOT/.assets/spot/spot.obj;; suzanne) echo $ROOT/.assets/suzanne/Suzanne.gltf;; esac; }
for job in "$@"; do
  echo "== $job start $(date +%T)"
  kind=${job%%:*}; a=${job#*:}
  case $kind in
    speed) timeout 300 python3 -m warptex bench --device cuda:0 --suite speed --size paper --out $D/speed.json > $D/speed.log 2>&1; grep -v "optimize \[" $D/speed.log | tail -14;;
    rm) timeout 400 python3 -m warptex bench $(asset $a) --device cuda:0 --suite rates --size medium --draws 3 --quiet --out $D/ratesm_$a.json > $D/ratesm_$a.log 2>&1; grep "multiphase (defaults)\|multiphase lr\|plain (defaults)" $D/ratesm_$a.log | cut -c1-120;;
    mm) timeout 300 python3 -m warptex bench $(asset $a) --device cuda:0 --suite misalign --size medium --quiet --out $D/mism_$a.json > $D/mism_$a.log 2>&1; grep "^|" $D/mism_$a.log | cut -c1-140 | tail -16;;
  esac
  echo "== $job end $(date +%T)"
done
