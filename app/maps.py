"""Surface maps on meshes, numpy only: tangent frames from the uvs, a mesh's metres per uv unit,
height maps turned into tangent-space normal maps, and telling a normal map from a height map."""

from __future__ import annotations

import numpy as np

def _uv_derivatives(positions, uvs, indices):
    """Per triangle: dP/du and dP/dv (Lengyel: from the edges and the uv differences; 0 where the
    uvs are degenerate), the triangle's area and whether its uvs are not degenerate."""
    p = np.asarray(positions, np.float64)
    uv = np.asarray(uvs, np.float64)
    tri = np.asarray(indices, np.int64).reshape(-1, 3)
    e1, e2 = p[tri[:, 1]] - p[tri[:, 0]], p[tri[:, 2]] - p[tri[:, 0]]
    d1, d2 = uv[tri[:, 1]] - uv[tri[:, 0]], uv[tri[:, 2]] - uv[tri[:, 0]]
    det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
    ok = np.abs(det) > 1e-20
    r = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)[:, None]
    dpdu = (e1 * d2[:, 1:2] - e2 * d1[:, 1:2]) * r
    dpdv = (e2 * d1[:, 0:1] - e1 * d2[:, 0:1]) * r
    area = 0.5 * np.linalg.norm(np.cross(e1, e2), axis=1)
    return dpdu, dpdv, area, ok


def tangent_frames(positions: np.ndarray, normals: np.ndarray, uvs: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """Per-vertex tangents (N, 4) for normal mapping: xyz the unit direction of increasing u in the
    vertex's tangent plane, w = +1 or -1 such that cross(normal, tangent) * w points along
    increasing v (the bitangent), as glTF's TANGENT attribute.

    Lengyel's method: each triangle's dP/du and dP/dv from its edges and uv differences, their
    directions summed over the triangles at a vertex weighted by area, made orthogonal to the
    normal.
    glTF asks for MikkTSpace when a file brings no tangents; for uv layouts without seams inside a
    smoothing group the two agree. (trimesh does not keep a file's TANGENT attribute.) Vertices
    whose triangles have degenerate uvs get any tangent perpendicular to the normal.
    """
    p = np.asarray(positions, np.float64)
    n = np.asarray(normals, np.float64)
    tri = np.asarray(indices, np.int64).reshape(-1, 3)
    dpdu, dpdv, area, _ = _uv_derivatives(p, uvs, tri)

    def unit(x):  # each triangle's direction, weighted by its area
        return x / np.maximum(np.linalg.norm(x, axis=1, keepdims=True), 1e-30) * area[:, None]

    sdir, tdir = unit(dpdu), unit(dpdv)
    t = np.zeros_like(p)
    b = np.zeros_like(p)
    for k in range(3):
        np.add.at(t, tri[:, k], sdir)
        np.add.at(b, tri[:, k], tdir)
    t -= n * np.sum(n * t, axis=1, keepdims=True)
    length = np.linalg.norm(t, axis=1, keepdims=True)
    # fallback: any direction perpendicular to the normal
    helper = np.where(np.abs(n[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    alt = np.cross(n, helper)
    alt /= np.maximum(np.linalg.norm(alt, axis=1, keepdims=True), 1e-20)
    t = np.where(length > 1e-12, t / np.maximum(length, 1e-30), alt)
    sign = np.where(np.sum(np.cross(n, t) * b, axis=1) < 0.0, -1.0, 1.0)
    return np.concatenate([t, sign[:, None]], axis=1).astype(np.float32)


def uv_density(positions: np.ndarray, uvs: np.ndarray, indices: np.ndarray) -> tuple[float, float]:
    """Metres per unit of u and of v over a mesh: |dP/du| and |dP/dv| per triangle, their medians
    weighted by the triangles' areas (0 where the uvs are degenerate)."""
    dpdu, dpdv, area, ok = _uv_derivatives(positions, uvs, indices)
    if not ok.any():
        return 0.0, 0.0
    dpdu, dpdv, area = dpdu[ok], dpdv[ok], area[ok]

    def wmedian(x):
        order = np.argsort(x)
        c = np.cumsum(area[order])
        return float(x[order][np.searchsorted(c, 0.5 * c[-1])])

    return wmedian(np.linalg.norm(dpdu, axis=1)), wmedian(np.linalg.norm(dpdv, axis=1))


def height_to_normal_map(height: np.ndarray, depth: float, positions, uvs, indices) -> np.ndarray:
    """A tangent-space normal map (H, W, 3) uint8 from heights (H, W) in [0, 1] (top row first)
    displaced `depth` metres at height 1: n = normalize(-dz/dx_u, -dz/dx_v, 1), where dz/dx_u is
    the displacement's slope along u in metres per metre (central differences, wrapping as the
    texture repeats, over the mesh's metres per uv unit, `uv_density`); likewise along v, which
    runs toward the image's top row."""
    h = np.asarray(height, np.float64)
    rows, cols = h.shape
    mu, mv = uv_density(positions, uvs, indices)
    if not (mu > 0 and mv > 0):
        return np.tile(np.array([128, 128, 255], np.uint8), (rows, cols, 1))
    dh_du = (np.roll(h, -1, axis=1) - np.roll(h, 1, axis=1)) * (cols / 2.0)  # per unit of u
    dh_dv = (np.roll(h, 1, axis=0) - np.roll(h, -1, axis=0)) * (rows / 2.0)  # v grows toward row 0
    n = np.stack([-depth * dh_du / mu, -depth * dh_dv / mv, np.ones_like(h)], axis=-1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return np.clip(np.round((n * 0.5 + 0.5) * 255.0), 0, 255).astype(np.uint8)


def looks_like_normal_map(rgb: np.ndarray) -> bool:
    """A tangent-space normal map: its texels decode (x 2 - 1) to roughly unit vectors whose Z
    (along the surface normal) is positive; a height map (the usual MTL `bump`) is grey."""
    px = rgb.reshape(-1, 3).astype(np.int16)
    if np.mean((px[:, 0] == px[:, 1]) & (px[:, 1] == px[:, 2])) > 0.9:
        return False
    d = px / 255.0 * 2.0 - 1.0
    length = np.linalg.norm(d, axis=1)
    return 0.75 < float(np.median(length)) < 1.25 and float(np.mean(d[:, 2])) > 0.3
