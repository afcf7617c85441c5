"""The run over time: train PSNR against the clean views, and the uncertainty's weight on the
boxes' pixels and on the rest (min(1, 3 x view median sigma^2 / sigma_p^2)), at a few steps.
usage: OVERRIDES_LIST='[{...}, ...]' CORRUPT=both|boxes trace.py ASSET SEED"""
import json, os, sys
import numpy as np
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.optimize import optimize
from warptex.textures import Textures

from halves import corrupted

asset, seed = sys.argv[1], int(sys.argv[2])
case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES["quick"], "cpu")
kind = os.environ.get("CORRUPT", "both")
c = corrupted(case, seed, kind)
obj = case.clean_train[..., 3] > 0.5
box = c.box_masks & obj
AT = (5, 10, 25, 50, 100, 200, 300, 399)
for ov in json.loads(os.environ["OVERRIDES_LIST"]):
    ov = dict(ov); method = ov.pop("preset", "multiphase")
    trace = []

    def cb(step, state):
        if step not in AT:
            return
        tex = Textures({k: v.numpy().copy() for k, v in state["params"].items()}, case.start_textures.layouts)
        img = case.renderer.render_numpy(case.train, tex)[..., :3]
        e = ((img - case.clean_train[..., :3]) ** 2).mean(-1)
        row = {"step": step, "psnr": round(float(10 * np.log10(1 / e[obj].mean())), 2),
               "mse_box": round(float(e[box].mean()), 5), "mse_rest": round(float(e[obj & ~box].mean()), 6)}
        if state["uncertainty"] is not None:
            s = state["uncertainty"].numpy().reshape(obj.shape)
            u = np.zeros_like(s)
            for v in range(len(s)):
                med = np.median(s[v][obj[v]])
                u[v] = np.minimum(1, 3 * np.exp(med - s[v]))
            row.update(u_box=round(float(u[box].mean()), 3), u_rest=round(float(u[obj & ~box].mean()), 3))
        trace.append(row)

    config = preset(method, maps=("base_color",), **ov)
    optimize(case.renderer, case.train, c.corrupted, c.masks, config, textures=case.start_textures, callback=cb)
    print(json.dumps({"corrupt": kind, "preset": method, "ov": ov}), flush=True)
    for r in trace:
        print("  ", json.dumps(r), flush=True)
