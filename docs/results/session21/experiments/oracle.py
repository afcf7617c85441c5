"""Suzanne exposure casts, draw N: the colour maps started at the casts' exact inverses (ORACLE),
refits on or off (REFIT=0): is the cost in the transient before the maps are fitted?
usage: oracle.py ASSET SEED KIND"""
import os, sys, json, numpy as np
import warptex.colour as C
from warptex.failures import colour_shift
asset, seed, kind = sys.argv[1], int(sys.argv[2]), sys.argv[3]
V = 12
inv = np.repeat(C._IDENTITY[None], V, 0)
for i, v in enumerate(range(1, V, 3)):
    k = ("hue", "exposure", "white_balance")[i % 3] if kind == "mixed" else kind
    _, m = colour_shift(np.ones((1, 1, 3), np.float32), k, np.random.default_rng([0, v, 5]))
    inv[v, :, :3] = np.linalg.inv(m)
orig_init, orig_refit = C.ViewColourTransforms.__init__, C.ViewColourTransforms.refit
def init(self, views, *a, **k):
    orig_init(self, views, *a, **k)
    self.current = inv[:views].copy()
    self.transforms.assign(self.current.reshape(-1).astype(np.float32))
C.ViewColourTransforms.__init__ = init
if os.environ.get("REFIT") == "0":
    C.ViewColourTransforms.refit = lambda self, *a, **k: None
sys.argv = [sys.argv[0], asset, f"stdc{kind}{seed}", json.dumps({"colour_start": 0.0})]
exec(open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "perview.py")).read())
