#!/usr/bin/env bash
# usage (from the repo root on the device): bash .gpu/s20.sh TAG JOB...   JOB: prof | speed | speed0 | t1 | t10
ROOT=$PWD; TAG=$1; shift
n=$(cat .whlparts/NAME)
if [ ! -d /tmp/site/warp ]; then
  cp .whlparts/part_0[2-9] /tmp/wparts/ 2>/dev/null; cat /tmp/wparts/part_* > /tmp/$n
  python3 -m pip install -q --no-index --no-deps --no-compile --target /tmp/site /tmp/$n .whl/*.whl
fi
rm -rf /tmp/proj /tmp/proj0
python3 -m pip install -q --no-index --no-deps --no-build-isolation --target /tmp/proj . 
(cd .gpu/base && python3 -m pip install -q --no-index --no-deps --no-build-isolation --target /tmp/proj0 .)
D=$OUT/$TAG; mkdir -p $D; cd /tmp
export PYTHONUNBUFFERED=1
for job in "$@"; do
  echo "== $job start $(date +%T)"
  case $job in
    prof)   PYTHONPATH=/tmp/proj:/tmp/site timeout 200 python3 $ROOT/docs/results/session20/experiments/prof_setup.py cuda:0 > $D/prof.log 2>&1; tail -25 $D/prof.log;;
    prof0)  PYTHONPATH=/tmp/proj0:/tmp/site timeout 200 python3 $ROOT/docs/results/session20/experiments/prof_setup.py cuda:0 > $D/prof0.log 2>&1; tail -25 $D/prof0.log;;
    speed)  PYTHONPATH=/tmp/proj:/tmp/site timeout 300 python3 -m warptex bench --device cuda:0 --suite speed --size paper --out $D/speed.json > $D/speed.log 2>&1; grep -v "optimize \[" $D/speed.log | tail -22;;
    speed0) PYTHONPATH=/tmp/proj0:/tmp/site timeout 300 python3 -m warptex bench --device cuda:0 --suite speed --size paper --out $D/speed0.json > $D/speed0.log 2>&1; grep -v "optimize \[" $D/speed0.log | tail -22;;
    profc)  PYTHONPATH=/tmp/proj:/tmp/site PROFILE=1 timeout 200 python3 $ROOT/docs/results/session18/experiments/prof_gpu.py cuda:0 > $D/profc.log 2>&1; grep -A45 "cumulative" $D/profc.log | cut -c1-150 | grep -v "^\s*$" | head -60;;
    misz)   PYTHONPATH=/tmp/proj:/tmp/site timeout 400 python3 -m warptex bench --device cuda:0 --suite misalign --size medium --quiet --out $D/misz.json $ROOT/.assets/suzanne/Suzanne.gltf > $D/misz.log 2>&1; tail -22 $D/misz.log;;
    scaling) PYTHONPATH=/tmp/proj:/tmp/site timeout 500 python3 -m warptex bench --device cuda:0 --suite scaling --size paper --quiet --out $D/scaling.json > $D/scaling.log 2>&1; tail -16 $D/scaling.log;;
    cudatest) PYTHONPATH=/tmp/proj:/tmp/site WARPTEX_TEST_DEVICE=cuda:0 timeout 300 python3 -m pytest -q -x -p no:cacheprovider --rootdir=/tmp $ROOT/tests/test_scatter.py $ROOT/tests/test_silhouettes.py > $D/cudatest.log 2>&1; tail -8 $D/cudatest.log;;
    speedq)  PYTHONPATH=/tmp/proj:/tmp/site timeout 120 python3 -m warptex bench --device cuda:0 --suite speed --size quick --out $D/speedq.json > $D/speedq.log 2>&1; grep -v "optimize \[" $D/speedq.log | grep "median\|steps\|GiB" | head -4;;
    speedq0) PYTHONPATH=/tmp/proj0:/tmp/site timeout 120 python3 -m warptex bench --device cuda:0 --suite speed --size quick --out $D/speedq0.json > $D/speedq0.log 2>&1; grep -v "optimize \[" $D/speedq0.log | grep "median\|steps\|GiB" | head -4;;
    t1)     PYTHONPATH=/tmp/proj:/tmp/site timeout 300 python3 -m warptex bench --device cuda:0 --suite table1 --size quick --out $D/t1.json > $D/t1.log 2>&1; tail -12 $D/t1.log;;
    t10)    PYTHONPATH=/tmp/proj0:/tmp/site timeout 300 python3 -m warptex bench --device cuda:0 --suite table1 --size quick --out $D/t10.json > $D/t10.log 2>&1; tail -12 $D/t10.log;;
  esac
  echo "== $job end $(date +%T)"
done
