"""Tangent-space normal maps (glTF normalTexture, MTL norm / map_Bump): a floor whose map tilts
every normal by the same angle is lit like a tilted plane (against E cos to the tilted normal),
the tangent frame follows the uvs (u, v, mirrored v), the glTF scale and the MTL -bm option
apply, the RSM's flux and normals follow the map, and height maps are refused with a warning."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh
from PIL import Image

from app.maps import tangent_frames
from app.scene import load_scene
from conftest import TOP_DOWN_CAMERA, edit_glb_json, quad_glb, sun_dir, write_scene

E_SUN = 2.0
RHO = 0.5


def _texel(m) -> tuple[np.ndarray, np.ndarray]:
    """A tangent-space normal as an 8-bit texel, and the unit normal that texel decodes to."""
    m = np.asarray(m, np.float64) / np.linalg.norm(m)
    rgb = np.clip(np.round((m * 0.5 + 0.5) * 255), 0, 255).astype(np.uint8)
    dec = rgb / 255.0 * 2 - 1
    return rgb, dec


def _floor_glb(path, texel_rgb, v_sign: float = 1.0, size: float = 8.0):
    """An 8 x 8 m floor at y = 0 facing +Y: u runs along +x, v along -z (v_sign -1: along +z,
    a mirrored layout), with a constant normal map."""
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    if v_sign < 0:
        uv[:, 1] = 1 - uv[:, 1]
    img = Image.fromarray(np.tile(np.asarray(texel_rgb, np.uint8), (8, 8, 1)))
    mat = trimesh.visual.material.PBRMaterial(name="floor", baseColorFactor=[RHO, RHO, RHO, 1.0], normalTexture=img)
    return quad_glb(path, size / 2, mat, uv=uv)


def _scene(tmp_path, mesh_file, sun, name="s.toml"):
    return write_scene(tmp_path, f"""
