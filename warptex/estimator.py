"""Finite-difference texture gradients (paper Sec. 3.2): perturbation, the per-pixel robust loss and
its directional derivative, and the UV scatter back to texels (kernels/perturb, loss, scatter)."""
from __future__ import annotations

import numpy as np
import warp as wp

from .kernels import footprint as footprint_kernels
from .kernels import loss as loss_kernels
from .kernels import perturb as perturb_kernels
from .kernels import sampled as sampled_kernels
from .kernels import scatter as scatter_kernels
from .kernels import smoothing as smoothing_kernels
from .texture_set import MipTables
from .textures import MapLayout


def threads_per_view(pixels: int) -> int:
    """About 256 pixels per thread, at most 4096 threads per view: enough threads to keep a GPU's
    memory busy (256 per view left the reduction at 1.8 ms for 36 x 1024^2 on an H200), few
    enough that the per-thread atomics on the V outputs stay cheap."""
    return max(1, min(4096, pixels // 256))


def _as_float_pixels(array, device) -> wp.array:
    """An engine's per-pixel float field as a flat wp.array on `device` (numpy is accepted)."""
    if isinstance(array, wp.array) and array.device == wp.get_device(device):
        return array.flatten() if array.ndim > 1 else array
    return wp.array(np.ascontiguousarray(np.asarray(array.numpy() if isinstance(array, wp.array) else array,
                                                    np.float32).reshape(-1)), dtype=float, device=device)


HISTOGRAM_COPIES = 32
"""Copies of each view's error histogram that the pixels take turns in (kernels/loss.py
view_error_histogram: fewer atomics on one address)."""


class PixelLoss:
    """Per-pixel robust loss of one step: outputs `d` (the FD response times g) and `loss`."""

    def __init__(self, views: int, height: int, width: int, device):
        self.V, self.H, self.W = views, height, width
        P = views * height * width
        self.device = device
        self.loss = wp.zeros(P, dtype=float, device=device)
        self.d = wp.zeros(P, dtype=float, device=device)
        self.view_loss = wp.zeros(views, dtype=float, device=device)
        self.view_weight = wp.zeros(views, dtype=float, device=device)
        self.d3 = None  # [P] vec3 responses of the sampled estimator, allocated at first use
        self._no_d3 = wp.zeros(1, dtype=wp.vec3, device=device)  # the kernel's unused output otherwise
        self._no_clip = wp.zeros(1, dtype=wp.uint8, device=device)  # its unused inputs without censoring
        self._no_colour = wp.zeros(12, dtype=float, device=device)
        self.want_value = True  # False: skip the per-view reduction and its host read-back
        # Per view, the log squared error an inlier may have (set_reference). Without it the
        # texture sees the paper's weights 1 / sigma_p^2 with sigma_p following |e_p| down: the
        # few pixels already fitted take all the weight (docs/method.md has the measured cost).
        self.s_reference = wp.zeros(views, dtype=float, device=device)
        self._histogram = None
        # With `relative` the texture sees the uncertainty as weights sigma_ref^2 / sigma^2 <= 1
        # on the L2 gradient (kernels/loss.pixel_loss_update), without the loss's overall 1 /
        # sigma^2 scale: that scale moves as the sigmas adapt, and Adam's slow second moment turns
        # a falling scale into stale steps (measured: the run diverged, docs/method.md).
        self.relative = False

    def evaluate(self, image, image_plus, image_minus, target, weight, log_variance, color_weights, ycocg,
                 use_uncertainty, eps_stab, eps, central, update=None, lr: float = 0.0,
                 channel_response: int = 0, censoring: tuple | None = None) -> float:
        """Fills `d` (channel_response 0) or `d3` (1: per channel, 2: summed; the sampled
        estimator, kernels/sampled.py), and `loss` when `want_value`; returns the weighted mean
        loss over all views (None when `want_value` is off, so a GPU step never waits for the host).

        update: the uncertainty's `Adam` (over `log_variance`): its step with rate `lr` on
        w * dL/ds is fused into the same pass (kernels/loss.pixel_loss_update).
        censoring: DeformationGrids.censoring() to make the error one-sided at the target's
        clipped channels, or None."""
        minus = image_minus if image_minus is not None else image
        step = update is not None and bool(use_uncertainty)
        if step:
            update.t += 1
            b1, b2, t = update.beta1, update.beta2, update.t
            moments = [update.m, update.v]
            adam = [float(lr), b1, b2, update.eps, 1.0 - b1**t, 1.0 - b2**t]
        else:
            moments = [self.d, self.d]  # not read
            adam = [0.0, 0.9, 0.999, 1e-8, 1.0, 1.0]
        if channel_response and self.d3 is None:
            self.d3 = wp.zeros(self.d.shape[0], dtype=wp.vec3, device=self.device)
        wp.launch(loss_kernels.pixel_loss_update, dim=self.loss.shape[0], device=self.device,
                  inputs=[image, image_plus, minus, target, weight, log_variance, *moments, color_weights, int(ycocg),
                          int(use_uncertainty), float(eps_stab), float(eps), int(bool(central)), int(step), *adam,
                          int(self.want_value), self.s_reference, self.H * self.W, int(self.relative),
                          int(channel_response), *(censoring or (self._no_clip, self._no_colour, 0)),
                          int(censoring is not None)],
                  outputs=[self.loss, self.d, self.d3 if channel_response else self._no_d3])
        if not self.want_value:
            return None
        view_loss, view_weight = self.view_sums(weight)
        return float(view_loss.sum() / max(view_weight.sum(), 1e-12))

    def set_reference(self, image, target, weight, color_weights, ycocg, factor: float, log_variance=None,
                      quantile: float = 0.5, ceiling: float = 0.0) -> None:
        """s_reference[v] = log(factor * median over view v of sigma^2) (with `log_variance`), or
        of ||Phi e||_w^2, from a histogram (kernels/loss.view_error_histogram; median to within a
        factor 2^0.25): the inlier level the texture weights are relative to. The median holds
        while up to half of a view's pixels are outliers.

        Relative to the sigmas' own median, a view's weights do not move when all its sigmas lag
        behind a falling error alike (they follow it at most `uncertainty_lr` per step): measured
        on clean targets, weights relative to the errors' median cost 13 dB that way."""
        self.s_reference.assign(self.log_medians(image, target, weight, color_weights, ycocg, factor, log_variance,
                                                 quantile, ceiling))
        self.relative = True

    def log_medians(self, image, target, weight, color_weights, ycocg, factor: float = 1.0,
                    log_variance=None, quantile: float = 0.5, ceiling: float = 0.0) -> np.ndarray:
        """[V] log(factor * the view's median (or `quantile`) of ||Phi e||_w^2, or of sigma^2 with
        `log_variance`), that level held at most `ceiling` where it is > 0 (inlier_ceiling)."""
        bins, copies = loss_kernels.HISTOGRAM_BINS, HISTOGRAM_COPIES
        if self._histogram is None:
            self._histogram = wp.zeros(self.V * copies * bins, dtype=wp.int32, device=self.device)
        self._histogram.zero_()
        of_variance = log_variance is not None
        wp.launch(loss_kernels.view_error_histogram, dim=self.loss.shape[0], device=self.device,
                  inputs=[image, target, weight, color_weights, int(ycocg), self.H * self.W,
                          log_variance if of_variance else self.loss, int(of_variance), copies],
                  outputs=[self._histogram])
        counts = self._histogram.numpy().reshape(self.V, copies, bins).sum(1)
        return reference_from_histogram(counts, factor, quantile, ceiling)

    def view_sums(self, weight):
        """Per view (sum of `loss`, sum of `weight`) as numpy [V] arrays."""
        self.view_loss.zero_()
        self.view_weight.zero_()
        threads = threads_per_view(self.H * self.W)
        wp.launch(loss_kernels.view_sums, dim=self.V * threads, device=self.device,
                  inputs=[self.loss, weight, self.H * self.W, threads],
                  outputs=[self.view_loss, self.view_weight])
        return self.view_loss.numpy(), self.view_weight.numpy()

    def mean_squared_error(self, image, target, weight, color_weights, ycocg) -> np.ndarray:
        """Per view, the weighted mean of ||Phi(e)||_w^2 ([V]); leaves `d` meaningless."""
        wp.launch(loss_kernels.pixel_loss, dim=self.loss.shape[0], device=self.device,
                  inputs=[image, image, image, target, weight, self.d, color_weights, int(ycocg), 0, 1.0, 1.0, 0],
                  outputs=[self.loss, self.d, self.d])
        view_loss, view_weight = self.view_sums(weight)
        return view_loss / np.maximum(view_weight, 1e-12)


def reference_from_histogram(histogram: np.ndarray, factor: float, quantile: float = 0.5,
                             ceiling: float = 0.0) -> np.ndarray:
    """[V, bins] counts of log2 squared error (kernels/loss.view_error_histogram) -> [V] float32
    log(factor * min(median, ceiling)), or of another quantile (no ceiling where it is 0); views
    with no pixel get 0."""
    from .kernels.loss import HISTOGRAM_LOW

    counts = np.asarray(histogram, np.float64)
    out = np.zeros(len(counts), np.float32)
    for v, c in enumerate(counts):
        total = c.sum()
        if total <= 0:
            continue
        b = int(np.searchsorted(np.cumsum(c), quantile * total))
        log2_median = float(HISTOGRAM_LOW) + (b + 0.5) / 2.0  # bin centre
        if ceiling > 0:
            log2_median = min(log2_median, float(np.log2(ceiling)))
        out[v] = log2_median * np.log(2.0) + np.log(factor)
    return out


class _MapTables(MipTables):
    """One map's mip tables plus the scatter's per-step buffers."""

    def __init__(self, layout: MapLayout, device):
        super().__init__(layout, device)
        C = layout.channels
        n = max(self.mip.size // C, 1)
        # One accumulator [texel_response | parent_response]: one memset, and the footprint
        # lists (kernels/footprint.py) index both halves.
        self.accumulator = wp.zeros(2 * n, dtype=float, device=device)
        self.texel_response = self.accumulator[:n]
        self.parent_response = self.accumulator[n:]
        self.texel_weight = wp.zeros(n, dtype=float, device=device)
        self.footprint_pixel = None  # built at the first fast scatter
        self.footprint_targets = None
        self.perturbation_mip = wp.zeros(max(self.mip.size, 1), dtype=float, device=device)
        self.grad = wp.zeros(max(layout.size, 1), dtype=float, device=device)
        self.grad_weight = wp.zeros(max(layout.size // C, 1), dtype=float, device=device)
        self.perturbed = wp.zeros(max(layout.size, 1), dtype=float, device=device)
        self.weight_ready = False
        self.lod = None  # the uv map's per-pixel level of detail of this map (FiniteDifferenceEstimator._lod)
        self.smooth = None  # smooth_gradient's (numerator, denominator, out), allocated at first use
        self.spread = None  # sum_p |c_p| per texel (texture_gradient with spread), allocated at first use

    def spread_buffer(self) -> wp.array:
        if self.spread is None:
            self.spread = wp.zeros_like(self.grad)
        return self.spread


class FiniteDifferenceEstimator:
    """Perturbations and the scatter of per-pixel responses into texel gradients.

    estimator "texel" (the paper): an independent Rademacher sign per texel and channel, the
    responses scattered unweighted into the sampler's support (kernels/scatter.py); unbiased,
    with the other taps of each pixel left in as noise. "sampled": one sign per channel shared
    by the whole map, the responses scattered with the sampler's weights (kernels/sampled.py):
    the exact chain rule through the sampler, no cross-talk. `channel_response[name]` says how
    a map's responses are formed there (1 per channel, 2 summed; set by the optimizer's probe).

    The texel weights W_t (summed footprint weights) depend only on the uv map and the pixel
    weights, so they are accumulated once, at the first scatter, and reused.
    """

    def __init__(self, uv_map, layouts: dict[str, MapLayout], pixels: int, device, min_weight: float = 1e-2,
                 estimator: str = "sampled"):
        self.uv_map = uv_map
        self.device = device
        self.min_weight = float(min_weight)
        self.maps = {name: _MapTables(layout, device) for name, layout in layouts.items()}
        self.sampled = estimator == "sampled"
        # Summed responses are right for every engine; per channel only where channels do not mix.
        self.channel_response = {name: 2 for name in layouts} if self.sampled else {name: 0 for name in layouts}

    def perturbed(self, name, texels: wp.array, seed, step, map_id, eps, sign) -> wp.array:
        """T + sign * eps * Z into a buffer owned by the estimator (one per map and sign)."""
        tables = self.maps[name]
        out = tables.perturbed if sign > 0 else getattr(tables, "perturbed_minus", None)
        if out is None:
            out = tables.perturbed_minus = wp.zeros_like(tables.perturbed)
        if self.sampled:
            wp.launch(perturb_kernels.perturb_channels, dim=texels.shape[0], device=self.device,
                      inputs=[texels, int(seed), int(step), int(map_id), float(eps), float(sign), tables.channels],
                      outputs=[out])
        else:
            wp.launch(perturb_kernels.perturb, dim=texels.shape[0], device=self.device,
                      inputs=[texels, int(seed), int(step), int(map_id), float(eps), float(sign)], outputs=[out])
        return out

    def _lod(self, name, t) -> wp.array:
        """The engine-reported level of detail of this map (`UVMap.lod`), looked up once; an
        engine that reports none gets the isotropic trilinear formula from its uv footprint."""
        if t.lod is None:
            uvm = self.uv_map
            reported = getattr(uvm, "lod", None) or {}
            if name in reported:
                t.lod = _as_float_pixels(reported[name], self.device)
            else:
                t.lod = wp.empty(uvm.material.shape[0], dtype=float, device=self.device)
                wp.launch(footprint_kernels.footprint_lod, dim=uvm.material.shape[0], device=self.device,
                          inputs=[uvm.material, uvm.uv_dx, uvm.uv_dy, t.level_width, t.level_height, t.levels],
                          outputs=[t.lod])
        return t.lod

    def _list_footprints(self, t, lod) -> None:
        """The static per-pixel scatter targets of one map (kernels/footprint.py); one host sync
        for the list length."""
        uvm = self.uv_map
        P = uvm.material.shape[0]
        listed = wp.empty(P, dtype=wp.int32, device=self.device)
        position = wp.empty(P, dtype=wp.int32, device=self.device)
        wp.launch(footprint_kernels.footprint_count, dim=P, device=self.device, inputs=[uvm.material, t.levels],
                  outputs=[listed])
        wp.utils.array_scan(listed, position, inclusive=False)
        n = int(position[P - 1:P].numpy()[0] + listed[P - 1:P].numpy()[0]) if P else 0
        t.footprint_pixel = wp.empty(max(n, 1), dtype=wp.int32, device=self.device)[:n]
        t.footprint_targets = wp.empty(max(n, 1), dtype=wp.vec4i, device=self.device)[:n]
        if n:
            wp.launch(footprint_kernels.footprint_fill, dim=P, device=self.device,
                      inputs=[uvm.material, uvm.uv, lod, t.level_offset, t.level_width,
                              t.level_height, t.levels, t.channels, t.texel_response.shape[0], listed, position],
                      outputs=[t.footprint_pixel, t.footprint_targets])

    def texture_gradient(self, name, response: wp.array, weight: wp.array, seed, step, map_id,
                         spread: bool = False) -> wp.array:
        """Scatter `response` (d_p, already times the pixel weight) into the map's texel gradient.
        With `spread` (the sampled estimator only) the same scatter of |d_p| also fills
        `maps[name].spread`: |grad| / spread is how far the pixels that see a texel agree.

        The first call also accumulates the static texel weights W_t (the general scatter and
        the ancestor-walking gather); later calls take the fast forms: the static footprint lists
        of kernels/footprint.py (about 4 atomics per covered pixel, no per-pixel lookup work),
        and the coarse levels summed top-down once per step instead of walked by every texel."""
        t = self.maps[name]
        if self.sampled:
            return self._sampled_gradient(name, t, response, weight, seed, step, map_id, spread)
        uvm = self.uv_map
        tables = [t.level_offset, t.level_width, t.level_height, t.levels, t.channels]
        lod = self._lod(name, t)
        for lv in range(1, t.max_levels):
            wp.launch(scatter_kernels.perturbation_mip_level, dim=(t.rows, t.level_texels[lv]), device=self.device,
                      inputs=[int(seed), int(step), int(map_id), lv, *tables], outputs=[t.perturbation_mip])
        if not t.weight_ready:
            return self._general_scatter(t, lod, response, weight, seed, step, map_id)
        t.accumulator.zero_()
        if t.footprint_pixel is None:
            self._list_footprints(t, lod)
        if t.footprint_pixel.shape[0] > 0:
            wp.launch(footprint_kernels.scatter_footprints, dim=t.footprint_pixel.shape[0], device=self.device,
                      inputs=[response, t.footprint_pixel, t.footprint_targets, uvm.material, uvm.uv, lod,
                              *tables], outputs=[t.accumulator])
        level0 = (t.rows, t.level_texels[0] if t.max_levels else 1)
        for lv in range(t.max_levels - 1, 0, -1):
            wp.launch(scatter_kernels.accumulate_down, dim=(t.rows, t.level_texels[lv]), device=self.device,
                      inputs=[t.texel_response, t.parent_response, lv, *tables], outputs=[t.perturbation_mip])
        wp.launch(scatter_kernels.gather_gradient_accumulated, dim=level0, device=self.device,
                  inputs=[t.texel_response, t.parent_response, t.perturbation_mip, t.grad_weight, int(seed), int(step),
                          int(map_id), *tables, self.min_weight], outputs=[t.grad])
        return t.grad

    def _general_scatter(self, t, lod, response, weight, seed, step, map_id) -> wp.array:
        """The texel estimator's general scatter and ancestor-walking gather (kernels/scatter.py),
        which also accumulate the static texel weights W_t into `t.grad_weight`: the first step
        of either estimator."""
        uvm = self.uv_map
        tables = [t.level_offset, t.level_width, t.level_height, t.levels, t.channels]
        t.accumulator.zero_()
        t.texel_weight.zero_()
        wp.launch(scatter_kernels.scatter_response, dim=response.shape[0], device=self.device,
                  inputs=[response, uvm.material, uvm.uv, lod, weight, *tables, 0, 1],
                  outputs=[t.texel_response, t.texel_weight])
        wp.launch(scatter_kernels.gather_gradient, dim=(t.rows, t.level_texels[0] if t.max_levels else 1),
                  device=self.device,
                  inputs=[t.texel_response, t.parent_response, t.texel_weight, t.perturbation_mip, int(seed),
                          int(step), int(map_id), *tables, 0, self.min_weight], outputs=[t.grad, t.grad_weight])
        t.weight_ready = True
        return t.grad

    def smooth_gradient(self, name, grad: wp.array, sigma: float) -> wp.array:
        """The map's texel gradient blurred in texture space over the seen texels (a normalized
        Gaussian of `sigma` texels, kernels/smoothing.py): coarse-to-fine texture steps. Texels
        no view sees stay at 0. Returns a buffer owned by the estimator."""
        t = self.maps[name]
        if t.smooth is None:
            n = max(t.grad.shape[0] // t.channels, 1)
            t.smooth = (wp.zeros_like(t.grad), wp.zeros(n, dtype=float, device=self.device), wp.zeros_like(t.grad))
        numerator, denominator, out = t.smooth
        tables = [t.level_offset, t.level_width, t.level_height, t.levels, t.channels]
        radius = max(1, int(np.ceil(3.0 * sigma)))
        dim = (t.rows, t.level_texels[0] if t.max_levels else 1)
        wp.launch(smoothing_kernels.blur_axis_masked, dim=dim, device=self.device,
                  inputs=[grad, denominator, t.grad_weight, *tables, 0, float(sigma), radius, 1, 0],
                  outputs=[numerator, denominator])
        wp.launch(smoothing_kernels.blur_axis_masked, dim=dim, device=self.device,
                  inputs=[numerator, denominator, t.grad_weight, *tables, 1, float(sigma), radius, 0, 1],
                  outputs=[out, denominator])
        return out

    def _sampled_gradient(self, name, t, response3: wp.array, weight: wp.array, seed, step, map_id,
                          spread: bool = False) -> wp.array:
        """The sampled estimator (kernels/sampled.py): S^T r per channel, times zeta_c, over W_t.
        W_t comes from the texel scatter's weight pass, once (its gradient output is discarded)."""
        uvm = self.uv_map
        tables = [t.level_offset, t.level_width, t.level_height, t.levels, t.channels]
        lod = self._lod(name, t)
        if not t.weight_ready:  # W_t only: the texel gradient it also forms is not used
            self._general_scatter(t, lod, weight, weight, seed, step, map_id)
            # vec4: one 16-byte atomic per tap on compute capability 9.0 (kernels/sampled.py)
            t.sampled_accumulator = wp.zeros(t.texel_weight.shape[0], dtype=wp.vec4, device=self.device)
        gather_dim = (t.rows, t.level_texels[0] if t.max_levels else 1)
        # The gradient, then (with `spread`) the same scatter and gather of |r_p| into t.spread.
        for absolute, out in [(0, t.grad)] + ([(1, t.spread_buffer())] if spread else []):
            t.sampled_accumulator.zero_()
            wp.launch(sampled_kernels.scatter_sampled, dim=response3.shape[0], device=self.device,
                      inputs=[response3, uvm.material, uvm.uv, lod, *tables, absolute], outputs=[t.sampled_accumulator])
            wp.launch(sampled_kernels.gather_sampled, dim=gather_dim, device=self.device,
                      inputs=[t.sampled_accumulator, t.grad_weight, int(seed), int(step), int(map_id), *tables,
                              self.min_weight],
                      outputs=[out])
        return t.grad

    def texel_sum(self, name, field3: wp.array) -> wp.array:
        """Per level-0 element of map `name` (MapLayout order), on the device: sum_p S_pt a_p of a
        per-pixel vec3 field, S the sampler's weights (the sampled estimator's scatter and gather,
        kernels/sampled.py, whichever estimator runs), scaled by the gather's 1 / W_t, which
        cancels in a ratio of two such sums. After the first texture gradient only (it needs W_t)."""
        t = self.maps[name]
        if not t.weight_ready:
            raise RuntimeError("texel_sum needs the texel weights of a first texture gradient")
        uvm = self.uv_map
        tables = [t.level_offset, t.level_width, t.level_height, t.levels, t.channels]
        if getattr(t, "sampled_accumulator", None) is None:
            t.sampled_accumulator = wp.zeros(t.texel_weight.shape[0], dtype=wp.vec4, device=self.device)
        gather_dim = (t.rows, t.level_texels[0] if t.max_levels else 1)
        t.sampled_accumulator.zero_()
        out = wp.zeros_like(t.grad)
        wp.launch(sampled_kernels.scatter_sampled, dim=field3.shape[0], device=self.device,
                  inputs=[field3, uvm.material, uvm.uv, self._lod(name, t), *tables, 0], outputs=[t.sampled_accumulator])
        # seed = step = map_id = 0 in every gather: the same sign zeta_c and 1 / W_t cancel in a ratio
        wp.launch(sampled_kernels.gather_sampled, dim=gather_dim, device=self.device,
                  inputs=[t.sampled_accumulator, t.grad_weight, 0, 0, 0, *tables, self.min_weight], outputs=[out])
        return out

    def texel_ratio(self, name, numerator3: wp.array, denominator3: wp.array, all_channels: bool = False):
        """Per level-0 texel of map `name` (MapLayout order over its channels): the ratio
        sum_p S_pt a_p / sum_p S_pt b_p of two per-pixel vec3 fields (channel 0; texel_sum), and
        sum_p S_pt b_p itself; numpy float64, (0, 0) where no pixel samples the texel; with
        `all_channels`, [n, C] arrays of every channel of the map. After the first texture
        gradient only (it needs W_t)."""
        t = self.maps[name]
        sums = [out.numpy().reshape(-1, t.channels).astype(np.float64)
                for out in (self.texel_sum(name, numerator3), self.texel_sum(name, denominator3))]
        numerator, denominator = sums if all_channels else (sums[0][:, 0], sums[1][:, 0])
        texel_weight = np.maximum(t.grad_weight.numpy().astype(np.float64), self.min_weight)
        if all_channels:
            texel_weight = texel_weight[:, None]
        sampled = denominator != 0
        ratio = np.where(sampled, numerator / np.where(sampled, denominator, 1.0), 0.0)
        return ratio, np.abs(denominator) * texel_weight
