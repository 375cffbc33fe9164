"""--camera-position / --camera-target / --camera-up / --fov: a view instead of the scene's, for
capture, reference and view (the viewer's C key copies its view as these flags: test_viewer.py)."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from app.cli import build_parser, camera_flags, camera_overrides, main, with_camera
from app.scene import load_scene
from conftest import PLANE_AND_BOX, write_scene

BODY = """\
name = "flags"
[camera]
position = {position}
target = {target}
up = [0.0, 1.0, 0.0]
fov_y = {fov}
""" + PLANE_AND_BOX.replace("{", "{{").replace("}", "}}")
SIZE = ["--width", "64", "--height", "48", "--vpls", "32", "--rsm-size", "32", "--shadow-size", "256"]


def test_flags_give_the_image_of_a_scene_file_with_that_camera(tmp_path):
    home = write_scene(tmp_path, BODY.format(position="[0.0, 1.5, 3.0]", target="[0.0, 0.3, 0.0]", fov=45.0), "home.toml")
    moved = write_scene(tmp_path, BODY.format(position="[2.0, 1.0, 1.5]", target="[0.2, 0.4, -0.1]", fov=60.0), "moved.toml")
    a, b, c = tmp_path / "a.png", tmp_path / "b.png", tmp_path / "c.png"
    assert main(["capture", str(home), "--out", str(a), *SIZE, "--camera-position", "2,1,1.5",
                 "--camera-target", "0.2, 0.4, -0.1", "--fov", "60"]) == 0
    assert main(["capture", str(moved), "--out", str(b), *SIZE]) == 0
    assert main(["capture", str(home), "--out", str(c), *SIZE]) == 0
    img_a, img_b, img_c = (np.asarray(Image.open(p), np.int16) for p in (a, b, c))
    assert np.array_equal(img_a, img_b)
    assert np.abs(img_a - img_c).mean() > 5  # and it is another view than the file's


def test_flags_round_trip_and_keep_what_is_not_given(tmp_path):
    scene = load_scene(write_scene(tmp_path, BODY.format(position="[0.0, 1.5, 3.0]", target="[0.0, 0.3, 0.0]",
                                                          fov=45.0)))
    moved = with_camera(scene, {"position": np.array([1.0, 2.0, 3.0])})
    np.testing.assert_allclose(moved.camera.target, [0.0, 0.3, 0.0])  # the file's target kept
    assert moved.camera.fov_y == 45.0 and scene.camera.position[2] == 3.0  # the loaded scene untouched
    args = build_parser().parse_args(["capture", "x", "--out", "y.png", *camera_flags(moved.camera).split()])
    again = with_camera(scene, camera_overrides(args)).camera
    for k in ("position", "target", "up"):
        np.testing.assert_allclose(getattr(again, k), getattr(moved.camera, k), rtol=1e-6)
    assert again.fov_y == pytest.approx(moved.camera.fov_y)


@pytest.mark.parametrize("argv, words", [
    (["--fov", "0.5"], "outside 1..179"),
    (["--camera-position", "1,2"], "three finite numbers"),
    (["--camera-target", "1,nan,2"], "three finite numbers"),
    (["--camera-position", "0,0.4,0", "--camera-target", "0,0.4,0"], "the same point"),
    (["--camera-position", "0,3,0", "--camera-target", "0,0,0"], "the scene's up [0, 1, 0]: parallel to the view"),
    (["--camera-position", "0,3,0", "--camera-target", "0,0,0", "--camera-up", "0,-1,0"], "--camera-up: parallel"),
    # the zero vector was said to be "parallel to the view direction"
    (["--camera-up", "0,0,0"], "--camera-up '0,0,0': the zero vector, which points nowhere"),
    (["--camera-position", "0,3,0", "--camera-target", "0,0,0", "--camera-up", "0,-0,0"], "the zero vector"),
    (["--frames", "3", "--fov", "40"], "one view"),
    # a sequence takes no camera flags: said before how these could not look
    (["--frames", "3", "--camera-position", "0,1,0", "--camera-target", "0,1,0"], "one view; a sequence follows"),
])
def test_bad_camera_flags_are_refused_in_one_line(argv, words, tmp_path, capsys):
    scene = write_scene(tmp_path, BODY.format(position="[0.0, 1.5, 3.0]", target="[0.0, 0.3, 0.0]", fov=45.0))
    out = tmp_path / "x.png"
    assert main(["capture", str(scene), "--out", str(out), *SIZE, *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err
    assert not out.exists()


@pytest.mark.parametrize("command", [["capture", "building", "--out", "x.png"], ["reference", "building", "--out", "x.npy"],
                                     ["view", "building"]])
def test_a_view_that_cannot_look_is_refused_before_the_scene_loads(command, tmp_path, monkeypatch, capsys):
    """Position, target (and up) all given say alone that the camera cannot look: refused before
    the scene's meshes load (they were loaded first, seconds for a large scene)."""
    import app.capture
    import app.scene

    for module in (app.scene, app.capture):
        monkeypatch.setattr(module, "load_scene", lambda *a: pytest.fail("loaded the scene before refusing"))
    monkeypatch.chdir(tmp_path)
    for flags, words in ((["--camera-position", "0,0.4,0", "--camera-target", "0,0.4,0"],
                          "--camera-position and --camera-target: the same point"),
                         (["--camera-position", "0,3,0", "--camera-target", "0,0,0", "--camera-up", "0,-1,0"],
                          "--camera-up: parallel to the view direction")):
        assert main([*command, *flags]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and words in err[0], err
    assert not list(tmp_path.iterdir())


def test_reference_takes_the_flags_too(tmp_path):
    pytest.importorskip("mitsuba")
    home = write_scene(tmp_path, BODY.format(position="[0.0, 1.5, 3.0]", target="[0.0, 0.3, 0.0]", fov=45.0), "home.toml")
    moved = write_scene(tmp_path, BODY.format(position="[2.0, 1.0, 1.5]", target="[0.2, 0.4, -0.1]", fov=60.0), "moved.toml")
    size = ["--width", "32", "--height", "24", "--spp", "2", "--quiet"]
    a, b = tmp_path / "a.npy", tmp_path / "b.npy"
    assert main(["reference", str(home), "--out", str(a), *size, "--camera-position", "2,1,1.5",
                 "--camera-target", "0.2,0.4,-0.1", "--fov", "60"]) == 0
    assert main(["reference", str(moved), "--out", str(b), *size]) == 0
    np.testing.assert_array_equal(np.load(a), np.load(b))


def _open_box_obj(open_z: float) -> str:
    """A unit box without its face at z = open_z, each face wound to face into the box (as a
    room's walls are)."""
    v = [(x, y, z) for x in (0, 1) for y in (0, 1) for z in (0, 1)]
    idx = {p: i + 1 for i, p in enumerate(v)}
    faces = []
    for axis in range(3):
        for side in (0, 1):
            if axis == 2 and side == open_z:
                continue
            quad = [p for p in v if p[axis] == side]
            quad = [quad[0], quad[1], quad[3], quad[2]]  # around the face
            n = np.cross(np.subtract(quad[1], quad[0]), np.subtract(quad[2], quad[0]))
            if np.dot(n, np.subtract((0.5, 0.5, 0.5), quad[0])) < 0:  # (facing out: turned in)
                quad = quad[::-1]
            faces.append("f " + " ".join(str(idx[p]) for p in quad))
    return "".join(f"v {x} {y} {z}\n" for x, y, z in v) + "\n".join(faces) + "\n"


@pytest.mark.parametrize("open_z, side", [(0, -1.0), (1, 1.0)])
def test_a_bare_box_open_on_one_side_is_framed_from_that_side(tmp_path, open_z, side):
    """A box open toward -Z (the Embree Cornell box: its camera at z < 0) was framed from +Z,
    which showed the back of its closed far wall; a box open toward +Z, and a closed one, as
    before."""
    from app.scene import frame_bounds

    (tmp_path / "box.obj").write_text(_open_box_obj(open_z))
    scene = load_scene(tmp_path / "box.obj")
    assert np.sign(scene.camera.position[2] - 0.5) == side
    lo, hi = scene.bounds
    assert frame_bounds(lo, hi).position[2] > 0.5  # (no meshes: +Z)
    (tmp_path / "closed.obj").write_text(_open_box_obj(-1))
    assert load_scene(tmp_path / "closed.obj").camera.position[2] > 0.5


def test_a_scene_file_without_a_camera_frames_a_box_open_toward_minus_z_from_there(tmp_path):
    """A scene file without [camera] gets a bare file's framed camera, its -Z choice too (the
    docs said only 'framed on the meshes' bounds')."""
    (tmp_path / "box.obj").write_text(_open_box_obj(0))
    scene = load_scene(write_scene(tmp_path, 'name = "open"\n[[mesh]]\nfile = "box.obj"\n'))
    assert scene.camera.position[2] < 0.5


def test_scene_without_a_camera_is_framed_on_its_bounds(tmp_path, render):
    """No [camera]: the camera a bare mesh file gets, framed on the meshes' bounds: the corners of
    the bounds project into the frame, the box at the centre is seen."""
    from app.scene import frame_bounds

    scene = load_scene(write_scene(tmp_path, 'name = "nocam"\n' + PLANE_AND_BOX))
    lo, hi = scene.bounds
    want = frame_bounds(lo, hi)
    np.testing.assert_allclose(scene.camera.position, want.position)
    np.testing.assert_allclose(scene.camera.target, (lo + hi) / 2)
    f = render(tmp_path / "scene.toml", width=64, height=48, indirect=False, ao=False)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    uv = f.view.project(corners, 64, 48)
    assert np.all((uv >= 0) & (uv <= [64, 48])), uv  # the whole scene in the frame
    assert f.read("gbuf_position")[24, 32, 3] > 0  # the box in the middle


def test_settings_flags_round_trip():
    """settings_flags is settings_from_args in reverse for every field that has a flag; the others
    are named (the viewer's C key prints them)."""
    from app.cli import SETTING_FLAGS, settings_flags, settings_from_args
    from app.settings import Settings

    s = Settings(width=200, height=100, dome_lights=8, shadow_size=512, direct=False, spot_shadows=True,
                 area_lights=4, light_culling=False, indirect=False, vpls=77, vpl_seed=3, rsm_size=64,
                 rsm_cache=False, rsm_budget=2, vpl_eps=0.125, gather_points=2, shading="pixel", tile=16,
                 block_sky=False, edge_aa=False, ao=False, ao_radius=0.25, ao_resolution="half", exposure=-1.5,
                 tone_map="reinhard", anisotropy=1, ao_strength=3.0)
    flags, unflagged = settings_flags(s)
    args = build_parser().parse_args(["capture", "x", "--out", "y.png", *flags])
    import dataclasses

    assert settings_from_args(args) == dataclasses.replace(s, ao_strength=Settings().ao_strength)
    assert unflagged == ["ao_strength = 3.0"]
    assert settings_flags(Settings()) == ([], [])
    assert set(SETTING_FLAGS) <= {f.name for f in dataclasses.fields(Settings)}


def test_negative_coordinates_after_a_space(tmp_path):
    """`--camera-position -1.5,0.3,2` (as README writes the flags, and as the viewer's C key copies
    a view left of the origin) was refused by argparse, which took the value for an option:
    'argument --camera-position: expected one argument'."""
    args = build_parser().parse_args(["capture", "x", "--out", "y.png", "--camera-position", "-1.5,0.3,2",
                                      "--camera-target", "-.5,-1e-3,-2", "--camera-up", "-0,1,0", "--exposure", "-2"])
    cam = camera_overrides(args)
    np.testing.assert_allclose(cam["position"], [-1.5, 0.3, 2.0])
    np.testing.assert_allclose(cam["target"], [-0.5, -1e-3, -2.0])
    assert args.exposure == -2.0
    scene = load_scene(write_scene(tmp_path, BODY.format(position="[0.0, 1.5, 3.0]", target="[0.0, 0.3, 0.0]", fov=45.0)))
    moved = with_camera(scene, {"position": np.array([-2.0, 1.0, -1.5]), "target": np.array([-0.2, -0.4, 0.1])})
    again = build_parser().parse_args(["capture", "x", "--out", "y.png", *camera_flags(moved.camera).split()])
    np.testing.assert_allclose(camera_overrides(again)["position"], [-2.0, 1.0, -1.5])


@pytest.mark.parametrize("off", [0.5, 0.2, 0.05, 1e-4])
def test_a_camera_a_little_off_straight_down_keeps_its_ups_side_of_the_image(off):
    """look_at made up an up (+Z) for any view within 2.6 degrees of the up, where the loader and
    the camera flags take the camera: from 5 m above, 0.2 m off to +z, the default up gave an
    image upside down against 0.5 m off. Now only an up parallel to the view (which they refuse)
    gets one: the image's top is toward -z (the up's side of the view) at every offset."""
    from app.camera import look_at

    image_up = look_at([0.0, 5.0, off], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0])[1, :3]
    assert image_up[2] < -0.99, image_up


