#!/usr/bin/env bash
# usage (repo root on the device): OV='{...}' bash .gpu/s27.sh TAG JOB...   JOB: rp:A | stdm:A | stdp:A  (A: default|spot|suzanne|torus|vase)
# (lines 3-11 of docs/results/session24/experiments/s24.sh here: install the carried Warp wheel and the
#  project into /tmp/site and /tmp/proj, set D=$OUT/$TAG, PYTHONPATH, write card.txt)
E=$ROOT/docs/results
asset() { case $1 in default) echo default;; spot) echo $ROOT/.assets/spot/spot.obj;; suzanne) echo $ROOT/.assets/suzanne/Suzanne.gltf;;
          torus) echo $ROOT/.assets/torus/torus.obj;; vase) echo $ROOT/.assets/vase/vase.obj;; esac; }
for job in "$@"; do
  echo "== $job start $(date +%T)"
  kind=${job%%:*}; a=${job#*:}
  case $kind in
    stdm) OVERRIDES="$OV" timeout 300 python3 $E/session24/experiments/std_overrides.py cuda:0 medium ${SEEDS:-0,1,2} $(asset $a) 2>&1 | grep '^{' | tee -a $D/std.jsonl;;
    rp) timeout 280 python3 $E/session19/experiments/rates_paper.py $D/rp.jsonl $(asset $a) m:defaults m:1e-2/1 m:5e-3/1 m:2e-2/1 m:4e-2/1 m:1e-2/0.05 2>&1 | grep -v "optimize \[" | tail -8;;
    stdp) OVERRIDES="$OV" timeout 420 python3 $E/session24/experiments/std_overrides.py cuda:0 paper ${SEEDS:-0,1} $(asset $a) 2>&1 | grep '^{' | tee -a $D/std.jsonl;;
  esac
  echo "== $job end $(date +%T)"
done
tar czf $OUT/$TAG.tgz -C $OUT $TAG
