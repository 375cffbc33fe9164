"""Reflective shadow maps (flux, normal, position) of every light, kept in the buffer pool.

Slots are tiles of one atlas per attribute (moderngl has no depth texture arrays). A tile is
re-rendered only when its light or the geometry changed, the tiles of at most `rsm_budget` lights
per frame, a light's together (oldest first; never-rendered slots always render); with `rsm_cache`
off every tile renders every frame. Which lights is the frame's one plan for this atlas and the
shadow atlases (app/pool.py LightPlan, Frame.light_plan): a light's RSM renders in the frame its
shadow maps do.
After rendering, the changed tiles are copied to a CPU mirror that the VPL selection samples.
Glass is no VPL: it tints the flux of the surfaces behind it (multiplied into rsm_flux).
A light has one tile (Frame.rsm_tiles), a spot whose cone is over 84 degrees and an area light's
sample (its cosine lobe) three: a hemicube about its shadow's axes, each face's texels the
directions nearest its axis, so the tiles hold its whole cone or lobe: the top face, then the
side faces' upper halves (the directions in front of the light) two to a tile.
"""

from __future__ import annotations

import math

import moderngl
import numpy as np

from ..camera import spot_map_fov_deg
from ..lights import spot_kind
from ..pool import PoolUse, SlotPool
from .base import Pass, draw_glass, release_gl, released_on_error
from .shadow import atlas_layout
from .vpl import luminance_cdf


RSM_ATLAS_MAX = 8192  # texels a side of the RSM atlas, as the shadow atlas's: many tiles get smaller ones


def rsm_layout(n: int, rsm_size: int) -> tuple[int, int, int]:
    """(columns, rows, tile size) of the RSM atlas for n tiles of rsm_size texels, at most
    RSM_ATLAS_MAX a side: its 3 RGBA32F targets and their CPU mirror are 96 bytes a texel (and the
    selection's sums 8 more), so 8192 a side is ~7 GB at most; at 16384 (GL's limit, before) it
    would be ~28 GB (worked out, not run) for 1024 tiles of 512 (256 spots over 84 degrees, 3 tiles each, and 256 dome
    lights), more than a 24 GB machine has; the default 128 keeps its size up to 4096 tiles."""
    return atlas_layout(n, rsm_size, RSM_ATLAS_MAX)


