"""Optimizer settings: `OptimizeConfig` (defaults = the paper's settings) and the ablation presets.

Units of the learning rates (all with Adam, so a rate is roughly the largest change per step):
- `texture_lr`: texture value units (maps live in [0, 1], linear) per step.
- `uncertainty_lr`: log-variance units (s = log sigma^2) per step.
- `grid_lr`: fractions of the image's larger side per step. The paper's 1e-4 is its Unity UV
  units; at 1024 px it moves a grid node by at most ~0.1 px per step. Offsets themselves are
  stored in target pixels.
"""
from __future__ import annotations

from dataclasses import dataclass, fields, replace

from .errors import WarptexError

PRESETS = ("plain", "uncertainty", "deformation", "single_phase", "multiphase")


@dataclass
class OptimizeConfig:
    """Every setting of `warptex.optimize`; the defaults are the paper's (Sec. 4.1)."""

    steps: int = 400
    """Optimization steps (iterations of Algorithm 1)."""
    eps: float = 1e-3
    """Finite-difference perturbation magnitude, in texture units."""
    central: bool = False
    """Central difference (renders T + eps Z and T - eps Z) instead of forward."""
    texture_lr: float = 1e-3
    """Adam rate of the texture maps (texture units per step). Raise to ~1e-2 for a flat start."""
    uncertainty_lr: float = 3e-3
    """Adam rate of the per-pixel log-variance s (log units per step)."""
    grid_lr: float = 1e-4
    """Adam rate of the deformation grids, in fractions of the image's larger side per step."""
    grid_size: int = 64
    """Deformation grid nodes per side."""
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
    color_weights: tuple[float, float, float] = (0.1, 1.0, 1.0)
    """(w_Y, w_Co, w_Cg) of the YCoCg loss used while a base color map is updated."""
    ycocg: bool = True
    """Compare colours in YCoCg while updating base color (RGB with w = 1 for the other maps)."""
    eps_stab: float = 1e-6
    """Stabilizer of 1 / (2 sigma^2 + eps_stab)."""
    uncertainty_init: float | None = None
    """Initial log-variance; None = log of each view's initial mean squared error."""
    views_per_step: int | None = None
    """Views rendered per step (a random subset); None = all views every step, as the paper."""
    lr_decay: float = 1.0
    """Final fraction of the texture rate (cosine decay); 1.0 = constant, as the paper."""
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
        if not self.eps > 0:
            raise WarptexError(f"eps must be > 0, got {self.eps}")
        if self.grid_size < 2:
            raise WarptexError(f"grid_size must be >= 2, got {self.grid_size}")
        if len(self.phase_split) != 3 or min(self.phase_split) < 0 or sum(self.phase_split) <= 0:
            raise WarptexError(f"phase_split must be three non-negative fractions, got {self.phase_split}")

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
                ("alignment", False, False, True),
                ("refinement", True, self.use_uncertainty, False)]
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


def preset(name: str, **overrides) -> OptimizeConfig:
    """The paper's Table 1 ablations as configs; keyword overrides apply on top.

    plain        Deliot et al.: finite differences with a per-pixel L2 loss in RGB, no U, no G.
    uncertainty  U only.       deformation  G only, jointly with T.
    single_phase U and G, everything jointly.   multiphase  U and G, three phases (default).
    """
    base = {
        "plain": dict(use_uncertainty=False, use_deformation=False, multiphase=False, ycocg=False,
                      color_weights=(1.0, 1.0, 1.0)),
        "uncertainty": dict(use_uncertainty=True, use_deformation=False, multiphase=False),
        "deformation": dict(use_uncertainty=False, use_deformation=True, multiphase=False),
        "single_phase": dict(use_uncertainty=True, use_deformation=True, multiphase=False),
        "multiphase": dict(use_uncertainty=True, use_deformation=True, multiphase=True),
    }
    if name not in base:
        raise WarptexError(f"unknown preset {name!r}; choose one of {', '.join(PRESETS)}")
    valid = {f.name for f in fields(OptimizeConfig)}
    unknown = set(overrides) - valid
    if unknown:
        raise WarptexError(f"unknown setting(s) {', '.join(sorted(unknown))}")
    return replace(OptimizeConfig(), **{**base[name], **overrides})