name = "normal map"
{TOP_DOWN_CAMERA}
[[mesh]]
file = "{mesh_file.name}"
[sun]
direction = {list(sun)}
irradiance = [{E_SUN}, {E_SUN}, {E_SUN}]
""", name)


def _direct(render, scene):
    f = render(scene, width=64, height=48, indirect=False, ao=False)
    e = f.read("e_direct")[..., 0]
    cover = f.read("gbuf_position")[..., 3] > 0
    return e[cover], f


def _expected(n, sun) -> float:
    s = np.asarray(sun, np.float64) / np.linalg.norm(sun)
    n = np.asarray(n, np.float64) / np.linalg.norm(n)
    return E_SUN * max(float(n @ s), 0.0)


def test_tangent_frames_follow_the_uvs():
    p = np.array([[0, 0, 0], [1, 0, 0], [1, 0, -1], [0, 0, -1]], np.float32)
    n = np.tile([0, 1, 0], (4, 1)).astype(np.float32)
    uv = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], np.float32)
    f = np.array([[0, 1, 2], [0, 2, 3]], np.uint32)
    t = tangent_frames(p, n, uv, f)
    assert np.allclose(t, [[1, 0, 0, 1]] * 4, atol=1e-6)  # u along +x; cross(n, t) = -z: v runs along -z
    assert np.allclose(tangent_frames(p, n, uv * [1, -1], f), [[1, 0, 0, -1]] * 4, atol=1e-6)  # mirrored
    assert np.allclose(tangent_frames(p, n, uv[:, ::-1].copy(), f)[:, :3], [[0, 0, -1]] * 4, atol=1e-6)
    # a curved surface: tangents stay unit and perpendicular to the normals
    sphere = trimesh.creation.uv_sphere(radius=1.0, count=[16, 16])
    uvs = np.stack([np.arctan2(sphere.vertices[:, 0], sphere.vertices[:, 2]) / (2 * np.pi),
                    sphere.vertices[:, 1]], axis=1)
    ts = tangent_frames(sphere.vertices, sphere.vertex_normals, uvs, sphere.faces)
    assert np.allclose(np.linalg.norm(ts[:, :3], axis=1), 1, atol=1e-5)
    assert np.abs(np.sum(ts[:, :3] * sphere.vertex_normals, axis=1)).max() < 1e-5


@pytest.mark.parametrize("case", ["flat", "u_toward_sun", "u_away", "v", "v_mirrored"])
def test_constant_map_lights_like_a_tilted_plane(tmp_path, render, case):
    tilt = math.radians(30)
    red = [math.sin(tilt), 0, math.cos(tilt)]
    green = [0, math.sin(tilt), math.cos(tilt)]
    texel, sun, v_sign = {
        "flat": ([0, 0, 1], sun_dir(60, 0), 1),
        "u_toward_sun": (red, [0.5, math.sqrt(3) / 2, 0], 1),
        "u_away": (red, [-0.5, math.sqrt(3) / 2, 0], 1),
        "v": (green, [0, math.sqrt(3) / 2, -0.5], 1),  # v along -z: the tilt faces a sun in -z
        "v_mirrored": (green, [0, math.sqrt(3) / 2, -0.5], -1),  # v along +z: tilted away from it
    }[case]
    rgb, m = _texel(texel)
    # the mapped normal in world space: tangent +x, bitangent along increasing v, normal +y
    bitangent = np.array([0, 0, -1.0]) * v_sign
    n_world = m[0] * np.array([1.0, 0, 0]) + m[1] * bitangent + m[2] * np.array([0, 1.0, 0])
    glb = _floor_glb(tmp_path / "floor.glb", rgb, v_sign)
    e, _ = _direct(render, _scene(tmp_path, glb, sun))
    want = _expected(n_world, sun)
    assert np.allclose(e, want, rtol=0.01), (float(e.min()), float(e.max()), want)
    flat = _expected([0, 1, 0], sun)
    if case != "flat":  # the map made a difference the test can see
        assert abs(want - flat) > 0.1 * flat


def test_gltf_normal_scale(tmp_path, render):
    """normalTexture.scale multiplies the map's X and Y before normalising (glTF 2.0): a map
    tilted 20 degrees toward u and v alike, a sun off both."""
    s = math.sin(math.radians(20)) / math.sqrt(2)
    rgb, m = _texel([s, s, math.cos(math.radians(20))])
    glb = _floor_glb(tmp_path / "floor.glb", rgb)

    def scaled(doc):
        doc["materials"][0]["normalTexture"]["scale"] = 2.0

    edit_glb_json(glb, tmp_path / "scaled.glb", scaled)
    sun = [-0.48, 0.8, 0.36]
    e, _ = _direct(render, _scene(tmp_path, tmp_path / "scaled.glb", sun))
    n = np.array([2 * m[0], m[2], -2 * m[1]])  # tangent +x, normal +y, bitangent -z
    assert np.allclose(e, _expected(n, sun), rtol=0.01), (float(e.mean()), _expected(n, sun))
    assert load_scene(_scene(tmp_path, tmp_path / "scaled.glb", sun)).meshes[0].normal_scale == 2.0


def test_rsm_flux_and_normals_follow_the_map(tmp_path, render):
    """The VPL candidates: each RSM texel's normal is the mapped normal and the floor's total flux
    is rho E A cos(mapped normal, light), as against the flat floor."""
    rgb, m = _texel([math.sin(math.radians(30)), 0, math.cos(math.radians(30))])
    sun = [-0.5, math.sqrt(3) / 2, 0]  # the tilt toward +x faces away: cos 0.5 instead of 0.866
    kw = dict(width=64, height=64, rsm_size=128, ao=False)
    totals, normals = [], []
    for name, texel in (("mapped", rgb), ("flat", _texel([0, 0, 1])[0])):
        glb = _floor_glb(tmp_path / f"{name}.glb", texel)
        fr = render(_scene(tmp_path, glb, sun, f"{name}.toml"), **kw)
        rsm = fr.passes["rsm"].mirror[0].reshape(-1, 12)
        lit = rsm[rsm[:, 3] > 0]
        totals.append(lit[:, 0:3].sum(axis=0))
        normals.append(lit[:, 4:7])
    n_world = np.array([m[0], m[2], -m[1]]) / np.linalg.norm(m)  # tangent +x, normal +y, bitangent -z
    s = np.asarray(sun) / np.linalg.norm(sun)
    assert np.allclose(totals[1], RHO * E_SUN * 64.0 * s[1], rtol=0.03), totals[1]  # the flat floor
    assert np.allclose(totals[0] / totals[1], (n_world @ s) / s[1], rtol=0.01), totals[0] / totals[1]
    assert np.abs(normals[0] - n_world).max() < 2e-3
    m0 = _texel([0, 0, 1])[1]  # 8 bits: (128, 128, 255) is (0.004, 0.004, 1)
    assert np.abs(normals[1] - np.array([m0[0], m0[2], -m0[1]]) / np.linalg.norm(m0)).max() < 2e-3


OBJ = """mtllib m.mtl
v -4 0 4
v 4 0 4
v 4 0 -4
v -4 0 -4
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 1 0
usemtl floor
f 1/1/1 2/2/1 3/3/1
f 1/1/1 3/3/1 4/4/1
"""


@pytest.mark.parametrize("key", ["norm n.png", "map_Bump -bm 1.0 n.png", "bump height.png"])
def test_obj_normal_maps_and_height_maps(tmp_path, render, key):
    rgb, m = _texel([math.sin(math.radians(30)), 0, math.cos(math.radians(30))])
    Image.fromarray(np.tile(rgb, (4, 4, 1))).save(tmp_path / "n.png")
    Image.fromarray(np.full((4, 4), 90, np.uint8)).save(tmp_path / "height.png")
    (tmp_path / "m.mtl").write_text(f"newmtl floor\nKd {RHO} {RHO} {RHO}\n{key}\n")
    (tmp_path / "floor.obj").write_text(OBJ)
    sun = [0.5, math.sqrt(3) / 2, 0]
    scene = _scene(tmp_path, tmp_path / "floor.obj", sun)
    if key.startswith("bump"):
        with pytest.warns(UserWarning, match="height"):
            sc = load_scene(scene)
        assert sc.meshes[0].normal_map is None
        want = _expected([0, 1, 0], sun)
    else:
        sc = load_scene(scene)
        assert sc.meshes[0].normal_map is not None
        want = _expected([m[0], m[2], -m[1]], sun)
    e, _ = _direct(render, sc)
    assert np.allclose(e, want, rtol=0.01), (float(e.mean()), want)


def _ramp_obj(tmp_path, cols: int = 64):
    """The 8 m OBJ floor (u along +x) whose bump map is a height ramp rising along +u (grey)."""
    ramp = np.round(np.linspace(0, 255, cols)).astype(np.uint8)
    Image.fromarray(np.tile(ramp, (16, 1))).save(tmp_path / "ramp.png")
    (tmp_path / "m.mtl").write_text(f"newmtl floor\nKd {RHO} {RHO} {RHO}\nbump ramp.png\n")
    (tmp_path / "floor.obj").write_text(OBJ)
    return tmp_path / "floor.obj"


@pytest.mark.parametrize("scale", [1.0, 0.5])
def test_height_map_with_bump_depth_is_a_slope_in_metres(tmp_path, render, scale):
    """A height ramp over the floor's 8 m (times the mesh's scale) displaced bump_depth metres at
    height 1 is a slope bump_depth / (8 m x scale): at 30 degrees the floor is lit like a plane
    tilted 30 degrees away from +x. Without bump_depth the map is not used (one warning)."""
    obj = _ramp_obj(tmp_path)
    depth = 8.0 * scale * math.tan(math.radians(30)) * (63 / 64)  # the ramp climbs 1 over 63 of 64 texels
    sun = [-0.5, math.sqrt(3) / 2, 0.0]  # faces the tilted normal (-sin 30, cos 30, 0)
    body = f"""
