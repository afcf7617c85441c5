"""A magenta box on view 0 of a tiny scene (48^2 views): the box region's PSNR with and without
untrusted_fill, and the texels filled. usage: probe_box.py VIEWS STEPS..."""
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
nv = int(sys.argv[1])
cams = fibonacci_cameras(*renderer.scene.bounding_sphere(), nv, 48, 48)
truth = Textures.from_scene(renderer.scene)
clean = renderer.render_numpy(cams, truth)
covered = clean[..., 3] > 0.999
targets = clean[..., :3].copy()
targets[0, 16:30, 16:30] = [0.9, 0.1, 0.6]
box = np.zeros(covered.shape, bool); box[0, 16:30, 16:30] = True
flat = truth.copy(); flat.data["base_color"][:] = 0.5
for steps in map(int, sys.argv[2:]):
    for fill in (0.0, 0.25):
        r = optimize(renderer, cams, targets, None, preset("multiphase", steps=steps, maps=("base_color",), untrusted_fill=fill), textures=flat)
        img = renderer.render_numpy(cams[:1], r.textures)[..., :3]
        print(nv, steps, fill, r.untrusted_texels, round(psnr(img, clean[:1, ..., :3], (box[:1] & covered[:1]).astype(np.float32)), 2), flush=True)
