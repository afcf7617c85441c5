"""Session 35: the hue maps' search (warptex/colour.solve_hue_transforms) in its first, matrix form
(the one the GPU casts call e1 and the quick logs hue05.jsonl ran) against the final one (the
channel sums written out), on random moments with a pull toward random centres: the largest
difference of the maps, and the final form's time a call at 36 views.
usage: python hue_forms.py"""
import time
import numpy as np
from warptex.colour import _IDENTITY, _unpack, hue_grid, hue_rotation, refine_minimum, solve_hue_transforms
from warptex.reference import colour as RC


def first_form(moments, shrinkage, prior=0.0, centre=None):
    V = moments.shape[0]
    xx, xy, ii = _unpack(moments)
    n = xx[:, 3, 3]
    centre = (np.broadcast_to(_IDENTITY, (V, 3, 4)) if centre is None else np.asarray(centre, np.float64))[:, :, :3]

    def fit(theta):
        r = hue_rotation(theta)
        b = np.einsum("vtrc,vcr->vtc", r, xy[:, :3, :3])
        rcd = np.diagonal(np.einsum("vtrc,vrk->vtck", r, centre), axis1=2, axis2=3)
        den = np.diagonal(xx[:, :3, :3], axis1=1, axis2=2)[:, None, :] + (shrinkage + prior) * n[:, None, None]
        d = (b + shrinkage * n[:, None, None] + prior * n[:, None, None] * rcd) / np.maximum(den, 1e-30)
        a = r * d[:, :, None, :]
        data = (np.einsum("vtij,vjk,vtik->vt", a, xx[:, :3, :3], a)
                - 2.0 * np.einsum("vtij,vji->vt", a, xy[:, :3, :3]) + ii[:, None])
        pulls = n[:, None] * (shrinkage * ((d - 1.0) ** 2).sum(-1) + prior * ((a - centre[:, None]) ** 2).sum((-2, -1)))
        return a, data + pulls

    grid = hue_grid()
    theta = refine_minimum(grid, fit(np.broadcast_to(grid, (V, grid.size)))[1])
    a, _ = fit(theta[:, None])
    out = np.repeat(_IDENTITY[None], V, 0)
    out[n > 0, :, :3] = a[n > 0, 0]
    return out


rng = np.random.default_rng(1)
V = 36
render = rng.uniform(0, 1, (V, 400, 3))
target = np.einsum("vrc,vpc->vpr", hue_rotation(rng.normal(0, 0.4, V)), render) * rng.uniform(0.8, 1.2, (V, 1, 3))
image = np.concatenate([render, np.ones((V, 400, 1))], -1).reshape(-1, 4)
moments = RC.colour_moments(target.reshape(-1, 3), image, np.ones(V * 400), rng.normal(0, 0.1, V * 400), np.zeros(V), 1, V)
centre = np.repeat(np.eye(3, 4)[None], V, 0)
centre[:, :, :3] = hue_rotation(rng.normal(0, 0.1, V)) * rng.uniform(0.9, 1.1, (V, 1, 3))
for prior in (0.0, 0.05, 1.0):
    diff = np.abs(first_form(moments, 1e-6, prior, centre) - solve_hue_transforms(moments, 1e-6, prior, centre)).max()
    print(f"prior {prior}: largest difference {diff:.1e}")
solve_hue_transforms(moments, 1e-6, 0.05, centre)
t = time.perf_counter()
for _ in range(200):
    solve_hue_transforms(moments, 1e-6, 0.05, centre)
print(f"{(time.perf_counter() - t) / 200 * 1e3:.2f} ms a call at {V} views")
