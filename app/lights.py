"""The sky dome split into K directional lights of equal solid angle (ARCHITECTURE.md)."""

from __future__ import annotations

import math

import numpy as np

from .camera import SPOT_MAP_MAX_FOV_DEG, spot_map_fov_deg
from .images import LUMA_709
from .scene import DirectionalLight, Sky, envmap_directions, srgb_to_linear

GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))


def dome_directions(k: int, hemisphere: bool = True, phi0: float = 0.0) -> np.ndarray:
    """K unit directions of a spherical Fibonacci lattice, equal-area stratified in y (Y up),
    turned by phi0 radians about +Y (capture --samples turns it per sample).

    Cell i covers the band y in [1 - (i+1)/K, 1 - i/K] (times 2 on the sphere), so each cell
    has solid angle 2pi/K (4pi/K), and the midpoint rule in y is exact for cos-weighted sums.
    """
    i = np.arange(k, dtype=np.float64)
    y = 1.0 - (i + 0.5) / k if hemisphere else 1.0 - 2.0 * (i + 0.5) / k
    r = np.sqrt(np.maximum(0.0, 1.0 - y * y))
    phi = i * GOLDEN_ANGLE + phi0
    return np.stack([r * np.cos(phi), y, r * np.sin(phi)], axis=1)


def cell_diameter_deg(cell: float) -> float:
    """The angular diameter (degrees) of a cone of solid angle `cell` sr: 2 acos(1 - cell / 2pi)."""
    return 2.0 * math.degrees(math.acos(max(-1.0, 1.0 - cell / (2.0 * math.pi))))


