"""G-buffer pass (MRT): world position + view depth, normal, albedo in one draw of the scene."""

from __future__ import annotations

import moderngl

from .base import Pass, target


class GBufferPass(Pass):
    name = "gbuffer"
    inputs = {}
    outputs = {
        "gbuf_position": "world position (m) in xyz, linear view depth (m) in w, 0 where empty",
        "gbuf_normal": "unit world normal facing the camera",
        "gbuf_albedo": "linear Lambertian albedo",
    }

    def __init__(self, frame):
        super().__init__(frame)
        self.prog = self.own(frame.shaders.program(vertex_shader="gbuffer.vert", fragment_shader="gbuffer.frag"))
        self.fbo = None

    def resize(self, width, height):
        self.free_sized()
        size = (width, height)
        cols = [self.sized(target(self.ctx, size, 4, dt)) for dt in ("f4", "f4", "f2")]
        depth = self.sized(self.ctx.depth_texture(size))
        self.fbo = self.sized(self.ctx.framebuffer(cols, depth))
        for name, tex in zip(self.outputs, cols):
            self.frame.tex[name] = tex
        self.frame.tex["gbuf_depth"] = depth

    def execute(self):
        f = self.frame
        self.fbo.use()
        self.fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        self.ctx.enable(moderngl.DEPTH_TEST)
        self.ctx.disable(moderngl.CULL_FACE)
        self.prog.set(view_proj=f.view.view_proj, view=f.view.view, camera_position=tuple(f.view.position))

        def per_mesh(prog, m):
            prog.set(albedo=m.albedo)
            prog.textures(base_color=m.texture)

        f.gpu.draw(self.prog, per_mesh)
        self.ctx.disable(moderngl.DEPTH_TEST)
