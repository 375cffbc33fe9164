"""Scene files (TOML) and bare mesh files as plain data: dataclasses and numpy arrays, no OpenGL.

Conventions (ARCHITECTURE.md): metres, Y up, linear RGB; directions point from the scene toward
the light; sun `irradiance` in W/m^2, sky `radiance` in W/sr/m^2, spot `intensity` in W/sr.
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import difflib
import io
import json
import math
import os
import re
import threading
import tomllib
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import SCENE_DIR
from . import gltf, maps
from .camera import FOV_DEG, up_along_view
from .errors import SceneError, thread_warnings
from .images import (FLOAT32_MAX, LUMA_709, LUMENS_PER_WATT, is_hdr_path, key_alpha, read_radiance, straight_alpha,
                     wide_grey)

MESH_SUFFIXES = (".glb", ".gltf", ".obj", ".ply", ".stl", ".off")
DEFAULT_ALBEDO = (0.8, 0.8, 0.8)  # a surface without a material


@dataclass
class Camera:
    position: np.ndarray
    target: np.ndarray
    up: np.ndarray
    fov_y: float  # degrees, vertical


@dataclass
class Mesh:
    """World-space triangles. albedo multiplies the texture (or vertex colours) if any."""

    name: str
    positions: np.ndarray  # (N, 3) float32, metres
    normals: np.ndarray  # (N, 3) float32, unit
    indices: np.ndarray  # (M, 3) uint32
    albedo: np.ndarray  # (3,) linear in [0, 1]
    uvs: np.ndarray | None = None  # (N, 2) float32
    colors: np.ndarray | None = None  # (N, 3) float32 linear, per-vertex albedo factor
    texture: np.ndarray | None = None  # (H, W, 4) uint8, sRGB-encoded base colour, top row first
    # glass: a thin filter with this linear RGB transmittance in [0, 1] instead of a diffuse
    # surface (not in the G-buffer or the RSMs; it tints the light and the view through it)
    transmittance: np.ndarray | None = None
    # alpha-tested cut-outs (glTF alphaMode MASK, MTL map_d): texels of `texture` with alpha under
    # this are holes (in the G-buffer, the shadow maps and the RSMs)
    alpha_cutoff: float | None = None
    # an area light: the radiance (W/sr/m^2, linear RGB) its front (normal) side emits (MTL Ke,
    # glTF emissiveFactor); the frame samples emitters into shadowed cosine spots (app/lights.py)
    emission: np.ndarray | None = None
    # the emission's texture (glTF emissiveTexture, MTL map_Ke): (H, W, 3) uint8 sRGB-encoded, top
    # row first; it multiplies `emission`
    emission_texture: np.ndarray | None = None
    # a tangent-space normal map (glTF normalTexture, MTL norm / map_Bump): (H, W, 3) uint8, linear,
    # top row first; +X along increasing u (the tangent), +Y along increasing v (toward the image's
    # top row, the OpenGL and glTF convention), +Z the surface normal. Needs uvs and tangents.
    normal_map: np.ndarray | None = None
    normal_scale: float = 1.0  # multiplies the map's X and Y (glTF normalTexture.scale, MTL -bm)
    tangents: np.ndarray | None = None  # (N, 4) float32: unit tangent along +u, w = bitangent sign
    # glTF occlusionTexture (baked ambient occlusion): (H, W) uint8, its red channel, top row first;
    # per glTF it scales the indirect light the surface receives, by 1 + strength (occlusion - 1)
    occlusion: np.ndarray | None = None
    occlusion_strength: float = 1.0
    # the file's texture sampler (glTF samplers: its base colour texture's), for all the mesh's
    # maps: {"repeat": (s, t) (False: clamp to the edge), "nearest": no filtering when magnified};
    # None: repeat and linear
    sampler: dict | None = None
    # an MTL bump (height) map not yet in use: (H, W) float32 heights in [0, 1] x its -bm, top row
    # first. Heights have no unit of their own: a [[mesh]] entry's `bump_depth` (metres of
    # displacement at height 1) turns it into normal_map (height_to_normal_map)
    height_map: np.ndarray | None = None


@dataclass
class DirectionalLight:
    direction: np.ndarray  # unit, from the scene toward the light
    irradiance: np.ndarray  # W/m^2 on a surface facing the light
    # the disc the light comes from (the sun: 0.53): > 0 gives the sun's shadows penumbrae
    # (shaders/include/dir_lights.glsl, soft_visibility); 0: a point, hard-edged (3x3 PCF)
    angular_diameter_deg: float = 0.0


@dataclass
class SpotLight:
    position: np.ndarray
    direction: np.ndarray  # unit, the way the cone points
    intensity: np.ndarray  # W/sr
    cutoff_deg: float  # half-angle where the light reaches zero
    beam_deg: float  # half-angle of full intensity
    spin_deg_per_s: float = 0.0  # rotation of `direction` about the vertical axis
    shadows: bool = False
    cosine: bool = False  # an area light's sample: a Lambertian profile (cos of the angle to the axis), no cone
    face: bool = False  # one of a point light's 6 cube faces: lights the directions whose major axis is `direction`
    radius: float = 0.0  # the emitting disc's radius (m): soft shadows when > 0 (an area light's sample: its patch)
    patch: np.ndarray | None = None  # an area light's sample: its patch of the emitter, (2, 3) half-extent vectors (m)

    def at_time(self, t: float) -> "SpotLight":
        """The spot after t seconds of spinning about +Y (through its own position)."""
        if self.spin_deg_per_s == 0.0 or t == 0.0:
            return self
        a = math.radians(self.spin_deg_per_s * t)
        c, s = math.cos(a), math.sin(a)
        d = self.direction
        nd = np.array([c * d[0] + s * d[2], d[1], -s * d[0] + c * d[2]], np.float64)
        return dataclasses.replace(self, direction=nd)


@dataclass
class Sky:
    radiance: np.ndarray | None  # uniform W/sr/m^2 (None when envmap)
    envmap: np.ndarray | None = None  # (H, W, 3) float32 equirectangular, W/sr/m^2, top row = +Y
    intensity: float = 1.0
    dome_lights: int = 32
    hemisphere: bool = True
    # an analytic sky (app/sky_model.py) made its envmap from the sun's direction: its model and
    # turbidity, so that a new sun direction can re-make it (Frame.set_sun)
    model: str | None = None
    turbidity: float = 3.0
    # `sun_from_envmap`: the map's sun was taken out as the scene's sun (app/lights.extract_sun);
    # the map as the file has it, sun included, for the path-traced reference
    source_envmap: np.ndarray | None = None
    # the envmap file's layout, [sky] projection: "angular" was made equirectangular on load
    projection: str = "latlong"

    def sample(self, dirs: np.ndarray) -> np.ndarray:
        """Radiance (..., 3) seen along unit directions (..., 3)."""
        if self.envmap is None:
            return np.broadcast_to(self.radiance, dirs.shape).astype(np.float32)
        h, w, _ = self.envmap.shape
        u, v = envmap_uv(dirs)
        x = np.clip((u * w).astype(int), 0, w - 1)
        y = np.clip((v * h).astype(int), 0, h - 1)
        return self.envmap[y, x] * self.intensity


def envmap_uv(dirs: np.ndarray):
    """Equirectangular mapping: u = 0.5 + atan2(x, -z) / 2pi, v = acos(y) / pi (v = 0 is straight up)."""
    u = 0.5 + np.arctan2(dirs[..., 0], -dirs[..., 2]) / (2 * np.pi)
    v = np.arccos(np.clip(dirs[..., 1], -1, 1)) / np.pi
    return u, v


def rotate_envmap(env: np.ndarray, degrees: float) -> np.ndarray:
    """The map turned by `degrees` about +Y: what was seen along d is seen along R_y(degrees) d
    (right-handed: +90 turns +x toward -z, seen from above counter-clockwise). By envmap_uv a
    turn by a moves every column by -a/360 of the width: whole columns are rolled, a fraction
    of one is blended linearly (each output column a mix of two, so the map's power is kept)."""
    h, w = env.shape[:2]
    shift = (float(degrees) / 360.0 * w) % w  # out[:, j] = env[:, j + shift]
    whole, frac = int(math.floor(shift)), shift - math.floor(shift)
    a = np.roll(env, -whole, axis=1)
    if frac < 1e-9:
        return np.ascontiguousarray(a)
    return ((1.0 - frac) * a + frac * np.roll(a, -1, axis=1)).astype(env.dtype)


def envmap_directions(h: int, w: int, rows: slice = slice(None)) -> tuple[np.ndarray, np.ndarray]:
    """The inverse of envmap_uv at the pixel centres of an h x w map: unit directions (h, w, 3)
    and each pixel's solid angle (h, 1) in steradians (of the rows `rows` only, if given)."""
    theta = ((np.arange(h) + 0.5) / h * np.pi)[rows]
    phi = ((np.arange(w) + 0.5) / w - 0.5) * 2 * np.pi
    st = np.sin(theta)
    dirs = np.stack(np.broadcast_arrays(st[:, None] * np.sin(phi)[None, :], np.cos(theta)[:, None],
                                        -st[:, None] * np.cos(phi)[None, :]), axis=-1)
    return dirs, (np.pi / h) * (2 * np.pi / w) * st[:, None]


ANGULAR_SUPERSAMPLE = 3  # directions per side of each equirectangular pixel an angular map is read at
# near straight behind, where the map's rim is stretched around its circle, its pixels are thinner
# across than those directions are apart (2 sin(b) / n radians b from behind, against pi / (3 n)):
# read there at more, per side, within these angles of +Z (a sun there kept within 1%)
ANGULAR_SUPERSAMPLE_BEHIND = ((30.0, 6), (6.0, 12), (2.0, 36))


def angular_uv(dirs: np.ndarray):
    """Debevec's angular map (his light probes) with its centre looking along -Z and the circle's
    edge straight behind (+Z): (u, v) in [-1, 1] (u left to right, v bottom to top) looks along
    (0, 0, -1) turned by pi sqrt(u^2 + v^2) about +Y, then by atan2(v, u) about -Z, his page's
    definition; so u = -d.x r, v = d.y r with r = acos(-d.z) / (pi sqrt(d.x^2 + d.y^2)). The image
    is mirrored as the mirror ball it comes from is: ahead at the centre, +X lies to its left
    (his formula r = acos(d.z) / ..., u = d.x r, is the same map turned 180 degrees about +Y)."""
    x, y = dirs[..., 0], dirs[..., 1]
    s = np.hypot(x, y)
    theta = np.arccos(np.clip(-dirs[..., 2], -1.0, 1.0))
    r = theta / (np.pi * np.maximum(s, 1e-12))
    # (straight ahead is the centre; straight behind, any point of the edge: (1, 0))
    return np.where(s > 1e-12, -x * r, theta / np.pi), np.where(s > 1e-12, y * r, 0.0)


def angular_circle(n: int) -> np.ndarray:
    """(n, n) bool: the pixels of an n x n angular map whose centres lie inside its circle."""
    c = (np.arange(n) + 0.5) / n * 2.0 - 1.0
    return c[None, :] ** 2 + c[:, None] ** 2 <= 1.0


def angular_to_latlong(probe: np.ndarray, supersample: int = ANGULAR_SUPERSAMPLE) -> np.ndarray:
    """An n x n angular map (angular_uv; pixels whose centres lie outside its circle ignored)
    as an n x 2n equirectangular one (envmap_uv): each pixel the solid-angle weighted mean of
    supersample^2 directions over it (more near straight behind: ANGULAR_SUPERSAMPLE_BEHIND),
    each read bilinearly from the pixels inside the circle, so that radiance x solid angle is
    kept (a sun's irradiance, the map's on a plane)."""
    n = probe.shape[0]
    inside = angular_circle(n).astype(np.float32)
    # the channels and the circle's mask side by side, in a ring of zeros (beyond the image's
    # edge is outside the circle): one bilinear read of the four, the first three divided by the
    # fourth, is the read from the pixels inside the circle alone
    lit = np.zeros((n + 2, n + 2, 4), np.float32)
    lit[1:-1, 1:-1, :3] = probe[..., :3] * inside[..., None]
    lit[1:-1, 1:-1, 3] = inside
    lit = lit.reshape(-1, 4)
    out = np.empty((n, 2 * n, 3), np.float32)
    _read_angular(lit, n, np.arange(n), np.arange(2 * n), supersample, out)
    for degrees, k in ANGULAR_SUPERSAMPLE_BEHIND:
        if k > supersample:  # straight behind is the middle row's ends: a box of +-degrees about them
            m = int(math.ceil(degrees / 180.0 * n))
            rows = np.arange(max(0, n // 2 - m), min(n, n - n // 2 + m))
            cols = np.unique(np.r_[np.arange(min(n, m)), np.arange(max(n, 2 * n - m), 2 * n)])
            _read_angular(lit, n, rows, cols, k, out)
    return out


def _read_angular(lit: np.ndarray, n: int, rows: np.ndarray, cols: np.ndarray, k: int, out: np.ndarray) -> None:
    """out[rows][:, cols] (of the n x 2n map) read from angular_to_latlong's padded probe `lit`
    ((n + 2)^2, 4), at k x k directions a pixel."""
    h, w = n, 2 * n
    pairs = np.concatenate([lit[:-1], lit[1:]], axis=1)  # each pixel and the one to its right: half the reads
    sub = (np.arange(k) + 0.5) / k
    phi = ((cols[:, None] + sub[None, :]).ravel() / w - 0.5) * 2 * np.pi  # (cols k,)
    step = max(1, (1 << 20) // (len(cols) * k * k))
    for r0 in range(0, len(rows), step):
        chunk = rows[r0:r0 + step]
        theta = (chunk[:, None] + sub[None, :]).ravel() / h * np.pi  # (chunk k,)
        st = np.sin(theta)[:, None]
        dirs = np.stack(np.broadcast_arrays(st * np.sin(phi)[None, :], np.cos(theta)[:, None],
                                            -st * np.cos(phi)[None, :]), axis=-1)
        u, v = angular_uv(dirs)
        fx, fy = (u + 1.0) * 0.5 * n + 0.5, (1.0 - v) * 0.5 * n + 0.5  # padded column, row (centres at integers)
        x0, y0 = np.clip(np.floor(fx), 0, n).astype(np.intp), np.clip(np.floor(fy), 0, n).astype(np.intp)
        tx, ty = (fx - x0).astype(np.float32)[..., None], (fy - y0).astype(np.float32)[..., None]
        at = y0 * (n + 2) + x0
        top, bottom = pairs[at], pairs[at + n + 2]
        acc = ((top[..., :4] * (1 - tx) + top[..., 4:] * tx) * (1 - ty)
               + (bottom[..., :4] * (1 - tx) + bottom[..., 4:] * tx) * ty)
        # (a direction inside the circle has a neighbour inside it: the one toward the centre)
        val = acc[..., :3] * (st[..., None] / np.maximum(acc[..., 3:], 1e-12))  # solid-angle weights
        val = val.reshape(len(chunk), k, len(cols), k, 3)
        val = sum(val[:, :, :, j] for j in range(k)).sum(axis=1)  # (a slice at a time: numpy's fastest)
        out[np.ix_(chunk, cols)] = val / st.reshape(len(chunk), k).sum(axis=1)[:, None, None] / k


@dataclass
class Keyframe:
    position: np.ndarray
    target: np.ndarray


@dataclass
class PointLight:
    position: np.ndarray
    intensity: np.ndarray  # W/sr, the same in every direction
    shadows: bool = False  # a cube of 6 shadow maps through the buffer pool (--spot-shadows: every light)


@dataclass
class Scene:
    name: str
    source: Path | None
    camera: Camera
    meshes: list[Mesh]
    sun: DirectionalLight | None = None
    sky: Sky | None = None
    spots: list[SpotLight] = field(default_factory=list)
    bench_keyframes: list[Keyframe] = field(default_factory=list)
    bench_seconds: float = 10.0
    ao_radius: float | None = None  # [ao] radius (m): the obscurance radius this scene's scale wants
    points: list[PointLight] = field(default_factory=list)
    # glTF extensions its files use that the loader does not read (most describe specular, clearcoat
    # and the like, which a Lambertian renderer has no use for); `radiance info` lists them
    ignored_gltf_extensions: list[str] = field(default_factory=list)

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo = np.min([m.positions.min(axis=0) for m in self.meshes], axis=0)
        hi = np.max([m.positions.max(axis=0) for m in self.meshes], axis=0)
        return lo.astype(np.float64), hi.astype(np.float64)

    @property
    def triangle_count(self) -> int:
        return int(sum(len(m.indices) for m in self.meshes))


# --------------------------------------------------------------------------------------------
# Schema checks: every error names the file and the key.


def _key(where: str, key: str) -> str:
    """A key's name in messages: `mesh[0].albedo`, or a top-level key's own name (`where` "")."""
    return f"{where}.{key}" if where else key


class _Checker:
    def __init__(self, path: Path):
        self.path = path
        self.ignored_gltf: set[str] = set()  # glTF extensions the scene's files use that are not read

    def fail(self, key: str, why: str):
        raise SceneError(f"{self.path}: {key}: {why}")

    def table(self, data, key: str, allowed: set[str]) -> dict:
        if isinstance(data, list) and data and all(isinstance(e, dict) for e in data):
            self.fail(key, f"expected one [{key}] table, got [[{key}]] entries: write [{key}]")
        if not isinstance(data, dict):
            self.fail(key, f"expected a table, got {type(data).__name__}")
        for k in data:
            if k not in allowed:
                self.fail(f"{key}.{k}" if key else k, f"unknown key (allowed: {', '.join(sorted(allowed))})"
                          + _unknown_key_hint(k, allowed))
        return data

    def number(self, data: dict, key: str, where: str, default=None, lo=None, hi=None, required=False, integer=False):
        if key not in data:
            if required:
                self.fail(_key(where, key), "missing")
            return default
        v = data[key]
        ok = isinstance(v, int) if integer else isinstance(v, (int, float))
        if isinstance(v, bool) or not ok:
            self.fail(_key(where, key), f"expected {'an integer' if integer else 'a number'}, got {v!r}")
        if isinstance(v, int) and abs(v) > FLOAT32_MAX:  # (TOML integers have no bound here; float() overflows)
            self.fail(_key(where, key), f"an integer of {len(str(abs(v)))} digits is beyond float32's range "
                                        f"(+-{FLOAT32_MAX:.3g}), which the GPU computes in")
        if not math.isfinite(v):
            self.fail(_key(where, key), f"{v} is not finite")
        if abs(v) > FLOAT32_MAX:
            self.fail(_key(where, key), f"{v} is beyond float32's range (+-{FLOAT32_MAX:.3g}), which the GPU computes in")
        if lo is not None and v < lo:
            self.fail(_key(where, key), f"{v} is below {lo}")
        if hi is not None and v > hi:
            self.fail(_key(where, key), f"{v} is above {hi}")
        return v

    def vec(self, data: dict, key: str, where: str, n: int = 3, default=None, lo=None, hi=None, required=False, nonzero=False):
        if key not in data:
            if required:
                self.fail(_key(where, key), "missing")
            return None if default is None else np.array(default, np.float64)
        v = data[key]
        if not isinstance(v, list) or len(v) != n or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in v):
            self.fail(_key(where, key), f"expected a list of {n} numbers, got {v!r}")
        if any(isinstance(x, int) and abs(x) > FLOAT32_MAX for x in v):  # (float() of such an int overflows)
            self.fail(_key(where, key), f"has a value beyond float32's range (+-{FLOAT32_MAX:.3g}), which the GPU "
                                        "computes in")
        a = np.array(v, np.float64)
        if not np.all(np.isfinite(a)):
            self.fail(_key(where, key), f"{v} has a non-finite value")
        if np.any(np.abs(a) > FLOAT32_MAX):
            self.fail(_key(where, key), f"{v} has a value beyond float32's range (+-{FLOAT32_MAX:.3g}), which the GPU "
                                        "computes in")
        if lo is not None and np.any(a < lo):
            self.fail(_key(where, key), f"{v} has a value below {lo}")
        if hi is not None and np.any(a > hi):
            self.fail(_key(where, key), f"{v} has a value above {hi}" + _eight_bit_hint(a, hi))
        if nonzero and np.linalg.norm(a) < 1e-12:
            self.fail(_key(where, key), "must not be the zero vector")
        return a

    def light(self, data: dict, key: str, where: str, photometric: dict, required: bool = True):
        """A light's linear RGB value in radiometric units: `key` itself (W-based RGB), or one of
        the `photometric` keys (a number: lux, cd, lm or cd/m^2) times `colour` (linear RGB,
        default white), converted through 683 lm/W so that the RGB's luminance is the number:
        rgb = colour x value x factor / (683 Y(colour)), Y = Rec. 709 luminance; factor turns the
        photometric key into the unit of `key` (1/(4 pi) for lumens of an isotropic point)."""
        given = [k for k in (key, *photometric) if k in data]
        if len(given) > 1:
            self.fail(_key(where, given[1]), f"give one of {', '.join((key, *photometric))}")
        if not given or given[0] == key:
            if "colour" in data:
                hint = "; a surface's colour is its albedo" if where.startswith("mesh") else ""
                self.fail(_key(where, "colour"), f"only with {' or '.join(photometric)} (a colour for a photometric value{hint})")
            if required and key not in data:  # (it was "missing" alone, as if the radiometric key were the only one)
                self.fail(_key(where, key), f"missing (give {key} or {' or '.join(photometric)})")
            return self.vec(data, key, where, required=required, lo=0.0)
        value = float(self.number(data, given[0], where, lo=0.0))
        colour = self.vec(data, "colour", where, default=[1.0, 1.0, 1.0], lo=0.0)
        y = float(colour @ LUMA_709)
        if y <= 0.0:
            self.fail(_key(where, "colour"), f"{colour.tolist()} has no luminance")
        return colour * value * photometric[given[0]] / (LUMENS_PER_WATT * y)

    def string(self, data: dict, key: str, where: str, choices=None, required=False):
        if key not in data:
            if required:
                self.fail(_key(where, key), "missing")
            return None
        v = data[key]
        if not isinstance(v, str):
            self.fail(_key(where, key), f"expected a string, got {v!r}")
        if choices and v not in choices:
            near = _near(v, set(choices))
            self.fail(_key(where, key), f"{v!r} is not one of {', '.join(choices)}" + (f"; did you mean {near!r}?" if near else ""))
        return v

    def name(self, data: dict, key: str, where: str):
        """A name the scene file gives (the scene's, a [[mesh]]'s): a string without control
        characters, as it is printed on one line (`radiance info`'s table, messages, bench's
        reports: a newline in it broke them)."""
        v = self.string(data, key, where)
        bad = control_characters(v or "")
        if bad:
            self.fail(_key(where, key), f"{v!r} holds the control character U+{ord(bad[0]):04X}: a name is printed "
                                        "on one line (in radiance info, messages and reports)")
        return v

    def file(self, data: dict, key: str, where: str) -> Path:
        """The file `key` names, relative to the scene file's folder (from any working directory)."""
        rel = self.string(data, key, where, required=True)
        if not rel.strip():
            self.fail(_key(where, key), "is empty (give a file name, relative to the scene file)")
        p = (self.path.parent / rel)
        try:
            st = p.stat()
        except (FileNotFoundError, NotADirectoryError):
            self.fail(_key(where, key), self._not_found(rel))
        except (OSError, ValueError) as exc:  # (a name too long, a NUL byte, a loop of links)
            self.fail(_key(where, key), f"{rel!r}: {getattr(exc, 'strerror', None) or exc}")
        if p.is_dir():
            self.fail(_key(where, key), f"{rel!r} is a directory, not a file")
        if st.st_size == 0:
            self.fail(_key(where, key), f"file {rel!r} is empty (0 bytes)")
        return p

    def _not_found(self, rel: str) -> str:
        """Where a missing file was looked for: a name that is there from the working directory read as
        one relative to the scene file's folder was said 'not found' alone."""
        if Path(rel).is_absolute():
            return f"file {rel!r} not found"
        folder = self.path.parent
        why = f"file {rel!r} not found in {folder}{os.sep} (a scene file's paths are relative to its folder)"
        try:
            here = Path(rel).is_file()
        except (OSError, ValueError):
            here = False
        if here:
            why += (f"; the working directory has it: give it as "
                    f"{Path(os.path.relpath(Path(rel).resolve(), folder.resolve())).as_posix()!r}")
        elif re.match(r"~[^/\\]*[/\\]", rel):  # (~/x, ~user/x: a shell expands them; a scene file's path is read as written)
            why += "; ~ is no home folder here: give the path from the scene file's folder, or an absolute one"
        elif re.match(r"[A-Za-z]:[\\/]", rel):
            why += "; a Windows drive path: give the path from the scene file's folder"
        elif "\\" in rel:  # (a Windows path: a backslash is a character of a name here, not a folder separator)
            slashed = rel.replace("\\", "/")
            why += (f"; a backslash is no folder separator here: give it as {slashed!r}"
                    + (", which is there" if (folder / slashed).is_file() else ""))
        return why


def _eight_bit_hint(a: np.ndarray, hi: float) -> str:
    """For a colour of 0..1 (an albedo, a transmittance) given in 8-bit values: the linear RGB they are."""
    if hi != 1.0 or len(a) != 3 or np.any(a > 255.0) or np.max(a) < 2.0:  # (1.2: an overshoot, not 8 bits)
        return ""
    return (f" (linear RGB from 0 to 1; as an 8-bit sRGB colour, {_numbers(a)} is "
            f"{_numbers(np.round(srgb_to_linear(a / 255.0), 4))})")


PRIMITIVES = ("box", "sphere", "plane")
TOP_KEYS = {"name", "camera", "mesh", "sun", "sky", "spot", "point", "bench", "ao"}
AO_KEYS = {"radius"}
CAMERA_KEYS = {"position", "target", "up", "fov_y"}
MESH_KEYS = {"file", "primitive", "size", "radius", "albedo", "transmittance", "emission", "luminance", "colour",
             "translate", "rotate_deg",
             "scale", "name", "bump_depth", "texture", "uv_scale", "normal_map"}
SUN_KEYS = {"direction", "irradiance", "illuminance", "colour", "angular_diameter_deg"}
SKY_KEYS = {"radiance", "luminance", "colour", "envmap", "intensity", "dome_lights", "hemisphere", "model", "turbidity",
            "rotate_deg", "sun_from_envmap", "projection"}
PROJECTIONS = ("latlong", "angular")  # [sky] projection: the envmap file's layout (envmap_uv, angular_uv)
SPOT_KEYS = {"position", "direction", "intensity", "luminous_intensity", "colour", "cutoff_deg", "beam_deg",
             "spin_deg_per_s", "shadows"}
POINT_KEYS = {"position", "intensity", "luminous_intensity", "luminous_power", "colour", "shadows"}
BENCH_KEYS = {"seconds", "keyframe"}
KEYFRAME_KEYS = {"position", "target"}


TABLE_KEYS = {"camera": CAMERA_KEYS, "[mesh]": MESH_KEYS, "sun": SUN_KEYS, "sky": SKY_KEYS, "[spot]": SPOT_KEYS,
              "[point]": POINT_KEYS, "bench": BENCH_KEYS, "[bench.keyframe]": KEYFRAME_KEYS, "ao": AO_KEYS}


def _misplaced_hint(k: str, top: bool = False) -> str:
    """For a key a table does not take: where it belongs, if that is elsewhere (TOML gives a key
    to the table whose header is above it, so a key meant for the top or for another table that
    is written below a header lands in that header's table). `top`: the key is at the top."""
    if k in TOP_KEYS and not top:
        return f"; {k} is a top-level key: put it above the first [table] header"
    homes = [f"[{t}]" for t, keys in TABLE_KEYS.items() if k in keys]
    return f"; {k} is a key of {' or '.join(homes)}: put it under that header" if homes else ""


def _near(k: str, keys: set[str], cutoff: float = 0.7) -> str | None:
    """The key of `keys` that `k` looks like a misspelling of (another case, a letter off,
    `color` for `colour`, the only key it begins: `beam` for `beam_deg`), or None. A `cutoff`
    over 0.7 takes only close ones, and no key for the one it begins."""
    same_case = [x for x in sorted(keys) if x.lower() == k.lower()]
    longer = [x for x in sorted(keys) if len(k) >= 3 and x.startswith(k.lower()) and cutoff <= 0.7]
    near = same_case or longer[:len(longer) == 1] or difflib.get_close_matches(k, sorted(keys), n=1, cutoff=cutoff)
    return near[0] if near else None


LIGHT_SIZE_KEYS = {"radius", "size", "area", "width", "height", "diameter"}  # a light's size, elsewhere


def _unknown_key_hint(k: str, allowed: set[str]) -> str:
    """For a key a table does not take: the key of that table it looks like a misspelling of,
    and where it belongs if that is elsewhere (_misplaced_hint); else the key of another table
    (or of the top) it looks like, and where that one goes."""
    top = allowed is TOP_KEYS
    if top and k.lower().rstrip("s") == "light":  # (glTF's and other formats' word for them all)
        return "; a scene's lights are [sun], [sky], [[spot]] and [[point]] tables, and [[mesh]] entries with an emission"
    if allowed in (SPOT_KEYS, POINT_KEYS) and k.lower() in LIGHT_SIZE_KEYS:  # (other renderers' soft lights)
        return ("; spot and point lights are points here, without a size; a light with one is a [[mesh]] with "
                "an emission (primitive = \"sphere\" and its radius, an area light)")
    elsewhere = _misplaced_hint(k, top)  # (a key of another table: a misspelling only of a near twin, radiance's irradiance)
    near = _near(k, allowed, 0.85 if elsewhere else 0.7)
    hint = (f"; did you mean {near}?" if near else "") + elsewhere
    if hint:
        return hint
    near = _near(k, set().union(TOP_KEYS, *TABLE_KEYS.values()) - allowed)
    return f"; did you mean {near}?{_misplaced_hint(near, top)}" if near else ""


DEFAULT_SUN = DirectionalLight(np.array([0.3, 1.0, 0.2]) / np.linalg.norm([0.3, 1.0, 0.2]), np.array([3.0, 2.9, 2.7]))
DEFAULT_SKY_RADIANCE = np.array([0.10, 0.12, 0.16])


def resolve_scene_path(name: str) -> Path:
    """A built-in name (`cornell`), a .toml path, or a mesh path."""
    if not name.strip():
        raise SceneError(f"{name!r}: no scene named (a built-in name, a scene .toml or a mesh file)")
    p = Path(name)
    try:
        exists = p.exists()
    except (OSError, ValueError) as exc:  # (a name too long: exists() raises for it)
        raise SceneError(f"{name}: {getattr(exc, 'strerror', None) or exc}") from None
    if p.suffix == "" and not exists:
        cand = SCENE_DIR / f"{name}.toml"
        if cand.is_file():
            return cand
        builtins = ", ".join(builtin_scenes())
        if not builtins:  # a package installed without its data (app/__init__.py's _data_dir)
            raise SceneError(f"{name}: no such scene file, and no built-in scenes are installed "
                             f"(none in {SCENE_DIR})")
        raise SceneError(f"{name}: no such scene file or built-in scene (built-ins: {builtins})")
    if not exists:
        raise SceneError(f"{name}: file not found")
    if p.is_dir():
        raise SceneError(f"{name}: is a directory, not a scene file")
    return p


def builtin_scenes() -> list[str]:
    return sorted(q.stem for q in SCENE_DIR.glob("*.toml"))


def scene_argument(scene) -> str:
    """The SCENE argument that loads `scene` again: a built-in's name (its file's path in the
    package was this machine's) unless a file or folder of that name here would be read for it
    (resolve_scene_path), else its file's path, else its name."""
    if scene.source is None:
        return scene.name
    source = Path(scene.source)
    builtin = SCENE_DIR / f"{source.stem}.toml"
    if (source.suffix == ".toml" and builtin.is_file() and source.resolve() == builtin.resolve()
            and not Path(source.stem).exists()):
        return source.stem
    return str(source)


def load_scene(name: str | Path) -> Scene:
    """Load a scene by built-in name or path (TOML scene or bare mesh file). Raises SceneError."""
    path = resolve_scene_path(str(name))
    if path.stat().st_size == 0:
        raise SceneError(f"{path}: file is empty (0 bytes)")
    if path.suffix.lower() == ".toml":
        return _load_toml(path)
    if path.suffix.lower() in MESH_SUFFIXES:
        return _load_bare_mesh(path)
    raise SceneError(f"{path}: unknown scene type {path.suffix!r} (expected .toml or one of {', '.join(MESH_SUFFIXES)})")


def peek_scene(name: str) -> tuple[str | None, bool | None]:
    """(the scene's name, whether it has a sun) as its file says them, without loading its meshes:
    the name load_scene gives it, and True with a [sun], False without (and without an envmap whose
    sun it takes out), None where only load_scene can tell (a bare mesh file, `sun_from_envmap`,
    a key it does not take: a misspelt or misplaced [sun] is named by it, not called no sun).
    A file that is empty, of no scene type, does not parse, or whose name is no string, gives
    (None, None): load_scene refuses it and says why. SceneError where the name finds no file."""
    path = resolve_scene_path(str(name))
    try:
        empty = path.stat().st_size == 0
    except OSError:
        return None, None
    if empty or path.suffix.lower() not in (".toml", *MESH_SUFFIXES):  # (refused by load_scene, in its words)
        return None, None
    if path.suffix.lower() != ".toml":
        return printable(path.stem), None
    try:
        data = tomllib.loads(toml_text(path))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError, OSError):
        return None, None
    scene_name = data.get("name", "")
    if not isinstance(scene_name, str):  # (false, 0 or [] too: load_scene refuses them, not takes the stem)
        return None, None
    scene_name = scene_name or printable(path.stem)
    sky = data.get("sky")
    if isinstance(sky, dict) and sky.get("sun_from_envmap"):
        return scene_name, None
    if not _keys_known(data):  # ([Sun], or sun = {...} under [sky]: load_scene names the key, not "no sun")
        return scene_name, None
    return scene_name, "sun" in data


def peek_lights(name: str) -> tuple[Path, list, list, list] | None:
    """(the file, its [[spot]] lights, its [[point]] lights, its emissive primitives) as its scene
    file says them, without loading its meshes (for refusals that need no GL context:
    app/passes/direct.py check_spot_maps). The emissive primitives: (name, table) of each
    primitive [[mesh]] with an emission above 0 and no transmittance (a file's mesh may be glass,
    whose emission area_light_samples leaves out); whether they emit, primitives_emit. A lower
    bound of the lights: a mesh file may bring more (glTF lights, emissive materials). None where
    only load_scene can tell (a bare mesh file, a file it refuses, a key it does not take
    anywhere in it, a light it would refuse: it says why)."""
    path = resolve_scene_path(str(name))
    if peek_scene(name)[0] is None or path.suffix.lower() != ".toml":
        return None
    c = _Checker(path)
    try:
        data = tomllib.loads(toml_text(path))
        if not _keys_known(data):  # (a key it does not take, anywhere: load_scene names it)
            return None
        spots, points = _spot_lights(c, data), _point_lights(c, data)
        meshes = data.get("mesh", [])
        emitters = [(f"mesh[{i}]", e) for i, e in enumerate(meshes if isinstance(meshes, list) else [])
                    if isinstance(e, dict) and "primitive" in e and "file" not in e and "transmittance" not in e
                    and ("emission" in e or "luminance" in e)
                    and np.any(c.light(e, "emission", "mesh", {"luminance": 1.0}, required=False) > 0)]
    except (SceneError, tomllib.TOMLDecodeError, UnicodeDecodeError, OSError, TypeError, ValueError):
        return None
    return path, spots, points, emitters


def primitives_emit(path: Path, emitters: list) -> bool:
    """Whether peek_lights' emissive primitives give area-light samples (area_light_samples: their
    float32 triangles have area and power; a 1e-6 m square 1 km out has none). It makes their
    meshes (trimesh: ~1 s to import), so only for a refusal that hangs on them. False where
    load_scene would refuse them: it says why."""
    from .lights import area_light_samples

    c = _Checker(path)
    untextured = ("texture", "normal_map", "uv_scale", "bump_depth")  # (a primitive's emission is uniform)
    try:
        meshes = [m for w, e in emitters for m in _load_mesh_entry(c, {k: v for k, v in e.items() if k not in untextured}, w)]
    except (SceneError, TypeError, ValueError):
        return False
    return bool(area_light_samples(meshes, 1))


def _keys_known(data: dict) -> bool:
    """Whether every table of a scene file is where load_scene takes it, with only keys it takes
    (TOP_KEYS, CAMERA_KEYS, ...): else load_scene refuses the file and names the key."""
    def known(table, keys: set, arrays: dict | None = None) -> bool:
        if not isinstance(table, dict) or not set(table) <= keys:
            return False
        return all(isinstance(table.get(k, []), list) and all(known(e, sub) for e in table.get(k, []))
                   for k, sub in (arrays or {}).items())

    tables = {"camera": CAMERA_KEYS, "sun": SUN_KEYS, "sky": SKY_KEYS, "ao": AO_KEYS}
    return (known(data, TOP_KEYS, {"mesh": MESH_KEYS, "spot": SPOT_KEYS, "point": POINT_KEYS})
            and all(known(data[k], keys) for k, keys in tables.items() if k in data)
            and ("bench" not in data or known(data["bench"], BENCH_KEYS, {"keyframe": KEYFRAME_KEYS})))


def _trimesh():
    """The trimesh module, imported with Ctrl-C held over the import (app.interrupts: its modules
    catch BaseException around their own imports, and a Ctrl-C there was lost)."""
    from .interrupts import held

    with held():
        import trimesh
    return trimesh


def toml_text(path: Path) -> str:
    """A scene file's text: UTF-8 whatever the locale, a byte-order mark (Windows editors write
    one) left out. OSError and UnicodeDecodeError pass on."""
    return path.read_bytes().decode("utf-8-sig")


def _load_toml(path: Path) -> Scene:
    try:
        data = tomllib.loads(toml_text(path))
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{path}: {_given_twice(toml_text(path), str(exc)) or f'malformed TOML: {exc}'}") from None
    except UnicodeDecodeError:
        raise SceneError(f"{path}: not UTF-8 text (a scene file is TOML, which is UTF-8)") from None
    except OSError as exc:
        raise SceneError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    c = _Checker(path)
    c.table(data, "", TOP_KEYS)
    for key, keys in TABLE_KEYS.items():  # the one-table ones ([[tables]]: entry by entry, below)
        if not key.startswith("[") and key in data:  # (first: `mesh = [...]` below [sun] is named as such)
            c.table(data[key], key, keys)
    name = c.name(data, "name", "") or printable(path.stem)

    camera = None  # without a [camera]: one framed on the meshes' bounds, as for a bare mesh file
    if "camera" in data:
        cam = c.table(data["camera"], "camera", CAMERA_KEYS)
        camera = Camera(
            position=c.vec(cam, "position", "camera", required=True),
            target=c.vec(cam, "target", "camera", required=True),
            up=c.vec(cam, "up", "camera", default=[0, 1, 0], nonzero=True),
            fov_y=float(c.number(cam, "fov_y", "camera", default=45.0, lo=FOV_DEG[0], hi=FOV_DEG[1])),
        )
        _looks_somewhere(c, camera.position, camera.target, "camera")
        if up_along_view(camera.target - camera.position, camera.up):
            # (a view along up has no image up: drawn with a made-up one, and refused once a camera flag was given)
            c.fail("camera.up", f"{_numbers(camera.up)} is parallel to the view direction (camera.target - "
                                f"camera.position){'' if 'up' in cam else ', the default up'}: give another up")

    mesh_list = _array(c, data, "mesh")
    if not mesh_list:
        c.fail("mesh", "at least one [[mesh]] entry is needed")
    meshes: list[Mesh] = []
    for i, entry in enumerate(mesh_list):
        meshes.extend(_load_mesh_entry(c, entry, f"mesh[{i}]"))

    sun = None
    if "sun" in data:
        s = c.table(data["sun"], "sun", SUN_KEYS)
        d = c.vec(s, "direction", "sun", required=True, nonzero=True)
        sun = DirectionalLight(d / np.linalg.norm(d), c.light(s, "irradiance", "sun", {"illuminance": 1.0}),
                               float(c.number(s, "angular_diameter_deg", "sun", default=0.0, lo=0.0, hi=20.0)))
        if "irradiance" in s:
            _warn_lux_as_watts(path, "sun", "irradiance", sun.irradiance, "illuminance", "lux")
        sky_model = isinstance(data.get("sky"), dict) and "model" in data["sky"]  # (which refuses it, below)
        if d[1] < 0.0 and not sky_model:  # (a direction written as a spot's lit floors from below)
            warnings.warn(f"{path.name}: sun.direction {_numbers(d)} points below the horizon: the sun lights the "
                          "scene from underneath (the direction is from the scene toward the sun, [0, 1, 0] overhead; "
                          "a spot's is the way it shines)", stacklevel=2)

    sky = None
    if "sky" in data:
        s = c.table(data["sky"], "sky", SKY_KEYS)
        if sum(key in s for key in ("radiance", "luminance", "envmap", "model")) > 1:
            c.fail("sky", "give one of radiance, luminance, envmap or model")
        if "colour" in s and "luminance" not in s:
            c.fail("sky.colour", "only with luminance (a colour for a photometric value)")
        k = c.number(s, "dome_lights", "sky", default=32, lo=0, hi=256, integer=True)
        hemi = s.get("hemisphere", True)
        if not isinstance(hemi, bool):
            c.fail("sky.hemisphere", f"expected true or false, got {hemi!r}")
        intensity = float(c.number(s, "intensity", "sky", default=1.0, lo=0.0))
        if "model" in s:
            from .sky_model import TURBIDITY, preetham_envmap

            if "rotate_deg" in s:
                c.fail("sky.rotate_deg", "turns an envmap; a model sky follows the [sun]'s direction")
            if "sun_from_envmap" in s:
                c.fail("sky.sun_from_envmap", "takes the sun out of an envmap; a model sky's sun is the [sun]")
            if "projection" in s:
                c.fail("sky.projection", "is an envmap file's layout; a model sky has no file")

            c.string(s, "model", "sky", choices=("preetham",))
            t = float(c.number(s, "turbidity", "sky", default=3.0, lo=TURBIDITY[0], hi=TURBIDITY[1]))
            if sun is None:
                c.fail("sky.model", "the preetham sky needs a [sun] (its direction sets the sky)")
            if sun.direction[1] <= 0.0:
                c.fail("sky.model", "the sun is at or below the horizon: the preetham sky needs it above")
            sky = Sky(None, preetham_envmap(sun.direction, t), intensity, int(k), hemi, "preetham", t)
        elif "turbidity" in s:
            c.fail("sky.turbidity", "only with model = \"preetham\"")
        elif "sun_from_envmap" in s and "envmap" not in s:
            c.fail("sky.sun_from_envmap", "takes the sun out of an envmap (there is none)")
        elif "rotate_deg" in s and "envmap" not in s:
            c.fail("sky.rotate_deg", "turns an envmap about +Y (a uniform sky has nothing to turn)")
        elif "projection" in s and "envmap" not in s:
            c.fail("sky.projection", "is the envmap file's layout (there is none)")
        elif "envmap" in s:
            projection = c.string(s, "projection", "sky", choices=PROJECTIONS) or "latlong"
            env = _load_envmap(c, c.file(s, "envmap", "sky"), projection)
            turn = c.number(s, "rotate_deg", "sky", default=0.0)
            env = rotate_envmap(env, float(turn)) if turn else env
            sky = Sky(None, env, intensity, int(k), hemi, projection=projection)
            if _flag(c, s, "sun_from_envmap", "sky"):
                if sun is not None:
                    c.fail("sky.sun_from_envmap", "the scene has a [sun]: give one or the other")
                from .lights import extract_sun

                found, rest = extract_sun(env, hemi)
                if found is None:
                    warnings.warn(f"{path.name}: sky.sun_from_envmap: no sun in the map (its brightest pixel is "
                                  "under 100 x its median); the map lights the scene as it is", stacklevel=2)
                else:
                    sun = dataclasses.replace(found, irradiance=found.irradiance * intensity)
                    sky = Sky(None, rest, intensity, int(k), hemi, source_envmap=env, projection=projection)
        else:
            rad = c.light(s, "radiance", "sky", {"luminance": 1.0}, required=False)
            if rad is None:  # (it was a black sky, its dome lights' maps rendered for nothing)
                c.fail("sky", "gives no light: give radiance, luminance, envmap or model (radiance = [0, 0, 0] for "
                              "a black sky)")
            if "radiance" in s:
                _warn_lux_as_watts(path, "sky", "radiance", rad, "luminance", "cd/m^2")
            sky = Sky(rad * intensity, None, 1.0, int(k), hemi)

    spots, points = _spot_lights(c, data), _point_lights(c, data)

    keyframes, seconds = [], 10.0
    if "bench" in data:
        b = c.table(data["bench"], "bench", BENCH_KEYS)
        if not b:  # (it was the default orbit, as without it)
            c.fail("bench", "is empty: give seconds (a lap) or [[bench.keyframe]] entries, or leave [bench] out")
        seconds = float(c.number(b, "seconds", "bench", default=10.0, lo=0.01))
        for i, kf in enumerate(_array(c, b, "keyframe", "bench.keyframe")):
            w = f"bench.keyframe[{i}]"
            kf = c.table(kf, w, KEYFRAME_KEYS)
            keyframes.append(Keyframe(c.vec(kf, "position", w, required=True), c.vec(kf, "target", w, required=True)))
            _looks_somewhere(c, keyframes[-1].position, keyframes[-1].target, w)

    ao_radius = None
    if "ao" in data:
        a = c.table(data["ao"], "ao", AO_KEYS)
        ao_radius = float(c.number(a, "radius", "ao", lo=1e-6, required=True))  # ([ao] alone was the default radius)

    lo = np.min([m.positions.min(axis=0) for m in meshes], axis=0).astype(np.float64)
    hi = np.max([m.positions.max(axis=0) for m in meshes], axis=0).astype(np.float64)
    _check_some_area(path, meshes)
    _warn_small_scene(path, float(np.max(hi - lo)), ao_radius)
    _warn_far_from_origin(path, lo, hi)
    if camera is None:
        camera = frame_bounds(lo, hi, meshes=meshes)
    for i, kf in enumerate(keyframes):  # (the bench camera has the scene camera's up: drawn with a made-up one)
        if up_along_view(kf.target - kf.position, camera.up):
            c.fail(f"bench.keyframe[{i}]", f"looks along the camera's up {_numbers(camera.up)} (target - position is "
                                           "parallel to it): move the target or give [camera] another up")
    return Scene(name, path, camera, meshes, sun, sky, spots, keyframes, seconds, ao_radius, points,
                 sorted(c.ignored_gltf))


ARRAY_TABLES = ("mesh", "spot", "point", "bench.keyframe")  # the [[tables]] of a scene file
TOML_HEADER = re.compile(r"\[\[?\s*([^\]]*?)\s*\]\]?")  # a [table] or [[array]] header line, its name


def _given_twice(text: str, message: str) -> str | None:
    """tomllib's words for a table or a key given twice ("Cannot declare ('sun',) twice",
    "Cannot overwrite a value", at a line and column, naming neither) as the table or key, its
    table and its line; None for other TOML errors."""
    m = re.fullmatch(r"Cannot (?:declare|overwrite|mutate).* \(at line (\d+), column \d+\)", message)
    lines = [x.rstrip("\r") for x in text.split("\n")]  # (TOML's lines: a U+2028 in a string is none)
    if not m or int(m.group(1)) > len(lines):
        return None
    n = _statement_start(lines, int(m.group(1)))  # (the line the error is at ends a value over several lines)
    line = lines[n - 1].split("#")[0].strip()
    header = _header(line)
    if header:
        t = header.group(1)
        if _given_inline(lines[:n - 1], t):  # (`t = [...]` or `t = {...}` above: closed to headers)
            return (f"{t}: given inline ({t} = ...) above and again as {line} at line {n}: TOML adds no header to an "
                    f"inline value; give {'each entry' if line.startswith('[[') else 'its keys'} under {line} alone")
        many = f" ([[{t}]] for each of several)" if t in ARRAY_TABLES else ""
        return f"{t}: given twice ({line} again at line {n}): TOML takes each table once, all its keys under one header{many}"
    headers = (h for h in range(n - 1, 0, -1) if _header(lines[h - 1]))
    h = next((h for h in headers if _statement_start(lines, h) == h), None)  # (not a line of a multi-line string)
    table = _header(lines[h - 1]).group(1) if h else ""
    if table in ARRAY_TABLES and lines[h - 1].lstrip().startswith("[["):  # (the entry's name: mesh[1], as elsewhere)
        entries = tomllib.loads("\n".join(lines[:n - 1]))  # (the lines above the key parse: _statement_start)
        for part in table.split("."):  # ([[bench]] entries hold [[bench.keyframe]]s of their own: named as written)
            entries = entries.get(part) if isinstance(entries, dict) else None
        table = f"{table}[{len(entries) - 1}]" if isinstance(entries, list) else table
    return f"{_key(table, _toml_key(lines[n - 1]))}: given twice (again at line {n}): TOML takes each key once in a table"


def _given_inline(lines: list[str], table: str) -> bool:
    """Whether the (parsing) TOML lines give `table` as a key's inline value (`mesh = [...]` at the
    top, `keyframe = [...]` under [bench]): a [table] or [[table]] header cannot follow that."""
    under = ""
    for k, line in enumerate(lines, 1):
        if not line.split("#")[0].strip() or not _parses("\n".join(lines[:k - 1])):
            continue  # (a comment, or a line inside a value over several lines: _statement_start)
        header = _header(line.strip())
        if header:
            under = header.group(1)
        elif "=" in line and _key(under, _toml_key(line)) == table:
            return True
    return False


def _header(line: str) -> re.Match | None:
    """TOML_HEADER's match of a line that is a [table] or [[array]] header (a comment after it
    left out), else None."""
    return TOML_HEADER.fullmatch(line.split("#")[0].strip())


def _parses(text: str) -> bool:
    try:
        tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        return False
    return True


def _statement_start(lines: list[str], n: int) -> int:
    """The line (from 1) at which the TOML statement on line n begins: the last one at or above n
    whose lines above parse (a line of a multi-line array or string has an unclosed one above)."""
    return next((k for k in range(n, 0, -1) if lines[k - 1].strip() and _parses("\n".join(lines[:k - 1]))), n)


def _toml_key(line: str) -> str:
    """The key, dotted, that a `key = value` line gives, as TOML reads it (quotes taken off; a quoted
    key may hold = or #)."""
    for i in (i for i, ch in enumerate(line) if ch == "="):
        with contextlib.suppress(tomllib.TOMLDecodeError):
            data, key = tomllib.loads(line[:i] + "= 0"), []
            while isinstance(data, dict):
                key.append(next(iter(data)))
                data = data[key[-1]]
            return ".".join(key)
    return line.split("=")[0].strip()


RADIOMETRIC_MOST = {"irradiance": (2000.0, "W/m^2", "the sun above the atmosphere gives 1361 W/m^2 over all "
                                                      "wavelengths, a clear day's ~146 here"),
                    "radiance": (500.0, "W/sr/m^2", "a clear or overcast sky's is 3-15 here")}


def _warn_lux_as_watts(path: Path, where: str, key: str, rgb: np.ndarray, photometric: str, unit: str) -> None:
    """A warning for a [sun] irradiance or a uniform [sky] radiance so far above daylight's that it
    looks like the photometric value (lux, cd/m^2) under the radiometric key: taken as W, 683 times
    too bright against the scene's other lights (the automatic exposure hides it in the picture)."""
    most, watts, why = RADIOMETRIC_MOST[key]
    y = float(rgb @ LUMA_709)
    if y > most:  # (as meant: the photometric key of the same light, which is not warned of)
        colour = "" if np.ptp(rgb) == 0.0 else f" with colour = {_numbers(rgb / np.max(rgb))}"
        warnings.warn(f"{path.name}: {where}.{key} {_numbers(rgb)} is over {most:g} {watts} ({why}): if these are "
                      f"{unit}, give {photometric} = {y:g} instead ({unit} / {LUMENS_PER_WATT:g} = {watts}); as meant, "
                      f"{photometric} = {y * LUMENS_PER_WATT:g}{colour} is the same light, without this warning", stacklevel=3)


def _numbers(v) -> str:
    return "[" + ", ".join(f"{float(x):g}" for x in v) + "]"


def _looks_somewhere(c: _Checker, position: np.ndarray, target: np.ndarray, where: str) -> None:
    """A camera (or a bench key frame) needs a direction to look in."""
    if np.linalg.norm(target - position) < 1e-9:
        c.fail(f"{where}.target", f"equals {where}.position")


def _spot_lights(c: _Checker, data: dict) -> list:
    """A scene file's [[spot]] tables as SpotLights (SceneError for a bad one)."""
    spots = []
    for w, e in _entries(c, data, "spot", SPOT_KEYS):
        d = c.vec(e, "direction", w, required=True, nonzero=True)
        cutoff = float(c.number(e, "cutoff_deg", w, default=30.0, lo=0.1, hi=89.9))
        beam = float(c.number(e, "beam_deg", w, default=cutoff * 0.8, lo=0.0))
        if beam > cutoff:
            c.fail(f"{w}.beam_deg", f"{beam} is larger than cutoff_deg {cutoff}")
        spots.append(SpotLight(
            position=c.vec(e, "position", w, required=True),
            direction=d / np.linalg.norm(d),
            intensity=c.light(e, "intensity", w, {"luminous_intensity": 1.0}),
            cutoff_deg=cutoff, beam_deg=beam,
            spin_deg_per_s=float(c.number(e, "spin_deg_per_s", w, default=0.0)),
            shadows=_flag(c, e, "shadows", w),
        ))
    return spots


def _point_lights(c: _Checker, data: dict) -> list:
    """A scene file's [[point]] tables as PointLights (SceneError for a bad one)."""
    return [PointLight(c.vec(e, "position", w, required=True),
                       c.light(e, "intensity", w, {"luminous_intensity": 1.0, "luminous_power": 1.0 / (4.0 * math.pi)}),
                       _flag(c, e, "shadows", w))
            for w, e in _entries(c, data, "point", POINT_KEYS)]


def _entries(c: _Checker, data: dict, key: str, keys: set) -> list[tuple[str, dict]]:
    """The [[key]] tables of a scene file, each checked against `keys`, with its name for errors."""
    return [(f"{key}[{i}]", c.table(e, f"{key}[{i}]", keys)) for i, e in enumerate(_array(c, data, key))]


def _array(c: _Checker, data: dict, key: str, where: str | None = None) -> list:
    """The [[where]] entries under `key` (a list; none: []). One [where] table was "expected
    [[where]] entries", or for [mesh] "at least one [[mesh]] entry is needed", under it."""
    where = where or key
    items = data.get(key, [])
    if isinstance(items, dict):
        c.fail(where, f"expected [[{where}]] entries (double brackets, one table each), got one [{where}] table: "
                      f"write [[{where}]]")
    if not isinstance(items, list):
        c.fail(where, f"expected [[{where}]] entries, got {items!r}")
    return items


def _flag(c: _Checker, e: dict, key: str, where: str, default: bool = False) -> bool:
    v = e.get(key, default)
    if not isinstance(v, bool):
        c.fail(f"{where}.{key}", f"expected true or false, got {v!r}")
    return v


def _load_bare_mesh(path: Path) -> Scene:
    c = _Checker(path)
    bare: dict = {}
    meshes = _load_mesh_file(c, path, "mesh", None, bare)
    meshes = use_height_maps(meshes, None, path)
    lo = np.min([m.positions.min(0) for m in meshes], 0)
    hi = np.max([m.positions.max(0) for m in meshes], 0)
    size = float(np.max(hi - lo))
    # glTF is in metres by its specification; OBJ, PLY and STL have no unit, and centimetre or
    # millimetre files (the classic Cornell box is 556 mm) are common
    if size > (10000.0 if path.suffix.lower() in (".glb", ".gltf") else 200.0):
        warnings.warn(f"{path.name}: {size:.4g} m across; lengths are metres here (the obscurance radius, the VPL "
                      "clamp): if the file is in centimetres or millimetres, give it a scene file with [[mesh]] "
                      "scale = [0.01, 0.01, 0.01] or [0.001, 0.001, 0.001]", stacklevel=2)
    _check_some_area(path, meshes)
    _warn_small_scene(path, size, None)
    _warn_far_from_origin(path, lo, hi, bare=True)
    camera = bare.get("camera") or frame_bounds(lo, hi, fov_y=45.0, meshes=meshes)  # the file's own camera if it has one
    suns, spots, points = gltf.lights(bare["gltf"], path)
    if len(suns) > 1:
        warnings.warn(f"{path.name}: {len(suns)} directional glTF lights: the first is the sun, the rest are left out",
                      stacklevel=2)
    if suns or spots or points or any(m.emission is not None for m in meshes):
        # the file brings its own lights: no default sun or sky
        return Scene(printable(path.stem), path, camera, meshes, suns[0] if suns else None, None, spots, points=points,
                     ignored_gltf_extensions=sorted(c.ignored_gltf))
    return Scene(printable(path.stem), path, camera, meshes, DEFAULT_SUN, Sky(DEFAULT_SKY_RADIANCE.copy(), dome_lights=32),
                 ignored_gltf_extensions=sorted(c.ignored_gltf))


SMALL_SCENE = 0.25  # m across: under this the fixed VPL clamp and obscurance radius take half the indirect light or more


def _check_some_area(path: Path, meshes: list[Mesh]) -> None:
    """SceneError when no triangle of the scene has an area (its vertices all at one point, or on
    one line): nothing would be drawn, and the small-scene warning's fixes (--vpl-eps and
    --ao-radius a hundredth and a quarter of 0 m) are values the flags refuse."""
    for m in meshes:
        if len(m.indices) and np.any(np.linalg.norm(area_vectors(m), axis=1) > 0):
            return
    n = sum(len(m.indices) for m in meshes)
    none = "its 1 triangle has no area" if n == 1 else f"none of its {n} triangles has an area"
    raise SceneError(f"{path}: {none} (every vertex at one point or on one line): nothing to draw")


def _warn_small_scene(path: Path, size: float, ao_radius: float | None) -> None:
    """A warning for a scene under SMALL_SCENE across: vpl_eps (0.05 m) clamps the 1/r^4 of
    every VPL near enough to matter (a 1 cm scene keeps 1e-5 of its indirect light), and the
    default obscurance radius (0.5 m) spans the whole scene. Both are lengths in metres; the
    fix is to scale them with the scene (or the scene with them)."""
    from .settings import DEFAULT_AO_RADIUS, Settings

    if size >= SMALL_SCENE:
        return
    fixes = [f"--vpl-eps {size / 100:.2g}"]
    if ao_radius is None or ao_radius > size / 2:
        fixes.append(f"--ao-radius {size / 4:.2g} (or a scene file's [ao] radius)")
    warnings.warn(f"{path.name}: {size:.3g} m across; the VPL clamp (vpl_eps {Settings.vpl_eps} m) and the obscurance "
                  f"radius ({DEFAULT_AO_RADIUS if ao_radius is None else ao_radius} m) are lengths for scenes of metres "
                  f"and take most of this one's indirect light away: pass {' and '.join(fixes)}, or scale the scene up "
                  "with a [[mesh]] scale", stacklevel=3)


FAR_FROM_ORIGIN = 1e-4  # float32 spacing at the scene's farthest coordinate over its size: above it, shadows speckle


def _warn_far_from_origin(path: Path, lo: np.ndarray, hi: np.ndarray, bare: bool = False) -> None:
    """A warning for a scene whose coordinates are so large against its size that float32 (the
    GPU's positions, and the shadow lookups' light-space arithmetic on them) cannot tell points a
    shadow texel apart: an 8 m scene at 1e5 m from the origin has positions 7.8 mm apart and
    acne on 1.2% of its pixels (0.1% at 1e4 m, 0.02% at 3000 m, where it does not warn: pixels
    off the scene at the origin by over 10% of its mean, 160x90). The fix is to move the scene:
    bare, the mesh file given as the scene, which has no [[mesh]] to translate it."""
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    size = float(np.max(hi - lo))
    far = float(np.max(np.abs(np.r_[lo, hi])))
    spacing = float(np.spacing(np.float32(far)))
    if not size > 0 or spacing <= FAR_FROM_ORIGIN * size:
        return
    centre = (lo + hi) / 2
    move = ", ".join(f"{-v + 0.0:.6g}" for v in centre)  # (+ 0.0: no "-0")
    how = (f"a scene file with a [[mesh]] file = {json.dumps(path.name)} and translate = [{move}], its camera and "
           "lights placed there") if bare else f"[{move}] (a [[mesh]] translate; its camera and lights with it)"
    warnings.warn(f"{path.name}: {size:.3g} m across but {far:.3g} m from the origin, where the GPU's float32 "
                  f"positions are {spacing:.2g} m apart: its shadows will speckle; move it near the origin, by "
                  f"{how}", stacklevel=3)


FACING_MARGIN = 1.5  # how many times more front-facing area -Z must show than +Z to frame from -Z


def frame_bounds(lo: np.ndarray, hi: np.ndarray, fov_y: float = 45.0, meshes=()) -> Camera:
    """A camera on +Z, a little above, that sees the whole bounding sphere; on -Z where the
    meshes' triangles (by their winding) face that way FACING_MARGIN times more than +Z: a box
    open toward -Z, as the Embree Cornell box (its camera at z < 0), was shown from its closed
    back."""
    centre = (lo + hi) / 2
    radius = max(float(np.linalg.norm(hi - lo)) / 2, 1e-3)
    dist = radius / math.sin(math.radians(fov_y) / 2) * 1.05
    direction = np.array([0.0, 0.35, 1.0])
    direction /= np.linalg.norm(direction)
    behind = direction * [1.0, 1.0, -1.0]
    if _facing_area(meshes, behind) > FACING_MARGIN * _facing_area(meshes, direction):
        direction = behind
    return Camera(centre + direction * dist, centre, np.array([0.0, 1.0, 0.0]), fov_y)


def _facing_area(meshes, d: np.ndarray) -> float:
    """The meshes' triangle area facing direction d (unit), each triangle's area x max(0, n.d)."""
    return sum(float(np.maximum(area_vectors(m) @ d, 0.0).sum()) / 2 for m in meshes)


def area_vectors(m: Mesh) -> np.ndarray:
    """(M, 3) float64: each triangle's edge cross product, along its normal by its winding, twice its area long."""
    t = np.asarray(m.positions, np.float64)[np.asarray(m.indices, np.int64).reshape(-1, 3)]
    return np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])


