"""Emissive surfaces (MTL Ke, glTF emissiveFactor, `emission` on a [[mesh]]) as area lights:
seen with their radiance from the front, and sampled into shadowed cosine spots that light the
scene. Checked against a numerical integral of a square emitter's irradiance, a slab's shadow,
and (tests/test_reference.py) Mitsuba's area emitter on the McGuire Cornell box."""

from __future__ import annotations


import math

import numpy as np
import pytest

from app.lights import area_light_samples
from app.scene import load_scene
from conftest import DATA, FLOOR, TOP_DOWN_CAMERA, assert_one_state_a_light, camera_toml, edit_glb_json, in_sphere, pool_slots, write_scene

LE = 5.0
EMITTER_H = 2.0
# a 1 x 1 m square emitter at EMITTER_H, facing down
EMITTER = f"""[[mesh]]
primitive = "plane"
size = [1.0, 1.0]
rotate_deg = [180.0, 0.0, 0.0]
translate = [0.0, {EMITTER_H}, 0.0]
albedo = [0.0, 0.0, 0.0]
emission = [{LE}, {LE}, {LE}]"""


def _scene(tmp_path, camera="side", slab=False, name="s.toml"):
    cam = {"side": "position = [0.0, 0.6, 5.0]\ntarget = [0.0, 0.3, 0.0]",
           "above": "position = [0.0, 6.0, 0.001]\ntarget = [0.0, 0.0, 0.0]\nup = [0.0, 0.0, -1.0]"}[camera]
    body = f"""
name = "area"
[camera]
{cam}
fov_y = 50.0
{FLOOR}
{EMITTER}
"""
    if slab:
        body += "[[mesh]]\nprimitive = \"box\"\nsize = [3.0, 0.1, 3.0]\ntranslate = [0.0, 1.0, 0.0]\n"
    return write_scene(tmp_path, body, name)


def square_irradiance(p: np.ndarray, n_grid: int = 100) -> np.ndarray:
    """E at floor points p (N, 3) from the 1 x 1 m Lambertian square at height EMITTER_H facing
    down, radiance LE: the integral of L cos(theta) cos(theta') / r^2 over its area (midpoint rule)."""
    g = (np.arange(n_grid) + 0.5) / n_grid - 0.5
    qx, qz = np.meshgrid(g, g)
    q = np.stack([qx.ravel(), np.full(qx.size, EMITTER_H), qz.ravel()], axis=1)
    d = q[None] - p[:, None]
    r2 = np.sum(d * d, axis=2)
    cos = d[..., 1] / np.sqrt(r2)  # the floor's normal +y and the emitter's -y see the same angle
    return LE * np.sum(cos * cos / r2, axis=1) / (n_grid * n_grid)


def test_square_emitter_lights_the_floor_as_the_integral_says(tmp_path, render):
    f = render(_scene(tmp_path), indirect=False, ao=False, area_lights=64, shadow_size=256, width=128, height=96)
    p = f.read("gbuf_position")
    floor = (p[..., 3] > 0) & (np.abs(p[..., 1]) < 1e-3) & (np.abs(p[..., 0]) < 3) & (np.abs(p[..., 2]) < 3)
    assert floor.sum() > 2000
    got = f.read("e_direct")[..., 0][floor][::3]
    want = square_irradiance(p[floor][::3, :3].astype(np.float64))
    err = np.abs(got / want - 1)
    assert np.median(err) < 0.01 and err.max() < 0.05, (np.median(err), err.max())


def test_emitter_is_seen_from_its_front_only(tmp_path, render):
    side = render(_scene(tmp_path, "side", name="a.toml"), indirect=False, ao=False, width=128, height=96)
    p = side.read("gbuf_position")
    on = (p[..., 3] > 0) & (np.abs(p[..., 1] - EMITTER_H) < 1e-3)
    assert on.sum() > 20
    assert np.allclose(side.hdr()[on], LE, rtol=1e-3)  # black albedo: the radiance is the emission
    above = render(_scene(tmp_path, "above", name="b.toml"), indirect=False, ao=False, width=128, height=96)
    p = above.read("gbuf_position")
    back = (p[..., 3] > 0) & (np.abs(p[..., 1] - EMITTER_H) < 1e-3)
    assert back.sum() > 20 and above.hdr()[back].max() < 1e-6


@pytest.mark.parametrize("le", [2e5, 3e-6])
def test_an_emitter_is_seen_with_its_radiance_however_bright_or_dim(tmp_path, render, le):
    # 2e5 W/sr/m^2 (1.4e8 cd/m^2: an LED, a sun's disc is 2e7 W/sr/m^2) and 3e-6 W/sr/m^2: the
    # G-buffer's emission target was half-float, which stopped at 65504 (the emitter seen 3.05x
    # too dark, tone mapped and in the --hdr output alike) and 1e-6 4.6% off
    body = _scene(tmp_path, "side").read_text().replace(f"emission = [{LE}, {LE}, {LE}]", f"emission = [{le}, {le}, {le}]")
    f = render(write_scene(tmp_path, body, "b.toml"), indirect=False, ao=False, width=64, height=48)
    p = f.read("gbuf_position")
    on = (p[..., 3] > 0) & (np.abs(p[..., 1] - EMITTER_H) < 1e-3)
    assert on.sum() > 5
    np.testing.assert_allclose(f.hdr()[on], le, rtol=1e-5)


def test_a_slab_shadows_the_area_light(tmp_path, render):
    lit = render(_scene(tmp_path, name="a.toml"), indirect=False, ao=False, width=128, height=96)
    shaded = render(_scene(tmp_path, slab=True, name="b.toml"), indirect=False, ao=False, width=128, height=96)
    p = shaded.read("gbuf_position")
    under = (p[..., 3] > 0) & (np.abs(p[..., 1]) < 1e-3) & (np.abs(p[..., 0]) < 0.5) & (np.abs(p[..., 2]) < 0.5)
    assert under.sum() > 30
    e_lit = lit.read("e_direct")[..., 0][under]
    e_shaded = shaded.read("e_direct")[..., 0][under]
    assert e_lit.min() > 0.3 and e_shaded.max() < 0.02 * e_lit.min()


