#!/bin/sh
# Session 35: the quick suites the hue maps could move, re-run with a frozen copy of the final
# code (SITE, default /tmp/site35) on the 2-core CPU, two processes at a time.
cd "$(dirname "$0")/../../../.." || exit 1
L=docs/results/session35/experiments/logs
A=.assets
export PYTHONPATH=${SITE:-/tmp/site35} OMP_NUM_THREADS=1
{
  for a in default $A/spot/spot.obj $A/suzanne/Suzanne.gltf $A/torus/torus.obj $A/vase/vase.obj; do
    n=$(basename $a .obj); echo "python -m warptex.cli bench $a --suite clean --quiet --out $L/clean_$n.json > $L/clean_$n.log 2>&1"
  done
  for a in default $A/spot/spot.obj $A/suzanne/Suzanne.gltf; do
    n=$(basename $a .obj); echo "python -m warptex.cli bench $a --suite starts --quiet --out $L/starts_$n.json > $L/starts_$n.log 2>&1"
  done
  for a in default $A/spot/spot.obj $A/suzanne/Suzanne.gltf $A/torus/torus.obj $A/vase/vase.obj; do
    for m in box paste; do
      echo "METHOD=multiphase python docs/results/session35/experiments/hal.py hal $a $m 0.5 12 >> $L/hal12.jsonl 2>/dev/null"
    done
  done
} | xargs -P 2 -I CMD sh -c CMD
