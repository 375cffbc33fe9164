"""Composite: L = albedo/pi * (E_direct + A * E_indirect), then exposure, tone map and sRGB."""

from __future__ import annotations

import math

import moderngl
import numpy as np

from ..settings import TONE_MAPS
from .base import Pass, target

KEY_VALUE = 0.18  # middle grey the automatic exposure maps the log-average luminance to


class CompositePass(Pass):
    name = "composite"
    inputs = {
        "gbuf_position": "world position (coverage in w)",
        "gbuf_albedo": "linear albedo",
        "e_direct": "direct irradiance",
        "e_indirect": "indirect irradiance (black when off)",
        "obscurance": "ambient-obscurance factor A (1 when off)",
    }
    outputs = {"radiance": "linear outgoing radiance (W/sr/m^2), log luminance in alpha"}

    def __init__(self, frame):
        super().__init__(frame)
        self.prog = self.own(frame.shaders.program(vertex_shader="fullscreen.vert", fragment_shader="composite.frag"))
        self.vao = self.own(self.ctx.vertex_array(self.prog.glo, []))
        self.fbo = None
        sky = frame.scene.sky
        self.envmap = None
        if sky is not None and sky.envmap is not None:
            env = np.ascontiguousarray(sky.envmap[::-1], np.float32)
            self.envmap = self.own(self.ctx.texture((env.shape[1], env.shape[0]), 3, env.tobytes(), dtype="f4"))
            self.envmap.repeat_x, self.envmap.repeat_y = True, False

    def resize(self, width, height):
        if self.fbo is not None:
            self.fbo.color_attachments[0].release()
            self.fbo.release()
        tex = target(self.ctx, (width, height), 4, "f4")
        self.fbo = self.ctx.framebuffer([tex])
        self.frame.tex["radiance"] = tex

    def execute(self):
        f = self.frame
        sky = f.scene.sky
        mode = 0 if sky is None else (2 if sky.envmap is not None else 1)
        self.fbo.use()
        self.prog.set(sky_mode=mode, sky_radiance=tuple(sky.radiance) if mode == 1 else (0.0, 0.0, 0.0),
                      envmap_intensity=float(sky.intensity) if mode == 2 else 1.0, inv_view_proj=f.view.inv_view_proj)
        self.prog.textures(
            gbuf_position=f.tex["gbuf_position"], gbuf_albedo=f.tex["gbuf_albedo"], e_direct=f.tex["e_direct"],
            e_indirect=f.indirect_texture(), obscurance=f.obscurance_texture(),
            envmap=self.envmap if self.envmap is not None else f.black)
        self.vao.render(vertices=3)

    def release(self):
        if self.fbo is not None:
            self.fbo.color_attachments[0].release()
            self.fbo.release()
            self.fbo = None
        super().release()


class TonemapPass(Pass):
    name = "tonemap"
    inputs = {"radiance": "linear radiance", "edge_weight": "discontinuity weights (edge AA)"}
    outputs = {"display": "sRGB-encoded, tone-mapped, edge-anti-aliased 8-bit colour"}

    def __init__(self, frame):
        super().__init__(frame)
        self.prog = self.own(frame.shaders.program(vertex_shader="fullscreen.vert", fragment_shader="tonemap.frag"))
        self.vao = self.own(self.ctx.vertex_array(self.prog.glo, []))
        self.fbo = None
        self.exposure_scale = 1.0

    def resize(self, width, height):
        if self.fbo is not None:
            self.fbo.color_attachments[0].release()
            self.fbo.release()
        tex = target(self.ctx, (width, height), 4, "f1")
        self.fbo = self.ctx.framebuffer([tex])
        self.frame.tex["display"] = tex

    def auto_exposure(self) -> float:
        """Scale that maps the log-average luminance of the radiance to middle grey."""
        rad = self.frame.tex["radiance"]
        rad.build_mipmaps()
        top = int(math.floor(math.log2(max(rad.size))))
        px = np.frombuffer(rad.read(level=top), np.float32)
        avg_log = float(px[3]) if px.size >= 4 and np.isfinite(px[3]) else 0.0
        rad.filter = (moderngl.NEAREST, moderngl.NEAREST)
        return KEY_VALUE / math.exp(avg_log)

    def execute(self):
        s = self.frame.settings
        self.exposure_scale = self.auto_exposure() if s.exposure is None else 2.0 ** s.exposure
        self.fbo.use()
        aa = bool(s.edge_aa and "edge_weight" in self.frame.tex)
        self.prog.set(exposure_scale=float(self.exposure_scale), tone_map=TONE_MAPS.index(s.tone_map), edge_aa=aa)
        self.prog.textures(radiance=self.frame.tex["radiance"],
                           edge_weight=self.frame.tex["edge_weight"] if aa else self.frame.black)
        self.vao.render(vertices=3)

    def release(self):
        if self.fbo is not None:
            self.fbo.color_attachments[0].release()
            self.fbo.release()
            self.fbo = None
        super().release()
