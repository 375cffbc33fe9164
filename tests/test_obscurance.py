"""Ambient obscurance (paper formula 3), its bilateral blur, and the composite formula."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import TOP_DOWN, camera_toml, write_scene


@pytest.mark.parametrize("res,size", [("full", (128, 96)), ("half", (128, 96)), ("half", (65, 49))])
def test_unoccluded_plane_has_no_obscurance(tmp_path, render, res, size):
    """At half resolution texel i is pixel 2 i: an odd width or height takes one texel more (the
    last column's or row's own)."""
    w, h = size
    f = render(write_scene(tmp_path, TOP_DOWN), width=w, height=h, ao=True, ao_resolution=res)
    a = f.read("obscurance_raw")[..., 0]
    assert a.shape == ((h, w) if res == "full" else (math.ceil(h / 2), math.ceil(w / 2)))
    assert np.abs(a[4:-4, 4:-4] - 1).max() <= 0.01
    assert f.read("obscurance_final").shape[:2] == (h, w)
    assert np.abs(f.read("obscurance_final")[..., 0][4:-4, 4:-4] - 1).max() <= 0.01


@pytest.mark.parametrize("res", ["full", "half"])
def test_concave_corner_darkens_toward_the_corner(tmp_path, render, res):
    """Floor meets a wall at x = 1 (a right-angle corner seen from above at an angle). At half
    resolution the upsampled A (no blur) must show the same."""
    body = """
name = "corner"
[camera]
position = [-2.0, 3.0, 0.0]
target = [1.0, 0.0, 0.0]
fov_y = 50.0
[[mesh]]
primitive = "plane"
size = [8.0, 8.0]
albedo = [0.5, 0.5, 0.5]
[[mesh]]
primitive = "plane"
size = [4.0, 8.0]
rotate_deg = [0.0, 0.0, 90.0]
translate = [1.0, 2.0, 0.0]
albedo = [0.5, 0.5, 0.5]
[sun]
direction = [0.0, 1.0, 0.0]
irradiance = [1.0, 1.0, 1.0]
"""
    f = render(write_scene(tmp_path, body), width=160, height=120, ao=True, ao_blur=False, ao_samples=32,
               ao_resolution=res)
    a = f.read("obscurance_raw" if res == "full" else "obscurance_final")[..., 0]
    pos = f.read("gbuf_position")
    floor = (pos[..., 3] > 0) & (pos[..., 1] < 0.01) & (np.abs(pos[..., 2]) < 1.0)
    xs, vals = pos[floor, 0], a[floor]
    r = f.ao_radius
    # binned means along the distance to the corner fall monotonically toward it
    bins = np.linspace(1.0 - r, 1.0, 6)
    means = [vals[(xs >= lo) & (xs < hi)].mean() for lo, hi in zip(bins[:-1], bins[1:])]
    assert all(b < a_ for a_, b in zip(means, means[1:])), means
    next_to = vals[xs > 1.0 - 0.04]
    assert next_to.size >= 4 and next_to.mean() < 0.8, next_to.mean()
    assert np.all(vals[xs < 1.0 - 1.2 * r] > 0.99)


@pytest.mark.parametrize("res", ["full", "half"])
def test_blur_does_not_bleed_across_a_depth_step(tmp_path, render, res):
    """Each side of a depth step keeps its own raw mean after the blur (and, at half resolution,
    after the upsampling too); on a continuous surface the blur lowers the variance."""
    body = TOP_DOWN + """
