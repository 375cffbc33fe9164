"""Shadow maps in two depth atlases kept in the buffer pool: the directional lights' (sun + dome,
orthographic) in `shadow_atlas`, the spots' (perspective: a spot's one map, a point light's six
cube faces, an area-light sample's hemicube of five) in `spot_atlas`, so that many spots do not
shrink the sun's tiles.

moderngl has no depth texture arrays, so the pool's slots are tiles of a depth atlas; the
direct pass samples it with hardware PCF (sampler2DShadow). A tile is re-rendered only when
its light or the geometry changed (app/pool.py decides which, under the per-frame budget, in
one plan with the RSM atlas's: a light's shadow maps render in the frame its RSM does).
When the scene has glass, a colour atlas beside each (`shadow_glass`, `spot_glass`) holds per
texel the product of the glass filters between the light and the nearest opaque surface;
lookups multiply by it. For the area lights' soft shadows the spot atlas has depth ranges beside
it (`DepthRanges`), from which direct.frag tells a receiver certainly lit or in the umbra.
"""

from __future__ import annotations

import math

import moderngl
import numpy as np

from ..pool import PoolUse, SlotPool
from .base import Pass, draw_glass, raw_depth_sampler, release_gl, released_on_error


RANGE_CELL = 8  # texels a side of a cell of the spot atlas's depth ranges (shaders/spot_range.frag)


