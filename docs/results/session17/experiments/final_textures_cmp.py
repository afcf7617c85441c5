import sys, time, numpy as np
from warptex.procedural import default_scene
from warptex.engine import Renderer
from warptex.cameras import fibonacci_cameras
from warptex.outputs import final_textures
scene = default_scene(texture_size=512)
eng = Renderer(scene, shader="lambert", device="cpu")
cams = fibonacci_cameras([0, 0, 0], 2.5, 8, 128, 128)
tex = eng.textures.copy()
rng = np.random.default_rng(0)
for n in tex.names():
    tex.data[n][:] = rng.random(tex.data[n].shape).astype(np.float32)
t0 = time.perf_counter()
out, cov = final_textures(scene, eng, cams, tex)
print("final_textures", round(time.perf_counter() - t0, 2), "s")
np.savez(sys.argv[1], **{n: out.data[n] for n in out.names()}, **{f"cov{m}": c for m, c in cov.items()})
