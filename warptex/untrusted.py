"""Texels that only untrusted pixels see: found from the uncertainty at the end of a run and
filled from the trusted texels around them (`OptimizeConfig.untrusted_fill`, 0.25 by default).

In its first ~50 steps the default rate carries the texture most of the way to a hallucinated
patch, before the uncertainty down-weights the patch's pixels (docs/results/session27/). A texel
the patch's pixels dominate then keeps a value made from the one source known to be wrong. At
the end of the run each texel's trust is the sampler-weighted mean, over the pixels that sample
it, of the pixel's trust u_p (kernels/trust.py: the inlier weight the texture sees, or the same
weight of the pixel's error now against its view's errors, or 1 where that error is within
`untrusted_level`, whichever trusts the pixel most); seen texels whose trust is below
`untrusted_fill` take the fill of the trusted seen texels around them (onion peel, then harmonic
smoothing). A patch the texture has followed all the way agrees with it and is kept: nothing
tells it from detail only that view shows. Nor does trust alone tell detail the texture has not
fitted yet from a hallucination: hence the fill's three conditions (settled texels, a fill at
`untrusted_at` too, compact patches; config.py has the measurements).
Texels no view sees are neither filled nor used (they keep their start, as everywhere in
warptex). The engine is reached only through the uv map the estimator holds.
"""
from __future__ import annotations

import numpy as np
import warp as wp
from scipy import ndimage, sparse

from .kernels import fill as fill_kernels
from .kernels import trust as trust_kernels
from .kernels import untrusted_mask as mask_kernels

NEIGHBOURS = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))


def fill_from_sources(image: np.ndarray, source: np.ndarray, target: np.ndarray,
                      smooth_iterations: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """`target` texels of `image` ([Ht, Wt, C] or [Ht, Wt]) replaced by values from the `source`
    texels (bool [Ht, Wt] each; wrap addressing, 8 neighbours): ring by ring inward, each the mean
    of its known neighbours, then `smooth_iterations` Jacobi steps of the Laplace equation over the
    filled texels with the sources as boundary. Targets no chain of neighbours joins to a source
    keep their value. Returns (a float32 copy, bool [Ht, Wt] of the texels filled). Work is
    proportional to the number of targets, not to the map. The numpy reference of fill_texels
    (kernels/fill.py), which the optimizer runs."""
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
    "Session 29"). The reference of untrusted_mask's opening on the device (kernels/untrusted_mask.py)."""
    if radius <= 0 or not untrusted.any():
        return untrusted
    return ndimage.binary_opening(untrusted, structure=np.ones((3, 3), bool), iterations=int(radius))


class TrustFields:
    """One view batch's per-pixel fields whose texel scatters give the texels' trust and agreement
    (kernels/trust.py): `field(0)` w_p u_p and `field(1)` w_p, made on demand one at a time in
    one vec3 buffer (two at once were 0.9 GB at 36 x 1024^2, the run's peak); `residual` w_p e_p
    and `residual_abs` w_p |e_p| as vec3, None unless `config.untrusted_agreement` < 1."""

    def __init__(self, batch, reference, weight, level: float, pixels_per_view: int, residual, residual_abs):
        self.batch, self.reference, self.weight = batch, reference, weight
        self.level, self.pixels_per_view = float(level), int(pixels_per_view)
        self.residual, self.residual_abs = residual, residual_abs
        self._buffer = None

    def field(self, which: int) -> wp.array:
        """The numerator (0) or the denominator (1) field, in the one buffer: a field read by a
        launch already queued (texel_sum) is safe, as launches run in order."""
        batch = self.batch
        if self._buffer is None:
            self._buffer = wp.empty(batch.s.shape[0], dtype=wp.vec3, device=batch.s.device)
        wp.launch(trust_kernels.pixel_trust, dim=batch.s.shape[0], device=batch.s.device,
                  inputs=[batch.s, batch.loss.s_reference, batch.loss.loss, self.reference, self.weight,
                          self.level, self.pixels_per_view, int(which)], outputs=[self._buffer])
        return self._buffer


