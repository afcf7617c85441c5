import os, sys, numpy as np
import warp as wp
from warptex import estimator as E
from warptex import bench_quality as bq
from warptex.failures import hallucinate
from warptex.optimize import optimize
from warptex.config import preset
asset = None if sys.argv[1] == "default" else sys.argv[1]
case = bq.quality_case(asset, bq.QUALITY_SIZES["quick"], "cpu")
tgt = case.clean_train[..., :3].copy(); boxm = np.zeros(tgt.shape[:3], bool)
for v in range(len(tgt)):
    tgt[v], _ = hallucinate(tgt[v], case.clean_train[v, ..., 3], 0.5, "box", np.random.default_rng([0, v, 3]))
    boxm[v] = np.abs(tgt[v] - case.clean_train[v, ..., :3]).sum(-1) > 1e-6
bm = boxm.reshape(-1); cov = (case.clean_train[..., 3] > 0.5).reshape(-1)
orig = E.PixelLoss.evaluate
cnt = [0]
def evaluate(self, image, image_plus, image_minus, target, weight, log_variance, cw, ycc, use_unc, *a, **k):
    cnt[0] += 1
    if use_unc and cnt[0] % 40 == 1:
        s = log_variance.numpy(); ref = self.s_reference.numpy(); HW = self.H * self.W
        u = np.minimum(1.0, np.exp(np.repeat(ref, HW) - s))
        e = ((image.numpy()[:, :3] - target.numpy()) ** 2).sum(-1)
        q = lambda x: np.round(np.quantile(x, [0.1, 0.5, 0.9]), 4)
        print("U", cnt[0], "rel", self.relative, "ref", np.round(np.exp(ref[:3]), 5), "box u", q(u[bm & cov]), "in u", q(u[~bm & cov]),
              "box e2", q(e[bm & cov]), "in e2", q(e[~bm & cov]), flush=True)
    return orig(self, image, image_plus, image_minus, target, weight, log_variance, cw, ycc, use_unc, *a, **k)
E.PixelLoss.evaluate = evaluate
cfg = preset("multiphase", maps=("base_color",), log_every=50, **case.corruption.get("overrides", {}))
res = optimize(case.renderer, case.train, tgt, case.masks, cfg, textures=case.true_textures if os.environ.get("TRUE") else case.start_textures)
ren = case.renderer.render_numpy(case.train, res.textures)
err = ((ren[..., :3] - case.clean_train[..., :3]) ** 2).sum(-1).reshape(-1)
print("final psnr", -10*np.log10(err[cov].mean()/3), "box err", err[cov & bm].mean()/3, "in err", err[cov & ~bm].mean()/3)
np.save("/tmp/err_%s.npy" % os.environ.get("TAG", "x"), err)
