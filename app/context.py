"""The one place an OpenGL context comes from: headless EGL, or the current window's context."""

from __future__ import annotations

import moderngl

from .errors import GLUnavailable

MIN_GL = 430

INSTALL_HINT = (
    "install Mesa's EGL and DRI drivers (Debian/Ubuntu: apt-get install libegl1 libgl1-mesa-dri "
    "libegl-mesa0) or a GPU driver with EGL"
)


def create_context(window: bool = False) -> moderngl.Context:
    """An OpenGL >= 4.3 core context: headless EGL, or (window=True) the window's current one."""
    try:
        if window:
            ctx = moderngl.create_context(require=MIN_GL)
        else:
            ctx = moderngl.create_standalone_context(backend="egl", require=MIN_GL)
    except Exception as exc:  # moderngl/glcontext raise bare Exceptions for a missing library
        raise GLUnavailable(f"no OpenGL {MIN_GL // 100}.{MIN_GL % 100 // 10} context ({exc}); {INSTALL_HINT}") from None
    if ctx.version_code < MIN_GL:
        ver = ctx.info.get("GL_VERSION", "?")
        ctx.release()
        raise GLUnavailable(f"OpenGL {ver} is older than 4.3; {INSTALL_HINT}")
    return ctx


def describe(ctx: moderngl.Context) -> dict:
    """Renderer, vendor and version strings of a context."""
    return {
        "renderer": ctx.info.get("GL_RENDERER", "?"),
        "vendor": ctx.info.get("GL_VENDOR", "?"),
        "version": ctx.info.get("GL_VERSION", "?"),
    }
