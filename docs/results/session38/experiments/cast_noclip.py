"""Session 38: session 36's cast_oracle_size.py (session 33's cast_oracle.py at env SIZE on env
DEVICE) with the casts left unclipped: bench_quality's colour_shift without its clip at 0, so a
hue rotation keeps the negative channels it gives saturated colours. Held exact maps then tell
whether what a cast costs is the information the clip destroys."""
import os
import runpy

import numpy as np

from warptex import bench_quality as bq
from warptex import failures

_shift = failures.colour_shift


def unclipped(image, kind, rng):
    _, m = _shift(np.zeros((1, 1, 3), np.float32), kind, rng)  # the same draw of the matrix
    return np.einsum("rc,hwc->hwr", m.astype(np.float64), image).astype(np.float32), m


bq.colour_shift = unclipped
runpy.run_path(os.path.join(os.path.dirname(os.path.abspath(__file__)), "../../session36/experiments/cast_oracle_size.py"),
               run_name="__main__")