def _blocked_irradiance(p: np.ndarray, boxes, n_grid: int = 120, size=(1.0, 1.0)) -> np.ndarray:
    """square_irradiance with visibility: the emitter's points whose segment to p (N, 3) passes
    through one of the axis-aligned boxes [(lo, hi), ...] are left out (a slab test per box).
    size: the emitter's (x, z) extent, centred under EMITTER_H (n_grid points along the longer, at
    least a quarter of that along the other)."""
    gx, gz = [((np.arange(n) + 0.5) / n - 0.5) * a for a, n in ((a, max(round(n_grid * a / max(size)), n_grid // 4)) for a in size)]
    qx, qz = np.meshgrid(gx, gz)
    q = np.stack([qx.ravel(), np.full(qx.size, EMITTER_H), qz.ravel()], axis=1)
    out = np.empty(len(p))
    for i, x in enumerate(p):
        d = q - x
        r2 = np.sum(d * d, axis=1)
        vis = np.ones(len(q), bool)
        for lo, hi in boxes:
            with np.errstate(divide="ignore", invalid="ignore"):
                t0, t1 = (np.asarray(lo) - x) / d, (np.asarray(hi) - x) / d
            near = np.nanmax(np.minimum(t0, t1), axis=1)
            far = np.nanmin(np.maximum(t0, t1), axis=1)
            vis &= ~((near <= far) & (far > 0) & (near < 1))
        cos = d[:, 1] / np.sqrt(r2)
        out[i] = LE * size[0] * size[1] * np.sum(cos * cos / r2 * vis) / len(q)
    return out


def _slab_scene(tmp_path, slabs, camera, name, emitter=EMITTER, thick=0.1, height=1.0):
    body = f"""
name = "penumbra"
[camera]
{camera}
{FLOOR}
{emitter}
"""
    for (x, z), size in slabs:
        body += f"[[mesh]]\nprimitive = \"box\"\nsize = [{size[0]}, {thick}, {size[1]}]\ntranslate = [{x}, {height}, {z}]\n"
    boxes = [((x - a / 2, height - thick / 2, z - b / 2), (x + a / 2, height + thick / 2, z + b / 2)) for (x, z), (a, b) in slabs]
    return write_scene(tmp_path, body, name), boxes


def _floor_bins(f, bins) -> np.ndarray:
    """The floor's direct irradiance in frame f, its mean over the points within 0.3 m of z = 0
    in each bin of x between the edges `bins`."""
    p = f.read("gbuf_position")
    e = f.read("e_direct")[..., 0]
    sel = (p[..., 3] > 0) & (np.abs(p[..., 1]) < 1e-3) & (np.abs(p[..., 2]) < 0.3)
    x = p[..., 0][sel]
    return np.array([e[sel][(x >= a) & (x < b)].mean() for a, b in zip(bins[:-1], bins[1:])])


def test_area_light_penumbra_follows_the_emitter_soft_not_in_steps(tmp_path, render):
    """A slab over x < 0 under the 1 x 1 m emitter: the floor's irradiance across the penumbra
    (binned along x) against the integral over the emitter with visibility. Soft (each sample's
    shadow spread over its own patch) it follows the integral; hard, the 16 samples' shadows add
    up to a staircase (measured: soft 3.0% of the peak off, steps 1.14x the integral's steepest;
    hard 9.8%, 3.1x, the samples on a 4 x 4 grid of the emitter's strata)."""
    cam = "position = [0.0, 0.5, 3.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y = 60.0"
    path, boxes = _slab_scene(tmp_path, [((-1.5, 0.0), (3.0, 3.0))], cam, "pen.toml")
    bins = np.linspace(-1.2, 1.2, 49)
    centres = 0.5 * (bins[1:] + bins[:-1])
    want = _blocked_irradiance(np.stack([centres, np.zeros_like(centres), np.zeros_like(centres)], 1), boxes)
    res = {}
    for soft in (True, False):
        f = render(path, indirect=False, ao=False, soft_area_shadows=soft, width=160, height=120)
        got = _floor_bins(f, bins)
        res[soft] = (np.abs(got - want).max() / want.max(), np.abs(np.diff(got)).max() / np.abs(np.diff(want)).max())
    (err, step), (hard_err, hard_step) = res[True], res[False]
    assert err < 0.05 and step < 1.3, res
    assert hard_err > err and hard_step > step, res  # what the soft shadows are for


def test_a_slab_just_under_the_emitter_casts_no_umbra(tmp_path, render):
    """A slab over x < 0 only 30 cm under the emitter: its penumbra on the floor is ~5.7 m wide
    and no floor point in view is in an umbra (the integral with visibility gives each one at
    least 0.009 W/m^2). Each sample's blocker search spans 3x its patch (a blocker a quarter of
    the way), its kernel out to (D - D_b) / D_b ~ 5.7x where that fits: a search whose every tap
    finds the slab is an umbra only when the kernel is no wider (direct.frag spot_soft; 256-texel
    maps, where the kernel's cap leaves it wider than the search). The floor's irradiance binned
    along x against the integral: every bin gets at least half of it."""
    cam = "position = [0.0, 0.5, 3.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y = 60.0"
    path, boxes = _slab_scene(tmp_path, [((-1.5, 0.0), (3.0, 3.0))], cam, "near.toml", thick=0.02, height=1.7)
    bins = np.linspace(-2.4, 2.4, 49)
    centres = 0.5 * (bins[1:] + bins[:-1])
    want = _blocked_irradiance(np.stack([centres, np.zeros_like(centres), np.zeros_like(centres)], 1), boxes)
    f = render(path, indirect=False, ao=False, shadow_size=256, width=96, height=72)
    got = _floor_bins(f, bins)
    assert want.min() > 0.01 * want.max()
    assert (got > 0.5 * want).all(), (got / want).min()


STRIP = (2.0, 0.2)  # a strip light: 2 m along x, 0.2 m across


def test_strip_light_penumbrae_along_and_across_it(tmp_path, render):
    """A 2 x 0.2 m strip emitter over a thin slab's edge, once across the strip (the slab over
    x < 0: a penumbra 2 m wide on the floor) and once along it (over z < 0: 0.2 m wide): the
    floor's irradiance (binned) against the integral with visibility. The 16 samples' patches are
    the strip's strata, cells of 0.125 x 0.2 m with a sample at each one's centre: measured 0.4%
    of the peak off in the wide penumbra and 4.4% in the narrow one. With the samples drawn inside the
    triangles and each patch a disc of its area centred on its sample (reaching up to 9 cm past
    the strip's long edges), 7.4% and 7.9%."""
    emitter = EMITTER.replace("size = [1.0, 1.0]", f"size = [{STRIP[0]}, {STRIP[1]}]")
    for axis, slab, cam, half in ((0, ((-1.5, 0.0), (3.0, 3.0)), "position = [0.0, 0.5, 3.0]\ntarget = [0.0, 0.0, 0.0]", 1.3),
                                  (2, ((0.0, -1.5), (3.0, 3.0)), "position = [2.5, 0.6, 0.0]\ntarget = [0.0, 0.0, 0.0]", 0.4)):
        path, boxes = _slab_scene(tmp_path, [slab], cam + "\nfov_y = 60.0", f"strip{axis}.toml", emitter, thick=0.01)
        bins = np.linspace(-half, half, 33)
        pts = np.zeros((4 * 32, 3))  # each bin's mean: 4 points across it (the narrow penumbra is 8 bins wide)
        pts[:, axis] = bins[0] + (np.arange(4 * 32) + 0.5) * (bins[1] - bins[0]) / 4
        want = _blocked_irradiance(pts, boxes, n_grid=160, size=STRIP).reshape(32, 4).mean(axis=1)
        f = render(path, indirect=False, ao=False, width=320, height=240)
        p = f.read("gbuf_position")
        e = f.read("e_direct")[..., 0]
        x, y = p[..., axis], p[..., 2 - axis]
        sel = (p[..., 3] > 0) & (np.abs(p[..., 1]) < 1e-3) & (np.abs(y) < 0.2) & (np.abs(x) < half)
        got = np.array([e[sel][(x[sel] >= a) & (x[sel] < b)].mean() for a, b in zip(bins[:-1], bins[1:])])
        err = np.abs(got - want).max() / want.max()
        assert err < (0.02 if axis == 0 else 0.06), (axis, err)


def _contact_scene(tmp_path, box):
    """The floor, the emitter and a box ((x0, z0), (x1, z1), height) standing on the floor."""
    (x0, z0), (x1, z1), h = box
    body = f"""
name = "contact"
[camera]
position = [-1.6, 1.6, 1.2]
target = [-0.9, 0.0, 0.1]
fov_y = 40.0
{FLOOR}
{EMITTER}
[[mesh]]
primitive = "box"
size = [{x1 - x0}, {h}, {z1 - z0}]
translate = [{(x0 + x1) / 2}, {h / 2}, {(z0 + z1) / 2}]
"""
    return write_scene(tmp_path, body, "contact.toml")


def test_area_light_contact_shadow_beside_a_box_stays_dark(tmp_path, render):
    """A 0.4 x 0.6 x 0.4 m box standing on the floor beside the emitter (x in [-0.9, -0.5]): the
    floor along its far face, 0.5 to 8 cm out, is in the umbra but near the corners, where light
    comes round them. Against the integral with visibility: the umbra stays dark and the strip
    follows it. Measured: with each sample's kernel sized by the mean blocker (the box's top, far
    above the floor) the umbra got up to 9.8% of the peak (mean 0.39%), the strip 1.72% off on
    average; hard shadows 0 and 1.15%."""
    x0, x1, z0, z1, h = -0.9, -0.5, -0.2, 0.2, 0.6
    f = render(_contact_scene(tmp_path, ((x0, z0), (x1, z1), h)), indirect=False, ao=False, width=160, height=120)
    p = f.read("gbuf_position")
    e = f.read("e_direct")[..., 0]
    x, z = p[..., 0], p[..., 2]
    sel = (p[..., 3] > 0) & (np.abs(p[..., 1]) < 1e-3) & (x < x0 - 0.005) & (x > x0 - 0.08) & (z > z0 - 0.1) & (z < z1 + 0.15)
    want = _blocked_irradiance(p[sel][:, :3].astype(np.float64), [((x0, 0.0, z0), (x1, h, z1))], n_grid=80)
    peak = square_irradiance(np.zeros((1, 3)))[0]  # under the emitter's centre
    err = (e[sel] - want) / peak
    umbra = want < 0.002 * peak
    assert umbra.sum() > 50 and (~umbra).sum() > 50, (umbra.sum(), (~umbra).sum())
    assert err[umbra].mean() < 0.0025 and err[umbra].max() < 0.05, (err[umbra].mean(), err[umbra].max())
    assert np.abs(err).mean() < 0.015, np.abs(err).mean()


def test_spot_atlas_depth_ranges(tmp_path, render):
    """The depth ranges beside the spot atlas (app/passes/shadow.py DepthRanges), made the frame
    after its maps: per 8 x 8 texels of a tile, the nearest and farthest depth within 5 cells
    each way (the search's reach) inside the tile, as numpy makes them from the atlas; and the
    soft shadows that use them are those without them, to the bit."""
    from app.passes.shadow import RANGE_CELL

    reach = 5  # (SPOT_MAX_TEXELS + SPOT_RANGE_CELL) / SPOT_RANGE_CELL, shaders/include/spot_range.glsl
    f = render(_contact_scene(tmp_path, ((-0.9, -0.2), (-0.5, 0.2), 0.6)), indirect=False, ao=False, area_lights=4,
               shadow_size=256, width=96, height=72)
    without = f.read("e_direct").copy()
    f.render()
    assert np.array_equal(f.read("e_direct"), without)
    atlas = f.read("spot_atlas")[::-1, :, 0]  # (GL's rows: bottom first)
    ranges = f.read("spot_range")[::-1]
    shadow = f.passes["shadow"]
    assert not shadow.ranges.pending
    for i in range(len(f.spot_shadow_keys)):
        x, y, size, _ = shadow.spot.tile_rect(i)
        bx, by, cells, _ = shadow.ranges.block(i)
        tile = np.pad(atlas[y:y + size, x:x + size], (0, cells * RANGE_CELL - size), mode="edge")
        for k, reduce in enumerate((np.min, np.max)):
            r = reduce(tile.reshape(cells, RANGE_CELL, cells, RANGE_CELL), axis=(1, 3))
            idx = np.arange(cells)
            for axis in (0, 1):
                r = reduce([np.take(r, np.clip(idx + d, 0, cells - 1), axis=axis) for d in range(-reach, reach + 1)], axis=0)
            # (the readback's depths differ from the shader's by the 24-bit depth's rounding)
            assert np.allclose(ranges[by:by + cells, bx:bx + cells, k], r, rtol=0, atol=1e-6), (i, k)


def test_depth_ranges_change_no_shadow_of_a_blocker_just_over_the_floor(tmp_path, render):
    """A 1 cm slab 5 cm over the floor (3-4 spot texels: more than the ranges' early returns'
    1.5, within a few of the floor) under the emitter's edge: the floor's shadow with the depth
    ranges (the second frame) is the one without them (the first), to the bit."""
    cam = "position = [2.5, 1.5, 1.5]\ntarget = [0.6, 0.0, 0.0]\nfov_y = 40.0"
    body = f"""
name = "low slab"
[camera]
{cam}
{FLOOR}
{EMITTER}
[[mesh]]
primitive = "box"
size = [1.0, 0.01, 1.0]
translate = [0.4, 0.05, 0.0]
"""
    f = render(write_scene(tmp_path, body, "low.toml"), indirect=False, ao=False, area_lights=4, shadow_size=256,
               width=96, height=72)
    without = f.read("e_direct").copy()
    f.render()
    assert not f.passes["shadow"].ranges.pending
    assert np.array_equal(f.read("e_direct"), without)


def test_area_light_shadows_in_every_hemicube_face(tmp_path, render):
    """A slab straight under the emitter (its hemicube's front face) and one out toward each of
    +-x, +-z about 60 degrees off its normal (the four side faces): the floor's direct irradiance
    against the integral with visibility, from above."""
    cam = "position = [0.0, 9.0, 0.001]\ntarget = [0.0, 0.0, 0.0]\nup = [0.0, 0.0, -1.0]\nfov_y = 50.0"
    slabs = [((0.0, 0.0), (0.6, 0.6)), ((1.7, 0.0), (0.8, 0.8)), ((-1.7, 0.0), (0.8, 0.8)),
             ((0.0, 1.7), (0.8, 0.8)), ((0.0, -1.7), (0.8, 0.8))]
    path, boxes = _slab_scene(tmp_path, slabs, cam, "faces.toml")
    f = render(path, indirect=False, ao=False, width=128, height=128)
    p = f.read("gbuf_position")
    floor = (p[..., 3] > 0) & (np.abs(p[..., 1]) < 1e-3) & (np.abs(p[..., 0]) < 3.8) & (np.abs(p[..., 2]) < 3.8)
    pts = p[floor][::7, :3].astype(np.float64)
    got = f.read("e_direct")[..., 0][floor][::7]
    want = _blocked_irradiance(pts, boxes, n_grid=60)
    peak = want.max()
    for (x, z), _ in slabs[1:]:  # each side slab's shadow, out past it on the floor
        near = np.hypot(pts[:, 0] - 2 * x, pts[:, 2] - 2 * z) < 0.5  # the slab seen from the emitter's centre
        assert near.sum() > 5 and want[near].mean() < 0.6 * _blocked_irradiance(pts[near], []).mean()
        assert np.abs(got[near] - want[near]).mean() < 0.03 * peak, ((x, z), got[near].mean(), want[near].mean())
    assert np.abs(got - want).mean() < 0.01 * peak, np.abs(got - want).mean() / peak


def test_an_area_light_lights_nothing_behind_it(tmp_path, render):
    """A ceiling above the emitter (behind its front side): the samples' cosine lobe gives it no
    light at all, the floor in front gets it."""
    body = _scene(tmp_path).read_text().replace("position = [0.0, 0.6, 5.0]\ntarget = [0.0, 0.3, 0.0]\nfov_y = 50.0",
                                                "position = [0.0, 2.5, 5.0]\ntarget = [0.0, 2.5, 0.0]\nfov_y = 70.0")
    body += "[[mesh]]\nprimitive = \"plane\"\nsize = [8.0, 8.0]\ntranslate = [0.0, 3.0, 0.0]\n"
    f = render(write_scene(tmp_path, body, "ceiling.toml"), indirect=False, ao=False, area_lights=16, width=96, height=72)
    p = f.read("gbuf_position")
    e = f.read("e_direct")[..., 0]
    ceiling = (p[..., 3] > 0) & (np.abs(p[..., 1] - 3.0) < 1e-3)
    floor = (p[..., 3] > 0) & (np.abs(p[..., 1]) < 1e-3)
    assert ceiling.sum() > 500 and floor.sum() > 500
    assert e[ceiling].max() == 0.0 and e[floor].min() > 0.0


def test_an_open_floor_lit_at_grazing_angles_by_an_area_light_does_not_shadow_itself(tmp_path, render):
    """A 0.5 m square emitter 0.4 m over the floor at x = 3, facing -x and 10 degrees down, and
    nothing else: the floor from above, lit 3-12 degrees up, against its samples' unshadowed
    I cos(theta') cos(theta) / r^2 (numpy, from area_light_samples). Each soft-shadow tap compares
    against the receiver's own plane there (direct.frag spot_shadow's gradient along the map's
    axes u and v); the wrong plane shadows the floor with itself."""
    emitter = EMITTER.replace("size = [1.0, 1.0]", "size = [0.5, 0.5]").replace(
        "rotate_deg = [180.0, 0.0, 0.0]", "rotate_deg = [0.0, 0.0, 100.0]").replace(
        f"translate = [0.0, {EMITTER_H}, 0.0]", "translate = [3.0, 0.4, 0.0]")
    body = f'name = "grazing area light"\n{TOP_DOWN_CAMERA}{FLOOR}{emitter}\n'
    scene = write_scene(tmp_path, body, "grazing.toml")
    samples = area_light_samples(load_scene(scene).meshes, 16)
    f = render(scene, indirect=False, ao=False, area_lights=16, width=96, height=72)
    p = f.read("gbuf_position")
    floor = (p[..., 3] > 0) & (np.abs(p[..., 1]) < 1e-3)
    q = p[floor][:, :3].astype(np.float64)
    want = np.zeros(len(q))
    for s in samples:
        d = s.position - q
        r = np.linalg.norm(d, axis=1)
        want += s.intensity[0] * np.maximum(-(d @ s.direction) / r, 0) * np.maximum(d[:, 1] / r, 0) / r**2
    got = f.read("e_direct")[..., 0][floor]
    assert floor.sum() > 3000 and want.min() > 0
    err = np.abs(got / want - 1)
    assert err.max() < 0.01, (err.max(), (err > 0.01).sum())


def test_area_light_rsm_flux_follows_the_cosine_lobe(tmp_path, render):
    """One sample of a small emitter 1 m over the floor (a cosine spot, I = L A): its RSM holds the
    floor's reflected flux, rho x the integral of I cos(theta) cos(theta') / r^2 over the floor."""
    small = EMITTER.replace("size = [1.0, 1.0]", "size = [0.1, 0.1]").replace(
        f"translate = [0.0, {EMITTER_H}, 0.0]", "translate = [0.2, 1.0, -0.1]")
    body = 'name = "small-emitter"\n' + camera_toml([0.0, 4.0, 4.0], [0.0, 0.0, 0.0], 40.0) + FLOOR + small
    f = render(write_scene(tmp_path, body), area_lights=1, ao=False, width=64, height=48, rsm_size=256)
    (sp,) = f.spots
    assert sp.cosine and np.allclose(sp.intensity, LE * 0.01)
    t = f.passes["rsm"].mirror.reshape(-1, 12)
    t = t[(t[:, 3] > 0) & (np.abs(t[:, 9]) < 1e-3)]  # the floor's texels
    g = (np.arange(800) + 0.5) / 800 * 8 - 4
    x, z = np.meshgrid(g, g)
    h = sp.position[1]
    r2 = (x - sp.position[0]) ** 2 + h * h + (z - sp.position[2]) ** 2
    want = 0.6 * sp.intensity[0] * np.sum(h * h / (r2 * r2)) * (8 / 800) ** 2
    assert t[:, 0].sum() == pytest.approx(want, rel=0.02)


def test_samples_carry_the_emitted_power(tmp_path):
    """k samples: equal shares, on the front side, their intensities sum to L x area."""
    sc = load_scene(_scene(tmp_path))
    for k in (1, 7, 64):
        s = area_light_samples(sc.meshes, k)
        assert len(s) == k
        total = sum(x.intensity for x in s)
        assert np.allclose(total, LE * 1.0, rtol=1e-9)
        assert all(np.allclose(x.direction, [0, -1, 0]) and x.cosine and x.shadows for x in s)
        pos = np.array([x.position for x in s])
        assert np.all(np.abs(pos[:, [0, 2]]) <= 0.5) and np.all(pos[:, 1] < EMITTER_H)
    assert area_light_samples(sc.meshes, 0) == []


def test_area_light_patches_are_the_strata(tmp_path):
    """A quad emitter's samples stand for its strata: rectangles of it (SpotLight.patch, half
    extents) that tile it, each sample at its centre: the 1 x 1 m
    square and the McGuire box's 0.47 x 0.38 m ceiling light."""
    cornell = load_scene(DATA / "cornell-original" / "CornellBox-Original.obj").meshes
    for meshes, lo, hi in ((load_scene(_scene(tmp_path)).meshes, (-0.5, -0.5), (0.5, 0.5)),
                           (cornell, (-0.24, -0.22), (0.23, 0.16))):
        area = (hi[0] - lo[0]) * (hi[1] - lo[1])
        for k in (4, 7, 13, 16, 64):
            s = area_light_samples(meshes, k)
            half = np.array([np.abs(x.patch).sum(axis=0)[[0, 2]] for x in s])  # (x, z) half extents
            centre = np.array([x.position[[0, 2]] for x in s])
            assert np.all(np.array([np.abs(x.patch[:, 1]).max() for x in s]) == 0)  # in the emitter's plane
            assert np.all(centre - half >= np.array(lo) - 1e-6) and np.all(centre + half <= np.array(hi) + 1e-6), k
            assert np.sum(4 * half[:, 0] * half[:, 1]) == pytest.approx(area, rel=1e-6), k
            # no two overlap: with their areas summing to the emitter's, they tile it
            for i in range(k):
                gap = np.abs(centre[i] - centre[i + 1:]) - half[i] - half[i + 1:]
                assert np.all(gap.max(axis=1) >= -1e-6), (k, i)


def _emitter(rects, tris=(), seed=None):
    """Emissive Meshes (one per radiance) facing down at EMITTER_H: rectangles (x0, z0, x1,
    z1, L, diagonal), each two triangles split along the diagonal from (x0, z0) (diagonal 0) or
    from (x1, z0) (1), and loose triangles ((x, z) x 3, L). With a seed, the triangles are
    shuffled and each one's corners turned (its front kept)."""
    from app.scene import Mesh

    pos, rad = [], []
    for x0, z0, x1, z1, le, diagonal in rects:
        a, b, c, d = (x0, z0), (x1, z0), (x1, z1), (x0, z1)
        pos += [(a, b, d), (b, c, d)] if diagonal else [(a, c, d), (a, b, c)]  # wound to face down
        rad += [le, le]
    for corners, le in tris:
        pos.append(corners)
        rad.append(le)
    p = np.array([[(x, EMITTER_H, z) for x, z in t] for t in pos], np.float64)
    rad = np.array(rad, np.float64)
    if seed is not None:
        rng = np.random.default_rng(seed)
        order = rng.permutation(len(p))
        turn = rng.integers(0, 3, len(p))
        p = np.array([np.roll(p[t], s, axis=0) for t, s in zip(order, turn)])
        rad = rad[order]
    # one Mesh per radiance, as a loader makes them (a material each)
    meshes = []
    for le in np.unique(rad):
        q = p[rad == le].reshape(-1, 3)
        meshes.append(Mesh("e", q.astype(np.float32), np.tile([0.0, -1.0, 0.0], (len(q), 1)).astype(np.float32),
                           np.arange(len(q), dtype=np.uint32).reshape(-1, 3), np.zeros(3), emission=np.full(3, le)))
    return meshes


# a 3 x 2 grid of 0.5 x 0.4 m quads that share edges, all cut along the same diagonal (so a
# triangle also makes a sheared parallelogram with its neighbour across a quad's side), a
# brighter 0.3 x 0.6 m quad apart, a loose triangle
GRID = [(-0.75 + 0.5 * i, -0.4 + 0.4 * j, -0.25 + 0.5 * i, 0.4 * j, 5.0, 1) for j in range(2) for i in range(3)]
APART = [(1.0, -0.3, 1.3, 0.3, 8.0, 0)]
LOOSE = [(((-1.0, 1.0), (-1.0, 0.6), (-0.5, 1.0)), 5.0)]


def _rect(s):
    """A sample's patch as (x0, z0, x1, z1), its half extents (x, z) and its centre (x, z)."""
    half = np.abs(s.patch).sum(axis=0)[[0, 2]]
    c = s.position[[0, 2]]
    return np.concatenate([c - half, c + half]), half, c


def _triangles(meshes):
    """The meshes' triangles (T, 3, 3), their normals as wound (T, 3, not unit) and radiances (T, 3)."""
    p = np.concatenate([m.positions.astype(np.float64)[m.indices] for m in meshes])
    L = np.concatenate([np.broadcast_to(m.emission, (len(m.indices), 3)) for m in meshes])
    return p, np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), L


def test_quads_pair_by_shared_edge_in_any_order():
    """Triangles pair into panels by their shared edges, not by their order in the file: the
    grid's six quads and the one apart are the panels, none sheared across two quads, and
    shuffled triangles (their corners turned too) give the same panels and the same samples,
    in the same order, bit for bit."""
    from app.lights import parallelogram_panels

    def panels(meshes):
        p, n, L = _triangles(meshes)
        return p, parallelogram_panels(p, n, L, np.ones(len(p), bool))

    rects = GRID + APART
    p, got = panels(_emitter(rects, LOOSE))
    assert len(got) == len(rects)
    want = sorted(r[:4] for r in rects)
    for (t, u, corner, U, V), (x0, z0, x1, z1) in zip(got, want):
        assert np.allclose(corner, [x0, EMITTER_H, z0], atol=1e-6)
        ends = sorted([tuple(corner + U), tuple(corner + V)])
        assert np.allclose(ends, [(x0, EMITTER_H, z1), (x1, EMITTER_H, z0)], atol=1e-6)
        assert np.cross(U, V)[1] < 0  # to the front (down)
        assert {tuple(np.round(x, 6)) for x in np.concatenate([p[t], p[u]])} == \
            {(x, EMITTER_H, z) for x in (x0, x1) for z in (z0, z1)}
    for seed in range(3):
        _, shuffled = panels(_emitter(rects, LOOSE, seed))
        assert [(c.tolist(), U.tolist(), V.tolist()) for _, _, c, U, V in shuffled] == \
            [(c.tolist(), U.tolist(), V.tolist()) for _, _, c, U, V in got]
        for k in (13, 16, 64):  # the grid merges into one panel; the loose triangle is the rest
            _same_samples(area_light_samples(_emitter(rects, LOOSE), k), area_light_samples(_emitter(rects, LOOSE, seed), k))


def _same_samples(a, b, tol=0.0):
    """Two lists of area-light samples are the same, in the same order (to tol, metres and W/sr)."""
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert np.allclose(x.position, y.position, rtol=0, atol=tol), (x.position, y.position)
        assert np.allclose(x.intensity, y.intensity, rtol=0, atol=tol) and np.allclose(x.patch, y.patch, rtol=0, atol=tol)
        assert np.array_equal(x.direction, y.direction) and x.radius == pytest.approx(y.radius, abs=tol)


def _grid_light(quad, cuts_u, cuts_v, seed=None):
    """A quad emitter Mesh (corners A, B, C, D in turn) cut into a grid of quads at the fractions
    cuts_u along A -> B and cuts_v along A -> D (0 and 1 included, corners exact), each cell two
    triangles along a diagonal of its own; with a seed, the triangles shuffled, their corners turned."""
    from app.scene import Mesh

    A, B, C, D = (np.asarray(x, np.float64) for x in quad.positions[np.unique(quad.indices)][:4])
    rng = np.random.default_rng(seed if seed is not None else 0)

    def at(s, t):
        return (1 - t) * ((1 - s) * A + s * B) + t * ((1 - s) * D + s * C)

    tris = []
    for s0, s1 in zip(cuts_u, cuts_u[1:]):
        for t0, t1 in zip(cuts_v, cuts_v[1:]):
            a, b, c, d = at(s0, t0), at(s1, t0), at(s1, t1), at(s0, t1)
            tris += [(a, b, c), (a, c, d)] if rng.integers(2) else [(a, b, d), (b, c, d)]
    p = np.array(tris)
    if seed is not None:
        p = np.array([np.roll(x, r, axis=0) for x, r in zip(p[rng.permutation(len(p))], rng.integers(0, 3, len(p)))])
    q = p.reshape(-1, 3).astype(np.float32)
    return Mesh("light", q, np.tile(quad.normals[0], (len(q), 1)), np.arange(len(q), dtype=np.uint32).reshape(-1, 3),
                quad.albedo, emission=quad.emission)


@pytest.mark.parametrize("k", [13, 16, 64])
def test_a_subdivided_light_samples_as_the_plain_quad(k):
    """The McGuire box's ceiling light cut into a 16 x 16 grid of quads, or an uneven 5 x 3 one
    (each quad under one sample's share: they all went to the rest, square patches in the file's
    order), shuffled or not: the grid merges back into the one rectangle, and its samples are the
    plain quad's (positions, powers, patches)."""
    scene = load_scene(DATA / "cornell-original" / "CornellBox-Original.obj")
    quad = next(m for m in scene.meshes if m.emission is not None)
    # a 4-vertex quad whose corners go around it (the grid's A, B, C, D)
    assert len(quad.positions[np.unique(quad.indices)]) == 4
    plain = area_light_samples([quad], k)
    even = np.linspace(0.0, 1.0, 17)
    for cuts in ((even, even), ([0.0, 0.1, 0.45, 0.5, 0.9, 1.0], [0.0, 0.3, 0.35, 1.0])):
        for seed in (None, 0, 1):
            _same_samples(area_light_samples([_grid_light(quad, *cuts, seed)], k), plain, tol=1e-9)


def test_make_split_light_writes_the_box_with_its_light_cut(tmp_path):
    """docs/make_split_light.py (docs/scenes.md): the McGuire box with its light as a shuffled
    16 x 16 grid samples as the file's quad; poked or triangulated, the light keeps its power."""
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parent.parent / "docs" / "make_split_light.py"
    plain = area_light_samples(load_scene(DATA / "cornell-original" / "CornellBox-Original.obj").meshes, 16)
    for args in (["--grid", "16", "--shuffle", "1"], ["--poked", "4"], ["--delaunay", "30"]):
        out = tmp_path / f"{args[0][2:]}.obj"
        subprocess.run([sys.executable, str(script), str(out), *args], check=True, capture_output=True)
        got = area_light_samples(load_scene(out).meshes, 16)
        if args[0] == "--grid":
            _same_samples(got, plain, tol=1e-9)
        assert np.allclose(sum(x.intensity for x in got), sum(x.intensity for x in plain), rtol=1e-6)


def test_grids_merge_into_rectangles_of_one_radiance():
    """merged_panels: an L of 2 x 2 blocks of quads is two rectangles that tile it, the same for
    any order; quads of two radiances, or folded along their shared edge, stay apart; quads poked
    into four triangles about their centres (pairs across the quads' edges: a diamond lattice
    that rectangles would cut into thin strips) stay diamonds, unless strips=True (what
    docs/split_light_numbers.py measures)."""
    from app.lights import merged_panels

    def panels(meshes, **kw):
        p, n, L = _triangles(meshes)
        n = np.where(n[:, 1:2] > 0, -n, n)  # the front: down
        return merged_panels(p, n, L, np.ones(len(p), bool), **kw)

    ell = [(x, z, x + 0.5, z + 0.5, 5.0, (4 * x + 2 * z) % 2 < 1) for x in np.arange(4) / 2 for z in np.arange(4) / 2
           if x < 1 or z < 1]
    got = panels(_emitter(ell))
    assert len(got) == 2
    area = [np.linalg.norm(np.cross(U, V)) for _, _, U, V in got]
    assert sorted(area) == pytest.approx([1.0, 2.0]) and sorted(len(t) for t, *_ in got) == [8, 16]
    for seed in range(4):
        shuffled = panels(_emitter(ell, seed=seed))
        assert [(c.tolist(), U.tolist(), V.tolist()) for _, c, U, V in shuffled] == \
            [(c.tolist(), U.tolist(), V.tolist()) for _, c, U, V in got]
    assert len(panels(_emitter([(0.0, 0.0, 1.0, 1.0, 5.0, 0), (1.0, 0.0, 2.0, 1.0, 4.0, 0)]))) == 2
    folded = _emitter([(0.0, 0.0, 1.0, 1.0, 5.0, 0), (1.0, 0.0, 2.0, 1.0, 5.0, 0)])
    pos = folded[0].positions.copy()
    pos[pos[:, 0] > 1.5, 1] -= 0.1  # the second quad's far side lowered: a fold along x = 1
    folded[0].positions = pos
    assert len(panels(folded)) == 2
    poked = [(((x + 0.5, z + 0.5), a, b), 5.0) for x in range(6) for z in range(6)
             for a, b in zip([(x, z), (x + 1, z), (x + 1, z + 1), (x, z + 1)], [(x + 1, z), (x + 1, z + 1), (x, z + 1), (x, z)])]
    diamonds = panels(_emitter([], poked))
    assert len(diamonds) == 2 * 6 * 5 and all(len(t) == 2 for t, *_ in diamonds)
    strips = panels(_emitter([], poked), strips=True)
    assert sorted(np.concatenate([t for t, *_ in strips]).tolist()) == sorted(np.concatenate([t for t, *_ in diamonds]).tolist())
    assert len(diamonds) > len(strips) > len(diamonds) ** 0.5  # (more rectangles than the rule allows)


def _quads_in_space(quads, rotation, centre):
    """Triangles p (2 Q, 3, 3), two per quad (its corners (x, y, h) in turn, h off the plane),
    turned by rotation and moved to centre, rounded to float32 as a Mesh's positions; n (2 Q, 3)
    their normals; their radiances L (2 Q, 3) and plain (2 Q,), all ones."""
    q = np.array(quads, np.float64) @ rotation.T + centre
    p = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]]).astype(np.float32).astype(np.float64)
    return p, np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), np.ones((len(p), 3)), np.ones(len(p), bool)


