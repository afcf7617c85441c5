import numpy as np, importlib
O = importlib.import_module("warptex.optimize")
orig = O.choose_reframing
def f(cameras, offsets, weights, c):
    r = orig(cameras, offsets, weights, c)
    from warptex.reframe import reframing_of
    sh, z, ro = reframing_of(cameras, r[0])
    print("g", offsets.shape[1], "moved", np.round(r[2], 2).tolist(), "resid", np.round(r[3], 2).tolist(), "zoom", np.round(z, 4).tolist(), "roll", np.round(ro, 4).tolist(), flush=True)
    return r
O.choose_reframing = f
