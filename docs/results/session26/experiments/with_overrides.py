"""Runs an experiment script, or `warptex bench`, as if env OVERRIDES (JSON, OptimizeConfig
fields) were the optimizer's defaults: every preset but the PINNED ones starts from them
(keyword overrides still win), which is what changing those fields' defaults in OptimizeConfig
while pinning those presets to the old values would do.
So a suite run this way is the same computation as that suite after such a switch. Env PINNED
(comma-separated presets; "" = none) names the presets left alone: by default `plain` (the
baseline), `paper` (the reproduction), and `deformation` and `single_phase`, whose grids move
with the texture from the first step (on clean targets the blur let them drift: Suzanne's
`deformation` 88.13 -> 57.93 dB, its grids 0.002 -> 0.126 px RMS; blur/cmp_spot_suzanne.json).
The first quick-size runs of this session (blur/cmp_*.json) pinned plain and paper only. The
session's GPU calls (gpu/s26{a,b,c}) ran an earlier form that applied OVERRIDES to every fit,
which is PINNED="" here: their plain rows carry the blur, their multiphase rows are the same.
usage: OVERRIDES='{"texture_gradient_blur": 4}' python3 with_overrides.py SCRIPT.py|bench ARGS..."""
import json, os, runpy, sys
from functools import wraps

from warptex import bench, bench_quality as bq, config, jobs

OV = json.loads(os.environ.get("OVERRIDES", "{}"))
PINNED = tuple(p for p in os.environ.get("PINNED", "plain,paper,deformation,single_phase").split(",") if p)
_preset = config.preset


@wraps(_preset)
def preset(name, **overrides):
    return _preset(name, **{**({} if name in PINNED else OV), **overrides})


for module in (config, bench, bq, jobs):
    module.preset = preset
print(f"with_overrides: {OV} as the defaults of every preset but {', '.join(PINNED) or 'none'}", file=sys.stderr, flush=True)
if sys.argv[1] == "bench":
    from warptex.cli import main
    sys.exit(main(sys.argv[1:]))
sys.argv = sys.argv[1:]
runpy.run_path(sys.argv[0], run_name="__main__")
