"""`radiance view`: camera control (no GL), and under Xvfb the window, panel, input and resizes.

The window tests run in child processes: a glfw window makes its own GL context current, and the
session's EGL context (conftest `ctx`) must stay the current one in this process. The child
`python tests/test_viewer.py worker SCENE DIR` drives one Viewer through its input handlers and
prints what it measured as JSON; the tests below assert on that.
"""

from __future__ import annotations

import contextlib
import json
import math
import operator
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from app.errors import UserError  # noqa: E402
from app.scene import Camera  # noqa: E402
from app.viewer_input import FLY, ORBIT, CameraController, CameraPath  # noqa: E402
from conftest import PLANE_AND_BOX  # noqa: E402

SCENE = """\
name = "viewer_test"
[camera]
position = [0.0, 1.2, 3.0]
target = [0.0, 0.4, 0.0]
fov_y = 45.0
""" + PLANE_AND_BOX


# ------------------------------------------------------------------------------------------
# The camera controller, without a window


def test_the_panels_fps_line_before_a_frame_is_timed():
    """No frame timed yet (the first frames compiled shaders) read "0.0 FPS   0.0 ms/frame"."""
    from app.viewer import fps_text

    assert fps_text(0.0, 0.0) == "FPS: not timed yet"
    assert fps_text(4.0, 250.0) == "4.0 FPS   250.0 ms/frame"


def _controller():
    home = Camera(np.array([0.0, 1.0, 5.0]), np.array([0.0, 1.0, 0.0]), np.array([0.0, 1.0, 0.0]), 40.0)
    return CameraController(home, pivot=[0.0, 1.0, 0.0], scene_radius=2.0, speed=1.5)


def test_w_moves_forward_by_speed_times_dt():
    c = _controller()
    c.press("forward")
    c.update(0.2)
    np.testing.assert_allclose(c.position, [0.0, 1.0, 5.0 - 1.5 * 0.2], atol=1e-12)
    c.release("forward")
    c.update(0.2)
    np.testing.assert_allclose(c.position, [0.0, 1.0, 5.0 - 1.5 * 0.2], atol=1e-12)


@pytest.mark.parametrize("action, delta", [
    ("back", [0, 0, 1]), ("left", [-1, 0, 0]), ("right", [1, 0, 0]), ("up", [0, 1, 0]), ("down", [0, -1, 0]),
])
def test_each_move_key_goes_its_way(action, delta):
    c = _controller()
    c.press(action)
    c.update(0.5)
    np.testing.assert_allclose(c.position - [0.0, 1.0, 5.0], np.array(delta) * 1.5 * 0.5, atol=1e-12)


def test_shift_is_faster_and_diagonals_are_not():
    c = _controller()
    c.press("forward")
    c.press("fast")
    c.update(0.1)
    assert np.linalg.norm(c.position - [0.0, 1.0, 5.0]) == pytest.approx(1.5 * 4 * 0.1)
    c = _controller()
    c.press("forward")
    c.press("right")
    c.update(0.1)
    assert np.linalg.norm(c.position - [0.0, 1.0, 5.0]) == pytest.approx(1.5 * 0.1)


def test_movement_is_frame_rate_independent():
    a, b = _controller(), _controller()
    for c in (a, b):
        c.look(37.0, -12.0)  # an oblique view so every axis moves
        for act in ("forward", "left", "up", "fast"):
            c.press(act)
    a.update(0.01)
    a.update(0.01)
    b.update(0.02)
    np.testing.assert_allclose(a.position, b.position, atol=1e-12)
    assert not np.allclose(a.position, [0.0, 1.0, 5.0])
    many = _controller()
    for act in ("forward", "left"):
        many.press(act)
    for _ in range(100):
        many.update(0.001)
    one = _controller()
    for act in ("forward", "left"):
        one.press(act)
    one.update(0.1)
    np.testing.assert_allclose(many.position, one.position, atol=1e-9)


def test_mouse_look_turns_right_and_up_and_stops_at_the_pole():
    c = _controller()
    f0, r0 = c.forward.copy(), c.right.copy()
    c.look(100.0, 0.0)  # mouse right: turn right
    assert math.acos(np.clip(np.dot(f0, c.forward), -1, 1)) == pytest.approx(100 * c.look_sensitivity)
    assert np.dot(c.forward, r0) > 0
    np.testing.assert_allclose(c.position, [0.0, 1.0, 5.0])
    c = _controller()
    c.look(0.0, -50.0)  # mouse up (y decreases): look up
    assert c.pitch() == pytest.approx(50 * c.look_sensitivity)
    c.look(0.0, -100000.0)
    assert c.pitch() == pytest.approx(math.radians(89.0))
    assert np.isfinite(c.forward).all()


def test_orbit_turns_about_the_pivot_and_keeps_looking_at_it():
    c = _controller()
    assert c.toggle_mode() == ORBIT
    pivot = np.array([0.0, 1.0, 0.0])
    d0 = np.linalg.norm(c.position - pivot)
    c.orbit(50.0, 0.0)
    assert np.linalg.norm(c.position - pivot) == pytest.approx(d0)
    yaw = math.atan2(c.position[0], c.position[2])
    assert abs(yaw) == pytest.approx(50 * c.orbit_sensitivity)
    np.testing.assert_allclose(c.forward, (pivot - c.position) / d0, atol=1e-12)
    c.orbit(0.0, 40.0)  # drag down: the camera rises over the pivot
    assert c.position[1] > 1.0
    assert np.linalg.norm(c.position - pivot) == pytest.approx(d0)
    np.testing.assert_allclose(c.forward, (pivot - c.position) / d0, atol=1e-9)
    c.scroll(1.0)  # zoom toward the pivot
    assert np.linalg.norm(c.position - pivot) == pytest.approx(d0 * 0.9)
    c.press("forward")
    before = c.position.copy()
    c.update(1.0)  # keys do not fly in orbit mode
    np.testing.assert_allclose(c.position, before)


def test_scroll_scales_fly_speed_tab_toggles_r_resets():
    c = _controller()
    c.scroll(2.0)
    assert c.speed == pytest.approx(1.5 * 1.25 ** 2)
    c.scroll(-1e6)
    assert c.speed > 0
    assert c.toggle_mode() == ORBIT and c.toggle_mode() == FLY
    c.press("forward")
    c.update(1.0)
    c.look(300.0, 80.0)
    c.reset()
    np.testing.assert_allclose(c.position, [0.0, 1.0, 5.0])
    np.testing.assert_allclose(c.forward, [0.0, 0.0, -1.0], atol=1e-15)
    assert c.speed == 1.5
    cam = c.camera()
    np.testing.assert_allclose(cam.target, [0.0, 1.0, 0.0], atol=1e-12)
    assert cam.fov_y == 40.0


def test_camera_path_round_trip_and_interpolation(tmp_path):
    p = CameraPath(scene="x")
    p.add(10.0, Camera(np.array([0.0, 0, 0]), np.array([0.0, 0, -1]), np.array([0.0, 1, 0]), 50.0))
    p.add(12.0, Camera(np.array([2.0, 0, 0]), np.array([2.0, 0, -1]), np.array([0.0, 1, 0]), 50.0))
    f = tmp_path / "path.json"
    p.save(f)
    q = CameraPath.load(f)
    assert len(q) == 2 and q.duration == pytest.approx(2.0) and q.fov_y == 50.0
    np.testing.assert_allclose(q.at(0.5).position, [0.5, 0, 0])
    np.testing.assert_allclose(q.at(99).position, [2.0, 0, 0])
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"samples": [{"t": 0, "position": [0, 0], "target": [0, 0, 1]}]}))
    with pytest.raises(UserError, match=r"bad.json: samples\[0\].position"):
        CameraPath.load(bad)
    bad.write_text("{")
    with pytest.raises(UserError, match="not a JSON camera path"):
        CameraPath.load(bad)


# ------------------------------------------------------------------------------------------
# The panel's sliders against the flags


def test_the_panels_re_rendered_line_counts_lights_against_the_budget():
    """The panel said "RSMs rendered this frame: 3" of one area-light sample at --rsm-budget 1
    (its hemicube's 3 tiles), which read as the budget broken. Now it says lights, with the
    tiles and maps beside them, and the budget the lights are held to."""
    from app.settings import Settings
    from app.viewer import rerendered_text

    counters = {"rsm_rendered": 3, "rsm_lights_rendered": 1, "shadow_rendered": 5, "shadow_lights_rendered": 1,
                "lights_rendered": 1}
    assert rerendered_text(counters, Settings(rsm_budget=1)) == \
        "re-rendered: 1 light (RSMs of 1: 3 tiles; shadow maps of 1: 5 maps); budget 1 light"
    # one plan for both kinds: a spot without shadows among the lights the budget took, 3 left
    counters = {"rsm_rendered": 2, "rsm_lights_rendered": 2, "shadow_rendered": 1, "shadow_lights_rendered": 1,
                "lights_rendered": 2, "stale_lights": 3}
    assert rerendered_text(counters, Settings(rsm_budget=2)) == \
        "re-rendered: 2 lights (RSMs of 2: 2 tiles; shadow maps of 1: 1 map); budget 2 lights, 3 lights left stale"
    assert rerendered_text({}, Settings(rsm_cache=False)).endswith("; pool off: every light")


def test_a_camera_path_that_is_a_directory_is_said_to_be_one(tmp_path):
    """`--camera-path DIR` said 'camera path file not found' of a directory that is there."""
    with pytest.raises(UserError, match=r": is a directory, not a camera path file$"):
        CameraPath.load(tmp_path)
    with pytest.raises(UserError, match=r": camera path file not found$"):
        CameraPath.load(tmp_path / "missing.json")


def _flagged_sliders():
    from app.cli import SETTING_FLAGS
    from app.viewer import _widget_table

    table = _widget_table()
    return [n for n in SETTING_FLAGS if n in table and table[n][1] in
            ("dome", "gather", "int", "int_log", "float", "float_log", "exposure")]


@pytest.mark.parametrize("name", _flagged_sliders())
def test_panel_sliders_reach_what_the_flags_take(name):
    """Each end of a setting's slider is a value its flag takes; where the flag's range is
    bounded on a side (--exposure -30..30, --vpls 1..4096), the slider reaches the bound; where
    it is not (--vpl-eps any > 0, --rsm-budget any >= 1), Ctrl+click types the value (imgui
    clamps typed values only with AlwaysClamp, tested under Xvfb below)."""
    from app.settings import Settings
    from app.viewer import _widget_table

    kind, (lo, hi) = _widget_table()[name][1:]

    def takes(v) -> bool:
        try:
            Settings().with_(**{name: v})
        except UserError:
            return False
        return True

    ints = kind in ("dome", "gather", "int", "int_log")
    step = 1 if ints else 1e-6 * max(1.0, abs(lo), abs(hi))
    assert takes(lo) and takes(hi), (lo, hi)
    far_above, far_below = 10 ** 9, (lo / 1e6 if lo > 0 and not ints else lo - 10 ** 9)
    if not takes(far_above):  # bounded above: the slider's end is the bound
        assert not takes(hi + step), f"{name}: the flag takes {hi + step}, the slider ends at {hi}"
    if not takes(far_below):
        assert not takes(lo - step), f"{name}: the flag takes {lo - step}, the slider starts at {lo}"


