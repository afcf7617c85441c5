"""Device selection shared by every entry point, and Warp's log level (quiet by default)."""
from __future__ import annotations

import warp as wp

from .errors import WarptexError


def quiet_warp() -> None:
    """Keep Warp's init banner and per-module load lines out of the output: Warp 1.19 reads
    `config.log_level` (older releases read `config.quiet`)."""
    wp.config.quiet = True
    level = getattr(wp, "LOG_WARNING", None)
    if level is not None and hasattr(wp.config, "log_level"):
        wp.config.log_level = max(wp.config.log_level, level)


quiet_warp()


def resolve_device(device: str | None = None) -> str:
    """Warp device string: `device` if given, else "cuda:0" when CUDA is present, else "cpu"."""
    wp.init()
    if device:
        try:
            wp.get_device(device)
        except Exception as exc:  # Warp raises a bare RuntimeError naming nothing useful
            raise WarptexError(f"unknown or unavailable device {device!r}: {exc}") from None
        return device
    return "cuda:0" if wp.is_cuda_available() else "cpu"