# --------------------------------------------------------------------------------------------
# Meshes


def _transform_matrix(c: _Checker, e: dict, where: str) -> np.ndarray:
    """The [[mesh]]'s transform: scale first, then rotate_deg about X, then Y, then Z (fixed axes,
    right-handed: [0, 90, 0] turns +x toward -z), then translate."""
    t = c.vec(e, "translate", where, default=[0, 0, 0])
    r = np.radians(c.vec(e, "rotate_deg", where, default=[0, 0, 0]))
    if "scale" in e and isinstance(e["scale"], (int, float)) and not isinstance(e["scale"], bool):
        s = np.full(3, float(c.number(e, "scale", where)))  # a number: the same on every axis
    elif "scale" in e and not (isinstance(e["scale"], list) and len(e["scale"]) == 3):
        c.fail(f"{where}.scale", f"expected a number or a list of 3 numbers, got {e['scale']!r}")
    else:
        s = c.vec(e, "scale", where, default=[1, 1, 1])
    if np.any(np.abs(s) < 1e-9):  # (a negative scale mirrors: allowed)
        c.fail(f"{where}.scale", f"{e['scale']} scales an axis to nothing (each must be at least 1e-9 in size)")
    cx, cy, cz = np.cos(r)
    sx, sy, sz = np.sin(r)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    m = np.eye(4)
    m[:3, :3] = rz @ ry @ rx @ np.diag(s)  # XYZ order: X first
    m[:3, 3] = t
    return m


