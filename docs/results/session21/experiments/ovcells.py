import sys, numpy as np
from warptex import bench_quality as bq
from warptex.colour_overlap import cell_colours, overlap_gains
from warptex.colour import median_gauge
for asset in sys.argv[1:]:
    case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES["quick"], "cpu")
    uvm = case.renderer.uv_map(case.train); V = uvm.views
    mat = uvm.material.numpy().reshape(V, -1)
    valid = (uvm.coverage.numpy().reshape(V, -1) > 0.5) & (case.masks.reshape(V, -1) > 0.5)
    std = bq._standard_corruption(case, 2)[0]
    for name, tgt in (("clean", case.clean_train[..., :3]), ("std2", std), ("std2exp", bq._cast_views(std, "exposure"))):
        for cells, mp in ((32, 4), (64, 2), (128, 1)):
            g = overlap_gains(cell_colours(uvm.uv.numpy().reshape(V, -1, 2), mat, valid, tgt.reshape(V, -1, 3), cells, int(mat.max()) + 1, mp))
            g = g / np.median(g, 0)
            print(asset[-8:], name, cells, "log gains", np.round(np.log(g).mean(1), 3).tolist())