def test_refine_slider_is_the_flags_range(capsys):
    """--refine and --render-scale are checked by one function, out_of_range, in one message: on
    the command line, and in the panel (set_refine, set_render_scale: "refine: 5000 is outside
    0..4096" in test_panel_keeps_values_beyond_its_sliders_and_types_them)."""
    from app.cli import main
    from app.viewer import REFINE_RANGE, RENDER_SCALE, out_of_range

    assert REFINE_RANGE == (0, 4096) and RENDER_SCALE == (0.25, 1.0)
    assert out_of_range(0, REFINE_RANGE) is None and out_of_range(4096, REFINE_RANGE) is None
    for argv, needle in ((["--refine", "4097"], "--refine: 4097 is outside 0..4096"),
                         (["--refine", "-1"], "--refine: -1 is outside 0..4096"),
                         (["--refine", "1234567"], "--refine: 1234567 is outside 0..4096"),
                         (["--render-scale", "0.1"], "--render-scale: 0.1 is outside 0.25..1"),
                         (["--render-scale", "1.0000001"], "--render-scale: 1.0000001 is outside 0.25..1")):
        assert main(["view", "cornell", *argv, "--frames", "1"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and needle in err[0], err


# ------------------------------------------------------------------------------------------
# No display


def test_no_display_says_so_and_exits_2(monkeypatch, capsys, tmp_path):
    from app.cli import main

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    scene = tmp_path / "s.toml"
    scene.write_text(SCENE)
    assert main(["view", str(scene), "--frames", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "no display" in err[0] and "radiance capture" in err[0]


def test_the_viewers_message_line_is_one_line(capsys):
    """The panel's message line (and stderr's for an error): a file's name with a newline in it
    (`open failed ... a<newline>b.obj: ...`, a dropped file's) split it; it is printed with its
    control characters escaped (scene.printable), UTF-8 letters as they are."""
    from types import SimpleNamespace

    from app.viewer import Viewer

    v = SimpleNamespace()
    Viewer._say(v, "reload failed, the last good scene stays: a\nb_\u00e4.obj: has no triangles", error=True)
    assert v.message == "reload failed, the last good scene stays: a\\nb_\u00e4.obj: has no triangles"
    assert capsys.readouterr().err == f"radiance view: {v.message}\n"


@pytest.mark.parametrize("given", ["cornell", "file"])
def test_c_names_a_built_in_scene_by_its_name(given, tmp_path, capsys):
    """C's command for a built-in scene said `radiance capture /.../scenes/cornell.toml`, the
    package's path on this machine (a command for a notes file or another machine: `cornell`); a
    scene file of the user's stays its path."""
    from types import SimpleNamespace

    from app.scene import load_scene
    from app.settings import Settings
    from app.viewer import Viewer

    path = "cornell"
    if given == "file":
        path = str(tmp_path / "cornell.toml")  # (a name of a built-in's, all the same)
        Path(path).write_text(SCENE)
    scene = load_scene(path)
    v = SimpleNamespace(scene=scene, controller=SimpleNamespace(camera=lambda: scene.camera),
                        settings=Settings(width=128, height=96), window=None, _sun_home=None, _dropped_sky=None,
                        glfw=SimpleNamespace(set_clipboard_string=lambda window, text: None),
                        frame=SimpleNamespace(scene=SimpleNamespace(sun=None)), _say=lambda text: None)
    command = Viewer.copy_camera(v)
    assert command.startswith(f"radiance capture {path} --out {scene.name}.png "), command
    assert capsys.readouterr().out.startswith(command + "\n")


def test_a_dropped_map_that_is_not_there_is_said_without_errno(tmp_path):
    """A map gone before it was read said `missing.hdr: [Errno 2] No such file or directory:
    '/full/path/missing.hdr'`, the path twice; now the name and the reason."""
    from app.viewer import read_sky

    with pytest.raises(UserError) as e:
        read_sky(tmp_path / "missing.hdr")
    assert str(e.value) == "missing.hdr: No such file or directory", str(e.value)


@pytest.mark.parametrize("there", ["folder", "file"])
def test_c_gives_a_built_ins_path_where_its_name_here_is_another_file(there, tmp_path, monkeypatch):
    """C's `radiance capture cornell`, run where a folder or file named `cornell` is, read that
    (`cornell: is a directory, not a scene file`): there the built-in's path is given."""
    from app.scene import load_scene, resolve_scene_path, scene_argument

    scene = load_scene("cornell")
    monkeypatch.chdir(tmp_path)
    assert scene_argument(scene) == "cornell"
    if there == "folder":
        (tmp_path / "cornell").mkdir()
    else:
        (tmp_path / "cornell").write_text("")
    given = scene_argument(scene)
    assert given != "cornell" and resolve_scene_path(given).resolve() == Path(scene.source).resolve(), given


def test_the_exit_line_of_one_frame_says_one_frame():
    """`radiance view cornell --frames 1` ended with '128x96, 1 frames, mean ...'."""
    from app.viewer import Summary

    one = Summary("cornell", (128, 96), [0.5], "a renderer", True).line()
    assert ", 1 frame, mean 2.00 FPS (500.0 ms/frame over frame 1)" in one, one
    assert ", 3 frames, " in Summary("cornell", (128, 96), [0.5, 0.1, 0.1], "a renderer", True).line()


def test_the_sessions_frame_record_takes_16_bytes_a_frame():
    """The viewer keeps every frame's wall and CPU seconds of the session for the exit line:
    two lists of floats took ~64 bytes a frame (~14 MB an hour at 60 FPS, ~350 MB over a day
    left open); now two arrays of doubles, 16, and the exit line reads them as it read the lists."""
    import tracemalloc

    from app.viewer import Summary, Viewer

    v = Viewer.__new__(Viewer)
    v._start_record()
    n = 10_000
    tracemalloc.start()
    try:
        before = tracemalloc.get_traced_memory()[0]
        for i in range(n):  # (as _render records a frame drawn; one compiled shaders, one loaded a file)
            v._record(0.01 + 1e-6 * (i % 7), 0.02 + 1e-6 * (i % 5), i == 3, i == 9)
        grew = tracemalloc.get_traced_memory()[0] - before
    finally:
        tracemalloc.stop()
    assert len(v.times) == len(v.cpu_times) == n and grew / n < 20, f"{grew / n:.1f} bytes a frame"
    line = Summary("cornell", (128, 96), v.times, "a renderer", True, v.cpu_times, since=2, compiled=v.compiled_at,
                   loaded=v.loaded_at).line()
    assert line == Summary("cornell", (128, 96), list(v.times), "a renderer", True, list(v.cpu_times), since=2,
                           compiled=v.compiled_at, loaded=v.loaded_at).line()
    assert "10000 frames (9998 of cornell, opened after frame 2)" in line
    assert "less 1 that compiled shaders and 1 that loaded a file" in line, line
    assert v.compiled_at == [3] and v.loaded_at == [9]


def test_the_exit_line_after_another_scene_opened_is_that_scenes_frames():
    """A scene opened during the run (dropped, the panel's list): the exit line named the last
    scene and gave the mean over every frame since the first, the earlier scene's frames and the
    open's frame (the load, the first render: seconds for `building`) in it. Now the mean is over
    the last scene's frames after its first, and the line says how many were its."""
    from app.viewer import Summary

    times = [0.5, 0.1, 0.1, 3.0, 0.2, 0.2]  # cornell's 3 frames, then building opened in the 4th
    line = Summary("building", (128, 96), times, "a renderer", True, [0.5, 0.2, 0.2, 4.0, 0.4, 0.4], since=3).line()
    assert line == ("radiance view building: 128x96, 6 frames (3 of building, opened after frame 3), mean 5.00 FPS "
                    "(200.0 ms/frame over frames 5-6, process CPU 400 ms/frame), a renderer"), line
    one = Summary("building", (128, 96), times[:4], "a renderer", True, since=3).line()
    assert "4 frames (1 of building, opened after frame 3), mean 0.33 FPS (3000.0 ms/frame over frame 4)" in one, one
    none = Summary("building", (128, 96), times[:3], "a renderer", True, since=3).line()
    assert none == "radiance view building: 128x96, 3 frames (0 of building, opened after frame 3), a renderer", none


def test_the_exit_line_leaves_out_the_frames_that_compiled_shaders():
    """A reload (F5, a watched file saved) loads the scene and renders it once in that frame's
    step: its 3 s were in the exit line's mean (frames 2..N), under the 0.1 s frames the run
    drew. Now the frames that compiled shaders are left out of the mean and counted in the line,
    as the first is; all of them compiled: the mean is over them all."""
    from app.viewer import Summary

    times = [0.5, 0.1, 3.0, 0.1, 0.1]  # the scene reloaded in the 3rd frame
    line = Summary("cornell", (128, 96), times, "a renderer", True, [0.5, 0.2, 4.0, 0.2, 0.2], compiled=[0, 2]).line()
    assert line == ("radiance view cornell: 128x96, 5 frames, mean 10.00 FPS (100.0 ms/frame over frames 2-5 "
                    "less 1 that compiled shaders, process CPU 200 ms/frame), a renderer"), line
    # after another scene opened: its own frames' compiles alone (the earlier scene's do not count)
    opened = Summary("b", (128, 96), [0.5, 0.1, 0.1, 3.0, 0.2, 2.0, 0.2], "a renderer", True, since=3, compiled=[1, 5])
    assert "over frames 5-7 less 1 that compiled shaders" in opened.line() and opened.mean_fps == pytest.approx(5.0)
    every = Summary("cornell", (128, 96), [0.5, 0.4], "a renderer", True, compiled=[0, 1])
    assert every.mean_fps == pytest.approx(2.5) and "(400.0 ms/frame over frame 2)" in every.line(), every.line()
    # a frame that loaded a file which did not open (a failed drop: its load's seconds) is left
    # out as the panel's FPS leaves it out (it was in the mean)
    failed = Summary("cornell", (128, 96), times, "a renderer", True, compiled=[0], loaded=[2])
    assert failed.mean_fps == pytest.approx(10.0), failed.line()
    assert "over frames 2-5 less 1 that loaded a file that did not open)" in failed.line(), failed.line()
    both = Summary("cornell", (128, 96), [0.5, 0.1, 3.0, 0.1, 2.0, 0.1], "a renderer", True, compiled=[0, 2], loaded=[4])
    assert both.mean_fps == pytest.approx(10.0), both.line()
    assert "less 1 that compiled shaders and 1 that loaded a file that did not open" in both.line(), both.line()


def test_the_exit_line_leaves_out_the_frames_paced_while_a_map_loaded():
    """The frames drawn while a dropped map loads are paced for its thread (at most 15 a second,
    20 ms of sleep each: Viewer._pace_for_load): their FPS is the pace's, and it was in the exit
    line's mean as the renderer's; now they are left out and counted, as compiles are."""
    from app.viewer import Summary

    times = [0.5, 0.1, 0.07, 0.07, 0.07, 0.1, 0.1]  # a map loading over frames 3-5
    line = Summary("cornell", (128, 96), times, "a renderer", True, compiled=[0], paced=[2, 3, 4]).line()
    assert "mean 10.00 FPS (100.0 ms/frame over frames 2-7 less 3 that were paced while a map loaded" in line, line


def test_a_run_that_fails_at_close_prints_its_summary_then_the_error(monkeypatch):
    """A run that ends in exit 2 at close (the camera path still recording could be written
    nowhere) prints the exit line of what it drew first, then the one line that says why."""
    import io

    from app import viewer
    from app.cli import main

    class ClosesWithAnError:  # a Viewer whose run ends as save_recording_at_close's loss does
        def __init__(self, scene, settings, **options):
            self.scene, self.closed = scene, False
            made.append(self)

        def run(self, **what):
            raise UserError("camera path of 3 poses lost at close: DIR: directory DIR does not exist")

        def summary(self):
            return viewer.Summary(self.scene.name, (128, 96), [0.5, 0.1, 0.1], "a renderer", True)

        def close(self):
            self.closed = True

    made, out = [], io.StringIO()  # (stdout and stderr in the order written)
    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr(viewer, "Viewer", ClosesWithAnError)
    monkeypatch.setattr(sys, "stdout", out)
    monkeypatch.setattr(sys, "stderr", out)
    assert main(["view", "cornell", "--frames", "3"]) == 2
    lines = out.getvalue().splitlines()
    assert len(lines) == 2, lines
    assert lines[0] == "radiance view cornell: 128x96, 3 frames, mean 10.00 FPS (100.0 ms/frame over frames 2-3), a renderer"
    assert "camera path of 3 poses lost at close" in lines[1]
    assert made[0].closed


# ------------------------------------------------------------------------------------------
# Under Xvfb


@pytest.fixture(scope="session")
def xdisplay():
    """A private Xvfb server for the session; its DISPLAY string."""
    if shutil.which("Xvfb") is None:
        pytest.skip("Xvfb is not installed (apt-get install xvfb)")
    for n in range(99, 160):
        if Path(f"/tmp/.X{n}-lock").exists() or Path(f"/tmp/.X11-unix/X{n}").exists():
            continue
        proc = subprocess.Popen(["Xvfb", f":{n}", "-screen", "0", "1600x1000x24", "-nolisten", "tcp"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 15
        while time.monotonic() < deadline and proc.poll() is None and not Path(f"/tmp/.X11-unix/X{n}").exists():
            time.sleep(0.05)
        if proc.poll() is None and Path(f"/tmp/.X11-unix/X{n}").exists():
            try:
                yield f":{n}"
            finally:
                proc.terminate()
                proc.wait(10)
            return
        proc.kill()
        proc.wait()
    pytest.skip("no free X display number for Xvfb")


def _env(display: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "WAYLAND_DISPLAY"}
    env["DISPLAY"] = display
    return env


def _radiance(args, display, cwd, timeout=120) -> subprocess.CompletedProcess:
    r = subprocess.run([sys.executable, "-m", "app", *args], cwd=cwd, env={**_env(display), "PYTHONPATH": str(ROOT)},
                       capture_output=True, text=True, timeout=timeout)
    return r


def test_view_screenshot_matches_capture_outside_the_panel(xdisplay, tmp_path):
    from PIL import Image

    from app.viewer import panel_rect

    cornell = ROOT / "scenes" / "cornell.toml"
    if cornell.is_file():
        scene = "cornell"
    else:  # the built-in scenes are generated by tools/; fall back to a scene of our own
        scene = str(tmp_path / "scene.toml")
        Path(scene).write_text(SCENE)
    w, h = 400, 240
    size = ["--width", str(w), "--height", str(h)]
    shot, ref = tmp_path / "s.png", tmp_path / "capture.png"
    r = _radiance(["view", scene, "--frames", "20", "--screenshot", str(shot), "--no-vsync", "--refine", "0", *size],
                  xdisplay, tmp_path)
    assert r.returncode == 0, r.stderr
    assert "20 frames" in r.stdout and "FPS" in r.stdout
    r = _radiance(["capture", scene, "--out", str(ref), *size], xdisplay, tmp_path)
    assert r.returncode == 0, r.stderr
    img = np.asarray(Image.open(shot).convert("RGB"), np.int16)
    cap = np.asarray(Image.open(ref).convert("RGB"), np.int16)
    assert img.shape == (h, w, 3)
    px, py, pw, ph = panel_rect(w, h)
    scene_part = np.abs(img[:, px + pw + 2:] - cap[:, px + pw + 2:]).max(axis=2)
    panel_part = np.abs(img[py:py + ph, px:px + pw] - cap[py:py + ph, px:px + pw]).max(axis=2)
    if not (np.mean(scene_part > 3) < 0.002 and np.mean(panel_part > 8) > 0.5):
        from conftest import save_failure

        save_failure("viewer_screenshot", viewer=img.astype(np.uint8), capture=cap.astype(np.uint8),
                     error=(np.abs(img - cap) * 8).clip(0, 255).astype(np.uint8))
    assert np.mean(scene_part > 3) < 0.002, f"scene region differs from the capture: max {scene_part.max()}"
    assert np.mean(panel_part > 8) > 0.5, "the panel region looks like the capture: no UI drawn"


def _child(kind: str, display: str, d: Path) -> tuple[dict, str]:
    """Run the scenario `kind` ("worker", "faults") in a child process on SCENE written in d:
    its measurements (the last stdout line, JSON) and its stderr."""
    scene = d / "scene.toml"
    scene.write_text(SCENE)
    r = subprocess.run([sys.executable, __file__, kind, str(scene), str(d)], cwd=d, env=_env(display),
                       capture_output=True, text=True, timeout=180)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1]), r.stderr


@pytest.fixture(scope="session")
def worker(xdisplay, tmp_path_factory):
    """Run the input/resize/buffer-view scenario once in a child process; its measurements."""
    return _child("worker", xdisplay, tmp_path_factory.mktemp("viewer"))[0]


def test_window_keys_and_mouse_move_the_camera(worker):
    np.testing.assert_allclose(worker["w_moved"], worker["w_expected"], atol=1e-9)
    assert np.linalg.norm(worker["w_expected"]) > 0
    assert worker["still_after_release"] < 1e-12
    assert worker["look_angle"] == pytest.approx(20 * CameraController.look_sensitivity)
    assert worker["look_turned_right"]
    assert worker["panel_drag_turned"] == 0.0
    assert worker["mode_after_tab"] == ORBIT
    assert worker["orbit_dist"][1] == pytest.approx(worker["orbit_dist"][0])
    assert worker["orbit_moved"] > 1e-3
    assert worker["zoom_dist"] == pytest.approx(worker["orbit_dist"][0] * 0.9)
    assert worker["reset_error"] < 1e-12
    assert worker["mode_after_second_tab"] == FLY
    assert worker["esc_closes"]


def test_edited_scene_file_is_reloaded_in_place(worker):
    assert worker["reload_after_one_poll"] == pytest.approx([0.8, 0.3, 0.2])  # not settled yet
    assert worker["reload_albedo"] == pytest.approx([0.2, 0.3, 0.8])
    assert worker["reload_message"].startswith("reloaded scene.toml: 2 meshes")
    assert worker["reload_pose_moved"] < 1e-12  # the user's view stays
    before, after = worker["reload_rgb_before"], worker["reload_rgb_after"]
    assert before[0] > before[2] + 20 and after[2] > after[0] + 20  # the box went from red to blue
    census_before, census_after = worker["reload_census"]
    # the display's programs are made on first use, one per tone map and edge AA on or off: the
    # old frame also drew the accumulation's (edge AA off), a vertex array of the frame's; its
    # program stays, the ShaderLibrary's (the new frame compiled none of the old one's again)
    extra = operator.sub(*worker["reload_display_programs"])
    census_before["vertexarray"] -= extra
    assert census_after == census_before  # the old frame's GL objects were released


def test_scene_file_that_does_not_load_keeps_the_last_good_scene(worker):
    msg = worker["broken_message"]
    assert worker["broken_is_error"] and msg.startswith("reload failed") and "malformed TOML" in msg
    assert "scene.toml" in msg
    assert worker["broken_kept_albedo"] == pytest.approx([0.2, 0.3, 0.8])
    assert worker["broken_still_draws"]
    assert worker["unwatched_albedo"] == pytest.approx([0.2, 0.3, 0.8])  # watching off: no reload
    assert worker["f5_albedo"] == pytest.approx([0.8, 0.3, 0.2]) and not worker["f5_message_is_error"]


def test_pixel_probe_reads_the_buffers_under_the_cursor(worker):
    assert worker["probe_pixel"] == [400, 135]  # the cursor at (400.0, 135.0): the pixel whose corner it is
    errors = worker["probe_errors"]
    assert all(e is not None and e < 1e-6 for e in errors.values()), errors
    assert worker["probe_units"]["radiance"] == "W/sr/m^2" and worker["probe_units"]["E direct"] == "W/m^2"
    label, probed, whole = worker["probe_depth_row"]
    assert label == "gbuf_depth" and probed == pytest.approx(whole, abs=1e-6)
    assert worker["probe_over_panel"] is None
    lum, want_lum, lux, want_lux = worker["probe_photometric"]
    assert lum == pytest.approx(want_lum, rel=1e-5) and lux == pytest.approx(want_lux, rel=1e-4)


def test_c_copies_the_views_capture_command(worker):
    assert worker["copied_head"][:2] == ["radiance", "capture"] and worker["copied_head"][2].endswith("scene.toml")
    assert worker["copied_camera_error"] < 1e-5
    assert worker["copied_fov"][0] == pytest.approx(worker["copied_fov"][1])
    assert worker["copied_settings_equal"]  # the window's size, VPLs, tone map, obscurance, exposure ...


def test_dropped_hdr_image_becomes_the_sky(worker):
    msg, shape, sun_size, kept_source = worker["drop_sky"]
    assert msg.startswith("sky: hdri_sun.hdr (256x128); its sun (3 deg")
    assert shape == [128, 256] and sun_size == pytest.approx(3.0, abs=0.3) and kept_source
    table = worker["drop_sky_table"]  # C: the [sky] table that gives it (the command alone rendered the file's sky)
    assert table is not None and table.startswith("[sky]\nenvmap = ") and "hdri_sun.hdr" in table, table
    envmap, direction, irradiance, same_k = worker["drop_sky_recipe"]
    assert envmap < 1e-6 and direction < 1e-6 and irradiance < 1e-4 and same_k
    loaded, printed = worker["drop_sky_moved_sun"]  # the sun moved in the panel after the drop
    assert loaded is True, (loaded, printed)
    assert "the sun changed in the panel has no table beside sun_from_envmap" in printed, printed
    is_error, msg, shape = worker["drop_bad_sky"]
    assert is_error and msg.startswith("sky not changed: bad.npy") and shape == [128, 256]
    # what the scene loader refuses as a [sky] envmap (a map not H x 2H, negative radiance) is
    # refused here too (it was shown stretched, or clamped at 0)
    (sq_err, sq_msg, sq_shape), (neg_err, neg_msg, neg_shape), (grey_err, grey_msg, _) = worker["drop_refused_skies"]
    assert sq_err and "wide.npy: expected an equirectangular image" in sq_msg and sq_shape == [128, 256], sq_msg
    # a square map of one channel is no light probe either (it was refused as "expected an angular map")
    assert grey_err and grey_msg.endswith("grey.npy: expected an equirectangular image (height x width = 2 height x 3 "
                                          "channels), got an array of shape (4, 4, 1)"), grey_msg
    assert neg_err and "negative.npy: has 24 negative values, down to -0.5" in neg_msg and neg_shape == [128, 256], neg_msg


def test_a_dropped_square_map_is_an_angular_light_probe(worker):
    """A square map dropped on the window is read as Debevec's angular map ([sky] projection =
    "angular"; it was refused as a squashed equirectangular one), and says so."""
    is_error, msg, shape, projection, scene_text, printed, read_back = worker["drop_probe"]
    assert not is_error and msg == "sky: probe.npy (8x8 angular light probe, made 16x8 equirectangular)", msg
    assert shape == [8, 16] and projection == "angular"
    assert "(made equirectangular from an angular map)" in scene_text, scene_text
    assert 'probe.npy"\nprojection = "angular"\ndome_lights = ' in printed, printed
    assert read_back == ["angular", True, 0.0], (read_back, printed)  # C's [sky] table loads as the sky shown
    msg, projection, printed = worker["drop_latlong_after_probe"]  # a 2:1 map dropped next is equirectangular
    assert msg == "sky: wide2.npy (16x8)" and projection == "latlong" and "projection" not in printed, (msg, printed)


def test_dropped_file_opens_in_the_window(worker):
    name, is_error, msg = worker["drop_junk"]
    assert name == "viewer_test" and is_error and msg.startswith("open failed") and "notes.txt" in msg
    # a JPEG or PNG panorama is said to be no sky (it was "unknown scene type '.jpg'"), in the
    # scene loader's words for it as a [sky] envmap (test_loader_edge_cases)
    name, is_error, msg, no_map = worker["drop_ldr_sky"]
    assert name == "viewer_test" and is_error and no_map, msg
    assert msg == "sky not changed: sky.jpg: a .jpg image holds no radiance (its values are display-encoded): " \
                  "radiance is read from .npy, .exr, .hdr or .pfm", msg
    name, msg, new_controller, cam_err, azimuth, title = worker["drop_other"]
    assert name == "dropped" and msg.startswith("opened other.toml: 2 meshes")
    assert new_controller and cam_err < 1e-9  # the dropped scene's camera
    assert azimuth == pytest.approx(math.degrees(math.atan2(0.1, -0.4)))  # and its sun
    assert title in (None, "radiance - dropped")
    assert worker["drop_then_watched"] == pytest.approx([0.1, 0.9, 0.1])  # its file is watched from then on


def test_false_colour_view_is_the_log_luminance_through_the_table(worker):
    assert worker["fc_match"] > 0.99  # (a few pixels on a bin's edge may round the other way)
    lo, hi = worker["fc_range"]
    assert 0 < lo < hi
    assert worker["fc_unit_e"] == "lux"
    assert worker["fc_fixed_range"] == [1.0, 100.0]
    assert worker["fc_normal"] == [True, None]  # normals are not linear colour: shown as normals


def test_panel_scene_section_says_what_was_loaded(worker):
    text = worker["scene_text"]
    assert "2 meshes" in text and "sun toward" in text and "4 dome lights" in text, text
    assert worker["builtin_opened"] in ("cornell", None)  # (None: no built-in scenes in this checkout)


def test_buffer_list_marks_the_buffers_no_pass_writes(worker):
    """With obscurance off its buffers are marked in the list (the line under it said so only
    once one was picked); the others are listed as they are."""
    items = worker["buffer_list_ao_off"]
    assert "obscurance_final (not written)" in items, items
    assert "display" in items and "gbuf_normal" in items, items


def test_still_view_is_refined(worker):
    assert worker["refine_n"] == 4  # stops at --refine samples
    assert worker["refine_rendered_when_done"] == 0  # and then renders nothing
    assert worker["refine_mean_err"] < 1e-5  # the running mean is the samples' mean
    assert worker["refine_samples_differ"] > 1e-4  # the samples are not the same frame
    assert worker["refine_after_move"] == 1  # moving starts a new view
    assert worker["hdr_saved"] == 1 and worker["hdr_matches_mean"] == 0.0  # F11: the mean as EXR
    assert worker["hdr_shape"][2] == 3
    assert worker["hdr_direct_matches"] == 0.0  # and the frame's buffers as layers


def test_panel_settings_are_the_settings_dataclass(worker):
    assert worker["settings_type"] == "Settings"
    assert worker["vpls_after_request"] == 64
    assert "vpls" in worker["bad_setting_message"] and worker["vpls_after_bad_request"] == 64


def test_every_buffer_can_be_viewed(worker):
    views = worker["views"]
    for name in ("display", "gbuf_position", "gbuf_normal", "gbuf_albedo", "e_direct", "radiance", "shadow_atlas"):
        assert name in views
    for name, v in views.items():
        assert v["shape"] == [270, 480, 3], name
        assert v["error"] is None, f"{name}: {v['error']}"
    for name in ("gbuf_position", "gbuf_normal", "gbuf_albedo", "e_direct", "radiance"):
        assert views[name]["std"] > 5, f"{name} shows a flat image"
    assert views["gbuf_normal"]["mean"] != pytest.approx(views["gbuf_albedo"]["mean"])


def test_the_view_depth_target_is_shown_over_the_visible_depths():
    """gbuf_view_depth (r32f) is shown as gbuf_position's w: its grey range over the drawn
    texels, the empty ones (0) black, not 0 .. far with the sky in the range."""
    from types import SimpleNamespace

    from app.viewer import view_spec

    depth = view_spec("gbuf_view_depth", SimpleNamespace(dtype="f4", components=1))
    position = view_spec("gbuf_position", SimpleNamespace(dtype="f4", components=4))
    assert (depth["mode"], depth["mask"], depth["range"]) == (4, 0, "stats")
    assert (position["mode"], position["mask"], position["range"]) == (4, 3, "stats")
    assert view_spec("obscurance_blur_h", SimpleNamespace(dtype="f4", components=1))["mask"] == -1


def test_the_rsm_atlas_texels_no_map_covers_are_black_and_out_of_the_range():
    """rsm_position and rsm_normal have w = 1 where a map saw a surface, 0 in the atlas's empty
    texels (62% of `building`'s): those were shown (128, 8, 128), a purple beside a NaN's magenta,
    and rsm_position's zeros were in each axis's range."""
    from types import SimpleNamespace

    import numpy as np

    from app.viewer import BufferView, view_spec

    rgba = SimpleNamespace(dtype="f4", components=4)
    position, normal = view_spec("rsm_position", rgba), view_spec("rsm_normal", rgba)
    assert (position["mode"], position["mask"]) == (5, 3) and (normal["mode"], normal["mask"]) == (1, 3)
    assert view_spec("tile_position", rgba)["mask"] == 3 and view_spec("tile_normal", rgba)["mask"] == -1
    samples = np.array([[2.0, 3.0, 4.0, 1.0], [5.0, 6.0, 8.0, 1.0], [0.0, 0.0, 0.0, 0.0]], np.float32)
    lo, hi = BufferView._range(samples, position)
    assert lo[:3] == (2.0, 3.0, 4.0) and hi[:3] == (5.0, 6.0, 8.0)


def test_a_moved_panel_keeps_its_place_and_fits_a_resized_window():
    from app.viewer import panel_rect, refit_panel

    assert refit_panel(panel_rect(1280, 720), (1280, 720), (640, 360)) == panel_rect(640, 360)
    assert refit_panel((900, 100, 300, 500), (1280, 720), (1600, 900)) == (900, 100, 300, 500)  # moved: stays
    x, y, w, h = refit_panel((900, 100, 300, 500), (1280, 720), (640, 360))
    assert 0 <= x and x + w <= 640 and 0 <= y and y + h <= 360 and w == 300 and h == 344


def test_a_window_too_small_for_the_panel_gives_it_back_its_place_when_it_grows():
    """In a 20x20 window imgui grows the panel to its least size (32x32) and moves it to (1, 1),
    which no longer equals the opening place: it was taken for a panel the user moved, and stayed
    32x32 in the corner of the 1280x720 window it grew back to (tests: the faults child's sizes)."""
    from app.viewer import panel_rect, refit_panel

    assert refit_panel((1, 1, 32, 32), (20, 20), (1280, 720)) == panel_rect(1280, 720)
    assert refit_panel((8, 8, 32, 32), (20, 20), (400, 240)) == panel_rect(400, 240)


def test_resize_to_zero_and_back_keeps_gl_objects(worker):
    assert worker["drew_minimised"] is False
    assert worker["size_after_resize"] == [300, 200]
    assert worker["size_after_restore"] == [480, 270]
    # the panel follows the window (imgui kept its first size: cut off in a smaller window)
    from app.viewer import panel_rect

    assert worker["panel_at_300x200"] == [list(panel_rect(300, 200)), [300, 200]]
    assert worker["panel_at_480x270"] == [list(panel_rect(480, 270)), [480, 270]]
    assert worker["census_after"] == worker["census_before"]
    assert sum(worker["census_before"].values()) > 10
    assert worker["dropped_unreleased"] == 0


def test_real_x_events_reach_the_handlers(worker):
    if worker["x_events"] is None:
        pytest.skip("xdotool is not installed")
    assert worker["x_events"]["forward_m"] > 0
    assert worker["x_events"]["mode"] == ORBIT
    assert worker["x_events"]["look_turned"] > 0.05  # a 40 px right drag
    assert worker["x_events"]["keyboard_free_after_tab"]
    # the probe reads under the cursor in the window, nothing with the cursor off it, and again back in
    inside, outside, back = worker["x_events"]["probed_in_out_in"]
    assert inside is not None and outside is None and back == inside, (inside, outside, back)


def test_unreachable_display_is_a_user_error(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text(SCENE)
    r = _radiance(["view", str(scene), "--frames", "1"], ":4321", tmp_path, timeout=60)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "cannot open a window" in lines[0] and "radiance capture" in lines[0], r.stderr


def test_p_records_a_path_and_camera_path_replays_it(worker):
    assert worker["recorded_poses"] == 3
    assert worker["recorded_file_loads"]
    assert worker["replay_end_error"] < 1e-9
    assert worker["screenshot_saved"]


# ------------------------------------------------------------------------------------------
# The child process


def _until_sky_loaded(v, frames: int = 3000) -> int:
    """Frames drawn until the map dropped on the window is read and shown or refused (it is read
    off the window's thread: app/viewer.SkyLoad); how many."""
    for n in range(frames):
        if getattr(v, "sky_load", None) is None:
            return n
        v.step(dt=0.0)
    raise AssertionError(f"the map dropped was not loaded in {frames} frames")


def _drop_map(v, win, path) -> None:
    """A map dropped on the window, then the frames until it is shown or refused."""
    v.on_drop(win, [str(path)])
    _until_sky_loaded(v)


def _worker(scene_path: str, out_dir: str) -> dict:
    import gc

    from app.scene import load_scene
    from app.settings import Settings
    from app.viewer import Viewer, live_gl_objects

    res: dict = {}
    settings = Settings(width=480, height=270, vpls=32, rsm_size=32, shadow_size=256)
    v = Viewer(load_scene(scene_path), settings, save_dir=out_dir, vsync=False)
    try:
        g, win, c = v.glfw, v.window, v.controller
        v.ctx.gc_mode = "context_gc"  # a GL object dropped without release() lands in ctx.objects
        # keep the pointer off the panel so imgui does not claim the mouse
        g.set_cursor_pos(win, 470, 260)
        v.step(dt=0.0)
        v.step(dt=0.0)

        # W: forward by speed x dt
        p0, f0, r0 = c.position.copy(), c.forward.copy(), c.right.copy()
        v.on_key(win, g.KEY_W, 0, g.PRESS, 0)
        v.step(dt=0.1)
        v.on_key(win, g.KEY_W, 0, g.RELEASE, 0)
        res["w_moved"] = (c.position - p0).tolist()
        res["w_expected"] = (f0 * c.speed * 0.1).tolist()
        p1 = c.position.copy()
        v.step(dt=0.1)
        res["still_after_release"] = float(np.linalg.norm(c.position - p1))

        # right drag: mouse look
        v.on_cursor(win, 400.0, 200.0)
        v.on_mouse_button(win, g.MOUSE_BUTTON_RIGHT, g.PRESS, 0)
        v.on_cursor(win, 420.0, 200.0)
        v.on_mouse_button(win, g.MOUSE_BUTTON_RIGHT, g.RELEASE, 0)
        flat = [np.array([f[0], 0.0, f[2]]) / np.hypot(f[0], f[2]) for f in (f0, c.forward)]
        res["look_angle"] = float(math.acos(np.clip(np.dot(*flat), -1, 1)))  # yaw, about +Y
        res["look_turned_right"] = bool(np.dot(c.forward, r0) > 0)

        # a right drag that starts over the panel belongs to the panel
        f1 = c.forward.copy()
        v.on_cursor(win, 50.0, 100.0)
        v.on_mouse_button(win, g.MOUSE_BUTTON_RIGHT, g.PRESS, 0)
        v.on_cursor(win, 90.0, 100.0)
        v.on_mouse_button(win, g.MOUSE_BUTTON_RIGHT, g.RELEASE, 0)
        res["panel_drag_turned"] = float(np.linalg.norm(c.forward - f1))

        # Tab: orbit mode; left drag orbits the pivot; scroll zooms
        v.on_key(win, g.KEY_TAB, 0, g.PRESS, 0)
        res["mode_after_tab"] = c.mode
        d0 = float(np.linalg.norm(c.position - c.pivot))
        q0 = c.position.copy()
        v.on_cursor(win, 400.0, 200.0)
        v.on_mouse_button(win, g.MOUSE_BUTTON_LEFT, g.PRESS, 0)
        v.on_cursor(win, 430.0, 190.0)
        v.on_mouse_button(win, g.MOUSE_BUTTON_LEFT, g.RELEASE, 0)
        res["orbit_dist"] = [d0, float(np.linalg.norm(c.position - c.pivot))]
        res["orbit_moved"] = float(np.linalg.norm(c.position - q0))
        v.on_scroll(win, 0.0, 1.0)
        res["zoom_dist"] = float(np.linalg.norm(c.position - c.pivot))
        v.step(dt=0.05)

        # R: back to the scene camera; Tab again: fly
        v.on_key(win, g.KEY_R, 0, g.PRESS, 0)
        home = v.scene.camera
        hf = (home.target - home.position) / np.linalg.norm(home.target - home.position)
        res["reset_error"] = float(np.linalg.norm(c.position - home.position) + np.linalg.norm(c.forward - hf))
        v.on_key(win, g.KEY_TAB, 0, g.PRESS, 0)
        res["mode_after_second_tab"] = c.mode

        # settings from the panel: validated, applied on the next frame, the same dataclass
        v.request(vpls=64)
        v.step()
        res["settings_type"] = type(v.settings).__name__
        res["vpls_after_request"] = v.settings.vpls
        v.request(vpls=0)
        v.step()
        res["bad_setting_message"] = v.message
        res["vpls_after_bad_request"] = v.settings.vpls

        # a still view is refined: its samples averaged (the GPU running mean = the mean of the
        # same samples rendered by hand), then nothing more is rendered; moving starts again
        from app.accumulate import set_sample

        v.refine = 4
        v.step(dt=0.0)
        for _ in range(5):
            v.step(dt=0.0)
        res["refine_n"] = v.refine_n
        index_before = v.frame.frame_index
        v.step(dt=0.0)
        res["refine_rendered_when_done"] = v.frame.frame_index - index_before
        gpu_mean = v.accum.mean().astype(np.float64)
        cam, acc = v.controller.camera(), 0.0
        for i in range(4):
            set_sample(v.frame, i, turn_dome=False)
            v.frame.render(camera=cam, time_s=v.sim_time)
            acc = acc + v.frame.hdr().astype(np.float64)
        set_sample(v.frame, 0, turn_dome=False)
        res["refine_mean_err"] = float(np.abs(gpu_mean - acc / 4).max() / max(float((acc / 4).max()), 1e-12))
        res["refine_samples_differ"] = float(np.abs(acc / 4 - v.frame.hdr()).max())
        v.on_key(win, g.KEY_W, 0, g.PRESS, 0)
        v.step(dt=0.05)
        v.on_key(win, g.KEY_W, 0, g.RELEASE, 0)
        res["refine_after_move"] = v.refine_n
        # F11: the shown radiance as EXR (here the refined mean before the move was rendered)
        for _ in range(3):
            v.step(dt=0.0)
        from app.images import read_radiance

        v.on_key(win, g.KEY_F11, 0, g.PRESS, 0)
        exr = sorted(Path(out_dir).glob("radiance-*.exr"))
        res["hdr_saved"] = len(exr)
        res["hdr_matches_mean"] = float(np.abs(read_radiance(exr[-1]) - v.accum.mean()).max()) if exr else None
        res["hdr_shape"] = list(read_radiance(exr[-1]).shape) if exr else None
        from app.images import read_exr_channels

        layers = read_exr_channels(exr[-1]) if exr else {}
        res["hdr_direct_matches"] = float(np.abs(layers["direct.R"] - v.frame.read("e_direct")[..., 0]).max()) \
            if "direct.R" in layers else None
        v.refine = 0

        # every buffer the frame has, in the buffer view
        from app.viewer import panel_rect

        px, _, pw, _ = panel_rect(*v.fb_size)
        res["views"] = {}
        for name in sorted(v.frame.tex):
            v.view = name
            entry = {"error": None}
            try:
                v.step(capture=True)
                img = v.last_pixels
                region = img[:, px + pw + 2:].astype(np.float64)
                entry.update(shape=list(img.shape), std=float(region.std()), mean=float(region.mean()))
            except Exception as exc:  # reported to the test, which names the buffer
                entry.update(error=f"{type(exc).__name__}: {exc}", shape=None)
            res["views"][name] = entry
        v.view = "display"

        # minimise to 0x0 and back, and a real resize: the same GL objects stay alive
        v.step()
        gc.collect()
        before = live_gl_objects()
        v.handle_resize(0, 0)
        res["drew_minimised"] = v.step()
        for size in ((300, 200), (480, 270)):
            g.set_window_size(win, *size)
            deadline = time.monotonic() + 5
            while v.fb_size != size and time.monotonic() < deadline:
                g.poll_events()
                time.sleep(0.01)
            v.step()
            v.step()
            res["size_after_resize" if size == (300, 200) else "size_after_restore"] = list(v.frame.tex["display"].size)
            res[f"panel_at_{size[0]}x{size[1]}"] = [list(map(round, v.panel_now[0])), list(v.panel_now[1])]
        gc.collect()
        res["census_before"], res["census_after"] = before, live_gl_objects()
        # moderngl 5.13 also queues objects that were released before they were collected (as
        # InvalidObject): only the others were dropped while still alive
        res["dropped_unreleased"] = sum(type(o).__name__ != "InvalidObject" for o in v.ctx.objects)

        # P records while flying; the file replays with --camera-path semantics
        v.on_key(win, g.KEY_P, 0, g.PRESS, 0)
        v.on_key(win, g.KEY_D, 0, g.PRESS, 0)
        for _ in range(3):
            v.step(dt=0.05)
        v.on_key(win, g.KEY_D, 0, g.RELEASE, 0)
        v.on_key(win, g.KEY_P, 0, g.PRESS, 0)
        files = sorted(Path(out_dir).glob("camera-path-*.json"))
        path = CameraPath.load(files[-1])
        res["recorded_poses"] = len(path)
        res["recorded_file_loads"] = True
        v.controller.reset()
        v.run(frames=2, path=path)
        res["replay_end_error"] = float(np.linalg.norm(c.position - path.positions[-1]))

        v.on_key(win, g.KEY_F12, 0, g.PRESS, 0)
        v.step()
        res["screenshot_saved"] = bool(list(Path(out_dir).glob("radiance-*.png")))

        # real X events (xdotool, when installed): the glfw callbacks reach the handlers through
        # imgui's chained callbacks
        res["x_events"] = None
        if shutil.which("xdotool"):
            xid = str(g.get_x11_window(win))
            v.replay = None
            v.controller.reset()
            subprocess.run(["xdotool", "windowfocus", "--sync", xid], check=True, timeout=10)
            g.set_cursor_pos(win, 470, 260)
            for _ in range(2):
                v.step()
            p0 = c.position.copy()
            subprocess.run(["xdotool", "keydown", "w"], check=True, timeout=10)
            t0 = time.monotonic()
            while time.monotonic() - t0 < 0.3:
                v.step()
            subprocess.run(["xdotool", "keyup", "w"], check=True, timeout=10)
            v.step()
            moved = float(np.dot(c.position - p0, c.forward))
            f1 = c.forward.copy()
            for cmd in (["mousemove", "--window", xid, "400", "200", "mousedown", "3"],
                        ["mousemove", "--window", xid, "440", "200"], ["mouseup", "3", "key", "Tab"]):
                subprocess.run(["xdotool", *cmd], check=True, timeout=10)
                v.step()
            for _ in range(4):
                v.step()
            keyboard_free = not v.imgui.get_io().want_capture_keyboard
            # the pointer off the window, then back: glfw keeps the last position it gave, and the
            # probe read that pixel on while the cursor was elsewhere on the screen
            probed = []
            wx, wy = g.get_window_pos(win)
            ww, wh = g.get_window_size(win)
            for cmd in (["mousemove", "--window", xid, "470", "200"], ["mousemove", str(wx + ww + 40), str(wy + wh + 40)],
                        ["mousemove", "--window", xid, "470", "200"]):
                subprocess.run(["xdotool", *cmd], check=True, timeout=10)
                time.sleep(0.05)
                for _ in range(2):
                    v.step()
                probed.append(None if v.probe_values is None else list(v.probe_values["pixel"]))
            res["x_events"] = {"forward_m": moved, "mode": c.mode, "look_turned": float(np.linalg.norm(c.forward - f1)),
                               # Tab is the camera's: the panel did not take it to focus a widget
                               "keyboard_free_after_tab": keyboard_free, "probed_in_out_in": probed}

        # reload: an edit of the scene file is shown once it has settled (two polls); the camera
        # stays; a file that does not load keeps the last good scene; F5 reloads by hand
        scene_file = Path(scene_path)
        text = scene_file.read_text()
        v.watcher.interval = 0.0
        v.replay = None
        v.refine = 0  # no still-view mean: the GL census below counts the frame's objects alone
        if v.accum is not None:
            v.accum.release()
            v.accum = None
        c.set_pose([0.6, 1.4, 2.6], [0.0, 0.4, 0.0])
        pose = c.position.copy()

        def edit(new_text: str, t: int) -> None:
            scene_file.write_text(new_text)
            os.utime(scene_file, ns=(t * 10**9, t * 10**9))

        def box_rgb() -> list[float]:  # the box: the middle of the frame
            img = v.frame.image().astype(np.float64)
            h, w = img.shape[:2]
            return img[h // 2 - 8:h // 2 + 8, w // 2 - 8:w // 2 + 8].reshape(-1, 3).mean(axis=0).tolist()

        v.step(dt=0.0)
        res["reload_rgb_before"] = box_rgb()
        gc.collect()
        census = live_gl_objects()
        display_programs = len(v.frame.passes["tonemap"].programs)  # made on first use
        edit(text.replace("albedo = [0.8, 0.3, 0.2]", "albedo = [0.2, 0.3, 0.8]"), 2_000_000_000)
        v.step(dt=0.0)
        res["reload_after_one_poll"] = v.frame.scene.meshes[1].albedo.tolist()
        v.step(dt=0.0)
        res["reload_albedo"] = v.frame.scene.meshes[1].albedo.tolist()
        res["reload_message"] = v.message
        res["reload_pose_moved"] = float(np.linalg.norm(c.position - pose))
        v.step(dt=0.0)
        res["reload_rgb_after"] = box_rgb()
        gc.collect()
        res["reload_census"] = [census, live_gl_objects()]
        res["reload_display_programs"] = [display_programs, len(v.frame.passes["tonemap"].programs)]
        edit(text.replace("[sun]", "[sun"), 2_000_000_010)
        for _ in range(3):
            drew = v.step(dt=0.0)
        res["broken_message"], res["broken_is_error"] = v.message, v.message_is_error
        res["broken_kept_albedo"] = v.frame.scene.meshes[1].albedo.tolist()
        res["broken_still_draws"] = drew
        edit(text, 2_000_000_020)
        v.watch = False  # F5 alone
        v.step(dt=0.0)
        v.step(dt=0.0)
        res["unwatched_albedo"] = v.frame.scene.meshes[1].albedo.tolist()
        v.on_key(win, g.KEY_F5, 0, g.PRESS, 0)
        res["f5_albedo"] = v.frame.scene.meshes[1].albedo.tolist()
        res["f5_message_is_error"] = v.message_is_error
        v.watch = True

        # the pixel probe: the frame's values under the cursor, equal to the buffers read whole
        v.on_cursor(win, 400.0, 135.0)  # right of the panel, over the picture
        v.step(dt=0.0)
        pv = v.probe_values
        x, y = pv["pixel"]
        res["probe_pixel"] = [x, y]
        rows = {label: np.asarray(val, np.float64) for label, val, unit in pv["rows"]}
        res["probe_units"] = {label: unit for label, val, unit in pv["rows"]}
        want = {"radiance": v.frame.read("radiance")[y, x, :3], "E direct": v.frame.read("e_direct")[y, x, :3],
                "E indirect": v.frame.read("e_indirect")[y, x, :3], "normal": v.frame.read("gbuf_normal")[y, x, :3],
                "view depth": v.frame.read("gbuf_position")[y, x, 3:4],
                "display (sRGB)": v.frame.read("display")[y, x, :3].astype(np.float64)}
        res["probe_errors"] = {k: float(np.abs(rows[k] - w).max()) if k in rows else None for k, w in want.items()}
        luma = np.array([0.2126, 0.7152, 0.0722])
        lux = 683.0 * float((want["E direct"] + v.frame.read("obscurance_final")[y, x, 0]
                             * v.frame.read("gbuf_albedo")[y, x, 3] * want["E indirect"]) @ luma)
        res["probe_photometric"] = [float(rows["luminance"][0]), 683.0 * float(want["radiance"] @ luma),
                                    float(rows["illuminance"][0]), lux]
        v.view = "gbuf_depth"  # another buffer: its raw value first
        v.step(dt=0.0)
        pv = v.probe_values
        res["probe_depth_row"] = [pv["rows"][0][0], float(pv["rows"][0][1][0]),
                                  float(v.frame.read("gbuf_depth")[y, x].ravel()[0])]
        v.view = "display"
        v.on_cursor(win, 20.0, 20.0)  # over the panel: no probe
        v.step(dt=0.0)
        res["probe_over_panel"] = v.probe_values

        # false colour: the display's radiance as 683 Y on a log scale through the table,
        # as app/images.py maps it; irradiance buffers in lux; a fixed range is used as given
        from app import images
        from app.viewer import panel_rect

        v.false_colour, v.view = True, "display"
        v.step(dt=0.0, capture=True)
        lo, hi = v.bufview.fc_range
        want = images.false_colour(683.0 * (v.frame.hdr().astype(np.float64) @ [0.2126, 0.7152, 0.0722]), lo, hi)
        px, py, pw, ph = panel_rect(*v.fb_size)
        got = v.last_pixels[:, px + pw + 2:]
        res["fc_match"] = float(np.mean(np.all(got == want[:, px + pw + 2:], axis=2)))
        res["fc_range"] = [lo, hi]
        v.view = "e_direct"
        v.step(dt=0.0)
        res["fc_unit_e"] = v.false_colour_source()["unit"]
        v.fc_fixed = (1.0, 100.0)
        v.step(dt=0.0)
        res["fc_fixed_range"] = list(v.bufview.fc_range)
        v.view = "gbuf_normal"
        v.step(dt=0.0)
        res["fc_normal"] = [v.false_colour_source() is None, v.bufview.fc_range]
        v.false_colour, v.fc_fixed, v.view = False, None, "display"

        # C: the capture command of the view on the clipboard, which the command line reads back
        # to the same camera and settings
        import shlex

        from app.cli import build_parser, camera_overrides, settings_from_args

        c.set_pose([0.7, 1.3, 2.4], [0.1, 0.35, -0.05])
        v.request(vpls=48, tone_map="neutral", ao=False, exposure=0.5)
        v.step(dt=0.0)
        v.on_key(win, g.KEY_C, 0, g.PRESS, 0)
        copied = g.get_clipboard_string(win)
        copied = copied.decode() if isinstance(copied, bytes) else copied
        words = shlex.split(copied)
        res["copied_head"] = words[:3]
        args = build_parser().parse_args(words[1:])
        got, cam = camera_overrides(args), c.camera()
        res["copied_camera_error"] = max(float(np.abs(got[k] - getattr(cam, k)).max()) for k in ("position", "target", "up"))
        res["copied_fov"] = [got["fov_y"], float(cam.fov_y)]
        res["copied_settings_equal"] = settings_from_args(args) == v.settings
        v.request(vpls=32, tone_map="aces", ao=True, exposure=None)
        v.step(dt=0.0)

        # a file dropped on the window opens it: its camera, its sun; a file that is no scene
        # leaves the shown one
        other = scene_file.parent / "other.toml"
        other.write_text(text.replace('name = "viewer_test"', 'name = "dropped"')
                         .replace("position = [0.0, 1.2, 3.0]", "position = [2.5, 1.0, 2.0]")
                         .replace("direction = [0.4, 1.0, 0.3]", "direction = [-0.4, 1.0, 0.1]"))
        junk = scene_file.parent / "notes.txt"
        junk.write_text("not a scene")
        v.on_drop(win, [str(junk)])
        res["drop_junk"] = [v.scene.name, v.message_is_error, v.message]
        from PIL import Image

        photo = scene_file.parent / "sky.jpg"
        Image.fromarray(np.full((4, 8, 3), 200, np.uint8)).save(photo)
        _drop_map(v, win, photo)
        res["drop_ldr_sky"] = [v.scene.name, v.message_is_error, v.message, v.scene.sky.envmap is None]
        v.on_drop(win, [str(other)])
        v.step(dt=0.0)
        res["drop_other"] = [v.scene.name, v.message, c is not v.controller,
                             float(np.abs(v.controller.position - [2.5, 1.0, 2.0]).max()),
                             float(v.sun_azimuth), v.glfw.get_window_title(win) if hasattr(v.glfw, "get_window_title") else None]
        other.write_text(other.read_text().replace("albedo = [0.8, 0.3, 0.2]", "albedo = [0.1, 0.9, 0.1]"))
        os.utime(other, ns=(2_000_000_030 * 10**9, 2_000_000_030 * 10**9))
        v.step(dt=0.0)
        v.step(dt=0.0)
        res["drop_then_watched"] = v.frame.scene.meshes[1].albedo.tolist()
        # an HDR image dropped on the window becomes the sky, its sun the scene's sun
        hdri = ROOT / "docs" / "scenes" / "hdri_sun.hdr"
        _drop_map(v, win, hdri)
        v.step(dt=0.0)
        res["drop_sky"] = [v.message, v.scene.sky.envmap.shape[:2], v.scene.sun.angular_diameter_deg,
                           v.scene.sky.source_envmap is not None]
        # C says how a scene file gives that sky (capture has no flag for it: it rendered the file's)
        import contextlib
        import io

        printed = io.StringIO()
        with contextlib.redirect_stdout(printed):
            v.copy_camera()
        head, tail = "(the sky is the map dropped on the window: ", "\nin the scene file"
        table = printed.getvalue().split(head)[1].split(tail)[0] if head in printed.getvalue() else None
        res["drop_sky_table"] = table
        if table is not None:
            recipe = scene_file.parent / "recipe.toml"
            recipe.write_text(SCENE.split("[sun]")[0] + table + "\n")  # the plane and box, that sky, no [sun]
            got = load_scene(recipe)
            res["drop_sky_recipe"] = [float(np.abs(got.sky.envmap - v.scene.sky.envmap).max()),
                                      float(np.abs(got.sun.direction - v.scene.sun.direction).max()),
                                      float(np.abs(got.sun.irradiance - v.scene.sun.irradiance).max()),
                                      got.sky.dome_lights == v.scene.sky.dome_lights]
            # the sun moved in the panel then: no [sun] table beside sun_from_envmap (the two made
            # a file the loader refuses, "give one or the other"); what C prints loads
            home = v.scene.sun
            v.sun_azimuth += 40.0
            v._apply_sun()  # (as the slider does)
            v.step(dt=0.0)
            printed = io.StringIO()
            with contextlib.redirect_stdout(printed):
                v.copy_camera()
            tables = [part.split(")")[0].split("\nin the scene file")[0] for part in printed.getvalue().split("(")[1:]
                      if part.startswith(("the sky", "the sun"))]
            recipe.write_text(SCENE.split("[sun]")[0] + "\n".join(t[t.index("["):] for t in tables if "[" in t) + "\n")
            try:
                res["drop_sky_moved_sun"] = [load_scene(recipe).sun is not None, printed.getvalue()]
            except UserError as exc:
                res["drop_sky_moved_sun"] = [str(exc), printed.getvalue()]
            v._set_sun_controls(home)
            v._apply_sun()
            v.step(dt=0.0)
        bad = scene_file.parent / "bad.npy"
        np.save(bad, np.zeros((4, 4), np.float32))
        _drop_map(v, win, bad)
        res["drop_bad_sky"] = [v.message_is_error, v.message, v.scene.sky.envmap.shape[:2]]
        res["drop_refused_skies"] = []
        for name, env in (("wide.npy", np.ones((4, 6, 3), np.float32)),
                          ("negative.npy", np.full((2, 4, 3), -0.5, np.float32)),
                          ("grey.npy", np.ones((4, 4, 1), np.float32))):
            np.save(scene_file.parent / name, env)
            _drop_map(v, win, scene_file.parent / name)
            res["drop_refused_skies"].append([v.message_is_error, v.message, v.scene.sky.envmap.shape[:2]])
        # a square map is an angular light probe (a 2:1 one equirectangular, as above): the panel's
        # Scene text says so as `radiance info` does, and C's [sky] table names the projection
        from app.info import describe, text

        probe = scene_file.parent / "probe.npy"
        np.save(probe, np.full((8, 8, 3), 0.5, np.float32))
        _drop_map(v, win, probe)
        said = [v.message_is_error, v.message]
        printed = io.StringIO()
        with contextlib.redirect_stdout(printed):
            v.copy_camera()
        table = printed.getvalue().split("(the sky is the map dropped on the window: ")[1].split("\nin the scene")[0]
        recipe = scene_file.parent / "probe_recipe.toml"
        recipe.write_text(SCENE.split("[sun]")[0] + table + "\n")  # C's [sky] table read back by the loader
        try:
            got = load_scene(recipe).sky
            read_back = [got.projection, got.dome_lights == v.scene.sky.dome_lights,
                         got.envmap.shape == v.scene.sky.envmap.shape
                         and float(np.abs(got.envmap - v.scene.sky.envmap).max())]
        except UserError as exc:
            read_back = [str(exc)]
        res["drop_probe"] = [*said, v.scene.sky.envmap.shape[:2], v.scene.sky.projection,
                             text(describe(v.scene)), printed.getvalue(), read_back]
        np.save(scene_file.parent / "wide2.npy", np.full((8, 16, 3), 0.5, np.float32))  # 2:1 after it: latlong again
        _drop_map(v, win, scene_file.parent / "wide2.npy")
        said, printed = v.message, io.StringIO()
        with contextlib.redirect_stdout(printed):
            v.copy_camera()
        res["drop_latlong_after_probe"] = [said, v.scene.sky.projection, printed.getvalue()]
        v.on_drop(win, [str(scene_file)])  # back to the first scene for what follows
        c = v.controller

        # the panel's Scene section (opened): what the loader read, as `radiance info` says it
        real_header = v.imgui.collapsing_header
        v.imgui.collapsing_header = lambda label, *a: label.startswith("Scene") or real_header(label, *a)
        try:
            v.step()
        finally:
            v.imgui.collapsing_header = real_header
        res["scene_text"] = v._scene_text
        # ... and its list of the built-in scenes opens one (the choice made for the panel)
        from app.scene import builtin_scenes

        real_combo = v.imgui.combo
        pick = builtin_scenes().index("cornell") if "cornell" in builtin_scenes() else None
        v.imgui.collapsing_header = lambda label, *a: label.startswith("Scene") or real_header(label, *a)
        v.imgui.combo = lambda label, cur, items, *a: (True, pick) if label.endswith("open a built-in scene") else real_combo(label, cur, items, *a)
        try:
            if pick is not None:
                v.step()
        finally:
            v.imgui.collapsing_header, v.imgui.combo = real_header, real_combo
        res["builtin_opened"] = v.scene.name if pick is not None else None

        # the buffer list marks the buffers no pass writes with the settings of now
        listed = []
        v.imgui.combo = lambda label, cur, items, *a: (listed.append(list(items)) if label == "buffer" else None) or real_combo(label, cur, items, *a)
        try:
            v.request(ao=False)
            v.step()
            v.step()
        finally:
            v.imgui.combo = real_combo
            v.request(ao=True)
            v.step()
        res["buffer_list_ao_off"] = listed[-1] if listed else []

        # Esc: the window closes
        v.on_key(win, g.KEY_ESCAPE, 0, g.PRESS, 0)
        res["esc_closes"] = bool(g.window_should_close(win)) and v.step() is False
    finally:
        v.close()
    return res




def test_render_scale_renders_smaller_and_fills_the_window(xdisplay, tmp_path):
    """--render-scale 0.5: the frame is half the window's size, scaled up bilinearly to fill it;
    the picture matches a capture at that size scaled up the same way."""
    from PIL import Image

    from app.viewer import panel_rect

    scene = tmp_path / "scene.toml"
    scene.write_text(SCENE)
    w, h = 400, 240
    shot, ref = tmp_path / "s.png", tmp_path / "c.png"
    r = _radiance(["view", str(scene), "--frames", "6", "--screenshot", str(shot), "--no-vsync", "--render-scale", "0.5",
                   "--width", str(w), "--height", str(h)], xdisplay, tmp_path)
    assert r.returncode == 0, r.stderr
    assert f"{w}x{h} (rendered at {w // 2}x{h // 2})" in r.stdout
    r = _radiance(["capture", str(scene), "--out", str(ref), "--width", str(w // 2), "--height", str(h // 2)], xdisplay, tmp_path)
    assert r.returncode == 0, r.stderr
    img = np.asarray(Image.open(shot).convert("RGB"), np.float32)
    up = np.asarray(Image.open(ref).convert("RGB").resize((w, h), Image.BILINEAR), np.float32)
    assert img.shape == (h, w, 3)
    px, py, pw, ph = panel_rect(w, h)
    diff = np.abs(img[:, px + pw + 2:] - up[:, px + pw + 2:]).mean()
    assert diff < 3.0, f"mean difference {diff:.2f} against the scaled-up capture"


def test_bad_render_scale_is_refused(capsys, tmp_path):
    from app.cli import main

    assert main(["view", "cornell", "--render-scale", "0.1", "--frames", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--render-scale" in err[0]


def test_bad_refine_is_refused(capsys):
    from app.cli import main

    assert main(["view", "cornell", "--refine", "-1", "--frames", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--refine" in err[0]


def test_view_help_lists_the_controls(capsys):
    from app.cli import main

    with pytest.raises(SystemExit) as exit_:
        main(["view", "--help"])
    assert exit_.value.code == 0
    out = capsys.readouterr().out
    for key in ("W/A/S/D", "Q/E", "Shift", "right drag", "left drag", "scroll", "Tab", "R ", "P ", "C ", "F12",
                "F11", "F5", "drop a file", "Esc", "1280x720"):
        assert key in out, f"{key!r} is not in `radiance view --help`"
    assert "--save-dir DIR where F12 screenshots, F11 OpenEXR images and P camera paths go" in " ".join(out.split())


def test_save_dir_that_cannot_be_written_is_refused(capsys):
    from app.cli import main

    assert main(["view", "cornell", "--save-dir", "/proc", "--frames", "1"]) == 2  # a directory, never writable
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--save-dir /proc" in err[0] and "cannot write" in err[0]


def test_save_dir_that_is_not_there_is_refused_by_name(tmp_path, capsys):
    """A --save-dir that does not exist said "not a directory", as a file there does; it says that
    the directory does not exist, naming it, as the other outputs' missing directories do (the
    viewer does not make it: F12, F11 and P write there only when pressed)."""
    from app.cli import main

    (tmp_path / "f").write_text("")
    for d, words in (("gone", f"directory {tmp_path / 'gone'} does not exist"), ("f", "is a file, not a directory")):
        assert main(["view", "cornell", "--save-dir", str(tmp_path / d), "--frames", "1"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert err == [f"radiance: error: --save-dir {tmp_path / d}: {words}"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f"]


def test_save_dir_under_a_file_names_the_file_as_buffers_does(tmp_path, capsys):
    """A --save-dir under a file (f/sub) said "directory f/sub does not exist", where capture's
    --buffers says what is wrong, "f is not a directory": it says so too."""
    from app.cli import main

    (tmp_path / "f").write_text("")
    d = tmp_path / "f" / "sub"
    for argv in (["view", "cornell", "--frames", "1", "--save-dir", str(d)],
                 ["capture", "cornell", "--out", str(tmp_path / "a.png"), "--buffers", str(d)]):
        assert main(argv) == 2
        assert capsys.readouterr().err.strip().splitlines() == [
            f"radiance: error: {argv[-2]} {d}: {tmp_path / 'f'} is not a directory"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f"]


# ------------------------------------------------------------------------------------------
# What goes wrong while the viewer runs (a second child, at 128x96)


@pytest.fixture(scope="session")
def faults(xdisplay, tmp_path_factory):
    """The failure scenario in a child process: its measurements and its stderr."""
    return _child("faults", xdisplay, tmp_path_factory.mktemp("viewer_faults"))


def _faults_ok(res: dict, key: str):
    """res[key], after checking that the viewer did not raise in that part of the scenario."""
    assert res.get(f"{key}_raised") is None, res[f"{key}_raised"]
    return res[key]


def test_a_gl_error_while_the_panel_is_drawn_is_said_once(faults):
    """The frame checks glGetError after its passes; the buffer view and the panel draw after
    that, and their errors were cleared unread by the next frame."""
    said = _faults_ok(faults[0], "gl_error")
    assert said == [[True, "OpenGL reported GL_INVALID_VALUE while the window's buffer view or panel was drawn: "
                           "something may not be drawn as asked"]], said  # once, for two frames


def test_two_saves_in_one_second_keep_both_files(faults):
    names = _faults_ok(faults[0], "same_second")
    assert len(names["png"]) == 2 and len(names["exr"]) == 2, names


def test_saves_into_a_missing_directory_say_so_and_the_viewer_goes_on(faults):
    r, stderr = _faults_ok(faults[0], "missing_dir"), faults[1]
    line, queued, drew = r["f12"]
    assert line.startswith("screenshot not saved: ") and "does not exist" in line and not queued and drew
    assert r["f11"][0] is None and r["f11"][1].startswith("HDR image not saved: ")
    assert r["p_kept"] and "P saves again" in r["p_message"]  # the recorded poses are not lost
    assert r["p_saved_poses"] == r["p_poses"] >= 2
    assert f"radiance view: {line}\n" in stderr  # one line on stderr too


def test_an_os_error_while_writing_leaves_nothing_and_the_viewer_goes_on(faults):
    r = _faults_ok(faults[0], "write_error")
    for what in ("screenshot", "HDR image", "camera path"):
        line, drew = r[what]
        assert line.startswith(f"{what} not saved: ") and "File too large" in line and drew, line
    assert r["left"] == [], "temporaries or half-written files were left"


def test_an_hdr_save_with_nan_pixels_says_so_in_the_panel(faults):
    (saved, line, error), stderr = _faults_ok(faults[0], "non_finite_hdr"), faults[1]
    assert saved and line.startswith("saved ") and "1 warning: " in line, line
    assert "12288 of its 12288 pixels are NaN or infinite (layer " in line, line  # (the image's default RGB layer)
    assert error and f"radiance view: {line}\n" in stderr  # red in the panel, and one line on stderr


def test_a_setting_whose_shader_does_not_compile_is_not_applied(faults):
    r = _faults_ok(faults[0], "shader")
    line, drew, tile = r["broken"]
    assert drew and tile == 8
    assert line.startswith("tile not applied: shaders/tile_classify.comp:"), line
    assert r["fixed_tile"] == 16  # with the shader mended, the same setting applies


def test_a_resize_in_the_frame_of_a_setting_that_does_not_compile_stays(faults):
    """Taking back a setting whose shader does not compile took back the window's new size asked
    for in the same frame too ('width, height, tile not applied'), the frame staying 128x96 in a
    160x120 window."""
    size, tile, line = _faults_ok(faults[0], "shader_and_resize")
    assert size == [160, 120] and tile == 8
    assert line.startswith("tile not applied: shaders/tile_classify.comp:"), line


def test_a_scene_whose_first_render_does_not_compile_is_not_opened(faults):
    opened, line, kept, drew, mended, swapped, drew_mended, compiled = _faults_ok(faults[0], "reload_variant")
    assert not opened and kept and drew
    assert line.startswith("open failed, the last good scene stays: shaders/tonemap.frag:"), line
    assert mended and swapped and drew_mended and compiled == 0  # (the scene's tone map compiled before the break)


def test_an_iconified_window_draws_nothing(faults):
    drew, rendered, back = _faults_ok(faults[0], "iconify")
    assert drew is False and rendered == 0 and back is True


def test_a_scene_without_lights_says_why_it_is_black(faults):
    note, shown, black, lit_note, reset = _faults_ok(faults[0], "unlit")
    assert black and note and note.startswith("nothing lights the surfaces") and shown
    assert lit_note is None  # the sun slider lit it
    # "reset sun" takes it away again, sliders included (they kept 3 W/m^2, and a slider's next
    # move lit the scene again)
    assert reset == [True, 0.0, True]


def test_the_panels_fps_leaves_out_frames_that_compiled_shaders(faults):
    """A new scene's first frame and a frame that compiles a new shader variant take far longer
    than the rest: the panel's FPS leaves them out (it showed 1.6 FPS for a 1.9 FPS view)."""
    compiled, kept_mean, (fps, ms) = _faults_ok(faults[0], "fps")
    assert compiled == [True, False, False, True, False], compiled
    assert ms == pytest.approx(kept_mean) and fps == pytest.approx(1000.0 / ms)


def test_odd_window_sizes_draw(faults):
    from app.viewer import panel_rect

    assert _faults_ok(faults[0], "sizes") == {"1x1": [16, 16], "333x177": [333, 177], "17x9": [17, 16], "128x96": [128, 96],
                                              "panel": list(panel_rect(128, 96))}


def test_a_resize_in_the_frame_of_a_refused_value_is_applied(faults):
    """A settings request that fails validation dropped every change asked for in that frame:
    the window's new size with it, and the frame stayed 128x96 in a 160x120 window."""
    size, vpls, message = _faults_ok(faults[0], "resize_and_refused")
    assert size == [160, 120] and vpls == 16 and "vpls" in message


def test_one_mesh_is_counted_as_one(faults):
    """A dropped file of one mesh said 'opened cornell_red.glb: 1 meshes, ...', the panel's
    header 'Scene: 1 meshes, ...' (and one pose saved '1 poses')."""
    line, header = _faults_ok(faults[0], "one_mesh")
    assert line.startswith("opened cornell_red.glb: 1 mesh, ") and " triangles (" in line, line
    assert header.startswith("Scene: 1 mesh, ") and header.endswith(" triangles"), header
    from app.viewer import _counted

    assert (_counted(1, "pose"), _counted(3, "pose"), _counted(2, "mesh", "meshes")) == ("1 pose", "3 poses", "2 meshes")


def test_the_panel_fits_a_high_dpi_window(faults):
    """A high-DPI window's framebuffer has 2x its size in pixels, imgui's coordinates are the
    window's: the panel was sized from the framebuffer and ran off the window (220x176 in 128x96)."""
    (x, y, w, h), (dw, dh), size = _faults_ok(faults[0], "hidpi")
    assert (dw, dh) == (128, 96) and size == [256, 192]
    assert x >= 0 and y >= 0 and x + w <= dw and y + h <= dh, (x, y, w, h)


def test_panel_names_each_settings_flag_and_unit(faults):
    from app.cli import SETTING_FLAGS

    tips, labels = _faults_ok(faults[0], "panel")
    for name, (flag, _) in SETTING_FLAGS.items():
        if name not in ("width", "height"):  # the window's
            assert any(t.startswith(f"{name}: {flag}") for t in tips), f"no tooltip names {flag}"
    for label in ("shadow bias (texels)", "vpl eps (m)", "ao radius (m)"):
        assert label in labels


def test_a_path_recording_at_close_is_saved_elsewhere_or_said_lost(faults):
    r, stderr = _faults_ok(faults[0], "close_save"), faults[1]
    gone = r["gone"]
    assert gone["error"] is None and not gone["recording"] and len(gone["files"]) == 1 and gone["poses"][0] >= 3
    line = gone["message"]
    assert line.startswith("camera path not saved: ") and "does not exist; saved " in line, line
    assert f"saved {gone['files'][0]} instead ({gone['poses'][0]} poses" in line and f"radiance view: {line}\n" in stderr
    full = r["no space"]
    assert full["files"] == [] and full["left"] == [], full
    assert full["error"].startswith("camera path of ") and " poses lost at close: " in full["error"], full["error"]
    assert "\n" not in full["error"] and full["error"].count("File too large") >= 2  # the current and temporary dirs
    assert "does not exist" in full["error"]  # --save-dir's own failure first


def test_pass_table_rows_add_up_to_the_frame(faults):
    """The panel's pass table holds the passes and the viewer's own work (the still view's
    refinement, the buffer view, the panel, the swap, ...), each fenced as the passes are: the
    rows add up to the frame's wall time less the few lines between them."""
    from app.viewer import STEP_ROWS

    r = _faults_ok(faults[0], "timings")
    steps = r["steps"]
    refining = [s for s in steps if s["passes"] and s["refine_n"] > 1]
    done = [s for s in steps if not s["passes"]]
    assert refining and done and [s["refine_n"] for s in steps][-1] == 4
    for s in steps:
        labels = [name for name, _ in s["rows"]]
        for part in ("events", "set-up", "buffer view", "probe", "panel", "swap"):
            assert STEP_ROWS[part] in labels, (part, labels)
        assert (STEP_ROWS["refine"] in labels) == (s in refining)
        assert labels[labels.index(STEP_ROWS["set-up"]) + 1:][:len(s["passes"])] == s["passes"]  # in the frame's order
        assert s["frame"] == s["frame_time"]
        total = sum(sec for _, sec in s["rows"])
        assert 0.0 < total <= s["frame"], s  # parts of one frame, none counted twice
    # what is left out (a few lines of Python between the parts) is small beside a rendered frame
    assert min(1.0 - sum(sec for _, sec in s["rows"]) / s["frame"] for s in refining) < 0.1
    for label in ("refine (mean, tone map)", "panel (this table)", "block_gather", "total", "frame (wall)"):
        assert label in r["texts"], label
    # the timer the times are of (the column said "ms"): at the column, or where the panel is too
    # narrow for that header (its columns cut off), in the note right above the table
    assert "ms (CPU clock)" in r["texts"] or {"ms", "(glFinish after each, CPU clock)"} <= set(r["texts"]), r["texts"]
    assert r["untimed"] == [None, []]  # the fences off: no rows
    assert r["untimed_fences"] == 0  # and no ctx.finish() in a frame drawn with the timing off


def test_a_panel_section_that_raises_is_said_and_skipped_and_the_viewer_goes_on(faults):
    """A widget's exception used to end the viewer with imgui's "Missing EndTable()" assert
    (the table, styles and wrap positions left open), hiding the cause."""
    r, stderr = _faults_ok(faults[0], "panel_error"), faults[1]
    assert r["drew"] == [True] * 4 and r["rendered"] == 4
    line = r["message"]
    assert line.startswith("the panel's pass timings section failed and is skipped until a setting changes: "
                           "ValueError: a progress bar that raises (test_viewer.py:"), line
    assert "\n" not in line and stderr.count(f"radiance view: {line}\n") == 2  # at the failure and at the retry
    assert r["bars"] == 1  # skipped in the three frames after
    assert len(r["in_place"]) == 3 and r["in_place"][0].startswith("pass timings: not shown, it failed: ValueError")
    assert r["lights_headers"] == 4  # the sections after it are drawn every frame
    assert r["bars_after_change"] == 2 and r["mended"] == [True, True]
    assert r["between"] == "'between the sections'" and r["after_between"] is True
    assert "IM_ASSERT" not in stderr and "Missing" not in stderr


def test_panel_keeps_values_beyond_its_sliders_and_types_them(faults):
    """A value a flag gave beyond a slider's common range is not clamped by drawing the panel
    (nor is a seed past imgui's 32-bit integers: shown as text, it used to end the viewer);
    the exposure and refine sliders span --exposure's and --refine's ranges; Ctrl+click types
    3.5 m into the VPL eps slider, which ends at 1 m."""
    from app.settings import MAX_EV

    r = _faults_ok(faults[0], "ranges")
    assert r["kept"] == r["set"] == {"vpl_eps": 2.0, "ao_radius": 10.0, "rsm_budget": 100, "vpl_seed": 2 ** 40,
                                     "exposure": -25.0, "refine": 4000}
    assert r["spans"] == {"EV": [-MAX_EV, MAX_EV], "refine (samples)": [0, 4096]}
    assert r["refine_refused"] == [4000, "refine: 5000 is outside 0..4096"]
    # a render scale typed past the slider's ends is refused in one line, not clamped without a word
    assert r["scale_refused"] == [[True, f"render scale: {t} is outside 0.25..1", {}] for t in ("2", "0.1", "nan")]
    assert r["scale_taken"] == [0.5, {"width": 64, "height": 48}]
    assert r["typed"] == pytest.approx(3.5)


def test_a_setting_a_pass_refuses_at_render_is_taken_back(faults):
    """A settings change the frame refuses as it renders (a UserError of a pass: more spot shadow
    maps than the atlas holds, as 100 shadowed point lights and the area-light slider at 127 make)
    escaped the viewer's loop, and the window closed with exit 2 at the slider's move."""
    drew, is_error, line, spot_shadows, drew_after = _faults_ok(faults[0], "refused_at_render")
    assert drew and drew_after and is_error and spot_shadows is False
    assert line.startswith("spot_shadows not applied: ") and "\n" not in line, line
    assert line.endswith("3 spot shadow maps (a point light counts 6, an area-light sample or a spot over 84 degrees 5): at most 2"), line


def test_the_last_message_is_in_sight_under_the_sections(faults):
    """The panel's message (a reload that failed, a file not saved) was its last section: with the
    pixel probe and the pass table open, as they are at first, it lay below the panel's bottom,
    at 1280x720 too, and the user saw no word of why the edit did not show."""
    from app.viewer import ERROR_COLOUR

    (x0, y0, x1, y1, colour), (px, py, pw, ph) = _faults_ok(faults[0], "message_in_sight")
    assert colour == list(ERROR_COLOUR)
    assert px <= x0 and x1 <= px + pw and py < y0 and y1 <= py + ph, ((x0, y0, x1, y1), (px, py, pw, ph))


def test_the_panels_re_rendered_line_is_wrapped_inside_the_panel(faults):
    """The panel's line of the light maps re-rendered ("re-rendered: RSMs of 0 lights (0 tiles),
    shadow maps of ...; budget 4 lights") ran past the panel's right edge at 1280x720, cut off
    there (its budget out of sight). It wraps at the panel's edge now."""
    got = _faults_ok(faults[0], "rerendered_line")
    assert got is not None  # (the line was drawn: the section is open)
    end, right, text = got
    assert end <= right, (end, right, text)


def test_a_long_message_in_a_small_window_scrolls_under_the_sections(faults):
    """A long message (a loader's line with a long path) took the height it needed under the
    sections: below 1280x720 the sections were squeezed to 4 px (no control left to reach) and
    the message ran past the panel's bottom, where nothing scrolls. It takes at most 40% of the
    panel now, in a child that scrolls to its last line."""
    sections, (text_h, x, y, w, h, scroll_max), (px, py, pw, ph) = _faults_ok(faults[0], "long_message")
    assert sections > 0.4 * ph, (sections, ph)  # (4 px, as the message took the rest)
    assert px <= x and x + w <= px + pw and py < y and y + h <= py + ph, ((x, y, w, h), (px, py, pw, ph))
    assert h < text_h and scroll_max == pytest.approx(text_h - h, abs=1.0), (text_h, h, scroll_max)


def test_a_panel_collapsed_while_the_window_is_resized_opens_at_its_place(faults):
    """A collapsed panel's size is its title bar's: a resize refitted that as the panel's size,
    and the panel opened again 32 px high (to be dragged back to its size by hand)."""
    from app.viewer import panel_rect

    opened, collapsed, reopened = _faults_ok(faults[0], "collapsed_resize")
    assert opened == list(panel_rect(400, 300)) and collapsed[3] < 40  # (collapsed: the title bar alone)
    assert reopened == list(panel_rect(500, 360)), reopened


def test_keys_typed_into_a_slider_just_made_a_text_field_do_not_move_the_camera(faults):
    """Ctrl+click turns a slider into a text field in the frame of the click; imgui's
    want_capture_keyboard, set at that frame's start, still said the keyboard was free, so the
    "e" of a "1e-3" typed at once (at a few frames a second, the next poll) also moved the camera
    down, and started the still view's refinement over."""
    field, moved, scale, still_active = _faults_ok(faults[0], "typed_keys")
    assert field and not still_active  # (a text field was typed into, then given up with Esc)
    assert moved == 0.0 and scale == 1.0


def test_a_key_pressed_after_a_click_leaves_a_text_field_moves_the_camera(faults):
    """A left click in the picture ends a text field (a slider Ctrl+clicked); imgui's
    want_capture_keyboard, set as its frame starts, still said the keys were the panel's in the
    frame after the one that let the field go, and a W pressed then, or in the click's own
    poll, was dropped (held down, the camera did not move)."""
    (field, moved, _, active), (field2, moved2, stale, active2) = _faults_ok(faults[0], "click_out_keys")
    assert field and field2 and not active and not active2, (field, field2, active, active2)  # (text fields, let go by the click)
    assert stale  # (imgui's flag was a frame old when the W came: what the fix no longer reads)
    assert moved == pytest.approx(moved2) and moved > 0.0, (moved, moved2)


def test_keys_typed_after_a_click_out_and_back_into_a_field_do_not_move_the_camera(faults):
    """A click in the picture let the keys go to the camera until a panel frame ended with no field
    active; a Ctrl+click back into a slider in the same poll (a few FPS) did not take them back, and
    the "e" typed into the field moved the camera down too (0.86 m in 0.6 s)."""
    field, moved, active = _faults_ok(faults[0], "click_out_then_in_keys")
    assert field and active, (field, active)  # (a text field, and again after the clicks)
    assert moved == 0.0, moved


def test_a_path_being_recorded_is_saved_when_another_scene_opens(faults):
    """Another scene opened while P recorded: the new scene's poses joined the old scene's path,
    which P then saved under the old scene's name. Now the path is saved as the scene changes,
    with the old scene's poses alone, and the message says so."""
    opened, recording, msg, files, path, shown, red, elsewhere, elsewhere_red = _faults_ok(faults[0], "record_then_open")
    assert opened and shown == "cornell" and not recording and not red, (opened, shown, recording, red)
    # saved elsewhere than --save-dir (gone): the open's line says so, in red
    assert "stopped: camera path not saved: " in elsewhere and " instead (" in elsewhere and elsewhere_red, elsewhere
    assert "the camera path being recorded stopped: saved " in msg and files[-1] in msg, msg
    n, scene, last_is_old = path
    assert n == 3 and scene != "cornell" and last_is_old, path


def test_a_path_being_replayed_stops_when_another_scene_opens(faults):
    """A camera path replayed when another scene opened went on driving the new scene's camera
    with the old scene's poses, and a real-time replay's end closed the window on the new scene.
    Now the replay stops as the scene opens (the open's line says so), the new scene's camera is
    the user's, and the run goes on until it is closed (or --frames)."""
    fixed, realtime, steps, (since, line) = _faults_ok(faults[0], "replay_then_open")
    # the exit line's mean is cornell's frames since it opened (in the 3rd step: index 2)
    assert since == 2 and " (3 of cornell, opened after frame " in line, (since, line)
    opened = [c for c in fixed if c[0] == "opened"]
    assert len(opened) == 1, fixed
    _, home, msg, stopped = opened[0]
    assert stopped and "the camera path replay stopped (0.3 s, recorded in scene)" in msg, msg
    after = [c for c in fixed[fixed.index(opened[0]) + 1:]]
    assert [c[0] for c in after] == ["cornell"] * 3, fixed
    for _, pos in after:  # the scene's own camera, not the path's poses (x 5..6 m, y 5 m)
        np.testing.assert_allclose(pos, home, atol=1e-9)
    before = [c for c in fixed[:fixed.index(opened[0])]]
    assert before and all(c[1][1] == pytest.approx(5.0) for c in before), before  # the path drove it before
    # real time: the old path's 0.3 s end (the 3rd frame) no longer closes the window
    assert steps == 6 and [c[0] for c in realtime[-4:]] == ["cornell"] * 4, (steps, realtime)


def test_another_scene_opened_takes_its_own_obscurance_radius_and_dome_lights(faults):
    """An [ao] radius or dome-light count set in the panel was kept for the next scene opened:
    cornell (its [ao] radius 0.15 m for a 0.55 m box, [sky] dome_lights 16) opened after 0.8 m
    and 4 dome lights were set for another scene got those, and an exposure of 3 EV. Now an open
    goes back to the command line's (here none given: the file's, automatic), and says so; a
    reload of the same scene keeps them."""
    asked, reloaded, (radius, dome, used, n_dir, exposure), msg = _faults_ok(faults[0], "scene_settings_on_open")
    assert asked == [0.9, 4, 3.0] and reloaded == [pytest.approx(0.8), 4, 3.0], (asked, reloaded)
    assert radius is None and dome is None and used == pytest.approx(0.15), (radius, dome, used)
    assert n_dir == 16 + 1, n_dir  # cornell's 16 dome lights and its sun
    # the exposure set for the last scene's brightness too (cornell was shown at its EV): automatic again
    assert exposure is None, exposure
    # (the panel's float32 radius in 4 digits and metres: it read 'ao radius 0.800000011920929 -> 0.15 m')
    assert ("; ao radius 0.8 m -> 0.15 m (the scene's), dome lights 4 -> 16 (the scene's), exposure 3 EV -> automatic: "
            "the panel's were") in msg, msg


def test_the_opens_line_gives_the_scene_settings_in_4_digits_and_metres():
    """The open's line gave a radius set in the panel as its float32 (0.800000011920929) and the
    command line's without its unit ('0.9 -> 0.5 (the command line's)') beside the scene's
    '0.15 m'."""
    from app.settings import Settings
    from app.viewer import scene_settings_text

    panel = Settings(ao_radius=float(np.float32(0.8)), dome_lights=4)
    scene = {"ao_radius": 0.15, "dome_lights": 16}
    assert scene_settings_text(panel, Settings(), scene) == (
        "; ao radius 0.8 m -> 0.15 m (the scene's), dome lights 4 -> 16 (the scene's): the panel's were the last scene's")
    assert scene_settings_text(panel, Settings(ao_radius=0.5, dome_lights=4), scene) == (
        "; ao radius 0.8 m -> 0.5 m (the command line's): the panel's were the last scene's")
    assert scene_settings_text(panel, panel, scene) == ""
    # the exposure: an EV set in the panel for one scene's brightness, back to automatic or the command line's
    assert scene_settings_text(Settings(exposure=float(np.float32(3.1))), Settings(), scene) == (
        "; exposure 3.1 EV -> automatic: the panel's were the last scene's")
    assert scene_settings_text(Settings(), Settings(exposure=-1.5), scene) == (
        "; exposure automatic -> -1.5 EV (the command line's): the panel's were the last scene's")


def test_the_panels_plot_and_fps_start_over_when_another_scene_opens(faults):
    """The panel's frame-time plot (and its FPS) kept the old scene's frames after another scene
    opened, the two scenes mixed for 240 frames, and the open's frame (the load and the first
    render, seconds for `building`) in the plot as its tallest bar. Now they start over with the
    scene opened, leaving out the open's frame, as the exit line's mean does."""
    opened, before, plotted, kept, (fps, ms), compiled = _faults_ok(faults[0], "plot_on_open")
    assert opened == "cornell" and before >= 3, (opened, before)
    assert plotted == pytest.approx(kept[:2], rel=1e-6), (plotted, kept)  # cornell's 2 frames after the open's
    # (the FPS after the last frame: cornell's 3 frames after the open's, which compiled)
    assert compiled == [True, False, False, False] and ms == pytest.approx(sum(kept) / 3), (compiled, ms, kept)
    assert fps == pytest.approx(1000.0 / ms)


def test_a_false_colour_range_fixed_for_one_scene_is_not_the_next_ones(faults):
    """A false-colour range fixed by hand ("fix the range") was kept when another scene opened:
    its luminances shown saturated or black on the last scene's scale. Now the open goes back to
    the automatic range, and its line says so; a reload keeps a fixed range (the same scene, an
    edit compared on one scale), and the automatic range follows the reloaded content."""
    auto, brighter, (kept, kept_shown), fixed, shown, msg = _faults_ok(faults[0], "false_colour_range_on_open")
    assert brighter[1] > 30 * auto[1], (auto, brighter)  # the sun 100x brighter
    assert kept == pytest.approx([2e4, 3e5]) and kept_shown == pytest.approx([2e4, 3e5]), (kept, kept_shown)
    assert fixed is None and shown[1] < 2e4 and 0 < shown[0] < shown[1], (fixed, shown)
    assert "; the false-colour range fixed at 2e+04 .. 3e+05 was the last scene's: automatic again" in msg, msg


def test_a_false_colour_range_fixed_in_one_unit_is_not_kept_over_a_buffer_of_another(faults):
    """A range fixed by hand on an irradiance buffer (lux) was kept over the display's luminance
    (cd/m^2): numbers of another quantity shown on its scale. Now a buffer of another unit goes
    back to the automatic range and says so; one of the same unit keeps it."""
    (same, same_shown), fixed, unit, shown, msg = _faults_ok(faults[0], "false_colour_range_of_another_unit")
    assert same == pytest.approx([10.0, 1000.0]) and same_shown == pytest.approx([10.0, 1000.0]), (same, same_shown)
    assert fixed is None and unit is None and shown != pytest.approx([10.0, 1000.0]) and 0 < shown[0] < shown[1], (fixed, shown)
    assert msg == "the false-colour range fixed at 10 .. 1e+03 lux is not one of display (cd/m^2): automatic again", msg


def test_another_scene_opened_drops_the_last_scenes_pending_values_and_clock(faults):
    """An [ao] radius asked for in the last scene's panel and not yet applied (a slider moved in
    the frame before a file was dropped) was applied to the scene opened, and its spots'
    animation started at the last scene's time. A window size asked for is still applied."""
    clock, radius, used, time_s, size = _faults_ok(faults[0], "pending_and_clock_on_open")
    assert clock >= 2.0 and radius is None and used == pytest.approx(0.15), (clock, radius, used)
    assert time_s == pytest.approx(0.5) and size == [128, 96], (time_s, size)


def test_a_reload_shows_the_files_new_field_of_view(faults):
    """The scene file's [camera] fov_y edited and saved: the reload kept the old file's field of
    view until R (no control changes it); the pose flown stays."""
    fov, pose_kept = _faults_ok(faults[0], "reload_fov")
    assert fov == pytest.approx(30.0) and pose_kept, (fov, pose_kept)


def test_a_file_that_does_not_open_leaves_the_scene_its_state_and_its_plot(faults):
    """A dropped file that does not load: the scene stays with its state (a fixed false-colour
    range, a value asked for in its panel, its animation clock, its plot), and the frame that
    tried to load it, its time the load's, is left out of the plot and the FPS (it was in them)."""
    name, shown, (msg, red), flags, plotted, fixed, radius, clock, (loaded, n) = _faults_ok(faults[0], "failed_drop")
    assert shown == name and msg.startswith("open failed, the last good scene stays: ") and red, (name, shown, msg)
    assert list(fixed) == [1.0, 100.0] and radius == pytest.approx(0.3) and clock == pytest.approx(0.5), (fixed, radius, clock)
    assert flags == [True, False] and plotted == 1, (flags, plotted)  # (the next frame alone added to the plot)
    # (and out of the exit line's mean: it was in it; the child's earlier parts failed loads too)
    assert n - 2 in loaded and n - 1 not in loaded, (loaded, n)


def test_a_screenshot_asked_for_in_the_frame_of_a_drop_is_named_after_the_scene_it_shows(faults):
    """F12, then a file dropped, in one frame's events: the screenshot is taken after that frame,
    the opened scene's, and was named after the scene before it."""
    old, shown, new_files, msg = _faults_ok(faults[0], "f12_then_drop")
    assert shown == "cornell" and old != "cornell", (old, shown)
    assert not new_files[old] and len(new_files["cornell"]) == 1, new_files
    # the open's line (its warnings, the settings it reset) stays, the save after it (it was replaced)
    assert msg.startswith("opened cornell") and "; saved " in msg and msg.endswith(new_files["cornell"][0]), msg


def test_a_reload_keeps_the_command_lines_camera_over_the_files(faults):
    """`radiance view SCENE --fov 60 --camera-position ...`, the file saved again: the reload
    showed the file's fov_y (45) in place of --fov's, and R after it went to the file's view, not
    the command line's as at the start. Another scene opened, and reloaded, has its own camera."""
    fov, (home_fov, home_position), other_fov, others_file_fov = _faults_ok(faults[0], "reload_camera_flags")
    assert fov == pytest.approx(60.0), fov
    assert home_fov == pytest.approx(60.0) and home_position == pytest.approx([0.5, 1.5, 3.5]), (home_fov, home_position)
    assert other_fov == pytest.approx(others_file_fov) and others_file_fov != pytest.approx(60.0), (other_fov, others_file_fov)


def test_a_buffer_view_the_opened_scene_has_not_got_says_it_shows_display(faults):
    """The buffer view on a buffer the next scene opened has not got (gbuf_emission, its
    emitters gone): the window went back to display, and the panel's selector too, with nothing
    said. Now the open's line says which buffer it has not got."""
    shown, view, msg = _faults_ok(faults[0], "view_without_its_buffer")
    assert shown == ["gbuf_emission", True] and view == "display", (shown, view)
    assert msg.startswith("opened scene.toml") and "; it has no gbuf_emission: the window shows display" in msg, msg


def test_r_after_a_reload_that_changed_the_bounds_flies_at_the_new_bounds_speed(faults):
    """A reload kept the controller's base speed (half the bounding radius per second) of the
    old bounds: a scene file whose floor grew 10x, reloaded, then R, flew at the old pace. The
    speed flown at the reload stays the user's; R now takes the new bounds' speed."""
    (speed, base, radius), kept, after_r, new_radius = _faults_ok(faults[0], "reload_rescaled")
    assert new_radius > 5 * radius, (radius, new_radius)
    assert kept == pytest.approx(speed)  # the reload keeps what the user flies at
    assert base == pytest.approx(0.5 * radius) and after_r == pytest.approx(0.5 * new_radius), (base, after_r, new_radius)


def test_the_exit_line_leaves_out_a_reloads_frame(faults):
    """A scene file saved while the viewer runs reloads in that frame's step (the load and its
    first render: seconds for `building`), and the exit line's mean took that frame in (the
    panel's FPS leaves it out). Now the viewer hands the frames that compiled shaders to the
    exit line, which leaves them out and says how many."""
    msg, at, line = _faults_ok(faults[0], "reload_in_the_exit_line")
    assert msg.startswith("reloaded scene.toml"), msg
    assert len(at) == 1 and 0 <= at[0] < 4, at
    assert " less 1 that compiled shaders" in line or " less 2 that compiled shaders" in line, line


def test_a_mesh_named_before_it_exists_reloads_the_scene_when_it_appears(faults):
    """Only the files that were there were watched: a scene file saved with a mesh not exported
    yet failed its reload ("not found"), and the mesh appearing did nothing."""
    (is_error, line, meshes), meshes_after, msg = _faults_ok(faults[0], "missing_then_made")
    assert is_error and line.startswith("reload failed, the last good scene stays: ") and "later.off" in line, line
    assert meshes == 2 and meshes_after == 3 and msg.startswith("reloaded scene.toml: 3 meshes"), msg


def test_a_scene_file_saved_again_while_it_reloads_is_reloaded_again(faults):
    """The watcher took the files' stamps after the reload had read them: a save made while the
    scene loaded (2.5 s for `building` on llvmpipe, most of it the first render's shadow maps)
    was taken as loaded, and the window kept the first save's scene."""
    saved, first, last = _faults_ok(faults[0], "saved_while_loading")
    assert saved and first == pytest.approx([0.2, 0.3, 0.8])
    assert last == pytest.approx([0.1, 0.9, 0.1])


def _faults(scene_path: str, out_dir: str) -> dict:
    import resource
    import signal
    import traceback

    from app import SHADER_DIR
    from app.scene import load_scene
    from app.settings import Settings
    from app.viewer import Viewer

    out = Path(out_dir)
    res: dict = {}
    v = Viewer(load_scene(scene_path), Settings(width=128, height=96, vpls=16, rsm_size=16, shadow_size=256, tile=8),
               save_dir=out, vsync=False)
    g, win = v.glfw, v.window

    def part(key, fn):  # a part that raises is reported to its test, and the others still run
        try:
            res[key] = fn()
        except Exception:
            res[key], res[f"{key}_raised"] = None, traceback.format_exc()[-2000:]

    def saved(pattern):
        return sorted(p.name for p in out.glob(pattern))

    def same_second():
        v._stamp = lambda: "20000101-000000"
        for key in (g.KEY_F12, g.KEY_F11, g.KEY_F12, g.KEY_F11):
            v.on_key(win, key, 0, g.PRESS, 0)
            v.step(dt=0.0)
        del v._stamp
        return {"png": saved("radiance-*-20000101-000000*.png"), "exr": saved("radiance-*-20000101-000000*.exr")}

    def missing_dir():
        v.save_dir = out / "gone"
        r = {}
        v.on_key(win, g.KEY_F12, 0, g.PRESS, 0)  # refused at the key, before the frame is drawn
        r["f12"] = [v.message, v.want_screenshot is not None, v.step(dt=0.0)]
        r["f11"] = [v.save_hdr(), v.message]
        v.on_key(win, g.KEY_P, 0, g.PRESS, 0)
        v.step(dt=0.1)
        v.step(dt=0.1)
        v.on_key(win, g.KEY_P, 0, g.PRESS, 0)
        r["p_kept"], r["p_message"], r["p_poses"] = v.recording is not None, v.message, len(v.recording or [])
        v.save_dir.mkdir()
        v.on_key(win, g.KEY_P, 0, g.PRESS, 0)  # P again: saved now
        files = list(v.save_dir.glob("camera-path-*.json"))
        r["p_saved_poses"] = len(CameraPath.load(files[0])) if len(files) == 1 else None
        v.save_dir = out
        return r

    def non_finite_hdr():
        # NaN pixels kept in F11's OpenEXR: the warning was on stderr alone, behind the window
        v.shown_radiance = lambda: np.full((96, 128, 3), np.nan, np.float32)
        try:
            path = v.save_hdr()
        finally:
            del v.shown_radiance
        return [path is not None and path.is_file(), v.message, v.message_is_error]

    def write_error():
        # a real OS error from the writes: files over 1 kB fail with EFBIG (SIGXFSZ ignored)
        d = out / "small"
        d.mkdir()
        v.save_dir, r = d, {}
        v.on_key(win, g.KEY_P, 0, g.PRESS, 0)
        for _ in range(40):
            v.step(dt=0.05)
        limits = resource.getrlimit(resource.RLIMIT_FSIZE)
        old = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (1000, limits[1]))
        try:
            for what, key in (("screenshot", g.KEY_F12), ("HDR image", g.KEY_F11), ("camera path", g.KEY_P)):
                v.on_key(win, key, 0, g.PRESS, 0)
                drew = v.step(dt=0.0)  # (F12 writes after this frame)
                r[what] = [v.message, drew]
        finally:
            resource.setrlimit(resource.RLIMIT_FSIZE, limits)
            signal.signal(signal.SIGXFSZ, old)
        v.recording, v.save_dir = None, out
        r["left"] = sorted(p.name for p in d.iterdir())
        return r

    def broken_shaders(folder: str, name: str) -> Path:
        """A copy of the shaders under out/folder with `name` made not to compile."""
        broken = out / folder
        shutil.copytree(SHADER_DIR, broken)
        f = broken / name
        f.write_text(f.read_text().replace("void main", "void main( garbage", 1))
        return broken

    def shader():
        # a shader file broken while the viewer runs: the variant a new setting needs does not compile
        broken = broken_shaders("shaders", "tile_classify.comp")
        root, v.frame.shaders.root = v.frame.shaders.root, broken
        try:
            v.request(tile=16)
            r = {"broken": [None, v.step(dt=0.0), v.settings.tile]}
            r["broken"][0] = v.message
        finally:
            v.frame.shaders.root = root
        v.request(tile=16)
        v.step(dt=0.0)
        r["fixed_tile"] = v.settings.tile
        v.request(tile=8)
        v.step(dt=0.0)
        return r

    def one_mesh():
        # a file of one mesh opened (dropped on the window): its line and the Scene header count it
        labels, real = [], {n: getattr(v.imgui, n) for n in ("collapsing_header", "text_disabled")}
        assert v.open_scene(ROOT / "scenes" / "meshes" / "cornell_red.glb"), v.message
        r = [v.message]
        for n, f in real.items():  # (the headers' labels, and the grey line a narrow one's counts go to)
            setattr(v.imgui, n, lambda label, *a, f=f: (labels.append(label.split("###")[0]), f(label, *a))[1])
        try:
            v.step(dt=0.0)
        finally:
            for n, f in real.items():
                setattr(v.imgui, n, f)
        assert v.open_scene(Path(scene_path)), v.message
        i = next(i for i, label in enumerate(labels) if label.startswith("Scene"))
        return r + [labels[i] if labels[i] != "Scene" else f"Scene: {labels[i + 1]}"]

    def shader_and_resize():
        # the window resized in the frame of a setting whose shader does not compile: the setting
        # is taken back, the new size stays
        broken = broken_shaders("shaders_rs", "tile_classify.comp")
        root, v.frame.shaders.root = v.frame.shaders.root, broken
        try:
            v.handle_resize(160, 120)
            v.request(tile=4)
            v.step(dt=0.0)
            r = [list(v.frame.size), v.settings.tile, v.message]
        finally:
            v.frame.shaders.root = root
            v.handle_resize(128, 96)
            v.step(dt=0.0)
        return r

    def reload_variant():
        # a shader that fails only when a scene first renders (here the tone map's, made on first
        # use) while another scene is opened: the open fails, the last good scene stays and draws
        broken = broken_shaders("shaders_tm", "tonemap.frag")
        before = v.frame
        root, v.frame.shaders.root = v.frame.shaders.root, broken
        try:
            opened = v.open_scene(Path(scene_path))
            r = [opened, v.message, v.frame is before, v.step(dt=0.0)]
        finally:
            v.frame.shaders.root = root
        # mended, it opens (the library kept no broken program; the others it compiled are shared)
        compiled = v.shaders.compiled
        return r + [v.open_scene(Path(scene_path)), v.frame is not before, v.step(dt=0.0), v.shaders.compiled - compiled]

    def iconify():
        v.on_iconify(win, 1)
        n = v.frame.frame_index
        drew = v.step(dt=0.0)
        rendered = v.frame.frame_index - n
        v.on_iconify(win, 0)
        return [drew, rendered, v.step(dt=0.0)]

    def unlit():
        dark = out / "dark.toml"
        dark.write_text(SCENE.split("[sun]")[0])  # the plane and the box, no sun, no sky
        assert v.open_scene(dark), v.message
        shown, real = [], v.imgui.text_colored
        v.imgui.text_colored = lambda colour, text, *a: (shown.append(text), real(colour, text, *a))[1]
        try:
            v.step(dt=0.0)
        finally:
            v.imgui.text_colored = real
        note, black = v.unlit_note(), float(v.frame.hdr().max()) == 0.0
        v.sun_intensity = 3.0
        v._apply_sun()
        v.step(dt=0.0)
        lit = v.unlit_note()
        # the panel's "reset sun" (Lights open, the button clicked): no sun again, and the
        # sliders say so, so that moving one does not bring back the sun the user had set
        real = {n: getattr(v.imgui, n) for n in ("collapsing_header", "button")}
        v.imgui.collapsing_header = lambda label, *a: label.startswith("Lights")
        v.imgui.button = lambda label, *a: label == "reset sun" or real["button"](label, *a)
        try:
            v.step(dt=0.0)
        finally:
            for n, f in real.items():
                setattr(v.imgui, n, f)
        reset = [v.frame.scene.sun is None, v.sun_intensity]
        v._apply_sun()  # (a slider moved)
        v.step(dt=0.0)
        reset.append(v.unlit_note() is not None)
        assert v.open_scene(Path(scene_path)), v.message
        return [note, note in shown, black, lit, reset]

    def sizes():
        r = {}
        for w, h in ((1, 1), (333, 177), (17, 9), (128, 96)):
            v.handle_resize(w, h)
            v.step(dt=0.0)
            r[f"{w}x{h}"] = list(v.frame.size)
        v.step(dt=0.0)
        r["panel"] = list(v._ui_rect)  # (after 1x1: where it opens in 128x96, not 32x32 in the corner)
        return r

    def resize_and_refused():
        # the window resized in the frame a refused value is typed: the new size is still applied
        v.handle_resize(160, 120)
        v.request(vpls=0)
        v.step(dt=0.0)
        r = [list(v.frame.size), v.settings.vpls, v.message]
        v.handle_resize(128, 96)
        v.step(dt=0.0)
        return r

    def hidpi():
        # a high-DPI window (macOS, a scaled Wayland output) reports a framebuffer of 2x its size:
        # imgui's coordinates stay the window's
        v.handle_resize(256, 192)
        try:
            v.step(dt=0.0)
            v.step(dt=0.0)
            shown = v.imgui.get_io().display_size
            return [list(v._ui_rect), [shown.x, shown.y], list(v.frame.size)]
        finally:
            v.handle_resize(128, 96)
            v.step(dt=0.0)

    def panel():
        tips, labels = [], []
        real = {n: getattr(v.imgui, n) for n in ("collapsing_header", "set_item_tooltip", "slider_float")}
        v.imgui.collapsing_header = lambda label, *a: True  # every section open
        v.imgui.set_item_tooltip = lambda text: (tips.append(text), real["set_item_tooltip"](text))[1]
        v.imgui.slider_float = lambda label, *a: (labels.append(label.lstrip("#")), real["slider_float"](label, *a))[1]  # (a narrow panel's above it)
        try:
            v.step(dt=0.0)
        finally:
            for n, f in real.items():
                setattr(v.imgui, n, f)
        return [tips, labels]

    def fps():
        assert v.open_scene(Path(scene_path)), v.message  # a new Frame: its first frame compiles
        for _ in range(3):
            v.step(dt=0.0)
        v.request(tile=4)  # a shader variant not compiled yet
        v.step(dt=0.0)
        v.step(dt=0.0)
        kept = [t * 1000.0 for t, c in zip(v.frame_times, v.frames_left_out) if not c][-30:]
        return [list(v.frames_left_out)[-5:], sum(kept) / len(kept), list(v.panel_fps())]

    def close_save():
        # a path still recording when the viewer closes: --save-dir gone, so into the current
        # directory (the child's is `out`), one line naming the file; every write failing (a
        # file size limit), the run ends in a UserError (exit 2) that says the poses are lost
        r = {}
        for case in ("gone", "no space"):
            v.save_dir = out / "vanished"
            before = set(out.glob("camera-path-*.json"))
            v.toggle_recording()
            for _ in range(2 if case == "gone" else 40):
                v.step(dt=0.05)
            limits, old = resource.getrlimit(resource.RLIMIT_FSIZE), signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            if case == "no space":
                resource.setrlimit(resource.RLIMIT_FSIZE, (1000, limits[1]))
            try:
                v.run(frames=1)
                error = None
            except UserError as exc:
                error = str(exc)
            finally:
                resource.setrlimit(resource.RLIMIT_FSIZE, limits)
                signal.signal(signal.SIGXFSZ, old)
            new = sorted(set(out.glob("camera-path-*.json")) - before)
            r[case] = {"error": error, "message": v.message, "recording": v.recording is not None,
                       "files": [str(f) for f in new], "poses": [len(CameraPath.load(f)) for f in new],
                       "left": sorted(p.name for p in out.iterdir() if p.name.startswith(".") or "tmp" in p.name)}
            v.recording = None
        v.save_dir = out
        return r

    def timings():
        # the pass table of a still view being refined, then of one refined (nothing rendered)
        v.refine, v.time_passes, steps = 4, True, []
        texts, real, real_column, real_disabled = [], v.imgui.text, v.imgui.table_setup_column, v.imgui.text_disabled
        v.imgui.text = lambda t, *a: (texts.append(t), real(t, *a))[1]
        v.imgui.text_disabled = lambda t, *a: (texts.append(t), real_disabled(t, *a))[1]
        v.imgui.table_setup_column = lambda t, *a: (texts.append(t), real_column(t, *a))[1]
        try:
            for _ in range(8):
                v.step(dt=0.0)
                t = v.step_timings
                steps.append({"refine_n": v.refine_n, "passes": list(t["passes"]), "rows": v.timing_rows(),
                              "frame": t["frame"], "frame_time": v.frame_times[-1]})
        finally:
            v.imgui.text, v.imgui.table_setup_column, v.imgui.text_disabled, v.refine = real, real_column, real_disabled, 0
        v.time_passes = False
        fences, finish = [], v.ctx.finish
        v.ctx.finish = lambda: (fences.append(1), finish())[1]
        try:
            v.step(dt=0.0)
        finally:
            del v.ctx.finish
        return {"steps": steps, "texts": texts, "untimed": [v.step_timings, v.timing_rows()],
                "untimed_fences": len(fences)}

    def panel_error():
        # a widget that raises inside the pass table (a style pushed, a table open): what it
        # opened is ended, the cause said in one line, the section skipped while nothing changes
        # and the sections after it drawn; the viewer goes on. A failure between the sections is
        # raised as itself, and the next frame draws.
        im, v.time_passes = v.imgui, True
        real = {n: getattr(im, n) for n in ("progress_bar", "collapsing_header", "text_colored", "get_window_pos")}
        bars, heads, shown = [], [], []

        def broken_bar(*a):
            bars.append(a)
            im.push_style_color(im.Col_.text, (1.0, 0.0, 0.0, 1.0))
            im.push_text_wrap_pos(0.0)
            raise ValueError("a progress bar that raises")

        def broken_pos():
            raise KeyError("between the sections")

        v.step(dt=0.0)  # (the pass table has rows from here)
        im.progress_bar = broken_bar
        im.collapsing_header = lambda label, *a: (heads.append(label), real["collapsing_header"](label, *a))[1]
        im.text_colored = lambda colour, text, *a: (shown.append(text), real["text_colored"](colour, text, *a))[1]
        n0, r = v.frame.frame_index, {}
        try:
            r["drew"] = [v.step(dt=0.0) for _ in range(4)]
            r["rendered"], r["bars"], r["message"] = v.frame.frame_index - n0, len(bars), v.message
            r["in_place"] = [t for t in shown if t.startswith("pass timings: ")]
            r["lights_headers"] = sum(h.startswith("Lights###") for h in heads)
            v.request(vpls=17)  # a setting changes: the section is drawn again, and fails again
            v.step(dt=0.0)
            r["bars_after_change"] = len(bars)
            im.progress_bar = lambda *a: (bars.append(a), real["progress_bar"](*a))[1]
            v.request(vpls=16)
            r["mended"] = [v.step(dt=0.0), len(bars) > r["bars_after_change"]]
            im.get_window_pos = broken_pos
            try:
                v.step(dt=0.0)
                r["between"] = None
            except KeyError as exc:
                r["between"] = str(exc)
            im.get_window_pos = real["get_window_pos"]
            r["after_between"] = v.step(dt=0.0)
        finally:
            for n, f in real.items():
                setattr(im, n, f)
        return r

    def ranges():
        # values beyond the sliders' common ranges (the flags take them): opening every section
        # leaves them as they are; the exposure and refine sliders span their flags' ranges;
        # Ctrl+click on a slider types a value beyond its end
        im = v.imgui
        wide = {"vpl_eps": 2.0, "ao_radius": 10.0, "rsm_budget": 100, "vpl_seed": 2 ** 40, "exposure": -25.0}
        v.request(**wide)
        v.refine = 4000
        v.step(dt=0.0)
        r = {"set": {**{k: getattr(v.settings, k) for k in wide}, "refine": v.refine}}
        spans, centres = {}, {}
        real = {n: getattr(im, n) for n in ("collapsing_header", "slider_float", "slider_int", "begin")}

        def spy(fn):
            def call(label, value, lo, hi, *a):
                out = fn(label, value, lo, hi, *a)
                spans[label] = [lo, hi]
                a_, b_ = im.get_item_rect_min(), im.get_item_rect_max()
                centres[label] = ((a_.x + b_.x) / 2, (a_.y + b_.y) / 2)
                return out
            return call

        im.collapsing_header = lambda label, *a: True
        im.slider_float, im.slider_int = spy(real["slider_float"]), spy(real["slider_int"])
        try:
            for _ in range(3):
                v.step(dt=0.0)
            r["kept"] = {**{k: getattr(v.settings, k) for k in wide}, "refine": v.refine}
            r["spans"] = {k: spans[k] for k in ("EV", "refine (samples)")}
            v.set_refine(5000)  # (typed into the slider)
            r["refine_refused"] = [v.refine, v.message]
            scale, v.message = v.render_scale, ""
            r["scale_refused"] = []
            for typed in (2.0, 0.1, float("nan")):
                v.set_render_scale(typed)
                r["scale_refused"].append([v.render_scale == scale, v.message, dict(v.pending)])
            v.set_render_scale(0.5)
            r["scale_taken"] = [v.render_scale, dict(v.pending)]
            v.set_render_scale(scale)
            v.pending.clear()
            # Ctrl+click on the VPL eps slider (its section alone open, in a window it fits) and type 3.5
            im.collapsing_header = lambda label, *a: label.startswith("Indirect")
            # (the panel keeps the size it opened with: as the window's from here)
            im.begin = lambda name, *a: (im.set_next_window_size((400, 680)), real["begin"](name, *a))[1]
            g.set_window_size(win, 420, 700)
            deadline = time.monotonic() + 5
            while v.fb_size != (420, 700) and time.monotonic() < deadline:
                g.poll_events()
                time.sleep(0.01)
            io = im.get_io()
            for _ in range(3):
                v.step(dt=0.0)
                x, y = centres["vpl eps (m)"]
                g.set_cursor_pos(win, x, y)
                io.add_mouse_pos_event(x, y)
            for events in ([(im.Key.mod_ctrl, True), (im.Key.left_ctrl, True), 0], [0, (im.Key.mod_ctrl, False),
                           (im.Key.left_ctrl, False)], [(im.Key.mod_ctrl, True), (im.Key.a, True)],
                           [(im.Key.a, False), (im.Key.mod_ctrl, False), "3.5"], [(im.Key.enter, True)],
                           [(im.Key.enter, False)], []):
                for e in events:
                    if e == 0:  # the left button, pressed then released
                        io.add_mouse_button_event(0, not io.mouse_down[0])
                    elif isinstance(e, str):
                        io.add_input_characters_utf8(e)
                    else:
                        io.add_key_event(*e)
                v.step(dt=0.0)
            v.step(dt=0.0)
            r["typed"] = v.settings.vpl_eps
        finally:
            for n, f in real.items():
                setattr(im, n, f)
            g.set_window_size(win, 128, 96)
            v.refine = 0
        return r

    def sized(w, h):  # the window at w x h, its framebuffer callback seen
        g.set_window_size(win, w, h)
        deadline = time.monotonic() + 5
        while v.fb_size != (w, h) and time.monotonic() < deadline:
            g.poll_events()
            time.sleep(0.01)

    def ctrl_click_render_scale():
        """The render scale slider Ctrl+clicked into a text field (in a 420x300 window); whether it is one."""
        im, io = v.imgui, v.imgui.get_io()
        centres, real = {}, im.slider_float

        def spy(label, *a):
            out_ = real(label, *a)
            lo, hi = im.get_item_rect_min(), im.get_item_rect_max()
            centres[label] = ((lo.x + hi.x) / 2, (lo.y + hi.y) / 2)
            return out_

        im.slider_float = spy
        try:
            sized(420, 300)  # (the render scale slider shown)
            for _ in range(2):
                v.step(dt=0.0)
        finally:
            im.slider_float = real
        x, y = centres["render scale"]
        g.set_cursor_pos(win, x, y)
        v.on_cursor(win, x, y)
        io.add_mouse_pos_event(x, y)
        v.step(dt=0.0)
        io.add_key_event(im.Key.mod_ctrl, True)
        io.add_key_event(im.Key.left_ctrl, True)
        io.add_mouse_button_event(0, True)
        v.step(dt=0.0)  # the Ctrl+click: a text field from this frame on
        field = im.is_any_item_active()
        io.add_mouse_button_event(0, False)
        io.add_key_event(im.Key.mod_ctrl, False)
        io.add_key_event(im.Key.left_ctrl, False)
        return field

    def key_w(dt=0.25):  # W pressed (glfw's callback, and imgui's) for dt, released: how far the camera went
        im, io, p0 = v.imgui, v.imgui.get_io(), v.controller.position.copy()
        v.on_key(win, g.KEY_W, 0, g.PRESS, 0)
        io.add_key_event(im.Key.w, True)
        v.step(dt=dt)
        v.on_key(win, g.KEY_W, 0, g.RELEASE, 0)
        io.add_key_event(im.Key.w, False)
        v.step(dt=0.0)
        return float(np.linalg.norm(v.controller.position - p0))

    def typed_keys():
        # Ctrl+click makes a slider a text field in the frame of the click: the keys of the next
        # poll ("e" of "1e-3", the camera's down key) are the field's, not the camera's (imgui's
        # want_capture_keyboard is set in new_frame, before the click made the field: it still
        # said the keyboard was free, and the camera went down while the user typed)
        im, c, io = v.imgui, v.controller, v.imgui.get_io()
        try:
            field = ctrl_click_render_scale()
            p0 = c.position.copy()
            v.on_key(win, g.KEY_E, 0, g.PRESS, 0)  # the next poll's "e": glfw's callback, and imgui's
            io.add_key_event(im.Key.e, True)
            io.add_input_character(ord("e"))
            v.step(dt=0.25)
            v.on_key(win, g.KEY_E, 0, g.RELEASE, 0)
            io.add_key_event(im.Key.e, False)
            v.step(dt=0.25)
            moved = float(np.linalg.norm(c.position - p0))
            io.add_key_event(im.Key.escape, True)  # (the field given up)
            v.step(dt=0.0)
            io.add_key_event(im.Key.escape, False)
            v.step(dt=0.0)
            return [field, moved, v.render_scale, im.is_any_item_active()]
        finally:
            sized(128, 96)
            g.set_cursor_pos(win, 120, 90)
            v.on_cursor(win, 120.0, 90.0)
            v.step(dt=0.0)

    def collapsed_resize():
        # the panel collapsed (its title bar's arrow clicked), the window resized, the panel opened
        # again: at its opening place in the new size (its title bar's height was taken for its
        # size, and it opened 32 px high)
        io = v.imgui.get_io()

        def click_arrow():
            x, y = v._ui_rect[0] + 10, v._ui_rect[1] + 9  # (the collapse arrow, left in the title bar)
            io.add_mouse_pos_event(x, y)
            v.step(dt=0.0)
            io.add_mouse_button_event(0, True)
            v.step(dt=0.0)
            io.add_mouse_button_event(0, False)
            v.step(dt=0.0)

        sized(400, 300)
        try:
            v.step(dt=0.0)
            opened = list(v._ui_rect)
            click_arrow()
            v.step(dt=0.0)
            collapsed = list(v._ui_rect)
            sized(500, 360)
            v.step(dt=0.0)
            click_arrow()
            v.step(dt=0.0)
            return [opened, collapsed, list(v._ui_rect)]
        finally:
            io.add_mouse_pos_event(120, 90)
            sized(128, 96)
            v.step(dt=0.0)

    def message_in_sight():
        # the last message (here a reload's failure) while the sections fill more than the panel
        # (the probe and the pass table are open at first): it is drawn inside the panel (as the
        # last section it was out of sight below the panel's bottom, at 1280x720 too)
        im, shown = v.imgui, []
        real = im.text_colored

        def spy(colour, text, *a):
            out_ = real(colour, text, *a)
            if text == v.message:
                lo, hi = im.get_item_rect_min(), im.get_item_rect_max()
                shown.append([lo.x, lo.y, hi.x, hi.y, tuple(colour)])
            return out_

        sized(480, 270)
        try:
            v._say("reload failed, the last good scene stays: scene.toml: malformed TOML: Expected ']' at the "
                   "end of a table declaration (at line 2, column 5)", error=True)
            im.text_colored = spy
            v.step(dt=0.0)
            v.step(dt=0.0)
            return [shown[-1] if shown else None, list(v._ui_rect)]
        finally:
            im.text_colored = real
            v.message, v.message_is_error = "", False
            sized(128, 96)
            v.step(dt=0.0)

    def rerendered_line():
        # the panel's "re-rendered: ..." line at 1280x720 (a panel 380 px wide): where it ends, and
        # the right edge of the window it is drawn in
        im, seen, real = v.imgui, [], v.imgui.text_disabled

        def spy(text, *a):
            out_ = real(text, *a)
            if text.startswith("re-rendered: "):
                hi, pos, size = im.get_item_rect_max(), im.get_window_pos(), im.get_window_size()
                seen.append([hi.x, pos.x + size.x, text])
            return out_

        sized(1280, 720)
        try:
            im.text_disabled = spy
            for _ in range(2):
                v.step(dt=0.0)
            return seen[-1] if seen else None
        finally:
            im.text_disabled = real
            sized(128, 96)
            v.step(dt=0.0)

    def long_message():
        # a long message (a loader's line with a long path) in a small window: the sections keep
        # the most of the panel, and the message scrolls in its own child to its last line (it
        # squeezed the sections to 4 px and ran past the panel's bottom, unreadable)
        im, seen, real_text, real_child = v.imgui, {}, v.imgui.text_colored, v.imgui.begin_child

        def text(colour, line, *a):
            out_ = real_text(colour, line, *a)
            if line == v.message:
                lo, hi = im.get_item_rect_min(), im.get_item_rect_max()
                pos, size = im.get_window_pos(), im.get_window_size()
                seen["message"] = [hi.y - lo.y, pos.x, pos.y, size.x, size.y, im.get_scroll_max_y()]
            return out_

        def child(name, *a):
            out_ = real_child(name, *a)
            if name == "sections":
                seen["sections"] = im.get_window_size().y
            return out_

        sized(240, 180)
        try:
            v._say("reload failed, the last good scene stays: " + "/a/long/path/to/the/scene/directory" * 8
                   + "/scene.toml: malformed TOML: Expected ']' at the end of a table declaration (at line 2, column 5)",
                   error=True)
            im.text_colored, im.begin_child = text, child
            for _ in range(4):  # (a scrollbar that appears narrows the text: its height settles a frame later)
                v.step(dt=0.0)
            return [seen.get("sections"), seen.get("message"), list(v._ui_rect)]
        finally:
            im.text_colored, im.begin_child = real_text, real_child
            v.message, v.message_is_error = "", False
            sized(128, 96)
            v.step(dt=0.0)

    def refused_at_render():
        # a setting a pass refuses when it renders (a UserError: more spot shadow maps than the
        # atlas holds; 100 shadowed point lights and 127 area-light samples make 1235 of 1024)
        # is taken back in one line, as a shader that does not compile is; it ended the viewer
        # (exit 2) at the slider's move. Here the atlas holds 2 maps and the scene has 3 spots.
        from app.passes import direct

        spots = "".join(f"[[spot]]\nposition = [{x}, 2.0, 0.0]\ndirection = [0.0, 1.0, 0.0]\nintensity = [2.0, 2.0, 2.0]\n"
                        for x in (-1.0, 0.0, 1.0))
        lit = out / "spots.toml"
        lit.write_text(SCENE + spots)
        assert v.open_scene(lit), v.message
        most, direct.MAX_SPOT_MAPS = direct.MAX_SPOT_MAPS, 2
        try:
            v.step(dt=0.0)
            v.request(spot_shadows=True)
            r = [v.step(dt=0.0), v.message_is_error, v.message, v.settings.spot_shadows, v.step(dt=0.0)]
        finally:
            direct.MAX_SPOT_MAPS = most
        assert v.open_scene(Path(scene_path)), v.message
        return r

    def edited(text: str, t: int) -> None:  # the scene file saved with `text`, its time t s
        f = Path(scene_path)
        f.write_text(text)
        os.utime(f, ns=(t * 10**9, t * 10**9))

    def click_out_keys():
        # a left click in the picture lets a text field go (in imgui's next frame, or the one after:
        # its input queue trickles the press after the cursor's move); imgui's want_capture_keyboard,
        # set in new_frame, said the keys were the panel's a frame more, and a W pressed then (or in
        # the click's own poll) was lost: held down, it did not move the camera
        im, io = v.imgui, v.imgui.get_io()
        out_ = []
        try:
            for same_poll in (True, False):
                field = ctrl_click_render_scale()
                v.step(dt=0.0)
                g.set_cursor_pos(win, 400, 280)
                v.on_cursor(win, 400.0, 280.0)
                io.add_mouse_pos_event(400.0, 280.0)
                v.on_mouse_button(win, g.MOUSE_BUTTON_LEFT, g.PRESS, 0)
                io.add_mouse_button_event(0, True)
                stale = None
                if same_poll:
                    moved = key_w()
                for n in range(4):  # until the field is let go: then imgui's flag is a frame old
                    if not im.is_any_item_active():
                        break
                    v.step(dt=0.0)
                    if n == 0:
                        v.on_mouse_button(win, g.MOUSE_BUTTON_LEFT, g.RELEASE, 0)
                        io.add_mouse_button_event(0, False)
                if same_poll:
                    v.on_mouse_button(win, g.MOUSE_BUTTON_LEFT, g.RELEASE, 0)
                    io.add_mouse_button_event(0, False)
                    v.step(dt=0.0)
                else:
                    stale = bool(io.want_capture_keyboard)
                    moved = key_w()
                out_.append([field, moved, stale, im.is_any_item_active()])
            return out_
        finally:
            sized(128, 96)
            g.set_cursor_pos(win, 120, 90)
            v.on_cursor(win, 120.0, 90.0)
            v.step(dt=0.0)

    def click_out_then_in_keys():
        # a text field, then in one poll (a few FPS) a click in the picture, a Ctrl+click back into
        # the slider and an "e" typed into it: the press outside had given the keys to the camera
        # until a panel frame ended with no field, and the "e" moved the camera down as well
        im, io = v.imgui, v.imgui.get_io()
        try:
            field = ctrl_click_render_scale()
            v.step(dt=0.0)
            x, y = v.cursor
            for at, mods in (((400.0, 280.0), 0), ((x, y), g.MOD_CONTROL)):
                g.set_cursor_pos(win, *at)
                v.on_cursor(win, *at)
                io.add_mouse_pos_event(*at)
                io.add_key_event(im.Key.mod_ctrl, bool(mods))
                for action, down in ((g.PRESS, True), (g.RELEASE, False)):
                    v.on_mouse_button(win, g.MOUSE_BUTTON_LEFT, action, mods)
                    io.add_mouse_button_event(0, down)
            io.add_key_event(im.Key.mod_ctrl, False)
            p0 = v.controller.position.copy()
            v.on_key(win, g.KEY_E, 0, g.PRESS, 0)
            io.add_key_event(im.Key.e, True)
            for _ in range(6):  # (imgui's queue trickles the clicks: the field again by the 4th frame)
                v.step(dt=0.1)
            v.on_key(win, g.KEY_E, 0, g.RELEASE, 0)
            io.add_key_event(im.Key.e, False)
            v.step(dt=0.0)
            return [field, float(np.linalg.norm(v.controller.position - p0)), im.is_any_item_active()]
        finally:
            for _ in range(3):  # the field let go (Escape: its value as it was)
                io.add_key_event(im.Key.escape, True)
                v.step(dt=0.0)
                io.add_key_event(im.Key.escape, False)
                v.step(dt=0.0)
            sized(128, 96)
            g.set_cursor_pos(win, 120, 90)
            v.on_cursor(win, 120.0, 90.0)
            v.step(dt=0.0)

    def record_then_open():
        # P, a few frames, then another scene opened (dropped, or the panel's list): the path went
        # on recording the new scene's poses, and P saved them and the old scene's in one file
        # named after the old scene
        from app.scene import resolve_scene_path
        from app.viewer_input import CameraPath

        try:
            v.toggle_recording()
            for _ in range(3):
                v.step(dt=0.1)
            poses = [c.position.tolist() for c in [v.controller.camera()]]
            opened = v.open_scene(resolve_scene_path("cornell"))
            recording = v.recording is not None
            files = saved("camera-path-*.json")
            v.step(dt=0.1)
            path = CameraPath.load(out / files[-1]) if files else None
            res = [opened, recording, v.message, files, None if path is None else [len(path), path.scene,
                   path.positions[-1].tolist() == poses[-1]], v.scene.name, v.message_is_error]
            # --save-dir gone: saved in the current directory instead, said in red (it was in the
            # open's plain colour, the line that says the directory failed)
            v.save_dir = out / "gone at open"
            v.toggle_recording()
            v.step(dt=0.1)
            v.open_scene(scene_path)
            return [*res, v.message, v.message_is_error]
        finally:
            v.save_dir = out
            v.recording = None
            v.open_scene(scene_path)

    def scene_settings_on_open():
        # the obscurance radius and dome lights set in the panel for one scene: they were kept
        # for the next scene opened, whose file gives its own ([ao] radius, [sky] dome_lights)
        from app.scene import resolve_scene_path

        try:
            v.request(ao_radius=0.9, dome_lights=4, exposure=3.0)
            v.step(dt=0.0)
            asked = [v.settings.ao_radius, v.settings.dome_lights, v.settings.exposure]
            v.request(ao_radius=float(np.float32(0.8)))  # (as the panel's slider gives it: 0.800000011920929)
            v.step(dt=0.0)
            assert v.reload(), v.message  # a reload keeps them: the same scene
            reloaded = [v.settings.ao_radius, v.settings.dome_lights, v.settings.exposure]
            assert v.open_scene(resolve_scene_path("cornell")), v.message
            v.step(dt=0.0)
            return [asked, reloaded, [v.settings.ao_radius, v.settings.dome_lights, v.frame.ao_radius,
                                      len(v.frame.dir_lights), v.settings.exposure], v.message]
        finally:
            v.open_scene(scene_path)

    def plot_on_open():
        # another scene opened (dropped on the window, in a frame's events): the panel's
        # frame-time plot and FPS went on with the old scene's frames, and the open's frame (the
        # load, the first render) in the plot
        from app.scene import resolve_scene_path

        plotted, real_plot, real_poll = [], v.imgui.plot_lines, g.poll_events

        def dropped():  # (the drop callback, as glfw calls it while it polls)
            g.poll_events = real_poll
            real_poll()
            v.on_drop(win, [str(resolve_scene_path("cornell"))])

        v.imgui.plot_lines = lambda label, values, *a, **k: (plotted.append(np.asarray(values).tolist()),
                                                              real_plot(label, values, *a, **k))[1]
        try:
            for _ in range(3):
                v.step(dt=0.0)
            before = len(plotted[-1])
            g.poll_events = dropped
            v.step(dt=0.0)  # cornell opens in this frame's events
            opened = v.scene.name
            for _ in range(3):
                v.step(dt=0.0)
            # the last panel drew the frames before its own: the open's, then two of cornell's
            return [opened, before, plotted[-1], [t * 1000.0 for t in v.times[-3:]], list(v.panel_fps()),
                    list(v.frames_left_out)]
        finally:
            g.poll_events, v.imgui.plot_lines = real_poll, real_plot
            v.open_scene(scene_path)

    def false_colour_range_on_open():
        # a false-colour range fixed by hand for one scene was kept for the next one opened: its
        # luminances shown saturated or black on the old scene's scale
        from app.scene import resolve_scene_path

        text = Path(scene_path).read_text()
        v.false_colour, v.view = True, "display"
        try:
            v.step(dt=0.0)
            auto = list(v.bufview.fc_range)
            edited(text.replace("irradiance = [3.0, 3.0, 3.0]", "irradiance = [300.0, 300.0, 300.0]"), 2_000_000_500)
            assert v.reload(), v.message
            v.step(dt=0.0)
            brighter = list(v.bufview.fc_range)  # (automatic: the reloaded content's own)
            v.fc_fixed = (2e4, 3e5)  # by hand
            edited(text, 2_000_000_510)
            assert v.reload(), v.message
            v.step(dt=0.0)
            kept = [v.fc_fixed, list(v.bufview.fc_range)]  # a reload keeps it: the same scene
            assert v.open_scene(resolve_scene_path("cornell")), v.message
            msg = v.message
            v.step(dt=0.0)
            return [auto, brighter, kept, v.fc_fixed, list(v.bufview.fc_range), msg]
        finally:
            v.false_colour, v.fc_fixed = False, None
            edited(text, 2_000_000_520)
            v.open_scene(scene_path)

    def false_colour_range_of_another_unit():
        # a range fixed on the display's luminance (cd/m^2) was kept over an irradiance buffer (lux):
        # numbers of another quantity on its scale; buffers of one unit keep it (to compare them)
        v.false_colour, v.view = True, "e_direct"
        try:
            v.fc_fixed, v.fc_unit = (10.0, 1000.0), "lux"  # ("fix the range" ticked on e_direct)
            v.step(dt=0.0)
            v.view = "e_indirect"
            v.step(dt=0.0)
            same = [v.fc_fixed, list(v.bufview.fc_range)]
            v.view = "display"
            v.step(dt=0.0)
            return [same, v.fc_fixed, v.fc_unit, list(v.bufview.fc_range), v.message]
        finally:
            v.false_colour, v.fc_fixed, v.fc_unit, v.view = False, None, None, "display"

    def pending_and_clock_on_open():
        # a SCENE_SETTINGS value asked for in the last scene's panel and not applied yet (a slider
        # moved in the frame before a file was dropped) was applied to the scene opened after it,
        # and the spots' animation clock went on from the last scene's time
        from app.scene import resolve_scene_path

        try:
            v.step(dt=2.0)
            clock = v.frame.time
            v.request(ao_radius=0.9, width=128, height=96)
            assert v.open_scene(resolve_scene_path("cornell")), v.message
            v.step(dt=0.5)
            return [clock, v.settings.ao_radius, v.frame.ao_radius, v.frame.time, list(v.frame.size)]
        finally:
            v.open_scene(scene_path)

    def reload_fov():
        # the scene file's [camera] fov_y edited and saved: the reload kept the old file's field of
        # view (no control changes it) until R
        text = Path(scene_path).read_text()
        try:
            v.controller.reset()
            v.controller.position = v.controller.position + [0.3, 0.0, 0.0]  # (flown: the pose is the user's)
            pose = v.controller.position.tolist()
            edited(text.replace("fov_y = 45.0", "fov_y = 30.0"), 2_000_000_600)
            assert v.reload(), v.message
            v.step(dt=0.0)
            return [v.controller.camera().fov_y, v.controller.position.tolist() == pose]
        finally:
            edited(text, 2_000_000_610)
            v.reload()
            v.controller.reset()

    def failed_drop():
        # a file that does not open dropped on the window: the scene and its state stay (its
        # plot, a fixed false-colour range, a value asked for in its panel, its clock), and the
        # frame that tried to load it (seconds for a large mesh broken at its end) was in the
        # plot and the FPS as one of the scene's
        real_poll = g.poll_events
        broken = out / "broken.toml"
        broken.write_text("[camera\n")

        def dropped():
            g.poll_events = real_poll
            real_poll()
            v.on_drop(win, [str(broken)])

        try:
            for _ in range(3):
                v.step(dt=0.25)
            name, clock, plotted = v.scene.name, v.sim_time, len(v.plot_times())
            v.fc_fixed = (1.0, 100.0)
            v.request(ao_radius=0.3)  # (in the panel of the frame before the drop)
            g.poll_events = dropped
            v.step(dt=0.25)
            said = [v.message, v.message_is_error]
            v.step(dt=0.25)
            summary = v.summary()
            return [name, v.scene.name, said, list(v.frames_left_out)[-2:], len(v.plot_times()) - plotted,
                    v.fc_fixed, v.settings.ao_radius, v.sim_time - clock,
                    [sorted(summary.loaded), len(summary.times)]]
        finally:
            g.poll_events = real_poll
            v.fc_fixed = None
            v.open_scene(scene_path)

    def f12_then_drop():
        # F12 and a file dropped in one frame's events, F12 first: the screenshot, taken after the
        # frame drawn (the new scene's), was named after the old scene
        from app.scene import resolve_scene_path

        real_poll = g.poll_events

        def pressed_then_dropped():
            g.poll_events = real_poll
            real_poll()
            v.on_key(win, g.KEY_F12, 0, g.PRESS, 0)
            v.on_drop(win, [str(resolve_scene_path("cornell"))])

        old = v.scene.name
        before = {n: saved(f"radiance-{n}-*.png") for n in (old, "cornell")}
        try:
            g.poll_events = pressed_then_dropped
            v.step(dt=0.0)
            return [old, v.scene.name, {n: sorted(set(saved(f"radiance-{n}-*.png")) - set(before[n]))
                                        for n in (old, "cornell")}, v.message]
        finally:
            g.poll_events = real_poll
            v.open_scene(scene_path)

    def reload_camera_flags():
        # `radiance view SCENE --fov 60 --camera-position ...` and the file saved again (an edit
        # that is not its camera): the reload showed the file's fov_y, 45, in place of --fov's
        # 60, and R after a reload went to the file's view; another scene opened has its own
        # camera, and a reload of it too
        from app.cli import with_camera
        from app.scene import resolve_scene_path

        text = Path(scene_path).read_text()
        flags = {"fov_y": 60.0, "position": np.array([0.5, 1.5, 3.5])}
        try:
            v._camera_flags = dict(flags)  # (as run() starts it: the scene under the command line's camera)
            v.controller.home = with_camera(v.scene, flags).camera
            v.controller.reset()
            edited(text + "\n# saved again\n", 2_000_000_700)
            assert v.reload(), v.message
            v.step(dt=0.0)
            fov = v.controller.camera().fov_y
            v.controller.reset()  # R
            home = [v.controller.camera().fov_y, v.controller.position.tolist()]
            assert v.open_scene(resolve_scene_path("cornell")), v.message
            assert v.reload(), v.message
            return [fov, home, v.controller.camera().fov_y, float(v.scene.camera.fov_y)]
        finally:
            v._camera_flags = {}
            edited(text, 2_000_000_710)
            v.open_scene(scene_path)

    def view_without_its_buffer():
        # the buffer view on gbuf_emission (a scene with an emitter), then a scene without one
        # opened: the window went back to display with nothing said
        lit = out / "emitter.toml"
        lit.write_text(Path(scene_path).read_text().replace('name = "viewer_test"', 'name = "emitter"')
                       + '[[mesh]]\nprimitive = "box"\nsize = [0.2, 0.2, 0.2]\ntranslate = [0.8, 0.1, 0.0]\nemission = [5.0, 5.0, 5.0]\n')
        try:
            assert v.open_scene(lit), v.message
            v.view = "gbuf_emission"
            v.step(dt=0.0)
            shown = [v.view, "gbuf_emission" in v.frame.tex]
            assert v.open_scene(scene_path), v.message
            v.step(dt=0.0)
            return [shown, v.view, v.message]
        finally:
            v.view = "display"
            v.open_scene(scene_path)

    def reload_rescaled():
        # the scene file saved with its meshes 10x larger, then F5: R went to the file's new camera
        # but at the old bounds' speed (half the old radius per second), the pose and speed kept
        text = Path(scene_path).read_text()
        c = v.controller
        before = [c.speed, c.base_speed, c.scene_radius]
        try:
            edited(text.replace("size = [4.0, 4.0]", "size = [40.0, 40.0]"), 2_000_000_200)
            assert v.reload(), v.message
            kept = v.controller.speed
            v.controller.reset()
            return [before, kept, v.controller.speed, v.controller.scene_radius]
        finally:
            edited(text, 2_000_000_210)
            v.reload()
            v.controller.reset()

    def replay_then_open():
        # a path replayed (--camera-path) when another scene opens: the old scene's poses went on
        # driving the new scene's camera, and a real-time replay's end closed the window on it
        from app.scene import resolve_scene_path
        from app.viewer_input import CameraPath

        path = CameraPath(scene="scene")
        for t, x in ((0.0, 5.0), (0.3, 6.0)):  # (far from cornell's camera, 3.4 m in front of its box)
            path.add(t, Camera(np.array([x, 5.0, 5.0]), np.zeros(3), np.array([0.0, 1.0, 0.0]), 50.0))
        step, cams, calls = v.step, [], [0]

        def stepping(opened_at, close_at):
            def one(dt=None, capture=False):
                calls[0] += 1
                if calls[0] == opened_at:
                    assert v.open_scene(resolve_scene_path("cornell")), v.message
                    cams.append(("opened", v.controller.camera().position.tolist(), v.message, v.replay is None))
                if calls[0] == close_at:
                    g.set_window_should_close(win, True)
                drew = step(dt=0.1, capture=capture)
                cams.append((v.scene.name, v.controller.camera().position.tolist()))
                return drew
            return one

        try:
            v.step = stepping(3, None)
            n0 = len(v.times)
            v.run(frames=5, path=path)  # --frames 5: the path sampled at 5 times; cornell opens before the 3rd
            fixed = list(cams)
            summary = [v.summary().since - n0, v.summary().line()]
            cams.clear()
            calls[0] = 0
            v.open_scene(scene_path)
            v.step = stepping(2, 6)  # real time: 0.1 s a frame, the path 0.3 s long; the window closed at the 6th
            v.run(frames=None, path=path)
            return [fixed, list(cams), calls[0], summary]
        finally:
            del v.step
            g.set_window_should_close(win, False)
            v.replay, v.replay_fixed = None, None
            v.open_scene(scene_path)

    def missing_then_made():
        # a mesh the scene file names before it is there (the file saved before the mesh is
        # exported): the reload fails, and the mesh appearing reloads the scene (only the files
        # there were watched: nothing happened until the scene file was saved again)
        text, interval = Path(scene_path).read_text(), v.watcher.interval
        v.watcher.interval = 0.0
        try:
            edited(text + '[[mesh]]\nfile = "later.off"\n', 2_000_000_100)
            for _ in range(3):
                v.step(dt=0.0)
            failed = [v.message_is_error, v.message, len(v.scene.meshes)]
            (out / "later.off").write_text("OFF\n3 1 0\n0 0 0\n0.1 0 0\n0 0.1 0\n3 0 1 2\n")
            for _ in range(3):
                v.step(dt=0.0)
            return [failed, len(v.scene.meshes), v.message]
        finally:
            edited(text, 2_000_000_110)
            v.reload()
            v.watcher.interval = interval

    def saved_while_loading():
        # the scene file saved again while a reload loads it (a second save, an exporter's next
        # file): the scene is loaded once more, as the file has it (the stamps were taken after
        # the load, as if it had read the second save: the box stayed as the first one had it)
        text, interval = Path(scene_path).read_text(), v.watcher.interval
        v.watcher.interval, saved, real = 0.0, [], v._first_render

        def and_saved_again(frame):
            shown = real(frame)
            if not saved:
                edited(text.replace("albedo = [0.8, 0.3, 0.2]", "albedo = [0.1, 0.9, 0.1]"), 2_000_000_130)
                saved.append(True)
            return shown

        try:
            edited(text.replace("albedo = [0.8, 0.3, 0.2]", "albedo = [0.2, 0.3, 0.8]"), 2_000_000_120)
            v._first_render = and_saved_again
            v.step(dt=0.0)
            v.step(dt=0.0)  # seen, settled: reloaded (and saved again meanwhile)
            first = v.frame.scene.meshes[1].albedo.tolist()
            for _ in range(3):
                v.step(dt=0.0)
            return [saved == [True], first, v.frame.scene.meshes[1].albedo.tolist()]
        finally:
            v.__dict__.pop("_first_render", None)
            edited(text, 2_000_000_140)
            v.reload()
            v.watcher.interval = interval

    def reload_in_the_exit_line():
        # the scene file saved while the viewer runs: the reload (the load, its first render) is
        # in that step's time, and the exit line's mean took it in
        text, interval = Path(scene_path).read_text(), v.watcher.interval
        v.watcher.interval = 0.0
        try:
            for _ in range(2):
                v.step(dt=0.0)
            n0 = len(v.times)
            edited(text, 2_000_000_300)
            for _ in range(4):  # seen, settled, reloaded in one of them
                v.step(dt=0.0)
            at = [i - n0 for i in v.summary().compiled if i >= n0]
            return [v.message, at, v.summary().line()]
        finally:
            v.watcher.interval = interval

    def gl_error():  # a GL error while the panel is drawn (after the frame's own check)
        import warnings

        from app.errors import GLErrorWarning

        limit, made, draw = int(v.ctx.info["GL_MAX_TEXTURE_SIZE"]), [], v._draw_panel

        def bad_panel():
            draw()
            made.append(v.ctx.texture((limit + 1, 1), 1, bytes(limit + 1)))  # GL_INVALID_VALUE

        v._draw_panel = bad_panel
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                v.step(dt=0.0)
                v.step(dt=0.0)
        finally:
            del v._draw_panel
            v._gl_error_said = False  # (said once a window: a GL error of the parts after this one is said too)
            for t in made:
                t.release()
        return [(w.category is GLErrorWarning, str(w.message)) for w in caught]

    try:
        g.set_cursor_pos(win, 120, 90)
        v.step(dt=0.0)
        for key, fn in (("gl_error", gl_error), ("same_second", same_second), ("missing_dir", missing_dir), ("write_error", write_error),
                        ("non_finite_hdr", non_finite_hdr),
                        ("shader", shader), ("shader_and_resize", shader_and_resize), ("reload_variant", reload_variant), ("iconify", iconify), ("unlit", unlit), ("sizes", sizes), ("hidpi", hidpi), ("resize_and_refused", resize_and_refused), ("panel", panel),
                        ("fps", fps), ("close_save", close_save), ("timings", timings), ("panel_error", panel_error),
                        ("ranges", ranges), ("one_mesh", one_mesh), ("typed_keys", typed_keys), ("click_out_keys", click_out_keys), ("click_out_then_in_keys", click_out_then_in_keys),
                        ("missing_then_made", missing_then_made), ("saved_while_loading", saved_while_loading),
                        ("message_in_sight", message_in_sight), ("rerendered_line", rerendered_line), ("long_message", long_message), ("collapsed_resize", collapsed_resize),
                        ("refused_at_render", refused_at_render), ("record_then_open", record_then_open),
                        ("replay_then_open", replay_then_open), ("reload_rescaled", reload_rescaled),
                        ("scene_settings_on_open", scene_settings_on_open), ("view_without_its_buffer", view_without_its_buffer),
                        ("reload_in_the_exit_line", reload_in_the_exit_line), ("plot_on_open", plot_on_open),
                        ("false_colour_range_on_open", false_colour_range_on_open),
                        ("pending_and_clock_on_open", pending_and_clock_on_open), ("reload_fov", reload_fov),
                        ("reload_camera_flags", reload_camera_flags), ("f12_then_drop", f12_then_drop),
                        ("failed_drop", failed_drop), ("false_colour_range_of_another_unit", false_colour_range_of_another_unit)):
            part(key, fn)
    finally:
        v.close()
    return res


# ------------------------------------------------------------------------------------------
# A map dropped on the window is read off its thread (a third child, at 128x96)


@pytest.fixture(scope="session")
def sky_load(xdisplay, tmp_path_factory):
    """The map-loading scenario in a child process: its measurements. The child exits (0) with a
    map still loading when its window closed: a close that waited on the load would hang it."""
    return _child("sky_load", xdisplay, tmp_path_factory.mktemp("viewer_sky_load"))[0]


def test_the_window_draws_on_while_a_dropped_map_loads(sky_load):
    """A light probe dropped on the window is made equirectangular off its thread (5-6 s for a
    1000x1000 one: the window froze, undrawn, its panel silent): here the conversion waits until
    five frames were drawn, each rendered, the line saying what loads; then the sky is the one
    use_sky reads in place, bit for bit, its line and picture too."""
    r = sky_load["during"]
    assert r["said"] == ["loading probe.npy ...", False], r["said"]
    assert r["drawn"] == [True] * 5 and r["rendered"] == 5 and r["pending"] and r["sky_unchanged"], r
    r = sky_load["shown"]
    assert r["message"] == "sky: probe.npy (32x32 angular light probe, made 64x32 equirectangular)", r["message"]
    assert r["same_as_in_place"] == [True, True, True, True], r


def test_a_map_dropped_while_another_loads_takes_its_place(sky_load):
    """The second map dropped is shown; the first, read after it, is dropped (it was shown over
    the second, the user's last drop); a scene dropped while a map loads drops the map too."""
    r = sky_load["superseded"]
    assert r["said"] == "loading wide.npy ... (in place of probe.npy, still loading)", r["said"]
    assert r["shown"] == "sky: wide.npy (64x32)" and r["first_read"] and r["kept_second"], r
    assert r["message_after"] == "sky: wide.npy (64x32)", r
    r = sky_load["scene_dropped"]
    assert r["opened"].startswith("opened scene.toml: ") and r["opened"].endswith("; the sky probe.npy still loading was dropped")
    assert r["sky_is_files"] and r["nothing_pending"], r


def test_a_dropped_map_that_does_not_load_says_why(sky_load):
    """A map refused, or not there, is said in the one line as before, once read, the sky kept."""
    for key, want in (("bad", "sky not changed: bad.npy: expected an equirectangular image"),
                      ("gone", "sky not changed: gone.hdr: ")):
        is_error, msg, kept = sky_load[key]
        assert is_error and msg.startswith(want) and kept, (key, msg)


def test_a_window_closed_while_a_map_loads_closes(sky_load):
    assert sky_load["closed"] == [True, True], sky_load["closed"]


def _sky_load(scene_path: str, out_dir: str) -> dict:
    import threading

    from app import scene as scene_module
    from app.scene import load_scene
    from app.settings import Settings
    from app.viewer import Viewer

    out = Path(out_dir)
    res: dict = {}
    gate = threading.Event()  # a 32x32 light probe's conversion waits for it (a big map's seconds, here on demand)
    real = scene_module.angular_to_latlong

    def slow(probe, *args, **kw):
        if probe.shape[0] == 32:
            gate.wait(30)  # (bounded: a viewer that converts on its own thread goes on after 30 s, and fails the test)
        return real(probe, *args, **kw)

    scene_module.angular_to_latlong = slow
    rng = np.random.default_rng(7)
    probe, wide = out / "probe.npy", out / "wide.npy"
    np.save(probe, (rng.random((32, 32, 3)) + 0.05).astype(np.float32))
    np.save(wide, (rng.random((32, 64, 3)) + 0.05).astype(np.float32))
    np.save(out / "bad.npy", np.zeros((4, 6, 3), np.float32))
    v = Viewer(load_scene(scene_path), Settings(width=128, height=96, vpls=16, rsm_size=16, shadow_size=256),
               save_dir=out, vsync=False)
    g, win = v.glfw, v.window
    pending = None
    try:
        v.step(dt=0.0)
        sky = v.scene.sky
        index = v.frame.frame_index
        v.on_drop(win, [str(probe)])
        said = [v.message, v.message_is_error]
        drawn = [v.step(dt=0.0) for _ in range(5)]
        res["during"] = {"said": said, "drawn": drawn, "rendered": v.frame.frame_index - index,
                         "pending": getattr(v, "sky_load", None) is not None, "sky_unchanged": v.scene.sky is sky}
        gate.set()
        _until_sky_loaded(v)
        v.step(dt=0.0)
        sun = lambda: None if v.scene.sun is None else [v.scene.sun.direction.tolist(), v.scene.sun.irradiance.tolist()]  # noqa: E731
        shown = [v.message, v.scene.sky.envmap.copy(), sun(), v.frame.image()]
        v.use_sky(probe)  # the same map read in place, as a drop read it before
        v.step(dt=0.0)
        res["shown"] = {"message": shown[0], "same_as_in_place": [
            shown[0] == v.message, bool(np.array_equal(shown[1], v.scene.sky.envmap)), shown[2] == sun(),
            bool(np.array_equal(shown[3], v.frame.image()))]}

        # a second map dropped while the first loads; then a scene dropped while a map loads
        gate.clear()
        v.on_drop(win, [str(probe)])
        first = getattr(v, "sky_load", None)
        v.step(dt=0.0)
        v.on_drop(win, [str(wide)])
        said = v.message
        _until_sky_loaded(v)
        second = [v.message, v.scene.sky.envmap.copy()]
        gate.set()
        read = first is not None and first.done.wait(30)
        for _ in range(3):
            v.step(dt=0.0)
        res["superseded"] = {"said": said, "shown": second[0], "first_read": bool(read),
                             "kept_second": bool(np.array_equal(v.scene.sky.envmap, second[1])), "message_after": v.message}
        gate.clear()
        v.on_drop(win, [str(probe)])
        v.step(dt=0.0)
        v.on_drop(win, [str(scene_path)])
        opened = v.message
        gate.set()
        for _ in range(3):
            v.step(dt=0.0)
        res["scene_dropped"] = {"opened": opened, "sky_is_files": v.scene.sky is None or v.scene.sky.envmap is None,
                                "nothing_pending": getattr(v, "sky_load", None) is None}

        for key, name in (("bad", "bad.npy"), ("gone", "gone.hdr")):
            sky = v.scene.sky
            _drop_map(v, win, out / name)
            res[key] = [v.message_is_error, v.message, v.scene.sky is sky]

        # the window closed while a map loads: close() does not wait for it, the process exits
        gate.clear()
        v.on_drop(win, [str(probe)])
        v.step(dt=0.0)
        pending = getattr(v, "sky_load", None)
    finally:
        v.close()
    res["closed"] = [pending is not None and not pending.done.is_set(), getattr(v, "sky_load", None) is None]
    return res


# ------------------------------------------------------------------------------------------
# Read-backs, reloads and threads (a fourth child, at 128x96, each part its own Viewer)


@pytest.fixture(scope="session")
def review(xdisplay, tmp_path_factory):
    """The read-back, reload and thread scenarios in a child process: their measurements."""
    res, err = _child("review", xdisplay, tmp_path_factory.mktemp("viewer_review"))
    return {**res, "stderr": err}


def _review_ok(res: dict, key: str):
    assert f"{key}_raised" not in res, res[f"{key}_raised"]
    return res[key]


def test_a_capture_of_a_refined_view_leaves_no_gl_error(review):
    """--refine 64: the frames after a read-back of the window (F12, the scripted capture) of a
    fully refined still view, which renders nothing, drew without a GL error (moderngl's read of
    the window asked for a GL_COLOR_ATTACHMENT0 it has not got: GL_INVALID_OPERATION, said as if
    the buffer view or panel had drawn wrong); the pixels read are the window's."""
    r = _review_ok(review, "refined_capture")
    assert r["refined"] == 64 and r["errors"] == ["GL_NO_ERROR"] * 4 and r["shots"] == 3, r
    assert r["same_pixels"] and r["not_black"], r


def test_a_reload_shows_an_edited_view_buffer_frag(review):
    """shaders/view_buffer.frag edited, then a reload (F5, a watched file saved): the window shows
    the edit, as it shows an edit of the other shaders (the buffer view kept its programs for the
    window's lifetime); further edits and reloads keep the programs alive as many."""
    r = _review_ok(review, "view_buffer_reload")
    assert r["reloaded"] and r["lit"] > 0 and r["inverted"] <= 1, r
    assert r["alive"][0] > 0 and r["alive"][1] == r["alive"][0], r  # (None for both: no count read)


def test_a_narrow_panel_wraps_its_lines_and_rows_of_buttons(review):
    """In a window narrower than 1280 px the panel (30% of it, at least 220 px) cut off what ran
    past its edge: the "per pixel" line, the camera's buttons and "reload on change", the toggles,
    "false colour (luminance, log scale)", the probe's lines, "time passes (glFinish after each,
    CPU clock)": 77 px of the performance section at 800x450; and the probe's and pass timings'
    tables cut their columns to the panel (values, names and "ms (CPU clock)" cut off, 42 and 156 px
    at 800x450, 16 px of the timings at 1280x720), which the window's farthest item did not show,
    and "(the cursor is not over the picture)" ran 42 px past the edge at 800x450.
    The sections open at first now fit (lines wrapped, buttons and toggles flowing onto the next
    row, the tables' texts wrapped). Every section opened: the settings' ran past the edge too
    (Lights 119 px, Indirect light 105 px at 800x450; Lights 56 px at 1280x720, its "sun size
    (deg; 0.53 the sun's)" cut off), and the Scene header's counts and "(or drop a scene ...)"; now
    long labels go above their sliders, checkboxes' wrap, and a header's words that do not fit are
    said under it. A click on a checkbox's grey note ("(luminance, log scale)") toggles it, as on
    its label (split from the label to wrap, it did nothing): at the release over it, as imgui's
    checkbox (it toggled at the press, and a press on the bare text dragged the panel with it)."""
    r = _review_ok(review, "narrow_panel")
    toggled, cuts = r.pop("toggled"), {}
    opened = {"performance", "camera", "toggles", "buffer view", "pixel probe", "pass timings", "scene",
              "Lights", "Indirect light (RSM + VPLs)", "Block shading", "Ambient obscurance", "Display"}
    for size, seen in r.items():
        assert seen["probed"] and seen["watched"] and seen["timed"], (size, seen)
        assert opened <= set(seen["overflow"]), (size, seen)
        cut = {k: v for k, v in seen["overflow"].items() if v > 0.5 and k in opened}
        if cut:
            cuts[size] = cut
    assert not cuts and toggled and all(toggled.values()), (cuts, [k for k, ok in toggled.items() if not ok])


def test_a_maps_warning_on_its_thread_is_not_said_as_a_reloads(review):
    """A warning the dropped map's reader raises on its thread (SkyLoad) while the window's thread
    reloads the scene is not counted in the reload's line as the scene's (warnings.catch_warnings
    is the process's: it was, and the scene's own warning was said as one of two); it goes to
    stderr, as a map read in place sent its warnings; the scene's own is said."""
    r = _review_ok(review, "warning_while_reloading")
    assert r["reloaded"] and r["warned"], r
    assert "1 warning(s): scene.toml: the scene loader's warning" in r["said"], r["said"]
    assert "map reader" not in r["said"], r["said"]
    assert r["sky"].startswith("sky: warned.npy"), r["sky"]
    assert "warned.npy: the map reader's warning" in review["stderr"]


def test_thread_warnings_records_the_calling_threads_alone():
    """app.errors.thread_warnings: the block's thread's warnings in its list; another thread's
    go on to where they went outside the block."""
    import threading
    import warnings

    from app.errors import thread_warnings

    def other():
        warnings.warn("from the other thread")

    with warnings.catch_warnings(record=True) as outside:
        warnings.simplefilter("always")
        with thread_warnings() as caught:
            warnings.warn("from this thread")
            t = threading.Thread(target=other)
            t.start()
            t.join()
            warnings.warn("from this thread")  # ("always": both)
    assert [str(w.message) for w in caught] == ["from this thread"] * 2
    assert [str(w.message) for w in outside] == ["from the other thread"]


def test_frames_paced_while_a_map_loads_are_left_out_of_the_fps(review):
    """The panel's FPS and plot, and the exit line's mean, leave out the frames drawn while a
    dropped map loads (paced for its thread: the FPS said was the pace's, 15 or less)."""
    r = _review_ok(review, "paced_frames")
    n = r["drawn"]
    assert r["paced"] == [0, [n, n + 1, n + 2, n + 3]], r
    assert r["sky"].startswith("sky: paced.npy"), r


def test_a_scene_opened_in_the_panel_while_a_map_loads_drops_the_map(review):
    """A built-in scene opened from the panel's list while a dropped map loads drops the map, as a
    scene dropped does (the map, read after, became the new scene's sky)."""
    r = _review_ok(review, "opened_in_the_panel")
    assert r["opened"] and r["said"].endswith("; the sky opened.npy still loading was dropped"), r
    assert not r["pending"] and r["files_sky"] and not r["message"].startswith("sky:"), r


def test_a_map_read_that_raises_on_its_thread_is_said_in_one_line(review):
    """The map's read on its thread raising MemoryError, or a KeyboardInterrupt or SystemExit of
    its own (a Ctrl-C is the window's thread's): said in one line, the sky kept, the window on
    (the latter two ended the thread with a traceback on stderr, and the window said `TypeError:
    cannot unpack non-iterable NoneType object`)."""
    r = _review_ok(review, "read_raised")
    assert r["MemoryError"] == ["sky not changed: MemoryError: no room", True, True], r
    assert r["KeyboardInterrupt"] == ["sky not changed: raised.npy: its read stopped: KeyboardInterrupt", True, True], r
    assert r["SystemExit"] == ["sky not changed: raised.npy: its read stopped: SystemExit: 3", True, True], r
    assert "Exception in thread" not in review["stderr"]


@contextlib.contextmanager
def _held_map_read(out_dir: str, name: str):
    """A map file `name` (64x32) whose read on its load's thread (app.viewer.read_sky) waits until
    the block ends; its path."""
    import threading

    import app.viewer

    probe = Path(out_dir) / name
    np.save(probe, np.full((32, 64, 3), 0.5, np.float32))
    gate, read_sky = threading.Event(), app.viewer.read_sky

    def read(path):
        gate.wait(30)
        return read_sky(path)

    app.viewer.read_sky = read
    try:
        yield probe
    finally:
        app.viewer.read_sky = read_sky
        gate.set()


def _review_viewer(scene_path: str, out_dir: str, **kw):
    from app.scene import load_scene
    from app.settings import Settings
    from app.viewer import Viewer

    settings = Settings(width=128, height=96, vpls=32, rsm_size=32, shadow_size=256)
    v = Viewer(load_scene(scene_path), settings, save_dir=out_dir, vsync=False, **kw)
    v.glfw.set_cursor_pos(v.window, 120, 90)  # (off the panel)
    return v


def _review(scene_path: str, out_dir: str) -> dict:
    import traceback

    from app.viewer import panel_rect

    res: dict = {}

    def part(key, fn):  # a part that raises is reported to its test, and the others still run
        try:
            res[key] = fn()
        except BaseException:
            res[key], res[f"{key}_raised"] = None, traceback.format_exc()[-2000:]

    def refined_capture():
        v = _review_viewer(scene_path, out_dir, refine=64)
        try:
            while v.refine_n < 64:
                v.step(dt=0.0)
            v.step(dt=0.0)  # (converged: nothing rendered)
            errors = []
            v.step(dt=0.0, capture=True)
            shot = v.last_pixels.copy()
            errors.append(str(v.ctx.error))
            for _ in range(3):  # (the frames after it render nothing either: what the read-back left is said there)
                v.on_key(v.window, v.glfw.KEY_F12, 0, v.glfw.PRESS, 0)  # (and an F12's screenshot)
                v.step(dt=0.0, capture=True)
                errors.append(str(v.ctx.error))
            shots = len(list(Path(out_dir).glob("radiance-*.png")))
            px, py, pw, ph = panel_rect(*v.fb_size)
            outside = np.ones(shot.shape[:2], bool)
            outside[max(py - 2, 0):py + ph + 2, max(px - 2, 0):px + pw + 2] = False  # (the panel's FPS changes)
            return {"refined": v.refine_n, "errors": errors, "not_black": bool(shot[outside].max() > 0), "shots": shots,
                    "same_pixels": bool(np.array_equal(shot[outside], v.last_pixels[outside]))}
        finally:
            v.close()

    def outside_panel(v, pixels):
        px, py, pw, ph = panel_rect(*v.fb_size)
        outside = np.ones(pixels.shape[:2], bool)
        outside[max(py - 2, 0):py + ph + 2, max(px - 2, 0):px + pw + 2] = False
        return pixels[outside].astype(np.int32)

    def view_buffer_reload():
        import shutil as sh

        from app import SHADER_DIR

        v = _review_viewer(scene_path, out_dir, refine=0)
        try:
            root = Path(out_dir) / "shaders"
            sh.copytree(SHADER_DIR, root)
            v.shaders.root = root  # (the viewer's library reads the copy from now on)
            v.step(dt=0.0)
            v.step(dt=0.0, capture=True)
            before = outside_panel(v, v.last_pixels)
            frag = root / "view_buffer.frag"
            frag.write_text(frag.read_text().replace("color = vec4(c, 1.0);", "color = vec4(1.0 - c, 1.0);"))
            alive = getattr(v.shaders, "alive", None)  # (the programs alive: ShaderLibrary.alive)
            reloaded = v.reload()
            v.step(dt=0.0, capture=True)
            after = outside_panel(v, v.last_pixels)
            for k in range(3):  # (more edits and reloads: the programs alive stay as many)
                frag.write_text(frag.read_text() + f"// edit {k}\n")
                v.reload()
                v.step(dt=0.0)
            return {"reloaded": reloaded, "inverted": int(np.abs(after - (255 - before)).max()),
                    "lit": int(before.max()), "alive": [alive, getattr(v.shaders, "alive", None)]}
        finally:
            v.close()

    def warning_while_reloading():
        import threading
        import warnings

        import app.scene
        import app.viewer

        probe = Path(out_dir) / "warned.npy"
        np.save(probe, np.full((32, 64, 3), 0.5, np.float32))
        go, warned = threading.Event(), threading.Event()
        read_sky, load_scene = app.viewer.read_sky, app.scene.load_scene

        def read(path):  # (the map's read warns while the window's thread loads a scene)
            go.wait(30)
            warnings.warn("warned.npy: the map reader's warning", RuntimeWarning)
            warned.set()
            return read_sky(path)

        def load(path):
            warnings.warn("scene.toml: the scene loader's warning")
            go.set()
            warned.wait(30)
            return load_scene(path)

        v = _review_viewer(scene_path, out_dir, refine=0)
        try:
            v.step(dt=0.0)
            app.viewer.read_sky, app.scene.load_scene = read, load
            try:
                v.on_drop(v.window, [str(probe)])
                reloaded = v.reload()
                said = v.message
                _until_sky_loaded(v)
            finally:
                app.viewer.read_sky, app.scene.load_scene = read_sky, load_scene
            return {"reloaded": reloaded, "warned": warned.is_set(), "said": said, "sky": v.message}
        finally:
            v.close()

    def paced_frames():
        v = _review_viewer(scene_path, out_dir, refine=0)
        try:
            for _ in range(3):
                v.step(dt=0.0)
            plotted, drawn = len(v.plot_times()), len(v.times)
            with _held_map_read(out_dir, "paced.npy") as probe:
                v.on_drop(v.window, [str(probe)])
                for _ in range(4):
                    v.step(dt=0.0)
            paced = [len(v.plot_times()) - plotted, sorted(getattr(v.summary(), "paced", ()))]
            _until_sky_loaded(v)
            return {"paced": paced, "drawn": drawn, "sky": v.message}
        finally:
            v.close()

    def opened_in_the_panel():
        v = _review_viewer(scene_path, out_dir, refine=0)
        try:
            v.step(dt=0.0)
            with _held_map_read(out_dir, "opened.npy") as probe:
                v.on_drop(v.window, [str(probe)])
                v.step(dt=0.0)
                opened = v.open_scene(scene_path)  # (as the panel's list of built-in scenes opens one)
                said, pending = v.message, getattr(v, "sky_load", None) is not None
            for _ in range(5):
                v.step(dt=0.0)
            return {"opened": opened, "said": said, "pending": pending, "files_sky": v._dropped_sky is None,
                    "message": v.message}
        finally:
            v.close()

    def read_raised():
        import app.viewer

        probe = Path(out_dir) / "raised.npy"
        np.save(probe, np.full((32, 64, 3), 0.5, np.float32))
        read_sky, said = app.viewer.read_sky, {}
        v = _review_viewer(scene_path, out_dir, refine=0)
        try:
            v.step(dt=0.0)
            for exc in (MemoryError("no room"), KeyboardInterrupt(), SystemExit(3)):
                def read(path, exc=exc):
                    raise exc

                app.viewer.read_sky = read
                try:
                    v.on_drop(v.window, [str(probe)])
                    _until_sky_loaded(v)
                finally:
                    app.viewer.read_sky = read_sky
                said[type(exc).__name__] = [v.message, v.message_is_error, v._dropped_sky is None]
            return said
        finally:
            v.close()

    def narrow_panel():
        from app.scene import load_scene
        from app.settings import Settings
        from app.viewer import Viewer

        overflow: dict = {}  # section -> px its items reach past the panel's edge (imgui's cut-off)
        section = Viewer._section

        def measured(self, name, draw):
            # each section's own reach (the window's farthest item, from the section's start on: a
            # section was hidden behind an earlier one's), and a table's width, had its columns not
            # been cut to the panel (its cells clipped, while the window's farthest item was its edge)
            dc = self.imgui.internal.get_current_window().dc
            kept = dc.cursor_max_pos.x, dc.ideal_max_pos.x
            dc.cursor_max_pos.x = dc.ideal_max_pos.x = dc.cursor_start_pos.x
            headers.clear()
            section(self, name, draw)
            win = self.imgui.internal.get_current_window_read()
            if name != "message":
                overflow[name] = max([0.0, max(dc.cursor_max_pos.x, dc.ideal_max_pos.x) - win.inner_clip_rect.max.x] + headers)
            dc.cursor_max_pos.x, dc.ideal_max_pos.x = max(kept[0], dc.cursor_max_pos.x), max(kept[1], dc.ideal_max_pos.x)

        headers: list = []  # px a collapsing header's label runs past its frame (imgui cuts it off there)
        notes: dict = {}  # a checkbox's note -> its text's centre on the screen

        def header(label, *a):  # every section open, its header drawn (and its label measured)
            im = v.imgui
            real["collapsing_header"](label, *a)
            text = im.calc_text_size(label.split("##")[0]).x
            pad = im.get_style().frame_padding.x
            headers.append(max(0.0, im.get_item_rect_min().x + im.get_font_size() + 4.0 * pad + text - im.get_item_rect_max().x))
            return True

        def note(text, *a):
            out = real["text_disabled"](text, *a)
            lo, hi = v.imgui.get_item_rect_min(), v.imgui.get_item_rect_max()
            notes[text] = ((lo.x + hi.x) / 2, (lo.y + hi.y) / 2)
            return out

        v = Viewer(load_scene(scene_path), Settings(width=800, height=450, vpls=16, rsm_size=16, shadow_size=256),
                   save_dir=out_dir, vsync=False, refine=0)
        real = {n: getattr(v.imgui, n) for n in ("collapsing_header", "text_disabled")}
        v.imgui.collapsing_header, v.imgui.text_disabled = header, note
        try:
            seen = {}
            for w, h in ((800, 450), (480, 270), (1280, 720)):
                v.glfw.set_window_size(v.window, w, h)
                most, probed = {}, []
                for x in (w - 40, 20):  # the probe's lines drawn; then its line for a cursor off the picture (on the panel)
                    v.on_cursor(v.window, x, h // 2)
                    for _ in range(3):
                        v.step(dt=0.0)
                    # two frames measured, each section's overflow the smaller: a cut-off the layout makes
                    # shows in both, while a table fitted by imgui to the last frame's texts (the pass
                    # times, a digit wider now and then) ran 2 px past the edge for one frame on a loaded
                    # machine, and once on a calm one
                    Viewer._section = measured
                    try:
                        v.step(dt=0.0)
                        first = dict(overflow)
                        v.step(dt=0.0)
                    finally:
                        Viewer._section = section
                    both = {k: min(px, first.get(k, px)) for k, px in overflow.items()}
                    most = {k: max(px, most.get(k, 0.0)) for k, px in both.items()}
                    probed.append(v.probe_values is not None)
                seen[f"{w}x{h}"] = {"overflow": most, "timed": bool(v.timing_rows()),
                                    "probed": probed == [True, False], "watched": v.watcher is not None}
            # at 1280x720 a click (press, release) on each checkbox's note toggles its checkbox
            io, toggled = v.imgui.get_io(), {}
            n = sum(stamp is not None for stamp in v.watcher.stamps.values())
            for text, attr in (("(luminance, log scale)", "false_colour"), ("under the cursor", "probe_on"),
                               (f"({n} file{'s' if n != 1 else ''})", "watch")):
                before = getattr(v, attr)
                x, y = notes.get(text, (-1.0, -1.0))
                v.glfw.set_cursor_pos(v.window, x, y)
                v.on_cursor(v.window, x, y)
                io.add_mouse_pos_event(x, y)
                v.step(dt=0.0)
                for down in (True, False):
                    io.add_mouse_button_event(0, down)
                    v.step(dt=0.0)
                toggled[text] = getattr(v, attr) != before
                # as imgui's checkbox: not at the press, and not when the press is dragged off the note
                # (onto the picture) and let go there
                now = getattr(v, attr)
                for (px, py), down in ((notes[text], True), ((w - 40.0, notes[text][1]), False)):
                    v.glfw.set_cursor_pos(v.window, px, py)
                    v.on_cursor(v.window, px, py)
                    io.add_mouse_pos_event(px, py)
                    v.step(dt=0.0)
                    io.add_mouse_button_event(0, down)
                    v.step(dt=0.0)
                    toggled[f"{text}: not {'at the press' if down else 'when dragged off'}"] = getattr(v, attr) == now
                toggled[f"{text}: the panel not dragged"] = notes[text] == (x, y)  # (a press on bare text drags it)
            seen["toggled"] = toggled
            return seen
        finally:
            for n, f in real.items():
                setattr(v.imgui, n, f)
            v.close()

    for key, fn in (("refined_capture", refined_capture), ("view_buffer_reload", view_buffer_reload),
                    ("narrow_panel", narrow_panel), ("read_raised", read_raised),
                    ("opened_in_the_panel", opened_in_the_panel),
                    ("paced_frames", paced_frames),
                    ("warning_while_reloading", warning_while_reloading)):
        part(key, fn)
    return res


if __name__ == "__main__" and len(sys.argv) == 4 and sys.argv[1] in ("worker", "faults", "sky_load", "review"):
    import warnings

    from app.errors import GLErrorWarning

    warnings.simplefilter("error", GLErrorWarning)  # (as pyproject's filterwarnings does for the tests)
    print(json.dumps({"worker": _worker, "faults": _faults, "sky_load": _sky_load, "review": _review}[sys.argv[1]](sys.argv[2], sys.argv[3])))


def test_buffer_views_of_normals_albedo_and_radiance_are_their_numpy_twins(tmp_path, render, ctx):
    """The viewer's buffer view (view_buffer.frag) drawn into an off-screen framebuffer of the
    texture's size, against numpy: gbuf_normal as n * 0.5 + 0.5, gbuf_albedo sRGB-encoded,
    radiance through the frame's exposure, its tone map (ACES and Reinhard) and the sRGB encode
    (images.display), negative radiance black, a NaN magenta, gbuf_position as the grey of its w
    over w's range; within one 8-bit level. Only the views' means and spreads were tested:
    a normal view without its + 0.5, an albedo or radiance view without the sRGB encode or
    with another exposure went unnoticed."""
    import numpy as np

    from app import images
    from app.frame import read_texture
    from app.passes.base import release_gl, target
    from app.settings import TONE_MAPS
    from app.viewer import BufferView, view_spec
    from conftest import PLANE_AND_BOX, camera_toml, write_scene

    path = write_scene(tmp_path, 'name = "views"\n' + camera_toml([2.0, 2.0, 3.0], [0.0, 0.3, 0.0], 45.0) + PLANE_AND_BOX)
    f = render(path, width=64, height=48)
    view = BufferView(ctx, f.shaders)
    out = ctx.texture((64, 48), 4)
    fbo = ctx.framebuffer([out])
    try:
        def shown(name, tone_map=0):
            view.draw(f, name, fbo, (64, 48), tone_map=tone_map)
            return read_texture(out)[..., :3].astype(np.int32)

        def shown_instead(name, data, tone_map=0):
            """shown(name) with the texels `data` (image order) in place of the frame's buffer."""
            own = f.tex[name]
            f.tex[name] = tex = target(ctx, (64, 48), data.shape[-1], "f4")  # (nearest: a filtered NaN spreads)
            tex.write(np.ascontiguousarray(data[::-1], np.float32).tobytes())
            try:
                return shown(name, tone_map)
            finally:
                tex.release()
                f.tex[name] = own

        n = f.read("gbuf_normal")[..., :3]
        assert np.abs(n).max() > 0.5
        want = (np.clip(n * 0.5 + 0.5, 0, 1) * 255 + 0.5).astype(np.int32)
        assert np.abs(shown("gbuf_normal") - want).max() <= 1
        nan = f.read("gbuf_normal").copy()  # a NaN in the buffer is shown magenta
        nan[5, 7, 1] = np.nan
        got = shown_instead("gbuf_normal", nan)
        assert got[5, 7].tolist() == [255, 0, 255]
        got[5, 7] = want[5, 7]
        assert np.abs(got - want).max() <= 1  # (the other texels as they were)
        a = f.read("gbuf_albedo")[..., :3]
        want = (images.srgb_encode(a) * 255 + 0.5).astype(np.int32)
        assert np.abs(shown("gbuf_albedo") - want).max() <= 1
        k = float(f.passes["tonemap"].exposure_scale)
        for tm in ("aces", "reinhard"):
            want = images.display(f.hdr(), k, tm).astype(np.int32)
            got = shown("radiance", TONE_MAPS.index(tm))
            assert np.abs(got - want).max() <= 1, tm
        # negative radiance (a frame renders none) is black, as images.display shows it: Reinhard's
        # x / (1 + x) of x < -1 would be white
        neg = f.hdr() * np.where(np.arange(64) % 2 == 0, -10.0 / k, 1.0)[None, :, None]
        got = shown_instead("radiance", neg, TONE_MAPS.index("reinhard"))
        assert (neg < -1.0 / k).any() and np.abs(got - images.display(neg, k, "reinhard").astype(np.int32)).max() <= 1
        # positions (mode 5): each axis over the range the view found, x red, y green, z blue,
        # the RSM atlas's uncovered texels (w = 0) black
        tex = f.tex["rsm_position"]
        spec = view_spec("rsm_position", tex)
        prog, vao = view._program("f")
        lo, hi = view._range(view._stats(prog, vao, tex, spec), spec)
        out2 = ctx.texture(tex.size, 4)
        fbo2 = ctx.framebuffer([out2])
        try:
            view.draw(f, "rsm_position", fbo2, tex.size)
            got = read_texture(out2)[..., :3].astype(np.int32)
        finally:
            release_gl(ctx, fbo2)  # (bound: the view was drawn into it)
            out2.release()
        p = read_texture(tex)
        g = np.clip((p[..., :3] - np.array(lo[:3])) / np.maximum(np.array(hi[:3]) - np.array(lo[:3]), 1e-20), 0, 1)
        want = np.where(p[..., 3:4] == 0.0, 0, (g * 255 + 0.5).astype(np.int32))
        assert (p[..., 3] > 0).sum() > 100 and np.ptp(p[p[..., 3] > 0, 0]) > 1.0
        assert np.abs(got - want).max() <= 1
        # gbuf_position (mode 4): the grey of its w (channel 3) over w's own range, black where w = 0
        spec = view_spec("gbuf_position", f.tex["gbuf_position"])
        lo, hi = view._range(view._stats(prog, vao, f.tex["gbuf_position"], spec), spec)
        p = f.read("gbuf_position")
        g = np.clip((p[..., 3] - lo[3]) / max(hi[3] - lo[3], 1e-20), 0, 1)
        want = np.where(p[..., 3] == 0.0, 0, (g * 255 + 0.5).astype(np.int32))
        assert spec["channel"] == 3 and np.ptp(p[p[..., 3] > 0, 3]) > 1.0 and abs(lo[0] - lo[3]) > 1.0
        assert np.abs(shown("gbuf_position")[..., 0] - want).max() <= 1
        # an integer map (a tile map's kind): texel (i, j) fills its 8 x 8 block of the view, grey over 0 .. 47
        f.tex["probe_uint"] = probe = ctx.texture((8, 6), 1, np.arange(48, dtype=np.uint32).tobytes(), dtype="u4")
        try:
            got = shown("probe_uint")[..., 0]
        finally:
            f.tex.pop("probe_uint")
            probe.release()
        want = np.repeat(np.repeat(np.arange(48).reshape(6, 8)[::-1], 8, axis=0), 8, axis=1) * 255.0 / 47
        assert np.abs(got - want).max() <= 1
    finally:
        release_gl(ctx, fbo)
        out.release()
        view.release()