def _load_mesh_entry(c: _Checker, e, where: str) -> list[Mesh]:
    e = c.table(e, where, MESH_KEYS)
    albedo = c.vec(e, "albedo", where, lo=0.0, hi=1.0)
    xf = _transform_matrix(c, e, where)
    if "file" in e and "primitive" in e:
        c.fail(where, "give either file or primitive, not both")
    if "file" not in e and "primitive" not in e:
        c.fail(where, "needs file or primitive")
    kind = c.string(e, "primitive", where, choices=PRIMITIVES) if "file" not in e else None
    for key, kinds in (("size", ("box", "plane")), ("radius", ("sphere",))):
        if key in e and kind not in kinds:  # (it was left out in silence)
            c.fail(f"{where}.{key}", f"only with primitive = {' or '.join(repr(k) for k in kinds)} "
                                     f"({'a file' if 'file' in e else repr(kind)} has no {key}; scale resizes a mesh)")
    label = c.name(e, "name", where) or None
    if "file" in e:
        meshes = _load_mesh_file(c, c.file(e, "file", where), f"{where}.file", albedo,
                                 keep_uvs=any(k in e for k in ("texture", "normal_map", "uv_scale")),
                                 textured="texture" in e, label=label)
    else:
        # a primitive has no material: under a texture its albedo is white (the image is the
        # colour, as under an MTL map_Kd without Kd), else the default albedo
        plain = albedo if albedo is not None else (1.0, 1.0, 1.0) if "texture" in e else None
        meshes = [_primitive(c, e, where, plain)]
        if label:
            meshes = [dataclasses.replace(meshes[0], name=label)]
    if "texture" in e or "uv_scale" in e or "normal_map" in e:
        meshes = _entry_texture(c, e, where, meshes)
    glass = c.vec(e, "transmittance", where, lo=0.0, hi=1.0)
    if glass is not None:
        meshes = [dataclasses.replace(m, transmittance=np.array(glass, np.float64)) for m in meshes]
    emission = c.light(e, "emission", where, {"luminance": 1.0}, required=False)
    if emission is not None:
        meshes = [dataclasses.replace(m, emission=np.array(emission, np.float64) if np.any(emission > 0) else None,
                                      emission_texture=None) for m in meshes]  # the radiance given, uniform
    depth = c.number(e, "bump_depth", where, lo=0.0) if "bump_depth" in e else None
    if depth is not None and not any(m.height_map is not None for m in meshes):
        warnings.warn(f"{where}.bump_depth: {e['file'] if 'file' in e else 'the primitive'} has no height (bump) maps",
                      stacklevel=3)
    for m in meshes:
        _check_float32(c, where, m.positions.astype(np.float64) @ xf[:3, :3].T + xf[:3, 3],
                       m.name, " after translate, rotate_deg and scale")
    meshes = [_apply_transform(m, xf) for m in meshes]
    return use_height_maps(meshes, depth, Path(e["file"]) if "file" in e else None)


def _entry_texture(c: _Checker, e: dict, where: str, meshes: list[Mesh]) -> list[Mesh]:
    """A [[mesh]]'s `texture` (an sRGB image: the base colour, x albedo), `normal_map` (a
    tangent-space normal map, OpenGL/glTF convention) and `uv_scale` (how many times they repeat
    across each texture axis) on its meshes, which need texture coordinates (planes and boxes
    have them; a sphere does not; a file its own)."""
    from PIL import Image

    scale = c.vec(e, "uv_scale", where, n=2, default=[1.0, 1.0], lo=1e-6)

    def image(key, mode):
        if key not in e:
            return None
        file = c.file(e, key, where)
        if is_hdr_path(file):  # (it was "not a readable image (UnidentifiedImageError)" of a .hdr that reads)
            c.fail(f"{where}.{key}", f"{file.name} holds radiance, not a texture: a texture is an image of display "
                                     "values (PNG, JPEG, TIFF ...), as an envmap is radiance (.hdr, .exr, .pfm, .npy)")
        try:
            with Image.open(file) as im:
                return pixels(im, mode)
        except Exception as exc:
            c.fail(f"{where}.{key}", f"{file.name}: not a readable image ({type(exc).__name__})")

    img, nmap = image("texture", "RGBA"), image("normal_map", "RGB")
    out = []
    for m in meshes:
        if m.uvs is None:
            key = next(k for k in ("texture", "normal_map", "uv_scale") if k in e)
            c.fail(f"{where}.{key}", f"{m.name}: has no texture coordinates (planes and boxes have them, spheres do not)")
        m = dataclasses.replace(m, uvs=(m.uvs * scale).astype(np.float32))
        if img is not None:
            m = dataclasses.replace(m, texture=img, alpha_cutoff=None)
        if nmap is not None:
            m = dataclasses.replace(m, normal_map=nmap, normal_scale=1.0, height_map=None,
                                    tangents=maps.tangent_frames(m.positions, m.normals, m.uvs, m.indices))
        elif m.tangents is not None:  # the uvs were scaled: the file's map's tangents again
            m = dataclasses.replace(m, tangents=maps.tangent_frames(m.positions, m.normals, m.uvs, m.indices))
        out.append(m)
    return out


def use_height_maps(meshes: list[Mesh], depth: float | None, path: Path | None) -> list[Mesh]:
    """With a bump depth (metres at height 1), each mesh's height map becomes its normal map (in
    world units, so after the mesh's transform); without one, one warning names them."""
    unused = sorted({m.name for m in meshes if m.height_map is not None})
    if depth is None:
        if unused:
            shown = ", ".join(repr(u) for u in unused[:4]) + (" ..." if len(unused) > 4 else "")
            warnings.warn(f"{path.name if path else 'mesh'}: {len(unused)} mesh(es) have height (bump) maps ({shown}), "
                          "which have no unit of their own: not used unless the scene file's [[mesh]] gives "
                          "bump_depth = M (metres of displacement at height 1)", stacklevel=3)
        return meshes
    out = []
    for m in meshes:
        if m.height_map is not None and m.uvs is not None and depth > 0:
            nm = maps.height_to_normal_map(m.height_map, depth, m.positions, m.uvs, m.indices)
            m = dataclasses.replace(m, normal_map=nm, normal_scale=1.0, height_map=None,
                                    tangents=maps.tangent_frames(m.positions, m.normals, m.uvs, m.indices))
        out.append(m)
    return out


def _check_float32(c: _Checker, key: str, p: np.ndarray, name: str, after: str = "") -> None:
    """Positions (float64) must stay finite as the float32 the GPU gets."""
    bad = int(np.count_nonzero(np.any(np.abs(p) > FLOAT32_MAX, axis=1)))
    if bad:
        c.fail(key, f"{name}: {bad} vertices are beyond float32's range (+-{FLOAT32_MAX:.3g}){after}")


def _apply_transform(m: Mesh, xf: np.ndarray) -> Mesh:
    p = m.positions.astype(np.float64) @ xf[:3, :3].T + xf[:3, 3]
    nxf = np.linalg.inv(xf[:3, :3]).T
    n = m.normals.astype(np.float64) @ nxf.T
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-20)
    idx = m.indices
    if np.linalg.det(xf[:3, :3]) < 0:  # a mirror flips the winding
        idx = idx[:, ::-1].copy()
    t = None if m.tangents is None else maps.tangent_frames(p, n, m.uvs, idx)  # the uvs' directions, transformed
    return dataclasses.replace(m, positions=p.astype(np.float32), normals=n.astype(np.float32), indices=idx,
                               tangents=t)


def _primitive(c: _Checker, e: dict, where: str, albedo) -> Mesh:
    trimesh = _trimesh()

    kind = c.string(e, "primitive", where, choices=PRIMITIVES)
    if kind == "box":
        size = c.vec(e, "size", where, default=[1, 1, 1], lo=1e-6)
        tm = trimesh.creation.box(extents=size)
        tm = _flat(tm)
    elif kind == "sphere":
        r = float(c.number(e, "radius", where, default=0.5, lo=1e-6))
        tm = trimesh.creation.icosphere(subdivisions=3, radius=r)
    else:
        size = c.vec(e, "size", where, n=2, default=[4, 4], lo=1e-6)
        sx, sz = size / 2
        v = np.array([[-sx, 0, -sz], [sx, 0, -sz], [sx, 0, sz], [-sx, 0, sz]])
        f = np.array([[0, 2, 1], [0, 3, 2]])
        tm = trimesh.Trimesh(v, f, process=False)
    normals = np.asarray(tm.vertex_normals, np.float32)
    if kind == "plane":
        normals = np.tile(np.array([0, 1, 0], np.float32), (4, 1))
    v = np.asarray(tm.vertices, np.float64)
    uvs = None if kind == "sphere" else _primitive_uvs(v, normals.astype(np.float64))
    return Mesh(kind, v.astype(np.float32), normals, np.asarray(tm.faces, np.uint32),
                np.array(albedo if albedo is not None else DEFAULT_ALBEDO, np.float64), uvs)