def test_the_flags_of_a_camera_far_out_keep_its_place_to_a_tenth_of_a_millimetre():
    # 6 significant digits (the viewer's C key) put a camera 2e5 m out in a 10 m room up to half a
    # metre off, and its view direction (target - position, 3.7 m) here 11.5 degrees off
    from app.scene import Camera
    cam = Camera(np.array([200005.37, 1.64, 200020.44]), np.array([200002.21, 1.02, 200018.61]),
                 np.array([0.0, 1.0, 0.0]), 40.0)
    args = build_parser().parse_args(["capture", "x", "--out", "y.png", *camera_flags(cam).split()])
    got = camera_overrides(args)
    np.testing.assert_allclose(got["position"], cam.position, rtol=0, atol=1e-4)
    np.testing.assert_allclose(got["target"], cam.target, rtol=0, atol=1e-4)
    near = Camera(np.array([-1.5, 0.3, 2.0]), np.array([0.25, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), 39.3)
    assert camera_flags(near) == "--camera-position -1.5,0.3,2 --camera-target 0.25,0,0 --camera-up 0,1,0 --fov 39.3"


def test_the_camera_table_the_c_key_prints_keeps_a_camera_far_out(tmp_path, capsys):
    # Beside the flags, C prints the view's [camera] table for the scene file; it had 6 significant
    # digits, which put a camera 2e5 m out in a 10 m room up to half a metre off (the flags were
    # fixed to a tenth of a millimetre, the table pasted into the file was not)
    from types import SimpleNamespace

    from app.scene import Camera
    from app.settings import Settings
    from app.viewer import Viewer

    cam = Camera(np.array([200005.37, 1.64, 200020.44]), np.array([200002.21, 1.02, 200018.61]),
                 np.array([0.0, 1.0, 0.0]), 40.0)
    scene = SimpleNamespace(source=None, name="far", sun=None)
    viewer = SimpleNamespace(controller=SimpleNamespace(camera=lambda: cam), settings=Settings(), scene=scene,
                             glfw=SimpleNamespace(set_clipboard_string=lambda window, text: None), window=None,
                             frame=SimpleNamespace(scene=scene), _sun_home=None, _dropped_sky=None,
                             _say=lambda text: None)
    Viewer.copy_camera(viewer)
    table = capsys.readouterr().out.split("\n", 1)[1]
    assert table.startswith("[camera]\n"), table
    got = load_scene(write_scene(tmp_path, table + PLANE_AND_BOX)).camera
    for k in ("position", "target", "up"):
        np.testing.assert_allclose(getattr(got, k), getattr(cam, k), rtol=0, atol=1e-4)
    assert got.fov_y == pytest.approx(cam.fov_y)
