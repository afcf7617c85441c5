import math, sys, time, numpy as np
sys.path.insert(0, "/work/main")
from warptex.bench_quality import quality_case, QUALITY_SIZES, _metrics
from warptex.reference.exact_gradient import LinearSampler, _adam
from warptex.config import preset

case = quality_case(None, QUALITY_SIZES["quick"], "cpu")
cfg = preset("plain")
def fit(mix, steps=400, seed=0):
    rng = np.random.default_rng(seed)
    engine, cameras, targets, masks, start = case.renderer, case.train, case.targets, case.masks, case.start_textures
    name = "base_color"
    uvm = engine.uv_map(cameras)
    material, uv, uv_dx, uv_dy, coverage = (np.asarray(a.numpy()) for a in (uvm.material, uvm.uv, uvm.uv_dx, uvm.uv_dy, uvm.coverage))
    layout = start.layouts[name]; C = layout.channels
    ones, zeros = start.copy(), start.copy()
    ones.data[name] = np.ones_like(start[name]); zeros.data[name] = np.zeros_like(start[name])
    b = engine.render_numpy(cameras, zeros)[..., :3].reshape(-1, 3)
    a = engine.render_numpy(cameras, ones)[..., :3].reshape(-1, 3) - b
    weight = coverage.reshape(-1) * (np.ones(len(coverage)) if masks is None else np.asarray(masks).reshape(-1))
    tgt = np.asarray(targets, np.float64)[..., :3].reshape(-1, 3)
    samplers = [(m, LinearSampler(material, uv, uv_dx, uv_dy, m, layout.widths[m], layout.heights[m])) for m in range(len(layout.offsets)) if layout.offsets[m] >= 0]
    param = np.asarray(start[name], np.float64).copy(); mom, vel = np.zeros_like(param), np.zeros_like(param)
    out = start.copy()
    for step in range(steps):
        frac = step / max(steps - 1, 1)
        scale = cfg.lr_decay + (1 - cfg.lr_decay) * 0.5 * (1 + math.cos(math.pi * frac))
        out.data[name] = param.astype(np.float32)
        image = engine.render_numpy(cameras, out)[..., :3].reshape(-1, 3)
        g_pixel = 2.0 * weight[:, None] * (image - tgt) * a
        grad = np.zeros_like(param)
        for m, sampler in samplers:
            h, w, off = int(layout.heights[m]), int(layout.widths[m]), int(layout.offsets[m])
            gm = sampler.transpose(g_pixel[sampler.pixels, :C], C).reshape(-1, C)
            if mix:
                z = rng.choice([-1.0, 1.0], size=C)
                gm = z[None, :] * (gm @ z)[:, None]
            grad[off:off + h * w * C] = gm.reshape(-1)
        _adam(param, grad, mom, vel, step + 1, cfg.texture_lr * scale, cfg.adam_betas, cfg.adam_eps)
    out.data[name] = param.astype(np.float32)
    return out
for mix in (False, True):
    t0 = time.time(); tex = fit(mix); print("mix", mix, {k: round(v, 3) for k, v in _metrics(case, tex).items()}, round(time.time()-t0), flush=True)
