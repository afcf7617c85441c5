"""The process's one headless OpenGL 4.5 context (EGL), made on first use.

One context serves every OpenGLEngine: creating an EGL context costs about 0.25 s on llvmpipe,
and GL objects of one engine are never shared with another's anyway.
"""
from __future__ import annotations

from ...errors import WarptexError

INSTALL_HINT = ("install Mesa's EGL and GL drivers (Debian/Ubuntu: apt-get install libegl1 libgl1 libegl-mesa0 "
                "libgl1-mesa-dri; NVIDIA machines: the driver's EGL libraries) and the Python binding "
                "(pip install 'warptex[opengl]', i.e. moderngl), or use --engine warp")

_CONTEXT = None


def gl_context():
    """The shared moderngl context (GL 4.5 core, EGL, standalone); a WarptexError saying what
    to install when none can be made."""
    global _CONTEXT
    if _CONTEXT is not None:
        return _CONTEXT
    try:
        import moderngl
    except ImportError:
        raise WarptexError(f"the OpenGL engine needs moderngl: {INSTALL_HINT}") from None
    try:
        context = moderngl.create_standalone_context(backend="egl", require=450)
    except Exception as exc:  # glcontext raises bare Exceptions for a missing libEGL or device
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise WarptexError(f"no OpenGL 4.5 context through EGL ({reason}): {INSTALL_HINT}") from None
    # GL objects (textures, buffers, programs) are freed when their engine is dropped, so a
    # process that builds many engines (the benchmarks, the tests) does not grow without bound.
    context.gc_mode = "auto"
    _CONTEXT = context
    return _CONTEXT


def renderer_info() -> str:
    """'GL_RENDERER, GL_VERSION' of the shared context (which driver renders)."""
    info = gl_context().info
    return f"{info['GL_RENDERER']}, {info['GL_VERSION']}"
