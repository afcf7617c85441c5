"""Plain numpy references of every Warp kernel, used by the tests (and as an independent engine)."""