def _primitive_uvs(v: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Texture coordinates for a plane's or a flat box's faces: each face's extent maps to [0, 1],
    seen from outside with the image upright (+Y up on the sides; on top the image's top toward
    -Z, underneath toward +Z)."""
    uv = np.zeros((len(v), 2))
    axis = np.argmax(np.abs(n), axis=1)
    sign = np.sign(n[np.arange(len(n)), axis])
    up = np.where((axis == 1)[:, None], np.array([[0.0, 0.0, -1.0]]) * sign[:, None], np.array([[0.0, 1.0, 0.0]]))
    face_n = np.zeros_like(n)
    face_n[np.arange(len(n)), axis] = sign
    right = np.cross(up, face_n)
    for k, (r, u) in enumerate(zip(right, up)):
        uv[k] = [v[k] @ r, v[k] @ u]
    for key in set(zip(axis, sign)):  # each face (one per axis and side) spans [0, 1]
        sel = (axis == key[0]) & (sign == key[1])
        lo, hi = uv[sel].min(axis=0), uv[sel].max(axis=0)
        uv[sel] = (uv[sel] - lo) / np.maximum(hi - lo, 1e-12)
    return uv.astype(np.float32)


def _smooth_normals(v: np.ndarray, f: np.ndarray):
    """(vertices, faces, normals, source, order): normals averaged across edges under 30 degrees,
    the vertices split along sharper ones; source[i] is the input vertex that output vertex i
    copies, to carry the per-vertex attributes along, order[j] the input face of output face j
    (trimesh's smooth_shade re-indexes the vertices component by component, and reorders the
    faces by component)."""
    trimesh = _trimesh()

    tm = trimesh.graph.smooth_shade(trimesh.Trimesh(v, f, process=False), angle=math.radians(30), facet_minarea=None)
    faces = np.asarray(tm.faces, np.int64)
    parts = tm.metadata.get("original_components")
    order = np.arange(len(f)) if parts is None else np.hstack(parts).astype(np.int64)  # input face of each output face
    if len(order) != len(faces):  # (trimesh warns "face count in smooth wrong"): flat, one vertex per corner
        tm, faces, order = _flat(trimesh.Trimesh(v, f, process=False)), np.arange(f.size).reshape(-1, 3), np.arange(len(f))
    source = np.minimum(np.arange(len(tm.vertices)), len(v) - 1)  # (vertices no face uses stay where they are)
    source[faces.reshape(-1)] = f[order].reshape(-1)
    verts, normals = np.asarray(tm.vertices, np.float64), np.asarray(tm.vertex_normals, np.float64)
    # a face with a corner normal that cancelled (trimesh's are unit or zero) or faces away from it
    # (a sheet drawn from both sides on the same vertices: trimesh averages the sides to zero) gets
    # vertices of its own with its face normal; the other faces keep the smooth normals
    fn = np.cross(verts[faces[:, 1]] - verts[faces[:, 0]], verts[faces[:, 2]] - verts[faces[:, 0]])
    fn = fn / np.maximum(np.linalg.norm(fn, axis=1, keepdims=True), 1e-300)
    cn = normals[faces]
    length = np.linalg.norm(cn, axis=2)
    bad = np.any((length < 0.5) | (np.einsum("fcj,fj->fc", cn, fn) <= 0.0), axis=1) & (np.abs(fn).sum(axis=1) > 0)
    if bad.any():
        corners = faces[bad].reshape(-1)
        start = len(verts)
        verts = np.vstack([verts, verts[corners]])
        normals = np.vstack([normals, np.repeat(fn[bad], 3, axis=0)])
        source = np.concatenate([source, source[corners]])
        faces = faces.copy()
        faces[bad] = start + np.arange(len(corners)).reshape(-1, 3)
    return verts, faces, normals, source, order


def _flat(tm):
    """Unshared vertices so every face keeps its own normal (hard edges)."""
    trimesh = _trimesh()

    v = tm.vertices[tm.faces].reshape(-1, 3)
    f = np.arange(len(v)).reshape(-1, 3)
    out = trimesh.Trimesh(v, f, process=False)
    out._cache["vertex_normals"] = np.repeat(tm.face_normals, 3, axis=0)
    return out


def _load_mesh_file(c: _Checker, path: Path, key: str, albedo_override, bare: dict | None = None,
                    keep_uvs: bool = False, textured: bool = False, label: str | None = None) -> list[Mesh]:
    """The meshes of a mesh file. bare: a dict for a bare mesh file (the whole scene), which gets
    the file's own "camera" (if any) and its glTF JSON "gltf" (for its lights); in a scene
    file's [[mesh]] (bare None) the file's glTF lights are left out, with a warning. keep_uvs:
    the file's texture coordinates are kept where no map of its own is drawn (for the [[mesh]]'s
    texture, normal_map or uv_scale). textured: the [[mesh]] gives a texture, which is the
    colour of the meshes without a material (white albedo, as on a primitive). label: the
    [[mesh]]'s name, which names its meshes (mesh_names)."""
    trimesh = _trimesh()

    if path.suffix.lower() not in MESH_SUFFIXES:
        c.fail(key, f"{path.name}: unsupported mesh type {path.suffix!r} (use one of {', '.join(MESH_SUFFIXES)})")
    try:
        doc = gltf.read_json(path)
    except ValueError as exc:
        c.fail(key, f"{path.name}: {exc}")
    used = doc.get("extensionsUsed") if isinstance(doc.get("extensionsUsed"), list) else []
    c.ignored_gltf |= {str(e) for e in used if e not in gltf.GLTF_EXTENSIONS_READ}
    required = doc.get("extensionsRequired") if isinstance(doc.get("extensionsRequired"), list) else []
    missing = [str(e) for e in required if e not in gltf.GLTF_EXTENSIONS_READ]
    if missing:
        hint = " (compressed: decompress it first, e.g. with glTF-Transform)" if set(missing) & gltf.GLTF_COMPRESSION else ""
        c.fail(key, f"{path.name}: requires glTF extension{'s' if len(missing) > 1 else ''} {', '.join(missing)}, "
                    f"which this loader does not read{hint}")
    buffers = gltf.Buffers(path, doc)  # (each buffer read or decoded once for the three)
    try:
        if doc:
            gltf.check(path, doc, buffers)
        prepared, dropped = gltf.for_trimesh(path, doc, buffers) if doc else (None, [])
    except ValueError as exc:
        c.fail(key, f"{path.name}: {exc}")
    warned = gltf.warn_unreadable_images(path, doc, buffers)
    del buffers  # (its buffers, a GLB's whole binary chunk when an image is in it: not held while trimesh reads the file)
    obj = path.read_bytes() if path.suffix.lower() == ".obj" else None  # (read once: libraries, checks, trimesh)
    libs, usemtl = _mtl_libraries(path, obj) if obj is not None else ([], set())
    with thread_warnings():  # (trimesh's own warnings: what matters is said below; not another thread's)
        try:
            fixed = _obj_checked(obj) if obj is not None else None
        except ValueError as exc:
            c.fail(key, f"{path.name}: {exc}")
        parsed, part_materials = [], {}
        try:
            if prepared is not None:  # the file's JSON with what trimesh reads wrongly put right (see there)
                loaded = trimesh.load(io.BytesIO(prepared), file_type=path.suffix.lower()[1:], process=False,
                                      resolver=trimesh.resolvers.FilePathResolver(str(path)))
            elif path.suffix.lower() == ".obj":
                with _obj_faces_parsed(_obj_coloured(fixed)) as parsed, _obj_part_materials() as part_materials:
                    loaded = trimesh.load(io.BytesIO(as_utf8(_obj_smoothing_groups(fixed))),
                                          file_type="obj", process=False, resolver=_obj_resolver(path, libs))
            else:
                loaded = trimesh.load(str(path), process=False)
        except Exception as exc:  # trimesh raises many types for a broken file; the message says why
            where = _obj_number_error(obj) if obj is not None else None
            if (path.suffix.lower() == ".ply" and isinstance(exc, KeyError) and exc.args
                    and exc.args[0] in ("x", "y", "z")):  # (trimesh's whole message: "'y'")
                where = f"its vertices have no {exc.args[0]!r} property (a PLY's vertex element needs x, y and z)"
            c.fail(key, f"{path.name}: {where}" if where else
                   f"{path.name}: cannot be read as a mesh ({type(exc).__name__}: {exc})")
    try:
        statements = list(_mtl_statements(path, libs)) if obj is not None else []  # (each library read once)
    except ValueError as exc:  # (as the OBJ's own errors: the scene file's mesh entry named, not the OBJ's full path)
        c.fail(key, f"{path.name}: {exc}")
    _warn_missing_materials(path, libs, usemtl, statements)
    _drop_unreadable_images(loaded, path, warned)
    if path.suffix.lower() == ".ply" and isinstance(loaded, trimesh.Trimesh):
        # trimesh reads a text PLY that ends early as the elements it has, in silence
        declared = _ply_elements(path)
        got = {"vertex": (len(loaded.vertices), "vertices"), "face": (len(loaded.faces), "faces")}
        if any(n < declared.get(k, 0) for k, (n, _) in got.items()):
            c.fail(key, f"{path.name}: truncated: " + " and ".join(f"{n} of the {declared[k]} {name}"
                                                                     for k, (n, name) in got.items() if k in declared)
                   + " its header declares")
    if path.suffix.lower() == ".ply" and isinstance(loaded, trimesh.Trimesh):
        _ply_face_colours_per_triangle(loaded)
        _ply_split_concave_quads(loaded, _ply_elements(path).get("face"))
    if path.suffix.lower() == ".stl":
        declared, got = _stl_triangles(path)
        # (trimesh reads such a file as one without faces; a text STL it reads is not one)
        if declared is not None and got < declared and not len(getattr(loaded, "faces", ())):
            c.fail(key, f"{path.name}: truncated: {got} of the {declared} triangles its binary STL header declares")
    if bare is not None:
        cam = _file_camera(gltf.camera(doc, path))
        if cam is not None:
            bare["camera"] = cam
    if isinstance(loaded, trimesh.Scene):
        # Scene.dump() copies without the cache and so drops the file's normals: apply the node
        # transforms ourselves, normals included
        parts = []
        part_names = _obj_part_names(loaded, part_materials) if path.suffix.lower() == ".obj" else {}
        part_materials.clear()  # (its vertices: the whole file's, not held while the parts are converted)
        for node in loaded.graph.nodes_geometry:
            xf, geom_name = loaded.graph[node]
            src = loaded.geometry[geom_name]
            if not isinstance(src, trimesh.Trimesh):  # points, lines
                dropped.append(f"{geom_name!r} ({_NOT_TRIANGLES.get(type(src).__name__, type(src).__name__)})")
                continue
            g = src.copy(include_cache=True)
            attrs = getattr(src.visual, "vertex_attributes", None)
            if attrs is not None and "color" in attrs and "color" not in g.visual.vertex_attributes:
                g.visual.vertex_attributes["color"] = attrs["color"]  # (glTF COLOR_0: copy() drops it)
            if not np.allclose(xf, np.eye(4)):
                had = "vertex_normals" in g._cache.cache
                normals = np.asarray(g.vertex_normals) if had else None
                g.vertices = trimesh.transform_points(g.vertices, xf)
                if np.linalg.det(xf[:3, :3]) < 0:  # glTF: a mirroring node reverses the winding
                    g.faces = g.faces[:, ::-1]
                if had:
                    n = normals @ np.linalg.inv(xf[:3, :3])
                    g._cache["vertex_normals"] = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-20)
            g.metadata.setdefault("name", part_names.get(geom_name, geom_name))
            parts.append(g)
    elif isinstance(loaded, trimesh.Trimesh):
        parts = [loaded]
    else:
        parts = []
        dropped.append(f"{path.name!r} ({_NOT_TRIANGLES.get(type(loaded).__name__, type(loaded).__name__)})")
    if fixed is not None:
        # an OBJ's `l` and `p` statements and free-form curves and surfaces: trimesh leaves them
        # out in silence, and reads a file of nothing else as a point cloud of its vertices
        # ("only ... (points)" for lines)
        import re

        found = re.findall(rb"\n[ \t]*(l|p|curv|surf)[ \t]", b"\n" + fixed)
        elements = [f"`{k.decode()}` ({name}) x {found.count(k)}" for k, name in (
            (b"l", "lines"), (b"p", "points"), (b"curv", "free-form curves"), (b"surf", "free-form surfaces")) if k in found]
        dropped = elements if elements and not any(len(tm.faces) for tm in parts) else dropped + elements
    shown = ", ".join(dropped[:6]) + (" ..." if len(dropped) > 6 else "")
    if dropped and any(len(tm.faces) for tm in parts):
        warnings.warn(f"{path.name}: {len(dropped)} part(s) are not triangles and are left out: {shown}", stacklevel=3)
    if bare is not None:
        bare["gltf"] = doc
    elif gltf.light_list(doc):
        warnings.warn(f"{path.name}: {len(gltf.light_list(doc))} glTF light(s) (KHR_lights_punctual) are not read in "
                      "a scene file's [[mesh]]: give the scene its lights there ([sun], [[spot]], [[point]])", stacklevel=3)
    gltf_ext = gltf.material_extensions(doc)
    mtl_ext = _mtl_texture_options(path, statements)
    obj_colours = _obj_vertex_colours(fixed) if fixed is not None and any(
        getattr(tm.visual, "kind", None) != "vertex" for tm in parts) else None
    if obj_colours is not None:
        obj_colours = (*obj_colours, {"faces": parsed})
    kept = [(i, tm) for i, tm in enumerate(parts) if len(tm.faces)]
    names = mesh_names([str(tm.metadata.get("name", "")) or f"{path.stem}[{i}]" for i, tm in kept], label)
    meshes = [_convert(c, tm, path, key, albedo_override, name, gltf_ext, mtl_ext, keep_uvs, textured,
                       gltf.made_material_name(doc, gltf.NO_MATERIAL), obj_colours, several=len(kept) > 1)
              for (_, tm), name in zip(kept, names)]
    if not meshes and gltf.unplaced_meshes(doc):
        n = len(gltf._list(doc, "meshes"))
        c.fail(key, f"{path.name}: has {n} mesh{'es' if n > 1 else ''} but no node of its scene places one (glTF "
                    "draws the meshes of the scene's nodes): nothing to draw")
    if not meshes:
        c.fail(key, f"{path.name}: has no triangles (" + (f"only {shown}" if dropped else "no faces") + ")")
    return meshes


MATERIAL_IMAGES = {"image": "map_Kd", "baseColorTexture": "baseColorTexture", "normalTexture": "normalTexture",
                   "emissiveTexture": "emissiveTexture", "occlusionTexture": "occlusionTexture"}  # trimesh's: the file's


def _drop_unreadable_images(loaded, path: Path, warned: set) -> None:
    """trimesh opens a material's images without reading their pixels: one that is truncated or
    corrupt past its header fails only when they are first read, deep in PIL. Each is read
    here; one that fails is left out, with a warning (drawn as a viewer would: untextured)
    unless its material is in `warned` (gltf.warn_unreadable_images has named it)."""
    trimesh = _trimesh()

    geometry = loaded.geometry.values() if isinstance(loaded, trimesh.Scene) else [loaded]
    done = set()
    for g in geometry:
        mat = getattr(getattr(g, "visual", None), "material", None)
        for attr, slot in MATERIAL_IMAGES.items():
            img = getattr(mat, attr, None)
            if img is None or not hasattr(img, "load") or id(img) in done:
                continue
            done.add(id(img))
            try:
                img.load()
            except Exception as exc:  # (PIL raises OSError, SyntaxError, ValueError ... for broken data)
                setattr(mat, attr, None)
                if getattr(mat, "name", None) not in warned:
                    warnings.warn(f"{path.name}: material {getattr(mat, 'name', None) or '?'!r}: its {slot} image "
                                  f"cannot be read ({type(exc).__name__}: {exc}): drawn without it", stacklevel=3)


def _ply_face_colours_per_triangle(tm) -> None:
    """A PLY's colours per face given to the triangles trimesh splits its quads and larger
    polygons into (it keeps one colour per face of the file, which then matched no triangle and
    was left out: the default albedo), in trimesh's order: the triangles, then the quads' first
    halves, their second halves, the larger polygons' fans (geometry.triangulate_quads)."""
    visual, raw = tm.visual, (tm.metadata.get("_ply_raw") or {}).get("face", {}).get("data")
    if getattr(visual, "kind", None) != "face" or not isinstance(raw, dict):
        return
    colours = np.asarray(visual.face_colors)
    corners = next((raw[k] for k in ("vertex_indices", "vertex_index") if k in raw), None)
    if corners is None or len(colours) != len(corners) or len(colours) == len(tm.faces):
        return
    lengths = np.array([len(c) for c in corners])
    face = np.arange(len(lengths))
    source = np.concatenate([face[lengths == 3], face[lengths == 4], face[lengths == 4],
                             np.repeat(face[lengths > 4], np.maximum(lengths[lengths > 4] - 2, 0))])
    if len(source) == len(tm.faces):
        visual.face_colors = colours[source]


def _ply_split_concave_quads(tm, declared: int | None) -> None:
    """A PLY of quads alone, each split along its other diagonal where it is concave at its
    second or fourth corner: trimesh splits the n quads q as q[:, [0, 1, 2]] for its first n
    triangles and q[:, [2, 3, 0]] for the next n (which this recognises, with the header's
    `declared` face count n, and otherwise leaves the mesh as it is: a PLY of triangles, which
    may come in that order, or of triangles and quads is left as trimesh split it), which for
    such a quad covers what is outside it and reverses the winding there (as for an OBJ's quads,
    _obj_has_concave_polygon). A quad convex in its plane whose halves face apart (bent by more
    than 90 degrees along its 0-2 diagonal) stays too, as in an OBJ."""
    f = np.asarray(tm.faces)
    n = len(f) // 2
    if n == 0 or declared != n or len(f) % 2 or not (np.array_equal(f[n:, 0], f[:n, 2])
                                                     and np.array_equal(f[n:, 2], f[:n, 0])):
        return
    q = np.concatenate([f[:n], f[n:, 1:2]], axis=1)
    p = np.asarray(tm.vertices, np.float64)[q]
    bad = _quads_folded(p)
    bad[bad] = _reflex_corners(p[bad])[:, [1, 3]].any(axis=1)
    if not bad.any():
        return
    had = "vertex_normals" in tm._cache.cache
    normals = np.asarray(tm.vertex_normals) if had else None
    out = f.copy()
    out[:n][bad], out[n:][bad] = q[bad][:, [1, 2, 3]], q[bad][:, [3, 0, 1]]
    tm.faces = out
    if had:  # (setting the faces clears the file's normals from trimesh's cache)
        tm._cache["vertex_normals"] = normals


def _stl_triangles(path: Path) -> tuple[int | None, int]:
    """(the triangle count a binary STL's header declares, how many whole ones follow it);
    (None, 0) for a text STL ("solid" at the start, after any blanks or byte order mark, and a
    "facet" near it or "endsolid" at the end)."""
    size = path.stat().st_size
    with open(path, "rb") as fh:
        head = fh.read(4096)
        fh.seek(max(size - 256, 0))
        tail = fh.read()
    text = head.removeprefix(UTF8_BOM).lstrip()[:5].lower() == b"solid" and (b"facet" in head or b"endsolid" in tail)
    if size < 84 or text:
        return None, 0
    return int(np.frombuffer(head[80:84], "<u4")[0]), (size - 84) // 50


def _ply_elements(path: Path) -> dict[str, int]:
    """A PLY header's element counts ({"vertex": N, "face": M, ...}); {} when it has none."""
    out = {}
    with open(path, "rb") as fh:
        for raw in fh:
            parts = raw.split()
            if parts[:1] == [b"end_header"]:
                break
            if len(parts) == 3 and parts[0] == b"element" and parts[2].isdigit():
                out[parts[1].decode("latin-1")] = int(parts[2])
    return out


_NOT_TRIANGLES = {"PointCloud": "points", "Path3D": "lines", "Path2D": "lines"}  # trimesh's geometry that is not a mesh


def _file_camera(found: tuple[np.ndarray, float] | None) -> Camera | None:
    """The camera a file brings (gltf.camera: a glTF perspective camera node's world matrix and
    vertical field of view; one whose transform is not finite or scales it to nothing was passed
    over there): it looks down its node's -Z with +Y up."""
    if found is None:
        return None
    xf, fov_y = found
    forward = -xf[:3, 2] / max(np.linalg.norm(xf[:3, 2]), 1e-12)
    up = xf[:3, 1] / max(np.linalg.norm(xf[:3, 1]), 1e-12)
    pos = xf[:3, 3]
    return Camera(pos, pos + forward, up, fov_y)


OBJ_ELEMENTS = {b"v": 0, b"vt": 1, b"vn": 2}  # what face references index (1-based), by field of "v/vt/vn"
OBJ_REF_NAMES = (("vertex", "vertices"), ("texture coordinate (vt)", "texture coordinates"), ("normal (vn)", "normals"))


def _obj_checked(data: bytes) -> bytes:
    """An OBJ's text (`data`, the file's bytes) made what trimesh 5.2 reads right (the file's,
    byte order mark dropped, when it needs nothing else); ValueError ("line N: ...",
    _obj_index_error) for a face that refers to what is not there, which trimesh drops or reads
    as other vertices in silence.

    What is put right: trimesh skips `v<TAB>x y z` lines, resolves `f -4 -3 -2 -1` against
    the file's total vertex count instead of the count so far (the OBJ specification; the
    McGuire archive's Cornell box has both) and fails on a comment after a vertex or a face
    (`f 1 2 3 # quad half`), skips indented statements (`  v 1 0 0`) and reads a file with
    classic Mac OS line ends (CR alone, in all or some of its lines) as one line, and a statement
    led by a form feed or vertical tab as none, which tinyobjloader and Blender read. Relative
    indices are made absolute, tabs (and form feeds and vertical tabs) spaces, such comments and
    indents dropped (and a usemtl name's runs of spaces made one, as trimesh reads
    newmtl names).
    """
    import re

    wide = _wide_encoding(data)
    if wide:  # (Notepad's "Unicode": trimesh read no statement of it, "has no triangles (no faces)")
        raise ValueError(f"the file is {wide} text: OBJ is read as UTF-8 (or Latin-1); save it as UTF-8")
    data = data.removeprefix(UTF8_BOM)  # (trimesh reads it as part of the first statement)
    # classic Mac OS line ends (CR alone), in all the file or in some lines of it: trimesh ends a
    # line at "\n" only, the rewrite below (bytes.splitlines) at each of them
    cr_alone = re.search(rb"\r(?!\n)", data) is not None
    if cr_alone:
        data = data.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    # as trimesh reads it: a statement after each "\n", a line that ends in a backslash joined to the next
    text = b"\n" + _obj_joined(data.replace(b"\r\n", b"\n"))
    two = rb"\n[ \t\v\f]*v(?:[ \t\v\f]+[^ \t\v\f\r\n#]+){0,2}[ \t\v\f]*(?=[\r\n#]|$)"
    short = re.search(two, text)
    if short:  # trimesh makes every vertex of the file 2-D (positions of shape (N, 2)) and fails later
        # (its line as an editor shows it: the text's lines are the continued ones joined)
        number = next((n for n, statement in _obj_statements(data) if re.match(two, b"\n" + statement)),
                      text[:short.start() + 1].count(b"\n"))
        raise ValueError(f"line {number}: {short.group().strip().decode('latin-1')[:60]!r}: a vertex needs x, y and z")
    fixed = None
    # (tabs, vertical tabs and form feeds are whitespace to bytes.split, as to tinyobjloader and
    # Blender; to trimesh they are part of a word: `\ff 1 2 9` was no face, its index unchecked)
    # (a relative index: after a reference's space or slash, the first one's too: `p -1` and
    # `f -1 2 3` were left to trimesh and failed, "a face index is out of range")
    if (cr_alone or re.search(rb"[\t\v\f]", data) or b"\n " in text or re.search(rb"\n[flp](?: [^\n]*)?[ /]-", text)
            or re.search(rb"\n(?:v[tn]?|[flp])[ \t][^\n#]*#", text)
            or re.search(rb"\nusemtl [^\n]*\S  +\S", text)):  # (a material name of two spaces in a row: one)
        fixed = _obj_rewritten(data)
        text = b"\n" + _obj_joined(fixed)
    if not _obj_indices_in_range(text):
        raise ValueError(_obj_index_error(data) or "a face index is out of range")
    out = data if fixed is None else fixed
    positions = _obj_positions(text) if re.search(rb"\n[ \t]*f[ \t]+(?:[^ \t\n]+[ \t]+){3}[^ \t\n#]", text) else None
    if positions is not None and _obj_has_concave_polygon(text, positions):
        out = _obj_split_concave(out, positions)
    return out


def _obj_rewritten(data: bytes) -> bytes:
    """OBJ text (`data`, no CR alone in it) as _obj_checked gives it trimesh: its lines
    (continued ones joined, _obj_joined; bytes.splitlines) each as its words (bytes.split) joined
    by one space; of a `v`, `vt`, `vn`, `f`, `l` or `p` statement, a comment after its data left
    out; a relative (negative) index of the first three fields of a face, line or point reference
    made absolute by the count of its kind so far. The whitespace and comments by bytes
    operations over the whole text, the indices over numpy (a Python pass over the lines was
    ~10 s of a 1M-triangle file's ~24 s load)."""
    import re

    text = b"\n" + _obj_joined(data).replace(b"\r\n", b"\n")  # (each CR is one of a CR LF: splitlines' line ends)
    text = text.translate(_OBJ_SPACES_AS_ONE)  # (tab, vertical tab, form feed: bytes.split's whitespace)
    while b"  " in text:
        text = text.replace(b"  ", b" ")
    text = text.replace(b"\n ", b"\n")
    if b"#" in text:  # a comment after a statement's data (no number or index holds a "#"): out
        a = np.frombuffer(text, np.uint8)
        hashes, ends = np.flatnonzero(a == 35), np.flatnonzero(a == 10)  # (text starts with a "\n")
        line = np.searchsorted(ends, hashes) - 1  # (the "\n" before each "#")
        first = np.concatenate([[True], line[1:] != line[:-1]])
        hashes, line = hashes[first], line[first]
        b0, b1, b2 = (a[np.minimum(ends[line] + k, len(a) - 1)] for k in (1, 2, 3))
        element = (np.isin(b0, np.frombuffer(b"vflp", np.uint8)) & (b1 == 32)
                   | (b0 == ord("v")) & np.isin(b1, np.frombuffer(b"tn", np.uint8)) & (b2 == 32))
        cut = np.zeros(len(a) + 1, np.int8)
        cut[hashes[element]] += 1
        cut[np.append(ends, len(a))[line[element] + 1]] -= 1
        text = a[np.cumsum(cut[:-1], dtype=np.int8) == 0].tobytes()
    text = text.replace(b" \n", b"\n")
    text = (text[:-1] if text.endswith(b" ") else text)[1:]
    text = text[:-1] if text.endswith(b"\n") else text
    if not re.search(rb"(?:^|\n)[flp](?: [^\n]*)?[ /]-", text):
        return text
    pieces, before, at = [], np.zeros(3, np.int64), 0
    while at <= len(text):  # (in pieces of whole lines: numpy over arrays the cache holds, 2x faster on 60 MB)
        end = text.find(b"\n", min(at + _OBJ_PIECE, len(text)))
        end = len(text) if end < 0 else end
        piece, before = _obj_absolute(text[at:end], before)
        pieces.append(piece)
        at = end + 1
    return b"\n".join(pieces)


