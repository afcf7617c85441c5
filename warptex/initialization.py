"""Starting textures for the optimizer: the asset's own maps, flat grey, or a shading-aware
back-projection of the target images onto the base colour through the black-box engine.

The back-projection talks to the engine only through `render` and `uv_map`, like the optimizer:
the shading a texel receives is measured by rendering constant base colours, so the lighting the
engine bakes into its images is divided out instead of being baked into the albedo.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse import linalg as splinalg

from .errors import WarptexError
from .seams import bilinear_taps, footprint_samples
from .textures import Textures

INIT_METHODS = ("asset", "backproject", "flat")


@dataclass
class BackprojectConfig:
    """Which pixels may vote for a texel's base colour, and how much."""

    min_shading: float = 0.02
    """A pixel channel votes only where the engine's response to the base colour (render of white
    minus render of black) is at least this: dark, shadowed pixels say nothing about albedo."""
    affine: bool = True
    """Model the engine per pixel and channel as I = I0 + (I1 - I0) * base, I0 / I1 = renders with
    a black / white base colour (exact for lambert and standard without tone mapping: specular,
    ambient specular and emission land in I0). False: the plain ratio target / I1."""
    min_coverage: float = 0.999
    """Pixels whose coverage (supersampled alpha) is below this are silhouette pixels: rejected."""
    max_anisotropy: float = 4.0
    """Reject footprints stretched more than this (ratio of the singular values of d texel /
    d pixel): about 1 / cos(75 deg), i.e. grazing views beyond ~75 degrees on an isotropic UV map."""
    seam_tolerance: float = 1.0
    """A pixel is rejected when a 3x3 neighbour's uv differs from the first-order prediction
    uv + o_x uv_dx + o_y uv_dy by more than this many texels plus half the footprint side:
    occlusion edges and UV seams, where the pixel mixes two unrelated surfaces."""
    weight_power: float = 1.0
    """Vote weight (A_min / A)^k with A = |uv_dx x uv_dy| the footprint area in texels^2 and A_min
    the smallest over the votes of a texel. A is proportional to depth^2 / cos(theta), so the
    weight favours head-on and close views. Because the per-texel average normalizes the weights,
    A_min^k cancels and A^-k is what is computed."""
    robust_iterations: int = 1
    """Re-weighting passes after the first average: each vote is multiplied by the Cauchy weight
    1 / (1 + (r / robust_scale)^2) of its residual r (|vote - current estimate|, RMS over the
    channels), so occluders and hallucinated patches in a few views are voted down."""
    robust_scale: float = 0.1
    """Residual scale of the Cauchy re-weighting, in base-colour units."""
    solve: str = "least_squares"
    """"average": every texel the weighted mean of the votes that reach it (a bilinear splat,
    blurred twice: by the engine's sampling and by the splat). "least_squares": the texels whose
    bilinear samples best reproduce the votes (weighted, see `_least_squares`), from the average."""
    regularization: float = 0.05
    """Pull of the least-squares texels toward the average, relative to their data weight."""
    solver_iterations: int = 60
    """Conjugate-gradient iterations of the least-squares solve."""


@dataclass
class Backprojection:
    """Result of `backproject`, per material index that has a base colour map."""

    base_color: dict  # m -> float32 [Ht, Wt, 3] linear; the start value where no view votes
    seen_count: dict  # m -> int32 [Ht, Wt], distinct views with a vote on the texel
    weight: dict  # m -> float32 [Ht, Wt], summed vote weight (mean over channels)


