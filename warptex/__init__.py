"""warptex: robust in-engine texture optimization from inconsistent (AI-generated) targets.

Finite-difference texture gradients through a black-box engine built on NVIDIA Warp, per-view
uncertainty maps and deformation grids, and the multi-phase schedule of the paper.
"""
def _kernels_beside_the_source() -> None:
    """In a source checkout imported from its own folder (`python -m warptex` in the repository,
    which shadows an installed warptex), the kernels are not inside this package: they live in
    the repository's `kernels/`, installed as `warptex.kernels`. Map them here so the checkout
    runs as the installed package does; an install (editable or not) is left alone."""
    import importlib.util
    import os
    import sys

    if importlib.util.find_spec(__name__ + ".kernels") is not None:
        return
    folder = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "kernels")
    init = os.path.join(folder, "__init__.py")
    if not os.path.isfile(init):
        return
    spec = importlib.util.spec_from_file_location(__name__ + ".kernels", init, submodule_search_locations=[folder])
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)


_kernels_beside_the_source()

from .device import quiet_warp as _quiet_warp  # noqa: E402

_quiet_warp()

from .cameras import (  # noqa: E402
    Cameras,
    cameras_from_opencv,
    fibonacci_cameras,
    load_cameras,
    orbit_cameras,
    random_cameras,
    save_cameras,
    to_opencv,
)
from .config import PRESETS, OptimizeConfig, preset  # noqa: E402
from .engine import Renderer, UVMap  # noqa: E402
from .errors import WarptexError  # noqa: E402
from .export import export_glb  # noqa: E402
from .initialization import initial_textures  # noqa: E402
from .lights import Environment, LightRig, default_light_rig, load_environment, studio_environment  # noqa: E402
from .optimize import OptimizeResult, optimize  # noqa: E402
from .procedural import default_scene  # noqa: E402
from .scene import Material, Scene, load_scene  # noqa: E402
from .textures import Textures  # noqa: E402

__version__ = "0.1.0"

__all__ = [
    "Cameras",
    "Environment",
    "LightRig",
    "Material",
    "OptimizeConfig",
    "OptimizeResult",
    "PRESETS",
    "Renderer",
    "Scene",
    "Textures",
    "UVMap",
    "WarptexError",
    "cameras_from_opencv",
    "default_light_rig",
    "default_scene",
    "export_glb",
    "fibonacci_cameras",
    "initial_textures",
    "load_cameras",
    "load_environment",
    "load_scene",
    "optimize",
    "orbit_cameras",
    "preset",
    "random_cameras",
    "save_cameras",
    "studio_environment",
    "to_opencv",
]
