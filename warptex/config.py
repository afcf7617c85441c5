"""Optimizer settings: `OptimizeConfig` (defaults measured to converge in their step count, see
docs/method.md "Defaults") and the presets: the paper's Table 1 ablations, and `paper`, the
paper's exact settings for the reproduction.

Units of the learning rates (all with Adam, so a rate is roughly the largest change per step):
- `texture_lr`: texture value units (maps live in [0, 1], linear) per step.
- `uncertainty_lr`: log-variance units (s = log sigma^2) per step.
- `grid_lr`: fractions of the image's larger side per step. The paper's 1e-4 is its Unity UV
  units; at 1024 px it moves a grid node by at most ~0.1 px per step. Offsets themselves are
  stored in target pixels.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

from .errors import WarptexError

ESTIMATORS = ("sampled", "texel")
"""The finite-difference estimators (warptex/estimator.py; `OptimizeConfig.estimator`)."""
UNCERTAINTY_STARTS = ("auto", "pixel", "view")
"""Where the uncertainty starts (`OptimizeConfig.uncertainty_start`)."""
PRESETS = ("plain", "uncertainty", "deformation", "single_phase", "multiphase", "paper")
PAPER = dict(estimator="texel", align_texture=False, uncertainty_start="view", grid_size=64, texture_lr=1e-3, lr_decay=1.0, uncertainty_lr=3e-3, grid_lr=1e-4, grid_solver="adam", grid_levels=1, refine_grids=False, recentre_cameras=(), reframe_silhouettes="off", grid_outline_blur=0.0,
             inlier_threshold=0.0, inlier_ceiling=0.0,
             color_weights=(0.1, 1.0, 1.0), ycocg=True, colour_correction=False, censor_clipped=False, untrusted_fill=0.0)
"""The paper's Sec. 4.1 settings (with its YCoCg weights and Adam on the grids)."""


