"""Composite: L = albedo/pi * (E_direct + A * E_indirect), then exposure, tone map and sRGB."""

from __future__ import annotations

import math

import moderngl
import numpy as np

from ..images import LUMA_709, exposure_from_luminance
from ..settings import TONE_MAPS
from .base import Pass



def composite_defines(mode: int, indirect: bool, ao: bool, emission: bool, glass: bool) -> dict:
    """composite.frag's defines for a frame with these inputs: sky mode 0 (none), 1 (uniform) or 2
    (envmap), then whether it has indirect light, obscurance (read with indirect light alone),
    emitters and glass."""
    return {"SKY_MODE": mode, **{name: None for name, on in (
        ("INDIRECT", indirect), ("AO", ao), ("EMISSION", emission), ("GLASS", glass)) if on}}


def tonemap_defines(tone_map: str, edge_aa: bool) -> dict:
    """tonemap.frag's defines: the tone map (an index into TONE_MAPS) and whether the frame blends
    edges (EDGE_AA; without it the neighbours' fetches and tone maps are compiled out)."""
    return {"TONE_MAP": TONE_MAPS.index(tone_map), **({"EDGE_AA": None} if edge_aa else {})}


class CompositePass(Pass):
    name = "composite"
    inputs = {
        "gbuf_position": "world position (coverage in w)",
        "gbuf_albedo": "linear albedo",
        "e_direct": "direct irradiance",
        "e_indirect": "indirect irradiance (black when off)",
        "obscurance": "ambient-obscurance factor A (1 when off)",
        "view_glass": "transmittance of the glass in front of each pixel (scenes with glass; else 1)",
    }
    outputs = {"radiance": "linear outgoing radiance (W/sr/m^2), rgb"}

    def __init__(self, frame):
        super().__init__(frame)
        # one program per set of inputs the frame has (composite.frag's defines), made when first
        # used: a stand-in's fetch cost what a target's does (~1.5 ms each at 640x360 on llvmpipe)
        self.programs: dict[tuple, tuple] = {}
        self.fbo = None
        sky = frame.scene.sky
        self.envmap = None
        if sky is not None and sky.envmap is not None:  # the background: the map with its sun, if one was taken out
            self.set_envmap(sky.source_envmap if sky.source_envmap is not None else sky.envmap)

    def set_envmap(self, env: np.ndarray) -> None:
        """The sky's equirectangular map (H, W, 3), top row +Y, as the background's texture (a new
        one of the same size is written into the texture in place)."""
        from .. import gpu

        env = gpu.fit_texture(np.asarray(env, np.float32), gpu.max_texture_size(self.ctx),
                              "the sky's environment map (the background)")
        env = np.ascontiguousarray(env[::-1])
        if self.envmap is not None and self.envmap.size == (env.shape[1], env.shape[0]):
            self.envmap.write(env.tobytes())
            return
        self.envmap = self.own(self.ctx.texture((env.shape[1], env.shape[0]), 3, env.tobytes(), dtype="f4"))
        self.envmap.repeat_x, self.envmap.repeat_y = True, False

    def resize(self, width, height):
        self.free_sized()
        tex, self.fbo = self.output_target("radiance", (width, height), 4, "f4")

    def _program(self, key: tuple):
        if key not in self.programs:
            prog = self.frame.shaders.program(defines=composite_defines(*key), vertex_shader="fullscreen.vert",
                                              fragment_shader="composite.frag")
            self.programs[key] = (prog, self.own(self.ctx.vertex_array(prog.glo, [])))
        return self.programs[key]

    def execute(self):
        f = self.frame
        sky = f.scene.sky
        mode = 0 if sky is None else (2 if sky.envmap is not None else 1)
        # what the composite would take as a 1 x 1 stand-in (black E_indirect, A = 1, no emission,
        # no glass) is left out of the program instead: the same radiance, to the bit
        ei, ao = f.indirect_texture(), f.obscurance_texture()
        inputs = {"gbuf_position": f.tex["gbuf_position"], "gbuf_albedo": f.tex["gbuf_albedo"], "e_direct": f.tex["e_direct"]}
        if ei is not f.black:
            inputs["e_indirect"] = ei
            if ao is not f.white:
                inputs["obscurance"] = ao
        for name in ("gbuf_emission", "view_glass"):
            if name in f.tex:
                inputs[name] = f.tex[name]
        if mode == 2:
            inputs["envmap"] = self.envmap
        prog, vao = self._program((mode, "e_indirect" in inputs, "obscurance" in inputs,
                                   "gbuf_emission" in inputs, "view_glass" in inputs))
        self.fbo.use()
        if mode == 1:
            prog.set(sky_radiance=tuple(sky.radiance))
        elif mode == 2:
            prog.set(envmap_intensity=float(sky.intensity), inv_view_proj=f.view.inv_view_proj)
        prog.textures(**inputs)
        vao.render(vertices=3)


