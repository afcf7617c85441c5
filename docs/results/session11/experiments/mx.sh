#!/bin/bash
# mx.sh LABEL OV START CASES... over 3 assets (env passes through) -> r_LABEL.log
L=$1; OV=$2; ST=$3; shift 3
for A in default /work/main/.assets/spot/spot.obj /work/main/.assets/suzanne/Suzanne.gltf; do
  for c in "$@"; do echo "$A $c"; done
done | xargs -P 2 -L 1 bash -c '. /work/venv/bin/activate; python run10.py $0 $1 '"'$OV'"' '$ST' 2>&1 | grep -v CUDA | sed "s|^|$0 |"' >> r_$L.log
