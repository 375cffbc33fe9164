"""The pass contract (after Falcor's RenderPass): declared ports, resize(), execute(frame)."""

from __future__ import annotations

import moderngl


class Pass:
    """A render pass. `inputs`/`outputs` map port names (= sampler / out names in its GLSL) to a
    one-line description; execute() reads frame.tex[input] and writes frame.tex[output]."""

    name = "pass"
    inputs: dict[str, str] = {}
    outputs: dict[str, str] = {}

    def __init__(self, frame):
        self.frame = frame
        self.ctx: moderngl.Context = frame.ctx
        self._owned: list = []

    def own(self, obj):
        """Register a GL object this pass releases."""
        self._owned.append(obj)
        return obj

    def resize(self, width: int, height: int) -> None:
        pass

    def execute(self) -> None:
        raise NotImplementedError

    def release(self) -> None:
        for o in self._owned:
            o.release()
        self._owned.clear()


def target(ctx: moderngl.Context, size, components=4, dtype="f4", nearest=True) -> moderngl.Texture:
    tex = ctx.texture(size, components, dtype=dtype)
    if nearest:
        tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
    tex.repeat_x = tex.repeat_y = False
    return tex
