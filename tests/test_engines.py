"""The engines subpackage: the protocol, the OpenGL engine (EGL on Mesa's llvmpipe here) against
the Warp engine on the same Scene, its uploads, anti-aliasing and its error when there is no GL."""
import dataclasses

import numpy as np
import pytest

import warptex as wt
from warptex.engines import ENGINE_NAMES, Engine, make_engine
from warptex.errors import WarptexError
from warptex.lights import default_light_rig
from warptex.metrics import psnr

POINT_RIG = default_light_rig("none")
"""The rig both engines light with where these frames are compared (no environment: the
image-based lighting has its own comparisons in tests/test_opengl_realism.py)."""


@pytest.fixture(scope="module")
def scene():
    return wt.default_scene(texture_size=64)


@pytest.fixture(scope="module")
def cameras(scene):
    center, radius = scene.bounding_sphere()
    return wt.fibonacci_cameras(center, radius, count=3, width=64, height=64)


def test_both_engines_follow_the_protocol(scene, device):
    for name in ENGINE_NAMES:
        engine = make_engine(name, scene, shader="lambert", device=device)
        assert isinstance(engine, Engine)
        assert set(engine.textures.names()) >= {"base_color", "roughness", "metallic"}
    with pytest.raises(WarptexError, match="unknown engine"):
        make_engine("vulkan", scene)
    with pytest.raises(WarptexError, match="shaders"):
        make_engine("opengl", scene, shader="toon")


@pytest.mark.parametrize("shader, tonemap, min_psnr", [("unlit", "none", 40.0), ("standard", "aces", 38.0)])
def test_opengl_frames_match_the_warp_engine(scene, cameras, device, shader, tonemap, min_psnr):
    """Same Scene, rig and cameras: coverage identical, colours equal up to the hardware's own
    level of detail (llvmpipe's LOD approximation) and float rounding."""
    warp = make_engine("warp", scene, shader=shader, tonemap=tonemap, lights=POINT_RIG, device=device)
    gl = make_engine("opengl", scene, shader=shader, tonemap=tonemap, lights=POINT_RIG, device=device)
    a = np.asarray(warp.render_numpy(cameras))
    b = np.asarray(gl.render(cameras))
    assert b.shape == a.shape == (3, 64, 64, 4) and b.dtype == np.float32
    assert (a[..., 3] != b[..., 3]).mean() < 0.002
    on = (a[..., 3] > 0) & (b[..., 3] > 0)
    value = psnr(np.clip(b[..., :3], 0, 1), np.clip(a[..., :3], 0, 1), mask=on)  # sRGB, object pixels
    print(f"{shader}/{tonemap}: PSNR OpenGL vs Warp {value:.2f} dB")
    assert value > min_psnr
    # The same frames for the same textures passed explicitly (the optimizer's call).
    np.testing.assert_array_equal(gl.render(cameras, {"base_color": gl.textures["base_color"]}), b)


@pytest.mark.parametrize("name, options", [("warp", {}), ("warp", {"supersample": 2}), ("opengl", {}),
                                           ("opengl", {"msaa": 4})])
def test_a_renders_alpha_is_its_uv_maps_coverage(scene, cameras, device, name, options):
    """The optimizer's silhouette reframing takes each candidate's coverage from a render's alpha
    (optimize.py, `coverage_of`): it must be the uv map's coverage to the bit, so that the
    reframing is the same as when it asked for uv maps."""
    engine = make_engine(name, scene, shader="lambert", lights=POINT_RIG, device=device, **options)
    frame = engine.render(cameras)
    alpha = (frame.numpy() if hasattr(frame, "numpy") else np.asarray(frame))[..., 3].reshape(-1)
    coverage = engine.uv_map(cameras).coverage
    coverage = coverage.numpy() if hasattr(coverage, "numpy") else np.asarray(coverage)
    if not options:
        assert 0.0 < alpha.mean() < 1.0 and set(np.unique(alpha)) <= {0.0, 1.0}
    else:
        assert ((alpha > 0) & (alpha < 1)).sum() > 20  # anti-aliased edges
    np.testing.assert_array_equal(alpha, coverage.reshape(-1))


