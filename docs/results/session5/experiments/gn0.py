import numpy as np, warp as wp, importlib
from warptex.bench_quality import quality_case, QUALITY_SIZES
from warptex.config import preset
from warptex.deformation import DeformationGrids
opt = importlib.import_module("warptex.optimize")
case = quality_case("/work/main/.assets/suzanne/Suzanne.gltf", QUALITY_SIZES["quick"], "cpu")
cfg = preset("deformation", maps=("base_color",))
img = case.renderer.render(case.train, case.start_textures).flatten()
H = W = 128
g0 = opt._level_size(cfg, 0, H, W); print("level0 nodes", g0, "levels", cfg.grid_levels, "final", cfg.grid_nodes(H, W))
grids = DeformationGrids(case.targets, case.masks, g0, "cpu")
from warptex.kernels import deformation as K
widen = 2.0 ** (cfg.grid_levels - 1)
delta = min(cfg.grid_delta * widen, max(cfg.grid_delta, 0.02 * 128)); print("delta", delta, "maxstep", cfg.grid_max_step * widen)
s = wp.zeros(len(case.train) * H * W, dtype=float, device="cpu")
grids.gauss_newton_step(img, s, wp.vec3(1, 1, 1), 0, 0, 1e-6, delta, cfg.grid_smoothing, cfg.grid_damping, cfg.grid_min_explained, cfg.grid_max_step * widen, 0.0, cfg.grid_noise_floor, True)
b = grids._gradient.numpy(); h = grids._node_hessian.numpy(); c = grids._node_cross.numpy(); st = grids._node_structure.numpy()
hxx, hyy, hxy, e = h[:, 0], h[:, 1], c[:, 0], c[:, 1]
det = hxx * hyy - hxy ** 2
rho = (hyy * b[:, 0] ** 2 - 2 * hxy * b[:, 0] * b[:, 1] + hxx * b[:, 1] ** 2) / det / (e + cfg.grid_noise_floor)
corr = st[:, 0] / np.sqrt(st[:, 1] * (hxx + hyy))
off = grids.offsets_numpy().reshape(-1, 2)
for i in range(min(len(b), 24)):
    print(i, f"rho {rho[i]:.3f} corr {corr[i]:.3f} energy {e[i]:.2e} off {off[i]}")
