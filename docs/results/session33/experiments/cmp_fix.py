"""Session 33's fix (the colour maps' start applied from the first step) against the code before
it, on the same case builds: multiphase on the standard corruption at a size, optionally with a
third of the views colour-cast (env CAST=hue|exposure|white_balance|mixed, bench_quality._cast_views).
CONFIGS (JSON list) holds OptimizeConfig overrides; the key "_before_fix": true reproduces the old
start: the warped target cached without maps (as _ViewBatch.__init__ left it before the fix) is
put back after the batch is built, so the first steps and the uncertainty's start see the uncast
targets until the first refit. One JSON row per fit.
usage: [CAST=KIND] CONFIGS='[{"_before_fix": true}, {}]' cmp_fix.py DEVICE SIZE SEED[,SEED...] ASSET..."""
import importlib, json, os, sys, time
from warptex import bench_quality as bq
from warptex.config import preset
from warptex.optimize import optimize

opt_module = importlib.import_module("warptex.optimize")
fixed_init = opt_module._ViewBatch.__init__


def before_fix_init(self, *a, **k):
    fixed_init(self, *a, **k)
    colour, self.grids.colour = self.grids.colour, None
    self.grids.mark_dirty()
    self.grids.warp(self.coverage)  # the colourless warp, cached (the old state)
    self.grids.colour = colour


device, size, seeds, assets = sys.argv[1], sys.argv[2], [int(s) for s in sys.argv[3].split(",")], sys.argv[4:]
configs = json.loads(os.environ.get("CONFIGS", "[{}]"))
cast = os.environ.get("CAST")
for asset in assets:
    case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES[size], device)
    for seed in seeds:
        tgt, msk, _ = bq._standard_corruption(case, seed=seed)
        if cast:
            tgt = bq._cast_views(tgt, cast)
        for ov in configs:
            ov = dict(ov)
            before = bool(ov.pop("_before_fix", False))
            opt_module._ViewBatch.__init__ = before_fix_init if before else fixed_init
            config = preset("multiphase", maps=("base_color",), **{**case.corruption.get("overrides", {}), **ov})
            t0 = time.time()
            res = optimize(case.renderer, case.train, tgt, msk, config, textures=case.start_textures)
            s = time.time() - t0
            ev = bq._metrics(case, res.textures)
            print(json.dumps({"asset": asset[-12:], "size": size, "draw": seed, "cast": cast, "before_fix": before,
                              "ov": ov, "train": round(ev["train_psnr_masked"], 3),
                              "heldout": round(ev["heldout_psnr_masked"], 3),
                              "tint": round(float(bq.texture_tint(case, res.textures)), 4),
                              "filled": res.untrusted_texels, "fit_s": round(s, 1)}), flush=True)
