"""Block shading by region division (paper 3.1.1): discontinuity weights, tile classification,
block gathering for continuous tiles, interpolation between blocks, per-pixel gathering for the rest.

Continuous T x T tiles are shaded once from their block-averaged position and normal; a pixel
takes the bilinear interpolation of the nearest compatible continuous blocks (same surface:
similar normal, on the block's plane), so no block edges show. Edge pixels (weight over the
threshold) and pixels no compatible block covers are listed compactly and shaded per pixel with
the full VPL set, with the same loop as the per-pixel reference. Dispatches: classify, block
gather, interpolate + list (pixel_list.comp), per-pixel gather (the last two write e_indirect
directly) and, with block_sky, the dome lights of the pixels the blocks cannot give them to. The
classification computes the discontinuity weights in the same dispatch (each tile's pixels and
their neighbours are read once); DiscontinuityPass computes them for edge AA without block mode,
and after a frame that took none (weights()).
"""

from __future__ import annotations

import contextlib
import math
import struct

import numpy as np

from .base import Pass, released_on_error, target

MIN_BLOCK_WEIGHT = 0.3  # tent weight a pixel needs from compatible block samples to be interpolated
PIXEL_LIST_SEGMENT = 8  # most pixels of a row per pixel_list.comp invocation (they share their 4 blocks)
EDGE_REGION = 8  # discontinuity.comp: the weights of EDGE_REGION x EDGE_REGION pixels per invocation


def edge_weights(pos: np.ndarray, nrm: np.ndarray, depth_threshold: float, normal_threshold: float,
                 edge_threshold: float) -> np.ndarray:
    """Numpy mirror of shaders/discontinuity.comp (and tile_classify.comp's weights): pos (H, W, 4)
    with view depth in w, nrm (H, W, 3)."""
    h, w, _ = pos.shape
    out = np.zeros((h, w))
    cover = pos[..., 3] > 0
    for dy, dx in ((0, 1), (0, -1), (1, 0), (-1, 0)):
        q = np.zeros_like(pos)
        nq = np.zeros_like(nrm)
        ys, yd = (slice(0, h - dy), slice(dy, h)) if dy >= 0 else (slice(-dy, h), slice(0, h + dy))
        xs, xd = (slice(0, w - dx), slice(dx, w)) if dx >= 0 else (slice(-dx, w), slice(0, w + dx))
        valid = np.zeros((h, w), bool)
        q[ys, xs] = pos[yd, xd]
        nq[ys, xs] = nrm[yd, xd]
        valid[ys, xs] = True
        with np.errstate(divide="ignore", invalid="ignore"):
            plane = np.abs(np.sum((q[..., :3] - pos[..., :3]) * nrm, axis=-1)) / (pos[..., 3] * depth_threshold)
            bend = (1 - np.sum(nrm * nq, axis=-1)) / normal_threshold
        term = np.clip(np.maximum(plane, bend), 0, 1)
        term = np.where(q[..., 3] <= 0, 1.0, term)
        out = np.where(valid & cover, np.maximum(out, term), out)
    return np.where(out > edge_threshold, out, 0.0)


def edge_thresholds(s) -> dict:
    """The uniforms of include/edges.glsl's weights (discontinuity.comp, tile_classify.comp)."""
    return dict(depth_threshold=s.depth_threshold, normal_threshold=s.normal_threshold,
                edge_threshold=s.edge_threshold)


def block_mode(s) -> bool:
    """Does the frame shade its indirect light by blocks (whose tile classification also computes
    the discontinuity weights)?"""
    return s.indirect and s.shading == "block"


