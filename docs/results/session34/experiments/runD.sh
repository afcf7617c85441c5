# SITE: a copy of the code with the refine_grid_every patch (a grid step only every k-th refinement step; not kept)
k=$1; a=$2
OVERRIDES="{\"refine_grid_every\": $k}" PYTHONPATH=$SITE OMP_NUM_THREADS=1 /work/venv/bin/python mis.py cpu quick $a > logs/refine_every/$(basename $a)_k$k.jsonl 2> logs/refine_every/$(basename $a)_k$k.err
