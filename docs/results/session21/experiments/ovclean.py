import sys, numpy as np
from warptex import bench_quality as bq
from warptex.colour_overlap import overlap_maps
for asset in sys.argv[1:]:
    case = bq.quality_case(None if asset == "default" else asset, bq.QUALITY_SIZES["quick"], "cpu")
    uvm = case.renderer.uv_map(case.train); V, H, W = uvm.views, uvm.height, uvm.width
    mat = uvm.material.numpy().reshape(V, -1)
    valid = (uvm.coverage.numpy().reshape(V, -1) > 0.5) & (case.masks.reshape(V, -1) > 0.5)
    for name, tgt in (("clean", case.clean_train[..., :3]), ("std0", bq._standard_corruption(case, 0)[0])):
        m = overlap_maps(uvm.uv.numpy().reshape(V, -1, 2), mat, valid, tgt.reshape(V, -1, 3), int(mat.max()) + 1)
        d = np.abs(np.log(np.stack([np.diag(x[:, :3]) for x in m])))
        print(asset[-12:], name, "max |log gain| per view", np.round(d.max(1), 3).tolist())
