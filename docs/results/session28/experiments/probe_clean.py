"""Clean targets on a tiny scene (4 x 48^2 views): multiphase with and without untrusted_fill after
STEPS steps, the texels filled and the train PSNR. usage: probe_clean.py STEPS..."""
import numpy as np, sys
from warptex.cameras import fibonacci_cameras
from warptex.config import preset
from warptex.engine import Renderer
from warptex.lights import default_light_rig
from warptex.metrics import psnr
from warptex.optimize import optimize
from warptex.procedural import default_scene
from warptex.textures import Textures
renderer = Renderer(default_scene(texture_size=48, stand=False), shader="lambert", device="cpu", lights=default_light_rig("none"))
cams = fibonacci_cameras(*renderer.scene.bounding_sphere(), 4, 48, 48)
truth = Textures.from_scene(renderer.scene)
clean = renderer.render_numpy(cams, truth)
flat = truth.copy(); flat.data["base_color"][:] = 0.5
for steps in map(int, sys.argv[1:]):
    for fill in (0.0, 0.25):
        r = optimize(renderer, cams, clean[..., :3], None, preset("multiphase", steps=steps, maps=("base_color",), untrusted_fill=fill), textures=flat)
        img = renderer.render_numpy(cams, r.textures)[..., :3]
        print(steps, fill, r.untrusted_texels, round(psnr(img, clean[..., :3], clean[..., 3]), 2), flush=True)