name = "bump"
{TOP_DOWN_CAMERA}
[[mesh]]
file = "{obj.name}"
scale = [{scale}, 1.0, {scale}]
bump_depth = {depth}
[sun]
direction = {sun}
irradiance = [{E_SUN}, {E_SUN}, {E_SUN}]
"""
    sc = load_scene(write_scene(tmp_path, body))
    assert sc.meshes[0].normal_map is not None and sc.meshes[0].height_map is None
    f = render(sc, width=64, height=48, indirect=False, ao=False)
    e = f.read("e_direct")[..., 0]
    pos = f.read("gbuf_position")
    u = pos[..., 0] / (8.0 * scale) + 0.5
    inner = (pos[..., 3] > 0) & (np.abs(u - 0.5) < 0.45)  # away from the ramp's wrap-around at u = 0 and 1
    assert inner.sum() > 1000
    want = _expected([-0.5, math.sqrt(3) / 2, 0.0], sun)
    assert np.allclose(e[inner], want, rtol=0.02), (float(np.median(e[inner])), want)
    assert abs(want - _expected([0, 1, 0], sun)) > 0.1 * want
    with pytest.warns(UserWarning, match="bump_depth"):
        bare = load_scene(write_scene(tmp_path, body.replace(f"bump_depth = {depth}\n", ""), "bare.toml"))
    assert bare.meshes[0].normal_map is None and bare.meshes[0].height_map is not None


def test_a_mapped_floor_seen_and_lit_from_below(tmp_path, render):
    """The floor (normals tilted 30 degrees toward +x) from below, a sun below it: the back face's
    mapped normal is flipped whole, (-sin 30, -cos 30, 0), and so is the geometric normal that
    the terminator's cut and the shadow lookup's offset take (gbuffer.frag gbuf_geo_normal):
    E = E_sun n.l, as the top face gets from a sun above it."""
    tilt = math.radians(30)
    rgb, m = _texel([math.sin(tilt), 0, math.cos(tilt)])
    sun = [0.5, -math.sqrt(3) / 2, 0.0]
    scene = _scene(tmp_path, _floor_glb(tmp_path / "floor.glb", rgb), sun)
    scene.write_text(scene.read_text().replace("position = [0.0, 6.0, 0.001]", "position = [0.0, -6.0, 0.001]"))
    with pytest.warns(UserWarning, match="points below the horizon"):  # (meant so here)
        e, _ = _direct(render, scene)
    want = _expected(-(m[0] * np.array([1.0, 0, 0]) + m[2] * np.array([0, 1.0, 0])), sun)
    assert e.size > 1000 and np.allclose(e, want, rtol=0.01), (float(e.min()), float(e.max()), want)


def test_obscurance_of_a_flat_mapped_floor_is_one(tmp_path, render):
    """The obscurance measures the geometry, not the map: a flat floor whose map tilts every
    normal by 30 degrees is unoccluded, A = 1 within 1% (as without the map)."""
    rgb, _ = _texel([math.sin(math.radians(30)), 0, math.cos(math.radians(30))])
    glb = _floor_glb(tmp_path / "floor.glb", rgb, size=30.0)
    f = render(_scene(tmp_path, glb, sun_dir(60, 0)), width=64, height=48, ao=True)
    for name in ("obscurance_raw", "obscurance_final"):
        inner = f.read(name)[..., 0][4:-4, 4:-4]
        assert np.abs(inner - 1).max() <= 0.01, (name, float(inner.min()))


@pytest.mark.parametrize("size_deg", [0.0, 2.0, 8.0])
@pytest.mark.parametrize("below_deg", [5, 20, 35])
def test_a_mapped_floor_beyond_its_terminator_stays_in_its_own_shadow(tmp_path, render, below_deg, size_deg):
    """A floor whose map tilts its normals 60 degrees toward a sun below its horizon: the mapped
    normals face the sun, the floor does not, and the floor itself shadows every point of it:
    no light past the geometric normal's terminator (direct.frag, as the spots' and the dome
    lights'), with the 3 x 3 PCF (size_deg 0) and the soft sun's PCSS. Before that cut the
    shadow map had it alone: each PCF tap compares against the floor's own plane there, the
    receiver plane's slope with the sign of the side the floor faces (its n.l bounded away from 0
    on that side), which makes every tap agree with the centre's; bounded on the lit side
    instead, the slope's sign flipped and the column of taps nearer the sun saw past the floor
    (E a third of E n.l). (The soft sun's taps, against the same plane, let none through.)"""
    tilt = math.radians(60)
    rgb, m = _texel([math.sin(tilt), 0, math.cos(tilt)])
    sun = sun_dir(-below_deg, 0)
    n_world = m[0] * np.array([1.0, 0, 0]) + m[2] * np.array([0, 1.0, 0])
    assert _expected(n_world, sun) > 0.25 * E_SUN and sun[1] < 0  # lit by n.l, behind the floor
    scene = _scene(tmp_path, _floor_glb(tmp_path / "floor.glb", rgb), sun)
    scene.write_text(scene.read_text().replace("[sun]\n", f"[sun]\nangular_diameter_deg = {size_deg}\n"))
    with pytest.warns(UserWarning, match="points below the horizon"):  # (meant so here)
        assert load_scene(scene).sun.angular_diameter_deg == size_deg
    with pytest.warns(UserWarning, match="points below the horizon"):
        e, _ = _direct(render, scene)
    assert e.max() <= 1e-3 * E_SUN, (float(e.mean()), float(e.max()))


def test_a_mapped_floor_beyond_its_terminator_stays_in_its_own_shadow_from_an_area_light(tmp_path, render):
    """The same floor (normals tilted 60 degrees toward +x) and a 0.5 m square emitter under it,
    at x = 3, facing -x and 10 degrees up: where the mapped normals face the emitter the floor
    does not, and the floor itself shadows all of it, near the emitter too. The soft shadows'
    taps compare against the receiver's own plane less 1.5 texels (so that a receiver does not
    shadow itself), and within a metre of the emitter the normal offset left the lookup point
    only 1-2.5 texels behind the floor along the map's axis (the rays steeper to the floor, the
    hemicube's axis nearer its normal): 116 points lit (37 of the 240 n.l-lit ones at x >= 2, mean
    0.096 W/m^2; up to 8 W/m^2 nearer still), none past the geometric terminator's cut
    (direct.frag spot_irradiance) now. A metre or more from the emitter the plane's slope sign
    decides (bounded on the lit side, its sign flipped, every such point was lit: mean E 0.223
    W/m^2)."""
    from app.lights import area_light_samples

    tilt = math.radians(60)
    rgb, m = _texel([math.sin(tilt), 0, math.cos(tilt)])
    _floor_glb(tmp_path / "floor.glb", rgb)
    scene = write_scene(tmp_path, f"""
name = "normal map, area light"
{TOP_DOWN_CAMERA}
[[mesh]]
file = "floor.glb"
[[mesh]]
primitive = "plane"
size = [0.5, 0.5]
rotate_deg = [0.0, 0.0, 80.0]
translate = [3.0, -0.3, 0.0]
albedo = [0.0, 0.0, 0.0]
emission = [50.0, 50.0, 50.0]
""", "s.toml")
    s = area_light_samples(load_scene(scene).meshes, 4)
    assert all(x.direction[0] < -0.9 and x.direction[1] > 0.1 for x in s)  # toward -x, a little up
    f = render(scene, width=64, height=48, indirect=False, ao=False, area_lights=4, soft_area_shadows=True)
    P = f.read("gbuf_position")
    e = f.read("e_direct")[..., 0][P[..., 3] > 0]
    x = P[..., 0][P[..., 3] > 0]
    # the points that n.l lights (the mapped normal toward the emitter), a metre or more from it
    n_world = m[0] * np.array([1.0, 0, 0]) + m[2] * np.array([0, 1.0, 0])
    to = np.array([3.0, -0.3, 0.0]) - np.stack([x, np.zeros_like(x), np.zeros_like(x)], axis=1)
    lit = to @ n_world > 0.5 * np.linalg.norm(to, axis=1)
    assert lit.sum() > 0.3 * len(x) and (lit & (x >= 2.0)).sum() > 100
    assert e.max() <= 1e-6, (int((e > 1e-6).sum()), float(e[lit & (x >= 2.0)].mean()), float(e.max()))


@pytest.mark.parametrize("soft", [False, True])
def test_a_mapped_floor_gets_no_dome_light_from_below_its_horizon(tmp_path, render, soft):
    """The same floor (normals tilted 60 degrees toward +x) under a uniform sky over the whole
    sphere (hemisphere = false, 32 dome lights): the mapped normals face the dome lights below
    the horizon toward +x (n.l gives them 0.37x what it gives those above), the floor does not,
    and the floor itself hides them. E is the lights above the horizon's, no more (the soft dome
    shadows, PCSS against the receiver's plane less 1.5 texels, let the floor's own depths pass
    for the lights below: up to 1.19x of it, mean 1.066x, before the geometric terminator's cut
    in include/dir_lights.glsl dome_gather), and no less, within 0.1%, with one tap each and
    soft. (The soft shadows kept 0.91-1x of it, mean 0.95, while their blocker search took the
    floor for a blocker of the light 9 degrees up, toward the mapped normals, which gets 0.16 of
    E: its plane bounded at the light's ndl 0.2; pcss_visibility now tells the receiver's own
    depths by its exact plane. The unmapped floor: tests/test_direct.py.)"""
    from app.lights import dome_lights

    tilt = math.radians(60)
    rgb, m = _texel([math.sin(tilt), 0, math.cos(tilt)])
    _floor_glb(tmp_path / "floor.glb", rgb)
    sc = load_scene(write_scene(tmp_path, f"""
name = "normal map, sky"
{TOP_DOWN_CAMERA}
[[mesh]]
file = "floor.glb"
[sky]
radiance = [1.0, 1.0, 1.0]
dome_lights = 32
hemisphere = false
""", "s.toml"))
    n_world = m[0] * np.array([1.0, 0, 0]) + m[2] * np.array([0, 1.0, 0])
    lights = dome_lights(sc.sky)
    above = sum(L.irradiance[0] * max(float(n_world @ L.direction), 0.0) for L in lights if L.direction[1] > 0)
    below = sum(L.irradiance[0] * max(float(n_world @ L.direction), 0.0) for L in lights if L.direction[1] <= 0)
    assert below > 0.3 * above
    f = render(sc, width=64, height=48, indirect=False, ao=False, soft_dome_shadows=soft)
    e = f.read("e_direct")[..., 0][f.read("gbuf_position")[..., 3] > 0]
    assert e.max() <= above * 1.001, (float(e.mean()) / above, float(e.max()) / above)
    assert e.min() >= above * 0.999, (float(e.mean()) / above, float(e.min()) / above)


def _quad(width_u: float, height_v: float, uv_span: float = 1.0, x0: float = 0.0):
    """A width_u x height_v m quad in the xy plane (u along +x, v along +y), uvs 0..uv_span."""
    p = np.array([[0, 0, 0], [width_u, 0, 0], [width_u, height_v, 0], [0, height_v, 0]], np.float64) + [x0, 0, 0]
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], np.float64) * uv_span
    return p, uv, np.array([0, 1, 2, 0, 2, 3])


