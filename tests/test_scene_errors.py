"""Bad input: one line naming the file and the key, exit status 2, no traceback, no output file."""

from __future__ import annotations

import subprocess
import sys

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
    "no_faces": (GOOD_HEAD + '[[mesh]]\nfile = "pts.obj"\n', {"pts.obj": "v 0 0 0\nv 1 0 0\nv 0 1 0\n"}, ["mesh[0].file", "no"]),
    "negative_irradiance": (GOOD_HEAD + PLANE + "[sun]\ndirection = [0, 1, 0]\nirradiance = [1.0, -2.0, 1.0]\n", {}, ["sun.irradiance", "below 0"]),
    "zero_byte_mesh": (GOOD_HEAD + '[[mesh]]\nfile = "empty.glb"\n', {"empty.glb": ""}, ["mesh[0].file", "empty"]),
    "directory_as_mesh": (GOOD_HEAD + '[[mesh]]\nfile = "adir"\n', {"adir/": None}, ["mesh[0].file", "directory"]),
    "beam_over_cutoff": (GOOD_HEAD + PLANE + "[[spot]]\nposition=[0,2,0]\ndirection=[0,-1,0]\nintensity=[1,1,1]\ncutoff_deg=20.0\nbeam_deg=30.0\n", {}, ["spot[0].beam_deg"]),
    "ao_radius_zero": (GOOD_HEAD + PLANE + "[ao]\nradius = 0.0\n", {}, ["ao.radius", "below"]),
    "ao_unknown_key": (GOOD_HEAD + PLANE + "[ao]\nstrength = 2.0\n", {}, ["ao.strength", "unknown key"]),
    "broken_glb": (GOOD_HEAD + '[[mesh]]\nfile = "broken.glb"\n', {"broken.glb": "glTF this is not"}, ["mesh[0].file", "cannot be read"]),
    "point_negative": (GOOD_HEAD + PLANE + "[[point]]\nposition=[0,2,0]\nintensity=[1,-1,1]\n", {}, ["point[0].intensity", "below 0"]),
    "bump_depth_negative": (GOOD_HEAD + PLANE + "bump_depth = -0.01\n", {}, ["mesh[0].bump_depth", "below"]),
    "bump_depth_text": (GOOD_HEAD + PLANE + 'bump_depth = "deep"\n', {}, ["mesh[0].bump_depth"]),
    "point_unknown_key": (GOOD_HEAD + PLANE + "[[point]]\nposition=[0,2,0]\nintensity=[1,1,1]\nradius=0.1\n", {},
                          ["point[0].radius", "unknown key"]),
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


def test_zero_byte_scene_file(tmp_path, capsys):
    p = tmp_path / "empty.toml"
    p.write_text("")
    assert main(["capture", str(p), "--out", str(tmp_path / "o.png")]) == 2
    assert "empty" in capsys.readouterr().err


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
