"""`radiance info`: what the loader read, as text and JSON, without rendering; and the loader's
note on files whose size suggests centimetres."""

from __future__ import annotations

import json
import math

import pytest

from app.cli import main


def test_info_cornell(tmp_path, capsys):
    assert main(["info", "cornell", "--json", str(tmp_path / "i.json")]) == 0
    out = capsys.readouterr().out
    assert "4 meshes, 132 triangles" in out and "cornell_red" in out and "sun toward" in out
    d = json.loads((tmp_path / "i.json").read_text())
    assert d["triangles"] == 132 and len(d["meshes"]) == 4
    assert d["sun"]["irradiance_w_m2"] == [20.0, 19.0, 17.0]
    assert sum(m["triangles"] for m in d["meshes"]) == 132


def test_info_textured_emitter_power(tmp_path, capsys):
    """The emitter's power pi L A with the texture's mean: 1 m^2 at LE on one half, LE x 0.2502
    on the other."""
    from test_area_lights import LE, _textured_emitter_scene

    scene = _textured_emitter_scene(tmp_path)
    assert main(["info", str(scene), "--json", str(tmp_path / "i.json")]) == 0
    assert "1 emissive mesh (area lights)" in capsys.readouterr().out
    lamp = [m for m in json.loads((tmp_path / "i.json").read_text())["meshes"] if m["emission"]][0]
    assert lamp["emission_texture"] == [64, 64]
    assert lamp["emitted_power_w"] == pytest.approx(math.pi * 1.0 * LE * (0.5 + 0.5 * 0.2502), rel=2e-3)


def test_info_names_the_preetham_sky_and_the_lights_axes(tmp_path, capsys):
    """A model sky is named as one (it was printed as a plain envmap); the JSON has the camera's
    up and each spot's direction, beam and spin."""
    from conftest import TOP_DOWN, write_scene

    scene = write_scene(tmp_path, TOP_DOWN + '[sky]\nmodel = "preetham"\nturbidity = 4.0\n'
                        '[[spot]]\nposition = [0, 3, 0]\ndirection = [0, -2, 0]\nintensity = [5, 5, 5]\n'
                        'cutoff_deg = 30.0\nbeam_deg = 20.0\nspin_deg_per_s = 10.0\n')
    assert main(["info", str(scene), "--json", str(tmp_path / "i.json")]) == 0
    assert "sky preetham (turbidity 4)" in capsys.readouterr().out
    d = json.loads((tmp_path / "i.json").read_text())
    assert d["sky"]["model"] == "preetham" and d["sky"]["turbidity"] == 4.0
    assert d["camera"]["up"] == [0.0, 0.0, -1.0]
    spot = d["spots"][0]
    assert spot["direction"] == [0.0, -1.0, 0.0] and spot["beam_deg"] == 20.0 and spot["spin_deg_per_s"] == 10.0


def test_info_prints_an_emitters_luminance_and_luminous_power(tmp_path, capsys):
    """An emitter given as 500 cd/m^2 reads 500 cd/m^2 back; its power pi L A in lm too."""
    from conftest import TOP_DOWN, write_scene

    scene = write_scene(tmp_path, TOP_DOWN + '[[mesh]]\nprimitive = "plane"\nsize = [1.0, 2.0]\n'
                        'translate = [0, 1, 0]\nluminance = 500.0\ncolour = [1.0, 0.8, 0.6]\n')
    assert main(["info", str(scene)]) == 0
    out = capsys.readouterr().out
    assert "(~500 cd/m^2)" in out, out
    assert f"(~{math.pi * 500 * 2:.4g} lm at 683 lm/W)" in out, out


def test_info_prints_the_obscurance_radius_and_the_bench_path(tmp_path, capsys):
    """[ao] radius and [bench] (its seconds and key frames) were read but not in `radiance info`."""
    assert main(["info", "cornell", "--json", str(tmp_path / "i.json")]) == 0
    out = capsys.readouterr().out
    assert "obscurance radius 0.15 m ([ao] radius" in out and "bench path: 4 key frames, 10 s a lap" in out, out
    d = json.loads((tmp_path / "i.json").read_text())
    assert d["ao_radius_m"] == 0.15 and d["bench"]["seconds"] == 10.0 and len(d["bench"]["keyframes"]) == 4
    assert d["bench"]["keyframes"][1] == {"position": [0.22, 0.42, 0.78], "target": [-0.04, 0.2, -0.12]}
    from conftest import TOP_DOWN, write_scene

    assert main(["info", str(write_scene(tmp_path, TOP_DOWN)), "--json", str(tmp_path / "j.json")]) == 0
    out = capsys.readouterr().out
    assert "obscurance radius" not in out and "bench path" not in out
    d = json.loads((tmp_path / "j.json").read_text())
    assert d["ao_radius_m"] is None and d["bench"]["keyframes"] == []


