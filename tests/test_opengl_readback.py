"""The OpenGL engine's host path (session 18): tiles read straight into the frames, framebuffers
kept between calls, the uv map's arrays built from integer views and the chunked upload check,
each giving the numbers of the code it replaced bit for bit."""
import numpy as np
import pytest
import warp as wp

import warptex as wt
import warptex.engines.opengl as gl_module
from warptex.engines import make_engine
from warptex.textures import MAP_NAMES


@pytest.fixture(scope="module")
def scene():
    return wt.default_scene(texture_size=64)


def _cameras(scene, count, width, height, scale=1.0):
    center, radius = scene.bounding_sphere()
    return wt.fibonacci_cameras(center, scale * radius, count=count, width=width, height=height)


def _transposing_read_back(fbo, attachment, views, cols, W, H):
    """The read-back the engine had before: the whole tile grid into a bytes object, then the
    grid transposed into views."""
    n = len(views)
    rows = -(-n // cols)
    raw = np.frombuffer(fbo.read(viewport=(0, 0, cols * W, rows * H), components=4, attachment=attachment,
                                 dtype="f4"), np.float32).reshape(rows, H, cols, W, 4)
    views[...] = raw.transpose(0, 2, 1, 3, 4).reshape(rows * cols, H, W, 4)[:n]


def _outputs(engine, cams):
    engine.release_caches()
    out = {"frame": engine.render(cams)}
    uvm = engine.uv_map(cams)
    for field in ("material", "uv", "uv_dx", "uv_dy", "coverage"):
        out[field] = getattr(uvm, field).numpy()
    out.update({f"lod_{k}": v.numpy() for k, v in uvm.lod.items()})
    return out


def _assert_same_bits(a, b):
    assert a.keys() == b.keys()
    for k in a:
        assert a[k].dtype == b[k].dtype and a[k].shape == b[k].shape, k
        assert a[k].tobytes() == b[k].tobytes(), k


@pytest.mark.parametrize("views, width, height, target, options", [
    (3, 48, 32, None, {}),                 # one row of tiles
    (5, 32, 24, 64, {}),                   # 2 x 2 tiles: passes of 4 and 1
    (9, 40, 24, 90, {}),                   # 2 x 3 tiles: passes of 6 and 3, the last row part-filled
    (4, 40, 24, 79, {}),                   # one column of 3 tiles: one read per pass, passes of 3 and 1
    (5, 32, 24, 64, {"msaa": 4}),          # read from the resolved copy
    (3, 32, 24, None, {"supersample": 2}),
    (70, 8, 8, None, {"shader": "unlit"}),  # more views than MAX_VIEWS: two passes
])
@pytest.mark.parametrize("pbo", [False, True])
def test_tiles_read_straight_into_the_frames(scene, device, monkeypatch, views, width, height, target, options,
                                             pbo):
    if target:
        monkeypatch.setattr(gl_module, "MAX_TARGET_SIZE", target)
    monkeypatch.setattr(gl_module, "READ_THROUGH_PBO", pbo)
    engine = make_engine("opengl", scene, device=device, **options)
    cams = _cameras(scene, views, width, height)
    new = _outputs(engine, cams)
    monkeypatch.setattr(engine, "_read_back", _transposing_read_back)
    _assert_same_bits(new, _outputs(engine, cams))


def test_framebuffers_are_kept_between_calls(scene, device, monkeypatch):
    engine = make_engine("opengl", scene, shader="standard", device=device)
    cams, other = _cameras(scene, 3, 32, 24), _cameras(scene, 2, 40, 40, 0.9)
    first = engine.render(cams)
    (target,) = engine._targets.values()
    made = []
    real = gl_module._Target
    monkeypatch.setattr(gl_module, "_Target", lambda *a: made.append(a) or real(*a))
    np.testing.assert_array_equal(engine.render(cams), first)
    assert made == [] and list(engine._targets.values()) == [target]
    # Up to MAX_CACHED_BYTES are kept, the least recently used released first, the last used
    # always; frames rendered into a new or a kept framebuffer are the same.
    assert target.nbytes == 3 * 32 * 24 * (16 + 4)
    monkeypatch.setattr(gl_module, "MAX_CACHED_BYTES", 1)
    second = engine.render(other)
    assert len(made) == 1 and len(engine._targets) == 1 and target.objects == []
    np.testing.assert_array_equal(engine.render(cams), first)
    np.testing.assert_array_equal(engine.render(other), second)
    assert len(made) == 3
    engine.release_caches()
    assert engine._targets == {}
    np.testing.assert_array_equal(engine.render(cams), first)


def test_uv_map_arrays_are_the_masked_attachments(scene, device, monkeypatch, rng):
    """Built from integer views of the attachments: np.where(textured, ., 0) bit for bit, with
    negative values, -0.0, NaN and infinities where no textured triangle is."""
    engine = make_engine("opengl", scene, shader="unlit", device=device)
    cams = _cameras(scene, 2, 16, 12)
    shape = (len(cams), cams.height, cams.width, 4)
    uv, deriv, lod = (rng.normal(size=shape).astype(np.float32) for _ in range(3))
    for a in (uv, deriv, lod):
        flat = a.reshape(-1)
        flat[rng.integers(0, flat.size, 40)] = rng.choice(np.float32([np.nan, np.inf, -np.inf, -0.0]), 40)
    uv[..., 2] = rng.integers(-1, 2, shape[:3])  # material ids, -1: no uvs
    uv[..., 2].reshape(-1)[:3] = np.float32([0.0, -1.0, 1.0])  # both kinds of pixel, whatever the draw
    monkeypatch.setattr(engine, "_draw", lambda program, cameras, attachments, samples:
                        [a.copy() for a in (uv, deriv, lod)])
    uvm = engine.uv_map(cams)
    # The formulas the engine had before.
    material = np.rint(uv[..., 2]).astype(np.int32).reshape(-1)
    textured = material >= 0

    def vec2(a):
        return np.where(textured[:, None], a.reshape(-1, 2), 0.0).astype(np.float32)

    expected = {"material": material, "uv": vec2(uv[..., :2]), "uv_dx": vec2(deriv[..., :2]),
                "uv_dy": vec2(deriv[..., 2:]), "coverage": uv[..., 3].reshape(-1).copy(),
                **{f"lod_{n}": np.where(textured, lod[..., i].reshape(-1), 0.0).astype(np.float32)
                   for i, n in enumerate(MAP_NAMES)}}
    got = {f: getattr(uvm, f).numpy() for f in ("material", "uv", "uv_dx", "uv_dy", "coverage")}
    got.update({f"lod_{k}": v.numpy() for k, v in uvm.lod.items()})
    _assert_same_bits(got, expected)


def test_chunked_compare_is_array_equal(monkeypatch, rng):
    monkeypatch.setattr(gl_module, "UPLOAD_COMPARE_CHUNK", 7)
    a = rng.normal(size=50).astype(np.float32)
    assert gl_module._equal(a, a.copy())
    for i in (0, 6, 7, 48, 49):
        b = a.copy()
        b[i] += 1.0
        assert not gl_module._equal(a, b)
    b = a.copy()
    b[13] = np.nan
    assert gl_module._equal(b, b.copy()) == np.array_equal(b, b.copy())  # NaN != NaN, as before
    z = np.zeros(50, np.float32)
    assert gl_module._equal(z, -z) == np.array_equal(z, -z)
    assert not gl_module._equal(a, a[:49])


def test_uploads_follow_the_values(scene, device, monkeypatch):
    """Unchanged maps skip the upload, a change anywhere (past the first chunk too) or made in
    place in the caller's array is uploaded, as a numpy or a wp.array map."""
    monkeypatch.setattr(gl_module, "UPLOAD_COMPARE_CHUNK", 1000)
    engine = make_engine("opengl", scene, shader="standard", device=device)
    cams = _cameras(scene, 2, 32, 32)
    tex = engine._gl_maps["base_color"][0]
    writes = []
    real_write = tex.write
    monkeypatch.setattr(tex, "write", lambda *a, **k: (writes.append(1), real_write(*a, **k)))
    own = engine.render(cams)
    changed = engine.textures["base_color"].copy()
    engine.render(cams, {"base_color": changed})
    assert writes == []
    changed[-1] = 0.5  # in the last chunk
    frame = engine.render(cams, {"base_color": changed})
    assert writes == [1]
    changed[-1] = 0.25  # in place: the engine compares with its own copy
    engine.render(cams, {"base_color": changed})
    assert writes == [1, 1]
    as_wp = wp.array(changed, dtype=float, device=device)
    engine.render(cams, {"base_color": as_wp})
    assert writes == [1, 1]
    changed[-1] = 0.5
    np.testing.assert_array_equal(engine.render(cams, {"base_color": wp.array(changed, dtype=float, device=device)}),
                                  frame)
    assert writes == [1, 1, 1]
    np.testing.assert_array_equal(engine.render(cams), own)
