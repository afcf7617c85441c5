"""Per-view deformation grids (paper Sec. 3.4): state, target warping and the grid gradient
(finite differences at screen resolution, averaged down to the grid, plus Laplacian smoothness)."""
from __future__ import annotations

import numpy as np
import warp as wp

from .kernels import deformation as kernels
from .kernels import matte as matte_kernels
from .kernels import pyramid as pyramid_kernels
from .kernels.elementwise import check_finite, multiply, split_rgba


def _axis_weights(size: int, g: int) -> np.ndarray:
    """[size, g] the bilinear weight of each node on each pixel along one axis ('align corners',
    as kernels/deformation.node_weight_1d)."""
    t = np.arange(size) * (g - 1) / max(size - 1, 1) if g > 1 else np.zeros(size)
    n0 = np.clip(np.floor(t).astype(int), 0, g - 1)
    n1 = np.minimum(n0 + 1, g - 1)
    f = t - n0
    w = np.zeros((size, g))
    np.add.at(w, (np.arange(size), n0), 1 - f)
    np.add.at(w, (np.arange(size), n1), f)
    return w


def gaussian_taps(sigma: float) -> np.ndarray:
    """The 2r+1 normalized weights of a Gaussian of `sigma` pixels, r = ceil(3 sigma)."""
    radius = max(int(np.ceil(3.0 * sigma)), 1)
    k = np.arange(-radius, radius + 1, dtype=np.float64)
    w = np.exp(-0.5 * (k / sigma) ** 2)
    return (w / w.sum()).astype(np.float32)


CLIP_HIGH = 1.0 - 1e-4
"""In targets within [0, 1], a channel at or above this is clipped at white (kernels/colour.py
CLIP_LOW is the black end)."""

COARSE_SUPPORT = 1e-3
"""Blurred coverage above which a pixel counts in a coarse level's grid fit (weight 1)."""


