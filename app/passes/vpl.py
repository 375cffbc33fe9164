"""VPL selection: importance-sample N texels of all RSMs by flux luminance into one GPU buffer.

Stratified over the luminance CDF with a seeded generator, so the same seed and scene give a
bit-identical VPL set. Each VPL j, drawn with probability q_j = lum_j / sum(lum), carries
flux_j / (N q_j), so the set's total flux equals the RSMs' total in expectation (exactly for
grey flux). The set is rebuilt only when an RSM it draws from was re-rendered, or N/seed changed.
"""

from __future__ import annotations

import numpy as np

from ..images import LUMA_709
from .base import Pass, upload

VPL_FLOATS = 12
# Up to this many VPLs go to the gather shaders as a uniform block (48 KiB, under the 64 KiB GL
# minimum limit), which llvmpipe reads faster than a storage buffer; more use an SSBO.
VPL_UBO_MAX = 1024


def transfer(x, n, xp, np_, eps):
    """Numpy mirror of shaders/include/vpl_transfer.glsl (broadcasting over leading axes)."""
    d = np.asarray(x, np.float64) - np.asarray(xp, np.float64)
    r2 = np.maximum(np.sum(d * d, axis=-1), eps * eps)
    a = np.maximum(np.sum(np.asarray(np_) * d, axis=-1), 0.0)
    b = np.maximum(-np.sum(np.asarray(n) * d, axis=-1), 0.0)
    return a * b / (np.pi * r2 * r2)


def luminance_cdf(texels: np.ndarray) -> np.ndarray:
    """The running sum of the texels' flux luminance (0 where uncovered) along the last but one
    axis: texels (..., m, 12) -> (..., m) float64. The RSM pass keeps one row per light's tile,
    made when the tile is re-rendered, so that drawing VPLs does not go over every texel again."""
    flux = texels[..., 0:3].astype(np.float64)
    lum = np.where(texels[..., 3] > 0, np.maximum(flux @ LUMA_709, 0.0), 0.0)
    return np.cumsum(lum, axis=-1)


def select_vpls(texels: np.ndarray, n: int, seed: int, cdf: np.ndarray | None = None) -> np.ndarray:
    """texels: (T, 12) rows of flux(3) + texel surface area (m^2, > 0 where covered), normal(4),
    position(4). Returns (n, 12) VPL rows: position + clamp radius (m), normal, weighted flux.

    cdf: luminance_cdf of the texels as L tiles of T / L texels, (L, T / L), if known. The
    stratified draws pick a tile by the tiles' totals, then a texel in it by the tile's cdf (the
    same draw as one search of the whole running sum, without a pass over all T texels: 1.8 M
    of them for 108 lights at 128 x 128)."""
    out = np.zeros((n, VPL_FLOATS), np.float32)
    if cdf is None:
        cdf = luminance_cdf(texels)[None]
    if not cdf.size:  # no lights
        return out
    totals = cdf[:, -1]
    ends = np.cumsum(totals)
    total = float(ends[-1])
    if not total > 0:
        return out
    rng = np.random.default_rng(seed)
    u = (np.arange(n) + rng.random(n)) / n * total  # increasing
    # the tile: the first whose running end is past u; the texel: the first of the tile whose
    # running sum is past the rest of u (at most its last texel with light, where rounding
    # would step past the end)
    tiles = np.minimum(np.searchsorted(ends, u, side="right"), len(ends) - 1)
    rest = u - (ends[tiles] - totals[tiles])
    idx = np.empty(n, np.int64)
    m = cdf.shape[1]
    cuts = np.flatnonzero(np.diff(tiles)) + 1
    for lo, hi in zip(np.r_[0, cuts], np.r_[cuts, n]):
        c = cdf[tiles[lo]]
        last = np.searchsorted(c, c[-1], side="left")
        idx[lo:hi] = tiles[lo] * m + np.minimum(np.searchsorted(c, rest[lo:hi], side="right"), last)
    flux = texels[idx, 0:3].astype(np.float64)
    q = np.maximum(flux @ LUMA_709, 0.0) / total  # (a drawn texel is covered and has light)
    out[:, 0:3] = texels[idx, 8:11]
    # the surface area the VPL stands for: its texel's area times the texels it represents
    # (1 / (N q)); position.w carries the radius of a disc of that area, the VPL's clamp scale
    out[:, 3] = np.sqrt(texels[idx, 3] / (n * q) / np.pi)
    out[:, 4:7] = texels[idx, 4:7]
    out[:, 8:11] = flux / (n * q)[:, None]
    out[:, 11] = 1.0
    return out


