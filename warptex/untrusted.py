"""Texels that only untrusted pixels see: found from the uncertainty at the end of a run and
filled from the trusted texels around them (`OptimizeConfig.untrusted_fill`, opt-in).

In its first ~50 steps the default rate carries the texture most of the way to a hallucinated
patch, before the uncertainty down-weights the patch's pixels (docs/results/session27/). A texel
the patch's pixels dominate then keeps a value made from the one source known to be wrong. At
the end of the run each texel's trust is the sampler-weighted mean, over the pixels that sample
it, of the pixel's trust u_p (kernels/trust.py: the inlier weight the texture sees, or the same
weight of the pixel's error now against its view's errors, or 1 where that error is within
`untrusted_level`, whichever trusts the pixel most); seen texels whose trust is below
`untrusted_fill` take the fill of the trusted seen texels around them (onion peel, then harmonic
smoothing). A patch the texture has followed all the way agrees with it and is kept: nothing
tells it from detail only that view shows. Nor is detail the texture has not fitted yet told from
a hallucination, which is why the fill is off by default (config.py has the measurements).
Texels no view sees are neither filled nor used (they keep their start, as everywhere in
warptex). The engine is reached only through the uv map the estimator holds.
"""
from __future__ import annotations

import numpy as np
import warp as wp
from scipy import sparse

from .kernels import trust as trust_kernels

NEIGHBOURS = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))