@dataclass
class OptimizeConfig:
    """Every setting of `warptex.optimize`. Where a default differs from the paper's (Sec. 4.1;
    `preset("paper")` has them all) the field says why; docs/method.md has the measurements."""

    steps: int = 400
    """Optimization steps (iterations of Algorithm 1)."""
    eps: float = 1e-3
    """Finite-difference perturbation magnitude, in texture units."""
    central: bool = False
    """Central difference (renders T + eps Z and T - eps Z) instead of forward."""
    estimator: str = "sampled"
    """How the perturbation is drawn and its response scattered (warptex/estimator.py):
    "sampled": one random sign per channel shared by every texel of the map, so each pixel's
    response is the derivative with respect to its own sampled texture value, handed to the
    texels with the sampler's weights (kernels/sampled.py); exact for an engine that shades each
    pixel from the texture values it samples there, which is how real-time engines texture.
    "texel": the paper's independent sign per texel, scattered unweighted into the sampler's
    support; unbiased for any engine whose pixels read only that support, but the other taps of
    a pixel stay in its estimate as noise: on the bundled asset's clean targets it ended 35 dB
    below the exact gradient, the sampled estimator within 0.1 dB of it (docs/method.md)."""
    texture_lr: float = 0.1
    """Adam rate of the texture maps at the start (texture units per step, so it does not depend
    on the map's resolution), decayed to texture_lr * lr_decay. The paper's constant 1e-3 barely
    moves a texture in 400 steps; the final rate, not the first, sets the finite-difference noise
    left in the texture (docs/method.md has the sweep)."""
    uncertainty_lr: float = 3e-2
    """Adam rate of the per-pixel log-variance s (log units per step). The paper's 3e-3 moves s by
    at most 1.2 in 400 steps, too little for an outlier to lose its weight."""
    inlier_threshold: float = 3.0
    """How the texture sees the uncertainty: a pixel's weight is min(1, t * m_v / sigma_p^2), with
    m_v its view's median sigma^2 (refreshed every `colour_every` steps) and t this threshold, so
    pixels whose sigma^2 is up to t x the view's typical one weigh alike and outliers lose weight
    as in the paper. 0 = the paper's weights 1 / (2 sigma_p^2), which let the pixels already
    fitted take all the weight (measured in docs/method.md)."""
    inlier_quantile: float = 0.5
    """Which quantile of the view's sigma^2 is m_v in the inlier weights (0.5: the median), and of
    the first squared errors for the uncertainty's start floor. The median breaks down where half
    of a view's pixels are hallucinated: it is then a hallucinated pixel's error, and so is every
    inlier's starting sigma^2. A lower quantile holds longer but trusts fewer pixels.
    `warptex optimize --inlier-quantile Q` sets this and colour_robust_quantile together. Measured
    at 0.25 against 0.5 (multiphase, quick size, CPU, train PSNR, docs/results/session8/): 50% boxes
    +1.3 to +4.3 dB with 12 views, and +6.5 dB with 36 views (bundled asset, 15.18 -> 21.67, plain
    14.74); but 10-30% boxes -0.5 to -2.5 dB, 4 px misalignment -1.1 to +1.3 dB, and clean targets
    -0.6 to +0.8 dB with 12 views (docs/results/quality.md's hallucination table has the benchmark's rows)."""
    inlier_ceiling: float = 1e-3
    """The most a view's inlier level m_v may be, as a squared error ||Phi e||_w^2 of one pixel in
    the loss's units (linear RGB, summed over channels; 1e-3 is about 0.018 per channel, 8/255 in
    sRGB at mid-grey), for the inlier weights, the uncertainty's start floor and the colour fit's
    robust scale alike; 0 = none. The median (or `inlier_quantile`) of a view's errors is its
    inliers' level only while most of the view agrees with the texture: where a third to a half
    of it is hallucinated, or the texture is still far off, the median is an outlier's error, and
    every pixel up to t x it weighs as an inlier. Held at this ceiling, a pixel whose error is
    above it keeps the paper's 1 / sigma^2 share of the weight. Measured against none (multiphase,
    quick size, CPU, train PSNR, bundled / Suzanne; docs/results/session13/): 50% boxes 14.02 ->
    17.00 / 8.56 -> 13.76, 10% boxes 26.40 -> 29.94 / 25.02 -> 25.86, the standard corruption
    28.55 -> 29.60 / 35.01 -> 43.90, elastic 4 px 25.72 -> 25.25 / 46.64 -> 47.16. What it costs:
    Suzanne's clean targets (held-out 83.49 -> 69.32, beyond 8-bit precision; docs/results/quality.md's
    tables); with the colour maps fitted from 20% of the run it also cost exposure casts in a
    third of clean views (Spot 64.50 -> 37.63 dB, a tint of 0.021), which `colour_start` 0.05
    undid (69.22, 0.001). Targets in another range than [0, 1] (HDR) want it scaled by the
    square of their brightness."""
    grid_lr: float = 1e-4
    """Adam rate of the deformation grids (grid_solver = "adam" only), in fractions of the image's
    larger side per step."""
    grid_solver: str = "gauss_newton"
    """"gauss_newton": a damped Gauss-Newton step per node whose size follows the evidence (no rate;
    nodes whose residual a shift does not explain stay put); "adam": the paper's Adam on the FD
    gradient, whose scale-free steps drift on aligned targets (docs/method.md)."""
    grid_levels: int = 4
    """Coarse-to-fine alignment levels (gauss_newton): the grid starts at grid_size / 2^(levels-1)
    nodes per side and doubles, each level with a wider FD baseline and step, so shifts of several
    pixels are within reach; 1 = the final grid only."""
    grid_coarse_blur: float = 3.0
    """At the coarse levels (gauss_newton), the grids align the rendering and the target blurred by
    a Gaussian of this many times the level's FD baseline, both over black, so that the object's
    outline pulls each view toward the target's silhouette (kernels/pyramid.py). Only in the
    alignment phase (multiphase), which starts from the warm-up's texture: joint phases align
    from the flat start, whose albedo the blurred outline read as shifts. Targets without a mask
    or alpha have no outline and keep the sharp images. 0 = sharp images at every level.
    Measured at 3 against 0 (quick size, CPU, multiphase from flat, recentring off, coarse gate
    0.2, train PSNR; docs/results/session9/experiments/): views rendered 4 px off 16.82 -> 32.75
    (bundled), 23.09 -> 38.07 (Spot), 35.39 -> 50.85 (Suzanne); elastic 8 px +2.1 / +3.0 / +1.1
    dB; clean targets equal. The defaults' rows are in docs/results/quality.md's misalignment table."""
    recentre_cameras: tuple[float, ...] = (0.4, 0.7)
    """At these fractions of the steps (the end of the alignment and the middle of the refinement
    with the default phases), each view's mean grid offset moves into its camera's principal
    point and out of the grid. A target that sits a few pixels off its camera (a generative
    view's usual error) is then met by a sharp render of the offset view, where the grid alone
    resampled the target bilinearly, blurring it, by the whole shift. Only views whose grid is
    nearly one shift move (optimize.RECENTRE_MAX_SPREAD). Measured on top of grid_coarse_blur
    (quick size, CPU, multiphase from flat, coarse gate 0.2, train PSNR): views rendered 4 px
    off 32.75 -> 38.10 (bundled), 38.07 -> 41.49 (Spot), 50.85 -> 52.88 (Suzanne). () = off (the
    paper)."""
    reframe_silhouettes: str = "similarity"
    """Before the first step, each view whose target silhouette (mask or alpha) is the rendered
    one moved as a whole gets that move in its camera (warptex/reframe.fit_silhouettes). "shift":
    the principal point takes the centroids' offset (three rounds); "similarity" (default): then
    also a zoom and a roll about the principal point, by Gauss-Newton on the blurred outlines
    with an erosion of the outline as a nuisance parameter, each only where the outline tells it
    from an erosion (a matte eroded by a pixel reads as a zoom on a round outline); "off". The
    texture then fits sharp, aligned renders from the first step, and the grids only refine.
    Views whose mismatch the move does not clearly explain (an elastic warp, another shape) stay.
    Deformation presets only; off in the paper preset."""
    grid_outline_blur: float = 0.5
    """At the finest level (the alignment's last quarter and the refinement; multiphase), the
    grids also compare the rendering and the target over black, blurred by this many pixels, as
    the coarse levels do: the object's outline keeps anchoring each view's warp. Without it the
    texture, fitted to all the views, sits where their warps average, and each view's grid
    aligns it to that, not to the geometry: with 12 views an elastic warp was half recovered.
    Where the targets' mattes share an erosion (background removal's; warptex/matte.py), the
    coarse levels compare outlines cut alike and the finest level keeps the masked comparison,
    so that the eroded edge is not read as a warp (`OptimizeResult.matte_erosions`). Targets
    without a mask (or with one of the whole frame) keep the sharp, masked comparison. Measured
    against session 10 (quick size, CPU, multiphase from flat, train PSNR;
    docs/results/session11/): elastic warps of 2-8 px +0.43 to +1.89 dB (recovery 35-69% ->
    41-77%), clean targets equal, hallucinated boxes and pasted texture -0.10 to +0.81; views
    drawn off their cameras -2.9 to +2.2 (the shifted and turned rows at 49-68 dB); 0.25 px lost
    the gain (bundled elastic 4 px 24.60, 0.5: 25.72, 0: 24.71). 0 = off (the paper)."""
    grid_coarse_min_explained: float = 0.5
    """grid_min_explained at the blurred coarse levels. Blurred, a hallucinated box is a wide
    blob a shift explains a part of. Measured at 0.5 against 0.2 (quick size, CPU, multiphase,
    train PSNR, docs/results/session9/experiments/): Suzanne 30% boxes 16.14 -> 17.15 (17.24
    without the blur), Suzanne standard corruption from the true texture 41.29 -> 42.21 (42.58);
    views rendered 8 px off 35.04 -> 28.90 (bundled), 40.02 -> 38.19 (Spot), which were 14.81 and
    14.43 before the blur."""
    grid_smoothing: float = 0.5
    """Smoothness of the Gauss-Newton grids: the fraction of a full relaxation step of the
    Laplacian term per step, in [0, 1] (scale-free; `smoothness` is the Adam path's lambda_reg)."""
    refine_grids: bool = True
    """Keep refining the grids (finest level, Gauss-Newton) during the appearance refinement. The
    paper fixes them there so that texture and grids do not fight; with the evidence-gated
    Gauss-Newton step they do not, and the grids keep improving as the texture sharpens (measured
    in docs/method.md). Off = the paper's schedule."""
    align_texture: bool = True
    """Keep updating the texture during the alignment phase (the uncertainty stays fixed). The
    paper fixes it there; with the evidence-gated grids the two do not fight (misalignment of 2-8
    px: within 0.15 dB either way on the bundled asset), and the texture does not lose a tenth of
    its steps (clean targets: +2.6 dB train, +1.7 dB held-out; docs/method.md)."""
    grid_uncertainty: bool = False
    """Weight the Gauss-Newton grid fit by the uncertainty maps. Off by default: during warm-up the
    uncertainty learns to forgive exactly the misaligned edges the grids need to see (measured in
    docs/method.md); hallucinations are kept out of the fit by `grid_min_explained` instead."""
    grid_damping: float = 0.1
    """Levenberg-Marquardt damping of the Gauss-Newton step (fraction of the node Hessian's trace)."""
    grid_min_explained: float = 0.2
    """A node moves only where its best shift explains more than this fraction of the residual
    energy; its step is scaled linearly from 0 at this fraction to 1 where the shift explains all."""
    grid_decay: float = 0.0
    """Fraction of each grid offset given back toward 0 per Gauss-Newton step: offsets that no
    evidence holds (taken early against a texture still wrong, then absorbed by it) fade instead
    of staying. Off by default: measured at 0.01 (quick size, CPU, multiphase, train / held-out
    PSNR), clean targets gain (Spot 64.41 / 59.27 -> 66.32 / 60.04, bundled 78.50 / 69.36 ->
    79.75 / 69.47, Suzanne 72.32 / 73.06 -> 74.79 / 74.97), but real misalignment loses more
    (Spot elastic 4 px 28.91 -> 28.10, rigid 2 px 33.93 -> 32.08; bundled 24.07 -> 23.37 and
    23.49 -> 21.71)."""
    grid_noise_floor: float = 1e-7
    """Residual energy per pixel (sum of the squared channel errors, linear) that counts as noise,
    not evidence of a shift: the explained fraction of the Gauss-Newton gate is taken of the
    node's residual energy plus this floor (an RMS error of 2e-4 per channel, a twentieth of an
    8-bit step). Without it the gate is scale-free: on aligned targets, once the texture nears
    them, the grids chase its last 1e-4 of error and the texture follows them (multiphase, grid
    RMS 0.23-0.25 px, max 2.5-3 px by the end on Spot and Suzanne). With it they stay at exactly
    0 there. Measured (quick size, CPU, multiphase, train / held-out PSNR, docs/method.md):
    clean targets Spot 64.41 / 59.27 -> 79.41 / 62.12 (plain: 79.42 / 62.10), Suzanne 72.32 /
    73.06 -> 97.36 / 82.91, bundled 78.50 / 69.36 -> 84.28 / 69.56. A larger floor costs real
    misalignment on a weakly textured asset: Suzanne elastic 4 px 44.13 (no floor) / 43.68 (1e-9)
    / 43.27 (1e-7) / 42.85 (1e-6) / 42.10 (1e-5); Spot within 0.1 dB at 1e-7 (all measured
    before `grid_gain`). 0 = scale-free."""
    grid_gain: bool = True
    """Fit a per-node gain on the target together with the shift (rendering ~ a * target(q + u)),
    and let the grids move only by what the shift explains beyond it. A texture still wrong on a
    nearly uniform albedo differs from the target by a brightness, and on a shading gradient a
    shift explains much of a brightness difference: without the gain the first step from a flat
    start moved Suzanne's nodes by up to 8 px (`deformation`, `single_phase`; clean targets, quick
    size, CPU: 68.05 / 67.25 and 70.12 / 68.06 train / held-out, grids 0.08 px), with it 96.62 /
    82.97 and 97.36 / 82.91, grids at 0. Real misalignment gained as well (multiphase, rigid 4 px:
    Suzanne 35.07 -> 36.14, Spot 21.67 -> 22.05; docs/method.md). Costs 16 B per pixel while the
    grids are optimized."""
    grid_max_step: float = 1.0
    """Largest move of a node per step at the finest level, target pixels (doubles per coarser level)."""
    grid_size: int | None = None
    """Deformation grid nodes per side; None = one node per 16 pixels of the image's larger side,
    4 to 64 (the paper's 64 at 1024 px: the node spacing, not the count, is what carries over
    between image sizes; 64 nodes on 128 px images fit noise)."""
    smoothness: float = 5.0
    """lambda_reg of the Laplacian smoothness term, on offsets in fractions of the image's larger
    side (the grid_lr units): in pixel units it is smoothness / side^2."""
    grid_delta: float = 0.5
    """Finite-difference step of the grid gradient, in target pixels."""
    use_uncertainty: bool = True
    """Learn per-view uncertainty maps (off = plain squared error)."""
    use_deformation: bool = True
    """Learn per-view deformation grids (off = identity warp)."""
    multiphase: bool = True
    """Warm-up / alignment / refinement schedule (off = everything jointly, one phase)."""
    phase_split: tuple[float, float, float] = (0.3, 0.1, 0.6)
    """Fractions of `steps` for texture warm-up, geometric alignment, appearance refinement (the
    paper gives none; chosen from the sweep in docs/method.md)."""
    maps: tuple[str, ...] = ("base_color", "roughness", "metallic")
    """Which maps are optimized (those a material lacks are skipped), one after another per step."""
    color_weights: tuple[float, float, float] = (1.0, 1.0, 1.0)
    """Weights of ||Phi(e)||_w^2 while a base color map is updated: (w_R, w_G, w_B), or (w_Y, w_Co,
    w_Cg) with ycocg. The paper's YCoCg (0.1, 1, 1) cost 7-14 dB on clean targets (luminance errors
    get a tenth of the weight); view-to-view brightness and colour casts are absorbed by
    `colour_correction` instead."""
    ycocg: bool = False
    """Compare colours in YCoCg while updating base color (the paper: on, with (0.1, 1, 1))."""
    colour_correction: bool = True
    """Per-view linear colour maps of the targets (warptex/colour.py), fitted by robust least
    squares to the render with the views' median map factored out: views that disagree in exposure, white
    balance or hue are corrected toward the majority instead of tinting the texture."""
    censor_clipped: bool = True
    """Compare the target's clipped channels one-sidedly (kernels/colour.censored_error): a channel
    at 0 (or at 1 in targets within [0, 1]) only bounds the true value, and after a view's colour
    map the bound lies along that channel's column of the map. A texture on the right side of it
    is not pulled toward the clipped value. Off in `plain` and `paper`, the references. Measured
    (session 34, docs/method.md): hue casts in a third of the views, which clip 4-9% of the
    bundled asset's cast pixels at 0, cost it 0.22 dB instead of 0.53 (quick size, three draws)
    and 0.24 instead of 0.40 at 24 x 512^2; elsewhere within 0.02 dB."""
    colour_clipped_share: float | None = 0.01
    """Leave a view's pixels with a clipped channel out of its colour map's refits
    (kernels/colour.colour_moments) where they are more than this share of the view's pixels (by
    mask and coverage); 0: in every view that has any; None: never (session 38's fit). A clipped
    channel only bounds the true value: a fit that takes it at face value moves a cast view's
    map off the cast's inverse (the vase's hue casts clip a channel of 22-74% of their views'
    pixels at 12 x 128^2, and their maps ended up to 1.0 off at the largest entry) and, over a
    longer run, the other views' maps and the texture with it (at 800 steps and 24 x 512^2 the
    vase drifted to 29.0 dB with a tint, 39.3 with the gate). The gate keeps the fit of the views
    whose few clipped pixels are the asset's own black texels: at most 0.75% of any view of the
    five bench assets without a cast (Spot's eroded-matte targets; 0.19% under the standard
    corruption). Session 40, docs/results/quality.md."""
    colour_start: float = 0.05
    """Fraction of `steps` after which the colour maps are fitted (the texture must carry the
    views' consensus first). With the inliers' ceiling every pixel of a cast view is an outlier
    until its map is fitted, and its sigmas then follow the corrected errors down at most
    `uncertainty_lr` per step: fitted at 20% of the run, exposure casts on clean targets ended
    at 37.63 dB on Spot (tint 0.021); at 5%, 69.22 (tint 0.001), and on the standard corruption
    Spot's exposure casts cost 0.69 dB instead of 3.79; Suzanne's white balance casts lost 2.3
    dB there (quick size, CPU; docs/results/quality.md "Per-view colour casts", docs/results/session14/)."""
    colour_init: str = "overlap"
    """Where the per-view colour maps start: "overlap" (the default since session 23): from the
    targets alone, each view's per-channel gain to the views' median colour in the texture cells
    several views see (warptex/colour_overlap.py), so a cast view does not pull the texture toward
    its cast before the maps are first fitted; or "identity" (sessions 6-22's default). With
    `colour_prior` the overlap start gains where the identity's refits took up the texture's error
    (quick size, three draws of the standard corruption: Suzanne 44.09 -> 45.89 dB; its elastic
    8 px warp 40.68 -> 45.21; Spot's hue casts cost 0.06 dB instead of 0.73) and loses at most
    0.36 dB against it elsewhere but on Spot's 10% boxes (-0.30 over four draws of them); paper
    size (one H200, one draw): bundled -0.01, Spot +0.25, Suzanne +0.27 (docs/results/quality.md's issue-10
    section, "Session 23"; docs/results/session22/, docs/results/session23/). Those figures are of
    code that applied the start only from the first refit (colour_start); since session 33 it is in
    force from the first step: exposure casts in a third of the views cost Suzanne 0.04 dB instead
    of 1.00 (quick size, three draws), the standard corruption moves -0.05 to +0.01 dB."""
    colour_prior: float = 0.05
    """With colour_init "overlap": the pull of each view's map toward its start, per unit of pixel
    weight (as colour_shrinkage), at the first refit, falling linearly to 0 at `colour_prior_end`
    of the run. While the texture is still far off, a refit takes up part of the texture's
    remaining error in a view (uncast views' maps 0.07-0.09 off the identity mid-run, session 21);
    the start from the overlap already holds the casts, so the maps can wait for the texture.
    Quick size, three draws of the standard corruption, mean train PSNR against the overlap start
    without it: Suzanne unshifted 44.22 -> 45.89 dB, Spot's exposure casts 30.91 -> 32.59, hue
    31.02 -> 31.71 (docs/results/quality.md "Per-view colour casts", docs/results/session22/). Not used from the
    identity start (`colour_init` "identity"), where it would hold a cast view at the identity (what
    colour_start 0.05 avoids)."""
    colour_init_max_chroma: float = 2.0
    """With colour_init "overlap": a view whose start gains lie more than this factor apart (its
    largest over its smallest) starts from their geometric mean alone (colour_overlap.overlap_gains);
    inf: every view keeps its three gains (sessions 23-35). A white balance is a diagonal map, but
    not one that far apart (the benchmark's: gains 0.75-1.25, at most 1.67 apart); a hue cast of
    saturated colours gives such gains. The vase's reds, rotated 20-40 degrees and clipped at 0,
    gave per-channel median ratios as far apart as (1.0, 2.8, 0.35): a diagonal that fits the view
    badly and that the refits are then pulled toward (colour_prior). From the grey gain the refits
    find the rotation. Measured (session 36, three draws, a third of the views cast, mean train
    PSNR): the vase's hue casts cost 0.58 dB instead of 1.10 and its mixed casts 0.26 instead of
    0.76 at the quick size (2-core CPU), 1.63 instead of 1.70 and 0.58 instead of 0.59 at
    24 x 512^2 (one H100); the torus, whose hue-cast view 10 it also catches, moves by +0.01 to
    +0.09 dB; the bundled asset's, Spot's and Suzanne's casts at most 0.02 (bit for bit at the
    quick size), and no uncast run of the benchmark triggers it (docs/results/quality.md "Session 36")."""
    colour_prior_end: float = 0.25
    """Fraction of `steps` at which `colour_prior` has fallen to 0 (chosen on Spot and Suzanne
    against 0.5 and 1.0; held all run, the maps cannot take a hue cast's cross terms)."""
    colour_every: int = 10
    """Refit the colour maps every this many steps."""
    colour_shrinkage: float = 1e-6
    """Pull of each view's map toward the identity, on its gains (and offsets), per unit of pixel
    weight. Each refit fits the whole map again, so the pull is a prior, not a brake: strong
    enough to hold the gains a grey asset does not determine, weak enough not to bias a cast
    (the fit's bias is about pull / mean t^2 of the cast). Until session 7 each refit was an
    increment on the last, pulled at 1e-3: a map fitted while the texture was wrong stayed, and
    Suzanne's clean targets ended 1.1 dB short of plain held-out (docs/method.md)."""
    colour_cross_shrinkage: float = 1e-5
    """Pull of the cross terms a_rk (k != r) toward 0: a hue cast needs them, but on a nearly grey
    asset they are fitted from noise and hallucinated colours (see colour_min_cross_gain)."""
    colour_min_cross_gain: float = 0.2
    """A view's map has cross terms only where the full 3 x 3 leaves at most (1 - this) of the
    residual energy the diagonal map (per-channel gains) leaves; else it is diagonal."""
    colour_min_hue_gain: float = 0.05
    """Between the diagonal and the full map: a view's map is R D (its gains, then a rotation
    about the grey axis; colour.solve_hue_transforms) where that leaves at most (1 - this) of the
    diagonal map's residual energy; negative = never (linear maps only; colour_offset keeps the
    diagonal and full maps). A hue cast is a rotation about the grey axis; on an asset whose
    colours lie near one line the full map's extra terms are not determined (the refits kept
    Suzanne's cast views diagonal, and a lower bar for the full map let the boxes bend it), the
    rotation is. Measured at 0.05 (session 35, multiphase, three draws): hue casts in a third of
    the views cost Suzanne -0.10 dB instead of 0.73 against its uncast run at the quick size
    (2-core CPU) and 0.08 instead of 0.96 at 24 x 512^2 (one H200), Spot 0.06 instead of 0.43
    and 0.09 instead of 0.19; the bundled asset's casts, which its full maps already undid, and
    the uncast runs move by at most 0.02 dB (docs/results/quality.md "Session 35")."""
    colour_robust_scale: float = 9.0
    """The colour fit weighs pixel p by 1 / (1 + r_p^2 / c_v^2), r_p its RGB residual, c_v^2 this
    factor times the view's median r^2: pixels a few times the typical error (hallucinated boxes,
    misregistered edges) lose their pull on the view's map."""
    colour_robust_quantile: float = 0.5
    """Which quantile of the view's r^2 sets c_v^2 (0.5: the median); see inlier_quantile."""
    colour_offset: bool = False
    """Affine colour maps t' = A t + c instead of linear ones (c = 0). Exposure, white balance and
    hue casts are linear in linear RGB. On a misaligned view the misregistered pixels dilute the
    regression: an affine fit puts the view's mean in c and flattens all its contrast, and each
    refit compounds it; a linear fit must carry the mean through A, which keeps the contrast
    along the mean colour (tests/test_alignment_colour.py). Measured with linear maps at
    colour_shrinkage 1e-3 against affine ones at 0.05 (multiphase, quick size, CPU, train PSNR,
    docs/method.md): casts in a third of the views, hue / exposure: bundled 39.83 / 41.81 ->
    50.96 / 65.80, Spot 51.76 / 50.36 -> 54.97 / 54.45, Suzanne 62.10 / 45.75 -> 65.03 / 64.63;
    rigid 4 px shifts bundled 16.79 -> 16.83, Spot 22.05 -> 23.13, Suzanne 36.14 -> 37.51, rigid
    8 px bundled 14.99 -> 14.67; elastic 4 px 24.27 -> 24.26, 30% boxes 19.18 -> 19.27, the
    standard corruption 28.61 -> 28.62 (bundled). Affine maps at 1e-3 collapse under rigid shifts
    (bundled 4 px: 13.78)."""
    eps_stab: float = 1e-6
    """Stabilizer of 1 / (2 sigma^2 + eps_stab)."""
    uncertainty_init: float | None = None
    """Initial log-variance; None = from the first render (`uncertainty_start`)."""
    uncertainty_floor: float = 1.0
    """With uncertainty_start "pixel": the share of the view's median squared error (its
    `inlier_quantile`) every pixel's starting sigma^2 gets on top of its own: pixels up to about
    3 + 2 x this floor times the median error start at full weight. Measured on the bundled
    asset (multiphase, standard corruption, train PSNR, flat start / true-texture start / 10%
    boxes): floor 1: 28.36 / 30.56 / 26.04; 4: 28.14 / 30.48 / 25.83; 16: 27.52 / 30.43 / 25.03;
    the view's mean instead ("view"): 28.92 / 27.46 / 26.33."""
    uncertainty_start: str = "auto"
    """"pixel": sigma_p^2 = the pixel's own first squared error plus `uncertainty_floor` x its
    view's median, so targets that disagree with a good start by far more than the rest of their view (hallucinated
    regions) carry little weight from the first step instead of after the ~100 steps the
    uncertainty needs to learn it; "view": the view's mean squared error for every pixel; "auto"
    (default): "view" where every optimized map starts flat (one value on every texel: `--init
    flat`, a placeholder), "pixel" otherwise. A flat start says nothing about which pixels to
    trust: a pixel's first error there is how near the flat colour it is, so "pixel" trusted
    hallucinations nearer the start's grey than the object (a dark asset's light boxes) from the
    first step on (session 15, quick size, Suzanne, standard corruption drawn with seed 2: 32.57
    dB with "pixel", 45.14 with "view"; docs/method.md)."""
    views_per_step: int | None = None
    """Views rendered per step (a random subset); None = all views every step, as the paper."""
    lr_decay: float = 0.02
    """Final fraction of the texture rate (cosine decay; 1.0 = constant, as the paper): 2e-3 at the
    end, which averages out most of the finite-difference noise a constant rate leaves in the
    texture. Until session 32 it was 0.002 (2e-4 at the end); 0.02 ends +0.00 to +0.27 dB higher
    on every draw measured at 24 x 512^2 (five assets, three draws) and 36 x 1024^2 (five
    assets, draw 0, and two more draws), one H100, standard corruption, and within -0.28 to +0.20
    dB of it at the quick size (three draws, 2-core CPU); clean targets stay beyond 8-bit
    precision (docs/method.md, "Session 32"). 0.01 fell between the two on every GPU draw."""
    texture_gradient_blur: float = 0.0
    """Coarse-to-fine texture steps: each map's texel gradient is blurred in texture space by a
    Gaussian of this many texels (over the seen texels only, kernels/smoothing.py) at the first
    step, the width falling linearly to 0 at `texture_gradient_blur_until` of the steps; 0 = off
    (the default). Measured at the quick size (a 256^2 map, 12 x 128^2 views, 2-core CPU,
    session 18, docs/results/session18/experiments/): 4 texels to 50% lifted the standard
    corruption's mean train PSNR over three draws from 30.48 / 31.69 / 44.09 dB to 30.63 / 32.26
    / 47.56 (bundled / Spot / Suzanne), and moved clean targets by -11.5 to +2.7 dB (at 89-96 dB);
    where more views see each texel (24 x 512^2, where the defaults are already the best rate of
    the sweep) one draw was run (Spot: 42.48 -> 42.67 dB), so it is not yet a default. Session 25
    (the same size and CPU, session 23's defaults otherwise, six draws; three on the vase): 29.89 /
    30.78 / 44.05 / 34.67 / 34.12 -> 30.19 / 31.80 / 46.41 / 36.72 / 34.55 dB on the bundled asset /
    Spot / Suzanne and two assets never tuned on (a photo-textured torus and vase,
    docs/results/session25/experiments/new_assets.py), up on 25 of 27 draws. Session 26 (one H200,
    docs/results/session26/gpu/): at the paper's size +0.21 to +0.36 dB on five of six draws (Spot's
    other -0.02); at the medium size up on all nine draws of three assets, the defaults with it
    within 0.25 dB of the best rate of a sweep that uses it on all five assets; no measurable cost
    in the timed workload (5.35 -> 5.34 s). Not the default: at the quick size the slow rates gain
    more from it (the defaults end 0.77-5.67 dB below the sweep's best), the presets whose grids
    move from the first step drift with it on clean targets (Suzanne's `deformation` 88.13 ->
    57.93 dB), and Suzanne's back-projected start fell 43.44 -> 30.96 with the per-pixel
    uncertainty start (docs/results/quality.md, "Session 26")."""
    texture_gradient_blur_until: float = 0.5
    """Fraction of `steps` at which the texture gradient's blur has fallen to 0."""
    texture_step_agreement: float = 0.0
    """Agreement-scaled texture steps: each texel's Adam step is scaled by a^k, a = |sum_p c_p| /
    sum_p |c_p| the agreement of the pixels that see it (c_p a pixel's share of the texel's
    gradient; 1 where they all pull one way, near 0 where they pull against each other), k this
    power at the first step, falling linearly to 0 at `texture_step_agreement_until` of the steps;
    0 = off. Where views disagree about a texel (a hallucinated box against a clean view, a warped
    edge) the texel waits while the uncertainty and the grids learn which view to trust, instead
    of taking the mean of the disagreement in the first steps; consistent texels move at the full
    rate. The sampled estimator only (the texel estimator's responses mix a pixel's taps).
    Measured at the quick size (12 x 128^2 views, a 256^2 map, 2-core CPU, session 19, k = 2 to
    half the run, docs/method.md): the standard corruption's mean train PSNR over three draws
    30.48 / 31.69 / 44.09 -> 30.75 / 32.17 / 47.01 dB (bundled / Spot / Suzanne), clean targets
    -1.7 to +0.6 dB (at 89-101 dB); at 24 x 512^2 (one draw) Spot 42.48 -> 41.94, Suzanne
    54.70 -> 54.38, so it is not a default."""
    texture_step_agreement_until: float = 0.5
    """Fraction of `steps` at which the agreement's power has fallen to 0. At 0.3, the end of the
    warm-up phase (k = 2; session 24, docs/results/session24/experiments/results.txt): the quick
    size's standard corruption over six draws +0.28 / +0.27 / +0.35 dB (bundled / Spot / Suzanne,
    17 of the 18 draws up), and at 24 x 512^2 (one draw, CPU) Spot -0.59, Suzanne -0.09."""
    untrusted_fill: float = 0.25
    """At the end of the run (and at `untrusted_at`), seen texels whose trust is below this are
    filled from the trusted texels around them (warptex/untrusted.py); 0 = off (the paper). A
    texel's trust is the sampler-weighted mean, over the pixels that sample it, of the inlier
    weight the texture sees, or the same weight of the pixel's error now against its view's, or 1
    where that error is within `untrusted_level`, whichever trusts the pixel most: near 0 where the
    views of a texel are outliers the texture still disagrees with, a hallucinated patch that the
    texel has followed part of the way before the uncertainty down-weighted it. With the
    uncertainty and the inlier weights (inlier_threshold > 0) only, so `plain` and `deformation`
    never fill. The default since session 31, measured at 0.25 with its three conditions below
    (docs/results/quality.md, "Session 28" to "Session 31"): the standard corruption's mean train
    PSNR over three draws at the quick size (12 x 128^2, a 256^2 map) +0.07 to +1.78 dB on five
    assets; at 24 x 512^2 -0.02 to +0.25 dB (one H200; no draw below -0.09) and at 36 x 1024^2
    -0.01 to +0.66 (two draws, four assets); half of each view hallucinated (boxes or pasted
    texture, 12 or 36 views) +0.00 to +2.79 dB; clean targets bit for bit the same at the quick
    size. The defaults stay within 0.06 dB of the best of the rate sweep at 24 x 512^2 with it in
    every fit (one H100).
    It costs 0.1-0.2 s a run at 36 x 1024^2 and 1.4 GiB of peak memory there (speed suite, one
    H100: 5.99 -> 6.18 s, 8.76 -> 10.20 GiB); 9.77 GiB since session 32 releases its fresh render
    early (one H200), 9.35 since session 33 makes its two trust fields one at a time (one H100).
    Without its conditions (session 28) it took detail
    the texture had not yet fitted for outliers where the texture had not converged (the speed
    suite's slow rates: 29.63 -> 24.08 dB, 19% of the map filled); with them that workload keeps
    29.63 dB. At 0.35 (session 35, quick size only) half of each of 12 views hallucinated gains
    +0.01 to +2.70 dB and the standard corruption moves by -0.08 to +1.17; at 0.5 the latter
    loses 1.0-2.7 dB on three of five assets; at 24 x 512^2 0.35 costs it 0.42-0.75 dB on three
    (one H200; docs/results/quality.md "Session 35")."""
    uncertainty_spread: int = 0
    """Distrust spread in image space: after each step until `uncertainty_spread_until` of the
    run, each view's log-variance s is raised to its own mean over the covered pixels of a K x K
    window, s <- max(s, mean), K this (odd; 0 = off; kernels/spread.py). A hallucinated box whose
    pixels sample texels other views see is flagged by the uncertainty, but its pixels over texels
    that one clean and one boxed view share are not: the texture followed the box before the
    uncertainty learned it, and there the clean pixel looks like the outlier (session 31,
    docs/results/session31/experiments/torus_split.py: on the torus at 12 x 128^2, 7% of the
    pixels carried 53% of the defaults' error). The mean hands the flagged part's distrust to the
    rest of the box. K = 3 at the quick size (12 x 128^2, the standard corruption, three draws):
    +0.05 / +1.61 / +2.79 / +4.52 / +1.28 dB (bundled / Spot / Suzanne / torus / vase; 14 of 15
    draws up), clean targets beyond 8-bit precision; but with half of each view in boxes it cost
    4 of the 5 assets 0.6-1.0 dB. Opt-in: not measured at the medium and paper sizes either,
    where a box is 4-8 times as many pixels across (docs/results/quality.md "Session 31")."""
    uncertainty_spread_until: float = 0.5
    """With `uncertainty_spread`: the fraction of the run after which s is left alone (K = 9 kept
    to the end cost the quick size's torus 1.7 dB and Suzanne 4.7 on draw 0; session 31)."""
    untrusted_agreement: float = 1.0
    """With `untrusted_fill`: only texels whose pixels' errors agree less than this are filled,
    the agreement sum_c |sum_p S e_pc| / sum_c sum_p S |e_pc| (near 1 where every pixel that sees
    the texel says it is off the same way: detail the texture has not fitted yet, not an outlier
    against the other views); 1 = no such condition."""
    untrusted_pull: float = 0.3
    """With `untrusted_fill`: only texels whose texture gradient has settled are filled, those whose
    Adam pull |m_hat| / sqrt(v_hat) (adam.Adam.pull, the largest of the texel's channels) is below
    this. The pull is near 1 where the pixels still move the texel one way as hard as they ever
    did: detail the texture is still fitting, not a hallucination it has followed and stopped at.
    inf = no such condition. At 0.3 the speed workload (the paper's slow rates, a degraded start;
    one H200) ends at 29.62 dB with the fill (29.63 without; 24.08 with no bound), and the quick
    size keeps the fill's gain (session 29)."""
    untrusted_at: float = 0.75
    """With `untrusted_fill`: the fill runs at this fraction of the run too, not only after the
    last step (1 = only then). The texels that first fill takes are held where it put them (their
    steps zeroed) while the rest of the run refits the trusted texels that share pixels with them;
    the fill after the last step takes what has become untrusted since and refills the held
    texels from their refitted neighbours."""
    untrusted_open: int = 1
    """With `untrusted_fill`: only the compact patches of the untrusted texels are filled, the
    mask opened by a 3 x 3 square this many times (untrusted.untrusted_patches; 0 = every
    untrusted texel). Lines one or two texels wide are mostly edges that the residual
    misalignment keeps in dispute; filled, they smear."""
    untrusted_level: float = 1e-4
    """Squared error ||e_p||^2 (the loss's units, as inlier_ceiling) at or below which a pixel counts
    as trusted for `untrusted_fill` whatever its sigma: where the texture agrees with a pixel, it
    is no hallucination. On clean targets every error is far below it and nothing is filled. The
    sigmas alone do not say so: they follow a falling error at most `uncertainty_lr` per step, and
    after 120 steps on clean targets some still sat 12 x above their view's median (a test scene's
    clean run 59.98 -> 35.93 dB with a guard on sigma^2 instead of the error)."""
    adam_betas: tuple[float, float] = (0.9, 0.999)
    """Adam's beta1, beta2 (every optimized quantity)."""
    adam_eps: float = 1e-8
    """Adam's epsilon."""
    seed: int = 0
    """Seed of the perturbations and the view sampling: same seed, same result."""
    log_every: int = 1
    """Record the loss in the history every this many steps."""

    def __post_init__(self):
        if self.steps < 1:
            raise WarptexError(f"steps must be >= 1, got {self.steps}")
        if self.uncertainty_spread < 0 or (self.uncertainty_spread and self.uncertainty_spread % 2 == 0):
            raise WarptexError(f"uncertainty_spread must be 0 (off) or an odd window side in pixels, got {self.uncertainty_spread}")
        for name in ("inlier_quantile", "colour_robust_quantile"):
            if not 0.0 < getattr(self, name) < 1.0:
                raise WarptexError(f"{name} must be between 0 and 1 (exclusive), got {getattr(self, name)}")
        if not self.eps > 0:
            raise WarptexError(f"eps must be > 0, got {self.eps}")
        if not 0.0 <= self.inlier_ceiling < float("inf"):
            raise WarptexError(f"inlier_ceiling must be >= 0 (0: none), got {self.inlier_ceiling}")
        if self.grid_size is not None and self.grid_size < 2:
            raise WarptexError(f"grid_size must be >= 2, got {self.grid_size}")
        if self.estimator not in ESTIMATORS:
            raise WarptexError(f"estimator must be one of {', '.join(ESTIMATORS)}, got {self.estimator!r}")
        if self.uncertainty_start not in UNCERTAINTY_STARTS:
            raise WarptexError(f"uncertainty_start must be one of {', '.join(UNCERTAINTY_STARTS)}, "
                               f"got {self.uncertainty_start!r}")
        if not 0.0 < self.lr_decay <= 1.0:
            raise WarptexError(f"lr_decay must be above 0 and at most 1 (1 = a constant rate), got {self.lr_decay}")
        if self.grid_solver not in ("gauss_newton", "adam"):
            raise WarptexError(f"grid_solver must be 'gauss_newton' or 'adam', got {self.grid_solver!r}")
        if self.grid_levels < 1:
            raise WarptexError(f"grid_levels must be >= 1, got {self.grid_levels}")
        if self.reframe_silhouettes not in ("shift", "similarity", "off"):
            raise WarptexError(f"reframe_silhouettes must be shift, similarity or off, got {self.reframe_silhouettes!r}")
        if any(not 0.0 < f < 1.0 for f in self.recentre_cameras):
            raise WarptexError(f"recentre_cameras must be fractions of the steps in (0, 1), got {self.recentre_cameras}")
        if not 0.0 <= self.grid_coarse_min_explained < 1.0:
            raise WarptexError(f"grid_coarse_min_explained must be in [0, 1), got {self.grid_coarse_min_explained}")
        if not self.grid_outline_blur >= 0:
            raise WarptexError(f"grid_outline_blur must be >= 0, got {self.grid_outline_blur}")
        if not self.grid_coarse_blur >= 0:
            raise WarptexError(f"grid_coarse_blur must be >= 0, got {self.grid_coarse_blur}")
        if len(self.phase_split) != 3 or min(self.phase_split) < 0 or sum(self.phase_split) <= 0:
            raise WarptexError(f"phase_split must be three non-negative fractions, got {self.phase_split}")
        if self.colour_init not in ("identity", "overlap"):
            raise WarptexError(f"colour_init must be 'identity' or 'overlap', got {self.colour_init!r}")
        if not self.colour_init_max_chroma > 1:
            raise WarptexError(f"colour_init_max_chroma must be > 1 (inf: off), got {self.colour_init_max_chroma}")
        if not self.colour_prior >= 0:
            raise WarptexError(f"colour_prior must be >= 0 (0: off), got {self.colour_prior}")
        if not 0.0 < self.colour_prior_end <= 1.0:
            raise WarptexError(f"colour_prior_end must be in (0, 1], got {self.colour_prior_end}")
        if not self.texture_gradient_blur >= 0:
            raise WarptexError(f"texture_gradient_blur must be >= 0 texels (0: off), got {self.texture_gradient_blur}")
        if not 0.0 < self.texture_gradient_blur_until <= 1.0:
            raise WarptexError(f"texture_gradient_blur_until must be in (0, 1], got {self.texture_gradient_blur_until}")
        if not self.texture_step_agreement >= 0:
            raise WarptexError(f"texture_step_agreement must be >= 0 (0: off), got {self.texture_step_agreement}")
        if not 0.0 < self.texture_step_agreement_until <= 1.0:
            raise WarptexError("texture_step_agreement_until must be in (0, 1], got "
                               f"{self.texture_step_agreement_until}")
        if not self.untrusted_pull > 0:
            raise WarptexError(f"untrusted_pull must be > 0 (inf: no bound), got {self.untrusted_pull}")
        if self.untrusted_open < 0:
            raise WarptexError(f"untrusted_open must be >= 0 texels (0: no opening), got {self.untrusted_open}")
        if not 0.0 < self.untrusted_at <= 1.0:
            raise WarptexError(f"untrusted_at must be in (0, 1] (1: after the last step only), got {self.untrusted_at}")

    def grid_nodes(self, height: int, width: int) -> int:
        """The grid size used for images of this size (`grid_size`, or its automatic value)."""
        if self.grid_size is not None:
            return int(self.grid_size)
        return int(min(64, max(4, round(max(height, width) / 16))))

    def phases(self) -> list["Phase"]:
        """The schedule: consecutive phases covering steps [0, steps)."""
        if not (self.multiphase and self.use_deformation):
            name = "joint" if self.use_deformation else "texture"
            return [Phase(name, 0, self.steps, True, self.use_uncertainty, self.use_deformation)]
        total = sum(self.phase_split)
        warm = round(self.steps * self.phase_split[0] / total)
        align = round(self.steps * self.phase_split[1] / total)
        bounds = [0, warm, min(warm + align, self.steps), self.steps]
        spec = [("warm-up", True, self.use_uncertainty, False),
                ("alignment", self.align_texture, False, True),
                ("refinement", True, self.use_uncertainty, self.refine_grids and self.grid_solver == "gauss_newton")]
        return [Phase(n, a, b, t, u, g) for (n, t, u, g), a, b in zip(spec, bounds[:-1], bounds[1:]) if b > a]