def pixel_fields(batches, render_batch, rgb_weights, config, height: int, width: int) -> list:
    """Per batch, the TrustFields whose texel scatters give the texels' trust and agreement. e_p is
    the error now: the render of the maps as they are (`render_batch(batch)`) against the warped,
    colour-mapped target, weighed as the texture's inlier weights are (`config.inlier_threshold` x
    the view's `inlier_quantile`, held at most `inlier_ceiling`; estimator.PixelLoss.log_medians);
    ||e_p||^2 stays in the batch's loss buffer, which nothing writes until the fill is done.
    `rgb_weights` are PixelLoss.mean_squared_error's (colour weights, ycocg)."""
    fields = []
    for batch in batches:
        warped, weight = batch.grids.warp(batch.coverage)
        image = render_batch(batch)
        batch.loss.mean_squared_error(image, warped, weight, *rgb_weights)  # ||e_p||^2 into batch.loss.loss
        reference = batch.loss.log_medians(image, warped, weight, *rgb_weights, config.inlier_threshold, None,
                                           config.inlier_quantile, config.inlier_ceiling)
        P, device = batch.s.shape[0], batch.s.device
        residual = residual_abs = None
        if config.untrusted_agreement < 1.0:
            residual = wp.empty(P, dtype=wp.vec3, device=device)
            residual_abs = wp.empty(P, dtype=wp.vec3, device=device)
            wp.launch(trust_kernels.pixel_residual, dim=P, device=device, inputs=[image, warped, weight],
                      outputs=[residual, residual_abs])
        # A render made for the fill is a vec4 per pixel (0.6 GB at 36 x 1024^2) that the trust
        # does not read: released before the trust field is allocated, it stays out of the
        # run's peak (a batch's own image, which the optimizer passes where it is current, stays).
        image = None
        fields.append(TrustFields(batch, wp.array(reference, dtype=float, device=device), weight,
                                  config.untrusted_level, height * width, residual, residual_abs))
    return fields


def texel_agreement(batches, fields, name: str) -> np.ndarray:
    """Per level-0 texel of map `name`: sum_c |sum_p S e_pc| / sum_c sum_p S |e_pc| (1 where no
    pixel samples it), S the sampler's weights (estimator.texel_ratio), over all view batches.
    Near 1 where the pixels that see the texel all say it is off the same way."""
    signed, absolute = 0.0, 0.0
    for batch, trust in zip(batches, fields):
        ratio, weight = batch.estimator.texel_ratio(name, trust.residual, trust.residual_abs, all_channels=True)
        signed = signed + ratio * weight
        absolute = absolute + weight
    total = np.asarray(absolute).sum(1)
    return np.where(total > 0, np.abs(signed).sum(1) / np.where(total > 0, total, 1.0), 1.0)


def fill_untrusted(batches, params: dict, layouts: dict, names, config, height: int, width: int,
                   render_batch, rgb_weights, adams: dict | None = None) -> dict:
    """Every optimized map's seen texels with trust below `config.untrusted_fill` (and, where
    `config.untrusted_agreement` < 1, whose pixels agree less than that: texel_agreement) filled
    from its trusted seen texels, in place in `params` (name -> wp.array in MapLayout order).
    `render_batch`, `rgb_weights`: see pixel_fields. `adams`: name -> the map's adam.Adam; with
    `config.untrusted_pull` finite, a texel whose largest channel's pull (Adam.pull) is at least
    that is still being moved by its pixels and is not filled. The mask, its opening
    (`config.untrusted_open`, untrusted_patches) and the fill (fill_from_sources) run on the
    device (kernels/untrusted_mask.py, kernels/fill.py); a byte per texel comes back. Returns
    name -> {material: bool [Ht, Wt] of the texels filled}, one entry per map the fill looked at
    (materials with none filled left out)."""
    fields = pixel_fields(batches, render_batch, rgb_weights, config, height, width)
    masks = {}
    for name in names:
        if not all(batch.estimator.maps[name].weight_ready for batch in batches):
            continue  # a map no texture step reached (fewer steps than maps)
        masks[name] = {}
        seen, target = untrusted_mask(batches, fields, name, layouts[name], config,
                                      None if adams is None else adams.get(name))
        if target is not None:
            masks[name] = fill_texels(params[name], layouts[name], seen, target)
    return masks