[[mesh]]
primitive = "box"
size = [3.0, 2.0, 30.0]
translate = [1.5, 1.0, 0.0]
albedo = [0.5, 0.5, 0.5]
"""
    f = render(write_scene(tmp_path, body), width=160, height=120, ao=True, ao_samples=8, ao_resolution=res)
    raw = f.read("obscurance_raw")[..., 0]
    blur = f.read("obscurance_final")[..., 0]
    pos = f.read("gbuf_position")
    raw_pos = pos if res == "full" else pos[::2, ::2]  # half-resolution texel i is pixel 2 i
    margin = 10 if res == "full" else 5
    for where in (lambda q: q[..., 1] > 1.99, lambda q: q[..., 1] < 0.01):  # box top, floor
        sel, raw_sel = where(pos), where(raw_pos)
        sel[:10], sel[-10:] = False, False
        raw_sel[:margin], raw_sel[-margin:] = False, False
        assert abs(blur[sel].mean() - raw[raw_sel].mean()) <= 0.02 * raw[raw_sel].mean()
    # on the continuous floor, away from the step, the blur reduces the variance of the raw value
    def far(q):
        return (q[..., 1] < 0.01) & (q[..., 0] > -0.45) & (q[..., 0] < -0.1)
    assert raw[far(raw_pos)].var() > 0 and blur[far(pos)].var() < raw[far(raw_pos)].var()


def test_composite_matches_numpy(render):
    f = render("cornell", width=96, height=72, ao=True)
    alb = f.read("gbuf_albedo")
    ed = f.read("e_direct")[..., :3]
    ei = f.read("e_indirect")[..., :3]
    a = f.read("obscurance_final")[..., :1]
    cover = f.read("gbuf_position")[..., 3] > 0
    assert np.all(alb[cover, 3] == 1.0)  # no baked occlusion in cornell (tests/test_textures.py has some)
    want = alb[..., :3] / math.pi * (ed + a * alb[..., 3:4] * ei)
    got = f.hdr()
    assert np.allclose(got[cover], want[cover], rtol=1e-3, atol=1e-6)


def test_auto_exposure_ignores_an_empty_background(tmp_path, render):
    """No sky: half the frame is black background. The display's automatic exposure is the
    log-average of the lit pixels (as images.display computes it), not dragged up by the black."""
    from app import images
    from conftest import write_scene

    p = write_scene(tmp_path, """
    name = "half"
    [camera]
    position = [0.0, 3.0, 3.0]
    target = [0.0, 0.0, -1.0]
    [[mesh]]
    primitive = "plane"
    size = [4.0, 4.0]
    [sun]
    direction = [0.3, 1.0, 0.2]
    irradiance = [3.0, 3.0, 3.0]
    """)
    f = render(p, width=96, height=72, indirect=False, ao=False)
    hdr = f.hdr()
    empty = f.read("gbuf_position")[..., 3] <= 0
    assert 0.2 < empty.mean() < 0.8
    lum = hdr @ np.array([0.2126, 0.7152, 0.0722])
    want = images.exposure_from_luminance(lum[lum > 0])
    assert f.passes["tonemap"].exposure_scale == pytest.approx(want, rel=0.1)


def test_no_ao_means_factor_one(render):
    on = render("cornell", width=64, height=48, ao=True).hdr()
    off = render("cornell", width=64, height=48, ao=False).hdr()
    assert (on <= off * (1 + 1e-5) + 1e-7).all() and on.mean() < off.mean()


@pytest.mark.parametrize("edge_aa", [True, False])
def test_fireflies_off_edges_are_counted_off_the_frames_edges(render, monkeypatch, edge_aa):
    """fireflies.count(off_edges=True) leaves out the pixels on geometric edges, the G-buffer's
    discontinuity weights, in every mode: in pixel shading without edge AA no pass made them and
    it read the unwritten 0s, every firefly "off edges". (Every surface pixel a firefly here.)"""
    from app import fireflies
    from app.passes.block import edge_weights

    f = render("cornell", width=64, height=48, vpls=16, shading="pixel", edge_aa=edge_aa)
    monkeypatch.setattr(fireflies, "firefly_mask", lambda li, cover, floor=0.0: cover)
    cover = f.read("gbuf_position")[..., 3] > 0
    s = f.settings
    want = edge_weights(f.read("gbuf_position"), f.read("gbuf_normal")[..., :3], s.depth_threshold,
                        s.normal_threshold, s.edge_threshold) == 0
    n = fireflies.count(f, off_edges=True)
    assert 0.3 * cover.sum() < n < 0.9 * cover.sum() and abs(n - int((cover & want).sum())) <= 0.01 * cover.sum()


def test_area_clamp_removes_vpl_fireflies(render):
    """Over-brightening next to VPLs: clamping each VPL's 1/r^4 at the radius of the area it
    stands for removes at least 80% of the fireflies (off geometric edges) that the fixed eps
    clamp leaves. The clamp is biased: on `building` at 256 VPLs it takes 22% of the mean
    indirect radiance (the energy of the spikes; under 1% on cornell and cave), bounded here."""
    from app import fireflies

    kw = dict(width=320, height=180, vpls=256, shading="pixel", ao=False)
    fixed = render("building", vpl_area_clamp=0.0, **kw)
    area = render("building", vpl_area_clamp=1.0, **kw)
    n_fixed, n_area = fireflies.count(fixed, off_edges=True), fireflies.count(area, off_edges=True)
    assert n_fixed >= 20, n_fixed
    assert n_area <= 0.2 * n_fixed, (n_fixed, n_area)
    m_fixed = fireflies.indirect_radiance(fixed).mean()
    m_area = fireflies.indirect_radiance(area).mean()
    print(f"fireflies off edges: fixed clamp {n_fixed}, area clamp {n_area}; mean indirect change {m_area / m_fixed - 1:+.1%}")
    assert abs(m_area / m_fixed - 1) < 0.25, (m_fixed, m_area)


@pytest.mark.parametrize("scene", ["cave", "cornell"])
def test_obscurance_keeps_the_mean_indirect_radiance(render, scene):
    """The issue's energy bar: with 256 VPLs the obscurance changes the frame's mean indirect
    radiance by less than 15% (it darkens corners, not the scene). Cornell's 0.55 m box takes the
    radius of its scene file's [ao] table (0.15 m, -12%); with the 0.5 m default it lost 18%."""
    from app import fireflies

    kw = dict(width=320, height=180, vpls=256, shading="pixel")
    off = fireflies.indirect_radiance(render(scene, ao=False, **kw))
    on_frame = render(scene, ao=True, **kw)
    on = fireflies.indirect_radiance(on_frame)
    cover = on_frame.read("gbuf_position")[..., 3] > 0
    change = on[cover].mean() / off[cover].mean() - 1
    print(f"{scene}: obscurance radius {on_frame.ao_radius} m, mean indirect change {change:+.1%}")
    assert change < 0, "the obscurance darkens"
    assert abs(change) < 0.15, change


