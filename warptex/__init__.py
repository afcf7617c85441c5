"""warptex."""
