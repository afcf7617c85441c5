# ORACLE=1: the first recentring moves each camera to the true reframed camera (from frame_cameras)
import numpy as np, importlib, os
O = importlib.import_module("warptex.optimize")
from warptex.reframe import fit_reframing
TRUE = {}
orig = O.choose_reframing
def f(cameras, offsets, weights, c):
    if "cams" in TRUE and not TRUE.get("done"):
        TRUE["done"] = True
        moved = TRUE["cams"]
        m = cameras.image_map(moved)
        n = np.zeros(len(cameras)) + 1.0
        return moved, m, n, n * 0
    return orig(cameras, offsets, weights, c)
O.choose_reframing = f
import warptex.bench_quality as B
from warptex.failures import frame_cameras as fc
def rf(case, kind, px):
    cameras, disp = fc(case.train, case.clean_train[..., 3], kind, px)
    TRUE["cams"] = cameras
    images = case.renderer.render_numpy(cameras, case.true_textures)
    return images[..., :3].copy(), images[..., 3].copy(), disp
B.rendered_framing = rf
