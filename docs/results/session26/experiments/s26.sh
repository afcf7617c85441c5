#!/usr/bin/env bash
# usage (repo root on the device): bash .gpu/s26.sh TAG JOB...
# JOB: speed | speedb | stdp:A | stdm:A | rm:A | rmb:A | rpb:A   (A: default|spot|suzanne|torus|vase; b = texture_gradient_blur 4)
# (lines 3-11 of docs/results/session24/experiments/s24.sh here: install the carried Warp wheel and the
#  project into /tmp/site and /tmp/proj, set D=$OUT/$TAG, PYTHONPATH, write card.txt)
E=$ROOT/docs/results; W="python3 $E/session26/experiments/with_overrides.py"; B='{"texture_gradient_blur": 4}'
asset() { case $1 in default) echo "";; spot) echo $ROOT/.assets/spot/spot.obj;; suzanne) echo $ROOT/.assets/suzanne/Suzanne.gltf;;
          torus) echo $ROOT/.assets/torus/torus.obj;; vase) echo $ROOT/.assets/vase/vase.obj;; esac; }
named() { a=$(asset $1); echo ${a:-default}; }
for job in "$@"; do
  echo "== $job start $(date +%T)"
  kind=${job%%:*}; a=${job#*:}
  case $kind in
    speed) timeout 240 python3 -m warptex bench --device cuda:0 --suite speed --size paper --quiet --out $D/speed.json > $D/speed.log 2>&1; grep -v "optimize \[" $D/speed.log | tail -16;;
    speedb) OVERRIDES="$B" timeout 240 $W bench --device cuda:0 --suite speed --size paper --quiet --out $D/speedb.json > $D/speedb.log 2>&1; grep -v "optimize \[" $D/speedb.log | tail -16;;
    stdp) OVERRIDES="$B" timeout 420 python3 $E/session24/experiments/std_overrides.py cuda:0 paper 0,1 $(named $a) 2>&1 | grep '^{' | tee -a $D/std.jsonl;;
    stdm) OVERRIDES="$B" timeout 300 python3 $E/session24/experiments/std_overrides.py cuda:0 medium 0,1,2 $(named $a) 2>&1 | grep '^{' | tee -a $D/std.jsonl;;
    rm) timeout 400 python3 -m warptex bench $(asset $a) --device cuda:0 --suite rates --size medium --draws 3 --quiet --out $D/ratesm_$a.json > $D/ratesm_$a.log 2>&1; grep "multiphase (defaults)\|multiphase lr\|plain (defaults)\|plain lr" $D/ratesm_$a.log | cut -c1-120;;
    rmb) OVERRIDES="$B" timeout 400 $W bench $(asset $a) --device cuda:0 --suite rates --size medium --draws 3 --quiet --out $D/ratesmb_$a.json > $D/ratesmb_$a.log 2>&1; grep "multiphase (defaults)\|multiphase lr\|plain (defaults)\|plain lr" $D/ratesmb_$a.log | cut -c1-120;;
    rpb) OVERRIDES="$B" timeout 400 $W $E/session19/experiments/rates_paper.py $D/rpb.jsonl $(named $a) m:defaults m:1e-2/1 m:5e-3/1 m:2e-2/1 m:1e-2/0.05 m:4e-2/1 2>&1 | grep -v "optimize \[" | tail -8;;
  esac
  echo "== $job end $(date +%T)"
done