def test_opengl_uv_map_is_the_engines(scene, cameras, device):
    warp = make_engine("warp", scene, shader="unlit", lights=POINT_RIG, device=device).uv_map(cameras)
    gl = make_engine("opengl", scene, shader="unlit", lights=POINT_RIG, device=device).uv_map(cameras)
    ma, mb = warp.material.numpy(), gl.material.numpy()
    assert (ma == mb).mean() > 0.998 and (mb == 0).any() and (mb == -1).any()
    both = (ma == 0) & (mb == 0)
    np.testing.assert_allclose(gl.uv.numpy()[both], warp.uv.numpy()[both], atol=1e-4)
    cov = gl.coverage.numpy()
    assert set(np.unique(cov)) == {0.0, 1.0} and (cov[mb >= 0] == 1).all() and ((cov == 1) & (mb < 0)).any()
    assert (cov != warp.coverage.numpy()).mean() < 0.002  # the untextured stand covers, material -1
    for name in ("base_color", "roughness", "metallic"):
        la, lb = warp.lod[name].numpy(), gl.lod[name].numpy()
        # Close but not equal: the hardware has its own LOD formula, which is the point.
        assert np.abs(la - lb)[both].mean() < 0.15 and np.abs(la - lb)[both].max() > 1e-3
        assert (lb[mb < 0] == 0).all()
    # dFdxFine / dFdyFine are one-pixel differences, the Warp G-buffer's derivatives analytic.
    for a, b in ((warp.uv_dx, gl.uv_dx), (warp.uv_dy, gl.uv_dy)):
        a, b = a.numpy()[both], b.numpy()[both]
        assert np.median(np.linalg.norm(a - b, axis=1) / np.linalg.norm(a, axis=1)) < 0.02


def test_opengl_uploads_only_changed_maps(scene, cameras, device):
    gl = make_engine("opengl", scene, shader="standard", device=device)
    gl.render(cameras)
    tex = gl._gl_maps["base_color"][0]
    writes = []
    real_write = tex.write
    tex.write = lambda *a, **k: (writes.append(1), real_write(*a, **k))
    same = gl.render(cameras, {"base_color": gl.textures["base_color"].copy()})
    assert writes == []
    changed = gl.textures["base_color"].copy()
    changed[:3] = 0.0
    other = gl.render(cameras, {"base_color": changed})
    assert writes == [1] and gl._gl_maps["base_color"][0] is tex
    assert not np.array_equal(other, same)
    # And back: the asset's own map is uploaded again when it is no longer passed.
    np.testing.assert_array_equal(gl.render(cameras), same)
    assert writes == [1, 1]


def test_opengl_antialiasing_and_ldr(scene, cameras, device):
    plain = make_engine("opengl", scene, shader="standard", device=device).render(cameras)
    assert set(np.unique(plain[..., 3])) <= {0.0, 1.0}
    for options in ({"msaa": 4}, {"supersample": 2}):
        aa = make_engine("opengl", scene, shader="standard", device=device, **options)
        frame = aa.render(cameras)
        edge = (frame[..., 3] > 0) & (frame[..., 3] < 1)
        assert edge.sum() > 50, options
        # Premultiplied: rgb scales with coverage at the edges.
        assert (frame[..., :3].max(-1)[edge] <= frame[..., 3][edge] * plain[..., :3].max() + 1e-5).all()
        np.testing.assert_allclose(aa.uv_map(cameras).coverage.numpy(), frame[..., 3].reshape(-1))
    bright = make_engine("opengl", scene, shader="standard", exposure=3.0, device=device)
    assert bright.render(cameras)[..., :3].max() > 1.0
    ldr = make_engine("opengl", scene, shader="standard", exposure=3.0, ldr=True, device=device)
    assert ldr.render(cameras)[..., :3].max() <= 1.0


