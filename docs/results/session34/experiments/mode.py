"""Multi-view consensus (mode across views per texel bin) as a detector of boxed pixels."""
import sys, time, json
import numpy as np
import os, sys
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "../../session33/experiments"))
from hal_case import half_boxed  # noqa: E402
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from detect_util import auc  # noqa: E402
from warptex.initialization import _engine_response

asset = sys.argv[1]
case, tgt, boxed, obj = half_boxed(asset, int(sys.argv[2]) if len(sys.argv) > 2 else 12)
V, H, W = tgt.shape[:3]
white, black = _engine_response(case.renderer, case.train, case.start_textures, True)
gain = white - black
vote = np.clip((tgt - black) / np.maximum(gain, 1e-6), 0, 1)
uvm = case.renderer.uv_map(case.train)
mat = uvm.material.numpy().reshape(V, H, W)
uv = uvm.uv.numpy().reshape(V, H, W, 2)
ok = (mat >= 0) & (gain.min(-1) > 0.02) & obj
for bins in (16, 32, 64):
  for tau in (0.05, 0.1, 0.2):
    t0 = time.time()
    b = (np.clip((uv % 1.0) * bins, 0, bins - 1e-3)).astype(int)
    key = (mat.clip(0) * bins + b[..., 1]) * bins + b[..., 0]
    nb = (mat.max() + 1) * bins * bins
    num = np.zeros((V, nb, 3)); den = np.zeros((V, nb))
    for v in range(V):
        k = key[v][ok[v]]
        np.add.at(den[v], k, 1.0)
        for c in range(3):
            np.add.at(num[v, :, c], k, vote[v][ok[v]][:, c])
    est = num / np.maximum(den, 1)[..., None]
    valid = den > 0
    d = np.linalg.norm(est[:, None] - est[None], axis=-1)  # [V, V, nb]
    close = (d < tau) & valid[:, None] & valid[None]
    support = close.sum(1)  # [V, nb] how many views agree with view v's estimate
    support = np.where(valid, support, -1)
    best = support.argmax(0)  # [nb]
    sup_mask = close[best, :, np.arange(nb)].T  # [V, nb]
    cons = (est * sup_mask[..., None]).sum(0) / np.maximum(sup_mask.sum(0), 1)[:, None]
    score = np.linalg.norm(vote - cons[key], axis=-1)
    a = auc(score, boxed & ok, ~boxed & ok)
    thr = np.quantile(score[~boxed & ok], 0.9)
    print(json.dumps({"asset": asset[-10:], "bins": bins, "tau": tau, "auc": round(float(a), 4),
                      "caught@10%clean": round(float((score[boxed & ok] > thr).mean()), 3), "s": round(time.time() - t0, 1)}), flush=True)
