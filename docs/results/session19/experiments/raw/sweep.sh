#!/usr/bin/env bash
# usage: sweep.sh ASSET OUTFILE  -- multiphase + agreement 2, the 8 sweep rates, draws 0-2
A=$1; O=$2
for lr in 0.005 0.01 0.02 0.04; do for dec in 1.0 0.05; do
  python hx.py $A multiphase "{\"texture_step_agreement\": 2.0, \"texture_lr\": $lr, \"lr_decay\": $dec}" std0 std1 std2 >> $O.log 2>&1
  grep RES $O.log > $O
done; done