def test_obscurance_radius_from_scene_or_setting(tmp_path, render):
    """The radius in use: the setting, else the scene's [ao] radius, else 0.5 m; and it reaches
    the pass (a larger radius darkens more of the Cornell box)."""
    from app.settings import DEFAULT_AO_RADIUS

    small = render("cornell", width=64, height=48)
    assert small.ao_radius == 0.15
    big = render("cornell", width=64, height=48, ao_radius=0.4)
    assert big.ao_radius == 0.4
    assert big.read("obscurance_final")[..., 0].mean() < small.read("obscurance_final")[..., 0].mean() - 0.02
    plain = render(write_scene(tmp_path, TOP_DOWN), width=32, height=24)
    assert plain.ao_radius == DEFAULT_AO_RADIUS


@pytest.mark.parametrize("scene", ["cornell", "cave"])
def test_half_resolution_obscurance_follows_the_full_one(render, scene):
    """`ao_resolution = "half"` (about half the cost at 640x360): the final A stays close to the
    full-resolution one, on average and per pixel."""
    kw = dict(width=160, height=120, vpls=64)
    full = render(scene, ao_resolution="full", **kw)
    half = render(scene, ao_resolution="half", **kw)
    cover = full.read("gbuf_position")[..., 3] > 0
    a, b = full.read("obscurance_final")[..., 0][cover], half.read("obscurance_final")[..., 0][cover]
    print(f"{scene}: mean A full {a.mean():.4f} half {b.mean():.4f}, mean |diff| {np.abs(a - b).mean():.4f}, "
          f"99th percentile {np.percentile(np.abs(a - b), 99):.4f}")
    assert abs(a.mean() - b.mean()) <= 0.01
    assert np.abs(a - b).mean() <= 0.02


def test_switching_the_obscurance_resolution_leaves_no_stale_target(render):
    """The viewer lists frame.tex: after half -> full the half-resolution blur target is gone,
    and every listed target is still readable."""
    f = render("cornell", width=64, height=48, ao_resolution="half")
    assert "obscurance_blur" in f.tex
    f.update(f.settings.with_(ao_resolution="full"))
    f.render()
    assert "obscurance_blur" not in f.tex
    assert f.read("obscurance_raw").shape[:2] == (48, 64)


# numpy twins of the obscurance shaders, on G-buffer arrays in GL order (row 0 at the bottom)
_M32 = (1 << 32) - 1


