#!/usr/bin/env bash
S=/work/main/.assets/spot/spot.obj; Z=/work/main/.assets/suzanne/Suzanne.gltf
for A in default $S $Z; do
  python hx.py $A multiphase '{"texture_step_agreement": 2.0}' std0 std1 std2 clean >> def_agree.log 2>&1
  grep RES def_agree.log > def_agree.txt
done
./sweep.sh default sw_bund.txt