class DeformationGrids:
    """V grids of g x g offsets (dx, dy) in target pixels, 'align corners' node placement
    (kernels/deformation.py), all zero at the start (the identity warp)."""

    def __init__(self, targets: np.ndarray, masks: np.ndarray | None, grid_size: int, device):
        """targets: [V,H,W,3] float32 (views of a larger array are fine) or [V,H,W,4] (alpha is a
        mask, uploaded as is and split on the device); masks: [V,H,W] or None (all ones). Masks
        and alpha are clamped to [0, 1] on the device and multiplied. `nonfinite` counts the NaN /
        inf values of the uploaded (target, mask) on the device; the caller reads it with its
        first sync."""
        V, H, W, C = targets.shape
        self.V, self.H, self.W, self.g = V, H, W, int(grid_size)
        self.device = device
        # With a mask (or alpha) the target has an outline to align on at the coarse levels.
        self.has_silhouette = C == 4 or masks is not None
        self._coarse = None  # the blurred target of the current coarse level (coarse_images)
        # The mattes the outline comparison cuts the target and the rendering with
        # (set_outline_mattes); None: the target's mask, the rendering as it is.
        self.outline_mask = None
        self.render_matte = None
        P = V * H * W
        self.nonfinite = wp.zeros(2, dtype=wp.int32, device=device)
        if C == 4:
            rgba = wp.array(np.ascontiguousarray(targets, np.float32).reshape(P, 4), dtype=wp.vec4, device=device)
            self.target = wp.empty(P, dtype=wp.vec3, device=device)
            self.mask = wp.empty(P, dtype=float, device=device)
            wp.launch(split_rgba, dim=P, device=device, inputs=[rgba], outputs=[self.target, self.mask])
            del rgba
        else:
            self.target = wp.array(np.ascontiguousarray(targets, np.float32).reshape(P, 3), dtype=wp.vec3,
                                   device=device)
            self.mask = None
        wp.launch(check_finite, dim=3 * P, device=device, inputs=[self.target.view(float).reshape((3 * P,)), 1.0, -1.0, 0,
                                                                  self.nonfinite])
        if masks is not None:
            given = wp.array(np.ascontiguousarray(masks, np.float32).reshape(P), dtype=float, device=device)
            wp.launch(check_finite, dim=P, device=device, inputs=[given, 0.0, 1.0, 1, self.nonfinite])
        if self.mask is None:
            self.mask = given if masks is not None else wp.full(P, 1.0, dtype=float, device=device)
        else:
            wp.launch(check_finite, dim=P, device=device, inputs=[self.mask, 0.0, 1.0, 1, self.nonfinite])
            if masks is not None:
                wp.launch(multiply, dim=P, device=device, inputs=[self.mask, given], outputs=[self.mask])
        n = V * self.g * self.g
        # Adam sees the vec2 arrays as flat floats (zero-copy views).
        self.offsets = wp.zeros(n, dtype=wp.vec2, device=device)
        self.offsets_flat = self.offsets.view(float).reshape((2 * n,))
        self._gradient = wp.zeros(n, dtype=wp.vec2, device=device)
        self.gradient_flat = self._gradient.view(float).reshape((2 * n,))
        self._node_weight = wp.zeros(n, dtype=float, device=device)
        self._pixel_gradient = None  # [P] vec2, only while the grids are optimized (release_scratch)
        # Gauss-Newton buffers, made at the first step of each grid size: the normal equations
        # summed down each pixel column of a node row's band (kernels/deformation.vec10, 80 B per
        # node row and pixel column, twice) and the smoothness curvature per node.
        self._band_upper = self._band_lower = self._smooth_gradient = None
        self.smoothness_loss = wp.zeros(V, dtype=float, device=device)  # the kernel fills it only with want_loss = 1
        self.warped = wp.zeros(P, dtype=wp.vec3, device=device)
        self.weight = wp.zeros(P, dtype=float, device=device)  # the warped mask, then times coverage
        self.clipped = wp.zeros(P, dtype=wp.uint8, device=device)  # the warped target's clipped channels
        # Targets within [0, 1] are display images, clipped at white too; brighter ones (HDR)
        # have no upper bound to be clipped at.
        self.clip_high = CLIP_HIGH if float(np.max(targets[..., :3], initial=0.0)) <= 1.0 else float(np.finfo(np.float32).max)
        self._no_colour = wp.zeros(12, dtype=float, device=device)
        self.colour = None  # ViewColourTransforms applied after the warp (warptex/colour.py), or None
        self._dirty = True

    def warp(self, coverage: wp.array):
        """(warped target [P] vec3, pixel weight [P] = warped mask * coverage); recomputed only
        after the grids or the colour transforms moved. The colour transforms (when set) apply
        to the warped target, so the grid gradient sees the uncorrected target (a shift does not
        depend on a view's colour cast to first order)."""
        if self._dirty:
            colour = self.colour is not None
            wp.launch(kernels.warp_targets, dim=self.warped.shape[0], device=self.device,
                      inputs=[self.target, self.mask, self.offsets, self.g, self.H, self.W, coverage,
                              self.colour.transforms if colour else self._no_colour, int(colour), self.clip_high],
                      outputs=[self.warped, self.weight, self.clipped])
            self._dirty = False
        return self.warped, self.weight

    def censoring(self) -> tuple:
        """(clipped flags [P], colour maps [V*12], 1 if they apply) of the last `warp`, for the
        texture loss's one-sided error at clipped channels (kernels/colour.censored_error)."""
        colour = self.colour is not None
        return self.clipped, self.colour.transforms if colour else self._no_colour, int(colour)

    def gradient(self, image, log_variance, color_weights, ycocg, use_uncertainty, eps_stab, delta, smoothness):
        """Fills `gradient_flat` with d(loss)/d(offsets): the mean per-pixel FD gradient of each
        node's support plus the Laplacian smoothness gradient."""
        if self._pixel_gradient is None:
            self._pixel_gradient = wp.zeros(self.V * self.H * self.W, dtype=wp.vec2, device=self.device)
        wp.launch(kernels.grid_pixel_gradient, dim=self._pixel_gradient.shape[0], device=self.device,
                  inputs=[image, self.target, self.mask, log_variance, self.offsets, self.g, self.H, self.W,
                          color_weights, int(ycocg), int(use_uncertainty), float(eps_stab), float(delta)],
                  outputs=[self._pixel_gradient])
        wp.launch(kernels.grid_downsample, dim=self._node_weight.shape[0], device=self.device,
                  inputs=[self._pixel_gradient, self.g, self.H, self.W, 1],
                  outputs=[self._gradient, self._node_weight])
        wp.launch(kernels.laplacian_smoothness, dim=self.V * self.g * self.g, device=self.device,
                  inputs=[self.offsets, self.g, float(smoothness), 0], outputs=[self._gradient, self.smoothness_loss])
        self._dirty = True  # the caller's Adam step moves the offsets next

    def coarse_images(self, image, sigma: float):
        """(rendering, target, mask) for a grid step at a coarse level, or at the finest level's
        outline comparison (config.grid_outline_blur): both images blurred by a Gaussian of
        `sigma` pixels over black (kernels/pyramid.py; cut out by the outline mattes where they
        are set), the rendering's .w the pixel weight (1 wherever the blurred object
        reaches), the mask all ones: the blurred outline is the evidence, so pixels outside
        either silhouette count. The blurred target is kept while sigma stays the same (a level,
        or the whole refinement); a sharp grid step frees it. The warped target and the pixel
        weight serve as scratch (the grid step makes them stale, `warp` recomputes them): 600 MB
        less at 36 x 1024^2. The blurred rendering is made for each grid step (the caller drops
        it after it): kept between steps with its scratch they were 32 B a pixel (1.2 GB at 36 x
        1024^2) held through the texture steps and the untrusted fill, where the run peaked. Its
        first blur axis goes into the same stale pair (kernels/pyramid.blur_axis_rgba_split): a
        vec4 scratch had put the run's peak at the grid steps."""
        P = self.V * self.H * self.W
        d = self.device
        c = self._coarse
        if c is None or c["sigma"] != sigma:
            taps = wp.array(gaussian_taps(sigma), dtype=float, device=d)
            r = (taps.shape[0] - 1) // 2
            if c is None:
                c = self._coarse = {"target": wp.empty(P, dtype=wp.vec3, device=d)}
            c.update(sigma=sigma, taps=taps, radius=r)
            matte = self.mask if self.outline_mask is None else self.outline_mask
            wp.launch(pyramid_kernels.blur_axis_rgb, dim=P, device=d,
                      inputs=[self.target, matte, 1, taps, r, self.H, self.W, 0], outputs=[self.warped])
            wp.launch(pyramid_kernels.blur_axis_rgb, dim=P, device=d,
                      inputs=[self.warped, matte, 0, taps, r, self.H, self.W, 1], outputs=[c["target"]])
        blurred = wp.empty(P, dtype=wp.vec4, device=d)
        if self.render_matte is not None:  # cut first; the blur then reads the cut copy
            wp.launch(matte_kernels.cut_rgba, dim=P, device=d, inputs=[image, self.render_matte], outputs=[blurred])
            image = blurred
        # The first axis goes into the warped target and the pixel weight (stale here, as above).
        wp.launch(pyramid_kernels.blur_axis_rgba_split, dim=P, device=d,
                  inputs=[image, c["taps"], c["radius"], self.H, self.W, 0], outputs=[self.warped, self.weight])
        wp.launch(pyramid_kernels.blur_axis_rgba_join, dim=P, device=d,
                  inputs=[self.warped, self.weight, c["taps"], c["radius"], self.H, self.W, 1, COARSE_SUPPORT],
                  outputs=[blurred])
        self.weight.fill_(1.0)
        self._dirty = True
        return blurred, c["target"], self.weight

    def gauss_newton_step(self, image, log_variance, color_weights, ycocg, use_uncertainty, eps_stab, delta,
                          smoothing, damping, min_explained, max_step, decay=0.0, noise_floor=0.0, gain=False,
                          blur_sigma=0.0):
        """One damped Gauss-Newton step of every node (kernels/deformation.grid_gauss_newton_step):
        the per-pixel normal equations of the robust loss, averaged over each node's support like
        the gradient, solved per node. Unlike Adam's step, its size follows the evidence: nodes
        whose residual a shift does not explain (textureless, or a texture still wrong) stay put.
        Three launches: the normal equations reduced down each band of pixel rows as they are
        computed (grid_row_normal_equations), the smoothness curvature, then across each node's
        columns and the step (grid_node_gauss_newton_step).

        blur_sigma > 0 (a coarse level, targets with a silhouette): the normal equations are
        those of the blurred images of `coarse_images`; 0 frees them."""
        n = self.V * self.g * self.g
        target, mask = self.target, self.mask
        if blur_sigma > 0 and self.has_silhouette:
            image, target, mask = self.coarse_images(image, float(blur_sigma))
        else:
            self._coarse = None
        if self._band_upper is None:  # per grid size (resample drops them)
            self._band_upper = wp.empty(self.V * self.g * self.W, dtype=kernels.vec10, device=self.device)
            self._band_lower = wp.empty(self.V * self.g * self.W, dtype=kernels.vec10, device=self.device)
            self._smooth_gradient = wp.zeros(n, dtype=wp.vec2, device=self.device)
        wp.launch(kernels.grid_row_normal_equations, dim=self._band_upper.shape[0], device=self.device,
                  inputs=[image, target, mask, log_variance, self.offsets, self.g, self.H, self.W,
                          color_weights, int(ycocg), int(use_uncertainty), float(eps_stab), float(delta),
                          self.colour.transforms if self.colour is not None else self._no_colour,
                          int(self.colour is not None)],
                  outputs=[self._band_upper, self._band_lower])
        self._smooth_gradient.zero_()
        wp.launch(kernels.laplacian_smoothness, dim=n, device=self.device,
                  inputs=[self.offsets, self.g, 0.5, 0], outputs=[self._smooth_gradient, self.smoothness_loss])
        wp.launch(kernels.grid_node_gauss_newton_step, dim=n, device=self.device,
                  inputs=[self._band_upper, self._band_lower, self.g, self.H, self.W, self._smooth_gradient,
                          float(smoothing), float(damping), float(min_explained), float(max_step), float(decay),
                          float(noise_floor), int(gain)],
                  outputs=[self.offsets])
        self._dirty = True

    def resample(self, grid_size: int) -> None:
        """Carry the offsets to a grid of `grid_size` nodes per side (coarse-to-fine alignment):
        bilinear in the align-corners node placement, so the warp stays the same field."""
        g_new = int(grid_size)
        if g_new == self.g:
            return
        old = self.offsets_numpy()
        t = np.linspace(0.0, self.g - 1, g_new) if self.g > 1 else np.zeros(g_new)
        i0 = np.clip(np.floor(t).astype(int), 0, max(self.g - 2, 0))
        i1 = np.minimum(i0 + 1, self.g - 1)
        f = (t - i0).astype(np.float32)
        rows = old[:, i0] * (1 - f)[None, :, None, None] + old[:, i1] * f[None, :, None, None]
        new = rows[:, :, i0] * (1 - f)[None, None, :, None] + rows[:, :, i1] * f[None, None, :, None]
        self._set_size(g_new, np.ascontiguousarray(new, np.float32))

    def _set_size(self, g: int, offsets: np.ndarray) -> None:
        self.g = g
        n = self.V * g * g
        self.offsets = wp.array(offsets.reshape(n, 2), dtype=wp.vec2, device=self.device)
        self.offsets_flat = self.offsets.view(float).reshape((2 * n,))
        self._gradient = wp.zeros(n, dtype=wp.vec2, device=self.device)
        self.gradient_flat = self._gradient.view(float).reshape((2 * n,))
        self._node_weight = wp.zeros(n, dtype=float, device=self.device)
        self._band_upper = self._band_lower = self._smooth_gradient = None
        self._dirty = True

    def set_outline_mattes(self, target: wp.array | None, rendering: wp.array | None) -> None:
        """The mattes [P] that cut the target and the rendering out over black in the outline
        comparison (coarse_images), where the targets' mattes are off by an erosion
        (warptex/matte.py): a dilated target's ring of background is cut away, and an eroded
        target's cut edge is matched by the rendering cut alike. None: the target's mask, the
        rendering as it is. The loss and the sharp comparison keep the mask."""
        self.outline_mask, self.render_matte = target, rendering
        self._coarse = None

    @property
    def fine_outline(self) -> bool:
        """Whether the finest level may compare over black too (config.grid_outline_blur): not
        where the outlines were cut to match a shared erosion (warptex/matte.py). A matte's
        binary edge moved by a fractional pixel still differs from the rendered one, which the
        finest level read as a warp."""
        return self.outline_mask is None and self.render_matte is None

    def mark_dirty(self) -> None:
        """The colour maps changed: the next `warp` recomputes the warped target."""
        self._dirty = True

    def release_scratch(self) -> None:
        """Free the grid step's buffers once the grids stop moving."""
        self._pixel_gradient = None
        self._band_upper = self._band_lower = self._smooth_gradient = None
        self._coarse = None

    def assign_offsets(self, offsets: np.ndarray) -> None:
        """Set every node's offset from offsets [V,g,g,2] (target pixels)."""
        self.offsets.assign(np.ascontiguousarray(np.asarray(offsets, np.float32).reshape(-1, 2)))
        self._dirty = True

    def offsets_numpy(self) -> np.ndarray:
        """[V,g,g,2] float32 offsets in target pixels."""
        return self.offsets_flat.numpy().reshape(self.V, self.g, self.g, 2).copy()

