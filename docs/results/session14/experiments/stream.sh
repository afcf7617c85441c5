#!/bin/bash
# usage: stream.sh NAME suite:asset ...   (asset: default | spot | suzanne; suite table1_opengl = table1 with --engine opengl)
source /work/venv/bin/activate; export PYTHONPATH=/work/scratch/s14/site2; cd /tmp
R=/work/scratch/s14/res; N=$1; shift
for spec in "$@"; do
  suite=${spec%%:*}; a=${spec##*:}
  case $a in default) path="";; spot) path=/work/shared/assets/spot/spot.obj;; suzanne) path=/work/shared/assets/suzanne/Suzanne.gltf;; esac
  extra=""; s=$suite
  if [ "$suite" = table1_opengl ]; then s=table1; extra="--engine opengl"; fi
  out=$R/${suite}_${a}; [ "$suite" = table1_opengl ] && out=$R/table1_opengl
  echo "== $spec $(date +%T)" >> $R/$N.progress
  python -m warptex bench --suite $s --size quick --device cpu --quiet $extra --out $out.json $path > $out.log 2>&1
  echo "== $spec rc=$? $(date +%T)" >> $R/$N.progress
done