def _obj_absolute(text: bytes, before: np.ndarray) -> tuple[bytes, np.ndarray]:
    """(OBJ text as _obj_rewritten makes it, its relative indices made absolute (`before`: the
    count of vertices, texture coordinates and normals before it), those counts after it)."""
    a = np.frombuffer(text + b"\n", np.uint8)
    ends = np.flatnonzero(a == 10)  # (each line's "\n", the last one's too)
    starts = np.concatenate([[0], ends[:-1] + 1])
    first, second = a[starts], a[np.minimum(starts + 1, len(a) - 1)]
    third = a[np.minimum(starts + 2, len(a) - 1)]
    one, two = second == 32, (third == 32) | (third == 10)
    kinds = ((first == ord("v")) & (one | (second == 10)), (first == ord("v")) & (second == ord("t")) & two,
             (first == ord("v")) & (second == ord("n")) & two)
    counts = np.stack([np.cumsum(k) - k for k in kinds]) + before[:, None]
    after_all = before + [int(k.sum()) for k in kinds]
    # a "-" that starts one of the first three fields of a reference of a face, line or point
    minus = np.flatnonzero(a == 45)
    line = np.searchsorted(ends, minus)
    face = np.isin(first[line], np.frombuffer(b"flp", np.uint8)) & one[line]
    minus, line = minus[face], line[face]
    minus_before = a[minus - 1]
    keep = (minus_before == 32) | (minus_before == ord("/"))
    minus, line = minus[keep], line[keep]
    delimiters = np.flatnonzero((a == 32) | (a == 10))
    after = np.searchsorted(delimiters, minus)
    word_start, word_end = delimiters[after - 1] + 1, delimiters[after]
    slashes = np.flatnonzero(a == ord("/"))
    next_slash = np.searchsorted(slashes, minus)
    field = next_slash - np.searchsorted(slashes, word_start)
    field_end = np.minimum(np.append(slashes, len(a))[next_slash], word_end)
    value, plain = _obj_numbers(a, minus + 1, field_end)
    wide = np.flatnonzero(~plain & (field_end - minus > 19) & (field < 3))  # (of more digits than an int64 holds)
    wide = wide[[a[m + 1:e].tobytes().isdigit() for m, e in zip(minus[wide], field_end[wide])]]
    plain &= field < 3
    if len(wide):  # (their absolute indices as Python writes them)
        big = np.array([b"%d" % (int(counts[field[k], line[k]]) + 1 - int(a[minus[k] + 1:field_end[k]].tobytes()))
                        for k in wide])
    both = np.flatnonzero(plain) if not len(wide) else np.union1d(np.flatnonzero(plain), wide)
    m, e = minus[both], field_end[both]
    absolute = counts[field[both], line[both]] + 1 - value[both]
    absolute[np.isin(both, wide)] = 0
    negative = absolute < 0
    magnitude = np.abs(absolute)
    width = len(str(int(magnitude.max(initial=0)))) + 1
    written = np.zeros((len(both), width), np.uint8)  # each absolute index's bytes, right-aligned
    digits = np.ones(len(both), np.int64)
    for d in range(1, width):
        written[:, width - d] = ord("0") + magnitude % 10
        magnitude //= 10
        digits += magnitude > 0
    sizes = digits + negative
    written[np.flatnonzero(negative), width - sizes[negative]] = ord("-")
    if len(wide):  # (their absolute indices as Python writes them)
        at = np.searchsorted(both, wide)
        sizes[at] = np.strings.str_len(big)
        extra = max(0, int(sizes.max()) - width)
        written, width = np.concatenate([np.zeros((len(both), extra), np.uint8), written], axis=1), width + extra
        for k, b in zip(at, big.tolist()):
            written[k, width - len(b):] = np.frombuffer(b, np.uint8)
    removed = np.zeros(len(a) + 1, np.int8)  # the relative indices' bytes: out
    removed[m] += 1
    removed[e] -= 1
    kept = a[:-1][np.cumsum(removed[:-2], dtype=np.int8) == 0]
    # each one's place in the output: after the bytes kept before it and the ones written before it
    where = m - np.concatenate([[0], np.cumsum(e - m)[:-1]]) + np.concatenate([[0], np.cumsum(sizes)[:-1]])
    out = np.empty(len(kept) + int(sizes.sum()), np.uint8)
    inserted = np.zeros(len(out) + 1, np.int8)
    inserted[where] += 1
    inserted[where + sizes] -= 1
    inserted = np.cumsum(inserted[:-1], dtype=np.int8) > 0
    out[~inserted] = kept
    out[inserted] = written[np.arange(width)[None, :] >= width - sizes[:, None]]
    return out.tobytes(), after_all


_OBJ_PIECE = 1 << 21  # (bytes of text _obj_absolute takes at a time)
_OBJ_SPACES_AS_ONE = bytes.maketrans(b"\t\x0b\x0c", b"   ")


def _obj_joined(data: bytes) -> bytes:
    """OBJ text with each statement continued on the next line (`\\` at its end) joined to it,
    as trimesh reads it."""
    return data.replace(b"\\\r\n", b"").replace(b"\\\n", b"")


def _obj_split_concave(data: bytes, positions: np.ndarray) -> bytes:
    """OBJ text (indices absolute) with each concave face of more than 3 corners written as the
    triangles that cover it (_polygon_triangles), the rest as it was. Quads are tried only where
    trimesh's split is wrong (_quads_folded, over numpy: one concave quad among 160 000 made
    each of them go through _polygon_triangles, 15 s more)."""
    out = _obj_joined(data).splitlines()
    faces = {}
    for k, raw in enumerate(out):
        parts = raw.split(b"#", 1)[0].split()
        if len(parts) > 4 and parts[0] == b"f":
            faces[k] = parts[1:]
    quads = [k for k, refs in faces.items() if len(refs) == 4]
    try:
        i = np.array([[int(r.split(b"/", 1)[0]) for r in faces[k]] for k in quads], np.int64).reshape(-1, 4) - 1
    except ValueError:  # (not a number: each one tried, and left for the error named later)
        i = None
    if i is not None:
        inside = np.all((i >= 0) & (i < len(positions)), axis=1)
        folded = inside.copy()
        folded[inside] = _quads_folded(positions[i[inside]])
        faces = {k: refs for k, refs in faces.items() if len(refs) > 4} | {quads[j]: faces[quads[j]] for j in
                                                                           np.flatnonzero(folded)}
    for k, refs in faces.items():
        split = _polygon_triangles(refs, positions)
        if split is not None:
            out[k] = b"\n".join(b"f " + b" ".join(t) for t in split)
    return b"\n".join(out)


def _obj_tokens(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(start, end, line) of each token of OBJ text a (uint8, each line ended by "\\n") as
    `line.split(b"#", 1)[0].split()` cuts them (ASCII whitespace between, a comment to the line's
    end left out), in order, over numpy (a Python pass over a million lines took seconds)."""
    ends = np.flatnonzero(a == 10)
    kept = ~_OBJ_SPACE[a]
    if (a == 35).any():  # (a comment: what follows its "#" on the line is no token)
        hashes = np.cumsum(a == 35, dtype=np.int32)
        before = np.concatenate([[0], hashes[ends[:-1]]])  # the "#" before each line
        kept &= hashes <= before[np.cumsum(a == 10, dtype=np.int32) - (a == 10)]
    edge = np.flatnonzero(kept[1:] != kept[:-1]) + 1  # (a's last byte, a "\n", is no token's)
    start, end = (edge[0::2], edge[1::2]) if not kept[0] else (np.concatenate([[0], edge[1::2]]), edge[0::2])
    return start, end, np.searchsorted(ends, start)


_OBJ_SPACE = np.isin(np.arange(256), np.frombuffer(b" \t\n\r\x0b\x0c", np.uint8))  # what bytes.split() splits at


def _obj_numbers(a: np.ndarray, start: np.ndarray, end: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(value, plain) of the fields a[start:end] of OBJ text a (uint8): plain where a field is
    1 to 18 ASCII digits (its value then the number they write), a digit place at a time."""
    width = end - start
    plain = (width > 0) & (width <= 18)
    value = np.zeros(len(start), np.int64)
    for d in range(int(width[plain].max(initial=0))):
        more = np.flatnonzero(plain & (width > d))
        byte = a[start[more] + d].astype(np.int64) - ord("0")
        plain[more[(byte < 0) | (byte > 9)]] = False
        value[more] = value[more] * 10 + byte
    return value, plain


def _obj_smoothing_groups(data: bytes) -> bytes:
    """OBJ text (as _obj_checked makes it: indices absolute) of a file without normals (`vn`)
    whose faces are in smoothing groups (`s N`) given the normals its groups say, as `vn`
    statements its faces refer to: a face of no group (`s off`, `s 0`, or before the first `s`)
    its own normal (flat), the faces of a group at each vertex (by index) they share the
    area-weighted mean of their normals there (each its own where they cancel: a sheet drawn from
    both sides on the same vertices), smooth within the group whatever the angle and
    hard where it meets another group or a flat face, as Blender and Maya read them (trimesh
    skips `s`: every such file got the 30-degree crease). The text as it is without an `s`, with
    a `vn`, or with a vertex or face reference that is no number in range (said later). Over
    numpy: lines, tokens and references are cut and the face lines rewritten as arrays (a Python
    pass over the lines took ~8 s of a 1M-triangle file's load)."""
    import re

    text = b"\n" + _obj_joined(data)
    if re.search(rb"\n[ \t]*vn[ \t]", text) or not re.search(rb"\n[ \t]*s[ \t]", text):
        return data
    positions = _obj_positions(text)
    if positions is None:
        return data
    buf = b"\n".join(_obj_joined(data).splitlines()) + b"\n"  # (each line's end one "\n")
    a = np.frombuffer(buf, np.uint8)
    t_start, t_end, t_line = _obj_tokens(a)
    lead = np.concatenate([[True], t_line[1:] != t_line[:-1]])  # a line's first token
    single = lead & (t_end - t_start == 1)
    face_lines = t_line[single & (a[t_start] == ord("f"))]
    if len(face_lines) == 0:
        return data
    s_tokens = np.flatnonzero(single & (a[t_start] == ord("s")))
    groups, s_group = {b"off": 0, b"0": 0}, []
    for k in s_tokens.tolist():  # (a few lines, or one a face at the most)
        named = k + 1 < len(t_line) and t_line[k + 1] == t_line[k]
        name = buf[t_start[k + 1]:t_end[k + 1]].lower() if named else b"0"
        s_group.append(groups.setdefault(b"%d" % int(name) if name.isdigit() else name, len(groups) - 1))
    after_s = np.searchsorted(t_line[s_tokens], face_lines) - 1  # the last `s` before each face
    face_g = np.where(after_s >= 0, np.array(s_group + [0], np.int64)[after_s], 0)
    is_face = np.zeros(int(t_line[-1]) + 2 if len(t_line) else 1, bool)
    is_face[face_lines] = True
    refs = np.flatnonzero(is_face[t_line] & ~lead)  # the tokens of the faces' corners, in order
    r_start, r_end = t_start[refs], t_end[refs]
    slashes = np.flatnonzero(a == ord("/"))
    k = np.searchsorted(slashes, r_start)
    slash1 = np.append(slashes, len(a))[k]
    v_end = np.minimum(slash1, r_end)  # the vertex field: to the first "/"
    slash2 = np.append(slashes, [len(a), len(a)])[k + (slash1 < r_end)]
    vt_end = np.minimum(slash2, r_end)  # the uv field with it: to the second
    corner_v, plain = _obj_numbers(a, r_start, v_end)
    try:  # (what is no plain digits: a sign, "_", none, or no number, as int() reads it)
        for j in np.flatnonzero(~plain).tolist():
            corner_v[j] = int(buf[r_start[j]:v_end[j]])
    except (ValueError, OverflowError):
        return data
    corner_v -= 1
    if len(corner_v) == 0 or corner_v.min() < 0 or corner_v.max() >= len(positions):
        return data
    counts = np.bincount(np.searchsorted(face_lines, t_line[refs]), minlength=len(face_lines)).astype(np.int64)
    face_of = np.repeat(np.arange(len(face_lines)), counts)
    first = np.repeat(np.cumsum(counts) - counts, counts)
    after = first + (np.arange(len(corner_v)) - first + 1) % np.repeat(np.maximum(counts, 1), counts)
    # Newell: half the sum of p_i x p_i+1 (about a corner of the face: far from the origin, fewer
    # digits lost), the polygon's vector area; np.cross's products, a column at a time (rows of
    # 3M corners gathered at random took a second)
    column = positions.T.copy()
    p = [column[j][corner_v] - column[j][corner_v[first]] for j in range(3)]
    q = [column[j][corner_v[after]] - column[j][corner_v[first]] for j in range(3)]
    area = np.stack([np.bincount(face_of, 0.5 * (p[j] * q[k] - p[k] * q[j]), len(face_lines))
                     for j, k in ((1, 2), (2, 0), (0, 1))], axis=1)

    def unit(n: np.ndarray, fallback: np.ndarray) -> np.ndarray:
        length = np.linalg.norm(n, axis=1, keepdims=True)
        return np.where(length > 1e-30, n / np.maximum(length, 1e-300), fallback)

    corner_g = face_g[face_of]
    smooth = corner_g > 0
    key = np.where(smooth, corner_v * len(groups) + corner_g, -1 - face_of)  # flat: one normal a face
    size = np.linalg.norm(area, axis=1)[face_of]

    def summed(key: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(each corner's key number, each key's sum of its corners' face vector areas, and of
        their lengths)."""
        keys, inverse = np.unique(key, return_inverse=True)
        inverse = inverse.reshape(-1)
        return inverse, _summed_rows(inverse, area[face_of], len(keys)), np.bincount(inverse, size, len(keys))

    inverse, total, length = summed(key)
    cancel = np.linalg.norm(total, axis=1) <= 1e-6 * length  # faces of a group that cancel there (a sheet
    if cancel.any():  # drawn from both sides on the same vertices): each its own normal there, not a residual's
        inverse, total, length = summed(np.where(cancel[inverse], -1 - face_of, key))
    normals = unit(total, np.array([0.0, 0.0, 1.0]))  # (a face of no area draws nothing: any normal)
    # each face line written "f " + its corners "v/vt/n" (n: the corner's vn), one space between
    tails = _obj_corner_tails(inverse + 1, slash1 < r_end, counts)
    return _gathered(a, face_lines, r_start, vt_end, counts, tails) + (
        b"vn %.9g %.9g %.9g\n" * len(normals) % tuple(normals.ravel().tolist()))[:-1]


def _summed_rows(index: np.ndarray, rows: np.ndarray, n: int) -> np.ndarray:
    """(n, 3): the sum of the rows (M, 3) of each index (M,), added in order as np.add.at adds
    them (to the bit), a column at a time by np.bincount (np.add.at took a second on 3M rows)."""
    return np.stack([np.bincount(index, rows[:, j], n) for j in range(3)], axis=1)


def _obj_corner_tails(n: np.ndarray, slashed: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(bytes (len(n), W), length of each row) of what follows each face corner's "v" or "v/vt"
    in the rewritten face lines: "/" (after "v/vt"; "//" after a lone "v"), its normal's index n
    in decimal, then " " or, after a face's last corner, "\\n"."""
    digits = np.ones(len(n), np.int64)
    while (n >= 10 ** digits).any():
        digits += n >= 10 ** digits
    lead = np.where(slashed, 1, 2)
    rows = np.zeros((len(n), 2 + int(digits.max(initial=1)) + 1), np.uint8)
    rows[:, 0] = rows[:, 1] = ord("/")
    for d in range(int(digits.max(initial=1))):  # (the units digit last)
        more = np.flatnonzero(digits > d)
        rows[more, (lead + digits - 1 - d)[more]] = ord("0") + n[more] // 10 ** d % 10
    last = np.zeros(len(n), bool)
    last[np.cumsum(counts)[counts > 0] - 1] = True
    end = lead + digits
    rows[np.arange(len(n)), end] = np.where(last, ord("\n"), ord(" "))
    return rows, end + 1


def _gathered(a: np.ndarray, face_lines: np.ndarray, r_start: np.ndarray, r_kept: np.ndarray,
              counts: np.ndarray, tails: tuple[np.ndarray, np.ndarray]) -> bytes:
    """The OBJ text a (uint8, each line ended by "\\n") with each of its face lines (face_lines,
    their corners' tokens r_start..r_kept, counts of them a face) written "f " + the corners'
    kept bytes, each followed by its tail (_obj_corner_tails): the corners as the rows of one
    byte matrix read at once, the other lines copied in runs."""
    tail, tail_len = tails
    rows = np.maximum(counts, 1)  # (a face line of no corners: one row, "f " and its "\n")
    row_of = np.repeat(np.arange(len(counts)), rows)
    first = np.cumsum(rows) - rows
    corner = np.flatnonzero(np.repeat(counts > 0, rows))  # the rows that are corners, in order
    kept = r_kept - r_start
    wide = int(kept.max(initial=0))
    text = np.zeros((len(row_of), 2 + wide + tail.shape[1]), np.uint8)
    used = np.zeros(text.shape, bool)
    text[first, 0], text[first, 1] = ord("f"), ord(" ")
    used[first, :2] = True
    for d in range(wide):
        more = np.flatnonzero(kept > d)
        text[corner[more], 2 + d] = a[r_start[more] + d]
        used[corner[more], 2 + d] = True
    text[corner, 2 + wide:] = tail
    used[corner, 2 + wide:] = np.arange(tail.shape[1]) < tail_len[:, None]
    bare = first[counts == 0]
    text[bare, 2 + wide], used[bare, 2 + wide] = ord("\n"), True
    faces = text[used].tobytes()
    at = np.concatenate([[0], np.cumsum(np.bincount(row_of, used.sum(axis=1), len(counts)).astype(np.int64))])
    ends = np.flatnonzero(a == 10)
    starts = np.concatenate([[0], ends[:-1] + 1])
    # runs: of face lines (face_lines[i:j], consecutive) and of the lines between them
    breaks = np.flatnonzero(np.diff(face_lines) != 1) + 1
    run_a, run_b = np.concatenate([[0], breaks]), np.concatenate([breaks, [len(face_lines)]])
    pieces, line = [], 0
    for i, j in zip(run_a.tolist(), run_b.tolist()):
        lo = int(face_lines[i])
        pieces += [a[starts[line]:starts[lo]].tobytes() if lo > line else b"", faces[at[i]:at[j]]]
        line = int(face_lines[j - 1]) + 1
    pieces.append(a[starts[line]:].tobytes() if line < len(starts) else b"")
    return b"".join(pieces)


def _obj_positions(text: bytes) -> np.ndarray | None:
    """The (N, 3) float64 positions of OBJ text as trimesh reads it (each statement after a
    "\n"), in order; None when a `v` line's first three values are not numbers (that error is
    named later) or there are no vertices."""
    import re

    found = re.findall(rb"\n[ \t]*v[ \t]+([^ \t\r\n#]+[ \t]+[^ \t\r\n#]+[ \t]+[^ \t\r\n#]+)", text)
    if not found:
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # (numpy warns, or raises, at what it cannot parse)
        try:
            flat = np.fromstring(b" ".join(found).decode("latin-1"), sep=" ")
        except ValueError:
            return None
    return flat.reshape(-1, 3) if flat.size == 3 * len(found) else None


def _obj_has_concave_polygon(text: bytes, positions: np.ndarray) -> bool:
    """Whether a face of OBJ text (as trimesh reads it, indices absolute) of more than 3 corners
    is concave where trimesh's split is wrong: it splits a quad along its first and third
    corners and fans a larger polygon from its first, which for a concave one covers what is
    outside it (and reverses the winding there). Quads over numpy, larger polygons one by one."""
    import re

    quads = re.findall(rb"\n[ \t]*f[ \t]+(\d+)[^ \t\n]*[ \t]+(\d+)[^ \t\n]*[ \t]+(\d+)[^ \t\n]*[ \t]+(\d+)[^ \t\n]*"
                       rb"[ \t]*(?=\n|$)", text)
    if quads:
        i = np.fromstring(b" ".join(b" ".join(q) for q in quads).decode("latin-1"), sep=" ", dtype=np.int64)
        i = i.reshape(-1, 4) - 1
        i = i[np.all((i >= 0) & (i < len(positions)), axis=1)]
        if np.any(_quads_folded(positions[i])):
            return True
    polygons = re.findall(rb"\n[ \t]*f[ \t]+((?:[^ \t\n]+[ \t]+){4,}[^ \t\n#]+)[ \t]*(?=\n|$)", text)
    return any(_polygon_triangles(w.split(), positions) is not None for w in polygons)


def _quads_folded(p: np.ndarray) -> np.ndarray:
    """(M,) bool: the quads (M, 4, 3) whose split along corners 0 and 2 is wrong, its two
    triangles facing opposite ways (the quad is concave at corner 1 or 3)."""
    first = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    second = np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 0])
    return np.einsum("mc,mc->m", first, second) < 0


def _reflex_corners(p: np.ndarray) -> np.ndarray:
    """(..., K) bool: the corners of a polygon (..., K, 3) that turn against its orientation (its
    Newell normal): its concave corners."""
    nxt = np.roll(p, -1, axis=-2)
    normal = np.cross(p, nxt).sum(axis=-2, keepdims=True)  # (Newell: twice the area vector)
    edge_in, edge_out = p - np.roll(p, 1, axis=-2), nxt - p
    turn = (np.cross(edge_in, edge_out) * normal).sum(axis=-1)
    scale = np.linalg.norm(edge_in, axis=-1) * np.linalg.norm(edge_out, axis=-1) * np.linalg.norm(normal, axis=-1)
    return turn < -1e-9 * scale


def _polygon_triangles(refs: list[bytes], positions: np.ndarray) -> list[list[bytes]] | None:
    """A concave OBJ face (its references "v/vt/vn", absolute) as triangles that cover it, by ear
    clipping in the plane of its Newell normal (each triangle keeps the face's winding); None
    when it is convex (a fan from any corner is right) or refers to a vertex not there (an
    error named later). A corner at the same place as the one before it is left out (it has
    no area, and its zero-length edge hid the turn there), and a corner at the same place as
    one of an ear's does not block the ear (a face with a hole, written as one outline through
    a cut there and back: `keyhole`)."""
    try:
        i = np.array([int(r.split(b"/", 1)[0]) for r in refs], np.int64) - 1
    except ValueError:
        return None
    if i.min() < 0 or i.max() >= len(positions):
        return None
    p = positions[i]
    keep = np.any(p != np.roll(p, 1, axis=0), axis=1)
    if keep.sum() < 3:
        return None
    refs, p = [r for r, k in zip(refs, keep) if k], p[keep]
    if not _reflex_corners(p).any():
        return None
    normal = np.cross(p, np.roll(p, -1, axis=0)).sum(axis=0)
    n = normal / max(float(np.linalg.norm(normal)), 1e-300)
    a = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
    a /= np.linalg.norm(a)
    q = np.stack([p @ a, p @ np.cross(n, a)], axis=1)  # counter-clockwise seen along -n

    def cross(o, u, w):  # (w may be an array of corners)
        return (q[u, 0] - q[o, 0]) * (q[w, 1] - q[o, 1]) - (q[u, 1] - q[o, 1]) * (q[w, 0] - q[o, 0])

    left, out, j = np.arange(len(refs)), [], 0
    while len(left) > 3:
        k = len(left)
        for step in range(k):  # (on from the last ear: each corner tried once between two ears)
            m = (j + step) % k
            o, u, w = left[m - 1], left[m], left[(m + 1) % k]
            if cross(o, u, w) <= 0:  # a reflex (or straight) corner is no ear
                continue
            x = left[(np.abs(q[left][:, None] - q[[o, u, w]][None]).sum(axis=2) > 0).all(axis=1)]
            if not np.any((cross(o, u, x) >= 0) & (cross(u, w, x) >= 0) & (cross(w, o, x) >= 0)):
                out.append([refs[o], refs[u], refs[w]])
                left, j = np.delete(left, m), max(m - 1, 0)
                break
        else:  # (self-intersecting: no ear) the rest as a fan, as trimesh would
            out += [[refs[left[0]], refs[left[m]], refs[left[m + 1]]] for m in range(1, len(left) - 1)]
            return out
    out.append([refs[x] for x in left])
    return out


def _obj_indices_in_range(text: bytes) -> bool:
    """Whether every face, line and point statement of OBJ text as trimesh reads it (each
    statement after a "\n", separated by spaces, indices absolute) refers by whole numbers from 1
    to the count of its vertices, texture coordinates and normals (numpy over all references at
    once: a line-by-line scan would add half the load time of a big file)."""
    import re

    refs = np.array(b" ".join(re.findall(rb"\n[flp] ([^\n]*)", text)).split(), dtype=bytes)
    if refs.size == 0:
        return True
    v, _, rest = np.strings.partition(refs, b"/")
    vt, _, vn = np.strings.partition(rest, b"/")
    for j, (column, kind) in enumerate(zip((v, vt, vn), OBJ_ELEMENTS)):
        given = column if j == 0 else column[np.strings.str_len(column) > 0]  # ("1//3": no texture coordinate)
        if not given.size:
            continue
        long = given[np.strings.str_len(given) > 18]  # (0000000000000000000001 is 1: its zeros no digits of it)
        if not np.strings.isdigit(given).all() or (np.strings.str_len(np.strings.lstrip(long, b"0")) > 18).any():
            return False  # (of more digits than an int64 holds: out of range, not numpy's OverflowError)
        i = given.astype(np.int64)
        if i.min() < 1 or i.max() > text.count(b"\n" + kind + b" "):
            return False
    return True


def _obj_index_error(data: bytes) -> str | None:
    """The first face reference of an OBJ that refers to what is not there, as "line N: ...":
    not a number, index 0 (OBJ counts from 1), a relative (negative) index before the first
    element, a positive one beyond the file's last; None if there is none."""
    counts, total = [0, 0, 0], [0, 0, 0]
    lines = list(_obj_statements(data))
    for _, raw in lines:
        parts = raw.split()
        if parts and parts[0] in OBJ_ELEMENTS:
            total[OBJ_ELEMENTS[parts[0]]] += 1
    for number, raw in lines:
        parts = raw.split()
        if parts and parts[0] in (*OBJ_ELEMENTS, b"f", b"l", b"p"):
            parts = raw.split(b"#", 1)[0].split()  # (a comment after the data: no reference, as in _obj_checked)
        if parts and parts[0] in OBJ_ELEMENTS:
            counts[OBJ_ELEMENTS[parts[0]]] += 1
        if not parts or parts[0] not in (b"f", b"l", b"p"):
            continue
        shown = repr(raw.decode("latin-1").strip()[:60])
        for ref in parts[1:]:
            for j, index in enumerate(ref.split(b"/")[:3]):
                name, plural = OBJ_REF_NAMES[j]
                if j > 0 and not index:
                    continue
                try:
                    i = int(index)
                except ValueError:
                    return f"line {number}: {shown}: {index.decode('latin-1')!r} is not a {name} index"
                if i == 0:
                    return f"line {number}: {shown}: {name} index 0 (OBJ counts from 1)"
                if i < 0 and i + counts[j] < 0:
                    return f"line {number}: {shown}: relative {name} index {i} is before the first ({counts[j]} so far)"
                if i > total[j]:
                    return f"line {number}: {shown}: {name} index {i} is beyond the file's {total[j]} {plural}"
    return None


