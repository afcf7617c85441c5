"""What an engine keeps per camera batch (warptex/engines/batch_cache.py): a search over camera
candidates holds one candidate's buffers at a time, batches taken in turn stay cached, and a
batch no longer called is dropped."""
import numpy as np

from warptex.cameras import fibonacci_cameras
from warptex.engine import Renderer
from warptex.engines.batch_cache import BatchCache
from warptex.procedural import default_scene


def test_candidates_are_held_one_at_a_time_and_batches_in_turn_are_kept():
    cache = BatchCache(stale_after=16)
    built = []

    def call(key):
        slot = cache.slot(key)
        if not slot:
            slot["gb"] = key
            built.append(key)
        return slot

    for candidate in range(7):  # a reframing: each candidate asked for once
        call(("candidate", candidate))
        assert len(cache) == 1
    for _ in range(3):
        call("final")  # the fitted cameras, rendered step after step
    assert len(cache) == 1 and built.count("final") == 1
    for _ in range(10):  # three batches taken in turn: each rebuilt once when it comes back
        for b in ("a", "b", "c"):
            call(b)
    assert [built.count(b) for b in "abc"] == [2, 2, 2]
    assert len(cache) == 4  # a, b, c and "final" (not yet stale)
    for _ in range(40):
        call("a")
    assert len(cache) == 1  # b, c and "final" went stale
    assert cache.slots()[0]["gb"] == "a"


def test_the_engine_rasterizes_a_reframing_search_once_per_candidate_and_keeps_one(monkeypatch):
    scene = default_scene(texture_size=48)
    c, r = scene.bounding_sphere()
    cams = fibonacci_cameras(c, r, count=2, width=16, height=16)
    engine = Renderer(scene, device="cpu")
    first = engine.render_numpy(cams)
    count = {"n": 0}
    rasterize = engine._raster.rasterize

    def counted(*a, **k):
        count["n"] += 1
        return rasterize(*a, **k)

    monkeypatch.setattr(engine._raster, "rasterize", counted)
    for f in (1.01, 1.02, 1.03, 1.04):  # zoomed candidates, as `fit_silhouettes` tries them
        moved = fibonacci_cameras(c, r, count=2, width=16, height=16)
        moved.fx *= f
        engine.uv_map(moved)
        assert len(engine._batches) == 1
    assert count["n"] == 4
    for _ in range(3):
        np.testing.assert_array_equal(engine.render_numpy(cams), first)  # rebuilt once, then kept
    assert count["n"] == 5 and len(engine._batches) == 1


def test_a_batch_keeps_only_what_shading_and_the_uv_map_read():
    """The G-buffer a batch keeps has no depth, no triangle once its uv map is built, and no
    rasterizer coverage count (12 B a pixel at the run's peak); where every part has uvs the uv
    map shares the G-buffer's material. The uv map is still what the full G-buffer gives, with
    and without parts that have no uvs, and the renders do not change."""
    import dataclasses

    import warp as wp

    from warptex.rasterizer import TileRasterizer, gbuffer

    base = default_scene(texture_size=48)
    c, r = base.bounding_sphere()
    cams = fibonacci_cameras(c, r, count=2, width=24, height=24)
    no_uv = base.has_uv.copy()
    no_uv[::3] = False  # a third of the triangles without uvs
    for scene in (base, dataclasses.replace(base, has_uv=no_uv)):
        engine = Renderer(scene, device="cpu")
        uvm = engine.uv_map(cams)
        image = engine.render_numpy(cams)
        (slot,) = engine._batches.slots()
        gb = slot["gb"]
        assert gb.depth is None and gb.triangle is None and engine._raster.coverage_count is None
        assert (uvm.material is gb.material) == bool(scene.has_uv.all())
        # the reference: a full G-buffer of the same cameras, as tests/test_raster builds it
        d = "cpu"
        pos = wp.array(scene.positions.astype(np.float32), dtype=wp.vec3, device=d)
        tri = wp.array(scene.triangles.astype(np.int32), dtype=wp.vec3i, device=d)
        T = len(scene.triangles)
        vis = TileRasterizer(d).rasterize(pos, tri, cams.world_to_camera(), cams.intrinsics(), 24, 24, cams.near,
                                          cams.far)
        full = gbuffer(vis, pos, tri, wp.array(scene.uvs.reshape(3 * T, 2).astype(np.float32), dtype=wp.vec2, device=d),
                       wp.array(scene.normals.reshape(3 * T, 3).astype(np.float32), dtype=wp.vec3, device=d),
                       wp.array(scene.material_ids.astype(np.int32), dtype=wp.int32, device=d),
                       wp.array(scene.has_uv.astype(np.int32), dtype=wp.int32, device=d),
                       wp.array(cams.centers().astype(np.float32), dtype=wp.vec3, device=d),
                       cams.world_to_camera(), cams.intrinsics())
        t, m = full.triangle.numpy(), full.material.numpy()
        textured = (t >= 0) & scene.has_uv[np.maximum(t, 0)]
        assert (~textured & (t >= 0)).any() != bool(scene.has_uv.all())  # both cases are exercised
        np.testing.assert_array_equal(uvm.material.numpy(), np.where(textured, m, -1))
        np.testing.assert_array_equal(uvm.coverage.numpy(), (m >= 0).astype(np.float32))
        np.testing.assert_array_equal(engine.render_numpy(cams), image)
        np.testing.assert_array_equal(Renderer(scene, device="cpu").render_numpy(cams), image)