@dataclass(frozen=True)
class Phase:
    """One phase of the schedule: which of textures T, uncertainty U and grids G it updates."""

    name: str
    start: int
    stop: int
    texture: bool
    uncertainty: bool
    grid: bool


def inlier_quantiles(quantile: float) -> dict:
    """Overrides that set the inliers' level of both robust fits (the uncertainty's weights and
    start floor, and the colour maps' robust scale) to one quantile (`--inlier-quantile`)."""
    return {"inlier_quantile": quantile, "colour_robust_quantile": quantile}


def preset(name: str, **overrides) -> OptimizeConfig:
    """The paper's Table 1 ablations as configs; keyword overrides apply on top.

    plain        Deliot et al.: finite differences with a per-pixel L2 loss in RGB, no U, no G.
    uncertainty  U only.       deformation  G only, jointly with T.
    single_phase U and G, everything jointly.   multiphase  U and G, three phases (default).
    paper        multiphase with every setting of the paper's Sec. 4.1 (rates, YCoCg weights, Adam
                 on the grids, no colour correction): the reproduction.
    """
    base = {
        "plain": dict(use_uncertainty=False, use_deformation=False, multiphase=False, colour_correction=False,
                      censor_clipped=False),
        "uncertainty": dict(use_uncertainty=True, use_deformation=False, multiphase=False),
        "deformation": dict(use_uncertainty=False, use_deformation=True, multiphase=False),
        "single_phase": dict(use_uncertainty=True, use_deformation=True, multiphase=False),
        "multiphase": dict(use_uncertainty=True, use_deformation=True, multiphase=True),
        "paper": dict(use_uncertainty=True, use_deformation=True, multiphase=True, **PAPER),
    }
    if name not in base:
        raise WarptexError(f"unknown preset {name!r}; choose one of {', '.join(PRESETS)}")
    valid = {f.name for f in fields(OptimizeConfig)}
    unknown = set(overrides) - valid
    if unknown:
        raise WarptexError(f"unknown setting(s) {', '.join(sorted(unknown))}")
    return replace(OptimizeConfig(), **{**base[name], **overrides})