def atlas_layout(n: int, tile: int, max_size: int) -> tuple[int, int, int]:
    """(columns, rows, tile size) of an atlas for n tiles that fits max_size."""
    n = max(n, 1)
    cols = math.ceil(math.sqrt(n))
    rows = math.ceil(n / cols)
    tile = min(tile, max_size // max(cols, rows))
    return cols, rows, tile


class Atlas:
    """One depth atlas (+ its glass filter atlas) and the pool of its tiles."""

    def __init__(self, ctx, name: str, glass_name: str, has_glass: bool):
        self.ctx, self.name, self.glass_name, self.has_glass = ctx, name, glass_name, has_glass
        self.texture = self.glass = self.fbo = self.layout = None
        self.pool = SlotPool()

    def ensure(self, n: int, tile: int, tex: dict) -> bool:
        """Storage for n tiles of at most `tile` texels; True when it was (re)allocated."""
        max_size = int(self.ctx.info.get("GL_MAX_TEXTURE_SIZE", 16384))
        # at most 8192 texels a side (256 MiB of depth): many lights get smaller tiles
        layout = atlas_layout(n, tile, min(max_size, 8192))
        if layout == self.layout:
            return False
        self.free(tex)
        cols, rows, tile = layout
        with released_on_error(self.ctx) as made:
            texture = made(self.ctx.depth_texture((cols * tile, rows * tile)))
            texture.compare_func = "<="
            texture.filter = (moderngl.LINEAR, moderngl.LINEAR)
            if self.has_glass:
                glass = made(self.ctx.texture(texture.size, 4))  # RGBA8: the transmittance product
                glass.filter = (moderngl.LINEAR, moderngl.LINEAR)
                self.fbo = self.ctx.framebuffer([glass], texture)
                self.glass = tex[self.glass_name] = glass
            else:
                self.fbo = self.ctx.framebuffer(depth_attachment=texture)
        self.texture = texture
        self.layout = layout
        tex[self.name] = self.texture
        self.pool.invalidate()
        return True

    @property
    def tile(self) -> int:
        return self.layout[2]

    def tile_rect(self, i: int) -> tuple[int, int, int, int]:
        cols, rows, tile = self.layout
        return (i % cols) * tile, (i // cols) * tile, tile, tile

    def tile_uv(self, i: int) -> tuple[float, float, float, float]:
        x, y, w, h = self.tile_rect(i)
        W, H = self.texture.size
        return x / W, y / H, w / W, h / H

    def matrix(self, i: int) -> np.ndarray:
        """The light matrix slot i was rendered with (stale slots keep their old one)."""
        return self.pool.slots[i].payload

    def free(self, tex: dict) -> None:
        if self.fbo is not None:
            release_gl(self.ctx, self.fbo)  # (bound: a Frame whose render failed after this pass)
            self.texture.release()
            if self.glass is not None:
                self.glass.release()
                tex.pop(self.glass_name, None)
            tex.pop(self.name, None)
        self.fbo = self.texture = self.glass = None
        self.layout = None


class DepthRanges:
    """Per RANGE_CELL x RANGE_CELL texels of each spot-atlas tile, the nearest and farthest depth
    that the soft shadows' blocker search reads from a receiver there (shaders/spot_range.frag;
    RG32F in a block of cells per tile, in the atlas's layout). A tile's cells are made the frame
    after it was rendered, so that a frame rendered once does not pay for them; till then they
    hold (0, 1), from which direct.frag concludes nothing."""

    def __init__(self, ctx, shaders):
        self.ctx = ctx
        defines = {"SPOT_RANGE_CELL": RANGE_CELL}
        self.reduce = shaders.program(defines=defines, vertex_shader="fullscreen.vert", fragment_shader="spot_range.frag")
        self.dilate = shaders.program(defines={**defines, "DILATE": None}, vertex_shader="fullscreen.vert",
                                      fragment_shader="spot_range.frag")
        with released_on_error(ctx) as made:
            self.vaos = [made(ctx.vertex_array(p.glo, [])) for p in (self.reduce, self.dilate)]
            self.depth = raw_depth_sampler(ctx)
        self.texture = self.scratch = self.fbos = self.layout = None
        self.pending: set[int] = set()  # slots rendered since their cells were made

    def ensure(self, atlas: Atlas) -> None:
        """Storage for the atlas's layout; new storage knows nothing, so every slot is pending."""
        if atlas.layout == self.layout:
            return
        self.free()
        cols, rows, tile = atlas.layout
        cells = -(-tile // RANGE_CELL)
        with released_on_error(self.ctx) as made:
            texture, scratch = (made(self.ctx.texture((cols * cells, rows * cells), 2, dtype="f4")) for _ in range(2))
            for t in (texture, scratch):
                t.filter = (moderngl.NEAREST, moderngl.NEAREST)
            fbos = [made(self.ctx.framebuffer([t])) for t in (texture, scratch)]
        self.texture, self.scratch, self.fbos = texture, scratch, fbos
        self.fbos[0].clear(0.0, 1.0)
        self.layout = atlas.layout
        self.pending = set(range(cols * rows))

    def update(self, atlas: Atlas, rendered: list[int], wanted: set[int]) -> None:
        """Make the cells of the wanted slots that were rendered before this frame and not since
        (the whole atlas's in one draw a pass when they are most of its slots: what is made for
        the others holds too); forget those of the slots rendered now (`rendered`), till the
        next frame."""
        ready = sorted((self.pending - set(rendered)) & wanted)
        cols, rows, tile = self.layout
        cells = self.cells
        if ready:
            rects = [(0, 0, cols * cells, rows * cells)] if 2 * len(ready) > cols * rows else [self.block(i) for i in ready]
            target, scratch = self.fbos
            self.depth.texture = atlas.texture
            self.depth.use(0)
            self._draw(False, target, rects, cells=cells, tile_size=tile, depth=0)
            self.ctx.clear_samplers(0, 1)
            self.texture.use(0)  # widened along x into the scratch, then along y back
            self._draw(True, scratch, rects, cells=cells, dir=(1, 0), ranges=0)
            self.scratch.use(0)
            self._draw(True, target, rects, cells=cells, dir=(0, 1), ranges=0)
        self.pending -= set(ready)
        for i in rendered:
            self.fbos[0].clear(0.0, 1.0, viewport=self.block(i))
        self.pending |= set(rendered)

    @property
    def cells(self) -> int:
        """Cells a side of a tile's block (its last ones partly past the tile), as ensure() made them."""
        return -(-self.layout[2] // RANGE_CELL)

    def block(self, i: int) -> tuple[int, int, int, int]:
        """Slot i's block of cells (x, y, width, height)."""
        cols, cells = self.layout[0], self.cells
        return (i % cols) * cells, (i // cols) * cells, cells, cells

    def _draw(self, dilate: bool, fbo, rects, **uniforms) -> None:
        """spot_range.frag (its DILATE pass or not) over each of `rects` of `fbo`."""
        prog = self.dilate if dilate else self.reduce
        prog.set(**uniforms)
        for rect in rects:
            fbo.viewport = rect
            fbo.use()
            self.vaos[int(dilate)].render(vertices=3)

    def free(self) -> None:
        if self.texture is not None:
            for o in (*self.fbos, self.texture, self.scratch):
                release_gl(self.ctx, o)
        self.texture = self.scratch = self.fbos = self.layout = None

    def release(self) -> None:
        self.free()
        for o in (*self.vaos, self.depth):  # (the programs are the ShaderLibrary's)
            o.release()


class ShadowPass(Pass):
    name = "shadow"
    inputs = {}
    outputs = {"shadow_atlas": "depth atlas: one tile per directional light (sun, dome lights)",
               "spot_atlas": "depth atlas: the shadowed spots' perspective maps (a point light's 6 cube faces, "
                             "an area-light sample's hemicube of 5)",
               "shadow_glass": "(scenes with glass) the transmittance in front of each texel's depth, rgb",
               "spot_glass": "(scenes with glass) the same for the spot atlas",
               "spot_range": "(soft area shadows) per 8 x 8 texels of the spot atlas, the nearest and farthest depth "
                             "the soft shadows' blocker search reads from there"}

    def __init__(self, frame):
        super().__init__(frame)
        self.prog = frame.shaders.program(vertex_shader="shadow.vert", fragment_shader="shadow.frag")
        self.glass_prog = None
        self.cutout_prog = None
        if frame.gpu.has_cutouts:  # alpha-tested meshes: a program that samples their alpha
            self.cutout_prog = frame.shaders.program(defines={"ALPHA_MASK": None}, vertex_shader="shadow.vert",
                                                     fragment_shader="shadow.frag")
        if frame.gpu.has_glass:
            self.glass_prog = frame.shaders.program(vertex_shader="shadow.vert", fragment_shader="glass.frag")
        has_glass = self.glass_prog is not None
        self.dir = Atlas(self.ctx, "shadow_atlas", "shadow_glass", has_glass)
        self.spot = Atlas(self.ctx, "spot_atlas", "spot_glass", has_glass)
        self.ranges = None  # DepthRanges, made when a spot's shadow is soft

    def _atlases(self) -> tuple:
        """Each atlas with its maps' keys, matrices and lights (Frame.shadow_lights, spot_shadow_lights)."""
        f = self.frame
        return ((self.dir, f.shadow_keys, f.shadow_matrices, f.shadow_lights),
                (self.spot, f.spot_shadow_keys, f.spot_shadow_matrices, f.spot_shadow_lights))

    def pool_uses(self) -> list[PoolUse]:
        """Both atlases' parts in the frame's LightPlan (their storage made for this frame's maps)."""
        f = self.frame
        for atlas, keys, _, _ in self._atlases():
            atlas.ensure(len(keys), f.settings.shadow_size, f.tex)
        return [PoolUse(atlas.pool, keys, f.gpu.shadow_version, lights) for atlas, keys, _, lights in self._atlases()]

    def execute(self):
        f = self.frame
        # maps (a point light's 6, an area-light sample's 5) and lights, which the budget counts;
        # which lights render is the frame's one plan for these atlases and the RSM's (app/pool.py
        # LightPlan), so a light's shadow maps render in the frame its RSM does
        plan = f.light_plan()
        f.counters["shadow_rendered"] = 0
        spot_rendered = []
        lit = set()
        for atlas, keys, mats, lights in self._atlases():
            todo = plan.todo(atlas.pool)
            f.counters["shadow_rendered"] += len(todo)
            lit |= {lights[i] for i in todo}
            for i in todo:
                atlas.pool.mark(i, keys[i], f.gpu.shadow_version, plan.frame, mats[i])
            if todo:
                self._render(atlas, todo, mats)
            if atlas is self.spot:
                spot_rendered = todo
        f.counters["shadow_lights_rendered"] = len(lit)
        self._spot_ranges(spot_rendered)

    def _spot_ranges(self, rendered: list[int]) -> None:
        """The spot atlas's depth ranges, kept where a spot's shadow is soft (its maps' slots)."""
        f = self.frame
        wanted = {k for _, first, end, radius in f.spot_shadow_maps() if radius > 0.0 for k in range(first, end)}
        if not wanted and self.ranges is None:
            return
        if self.ranges is None:
            self.ranges = DepthRanges(self.ctx, f.shaders)
        self.ranges.ensure(self.spot)
        self.ranges.update(self.spot, rendered, wanted)
        f.tex["spot_range"] = self.ranges.texture

    def _render(self, atlas: Atlas, todo: list[int], mats: list) -> None:
        f = self.frame
        fbo = atlas.fbo
        fbo.use()
        self.ctx.enable(moderngl.DEPTH_TEST)
        self.ctx.disable(moderngl.CULL_FACE)
        # no slope-scaled polygon offset: it pushes grazing thin walls back until light leaks through
        # them; the lookup offsets along the normal by a slope-scaled number of texels instead
        for i in todo:
            rect = atlas.tile_rect(i)
            fbo.viewport = rect
            fbo.scissor = rect
            fbo.clear(1.0, 1.0, 1.0, 1.0, depth=1.0)
            self.prog.set(light_vp=mats[i])
            if atlas.glass is not None:
                fbo.color_mask = (False, False, False, False)  # shadow.frag writes depth only
                fbo.use()  # (moderngl applies the masks when the framebuffer is bound)
            f.gpu.draw(self.prog, cutouts=False if self.cutout_prog is not None else None)
            if self.cutout_prog is not None:
                self.cutout_prog.set(light_vp=mats[i])
                f.gpu.draw(self.cutout_prog, lambda p, m: (p.set(alpha_cutoff=m.alpha_cutoff), p.textures(base_color=m.texture)),
                           cutouts=True)
            if atlas.glass is not None:
                draw_glass(f, self.glass_prog, fbo, mats[i])
        fbo.scissor = None
        self.ctx.disable(moderngl.DEPTH_TEST)

    def buffers(self) -> dict:
        """The glass filter of each shadow-map texel (scenes with glass) for --buffers."""
        from ..frame import read_texture

        return {a.glass_name: np.ascontiguousarray(read_texture(a.glass)[..., :3])
                for a in (self.dir, self.spot) if a.glass is not None}

    def release(self):
        self.dir.free(self.frame.tex)
        self.spot.free(self.frame.tex)
        if self.ranges is not None:
            self.ranges.release()
            self.frame.tex.pop("spot_range", None)
        super().release()
