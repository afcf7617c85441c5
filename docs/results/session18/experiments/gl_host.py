"""The OpenGL engine's host path (session 18): time `render` and `uv_map` of the current engine
and of a baseline revision of warptex/engines/opengl/__init__.py, in one process, interleaved, on
the bundled asset (bench.make's default_scene, stand=False), and check that both give the same
numbers bit for bit (frames, uv maps, lods, coverage).

Each timing is the median of REPEATS calls after one warm-up call:
  render         the asset's own maps (nothing to upload)
  render+upload  a changed base colour map (numpy) each call: compare + upload + mipmaps
  render same    the same map again (compared, not uploaded)
  uv_map         the footprint pass, uv-map cache cleared before each call
for the baseline, the current engine (direct read_into) and the current one with
READ_THROUGH_PBO; then the read-back alone of one rendered pass (after glFinish): the baseline's
whole-grid read + transpose, the current per-tile read_into, and the PBO read.
On an NVIDIA machine this is the measurement that decides READ_THROUGH_PBO.
usage: python gl_host.py [BASELINE_REV or FILE (default HEAD)] [REPEATS (default 5)]"""
import importlib.util
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
import warp as wp

wp.config.quiet = True
wp.init()

import warptex.engines.opengl as current  # noqa: E402
from warptex.engines.opengl.context import renderer_info  # noqa: E402
from warptex.procedural import default_scene  # noqa: E402
from warptex.cameras import fibonacci_cameras  # noqa: E402

REV = sys.argv[1] if len(sys.argv) > 1 else "HEAD"
REPEATS = int(sys.argv[2]) if len(sys.argv) > 2 else 5
ROOT = os.path.dirname(os.path.abspath(current.__file__))


