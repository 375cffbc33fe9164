"""Direct light against analytic answers: a sun-lit plane, a uniform sky, a box's shadow, the camera."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.camera import View
from app.scene import load_scene
from conftest import TOP_DOWN_CAMERA, camera_toml, one_mesh_scene, save_failure, sun_dir, write_scene

RHO = 0.6


BOX_UNDER_SPOT = """
    [[mesh]]
    primitive = "box"
    size = [0.6, 0.6, 0.6]
    translate = [0.0, 1.5, 0.0]
    albedo = [0.5, 0.5, 0.5]
    [[spot]]
    position = [0.0, 3.0, 0.0]
    direction = [0.0, -1.0, 0.0]
    intensity = [10.0, 10.0, 10.0]
    cutoff_deg = 50.0
    beam_deg = 45.0
    """  # a 0.6 m box 1.2-1.8 m over the floor, a spot 3 m up shining down


def plane_scene(tmp_path, sun=None, sky=None, extra=""):
    body = f"""
    name = "plane"
    [camera]
    position = [0.0, 6.0, 0.001]
    target = [0.0, 0.0, 0.0]
    up = [0.0, 0.0, -1.0]
    fov_y = 40.0
    [[mesh]]
    primitive = "plane"
    size = [8.0, 8.0]
    albedo = [{RHO}, {RHO}, {RHO}]
    {extra}
    """
    if sun:
        body += f"\n[sun]\ndirection = {sun[0]}\nirradiance = {sun[1]}\n"
        if len(sun) > 2:
            body += f"angular_diameter_deg = {sun[2]}\n"
    if sky:
        body += f"\n[sky]\nradiance = {sky[0]}\ndome_lights = {sky[1]}\n"
    return write_scene(tmp_path, body)


@pytest.mark.parametrize("diameter", [0.0, 0.53, 2.0])
@pytest.mark.parametrize("elevation", [90.0, 60.0, 35.0, 20.0, 12.0, 5.0])
def test_sun_on_plane_is_lambertian(tmp_path, render, elevation, diameter):
    """E cos(theta) within 1% everywhere, also at grazing elevations (no shadow acne: the PCF taps'
    receiver plane bounded at the light's ndl 0.2 shadowed 9% of the plane lit at 5 degrees), and
    from a sun of some size (its soft shadows' taps against one depth shadowed 4-26% of the plane
    lit at 20-5 degrees by up to 2-17%)."""
    e = [3.0, 2.0, 1.0]
    f = render(plane_scene(tmp_path, sun=(sun_dir(elevation, 30.0), e, diameter)), indirect=False, ao=False)
    hdr = f.hdr()
    cover = f.read("gbuf_position")[..., 3] > 0
    assert cover.mean() > 0.9
    want = RHO / math.pi * np.array(e) * math.cos(math.radians(90 - elevation))
    rel = np.abs(hdr[cover] / want - 1)
    if rel.max() > 0.01:
        save_failure(f"sun_plane_{elevation}_{diameter}", hdr=hdr)
    assert rel.max() <= 0.01, f"max relative error {rel.max():.4f}"


@pytest.mark.parametrize("soft, width", [(False, 128), (True, 128), (False, 100)])
def test_uniform_sky_gives_rho_times_L(tmp_path, render, soft, width):
    """(A width of 100: on llvmpipe the dome pass shades a row's points 8 to an invocation, and
    the last one's 4 past the image's edge are clamped to the last column and not stored; the
    soft and hard dome share that pass, so the hard one alone is drawn so.)"""
    L = [0.2, 0.3, 0.4]
    f = render(plane_scene(tmp_path, sky=(L, 64)), indirect=False, ao=False, soft_dome_shadows=soft, width=width,
               height=width * 3 // 4)
    hdr = f.hdr()
    cover = f.read("gbuf_position")[..., 3] > 0
    want = RHO * np.array(L)  # rho/pi * (cos-weighted hemisphere integral pi*L)
    rel = np.abs(hdr[cover] / want - 1)
    assert rel.max() <= 0.02, f"max relative error {rel.max():.4f}"
    # the background shows the sky's radiance
    assert np.allclose(hdr[~cover], L, rtol=1e-5) if (~cover).any() else True


@pytest.mark.parametrize("soft", [False, True])
def test_open_plane_under_a_whole_sky_gets_all_its_lights_above_the_horizon(tmp_path, render, soft):
    """The plane under a uniform sky over the whole sphere (hemisphere = false, 32 dome lights, the
    lowest above the horizon at 1.8, 5.4 and 9.0 degrees): E is the sum of E n.l of the dome lights
    above its horizon within 0.1%, with soft dome shadows too. The soft shadows' PCSS compares
    against the receiver's plane bounded at the light's ndl 0.2, and its blocker search found the
    plane itself for the lights below 11.5 degrees (0.25-1x of each one's light, the plane
    0.98-1x of E, mean 0.989); a depth on the receiver's exact plane is the receiver now
    (include/dir_lights.glsl pcss_visibility)."""
    from app.lights import dome_lights

    text = plane_scene(tmp_path).read_text() + "\n[sky]\nradiance = [1.0, 1.0, 1.0]\ndome_lights = 32\nhemisphere = false\n"
    path = write_scene(tmp_path, text, "sky.toml")
    scene = load_scene(path)
    above = sum(L.irradiance[0] * L.direction[1] for L in dome_lights(scene.sky) if L.direction[1] > 0)
    f = render(scene, width=64, height=48, indirect=False, ao=False, soft_dome_shadows=soft)
    e = f.read("e_direct")[..., 0][f.read("gbuf_position")[..., 3] > 0]
    assert e.max() <= above * 1.001 and e.min() >= above * 0.999, (float(e.mean()) / above, float(e.min()) / above)


# a 1.2 m slab 1 cm thick, 2 cm over an 8 m floor, seen from inside the gap
SLAB_GAP_SCENE = 'name = "slab gap"\n' + camera_toml((-0.3, 0.012, -0.7), (-0.3, 0.0, 1.2), 50.0) + """
[[mesh]]
primitive = "plane"
size = [8.0, 8.0]
albedo = [0.5, 0.5, 0.5]
[[mesh]]
primitive = "box"
size = [1.2, 0.01, 1.2]
translate = [-0.3, 0.025, -0.2]
albedo = [0.5, 0.5, 0.5]
[sky]
radiance = [1.0, 1.0, 1.0]
dome_lights = 32
"""


def test_soft_dome_shadows_keep_the_light_out_of_a_thin_gap(tmp_path, render):
    """A 1.2 m slab 2 cm (~1.8 shadow texels) over a floor under a uniform sky of 32 dome lights:
    the floor under it, 0.3 m or more in from its edges, is nearly dark with soft dome shadows as
    with the one-tap ones (Mitsuba: 0.00064 W/sr/m^2 there, ~0.004 W/m^2 off the 0.5 albedo, of
    the open floor's pi; docs/validation.md "Soft dome-light shadows"). The soft shadows' taps
    compared 1.5 texels before the receiver's plane and the search and kernel passed the slab for
    the higher lights: 0.47 W/m^2 (0.15 of pi), then ~0.017 (include/dir_lights.glsl
    dome_visibility): the kernel's taps, parallel lines from the receiver's plane, passed over the
    slab's band in the map for the lights 3-10 degrees up, where their rays meet its underside.
    Moved to where their rays meet the blockers' layer (pcss_visibility, layer): ~0.0045, and the
    continuous sky's, ray-cast over the same points, 0.0042. Bound at 0.006 (1.5x Mitsuba's): the
    blockers' height measured over the receiver's plane at the receiver's texel instead of at
    their own offsets (`above` without its dot(plane, offsets / n)) lets in 0.0067, and neither
    this test at 0.008 nor the plate's edge (test_dome_lights_shadows_are_soft_over_their_cells)
    told it apart (nor the taps moved half way, or by the heights' ratio's square root: 0.0116 /
    0.0091 here, both within the plate's edge's bound)."""
    scene = write_scene(tmp_path, SLAB_GAP_SCENE)
    means = {}
    for soft in (False, True):
        f = render(scene, width=64, height=48, indirect=False, ao=False, soft_dome_shadows=soft)
        pos = f.read("gbuf_position")
        under = (pos[..., 3] > 0) & (np.abs(pos[..., 1]) < 1e-3)
        under &= (np.abs(pos[..., 0] + 0.3) < 0.3) & (pos[..., 2] > -0.5) & (pos[..., 2] < 0.1)
        assert under.sum() > 100
        means[soft] = float(f.read("e_direct")[..., 0][under].mean())
    assert means[False] < 0.02, means
    assert means[True] < 0.006, means


def test_box_shadow_footprint(tmp_path, render):
    """A 1 m box on the plane, sun from +X at 45 degrees: the shadow reaches x = -0.5 - h."""
    h, a = 1.0, 0.5
    sun = (sun_dir(45.0, 0.0), [4.0, 4.0, 4.0])
    L = [0.05, 0.05, 0.05]
    extra = f"""
    [[mesh]]
    primitive = "box"
    size = [{2 * a}, {h}, {2 * a}]
    translate = [0.0, {h / 2}, 0.0]
    albedo = [0.5, 0.5, 0.5]
    """
    path = plane_scene(tmp_path, sun=sun, sky=(L, 32), extra=extra)
    W, H = 192, 144
    f = render(path, width=W, height=H, indirect=False, ao=False)
    hdr = f.hdr()[..., 0]
    scene = load_scene(path)
    view = View(scene.camera.position, scene.camera.target, scene.camera.up, scene.camera.fov_y, W / H, scene.bounds)
    lit_want = RHO / math.pi * (4.0 * math.sqrt(0.5))
    sky_only_max = RHO * L[0] * 1.001

    def px(x, z):
        u, v = view.project(np.array([[x, 0.0, z]]), W, H)[0]
        return int(v), int(u)

    inside = px(-a - h * 0.5, 0.0)  # half way along the shadow
    outside = px(a + 0.8, 0.0)  # sunny side of the box
    assert hdr[inside] <= sky_only_max, f"in shadow got {hdr[inside]:.4f}, sky alone gives at most {sky_only_max:.4f}"
    assert hdr[inside] > 0.3 * RHO * L[0], "the shadowed floor still sees part of the sky"
    assert hdr[outside] >= lit_want, f"sunny floor {hdr[outside]:.4f} < sun alone {lit_want:.4f}"
    # the far edge of the shadow at x = -a - h along the row z = 0
    row, _ = px(0.0, 0.0)
    level = 0.5 * (hdr[outside] + hdr[inside])
    xs = np.arange(W)
    left, right = px(-a - h - 0.6, 0.0)[1], px(-a - h * 0.3, 0.0)[1]
    seg = hdr[row, left:right]
    crossings = xs[left:right][:-1][(seg[:-1] > level) & (seg[1:] <= level)]
    edge_px = view.project(np.array([[-a - h, 0.0, 0.0]]), W, H)[0][0]
    if len(crossings) != 1 or abs(crossings[0] + 1.0 - edge_px) > 2.0:
        save_failure("box_shadow", hdr=f.hdr())
    assert len(crossings) == 1
    assert abs(crossings[0] + 1.0 - edge_px) <= 2.0, f"edge at {crossings[0] + 1} px, geometry says {edge_px:.1f}"


def level_crossings(seg, level):
    """Where the image row seg crosses level: the pixels k whose value and the next's lie either
    side of it, and the crossings by linear interpolation between pixel centres (u = k + 0.5)."""
    k = np.nonzero((seg[:-1] - level) * (seg[1:] - level) < 0)[0]
    return k, k + 0.5 + (level - seg[k]) / (seg[k + 1] - seg[k])


def slab_toml(x0, y0, t, a):
    """A [[mesh]] entry: a 2a x 2a slab t thick, its underside y0 over the floor, centred at x = x0."""
    return f"""
    [[mesh]]
    primitive = "box"
    size = [{2 * a}, {t}, {2 * a}]
    translate = [{x0}, {y0 + t / 2}, 0.0]
    albedo = [0.5, 0.5, 0.5]
    """


@pytest.mark.parametrize("azimuth", [0.0, 30.0])
def test_sun_shadow_edges_where_the_geometry_puts_them(tmp_path, render, azimuth):
    """A 1 x 1 m slab 1.2 m over the plane, the sun at 30 degrees: along the row through the
    middle of its shadow both edges (the 50% crossings of the 17-sample average) lie within 0.65
    px (2.9 cm, 2.6 shadow texels) of the slab's corners projected along the sun. The normal
    offset moves them toward the sun by shadow_bias x sin(theta) x tan(theta) texels (2.25, 0.55
    px; measured 0.37-0.54 px); the tan(theta)-scaled offset before moved them 3.55 texels
    (0.87 px; measured 0.67-0.81 px)."""
    from app.capture import render_samples

    elevation, y0, t, a, x0 = 30.0, 1.2, 0.05, 0.5, 1.0  # (x0: the shadow beside the slab in the view)
    sun = sun_dir(elevation, azimuth)
    path = plane_scene(tmp_path, sun=(sun, [4.0, 4.0, 4.0]), extra=slab_toml(x0, y0, t, a))
    W, H = 128, 96
    f = render(path, frames=0, width=W, height=H, indirect=False, ao=False)
    hdr = render_samples(f, 17)[..., 0]
    scene = load_scene(path)
    view = View(scene.camera.position, scene.camera.target, scene.camera.up, scene.camera.fov_y, W / H, scene.bounds)
    # the slab's corners projected onto y = 0 along the sun; the shadow's edges along the row
    # through the middle of the shadow, where it crosses the line z = zc
    d = np.array(sun)
    corners = np.array([[x0 + x, y, z] for x in (-a, a) for y in (y0, y0 + t) for z in (-a, a)])
    shadow = corners - corners[:, 1:2] / d[1] * d
    centre = shadow.mean(axis=0)
    u = view.project(shadow, W, H)
    (cu, cv), = view.project(centre[None], W, H)
    row = int(cv)
    lit = RHO / math.pi * 4.0 * math.sin(math.radians(elevation))
    seg = hdr[row]
    found = np.sort(level_crossings(seg, 0.5 * lit)[1])  # of half the lit level
    # the geometric edges on that row: the shadow polygon (convex hull of the projected corners)
    # cut by the image row through its centre, in pixels
    from scipy.spatial import ConvexHull

    hull = u[ConvexHull(u).vertices]
    xs = []
    for p0, p1 in zip(hull, np.roll(hull, -1, axis=0)):
        if (p0[1] - (row + 0.5)) * (p1[1] - (row + 0.5)) < 0:
            xs.append(p0[0] + (row + 0.5 - p0[1]) / (p1[1] - p0[1]) * (p1[0] - p0[0]))
    want = np.sort(xs)
    if len(found) != 2 or np.abs(found - want).max() > 0.65:
        save_failure(f"slab_shadow_{azimuth:.0f}", hdr=render_samples(f, 1))
    assert len(found) == 2, f"{len(found)} crossings on row {row}: {found}"
    assert np.abs(found - want).max() <= 0.65, f"edges at {found} px, geometry says {want}"


def test_marker_lands_on_predicted_pixel(tmp_path, render):
    marker = np.array([1.3, 0.0, -0.7])
    extra = f"""
    [[mesh]]
    primitive = "box"
    size = [0.12, 0.01, 0.12]
    translate = [{marker[0]}, 0.005, {marker[2]}]
    albedo = [1.0, 0.0, 0.0]
    """
    path = write_scene(tmp_path, f"""
    name = "marker"
    [camera]
    position = [2.0, 3.0, 4.0]
    target = [0.0, 0.0, 0.0]
    fov_y = 50.0
    [[mesh]]
    primitive = "plane"
    size = [8.0, 8.0]
    albedo = [0.0, 0.0, 1.0]
    {extra}
    [sun]
    direction = [0.0, 1.0, 0.0]
    irradiance = [1.0, 1.0, 1.0]
    """)
    W, H = 160, 120
    f = render(path, width=W, height=H, indirect=False, ao=False)
    alb = f.read("gbuf_albedo")[..., :3]
    red = (alb[..., 0] > 0.5) & (alb[..., 2] < 0.5)
    ys, xs = np.nonzero(red)
    assert len(xs) > 4
    scene = load_scene(path)
    view = View(scene.camera.position, scene.camera.target, scene.camera.up, scene.camera.fov_y, W / H, scene.bounds)
    u, v = view.project(marker[None], W, H)[0]
    assert abs(xs.mean() + 0.5 - u) < 1.0 and abs(ys.mean() + 0.5 - v) < 1.0, (xs.mean(), ys.mean(), u, v)
    assert v < H / 2 + 30  # top row first: the marker is nearer the top than a flipped image would put it


def test_envmap_sky_integrates_like_uniform(tmp_path, render):
    """A constant envmap gives the same dome irradiance as the uniform sky of that radiance."""
    from app.lights import dome_lights
    from app.images import write_rgbe
    from app.scene import Sky

    env = np.full((64, 128, 3), 0.25, np.float32)
    write_rgbe(tmp_path / "sky.hdr", env)
    errs = []
    for k in (16, 64, 256):
        lights = dome_lights(Sky(None, np.full((64, 128, 3), 0.25, np.float32), 1.0, k, True))
        total = sum(L.irradiance[0] * L.direction[1] for L in lights)
        errs.append(abs(total - math.pi * 0.25) / (math.pi * 0.25))
    assert errs[1] < 0.02 and errs[2] < errs[0], errs  # converges to the cosine integral as K grows
    path = plane_scene(tmp_path)
    text = path.read_text() + '\n[sky]\nenvmap = "sky.hdr"\ndome_lights = 64\n'
    path.write_text(text)
    f = render(path, indirect=False, ao=False)
    cover = f.read("gbuf_position")[..., 3] > 0
    got = f.hdr()[cover]
    assert np.abs(got / (RHO * 0.25) - 1).max() < 0.03


def test_envmap_background_is_the_map_along_each_view_ray(tmp_path, render):
    """The background shows the sky's map along each pixel's view ray (envmap_uv's mapping): a map
    whose texels hold 0.5 + 0.5 x their own direction shows that function of the ray, times the
    [sky] intensity (2 here: the background is scaled as the dome lights are)."""
    from app.images import write_radiance
    from app.scene import envmap_directions

    dirs, _ = envmap_directions(64, 128)
    write_radiance(tmp_path / "dirs.npy", (0.5 + 0.5 * dirs).astype(np.float32))
    path = write_scene(tmp_path, 'name = "background"\n' + camera_toml([0.0, 1.0, 0.0], [1.0, 1.5, -0.6], 60.0) + """
    [[mesh]]
    primitive = "plane"
    size = [1.0, 1.0]
    [sky]
    envmap = "dirs.npy"
    intensity = 2.0
    dome_lights = 8
    """)
    W, H = 96, 72
    f = render(path, width=W, height=H, indirect=False, ao=False)
    empty = f.read("gbuf_position")[..., 3] <= 0
    assert empty.mean() > 0.9
    ray = _view_rays(f, W, H)
    err = np.abs(f.hdr()[empty] / 2.0 - (0.5 + 0.5 * ray[empty]))
    assert err.max() < 0.005, err.max()  # (measured 3e-4: bilinear over 2.8-degree texels)


def _view_rays(f, W: int, H: int) -> np.ndarray:
    """(H, W, 3) unit world directions of the view rays through the pixel centres of Frame f."""
    ys, xs = np.mgrid[0:H, 0:W]
    ndc = np.stack([(xs + 0.5) / W * 2 - 1, 1 - (ys + 0.5) / H * 2], axis=-1)
    ends = [np.concatenate([ndc, np.full((H, W, 1), z), np.ones((H, W, 1))], axis=-1) @ f.view.inv_view_proj.T
            for z in (-1.0, 1.0)]
    ray = ends[1][..., :3] / ends[1][..., 3:] - ends[0][..., :3] / ends[0][..., 3:]
    return ray / np.linalg.norm(ray, axis=-1, keepdims=True)


def _sky_only_scene(envmap: str, target, extra: str = "") -> str:
    """Scene TOML: a camera at (0, 1, 0) looking at `target` (fov 30) at nothing but the envmap
    sky (its one mesh, a 1 m plane 3 m below, out of view), 4 dome lights; `extra` for [sky]."""
    return ('name = "sky-only"\n' + camera_toml([0.0, 1.0, 0.0], target, 30.0)
            + '[[mesh]]\nprimitive = "plane"\nsize = [1.0, 1.0]\ntranslate = [0.0, -3.0, 0.0]\n'
            + f'[sky]\nenvmap = "{envmap}"\ndome_lights = 4\n' + extra)


def test_envmap_background_wraps_across_the_seam(tmp_path, render):
    """The background's map wraps around in u: toward +Z (u = 0 and 1, composite.frag's
    atan(d.x, -d.z)) a pixel between the last column's texel centre and the first's is their
    bilinear mix, as numpy mixes them with the column index taken modulo the width (clamped at
    the edge, the half-texel on each side of the seam showed one column alone). The map varies
    along u only, so its rows' filtering does not enter."""
    from app.images import write_radiance

    h, w = 16, 32
    cols = np.random.default_rng(3).uniform(0.1, 1.0, w)
    cols[0], cols[-1] = 1.0, 0.0  # the seam between the most different values
    write_radiance(tmp_path / "cols.npy", np.repeat(np.tile(cols[None, :, None], (h, 1, 1)), 3, axis=2).astype(np.float32))
    path = write_scene(tmp_path, _sky_only_scene("cols.npy", [0.0, 1.2, 5.0]))
    W, H = 64, 48
    f = render(path, width=W, height=H, indirect=False, ao=False)
    empty = f.read("gbuf_position")[..., 3] <= 0
    assert empty.all()
    ray = _view_rays(f, W, H)
    s = (0.5 + np.arctan2(ray[..., 0], -ray[..., 2]) / (2 * math.pi)) * w - 0.5  # texel-centre coordinate along u
    j = np.floor(s).astype(int)
    want = (1 - (s - j)) * cols[j % w] + (s - j) * cols[(j + 1) % w]
    near = (s > w - 1) | (s < 0)  # between the last texel's centre and the first's (across u = 0 / 1)
    assert near.sum() > 100, near.sum()
    err = np.abs(f.hdr()[..., 0] - want)
    assert err.max() < 1e-3, (err[near].max(), err.max())  # (measured 9e-6; clamped 0.47 beside the seam)


def test_spot_shadow(tmp_path, render):
    """A spot straight above a box: with shadows the floor under the box gets no spot light, and a
    point outside the shadow gets I cos / r^2 as without shadows."""
    path = plane_scene(tmp_path, extra=BOX_UNDER_SPOT)
    W, H = 160, 120
    lit = render(path, width=W, height=H, indirect=False)
    shadowed = render(path, width=W, height=H, indirect=False, spot_shadows=True)
    assert shadowed.counters["shadow_rendered"] == 1
    scene = load_scene(path)
    view = View(scene.camera.position, scene.camera.target, scene.camera.up, scene.camera.fov_y, W / H, scene.bounds)
    e0, e1 = lit.read("e_direct")[..., 0], shadowed.read("e_direct")[..., 0]
    # the box (|x| < 0.3 at 1.2..1.8 m) hides the floor from the camera (6 m up) out to x = 0.43
    # and shadows it from the spot (3 m up) out to x = 0.75: x = 0.6 is seen and in the shadow
    u, v = view.project(np.array([[0.6, 0.0, 0.0]]), W, H)[0]
    assert e0[int(v), int(u)] > 0.5 and e1[int(v), int(u)] < 1e-3 * e0[int(v), int(u)]
    x = 1.2  # outside the shadow, inside the beam
    u, v = view.project(np.array([[x, 0.0, 0.0]]), W, H)[0]
    r2 = x * x + 9.0
    want = 10.0 * (3.0 / math.sqrt(r2)) / r2
    assert abs(e1[int(v), int(u)] / want - 1) < 0.02 and abs(e0[int(v), int(u)] / want - 1) < 0.02


def test_spinning_spot_shadows_respect_the_pool_budget(render):
    f = render("spotlights", width=64, height=36, indirect=False, spot_shadows=True)
    n = len(f.dir_lights) + len(f.spots)
    assert f.counters["shadow_rendered"] == n  # the first frame fills every slot
    for k in range(1, 4):
        f.render(time_s=0.1 * k)  # every spot has turned: all 100 spot maps are stale
        assert f.counters["shadow_rendered"] == f.settings.rsm_budget
    f2 = render("spotlights", width=64, height=36, indirect=False, spot_shadows=True, rsm_cache=False)
    f2.render(time_s=0.1)
    assert f2.counters["shadow_rendered"] == n


def _sun_envmap(h: int, sun_dir, sun: float = 2000.0, sky: float = 0.1):
    from app.scene import envmap_directions

    pix, _ = envmap_directions(h, 2 * h)
    env = np.full((h, 2 * h, 3), sky, np.float32)
    env[pix @ sun_dir > math.cos(math.radians(1.5))] = sun  # a 3-degree sun
    return env


@pytest.mark.parametrize("k", [16, 32, 64])
def test_envmap_dome_lights_point_at_their_cells_light(k):
    """An HDRI with a sun: the brightest dome light points at the sun (within 0.5 degrees; the
    lattice point of its cell is 5-19 degrees off), and planes of any tilt get the map's exact
    irradiance sum L max(n.d, 0) dw within 3% (the lattice points gave up to 80% off)."""
    from app.lights import dome_lights
    from app.scene import Sky, envmap_directions

    e, a = math.radians(35.0), math.radians(70.0)
    sun_dir = np.array([math.cos(e) * math.cos(a), math.sin(e), math.cos(e) * math.sin(a)])
    env = _sun_envmap(256, sun_dir)
    lights = dome_lights(Sky(None, env, 1.0, k, True), k)
    brightest = max(lights, key=lambda L: L.irradiance[0])
    assert math.degrees(math.acos(min(1.0, float(brightest.direction @ sun_dir)))) < 0.5
    pix, dw = envmap_directions(*env.shape[:2])
    above = pix[..., 1] > 0
    for tilt in (0, 30, 60, 85):
        for azn in (0, 90, 180, 270):
            t, b = math.radians(tilt), math.radians(azn)
            n = np.array([math.sin(t) * math.cos(b), math.cos(t), math.sin(t) * math.sin(b)])
            exact = float((env[..., 0] * dw * np.maximum(pix @ n, 0) * above).sum())
            got = sum(L.irradiance[0] * max(float(L.direction @ n), 0.0) for L in lights)
            assert got == pytest.approx(exact, rel=0.03), (k, tilt, azn)


def test_envmap_dome_lights_keep_colour_and_power():
    """A cell's light carries each channel's irradiance along its direction: a red sun and a blue
    sky stay red and blue, and the horizontal irradiance is the map's in every channel."""
    from app.lights import dome_lights
    from app.scene import Sky, envmap_directions

    sun_dir = np.array([0.3, 0.8, 0.52]) / np.linalg.norm([0.3, 0.8, 0.52])
    env = _sun_envmap(128, sun_dir, sun=1.0, sky=1.0)
    pix, dw = envmap_directions(*env.shape[:2])
    in_sun = (pix @ sun_dir > math.cos(math.radians(1.5)))
    env[in_sun] = [3000.0, 100.0, 10.0]
    env[~in_sun] = [0.05, 0.1, 0.3]
    lights = dome_lights(Sky(None, env, 1.0, 32, True), 32)
    above = (pix[..., 1] > 0)[..., None]
    exact = (env * (dw * np.maximum(pix[..., 1], 0))[..., None] * above).sum(axis=(0, 1))
    got = sum(L.irradiance * L.direction[1] for L in lights)
    np.testing.assert_allclose(got, exact, rtol=0.01)
    brightest = max(lights, key=lambda L: L.irradiance[0])
    assert brightest.irradiance[0] > 10 * brightest.irradiance[2]
    faint = min(lights, key=lambda L: L.irradiance[0])
    assert faint.irradiance[2] > 2 * faint.irradiance[0]


@pytest.mark.parametrize("degrees", [90.0, -90.0, 180.0, 37.5, 400.0])
def test_rotate_envmap_turns_the_sky_about_y(degrees):
    """What was seen along +x is seen along R_y(a) (+x) = (cos a, 0, -sin a); the power is kept."""
    from app.scene import envmap_directions, rotate_envmap

    h = 64
    pix, dw = envmap_directions(h, 2 * h)
    env = np.zeros((h, 2 * h, 3), np.float32)
    env[pix @ np.array([1.0, 0.0, 0.0]) > 0.99] = [1.0, 2.0, 3.0]
    turned = rotate_envmap(env, degrees)
    d = (pix * turned[..., :1]).reshape(-1, 3).sum(axis=0)
    t = math.radians(degrees)
    np.testing.assert_allclose(d / np.linalg.norm(d), [math.cos(t), 0.0, -math.sin(t)], atol=2e-3)
    np.testing.assert_allclose((turned * dw[..., None]).sum(axis=(0, 1)), (env * dw[..., None]).sum(axis=(0, 1)), rtol=1e-5)


def test_sky_rotate_deg_in_a_scene_file(tmp_path):
    """[sky] rotate_deg turns the map the scene loads (so the dome lights, the background and the
    Mitsuba reference all see it turned); it is refused where there is no map to turn."""
    from app.images import write_radiance
    from app.lights import dome_lights
    from app.scene import SceneError, envmap_directions, rotate_envmap

    pix, _ = envmap_directions(32, 64)
    env = np.full((32, 64, 3), 0.05, np.float32)
    sun = np.array([1.0, 1.0, 0.0]) / math.sqrt(2.0)
    env[pix @ sun > 0.995] = 500.0
    write_radiance(tmp_path / "sky.npy", env)
    base = plane_scene(tmp_path).read_text()
    path = write_scene(tmp_path, base + '[sky]\nenvmap = "sky.npy"\nrotate_deg = 90.0\ndome_lights = 16\n')
    sky = load_scene(path).sky
    np.testing.assert_array_equal(sky.envmap, rotate_envmap(env, 90.0))
    brightest = max(dome_lights(sky, 16), key=lambda L: L.irradiance[0])
    np.testing.assert_allclose(brightest.direction, [0.0, sun[1], -sun[0]], atol=0.03)
    for sky_toml, words in (('[sky]\nradiance = [0.1, 0.1, 0.1]\nrotate_deg = 10.0\n', "a uniform sky"),
                            ('[sun]\ndirection = [0.3, 1.0, 0.2]\nirradiance = [1.0, 1.0, 1.0]\n'
                             '[sky]\nmodel = "preetham"\nrotate_deg = 10.0\n', "model sky")):
        bad = write_scene(tmp_path, base + sky_toml, "bad.toml")
        with pytest.raises(SceneError, match=f"sky.rotate_deg: .*{words}"):
            load_scene(bad)


# a plate's straight edge (along z, the plate over x < 0) 0.99 m above a floor, seen from below it
EDGE_SCENE = """
name = "edge"
[camera]
position = [0.0, 0.5, 0.0001]
target = [0.0, 0.0, 0.0]
up = [0.0, 0.0, -1.0]
fov_y = {fov}
[[mesh]]
primitive = "plane"
size = [{floor}, {floor}]
albedo = [0.5, 0.5, 0.5]
[[mesh]]
primitive = "box"
size = [{plate_x}, 0.02, {plate_z}]
translate = [-{half_x}, 1.0, 0.0]
albedo = [0.5, 0.5, 0.5]
{light}
"""
SOFT_SCENE = EDGE_SCENE.format(fov=20.0, floor=6.0, plate_x=2.0, plate_z=2.0, half_x=1.0, light="""[sun]
direction = [0.0, 1.0, 0.0]
irradiance = [10.0, 10.0, 10.0]
angular_diameter_deg = {size}""")


def _disc_visibility(t: np.ndarray) -> np.ndarray:
    """The visible share of a disc of radius 1 whose edge-on occluder cuts it at offset t."""
    t = np.clip(t, -1.0, 1.0)
    return 0.5 + (t * np.sqrt(1.0 - t * t) + np.arcsin(t)) / math.pi


@pytest.mark.parametrize("size", [4.0, 2.0])
def test_sun_with_a_size_casts_the_penumbra_of_a_disc(tmp_path, render, size):
    """A plate's straight edge 0.99 m above the floor under a sun of angular diameter `size`: the
    floor's visibility across the edge follows a disc-shaped sun's profile (a circular segment's
    share), width 2 x 0.99 m x tan(size / 2); with no size the edge is hard."""
    scene = write_scene(tmp_path, SOFT_SCENE.format(size=size))
    f = render(scene, width=160, height=120, indirect=False, ao=False, shadow_size=2048)
    pos = f.read("gbuf_position")
    vis = f.read("e_direct")[..., 0] / 10.0
    rows = slice(40, 80)  # the middle of the frame, across the edge (x grows to the right)
    x = pos[rows, :, 0].ravel()
    v = vis[rows].ravel()
    alpha, depth = math.radians(size / 2.0), 0.99
    want = _disc_visibility(np.arctan(x / depth) / alpha)
    err = np.abs(v - want)
    assert err.mean() < 0.03 and err.max() < 0.2, (err.mean(), err.max())  # (16 taps turned per pixel: noise)

    def width(vis_rows):  # 10%-90% of the profile binned along x (2.5 mm bins), interpolated
        bins = np.arange(-0.08, 0.08, 0.0025)
        idx = np.digitize(x, bins)
        centre = (bins[:-1] + bins[1:]) / 2
        prof = np.array([vis_rows[idx == i].mean() if np.any(idx == i) else np.nan for i in range(1, len(bins))])
        ok = np.isfinite(prof)
        return float(np.interp(0.9, prof[ok], centre[ok]) - np.interp(0.1, prof[ok], centre[ok]))

    soft_w = width(v)
    assert soft_w == pytest.approx(2 * 0.687 * depth * math.tan(alpha), rel=0.12)  # t = +-0.687 of the radius
    hard = render(write_scene(tmp_path, SOFT_SCENE.format(size=0.0), "hard.toml"), width=160, height=120,
                  indirect=False, ao=False, shadow_size=2048)
    hard_width = width((hard.read("e_direct")[..., 0] / 10.0)[rows].ravel())
    assert hard_width < 0.5 * soft_w  # (3x3 PCF: ~2.5 texels of 4.2 mm)


# a plate 8 m along the edge (the edge's sky nearly an infinite one's) under 32 dome lights
DOME_EDGE_SCENE = EDGE_SCENE.format(fov=90.0, floor=10.0, plate_x=4.0, plate_z=8.0, half_x=2.0, light="""[sky]
radiance = [1.0, 1.0, 1.0]
dome_lights = 32""")


def _dome_edge_model(x: np.ndarray, depth: float, lights) -> np.ndarray:
    """The floor's irradiance at offsets x from a plate's straight edge (along z, the plate over
    x < 0, `depth` m up) under dome lights each of a disc of sky of its angular diameter: per
    light, the disc's visible share (a circular segment's) at the edge's offset across the light's
    map over the penumbra's radius, distance along the light x tan(angular radius)."""
    e = np.zeros_like(x)
    for L in lights:
        dx, dy = float(L.direction[0]), float(L.direction[1])
        if dy <= 0.0:
            continue
        s = (x + depth * dx / dy) * dy / math.hypot(dx, dy)  # across the map, from the shadow's edge
        radius = depth / dy * math.tan(math.radians(L.angular_diameter_deg / 2.0))
        e += float(L.irradiance[0]) * dy * _disc_visibility(s / radius)
    return e


def _dome_edge_cones(x: np.ndarray, depth: float, lights, plate_x: float = 4.0, plate_z: float = 8.0) -> np.ndarray:
    """The floor's irradiance at offsets x (z = 0) from the edge of DOME_EDGE_SCENE's plate (over
    -plate_x < x < 0, |z| < plate_z / 2, its underside `depth` m up), each dome light's share that of
    its cone (the cell's angular diameter) whose directions miss the plate, ray-cast over 4000
    directions uniform in the cone (seeded). Directions under the horizon count as seen, as an
    open floor sees all of each light. _dome_edge_model's discs are this to first order in the
    cone's angle: their radius the distance along the light x tan(angular radius) at the edge."""
    rng = np.random.default_rng(0)
    e = np.zeros_like(x, dtype=np.float64)
    for L in lights:
        d = np.asarray(L.direction, np.float64)
        if d[1] <= 0.0:
            continue
        c = math.cos(math.radians(L.angular_diameter_deg / 2.0))
        cos_t = 1.0 - rng.random(4000) * (1.0 - c)
        sin_t, phi = np.sqrt(1.0 - cos_t**2), 2.0 * math.pi * rng.random(4000)
        t = np.cross(d, [1.0, 0.0, 0.0] if abs(d[1]) > 0.9 else [0.0, 1.0, 0.0])
        t /= np.linalg.norm(t)
        w = cos_t[:, None] * d + (sin_t * np.cos(phi))[:, None] * t + (sin_t * np.sin(phi))[:, None] * np.cross(d, t)
        up = w[:, 1] > 0.0
        s = depth / np.where(up, w[:, 1], 1.0)  # along each direction to the plate's plane
        hx = x[:, None] + s * w[:, 0]
        hit = up & (hx > -plate_x) & (hx < 0.0) & (np.abs(s * w[:, 2]) < plate_z / 2.0)
        e += float(L.irradiance[0]) * d[1] * (1.0 - hit.mean(axis=1))
    return e


def test_dome_lights_shadows_are_soft_over_their_cells(tmp_path, render):
    """A plate's straight edge 0.99 m above a floor under a uniform sky of 32 dome lights: with
    soft_dome_shadows each light's shadow is soft over the cone of its cell (angular radius
    acos(1 - 1/K), 14.4 degrees), so the floor's irradiance across the edge follows the sum of
    their discs' visible shares, and lies nearer the continuous sky's (the visible share of the
    cosine-weighted sky past an infinite edge, pi L (1 + x / sqrt(x^2 + d^2)) / 2) than the
    one-tap shadows' staircase does. Against the cones ray-cast (_dome_edge_cones) the profile
    across the edge is within 0.0095 of pi with the kernel's taps moved to where their rays meet
    the plate's plane (include/dir_lights.glsl pcss_visibility, layer), 0.011 off before, when the
    taps' parallel lines looked for the plate from the receiver's plane."""
    from app.lights import dome_lights

    scene = write_scene(tmp_path, DOME_EDGE_SCENE)
    depth = 0.99
    lights = dome_lights(load_scene(scene).sky)
    assert lights[0].angular_diameter_deg == pytest.approx(2 * math.degrees(math.acos(1 - 1 / 32)))
    out = {}
    for soft in (False, True):
        # (1024 texels: the kernels, ~19 texels here, stay under their 32-texel bound)
        f = render(scene, width=160, height=120, indirect=False, ao=False, shadow_size=1024, soft_dome_shadows=soft)
        pos = f.read("gbuf_position")
        rows = slice(50, 70)
        x = pos[rows, :, 0].ravel()
        out[soft] = x, f.read("e_direct")[rows, :, 0].ravel()
    def deviation(x, e, model=_dome_edge_model):  # the residual against the model, binned along x (5 cm), less its mean (the shadow bias's)
        r = (e - model(x, depth, lights)) / math.pi
        idx = np.digitize(x, np.linspace(-0.65, 0.65, 27))
        prof = np.array([r[idx == i].mean() for i in range(1, 27)])
        return r.mean(), np.abs(prof - prof.mean()).max()

    (x, e_soft), (x_hard, e_hard) = out[True], out[False]
    bias, dev = deviation(x, e_soft)
    _, hard_dev = deviation(x_hard, e_hard)
    assert 0.0 <= bias < 0.04, bias  # (the lit side reaches past the edge: the normal offset)
    assert hard_dev > 2 * dev, (hard_dev, dev)  # the one-tap shadows' steps are not the discs' penumbrae
    # against the cones themselves (the discs' model is 0.020 off them): 0.0082 (0.0077-0.0087 over
    # other seeds of the cones' directions), 0.0110 with the taps' parallel lines; hard 0.053
    grid = np.linspace(-0.7, 0.7, 141)
    cones = np.interp(x, grid, _dome_edge_cones(grid, depth, lights))
    bias, dev = deviation(x, e_soft, lambda *_: cones)
    assert abs(bias) < 0.012 and dev < 0.0095, (bias, dev)

    def sky(x):
        return math.pi * (1 + x / np.sqrt(x * x + depth * depth)) / 2

    # Both lie above the infinite edge's sky by about as much: the plate is 4 m across, so its
    # shadow lets in the sky below ~16 degrees from -x and ~14 degrees along the edge (ray-cast
    # over the 32 lights: 0.094 W/m^2 above the discs' model on average; the hard mean 0.097,
    # the soft 0.090). The soft shadows' blocker search took the floor itself for a blocker of
    # those lights (its plane bounded at their ndl 0.2), and the soft mean was 0.058. Across the
    # edge (the offsets' means removed) the soft profile is nearer the continuous sky's: 0.036
    # against the hard's 0.062.
    r_soft, r_hard = e_soft - sky(x), e_hard - sky(x_hard)
    assert abs(r_soft.mean() - r_hard.mean()) < 0.015, (float(r_soft.mean()), float(r_hard.mean()))
    assert np.abs(r_soft - r_soft.mean()).mean() < 0.85 * np.abs(r_hard - r_hard.mean()).mean()


@pytest.mark.parametrize("elevation", [35.0, 87.0, 4.0])
def test_sun_is_taken_out_of_an_envmap(elevation):
    """[sky] sun_from_envmap: the brightest pixels become a directional light along the disc
    (within 0.5 degrees) with its irradiance above the sky (2%) and its size (3 degrees); the map
    keeps the sky; their sum lights a horizontal plane as the map did (0.5%). Also a sun near
    the zenith (its pixels span every column) and one near the horizon (half below it)."""
    from app.lights import extract_sun
    from app.scene import envmap_directions

    e, a = math.radians(elevation), math.radians(70.0)
    sun_dir = np.array([math.cos(e) * math.cos(a), math.sin(e), math.cos(e) * math.sin(a)])
    env = _sun_envmap(256, sun_dir, sun=2000.0, sky=0.1)
    sun, rest = extract_sun(env)
    pix, dw = envmap_directions(*env.shape[:2])
    disc = pix @ sun_dir > math.cos(math.radians(1.5))
    assert math.degrees(math.acos(min(1.0, float(sun.direction @ sun_dir)))) < 0.5
    np.testing.assert_allclose(sun.irradiance, (2000.0 - 0.1) * float((dw * disc).sum()) * (sun.direction @ sun_dir),
                               rtol=0.02)
    assert sun.angular_diameter_deg == pytest.approx(3.0, abs=0.3)
    assert rest.max() <= 0.2 and np.all(rest[~disc] == env[~disc])
    up = (pix[..., 1] > 0) * np.maximum(pix[..., 1], 0) * dw
    before = float((env[..., 0] * up).sum())
    after = float((rest[..., 0] * up).sum()) + sun.irradiance[0] * sun.direction[1]
    assert after == pytest.approx(before, rel=0.005)
    overcast = np.full((64, 128, 3), 0.3, np.float32)
    none, same = extract_sun(overcast)  # no sun: the map as it was
    assert none is None and same is overcast


def test_sun_from_envmap_in_a_scene_file(tmp_path):
    from app.images import write_radiance
    from app.scene import SceneError

    e, a = math.radians(40.0), math.radians(10.0)
    sun_dir = np.array([math.cos(e) * math.cos(a), math.sin(e), math.cos(e) * math.sin(a)])
    write_radiance(tmp_path / "sky.npy", _sun_envmap(128, sun_dir, sun=3000.0))
    write_radiance(tmp_path / "flat.npy", np.full((32, 64, 3), 0.2, np.float32))
    base = plane_scene(tmp_path).read_text()
    scene = load_scene(write_scene(tmp_path, base + '[sky]\nenvmap = "sky.npy"\nintensity = 2.0\nsun_from_envmap = true\n'))
    assert scene.sun is not None and scene.sun.angular_diameter_deg > 2.0
    assert float(scene.sun.direction @ sun_dir) > math.cos(math.radians(1.0))
    assert scene.sky.source_envmap is not None and scene.sky.source_envmap.max() > 1000.0 > scene.sky.envmap.max()
    single = load_scene(write_scene(tmp_path, base + '[sky]\nenvmap = "sky.npy"\nsun_from_envmap = true\n', "one.toml"))
    np.testing.assert_allclose(scene.sun.irradiance, 2.0 * single.sun.irradiance)  # x the sky's intensity
    with pytest.warns(UserWarning, match="no sun in the map"):
        flat = load_scene(write_scene(tmp_path, base + '[sky]\nenvmap = "flat.npy"\nsun_from_envmap = true\n', "f.toml"))
    assert flat.sun is None
    for extra, words in (('[sun]\ndirection = [0, 1, 0]\nirradiance = [1, 1, 1]\n[sky]\nenvmap = "sky.npy"\n'
                          'sun_from_envmap = true\n', "has a \\[sun\\]"),
                         ('[sky]\nradiance = [0.1, 0.1, 0.1]\nsun_from_envmap = true\n', "there is none")):
        with pytest.raises(SceneError, match=f"sky.sun_from_envmap: .*{words}"):
            load_scene(write_scene(tmp_path, base + extra, "bad.toml"))


def test_sun_from_envmap_background_keeps_the_maps_sun(tmp_path, render):
    """With `sun_from_envmap` the sun lights the scene as the [sun], but the background is the
    map as the file has it (CompositePass: source_envmap, as the reference renders it): looking at
    the sun, the background is that of the same map without sun_from_envmap, to the bit, its disc
    there at 2000 x the intensity (the map without its sun showed the sky's 0.1 in its place)."""
    from app.images import write_radiance

    e, a = math.radians(40.0), math.radians(-30.0)
    sun_dir = np.array([math.cos(e) * math.cos(a), math.sin(e), math.cos(e) * math.sin(a)])
    write_radiance(tmp_path / "sky.npy", _sun_envmap(256, sun_dir, sun=2000.0, sky=0.1))
    body = _sky_only_scene("sky.npy", (np.array([0.0, 1.0, 0.0]) + 5 * sun_dir).tolist(), "intensity = 2.0\n")
    W, H = 64, 48
    kw = dict(width=W, height=H, indirect=False, ao=False)
    taken = render(write_scene(tmp_path, body + "sun_from_envmap = true\n", "taken.toml"), **kw)
    kept = render(write_scene(tmp_path, body, "kept.toml"), **kw)
    assert taken.scene.sun is not None and kept.scene.sun is None
    assert taken.read("gbuf_position")[..., 3].max() <= 0  # all background
    centre = taken.hdr()[H // 2 - 1:H // 2 + 1, W // 2 - 1:W // 2 + 1]  # the sun's direction, at the image's centre
    assert np.allclose(centre, 4000.0, rtol=1e-3), centre.reshape(-1, 3).mean(axis=0)
    np.testing.assert_array_equal(taken.hdr(), kept.hdr())


def test_light_matrices_for_many_lights_match_one_at_a_time():
    """The batched light matrices (one numpy evaluation for every dome light or spot of a frame)
    are the per-light definitions: an orthographic map looking at the bounds' centre from twice
    its radius, a spot's perspective map with a field of view of 2 cutoff + 2 degrees and its near
    plane at a thousandth of its far one, with look_at's fallback up for maps looking straight up
    or down."""
    from app.camera import directional_light_matrices, look_at, orthographic, perspective, spot_light_matrices
    rng = np.random.default_rng(7)
    lo, hi = np.array([-1.0, 0.0, -2.0]), np.array([3.0, 2.5, 1.0])
    d = rng.normal(size=(40, 3))
    d[:4] = [[0, 1, 0], [0, -1, 0], [1e-3, -1, 0], [0, 0.995, 0.1]]  # straight and nearly vertical
    pos = rng.uniform(-2, 2, size=(40, 3))
    cut = rng.uniform(1, 89, 40)
    mats, width = directional_light_matrices(d, (lo, hi))
    spots = spot_light_matrices(pos, d, cut, (lo, hi))
    centre, r = (lo + hi) / 2, float(np.linalg.norm(hi - lo)) / 2
    for i in range(len(d)):
        u = d[i] / np.linalg.norm(d[i])
        up = [0.0, 1.0, 0.0] if abs(u[1]) < 0.99 else [0.0, 0.0, 1.0]
        ortho = orthographic(-1.01 * r, 1.01 * r, -1.01 * r, 1.01 * r, 0.505 * r, 3.535 * r)
        np.testing.assert_allclose(mats[i], ortho @ look_at(centre + u * 2.02 * r, centre, up), atol=1e-12)
        far = float(np.linalg.norm(centre - pos[i])) + 1.1 * r
        persp = perspective(min(2 * cut[i] + 2, 170), 1.0, far * 1e-3, far)
        np.testing.assert_allclose(spots[i], persp @ look_at(pos[i], pos[i] + d[i], up), atol=1e-12)
    assert width == pytest.approx(2.02 * r)
    assert directional_light_matrices(np.zeros((0, 3)), (lo, hi))[0].shape == (0, 4, 4)
    assert spot_light_matrices(np.zeros((0, 3)), np.zeros((0, 3)), [], (lo, hi)).shape == (0, 4, 4)


def _spot_falloff(theta, cutoff, beam):
    """lights.glsl spot_falloff in angles: 1 inside the beam, 0 outside the cutoff, linear between."""
    return np.clip((cutoff - theta) / (cutoff - beam), 0.0, 1.0)


def test_spot_cone_falls_off_linearly_in_angle(tmp_path, render):
    """A spot straight down over the floor: E = I profile(theta) cos / r^2, the profile 1 inside
    the beam, 0 outside the cutoff and linear in the angle between (Mitsuba's `spot`)."""
    h, i, cutoff, beam = 2.0, 10.0, 35.0, 20.0
    path = plane_scene(tmp_path, extra=f"""
    [[spot]]
    position = [0.3, {h}, -0.2]
    direction = [0.0, -1.0, 0.0]
    intensity = [{i}, {i}, {i}]
    cutoff_deg = {cutoff}
    beam_deg = {beam}
    """)
    f = render(path, indirect=False, ao=False)
    p = f.read("gbuf_position")
    cover = p[..., 3] > 0
    d = p[..., :3].astype(np.float64) - [0.3, h, -0.2]
    r = np.linalg.norm(d, axis=-1)
    theta = np.degrees(np.arccos(np.clip(-d[..., 1] / r, -1, 1)))
    want = i * _spot_falloff(theta, cutoff, beam) * (h / r) / r ** 2
    got = f.read("e_direct")[..., 0]
    ramp = cover & (theta > beam + 1) & (theta < cutoff - 1)
    assert ramp.sum() > 300 and (cover & (theta > cutoff + 1)).sum() > 300
    err = np.abs(got[cover] - want[cover])
    assert err.max() < 0.01 * i / h ** 2, err.max()


def test_surfaces_facing_away_get_no_direct_light(tmp_path, render):
    """A sphere lit by the sun from one side and an unshadowed spot from the other: E = E_sun
    max(0, n.l) + I max(0, n.l_s) / r^2 where the sphere does not shadow itself (n.l_sun over 0.25,
    or the sun behind), never a negative share from a light behind the surface."""
    sun = np.array([1.0, 0.5, 0.3]) / np.linalg.norm([1.0, 0.5, 0.3])
    spot = np.array([-2.0, 0.3, -1.0])
    path = write_scene(tmp_path, 'name = "sphere"\n' + camera_toml([0.0, 0.3, 3.0], [0.0, 0.0, 0.0], 30.0) + f"""
    [[mesh]]
    primitive = "sphere"
    radius = 0.5
    [sun]
    direction = {sun.tolist()}
    irradiance = [2.0, 2.0, 2.0]
    [[spot]]
    position = {spot.tolist()}
    direction = {(-spot / np.linalg.norm(spot)).tolist()}
    intensity = [3.0, 3.0, 3.0]
    cutoff_deg = 40.0
    beam_deg = 30.0
    """)
    f = render(path, indirect=False, ao=False)
    p = f.read("gbuf_position")
    n = f.read("gbuf_normal")[..., :3].astype(np.float64)
    cover = p[..., 3] > 0
    d = spot - p[..., :3]
    r2 = np.sum(d * d, axis=-1)
    ndl_sun, ndl_spot = n @ sun, np.sum(n * d, axis=-1) / np.sqrt(r2)
    want = 2.0 * np.maximum(ndl_sun, 0) + 3.0 * np.maximum(ndl_spot, 0) / r2  # the sphere is inside the beam
    got = f.read("e_direct")[..., 0]
    sel = cover & ((ndl_sun > 0.25) | (ndl_sun < 0))
    assert sel.sum() > 1000 and (cover & (ndl_sun < 0)).sum() > 300 and (cover & (ndl_spot < 0)).sum() > 300
    assert np.abs(got[sel] - want[sel]).max() < 0.05 * 2.0  # (the facets' shadow-map acne: up to 3.5%)
    assert got[cover].min() >= 0.0


def test_a_spheres_normals_point_outward_up_to_its_silhouette(tmp_path, render):
    """The two-sided G-buffer flips a normal only where the face itself is seen from behind: on a
    sphere's silhouette the interpolated normal turns from the camera while the facet still faces
    it, and must stay outward (deciding by the interpolated normal flipped 2 of 2840 pixels inward).
    A plane seen from below still gets its normal flipped toward the camera."""
    path = one_mesh_scene(tmp_path, 'primitive = "sphere"\nradius = 0.5',
                          camera=camera_toml([0.0, 0.3, 3.0], [0.0, 0.0, 0.0], 30.0), name="sphere.toml")
    f = render(path, indirect=False, ao=False)
    p, n = f.read("gbuf_position"), f.read("gbuf_normal")[..., :3]
    cover = p[..., 3] > 0
    outward = np.sum(n[cover] * p[cover, :3], axis=-1) / np.linalg.norm(p[cover, :3], axis=-1)
    assert cover.sum() > 2000 and outward.min() > 0.5, np.sort(outward)[:5]
    below = one_mesh_scene(tmp_path, 'primitive = "plane"\nsize = [2.0, 2.0]',
                           camera=camera_toml([0.3, -2.0, 0.2], [0.0, 0.0, 0.0], 40.0), name="under.toml")
    f = render(below, indirect=False, ao=False)
    p, n = f.read("gbuf_position"), f.read("gbuf_normal")[..., :3]
    cover = p[..., 3] > 0
    assert cover.sum() > 1000 and np.allclose(n[cover], [0.0, -1.0, 0.0], atol=1e-5)


def _mirrored_scene(tmp_path, s: int):
    """A floor, a tilted box, a turned ellipsoid and an emitting quad facing down under a sun and a
    shadowed spot; s = -1: all of it mirrored in x (the meshes by a [[mesh]] scale of -1 in x,
    their turns about y and z negated)."""
    return write_scene(tmp_path, 'name = "mirror"\n' + camera_toml([2.4 * s, 2.2, 2.8], [0.2 * s, 0.3, 0.0], 45.0) + f"""
[[mesh]]
primitive = "plane"
size = [6.0, 6.0]
scale = [{s}, 1, 1]
[[mesh]]
primitive = "box"
size = [0.8, 0.5, 0.3]
scale = [{s}, 1, 1]
rotate_deg = [0, {30 * s}, {10 * s}]
translate = [{0.5 * s}, 0.4, 0.1]
[[mesh]]
primitive = "sphere"
radius = 0.35
scale = [{s}, 0.7, 1.2]
rotate_deg = [0, {40 * s}, 0]
translate = [{-0.6 * s}, 0.3, 0.4]
[[mesh]]
primitive = "plane"
size = [0.5, 0.3]
emission = [6.0, 6.0, 6.0]
scale = [{s}, 1, 1]
rotate_deg = [150, {20 * s}, 0]
translate = [{0.9 * s}, 1.4, -0.6]
[sun]
direction = [{0.5 * s}, 1.0, 0.3]
irradiance = [3.0, 3.0, 3.0]
[[spot]]
position = [{-1.0 * s}, 2.0, 1.0]
direction = [{0.4 * s}, -1.0, -0.3]
intensity = [10.0, 10.0, 10.0]
cutoff_deg = 40.0
shadows = true
""", f"mirror{s}.toml")


def test_a_mirrored_scene_renders_the_mirror_image(tmp_path, render):
    """A [[mesh]] scale with a negative component mirrors the mesh and reverses its winding: a
    scene and its mirror image in x (camera, lights and meshes) give the mirrored G-buffer normals
    (x negated: outward, the inverse transpose's), emission and direct light, pixel for pixel (an
    even width: the pixel centres mirror onto each other), but for a few pixels of the area
    light's soft shadow edges. The two-sided G-buffer decides a face's side from the screen
    derivatives of its position, whatever the winding; a side taken from the winding, or a
    mirror's normals left unturned, would light the mirrored meshes' back faces and turn the
    emitter's front away."""
    a, b = (render(_mirrored_scene(tmp_path, s), width=64, height=48, indirect=False, ao=False) for s in (1, -1))
    na, nb = a.read("gbuf_normal")[..., :3], b.read("gbuf_normal")[:, ::-1, :3] * [-1.0, 1.0, 1.0]
    cover = a.read("gbuf_position")[..., 3] > 0
    assert cover.mean() > 0.5 and np.abs(na - nb).max() < 1e-4
    la, lb = a.read("gbuf_emission")[..., :3], b.read("gbuf_emission")[:, ::-1, :3]
    assert (la > 0).any() and np.array_equal(la, lb)  # the emitter seen from its front in both
    ea, eb = a.read("e_direct")[..., :3], b.read("e_direct")[:, ::-1, :3]
    off = (np.abs(ea - eb) > 1e-3 * ea.max()).any(axis=-1)  # (the area light's soft shadows sample other points)
    assert ea.max() > 1.0 and off.sum() <= 5 and np.abs(ea - eb).mean() < 1e-4 * ea.max(), (off.sum(), np.abs(ea - eb).mean())


def test_spot_shadow_edges_where_the_geometry_puts_them(tmp_path, render):
    """A 1 x 1 m slab 1 m over the floor beside a spot 2.5 m up pointing down: along the image row
    through the middle of the slab's shadow, its far edge (the 50% crossing of the 17-sample
    average, against I cos / r^2 there; the near one is behind the slab as the camera sees it) lies
    within 0.2 px (0.9 cm, a shadow texel) of the slab's top far edge projected from the spot
    (measured 0.12 px beyond it). The floor is square to the map's axis, so the normal offset
    (shadow_bias x sin of the normal's angle to the axis) is nil there and moves no edge; the
    tan(theta)-scaled offset before (theta 46 degrees against the ray) moved it 0.39 px toward the
    spot."""
    from app.capture import render_samples

    h, y0, t, a, x0, i = 2.5, 1.0, 0.05, 0.5, 1.0, 10.0
    extra = slab_toml(x0, y0, t, a) + f"""
    [[spot]]
    position = [0.0, {h}, 0.0]
    direction = [0.0, -1.0, 0.0]
    intensity = [{i}, {i}, {i}]
    cutoff_deg = 60.0
    beam_deg = 55.0
    shadows = true
    """
    path = plane_scene(tmp_path, extra=extra)
    W, H = 128, 96
    f = render(path, frames=0, width=W, height=H, indirect=False, ao=False)
    hdr = render_samples(f, 17)[..., 0]
    scene = load_scene(path)
    view = View(scene.camera.position, scene.camera.target, scene.camera.up, scene.camera.fov_y, W / H, scene.bounds)
    # the slab's top far edge (x = x0 + a, y = y0 + t) projected onto y = 0 from the spot, on z = 0
    edge = np.array([(x0 + a) * h / (h - y0 - t), 0.0, 0.0])
    r = np.linalg.norm(edge - [0.0, h, 0.0])
    half = 0.5 * RHO / math.pi * i * (h / r) / r ** 2
    (u, v), = view.project(edge[None], W, H)
    seg = hdr[int(v)]
    k, crossings = level_crossings(seg, half)  # of half the lit level: the one nearest the edge
    found = crossings[np.argmin(np.abs(k + 1.0 - u))]
    if abs(found - u) > 0.2:
        save_failure("spot_slab_shadow", hdr=render_samples(f, 1))
    assert abs(found - u) <= 0.2, f"edge at u = {found:.2f} px, geometry says {u:.2f}"


@pytest.mark.parametrize("height", [0.4, 1.0])
def test_spot_lit_plane_at_grazing_angles_has_no_acne(tmp_path, render, height):
    """A shadowed spot low over the floor, its axis 10 degrees down: E = I profile cos / r^2 within
    1% wherever the floor is lit at 5 degrees or more (0.4 m up: 5-54 degrees across the view; 1 m:
    9-53), the floor not shadowing itself with the sin-scaled normal offset (at shadow_bias 0.5
    29-40% of it is off by more than 1%)."""
    i, pos = 10.0, np.array([-3.0, height, 0.0])
    axis = np.array([math.cos(math.radians(10.0)), -math.sin(math.radians(10.0)), 0.0])
    path = plane_scene(tmp_path, extra=f"""
    [[spot]]
    position = {pos.tolist()}
    direction = {axis.tolist()}
    intensity = [{i}, {i}, {i}]
    cutoff_deg = 50.0
    beam_deg = 45.0
    shadows = true
    """)
    f = render(path, indirect=False, ao=False)
    p = f.read("gbuf_position")
    d = p[..., :3].astype(np.float64) - pos
    r = np.linalg.norm(d, axis=-1)
    theta = np.degrees(np.arccos(np.clip(d @ axis / r, -1, 1)))
    cos = -d[..., 1] / r
    want = i * _spot_falloff(theta, 50.0, 45.0) * cos / r ** 2
    got = f.read("e_direct")[..., 0]
    sel = (p[..., 3] > 0) & (theta < 44.0) & (cos > math.sin(math.radians(5.0)))
    assert sel.sum() > 3000
    err = np.abs(got[sel] / want[sel] - 1)
    assert err.max() < 0.01, f"{err.max():.4f}, {np.mean(err > 0.01):.3%} of the plane off by 1% or more"


def test_a_coloured_cell_lights_a_plane_facing_it_with_the_maps_irradiance_per_channel():
    """One dome light for the whole upper hemisphere of a map with a red patch and a blue patch
    34 degrees apart: the light points along the luminance's irradiance vector, and a plane
    facing it gets, in every channel, the map's exact irradiance sum L max(n.d, 0) dw (both
    patches are in front of it): E_c = V_c . dir, not |V_c| (the channels' vectors differ)."""
    from app.lights import dome_lights
    from app.scene import Sky, envmap_directions

    env = np.zeros((128, 256, 3), np.float32)
    pix, dw = envmap_directions(*env.shape[:2])
    a, b = np.array(sun_dir(70.0, 0.0)), np.array(sun_dir(50.0, 60.0))
    env[pix @ a > math.cos(math.radians(4.0))] = [5.0, 0.5, 0.0]
    env[pix @ b > math.cos(math.radians(4.0))] = [0.0, 0.5, 20.0]
    (light,) = dome_lights(Sky(None, env, 1.0, 1, True), 1)
    n = light.direction
    exact = (env * (dw * np.maximum(pix @ n, 0.0))[..., None]).sum(axis=(0, 1))
    np.testing.assert_allclose(light.irradiance, exact, rtol=1e-5)
    assert math.degrees(math.acos(a @ b)) > 30 and min(a @ n, b @ n) > 0.5


def test_sun_taken_out_of_an_envmap_leaves_the_sky_behind_it():
    """extract_sun under a sky bright beside the sun (4 around a disc of 500: 0.8% of it): the
    light is the disc's radiance above the sky, sum (L - 4) d dw, while the disc's pixels keep the
    4 of the sky, so sun + map light a plane of any tilt as the map did (1e-4, where counting the sky
    twice was 6e-4 over). The sun must be 100 times the map's median: 50 times is none."""
    from app.lights import extract_sun
    from app.scene import envmap_directions

    s = np.array(sun_dir(40.0, 70.0))
    env = np.full((256, 512, 3), 4.0, np.float32)
    pix, dw = envmap_directions(*env.shape[:2])
    disc = pix @ s > math.cos(math.radians(1.5))
    env[disc] = 500.0
    sun, rest = extract_sun(env)
    v = (496.0 * dw * disc)[..., None] * pix
    v = v.sum(axis=(0, 1))
    np.testing.assert_allclose(sun.irradiance, np.linalg.norm(v), rtol=1e-4)
    assert np.all(rest[disc] == 4.0) and np.all(rest[~disc] == env[~disc])
    for n in (np.array([0.0, 1.0, 0.0]), s, np.array(sun_dir(20.0, 200.0))):
        before = (env[..., 0] * dw * np.maximum(pix @ n, 0.0) * (pix[..., 1] > 0)).sum()
        after = (rest[..., 0] * dw * np.maximum(pix @ n, 0.0) * (pix[..., 1] > 0)).sum()
        assert after + sun.irradiance[0] * max(float(sun.direction @ n), 0.0) == pytest.approx(before, rel=1e-4)
    env[disc] = 4.0 * 50.0
    assert extract_sun(env)[0] is None
    env[disc] = 4.0 * 101.0
    assert extract_sun(env)[0] is not None


@pytest.mark.parametrize("k", [16, 64])
def test_a_sphere_of_dome_lights_lights_a_plane_from_below_as_from_above(k):
    """`hemisphere = false`: the K cells of 4 pi / K each cover the whole sphere, so a uniform sky
    of radiance L gives a plane facing up and one facing down each pi L (the midpoint rule in y is
    exact for these cosine sums when no band straddles the horizon: K even) and the lights' irradiances sum to 4 pi L."""
    from app.lights import dome_lights
    from app.scene import Sky

    radiance = np.array([0.2, 0.3, 0.4])
    lights = dome_lights(Sky(radiance, None, 1.0, k, False), k)
    assert len(lights) == k
    np.testing.assert_allclose(sum(L.irradiance for L in lights), 4 * math.pi * radiance, rtol=1e-12)
    for n in (np.array([0.0, 1.0, 0.0]), np.array([0.0, -1.0, 0.0])):
        e = sum(L.irradiance * max(float(L.direction @ n), 0.0) for L in lights)
        np.testing.assert_allclose(e, math.pi * radiance, rtol=1e-9)


def test_a_spot_wider_than_one_map_shadows_its_rim(tmp_path, render):
    # A spot 89.5 degrees wide (cutoff) pointing down, and a wall 4 m to the side that its rim
    # lights (85-89 degrees off its axis) behind a small plate: one perspective map is at most 170
    # degrees wide, so the rim from 85 degrees out had no shadow and the wall was lit through the
    # plate; such a spot's shadow is a hemicube of maps now, as an area light's sample's.
    body = """
name = "wide spot"
[camera]
position = [1.0, -0.2, 2.5]
target = [4.0, -0.2, 0.0]
fov_y = 30.0
[[mesh]]
primitive = "plane"
size = [2.0, 2.0]
rotate_deg = [0.0, 0.0, 90.0]
translate = [4.0, 0.0, 0.0]
albedo = [0.6, 0.6, 0.6]
[[mesh]]
primitive = "box"
size = [0.01, 0.1, 0.6]
translate = [2.0, -0.1, 0.0]
[[spot]]
position = [0.0, 0.0, 0.0]
direction = [0.0, -1.0, 0.0]
intensity = [10.0, 10.0, 10.0]
cutoff_deg = 89.5
beam_deg = 89.0
shadows = true
"""
    f = render(write_scene(tmp_path, body), indirect=False, ao=False, width=96, height=72)
    p = f.read("gbuf_position")[..., :3]
    e = f.read("e_direct")[..., 0]
    wall = (f.read("gbuf_position")[..., 3] > 0) & (np.abs(p[..., 0] - 4.0) < 1e-3)
    y, z = p[..., 1], p[..., 2]
    # the plate (x = 2, y -0.15..-0.05, z -0.3..0.3) hides y -0.3..-0.1, |z| < 0.6 on the wall
    hidden = wall & (y > -0.27) & (y < -0.13) & (np.abs(z) < 0.5)
    lit = wall & (y < -0.35) & (y > -0.9)  # 77-85 degrees off the axis, inside the beam, in no shadow
    r2 = 16.0 + y * y + z * z
    want = 10.0 * 4.0 / np.sqrt(r2) / r2
    assert hidden.sum() > 30 and lit.sum() > 100
    assert e[hidden].max() < 1e-3 * want[hidden].min(), e[hidden].max()
    np.testing.assert_allclose(e[lit], want[lit], rtol=0.01)


def test_a_soft_suns_blocker_search_reaches_a_plate_at_the_top_of_the_scene(tmp_path, render):
    """The plate's edge 4.99 m over a 2 m floor: the blocker search, as wide as the penumbra of a
    blocker at the sun map's near plane (half the bounding sphere's radius outside it, app/camera.py
    directional_light_matrices), finds the plate from all of its penumbra (0.35 m wide under a 4
    degree sun; 512 texels, the kernel within its 24-texel cap): the profile binned along x
    follows the disc's (measured 0.7% off; with a search half as wide, 8.7%)."""
    body = EDGE_SCENE.format(fov=60.0, floor=2.0, plate_x=2.0, plate_z=2.0, half_x=1.0, light="""[sun]
direction = [0.0, 1.0, 0.0]
irradiance = [10.0, 10.0, 10.0]
angular_diameter_deg = 4.0""").replace("translate = [-1.0, 1.0, 0.0]", "translate = [-1.0, 5.0, 0.0]")
    f = render(write_scene(tmp_path, body), width=160, height=120, indirect=False, ao=False, shadow_size=512)
    x = f.read("gbuf_position")[40:80, :, 0].ravel()
    v = (f.read("e_direct")[..., 0] / 10.0)[40:80].ravel()
    bins = np.linspace(-0.25, 0.25, 41)
    idx = np.digitize(x, bins)
    centre = (bins[:-1] + bins[1:]) / 2
    prof = np.array([v[idx == i].mean() for i in range(1, len(bins))])
    err = np.abs(prof - _disc_visibility(np.arctan(centre / 4.99) / math.radians(2.0)))
    assert err.max() < 0.04, err.max()


def test_gbuffer_normals_are_unit_on_a_smooth_sphere(tmp_path, render):
    """gbuf_normal holds unit normals (include/common.glsl) where a smooth mesh's vertex normals
    are interpolated across its triangles too (shorter than 1 between the vertices): the
    discontinuity edges (include/edges.glsl) and pixel_list.comp read them as they are."""
    body = f'name = "sphere"\n{TOP_DOWN_CAMERA}[[mesh]]\nprimitive = "sphere"\nradius = 1.5\n'
    f = render(write_scene(tmp_path, body), width=64, height=48, indirect=False, ao=False)
    cover = f.read("gbuf_position")[..., 3] > 0
    length = np.linalg.norm(f.read("gbuf_normal")[..., :3][cover], axis=-1)
    assert cover.sum() > 500 and np.abs(length - 1).max() < 1e-4, np.abs(length - 1).max()
