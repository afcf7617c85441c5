"""The standard corruption of bench_quality._standard_corruption, or one half of it: kind "both",
"warp" (the elastic warp only), "boxes" (the two opaque boxes per view only) or "none"."""
from warptex.corrupt import CorruptionConfig, corrupt_views


def corrupted(case, seed: int, kind: str = "both"):
    """CorruptionResult of the case's clean training views."""
    side = case.train.width
    return corrupt_views(case.clean_train[..., :3], case.clean_train[..., 3],
                         CorruptionConfig(seed=seed, amplitude_px=0.008 * side if kind in ("both", "warp") else 0.0,
                                          box_count_range=(2, 2) if kind in ("both", "boxes") else (0, 0)))
