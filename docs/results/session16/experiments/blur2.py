"""Back-warp PSNR of bilinearly / 4x-supersampled warped targets, bilinear and cubic (session 16)."""
import numpy as np, sys
from scipy import ndimage
from warptex import bench_quality as bq
from warptex.corrupt import elastic_displacement, apply_displacement
from warptex.metrics import psnr
asset = None if sys.argv[1] == "default" else sys.argv[1]
amp = float(sys.argv[2])
case = bq.quality_case(asset, bq.QUALITY_SIZES["quick"], "cpu")
C = case.clean_train; V, H, W, _ = C.shape
C4 = case.renderer.render_numpy(case.train.scaled(4), case.true_textures)
box = lambda x: x.reshape(V, H, 4, W, 4, -1).mean((2, 4))
print("box4(render 4x) vs render 1x:", round(psnr(box(C4)[..., :3], C[..., :3], C[..., 3] > 0.5), 2))
def warp(img, u, order):
    h, w = img.shape[:2]
    gy, gx = np.meshgrid(np.arange(h, dtype=np.float64), np.arange(w, dtype=np.float64), indexing="ij")
    co = np.stack([(gy - u[..., 1]).ravel(), (gx - u[..., 0]).ravel()])
    return np.stack([ndimage.map_coordinates(img[..., c].astype(np.float64), co, order=order, mode="nearest").reshape(h, w) for c in range(img.shape[2])], -1)
res = {k: [] for k in ("blurry->bilin", "blurry->cubic", "sharp->bilin", "sharp->cubic", "blurry raw", "sharp raw")}
for v in range(V):
    u = elastic_displacement(H, W, amp, 0.25, np.random.default_rng([0, v]))
    # u at 4x: the same field, sampled at the 4x pixel centres, in 4x pixels
    ys = (np.arange(4 * H) + 0.5) / 4 - 0.5; xs = (np.arange(4 * W) + 0.5) / 4 - 0.5
    gy, gx = np.meshgrid(ys, xs, indexing="ij")
    u4 = np.stack([ndimage.map_coordinates(u[..., c], [gy.ravel(), gx.ravel()], order=1, mode="nearest").reshape(4 * H, 4 * W) for c in range(2)], -1) * 4
    Tb = warp(C[v], u, 1)
    Ts = warp(C4[v], u4, 1).reshape(H, 4, W, 4, -1).mean((1, 3))
    m = C[v, ..., 3] > 0.5
    for name, T in (("blurry", Tb), ("sharp", Ts)):
        res[f"{name} raw"].append(psnr(T[..., :3], C[v, ..., :3], m))
        for order, lab in ((1, "bilin"), (3, "cubic")):
            back = warp(T, -u, order)
            res[f"{name}->{lab}"].append(psnr(back[..., :3], C[v, ..., :3], m))
for k, v in res.items(): print(k, round(float(np.mean(v)), 2))
