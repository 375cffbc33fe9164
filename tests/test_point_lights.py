"""Point lights ([[point]]: position, intensity W/sr, shadows): 6 cube-face spots that together
light every direction once. Checked against E = I cos(theta) / r^2 on a floor and a wall that
see all six faces, a box's shadow, tiled culling against the loop, the RSM's flux, and
(test_reference.py) Mitsuba's point emitter."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from app.lights import point_light_faces
from app.scene import PointLight
from conftest import FLOOR, assert_one_state_a_light, edit_glb_json, write_scene
from test_area_lights import EMITTER

I = 4.0
LIGHT = np.array([0.3, 1.5, -0.2])


def _scene(tmp_path, shadows=False, box=False, name="s.toml"):
    body = f"""
name = "point"
[camera]
position = [0.0, 4.0, 6.0]
target = [0.0, 0.5, 0.0]
fov_y = 60.0
{FLOOR}
[[mesh]]
primitive = "plane"
size = [8.0, 4.0]
rotate_deg = [90.0, 0.0, 0.0]
translate = [0.0, 2.0, -2.0]
albedo = [0.6, 0.6, 0.6]
[[point]]
position = {LIGHT.tolist()}
intensity = [{I}, {I}, {I}]
shadows = {str(shadows).lower()}
"""
    if box:
        body += "[[mesh]]\nprimitive = \"box\"\nsize = [0.6, 0.6, 0.6]\ntranslate = [1.5, 0.3, 1.0]\n"
    return write_scene(tmp_path, body, name)


@pytest.mark.parametrize("shadows", [False, True])
def test_point_light_irradiance_is_i_cos_over_r2(tmp_path, render, shadows):
    f = render(_scene(tmp_path, shadows), indirect=False, ao=False, width=160, height=120)
    p = f.read("gbuf_position")
    n = f.read("gbuf_normal")[..., :3]
    cover = p[..., 3] > 0
    d = LIGHT - p[..., :3]
    r2 = np.sum(d * d, axis=-1)
    want = I * np.maximum(np.sum(n * d, axis=-1), 0) / np.sqrt(r2) / r2
    got = f.read("e_direct")[..., 0]
    # the floor and the wall see all six faces of the cube (directions down, sideways and back)
    sel = cover & (want > 0.05)
    err = np.abs(got[sel] / want[sel] - 1)
    assert sel.sum() > 5000 and err.max() < 0.01, err.max()


def test_point_light_shadow(tmp_path, render):
    f = render(_scene(tmp_path, shadows=True, box=True), indirect=False, ao=False, width=160, height=120)
    p = f.read("gbuf_position")
    e = f.read("e_direct")[..., 0]
    floor = (p[..., 3] > 0) & (np.abs(p[..., 1]) < 1e-3)
    # floor points whose segment to the light crosses the box: in its shadow
    box_lo, box_hi = np.array([1.2, 0.0, 0.7]), np.array([1.8, 0.6, 1.3])
    q = p[..., :3][floor]
    t = np.linspace(0.02, 0.98, 200)[:, None, None]
    seg = q[None] + t * (LIGHT - q)[None]
    hit = np.all((seg > box_lo + 0.03) & (seg < box_hi - 0.03), axis=-1).any(axis=0)
    assert hit.sum() > 30
    assert e[floor][hit].max() < 1e-4


def test_faces_light_every_direction_once():
    faces = point_light_faces(PointLight(np.zeros(3), np.ones(3)))
    axes = np.array([f.direction for f in faces])
    d = np.random.default_rng(1).normal(size=(5000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    owners = (d @ axes.T >= np.abs(d).max(axis=1, keepdims=True) - 1e-12).sum(axis=1)
    assert (owners == 1).all()


def test_tiled_culling_matches_the_loop_with_point_lights(tmp_path, render):
    a = render(_scene(tmp_path, name="a.toml"), indirect=False, ao=False, light_culling=True, width=128, height=96)
    b = render(_scene(tmp_path, name="b.toml"), indirect=False, ao=False, light_culling=False, width=128, height=96)
    assert np.allclose(a.read("e_direct"), b.read("e_direct"), rtol=1e-4, atol=1e-7)


def test_point_light_rsm_flux(tmp_path, render):
    """The six faces' RSMs hold each lit floor texel's flux rho I cos / r^2 x area: summed over
    the faces, the floor's total is the integral of rho E over the floor the light sees."""
    f = render(_scene(tmp_path), ao=False, width=64, height=48, rsm_size=256)
    t = f.passes["rsm"].mirror.reshape(-1, 12)
    t = t[t[:, 3] > 0]
    floor = np.abs(t[:, 9]) < 1e-3
    total = t[floor, 0].sum()
    g = (np.arange(800) + 0.5) / 800 * 8 - 4
    x, z = np.meshgrid(g, g)
    dy = LIGHT[1]
    r2 = (x - LIGHT[0]) ** 2 + dy * dy + (z - LIGHT[2]) ** 2
    seen = z > -2.0  # the wall at z = -2 hides the floor behind it from the light
    want = 0.6 * np.sum((I * dy / np.sqrt(r2) / r2)[seen]) * (8 / 800) ** 2
    assert total == pytest.approx(want, rel=0.02)


