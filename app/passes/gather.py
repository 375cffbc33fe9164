"""Indirect gathering: every pixel sums the transfer from all N VPLs (the per-pixel reference,
`--shading pixel`; in block mode the block-shading pass writes the same target)."""

from __future__ import annotations

import numpy as np

from .base import Pass, target


class GatherPass(Pass):
    name = "gather"
    inputs = {"gbuf_position": "world position", "gbuf_normal": "world normal", "vpl_buffer": "VPLs"}
    outputs = {"e_indirect": "indirect irradiance (W/m^2), rgb"}

    def __init__(self, frame):
        super().__init__(frame)
        self.variants = {}  # uniform-block or storage-buffer VPLs -> (program, vao)
        self.fbo = None

    def resize(self, width, height):
        self.free_sized()
        _, self.fbo = self.output_target("e_indirect", (width, height), 4, "f4")

    def execute(self):
        f = self.frame
        s = f.settings
        if not s.indirect or s.shading != "pixel":
            return
        self._gather(self.fbo)

    def render_reference(self) -> np.ndarray:
        """The per-pixel indirect irradiance whatever the mode (for --buffers), (H, W, 3)."""
        from ..frame import read_texture

        tex = target(self.ctx, self.frame.size, 4, "f4")
        fbo = self.ctx.framebuffer([tex])
        self._gather(fbo)
        img = read_texture(tex)[..., :3]
        fbo.release()
        tex.release()
        return img

    def _gather(self, fbo):
        f = self.frame
        s = f.settings
        vpl = f.passes["vpl"]
        key = vpl.use_ubo
        if key not in self.variants:
            prog = self.own(f.shaders.program(vertex_shader="fullscreen.vert", fragment_shader="gather.frag",
                                              defines=vpl.defines()))
            self.variants[key] = (prog, self.own(self.ctx.vertex_array(prog.glo, [])))
        prog, vao = self.variants[key]
        vpl.bind(prog)
        fbo.use()
        prog.set(n_vpl=len(vpl.vpls), eps=float(s.vpl_eps), area_clamp=float(s.vpl_area_clamp))
        prog.textures(gbuf_position=f.tex["gbuf_position"], gbuf_normal=f.tex["gbuf_normal"])
        vao.render(vertices=3)

    def buffers(self) -> dict:
        from .. import images

        if not self.frame.settings.indirect or self.frame.settings.shading != "pixel":
            return {}
        return {"indirect_irradiance": images.display(self.frame.read("e_indirect")[..., :3])}