def test_info_bad_input(tmp_path, capsys):
    assert main(["info", str(tmp_path / "nope.toml")]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert main(["info", "cornell", "--json", str(tmp_path / "no" / "i.json")]) == 2


def test_centimetre_sized_file_warns(tmp_path):
    from app.scene import load_scene

    (tmp_path / "big.obj").write_text("v 0 0 0\nv 3000 0 0\nv 0 0 3000\nf 1 2 3\n")
    with pytest.warns(UserWarning, match="centimetres"):
        load_scene(tmp_path / "big.obj")


@pytest.mark.parametrize("command", ["capture", "view", "bench", "reference", "compare", "info"])
def test_every_command_answers_help(command, capsys):
    with pytest.raises(SystemExit) as e:
        main([command, "--help"])
    assert e.value.code == 0
    assert "usage: radiance " + command in capsys.readouterr().out


def test_info_lists_gltf_extensions_not_read(tmp_path, capsys):
    import trimesh

    from conftest import edit_glb_json

    trimesh.creation.box().export(tmp_path / "b.glb")

    def change(doc):
        doc["extensionsUsed"] = ["KHR_materials_clearcoat", "KHR_texture_transform", "KHR_materials_ior"]
    glb = edit_glb_json(tmp_path / "b.glb", tmp_path / "e.glb", change)
    assert main(["info", str(glb), "--json", str(tmp_path / "i.json")]) == 0
    assert "not read" in capsys.readouterr().out
    d = json.loads((tmp_path / "i.json").read_text())
    assert d["ignored_gltf_extensions"] == ["KHR_materials_clearcoat", "KHR_materials_ior"]


def test_millimetre_cornell_box_warns_but_a_glb_of_that_size_does_not(tmp_path):
    import warnings

    import trimesh

    from app.scene import load_scene

    (tmp_path / "mm.obj").write_text("v 0 0 0\nv 556 0 0\nv 0 0 559\nf 1 2 3\n")
    with pytest.warns(UserWarning, match="millimetres"):
        load_scene(tmp_path / "mm.obj")
    trimesh.Trimesh([[0, 0, 0], [556, 0, 0], [0, 0, 559]], [[0, 1, 2]]).export(tmp_path / "m.glb")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_scene(tmp_path / "m.glb")  # glTF is in metres: no warning


def test_info_of_a_scene_far_out_prints_its_bounds_and_camera_apart(tmp_path, capsys):
    # 3 significant digits printed a 10 m room 2e5 m out as "bounds [2e+05, 0, 2e+05] .. [2e+05,
    # 3, 2e+05]" and its camera as "[2e+05, 1.5, 2e+05]": the corners and the camera the same
    (tmp_path / "room.obj").write_text("v 0 0 0\nv 10 0 0\nv 0 0 10\nv 0 3 0\nf 1 3 2\nf 1 2 4\n")
    (tmp_path / "far.toml").write_text("""
[camera]
position = [200005.0, 1.5, 200020.0]
target = [200005.0, 1.5, 200005.0]
[[mesh]]
file = "room.obj"
translate = [200000.0, 0.0, 200000.0]
""")
    with pytest.warns(UserWarning, match="from the origin"):
        assert main(["info", str(tmp_path / "far.toml")]) == 0
    out = capsys.readouterr().out
    assert "bounds [200000, 0, 200000] .. [200010, 3, 200010] m, 10 x 3 x 10 m" in out, out
    assert "camera at [200005, 1.5, 200020] looking at [200005, 1.5, 200005]" in out, out
    assert main(["info", "cornell"]) == 0  # a scene at the origin as before
    assert "bounds [-0.298, -0.02, -0.3] .. [0.298, 0.569, 0.28] m" in capsys.readouterr().out


def test_info_counts_in_the_singular_where_there_is_one(capsys):
    """A bare mesh file is one mesh: "1 mesh, 26964 triangles" (it printed "1 meshes"; so were
    "1 spot lights", "1 emissive meshes")."""
    from app import ROOT

    assert main(["info", str(ROOT / "scenes" / "meshes" / "building_arcade.glb")]) == 0
    out = capsys.readouterr().out
    assert "\n1 mesh, " in out and "1 meshes" not in out
    assert main(["info", "cornell"]) == 0
    assert "\n4 meshes, 132 triangles" in capsys.readouterr().out


def test_info_textured_emitter_power_is_over_its_surface(tmp_path, capsys):
    """The emitter's power is its texture's over the surface its uvs map, as the area-light
    samples carry it: with uv_scale = [0.5, 1] the 1 m^2 emitter shows only the texture's bright
    half, pi LE W. It was pi L A x the mean of the whole image (0.63 of that), what the renderer
    does not emit."""
    from app.lights import LUMINANCE, area_light_samples
    from app.scene import load_scene
    from test_area_lights import LE, _textured_emitter_scene

    scene = _textured_emitter_scene(tmp_path)
    scene.write_text(scene.read_text() + "uv_scale = [0.5, 1.0]\n")
    assert main(["info", str(scene), "--json", str(tmp_path / "i.json")]) == 0
    lamp = [m for m in json.loads((tmp_path / "i.json").read_text())["meshes"] if m["emission"]][0]
    samples = area_light_samples(load_scene(scene).meshes, 16)
    emitted = math.pi * sum(float(s.intensity @ LUMINANCE) for s in samples)
    assert lamp["emitted_power_w"] == pytest.approx(emitted, rel=1e-6)
    assert lamp["emitted_power_w"] == pytest.approx(math.pi * LE, rel=0.01)