class RsmPass(Pass):
    name = "rsm"
    inputs = {}
    outputs = {
        "rsm_flux": "reflected flux Phi per texel (W), rgb; a = 1 where covered",
        "rsm_normal": "unit normal facing the light",
        "rsm_position": "world position (m)",
    }

    def __init__(self, frame):
        super().__init__(frame)
        self.cutouts = frame.gpu.has_cutouts
        self.normal_maps = frame.gpu.has_normal_maps
        defines = {**({"ALPHA_MASK": None} if self.cutouts else {}), **({"NORMAL_MAP": None} if self.normal_maps else {})}
        self.prog = frame.shaders.program(defines=defines, vertex_shader="rsm.vert", fragment_shader="rsm.frag")
        self.fbo = None
        self.glass_fbo = None
        self.glass_prog = None
        if frame.gpu.has_glass:
            self.glass_prog = frame.shaders.program(vertex_shader="shadow.vert", fragment_shader="glass.frag")
        self.layout = None
        self.pool = SlotPool()
        self.mirror = None  # (n_lights, R, R, 3 attributes x 4) float32 copy of every tile
        self.cdf = None  # (n_lights, R R) running sum of each tile's flux luminance (VPL selection)
        self.changed = False  # any tile re-rendered this frame

    def _ensure(self, n: int) -> bool:
        layout = rsm_layout(n, self.frame.settings.rsm_size)
        if layout == self.layout:
            return False
        self._free()
        cols, rows, tile = layout
        size = (cols * tile, rows * tile)
        with released_on_error(self.ctx) as made:
            cols_tex = [made(self.ctx.texture(size, 4, dtype="f4")) for _ in range(3)]
            for t in cols_tex:
                t.filter = (moderngl.NEAREST, moderngl.NEAREST)
            fbo = made(self.ctx.framebuffer(cols_tex, made(self.ctx.depth_renderbuffer(size))))
            if self.glass_prog is not None:
                self.glass_fbo = self.ctx.framebuffer([cols_tex[0]], fbo.depth_attachment)
        self.fbo = fbo
        for name, t in zip(self.outputs, cols_tex):
            self.frame.tex[name] = t
        self.layout = layout
        # as many rows as the atlas has tiles: a light count that grows within the layout (3 -> 4
        # lights share a 2 x 2 atlas) keeps the arrays
        self.mirror = np.zeros((cols * rows, tile, tile, 12), np.float32)
        self.cdf = np.zeros((cols * rows, tile * tile))
        return True

    def unwritten(self) -> dict[str, str]:
        if self.frame.settings.indirect:
            return {}
        return {name: "indirect light is off" for name in self.outputs if name in self.frame.tex}

    def tile_rect(self, i: int):
        cols, rows, tile = self.layout
        return (i % cols) * tile, (i // cols) * tile, tile, tile

    @property
    def n_lights(self) -> int:
        """The RSM tiles in use (Frame.rsm_tiles): one per light, three for a hemicube (a cone over
        84 degrees, an area light's sample)."""
        return len(self.frame.rsm_tiles)

    def pool_uses(self) -> list[PoolUse]:
        """The RSM atlas's part in the frame's LightPlan (its storage made for this frame's
        tiles); none with indirect light off, whose changed tiles are forgotten (pool.py
        forget_changed: rendered again, with their lights' shadow maps, when it is back on)."""
        f = self.frame
        if not f.settings.indirect:
            self.pool.forget_changed(f.rsm_keys, f.gpu.rsm_version)
            return []
        if self._ensure(self.n_lights):
            self.pool.invalidate()
        return [PoolUse(self.pool, f.rsm_keys, f.gpu.rsm_version, f.rsm_lights)]

    def execute(self):
        f = self.frame
        s = f.settings
        self.changed = False
        plan = f.light_plan()  # (the frame's one plan for the RSM and shadow atlases: app/pool.py)
        if not s.indirect:
            f.counters["rsm_rendered"] = f.counters["rsm_lights_rendered"] = 0
            return
        keys = f.rsm_keys
        todo = plan.todo(self.pool)
        # tiles (an area-light sample's hemicube is 3) and lights, which the budget counts
        f.counters["rsm_rendered"] = len(todo)
        f.counters["rsm_lights_rendered"] = len({f.rsm_lights[i] for i in todo})
        if not todo:
            return
        self.changed = True
        tile = self.layout[2]
        self.fbo.use()
        self.ctx.enable(moderngl.DEPTH_TEST)
        self.ctx.disable(moderngl.CULL_FACE)
        for i in todo:
            rect = self.tile_rect(i)
            self.fbo.viewport = rect
            self.fbo.scissor = rect
            self.fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
            light, cutoff, parts = f.rsm_tiles[i]
            for face, axis, matrix, half in parts:
                x, y, w, h = rect
                if half is not None:  # a hemicube side face's upper half: half the tile's rows
                    y, h = (y, h // 2) if half == 0 else (y + h // 2, h - h // 2)
                self._draw_part(light, face, axis, matrix, cutoff, (x, y, w, h), half is not None)
            self.pool.mark(i, keys[i], f.gpu.rsm_version, plan.frame)
        self.fbo.scissor = None
        if self.glass_fbo is not None:
            self.glass_fbo.scissor = None
        self.ctx.disable(moderngl.DEPTH_TEST)
        for i in todo:
            rect = self.tile_rect(i)
            for a in range(3):
                raw = self.fbo.read(viewport=rect, components=4, attachment=a, dtype="f4")
                self.mirror[i, :, :, 4 * a:4 * a + 4] = np.frombuffer(raw, np.float32).reshape(tile, tile, 4)
            self.cdf[i] = luminance_cdf(self.mirror[i].reshape(-1, 12))

    def _draw_part(self, light: int, face: int, axis, matrix, cutoff: float, rect, half: bool) -> None:
        """Draw one map of a light into rect of the atlas: a whole tile, or (half) the upper half of
        a hemicube's side face in half a tile (matrix Frame.upper_half's)."""
        f = self.frame
        n_dir = len(f.dir_lights)
        x, y, w, h = rect
        self.fbo.viewport = self.fbo.scissor = rect
        if light < n_dir:
            L = f.dir_lights[light]
            texel = f.light_footprints[light] / w
            self.prog.set(light_vp=matrix, light_kind=0, light_dir=tuple(L.direction),
                          light_power=tuple(L.irradiance), light_position=(0.0, 0.0, 0.0), map_axis=tuple(L.direction),
                          spot_cone=(0.0, 1.0), spot_kind=0, texel_measure=texel * texel)
        else:
            sp = f.spots[light - n_dir]
            extent = 2.0 * math.tan(math.radians(float(spot_map_fov_deg(cutoff))) / 2)  # the map's width at distance 1
            # a texel's width and height on the plane at distance 1 (a half map spans half the height)
            measure = (extent / w) * (extent / (2 if half else 1) / h)
            # a hemicube face (a wide cone's, kind 3, or an area-light sample's, kind 1; face >= 0):
            # the profile about the light's axis, over the directions whose nearest hemicube axis
            # is this map's (each direction in one face)
            self.prog.set(light_vp=matrix, light_kind=1, light_dir=tuple(sp.direction),
                          light_power=tuple(sp.intensity), light_position=tuple(sp.position),
                          map_axis=tuple(float(v) for v in axis),
                          spot_cone=(math.cos(math.radians(sp.cutoff_deg)), math.cos(math.radians(sp.beam_deg))),
                          spot_kind=spot_kind(sp), map_face=face, texel_measure=measure)

        def per_mesh(prog, m):
            prog.set(albedo=m.albedo)
            if self.cutouts:
                prog.set(alpha_cutoff=m.alpha_cutoff)
            if self.normal_maps:
                prog.set(normal_scale=m.normal_scale)
                prog.textures(base_color=m.texture, normal_map=m.normal_map)
            else:
                prog.textures(base_color=m.texture)

        f.gpu.draw(self.prog, per_mesh)
        if self.glass_fbo is not None:
            self.glass_fbo.use()
            self.glass_fbo.viewport = self.glass_fbo.scissor = rect
            draw_glass(f, self.glass_prog, self.glass_fbo, matrix)
            self.fbo.use()

    def buffers(self) -> dict:
        """RSM flux and normal atlases as pictures for --buffers."""
        from .. import images
        from ..frame import read_texture

        if self.fbo is None or not self.frame.settings.indirect:
            return {}
        flux = read_texture(self.frame.tex["rsm_flux"])[..., :3]
        nrm = read_texture(self.frame.tex["rsm_normal"])
        cover = nrm[..., 3] > 0
        return {
            "rsm_flux": images.display(np.where(cover[..., None], flux, 0)),
            "rsm_normal": (np.where(cover[..., None], nrm[..., :3] * 0.5 + 0.5, 0) * 255 + 0.5).astype(np.uint8),
        }

    def _free(self):
        if self.fbo is not None:
            for t in self.fbo.color_attachments:
                t.release()
            self.fbo.depth_attachment.release()
            release_gl(self.ctx, self.fbo)  # (bound: a Frame whose render failed after this pass)
            if self.glass_fbo is not None:
                release_gl(self.ctx, self.glass_fbo)
        self.fbo = self.glass_fbo = None
        self.layout = None

    def release(self):
        self._free()
        super().release()