def untrusted_mask(batches, fields, name: str, layout, config, adam=None):
    """(seen, target) uint8 wp.arrays [texels] of map `name`: the texels any pixel samples, and
    the compact patches (untrusted_patches' opening, on the device) of those whose trust is below
    `config.untrusted_fill` and that are settled (`adam`'s pull below `config.untrusted_pull`) and,
    with `config.untrusted_agreement` < 1, whose pixels disagree; target None where none is."""
    n, C = layout.texel_count, layout.channels
    device = batches[0].s.device
    trust_sum, trust_weight = wp.zeros(n, dtype=float, device=device), wp.zeros(n, dtype=float, device=device)
    for batch, trust in zip(batches, fields):
        est = batch.estimator
        a = est.texel_sum(name, trust.field(0))
        b = est.texel_sum(name, trust.field(1))
        wp.launch(mask_kernels.accumulate_trust, dim=n, device=device,
                  inputs=[a, b, est.maps[name].grad_weight, est.min_weight, C], outputs=[trust_sum, trust_weight])
    eligible, use_eligible = wp.zeros(1, dtype=wp.uint8, device=device), 0
    if config.untrusted_agreement < 1.0:  # a texel every view finds off the same way is unfinished
        agree = texel_agreement(batches, fields, name) < config.untrusted_agreement
        eligible, use_eligible = wp.array(agree.astype(np.uint8), dtype=wp.uint8, device=device), 1
    use_pull = int(adam is not None and adam.t > 0 and np.isfinite(config.untrusted_pull))  # t = 0: every pull 0
    if adam is None:
        m = v = param = trust_sum  # not read
        bias1 = bias2 = 1.0
        eps, lo, hi = 1e-8, 1.0, -1.0
    else:
        m, v, param = adam.m, adam.v, adam.param
        bias1, bias2 = 1.0 - adam.beta1 ** max(adam.t, 1), 1.0 - adam.beta2 ** max(adam.t, 1)
        eps, lo, hi = adam.eps, adam.lo, adam.hi
    seen, untrusted = wp.empty(n, dtype=wp.uint8, device=device), wp.empty(n, dtype=wp.uint8, device=device)
    count = wp.zeros(1, dtype=wp.int32, device=device)
    wp.launch(mask_kernels.untrusted_texels, dim=n, device=device,
              inputs=[trust_sum, trust_weight, float(config.untrusted_fill), eligible, use_eligible, m, v, param,
                      float(bias1), float(bias2), float(eps), float(lo), float(hi),
                      float(config.untrusted_pull) if use_pull else 0.0, use_pull, C],
              outputs=[seen, untrusted, count])
    if int(count.numpy()[0]) == 0:
        return seen, None
    radius = int(config.untrusted_open)
    if radius > 0:
        scratch = wp.zeros_like(untrusted)
        for mat in range(len(layout.offsets)):
            if not layout.has(mat):
                continue
            o, w, h = int(layout.offsets[mat]) // C, int(layout.widths[mat]), int(layout.heights[mat])
            a, b = untrusted, scratch
            for erode in [1] * radius + [0] * radius:
                wp.launch(mask_kernels.square_pass, dim=(h, w), device=device, inputs=[a, o, w, h, erode], outputs=[b])
                a, b = b, a  # an even number of passes: the opening ends in `untrusted`
    return seen, untrusted


def fill_texels(data: wp.array, layout, seen: wp.array, target: wp.array, smooth_iterations: int = 16) -> dict:
    """fill_from_sources on the device, in place in `data` (a map in MapLayout order), material by
    material: the `target` texels (uint8 [texels]) from the `seen` texels that are not targets.
    Returns {material: bool [Ht, Wt] of the texels filled}, materials with none left out."""
    device, C = data.device, layout.channels
    known = wp.empty_like(seen)
    wp.launch(fill_kernels.fill_sources, dim=seen.shape[0], device=device, inputs=[seen, target], outputs=[known])
    target_host = target.numpy().astype(bool)
    known_next, counter = wp.clone(known), wp.zeros(1, dtype=wp.int32, device=device)
    regions, scratch = {}, None
    for mat in range(len(layout.offsets)):
        if not layout.has(mat):
            continue
        o, w, h = int(layout.offsets[mat]) // C, int(layout.widths[mat]), int(layout.heights[mat])
        local = np.flatnonzero(target_host[o: o + w * h])
        if len(local) == 0:
            continue  # (with no source, the first ring fills nothing)
        targets = wp.array(local.astype(np.int32), dtype=wp.int32, device=device)
        geometry = [targets, o, w, h, C]
        done = 0
        while done < len(local):  # ring by ring inward; one 4-byte read-back a ring
            counter.zero_()
            wp.launch(fill_kernels.fill_ring, dim=len(local), device=device,
                      inputs=[*geometry, known, known_next, data], outputs=[counter])
            known, known_next = known_next, known  # every target is written each ring, the rest equal
            ring = int(counter.numpy()[0])
            if ring == 0:
                break  # the rest touch no source
            done += ring
        wp.copy(known_next, known, o, o, w * h)  # both alike again on this material, for the next one
        if done and smooth_iterations > 0:
            scratch = wp.empty_like(data) if scratch is None else scratch
            wp.copy(scratch, data, o * C, o * C, w * h * C)  # alike on the material: only targets are written
            src, dst = data, scratch
            for _ in range(int(smooth_iterations)):
                wp.launch(fill_kernels.fill_jacobi, dim=len(local), device=device,
                          inputs=[*geometry, known, src], outputs=[dst])
                src, dst = dst, src
            if src is not data:
                wp.copy(data, src, o * C, o * C, w * h * C)
        if done:
            regions[mat] = (o, w, h)
    known_host = known.numpy().astype(bool)
    return {mat: (known_host & target_host)[o: o + w * h].reshape(h, w) for mat, (o, w, h) in regions.items()}


__all__ = ["fill_from_sources", "fill_texels", "fill_untrusted", "pixel_fields", "TrustFields", "texel_agreement",
           "untrusted_mask", "untrusted_patches"]