def _formula3(pos, nrm, cs, samples, radius, alpha, strength, proj_scale):
    """ambient_obscurance.frag at the G-buffer pixels cs = (y, x) index grids: A (paper formula 3)."""
    h, w = pos.shape[:2]
    cy, cx = cs
    hs = ((cx.astype(np.uint64) * 73856093) & _M32) ^ ((cy.astype(np.uint64) * 19349663) & _M32)
    hs = ((hs ^ (hs >> np.uint64(13))) * 1274126177) & _M32
    rot = (hs & 0xFFFF).astype(np.float64) / 65536.0 * 2.0 * math.pi
    P = pos[cy, cx].astype(np.float64)
    n = nrm[cy, cx, :3].astype(np.float64)
    n /= np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-30)
    cover = P[..., 3] > 0
    r_px = radius * proj_scale / np.where(cover, P[..., 3], 1.0)
    o = np.zeros(cy.shape)
    for i in range(samples):
        s = math.sqrt((i + 0.5) / samples) * r_px
        ang = rot + i * 2.39996323
        qx, qy = cx + np.round(np.cos(ang) * s).astype(int), cy + np.round(np.sin(ang) * s).astype(int)
        ok = (qx >= 0) & (qy >= 0) & (qx < w) & (qy < h) & ~((qx == cx) & (qy == cy))
        Q = pos[np.clip(qy, 0, h - 1), np.clip(qx, 0, w - 1)].astype(np.float64)
        ok &= Q[..., 3] > 0
        d = (Q[..., :3] - P[..., :3]) / radius
        d2 = np.sum(d * d, axis=-1)
        fall = d2 if alpha == 2.0 else d2 ** (0.5 * alpha)
        o += np.where(ok, np.maximum(np.sum(d * n, axis=-1), 0.0) / (1.0 + fall), 0.0)
    return np.where(cover, np.clip(1.0 - strength * o / samples, 0.0, 1.0), 1.0)


def _unpack(nz):
    depth = np.linalg.norm(nz, axis=-1)
    return nz / np.maximum(depth, 1e-30)[..., None], depth, depth > 0


def _normal_weight(n, m):
    return np.maximum(np.sum(n * m, axis=-1), 0.0) ** 32


def _blur(src, axis, kernel_radius, depth_sigma):
    """One direction of bilateral_blur.comp (axis 1: along x, 0: along y) on an (h, w, 4) target."""
    src = src.astype(np.float64)
    n, depth, valid = _unpack(src[..., 1:])
    sigma = kernel_radius * 0.5 + 0.5
    total, wsum = np.zeros(src.shape[:2]), np.zeros(src.shape[:2])
    size = src.shape[axis]
    idx = np.arange(size)
    for k in range(-kernel_radius, kernel_radius + 1):
        j = idx + k
        inside = (j >= 0) & (j < size)
        T = np.take(src, np.clip(j, 0, size - 1), axis=axis)
        nt, depth_t, valid_t = _unpack(T[..., 1:])
        inside = inside[None, :] if axis == 1 else inside[:, None]
        dz = (depth_t - depth) / np.where(valid, depth * depth_sigma, 1.0)
        wk = np.exp(-k * k * 0.5 / sigma ** 2 - dz * dz) * _normal_weight(n, nt)
        wk = np.where(inside & valid_t, wk, 0.0)
        total += wk * T[..., 0]
        wsum += wk
    out = src.copy()
    out[..., 0] = np.where(valid & (wsum > 0), total / np.where(wsum > 0, wsum, 1.0), src[..., 0])
    return out


