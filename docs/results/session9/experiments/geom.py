"""Sharp (geometric) misalignment vs the benchmark's bilinear image warp; moved back by bilinear / bicubic."""
import sys, dataclasses, numpy as np, warp as wp
wp.config.quiet = True
from scipy import ndimage
from warptex.bench_quality import quality_case, QUALITY_SIZES
from warptex.corrupt import CorruptionConfig, corrupt_views
from warptex.engine import Renderer
from warptex.metrics import psnr
from warptex.textures import Textures

def sample(field, pts):  # field [H,W,2] at pixel-index coords pts [N,2] (x,y), bilinear clamp
    c = np.stack([pts[:, 1], pts[:, 0]])
    return np.stack([ndimage.map_coordinates(field[..., k].astype(np.float64), c, order=1, mode="nearest") for k in range(2)], -1)

def geometric(case, disp):
    sc = case.renderer.scene; cams = case.train; true = case.true_textures
    out = []
    for v in range(len(cams)):
        cam = cams[v]
        pix, depth = cam.project(sc.positions); x = pix[0].astype(np.float64) - 0.5; d = depth[0].astype(np.float64)
        ok = np.isfinite(x).all(1)
        y = x.copy()
        for _ in range(8):
            y[ok] = x[ok] + sample(disp[v], y[ok])
        dp = np.where(ok[:, None], y - x, 0)
        # camera-space delta: xc += dpx*depth/fx, yc -= dpy*depth/fy
        dc = np.stack([dp[:, 0] * d / cam.fx[0], -dp[:, 1] * d / cam.fy[0], np.zeros(len(d))], -1)
        R = cam.camera_to_world[0, :3, :3].astype(np.float64)
        pos = (sc.positions + dc @ R.T).astype(np.float32)
        r = Renderer(dataclasses.replace(sc, positions=pos), shader="lambert", device="cpu", lights=case.renderer.lights)
        out.append(r.render_numpy(cam, true)[0])
    return np.stack(out)

def back(img, disp, order):  # out(p) = img(p + u(p))  (undo content move +u)
    h, w = img.shape[:2]
    gy, gx = np.meshgrid(np.arange(h, dtype=np.float64), np.arange(w, dtype=np.float64), indexing="ij")
    c = np.stack([(gy + disp[..., 1]).ravel(), (gx + disp[..., 0]).ravel()])
    if order == 3:
        return np.stack([ndimage.map_coordinates(ndimage.spline_filter(img[..., k].astype(np.float64), 3), c, order=3, mode="nearest", prefilter=False).reshape(h, w) for k in range(img.shape[2])], -1)
    if order == "cr":
        return np.stack([catmull(img[..., k], c).reshape(h, w) for k in range(img.shape[2])], -1)
    return np.stack([ndimage.map_coordinates(img[..., k].astype(np.float64), c, order=order, mode="nearest").reshape(h, w) for k in range(img.shape[2])], -1)

def catmull(im, c):
    y, x = c; h, w = im.shape
    x0 = np.floor(x).astype(int); y0 = np.floor(y).astype(int); fx = x - x0; fy = y - y0
    def wts(t):
        return [((-t + 2) * t - 1) * t / 2, ((3 * t - 5) * t * t + 2) / 2, ((-3 * t + 4) * t + 1) * t / 2, (t - 1) * t * t / 2]
    wx = wts(fx); wy = wts(fy); out = 0
    for a in range(4):
        yy = np.clip(y0 - 1 + a, 0, h - 1)
        row = 0
        for b in range(4):
            xx = np.clip(x0 - 1 + b, 0, w - 1)
            row = row + wx[b] * im[yy, xx]
        out = out + wy[a] * row
    return out

amp = float(sys.argv[1]) if len(sys.argv) > 1 else 1.0
for asset in (None, "/work/main/.assets/spot/spot.obj", "/work/main/.assets/suzanne/Suzanne.gltf"):
    case = quality_case(asset, QUALITY_SIZES["quick"], "cpu")
    clean = case.clean_train
    c = corrupt_views(clean[..., :3], clean[..., 3], CorruptionConfig(seed=0, amplitude_px=amp, amplitude_jitter=0.0, box_count_range=(0, 0)))
    g = geometric(case, c.displacements)
    m = (clean[..., 3] > 0.999) & (g[..., 3] > 0.999)
    mf = m.astype(np.float32)
    row = [asset or "default", "geom vs imagewarp %.2f" % psnr(g[..., :3], c.corrupted, mf), "geom vs clean %.2f" % psnr(g[..., :3], clean[..., :3], mf)]
    for order in (1, 3, "cr"):
        b = np.stack([back(g[v, ..., :3], c.displacements[v], order) for v in range(len(g))])
        bi = np.stack([back(c.corrupted[v], c.displacements[v], order) for v in range(len(g))])
        row.append("back[%s] geom %.2f imagewarp %.2f" % (order, psnr(b, clean[..., :3], mf), psnr(bi, clean[..., :3], mf)))
    print(" | ".join(row), flush=True)
