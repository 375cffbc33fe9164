"""Ambient obscurance against VPL over-brightening (paper 3.1.2, formula 3) and its bilateral blur.

The factor A multiplies the indirect irradiance in the composite: L = albedo/pi (E_d + A E_i).
"""

from __future__ import annotations

import math

from .base import Pass

BLUR_RADIUS = 4
BLUR_DEPTH_SIGMA = 0.02


class ObscurancePass(Pass):
    name = "obscurance"
    inputs = {"gbuf_position": "world position + view depth", "gbuf_normal": "world normal"}
    outputs = {"obscurance_raw": "A from formula 3, before the blur (gba: normal x view depth, for the blur)",
               "obscurance_final": "A after the bilateral blur (what the composite uses)"}

    def __init__(self, frame):
        super().__init__(frame)
        sh = frame.shaders
        self.ao = self.own(sh.program(vertex_shader="fullscreen.vert", fragment_shader="ambient_obscurance.frag"))
        self.blur = self.own(sh.program(vertex_shader="fullscreen.vert", fragment_shader="bilateral_blur.frag"))
        self.vao_ao = self.own(self.ctx.vertex_array(self.ao.glo, []))
        self.vao_blur = self.own(self.ctx.vertex_array(self.blur.glo, []))
        self.fbos = []

    def resize(self, width, height):
        self.free_sized()
        size = (width, height)
        # r: A; gba: normal x view depth, which the blur reads in the same fetch
        self.raw, fb_raw = self.output_target("obscurance_raw", size, 4, "f4")
        self.tmp, fb_tmp = self.output_target("obscurance_blur_h", size, 4, "f4")
        self.final, fb_final = self.output_target("obscurance_final", size, 1, "f4")
        self.fbos = [fb_raw, fb_tmp, fb_final]

    def enabled(self) -> bool:
        s = self.frame.settings
        return s.ao and s.indirect

    def execute(self):
        if not self.enabled():
            return
        f, s = self.frame, self.frame.settings
        pos, nrm = f.tex["gbuf_position"], f.tex["gbuf_normal"]
        h = f.size[1]
        proj_scale = h / (2.0 * math.tan(math.radians(f.view.fov_y) / 2.0))
        self.fbos[0].use()
        self.ao.set(samples=s.ao_samples, radius=f.ao_radius, alpha=s.ao_alpha, strength=s.ao_strength,
                    proj_scale=proj_scale)
        self.ao.textures(gbuf_position=pos, gbuf_normal=nrm)
        self.vao_ao.render(vertices=3)
        if not s.ao_blur:
            self.fbos[2].use()
            self.fbos[2].clear()
            self.ctx.copy_framebuffer(self.fbos[2], self.fbos[0])
            return
        for src, dst, d in ((self.raw, 1, (1, 0)), (self.tmp, 2, (0, 1))):
            self.fbos[dst].use()
            self.blur.set(direction=d, kernel_radius=BLUR_RADIUS, depth_sigma=BLUR_DEPTH_SIGMA)
            self.blur.textures(source=src)
            self.vao_blur.render(vertices=3)

    def buffers(self) -> dict:
        from .. import images

        if not self.enabled():
            return {}
        return {"obscurance_raw": images.normalized(self.frame.read("obscurance_raw")[..., 0], 0.0, 1.0),
                "obscurance_blurred": images.normalized(self.frame.read("obscurance_final")[..., 0], 0.0, 1.0)}