def test_float32_rounded_parallelograms_pair_and_merge_and_others_do_not(tmp_path):
    """Parallelograms whose corners are rounded to float32 (a Mesh's positions) pair and merge:
    the poked 16 x 16 light of docs/make_split_light.py pairs into all of its 2 x 16 x 15
    diamonds (441 with a bound of 1e-6 of the edge alone); two 2 x 3 cm rectangles that share a
    side, 2 m from the origin and turned any way, are two panels that merge into one. A quad
    with a corner moved off its parallelogram, in its plane, stays two triangles: near the origin
    by 5x 1e-6 of its edge, 2 m from it by 2 um (2.1x the float32 bound there, 4 eps32 x 2 m); the
    two rectangles folded along their side, the far one's far side lifted 4 um over its 2 cm
    (2.1x the neighbours' bound), stay two panels. The 2 m cases are fixed lengths, not multiples
    of float32_rounding: a bound 2.2x as loose as it says (ROUNDING_EPS32 9) pairs them."""
    import subprocess
    import sys
    from pathlib import Path

    from scipy.spatial.transform import Rotation

    from app.lights import emitter_triangles, merged_panels, parallelogram_panels

    out = tmp_path / "poked.obj"
    script = Path(__file__).resolve().parent.parent / "docs" / "make_split_light.py"
    subprocess.run([sys.executable, str(script), str(out), "--poked", "16"], check=True, capture_output=True)
    emitters = emitter_triangles(load_scene(out).meshes)
    assert len(parallelogram_panels(*emitters)) == len(merged_panels(*emitters)) == 2 * 16 * 15

    centre = np.array([1.3, 1.98, -0.7])
    bound = 4 * float(np.finfo(np.float32).eps) * 1.98  # the docs' bound 2 m away: 9.4e-7 m
    # a corner 2 um off its parallelogram, a far side lifted 4 um over 2 cm (the neighbours' bound:
    # |da x db| <= the rounding x (|da| + |db|), a lift of 2 x the rounding over one side): 2.1x each
    bent_far, lift = 2e-6, 4e-6
    assert 2 < bent_far / bound < 2.2 and 2 < lift / (2 * bound) < 2.2

    def two(lift=0.0):
        return [[(0, 0, 0), (0.02, 0, 0), (0.02, 0.03, 0), (0, 0.03, 0)],
                [(0.02, 0, 0), (0.04, 0, lift), (0.04, 0.03, lift), (0.02, 0.03, 0)]]

    for seed in range(20):
        rot = Rotation.random(random_state=seed).as_matrix()
        assert len(parallelogram_panels(*_quads_in_space(two(), rot, centre))) == 2, seed
        got = merged_panels(*_quads_in_space(two(), rot, centre))
        assert len(got) == 1, seed
        assert np.linalg.norm(np.cross(got[0][2], got[0][3])) == pytest.approx(0.04 * 0.03, rel=1e-5)
        assert len(merged_panels(*_quads_in_space(two(lift), rot, centre))) == 2, seed
        for c, moved in ((np.zeros(3), 5e-6 * 0.03), (centre, bent_far)):  # 5x 1e-6 of the edge near the origin
            bent = [[(0, 0, 0), (0.02, 0, 0), (0.02 + moved, 0.03, 0), (0, 0.03, 0)]]
            assert parallelogram_panels(*_quads_in_space(bent, rot, c)) == [], (seed, c)


