"""warptex."""
import warp as _wp

_wp.config.quiet = True