def _obj_statements(data: bytes):
    """(line number, statement) of OBJ text as _obj_checked reads it (bytes.splitlines), a
    statement continued on the next line (`\\` at its end, _obj_joined) joined to it and
    numbered by its first line."""
    number, held = 0, None
    for number, raw in enumerate(data.splitlines(keepends=True), 1):
        body = raw.rstrip(b"\r\n")
        ends = raw[len(body):]
        start, text = held if held is not None else (number, b"")
        if body.endswith(b"\\") and ends in (b"\n", b"\r\n"):
            held = (start, text + body[:-1])
            continue
        held = None
        yield start, text + body
    if held is not None:
        yield held


def _obj_number_error(data: bytes) -> str | None:
    """The first `v`, `vt` or `vn` line of an OBJ that does not hold numbers, as "line N: ...",
    or None (to name what trimesh's parser stopped at)."""
    for number, raw in enumerate(data.splitlines(), 1):
        parts = raw.split()
        if parts and parts[0] in OBJ_ELEMENTS:
            try:
                [float(x) for x in parts[1:]]
            except ValueError:
                return f"line {number}: {raw.decode('latin-1').strip()[:60]!r} is not numbers"
    return None


UTF8_BOM = b"\xef\xbb\xbf"


def as_utf8(data: bytes) -> bytes:
    """Text as UTF-8 without a byte order mark: as it is when it is UTF-8, else read as Latin-1
    (Windows tools write names with accents so), so that trimesh (UTF-8, else a guess from the
    first 1000 bytes) and the loader read the same material and file names from an OBJ and its
    MTL. A byte order mark (Notepad writes one) is dropped: trimesh took it as part of the first
    statement, so the first vertex or material was not one."""
    data = data.removeprefix(UTF8_BOM)
    try:
        data.decode("utf-8")
        return data
    except UnicodeDecodeError:
        return data.decode("latin-1").encode("utf-8")


def _mtl_libraries(path: Path, data: bytes) -> tuple[list[str], set[str]]:
    """An OBJ's (`data`: the bytes of the file `path`) material libraries and the material names
    its usemtl statements use. A mtllib line's rest is one file name when that file is there
    (names with spaces), else the names it lists (`mtllib a.mtl b.mtl`, as the OBJ
    specification allows); every mtllib line counts, a statement continued on the next line
    (`\\` at its end) joined to it, as trimesh and the geometry's checks read it (_obj_joined)."""
    libs, used = [], set()
    lines = _obj_joined(as_utf8(data)).decode("utf-8").splitlines()
    for line in (x.strip() for x in lines if "mtllib" in x or "usemtl" in x):
        if line.startswith("mtllib") or line.startswith("usemtl"):
            parts = line.split(None, 1)
            name = parts[1].strip() if len(parts) > 1 else ""
            if name and parts[0] == "usemtl":
                used.add(" ".join(name.split()))  # (as newmtl names are read, by trimesh and _mtl_statements)
            elif name and parts[0] == "mtllib":
                whole = (path.parent / name.replace("\\", "/")).is_file()
                libs += [n for n in ([name] if whole else name.split()) if n not in libs]
    return libs, used


def _wide_encoding(data: bytes) -> str | None:
    """"UTF-32" or "UTF-16" where a text file is so encoded (a byte order mark, or the NUL bytes of
    ASCII text in it: three of every four bytes of its start, or every other), else None."""
    head = data[:64]

    def nul(*lanes, step):
        return len(head) >= 2 * step and all(head[k::step].count(0) == len(head[k::step]) for k in lanes)

    if head[:4] in (b"\xff\xfe\x00\x00", b"\x00\x00\xfe\xff") or nul(1, 2, 3, step=4) or nul(0, 1, 2, step=4):
        return "UTF-32"
    if head[:2] in (b"\xff\xfe", b"\xfe\xff") or nul(1, step=2) or nul(0, step=2):
        return "UTF-16"
    return None


def _mtl_lines(data: bytes) -> list[str]:
    """An MTL's statements (as UTF-8, as_utf8), one a line, without their comments: from a "#"
    at a line's start or after a space to its end (`Kd 0.8 0.8 0.8  # grey`; trimesh read that
    Kd as no colour, and an emission `Ke 17 12 4 # lamp` as none); a line ending in a backslash
    continued on the next (_mtl_numbered_lines)."""
    return [line for _, line in _mtl_numbered_lines(data)]


_MTL_COMMENT = r"(^|[ \t])#.*"  # (a "#" at a line's start or after a space, to its end)


def _mtl_numbered_lines(data: bytes):
    """(line number, statement) of an MTL's lines, each numbered by the line an editor shows it
    on (lines end at "\n", "\r\n" or "\r"; str.splitlines, which trimesh reads statements with,
    also ends one at a form feed, NEL or line separator, and a comment holding one shifted every
    later line's number). A line that ends in a backslash goes on on the next, as in an OBJ, the
    two one statement with a space between, numbered by its first line (`Kd 0.9 \\` then
    `0.1 0.1`: an error "Kd '0.9 \\'" was said, and `map_Kd \\` then a name was a map named "/");
    a backslash in a comment is the comment's, and goes on on nothing (`# from C:\\models\\` took
    the `newmtl` under it into the comment, and `Kd 1 0 0  # red \\` the next statement)."""
    import re

    text = as_utf8(data).decode("utf-8")
    first, held = 0, []
    for number, physical in enumerate(re.split(r"\r\n|\r|\n", text), 1):
        if not held:
            first = number
        if physical.endswith("\\") and not re.search(_MTL_COMMENT, physical):  # (one in a comment: the comment's)
            held.append(physical[:-1])
            continue
        for line in " ".join([*held, physical]).splitlines():  # (as trimesh reads the text)
            yield first, re.sub(_MTL_COMMENT, "", line)
        held = []
    for line in " ".join(held).splitlines():  # (a backslash on the last line: nothing to continue on)
        yield first, re.sub(_MTL_COMMENT, "", line)


def _mtl_statements(path: Path, libs: list[str]):
    """The material and map statements of an OBJ's material libraries (those found) as
    (library, material, keyword, {option: values}, file name); a newmtl as (library, material,
    None, {"line": its line number}, ""); a value the loader reads (MTL_VALUES: the colours Kd,
    Ke, Tf, the numbers d, Tr, illum) as (library, material, "Kd", {"line": its line number}, its
    values as written). A material defined twice (`newmtl red` again, in its library or a later
    one) is its last definition: the statements of the earlier ones are left out, their newmtl
    kept (_warn_missing_materials says so where they differ: a newmtl's {"alike": True} for a
    definition that reads as the last, two merged exports' `newmtl Material`), as trimesh keeps the
    last (our Kd and map options were the first's where the last had none). ValueError for a library saved as UTF-16 (naming
    the library; the loader puts the scene's mesh entry and the OBJ before it)."""
    found, last = [], {}  # (the statements, each with its definition: the index of its newmtl)
    for lib in dict.fromkeys(libs):  # (`mtllib m.mtl m.mtl`: read once, its materials not "defined twice")
        file = path.parent / lib.replace("\\", "/")
        if not file.is_file():
            continue
        current, definition = None, None
        data = file.read_bytes()
        wide = _wide_encoding(data)
        if wide:  # (trimesh read no material of it: every usemtl was "not defined", the albedo default)
            raise ValueError(f"{lib}: the file is {wide} text: MTL is read as UTF-8 (or Latin-1); save it as UTF-8")
        for number, line in _mtl_numbered_lines(data):
            parts = line.split()
            if len(parts) < 2:
                continue
            if parts[0].lower() == "newmtl":  # (keywords in any case, as trimesh reads them)
                current, definition = " ".join(parts[1:]), len(found)
                last[current] = definition
                found.append((definition, (lib, current, None, {"line": number}, "")))
            elif _is_mtl_map(parts[0]):
                found.append((definition, (lib, current, parts[0]) + _mtl_map(parts[1:])))
            elif parts[0].lower() in MTL_VALUES and current is not None:  # (as trimesh: any case, in a material)
                found.append((definition, (lib, current, MTL_VALUES[parts[0].lower()], {"line": number},
                                           " ".join(parts[1:]))))
    body = {}  # (each definition's statements as the loader reads them, their lines left out)
    for definition, (_, material, keyword, opts, ref) in found:
        if keyword is not None and material is not None:
            body.setdefault(definition, []).append((keyword.lower(), {k: v for k, v in opts.items() if k != "line"}, ref))
    for definition, statement in found:
        if statement[2] is None:  # (a newmtl: whether its definition reads as the last one does)
            statement[3]["alike"] = body.get(definition, []) == body.get(last[statement[1]], [])
        if statement[2] is None or statement[1] is None or last[statement[1]] == definition:
            yield statement


def _warn_missing_materials(path: Path, libs: list[str], used: set[str], statements: list) -> None:
    """What trimesh passes over in silence in an OBJ (its libraries and usemtl names,
    _mtl_libraries; their statements, _mtl_statements): a missing material library, a colour
    texture (map_Kd) that is not there, a `usemtl` name no library defines."""
    if path.suffix.lower() != ".obj":
        return
    all_found = True
    for lib in dict.fromkeys(libs):
        if not (path.parent / lib.replace("\\", "/")).is_file():
            all_found = False
            warnings.warn(f"{path}: material library {lib!r} not found; using the default albedo", stacklevel=3)
    defined, unused, unseen, numbers, differ = {}, {}, {}, {}, set()
    for lib, current, keyword, opts, ref in statements:
        if keyword is None:
            defined.setdefault(current, []).append((lib, opts["line"]))
            differ.update([current] if not opts["alike"] else [])
            continue
        if keyword in MTL_COLOURS.values():  # Kd: trimesh keeps it as 8 bits (clipped; NaN as whatever the cast gives)
            values = ref.split()
            if values and values[0].lower() in ("spectral", "xyz"):  # MTL's other forms: trimesh skips them
                what = {"Kd": "the albedo", "Ke": "the emission", "Tf": "the transmission filter"}[keyword]
                warnings.warn(f"{lib}: material {current!r}: {keyword} {values[0]} (a spectral or CIE XYZ colour) is "
                              f"not read: {what} is as if the line were not there", stacklevel=3)
                continue
            try:
                kd = [float(x) for x in values]
            except ValueError:
                kd = None
            where = f"{path}: {lib}: line {opts['line']}: material {current!r}: {keyword} {ref!r}"
            # (in every material of the libraries, used or not, as every malformed value: a `Ke nan`
            # was an error only in a material a face used, `Ke 4 4` in any)
            if kd is None or not kd or not all(math.isfinite(x) for x in kd):
                raise SceneError(f"{where} is not a colour of finite numbers")
            if len(kd) not in (1, 3):  # ("Kd 0.5 0.25" was read as 0.5 0.25 0.5, "Ke 4 4" as no emission)
                raise SceneError(f"{where} is {len(kd)} values: MTL's {keyword} is r g b, or r alone (g and b "
                                 "then r)")
            if keyword == "Ke" and not all(abs(x) <= FLOAT32_MAX for x in kd):  # (`Ke 1e39 1 1` made inf pixels)
                raise SceneError(f"{where} is beyond float32's range (+-{FLOAT32_MAX:.3g}), which the GPU computes in")
            # (a value the renderer changes says so, as it is clamped: a Tf or Ke was clamped in silence)
            if keyword == "Ke" and any(x < 0.0 for x in kd):
                warnings.warn(f"{lib}: material {current!r}: Ke {ref} is below 0 (no surface emits less than "
                              "nothing): 0 there", stacklevel=3)
            elif keyword != "Ke" and not all(0.0 <= x <= 1.0 for x in kd):
                why = "a diffuse albedo reflects" if keyword == "Kd" else "a filter passes"
                warnings.warn(f"{lib}: material {current!r}: {keyword} {ref} is outside 0..1 ({why} at most what it "
                              "receives): clamped to it", stacklevel=3)
            continue
        if keyword in MTL_NUMBERS.values():
            _check_mtl_number(keyword, ref.split(), f"{path}: {lib}: line {opts['line']}: material {current!r}: "
                                                    f"{keyword} {ref!r}", f"{lib}: material {current!r}")
            numbers.setdefault((lib, current), {})[keyword] = (ref, opts["line"])  # (the last, as trimesh keeps)
            continue
        if keyword.lower() in MTL_MAPS_NOT_DRAWN:  # (they change what a renderer draws; map_Ks and the like do not here)
            unseen.setdefault(lib, {}).setdefault(keyword, []).append(current)
            continue
        for o in _mtl_options_not_applied(keyword, opts):
            unused.setdefault(lib, {}).setdefault(f"{keyword} {o}", []).append(current)
        file = _mtl_file(path, lib, ref)
        if keyword.lower() == "map_kd" and file is None:
            warnings.warn(f"{lib}: material {current!r}: map_Kd {ref!r} not found; untextured", stacklevel=3)
        elif keyword.lower() == "map_kd":
            from PIL import Image

            try:  # (its header: one broken further on fails when read, _drop_unreadable_images)
                Image.open(file).close()
            except Exception as exc:
                warnings.warn(f"{lib}: material {current!r}: map_Kd {ref!r} cannot be read ({type(exc).__name__}); "
                              "untextured", stacklevel=3)
    for material, where in defined.items():
        if material in differ:  # (the last definition is read: _mtl_statements; alike ones say nothing)
            _warn_defined_again(material, where)
    for (lib, material), given in numbers.items():
        if material in used:  # (one no face uses is not drawn, see-through or not)
            _warn_tr_reading(lib, material, given)
    for lib, maps in unseen.items():
        shown = "; ".join(f"{k} ({', '.join(repr(m) for m in dict.fromkeys(v))})" for k, v in maps.items())
        warnings.warn(f"{lib}: maps not drawn (decal and displacement maps are not applied): {shown}", stacklevel=3)
    for lib, options in unused.items():
        shown = "; ".join(f"{k} ({', '.join(repr(m) for m in dict.fromkeys(v))})" for k, v in options.items())
        warnings.warn(f"{lib}: texture map options not applied (the maps are drawn without them): {shown}",
                      stacklevel=3)
    undefined = sorted(used - set(defined))
    if libs and all_found and undefined:
        shown = ", ".join(repr(u) for u in undefined[:5]) + (" ..." if len(undefined) > 5 else "")
        warnings.warn(f"{path.name}: usemtl {shown} not defined in {', '.join(libs)}; using the default albedo",
                      stacklevel=3)


def _warn_defined_again(material: str, where: list[tuple[str, int]]) -> None:
    """One warning for an MTL material defined more than once (`where`: the (library, line) of
    each of its newmtl, in order), naming them all: its last definition is read."""
    first = where[0][0]
    if all(lib == first for lib, _ in where):
        at = [str(line) for _, line in where]
        at[0], last = f"lines {at[0]}", f"line {at[-1]}"
    else:
        at = [f"line {line}" if lib == first else f"in {lib} line {line}" for lib, line in where]
        last = at[-1].removeprefix("in ")
    count, earlier = ("twice", "one") if len(where) == 2 else (f"{len(where)} times", "ones")
    warnings.warn(f"{first}: material {material!r} is defined {count}, at {', '.join(at[:-1])} and {at[-1]}: the last "
                  f"definition is used ({last}), the earlier {earlier} left out whole, as trimesh reads it",
                  stacklevel=4)


def _warn_tr_reading(lib: str, material: str, given: dict) -> None:
    """Where an MTL material's opacity is read otherwise than some exporters meant it (`given`:
    its last d, Tr and illum as {keyword: (values, line)}): `Tr` is 1 - the opacity d, as the
    MTL specification has it and the loader reads it, but some exporters write the opacity as Tr
    (a `Tr 1` meant opaque, and was drawn see-through without a word). A Tr without d that makes
    the surface a see-through filter (an opacity under 0.5, _dissolve) warns; so does a d and a
    Tr that disagree (d is read). Not for glass (illum 4, 6, 7, 9: neither is read)."""
    illum = _floats(given.get("illum", ("",))[0].split())
    if illum and int(illum[0]) in GLASS_ILLUM or "Tr" not in given:
        return
    (tr, line), value = given["Tr"], min(max(_floats(given["Tr"][0].split())[0], 0.0), 1.0)
    if "d" not in given:
        if value > 0.5:
            warnings.warn(f"{lib}: line {line}: material {material!r}: Tr {tr} without d is read as the MTL "
                          f"specification has it, Tr = 1 - d: opacity {1.0 - value:g}, drawn see-through (some "
                          f"exporters write Tr as the opacity: give d {value:g} for that reading)", stacklevel=4)
        return
    (d, d_line), words = given["d"], given["d"][0].split()
    opacity = min(max(_floats(_without_halo(words))[0], 0.0), 1.0)
    if abs(opacity - (1.0 - value)) > 1e-3:  # (written to different precisions, d 0.333333 and Tr 0.6667, they agree)
        warnings.warn(f"{lib}: line {d_line}: material {material!r}: d {d} and Tr {tr} (line {line}) disagree "
                      f"(Tr = 1 - d): d is read, opacity {opacity:g}", stacklevel=4)


def _without_halo(d):
    """An MTL `d`'s values (a list of strings, or as trimesh keeps them) without a leading `-halo`
    (`d -halo F`: F, read throughout: _check_mtl_number warns of it); the values themselves else."""
    return d[1:] if isinstance(d, list) and d and str(d[0]).lower() == "-halo" else d


def _check_mtl_number(keyword: str, values: list[str], where: str, material: str) -> None:
    """An MTL `d`, `Tr` (one number, the opacity or 1 - it: `d -halo F` too, F throughout, with a
    warning) or `illum` (one integer, the illumination model): a SceneError naming `where` when it
    is not (`d nan` made NaN pixels; `d abc`, `illum abc` an opaque surface and `illum 4.5` glass
    without a word; `illum nan` ended in a traceback); a warning for an opacity outside 0..1."""
    read = _without_halo(values) if keyword == "d" else values
    if read is not values:
        values = read
        if len(values) == 1:
            warnings.warn(f"{material}: d -halo (an opacity that depends on the view angle) is not applied: "
                          f"the opacity is {values[0]} throughout", stacklevel=4)
    try:
        x = [float(v) for v in values]
    except ValueError:
        x = None
    what = "an integer (the illumination model)" if keyword == "illum" else \
        "one number (the opacity, 0..1)" if keyword == "d" else "one number (1 - the opacity, 0..1)"
    if x is not None and len(x) > 1:
        raise SceneError(f"{where} is {len(x)} values: MTL's {keyword} is {what}")
    if x is None or not x or not math.isfinite(x[0]) or keyword == "illum" and x[0] != int(x[0]):
        raise SceneError(f"{where} is not {what}")
    if keyword != "illum" and not 0.0 <= x[0] <= 1.0:
        warnings.warn(f"{material}: {keyword} {values[0]} is outside 0..1: clamped to it", stacklevel=4)


def _obj_vertex_colours(fixed: bytes) -> tuple[np.ndarray, np.ndarray] | None:
    """(positions (N, 3) float64, 8-bit RGBA colours (N, 4)) of an OBJ's `v x y z r g b`
    statements, parsed as trimesh parses them (the same positions to the bit), or None when its
    vertices have no colours. trimesh keeps the colours only on a mesh with neither uvs (vt) nor
    a material: beside either its visual is a texture one, and they were dropped."""
    trimesh = _trimesh()

    if not _obj_coloured(fixed):
        return None
    text = as_utf8(fixed).decode("utf-8", "replace").strip().replace("\r\n", "\n")
    text = f"\n{text}\n".replace("\\\n", "")  # (as trimesh's load_obj makes it)
    try:  # (what trimesh.load reads them with; a private function, so another trimesh may lack it)
        v, _, _, vc = trimesh.exchange.obj._parse_vertices(text=text)
    except (AttributeError, TypeError, ValueError):
        return None  # (the colours left out, as trimesh leaves them)
    return None if v is None or vc is None else (np.asarray(v, np.float64), trimesh.visual.color.to_rgba(vc))


def _obj_coloured(fixed: bytes) -> bool:
    """Whether an OBJ's (as _obj_checked makes it) first `v` line has colours (`v x y z r g b`:
    trimesh reads them only so)."""
    import re

    first = re.search(rb"(?:^|\n)[ \t]*v[ \t]([^\n]*)", fixed)
    return first is not None and len(first.group(1).split()) >= 6


