"""Built-in black-box shaders, one `@wp.func` per module."""