def test_no_gl_context_says_what_to_install(monkeypatch):
    import moderngl

    from warptex.engines.opengl import context

    def fail(**_):
        raise Exception("libEGL.so: cannot open shared object file")

    monkeypatch.setattr(context, "_CONTEXT", None)
    monkeypatch.setattr(moderngl, "create_standalone_context", fail)
    with pytest.raises(WarptexError, match="apt-get install libegl1") as info:
        context.gl_context()
    assert "libEGL.so" in str(info.value) and "--engine warp" in str(info.value)


def test_cli_engine_flag(tmp_path, capsys):
    from warptex.cli import main
    from warptex.imageio import read_image

    # both engines light with the studio by default; --env none is the point rig in both
    for name, engine, env in (("warp", "warp", []), ("opengl", "opengl", []),
                              ("opengl_none", "opengl", ["--env", "none"])):
        assert main(["render", "default", "--views", "2", "--resolution", "32", "--device", "cpu", "--engine", engine,
                     *env, "--out", str(tmp_path / name)]) == 0
    a = read_image(tmp_path / "warp" / "view_000.png")
    b = read_image(tmp_path / "opengl" / "view_000.png")
    assert psnr(b[..., :3], a[..., :3]) > 30.0
    # the point rig is another lighting: further from the studio frame than the other engine is
    assert psnr(read_image(tmp_path / "opengl_none" / "view_000.png")[..., :3], b[..., :3]) < psnr(b[..., :3], a[..., :3])
    out = tmp_path / "result"
    assert main(["optimize", "default", "--cameras", str(tmp_path / "warp" / "transforms.json"), "--out", str(out),
                 "--steps", "3", "--device", "cpu", "--quiet", "--engine", "opengl"]) == 0
    assert (out / "optimized.glb").is_file() and (out / "report.html").is_file()
    capsys.readouterr()
    code = main(["render", "default", "--views", "2", "--resolution", "32", "--engine", "opengl", "--shader", "toon",
                 "--out", str(tmp_path / "toon")])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("warptex: error: ") and err.count("\n") == 1 and "toon" in err
    # An environment file lights the OpenGL engine too; a bad one is one error line, nothing written.
    from warptex.radiance_hdr import encode_hdr

    (tmp_path / "sky.hdr").write_bytes(encode_hdr(np.ones((8, 16, 3), np.float32)))
    assert main(["render", "default", "--views", "2", "--resolution", "32", "--engine", "opengl", "--env",
                 str(tmp_path / "sky.hdr"), "--device", "cpu", "--out", str(tmp_path / "lit")]) == 0
    (tmp_path / "bad.hdr").write_bytes(encode_hdr(np.ones((8, 8, 3), np.float32)))
    code = main(["render", "default", "--views", "2", "--resolution", "32", "--engine", "opengl", "--env",
                 str(tmp_path / "bad.hdr"), "--out", str(tmp_path / "bad")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "twice as wide" in err
    assert not (tmp_path / "bad").exists()


def test_cli_without_gl_says_what_to_install(tmp_path, capsys, monkeypatch):
    import moderngl

    from warptex.cli import main
    from warptex.engines.opengl import context

    def fail(**_):
        raise Exception("eglInitialize failed")

    monkeypatch.setattr(context, "_CONTEXT", None)
    monkeypatch.setattr(moderngl, "create_standalone_context", fail)
    code = main(["render", "default", "--views", "2", "--resolution", "32", "--engine", "opengl",
                 "--out", str(tmp_path / "v")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert "apt-get install" in err and "moderngl" in err
    assert not (tmp_path / "v").exists()  # nothing written


def test_opengl_views_split_into_passes(scene, device, monkeypatch):
    """More views than one framebuffer's tiles: several passes, the same frames and uv map."""
    import warptex.engines.opengl as gl_module

    center, radius = scene.bounding_sphere()
    cams = wt.fibonacci_cameras(center, radius, count=5, width=32, height=24)
    gl = make_engine("opengl", scene, shader="standard", device=device)
    one_pass = gl.render(cams)
    lod = gl.uv_map(cams).lod["base_color"].numpy()
    monkeypatch.setattr(gl_module, "MAX_TARGET_SIZE", 64)  # 2 x 2 tiles of 32 x 24: passes of 4 and 1
    assert [p[:2] for p in gl._passes(5, 32, 24)] == [(0, 4), (4, 1)]
    gl.release_caches()
    # Equal up to float rounding (each tile's placement is a different affine map in clip space).
    np.testing.assert_allclose(gl.render(cams), one_pass, atol=1e-4)
    np.testing.assert_allclose(gl.uv_map(cams).lod["base_color"].numpy(), lod, atol=2e-3)
    # Each tile is its own view: a view rendered alone gives the same frame.
    np.testing.assert_allclose(gl.render(cams[[3]])[0], one_pass[3], atol=1e-4)


def test_warp_engine_reports_its_samplers_lod(scene, cameras, device):
    """The Warp engine's lod is its sampler's formula (footprint_lod from uv_dx, uv_dy, bit for
    bit); maps of the same sizes share one array."""
    import warp as wp

    from warptex.kernels import footprint
    from warptex.texture_set import MipTables

    engine = make_engine("warp", scene, shader="standard", device=device)
    uvm = engine.uv_map(cameras)
    assert uvm.lod["roughness"] is uvm.lod["base_color"]
    tables = MipTables(engine.textures.layouts["base_color"], device)
    derived = wp.empty(uvm.material.shape[0], dtype=float, device=device)
    wp.launch(footprint.footprint_lod, dim=derived.shape[0], device=device,
              inputs=[uvm.material, uvm.uv_dx, uvm.uv_dy, tables.level_width, tables.level_height, tables.levels],
              outputs=[derived])
    np.testing.assert_array_equal(uvm.lod["base_color"].numpy(), derived.numpy())
    assert uvm.lod["base_color"].numpy().max() > 0.5


def test_opengl_culls_the_same_back_faces(scene, cameras, device):
    """glTF's counter-clockwise front faces survive the y flip: both engines drop the same faces."""
    warp = make_engine("warp", scene, shader="unlit", cull_backfaces=True, lights=POINT_RIG, device=device).render_numpy(cameras)
    gl = make_engine("opengl", scene, shader="unlit", cull_backfaces=True, lights=POINT_RIG, device=device).render(cameras)
    assert (warp[..., 3] != gl[..., 3]).mean() < 0.002
    assert gl[..., 3].mean() > 0.1
    # Reversed winding: the faces towards the cameras are the back faces now, and the insides
    # show; a wrong front-face convention would swap the two renders.
    inside = dataclasses.replace(scene, triangles=np.ascontiguousarray(scene.triangles[:, ::-1]),
                                 uvs=np.ascontiguousarray(scene.uvs[:, ::-1]),
                                 normals=np.ascontiguousarray(scene.normals[:, ::-1]))
    warp_in = make_engine("warp", inside, shader="unlit", cull_backfaces=True, lights=POINT_RIG,
                          device=device).render_numpy(cameras)
    gl_in = make_engine("opengl", inside, shader="unlit", cull_backfaces=True, lights=POINT_RIG,
                        device=device).render(cameras)
    assert (warp_in[..., 3] != gl_in[..., 3]).mean() < 0.002
    assert np.abs(gl_in - gl).max() > 0.1


def test_bench_engines_suite_optimizes_in_one_and_shows_in_the_other(device):
    from warptex import bench

    tiny = bench.BenchSize(texture=48, views=2, resolution=32, steps=3, heldout=1, grid_size=4, texture_lr=0.005,
                           grid_lr=0.003, uncertainty_lr=0.03, lr_decay=0.1)
    rows, _ = bench.suite_engines(tiny, device, with_flip=False)
    assert [r["method"] for r in rows] == [
        "start (degraded), shown in opengl", "optimized in warp, shown in opengl", "optimized in opengl, shown in opengl",
        "start (degraded), shown in warp", "optimized in opengl, shown in warp", "optimized in warp, shown in warp"]
    for row in rows:
        assert np.isfinite(row["train_psnr_masked"])
    # The judge is the named engine: the starts are scored against each engine's own renders.
    assert rows[0]["train_psnr_masked"] != rows[3]["train_psnr_masked"]