def _colours_by_position(v: np.ndarray, f: np.ndarray, obj_colours: tuple) -> np.ndarray | None:
    """The 8-bit colours (len(v), 4) of the OBJ vertices trimesh's part (vertices v, faces f) was
    made of: each corner the colour of the `v` line its face names (the faces as trimesh parsed
    them, recorded by _obj_faces_parsed, whose corners are the part's, bit for bit; vertices at
    one position took the last one's before), else by position (vertices at one position the last
    one's); None when a position is none of the OBJ's."""
    pos, rgba, parsed = obj_colours
    start = parsed.get("next", 0)  # (the parts come in the order trimesh parsed them: the next one first)
    for k in [*range(start, len(parsed["faces"])), *range(start)]:
        faces = parsed["faces"][k]
        if faces.shape != f.shape or not faces.size or faces.min() < 0 or faces.max() >= len(pos):
            continue
        index = np.full(len(v), -1, np.int64)  # (the OBJ v index of each of the part's vertices)
        index[f.reshape(-1)] = faces.reshape(-1)
        if (index >= 0).all() and np.array_equal(index[f], faces) and np.array_equal(pos[index], v):
            parsed["next"] = k + 1
            return rgba[index]
    _, inverse = np.unique(np.concatenate([pos, v]), axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    of = np.full(inverse.max() + 1, -1, np.int64)
    of[inverse[:len(pos)]] = np.arange(len(pos))
    k = of[inverse[len(pos):]]
    return None if (k < 0).any() else rgba[k]


_OBJ_FACES = threading.local()  # (the list _obj_faces_parsed's current block records into, per thread)
_OBJ_CHUNKS = threading.local()  # (the usemtl names _obj_part_materials' current block records, per thread)


def _wrap_obj_functions(names: tuple, local, record) -> None:
    """Wrap trimesh's OBJ functions `names` (once: a mark on the wrapper) so that each call inside
    a recording block gives its output to `record(into, out)`, `into` the block's list on this
    thread (`local.into`; None outside a block). A function trimesh lacks is left out."""
    obj = _trimesh().exchange.obj
    mark = "_records_" + str(id(local))
    for name in names:
        original = getattr(obj, name, None)
        if original is None or getattr(original, mark, False):
            continue

        def wrapped(*args, _original=original, **kwargs):
            out = _original(*args, **kwargs)
            into = getattr(local, "into", None)
            if into is not None:
                record(into, out)
            return out

        setattr(wrapped, mark, True)
        setattr(obj, name, wrapped)


def _record_chunks(into: dict, out) -> None:
    if isinstance(out, list):
        into["parts"] = [(t[0], t[-1]) if isinstance(t, (tuple, list)) and len(t) > 1 and isinstance(t[-1], str)
                         else (None, None) for t in out]


def _record_vertices(into: dict, out) -> None:
    if isinstance(out, (tuple, list)) and out and out[0] is not None:
        into["vertices"] = np.asarray(out[0], np.float64)


def _record_faces(into: list, out) -> None:
    if isinstance(out, (tuple, list)) and out and out[0] is not None:
        into.append(np.asarray(out[0]))


@contextlib.contextmanager
def _obj_part_materials():
    """A dict that, after the block, holds what trimesh's OBJ loader read within it to make its
    parts of: "parts", the (usemtl name or None, face text) of each, from the (material,
    object, group, chunk) tuples its _preprocess_faces and _group_by return, and "vertices",
    the positions its _parse_vertices read (_obj_part_names pairs them with the parts).
    trimesh names the parts by material only where the file's libraries give it two or more
    materials; else by an object's name, and an OBJ whose MTL is missing had its red wall, green
    wall and light called 'floor', 'floor_1', 'floor_2' (Embree's Cornell box). (Wrappers
    installed once, recording only inside the block; a trimesh without those functions: nothing
    recorded, trimesh's names kept.)"""
    _wrap_obj_functions(("_preprocess_faces", "_group_by"), _OBJ_CHUNKS, _record_chunks)
    _wrap_obj_functions(("_parse_vertices",), _OBJ_CHUNKS, _record_vertices)
    held, _OBJ_CHUNKS.into = getattr(_OBJ_CHUNKS, "into", None), {}
    try:
        yield _OBJ_CHUNKS.into
    finally:
        _OBJ_CHUNKS.into = held


def _face_refs(chunk: str, first: bool) -> np.ndarray | None:
    """The position indices (from 0, as trimesh reads them: a negative one from the end) of the
    corners of the faces (of three corners or more) of an OBJ's face text, or (`first`) the
    first three corners of its first face; None where there is none or one is no number or 0."""
    import re

    face = r"(?m)^f[ \t]+(\S+[ \t]+\S+[ \t]+\S+)" + ("" if first else ".*$")
    if first:
        found = re.search(face, chunk)
        text = found.group(1) if found else ""
    else:
        text = " ".join(m.group(0)[1:] for m in re.finditer(face, chunk))
    try:
        k = np.array(re.sub(r"/\S*", "", text).split(), np.int64)
    except (ValueError, OverflowError):
        return None
    return np.where(k > 0, k - 1, k) if k.size and not (k == 0).any() else None


def _corners_key(k: np.ndarray | None, v: np.ndarray, whole: bool) -> bytes | None:
    """The positions (float64 bytes) of the corners `k` (_face_refs) in `v`, in their order, or
    (`whole`) the distinct ones sorted; None where one is out of range."""
    if k is None or k.min() < -len(v) or k.max() >= len(v):
        return None
    return np.unique(v[np.unique(np.where(k < 0, k + len(v), k))], axis=0).tobytes() if whole else v[k].tobytes()


def _obj_part_names(loaded, recorded: dict) -> dict:
    """{trimesh's name of a part: its usemtl name} for an OBJ of several parts (one per usemtl
    name) where trimesh did not name them so (`recorded`: _obj_part_materials'); the faces
    before any usemtl keep trimesh's name. Each part is paired with the face text whose first
    face is its first triangle (trimesh's first triangle of a face is its first three corners),
    not by trimesh's order of its parts; two texts that begin with the same triangle (a sheet
    in two materials, then other faces) by the positions their faces use, all of them. {}
    (trimesh's names) where a part has no such text, or two (as two parts or texts alike so),
    or two parts would share a name."""
    geometry = getattr(loaded, "geometry", {})
    parts, v = recorded.get("parts") or [], recorded.get("vertices")
    if len(geometry) < 2 or len(parts) != len(geometry) or v is None or v.ndim != 2 or v.shape[1] != 3:
        return {}
    texts = [(m, chunk, None if chunk is None else _corners_key(_face_refs(chunk, True), v, False))
             for m, chunk in parts]
    shared = {key for key, n in collections.Counter(key for _, _, key in texts).items() if n > 1}

    by_face: dict = {}  # (a first triangle two texts share: with the positions of all their faces)
    for m, chunk, key in texts:
        by_face.setdefault((key, _corners_key(_face_refs(chunk, False), v, True) if key in shared else None),
                           []).append(m)
    if any(k[0] is None or k[0] in shared and k[1] is None or len(ms) > 1 for k, ms in by_face.items()):
        return {}  # (a text without a face, or two alike)
    given, used = {}, set()
    for name, tm in geometry.items():
        f = getattr(tm, "faces", None)
        pv = np.asarray(tm.vertices, np.float64)
        first = pv[f[0]].tobytes() if f is not None and len(f) else None
        key = (first, np.unique(pv[np.unique(f)], axis=0).tobytes() if first in shared else None)
        if key not in by_face or key in used:  # (no text begins with its first triangle, or another part's)
            return {}
        used.add(key)
        m = by_face[key][0]
        if m is not None and str(m) and name != str(m):
            given[name] = str(m)
    if len({given.get(n, n) for n in geometry}) != len(geometry):  # (a name twice: trimesh's kept)
        return {}
    return given


@contextlib.contextmanager
def _obj_faces_parsed(record: bool = True):
    """A list of the faces (OBJ v indices from 0, as an array per part) trimesh's OBJ loader
    parses within the block (its _parse_faces_vectorized and _parse_faces_fallback): trimesh keeps
    no index of the `v` line a vertex came from, and _colours_by_position needs it. (Wrappers
    installed once, recording only inside the block, on this thread; a trimesh without those
    functions: nothing recorded, the colours by position.)"""
    _wrap_obj_functions(("_parse_faces_vectorized", "_parse_faces_fallback"), _OBJ_FACES, _record_faces)
    held, _OBJ_FACES.into = getattr(_OBJ_FACES, "into", None), [] if record else None
    try:
        yield _OBJ_FACES.into if record else []
    finally:
        _OBJ_FACES.into = held


def control_characters(text: str) -> list[str]:
    """The characters of `text` that end or break a printed line: C0 and C1 controls (a newline,
    a tab, an escape) and the line and paragraph separators (str.splitlines ends a line at
    those, at U+0085 and at U+001C..U+001E too)."""
    import unicodedata

    return [ch for ch in text if unicodedata.category(ch) in ("Cc", "Zl", "Zp")]


def printable(text: str) -> str:
    """`text` with each of its control_characters escaped as Python writes it (`\\n`, `\\x1b`,
    `\\u2028`): a name from a mesh file (a glTF node's, an OBJ's `o` or `usemtl`) or a file's
    stem, printed on one line wherever it is printed."""
    if not control_characters(text):
        return text
    return "".join(ch.encode("unicode_escape").decode("ascii") if control_characters(ch) else ch for ch in text)


def mesh_names(own: list[str], label: str | None = None) -> list[str]:
    """The names of a mesh file's parts (`own`: each part's name in the file, in order, its
    control characters escaped: printable), one each, none twice: a name the file gives two parts (a glTF mesh two nodes place, two meshes
    of one name) is the first's, the others' it with the first free `_N` after it (as trimesh
    makes names unique); with the [[mesh]]'s `label`, `label/part` (`box/red`), or the label
    alone for a file of one part."""
    own = [printable(name) for name in own]
    if label and len(own) == 1:
        return [label]
    taken, seen, out = set(own), set(), []
    for name in own:
        if name in seen:
            k = 1
            while f"{name}_{k}" in taken:
                k += 1
            name = f"{name}_{k}"
            taken.add(name)
        seen.add(name)
        out.append(f"{label}/{name}" if label else name)
    return out


def _convert(c: _Checker, tm, path: Path, key: str, albedo_override, name: str, gltf_ext: dict | None = None,
             mtl_ext: dict | None = None, keep_uvs: bool = False, textured: bool = False,
             no_material: str | None = None, obj_colours: tuple | None = None, several: bool = False) -> Mesh:
    """The Mesh `name` (mesh_names) of the trimesh part `tm` of the file `path`; `several`: the
    file has other parts, and its errors name this one."""
    v = np.asarray(tm.vertices, np.float64)
    f = np.asarray(tm.faces, np.int64)
    which = f"{path.name}: {name}" if several else path.name
    if not np.all(np.isfinite(v)):
        bad = int(np.count_nonzero(~np.all(np.isfinite(v), axis=1)))
        c.fail(key, f"{which}: {bad} vertices are NaN or infinite")
    _check_float32(c, key, v, which)
    if f.min() < 0 or f.max() >= len(v):
        c.fail(key, f"{path.name}: {name}: a face refers to vertex {f.min() if f.min() < 0 else f.max()} of its {len(v)} "
                    "(counting from 0)")
    has_normals = "vertex_normals" in tm._cache.cache
    if has_normals:
        n = np.asarray(tm.vertex_normals, np.float64)
        ok = np.isfinite(n).all(axis=1) & (np.linalg.norm(n, axis=1) > 1e-12)
        if not ok.all() and path.suffix.lower() in (".glb", ".gltf"):
            # glTF's flat normals are for a primitive without NORMAL: one that has it keeps its
            # normals, a zero or NaN one (exporters write them for degenerate corners) replaced
            # by its faces' area-weighted mean (the whole primitive was flat-shaded)
            n = np.where(ok[:, None], n, 0.0)
            p = v[f]
            area = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
            around = np.zeros_like(v)
            for k in range(3):
                np.add.at(around, f[:, k], area)
            n[~ok] = around[~ok]
            lost = np.linalg.norm(n, axis=1) <= 1e-12  # (in no face with an area: not drawn)
            n[lost] = (0.0, 0.0, 1.0)
        elif not ok.all():
            has_normals = False
    uvs = None
    visual = tm.visual
    uv = getattr(visual, "uv", None)
    if uv is not None and len(uv) == len(v):
        uvs = np.asarray(uv, np.float32).reshape(len(v), -1)
        if uvs.shape[1] < 2:  # OBJ `vt u` (v is optional, 0): trimesh keeps one column, drawn as garbage
            uvs = np.concatenate([uvs, np.zeros((len(v), 2 - uvs.shape[1]), np.float32)], axis=1)
        uvs = np.ascontiguousarray(uvs[:, :2])
    albedo, texture, colors = _material(visual, linear_colours=path.suffix.lower() in (".glb", ".gltf"),
                                        gltf_ext=gltf_ext)
    mat = getattr(visual, "material", None)
    rgba = _colours_by_position(v, f, obj_colours) if obj_colours is not None and colors is None else None
    if rgba is not None:  # an OBJ's vertex colours beside vt or a material (trimesh dropped them): sRGB, as without
        colors = srgb_to_linear(rgba[:, :3] / 255.0).astype(np.float32)
    if mat is not None and (not hasattr(mat, "alphaMode") and not hasattr(mat, "_name")
                            or hasattr(mat, "alphaMode") and getattr(mat, "name", None) == no_material):
        # trimesh's stand-in for no material (none in the file, its MTL or usemtl name missing): a
        # grey of 0.4 times a 2 x 2 texture of sRGB 100 (albedo 0.05); the default albedo instead
        # (glTF: the loader's stand-in for a primitive with uvs, gltf.NO_MATERIAL)
        albedo, texture, mat = np.array(DEFAULT_ALBEDO), None, None
    if mat is None and (textured or rgba is not None):  # (the [[mesh]]'s texture or the vertex colours are the
        albedo = np.ones(3)                              # colour, as on a primitive, or as without vt)
    if colors is not None and len(colors) != len(v):
        colors = None
    if texture is not None and uvs is None and path.suffix.lower() in (".obj", ".gltf", ".glb"):
        # (drawn, it was the texel at uv (0, 0) all over; the path-traced reference leaves it out)
        what = ("a map_Kd but the mesh has no texture coordinates (vt), or not on every face"
                if path.suffix.lower() == ".obj" else "a baseColorTexture but the primitive has no texture coordinates (TEXCOORD_n) for it")
        warnings.warn(f"{path.name}: material {getattr(mat, 'name', None) or '?'!r} has {what}: drawn without it",
                      stacklevel=3)
        texture = None
    face_colours = None
    if getattr(visual, "kind", None) == "face" and len(visual.face_colors) == len(f):
        # a PLY's (or OFF's) colour per face, 8-bit sRGB: each face's corners get it (below)
        face_colours = srgb_to_linear(np.asarray(visual.face_colors)[:, :3] / 255.0).astype(np.float32)
        albedo = np.ones(3)
    if mat is not None and path.suffix.lower() == ".obj":
        # MTL Kd as written (trimesh keeps 8 bits: Kd 0.001 was 0, "Kd 0.5" alone, g and b being
        # r, the default albedo); a material without Kd: trimesh's 0.4 grey before, now the
        # default albedo, or white under its map_Kd (the map is the colour)
        kd = ((mtl_ext or {}).get(getattr(mat, "name", None)) or {}).get("kd")
        albedo = np.clip(np.array(kd, np.float64), 0.0, 1.0) if kd is not None else \
            (np.ones(3) if texture is not None else np.array(DEFAULT_ALBEDO))
    if not has_normals and path.suffix.lower() in (".glb", ".gltf"):
        # glTF: "When normals are not specified, client implementations MUST calculate flat
        # normals" (3.7.2.1): one vertex per corner, each with its face's normal
        source = f.reshape(-1)
        p = v[f]
        n = np.repeat(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), 3, axis=0)
        v, f = v[source], np.arange(len(source)).reshape(-1, 3)
        uvs = None if uvs is None else uvs[source]
        colors = None if colors is None else colors[source]
    elif not has_normals:
        # no normals in the file (nor an OBJ's smoothing groups, made its vn: _obj_smoothing_groups):
        # smooth only across edges under 30 degrees, keep hard edges hard;
        # the vertices split along hard edges keep their per-vertex attributes (uvs, colours)
        v, f, n, source, order = _smooth_normals(v, f)
        uvs = None if uvs is None else uvs[source]
        colors = None if colors is None else colors[source]
        face_colours = None if face_colours is None else face_colours[order]
    n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-20)
    if face_colours is not None:  # (trimesh's face colours were left out: the default albedo)
        corner = f.reshape(-1)
        v, n, f = v[corner], n[corner], np.arange(len(corner)).reshape(-1, 3)
        uvs = None if uvs is None else uvs[corner]
        colors = np.repeat(face_colours, 3, axis=0)

    # glTF: its material extensions; OBJ: its MTL maps' placement (_mtl_texture_options)
    mext = (gltf_ext or {}).get(getattr(mat, "name", None), {}) if hasattr(mat, "alphaMode") else \
        (mtl_ext or {}).get(getattr(mat, "name", None), {})
    if "tex_coord" in mext:
        warnings.warn(f"{path.name}: material {mat.name!r} maps a texture with uv set {mext['tex_coord']}: the "
                      "first set (TEXCOORD_0) is used", stacklevel=3)
    if "uv_transform_differs" in mext:  # (one set of uvs: one texture transform for all the maps)
        differ, of = mext["uv_transform_differs"], mext.get("uv_transform_of")
        used = f"its {of}'s" if of else "none"
        warnings.warn(f"{path.name}: material {mat.name!r}: its {', '.join(differ)} {'has' if len(differ) == 1 else 'have'} "
                      f"another KHR_texture_transform: {used} is used for all its maps", stacklevel=3)
    if uvs is not None and "uv_transform" in mext:
        # trimesh's uvs are OpenGL's (v up): the transform applies to glTF's (v down) (as does an MTL's)
        g = np.stack([uvs[:, 0], 1.0 - uvs[:, 1], np.ones(len(uvs))], axis=1) @ mext["uv_transform"].T
        uvs = np.stack([g[:, 0], 1.0 - g[:, 1]], axis=1).astype(np.float32)
    if texture is not None and "colour_options" in mext:  # MTL map_Kd -mm
        texture = np.concatenate([_mm_8bit(texture[..., :3], mext["colour_options"]), texture[..., 3:]], axis=-1)
    texture, cutoff = _alpha_mask(mat, texture, path, uvs is not None, gltf_ext)
    if albedo_override is not None:  # the [[mesh]]'s albedo instead of the file's colours: maps and vertex colours
        albedo = np.array(albedo_override, np.float64)
        texture = None if cutoff is None else _alpha_only(texture)
        colors = None
    transmittance = _transmittance(mat, path, gltf_ext)
    normal_map, normal_scale, height = (None, 1.0, None) if transmittance is not None else \
        _normal_map(mat, path, uvs is not None, gltf_ext)
    emission = _emission(mat, gltf_ext, path, c, key)
    emission_texture = _emission_texture(mat, path, uvs is not None) if emission is not None else None
    occlusion = _occlusion(mat, path, uvs is not None) if transmittance is None else None
    if texture is None and normal_map is None and height is None and emission_texture is None and occlusion is None \
            and not keep_uvs:  # (kept for the [[mesh]]'s own maps: "has no texture coordinates" was said of a file with them)
        uvs = None
    sampler = mext.get("sampler")
    if sampler is not None and any(sampler["mirrored"]) and uvs is not None:
        texture, normal_map, emission_texture, occlusion, height = (
            _mirror_tiled(im, sampler["mirrored"]) for im in (texture, normal_map, emission_texture, occlusion, height))
        uvs = (uvs * np.where(sampler["mirrored"], 0.5, 1.0)).astype(np.float32)
        sampler = dict(sampler, mirrored=(False, False))
    v, n = v.astype(np.float32), n.astype(np.float32)
    f = f.astype(np.uint32)
    tangents = maps.tangent_frames(v, n, uvs, f) if normal_map is not None else None
    return Mesh(name, v, n, f, albedo, uvs, colors,
                texture, transmittance, cutoff, emission, emission_texture, normal_map, normal_scale, tangents,
                occlusion, mext.get("occlusion_strength", 1.0), sampler, height)


def _mirror_tiled(img: np.ndarray | None, mirrored: tuple[bool, bool]) -> np.ndarray | None:
    """A map with glTF's MIRRORED_REPEAT wrap (moderngl has only repeat and clamp) as one twice
    as wide (u) or tall (v) holding it and its mirror image, to draw with REPEAT at half the uvs:
    uvs in [1, 2] then show the image mirrored, as the wrap does. Rows are top first and the
    mesh's v is up: at v / 2 in [0, 0.5] the bottom half, the image itself."""
    if img is None:
        return None
    if mirrored[0]:
        img = np.concatenate([img, img[:, ::-1]], axis=1)
    if mirrored[1]:
        img = np.concatenate([img[::-1], img], axis=0)
    return np.ascontiguousarray(img)


MTL_COLOURS = {"kd": "Kd", "ke": "Ke", "tf": "Tf"}  # the MTL colours the loader reads (Ka and Ks are not drawn)
MTL_NUMBERS = {"d": "d", "tr": "Tr", "illum": "illum"}  # its numbers: the opacity, 1 - it, the model (glass or not)
MTL_VALUES = {**MTL_COLOURS, **MTL_NUMBERS}  # the statements of values the loader reads (not maps)
# statements not given to trimesh: Ka, Ks and Ns are not drawn, and trimesh's material of one it
# makes no colour or number of (`Ks 1 2 3 4 5`, `Ns 1 2`) failed, which dropped every material
# of the library (the albedos default, no emission, no glass) without a word; the others are
# its material's parameter names, not MTL's (`image foo` ended in a traceback; `self 1`, its
# constructor's own first parameter, dropped every material of the library in silence)
MTL_NOT_FOR_TRIMESH = {"ka", "ks", "ns", "image", "diffuse", "ambient", "specular", "glossiness", "name", "self"}
GLASS_ILLUM = {4, 6, 7, 9}  # MTL illumination models with transparency (glass, refraction)


# MTL map statement options (the MTL specification) and how many values each takes (a word count, or
# (1, k): 1 to k numbers, the later ones optional: "-o u [v [w]]", "-mm base [gain]")
MTL_MAP_OPTIONS = {"-blendu": 1, "-blendv": 1, "-boost": 1, "-mm": (1, 2), "-o": (1, 3), "-s": (1, 3), "-t": (1, 3),
                   "-texres": 1, "-clamp": 1, "-bm": 1, "-imfchan": 1, "-type": 1, "-cc": 1}
MTL_OPTIONS_USED = {"-bm", "-blendu", "-blendv", "-boost", "-texres", "-type",  # the rest change the picture: a warning
                    "-s", "-o", "-clamp"}  # (applied by _mtl_texture_options)
MTL_UV_OPTIONS = ("-s", "-o", "-clamp")
# maps whose values -mm (base + gain x value) is applied to: the colour maps drawn and the scalar maps read
MTL_MM_MAPS = {"map_kd", "map_ke", "map_d", "bump", "map_bump"}
# scalar maps whose channel -imfchan picks (the cut-out's dissolve, the bump map's heights)
MTL_SCALAR_MAPS = {"map_d", "bump", "map_bump"}
MTL_CHANNELS = {"r": "red", "g": "green", "b": "blue", "m": "matte (alpha)", "l": "luminance"}  # (z-depth: no image has one)
MTL_OPTION_DEFAULTS = {"-clamp": ["off"], "-cc": ["off"], "-o": [0.0] * 3, "-s": [1.0] * 3, "-t": [0.0] * 3, "-mm": [0.0, 1.0]}


def _mtl_texture_options(path: Path, statements: list) -> dict[str, dict]:
    """An OBJ's materials' texture placement from the map statements of its libraries
    (_mtl_statements): {material: {"uv_transform": 3 x 3 matrix (as a glTF texture transform: on
    uvs with v down), "sampler": clamped, "colour_options": its map_Kd's options when they have a
    -mm (_mm_8bit), "kd": its Kd as written (trimesh keeps 8 bits of it)}}. The MTL
    specification's -s (scale) and -o (origin offset) give uv' = s uv + o; -clamp on maps one copy
    (clamped to the edge) instead of repeating it. The options of map_Kd, else of the material's
    first map that has any, apply to all its maps (a mesh has one set of uvs): other maps that
    place theirs differently warn."""
    if path.suffix.lower() != ".obj":
        return {}
    found: dict[str, dict] = {}
    differ: dict[str, list] = {}
    out: dict[str, dict] = {}
    for lib, material, keyword, opts, _ref in statements:
        if keyword == "Kd" and material is not None:
            kd = _floats(_ref.split())
            if kd and all(math.isfinite(x) for x in kd):  # (the rest warned of: _warn_missing_materials)
                out.setdefault(material, {})["kd"] = (kd + kd[:1] * 2)[:3]  # ("Kd r": g and b are r)
            continue
        if material is None or keyword is None or keyword in MTL_VALUES.values():
            continue
        if keyword.lower() == "map_kd" and _mtl_mm(opts) is not None:  # (trimesh reads the image, not its options)
            out.setdefault(material, {})["colour_options"] = opts
        place = tuple((o, tuple(_floats(opts[o]) if o != "-clamp" else [x.lower() for x in opts[o]]))
                      for o in MTL_UV_OPTIONS if o in opts and not _is_default_option(o, opts[o]))
        first = found.get(material)
        if first is None or (keyword.lower() == "map_kd" and first["keyword"].lower() != "map_kd"):
            if first is not None and first["place"] != place:
                differ.setdefault(lib, []).append(f"{first['keyword']} of {material!r}")
            found[material] = {"keyword": keyword, "place": place}
        elif first["place"] != place:
            differ.setdefault(lib, []).append(f"{keyword} of {material!r}")
    for lib, which in differ.items():
        warnings.warn(f"{lib}: {', '.join(dict.fromkeys(which))}: its -s/-o/-clamp differ from the material's "
                      "map_Kd (else its first map; one set of uvs for all maps of a material): drawn with those",
                      stacklevel=4)
    for material, f in found.items():
        place = dict(f["place"])
        if not place:
            continue
        su, sv = (list(place.get("-s", ())) + [1.0, 1.0])[:2]  # (v and w are optional: 1 and 0)
        ou, ov = (list(place.get("-o", ())) + [0.0, 0.0])[:2]
        if not all(math.isfinite(x) and abs(x) < 1e6 for x in (su, sv, ou, ov)):
            warnings.warn(f"material {material!r}: map -s/-o {su:g} {sv:g} / {ou:g} {ov:g} are not usable numbers: "
                          "not applied", stacklevel=4)
            continue
        # OBJ's v points up; in glTF's v-down convention v' = s v + o becomes v' = s v + (1 - s - o)
        ext = out.setdefault(material, {})
        ext["uv_transform"] = np.array([[su, 0.0, ou], [0.0, sv, 1.0 - sv - ov], [0.0, 0.0, 1.0]])
        if place.get("-clamp") == ("on",):
            ext["sampler"] = {"repeat": (False, False), "mirrored": (False, False), "nearest": False}
    return out


def _is_default_option(o: str, v) -> bool:
    d = MTL_OPTION_DEFAULTS.get(o)
    return d is not None and ([x.lower() for x in v] == d if isinstance(d[0], str) else _floats(v) == d[:len(v)])


MTL_MAPS_NOT_DRAWN = ("decal", "map_decal", "disp", "map_disp")  # maps that would change the picture, not applied


def _mtl_options_not_applied(keyword: str, opts: dict) -> list[str]:
    """The options of an MTL map statement (_mtl_map) that change its picture and are not applied:
    -mm on a map that is not in MTL_MM_MAPS (or not two usable numbers), -imfchan on a map that
    is not a scalar one (or a channel no image has: z-depth, or no channel at all), -t and -cc."""
    kind, out = keyword.lower(), []
    for o, v in opts.items():
        if o in MTL_OPTIONS_USED or _is_default_option(o, v):
            continue
        if o == "-mm" and kind in MTL_MM_MAPS and _mtl_mm(opts) is not None:
            continue
        if o == "-imfchan" and kind in MTL_SCALAR_MAPS and _mtl_channel(opts) is not None:
            continue
        out.append(f"{o} {' '.join(v)}" if o == "-imfchan" else o)
    return out


def _mtl_mm(opts: dict) -> tuple[float, float] | None:
    """A map's -mm as (base, gain): its values become base + gain x value (the MTL specification:
    base adds, gain expands the range; gain 1 when only base is given); None when absent, the
    default (0, 1) or not finite numbers."""
    v = _floats(opts.get("-mm", []))
    if not v or not all(math.isfinite(x) and abs(x) < 1e6 for x in v):
        return None
    base, gain = (v + [1.0])[:2]
    return None if (base, gain) == (0.0, 1.0) else (base, gain)


def _mtl_channel(opts: dict) -> str | None:
    """A map's -imfchan as one of MTL_CHANNELS (lower case), or None (absent, z, or unknown)."""
    v = [x.lower() for x in opts.get("-imfchan", [])]
    return v[0] if len(v) == 1 and v[0] in MTL_CHANNELS else None


def _mtl_scalar_map(img, opts: dict, alpha_first: bool = False) -> tuple[np.ndarray, bool]:
    """(values (H, W) float32, whether -imfchan m found no alpha): a scalar MTL map (map_d, bump)
    read from a PIL image as the channel its -imfchan picks, in [0, 1] (16-bit greys over 65535),
    then its -mm (base + gain x value, unclipped). Without -imfchan: luminance, the MTL
    specification's default ("l"); with alpha_first (map_d), the alpha of an image that has one,
    as Blender reads map_d. A single-channel image is its own red, green and blue; one without
    alpha has a matte of 1."""
    img = straight_alpha(img)
    key = key_alpha(img)  # (a tRNS colour's texels: transparent)
    has_alpha = img.mode in ("RGBA", "LA", "PA", "RGBa", "La") or (img.mode == "P" and "transparency" in img.info) \
        or key is not None
    chan = _mtl_channel(opts) or ("m" if alpha_first and has_alpha else "l")
    wide = wide_grey(img)
    if chan == "m":
        v = key / np.float32(255.0) if key is not None else \
            np.asarray(img.convert("RGBA").getchannel("A"), np.float32) / 255.0 if has_alpha else \
            np.ones(img.size[::-1], np.float32)
    elif wide is not None:
        v = wide.astype(np.float32)
    elif chan == "l" or img.mode in ("L", "1"):
        v = np.asarray(img.convert("L"), np.float32) / 255.0
    else:
        v = pixels(img, "RGB")[..., "rgb".index(chan)].astype(np.float32) / 255.0
    mm = _mtl_mm(opts)
    if mm is not None:
        v = mm[0] + mm[1] * v
    return np.ascontiguousarray(v, np.float32), chan == "m" and not has_alpha


