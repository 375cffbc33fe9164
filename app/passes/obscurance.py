"""Ambient obscurance against VPL over-brightening (paper 3.1.2, formula 3) and its bilateral blur.

The factor A multiplies the indirect irradiance in the composite: L = albedo/pi (E_d + A E_i).
With `ao_resolution = "half"` the obscurance and the blur run on every second pixel of every
second row and a joint bilateral upsampling (depth and normal weights against the full-resolution
pixel) brings A back to full resolution.
"""

from __future__ import annotations

import math

from .base import Pass

BLUR_RADIUS = 4
BLUR_DEPTH_SIGMA = 0.02
BLUR_RUN = 8  # pixels per invocation of bilateral_blur.comp, along the blur direction


def obscurance_defines(alpha: float) -> dict:
    """ambient_obscurance.frag's defines for the falloff exponent alpha (2, the default: ALPHA_2)."""
    return {"ALPHA_2": None} if alpha == 2.0 else {}


class ObscurancePass(Pass):
    name = "obscurance"
    inputs = {"gbuf_view_depth": "linear view depth (the samples' points are rebuilt from it and the pixel)",
              "gbuf_normal": "world normal"}
    outputs = {"obscurance_raw": "A from formula 3, before the blur (gba: normal x view depth, for the blur)",
               "obscurance_final": "A after the bilateral blur (what the composite uses)"}

    def __init__(self, frame):
        super().__init__(frame)
        sh = frame.shaders
        # alpha = 2 (the default) is its own program (ambient_obscurance.frag's ALPHA_2); the other
        # is made when first used
        self.ao_programs: dict[bool, tuple] = {}
        d = {"RADIUS": BLUR_RADIUS, "RUN": BLUR_RUN}
        self.blur_h = sh.compute("bilateral_blur.comp", {**d, "HORIZONTAL": None})
        self.blur_v = {rgba: sh.compute("bilateral_blur.comp", {**d, "OUT_RGBA": None} if rgba else d)
                       for rgba in (False, True)}
        self.up = sh.program(vertex_shader="fullscreen.vert", fragment_shader="ao_upsample.frag")
        self.vao_up = self.own(self.ctx.vertex_array(self.up.glo, []))
        self.step = 1

    def _ao_program(self, alpha: float):
        key = alpha == 2.0
        if key not in self.ao_programs:
            prog = self.frame.shaders.program(defines=obscurance_defines(alpha),
                                              vertex_shader="fullscreen.vert", fragment_shader="ambient_obscurance.frag")
            self.ao_programs[key] = (prog, self.own(self.ctx.vertex_array(prog.glo, [])))
        return self.ao_programs[key]

    def _step(self) -> int:
        return 2 if self.frame.settings.ao_resolution == "half" else 1

    def resize(self, width, height):
        self.free_sized()
        self.step = self._step()
        size = (math.ceil(width / self.step), math.ceil(height / self.step))
        # r: A; gba: normal x view depth, which the blur reads in the same fetch
        self.raw, self.fb_raw = self.output_target("obscurance_raw", size, 4, "f4")
        # the first blur direction's A (bilateral_blur.comp takes the normal x depth from raw)
        self.tmp = self.output_texture("obscurance_blur_h", size, 1, "f4")
        if self.step > 1:  # the second blur direction's half-resolution target, then the upsampling
            self.blurred = self.output_texture("obscurance_blur", size, 4, "f4")
        else:
            self.blurred = None
            self.frame.tex.pop("obscurance_blur", None)  # a half-resolution run's, released above
        self.final, self.fb_final = self.output_target("obscurance_final", (width, height), 1, "f4")

    def enabled(self) -> bool:
        s = self.frame.settings
        return s.ao and s.indirect

    def unwritten(self) -> dict[str, str]:
        s, tex = self.frame.settings, self.frame.tex
        if not self.enabled():
            why = "obscurance is off" if s.indirect else "indirect light is off (obscurance darkens it alone)"
            names = ("obscurance_raw", "obscurance_blur_h", "obscurance_blur", "obscurance_final")
        elif not s.ao_blur:
            why, names = "ao blur is off", ("obscurance_blur_h", "obscurance_blur")
        else:
            return {}
        return {n: why for n in names if n in tex}

    def execute(self):
        if not self.enabled():
            return
        f, s = self.frame, self.frame.settings
        if self._step() != self.step:  # ao_resolution changed at the same frame size
            self.resize(*f.size)
        # the geometric normal where normal maps tilt the shading one: formula 3 measures how far
        # nearby surface points rise above the point's tangent plane, and a map's tilt would make a
        # flat floor occlude itself
        depth, nrm = f.tex["gbuf_view_depth"], f.tex.get("gbuf_geo_normal", f.tex["gbuf_normal"])
        h = f.size[1]
        proj_scale = h / (2.0 * math.tan(math.radians(f.view.fov_y) / 2.0))
        self.fb_raw.use()
        ao, vao = self._ao_program(s.ao_alpha)
        ao.set(samples=s.ao_samples, radius=f.ao_radius, strength=s.ao_strength,
               proj_scale=proj_scale, step=self.step, **self.reconstruction())
        if s.ao_alpha != 2.0:
            ao.set(alpha=s.ao_alpha)
        ao.textures(gbuf_view_depth=depth, gbuf_normal=nrm)
        vao.render(vertices=3)
        half = self.step > 1
        if s.ao_blur:
            self.blur(self.raw, self.tmp, self.blurred if half else self.final, rgba=half)
        if half:
            self.fb_final.use()
            self.upsample(self.blurred if s.ao_blur else self.raw, depth, nrm)
        elif not s.ao_blur:
            self.fb_final.use()
            self.fb_final.clear()
            self.ctx.copy_framebuffer(self.fb_final, self.fb_raw)

    def reconstruction(self) -> dict:
        """ambient_obscurance.frag's uniforms that rebuild a sample's view-space point from its
        pixel q and view depth z: z (q ray_scale + ray_offset, -1) at q's centre (the point the
        G-buffer interpolated there); view_rotation (world -> view) for the normal."""
        v = self.frame.view
        w, h = self.frame.size
        p = v.proj
        # ndc x = (p00 x + p02 z_e) / -z_e at the pixel centre (q + 0.5) 2 / w - 1, likewise y
        scale = (2.0 / (w * p[0, 0]), 2.0 / (h * p[1, 1]))
        offset = ((1.0 / w - 1.0 + p[0, 2]) / p[0, 0], (1.0 / h - 1.0 + p[1, 2]) / p[1, 1])
        return {"ray_scale": scale, "ray_offset": offset, "view_rotation": v.view[:3, :3]}

    def blur(self, src, tmp, dst, rgba: bool) -> None:
        """Both directions of the bilateral blur (bilateral_blur.comp, BLUR_RUN pixels per
        invocation) of src (r: A, gba: normal x view depth) into dst, the same size: r32f, or with
        rgba A and src's normal x depth; tmp (r32f) takes the first direction's A."""
        w, h = src.size
        tmp.bind_to_image(0, read=False, write=True)
        self.blur_h.set(depth_sigma=BLUR_DEPTH_SIGMA).textures(source=src)
        self.blur_h.run(math.ceil(math.ceil(w / BLUR_RUN) / 8), math.ceil(h / 8))
        self.ctx.memory_barrier()
        dst.bind_to_image(0, read=False, write=True)
        v = self.blur_v[rgba]
        v.set(depth_sigma=BLUR_DEPTH_SIGMA).textures(source=src, source_a=tmp)
        v.run(math.ceil(w / 8), math.ceil(math.ceil(h / BLUR_RUN) / 8))
        self.ctx.memory_barrier()

    def upsample(self, src, depth, nrm) -> None:
        """ao_upsample.frag: src, a half-resolution target (r: A, gba: normal x view depth), into
        the bound framebuffer at full resolution, against the G-buffer's view depth and normal."""
        self.up.set(depth_sigma=BLUR_DEPTH_SIGMA)
        self.up.textures(source=src, gbuf_view_depth=depth, gbuf_normal=nrm)
        self.vao_up.render(vertices=3)

    def buffers(self) -> dict:
        from .. import images

        if not self.enabled():
            return {}
        return {"obscurance_raw": images.normalized(self.frame.read("obscurance_raw")[..., 0], 0.0, 1.0),
                "obscurance_blurred": images.normalized(self.frame.read("obscurance_final")[..., 0], 0.0, 1.0)}