def test_split_light_numbers_prints_the_docs_overhang():
    """docs/split_light_numbers.py overhang prints the overhang docs/scenes.md quotes."""
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    out = subprocess.run([sys.executable, str(root / "docs" / "split_light_numbers.py"), "overhang"], check=True,
                         capture_output=True, text=True).stdout
    assert "K = 16: the rest's square patches reach up to 2.3 cm" in out, out
    assert "K = 64: the rest's square patches reach up to 1.5 cm" in out, out
    doc = " ".join((root / "docs" / "scenes.md").read_text().split())
    assert "up to 2.3 cm on the Delaunay light at K = 16, 1.5 cm at K = 64" in doc


def test_split_light_numbers_without_the_history_says_so(tmp_path):
    """docs/split_light_numbers.py's old samplers come from git show: in a copy without the
    repository's history (a tarball), run from elsewhere, timing exits with a line saying what it
    needs, not a traceback."""
    import os
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    copy = tmp_path / "copy"
    shutil.copytree(root / "app", copy / "app", ignore=shutil.ignore_patterns("__pycache__"))
    (copy / "docs").mkdir()
    for name in ("split_light_numbers.py", "make_split_light.py"):
        shutil.copy(root / "docs" / name, copy / "docs" / name)
    env = dict(os.environ, GIT_CEILING_DIRECTORIES=str(tmp_path))  # no repository above the copy either
    got = subprocess.run([sys.executable, str(copy / "docs" / "split_light_numbers.py"), "timing", "--runs", "1"],
                         capture_output=True, text=True, cwd=tmp_path, env=env)
    assert got.returncode != 0 and "Traceback" not in got.stderr, got.stderr
    assert "app/lights.py at 1fbe566" in got.stderr and "needs the repository's history" in got.stderr, got.stderr


