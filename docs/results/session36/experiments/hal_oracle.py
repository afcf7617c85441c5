"""Session 36: session 35's hal.py (same arguments, same JSON line), where with ORACLE=1 the
uncertainty's pixel start comes from the errors against the true texture's render instead of the
start's. Needs the patched copy /tmp/site36x, whose optimize reads `_START_TEXTURES` (the
README here); run with OVERRIDES='{"uncertainty_start": "pixel"}' (a flat start is "view")."""
import os
import runpy

import warptex.optimize as wopt
from warptex import bench_quality as bq

if os.environ.get("ORACLE"):
    _quality_case = bq.quality_case

    def quality_case(*args, **kwargs):
        case = _quality_case(*args, **kwargs)
        wopt._START_TEXTURES = {n: case.true_textures[n] for n in case.true_textures.names()}
        return case

    bq.quality_case = quality_case
runpy.run_path(os.path.join(os.path.dirname(os.path.abspath(__file__)), "../../session35/experiments/hal.py"),
               run_name="__main__")
