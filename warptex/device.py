"""Device selection shared by every entry point."""
from __future__ import annotations

import warp as wp

wp.config.quiet = True


def resolve_device(device: str | None = None) -> str:
    """Warp device string: `device` if given, else "cuda:0" when CUDA is present, else "cpu"."""
    wp.init()
    if device:
        try:
            wp.get_device(device)
        except Exception as exc:  # Warp raises a bare RuntimeError naming nothing useful
            raise ValueError(f"unknown or unavailable device {device!r}: {exc}") from None
        return device
    return "cuda:0" if wp.is_cuda_available() else "cpu"
