"""OpenGL errors: none in a normal frame (pyproject's filterwarnings makes the frame's
GLErrorWarning fail any test), and one that happens is said once per Frame."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from app.errors import GLErrorWarning
from app.frame import Frame
from app.scene import load_scene
from app.settings import Settings


def test_a_frame_made_after_another_ones_release_is_free_of_gl_errors(ctx):
    """moderngl binds its last framebuffer again after making one: a Frame released while its
    framebuffer was bound left the next Frame's every framebuffer GL_INVALID_OPERATION."""
    scene = load_scene("cornell")
    for _ in range(2):
        ctx.error  # (clear)
        f = Frame(ctx, scene, Settings(width=32, height=24))
        assert ctx.error == "GL_NO_ERROR"
        f.render()
        f.resize(40, 30)  # a resize frees a bound framebuffer too
        assert ctx.error == "GL_NO_ERROR"
        f.render()
        f.release()


def test_a_gl_error_during_a_frame_is_said_once(ctx, monkeypatch):
    scene = load_scene("cornell")
    f = Frame(ctx, scene, Settings(width=32, height=24))
    try:
        limit = int(ctx.info["GL_MAX_TEXTURE_SIZE"])
        tone = f.passes["tonemap"]
        made = []

        def bad_execute(orig=tone.execute):
            orig()
            made.append(ctx.texture((limit + 1, 1), 1, np.zeros(limit + 1, np.uint8).tobytes()))  # GL_INVALID_VALUE

        monkeypatch.setattr(tone, "execute", bad_execute)
        with pytest.warns(GLErrorWarning, match="OpenGL reported GL_INVALID_VALUE during the frame"):
            f.render()
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            f.render()  # (said once a Frame)
        for t in made:
            t.release()
    finally:
        f.release()


@pytest.mark.parametrize("failing", ["rsm", "vpl"])
def test_a_frame_released_after_a_failed_render_leaves_no_gl_error(ctx, failing):
    """A render that fails in a pass (a shader variant that does not compile: the viewer's open
    or reload releases that Frame and keeps the last good one) leaves the shadow or RSM pass's
    framebuffer bound; released as it was (not through release_gl), the next framebuffer made
    was GL_INVALID_OPERATION."""
    scene = load_scene("cornell")
    f = Frame(ctx, scene, Settings(width=32, height=24))
    try:
        def fail():
            raise RuntimeError("a shader variant that does not compile")

        f.passes[failing].execute = fail
        with pytest.raises(RuntimeError):
            f.render()
    finally:
        f.release()
    ctx.error  # (clear)
    g = Frame(ctx, scene, Settings(width=32, height=24))
    try:
        assert ctx.error == "GL_NO_ERROR"
        g.render()
    finally:
        g.release()


def test_a_gl_error_while_a_frame_is_made_or_resized_is_said(ctx, monkeypatch):
    """The render's start clears what came before it: a framebuffer or texture GL refused while
    the Frame was made or resized (the bug release_gl fixes was one) went unsaid."""
    from app.passes.composite import TonemapPass

    limit = int(ctx.info["GL_MAX_TEXTURE_SIZE"])
    made = []

    def bad_resize(self, width, height, orig=TonemapPass.resize):
        orig(self, width, height)
        if width == 40:
            made.append(ctx.texture((limit + 1, 1), 1, np.zeros(limit + 1, np.uint8).tobytes()))  # GL_INVALID_VALUE

    monkeypatch.setattr(TonemapPass, "resize", bad_resize)
    scene = load_scene("cornell")
    for first in (40, 32):  # made at 40; made at 32, resized to 40
        with pytest.warns(GLErrorWarning, match="OpenGL reported GL_INVALID_VALUE while the frame was made or resized"):
            f = Frame(ctx, scene, Settings(width=first, height=24))
            try:
                f.resize(40, 30)
            except BaseException:
                f.release()
                raise
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                f.render()
        finally:
            f.release()
    for t in made:
        t.release()
