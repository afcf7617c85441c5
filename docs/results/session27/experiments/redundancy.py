"""How many views see the same surface, per asset and size: for each view the cells of a coarse
grid in UV space (CELLS^2 per material) its object pixels fall in; redundancy = over every object
pixel, the number of views that see its cell (mean), and the share of pixels whose cell fewer
than 3 views see. usage: redundancy.py SIZE[,SIZE] ASSET..."""
import json, os, sys
import numpy as np
from warptex import bench_quality as bq
from warptex.cameras import fibonacci_cameras
from warptex.engine import Renderer
from warptex.jobs import load_asset
from warptex.procedural import default_scene

bq.QUALITY_SIZES["v24"] = bq.QualitySize(256, 24, 128, 4)
bq.QUALITY_SIZES["r256"] = bq.QualitySize(256, 12, 256, 4)
bq.QUALITY_SIZES["v36"] = bq.QualitySize(256, 36, 128, 4)
bq.QUALITY_SIZES["v16"] = bq.QualitySize(256, 16, 128, 4)
CELLS = int(os.environ.get("CELLS", "32"))
for asset in sys.argv[2:]:
    scene = default_scene(texture_size=256, stand=False) if asset == "default" else load_asset(asset)
    renderer = Renderer(scene, shader="lambert", device="cpu", lights=bq.point_light_rig())
    center, radius = scene.bounding_sphere()
    for name in sys.argv[1].split(","):
        size = bq.QUALITY_SIZES[name]
        cams = fibonacci_cameras(center, radius, size.views, size.resolution, size.resolution)
        uvm = renderer.uv_map(cams)
        mat, uv = uvm.material.numpy(), uvm.uv.numpy()
        V, P = size.views, mat.size // size.views
        cell = np.where(mat >= 0, mat * CELLS * CELLS + (np.clip(((uv[:, 1] - np.floor(uv[:, 1])) * CELLS).astype(int), 0, CELLS - 1) * CELLS
                                               + np.clip(((uv[:, 0] - np.floor(uv[:, 0])) * CELLS).astype(int), 0, CELLS - 1)), -1)
        n = np.zeros((mat.max() + 1) * CELLS * CELLS, np.int32)
        for v in range(V):
            c = cell[v * P:(v + 1) * P]
            n[np.unique(c[c >= 0])] += 1
        per_pixel = n[cell[cell >= 0]]
        print(json.dumps({"asset": os.path.basename(asset), "size": name, "views": V, "redundancy": round(float(per_pixel.mean()), 2),
                          "pixels_under_3_views": round(float((per_pixel < 3).mean()), 3),
                          "median": float(np.median(per_pixel))}), flush=True)