class DiscontinuityPass(Pass):
    name = "discontinuity"
    inputs = {"gbuf_position": "world position + view depth", "gbuf_normal": "world normal"}
    outputs = {"edge_weight": "per-pixel discontinuity weight in [0, 1], 0 where continuous (for edge AA "
                              "without block mode, or weights() after the frame; block mode's tile "
                              "classification writes it)"}

    def __init__(self, frame):
        super().__init__(frame)
        self.prog = frame.shaders.compute("discontinuity.comp", {"TILE": EDGE_REGION})
        self.tex = None

    def resize(self, width, height):
        self.free_sized()
        self.tex = self.output_texture("edge_weight", (width, height), 1, "f4")

    def unwritten(self) -> dict[str, str]:
        return {} if self.made() else {"edge_weight": "edge AA is off and the shading is not by blocks"}

    def execute(self):
        s = self.frame.settings
        if block_mode(s) or not s.edge_aa:
            return
        self.compute()

    def weights(self) -> np.ndarray:
        """(H, W) the frame's discontinuity weights, in [0, 1]: made here, after the frame, where
        none of its passes took them (neither block mode nor edge AA: `edge_weight` was left
        unwritten), for capture --aovs and the firefly count off edges."""
        if not self.made():
            self.compute()
        return self.frame.read("edge_weight")[..., 0]

    def made(self) -> bool:
        """Does the frame make the weights: block mode's tile classification, or this pass for edge AA?"""
        s = self.frame.settings
        return block_mode(s) or s.edge_aa

    def compute(self):
        """The weights of the frame's G-buffer into `edge_weight` (execute() leaves them out where
        neither the edge AA nor block mode takes them, and block mode makes them itself)."""
        f, s = self.frame, self.frame.settings
        self.prog.set(**edge_thresholds(s))
        self.prog.textures(gbuf_position=f.tex["gbuf_position"], gbuf_normal=f.tex["gbuf_normal"])
        self.tex.bind_to_image(0, read=False, write=True)
        w, h = f.size
        self.prog.run(math.ceil(w / (8 * EDGE_REGION)), math.ceil(h / (8 * EDGE_REGION)))
        self.ctx.memory_barrier()

    def buffers(self) -> dict:
        from .. import images

        if not self.made():
            return {}
        return {"edge_weight": images.normalized(self.frame.read("edge_weight")[..., 0], 0.0, 1.0)}