def test_uv_density_is_the_area_weighted_median_per_axis():
    """Metres per uv unit: a 2 m x 1 m quad with uvs 0..1 has 2 along u and 1 along v; three 1 m
    quads whose uvs span 1, 1/2 and 1/3 (1, 2 and 3 m per unit, equal areas) have the median 2."""
    from app.maps import uv_density

    assert uv_density(*_quad(2.0, 1.0)) == pytest.approx((2.0, 1.0))
    quads = [_quad(1.0, 1.0, span, x0=2.0 * k) for k, span in enumerate((1.0, 0.5, 1.0 / 3.0))]
    p = np.concatenate([q[0] for q in quads])
    uv = np.concatenate([q[1] for q in quads])
    idx = np.concatenate([q[2] + 4 * k for k, q in enumerate(quads)])
    assert uv_density(p, uv, idx) == pytest.approx((2.0, 2.0))


def test_height_plane_becomes_the_normal_of_its_slope_along_u_and_v():
    """A height map rising linearly along u and along v (toward the image's top row) over a quad
    2 m along u and 1 m along v, displaced `depth` m at height 1: inside (central differences of a
    linear function are exact) every texel's normal is normalize(-depth gu / 2, -depth gv / 1, 1),
    gu and gv the height's rise per uv unit, in the map's (x 2 - 1) encoding."""
    from app.maps import height_to_normal_map

    rows, cols, depth, gu, gv = 32, 64, 0.5, 0.25, 0.75
    u = (np.arange(cols) + 0.5) / cols
    v = 1.0 - (np.arange(rows) + 0.5) / rows  # row 0 is the top: v = 1
    height = gu * u[None, :] + gv * v[:, None]
    got = height_to_normal_map(height, depth, *_quad(2.0, 1.0)).astype(np.float64) / 255.0 * 2.0 - 1.0
    n = np.array([-depth * gu / 2.0, -depth * gv / 1.0, 1.0])
    n /= np.linalg.norm(n)
    assert np.allclose(got[1:-1, 1:-1], n, atol=1.5 / 255.0), (got[rows // 2, cols // 2], n)