def fill_from_sources(image: np.ndarray, source: np.ndarray, target: np.ndarray,
                      smooth_iterations: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """`target` texels of `image` ([Ht, Wt, C] or [Ht, Wt]) replaced by values from the `source`
    texels (bool [Ht, Wt] each; wrap addressing, 8 neighbours): ring by ring inward, each the mean
    of its known neighbours, then `smooth_iterations` Jacobi steps of the Laplace equation over the
    filled texels with the sources as boundary. Targets no chain of neighbours joins to a source
    keep their value. Returns (a float32 copy, bool [Ht, Wt] of the texels filled). Work is
    proportional to the number of targets, not to the map."""
    image = np.asarray(image)
    height, width = source.shape
    flat = image.reshape(height * width, -1).astype(np.float64)
    targets = np.flatnonzero(np.asarray(target, bool) & ~np.asarray(source, bool))
    done = np.zeros(height * width, bool)
    if len(targets) == 0 or not source.any():
        return image.astype(np.float32, copy=True), done.reshape(height, width)
    known = np.asarray(source, bool).reshape(-1).copy()
    y, x = np.divmod(targets, width)
    neighbours = np.stack([((y + dy) % height) * width + (x + dx) % width for dy, dx in NEIGHBOURS])  # [8, n]
    remaining = np.ones(len(targets), bool)
    while remaining.any():
        rest = np.flatnonzero(remaining)
        near = known[neighbours[:, rest]]  # [8, r]
        count = near.sum(0)
        ready = count > 0
        if not ready.any():
            break  # the rest touch no source
        ring = rest[ready]
        values = (flat[neighbours[:, ring]] * near[:, ready, None]).sum(0) / count[ready, None]
        flat[targets[ring]] = values
        known[targets[ring]] = True
        remaining[ring] = False
    filled = ~remaining
    idx, near_idx = targets[filled], neighbours[:, filled]
    if smooth_iterations > 0 and len(idx):
        # Jacobi as one sparse matrix (row: a filled texel, its known neighbours at 1 / their
        # count): a 2048^2 map with 0.5 M texels filled took 4.4 s as gathers, 0.3 s this way.
        near = known[near_idx]  # [8, n]
        count = np.maximum(near.sum(0), 1)
        rows = np.broadcast_to(np.arange(len(idx)), near.shape)[near]
        jacobi = sparse.csr_matrix(((1.0 / count)[rows], (rows, near_idx[near])), shape=(len(idx), height * width))
        for _ in range(int(smooth_iterations)):
            flat[idx] = jacobi @ flat
    done[idx] = True
    return flat.reshape(image.shape).astype(np.float32), done.reshape(height, width)


def pixel_errors(batches, render_batch, rgb_weights, threshold: float, quantile: float, ceiling: float) -> list:
    """Per batch (error, reference, residual, residual_abs): its pixels' squared error ||e_p||^2 now
    (a fresh render of the maps against the warped, colour-mapped target), in the batch's
    PixelLoss.loss (wp.array [P]); per view the log of `threshold` x their `quantile` (held at most
    `ceiling`; the inlier weights' reference, estimator.PixelLoss.log_medians), wp.array [V]; and
    w_p e_p, w_p |e_p| (kernels/trust.pixel_residual), wp.array [P] vec3 each."""
    errors = []
    for batch in batches:
        warped, weight = batch.grids.warp(batch.coverage)
        image = render_batch(batch)
        batch.loss.mean_squared_error(image, warped, weight, *rgb_weights)
        reference = batch.loss.log_medians(image, warped, weight, *rgb_weights, threshold, None, quantile, ceiling)
        P, device = batch.s.shape[0], batch.s.device
        residual = wp.empty(P, dtype=wp.vec3, device=device)
        residual_abs = wp.empty(P, dtype=wp.vec3, device=device)
        wp.launch(trust_kernels.pixel_residual, dim=P, device=device, inputs=[image, warped, weight],
                  outputs=[residual, residual_abs])
        errors.append((batch.loss.loss, wp.array(reference, dtype=float, device=device), residual, residual_abs))
    return errors


def texel_trust(batches, errors, name: str, level: float, height: int, width: int):
    """(trust, sampled) per level-0 texel of map `name` over all view batches: the sampler-weighted
    mean of the pixels' trust u_p (kernels/trust.py; `errors` from pixel_errors) and whether any
    pixel samples the texel (numpy float64 / bool, MapLayout order over the map's channels)."""
    numerator_sum, denominator_sum = 0.0, 0.0
    if not all(batch.estimator.maps[name].weight_ready for batch in batches):
        return None, None  # a map no texture step reached (fewer steps than maps)
    for batch, (error, error_reference, _, _) in zip(batches, errors):
        _, weight = batch.grids.warp(batch.coverage)
        P = batch.s.shape[0]
        device = batch.s.device
        numerator = wp.empty(P, dtype=wp.vec3, device=device)
        denominator = wp.empty(P, dtype=wp.vec3, device=device)
        wp.launch(trust_kernels.pixel_trust, dim=P, device=device,
                  inputs=[batch.s, batch.loss.s_reference, error, error_reference, weight, float(level), height * width],
                  outputs=[numerator, denominator])
        ratio, sampled_weight = batch.estimator.texel_ratio(name, numerator, denominator)
        numerator_sum = numerator_sum + ratio * sampled_weight
        denominator_sum = denominator_sum + sampled_weight
    sampled = denominator_sum > 0
    trust = np.where(sampled, numerator_sum / np.where(sampled, denominator_sum, 1.0), 1.0)
    return trust, sampled


def texel_agreement(batches, errors, name: str) -> np.ndarray:
    """Per level-0 texel of map `name`: sum_c |sum_p S e_pc| / sum_c sum_p S |e_pc| over all view
    batches (kernels/trust.pixel_residual; `errors` from pixel_errors), 1 where no pixel samples
    it. Near 1 where the pixels that see the texel all say it is off the same way."""
    signed_sum, absolute_sum = 0.0, 0.0
    for batch, (_, _, residual, residual_abs) in zip(batches, errors):
        ratio, weight = batch.estimator.texel_ratio(name, residual, residual_abs, all_channels=True)
        signed_sum = signed_sum + ratio * weight
        absolute_sum = absolute_sum + weight
    total = np.asarray(absolute_sum).sum(1)
    return np.where(total > 0, np.abs(signed_sum).sum(1) / np.where(total > 0, total, 1.0), 1.0)


def fill_untrusted(batches, params: dict, layouts: dict, names, threshold: float, level: float,
                   height: int, width: int, render_batch, rgb_weights, inliers=(3.0, 0.5, 1e-3),
                   agreement: float = 1.0) -> dict:
    """Every optimized map's seen texels with trust below `threshold` filled from its trusted seen
    texels, in place in `params` (name -> wp.array in MapLayout order). `render_batch(batch)`
    renders the current maps for a batch; `rgb_weights` are PixelLoss.mean_squared_error's
    (colour weights, ycocg); `inliers` the (inlier_threshold, inlier_quantile, inlier_ceiling) of
    the texture's weights, which the errors now are weighed with too; below 1, `agreement` keeps
    every texel whose pixels agree at least that much (texel_agreement). Returns (name -> texels
    filled, name -> {material: bool [Ht, Wt] of the filled texels}, materials with any only)."""
    filled, masks = {}, {}
    errors = pixel_errors(batches, render_batch, rgb_weights, *inliers)
    for name in names:
        layout = layouts[name]
        trust, sampled = texel_trust(batches, errors, name, level, height, width)
        if trust is None:
            filled[name] = 0
            continue
        if agreement < 1.0:  # a texel every view finds off the same way is unfinished, not hallucinated
            trust = np.where(texel_agreement(batches, errors, name) < agreement, trust, 1.0)
        data = params[name].numpy().copy()
        count = 0
        C = layout.channels
        for m in range(len(layout.offsets)):
            if not layout.has(m):
                continue
            o, w, h = int(layout.offsets[m]), int(layout.widths[m]), int(layout.heights[m])
            region = slice(o // C, o // C + w * h)
            seen, t = sampled[region].reshape(h, w), trust[region].reshape(h, w)
            image = data[o: o + w * h * C].reshape(h, w, C)
            out, done = fill_from_sources(image, seen & (t >= threshold), seen & (t < threshold))
            if done.any():
                data[o: o + w * h * C] = out.reshape(-1)
                count += int(done.sum())
                masks.setdefault(name, {})[m] = done
        if count:
            params[name].assign(data.astype(np.float32))
        filled[name] = count
    return filled, masks


__all__ = ["fill_from_sources", "fill_untrusted", "texel_trust"]
