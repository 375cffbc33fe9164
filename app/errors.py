"""Errors a user can cause and fix: the CLI prints them as one line and exits with status 2."""

import threading
import warnings
from contextlib import contextmanager



class UserError(Exception):
    """Bad input (scene, flag, environment). The message is the whole report: one line."""


class UnwritableOutput(UserError):
    """Values an output's format cannot hold (NaN in RGBE); outputs.Outputs names the output before
    the message."""


class NonFiniteRadiance(UserWarning):
    """NaN or infinite pixels in a radiance image an output keeps (.exr, .pfm and .npy hold them;
    RGBE writes +inf at its largest): a frame should have none, so something upstream is wrong (a
    bad scene value, a pass bug). Warned by app/images' writers; in an outputs.Outputs block,
    named after the output and once per output (outputs.warn_of_output)."""


class SceneError(UserError):
    """A scene file or mesh that cannot be used; the message names the file and the key."""


class ShaderError(UserError):
    """A GLSL file that does not compile or link, or a uniform the code sets that does not exist."""


class GLUnavailable(UserError):
    """No OpenGL context could be created."""


class GLErrorWarning(UserWarning):
    """OpenGL reported an error during a frame (glGetError): something was not drawn as asked
    (moderngl raises for few of them)."""


def say_gl_error(ctx, when: str, said: bool) -> bool:
    """Reads glGetError (ctx.error, which clears it) and warns of an error `when` ("during the
    frame") as a GLErrorWarning, unless one was `said` already (a Frame, a window: said once,
    as they render on and on); whether one is said now."""
    err = ctx.error
    if err != "GL_NO_ERROR" and not said:
        warnings.warn(f"OpenGL reported {err} {when}: something may not be drawn as asked", GLErrorWarning,
                      stacklevel=4)
        return True
    return said


@contextmanager
def thread_warnings():
    """warnings.catch_warnings(record=True), every warning recorded ("always"), for the calling
    thread's alone: the list of those it raised inside. The warnings machinery is the process's:
    one raised meanwhile on another thread (a map dropped on the viewer, read on its own:
    app/viewer.SkyLoad) was recorded as the block's (a reload's line said the map's warning as
    the scene's), or lost; it goes on to where it went outside the block (stderr)."""
    owner, caught = threading.get_ident(), []
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        outer = warnings.showwarning

        def show(message, category, filename, lineno, file=None, line=None):
            if threading.get_ident() == owner:
                caught.append(warnings.WarningMessage(message, category, filename, lineno, file, line))
            else:
                outer(message, category, filename, lineno, file, line)

        warnings.showwarning = show
        yield caught


def typed(x: float) -> str:
    """A number as an error line echoes it: without a '.0' where whole (--fps 1000), else in as
    many digits as tell it from its neighbours (--fps 240.0000001 refused as over 240 said
    `--fps 240` in 6 significant digits, {:g})."""
    short = f"{x:g}"
    return short if float(short) == x else repr(float(x))