def _pixel_masks(uvm, masks, config: BackprojectConfig, texel_scale: np.ndarray) -> np.ndarray:
    """bool [V, H, W]: pixels that may vote (see BackprojectConfig).

    texel_scale [2] (Wt, Ht) converts uv to texels for the seam test; with several materials of
    different sizes the largest is used (stricter, never looser)."""
    V, H, W = uvm.views, uvm.height, uvm.width
    mat = uvm.material.numpy().reshape(V, H, W)
    cov = uvm.coverage.numpy().reshape(V, H, W)
    uv = uvm.uv.numpy().reshape(V, H, W, 2).astype(np.float64)
    dx = uvm.uv_dx.numpy().reshape(V, H, W, 2).astype(np.float64)
    dy = uvm.uv_dy.numpy().reshape(V, H, W, 2).astype(np.float64)
    ok = (mat >= 0) & (cov >= config.min_coverage)
    if masks is not None:
        m = np.asarray(masks, np.float32)
        if m.shape != (V, H, W):
            raise WarptexError(f"masks must have shape [{V},{H},{W}], got {m.shape}")
        ok &= m > 0.5
    # Image borders are not silhouettes: neighbours outside the frame replicate the edge.
    pm = np.pad(mat, ((0, 0), (1, 1), (1, 1)), mode="edge")
    puv = np.pad(uv, ((0, 0), (1, 1), (1, 1), (0, 0)), mode="edge")
    dx, dy = dx * texel_scale, dy * texel_scale
    side = np.maximum(np.linalg.norm(dx, axis=-1), np.linalg.norm(dy, axis=-1))
    tolerance = config.seam_tolerance + 0.5 * side
    for oy in (-1, 0, 1):
        for ox in (-1, 0, 1):
            if ox == 0 and oy == 0:
                continue
            nm = pm[:, 1 + oy : 1 + oy + H, 1 + ox : 1 + ox + W]
            nuv = puv[:, 1 + oy : 1 + oy + H, 1 + ox : 1 + ox + W]
            ok &= nm == mat
            diff = nuv - uv
            diff -= np.round(diff)  # wrap addressing: uv and uv + 1 are the same texel
            error = diff * texel_scale - (ox * dx + oy * dy)
            ok &= np.linalg.norm(error, axis=-1) <= tolerance
    return ok


def _engine_response(engine, cameras, start: Textures, affine: bool):
    """Renders with a white (and black) base colour: I1, I0 as float64 [V, H, W, 3]."""
    maps = {name: start[name] for name in start.names()}
    size = start.layouts["base_color"].size
    maps["base_color"] = np.ones(size, np.float32)
    white = engine.render_numpy(cameras, maps)[..., :3].astype(np.float64)
    if not affine:
        return white, np.zeros_like(white)
    maps["base_color"] = np.zeros(size, np.float32)
    black = engine.render_numpy(cameras, maps)[..., :3].astype(np.float64)
    return white, black


