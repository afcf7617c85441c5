# Monkeypatch: the finest-level grid steps also compare the images over black (outline anchored), blur FB px.
import os
from warptex.deformation import DeformationGrids
FB = float(os.environ.get("FB", "0.5"))
_gn = DeformationGrids.gauss_newton_step
def gauss_newton_step(self, *a, **k):
    a = list(a)
    if len(a) >= 15 and a[14] == 0 and self.has_silhouette:
        a[14] = FB
    elif k.get("blur_sigma", None) == 0 and self.has_silhouette:
        k["blur_sigma"] = FB
    return _gn(self, *a, **k)
DeformationGrids.gauss_newton_step = gauss_newton_step
