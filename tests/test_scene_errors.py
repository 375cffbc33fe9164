"""Bad input: one line naming the file and the key, exit status 2, no traceback, no output file."""

from __future__ import annotations

import base64
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from app.cli import main
from conftest import write_scene

GOOD_HEAD = """
name = "t"
[camera]
position = [0.0, 1.0, 3.0]
target = [0.0, 0.0, 0.0]
"""
PLANE = """
[[mesh]]
primitive = "plane"
size = [2.0, 2.0]
"""

OBJ_TRI = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"

CASES = {
    "missing_mesh": (GOOD_HEAD + '[[mesh]]\nfile = "nope.obj"\n', {}, ["mesh[0].file", "not found"]),
    "malformed_toml": (GOOD_HEAD + "[[mesh]\nfile = \n", {}, ["malformed TOML"]),
    "unknown_key": (GOOD_HEAD + PLANE + "diffuse = [1, 0, 0]\n", {}, ["mesh[0].diffuse", "unknown key"]),
    "colour_not_albedo": (GOOD_HEAD + PLANE + "colour = [1, 0, 0]\n", {}, ["mesh[0].colour", "its albedo"]),
    "wrong_type": (GOOD_HEAD.replace("[0.0, 1.0, 3.0]", '"here"') + PLANE, {}, ["camera.position", "list of 3"]),
    "nan_vertex": (GOOD_HEAD + '[[mesh]]\nfile = "bad.obj"\n', {"bad.obj": "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n"}, ["mesh[0].file", "NaN"]),
    "inf_vertex": (GOOD_HEAD + '[[mesh]]\nfile = "bad.obj"\n', {"bad.obj": "v 0 0 0\nv inf 0 0\nv 0 1 0\nf 1 2 3\n"}, ["mesh[0].file", "infinite"]),
    # drawn as an empty image, with a small-scene warning that advised --vpl-eps 0 --ao-radius 0 (refused)
    "all_vertices_at_one_point": (GOOD_HEAD + '[[mesh]]\nfile = "pt.obj"\n', {"pt.obj": "v 1 1 1\nv 1 1 1\nv 1 1 1\nf 1 2 3\n"},
                                  ["its 1 triangle has no area (every vertex"]),
    "collinear_triangles": (GOOD_HEAD + '[[mesh]]\nfile = "line.obj"\n', {"line.obj": "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 3 2 1\n"},
                            ["none of its 2 triangles has an area"]),
    "no_faces": (GOOD_HEAD + '[[mesh]]\nfile = "pts.obj"\n', {"pts.obj": "v 0 0 0\nv 1 0 0\nv 0 1 0\n"}, ["mesh[0].file", "no"]),
    "negative_irradiance": (GOOD_HEAD + PLANE + "[sun]\ndirection = [0, 1, 0]\nirradiance = [1.0, -2.0, 1.0]\n", {}, ["sun.irradiance", "below 0"]),
    "zero_byte_mesh": (GOOD_HEAD + '[[mesh]]\nfile = "empty.glb"\n', {"empty.glb": ""}, ["mesh[0].file", "empty"]),
    "directory_as_mesh": (GOOD_HEAD + '[[mesh]]\nfile = "adir"\n', {"adir/": None}, ["mesh[0].file", "directory"]),
    "beam_over_cutoff": (GOOD_HEAD + PLANE + "[[spot]]\nposition=[0,2,0]\ndirection=[0,-1,0]\nintensity=[1,1,1]\ncutoff_deg=20.0\nbeam_deg=30.0\n", {}, ["spot[0].beam_deg"]),
    "ao_radius_zero": (GOOD_HEAD + PLANE + "[ao]\nradius = 0.0\n", {}, ["ao.radius", "below"]),
    "ao_unknown_key": (GOOD_HEAD + PLANE + "[ao]\nstrength = 2.0\n", {}, ["ao.strength", "unknown key"]),
    "broken_glb": (GOOD_HEAD + '[[mesh]]\nfile = "broken.glb"\n', {"broken.glb": "glTF this is not"}, ["mesh[0].file", "truncated"]),
    "obj_face_index_zero": (GOOD_HEAD + '[[mesh]]\nfile = "z.obj"\n', {"z.obj": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n"},
                            ["mesh[0].file", "z.obj: line 4: 'f 0 1 2': vertex index 0 (OBJ counts from 1)"]),
    "mesh_name_not_text": (GOOD_HEAD + PLANE + "name = [1]\n", {}, ["mesh[0].name", "expected a string"]),
    "point_negative": (GOOD_HEAD + PLANE + "[[point]]\nposition=[0,2,0]\nintensity=[1,-1,1]\n", {}, ["point[0].intensity", "below 0"]),
    "bump_depth_negative": (GOOD_HEAD + PLANE + "bump_depth = -0.01\n", {}, ["mesh[0].bump_depth", "below"]),
    "bump_depth_text": (GOOD_HEAD + PLANE + 'bump_depth = "deep"\n', {}, ["mesh[0].bump_depth"]),
    "point_unknown_key": (GOOD_HEAD + PLANE + "[[point]]\nposition=[0,2,0]\nintensity=[1,1,1]\nradius=0.1\n", {},
                          ["point[0].radius", "unknown key"]),
    # a key only some primitives take was left out in silence elsewhere (a 1 m box, a 0.5 m sphere, the file's size)
    "radius_on_a_box": (GOOD_HEAD + '[[mesh]]\nprimitive = "box"\nradius = 2.0\n', {},
                        ["mesh[0].radius", "only with primitive = 'sphere'"]),
    "size_on_a_sphere": (GOOD_HEAD + '[[mesh]]\nprimitive = "sphere"\nsize = [2, 2, 2]\n', {},
                         ["mesh[0].size", "only with primitive = 'box' or 'plane'"]),
    "size_on_a_file": (GOOD_HEAD + '[[mesh]]\nfile = "t.obj"\nsize = [5, 5, 5]\n', {"t.obj": OBJ_TRI},
                       ["mesh[0].size", "a file has no size; scale resizes a mesh"]),
    # TOML integers have no bound: float() of one past 1e308 raised OverflowError (a traceback)
    "integer_beyond_float": (GOOD_HEAD + "fov_y = 1" + "0" * 400 + "\n" + PLANE, {},
                             ["camera.fov_y", "401 digits is beyond float32's range"]),
    "integer_beyond_float_in_a_list": (GOOD_HEAD + PLANE + "translate = [0, 1" + "0" * 400 + ", 0]\n", {},
                                       ["mesh[0].translate", "beyond float32's range"]),
    # the stat of a name the system refuses raised OSError (a traceback), first in the output check
    "file_name_too_long": (GOOD_HEAD + '[[mesh]]\nfile = "' + "a" * 300 + '.obj"\n', {},
                           ["mesh[0].file", "File name too long"]),
    "file_name_empty": (GOOD_HEAD + '[[mesh]]\nfile = ""\n', {}, ["mesh[0].file", "is empty (give a file name"]),
    # drawn with a made-up up vector, and refused as "the scene's up" once any camera flag was given
    "camera_up_along_the_view": ("[camera]\nposition = [0, 3, 0]\ntarget = [0, 0, 0]\n" + PLANE, {},
                                 ["camera.up", "parallel to the view direction", "the default up"]),
    # a black sky, its dome lights' shadow maps rendered for nothing
    "sky_without_light": (GOOD_HEAD + PLANE + "[sky]\ndome_lights = 8\n", {}, ["sky: gives no light"]),
    # a vector scale of 1e-11 was taken where a number 1e-10 was refused
    "scale_to_nothing": (GOOD_HEAD + PLANE + "scale = [1e-11, 1, 1]\n", {}, ["mesh[0].scale", "scales an axis to nothing"]),
    "scale_not_a_number": (GOOD_HEAD + PLANE + 'scale = "big"\n', {},
                           ["mesh[0].scale", "expected a number or a list of 3 numbers"]),
    # tables that say nothing were taken as if left out: [ao] alone was the default radius, [bench] the default orbit
    "ao_empty": (GOOD_HEAD + PLANE + "[ao]\n", {}, ["ao.radius: missing"]),
    "bench_empty": (GOOD_HEAD + PLANE + "[bench]\n", {}, ["bench: is empty"]),
    # the bench camera has the scene camera's up: a key frame looking along it was drawn with a made-up up
    "keyframe_along_the_up": (GOOD_HEAD + PLANE + "[[bench.keyframe]]\nposition = [0, 5, 0]\ntarget = [0, 0, 0]\n", {},
                              ["bench.keyframe[0]: looks along the camera's up [0, 1, 0]"]),
    "keyframe_along_the_framed_cameras_up": (PLANE + "[[bench.keyframe]]\nposition = [1, 0, 1]\ntarget = [1, 2, 1]\n", {},
                                             ["bench.keyframe[0]: looks along the camera's up"]),
    "top_level_name_not_text": ("name = 5\n" + PLANE, {}, ["scene.toml: name: expected a string"]),
    # TOML gives a key to the table above it: the line says where the key belongs
    "sky_key_under_a_mesh": (GOOD_HEAD + PLANE + "dome_lights = 8\n", {},
                             ["mesh[0].dome_lights", "unknown key", "dome_lights is a key of [sky]"]),
    "top_level_key_under_a_table": (GOOD_HEAD + PLANE + '[sun]\ndirection = [0, 1, 0]\nirradiance = [1, 1, 1]\nname = "x"\n',
                                    {}, ["sun.name", "name is a top-level key"]),
    # a misspelt key or table named the table's keys alone: the line says which one it looks like
    "misspelt_key": (GOOD_HEAD + PLANE + "[sun]\ndirection = [0, 1, 0]\nirradience = [1, 1, 1]\n", {},
                     ["sun.irradience: unknown key", "; did you mean irradiance?"]),
    # a light's size, as other renderers have it, was "radius is a key of [[mesh]] or [ao]: put it under that header"
    "point_with_a_radius": (GOOD_HEAD + PLANE + "[[point]]\nposition = [0, 2, 0]\nintensity = [1, 1, 1]\nradius = 0.1\n", {},
                            ["point[0].radius: unknown key", "spot and point lights are points here, without a size; a light "
                             "with one is a [[mesh]] with an emission"]),
    "spot_with_a_size": (GOOD_HEAD + PLANE + "[[spot]]\nposition = [0, 2, 0]\ndirection = [0, -1, 0]\nintensity = [1, 1, 1]\n"
                         "size = 0.1\n", {}, ["spot[0].size: unknown key", "spot and point lights are points here"]),
    "lights_table": (GOOD_HEAD + PLANE + '[[light]]\ntype = "point"\n', {},
                     ["light: unknown key", "a scene's lights are [sun], [sky], [[spot]] and [[point]] tables"]),
    "misspelt_table": (GOOD_HEAD + PLANE + "[skyy]\nradiance = [1, 1, 1]\n", {}, ["skyy: unknown key", "did you mean sky?"]),
    "table_in_another_case": (GOOD_HEAD + PLANE + "[Sun]\ndirection = [0, 1, 0]\nirradiance = [1, 1, 1]\n", {},
                              ["Sun: unknown key", "did you mean sun?"]),
    "color_for_colour": (GOOD_HEAD + PLANE + "[sun]\ndirection = [0, 1, 0]\nilluminance = 1e5\ncolor = [1, 1, 1]\n", {},
                         ["sun.color: unknown key", "did you mean colour?"]),
    "key_without_its_unit": (GOOD_HEAD + PLANE + "[[spot]]\nposition=[0,2,0]\ndirection=[0,-1,0]\nintensity=[1,1,1]\nbeam=20.0\n",
                             {}, ["spot[0].beam: unknown key", "did you mean beam_deg?"]),
    "misspelt_top_level_key_under_a_table": (GOOD_HEAD + PLANE + '[sun]\ndirection = [0, 1, 0]\nirradiance = [1, 1, 1]\n'
                                             'nmae = "x"\n', {},
                                             ["sun.nmae", "did you mean name?; name is a top-level key"]),
    "table_key_at_the_top": ("fov_y = 40.0\n" + GOOD_HEAD + PLANE, {}, ["fov_y: unknown key", "fov_y is a key of [camera]"]),
    # a top-level key under a header, where the meshes are: it was "at least one [[mesh]] entry is needed"
    "meshes_under_a_header": (GOOD_HEAD + "[sun]\ndirection = [0, 1, 0]\nirradiance = [1, 1, 1]\n"
                              'mesh = [{primitive = "plane"}]\n', {}, ["sun.mesh: unknown key", "mesh is a top-level key"]),
    # one [mesh] table was "at least one [[mesh]] entry is needed", [[sun]] "expected a table, got list"
    "mesh_as_one_table": (GOOD_HEAD + '[mesh]\nprimitive = "plane"\n', {},
                          ["mesh: expected [[mesh]] entries", "got one [mesh] table: write [[mesh]]"]),
    "mesh_not_tables": ("mesh = 5\n" + GOOD_HEAD, {}, ["mesh: expected [[mesh]] entries, got 5"]),
    "sun_as_entries": (GOOD_HEAD + PLANE + "[[sun]]\ndirection = [0, 1, 0]\nirradiance = [1, 1, 1]\n", {},
                       ["sun: expected one [sun] table, got [[sun]] entries: write [sun]"]),
    "keyframe_as_one_table": (GOOD_HEAD + PLANE + "[bench.keyframe]\nposition = [0, 1, 3]\ntarget = [0, 0, 0]\n", {},
                              ["bench.keyframe: expected [[bench.keyframe]] entries", "write [[bench.keyframe]]"]),
    # TOML's "Cannot declare ('sun',) twice" and "Cannot overwrite a value" named neither the table nor the key
    "table_given_twice": (GOOD_HEAD + PLANE + "[sun]\ndirection = [0, 1, 0]\n[sun]\nirradiance = [1, 1, 1]\n", {},
                          ["sun: given twice ([sun] again at line 12)"]),
    # an inline array, then [[mesh]] tables: "given twice ([[mesh]] again ...): TOML takes each table once", which
    # it had not been
    "inline_array_then_entries": ('mesh = [{primitive = "plane"}]\n' + GOOD_HEAD + PLANE, {},
                                  ["mesh: given inline (mesh = ...) above and again as [[mesh]] at line 8",
                                   "give each entry under [[mesh]] alone"]),
    "inline_table_then_table": ('sun = {direction = [0, 1, 0]}\n' + GOOD_HEAD + PLANE + "[sun]\nirradiance = [1, 1, 1]\n",
                                {}, ["sun: given inline (sun = ...) above and again as [sun] at line 11",
                                     "give its keys under [sun] alone"]),
    "key_given_twice": (GOOD_HEAD + "fov_y = 40.0\nfov_y = 50.0\n" + PLANE, {},
                        ["camera.fov_y: given twice (again at line 7)"]),
    "mesh_key_given_twice": (GOOD_HEAD + PLANE + "albedo = [1, 1, 1]  # white\nalbedo = [0, 0, 0]\n", {},
                             ["mesh[0].albedo: given twice (again at line 11)"]),
    # a key given twice in a [[mesh]] entry was "mesh.albedo", not the entry's name as the loader's other lines give it
    "second_mesh_key_given_twice": (GOOD_HEAD + PLANE + PLANE + "albedo = [1, 1, 1]\nalbedo = [0, 0, 0]\n", {},
                                    ["mesh[1].albedo: given twice (again at line 15)"]),
    # a value over several lines was named by its last line ("camera.3.0]: given twice (again at line 8)"), and a
    # [header] inside a multi-line string above as the key's table ("sun.name")
    "key_given_twice_over_lines": (GOOD_HEAD + "position = [\n  0.0, 2.0,\n  3.0]\n" + PLANE, {},
                                   ["camera.position: given twice (again at line 6)"]),
    "key_given_twice_below_a_string": (GOOD_HEAD.replace('name = "t"', 'name = """t\n[sun]\n"""\nname = "u"') + PLANE, {},
                                       [": name: given twice (again at line 5)"]),
    # a quoted key with # or = in it was named up to that character ("mesh.a")
    "quoted_key_given_twice": (GOOD_HEAD + PLANE + '"a#b" = 1\n"a#b" = 2\n', {}, ["mesh[0].a#b: given twice (again at line 11)"]),
    # an 8-bit colour for an albedo was "above 1.0" alone; an overshoot gets no 8-bit reading
    "albedo_in_8_bits": (GOOD_HEAD + PLANE + "albedo = [200, 100, 50]\n", {},
                         ["mesh[0].albedo: [200, 100, 50] has a value above 1.0 (linear RGB from 0 to 1; as an 8-bit sRGB "
                          "colour, [200, 100, 50] is [0.5776, 0.1274, 0.0319])"]),
    "albedo_over_1": (GOOD_HEAD + PLANE + "albedo = [1.2, 1, 1]\n", {}, ["mesh[0].albedo: [1.2, 1, 1] has a value above 1.0"]),
    "primitive_in_another_case": (GOOD_HEAD + '[[mesh]]\nprimitive = "Plane"\n', {},
                                  ["mesh[0].primitive: 'Plane' is not one of box, sphere, plane; did you mean 'plane'?"]),
    # a shell's ~ and a Windows drive: "not found" alone
    "home_folder_in_a_path": (GOOD_HEAD + "[[mesh]]\nfile = '~/t.obj'\n", {}, ["mesh[0].file", "~ is no home folder here"]),
    "windows_drive_in_a_path": (GOOD_HEAD + "[[mesh]]\nfile = 'C:\\m\\t.obj'\n", {}, ["mesh[0].file", "a Windows drive path"]),
    # a light without its value was "missing" as if its radiometric key were the only one
    "point_without_intensity": (GOOD_HEAD + PLANE + "[[point]]\nposition = [0, 2, 0]\n", {},
                                ["point[0].intensity: missing (give intensity or luminous_intensity or luminous_power)"]),
    "sun_without_irradiance": (GOOD_HEAD + PLANE + "[sun]\ndirection = [0, 1, 0]\n", {},
                               ["sun.irradiance: missing (give irradiance or illuminance)"]),
    # a scale of two numbers was "expected a list of 3 numbers", as if a number were not one
    "scale_of_two": (GOOD_HEAD + PLANE + "scale = [2, 2]\n", {}, ["mesh[0].scale: expected a number or a list of 3 numbers"]),
    # a Windows path: not found, with no word of the backslash
    "backslash_in_a_path": (GOOD_HEAD + "[[mesh]]\nfile = 'sub\\t.obj'\n", {"sub/": None, "sub/t.obj": OBJ_TRI},
                            ["mesh[0].file", "a backslash is no folder separator here: give it as 'sub/t.obj', which is there"]),
}


def _make(tmp_path, body, files):
    for name, content in files.items():
        if name.endswith("/"):
            (tmp_path / name).mkdir()
        else:
            (tmp_path / name).write_text(content)
    return write_scene(tmp_path, body)


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_scene_is_one_line_exit_2(tmp_path, capsys, case):
    body, files, needles = CASES[case]
    scene = _make(tmp_path, body, files)
    out = tmp_path / "out.png"
    rc = main(["capture", str(scene), "--out", str(out), "--width", "64", "--height", "48"])
    err = capsys.readouterr().err.strip().splitlines()
    err = [e for e in err if not e.startswith("warning:")]
    assert rc == 2
    assert len(err) == 1, err
    assert str(scene) in err[0] or "scene.toml" in err[0]
    for n in needles:
        assert n in err[0], err[0]
    assert not out.exists()
    assert not list(tmp_path.glob(".out.png*"))


@pytest.mark.parametrize("case", ["misspelt_key", "table_given_twice", "mesh_as_one_table"])
def test_info_says_the_same_line_as_capture(tmp_path, capsys, case):
    """`radiance info`, which a scene's author runs first, refuses it with capture's one line."""
    body, files, needles = CASES[case]
    rc = main(["info", str(_make(tmp_path, body, files))])
    err = [e for e in capsys.readouterr().err.strip().splitlines() if not e.startswith("warning:")]
    assert rc == 2 and len(err) == 1 and all(n in err[0] for n in needles), err


@pytest.mark.parametrize("rel, home", [("~/t.obj", True), ("~me/t.obj", True), ("~backup.obj", False), ("m~/t.obj", False)])
def test_only_a_path_a_shell_would_expand_gets_the_home_folder_hint(tmp_path, capsys, rel, home):
    """`~/x` and `~user/x` are read as written (a shell would have expanded them): said so; a name
    that merely starts with ~ (`~backup.obj`, an editor's copy) was told ~ is no home folder too."""
    rc = main(["info", str(write_scene(tmp_path, GOOD_HEAD + f"[[mesh]]\nfile = '{rel}'\n"))])
    err = [e for e in capsys.readouterr().err.strip().splitlines() if not e.startswith("warning:")]
    assert rc == 2 and len(err) == 1 and "not found" in err[0], err
    assert ("~ is no home folder here" in err[0]) == home, err


@pytest.mark.parametrize("table, key, said, not_said", [
    ("[sky]", "direction = [0, 1, 0]", "direction is a key of [sun] or [[spot]]", "did you mean projection?"),
    ("[sun]\ndirection = [0, 1, 0]\nirradiance = [1, 1, 1]", "projection = 'latlong'", "projection is a key of [sky]",
     "did you mean direction?"),
    ("[sky]\nradiance = [1, 1, 1]", "sun = 1", "sun is a top-level key", "did you mean sun_from_envmap?"),
    ("[sun]\ndirection = [0, 1, 0]", "radiance = [1, 1, 1]", "did you mean irradiance?; radiance is a key of [sky]", None),
], ids=["direction_under_sky", "projection_under_sun", "sun_under_sky", "radiance_under_sun"])
def test_a_key_of_another_table_is_no_misspelling_of_one_that_looks_like_it(tmp_path, capsys, table, key, said, not_said):
    """A key written under the wrong header is that table's key, not a misspelling of one it happens
    to look like: `direction` under [sky] was "did you mean projection?", `sun` "sun_from_envmap?"
    (radiance for irradiance, a unit's mix-up, is still said)."""
    rc = main(["info", str(write_scene(tmp_path, GOOD_HEAD + PLANE + f"{table}\n{key}\n"))])
    err = [e for e in capsys.readouterr().err.strip().splitlines() if not e.startswith("warning:")]
    assert rc == 2 and len(err) == 1 and said in err[0] and (not_said is None or not_said not in err[0]), err


def test_an_albedo_just_over_1_gets_no_8_bit_reading(tmp_path, capsys):
    """1.2 is an overshoot, not an 8-bit value: the line ends at the bound (albedo_over_1 above
    looks for the bound only, so an 8-bit reading after it would pass there)."""
    assert main(["info", str(write_scene(tmp_path, GOOD_HEAD + PLANE + "albedo = [1.2, 1, 1]\n"))]) == 2
    assert capsys.readouterr().err.strip().endswith("mesh[0].albedo: [1.2, 1, 1] has a value above 1.0")


def test_zero_byte_scene_file(tmp_path, capsys):
    p = tmp_path / "empty.toml"
    p.write_text("")
    assert main(["capture", str(p), "--out", str(tmp_path / "o.png")]) == 2
    assert "empty" in capsys.readouterr().err


def test_a_scene_file_with_a_byte_order_mark_is_read(tmp_path):
    """Notepad and other Windows editors start UTF-8 with a BOM: it was "malformed TOML: Invalid
    statement (at line 1, column 1)"."""
    from app.scene import load_scene

    plain = _make(tmp_path, GOOD_HEAD + PLANE, {})
    bom = tmp_path / "bom.toml"
    bom.write_bytes(b"\xef\xbb\xbf" + plain.read_bytes())
    a, b = load_scene(plain), load_scene(bom)
    assert b.name == a.name == "t" and np.array_equal(b.meshes[0].positions, a.meshes[0].positions)


def test_a_scene_file_that_cannot_be_read_is_one_line(tmp_path, capsys, monkeypatch):
    """An OSError reading the scene file (no permission: the tests run as root, so it is made) was a traceback."""
    scene = _make(tmp_path, GOOD_HEAD + PLANE, {})
    real = Path.read_bytes

    def refuse(self):
        if self.name == "scene.toml":
            raise PermissionError(13, "Permission denied", str(self))
        return real(self)

    monkeypatch.setattr(Path, "read_bytes", refuse)
    assert main(["info", str(scene)]) == 2
    assert capsys.readouterr().err == f"radiance: error: {scene}: cannot be read (Permission denied)\n"


@pytest.mark.parametrize("name, words", [("a" * 300, "File name too long"), ("a" * 300 + ".toml", "File name too long"),
                                         ("", "no scene named")], ids=["too_long", "too_long_toml", "empty"])
def test_a_scene_name_the_system_refuses_is_one_line(tmp_path, capsys, name, words):
    """A name too long for the file system raised OSError from Path.exists (a traceback); an empty
    one was ": is a directory" (the working directory)."""
    for argv in (["info", name], ["capture", name, "--out", str(tmp_path / "o.png")]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and words in err[0], err
    assert not (tmp_path / "o.png").exists()


def test_a_missing_file_says_where_it_was_looked_for(tmp_path, capsys, monkeypatch):
    """A mesh named relative to the working directory, not to the scene file's folder, was said
    "file 'm.obj' not found" alone, the file there for the user to see."""
    (tmp_path / "m.obj").write_text(OBJ_TRI)
    (tmp_path / "scenes").mkdir()
    write_scene(tmp_path / "scenes", GOOD_HEAD + '[[mesh]]\nfile = "m.obj"\n')
    monkeypatch.chdir(tmp_path)
    assert main(["info", "scenes/scene.toml"]) == 2
    err = capsys.readouterr().err
    assert err == ("radiance: error: scenes/scene.toml: mesh[0].file: file 'm.obj' not found in scenes/ (a scene "
                   "file's paths are relative to its folder); the working directory has it: give it as '../m.obj'\n")
    (tmp_path / "m.obj").unlink()
    assert main(["info", "scenes/scene.toml"]) == 2
    assert capsys.readouterr().err.endswith("file 'm.obj' not found in scenes/ (a scene file's paths are relative "
                                            "to its folder)\n")


def test_a_sun_below_the_horizon_is_said(tmp_path):
    """`direction = [0, -1, 0]` written as a spot's (the way the light goes) lit the plane from
    underneath in silence: the image black from above, or lit from below."""
    sun = "[sun]\ndirection = [0.2, -1.0, 0.0]\nirradiance = [3.0, 3.0, 3.0]\n"
    import warnings

    scene = write_scene(tmp_path, GOOD_HEAD + PLANE + sun)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert main(["info", str(scene)]) == 0
        write_scene(tmp_path, GOOD_HEAD + PLANE + sun.replace("-1.0", "1.0"))
        assert main(["info", str(scene)]) == 0
        write_scene(tmp_path, GOOD_HEAD + PLANE + sun + '[sky]\nmodel = "preetham"\n')  # (refused: one line alone)
        assert main(["info", str(scene)]) == 2
    assert [str(w.message) for w in caught] == [
        "scene.toml: sun.direction [0.2, -1, 0] points below the horizon: the sun lights the scene from underneath "
        "(the direction is from the scene toward the sun, [0, 1, 0] overhead; a spot's is the way it shines)"]


def test_directory_as_scene(tmp_path, capsys):
    assert main(["capture", str(tmp_path), "--out", str(tmp_path / "o.png")]) == 2
    assert "directory" in capsys.readouterr().err


@pytest.mark.parametrize("flags", [["--vpls", "0"], ["--vpls", "-3"], ["--vpls", "10000000"], ["--rsm-size", "7"],
                                   ["--width", "0"], ["--shading", "fast"], ["--tile", "5"], ["--vpls", "many"],
                                   ["--ao-radius", "-1"], ["--ao-radius", "nan"], ["--block-sky", "maybe"],
                                   ["--gather-points", "0"], ["--gather-points", "17"], ["--ao-resolution", "quarter"],
                                   ["--anisotropy", "3"], ["--samples", "0"], ["--samples", "5000"],
                                   ["--samples", "4", "--buffers", "b"], ["--hdr", "o.tiff"]])
def test_bad_flags(tmp_path, capsys, flags):
    out = tmp_path / "o.png"
    assert main(["capture", "cornell", "--out", str(out), *flags]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "error" in err[0], err
    assert not out.exists()


def test_a_flags_error_names_the_program_once(tmp_path, capsys):
    """argparse's message under main()'s 'radiance: error: ' prefix: the subcommand named once,
    not 'radiance: error: radiance capture: ...'."""
    assert main(["capture", "cornell", "--out", str(tmp_path / "o.png"), "--width", "x"]) == 2
    assert capsys.readouterr().err == "radiance: error: capture: argument --width: 'x' is not an integer\n"
    assert main(["bench", "--rounds", "x"]) == 2
    assert capsys.readouterr().err.startswith("radiance: error: bench: argument --rounds")


def test_no_command_lists_the_commands_and_version_answers(capsys):
    """`radiance` alone said "the following arguments are required: command", naming none, and
    `radiance --version` said the same."""
    from app import __version__
    from app.cli import COMMANDS, build_parser

    assert main([]) == 2
    assert capsys.readouterr().err == ("radiance: error: give a command: capture, view, bench, reference, compare, "
                                       "info (radiance COMMAND --help says what it takes)\n")
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    assert tuple(sub.choices) == COMMANDS
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0 and capsys.readouterr().out == f"radiance {__version__}\n"


def test_real_process_has_no_traceback(tmp_path):
    """The console entry point: exit status 2 and a single line, no Python traceback."""
    scene = _make(tmp_path, *CASES["unknown_key"][:2])
    r = subprocess.run([sys.executable, "-m", "app", "capture", str(scene), "--out", str(tmp_path / "o.png")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_unknown_scene_name_lists_builtins(tmp_path, capsys):
    assert main(["capture", "no-such-scene", "--out", str(tmp_path / "o.png")]) == 2
    assert "built-in" in capsys.readouterr().err


def test_no_opengl_is_one_line_exit_2(tmp_path):
    """No EGL driver (glvnd pointed at a vendor file that does not exist): what to install, exit 2."""
    import os

    env = dict(os.environ, __EGL_VENDOR_LIBRARY_FILENAMES=str(tmp_path / "none.json"))
    out = tmp_path / "o.png"
    r = subprocess.run([sys.executable, "-m", "app", "capture", "cornell", "--out", str(out)],
                       capture_output=True, text=True, timeout=120, env=env)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "OpenGL" in lines[0] and "apt-get install" in lines[0], r.stderr
    assert not out.exists()


# ------------------------------------------------------------------------------------------------
# Broken mesh and texture files as `radiance info` meets them: one line and exit 2, or (where a
# real tool carries on: a missing material library or texture, an unreadable image, a glTF light
# that is not numbers) one warning, and the rest read.

QUAD = np.array([[-1, 0, -1], [-1, 0, 1], [1, 0, 1], [1, 0, -1]], np.float32)
QUAD_OBJ = "v -1 0 -1\nv -1 0 1\nv 1 0 1\nv 1 0 -1\nvt 0 0\nvt 0 1\nvt 1 1\nvt 1 0\nf 1/1 2/2 3/3 4/4\n"


def _gltf(tmp_path, change=None, indices=((0, 1, 2), (0, 2, 3))):
    """A floor as f.gltf, then change(doc) on its JSON (a texture: doc has one material 'm' of
    baseColorTexture 0, image 0 'c.png')."""
    from conftest import Gltf

    g = Gltf()
    g.node(mesh=g.mesh(QUAD, indices, TEXCOORD_0=[[0, 0], [0, 1], [1, 1], [1, 0]]))
    g.doc["meshes"][0]["primitives"][0]["material"] = 0
    g.doc["materials"] = [{"name": "m", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]
    g.doc["textures"], g.doc["images"] = [{"source": 0}], [{"uri": "c.png"}]
    _image(tmp_path / "c.png")
    path = g.save(tmp_path / "f.gltf")
    if change is not None:
        doc = json.loads(path.read_text())
        change(doc)
        path.write_text(json.dumps(doc))
    return path


def _image(path, broken=None):
    """A 64 x 64 PNG; broken: "garbage" (a PNG signature and random bytes) or "truncated" (cut in
    half)."""
    import io

    from PIL import Image

    img = Image.fromarray(np.random.default_rng(0).integers(0, 255, (64, 64, 3), np.uint8))  # (noise: cut in half,
    buf = io.BytesIO()  # its pixels are, not its header)
    img.save(buf, format="PNG")
    data = buf.getvalue()
    if broken == "garbage":
        data = data[:8] + np.random.default_rng(0).bytes(100)
    elif broken == "truncated":
        data = data[:len(data) // 2]
    Path(path).write_bytes(data)
    return Path(path)


def _obj(tmp_path, obj=QUAD_OBJ, mtl=None, name="q.obj", encoding="utf-8"):
    """An OBJ (`obj`: its statements after mtllib/usemtl), with material 'a' of the MTL lines `mtl`."""
    head = "" if mtl is None else "mtllib q.mtl\nusemtl a\n"
    if mtl is not None:
        (tmp_path / "q.mtl").write_bytes(f"newmtl a\nKd 0.5 0.5 0.5\n{mtl}\n".encode(encoding))
    (tmp_path / name).write_bytes((head + obj).encode(encoding))
    return tmp_path / name


def _glb(tmp_path, cut=None, patch=None):
    import trimesh

    trimesh.Trimesh(QUAD, [[0, 1, 2], [0, 2, 3]], process=False).export(tmp_path / "f.glb")
    data = bytearray((tmp_path / "f.glb").read_bytes())
    if patch is not None:
        data[patch[0]:patch[0] + len(patch[1])] = patch[1]
    (tmp_path / "f.glb").write_bytes(bytes(data[:cut]))
    return tmp_path / "f.glb"


def _buffer(doc, data: bytes):
    doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(data).decode()


PLY_HEAD = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
PLY_FACES = "element face 1\nproperty list uchar int vertex_indices\n"
FAILS = {  # case: (make(tmp_path) -> the file, what the one line says)
    # trimesh made every vertex 2-D and the loader failed with a traceback (AxisError / broadcast)
    "obj_vertex_of_two_numbers": (lambda t: _obj(t, obj="v 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
                                  "line 1: 'v 0 0': a vertex needs x, y and z"),
    # a VEC2 POSITION: trimesh made 2-D vertices and the loader ended in a traceback (AxisError)
    "gltf_position_vec2": (lambda t: _gltf(t, lambda d: d["accessors"][d["meshes"][0]["primitives"][0]["attributes"]["POSITION"]]
                                            .update(type="VEC2")),
                           "POSITION: accessor 0 is \"VEC2\", glTF's POSITION is VEC3"),
    # an emission float32 cannot hold made inf pixels (exit 0); a NaN one went dark without a word
    # (named by its library and line now, as every malformed MTL value, in any material)
    "mtl_ke_beyond_float32": (lambda t: _obj(t, mtl="Ke 1e39 1 1"),
                              "q.mtl: line 3: material 'a': Ke '1e39 1 1' is beyond float32's range (+-3.4e+38)"),
    "mtl_ke_nan": (lambda t: _obj(t, mtl="Ke nan 1 1"), "q.mtl: line 3: material 'a': Ke 'nan 1 1' is not a colour of finite numbers"),
    # ... in a material no face uses too, as `Ke 4 4` was (`Ke nan` was an error only in a used one)
    "mtl_ke_nan_unused": (lambda t: _obj(t, mtl="newmtl b\nKe nan 1 1"), "line 4: material 'b': Ke 'nan 1 1' is not a colour"),
    # the numbers the loader reads (glass or not, how opaque): `d nan` made NaN pixels, `d abc`, `Tr
    # abc` and `illum abc` an opaque surface, `illum 4.5` glass (as 4) without a word, `d 0.3 0.2` the
    # first; `illum nan` and `illum inf` ended in a traceback (ValueError, OverflowError)
    "mtl_d_nan": (lambda t: _obj(t, mtl="d nan"), "line 3: material 'a': d 'nan' is not one number (the opacity, 0..1)"),
    "mtl_d_words": (lambda t: _obj(t, mtl="d abc"), "line 3: material 'a': d 'abc' is not one number"),
    "mtl_d_two_values": (lambda t: _obj(t, mtl="d 0.3 0.2"), "line 3: material 'a': d '0.3 0.2' is 2 values: MTL's d is one number"),
    "mtl_d_halo_alone": (lambda t: _obj(t, mtl="d -halo"), "line 3: material 'a': d '-halo' is not one number"),
    "mtl_d_words_unused": (lambda t: _obj(t, mtl="newmtl b\nd x"), "line 4: material 'b': d 'x' is not one number"),
    "mtl_tr_nan": (lambda t: _obj(t, mtl="Tr nan"), "line 3: material 'a': Tr 'nan' is not one number (1 - the opacity, 0..1)"),
    "mtl_tr_words": (lambda t: _obj(t, mtl="tr clear"), "line 3: material 'a': Tr 'clear' is not one number"),
    "mtl_illum_nan": (lambda t: _obj(t, mtl="illum nan"), "line 3: material 'a': illum 'nan' is not an integer (the illumination model)"),
    "mtl_illum_inf": (lambda t: _obj(t, mtl="illum inf"), "line 3: material 'a': illum 'inf' is not an integer"),
    "mtl_illum_words": (lambda t: _obj(t, mtl="illum glass"), "line 3: material 'a': illum 'glass' is not an integer"),
    "mtl_illum_fraction": (lambda t: _obj(t, mtl="illum 4.5"), "line 3: material 'a': illum '4.5' is not an integer"),
    "mtl_illum_two_values": (lambda t: _obj(t, mtl="illum 4 2"), "line 3: material 'a': illum '4 2' is 2 values: MTL's illum is an integer"),
    # trimesh keeps Kd as 8 bits: a NaN became 0 without a word
    "mtl_kd_nan": (lambda t: _obj(t, mtl="Kd 0.5 nan 0.5"), "material 'a': Kd '0.5 nan 0.5' is not a colour of finite numbers"),
    "mtl_kd_words": (lambda t: _obj(t, mtl="Kd 1 x 1"), "material 'a': Kd '1 x 1' is not a colour of finite numbers"),
    # MTL's colours are "r g b" or "r" alone: two values were read as r g r (Kd, a wrong colour
    # without a word), r g 1 (Tf) or no emission (Ke); Ke and Tf of words as none and as white
    "mtl_kd_two_values": (lambda t: _obj(t, mtl="Kd 0.5 0.25"),
                          "q.mtl: line 3: material 'a': Kd '0.5 0.25' is 2 values: MTL's Kd is r g b, or r alone"),
    # the line as an editor counts it: a line separator, form feed or NEL (Latin-1's 0x85, "..." in
    # Windows-1252) in a comment ended a line to str.splitlines, and the message named a later one
    "mtl_two_values_after_a_line_separator": (lambda t: _obj(t, mtl="# a\u2028b\nKe 4 4"), "q.mtl: line 4: material 'a': Ke '4 4'"),
    "mtl_two_values_after_a_form_feed": (lambda t: _obj(t, mtl="# a\x0cb\x1cc\nKd 0.5 0.25"), "q.mtl: line 4: material 'a': Kd"),
    "mtl_two_values_after_a_nel": (lambda t: _obj(t, mtl="# caf\x85\nTf 1 1", encoding="latin-1"), "q.mtl: line 4: material 'a': Tf"),
    "mtl_kd_four_values": (lambda t: _obj(t, mtl="Kd 0.5 0.25 0.1 1"), "line 3: material 'a': Kd '0.5 0.25 0.1 1' is 4 values"),
    "mtl_ke_two_values": (lambda t: _obj(t, mtl="Ke 4 4"), "line 3: material 'a': Ke '4 4' is 2 values: MTL's Ke is r g b"),
    "mtl_tf_two_values": (lambda t: _obj(t, mtl="tf 0.5 0.5"), "line 3: material 'a': Tf '0.5 0.5' is 2 values"),
    "mtl_ke_words": (lambda t: _obj(t, mtl="Ke warm"), "line 3: material 'a': Ke 'warm' is not a colour of finite numbers"),
    "mtl_tf_words": (lambda t: _obj(t, mtl="Tf a b c"), "line 3: material 'a': Tf 'a b c' is not a colour of finite numbers"),
    "mtl_kd_nan_lower_case": (lambda t: _obj(t, mtl="kd 0.5 nan 0.5"),  # (trimesh reads 'kd' as 'Kd')
                              "material 'a': Kd '0.5 nan 0.5' is not a colour of finite numbers"),
    "gltf_emissive_strength_beyond_float32": (
        lambda t: _gltf(t, lambda d: d["materials"][0].update(
            emissiveFactor=[1.0, 1.0, 1.0], extensions={"KHR_materials_emissive_strength": {"emissiveStrength": 1e39}})),
        "emission [1e+39, 1e+39, 1e+39] is not finite"),
    "glb_garbage": (lambda t: (t / "f.glb").write_bytes(np.random.default_rng(1).bytes(200)) and t / "f.glb",
                    "f.glb: not a GLB file (no glTF header)"),
    "glb_truncated": (lambda t: _glb(t, cut=-100), "truncated: "),
    "glb_version": (lambda t: _glb(t, patch=(4, b"\x03")), "GLB version 3: only glTF 2 is read"),
    "gltf_bad_json": (lambda t: (t / "f.gltf").write_text('{"asset": {"version": "2.0"}, "meshes": [') and t / "f.gltf",
                      "its JSON does not parse (Expecting value: line 1 column 42"),
    "gltf_json_array": (lambda t: (t / "f.gltf").write_text("[1, 2]") and t / "f.gltf",
                        "its JSON is an array, not a glTF object"),
    "gltf_buffer_file_missing": (lambda t: _gltf(t, lambda d: d["buffers"][0].update(uri="gone.bin")),
                                 "buffer 0: file 'gone.bin' not found"),
    "gltf_buffer_short": (lambda t: _gltf(t, lambda d: _buffer(d, bytes(20))), "buffer 0 holds 20 bytes, its byteLength says"),
    "gltf_accessor_too_long": (lambda t: _gltf(t, lambda d: d["accessors"][0].update(count=400)),
                               "accessor 0 (400 x VEC3) needs 4800 bytes of bufferView 0, which has 48"),
    "gltf_accessor_out_of_range": (lambda t: _gltf(t, lambda d: d["meshes"][0]["primitives"][0].update(indices=9)),
                                   "mesh 0 primitive 0 indices refers to accessor 9, which does not exist (3 in the file)"),
    "gltf_mesh_out_of_range": (lambda t: _gltf(t, lambda d: d["nodes"][0].update(mesh=5)),
                               "node 0 refers to mesh 5, which does not exist (1 in the file)"),
    "gltf_material_out_of_range": (lambda t: _gltf(t, lambda d: d["meshes"][0]["primitives"][0].update(material=4)),
                                   "material refers to material 4, which does not exist (1 in the file)"),
    "gltf_not_base64": (lambda t: _gltf(t, lambda d: d["buffers"][0].update(uri="data:application/octet-stream;base64,@@@@@")),
                        "buffer 0: its data: URI is not base64"),
    "gltf_component_type": (lambda t: _gltf(t, lambda d: d["accessors"][0].update(componentType=1234)),
                            "accessor 0: componentType 1234 is not one of glTF's"),
    "gltf_node_translation": (lambda t: _gltf(t, lambda d: d["nodes"][0].update(translation=[1, 2])),
                              "node 0: translation [1, 2] is not 3 finite numbers"),
    "gltf_vertex_index_beyond": (lambda t: _gltf(t, indices=((0, 1, 2), (0, 2, 30))), "a face refers to vertex 30 of its 4"),
    "obj_index_beyond": (lambda t: _obj(t, QUAD_OBJ.replace("4/4", "9/4")), "line 9: 'f 1/1 2/2 3/3 9/4': vertex index 9 "
                                                                          "is beyond the file's 4 vertices"),
    "obj_uv_index_beyond": (lambda t: _obj(t, QUAD_OBJ.replace("4/4", "4/7")),
                            "texture coordinate (vt) index 7 is beyond the file's 4 texture coordinates"),
    "obj_index_zero": (lambda t: _obj(t, QUAD_OBJ.replace("1/1 ", "0/1 ")), "vertex index 0 (OBJ counts from 1)"),
    "obj_relative_before_first": (lambda t: _obj(t, QUAD_OBJ.replace("1/1 2/2 3/3 4/4", "-1 -2 -9")),
                                  "relative vertex index -9 is before the first (4 so far)"),
    "obj_index_not_a_number": (lambda t: _obj(t, QUAD_OBJ.replace("1/1 ", "a/1 ")), "'a' is not a vertex index"),
    "obj_vertex_not_numbers": (lambda t: _obj(t, QUAD_OBJ.replace("v 1 0 1", "v 1 zero 1")),
                               "line 3: 'v 1 zero 1' is not numbers"),
    "obj_nan_vertex": (lambda t: _obj(t, QUAD_OBJ.replace("v 1 0 1", "v nan 0 1")), "1 vertices are NaN or infinite"),
    "obj_no_faces": (lambda t: _obj(t, QUAD_OBJ.split("vt")[0]), "has no triangles (only 'q.obj' (points))"),
    # trimesh's KeyError alone ("cannot be read as a mesh (KeyError: 'y')") named no cause
    "ply_no_y": (lambda t: (t / "p.ply").write_text("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                                                   + PLY_FACES + "end_header\n0\n1\n2\n3 0 1 2\n") and t / "p.ply",
                 "p.ply: its vertices have no 'y' property (a PLY's vertex element needs x, y and z)"),
    "ply_no_faces": (lambda t: (t / "p.ply").write_text(PLY_HEAD + "end_header\n0 0 0\n1 0 0\n0 1 0\n") and t / "p.ply",
                     "has no triangles (only 'p.ply' (points))"),
    "ply_truncated": (lambda t: (t / "p.ply").write_text(PLY_HEAD + PLY_FACES + "end_header\n0 0 0\n1 0 0\n") and t / "p.ply",
                      "truncated: 2 of the 3 vertices and 0 of the 1 faces its header declares"),
    "toml_not_utf8": (lambda t: (t / "s.toml").write_bytes('name = "café"\n[[mesh]]\nprimitive = "plane"\n'.encode(
        "latin-1")) and t / "s.toml", "not UTF-8 text"),
}


@pytest.mark.parametrize("case", sorted(FAILS))
def test_broken_file_is_one_line_exit_2(tmp_path, capsys, case):
    import warnings

    make, needle = FAILS[case]
    path = make(tmp_path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert main(["info", str(path)]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and needle in err[0] and str(path) in err[0], err
    assert not caught, [str(w.message) for w in caught]  # (no warning before it either)
    assert not captured.out


CARRIES_ON = {  # case: (make(tmp_path) -> the file, what the one warning says, what the mesh then has)
    "mtl_missing": (lambda t: (t / "q.obj").write_text("mtllib gone.mtl\nusemtl a\n" + QUAD_OBJ) and t / "q.obj",
                    "material library 'gone.mtl' not found; using the default albedo", {"texture": None}),
    "map_kd_missing": (lambda t: _obj(t, mtl="map_Kd gone.png"), "map_Kd 'gone.png' not found; untextured", {"texture": None}),
    "kd_spectral": (lambda t: _obj(t, mtl="Kd spectral red.rfl"), "material 'a': Kd spectral (a spectral or CIE XYZ "
                    "colour) is not read: the albedo is as if the line were not there", {}),
    "tf_spectral": (lambda t: _obj(t, mtl="Tf spectral glass.rfl"), "material 'a': Tf spectral (a spectral or CIE XYZ "
                    "colour) is not read: the transmission filter is as if the line were not there", {}),
    "kd_xyz": (lambda t: _obj(t, mtl="Kd xyz 0.3 0.3 0.3"), "Kd xyz (a spectral or CIE XYZ colour) is not read", {}),
    # `d -halo F` (the MTL specification's opacity that depends on the view angle) was read as opaque
    "d_halo": (lambda t: _obj(t, mtl="d -halo 0.3"), "material 'a': d -halo (an opacity that depends on the view angle) "
               "is not applied: the opacity is 0.3 throughout", {"transmittance": [0.7, 0.7, 0.7]}),
    "d_over_one": (lambda t: _obj(t, mtl="d 1.5"), "material 'a': d 1.5 is outside 0..1: clamped to it", {"transmittance": None}),
    "tr_below_zero": (lambda t: _obj(t, mtl="Tr -0.2"), "material 'a': Tr -0.2 is outside 0..1: clamped to it",
                      {"transmittance": None}),
    # a Tf or Ke the renderer clamps (a filter over 1, an emission under 0) was clamped in silence
    "tf_over_one": (lambda t: _obj(t, mtl="Tf 2 0.5 -1\nillum 4"), "material 'a': Tf 2 0.5 -1 is outside 0..1 (a filter "
                    "passes at most what it receives): clamped to it", {"transmittance": [1.0, 0.5, 0.0]}),
    "ke_below_zero": (lambda t: _obj(t, mtl="Ke -1 2 2"), "material 'a': Ke -1 2 2 is below 0 (no surface emits less "
                      "than nothing): 0 there", {"emission": [0.0, 2.0, 2.0]}),
    "kd_over_one": (lambda t: _obj(t, mtl="Kd 2.0 -0.5 0.3"), "material 'a': Kd 2.0 -0.5 0.3 is outside 0..1 (a diffuse "
                    "albedo reflects at most what it receives): clamped to it", {"albedo": [1.0, 0.0, 0.3]}),
    "map_kd_garbage": (lambda t: _image(t / "c.png", broken="garbage") and _obj(t, mtl="map_Kd c.png"),
                       "map_Kd 'c.png' cannot be read (UnidentifiedImageError); untextured", {"texture": None}),
    "map_kd_truncated": (lambda t: _image(t / "c.png", broken="truncated") and _obj(t, mtl="map_Kd c.png"),
                         "its map_Kd image cannot be read (OSError: image file is truncated): drawn without it",
                         {"texture": None}),
    "map_d_garbage": (lambda t: _image(t / "c.png", broken="garbage") and _obj(t, mtl="map_d c.png"),
                      "map_d 'c.png' cannot be read (UnidentifiedImageError): drawn opaque", {"alpha_cutoff": None}),
    "bump_truncated": (lambda t: _image(t / "c.png", broken="truncated") and _obj(t, mtl="bump c.png"),
                       "bump 'c.png' cannot be read (OSError): no normal map", {"height_map": None}),
    "gltf_image_missing": (lambda t: _gltf(t, lambda d: d["images"][0].update(uri="gone.png")),
                           "image 0 ('gone.png') cannot be read (FileNotFoundError): 'm' drawn without it", {"texture": None}),
    "gltf_image_truncated": (lambda t: _gltf(t) and _image(t / "c.png", broken="truncated") and t / "f.gltf",
                             "image 0 ('c.png') cannot be read (OSError): 'm' drawn without it", {"texture": None}),
    "gltf_texture_out_of_range": (lambda t: _gltf(t, lambda d: d["materials"][0]["pbrMetallicRoughness"][
        "baseColorTexture"].update(index=3)), "its baseColorTexture refers to texture 3 (1 in the file), which does not "
                                              "exist: drawn without it", {"texture": None}),
    "gltf_image_view_out_of_range": (lambda t: _gltf(t, lambda d: d["images"][0].update(bufferView=9, uri=None)),
                                     "image 0 ('bufferView 9') cannot be read", {"texture": None}),
    "gltf_light_not_numbers": (lambda t: _gltf(t, lambda d: _light(d, {"type": "point", "intensity": "bright"})),
                               "glTF light 0: its intensity \"bright\" is not a finite number: left out", {}),
}


def _light(doc, light):
    doc["extensions"] = {"KHR_lights_punctual": {"lights": [light]}}
    doc["nodes"].append({"extensions": {"KHR_lights_punctual": {"light": 0}}, "translation": [0, 2, 0]})
    doc["scenes"][0]["nodes"].append(1)


@pytest.mark.parametrize("case", sorted(CARRIES_ON))
def test_broken_texture_or_light_warns_and_the_rest_is_read(tmp_path, capsys, case):
    import warnings

    from app.scene import load_scene

    make, needle, mesh = CARRIES_ON[case]
    path = make(tmp_path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert main(["info", str(path)]) == 0
        m = load_scene(path).meshes[0]
    msgs = [str(w.message) for w in caught]
    assert len(msgs) == 2 and msgs[0] == msgs[1] and needle in msgs[0], msgs  # (once for info, once here)
    assert not capsys.readouterr().err
    for key, value in mesh.items():
        if value is None:
            assert getattr(m, key) is None, key
        else:  # (8-bit colours: within a step)
            assert np.allclose(getattr(m, key), value, atol=1 / 255), (key, getattr(m, key))


def test_a_kd_before_any_material_is_passed_over(tmp_path):
    """trimesh reads a Kd before the first newmtl as no material's: no error naming material None."""
    import warnings

    from app.scene import load_scene

    (tmp_path / "q.mtl").write_text("Kd nan 2 0\nnewmtl a\nKd 0.5 0.5 0.5\n")
    (tmp_path / "q.obj").write_text("mtllib q.mtl\nusemtl a\n" + QUAD_OBJ)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        scene = load_scene(tmp_path / "q.obj")
    assert np.allclose(scene.meshes[0].albedo, 0.5, atol=1 / 255)