class BlockShadingPass(Pass):
    name = "block_gather"
    inputs = {"gbuf_position": "world position + view depth", "gbuf_normal": "world normal",
              "vpl_buffer": "VPLs", "shadow_atlas": "(block_sky) the dome lights' shadow maps",
              "e_direct": "(block_sky) the sun + spots, from the direct pass"}
    outputs = {"edge_weight": "per-pixel discontinuity weight (DiscontinuityPass's), from the tile classification",
               "tile_position": "block sample position per tile (average of a continuous tile); w = -1 average, "
                                "1 + the sample pixel's x + 32 y in an edge tile, 0 no sample",
               "tile_normal": "block sample normal; w = 0 continuous, 0.5 edge tile with a sample, 1 edge, -1 empty",
               "block_irradiance": "indirect irradiance of each continuous block",
               "block_sky": "the dome lights' irradiance at each block sample (block_sky only)",
               "pixel_mode": "1 shaded per pixel, 0 interpolated, 0.5 interpolated but the sky per pixel, -1 empty",
               "e_indirect": "indirect irradiance (W/m^2) of every pixel",
               "e_direct": "(block_sky) the dome lights' irradiance added to the direct pass's sun + spots"}

    def __init__(self, frame):
        super().__init__(frame)
        self.classify = {}
        self.pixel_lists = {}  # sky per block or not -> pixel list program
        self.block_gathers = {}  # (VPL defines, sky per block) -> block_gather.comp
        self.pixel_gathers = {}  # VPL defines -> pixel_gather.comp
        self.list_buf = None
        self.targets = []
        self.tile_size = None
        self.n_pixels = 0
        self.n_sky_pixels = 0
        self.n_edge_tiles = 0

    def shades_sky(self) -> bool:
        """Does this pass shade the sky's dome lights this frame (per block, per pixel where it
        lists pixels), instead of the direct pass? Block mode with `block_sky` and dome lights."""
        f, s = self.frame, self.frame.settings
        if not (block_mode(s) and s.block_sky and s.direct):
            return False
        first, end = f.passes["direct"].dome_range()
        return end > first

    def unwritten(self) -> dict[str, str]:
        s, tex = self.frame.settings, self.frame.tex
        if not block_mode(s):
            why = "indirect light is off" if not s.indirect else "shading is per pixel, not by blocks"
            return {n: why for n in ("tile_position", "tile_normal", "block_irradiance", "block_sky", "pixel_mode") if n in tex}
        if not self.shades_sky() and "block_sky" in tex:
            return {"block_sky": "the sky is not shaded per block (block sky or direct light off, or no dome lights)"}
        return {}

    def _pixel_list(self, sky: bool):
        if sky not in self.pixel_lists:
            d = {"BLOCK_SKY": None} if sky else {}
            self.pixel_lists[sky] = self.frame.shaders.compute("pixel_list.comp", d)
        return self.pixel_lists[sky]

    def _classifier(self, t: int):
        if t not in self.classify:
            self.classify[t] = self.frame.shaders.compute("tile_classify.comp", {"TILE": t})
        return self.classify[t]

    def resize(self, width, height):
        self.free_sized()
        self.list_buf = self.sized(self.ctx.buffer(reserve=4 + 4 * width * height))
        self.sky_buf = self.sized(self.ctx.buffer(reserve=4 + 4 * width * height))
        self.mode_tex = self.output_texture("pixel_mode", (width, height), 1, "f4")
        self.tile_size = None

    def _ensure_tiles(self):
        f, t = self.frame, self.frame.settings.tile
        if self.tile_size == t:
            return
        for tex in self.targets:
            tex.release()
        w, h = f.size
        tiles = (math.ceil(w / t), math.ceil(h / t))
        self.targets = []
        with released_on_error(self.ctx) as made:
            targets = [made(target(self.ctx, tiles, 4, "f4")) for _ in range(4)]
        self.targets = targets
        for name, tex in zip(("tile_position", "tile_normal", "block_irradiance", "block_sky"), self.targets):
            f.tex[name] = tex
        self.tiles = tiles
        self.tile_size = t

    def execute(self):
        f, s = self.frame, self.frame.settings
        f.counters.pop("edge_pixels", None)
        f.counters.pop("sky_pixels", None)
        if not block_mode(s):
            return
        self._ensure_tiles()
        t = s.tile
        w, h = f.size
        pos, nrm, wgt = f.tex["gbuf_position"], f.tex["gbuf_normal"], f.tex["edge_weight"]
        tpos, tnrm, birr, bsky = self.targets
        sky = self.shades_sky()
        direct = f.passes["direct"]
        # 1. discontinuity weights, tile classification + block averages
        cls = self._classifier(t)
        cls.set(**edge_thresholds(s))
        cls.textures(gbuf_position=pos, gbuf_normal=nrm)
        tpos.bind_to_image(0, read=False, write=True)
        tnrm.bind_to_image(1, read=False, write=True)
        wgt.bind_to_image(2, read=False, write=True)
        cls.run(math.ceil(self.tiles[0] / 8), math.ceil(self.tiles[1] / 8))
        self.ctx.memory_barrier()
        # 2. block gather for every tile with a sample
        vpl = f.passes["vpl"]
        g = f.gather_points
        d = vpl.defines()
        key = tuple(sorted(d.items()))
        sky_key = (sky, sky and s.soft_dome_shadows)
        if (key, sky_key) not in self.block_gathers:
            bd = {**d, "BLOCK_SKY": None, **direct.sky_defines(dome=True)} if sky else d
            self.block_gathers[key, sky_key] = f.shaders.compute("block_gather.comp", bd)
        if key not in self.pixel_gathers:
            self.pixel_gathers[key] = f.shaders.compute("pixel_gather.comp", d)
        block_gather, pixel_gather = self.block_gathers[key, sky_key], self.pixel_gathers[key]
        vpl.bind(block_gather)
        block_gather.set(n_vpl=len(vpl.vpls), eps=float(s.vpl_eps), area_clamp=float(s.vpl_area_clamp))
        block_gather.textures(tile_position=tpos, tile_normal=tnrm)
        birr.bind_to_image(0, read=False, write=True)
        if sky:
            direct.bind_sky(block_gather)
            bsky.bind_to_image(1, read=False, write=True)
        with direct.sky_depths(block_gather) if sky else contextlib.nullcontext():
            block_gather.run(math.ceil(math.ceil(self.tiles[0] / g) * self.tiles[1] / 64))
        self.ctx.memory_barrier()
        # 3. every pixel the blocks can give, interpolated into e_indirect, and the compact list of
        # the rest (edges, uncovered, or steep between blocks); e_indirect starts as NaN, so a
        # pixel that neither step writes shows
        e_ind = f.tex["e_indirect"]
        f.passes["gather"].fbo.clear(float("nan"), float("nan"), float("nan"), float("nan"))
        self.list_buf.write(struct.pack("I", 0))
        self.list_buf.bind_to_storage_buffer(3)
        if sky:
            self.sky_buf.write(struct.pack("I", 0))
            self.sky_buf.bind_to_storage_buffer(4)
        plist = self._pixel_list(sky)
        plist.set(tile=t, depth_threshold=s.depth_threshold, min_block_weight=MIN_BLOCK_WEIGHT,
                  refine=float(s.block_refine))
        plist.textures(gbuf_position=pos, gbuf_normal=nrm, edge_weight=wgt, tile_position=tpos,
                       tile_normal=tnrm, block_irradiance=birr)
        self.mode_tex.bind_to_image(0, read=False, write=True)
        e_ind.bind_to_image(1, read=False, write=True)
        if sky:  # the interpolated dome light is added to the direct pass's sun + spots
            plist.textures(block_sky=bsky)
            f.tex["e_direct"].bind_to_image(2, read=True, write=True)
        seg = min(t, PIXEL_LIST_SEGMENT)
        plist.set(segment=seg)
        # segments start at t/2 + k seg (those before the first are partly left of the image)
        plist.run(math.ceil((w + seg) / (8 * seg)), math.ceil(h / 8))
        self.ctx.memory_barrier()
        # 4. per-pixel gather of the listed pixels, into e_indirect
        self.n_pixels = struct.unpack("I", self.list_buf.read(4))[0]
        if self.n_pixels:
            vpl.bind(pixel_gather)
            pixel_gather.set(n_vpl=len(vpl.vpls), eps=float(s.vpl_eps), area_clamp=float(s.vpl_area_clamp), n_pixels=int(self.n_pixels))
            pixel_gather.textures(gbuf_position=pos, gbuf_normal=nrm)
            e_ind.bind_to_image(0, read=False, write=True)
            pixel_gather.run(math.ceil(self.n_pixels / (64 * g)))
        # 5. the dome lights per pixel for the second list's pixels (those of the first list, and
        # those where only the sky changes faster than a block): a separate dispatch from step
        # 4's, whose VPL loop it would slow down (~2x, in one shader on llvmpipe)
        self.n_sky_pixels = struct.unpack("I", self.sky_buf.read(4))[0] if sky else 0
        if self.n_sky_pixels:
            list_dome = direct.dome_program(listed=True)
            direct.bind_sky(list_dome)
            direct.bind_gbuffer(list_dome)
            f.tex["e_direct"].bind_to_image(0, read=True, write=True)
            self.sky_buf.bind_to_storage_buffer(3)
            list_dome.set(n_pixels=int(self.n_sky_pixels))
            with direct.sky_depths(list_dome):
                list_dome.run(math.ceil(self.n_sky_pixels / (64 * g)))
        self.ctx.memory_barrier()
        f.counters["edge_pixels"] = int(self.n_pixels)
        if sky:
            f.counters["sky_pixels"] = int(self.n_sky_pixels)

    def tile_map(self) -> np.ndarray:
        """Per tile: 1 edge, 0 continuous, -1 empty (top row first)."""
        from ..frame import read_texture

        w = read_texture(self.targets[1])[..., 3]
        return np.where(w > 0.25, 1.0, w)

    def edge_pixel_list(self) -> np.ndarray:
        """(n, 2) pixel coordinates (x, y from the bottom, GL convention) of the per-pixel list."""
        raw = np.frombuffer(self.list_buf.read(4 * self.n_pixels, offset=4), np.uint32)
        return np.stack([raw & 0xFFFF, raw >> 16], axis=1)

    def buffers(self) -> dict:
        from .. import images

        f, s = self.frame, self.frame.settings
        if not block_mode(s):
            return {}
        frame_img = f.image().astype(np.float32) * 0.6
        tm = self.tile_map()
        t = s.tile
        big = np.repeat(np.repeat(tm, t, axis=0), t, axis=1)[: f.size[1], : f.size[0]]
        frame_img[big > 0.5] = frame_img[big > 0.5] * 0.5 + np.array([255.0, 60.0, 0.0]) * 0.5
        out = {"tile_map": frame_img.astype(np.uint8),
               "indirect_block": images.display(f.read("e_indirect")[..., :3])}
        ref = f.passes["gather"].render_reference()
        out["indirect_pixel"] = images.display(ref)
        return out

    def release(self):
        for tex in self.targets:
            tex.release()
        self.targets = []
        super().release()