class VplPass(Pass):
    name = "vpl"
    inputs = {"rsm_flux": "RSM flux", "rsm_normal": "RSM normals", "rsm_position": "RSM positions"}
    outputs = {"vpl_buffer": "N VPLs: position, normal, weighted flux (SSBO, binding 2)"}

    def __init__(self, frame):
        super().__init__(frame)
        self.buffer = self.own(self.ctx.buffer(reserve=VPL_FLOATS * 4))
        self.vpls = np.zeros((0, VPL_FLOATS), np.float32)
        self._key = None

    def execute(self):
        f = self.frame
        s = f.settings
        f.counters["vpls_rebuilt"] = 0
        if not s.indirect:
            return
        rsm = f.passes["rsm"]
        seed = s.vpl_seed + f.vpl_seed_offset  # (the offset: another VPL set per averaged sample)
        key = (s.vpls, seed, rsm.layout)
        if not rsm.changed and key == self._key:
            return
        self._key = key
        texels = rsm.mirror[: rsm.n_lights].reshape(-1, 12)
        self.vpls = select_vpls(texels, s.vpls, seed, rsm.cdf[: rsm.n_lights])
        rows = self.vpls
        if len(rows) <= VPL_UBO_MAX:  # the uniform block is declared with VPL_UBO_MAX entries
            rows = np.zeros((VPL_UBO_MAX, VPL_FLOATS), np.float32)
            rows[: len(self.vpls)] = self.vpls
        upload(self.buffer, rows.tobytes())
        f.counters["vpls_rebuilt"] = 1

    @property
    def use_ubo(self) -> bool:
        return len(self.vpls) <= VPL_UBO_MAX

    def defines(self) -> dict:
        """Shader defines of the VPL gathers (include/vpl_gather.glsl): the buffer's binding (uniform
        block or storage buffer) and the points per invocation."""
        d = {"GATHER_POINTS": self.frame.gather_points}
        if self.use_ubo:
            d["MAX_VPLS_UBO"] = VPL_UBO_MAX
        return d

    def bind(self, program) -> None:
        """Bind the VPL buffer at binding 2 the way `program` (compiled with defines()) reads it."""
        if self.use_ubo:
            self.buffer.bind_to_uniform_block(2)
            program.glo["VplBlock"].binding = 2
        else:
            self.buffer.bind_to_storage_buffer(2)

    def buffers(self) -> dict:
        """The VPLs' positions drawn over the G-buffer albedo (--buffers)."""
        from .. import images

        f = self.frame
        if not f.settings.indirect or not len(self.vpls):
            return {}
        img = (images.srgb_encode(f.read("gbuf_albedo")[..., :3]) * 160).astype(np.uint8)
        w, h = f.size
        pix = f.view.project(self.vpls[:, 0:3], w, h)
        cam = f.view.view @ np.c_[self.vpls[:, 0:3], np.ones(len(self.vpls))].T
        pos = f.read("gbuf_position")
        for (x, y), z in zip(pix, -cam[2]):
            xi, yi = int(x), int(y)
            if 0 <= xi < w and 0 <= yi < h and z > 0:
                visible = pos[yi, xi, 3] <= 0 or z <= pos[yi, xi, 3] * 1.02 + 0.05
                img[max(yi - 1, 0):yi + 2, max(xi - 1, 0):xi + 2] = (255, 255, 0) if visible else (255, 0, 255)
        return {"vpls": img}