def _mm_8bit(rgb: np.ndarray, opts: dict) -> np.ndarray:
    """A colour map's 8-bit values (as the file has them, sRGB-encoded) under its -mm
    (base + gain x value, clipped to [0, 1]); unchanged without one."""
    mm = _mtl_mm(opts)
    if mm is None:
        return rgb
    return np.clip(np.round((mm[0] + mm[1] * rgb.astype(np.float64) / 255.0) * 255.0), 0, 255).astype(np.uint8)


def _mtl_map(v) -> tuple[dict, str]:
    """An MTL map statement's value (a string, or the words trimesh keeps) as ({option: its
    values}, file name): the options come first, the name is the rest (spaces kept), with
    Windows separators made "/"; ({}, "") when absent."""
    words = [str(x) for x in v] if isinstance(v, (list, tuple)) else str(v or "").split()
    opts, i = {}, 0
    while i < len(words) - 1 and words[i].lower() in MTL_MAP_OPTIONS:
        n = MTL_MAP_OPTIONS[words[i].lower()]
        if isinstance(n, tuple):  # as many numbers as follow, up to its most, the name left over
            most, n = n[1], 0
            while n < most and i + 1 + n < len(words) - 1 and _floats(words[i + 1 + n]):
                n += 1
        opts[words[i].lower()] = words[i + 1:i + 1 + n]
        i += 1 + n
    return opts, " ".join(words[i:]).replace("\\", "/")


def _mtl_file(path: Path, lib: str, ref: str) -> Path | None:
    """The image an MTL map statement of the OBJ `path`'s library `lib` names (`ref`, "/"
    separators: _mtl_map): beside the library, else beside the OBJ, else its file name alone in
    either folder (an absolute path of the machine that wrote the file: `C:/Users/me/wood.png`);
    None if none is."""
    if not ref:
        return None
    folders = ((path.parent / lib.replace("\\", "/")).parent, path.parent)
    for name in (ref, ref.rsplit("/", 1)[-1]):
        for folder in folders:
            if (folder / name).is_file():
                return (folder / name).resolve()
    return None


def _is_mtl_map(keyword: str) -> bool:
    return keyword.lower().startswith("map_") or keyword.lower() in ("bump", "norm", "disp", "decal", "refl")


def _mtl_plain_map_kd(data: bytes, path: Path, lib: str) -> bytes:
    """MTL text (as UTF-8, without comments: _mtl_lines) with each map_Kd statement as trimesh
    5.2 reads it: the file name alone (it takes the whole rest of the line as the name, options
    and backslashes included); a Kd of one value as its three; no MTL_NOT_FOR_TRIMESH statements
    (Ka, Ks, Ns). Every map's image found (_mtl_file) is named by its path from the OBJ's folder: trimesh looks for it beside the OBJ
    only, and not at all in a folder above it (`../textures/wood.png`: an untextured surface
    without a word); the loader's other maps (map_Ke, map_d, bump, norm) are read from these
    names too."""
    lines = _mtl_lines(data)
    for k, line in enumerate(lines):
        words = line.split()
        if words and _is_mtl_map(words[0]):
            opts, ref = _mtl_map(words[1:])
            found = _mtl_file(path, lib, ref)
            name = ref if found is None else Path(os.path.relpath(found, path.parent.resolve())).as_posix()
            if words[0].lower() == "map_kd":
                lines[k] = f"map_Kd {name}"
            elif found is not None:
                lines[k] = " ".join(words[:len(words) - len(ref.split())] + [name])
        elif words and words[0].lower() in MTL_NOT_FOR_TRIMESH:
            lines[k] = ""
        elif words and words[0].lower() == "kd" and len(words) in (2, 3) and _floats(words[1:]):
            # "Kd r" (g and b are r): trimesh's material of one or two values fails, and so is dropped
            lines[k] = " ".join(words[:1] + (words[1:] + words[1:2] * 2)[:3])
    return "\n".join(lines).encode("utf-8")


def _obj_resolver(path: Path, libs: list[str]):
    """The resolver trimesh reads an OBJ's material library and textures through: names with
    Windows separators found, map_Kd statements made plain (_mtl_plain_map_kd)."""
    trimesh = _trimesh()

    class Resolver(trimesh.resolvers.FilePathResolver):
        def get(self, name: str):
            name = name.replace("\\", "/")
            if len(libs) > 1 and name.lower().endswith(".mtl") and (
                    name == libs[0].replace("\\", "/") or not (path.parent / name).is_file()):
                # trimesh reads the first mtllib line's rest as its one library: give it them all
                found = [lib.replace("\\", "/") for lib in libs if (path.parent / lib.replace("\\", "/")).is_file()]
                return b"\n".join(_mtl_plain_map_kd(super(Resolver, self).get(n), path, n) for n in found)
            data = super().get(name)
            return _mtl_plain_map_kd(data, path, name) if name.lower().endswith(".mtl") else data

    # (allow_anywhere: a library or image in a folder above the OBJ's, `mtllib ../m.mtl`, is read,
    # as every modelling tool reads it; trimesh 5 refuses it, and the surface lost its material)
    return Resolver(str(path), allow_anywhere=True)


def _floats(v) -> list[float]:
    """An MTL value as trimesh keeps it (a number, or a list of strings) -> floats; [] if unreadable."""
    try:
        return [float(x) for x in (v if isinstance(v, (list, tuple)) else [v])]
    except (TypeError, ValueError):
        return []


def _transmittance(mat, path: Path, gltf_ext: dict | None = None) -> np.ndarray | None:
    """A material's glass transmittance (linear RGB), or None for an opaque diffuse surface.

    MTL: `illum` 4, 6, 7 or 9 is glass that passes its transmission filter `Tf`; otherwise a
    dissolve `d` < 1 (or `Tr` = 1 - d > 0) passes (1 - d) x Tf. glTF: KHR_materials_transmission
    passes transmissionFactor x the base colour (tinted glass); else alphaMode BLEND passes
    (1 - alpha). The G-buffer holds one surface per pixel, so a surface at least half opaque
    (d or alpha >= 0.5) stays an opaque diffuse surface (with a warning), one less opaque becomes
    a filter. trimesh reads neither field into its colours (it keeps Kd's alpha at 255).
    """
    if mat is None:
        return None
    name = getattr(mat, "name", None) or "?"
    if hasattr(mat, "alphaMode"):  # glTF PBR
        t = (gltf_ext or {}).get(getattr(mat, "name", None), {}).get("transmission", 0.0)
        if t > 0:
            t = min(t, 1.0)
            if t > 0.5:
                return t * np.clip(_base_color(mat, gltf_ext)[:3], 0.0, 1.0)
            warnings.warn(f"{path.name}: material {name!r} is partly transmissive (transmissionFactor {t:g}): drawn "
                          "opaque (the G-buffer holds one surface per pixel; over 0.5 it would be glass)", stacklevel=4)
            return None
        mode = str(getattr(mat, "alphaMode", None) or "OPAQUE").upper()
        if mode != "BLEND":
            return None
        return _dissolve(float(_base_color(mat, gltf_ext)[3]), np.ones(3), name, path, "alpha")
    kw = getattr(mat, "kwargs", None) or {}
    tf = _floats(kw.get("tf", [1.0]))
    tf = np.clip(np.array((tf * 3)[:3] if len(tf) == 1 else (tf + [1.0] * 3)[:3], np.float64), 0.0, 1.0)
    illum = _floats(kw.get("illum", []))
    if illum and int(illum[0]) in GLASS_ILLUM:
        return tf
    d = _floats(_without_halo(kw.get("d", [])))  # (its factor: warned of)
    tr = _floats(kw.get("tr", []))
    dissolve = d[0] if d else (1.0 - tr[0] if tr else 1.0)
    return _dissolve(dissolve, tf, name, path, "d")


def _normal_map(mat, path: Path, has_uvs: bool, gltf_ext: dict | None = None):
    """(normal map (H, W, 3) uint8 or None, its scale, height map (H, W) float32 or None): glTF
    normalTexture (x its scale), MTL `norm`, or MTL `map_Bump` / `bump` when that image is a
    normal map (-bm is its scale); a grey `map_Bump` / `bump` is a height map (x -bm), which a
    [[mesh]]'s bump_depth turns into a normal map (use_height_maps)."""
    none = (None, 1.0, None)
    if mat is None:
        return none
    name = getattr(mat, "name", None) or "?"
    if hasattr(mat, "alphaMode"):  # glTF PBR
        img = getattr(mat, "normalTexture", None)
        if img is None:
            return none
        scale = (gltf_ext or {}).get(getattr(mat, "name", None), {}).get("normal_scale", 1.0)
        rgb, height = pixels(img, "RGB"), None
    else:
        kw = getattr(mat, "kwargs", None) or {}
        key = next((k for k in ("norm", "map_bump", "bump") if kw.get(k)), None)
        if key is None:
            return none
        opts, file = _mtl_map(kw[key])
        scale = (_floats(opts.get("-bm", [])) or [1.0])[0]
        source = f"{'map_Bump' if key == 'map_bump' else key} {file!r}"
        try:
            from PIL import Image

            with Image.open(path.parent / file) as img:
                rgb = pixels(img, "RGB")
                grey, no_matte = _mtl_scalar_map(img, opts) if key != "norm" else (None, False)
        except Exception as exc:
            warnings.warn(f"{path.name}: material {name!r}: {source} cannot be read ({type(exc).__name__}): "
                          "no normal map", stacklevel=4)
            return none
        height = None
        # a channel picked (-imfchan) is a height map whatever the image looks like
        if key != "norm" and (_mtl_channel(opts) is not None or not maps.looks_like_normal_map(rgb)):
            rgb, height = None, grey
            if no_matte:
                warnings.warn(f"{path.name}: material {name!r}: {source} -imfchan m: the image has no alpha (matte) "
                              "channel: its heights are flat", stacklevel=4)
        elif key != "norm" and _mtl_mm(opts) is not None:
            warnings.warn(f"{path.name}: material {name!r}: {source} is a normal map: its -mm (for heights) is not "
                          "applied", stacklevel=4)
    if not has_uvs:
        warnings.warn(f"{path.name}: material {name!r} has a {'height' if height is not None else 'normal'} map but "
                      "the mesh has no texture coordinates: not used", stacklevel=4)
        return none
    if not math.isfinite(scale):
        scale = 1.0
    if height is not None:
        return None, 1.0, np.ascontiguousarray(height * scale, np.float32)
    return np.ascontiguousarray(rgb), float(scale), None


def _emission(mat, gltf_ext: dict | None = None, path: Path | None = None, c: _Checker | None = None,
              key: str = "mesh") -> np.ndarray | None:
    """Emitted radiance (W/sr/m^2) of a material: MTL Ke (1 when only a map_Ke is given), glTF
    emissiveFactor (x its KHR_materials_emissive_strength, by material name); None if black.
    With a checker `c`, one that is not finite or beyond float32 (glTF's; an MTL `Ke 1e39 1 1`,
    which made inf pixels, and `Ke nan 1 1`, dark without a word, are refused with their library's
    line by _warn_missing_materials first) is its error, as a scene file's emission is."""
    if mat is None:
        return None
    if hasattr(mat, "emissiveFactor"):
        e = getattr(mat, "emissiveFactor", None)
        e = [] if e is None else [float(x) for x in np.asarray(e, np.float64).reshape(-1)[:3]]
        e = [x * (gltf_ext or {}).get(getattr(mat, "name", None), {}).get("strength", 1.0) for x in e]
        if not e and getattr(mat, "emissiveTexture", None) is not None and path is not None:
            warnings.warn(f"{path.name}: material {getattr(mat, 'name', None) or '?'!r} has an emissiveTexture but "
                          "no emissiveFactor (glTF's default is 0): not emissive", stacklevel=4)
    else:
        kw = getattr(mat, "kwargs", None) or {}
        e = _floats(kw.get("ke", [1.0] if kw.get("map_ke") else []))
    if len(e) == 1:
        e = e * 3
    if len(e) == 3 and c is not None and not all(math.isfinite(x) and abs(x) <= FLOAT32_MAX for x in e):
        c.fail(key, f"{path.name if path is not None else '?'}: material {getattr(mat, 'name', None) or '?'!r}: "
                    f"emission [{', '.join(f'{x:g}' for x in e)}] is not finite or beyond float32's range "
                    f"(+-{FLOAT32_MAX:.3g}), which the GPU computes in")
    if len(e) != 3 or not all(math.isfinite(x) for x in e):
        return None
    e = np.maximum(np.array(e, np.float64), 0.0)
    return e if np.any(e > 0) else None


def _occlusion(mat, path: Path, has_uvs: bool) -> np.ndarray | None:
    """A glTF material's occlusionTexture as (H, W) uint8: its red channel (glTF packs occlusion,
    roughness and metalness as R, G, B of one image)."""
    img = getattr(mat, "occlusionTexture", None) if hasattr(mat, "alphaMode") else None
    if img is None:
        return None
    if not has_uvs:
        warnings.warn(f"{path.name}: material {getattr(mat, 'name', None) or '?'!r} has an occlusionTexture but the "
                      "mesh has no texture coordinates: not used", stacklevel=4)
        return None
    return np.ascontiguousarray(pixels(img, "RGB")[..., 0])


def _emission_texture(mat, path: Path, has_uvs: bool) -> np.ndarray | None:
    """An emitter's texture as (H, W, 3) uint8 sRGB: glTF emissiveTexture, MTL map_Ke."""
    name = getattr(mat, "name", None) or "?"
    if hasattr(mat, "emissiveFactor"):
        img, source = getattr(mat, "emissiveTexture", None), "emissiveTexture"
        if img is None:
            return None
        rgb = pixels(img, "RGB")
    else:
        opts, file = _mtl_map((getattr(mat, "kwargs", None) or {}).get("map_ke"))
        if not file:
            return None
        source = f"map_Ke {file!r}"
        try:
            from PIL import Image

            with Image.open(path.parent / file) as img:
                rgb = _mm_8bit(pixels(img, "RGB"), opts)
        except Exception as exc:
            warnings.warn(f"{path.name}: material {name!r}: {source} cannot be read ({type(exc).__name__}): "
                          "the emission is uniform", stacklevel=4)
            return None
    if not has_uvs:
        warnings.warn(f"{path.name}: material {name!r} has an {source} but the mesh has no texture coordinates: "
                      "the emission is uniform", stacklevel=4)
        return None
    return np.ascontiguousarray(rgb)


def _alpha_mask(mat, texture, path: Path, has_uvs: bool, gltf_ext: dict | None = None):
    """(texture, alpha cutoff or None): glTF alphaMode MASK cuts where the base colour's alpha
    (texture alpha x baseColorFactor alpha) is under alphaCutoff (default 0.5); an MTL `map_d`
    (a grey dissolve map) cuts where it is under 0.5. The alpha goes into the texture's alpha
    channel (a 1 x 1 white texture when there was none)."""
    if mat is None:
        return texture, None
    name = getattr(mat, "name", None) or "?"
    if hasattr(mat, "alphaMode"):
        if str(getattr(mat, "alphaMode", None) or "OPAQUE").upper() != "MASK":
            return texture, None
        a = float(_base_color(mat, gltf_ext)[3])
        cutoff = getattr(mat, "alphaCutoff", None)
        cutoff = 0.5 if cutoff is None else float(cutoff)
        tex = np.full((1, 1, 4), 255, np.uint8) if texture is None else texture.copy()
        tex[..., 3] = np.clip(tex[..., 3].astype(np.float64) * a + 0.5, 0, 255).astype(np.uint8)
        return tex, min(max(cutoff, 0.0), 1.0)
    kw = getattr(mat, "kwargs", None) or {}
    opts, ref = _mtl_map(kw.get("map_d"))
    if not ref:
        return texture, None
    file = path.parent / ref
    if not has_uvs:
        warnings.warn(f"{path.name}: material {name!r} has a map_d but the mesh has no texture coordinates: drawn opaque",
                      stacklevel=4)
        return texture, None
    try:
        from PIL import Image

        with Image.open(file) as img:
            # an image with alpha (often the map_Kd file itself): its alpha; else its grey (or its -imfchan)
            value, no_matte = _mtl_scalar_map(img, opts, alpha_first=True)
    except Exception as exc:  # a missing or unreadable map: the surface stays opaque, as a viewer would show it
        warnings.warn(f"{path.name}: material {name!r}: map_d {ref!r} cannot be read ({type(exc).__name__}): drawn opaque",
                      stacklevel=4)
        return texture, None
    if no_matte:
        warnings.warn(f"{path.name}: material {name!r}: map_d -imfchan m: {ref!r} has no alpha (matte) channel: drawn "
                      "opaque", stacklevel=4)
    alpha = np.round(np.clip(value, 0.0, 1.0) * 255.0).astype(np.uint8)
    if texture is None:
        texture = np.full(alpha.shape + (4,), 255, np.uint8)
    elif texture.shape[:2] != alpha.shape:
        from PIL import Image

        alpha = np.asarray(Image.fromarray(alpha).resize((texture.shape[1], texture.shape[0]), Image.BILINEAR), np.uint8)
    texture = texture.copy()
    texture[..., 3] = alpha
    return texture, 0.5


def _alpha_only(texture: np.ndarray) -> np.ndarray:
    """A cut-out's texture under an albedo override: white, its alpha kept."""
    out = np.full_like(texture, 255)
    out[..., 3] = texture[..., 3]
    return out


def _dissolve(opacity: float, filt: np.ndarray, name: str, path: Path, key: str) -> np.ndarray | None:
    opacity = min(max(opacity, 0.0), 1.0)
    if opacity >= 1.0:
        return None
    if opacity >= 0.5:
        warnings.warn(f"{path.name}: material {name!r} is partly transparent ({key} {opacity:g}): drawn opaque "
                      f"(the G-buffer holds one surface per pixel; under {key} 0.5 it would be glass)", stacklevel=5)
        return None
    return (1.0 - opacity) * filt


def _base_color(mat, gltf_ext: dict | None = None) -> np.ndarray:
    """A glTF material's baseColorFactor as linear RGBA floats: as the file's JSON has it
    (gltf.material_extensions, by material name), else trimesh's (8-bit values x 255, which
    made a dark 0.002 1/255 and 0.5 128/255); white when absent."""
    exact = (gltf_ext or {}).get(getattr(mat, "name", None), {}).get("base_color")
    if exact is not None:
        return np.array(exact, np.float64)
    fac = getattr(mat, "baseColorFactor", None)
    if fac is None:
        return np.ones(4)
    a = np.asarray(fac).reshape(-1)[:4]
    out = np.ones(4)
    out[:a.size] = a.astype(np.float64) / (255.0 if a.dtype == np.uint8 else 1.0)
    return out


def _material(visual, linear_colours: bool = False, gltf_ext: dict | None = None):
    """(albedo factor linear (3,), sRGB texture or None, per-vertex linear colours or None).

    Vertex colours: glTF's COLOR_0 is linear (linear_colours) and multiplies the base colour,
    texture included (trimesh keeps it beside a material as the 'color' vertex attribute); 8-bit
    colours of other files (PLY scans, OBJ) are taken as sRGB-encoded."""
    default = np.array(DEFAULT_ALBEDO)
    kind = getattr(visual, "kind", None)

    def decode(c):
        # trimesh's vertex_colors are 8-bit; glTF's COLOR_0 beside a material is the accessor as it
        # is: float, clipped to [0, 1] as the albedo is (a factor over 1 reflected more than it
        # received where nothing clips the product: the reference), or normalized 8- or 16-bit integers
        c = np.asarray(c)
        top = float(np.iinfo(c.dtype).max) if c.dtype.kind in "ui" else 1.0
        vc = np.clip(c[:, :3].astype(np.float64) / top, 0.0, 1.0)
        return (vc if linear_colours else srgb_to_linear(vc)).astype(np.float32)

    if kind == "vertex":
        return np.ones(3), None, decode(visual.vertex_colors)
    if kind == "face":
        return default, None, None
    mat = getattr(visual, "material", None)
    if mat is None:
        return default, None, None
    # 8-bit colours in trimesh are the file's linear values x 255 (MTL Kd, glTF baseColorFactor): both are
    # read as written instead, glTF's here (_base_color), an OBJ's Kd in _convert
    if hasattr(mat, "baseColorFactor"):
        albedo = _base_color(mat, gltf_ext)[:3]  # glTF: an absent baseColorFactor is white
        img = getattr(mat, "baseColorTexture", None)
    else:
        dif = getattr(mat, "diffuse", None)
        albedo = default if dif is None else np.asarray(dif, np.float64)[:3] / 255.0
        img = getattr(mat, "image", None)
    texture = None
    if img is not None:
        texture = pixels(img, "RGBA")
    attrs = getattr(visual, "vertex_attributes", None)
    colours = attrs.get("color") if attrs is not None and hasattr(attrs, "get") else None
    return np.clip(albedo, 0.0, 1.0), texture, None if colours is None else decode(colours)


def pixels(img, mode: str) -> np.ndarray:
    """A PIL image as (H, W, len(mode)) uint8 in `mode` ("RGB" or "RGBA"): a 16-bit (or float)
    grey scaled to 8 bits (images.wide_grey: PIL's convert clips 16-bit values at 255, a 16-bit
    texture came out white); in RGBA, a PNG's tRNS colour transparent (images.key_alpha: a 16-bit
    grey's was opaque)."""
    key = key_alpha(img) if mode == "RGBA" else None
    grey = wide_grey(img)
    if grey is not None:
        grey = np.round(grey * 255.0).astype(np.uint8)
        from PIL import Image

        img = Image.fromarray(grey, "L")
    out = np.asarray(straight_alpha(img).convert(mode), np.uint8)
    if key is not None:
        out = out.copy()
        out[..., 3] = key
    return out


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    c = np.asarray(c, np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


# --------------------------------------------------------------------------------------------
# Environment maps (equirectangular .hdr, .exr, .pfm or .npy)


def _load_envmap(c: _Checker, path: Path, projection: str) -> np.ndarray:
    try:
        return read_envmap(path, projection)
    except ValueError as exc:
        c.fail("sky.envmap", f"{path.name}: {exc}")


def read_envmap(path: Path, projection: str = "latlong") -> np.ndarray:
    """An environment map's file (.hdr, .exr, .pfm, .npy) as (H, 2H, 3) float32 radiance (a
    fourth channel, alpha, left out; a grey .exr or .pfm is 3 equal channels); ValueError saying what is wrong with it: unreadable, not H x 2H x 3,
    empty, beyond float32, not finite or negative (each said as such). The scene loader's [sky]
    envmap and a map dropped on the viewer alike. projection "angular": the file is an n x n
    angular map (Debevec's light probes, angular_uv), made an n x 2n equirectangular one
    (angular_to_latlong); its pixels outside the circle are not read."""
    return envmap_from_image(read_radiance(path), projection)


def looks_angular(env: np.ndarray) -> bool:
    """Whether an image read (read_radiance) has an angular light probe's layout: square, 3 or
    more channels (what projection "angular" reads; an equirectangular map is 2:1)."""
    return env.ndim == 3 and env.shape[0] == env.shape[1] > 0 and env.shape[2] >= 3


def envmap_from_image(env: np.ndarray, projection: str = "latlong") -> np.ndarray:
    """read_envmap's map from an image already read (read_radiance): the same checks, the same
    ValueErrors. A square image read as "latlong" is refused with the key that reads it as a
    light probe (an equirectangular map is 2:1; a square one is most likely an angular map)."""
    if projection == "angular":
        if env.ndim != 3 or env.shape[2] < 3 or env.shape[0] != env.shape[1]:
            raise ValueError(f"expected an angular map (a square image, height = width, x 3 channels), got an array "
                             f"of shape {env.shape}")
        # (its corners, outside the circle: often 0, or anything)
        env = np.where(angular_circle(env.shape[0])[..., None], env[..., :3], 0.0).astype(np.float32)
    elif env.ndim != 3 or env.shape[2] < 3 or env.shape[1] != 2 * env.shape[0]:
        raise ValueError(f"expected an equirectangular image (height x width = 2 height x 3 channels), got an "
                         f"array of shape {env.shape}"
                         + ('; a square map looks like an angular light probe: [sky] projection = "angular" reads '
                            "it as one" if looks_angular(env) else ""))
    if env.size == 0:
        raise ValueError(f"is empty (shape {env.shape})")
    env = env[..., :3]
    bad = ~np.isfinite(env)
    if bad.any():
        kinds = " and ".join(k for k, m in (("NaN", np.isnan(env)), ("infinite", np.isinf(env))) if m.any())
        raise ValueError(f"has {int(bad.sum())} {kinds} values (radiance must be finite)")
    if env.min() < 0:
        raise ValueError(f"has {int((env < 0).sum())} negative values, down to {float(env.min()):g} (radiance is "
                         "0 or more)")
    return angular_to_latlong(env) if projection == "angular" else np.ascontiguousarray(env)


