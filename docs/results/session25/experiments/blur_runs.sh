while pgrep -f "warptex bench" >/dev/null; do sleep 5; done
export PATH=/work/venv/bin:$PATH PYTHONPATH=/tmp/siteM
M=/work/main/docs/results/session22/experiments/multi.py
B='[{"texture_gradient_blur":4}]'
( python3 $M default "$B" std0 std1 std2 std3 std4 std5 > /tmp/blur_default.log 2>&1
  python3 $M /work/main/.assets/spot/spot.obj "$B" std0 std1 std2 std3 std4 std5 > /tmp/blur_spot.log 2>&1
  python3 $M /tmp/newassets/vase/vase.obj "$B" std0 std1 std2 > /tmp/blur_vase.log 2>&1 ) &
( python3 $M /work/main/.assets/suzanne/Suzanne.gltf "$B" std0 std1 std2 std3 std4 std5 > /tmp/blur_suzanne.log 2>&1
  python3 $M /tmp/newassets/torus/torus.obj '[{}, {"texture_gradient_blur":4}]' std3 std4 std5 > /tmp/blur_torus35.log 2>&1 ) &
wait