def _glb_with_lights(path):
    """A box GLB whose JSON gets KHR_lights_punctual lights on nodes (trimesh writes none)."""
    import trimesh

    trimesh.creation.box().export(path)
    edit_glb_json(path, path, _add_lights)


def _add_lights(doc):
    h = np.sqrt(0.5)
    doc["extensionsUsed"] = ["KHR_lights_punctual"]
    doc["extensions"] = {"KHR_lights_punctual": {"lights": [
        {"type": "point", "intensity": 683.0 * 5.0, "color": [1.0, 0.5, 0.25]},
        {"type": "spot", "intensity": 683.0, "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.5}},
        {"type": "directional", "intensity": 683.0 * 3.0}]}}
    base = len(doc["nodes"])
    doc["nodes"] += [
        {"name": "lamp", "translation": [1.0, 2.0, 3.0], "extensions": {"KHR_lights_punctual": {"light": 0}}},
        # a parent that moves its child: the spot at (0, 4, 0), turned to shine down (-Z -> -Y)
        {"name": "rig", "translation": [0.0, 1.0, 0.0], "children": [base + 2]},
        {"name": "spot", "translation": [0.0, 3.0, 0.0], "rotation": [-h, 0.0, 0.0, h],
         "extensions": {"KHR_lights_punctual": {"light": 1}}},
        {"name": "sun", "rotation": [-h, 0.0, 0.0, h], "extensions": {"KHR_lights_punctual": {"light": 2}}},
    ]
    doc["scenes"][doc.get("scene", 0)]["nodes"] += [base, base + 1, base + 3]


def test_gltf_lights_of_a_bare_file(tmp_path, render):
    """KHR_lights_punctual: candela and lux / 683 lm/W; positions and directions through the node tree."""
    from app.scene import load_scene

    _glb_with_lights(tmp_path / "l.glb")
    sc = load_scene(tmp_path / "l.glb")
    p, = sc.points
    assert np.allclose(p.position, [1, 2, 3]) and np.allclose(p.intensity, [5.0, 2.5, 1.25])
    s, = sc.spots
    assert np.allclose(s.position, [0, 4, 0], atol=1e-9) and np.allclose(s.direction, [0, -1, 0], atol=1e-9)
    assert s.cutoff_deg == pytest.approx(np.degrees(0.5)) and s.beam_deg == pytest.approx(np.degrees(0.2))
    assert np.allclose(s.intensity, 1.0)
    assert np.allclose(sc.sun.direction, [0, 1, 0], atol=1e-9) and np.allclose(sc.sun.irradiance, 3.0)
    assert sc.sky is None
    f = render(sc, width=64, height=48, indirect=False, ao=False)
    assert f.read("e_direct")[..., :3].max() > 0


def test_gltf_lights_in_a_scene_files_mesh_are_left_out_with_a_warning(tmp_path):
    import warnings

    from app.scene import load_scene

    _glb_with_lights(tmp_path / "l.glb")
    p = write_scene(tmp_path, 'name = "m"\n[camera]\nposition = [0.0, 1.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\n'
                              '[[mesh]]\nfile = "l.glb"\n')
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sc = load_scene(p)
    assert not sc.points and not sc.spots and sc.sun is None
    assert any("KHR_lights_punctual" in str(w.message) for w in caught)



def test_too_many_shadow_maps_is_one_line_naming_the_scene_file(tmp_path, capsys):
    """171 shadowed point lights are 1026 spot shadow maps, over the 1024 the spot atlas holds: the
    line said so without naming the scene file that asked for them."""
    from app.cli import main

    points = "".join(
        f"[[point]]\nposition = [{i % 13 * 0.2 - 1.2:.1f}, 1.0, {i // 13 * 0.2 - 1.2:.1f}]\nintensity = [0.01, 0.01, 0.01]\n"
        "shadows = true\n" for i in range(171))
    scene = write_scene(tmp_path, FLOOR + points, "many.toml")
    out = tmp_path / "o.png"
    assert main(["capture", str(scene), "--out", str(out), "--width", "32", "--height", "24", "--no-indirect",
                 "--no-ao"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"radiance: error: {scene}: 1026 spot shadow maps") and "at most 1024" in err, err
    assert len(err.strip().splitlines()) == 1 and not out.exists()


@pytest.mark.parametrize("scale", [1.0, 0.01])
def test_a_blocker_a_centimetre_from_a_shadowed_light_casts_its_shadow(tmp_path, render, scale):
    # A 10 cm plate 1 cm under a point light (or the same 100 times smaller) shadows the floor
    # below it out to ~7 m; the spot maps' near plane was a fixed 2 cm, which left the plate (and
    # at 1/100 the whole scene) out of the maps: the floor was lit through it.
    s = scale
    light = np.array([0.0, 1.5, 0.0]) * s
    body = f"""
name = "close blocker"
[camera]
position = [0.0, {4.0 * s}, {3.0 * s}]
target = [0.0, 0.0, 0.0]
fov_y = 50.0
[[mesh]]
primitive = "plane"
size = [{4.0 * s}, {4.0 * s}]
albedo = [0.6, 0.6, 0.6]
[[mesh]]
primitive = "plane"
size = [{0.1 * s}, {0.1 * s}]
translate = [0.0, {1.49 * s}, 0.0]
[[point]]
position = {light.tolist()}
intensity = [{I * s * s}, {I * s * s}, {I * s * s}]
shadows = true
"""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the 4 cm scene's warning about its lengths
        f = render(write_scene(tmp_path, body), indirect=False, ao=False, width=64, height=48)
    p = f.read("gbuf_position")
    floor = (p[..., 3] > 0) & (np.abs(p[..., 1]) < 1e-3 * s)
    e = f.read("e_direct")[..., 0][floor]
    assert floor.sum() > 1000
    assert e.max() < 1e-4 * I / 1.5 ** 2, e.max()


def _many_shadowed_lights(tmp_path):
    """(a scene file, the spot shadow maps it asks for with --area-lights 127): 100 shadowed spots
    of one map, 100 over 84 degrees of 5 and an emissive primitive's 127 samples of 5."""
    spots = "".join(f"[[spot]]\nposition = [{i % 10 * 0.2 - 1.0:.1f}, 1.0, {i // 10 * 0.2 - 1.0:.1f}]\n"
                    f"direction = [0, -1, 0]\nintensity = [0.01, 0.01, 0.01]\ncutoff_deg = {30 if i < 100 else 86}\n"
                    "shadows = true\n" for i in range(200))
    lamp = '[[mesh]]\nprimitive = "plane"\nsize = [0.2, 0.2]\ntranslate = [0, 2, 0]\nemission = [1, 1, 1]\n'
    return write_scene(tmp_path, FLOOR + lamp + spots, "many.toml"), 100 + 5 * 100 + 5 * 127


@pytest.mark.parametrize("command", ["capture", "sequence", "bench", "view"])
def test_too_many_spot_maps_are_refused_before_the_context_and_the_meshes(tmp_path, capsys, monkeypatch, command):
    """Where the scene file says how many spot shadow maps its lights need (its spots, point lights
    and emissive primitives' area-light samples), more than the atlas holds is refused from the
    file: the refusal came only once the GL context was made and the meshes loaded."""
    import app.bench
    import app.capture
    import app.context
    import app.scene
    from app.cli import main

    def fail(*a, **k):
        pytest.fail("made a GL context or loaded the meshes before refusing")

    for mod, name in ((app.context, "create_context"), (app.capture, "create_context"), (app.capture, "load_scene"),
                      (app.bench, "load_scene"), (app.scene, "load_scene")):
        monkeypatch.setattr(mod, name, fail)
    scene, n = _many_shadowed_lights(tmp_path)
    out = tmp_path / ("f_%04d.png" if command == "sequence" else "o.png")
    argv = {"capture": ["capture", str(scene), "--out", str(out)],
            "sequence": ["capture", str(scene), "--frames", "2", "--out", str(out)],
            "bench": ["bench", str(scene), "--frames", "1", "--warmup", "0", "--no-progress"],
            "view": ["view", str(scene), "--frames", "1"]}[command]
    assert main([*argv, "--width", "32", "--height", "24", "--area-lights", "127"]) == 2
    err = capsys.readouterr().err
    assert err == (f"radiance: error: {scene}: {n} spot shadow maps (a point light counts 6, an area-light sample "
                   "or a spot over 84 degrees 5): at most 1024\n"), err
    assert not list(tmp_path.glob("*.png"))


def test_too_many_spot_maps_only_a_mesh_file_tells_are_refused_once_loaded(tmp_path, capsys):
    """An emitter that only its mesh file makes one (an MTL's Ke) is counted once loaded (the
    direct pass's refusal, the same line): 200 shadowed spots and its 127 samples of 5."""
    from app.cli import main

    (tmp_path / "lamp.obj").write_text("mtllib lamp.mtl\nusemtl lamp\nv -0.1 2 -0.1\nv 0.1 2 -0.1\nv 0.1 2 0.1\n"
                                       "vn 0 -1 0\nf 1//1 2//1 3//1\n")
    (tmp_path / "lamp.mtl").write_text("newmtl lamp\nKd 0.5 0.5 0.5\nKe 5 5 5\n")
    spots = "".join(f"[[spot]]\nposition = [{i % 10 * 0.2 - 1.0:.1f}, 1.0, {i // 10 * 0.2 - 1.0:.1f}]\n"
                    "direction = [0, -1, 0]\nintensity = [0.01, 0.01, 0.01]\nshadows = true\n" for i in range(400))
    scene = write_scene(tmp_path, FLOOR + '[[mesh]]\nfile = "lamp.obj"\n' + spots, "late.toml")
    out = tmp_path / "o.png"
    assert main(["capture", str(scene), "--out", str(out), "--width", "32", "--height", "24", "--area-lights", "127",
                 "--no-indirect", "--no-ao"]) == 2
    err = capsys.readouterr().err
    assert err == (f"radiance: error: {scene}: {400 + 5 * 127} spot shadow maps (a point light counts 6, an area-light "
                   "sample or a spot over 84 degrees 5): at most 1024\n"), err
    assert not out.exists()


def test_too_many_spot_maps_in_a_file_with_a_key_it_does_not_take_names_the_key(tmp_path, capsys):
    """A scene file load_scene refuses for a key it does not take (a misspelt [camera] fov) is
    refused in load_scene's words, the key named, however many spot maps its lights ask for:
    the early count (scene.peek_lights) took such a file, and said "1235 spot shadow maps"."""
    from app.cli import main

    scene, _ = _many_shadowed_lights(tmp_path)
    scene.write_text("[camera]\nfov = 50.0\n" + scene.read_text())
    assert main(["capture", str(scene), "--out", str(tmp_path / "o.png"), "--width", "32", "--height", "24",
                 "--area-lights", "127"]) == 2
    err = capsys.readouterr().err
    assert "camera.fov" in err and "spot shadow maps" not in err, err


def test_an_emissive_primitive_that_gives_no_samples_is_not_counted_early(tmp_path):
    """An emissive primitive whose float32 triangles have no area (a 1e-6 m square 1 km out: its
    corners round together) gives no area-light samples, so the direct pass counts none of its
    maps: the early count must not either. 1000 shadowed spots are 1000 maps, under 1024; the
    early count added 5 x 16 for the emitter and refused the scene (1080), which renders. The same
    scene with a 1 m emitter is refused, as the direct pass would."""
    from app.errors import UserError
    from app.lights import area_light_samples
    from app.passes.direct import check_spot_maps
    from app.scene import load_scene
    from app.settings import Settings

    spots = "".join(f"[[spot]]\nposition = [{i % 40 * 0.05 - 1.0:.2f}, 1.0, {i // 40 * 0.05 - 1.0:.2f}]\n"
                    "direction = [0, -1, 0]\nintensity = [0.01, 0.01, 0.01]\nshadows = true\n" for i in range(1000))

    def lamp(size, x):
        return (f'[[mesh]]\nprimitive = "plane"\nsize = [{size}, {size}]\ntranslate = [{x}, 2.0, 0.0]\n'
                'emission = [1.0, 1.0, 1.0]\n')

    tiny = write_scene(tmp_path, FLOOR + lamp(1e-6, 1000.0) + spots, "tiny.toml")
    assert area_light_samples(load_scene(tiny).meshes, 16) == []
    check_spot_maps(tiny, Settings(area_lights=16))
    big = write_scene(tmp_path, FLOOR + lamp(1.0, 0.0) + spots, "big.toml")
    with pytest.raises(UserError, match="1080 spot shadow maps"):
        check_spot_maps(big, Settings(area_lights=16))
    check_spot_maps(big, Settings(area_lights=4))  # 1020


def test_a_point_lights_six_faces_are_one_light_of_the_budget(tmp_path, render):
    """A point light's 6 cube faces re-render in one frame, one light of --rsm-budget, as an area
    sample's tiles do: at budget 1 a change that makes every map stale is caught up a light a
    frame, never a light with faces of two states (the budget counted each face a light: a point
    light took 6 frames, its VPLs from faces old and new in 5 of them)."""
    path = _scene(tmp_path, shadows=True)
    path.write_text(path.read_text() + "[[point]]\nposition = [-1.0, 1.2, 0.5]\nintensity = [0.5, 0.5, 0.5]\n"
                    "shadows = true\n")
    f = render(path, width=32, height=24, rsm_size=16, shadow_size=256, vpls=16, rsm_budget=1)
    n_dir = len(f.dir_lights)
    assert len(f.spots) == 12 and len(set(f.rsm_lights)) == n_dir + 2 and len(set(f.spot_shadow_lights)) == 2
    f.gpu.version += 1
    counted = []
    for _ in range(n_dir + 3):
        f.render()
        c = f.counters
        counted.append((c["rsm_lights_rendered"], c["rsm_rendered"], c["shadow_lights_rendered"], c["shadow_rendered"]))
        assert_one_state_a_light(f, counted)
    assert counted[:n_dir] == [(1, 1, 1, 1)] * n_dir, counted  # the sky's directional lights first (the oldest)
    assert counted[n_dir:] == [(1, 6, 1, 6), (1, 6, 1, 6), (0, 0, 0, 0)], counted


def test_each_point_lights_faces_are_one_light_among_spots_and_area_samples(tmp_path, render):
    """Frame.spot_owner takes the point lights' faces for the 6 spots after the scene's own: with
    spots before them (one spinning, one wide: a hemicube), point lights with and without shadows
    and area-light samples after them, each point light's 6 faces (and no other spot) are one
    light of the RSM and shadow budgets, and at budget 1 no light is drawn from maps of two states."""
    path = write_scene(tmp_path, f"""name = "mixed"
[camera]
position = [0.0, 4.0, 6.0]
target = [0.0, 0.5, 0.0]
{FLOOR}
{EMITTER}
[[spot]]
position = [1.0, 2.0, 0.0]
direction = [0.0, -1.0, 0.2]
intensity = [3.0, 3.0, 3.0]
spin_deg_per_s = 40.0
shadows = true
[[spot]]
position = [-1.0, 2.0, 0.0]
direction = [0.0, -1.0, 0.0]
intensity = [3.0, 3.0, 3.0]
cutoff_deg = 88.0
""" + "".join(f"[[point]]\nposition = [{x}, 1.2, 0.5]\nintensity = [0.5, 0.5, 0.5]\nshadows = {s}\n"
              for x, s in ((-1.0, "false"), (1.0, "true"), (0.0, "true"))))
    f = render(path, width=32, height=24, rsm_size=16, shadow_size=256, vpls=16, rsm_budget=1, area_lights=2)
    sc, n_dir = f.scene, len(f.dir_lights)
    assert [sp.face for sp in f.spots] == [False] * 2 + [True] * 18 + [False] * 2
    for k, p in enumerate(sc.points):
        faces = range(2 + 6 * k, 8 + 6 * k)
        assert all(np.allclose(f.spots[j].position, p.position) for j in faces)
        assert {f.spot_owner[j] for j in faces} == {faces[0]}
    assert [f.spot_owner[j] for j in (0, 1, 20, 21)] == [0, 1, 20, 21]
    assert len(set(f.rsm_lights)) == n_dir + 7 and len(f.rsm_lights) == n_dir + 1 + 3 + 18 + 6
    assert sorted(set(f.spot_shadow_lights)) == [n_dir + j for j in (0, 8, 14, 20, 21)]  # (numbered as rsm_lights)
    f.gpu.version += 1
    for k in range(10):
        f.render(time_s=0.1 * (k + 1))
        c = f.counters
        # one light a frame, its RSM and (where it has them) its shadow maps together
        assert c["lights_rendered"] == 1 and c["rsm_lights_rendered"] == 1 and c["shadow_lights_rendered"] <= 1, c
        assert_one_state_a_light(f, k)
