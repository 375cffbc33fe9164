"""The sky dome split into K directional lights of equal solid angle (ARCHITECTURE.md)."""

from __future__ import annotations

import math

import numpy as np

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


def texture_lookup(lin: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Bilinear, wrapping lookup of a linear image (H, W, 3), top row first, at OpenGL uvs (v up):
    (n, 3) values (give it an sRGB texture decoded once, as the GPU's sRGB sampler decodes it)."""
    h, w = lin.shape[:2]
    x = np.asarray(uv[:, 0], np.float64) * w - 0.5
    y = (1.0 - np.asarray(uv[:, 1], np.float64)) * h - 0.5
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    x0, y0 = x0.astype(np.int64), y0.astype(np.int64)

    def at(yy, xx):
        return lin[np.mod(yy, h), np.mod(xx, w)]

    return (at(y0, x0) * (1 - fx) * (1 - fy) + at(y0, x0 + 1) * fx * (1 - fy)
            + at(y0 + 1, x0) * (1 - fx) * fy + at(y0 + 1, x0 + 1) * fx * fy)


def parallelogram_panels(p: np.ndarray, L: np.ndarray, plain: np.ndarray) -> dict:
    """Pairs of consecutive triangles (t, t + 1) of p (T, 3, 3) that make a parallelogram of one
    radiance (a quad face split in two): {t: (corner, U, V)}, the panel corner + a U + b V for a,
    b in [0, 1]. plain: (T,) the triangles that may pair (not a textured emitter's)."""
    panels = {}
    t = 0
    while t + 1 < len(p):
        if not (plain[t] and plain[t + 1] and np.array_equal(L[t], L[t + 1])):
            t += 1
            continue
        a, b = p[t], p[t + 1]
        shared = [i for i in range(3) if np.any(np.all(np.isclose(b, a[i], rtol=0, atol=1e-9), axis=1))]
        if len(shared) == 2:
            s0, s1 = a[shared[0]], a[shared[1]]
            o0 = a[3 - sum(shared)]
            o1 = b[~np.any([np.all(np.isclose(b, x, rtol=0, atol=1e-9), axis=1) for x in (s0, s1)], axis=0)][0]
            U, V = s0 - o0, s1 - o0
            if np.linalg.norm(o0 + o1 - s0 - s1) <= 1e-6 * max(np.linalg.norm(U), np.linalg.norm(V)):
                panels[t] = (o0, U, V)
                t += 2
                continue
        t += 1
    return panels


def panel_rows(m: float, U: np.ndarray, V: np.ndarray) -> int:
    """Rows (along V) of a panel that holds m samples' strata: cells nearest square, and where m
    is whole a divisor of it, so that every stratum is one cell."""
    whole = abs(m - round(m)) < 1e-6 and round(m) >= 1
    top = int(round(m)) if whole else int(math.ceil(m))
    cands = [r for r in range(1, top + 1) if not whole or top % r == 0]
    best = math.sqrt(max(m, 1.0) * np.linalg.norm(V) / max(np.linalg.norm(U), 1e-300))
    return min(cands, key=lambda r: abs(math.log(r / best)))


def area_light_samples(meshes, k: int) -> list:
    """The emissive meshes (Mesh.emission, W/sr/m^2) as k shadowed cosine spots (SpotLight with
    cosine=True): points on their front sides, importance-sampled by emitted power (luminance x
    area) and stratified, each carrying an equal share. A sample on triangle t of radiance L_t
    and area A_t, picked with probability p_t, has intensity I = L_t A_t / (k p_t) W/sr along its
    normal and I cos(theta) off it: the k samples' irradiance is the emitters' in expectation (a
    Lambertian emitter's dI = L cos(theta) dA), exact far from the emitter.

    Each sample's stratum is the interval [i/k, (i+1)/k) of the emitted power's CDF. Where it lies
    in a parallelogram of one radiance (a quad: parallelogram_panels), the panel's share of the CDF
    runs along rows of cells (back and forth, panel_rows), so the stratum is a rectangle of the
    panel: the sample sits at its centre and carries it as its patch (SpotLight.patch, two
    half-extent vectors), what its soft shadow is over. Elsewhere (other triangles, textured
    emitters) the point is drawn in the triangle and the patch is a square of its area, A_t /
    (k p_t), in the emitter's plane. A stratum that straddles two panels (several emitters, k not
    a multiple of their shares) keeps only the part in its own panel as its patch: its penumbra
    comes out a little harder; its intensity does not depend on the patch.
    """
    from .scene import SpotLight

    tris, rad, nrm, tex, plain = [], [], [], [], []
    for m in meshes:
        if m.emission is None or m.transmittance is not None:
            continue
        p = m.positions.astype(np.float64)[m.indices]
        n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        # the front: the side the file's vertex normals point to
        vn = m.normals.astype(np.float64)[m.indices].sum(axis=1)
        n = np.where((np.sum(n * vn, axis=1) < 0)[:, None], -n, n)
        tris.append(p)
        nrm.append(n)
        L = np.broadcast_to(np.asarray(m.emission, np.float64), (len(p), 3))
        textured = m.emission_texture is not None and m.uvs is not None
        if textured:
            # split each triangle into s x s smaller ones (up to ~64k in all), so that the samples
            # follow the texture inside a triangle too; each one's mean radiance from 16 points
            s = int(np.clip(math.isqrt(max(TEXTURED_SUBTRIANGLES // len(p), 1)), 1, 8))
            uv = m.uvs.astype(np.float64)[m.indices]
            p, uv, n = split_triangles(p, s), split_triangles(uv, s), np.repeat(n, s * s, axis=0) / (s * s)
            tris[-1], nrm[-1] = p, n
            lin = srgb_to_linear(np.asarray(m.emission_texture, np.float64)[..., :3] / 255.0)  # decoded once
            L = np.asarray(m.emission, np.float64) * np.mean(
                [texture_lookup(lin, np.einsum("j,tjc->tc", b, uv)) for b in TRI_POINTS], axis=0)
        rad.append(L)
        plain.append(np.full(len(p), not textured))
        tex.append((m, len(p), (uv, lin) if textured else None))  # its triangles' uvs and texture, for the samples
    if k <= 0 or not tris:
        return []
    p, n, L = np.concatenate(tris), np.concatenate(nrm), np.concatenate(rad)
    area = np.linalg.norm(n, axis=1) / 2
    lum = np.maximum(L @ LUMINANCE, 1e-12 * np.maximum(L.max(axis=1), 1e-30))
    w = lum * area
    if not np.any(w > 0):
        return []
    cdf = np.cumsum(w) / w.sum()
    u = (np.arange(k) + 0.5) / k
    t = np.minimum(np.searchsorted(cdf, u, side="right"), len(w) - 1)
    lo = np.where(t > 0, cdf[np.maximum(t - 1, 0)], 0.0)
    su = np.sqrt(np.clip((u - lo) / np.maximum(cdf[t] - lo, 1e-300), 0.0, 1.0))
    v = np.mod(0.5 + np.arange(k) * (math.sqrt(5.0) - 1.0) / 2.0, 1.0)  # golden-ratio second dimension
    b = np.stack([1.0 - su, su * (1.0 - v), su * v], axis=1)
    pts = np.einsum("kj,kjc->kc", b, p[t])
    # the radiance at each sample point: a textured emitter's texture there (its triangle was
    # drawn by the triangle's mean, so L(x) A_t / (k p_t) stays unbiased)
    Lx = L[t].copy()
    start = 0
    for m, count, mapped in tex:
        end = start + count
        sel = np.nonzero((t >= start) & (t < end))[0]
        if mapped is not None and len(sel):
            uvs, lin = mapped
            uv = np.einsum("kj,kjc->kc", b[sel], uvs[t[sel] - start])
            Lx[sel] = np.asarray(m.emission, np.float64) * texture_lookup(lin, uv)
        start = end
    unit = n[t] / np.maximum(np.linalg.norm(n[t], axis=1, keepdims=True), 1e-300)
    # the patches: a square of the emitter area a sample stands for, A_t / (k p_t), in its plane
    half = 0.5 * np.sqrt(w.sum() / k / lum[t])
    patch = np.array([[axes[1] * h, axes[3] * h] for axes, h in ((hemicube_axes(x), h) for x, h in zip(unit, half))])
    # or its stratum, a rectangle of a parallelogram panel
    panels = parallelogram_panels(p, L, np.concatenate(plain))
    for first, (corner, U, V) in panels.items():
        c0 = cdf[first - 1] if first > 0 else 0.0
        c1 = cdf[first + 1]
        sel = np.nonzero((t == first) | (t == first + 1))[0]
        if not len(sel) or c1 <= c0:
            continue
        rows = panel_rows(k * (c1 - c0), U, V)
        for i in sel:
            # the stratum's share of the panel, [f0, f1), and the row its middle falls in
            f0, f1, mid = ((np.array([i, i + 1, i + 0.5]) / k - c0) / (c1 - c0)).clip(0.0, 1.0)
            r = min(int(mid * rows), rows - 1)
            g0, g1 = np.clip(np.array([f0, f1]) * rows - r, 0.0, 1.0)
            if r % 2:
                g0, g1 = 1.0 - g1, 1.0 - g0  # back the other way: the strata stay in one piece
            pts[i] = corner + 0.5 * (g0 + g1) * U + (r + 0.5) / rows * V
            patch[i] = (0.5 * (g1 - g0) * U, 0.5 / rows * V)
    size = float(np.linalg.norm(p.reshape(-1, 3).max(axis=0) - p.reshape(-1, 3).min(axis=0)))
    pts = pts + unit * max(1e-4 * size, 1e-5)  # just off the surface: the emitter does not shadow itself
    intensity = Lx * (w.sum() / k) / lum[t][:, None]  # = L(x) A_t / (k p_t)
    # the emitter area a sample stands for, A_t / (k p_t), as a disc: the search's size
    radius = np.sqrt(w.sum() / k / lum[t] / math.pi)
    return [SpotLight(pts[i], unit[i], intensity[i], 90.0, 90.0, shadows=True, cosine=True, radius=float(radius[i]),
                      patch=patch[i].copy()) for i in range(k)]


HEMICUBE_CUTOFF_DEG = 45.0  # a hemicube face's map: 92 degrees wide (spot_light_matrices), as a point light's faces


def hemicube_axes(normal) -> list[np.ndarray]:
    """The 5 axes of the hemicube about a unit normal: the normal, then +-t and +-b (a tangent
    frame). A direction in front of the emitter lies in the face whose axis is nearest it."""
    n = np.asarray(normal, np.float64)
    n = n / np.linalg.norm(n)
    a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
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