def metered_luminance(rad: moderngl.Texture) -> np.ndarray:
    """The luminances the automatic exposure averages: a small mip level's, those > 0 (as
    images.display: empty (black) background would drag it down). Empty for a black frame."""
    rad.build_mipmaps()
    level = max(0, math.ceil(math.log2(max(rad.size) / 128)))
    w, h = max(rad.size[0] >> level, 1), max(rad.size[1] >> level, 1)
    px = np.frombuffer(rad.read(level=level), np.float32).reshape(h, w, 4)
    rad.filter = (moderngl.NEAREST, moderngl.NEAREST)
    lum = px[..., :3] @ LUMA_709.astype(np.float32)
    return lum[lum > 0]


class TonemapPass(Pass):
    name = "tonemap"
    inputs = {"radiance": "linear radiance", "edge_weight": "discontinuity weights (edge AA)"}
    outputs = {"display": "sRGB-encoded, tone-mapped, edge-anti-aliased 8-bit colour"}

    def __init__(self, frame):
        super().__init__(frame)
        # one program per tone map and edge AA on or off, both compile-time (a uniform choice of
        # map cost ~0.7 ms a frame at 640x360 on llvmpipe, which runs every branch; so did the
        # neighbours' code with edge AA off); made when first used
        self.programs: dict[tuple, tuple] = {}
        self.fbo = None
        self.exposure_scale = 1.0
        # whether the last execute() measured an automatic exposure from light: False for a fixed
        # exposure, and for a black frame (nothing > 0 to average: its scale 1 is a stand-in)
        self.metered = False

    def _program(self, tone_map: str, edge_aa: bool):
        key = (tone_map, edge_aa)
        if key not in self.programs:
            prog = self.frame.shaders.program(defines=tonemap_defines(*key),
                                              vertex_shader="fullscreen.vert", fragment_shader="tonemap.frag")
            self.programs[key] = (prog, self.own(self.ctx.vertex_array(prog.glo, [])))
        return self.programs[key]

    def resize(self, width, height):
        self.free_sized()
        tex, self.fbo = self.output_target("display", (width, height), 4, "f1")

    def auto_exposure(self) -> float:
        """Scale that maps the log-average luminance of the radiance to middle grey.

        Read from a small mip level (at most 128 texels a side). Luminances are floored at 2% of
        the mean first: one bounce leaves some surfaces (a floor lit only by VPLs on the same
        plane) at nearly 0, and their logarithms would otherwise set the exposure by themselves.
        """
        lum = metered_luminance(self.frame.tex["radiance"])
        self.metered = bool(np.isfinite(lum).any())
        return exposure_from_luminance(lum)

    def execute(self):
        s = self.frame.settings
        self.metered = False
        self.exposure_scale = self.auto_exposure() if s.exposure is None else 2.0 ** s.exposure
        self.fbo.use()
        aa = bool(s.edge_aa and "edge_weight" in self.frame.tex)
        prog, vao = self._program(s.tone_map, aa)
        prog.set(exposure_scale=float(self.exposure_scale))
        prog.textures(radiance=self.frame.tex["radiance"])
        if aa:
            prog.textures(edge_weight=self.frame.tex["edge_weight"])
        vao.render(vertices=3)