def _vote_system(ok, mat, uv, uv_dx, uv_dy, vote_all, channel_ok_all, m, wt, ht, config):
    """Sparse sampling matrix of material m's voting pixels over all views.

    Returns (A csr [P, Ht*Wt]: row p = the pixel's bilinear footprint weights, summing to 1;
    pixel weight [P]; votes [P, 3]; channel ok [P, 3] float; seen count int32 [Ht*Wt]) or None.
    """
    n_tex = wt * ht
    scale = np.array([wt, ht], np.float64)
    rows, cols, data, weights, votes, chans = [], [], [], [], [], []
    count = np.zeros(n_tex, np.int32)
    n_rows = 0
    for v in range(ok.shape[0]):
        sel = np.nonzero(ok[v] & (mat[v] == m))[0]
        if len(sel) == 0:
            continue
        jx = uv_dx[v, sel].astype(np.float64) * scale
        jy = uv_dy[v, sel].astype(np.float64) * scale
        area = np.abs(jx[:, 0] * jy[:, 1] - jx[:, 1] * jy[:, 0])
        frob = (jx ** 2).sum(1) + (jy ** 2).sum(1)
        disc = np.sqrt(np.maximum(frob ** 2 - 4 * area ** 2, 0.0))
        s_min2 = np.maximum((frob - disc) / 2, 0.0)
        s_max2 = (frob + disc) / 2
        keep = (area > 1e-12) & (s_max2 <= config.max_anisotropy ** 2 * s_min2)
        keep &= channel_ok_all[v, sel].any(1)
        sel, area = sel[keep], area[keep]
        if len(sel) == 0:
            continue
        pix, x, y, sub_w = footprint_samples(uv[v, sel], uv_dx[v, sel], uv_dy[v, sel], wt, ht)
        idx, tap_w = bilinear_taps(x, y, wt, ht)  # [4, S]
        rows.append(np.broadcast_to(pix + n_rows, idx.shape).reshape(-1))
        cols.append(idx.reshape(-1))
        data.append((tap_w * sub_w[None]).reshape(-1))
        hit = np.zeros(n_tex, bool)
        hit[idx[tap_w > 0]] = True
        count += hit
        weights.append(area ** (-config.weight_power))
        votes.append(vote_all[v, sel])
        chans.append(channel_ok_all[v, sel])
        n_rows += len(sel)
    if n_rows == 0:
        return None
    A = sparse.csr_matrix((np.concatenate(data), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(n_rows, n_tex))
    weight = np.concatenate(weights)
    weight /= weight.max()  # only ratios matter
    return A, weight, np.concatenate(votes), np.concatenate(chans).astype(np.float64), count


def _least_squares(A, w, votes, average, den, config):
    """Per channel: argmin_x sum_p w_p (A x - b)_p^2 + reg * sum_t d_t (x_t - average_t)^2, with
    d = diag(A^T W A): undoes the blur of the engine's bilinear sampling that the plain average
    keeps, while texels with few, weak votes stay near their average. Jacobi-preconditioned CG."""
    out = average.copy()
    AT = A.T.tocsr()
    for c in range(3):
        touched = np.nonzero(den[:, c] > 0)[0]
        if len(touched) == 0:
            continue
        Ac = A[:, touched]
        AcT = AT[touched]
        wc = w[:, c]
        d = np.asarray(AcT.multiply(AcT).dot(wc)).reshape(-1)  # diag(A^T W A)
        lam = config.regularization * d + 1e-12

        def matvec(x, Ac=Ac, AcT=AcT, wc=wc, lam=lam):
            return AcT @ (wc * (Ac @ x)) + lam * x

        operator = splinalg.LinearOperator((len(touched), len(touched)), matvec=matvec, dtype=np.float64)
        rhs = AcT @ (wc * votes[:, c]) + lam * average[touched, c]
        precond = splinalg.LinearOperator(operator.shape, matvec=lambda x, s=1.0 / (d + lam): s * x,
                                          dtype=np.float64)
        x, _ = splinalg.cg(operator, rhs, x0=average[touched, c], M=precond, maxiter=config.solver_iterations,
                           rtol=1e-6)
        out[touched, c] = x
    return out


def backproject(engine, cameras, targets: np.ndarray, masks: np.ndarray | None = None,
                start: Textures | None = None, config: BackprojectConfig | None = None) -> Backprojection:
    """Shading-aware back-projection of the targets onto every material's base colour map.

    engine:  anything with `render_numpy(cameras, textures)`, `uv_map(cameras)`, `textures`
    targets: [V, H, W, 3] (or 4, alpha ignored) float32 linear, one per view of `cameras`
    masks:   [V, H, W], > 0.5 where the target may be trusted (None: everywhere)
    start:   textures whose roughness / metallic shade the probe renders and whose base colour
             unseen texels keep (default: the engine's asset textures)

    Per pixel p and channel c a vote b = clip((T - I0) / (I1 - I0), 0, 1) (I1, I0: renders with a
    white / black base colour); it is scattered bilinearly (over n x n subsamples of the pixel's
    footprint when minified) to level-0 texels with weight (A_min / A)^k; every texel takes the
    weighted average of its votes, refined by default into the weighted least-squares texels whose
    bilinear samples reproduce the votes (`BackprojectConfig.solve`), then robustly re-weighted.
    See BackprojectConfig for the rejected pixels. The engine is called for two probe renders
    (white and black base colour) and one `uv_map`.
    """
    config = config or BackprojectConfig()
    if config.solve not in ("average", "least_squares"):
        raise WarptexError(f"unknown solve {config.solve!r}; choose average or least_squares")
    start = (start or engine.textures).copy()
    layout = start.layouts["base_color"]
    V, H, W = len(cameras), cameras.height, cameras.width
    targets = np.asarray(targets, np.float64)
    if targets.ndim != 4 or targets.shape[:3] != (V, H, W) or targets.shape[3] < 3:
        raise WarptexError(f"targets must have shape [{V},{H},{W},3], got {targets.shape}")
    targets = targets[..., :3]
    result = Backprojection({}, {}, {})
    materials = [m for m in range(len(layout.offsets)) if layout.has(m)]
    if not materials:
        return result
    white, black = _engine_response(engine, cameras, start, config.affine)
    gain = white - black
    uvm = engine.uv_map(cameras)
    texel_scale = np.array([max(int(layout.widths[m]) for m in materials),
                            max(int(layout.heights[m]) for m in materials)], np.float64)
    ok = _pixel_masks(uvm, masks, config, texel_scale).reshape(V, -1)
    mat = uvm.material.numpy().reshape(V, -1)
    uv = uvm.uv.numpy().reshape(V, -1, 2)
    uv_dx = uvm.uv_dx.numpy().reshape(V, -1, 2)
    uv_dy = uvm.uv_dy.numpy().reshape(V, -1, 2)
    gain = gain.reshape(V, -1, 3)
    vote_all = np.clip((targets.reshape(V, -1, 3) - black.reshape(V, -1, 3)) / np.maximum(gain, 1e-12), 0.0, 1.0)
    channel_ok_all = gain >= config.min_shading

    for m in materials:
        wt, ht = int(layout.widths[m]), int(layout.heights[m])
        previous = start.image("base_color", m).reshape(-1, 3).astype(np.float64)
        system = _vote_system(ok, mat, uv, uv_dx, uv_dy, vote_all, channel_ok_all, m, wt, ht, config)
        if system is None:
            result.base_color[m] = start.image("base_color", m).copy()
            result.seen_count[m] = np.zeros((ht, wt), np.int32)
            result.weight[m] = np.zeros((ht, wt), np.float32)
            continue
        A, pixel_weight, votes, channel_ok, count = system
        robust = np.ones(A.shape[0])
        for iteration in range(1 + max(int(config.robust_iterations), 0)):
            w = (pixel_weight * robust)[:, None] * channel_ok  # [P, 3]
            den = np.stack([A.T @ w[:, c] for c in range(3)], 1)  # [n_tex, 3]
            num = np.stack([A.T @ (w[:, c] * votes[:, c]) for c in range(3)], 1)
            estimate = np.where(den > 0, num / np.maximum(den, 1e-300), previous)
            if config.solve == "least_squares":
                estimate = _least_squares(A, w, votes, estimate, den, config)
            if iteration < config.robust_iterations:
                residual = (A @ estimate - votes) ** 2 * channel_ok
                r2 = residual.sum(1) / np.maximum(channel_ok.sum(1), 1.0)
                robust = 1.0 / (1.0 + r2 / config.robust_scale ** 2)
        result.base_color[m] = np.clip(estimate, 0.0, 1.0).reshape(ht, wt, 3).astype(np.float32)
        result.seen_count[m] = count.reshape(ht, wt)
        result.weight[m] = den.mean(1).reshape(ht, wt).astype(np.float32)
    return result


def initial_textures(engine, cameras, targets: np.ndarray, masks: np.ndarray | None = None,
                     method: str = "asset", start: Textures | None = None,
                     config: BackprojectConfig | None = None) -> Textures:
    """The optimizer's starting Textures (in the engine's layouts).

    method: "asset"       the engine's own maps (a copy)
            "flat"        every map 0.5 everywhere
            "backproject" base colour from `backproject` (shading-aware, see there); texels no
                          view sees keep `start`'s value; roughness / metallic from `start`
    start:  Textures to take the other maps and unseen texels from (default: the asset's)
    targets [V, H, W, 3] linear and masks [V, H, W] are used by "backproject" only.
    """
    if method not in INIT_METHODS:
        raise WarptexError(f"unknown initialization {method!r}; choose {', '.join(INIT_METHODS)}")
    if method == "asset":
        return engine.textures.copy()
    base = (start or engine.textures).copy()
    if method == "flat":
        for name in base.keys():
            base.data[name][:] = 0.5
        return base
    result = backproject(engine, cameras, targets, masks, base, config)
    for m, image in result.base_color.items():
        base.image("base_color", m)[...] = image
    return base


__all__ = ["INIT_METHODS", "BackprojectConfig", "Backprojection", "backproject", "initial_textures"]