def dome_lights(sky: Sky | None, k: int | None = None, phi0: float = 0.0) -> list[DirectionalLight]:
    """Directional lights whose irradiances are the sky's radiance integrated over each cell
    (the lattice turned by phi0 radians about +Y). Each one's angular diameter is the cone of
    sky it stands for (its soft shadow's, `soft_dome_shadows`): a cone of the cell's solid angle,
    or for an envmap one as concentrated as the cell's light (below), whichever is narrower."""
    if sky is None:
        return []
    k = sky.dome_lights if k is None else k
    if k <= 0:
        return []
    dirs = dome_directions(k, sky.hemisphere, phi0)
    cell = (2 * math.pi if sky.hemisphere else 4 * math.pi) / k
    if sky.envmap is None:
        if not np.any(sky.radiance > 0):
            return []
        size = cell_diameter_deg(cell)
        return [DirectionalLight(d, sky.radiance * cell, size) for d in dirs]
    # envmap: every pixel's radiance x solid angle goes to its nearest dome direction (a k-d tree
    # over the K directions: nearest on the unit sphere is largest dot product). Maps wider than
    # ENVMAP_DOME_WIDTH are first summed over f x f blocks (the energy kept, at the blocks' centre
    # directions): a 2k or 4k HDRI has pixels far smaller than any dome cell.
    # Each light then points along its cell's irradiance vector V = sum L d dw (luminance), not
    # the lattice point: a sun in the map casts its shadows from the sun, and since
    # (n.dir)(V.dir) = n.V, a surface that sees the whole cell gets exactly the cell's irradiance;
    # per channel E_c = V_c . dir.
    from scipy.spatial import cKDTree

    env = sky.envmap.astype(np.float64) * sky.intensity
    h, w = env.shape[:2]
    pix_dirs, d_omega = envmap_directions(h, w)
    contrib = env * d_omega[..., None]
    if sky.hemisphere:
        contrib[pix_dirs[..., 1] <= 0] = 0.0
    f = _block_factor(h, w)
    if f > 1:
        contrib = contrib.reshape(h // f, f, w // f, f, 3).sum(axis=(1, 3))
        pix_dirs, _ = envmap_directions(h // f, w // f)
    flat, contrib = pix_dirs.reshape(-1, 3), contrib.reshape(-1, 3)
    lit = np.any(contrib > 0, axis=1)
    _, owner = cKDTree(dirs).query(flat[lit])
    vec = np.zeros((k, 3, 3))  # per light, per channel: sum of L d dw
    for c in range(3):
        for a in range(3):
            vec[:, c, a] = np.bincount(owner, weights=contrib[lit, c] * flat[lit, a], minlength=k)
    out_dirs, e, ok = along_irradiance(vec, dirs)
    # the cone of the cell's light: a uniform cap of half angle a has |V| / power = the mean
    # cosine about its axis, (1 + cos a) / 2, so a sun in the cell (|V| ~ power) keeps a hard shadow
    power = np.bincount(owner, weights=contrib[lit] @ LUMINANCE, minlength=k)
    v_lum = np.linalg.norm(np.einsum("c,kca->ka", LUMINANCE, vec), axis=1)
    mean_cos = np.clip(v_lum / np.maximum(power, 1e-300), -1.0, 1.0)
    size = np.minimum(2.0 * np.degrees(np.arccos(2.0 * mean_cos - 1.0)), cell_diameter_deg(cell))
    return [DirectionalLight(out_dirs[i], e[i], float(size[i])) for i in range(k) if ok[i] and np.any(e[i] > 0)]


def along_irradiance(vec: np.ndarray, fallback: np.ndarray):
    """Directional lights for irradiance vectors vec (k, 3 channels, 3 axes) = sum of L d dw:
    each along its luminance's vector (`fallback` where that is ~0), with E_c = V_c . dir (so a
    surface that sees all of the light's pixels gets their irradiance exactly). Returns the
    directions (k, 3), irradiances (k, 3) and which vectors were not ~0 (k,)."""
    v_lum = np.einsum("c,kca->ka", LUMINANCE, vec)
    norm = np.linalg.norm(v_lum, axis=1)
    ok = norm > 1e-12 * max(float(norm.max()), 1e-300)
    dirs = np.where(ok[:, None], v_lum / np.where(ok, norm, 1.0)[:, None], fallback)
    return dirs, np.maximum(np.einsum("kca,ka->kc", vec, dirs), 0.0), ok


ENVMAP_DOME_WIDTH = 512  # an envmap is integrated into dome lights at most about this wide

SUN_PEAK_OVER_MEDIAN = 100.0  # a map's brightest pixel is a sun when this many times its median
SUN_SEARCH_DEG = 10.0  # the sun's pixels: within this of the brightest, over SUN_SHARE of its luminance
SUN_SHARE = 0.01


def extract_sun(env: np.ndarray, hemisphere: bool = True):
    """Take the sun out of an environment map (`[sky] sun_from_envmap`): the pixels within
    SUN_SEARCH_DEG of the brightest one whose luminance is over SUN_SHARE of its, less the sky
    around them (the mean of the other pixels within 1.5 x SUN_SEARCH_DEG), become a directional
    light along their irradiance vector (E_c = V_c . dir, as a dome light's) with the angular
    diameter of a disc of their solid angle; in the map they are filled with that sky. Returns
    (DirectionalLight, the map without it), or (None, the map) when the brightest pixel is under
    SUN_PEAK_OVER_MEDIAN times the median (no distinct sun)."""
    src = env
    env = np.asarray(env, np.float32)
    h, w = env.shape[:2]
    theta = (np.arange(h) + 0.5) / h * math.pi  # the rows' polar angles (envmap_directions)
    lum = env @ LUMINANCE.astype(np.float32)
    if hemisphere:
        lum[np.cos(theta) <= 0] = 0.0
    k = np.unravel_index(int(np.argmax(lum)), lum.shape)
    peak = float(lum[k])
    step = max(1, int(math.sqrt(h * w / 2.0e5)))  # the median from ~200k pixels of a large map
    lit = lum[::step, ::step][lum[::step, ::step] > 0]
    if peak <= 0.0 or lit.size == 0 or peak < SUN_PEAK_OVER_MEDIAN * float(np.median(lit)):
        return None, src
    # the rows within the ring's reach of the peak: directions for that band only
    reach = math.radians(1.5 * SUN_SEARCH_DEG) + 2.0 * math.pi / h
    rows = np.nonzero(np.abs(theta - theta[k[0]]) <= reach)[0]
    r0, r1 = int(rows[0]), int(rows[-1]) + 1
    pix, dw = envmap_directions(h, w, slice(r0, r1))
    band, band_lum = env[r0:r1].astype(np.float64), lum[r0:r1].astype(np.float64)
    cos_to = pix @ pix[k[0] - r0, k[1]]
    region = (cos_to > math.cos(math.radians(SUN_SEARCH_DEG))) & (band_lum > SUN_SHARE * peak)
    ring = (cos_to > math.cos(math.radians(1.5 * SUN_SEARCH_DEG))) & ~region & (band_lum > 0)
    fill = band[ring].mean(axis=0) if np.any(ring) else np.zeros(3)
    d_omega = np.broadcast_to(dw, band_lum.shape)[region]
    excess = np.maximum(band[region] - fill, 0.0) * d_omega[:, None]
    vec = excess.T @ pix[region]  # (3 channels, 3 axes): sum of (L - fill) d dw
    direction, e, _ = along_irradiance(vec[None], pix[k[0] - r0, k[1]][None])
    omega = float(d_omega.sum())
    diameter = cell_diameter_deg(omega)
    out = np.array(src, copy=True)
    out[r0:r1][region] = fill
    return DirectionalLight(direction[0], e[0], diameter), out


def _block_factor(h: int, w: int) -> int:
    """The largest f with w / f >= ENVMAP_DOME_WIDTH (when wider) that divides both h and w."""
    f = max(w // ENVMAP_DOME_WIDTH, 1)
    while f > 1 and (h % f or w % f):
        f -= 1
    return f


LUMINANCE = LUMA_709


# barycentric points stratified over a triangle (4 x 4 sub-triangles' centroids, roughly)
TRI_POINTS = [np.array([1.0 - a, a * (1.0 - c), a * c]) for a in np.sqrt((np.arange(4) + 0.5) / 4)
              for c in (np.arange(4) + 0.5) / 4]


TEXTURED_SUBTRIANGLES = 65536


def split_triangles(tri: np.ndarray, s: int) -> np.ndarray:
    """Each triangle (T, 3, C) of corner values (positions, uvs) as s x s smaller ones of equal
    area, (T s^2, 3, C): the grid of barycentric points (i/s, j/s), s(s+1)/2 upright and
    s(s-1)/2 inverted triangles per triangle."""
    if s <= 1:
        return tri
    bary = []
    for i in range(s):
        for j in range(s - i):
            bary.append([(i, j), (i + 1, j), (i, j + 1)])
            if j < s - i - 1:
                bary.append([(i + 1, j), (i + 1, j + 1), (i, j + 1)])
    w = np.array([[[1.0 - (a + b) / s, a / s, b / s] for a, b in corners] for corners in bary])  # (s^2, 3, 3)
    return np.einsum("skj,tjc->tskc", w, tri).reshape(-1, 3, tri.shape[2])


def texture_lookup(lin: np.ndarray, uv: np.ndarray, repeat=(True, True)) -> np.ndarray:
    """Bilinear lookup of a linear image (H, W, 3), top row first, at OpenGL uvs (v up): (n, 3)
    values (give it an sRGB texture decoded once, as the GPU's sRGB sampler decodes it). repeat
    (u, v): wrap along that axis, else clamp to the edge, as the mesh's GPU texture does
    (Mesh.sampler "repeat": a glTF CLAMP_TO_EDGE, an MTL -clamp on)."""
    h, w = lin.shape[:2]
    wrap_x, wrap_y = (bool(r) for r in repeat)
    x = np.asarray(uv[:, 0], np.float64) * w - 0.5
    y = (1.0 - np.asarray(uv[:, 1], np.float64)) * h - 0.5
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    x0, y0 = x0.astype(np.int64), y0.astype(np.int64)

    def at(yy, xx):
        return lin[np.mod(yy, h) if wrap_y else np.clip(yy, 0, h - 1), np.mod(xx, w) if wrap_x else np.clip(xx, 0, w - 1)]

    return (at(y0, x0) * (1 - fx) * (1 - fy) + at(y0, x0 + 1) * fx * (1 - fy)
            + at(y0 + 1, x0) * (1 - fx) * fy + at(y0 + 1, x0 + 1) * fx * fy)


def vertex_ids(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ids of points q (N, 3): equal for equal positions (-0 is 0), numbered in the positions'
    lexicographic order (x, then y, then z); and the distinct positions (M, 3), by id."""
    q = q + 0.0
    order = np.lexsort(q.T[::-1])
    s = q[order]
    new = np.concatenate([[True], np.any(s[1:] != s[:-1], axis=1)])[:len(q)]
    ids = np.empty(len(q), np.int64)
    ids[order] = np.cumsum(new) - 1
    return ids, s[new]


def edges_of_two(v0: np.ndarray, v1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The edges v0[i] -- v1[i] (vertex ids, either way round) that exactly two entries have: for
    each, in the order of (smaller id, larger id), the two entries' indices (the earlier first)."""
    lo, hi = np.minimum(v0, v1), np.maximum(v0, v1)
    order = np.lexsort((hi, lo))
    lo, hi = lo[order], hi[order]
    same = np.concatenate([[False], (lo[1:] == lo[:-1]) & (hi[1:] == hi[:-1]), [False]])
    first = np.nonzero(same[1:-1] & ~same[:-2] & ~same[2:])[0]
    return order[first], order[first + 1]


# Mesh.positions are float32: a coordinate x is off by up to half an ulp, <= 2^-24 |x|, so a sum
# or difference of 4 corners by up to 2 eps32 of their largest |coordinate| per axis, 2 sqrt(3)
# eps32 as a vector; the parallelogram tests allow ROUNDING_EPS32 of it. That is one rounding of
# exact corners: a file's float32 corners under a scene transform are rounded twice (the file's
# rounding carried through it): under a rotation up to (6 + 2 sqrt(3)) ~ 9.5 eps32 of the largest
# |coordinate|, more where a translation brings far corners near the origin; 1.65 the
# most seen over 200 random rotations and shifts (up to 3 m) of a 1 m, 16 x 16 grid of quads
ROUNDING_EPS32 = 4.0


def float32_rounding(corners: np.ndarray) -> np.ndarray:
    """How far (m) a sum of 4 of corners (N, C, 3)'s points may be off by their float32 rounding
    (N,): ROUNDING_EPS32 float32 eps of their largest |coordinate|."""
    return ROUNDING_EPS32 * float(np.finfo(np.float32).eps) * np.abs(corners).max(axis=(1, 2))


def _pair_triangles(p: np.ndarray, n: np.ndarray, L: np.ndarray, plain: np.ndarray):
    """parallelogram_panels as arrays: triangles a, b (P,), corner, U, V (P, 3), the panels'
    corners as vertex ids (P, 4: corner, + U, + U + V, + V) and the vertices (M, 3) by id."""
    idx = np.nonzero(plain)[0]
    vid, verts = vertex_ids(p[idx].reshape(-1, 3))
    vid = vid.reshape(-1, 3)
    keep = (vid[:, 0] != vid[:, 1]) & (vid[:, 1] != vid[:, 2]) & (vid[:, 2] != vid[:, 0])
    idx, vid = idx[keep], vid[keep]
    none = np.zeros(0, np.int64)
    if len(idx) < 2:
        return none, none, np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 4), np.int64), verts
    # every triangle's 3 edges, each with the corner opposite it (j)
    tri, j = np.repeat(np.arange(len(idx)), 3), np.tile(np.arange(3), len(idx))
    # the edges that exactly two triangles have
    ka, kb = edges_of_two(vid[tri, (j + 1) % 3], vid[tri, (j + 2) % 3])
    ta, tb, ja, jb = tri[ka], tri[kb], j[ka], j[kb]
    a, b = idx[ta], idx[tb]
    # the corners in turn around the pair: a's opposite one, a shared one, b's opposite, the other
    ids = np.stack([vid[ta, ja], vid[ta, (ja + 1) % 3], vid[tb, jb], vid[ta, (ja + 2) % 3]], axis=1)
    pos = np.stack([p[a, ja], p[a, (ja + 1) % 3], p[b, jb], p[a, (ja + 2) % 3]], axis=1)
    c = np.argmin(ids, axis=1)
    r = np.arange(len(c))
    corner = pos[r, c]
    U, V = pos[r, (c + 1) % 4] - corner, pos[r, (c + 3) % 4] - corner
    flip = (np.sum(np.cross(U, V) * (n[a] + n[b]), axis=1) < 0)[:, None]
    U, V = np.where(flip, V, U), np.where(flip, U, V)
    turn = np.where(flip, np.array([0, 3, 2, 1]), np.arange(4))  # the corners' order: corner, + U, + U + V, + V
    cyc = ids[r[:, None], (c[:, None] + turn) % 4]
    lu, lv = np.linalg.norm(U, axis=1), np.linalg.norm(V, axis=1)
    scale = np.maximum(lu, lv)
    ok = np.all(L[a] == L[b], axis=1) & (np.sum(n[a] * n[b], axis=1) > 0)
    # a parallelogram to 1e-6 of its edge or to its corners' float32 rounding (1e-6 of the edge
    # alone is tighter than that away from the origin: a poked 16 x 16 light's diamonds up to 1.12x
    # it, 441 of its 480 paired)
    tol = np.maximum(1e-6 * scale, float32_rounding(pos))
    ok &= np.linalg.norm(pos[:, 0] + pos[:, 2] - pos[:, 1] - pos[:, 3], axis=1) <= tol
    ok &= np.linalg.norm(np.cross(U, V), axis=1) > 1e-9 * scale * scale
    skew = np.abs(np.sum(U * V, axis=1)) / np.maximum(lu * lv, 1e-300)  # 0 for a rectangle
    key = np.sort(ids, axis=1)
    cand = np.nonzero(ok)[0]
    cand = cand[np.lexsort((*key[cand].T[::-1], skew[cand]))]
    used = np.zeros(len(p), bool)
    taken = []
    for i in cand.tolist():
        if not (used[a[i]] or used[b[i]]):
            used[a[i]] = used[b[i]] = True
            taken.append(i)
    taken = np.array(taken, np.int64)
    taken = taken[np.lexsort(key[taken].T[::-1])] if len(taken) else taken
    return a[taken], b[taken], corner[taken], U[taken], V[taken], cyc[taken], verts


def parallelogram_panels(p: np.ndarray, n: np.ndarray, L: np.ndarray, plain: np.ndarray) -> list:
    """The pairs of triangles of p (T, 3, 3) that share an edge and make a parallelogram of one
    radiance (a quad face split in two), wherever the file lists the two: [(t, u, corner, U, V)],
    triangles t and u and the panel corner + a U + b V for a, b in [0, 1] (a parallelogram to
    1e-6 of its edges or its corners' float32 rounding, float32_rounding). n: (T, 3) the
    triangles' front normals; plain: (T,) the triangles that may pair (not a textured emitter's).

    The same panels in the same order for any order of the triangles: vertices are shared where
    their positions are equal, the corner is the panel's lexicographically smallest vertex, U x V
    points to the front, and where a triangle could pair with more than one neighbour (a grid of
    quads) the pairs whose parallelograms are nearest rectangles are taken first (then by their
    vertices). Sorting, O(T log T), then one pass over the candidate pairs."""
    a, b, corner, U, V, _, _ = _pair_triangles(p, n, L, plain)
    return [(int(a[i]), int(b[i]), corner[i], U[i], V[i]) for i in range(len(a))]


def merged_panels(p: np.ndarray, n: np.ndarray, L: np.ndarray, plain: np.ndarray, strips: bool = False) -> list:
    """parallelogram_panels, with the panels that tile a larger parallelogram of one radiance
    merged into it (a subdivided plane light, a tessellated emissive panel): [(triangles,
    corner, U, V)], each panel's triangles (an index array) and its corner + a U + b V, the
    corner its lexicographically smallest vertex and U x V to the front, as parallelogram_panels'.

    Two panels are neighbours where they share a whole edge and their union is a parallelogram
    (the sides that meet at the edge's ends go on straight, within 1e-6 radians or their corners'
    float32 rounding: coplanar, one front). A walk from each group's first panel gives every
    panel of the group its place (i, j) and its axes (i along the first panel's U); then, in the
    order of (j, i), an unmerged panel takes its right-hand neighbours while they last, and the
    row above while that row's panels all are neighbours too (greedy rectangles: a whole grid
    becomes one panel, an L of blocks two). A group that this cuts into more than sqrt(its panels) rectangles is left as
    its panels (strips=True: merged all the same, what docs/split_light_numbers.py measures).
    The same panels for any order of the triangles; O(P) after parallelogram_panels' sort."""
    a, b, _, _, _, cyc, verts = _pair_triangles(p, n, L, plain)
    P = len(a)
    # each panel's 4 edges (corner k to corner k + 1), the whole edges that two panels share
    v0, v1 = cyc.ravel(), np.roll(cyc, -1, axis=1).ravel()
    ka, kb = edges_of_two(v0, v1)
    pa, ea, pb, eb = ka // 4, ka % 4, kb // 4, kb % 4
    # at the edge's end a panel's side leaves it, the other's goes on straight from it
    da = verts[cyc[pa, (ea + 3) % 4]] - verts[cyc[pa, ea]]
    db = verts[cyc[pb, (eb + 2) % 4]] - verts[cyc[pb, (eb + 1) % 4]]
    ok = (v0[ka] == v1[kb]) & np.all(L[a[pa]] == L[a[pb]], axis=1) & (np.sum(da * db, axis=1) < 0)
    # straight within 1e-6 radians or the sides' ends' float32 rounding (|da x db| moves by up to
    # the rounding x (|da| + |db|): 30 of the poked 16 x 16 light's 900 shared edges up to 1.11e-6)
    la, lb = np.linalg.norm(da, axis=1), np.linalg.norm(db, axis=1)
    ends = verts[np.stack([cyc[pa, (ea + 3) % 4], cyc[pa, ea], cyc[pb, (eb + 2) % 4], cyc[pb, (eb + 1) % 4]], axis=1)]
    ok &= np.linalg.norm(np.cross(da, db), axis=1) <= np.maximum(1e-6 * la * lb, float32_rounding(ends) * (la + lb))
    nbr = np.full((P, 4), -1, np.int64)
    edge = np.zeros((P, 4), np.int64)
    nbr[pa[ok], ea[ok]], edge[pa[ok], ea[ok]] = pb[ok], eb[ok]
    nbr[pb[ok], eb[ok]], edge[pb[ok], eb[ok]] = pa[ok], ea[ok]
    # a panel without neighbours is its own; the others are walked
    alone = np.all(nbr < 0, axis=1)
    owner = np.where(alone, 0, -1).tolist()  # >= 0: in a rectangle
    rot, place = [-1] * P, {}
    nbr, edge, cyc_l = nbr.tolist(), edge.tolist(), cyc.tolist()
    # the walk: a panel's axes as which of its corners is its (i, j) cell's lower left (rot);
    # its side s (0: -j, 1: +i, 2: +j, 3: -i) is its edge rot + s, the neighbour's side s + 2
    for seed in np.nonzero(~alone)[0].tolist():  # in parallelogram_panels' order
        if rot[seed] >= 0:
            continue
        rot[seed], place[seed] = 0, (seed, 0, 0)
        queue = [seed]
        for x in queue:
            g, i, j = place[x]
            for s, (di, dj) in enumerate(((0, -1), (1, 0), (0, 1), (-1, 0))):
                e = (rot[x] + s) % 4
                y = nbr[x][e]
                if y >= 0 and rot[y] < 0:
                    rot[y], place[y] = (edge[x][e] - s - 2) % 4, (g, i + di, j + dj)
                    queue.append(y)

    def side(x, s):  # the neighbour on side s of x, where its axes agree with x's
        e = (rot[x] + s) % 4
        y = nbr[x][e]
        return y if y >= 0 and rot[y] == (edge[x][e] - s - 2) % 4 else -1

    def at(y, k):  # corner k (0 lower left, 1 lower right, 2 upper right, 3 upper left) of panel y
        return cyc_l[y][(rot[y] + k) % 4]

    walked = []  # (group, its cells, its outline: corners' vertex ids)
    for x in sorted(place, key=lambda x: (place[x][0], place[x][2], place[x][1])):
        if owner[x] >= 0:
            continue
        row = [x]
        owner[x] = 0
        while (y := side(row[-1], 1)) >= 0 and owner[y] < 0:
            row.append(y)
            owner[y] = 0
        rows = [row]
        while True:
            above = [side(y, 2) for y in rows[-1]]
            if any(y < 0 or owner[y] >= 0 for y in above) or any(side(y, 1) != z for y, z in zip(above, above[1:])):
                break
            for y in above:
                owner[y] = 0
            rows.append(above)
        walked.append((place[x][0], [y for r in rows for y in r],
                       [at(row[0], 0), at(row[-1], 1), at(rows[-1][-1], 2), at(rows[-1][0], 3)]))
    # a group that takes more than sqrt(its panels) rectangles is left as its panels: its lattice
    # runs across its emitter's outline (quads poked into four triangles pair into a diamond
    # lattice), and the rectangles are thin strips whose cells stratify worse than the rest's
    cells_in = np.bincount([g for g, *_ in walked], weights=[len(c) for _, c, _ in walked], minlength=P)
    rects_in = np.bincount([g for g, *_ in walked], minlength=P)
    kept = []
    for w in walked:
        if strips or rects_in[w[0]] ** 2 <= cells_in[w[0]]:
            kept.append(w)
        else:
            alone[w[1]] = True
    owner = np.full(P, -1, np.int64)
    owner[alone] = np.arange(int(alone.sum()))
    for r, (_, cells, _) in enumerate(kept):
        owner[cells] = int(alone.sum()) + r
    outline = np.concatenate([cyc[alone], np.array([o for *_, o in kept], np.int64).reshape(-1, 4)])
    if not len(outline):
        return []
    c = np.argmin(outline, axis=1)
    r = np.arange(len(c))
    corner = verts[outline[r, c]]
    U, V = verts[outline[r, (c + 1) % 4]] - corner, verts[outline[r, (c + 3) % 4]] - corner
    # each panel's triangles: its cells' pairs, in parallelogram_panels' order
    tris = np.stack([a, b], axis=1)[np.argsort(owner, kind="stable")].ravel()
    count = 2 * np.bincount(owner, minlength=len(outline))
    end = np.cumsum(count)
    return [(tris[end[i] - count[i]:end[i]], corner[i], U[i], V[i])
            for i in np.lexsort(np.sort(outline, axis=1).T[::-1]).tolist()]


def panel_rows(m: int, U: np.ndarray, V: np.ndarray) -> list[int]:
    """How a panel (corner + a U + b V) is cut into m cells of equal area: the cells in each row
    (rows along V, cells along U), each row as high as its share of the cells, so that the
    counts of two rows differ by at most one. Of the numbers of rows, the one whose worst cell is
    nearest square (fewer rows on a tie): on a square, m = 7 is rows of 3, 2, 2 (the worst cell
    1.75 : 1), m = 13 rows of 4, 3, 3, 3 (1.44 : 1), m = 16 four of 4."""
    wide = m * np.linalg.norm(U) / max(np.linalg.norm(V), 1e-300)  # a cell of a row of c: wide / c^2 : 1
    best = None
    for rows in range(1, m + 1):
        q, extra = divmod(m, rows)
        worst = max(abs(math.log(wide / (c * c))) for c in ((q, q + 1) if extra else (q,)))
        if best is None or worst < best[0] - 1e-9:
            best = (worst, [q + 1] * extra + [q] * (rows - extra))
    return best[1]


def panel_cells(m: int, U: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The m cells of a panel (panel_rows) in its coordinates (a along U, b along V, in [0, 1]):
    their centres (m, 2) and half extents (m, 2), row by row."""
    counts = panel_rows(m, U, V)
    centre, half = [], []
    b0 = 0.0
    for c in counts:
        b1 = b0 + c / m
        for i in range(c):
            centre.append(((i + 0.5) / c, 0.5 * (b0 + b1)))
            half.append((0.5 / c, 0.5 * (b1 - b0)))
        b0 = b1
    return np.array(centre), np.array(half)


def split_samples(quota: np.ndarray, k: int) -> tuple[np.ndarray, int]:
    """Whole numbers of samples, summing to k, for panels whose quotas are `quota` (k x each
    one's share of the emitted power) and for the rest of the emitters (k - sum(quota)): largest
    remainders (ties: the one with fewer, then the earlier panel, the rest last). A panel that
    gets none goes to the rest, and it all is shared out again; the rest gets at least one sample
    where it has more than a 1e-9th of one's power (from the panel whose count is furthest over
    its quota). Returns the panels' counts (0: sampled with the rest) and the rest's."""
    active = np.ones(len(quota), bool)
    while True:
        q = np.append(quota[active], max(k - float(quota[active].sum()), 0.0))
        count = np.floor(q + 1e-9).astype(np.int64)
        # compared to 1e-9, so that the triangles' order (the sums' last bits) decides no tie
        rem, qr = np.round(q - count, 9), np.round(q, 9)
        if q[-1] <= 1e-9:
            rem[-1] = -1.0
        count[np.lexsort((np.arange(len(q)), count, -rem))[:k - int(count.sum())]] += 1
        ids = np.nonzero(active)[0]
        if np.any(count[:-1] == 0):
            active[ids[count[:-1] == 0]] = False
            continue
        if count[-1] == 0 and q[-1] > 1e-9:
            spare = np.nonzero(count[:-1] >= 2)[0]
            if not len(spare):  # every panel has one: the least goes to the rest
                active[ids[np.argmin(qr[:-1])]] = False
                continue
            count[spare[np.argmax(np.round(count[spare] / q[spare], 9))]] -= 1
            count[-1] = 1
        out = np.zeros(len(quota), np.int64)
        out[active] = count[:-1]
        return out, int(count[-1])


def canonical_corners(positions: np.ndarray, indices: np.ndarray) -> np.ndarray:
    """indices (T, 3) with each triangle's corners turned (the winding kept) to start at its
    lexicographically smallest position (x, then y, then z; the first of equal ones)."""
    q = positions[indices]

    def less(u, v):  # u before v, lexicographically (T,)
        x, y, z = (u[:, i] < v[:, i] for i in range(3))
        ex, ey = u[:, 0] == v[:, 0], u[:, 1] == v[:, 1]
        return x | (ex & (y | (ey & z)))

    r = np.arange(len(q))
    first = np.where(less(q[:, 1], q[:, 0]), 1, 0)
    first = np.where(less(q[:, 2], q[r, first]), 2, first)
    return np.take_along_axis(indices, (first[:, None] + np.arange(3)) % 3, axis=1)


HILBERT_BITS = 16  # per axis: 65536 steps across the emitters' largest extent


def hilbert_keys(q: np.ndarray, bits: int = HILBERT_BITS) -> np.ndarray:
    """The index along a Hilbert curve of integer points q (N, d), each coordinate in
    [0, 2^bits), d * bits <= 62 (Skilling, "Programming the Hilbert curve", 2004: the axes to
    the transposed index, then its bits interleaved): consecutive indices are neighbouring cells,
    so a run of the curve is a compact region."""
    x = [np.asarray(q[:, i], np.int64) for i in range(q.shape[1])]
    d = len(x)
    top = 1 << (bits - 1)
    b = top
    while b > 1:  # undo the excess work: per bit from the top, invert or exchange the lower bits
        low = b - 1
        for i in range(d):
            hit = (x[i] & b) != 0
            t = (x[0] ^ x[i]) & low
            x0 = np.where(hit, x[0] ^ low, x[0] ^ t)
            if i:
                x[i] = np.where(hit, x[i], x[i] ^ t)
            x[0] = x0
        b >>= 1
    for i in range(1, d):  # Gray encode
        x[i] = x[i] ^ x[i - 1]
    t = np.zeros_like(x[0])
    b = top
    while b > 1:
        t = np.where((x[d - 1] & b) != 0, t ^ (b - 1), t)
        b >>= 1
    h = np.zeros_like(x[0])
    for bit in range(bits - 1, -1, -1):
        for i in range(d):
            h = (h << 1) | (((x[i] ^ t) >> bit) & 1)
    return h


def curve_order(p: np.ndarray, n: np.ndarray, lum: np.ndarray) -> np.ndarray:
    """The order of triangles p (T, 3, 3) along a Hilbert curve through their centroids, in the
    emitters' plane where they lie in one (the axes of their area-weighted normal n (T, 3),
    the normal's left out when they are flat along it), else in 3D (world axes where the normals
    cancel): a run of it, a stratum of the rest's power CDF, is compact. The same order for any
    order of the triangles (exact sums, sorted corners; ties by centroid, then luminance lum)."""
    if len(p) < 2:
        return np.arange(len(p))
    c = np.sort(p, axis=1).sum(axis=1) / 3.0  # each coordinate's corners summed in one order
    normal = np.array([math.fsum(n[:, i]) for i in range(3)])
    facing = np.linalg.norm(normal) > 1e-9 * math.fsum(np.linalg.norm(n, axis=1))
    axes = np.array(hemicube_axes(normal))[[1, 3, 0]] if facing else np.eye(3)  # t, b, n
    coords = np.stack([c[:, 0] * a[0] + c[:, 1] * a[1] + c[:, 2] * a[2] for a in axes], axis=1)
    lo = coords.min(axis=0)
    ext = coords.max(axis=0) - lo
    keep = ext > 1e-6 * ext.max()
    key = np.zeros(len(p), np.int64)
    if np.any(keep):
        steps = 1 << HILBERT_BITS
        q = np.clip(np.floor((coords[:, keep] - lo[keep]) / ext.max() * steps), 0, steps - 1)
        key = hilbert_keys(q)
    return np.lexsort((lum, c[:, 2], c[:, 1], c[:, 0], key))


def stratum_sums(w: np.ndarray, total: float, k: int, q: np.ndarray) -> np.ndarray:
    """Each of k strata of equal power over triangles of power w (T,) in their order (summing to
    total) with its share of per-triangle quantities q (T, C): a triangle's split between two
    strata in proportion to its power on either side. (k, C); they add up to q's sums."""
    cdf = np.cumsum(w) / total
    run = np.cumsum(q, axis=0)
    u = np.arange(1, k) / k
    i = np.minimum(np.searchsorted(cdf, u, side="left"), len(w) - 1)
    prev = np.where(i > 0, cdf[np.maximum(i - 1, 0)], 0.0)
    frac = np.clip((u - prev) / np.maximum(w[i] / total, 1e-300), 0.0, 1.0)
    at = np.where((i > 0)[:, None], run[np.maximum(i - 1, 0)], 0.0) + frac[:, None] * q[i]
    return np.diff(np.concatenate([np.zeros((1, q.shape[1])), at, run[-1:]]), axis=0)


def stratum_points(p: np.ndarray, w: np.ndarray, total: float, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A point for each of k strata of equal power over triangles p (T, 3, 3) in their order
    (power w (T,), summing to total), near its centre (k, 3): in the stratum's triangle whose
    centroid is nearest the centre, at the centre's barycentrics there (clamped into it).
    Returns each stratum's triangle (k,) and barycentrics (k, 3)."""
    k = len(centre)
    c = p.mean(axis=1)
    cdf = np.cumsum(w) / total
    edges = np.arange(k + 1) / k
    first = np.searchsorted(cdf, edges[:-1], side="right")
    last = np.minimum(np.searchsorted(cdf, edges[1:], side="left"), len(w) - 1)
    tri = np.empty(k, np.int64)
    for i in range(k):
        cand = np.arange(min(first[i], last[i]), last[i] + 1)
        cand = cand[w[cand] > 0] if np.any(w[cand] > 0) else cand
        tri[i] = cand[np.argmin(np.sum((c[cand] - centre[i]) ** 2, axis=1))]
    a, e0, e1 = p[tri, 0], p[tri, 1] - p[tri, 0], p[tri, 2] - p[tri, 0]
    d = centre - a
    d00, d01, d11 = np.sum(e0 * e0, 1), np.sum(e0 * e1, 1), np.sum(e1 * e1, 1)
    d20, d21 = np.sum(d * e0, 1), np.sum(d * e1, 1)
    det = np.maximum(d00 * d11 - d01 * d01, 1e-300)
    beta, gamma = (d11 * d20 - d01 * d21) / det, (d00 * d21 - d01 * d20) / det
    bary = np.maximum(np.stack([1.0 - beta - gamma, beta, gamma], axis=1), 0.0)
    return tri, bary / bary.sum(axis=1, keepdims=True)


def emitter_triangles(meshes):
    """The emissive meshes' triangles as area_light_samples samples them: p (T, 3, 3), each
    one's corners turned to start at its lexicographically smallest; n (T, 3), its front normal
    (the side the file's vertex normals point to), 2 x its area long; L (T, 3), its radiance
    (a textured or cut-out emitter's triangles split, each with its mean radiance, nothing
    where cut out); plain (T,), not such an emitter's. None where there are no emitters."""
    tris, rad, nrm, plain = [], [], [], []
    for m in meshes:
        if m.emission is None or m.transmittance is not None:
            continue
        # each triangle's corners turned to start at its lexicographically smallest (the winding
        # kept): its normal, area and sample points the same wherever the file starts it
        ind = canonical_corners(m.positions.astype(np.float64), m.indices)
        p = m.positions.astype(np.float64)[ind]
        n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        # the front: the side the file's vertex normals point to
        vn = m.normals.astype(np.float64)[ind].sum(axis=1)
        n = np.where((np.sum(n * vn, axis=1) < 0)[:, None], -n, n)
        tris.append(p)
        nrm.append(n)
        L = np.broadcast_to(np.asarray(m.emission, np.float64), (len(p), 3))
        # a cut-out emitter (Mesh.alpha_cutoff) emits only where the base colour's alpha is at
        # least its cutoff, where the G-buffer draws it (its holes emitted too: a half-cut
        # emitter's samples carried 2 x what is seen)
        cut = bool(m.alpha_cutoff) and m.texture is not None and m.texture.shape[-1] == 4
        textured = (m.emission_texture is not None or cut) and m.uvs is not None
        if textured:
            # split each triangle into s x s smaller ones (up to ~64k in all), so that the samples
            # follow the texture inside a triangle too; each one's mean radiance from 16 points
            s = int(np.clip(math.isqrt(max(TEXTURED_SUBTRIANGLES // len(p), 1)), 1, 8))
            uv = m.uvs.astype(np.float64)[ind]
            p, uv, n = split_triangles(p, s), split_triangles(uv, s), np.repeat(n, s * s, axis=0) / (s * s)
            tris[-1], nrm[-1] = p, n
            repeat = m.sampler["repeat"] if m.sampler else (True, True)  # (the GPU's wrap: gpu._texture)
            points = [np.einsum("j,tjc->tc", b, uv) for b in TRI_POINTS]
            ones = np.ones((len(p), 1))
            lin = None if m.emission_texture is None else \
                srgb_to_linear(np.asarray(m.emission_texture, np.float64)[..., :3] / 255.0)  # decoded once
            alpha = np.asarray(m.texture, np.float64)[..., 3:] / 255.0 if cut else None  # (alpha is linear)
            L = np.asarray(m.emission, np.float64) * np.mean(
                [(ones if lin is None else texture_lookup(lin, q, repeat))
                 * (ones if alpha is None else texture_lookup(alpha, q, repeat) >= m.alpha_cutoff) for q in points], axis=0)
        rad.append(L)
        plain.append(np.full(len(p), not textured))
    if not tris:
        return None
    return np.concatenate(tris), np.concatenate(nrm), np.concatenate(rad), np.concatenate(plain)


def area_light_samples(meshes, k: int) -> list:
    """The emissive meshes (Mesh.emission, W/sr/m^2) as k shadowed cosine spots (SpotLight with
    cosine=True): points on their front sides, importance-sampled by emitted power (luminance x
    area) and stratified. Each sample stands for a patch of the emitters whose power it carries:
    I = L A_patch W/sr along its normal and I cos(theta) off it (a Lambertian emitter's
    dI = L cos(theta) dA), so the samples' total is the emitters' exactly and their irradiance is
    the emitters', exact far from them.

    Parallelograms of one radiance (quads: parallelogram_panels, their triangles paired by shared
    edges in any order; grids of them merged into the parallelograms they tile: merged_panels) are
    panels, each with a whole number of the samples in proportion to its power (split_samples:
    largest remainders that keep k): a panel of m samples is cut into m cells of equal area, near
    square for any m (panel_rows), and each sample sits at its cell's centre and carries the cell
    as its patch (SpotLight.patch, two half-extent vectors), what its soft shadow is over. So no
    sample's stratum straddles two panels, the patches tile each panel, and a quad cut into a
    grid gives the quad's samples. The rest (other triangles, textured emitters, panels with
    under one sample's share of the power) share the other samples: sample i stands for the
    stratum [i/k_r, (i+1)/k_r) of the rest's power CDF, its triangles along a Hilbert curve
    through their centroids (curve_order: each stratum a compact region; a triangle on a
    boundary split between two by its power), and sits at the stratum's power-weighted centre
    (in the stratum's triangle nearest it: stratum_points); it carries the stratum's power,
    I = the sum of L A over its part of the triangles (stratum_sums; a textured emitter's by its
    small triangles' mean radiances), and a square of the stratum's area in the emitter's plane
    as its patch.

    The same samples, bit for bit, for any order of the meshes' triangles and of each one's corners.
    """
    from .scene import SpotLight

    emitters = emitter_triangles(meshes)
    if k <= 0 or emitters is None:
        return []
    p, n, L, plain = emitters
    area = np.linalg.norm(n, axis=1) / 2
    # the luminance term by term: a matrix product's rounding can depend on the row's place
    lum = np.maximum(L[:, 0] * LUMINANCE[0] + L[:, 1] * LUMINANCE[1] + L[:, 2] * LUMINANCE[2],
                     1e-12 * np.maximum(L.max(axis=1), 1e-30))
    w = lum * area
    total = math.fsum(w)  # exactly rounded: the same for any order of the triangles
    if not total > 0:
        return []
    panels = merged_panels(p, n, L, plain)
    counts, k_rest = split_samples(np.array([k * math.fsum(w[tri]) / total for tri, *_ in panels]), k)
    pts, unit, intensity, patch, patch_area = [], [], [], [], []
    rest = np.ones(len(p), bool)
    for (tri, corner, U, V), m in zip(panels, counts):
        if m == 0:
            continue
        rest[tri] = False
        centre, half = panel_cells(int(m), U, V)
        cross = np.cross(U, V)
        pts.append(corner + centre[:, :1] * U + centre[:, 1:] * V)
        unit.append(np.broadcast_to(cross / np.linalg.norm(cross), (m, 3)))
        intensity.append(np.broadcast_to(L[tri[0]] * np.linalg.norm(cross) / m, (m, 3)))  # L x the cell's area
        patch.append(np.stack([half[:, :1] * U, half[:, 1:] * V], axis=1))
        patch_area.append(np.full(m, np.linalg.norm(cross) / m))
    ri = np.nonzero(rest)[0]
    ri = ri[curve_order(p[ri], n[ri], lum[ri])]  # strata compact, and the same for any order of the file
    if k_rest > 0:
        w_rest = math.fsum(w[ri])
        # each stratum's power (W/sr per channel), area and power-weighted centre, exactly
        sums = stratum_sums(w[ri], w_rest, k_rest, np.column_stack(
            [L[ri] * area[ri, None], area[ri], w[ri, None] * p[ri].mean(axis=1), w[ri]]))
        s, b = stratum_points(p[ri], w[ri], w_rest, sums[:, 4:7] / sums[:, 7:])
        t = ri[s]
        pts.append(np.einsum("kj,kjc->kc", b, p[t]))
        nt = n[t] / np.maximum(np.linalg.norm(n[t], axis=1, keepdims=True), 1e-300)
        unit.append(nt)
        intensity.append(sums[:, :3])  # the stratum's power: L x area over its part of the triangles
        # its patch: a square of the stratum's area in the emitter's plane
        h = 0.5 * np.sqrt(sums[:, 3])
        patch.append(np.array([[axes[1] * x, axes[3] * x] for axes, x in ((hemicube_axes(d), x) for d, x in zip(nt, h))]))
        patch_area.append(sums[:, 3])
    pts, unit, intensity = np.concatenate(pts), np.concatenate(unit), np.concatenate(intensity)
    patch, patch_area = np.concatenate(patch), np.concatenate(patch_area)
    size = float(np.linalg.norm(p.reshape(-1, 3).max(axis=0) - p.reshape(-1, 3).min(axis=0)))
    pts = pts + unit * max(1e-4 * size, 1e-5)  # just off the surface: the emitter does not shadow itself
    # the patch as a disc of its area: the search's size
    radius = np.sqrt(patch_area / math.pi)
    return [SpotLight(pts[i], unit[i].copy(), intensity[i].copy(), 90.0, 90.0, shadows=True, cosine=True,
                      radius=float(radius[i]), patch=patch[i].copy()) for i in range(k)]


HEMICUBE_CUTOFF_DEG = 45.0  # a hemicube face's map: 92 degrees wide (spot_light_matrices), as a point light's faces
# a wide cone's RSM faces: 90-degree maps (spot_map_fov_deg), so that the boundaries between the
# faces' squares of directions lie on texel edges. In the 92-degree maps of its shadow they cut
# through texels, each counted whole by the face owning its centre: the RSM's flux of a sphere round
# an 88-degree spot 4.7% too high at rsm_size 16, 3.8% too low at 32, 0.4% too high at 64 and 128
HEMICUBE_RSM_CUTOFF_DEG = 44.0


def hemicube_maps(spot) -> bool:
    """Do the spot's shadow and its RSM take a hemicube (5 shadow maps; 3 RSM tiles, the side
    faces' upper halves two to a tile, Frame.rsm_tiles)? An area light's sample does
    (its Lambertian profile reaches 90 degrees), and so does a cone wider than one map holds
    (cutoff over 84 degrees): one 170-degree map left its rim from 85 degrees out unshadowed, lit
    through walls, and gave it no VPLs."""
    return spot.cosine or wide_cone(spot)


def spot_kind(spot) -> int:
    """The spot's profile and maps as the shaders take them (SpotLight.cone.w, rsm.frag spot_kind):
    0 a cone, 1 cosine (an area light's sample, a hemicube of maps), 2 a point light's cube face,
    3 a cone too wide for one map (a hemicube of maps)."""
    return 1 if spot.cosine else (2 if spot.face else (3 if wide_cone(spot) else 0))


def wide_cone(spot) -> bool:
    """Is the spot a cone wider than one perspective map holds (cutoff over 84 degrees: 2 cutoff +
    2 > SPOT_MAP_MAX_FOV_DEG)? Its shadow and its RSM take a hemicube (hemicube_maps)."""
    return not spot.cosine and not spot.face and 2 * spot.cutoff_deg + 2.0 > SPOT_MAP_MAX_FOV_DEG


def hemicube_axes(normal) -> list[np.ndarray]:
    """The 5 axes of the hemicube about a unit normal: the normal, then +-t and +-b (a tangent
    frame). A direction in front of the emitter lies in the face whose axis is nearest it."""
    n = np.asarray(normal, np.float64)
    # the helper axis chosen as the shaders' hemicube_face chooses it, on the direction they get
    # (float32, as given): in float64, an x of 0.9 - 1e-9 took +X where the shaders take +Y (it
    # rounds to 0.9f), another tangent frame: a wide cone's RSM faces kept 34-56% of its flux (its
    # shadow's lookup, direct.frag spot_map, picks a map by the same hemicube_face)
    x = abs(np.float32(n[0]))
    n = n / np.linalg.norm(n)
    a = np.array([1.0, 0.0, 0.0]) if x < np.float32(0.9) else np.array([0.0, 1.0, 0.0])
    t = np.cross(n, a)
    t /= np.linalg.norm(t)
    b = np.cross(n, t)
    return [n, t, -t, b, -b]


CUBE_AXES = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], np.float64)
FACE_CONE_DEG = math.degrees(math.acos(1.0 / math.sqrt(3.0)))  # a cube face's corners: 54.7 degrees off its axis


def point_light_faces(point) -> list:
    """A point light (isotropic, I W/sr) as 6 spots, one per cube face (SpotLight with face=True):
    each lights the directions whose major axis is its own, so together they light every
    direction once; a face's shadow map is a 92-degree perspective tile (cutoff 45), its culling
    cone the face's corners (FACE_CONE_DEG)."""
    from .scene import SpotLight

    return [SpotLight(np.asarray(point.position, np.float64), a.copy(), np.asarray(point.intensity, np.float64),
                      45.0, 45.0, shadows=point.shadows, face=True) for a in CUBE_AXES]
