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
from scipy import ndimage, sparse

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


def untrusted_patches(untrusted: np.ndarray, radius: int) -> np.ndarray:
    """The compact patches of a bool [Ht, Wt] mask: its opening by a 3 x 3 square `radius` times
    (erosion, then dilation back), 0 = the mask itself. A hallucinated region is a patch of
    texels; a line of untrusted texels one or two wide is mostly an edge whose pixels the residual
    misalignment keeps in dispute, and a fill across it smears the edge (docs/results/quality.md,
    "Session 29")."""
    if radius <= 0 or not untrusted.any():
        return untrusted
    return ndimage.binary_opening(untrusted, structure=np.ones((3, 3), bool), iterations=int(radius))


def pixel_fields(batches, render_batch, rgb_weights, config, height: int, width: int) -> list:
    """Per batch, the per-pixel fields whose texel scatters give the texels' trust and agreement:
    (w_p u_p, w_p, w_p e_p, w_p |e_p|) as wp.array [P] vec3 (kernels/trust.py), the last two None
    unless `config.untrusted_agreement` < 1. e_p is the error now: a fresh render of the maps
    (`render_batch(batch)`) against the warped, colour-mapped target, weighed as the texture's
    inlier weights are (`config.inlier_threshold` x the view's `inlier_quantile`, held at most
    `inlier_ceiling`; estimator.PixelLoss.log_medians). `rgb_weights` are
    PixelLoss.mean_squared_error's (colour weights, ycocg)."""
    fields = []
    for batch in batches:
        warped, weight = batch.grids.warp(batch.coverage)
        image = render_batch(batch)
        batch.loss.mean_squared_error(image, warped, weight, *rgb_weights)  # ||e_p||^2 into batch.loss.loss
        reference = batch.loss.log_medians(image, warped, weight, *rgb_weights, config.inlier_threshold, None,
                                           config.inlier_quantile, config.inlier_ceiling)
        P, device = batch.s.shape[0], batch.s.device
        numerator = wp.empty(P, dtype=wp.vec3, device=device)
        denominator = wp.empty(P, dtype=wp.vec3, device=device)
        wp.launch(trust_kernels.pixel_trust, dim=P, device=device,
                  inputs=[batch.s, batch.loss.s_reference, batch.loss.loss, wp.array(reference, dtype=float, device=device),
                          weight, float(config.untrusted_level), height * width],
                  outputs=[numerator, denominator])
        residual = residual_abs = None
        if config.untrusted_agreement < 1.0:
            residual = wp.empty(P, dtype=wp.vec3, device=device)
            residual_abs = wp.empty(P, dtype=wp.vec3, device=device)
            wp.launch(trust_kernels.pixel_residual, dim=P, device=device, inputs=[image, warped, weight],
                      outputs=[residual, residual_abs])
        fields.append((numerator, denominator, residual, residual_abs))
    return fields


def texel_mean(batches, fields, name: str, numerator: int, denominator: int, all_channels: bool = False):
    """Per level-0 texel of map `name`, over all view batches: (sum_p S a_p, sum_p S b_p) of the
    fields at positions `numerator`, `denominator` of each batch's `pixel_fields` (channel 0, or
    [n, C] with `all_channels`), S the sampler's weights (estimator.texel_ratio)."""
    numerator_sum, denominator_sum = 0.0, 0.0
    for batch, batch_fields in zip(batches, fields):
        ratio, weight = batch.estimator.texel_ratio(name, batch_fields[numerator], batch_fields[denominator],
                                                    all_channels)
        numerator_sum = numerator_sum + ratio * weight
        denominator_sum = denominator_sum + weight
    return numerator_sum, denominator_sum


def texel_trust(batches, fields, name: str):
    """(trust, sampled) per level-0 texel of map `name`: the sampler-weighted mean of the pixels'
    trust u_p (1 where no pixel samples the texel) and whether any pixel does (numpy float64 / bool,
    MapLayout order over the map's channels)."""
    trusted, total = texel_mean(batches, fields, name, 0, 1)
    sampled = total > 0
    return np.where(sampled, trusted / np.where(sampled, total, 1.0), 1.0), sampled


def texel_agreement(batches, fields, name: str) -> np.ndarray:
    """Per level-0 texel of map `name`: sum_c |sum_p S e_pc| / sum_c sum_p S |e_pc| (1 where no
    pixel samples it). Near 1 where the pixels that see the texel all say it is off the same way."""
    signed, absolute = texel_mean(batches, fields, name, 2, 3, all_channels=True)
    total = np.asarray(absolute).sum(1)
    return np.where(total > 0, np.abs(signed).sum(1) / np.where(total > 0, total, 1.0), 1.0)


def fill_untrusted(batches, params: dict, layouts: dict, names, config, height: int, width: int,
                   render_batch, rgb_weights, pulls: dict | None = None) -> dict:
    """Every optimized map's seen texels with trust below `config.untrusted_fill` (and, where
    `config.untrusted_agreement` < 1, whose pixels agree less than that: texel_agreement) filled
    from its trusted seen texels, in place in `params` (name -> wp.array in MapLayout order).
    `render_batch`, `rgb_weights`: see pixel_fields. `pulls`: name -> the map's Adam pull per
    element (adam.Adam.pull, MapLayout order); with `config.untrusted_pull` finite, a texel whose
    largest channel pull is at least that is still being moved by its pixels and is not filled.
    Returns name -> {material: bool [Ht, Wt] of
    the texels filled}, one entry per map the fill looked at (materials with none filled left out)."""
    threshold = config.untrusted_fill
    fields = pixel_fields(batches, render_batch, rgb_weights, config, height, width)
    masks = {}
    for name in names:
        if not all(batch.estimator.maps[name].weight_ready for batch in batches):
            continue  # a map no texture step reached (fewer steps than maps)
        layout = layouts[name]
        trust, sampled = texel_trust(batches, fields, name)
        if config.untrusted_agreement < 1.0:  # a texel every view finds off the same way is unfinished
            trust = np.where(texel_agreement(batches, fields, name) < config.untrusted_agreement, trust, 1.0)
        C = layout.channels
        if pulls is not None and np.isfinite(config.untrusted_pull):  # unfinished, not hallucinated
            trust = np.where(pulls[name].reshape(-1, C).max(1) < config.untrusted_pull, trust, 1.0)
        data = params[name].numpy().copy()
        masks[name] = {}
        for m in range(len(layout.offsets)):
            if not layout.has(m):
                continue
            o, w, h = int(layout.offsets[m]), int(layout.widths[m]), int(layout.heights[m])
            region = slice(o // C, o // C + w * h)
            seen, t = sampled[region].reshape(h, w), trust[region].reshape(h, w)
            target = untrusted_patches(seen & (t < threshold), config.untrusted_open)  # an opening: within seen
            out, done = fill_from_sources(data[o: o + w * h * C].reshape(h, w, C), seen & ~target, target)
            if done.any():
                data[o: o + w * h * C] = out.reshape(-1)
                masks[name][m] = done
        if masks[name]:
            params[name].assign(data.astype(np.float32))
    return masks


__all__ = ["fill_from_sources", "fill_untrusted", "pixel_fields", "texel_agreement", "texel_trust",
           "untrusted_patches"]