def test_the_rest_is_stratified_along_a_curve_the_same_for_any_order():
    """Triangles that make no panel (a Delaunay triangulation of random points over a 1 m
    square): their samples are the same, bit for bit, however the triangles are listed; each of
    the K = 16 strata of the power CDF is a compact region along a Hilbert curve (measured: the
    widest one's centroids span 0.42 m, a square of its area 0.35 m), where in the file's
    (shuffled) order a stratum spread over the whole square (1.37 m); each sample carries its
    stratum's power, the total exactly, and sits at its centre: no two samples nearer than half
    a stratum's side (measured 0.216 / 0.075 m at K = 16 / 64; at the CDF's midpoints, on the
    strata's edges, 0.118 / 0.023 m, in the file's order 0.021 / 0.026 m)."""
    from scipy.spatial import Delaunay

    from app.lights import curve_order

    rng = np.random.default_rng(3)
    pts = np.concatenate([rng.uniform(-0.5, 0.5, (300, 2)), [(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)]])
    tri = [tuple(map(tuple, pts[s])) for s in Delaunay(pts).simplices]
    loose = [(t if (t[1][0] - t[0][0]) * (t[2][1] - t[0][1]) > (t[1][1] - t[0][1]) * (t[2][0] - t[0][0]) else t[::-1], 5.0)
             for t in tri]  # wound to face down
    for k in (16, 64):
        want = area_light_samples(_emitter([], loose), k)
        for seed in range(3):
            _same_samples(area_light_samples(_emitter([], loose, seed), k), want)
        power = np.array([x.intensity for x in want])
        assert np.allclose(power.sum(axis=0), 5.0, rtol=1e-12, atol=0) and np.allclose(power, 5.0 / k, rtol=1e-12)
        q = np.array([x.position[[0, 2]] for x in want])
        gap = np.linalg.norm(q[:, None] - q[None], axis=2) + np.eye(k)
        assert gap.min() > 0.5 * np.sqrt(1.0 / k), (k, gap.min())
    p, n, _ = _triangles(_emitter([], loose, 0))
    w = np.linalg.norm(n, axis=1)
    centroid = p.mean(axis=1)[:, [0, 2]]

    def widest(order, k=16):  # the widest stratum's centroids' bounding box diagonal
        stratum = np.minimum((np.cumsum(w[order]) - 0.5 * w[order]) / w.sum() * k, k - 1).astype(int)
        return max(np.linalg.norm(np.ptp(centroid[order][stratum == i], axis=0)) for i in range(k))

    assert widest(curve_order(p, n, np.ones(len(p)))) < 0.5 < widest(np.arange(len(p)))


def test_hilbert_keys_step_to_a_neighbouring_cell():
    """hilbert_keys numbers every cell of a 2^b grid once (2D and 3D), each next to the last."""
    from app.lights import hilbert_keys

    for d in (2, 3):
        g = np.stack(np.meshgrid(*[np.arange(8)] * d, indexing="ij"), -1).reshape(-1, d)
        key = hilbert_keys(g, 3)
        assert sorted(key.tolist()) == list(range(len(g)))
        assert np.all(np.abs(np.diff(g[np.argsort(key)], axis=0)).sum(axis=1) == 1)


def test_a_triangle_pairs_into_its_rectangle_first():
    """A triangle that makes a parallelogram with either neighbour (its quad's other half, or
    the next quad's half across its side, a sheared one) pairs into its rectangle, however the
    three are turned in space (the vertices' order alone picks the sheared pair about half the
    time)."""
    from scipy.spatial.transform import Rotation

    from app.lights import parallelogram_panels

    p0 = np.array([[(x, 0.0, z) for x, z in t] for t in
                   (((0, 0), (1, 1), (0, 1)), ((0, 0), (1, 0), (1, 1)), ((1, 0), (2, 1), (1, 1)))], np.float64)
    for seed in range(20):
        p = p0 @ Rotation.random(random_state=seed).as_matrix().T
        n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        got = parallelogram_panels(p, n, np.ones((3, 3)), np.ones(3, bool))
        assert [(t, u) for t, u, *_ in got] == [(0, 1)], seed
        assert abs(np.dot(got[0][3], got[0][4])) < 1e-9


@pytest.mark.parametrize("k", [7, 13])
def test_panels_take_whole_samples_in_cells_near_square(tmp_path, k):
    """K prime: the 1 m square's K cells stay within 2 : 1 (they were 1 x K strips); over two
    quads of unequal power each takes a whole number of the samples, within one of K x its
    share: every sample's patch lies in one quad (none straddles two), the patches tile each
    quad, and each sample carries L x its patch's area."""
    half = np.array([_rect(s)[1] for s in area_light_samples(load_scene(_scene(tmp_path)).meshes, k)])
    assert np.max(half.max(axis=1) / half.min(axis=1)) <= 2.0
    quads = [(-1.0, -0.5, 0.0, 0.5, 5.0, 0), (0.2, -0.3, 0.8, 0.3, 3.0, 1)]  # power 5 and 1.08 W/sr
    power = [le * (x1 - x0) * (z1 - z0) for x0, z0, x1, z1, le, _ in quads]
    s = area_light_samples(_emitter(quads), k)
    assert len(s) == k
    rect = np.array([_rect(x)[0] for x in s])
    area = (rect[:, 2] - rect[:, 0]) * (rect[:, 3] - rect[:, 1])
    inside = np.array([[np.all(r[:2] >= np.array(q[:2]) - 1e-6) and np.all(r[2:] <= np.array(q[2:4]) + 1e-6)
                        for q in quads] for r in rect])
    assert np.all(inside.sum(axis=1) == 1)
    for j, (x0, z0, x1, z1, le, _) in enumerate(quads):
        mine = inside[:, j]
        assert abs(mine.sum() - k * power[j] / sum(power)) < 1.0
        assert area[mine].sum() == pytest.approx((x1 - x0) * (z1 - z0), rel=1e-6)
        assert np.allclose([x.intensity for x in np.array(s)[mine]], le * area[mine][:, None], rtol=1e-6)
    for i in range(k):  # none overlaps another
        gap = np.maximum(rect[i, :2] - rect[i + 1:, 2:], rect[i + 1:, :2] - rect[i, 2:])
        assert np.all(gap.max(axis=1) >= -1e-6), i


