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
