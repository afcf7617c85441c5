"""An experiment (session 33, not in the library): per-view colour maps that may hold a hue
rotation about the grey axis, A = D R(theta), one parameter more than the diagonal map D, for the
views where the full 3 x 3 map does not pass colour.select_transforms' 20% rule (a hue cast on a
low-saturation asset, Suzanne). theta is found by a search over a grid of angles on each view's
moments (the rotated target's moments are exact: X' = H X H^T, Y' = H Y), D by the diagonal
solve at each angle; the rotation is kept where it leaves at most (1 - ROT_GAIN) of the diagonal
map's residual energy. Patched into warptex.colour before cast_oracle.py / quick_std.py runs:
  usage: ROT_GAIN=0.02 python3 hue_rotation.py SCRIPT ARGS...   (SCRIPT run as __main__)"""
import os, runpy, sys
import numpy as np
from warptex import colour

ANGLES = np.deg2rad(np.arange(-45.0, 45.01, 0.5))
GAIN = float(os.environ.get("ROT_GAIN", "0.02"))
_k = np.ones(3) / np.sqrt(3.0)
_K = np.array([[0, -_k[2], _k[1]], [_k[2], 0, -_k[0]], [-_k[1], _k[0], 0]])


def rotations(angles):
    return np.eye(3) + np.sin(angles)[:, None, None] * _K + (1 - np.cos(angles))[:, None, None] * (_K @ _K)


_R = rotations(ANGLES)  # [n,3,3]
original = colour.select_transforms


def select(moments, shrinkage, cross, offset, min_gain, prior=0.0, centre=None):
    chosen = original(moments, shrinkage, cross, offset, min_gain, prior, centre)
    diagonal = colour.solve_transforms(moments, shrinkage, offset, 1e6, prior, centre)
    e_diag = colour.residual_energy(moments, diagonal)
    e_chosen = colour.residual_energy(moments, chosen)
    xx, xy, ii = colour._unpack(moments)
    V = len(moments)
    best_e, best = np.full(V, np.inf), diagonal.copy()
    for R in _R:
        H = np.eye(4); H[:3, :3] = R
        m_rot = colour._pack(H @ xx @ H.T, H @ xy, ii)
        d = colour.solve_transforms(m_rot, shrinkage, offset, 1e6, prior, centre)  # D on the rotated target
        a = d.copy(); a[:, :, :3] = d[:, :, :3] @ R  # A = D R (offset column as fitted)
        e = colour.residual_energy(moments, a)
        better = e < best_e
        best_e[better], best[better] = e[better], a[better]
    use_rot = (e_chosen >= (1.0 - min_gain) * e_diag) & (best_e < (1.0 - GAIN) * e_diag)
    return np.where(use_rot[:, None, None], best, chosen)


colour.select_transforms = select
script = sys.argv[1]
sys.argv = sys.argv[1:]
runpy.run_path(script, run_name="__main__")