def load_baseline(rev):
    """The engine module at `rev` (a git revision, or a file: where the tree has no .git), loaded
    as a sibling of the current one (same shaders, same relative imports)."""
    if os.path.isfile(rev):
        with open(rev) as f:
            source = f.read()
    else:
        top = subprocess.run(["git", "rev-parse", "--show-toplevel"], cwd=ROOT, capture_output=True, text=True,
                             check=True).stdout.strip()
        rel = os.path.relpath(os.path.join(ROOT, "__init__.py"), top)
        source = subprocess.run(["git", "show", f"{rev}:{rel}"], cwd=top, capture_output=True, text=True,
                                check=True).stdout
    path = os.path.join(tempfile.mkdtemp(), "baseline.py")
    with open(path, "w") as f:
        f.write(source)
    spec = importlib.util.spec_from_file_location("warptex.engines.opengl._baseline", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def median_time(fn, repeats=REPEATS):
    fn()  # warm-up: shader compilation, first allocations, cached framebuffers
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def uv_arrays(uvm):
    out = {f: getattr(uvm, f).numpy() for f in ("material", "uv", "uv_dx", "uv_dy", "coverage")}
    out.update({f"lod_{k}": v.numpy() for k, v in uvm.lod.items()})
    return out


def workload(engine, cams):
    changed = [engine.textures["base_color"].copy()]
    rng = np.random.default_rng(0)

    def render_upload():  # a new map each call, as an optimizer step makes
        changed[0] = np.clip(changed[0] + rng.normal(0, 1e-3, changed[0].shape).astype(np.float32), 0, 1)
        engine.render(cams, {"base_color": changed[0]})

    def uv_map():
        engine._uvmaps.clear()
        engine.uv_map(cams)

    t = {"render": median_time(lambda: engine.render(cams)),
         "render+upload": median_time(render_upload),
         "render same": median_time(lambda: engine.render(cams, {"base_color": changed[0]})),
         "uv_map": median_time(uv_map)}
    engine.render(cams)  # the asset's maps again
    return t


def outputs(engine, cams):
    engine._uvmaps.clear()
    tex = engine.textures["base_color"].copy()
    tex[::5] = 0.5
    return {"frame": engine.render(cams), "frame_changed": engine.render(cams, {"base_color": tex}),
            **uv_arrays(engine.uv_map(cams))}


def read_back_times(engine, cams):
    """Seconds to read the render pass's frame back three ways, from the same finished
    framebuffer: (baseline's transposing read, per-tile read_into, PBO read), bit-identical."""
    engine.render(cams)
    (start, n, cols, rows), = engine._passes(len(cams), cams.width, cams.height)  # one pass
    W, H = cams.width, cams.height
    fbo = next(reversed(engine._targets.values())).read
    engine.ctx.finish()
    outs = {}

    def transposing():
        out = outs.setdefault("transposing", np.empty((n, H, W, 4), np.float32))
        raw = np.frombuffer(fbo.read(viewport=(0, 0, cols * W, rows * H), components=4, dtype="f4"),
                            np.float32).reshape(rows, H, cols, W, 4)
        out[:] = raw.transpose(0, 2, 1, 3, 4).reshape(rows * cols, H, W, 4)[:n]

    def tiles(pbo):
        def read():
            current.READ_THROUGH_PBO = pbo
            out = outs.setdefault(pbo, np.empty((n, H, W, 4), np.float32))
            engine._read_back(fbo, 0, out, cols, W, H)
            current.READ_THROUGH_PBO = False
        return read

    times = [median_time(f) for f in (transposing, tiles(False), tiles(True))]
    same = outs["transposing"].tobytes() == outs[False].tobytes() == outs[True].tobytes()
    return times, same, n * H * W * 16


def layout_experiment():
    """Would one column of tiles (views stacked vertically, a pass read in one piece) give the
    grid's frames? The clip-space placement of a view's tile changes its last bits."""
    scene = default_scene(texture_size=256, stand=False)
    center, radius = scene.bounding_sphere()
    print("\none column of tiles instead of the grid (same engine, same cameras):")
    for views, res in ((8, 256), (12, 128)):
        cams = fibonacci_cameras(center, radius, count=views, width=res, height=res)
        engine = current.OpenGLEngine(scene, shader="standard", device="cpu")
        grid, grid_lod = engine.render(cams), engine.uv_map(cams).lod["base_color"].numpy()

        def column(n_views, width, height):
            per_pass = min(max(1, current.MAX_TARGET_SIZE // height), current.MAX_VIEWS)
            for start in range(0, n_views, per_pass):
                yield start, min(per_pass, n_views - start), 1, min(per_pass, n_views - start)

        engine._passes = column
        engine.release_caches()
        col, col_lod = engine.render(cams), engine.uv_map(cams).lod["base_color"].numpy()
        print(f"  {views} views of {res}^2: frames identical {np.array_equal(grid, col)}, max |diff| "
              f"{np.abs(grid - col).max():.3g}, {int((grid != col).any(-1).sum())} of {grid[..., 0].size} pixels "
              f"differ; base colour lod identical {np.array_equal(grid_lod, col_lod)}")
        engine.release_caches()


def main():
    base = load_baseline(REV)
    print(f"OpenGL: {renderer_info()}; baseline {REV}; median of {REPEATS} calls")
    layout_experiment()
    for views, res, texture in ((12, 256, 1024), (36, 512, 1024), (36, 512, 2048)):
        scene = default_scene(texture_size=texture, stand=False)
        center, radius = scene.bounding_sphere()
        cams = fibonacci_cameras(center, radius, count=views, width=res, height=res)
        engines = {"baseline": base.OpenGLEngine(scene, shader="standard", device="cpu"),
                   "current": current.OpenGLEngine(scene, shader="standard", device="cpu")}
        ref = outputs(engines["baseline"], cams)
        new = outputs(engines["current"], cams)
        current.READ_THROUGH_PBO = True
        pbo = outputs(engines["current"], cams)
        current.READ_THROUGH_PBO = False
        same = all(ref[k].dtype == new[k].dtype and ref[k].tobytes() == new[k].tobytes() == pbo[k].tobytes()
                   for k in ref)
        timings = {name: workload(engine, cams) for name, engine in engines.items()}
        current.READ_THROUGH_PBO = True
        timings["pbo"] = workload(engines["current"], cams)
        current.READ_THROUGH_PBO = False
        print(f"\n{views} views of {res}^2, {texture}^2 maps: outputs bit-identical (baseline, current, "
              f"current with PBO): {same}")
        print(f"  {'':14s} {'baseline s':>11s} {'current s':>10s} {'speed-up':>9s} {'PBO s':>8s}")
        for key in timings["baseline"]:
            a, b, c = timings["baseline"][key], timings["current"][key], timings["pbo"][key]
            print(f"  {key:14s} {a:11.3f} {b:10.3f} {a / b:8.2f}x {c:8.3f}")
        (t_old, t_direct, t_pbo), same, nbytes = read_back_times(engines["current"], cams)
        print(f"  read-back of the render pass ({nbytes / 1e6:.0f} MB, identical: {same}): transposing "
              f"{t_old:.3f} s ({nbytes / t_old / 1e9:.1f} GB/s), per-tile read_into {t_direct:.3f} s "
              f"({nbytes / t_direct / 1e9:.1f} GB/s), PBO {t_pbo:.3f} s ({nbytes / t_pbo / 1e9:.1f} GB/s)")
        for engine in engines.values():
            engine.release_caches()
        del engines


if __name__ == "__main__":
    main()