def _upsample(src, pos, nrm, depth_sigma):
    """ao_upsample.frag: the half-resolution (r: A, gba: normal x depth) target at full resolution."""
    h, w = pos.shape[:2]
    sh, sw = src.shape[:2]
    cy, cx = np.mgrid[0:h, 0:w]
    P = pos.astype(np.float64)
    n = nrm[..., :3] / np.maximum(np.linalg.norm(nrm[..., :3], axis=-1, keepdims=True), 1e-30)
    tx, ty = (cx % 2) * 0.5, (cy % 2) * 0.5
    total, wsum = np.zeros((h, w)), np.zeros((h, w))
    best, nearest = np.full((h, w), -1.0), np.ones((h, w))
    for ox, oy, wb in ((0, 0, (1 - tx) * (1 - ty)), (1, 0, tx * (1 - ty)), (0, 1, (1 - tx) * ty), (1, 1, tx * ty)):
        S = src[np.minimum(cy // 2 + oy, sh - 1), np.minimum(cx // 2 + ox, sw - 1)].astype(np.float64)
        ns, depth, valid = _unpack(S[..., 1:])
        dz = (depth - P[..., 3]) / np.where(P[..., 3] > 0, P[..., 3] * depth_sigma, 1.0)
        similar = np.where(valid, np.exp(-dz * dz) * _normal_weight(n, ns), 0.0)
        total += wb * similar * S[..., 0]
        wsum += wb * similar
        better = valid & (similar > best)
        best, nearest = np.where(better, similar, best), np.where(better, S[..., 0], nearest)
    up = np.where(wsum > 1e-4, total / np.where(wsum > 1e-4, wsum, 1.0), nearest)
    return np.where(P[..., 3] > 0, up, 1.0)


@pytest.mark.parametrize("res,alpha,jitter,strength", [("full", 2.0, None, 2.0), ("full", 1.0, None, 2.0),
                                                       ("half", 2.0, None, 2.0), ("full", 2.0, (0.31, -0.27), 2.0),
                                                       ("full", 2.0, None, 12.0)])
def test_obscurance_blur_and_upsampling_match_numpy(tmp_path, render, res, alpha, jitter, strength):
    """Formula 3, the bilateral blur and the half-resolution upsampling against their numpy twins
    on a box on a floor seen at an angle (concave and convex edges, depth steps, three normals):
    the box's sides get samples above their tangent plane (the floor) and below it (the top).
    The twin takes the samples' points from gbuf_position, the shader rebuilds them from
    gbuf_view_depth and the pixel (also under a sub-pixel jitter of the projection). A strength
    of 12 takes 1 - strength O below 0 in the corners: A is clamped to 0 there. The blur's data,
    gba of the raw target, is the G-buffer's world normal x view depth at the pixel (the
    upsampling weighs it against the full-resolution world normal)."""
    from app.passes.obscurance import BLUR_DEPTH_SIGMA, BLUR_RADIUS

    body = 'name = "ao-box"\n' + camera_toml([2.2, 2.0, 2.6], [0.0, 0.2, 0.0], 45.0) + """
[[mesh]]
primitive = "plane"
size = [8.0, 8.0]
[[mesh]]
primitive = "box"
size = [0.8, 0.35, 0.8]
translate = [0.0, 0.175, 0.0]
[sun]
direction = [0.3, 1.0, 0.2]
irradiance = [1.0, 1.0, 1.0]
"""
    f = render(write_scene(tmp_path, body), ao=True, ao_alpha=alpha, ao_strength=strength, ao_resolution=res, vpls=16)
    if jitter is not None:
        f.jitter = jitter
        f.render()
    s = f.settings
    gl = lambda name: f.read(name)[::-1].astype(np.float64)  # noqa: E731  (GL order: row 0 at the bottom)
    pos, nrm = gl("gbuf_position"), gl("gbuf_normal")
    assert np.array_equal(gl("gbuf_view_depth")[..., 0], pos[..., 3])
    h, w = pos.shape[:2]
    step = 2 if res == "half" else 1
    raw = gl("obscurance_raw")
    cs = tuple(c * step for c in np.mgrid[0:raw.shape[0], 0:raw.shape[1]])
    proj_scale = h / (2.0 * math.tan(math.radians(f.view.fov_y) / 2.0))
    want = _formula3(pos, nrm, cs, s.ao_samples, f.ao_radius, alpha, s.ao_strength, proj_scale)
    occluded = want < 0.999
    assert occluded.mean() > 0.05 and (want < 0.8).sum() > 20  # corners to darken
    if strength > 2.0:  # (O <= 1/2: strength 2 does not reach 0)
        assert (want == 0.0).sum() > 100
    assert np.allclose(raw[..., 1:], nrm[cs][..., :3] * pos[cs][..., 3:4], rtol=1e-5, atol=1e-6)
    # (llvmpipe: all within 1e-7; another driver's rounding of the spiral's float rotation may put
    # a sample on the neighbouring pixel here and there)
    err = np.abs(raw[..., 0] - want)
    assert (err > 1e-4).mean() < 0.002, ((err > 1e-4).mean(), err.max())
    blurred = _blur(_blur(raw, 1, BLUR_RADIUS, BLUR_DEPTH_SIGMA), 0, BLUR_RADIUS, BLUR_DEPTH_SIGMA)
    if res == "half":
        assert np.abs(gl("obscurance_blur")[..., 0] - blurred[..., 0]).max() < 1e-4
        blurred = _upsample(gl("obscurance_blur"), pos, nrm, BLUR_DEPTH_SIGMA)[..., None]
    final = gl("obscurance_final")[..., 0]
    assert np.abs(final - blurred[..., 0]).max() < 1e-4, np.abs(final - blurred[..., 0]).max()


@pytest.mark.parametrize("size", [(21, 13), (8, 8), (3, 17)])
def test_blur_of_a_small_image_matches_numpy(render, size):
    """bilateral_blur.comp on a synthetic target against _blur: random A, normals and depths with a
    depth step, texels off the geometry (normal x depth = 0) and sizes that are not multiples of
    the run (BLUR_RUN pixels per invocation), so that runs end at the image borders."""
    from app.passes.obscurance import BLUR_DEPTH_SIGMA, BLUR_RADIUS
    from app.passes.base import target

    f = render("cornell", width=32, height=24, ao=True, vpls=16)
    ob, ctx = f.passes["obscurance"], f.ctx
    w, h = size
    rng = np.random.default_rng(w * 100 + h)
    n = rng.normal(size=(h, w, 3)) * 0.15 + [0.0, 0.0, 1.0]
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    depth = np.where(np.arange(w)[None, :] < w // 2, 2.0, 2.5) * (1.0 + 0.01 * rng.random((h, w)))
    depth[rng.random((h, w)) < 0.15] = 0.0
    src = np.concatenate([rng.random((h, w, 1)), n * depth[..., None]], axis=-1).astype(np.float32)
    tex = target(ctx, (w, h), 4, "f4")
    tex.write(src.tobytes())
    tmp, out1, out4 = target(ctx, (w, h), 1, "f4"), target(ctx, (w, h), 1, "f4"), target(ctx, (w, h), 4, "f4")
    want = _blur(_blur(src, 1, BLUR_RADIUS, BLUR_DEPTH_SIGMA), 0, BLUR_RADIUS, BLUR_DEPTH_SIGMA)
    for dst, rgba in ((out1, False), (out4, True)):
        ob.blur(tex, tmp, dst, rgba=rgba)
        got = np.frombuffer(dst.read(), np.float32).reshape(h, w, -1)
        assert np.abs(got[..., 0] - want[..., 0]).max() < 1e-5, np.abs(got[..., 0] - want[..., 0]).max()
        if rgba:
            assert np.array_equal(got[..., 1:], src[..., 1:])
    for t in (tex, tmp, out1, out4):
        t.release()


def _blur_synthetic(f, a, n, depth):
    """ObscurancePass.blur (both directions, r32f out) of a synthetic target: A, unit normals, depths."""
    from app.passes.base import target

    h, w = a.shape
    src = np.concatenate([a[..., None], n * depth[..., None]], axis=-1).astype(np.float32)
    tex, tmp, out = target(f.ctx, (w, h), 4, "f4"), target(f.ctx, (w, h), 1, "f4"), target(f.ctx, (w, h), 1, "f4")
    try:
        tex.write(src.tobytes())
        f.passes["obscurance"].blur(tex, tmp, out, rgba=False)
        return np.frombuffer(out.read(), np.float32).reshape(h, w).astype(np.float64)
    finally:
        for t in (tex, tmp, out):
            t.release()


def test_blur_of_a_flat_surface_is_the_9_tap_gaussian(render):
    """On one plane (constant depth and normal) the bilateral blur is a plain separable Gaussian:
    9 taps, sigma 2.5 pixels (docs/obscurance.md), normalised. Written out here rather than from
    the pass's constants (the numpy twin above takes them from the pass)."""
    f = render("cornell", width=32, height=24, ao=True, vpls=16)
    rng = np.random.default_rng(7)
    h, w = 24, 40
    a = rng.random((h, w))
    n = np.broadcast_to([0.0, 0.0, 1.0], (h, w, 3))
    got = _blur_synthetic(f, a, n, np.full((h, w), 3.0))
    k = np.exp(-np.arange(-4, 5) ** 2 / (2 * 2.5 ** 2))
    k /= k.sum()
    want = np.apply_along_axis(lambda r: np.convolve(r, k, "valid"), 1, a)  # x, then y
    want = np.apply_along_axis(lambda c: np.convolve(c, k, "valid"), 0, want)
    assert np.abs(got[4:-4, 4:-4] - want).max() < 1e-5, np.abs(got[4:-4, 4:-4] - want).max()


@pytest.mark.parametrize("step", ["depth", "normal", "ridge"])
def test_blur_keeps_each_side_of_a_step(render, step):
    """The blur's edge stopping: A = 0.2 on one side of a step and 1 on the other stays so after
    the blur, across a 10% depth step of one plane's normal, across a 60-degree crease at one
    depth (cos^32 60 = 2e-10), and across a sharp ridge seen from above, its sides' normals 170
    degrees apart (the normal weight is max(cos, 0)^32, 0 there: an even power of the cosine
    alone would be 0.985^32 = 0.62)."""
    f = render("cornell", width=32, height=24, ao=True, vpls=16)
    h, w = 20, 30
    left = np.arange(w)[None, :].repeat(h, 0) < w // 2
    a = np.where(left, 0.2, 1.0)
    depth = np.where(left, 2.0, 2.2) if step == "depth" else np.full((h, w), 2.0)
    turn = {"depth": 0.0, "normal": 60.0, "ridge": 85.0}[step]
    tilt = [math.sin(math.radians(turn)), 0.0, math.cos(math.radians(turn))]
    away = [-tilt[0], 0.0, tilt[2]] if step == "ridge" else [0.0, 0.0, 1.0]
    n = np.where(left[..., None], away, tilt)
    got = _blur_synthetic(f, a, n, depth)
    assert np.abs(got - a).max() < 1e-4, np.abs(got - a).max()


def test_upsampling_of_a_synthetic_target_matches_numpy(render):
    """ObscurancePass.upsample of a synthetic half-resolution target against _upsample, where its
    fallbacks decide: full-resolution pixels on the geometry whose 4 taps are all off it keep
    A = 1, and those whose taps all differ by about 3.2 depth sigmas (summed weight under the 1e-4
    threshold, over 0) take the most similar tap's A, not a weighted mean of taps that do not
    match."""
    from app.passes.base import release_gl, target
    from app.passes.obscurance import BLUR_DEPTH_SIGMA

    f = render("cornell", width=32, height=24, ao=True, vpls=16)
    w, h = 16, 12
    rng = np.random.default_rng(11)
    y, x = np.mgrid[0:h, 0:w]
    depth = np.full((h, w), 2.0)
    nrm = np.concatenate([np.broadcast_to([0.0, 0.0, 1.0], (h, w, 3)), np.ones((h, w, 1))], axis=-1)
    half_depth = 2.0 * (1.0 + BLUR_DEPTH_SIGMA * np.where(np.arange(w // 2)[None, :] < 4, 0.1, 3.2)
                        + 0.002 * rng.random((h // 2, w // 2)))
    half_depth[h // 4:, :2] = 0.0  # off the geometry
    src = np.concatenate([rng.random((h // 2, w // 2, 1)), [0.0, 0.0, 1.0] * half_depth[..., None]], axis=-1)
    pos = np.concatenate([np.zeros((h, w, 3)), depth[..., None]], axis=-1)
    want = _upsample(src, pos, nrm, BLUR_DEPTH_SIGMA)
    assert np.any(want[(y >= h // 2 + 1) & (x < 3)] == 1.0)  # no tap on the geometry
    texs = [target(f.ctx, (w // 2, h // 2), 4, "f4"), target(f.ctx, (w, h), 1, "f4"), target(f.ctx, (w, h), 4, "f4"),
            target(f.ctx, (w, h), 1, "f4")]
    fbo = f.ctx.framebuffer(color_attachments=[texs[3]])
    try:
        for t, a in zip(texs, (src, depth, nrm)):
            t.write(np.ascontiguousarray(a, np.float32).tobytes())
        fbo.use()
        f.passes["obscurance"].upsample(*texs[:3])
        got = np.frombuffer(texs[3].read(), np.float32).reshape(h, w).astype(np.float64)
    finally:
        release_gl(f.ctx, fbo)
        for t in texs:
            t.release()
    assert np.abs(got - want).max() < 1e-5, np.abs(got - want).max()
