"""Errors a user can cause and fix: the CLI prints them as one line and exits with status 2."""


class UserError(Exception):
    """Bad input (scene, flag, environment). The message is the whole report: one line."""


class SceneError(UserError):
    """A scene file or mesh that cannot be used; the message names the file and the key."""


class ShaderError(UserError):
    """A GLSL file that does not compile or link, or a uniform the code sets that does not exist."""


class GLUnavailable(UserError):
    """No OpenGL context could be created."""


class GLErrorWarning(UserWarning):
    """OpenGL reported an error during a frame (glGetError): something was not drawn as asked
    (moderngl raises for few of them)."""
