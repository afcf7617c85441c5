#!/usr/bin/env bash
# usage (from /tmp, after the install): bash ROOT/.gpu/run.sh ROOT TAG job:timeout ...
# Each job's whole log goes to $OUT/TAG/job.log (its JSON beside it); the tail is printed.
ROOT=$1; TAG=$2; shift 2
D=$OUT/$TAG; mkdir -p $D
SPOT=$ROOT/.assets/spot/spot.obj; SUZ=$ROOT/.assets/suzanne/Suzanne.gltf
B="python3 -m warptex bench --device cuda:0"
for spec in "$@"; do
  job=${spec%%:*}; t=${spec##*:}
  case $job in
    speed)   cmd="$B --suite speed --size paper --out $D/speed.json";;
    speedspot) cmd="$B --suite speed --size paper --out $D/speedspot.json $SPOT";;
    scaling) cmd="$B --suite scaling --size paper --out $D/scaling.json";;
    t1warp)  cmd="$B --suite table1 --size quick --out $D/t1warp.json";;
    t1gl)    cmd="$B --suite table1 --size quick --engine opengl --out $D/t1gl.json";;
    glspeed) cmd="$B --suite speed --size paper --steps 40 --engine opengl --out $D/glspeed.json";;
    cleanp)  cmd="$B --suite clean --size paper --out $D/cleanp.json $SPOT";;
    ratesp)  cmd="$B --suite rates --size paper --quiet --out $D/ratesp.json $SPOT";;
    ratesm)  cmd="$B --suite rates --size medium --draws 3 --quiet --out $D/ratesm.json";;
    ratesms) cmd="$B --suite rates --size medium --draws 3 --quiet --out $D/ratesms.json $SPOT";;
    ratesmz) cmd="$B --suite rates --size medium --draws 3 --quiet --out $D/ratesmz.json $SUZ";;
    ratespb) cmd="$B --suite rates --size paper --quiet --out $D/ratespb.json";;
    cleanm)  cmd="$B --suite clean --size medium --out $D/cleanm.json";;
    misb)    cmd="$B --suite misalign --size medium --out $D/misb.json";;
    miss)    cmd="$B --suite misalign --size medium --out $D/miss.json $SPOT";;
    misz)    cmd="$B --suite misalign --size medium --out $D/misz.json $SUZ";;
    hallm)   cmd="$B --suite hallucinate --size medium --out $D/hallm.json";;
    batch)   cmd="python3 $ROOT/examples/batch_throughput.py --size paper --jobs 4 --modes local,ray,processes --work /tmp/bt-paper --out $D/batch.json";;
    batchq)  cmd="python3 $ROOT/examples/batch_throughput.py --size quick --jobs 16 --modes local,ray,processes --work /tmp/bt-quick --out $D/batchq.json";;
    prof)    cmd="python3 $ROOT/docs/results/session18/experiments/prof_gpu.py cuda:0";;
    profc)   cmd="PROFILE=1 python3 $ROOT/docs/results/session18/experiments/prof_gpu.py cuda:0";;
    profgl)  cmd="ENGINE=opengl PROFILE=1 python3 $ROOT/docs/results/session18/experiments/prof_gpu.py cuda:0 1024 4";;
    glhost)  cmd="python3 $ROOT/docs/results/session18/experiments/gl_host.py $ROOT/.gpu/old_gl.py 3";;
    egl)     cmd="ls /usr/share/glvnd/egl_vendor.d/ /etc/glvnd/egl_vendor.d/ 2>&1; cat /usr/share/glvnd/egl_vendor.d/*.json 2>&1; ls /usr/lib/x86_64-linux-gnu | grep -i -E 'egl|nvidia|mesa|gbm' ; nvidia-smi";;
    glrend)  cmd="$B --suite speed --size quick --steps 20 --engine opengl --out $D/glrend.json";;
    glspeedw) cmd="$B --suite speed --size quick --steps 20 --out $D/glspeedw.json";;
    ray)     cmd="python3 -c 'import ray; ray.init(include_dashboard=False); print(ray.cluster_resources()); ray.shutdown()'";;
    *) echo "unknown job $job"; continue;;
  esac
  echo "== $job (limit $t s) start $(date +%T)"
  timeout $t bash -c "$cmd" > $D/$job.log 2>&1
  echo "== $job rc=$? end $(date +%T)"
  grep -v "^\s*$" $D/$job.log | grep -v -i "warning\|module \|Warp 1\|CUDA Toolkit\|Devices:\|\"cpu\"\|\"cuda:0\"\|Kernel cache" | tail -${TAILN:-30}
done