def test_a_small_emitter_beside_a_panel_gets_its_own_sample():
    """An emitter under one sample's share of the power beside a quad (a 0.1 m^2 triangle at 1%
    of the power, K = 16): it gets one sample, in it, that carries its power, and the quad the
    other 15 as cells that tile it; the total is the emitters' exactly."""
    quad = (-0.5, -0.5, 0.5, 0.5, 5.0, 0)
    tri = (((1.0, 0.0), (1.0, 0.5), (1.4, 0.0)), 0.5)
    s = area_light_samples(_emitter([quad], [tri]), 16)
    total = sum(x.intensity for x in s)
    assert np.allclose(total, 5.0 * 1.0 + 0.5 * 0.1, rtol=1e-9)
    in_tri = [x for x in s if x.position[0] > 0.9]
    assert len(in_tri) == 1 and np.allclose(in_tri[0].intensity, 0.5 * 0.1, rtol=1e-9)
    x, z = in_tri[0].position[[0, 2]]
    assert x >= 1.0 and z >= 0.0 and (x - 1.0) / 0.4 + z / 0.5 <= 1.0
    rect = np.array([_rect(x)[0] for x in s if x.position[0] < 0.9])
    assert np.sum((rect[:, 2] - rect[:, 0]) * (rect[:, 3] - rect[:, 1])) == pytest.approx(1.0, rel=1e-6)


def test_zero_area_lights_leave_the_emitter_visible_and_dark_around(tmp_path, render):
    f = render(_scene(tmp_path), indirect=False, ao=False, area_lights=0, width=64, height=48)
    p = f.read("gbuf_position")
    on = (p[..., 3] > 0) & (np.abs(p[..., 1] - EMITTER_H) < 1e-3)
    assert np.allclose(f.hdr()[on], LE, rtol=1e-3) and f.read("e_direct")[..., :3].max() == 0.0


def test_mtl_ke_is_an_emitter_and_the_bare_file_brings_no_sun():
    sc = load_scene(DATA / "cornell-original" / "CornellBox-Original.obj")
    lights = [m for m in sc.meshes if m.emission is not None]
    assert len(lights) == 1 and np.allclose(lights[0].emission, [17, 12, 4])
    assert sc.sun is None and sc.sky is None


