"""Shadow maps of the directional lights (sun + dome) and of the spots that cast shadows (their
perspective maps follow the directional ones) in one depth atlas, kept in the buffer pool.

moderngl has no depth texture arrays, so the pool's slots are tiles of one depth atlas; the
direct pass samples it with hardware PCF (sampler2DShadow). A tile is re-rendered only when
its light or the geometry changed (app/pool.py decides which, under the per-frame budget).
When the scene has glass, a colour atlas beside it (`shadow_glass`) holds per texel the product
of the glass filters between the light and the nearest opaque surface; lookups multiply by it.
"""

from __future__ import annotations

import math

import moderngl
import numpy as np

from ..pool import SlotPool
from .base import Pass, draw_glass


def atlas_layout(n: int, tile: int, max_size: int) -> tuple[int, int, int]:
    """(columns, rows, tile size) of an atlas for n tiles that fits max_size."""
    n = max(n, 1)
    cols = math.ceil(math.sqrt(n))
    rows = math.ceil(n / cols)
    tile = min(tile, max_size // max(cols, rows))
    return cols, rows, tile


class ShadowPass(Pass):
    name = "shadow"
    inputs = {}
    outputs = {"shadow_atlas": "depth atlas: one tile per directional light, then per shadowed spot",
               "shadow_glass": "(scenes with glass) the transmittance in front of each texel's depth, rgb"}

    def __init__(self, frame):
        super().__init__(frame)
        self.prog = self.own(frame.shaders.program(vertex_shader="shadow.vert", fragment_shader="shadow.frag"))
        self.atlas = None
        self.glass = None
        self.fbo = None
        self.glass_prog = None
        self.cutout_prog = None
        if frame.gpu.has_cutouts:  # alpha-tested meshes: a program that samples their alpha
            self.cutout_prog = self.own(frame.shaders.program(defines={"ALPHA_MASK": None}, vertex_shader="shadow.vert",
                                                              fragment_shader="shadow.frag"))
        if frame.gpu.has_glass:
            self.glass_prog = self.own(frame.shaders.program(vertex_shader="shadow.vert", fragment_shader="glass.frag"))
        self.layout = None
        self.pool = SlotPool()

    def _ensure(self, n: int):
        max_size = int(self.ctx.info.get("GL_MAX_TEXTURE_SIZE", 16384))
        # at most 8192 texels a side (256 MiB of depth): many shadowed spots get smaller tiles
        layout = atlas_layout(n, self.frame.settings.shadow_size, min(max_size, 8192))
        if layout == self.layout:
            return False
        self._free()
        cols, rows, tile = layout
        self.atlas = self.ctx.depth_texture((cols * tile, rows * tile))
        self.atlas.compare_func = "<="
        self.atlas.filter = (moderngl.LINEAR, moderngl.LINEAR)
        if self.glass_prog is not None:
            self.glass = self.ctx.texture(self.atlas.size, 4)  # RGBA8: the transmittance product
            self.glass.filter = (moderngl.LINEAR, moderngl.LINEAR)
            self.fbo = self.ctx.framebuffer([self.glass], self.atlas)
            self.frame.tex["shadow_glass"] = self.glass
        else:
            self.fbo = self.ctx.framebuffer(depth_attachment=self.atlas)
        self.layout = layout
        self.frame.tex["shadow_atlas"] = self.atlas
        return True

    def tile_rect(self, i: int) -> tuple[int, int, int, int]:
        cols, rows, tile = self.layout
        return (i % cols) * tile, (i // cols) * tile, tile, tile

    def tile_uv(self, i: int) -> tuple[float, float, float, float]:
        x, y, w, h = self.tile_rect(i)
        W, H = self.atlas.size
        return x / W, y / H, w / W, h / H

    def matrix(self, i: int) -> np.ndarray:
        """The light matrix slot i was rendered with (stale slots keep their old one)."""
        return self.pool.slots[i].payload

    def execute(self):
        f = self.frame
        s = f.settings
        if self._ensure(len(f.shadow_keys)):
            self.pool.invalidate()
        todo = self.pool.plan(f.shadow_keys, f.gpu.version, s.rsm_budget, s.rsm_cache)
        f.counters["shadow_rendered"] = len(todo)
        for i in todo:
            self.pool.mark(i, f.shadow_keys[i], f.gpu.version, f.shadow_matrices[i])
        self.pool.end_frame(todo)
        if not todo:
            return
        self.fbo.use()
        self.ctx.enable(moderngl.DEPTH_TEST)
        self.ctx.disable(moderngl.CULL_FACE)
        # no slope-scaled polygon offset: it pushes grazing thin walls back until light leaks through
        # them; the lookup offsets along the normal by a slope-scaled number of texels instead
        for i in todo:
            rect = self.tile_rect(i)
            self.fbo.viewport = rect
            self.fbo.scissor = rect
            self.fbo.clear(1.0, 1.0, 1.0, 1.0, depth=1.0)
            self.prog.set(light_vp=f.shadow_matrices[i])
            if self.glass is not None:
                self.fbo.color_mask = (False, False, False, False)  # shadow.frag writes depth only
                self.fbo.use()  # (moderngl applies the masks when the framebuffer is bound)
            f.gpu.draw(self.prog, cutouts=False if self.cutout_prog is not None else None)
            if self.cutout_prog is not None:
                self.cutout_prog.set(light_vp=f.shadow_matrices[i])
                f.gpu.draw(self.cutout_prog, lambda p, m: (p.set(alpha_cutoff=m.alpha_cutoff), p.textures(base_color=m.texture)),
                           cutouts=True)
            if self.glass is not None:
                draw_glass(f, self.glass_prog, self.fbo, f.shadow_matrices[i])
        self.fbo.scissor = None
        self.ctx.disable(moderngl.DEPTH_TEST)

    def buffers(self) -> dict:
        """The glass filter of each shadow-map texel (scenes with glass) for --buffers."""
        if self.glass is None:
            return {}
        from ..frame import read_texture

        return {"shadow_glass": np.ascontiguousarray(read_texture(self.glass)[..., :3])}

    def _free(self):
        if self.fbo is not None:
            self.fbo.release()
            self.atlas.release()
            if self.glass is not None:
                self.glass.release()
                self.frame.tex.pop("shadow_glass", None)
        self.fbo = self.atlas = self.glass = None
        self.layout = None

    def release(self):
        self._free()
        super().release()