@pytest.mark.parametrize("flags", [["--area-lights", "-1"], ["--area-lights", "200"]])
def test_bad_area_lights_flag(tmp_path, capsys, flags):
    from app.cli import main

    assert main(["capture", "cornell", "--out", str(tmp_path / "o.png"), *flags]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--area-lights" in err[0] and "0..127" in err[0], err  # (the flag typed, not the field)


def test_negative_emission_is_refused(tmp_path, capsys):
    from app.cli import main

    p = write_scene(tmp_path, """
    name = "x"
    [[mesh]]
    primitive = "plane"
    emission = [1.0, -2.0, 0.0]
    """)
    assert main(["capture", str(p), "--out", str(tmp_path / "o.png"), "--width", "32", "--height", "32"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "emission" in err and not (tmp_path / "o.png").exists()


def test_gltf_emissive_and_its_strength(tmp_path):
    """glTF emissiveFactor x KHR_materials_emissive_strength (which trimesh drops: read from the JSON)."""
    import trimesh
    from trimesh.visual.material import PBRMaterial

    m = trimesh.creation.box()
    m.visual = trimesh.visual.TextureVisuals(material=PBRMaterial(name="lamp", emissiveFactor=[1.0, 0.5, 0.25]))
    m.export(tmp_path / "e.glb")
    mesh, = load_scene(tmp_path / "e.glb").meshes
    assert np.allclose(mesh.emission, [1.0, 0.5, 0.25])

    def strength(doc):
        doc["materials"][0]["extensions"] = {"KHR_materials_emissive_strength": {"emissiveStrength": 8.0}}
        doc["extensionsUsed"] = ["KHR_materials_emissive_strength"]

    edit_glb_json(tmp_path / "e.glb", tmp_path / "s.glb", strength)
    mesh, = load_scene(tmp_path / "s.glb").meshes
    assert np.allclose(mesh.emission, [8.0, 4.0, 2.0])


# A 1 x 1 m emitter at EMITTER_H facing down whose map_Ke is white for u < 0.5 (x < 0) and
# linear 0.25 for u > 0.5: its radiance is LE there and LE / 4 here.
TEX_OBJ = f"""mtllib e.mtl
v -0.5 {EMITTER_H} 0.5
v 0.5 {EMITTER_H} 0.5
v 0.5 {EMITTER_H} -0.5
v -0.5 {EMITTER_H} -0.5
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 -1 0
usemtl lamp
f 1/1/1 3/3/1 2/2/1
f 1/1/1 4/4/1 3/3/1
"""
DIM = 0.25


def _textured_emitter_scene(tmp_path, camera="side", name="t.toml"):
    from PIL import Image

    tex = np.full((64, 64, 3), 255, np.uint8)
    tex[:, 32:] = 137  # sRGB 137 is linear 0.2502
    Image.fromarray(tex).save(tmp_path / "lamp.png")
    (tmp_path / "e.mtl").write_text(f"newmtl lamp\nKd 0 0 0\nKe {LE} {LE} {LE}\nmap_Ke lamp.png\n")
    (tmp_path / "lamp.obj").write_text(TEX_OBJ)
    cam = {"side": "position = [0.0, 0.6, 5.0]\ntarget = [0.0, 0.3, 0.0]",
           "above": "position = [0.0, 6.0, 0.001]\ntarget = [0.0, 0.0, 0.0]\nup = [0.0, 0.0, -1.0]"}[camera]
    return write_scene(tmp_path, f'name = "lamp"\n[camera]\n{cam}\nfov_y = 50.0\n{FLOOR}\n[[mesh]]\nfile = "lamp.obj"\n',
                       name)


def textured_square_irradiance(p: np.ndarray, n_grid: int = 100) -> np.ndarray:
    """square_irradiance for the textured emitter: LE where x < 0, DIM x LE where x > 0."""
    g = (np.arange(n_grid) + 0.5) / n_grid - 0.5
    qx, qz = np.meshgrid(g, g)
    q = np.stack([qx.ravel(), np.full(qx.size, EMITTER_H), qz.ravel()], axis=1)
    L = np.where(q[:, 0] < 0, LE, DIM * LE)
    d = q[None] - p[:, None]
    r2 = np.sum(d * d, axis=2)
    cos = d[..., 1] / np.sqrt(r2)
    return np.sum(L[None] * cos * cos / r2, axis=1) / (n_grid * n_grid)


def test_textured_emitter_is_seen_with_its_texture(tmp_path, render):
    f = render(_textured_emitter_scene(tmp_path), indirect=False, ao=False, width=128, height=96)
    p = f.read("gbuf_position")
    on = (p[..., 3] > 0) & (np.abs(p[..., 1] - EMITTER_H) < 1e-3)
    x = p[..., 0]
    on &= (np.abs(x) < 0.45) & (np.abs(p[..., 2]) < 0.45)  # (the repeating texture wraps at the border)
    bright, dim = on & (x < -0.15), on & (x > 0.15)  # (seen at a grazing angle: filtered across the edge)
    assert bright.sum() > 10 and dim.sum() > 10
    assert np.allclose(f.hdr()[bright], LE, rtol=0.01)
    assert np.allclose(f.hdr()[dim], DIM * LE, rtol=0.01)


def test_textured_emitter_samples_follow_the_texture(tmp_path, render):
    """The samples go where the power is (4/5 of them on the bright half) and carry their strata's
    power: the floor's irradiance against the integral of the textured radiance."""
    scene = load_scene(_textured_emitter_scene(tmp_path, "above"))
    assert scene.meshes[-1].emission_texture is not None
    spots = area_light_samples(scene.meshes, 64)
    bright = np.mean([s.position[0] < 0 for s in spots])
    assert abs(bright - 0.8) < 0.05, bright
    # sum of I = the integral of L dA over the small triangles' mean radiances (measured 0.9998 of
    # the texture's; 0.989 when each sample carried L(x) A_t / (k p_t), exact only in expectation)
    total = sum(float(s.intensity[0]) for s in spots)
    assert total == pytest.approx(LE * (0.5 + 0.5 * DIM), rel=1e-3)
    f = render(scene, indirect=False, ao=False, area_lights=64, shadow_size=256, width=128, height=96)
    p = f.read("gbuf_position")
    floor = (p[..., 3] > 0) & (np.abs(p[..., 1]) < 1e-3)
    assert floor.sum() > 2000
    got = f.read("e_direct")[..., 0][floor][::8]
    want = textured_square_irradiance(p[floor][::8, :3].astype(np.float64))
    err = np.abs(got / want - 1)
    assert np.median(err) < 0.02 and err.max() < 0.08, (np.median(err), err.max())


def test_a_clamped_emission_maps_samples_carry_the_clamped_texture(tmp_path, render):
    """An emission map clamped to its edge (MTL -clamp on; glTF CLAMP_TO_EDGE) over uvs past 1
    (-s 2: u' = 2u): the quarter of the emitter under the image's bright left half is bright, the
    rest its dim right edge, as the GPU's clamped texture shows it; the samples carry that,
    LE (1/4 + 3/4 DIM) for the 1 m^2 emitter, and so does `radiance info`. The samples wrapped
    the uvs: half of it bright, 1.43 x the power drawn."""
    import json

    from app.cli import main

    path = _textured_emitter_scene(tmp_path)
    (tmp_path / "e.mtl").write_text(f"newmtl lamp\nKd 0 0 0\nKe {LE} {LE} {LE}\nmap_Ke -clamp on -s 2 1 1 lamp.png\n")
    scene = load_scene(path)
    lamp = scene.meshes[-1]
    assert lamp.emission_texture is not None and lamp.sampler["repeat"] == (False, False)
    want = LE * (0.25 + 0.75 * DIM)
    total = sum(float(s.intensity[0]) for s in area_light_samples(scene.meshes, 64))
    assert total == pytest.approx(want, rel=0.01), total / want
    assert main(["info", str(path), "--json", str(tmp_path / "i.json")]) == 0
    (row,) = [m for m in json.loads((tmp_path / "i.json").read_text())["meshes"] if m["emission"]]
    assert row["emitted_power_w"] == pytest.approx(math.pi * want, rel=0.01)
    f = render(scene, indirect=False, ao=False, width=128, height=96)  # what the camera sees of it
    p = f.read("gbuf_position")
    on = (p[..., 3] > 0) & (np.abs(p[..., 1] - EMITTER_H) < 1e-3) & (np.abs(p[..., 2]) < 0.45)
    x = p[..., 0]
    bright, dim = on & (x > -0.45) & (x < -0.35), on & (x > -0.15) & (x < 0.45)
    assert bright.sum() > 5 and dim.sum() > 20
    assert np.allclose(f.hdr()[bright], LE, rtol=0.01) and np.allclose(f.hdr()[dim], DIM * LE, rtol=0.01)


def test_a_cut_out_emitter_emits_only_where_it_is_drawn(tmp_path, render):
    """An emitter cut out where its base colour's alpha is under the cutoff (MTL map_d, glTF
    alphaMode MASK) is drawn only where the alpha passes (here its left half): its samples carry
    that half's power, LE x 1/2 m^2, and sit on it, and `radiance info` says so. They carried the
    whole square's, 2 x what is seen, half of them in the hole."""
    import json

    from PIL import Image

    from app.cli import main

    path = _textured_emitter_scene(tmp_path)
    mask = np.full((64, 64), 255, np.uint8)
    mask[:, 32:] = 0
    Image.fromarray(mask).save(tmp_path / "mask.png")
    (tmp_path / "e.mtl").write_text(f"newmtl lamp\nKd 0 0 0\nKe {LE} {LE} {LE}\nmap_d mask.png\n")
    scene = load_scene(path)
    lamp = scene.meshes[-1]
    assert lamp.alpha_cutoff == 0.5 and lamp.emission_texture is None
    spots = area_light_samples(scene.meshes, 16)
    assert sum(float(s.intensity[0]) for s in spots) == pytest.approx(LE * 0.5, rel=0.01)
    assert all(s.position[0] < 0.0 for s in spots), [s.position for s in spots]
    assert main(["info", str(path), "--json", str(tmp_path / "i.json")]) == 0
    (row,) = [m for m in json.loads((tmp_path / "i.json").read_text())["meshes"] if m["emission"]]
    assert row["emitted_power_w"] == pytest.approx(math.pi * LE * 0.5, rel=0.01)
    f = render(scene, indirect=False, ao=False, width=128, height=96)  # what the camera sees of it
    p = f.read("gbuf_position")
    on = (p[..., 3] > 0) & (np.abs(p[..., 1] - EMITTER_H) < 1e-3) & (np.abs(p[..., 2]) < 0.45)
    assert (on & (p[..., 0] < -0.05)).sum() > 20 and not (on & (p[..., 0] > 0.05)).any()


def test_gltf_emissive_texture(tmp_path):
    """glTF emissiveTexture x emissiveFactor; a texture without a factor emits nothing (the
    factor's default is 0), with a warning."""
    import trimesh
    from PIL import Image

    tex = Image.fromarray(np.tile(np.array([255, 128, 0], np.uint8), (4, 4, 1)))
    v = np.array([[-0.5, 1, 0.5], [0.5, 1, 0.5], [0.5, 1, -0.5], [-0.5, 1, -0.5]], float)
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    for name, factor in (("lit", [1.0, 1.0, 1.0]), ("unlit", None)):
        mat = trimesh.visual.material.PBRMaterial(name=name, emissiveFactor=factor, emissiveTexture=tex)
        trimesh.Trimesh(v, np.array([[0, 2, 1], [0, 3, 2]]), visual=trimesh.visual.TextureVisuals(uv=uv, material=mat),
                        process=False).export(tmp_path / f"{name}.glb")
    m = load_scene(tmp_path / "lit.glb").meshes[0]
    assert np.allclose(m.emission, 1.0) and m.emission_texture is not None
    assert np.array_equal(m.emission_texture[0, 0], [255, 128, 0])
    with pytest.warns(UserWarning, match="emissiveFactor"):
        m = load_scene(tmp_path / "unlit.glb").meshes[0]
    assert m.emission is None


def test_spot_atlas_depth_ranges_are_forgotten_when_their_maps_are_rendered_again(tmp_path, render):
    """The depth ranges of slots whose maps were rendered again this frame are reset (0, 1) till
    the next frame (DepthRanges.update): with K = 6 area lights and a shadowed spot (31 maps)
    turned into K = 7 (36 maps, the same 6 x 6 atlas, so nothing is reallocated and every slot is
    rendered anew), the first frame after the change is, to the bit, that of a fresh Frame with
    K = 7 (kept, the ranges of the K = 6 samples' maps made that frame's soft shadows from the
    wrong blockers: measured 10% of the peak off)."""
    import dataclasses

    from app.passes.shadow import atlas_layout

    spot = """
[[spot]]
position = [1.2, 1.5, 1.0]
direction = [-0.5, -1.0, -0.3]
intensity = [4.0, 4.0, 4.0]
cutoff_deg = 40.0
shadows = true
"""
    path = _contact_scene(tmp_path, ((-0.9, -0.2), (-0.5, 0.2), 0.6))
    path.write_text(path.read_text() + spot)
    kw = dict(indirect=False, ao=False, shadow_size=256, width=96, height=72)
    f = render(path, frames=2, area_lights=6, **kw)
    tiles = len(f.spot_shadow_keys)
    assert tiles == 31 and atlas_layout(31, 256, 8192) == atlas_layout(36, 256, 8192)
    assert f.passes["shadow"].ranges.pending.isdisjoint(range(1, 31))  # the K = 6 maps' ranges were made (0: the hard spot)
    f.update(dataclasses.replace(f.settings, area_lights=7))
    f.render()
    assert len(f.spot_shadow_keys) == 36 and f.counters["shadow_rendered"] == 36  # every map again
    fresh = render(path, area_lights=7, **kw)
    e, want = f.read("e_direct"), fresh.read("e_direct")
    assert np.array_equal(e, want), np.abs(e - want).max() / np.abs(want).max()


def test_a_tilted_hemicubes_faces_lie_inside_their_maps(ctx):
    """Each hemicube map's edges run along the frame of lights.hemicube_axes: the corners of the
    square of directions a face owns (direct.frag spot_map) project inside its 92-degree map, for
    a tilted emitter too. With the maps' up +Y, such a face's square was rolled in its map and
    its corners (up to 45 degrees from its edges) lay outside: no shadow there."""
    from app.frame import Frame
    from app.lights import hemicube_axes
    from app.scene import SpotLight, load_scene
    from app.settings import Settings

    f = Frame(ctx, load_scene("cornell"), Settings(width=16, height=16))
    try:
        for normal in ([0.0, -1.0, 0.0], [0.2, -1.0, 0.3], [0.7, 0.1, -0.7]):
            sp = SpotLight(np.zeros(3), np.array(normal) / np.linalg.norm(normal), np.ones(3), 90.0, 90.0, cosine=True)
            axes, mats = f._hemicube(sp, ("probe", tuple(normal)), f.gpu.bounds)
            for a, m in zip(axes, mats):
                others = [b for b in hemicube_axes(normal) if abs(b @ a) < 0.5]
                for u in others:
                    for v in others:
                        if abs(u @ v) < 0.5:
                            clip = m @ np.append(a + u + v, 1.0)
                            assert np.all(np.abs(clip[:2] / clip[3]) < 1.0), (normal, a, clip[:2] / clip[3])
    finally:
        f.release()


@pytest.mark.parametrize("rsm_size", [16, 128])
def test_an_area_light_samples_rsm_holds_its_whole_cosine_lobe(tmp_path, render, rsm_size):
    """A small tilted emitter at the centre of a sphere of albedo rho (every direction of its front
    meets the sphere): its sample's RSM flux is rho x its power, pi I, to 0.3% (measured 0.2% at
    rsm_size 16, 0.003% at 128). Its one 170-degree map gave the lobe's rim past 85 degrees no
    VPLs: 0.62% short at 128, 12% at 16. Now a hemicube, as a wide cone's: 3 tiles, its top face and
    its side faces' upper halves."""
    rho = 0.5
    lamp = f"""[[mesh]]
    primitive = "plane"
    size = [0.05, 0.05]
    rotate_deg = [150.0, 0.0, 20.0]
    albedo = [0.0, 0.0, 0.0]
    emission = [{LE}, {LE}, {LE}]"""
    f = render(in_sphere(tmp_path, rho, lamp), width=16, height=16, rsm_size=rsm_size, vpls=16, area_lights=1)
    (sp,) = f.spots
    rsm = f.passes["rsm"]
    assert sp.cosine and rsm.n_lights == 3
    got = rsm.mirror[:3].reshape(-1, 12)[:, 0:3].sum(axis=0)
    want = rho * math.pi * sp.intensity
    assert np.allclose(got, want, rtol=0.003), got / want


def test_an_area_light_samples_rsm_tiles_hold_only_the_directions_it_lights(tmp_path, render):
    """A sample's RSM hemicube is 3 tiles: its top face and its 4 side faces' upper halves, two to
    a tile. Inside a sphere every texel of them is a surface in front of the emitter that it
    lights (flux > 0). The 5 whole faces were 5 tiles, the side faces' lower halves (40% of the
    texels) behind the emitter, black, yet stored, mirrored and summed: 132 MiB of atlas at
    K = 16 where 80 now do."""
    lamp = """[[mesh]]
    primitive = "plane"
    size = [0.05, 0.05]
    rotate_deg = [150.0, 0.0, 20.0]
    albedo = [0.0, 0.0, 0.0]
    emission = [5.0, 5.0, 5.0]"""
    f = render(in_sphere(tmp_path, 0.5, lamp), width=16, height=16, rsm_size=32, vpls=16, area_lights=1)
    (sp,) = f.spots
    rsm = f.passes["rsm"]
    assert rsm.n_lights == 3
    t = rsm.mirror[:3].reshape(-1, 12)
    assert np.all(t[:, 3] > 0)  # every texel covered
    assert np.all(t[:, 0:3] > 0), np.mean(np.all(t[:, 0:3] > 0, axis=1))  # and lit
    ahead = (t[:, 8:11] - sp.position) @ sp.direction
    assert np.all(ahead > 0.0), ahead.min()


def test_the_pools_budget_counts_an_area_light_samples_maps_as_one_light(tmp_path, render):
    """A change that makes every light map stale (here the geometry's version) is caught up by
    rsm_budget lights a frame, each sample's 3 RSM tiles and 5 shadow maps in one frame: K = 4
    samples at budget 1 take 4 frames, and no frame draws a sample's VPLs from tiles of two of
    its states. The budget counted tiles: 12 frames for the RSMs, 20 for the shadows, a sample
    half old and half new in most of them."""
    f = render(_scene(tmp_path), width=32, height=24, rsm_size=16, shadow_size=256, vpls=16, area_lights=4, rsm_budget=1)
    assert f.rsm_lights.count(f.rsm_lights[-1]) == 3 and len(set(f.spot_shadow_lights)) == 4
    f.gpu.version += 1
    rendered = []
    for _ in range(4):
        f.render()
        rendered.append((f.counters["rsm_rendered"], f.counters["shadow_rendered"]))
        assert_one_state_a_light(f)
    assert rendered == [(3, 5)] * 4 and f.stale_maps == 0, rendered
    f.render()
    assert (f.counters["rsm_rendered"], f.counters["shadow_rendered"]) == (0, 0)


def test_the_lights_re_rendered_are_counted_as_the_budget_counts_them(tmp_path, render):
    """The counters the bench's "RSMs/frame" and the viewer's panel showed were tiles and maps:
    3 and 5 a frame for one area-light sample at --rsm-budget 1, past the budget of lights. Now the
    lights re-rendered are counted beside them (rsm_lights_rendered, shadow_lights_rendered),
    at most the budget, a sample's tiles and maps one light."""
    f = render(_scene(tmp_path), width=32, height=24, rsm_size=16, shadow_size=256, vpls=16, area_lights=4, rsm_budget=1)
    first = dict(f.counters)  # the first frame fills every slot: all 4 samples (plus the scene's other lights)
    n_rsm, n_shadow = len(set(f.rsm_lights)), len(set(f.spot_shadow_lights)) + len(f.shadow_keys)
    assert (first["rsm_lights_rendered"], first["rsm_rendered"]) == (n_rsm, len(f.rsm_lights)), first
    assert (first["shadow_lights_rendered"], first["shadow_rendered"]) == (n_shadow, len(f.spot_shadow_lights) + len(f.shadow_keys))
    f.gpu.version += 1
    counted = []
    for _ in range(5):
        f.render()
        c = f.counters
        counted.append((c["rsm_lights_rendered"], c["rsm_rendered"], c["shadow_lights_rendered"], c["shadow_rendered"]))
    assert counted[:4] == [(1, 3, 1, 5)] * 4 and counted[4] == (0, 0, 0, 0), counted
    f.update(f.settings.with_(indirect=False))
    f.render()
    assert (f.counters["rsm_lights_rendered"], f.counters["rsm_rendered"]) == (0, 0)


def _sun_and_emitter(tmp_path, spots: bool = False):
    """A sun and an emitter (its area-light samples: RSM hemicubes of 3 tiles and shadow
    hemicubes of 5 maps, in pools apart); spots: and 3 spinning spots, 2 with shadows."""
    body = "".join(f"""[[spot]]
position = [{x}, 2.0, 0.0]
direction = [0.3, -1.0, 0.0]
intensity = [3.0, 3.0, 3.0]
cutoff_deg = 40.0
spin_deg_per_s = {spin}
shadows = {shadows}
""" for x, spin, shadows in ((1.5, 90.0, "true"), (-1.5, -60.0, "true"), (0.0, 45.0, "false")) if spots)
    return write_scene(tmp_path, f"""name = "sun and emitter"
[camera]
position = [0.0, 0.6, 5.0]
target = [0.0, 0.3, 0.0]
{FLOOR}
{EMITTER}
[sun]
direction = [0.3, 1.0, 0.2]
irradiance = [1.0, 1.0, 1.0]
{body}""")


def test_the_shadow_pools_budget_goes_to_the_oldest_lights_across_both_atlases(tmp_path, render):
    """One budget of lights for the directional and the spot shadow atlases, oldest first across
    both: with the directional lights' maps stale every frame (here the geometry's version each
    frame; a sky's dome lights under a moving sun alike) they took the budget first, every frame,
    and the area-light samples' shadow maps were never re-rendered (while their RSMs, one pool
    for all lights, were). Now the sun and the 2 samples take turns at budget 1, each light's
    shadow maps in the frame of its RSM."""
    f = render(_sun_and_emitter(tmp_path), width=32, height=24, rsm_size=16, shadow_size=256, vpls=16, area_lights=2, rsm_budget=1)
    assert len(f.dir_lights) == 1 and len(f.shadow_spots) == 2
    shadow, rsm = f.passes["shadow"], f.passes["rsm"]
    n_dir = len(f.dir_lights)
    turns = []
    for _ in range(6):
        f.gpu.version += 1
        f.render()
        plan = f.light_plan()  # (the frame's plan, which the passes rendered by)
        dirs = {f.shadow_lights[i] for i in plan.todo(shadow.dir.pool)}
        spots = {f.spot_shadow_lights[i] for i in plan.todo(shadow.spot.pool)}
        lit = {f.rsm_lights[i] for i in plan.todo(rsm.pool)}
        turns.append((dirs, spots))
        assert lit == dirs | spots, (lit, dirs, spots)  # (every pool numbers a light alike)
    assert turns == [({0}, set()), (set(), {n_dir}), (set(), {n_dir + 1})] * 2, turns


def _turn_sun(f, k: int) -> None:
    from app.scene import DirectionalLight

    a = 0.3 * k
    f.set_sun(DirectionalLight(np.array([0.5 * math.cos(a), 1.0, 0.5 * math.sin(a)]), f.scene.sun.irradiance))


@pytest.mark.parametrize("first", ["shadow", "rsm"])
def test_a_lights_rsm_and_shadow_maps_re_render_in_one_frame(tmp_path, render, first):
    """One plan a frame of the lights whose maps re-render, for the RSM and both shadow atlases
    (app/pool.py LightPlan): with a moving sun, 3 spinning spots, 2 with shadows (their maps
    stale every frame), and 2 area-light samples, after a change of the geometry's version, at
    budget 2 every light's RSM tiles are of the light state its shadow maps are, every frame,
    whichever of the two passes runs first, and the lights that change every frame have theirs
    rendered in one frame. Planned apart, the RSM pool went round the 4 lights changing every
    frame and the shadow pools round 3 (the third spot has no shadow map): lights were lit by
    shadow maps of one state and sent VPLs from RSMs of another, for good."""
    f = render(_sun_and_emitter(tmp_path, spots=True), width=32, height=24, rsm_size=16, shadow_size=256, vpls=16,
               area_lights=2, rsm_budget=2)
    if first == "rsm":
        f.passes.move_to_end("rsm", last=False)  # (it has no inputs: it may run before the G-buffer)
    n = len(set(f.rsm_lights))
    assert n == 6 and len(set(f.shadow_lights + f.spot_shadow_lights)) == 5
    f.gpu.version += 1
    for k in range(1, 13):
        _turn_sun(f, k)
        f.render(time_s=0.1 * k)
        assert f.counters["lights_rendered"] == 2, f.counters
        assert_one_state_a_light(f, k)
        slots = pool_slots(f)
        frames = {light: {kind: {s.frame for s in v} for kind, v in slots[light].items()} for light in range(4)}
        assert all(len(set().union(*v.values())) == 1 for v in frames.values()), (k, frames)
    # caught up, the 4 lights that change every frame take turns, 2 a frame: none's maps over a frame old
    assert f.counters["stale_lights"] == 2, f.counters
    ages = [f.frame_index - 1 - min(set().union(*v.values())) for v in frames.values()]
    assert max(ages) < 2, ages


def test_a_change_of_every_light_is_caught_up_in_lights_over_budget_frames(tmp_path, render):
    """Every light changed at once (the sun, the spots' spin, the geometry's version) at budget 2:
    the 6 lights' maps are caught up in ceil(6 / 2) = 3 frames, 2 lights a frame with their RSMs
    and shadow maps, and the picture then is that of every map rendered (the pool off)."""
    path = _sun_and_emitter(tmp_path, spots=True)
    kw = dict(width=48, height=36, rsm_size=16, shadow_size=256, vpls=32, area_lights=2)
    f = render(path, rsm_budget=2, **kw)
    n = len(set(f.rsm_lights))
    _turn_sun(f, 1)
    f.gpu.version += 1
    counted = []
    while True:
        f.render(time_s=0.5)
        c = f.counters
        counted.append((c["lights_rendered"], c["rsm_lights_rendered"], c["shadow_lights_rendered"]))
        if not f.stale_maps:
            break
        assert len(counted) < 10, counted
    assert len(counted) == -(-n // 2) and all(c[0] == c[1] == 2 for c in counted), counted
    assert sum(c[2] for c in counted) == 5, counted  # the spot without shadows has none to render
    off = render(path, frames=0, rsm_cache=False, **kw)
    _turn_sun(off, 1)
    off.render(time_s=0.5)
    a, b = f.hdr(), off.hdr()
    assert b.max() > 0 and (np.array_equal(a, b) or np.abs(a - b).max() <= 1e-5 * float(b.max())), np.abs(a - b).max()


def test_indirect_light_back_on_renders_the_rsms_that_changed_with_their_shadow_maps(tmp_path, render):
    """With indirect light off the RSMs take no part in the plan, and the spots spin on: their
    shadow maps re-render under the budget, their RSMs not. Turned back on, the RSMs whose light
    changed meanwhile render at once as never-rendered ones (SlotPool.forget_changed), and with
    them their lights' stale shadow maps: no light is drawn from an RSM of one state and a shadow
    map of another; the lights that did not change keep their RSMs."""
    f = render(_sun_and_emitter(tmp_path, spots=True), width=32, height=24, rsm_size=16, shadow_size=256, vpls=16,
               area_lights=2, rsm_budget=1)
    f.update(f.settings.with_(indirect=False))
    for k in range(1, 4):
        f.render(time_s=0.1 * k)
        assert f.counters["lights_rendered"] == 1 and f.stale_maps > 0, f.counters
    f.update(f.settings.with_(indirect=True))
    f.render(time_s=0.3)
    # every map of every light is of this frame's state: the 3 spinning spots' RSMs, and the
    # shadow map of the one (light 2) whose turn under the budget was a frame back; without
    # forgetting, the RSMs waited their turn, one a frame, the shadow maps a state ahead of them
    assert f.stale_maps == 0
    assert_one_state_a_light(f)
    c = f.counters
    assert (c["lights_rendered"], c["rsm_lights_rendered"], c["shadow_lights_rendered"]) == (3, 3, 1), c
