"""`capture --frames N --auto-exposure frame|hold|adapt`: how a sequence's automatic exposure goes
from frame to frame (cornell with the sun turning away from its opening: about 5 EV over 5 frames
at 64x48), the HDR frames linear radiance whatever the mode (bad values: test_sequence.py's
test_bad_sequence_options)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PIL import Image

from app import images
from app.bench import camera_at, spun_sun
from app.cli import main
from app.frame import Frame
from app.scene import load_scene
from app.settings import Settings

SPIN, FPS, N = 60.0, 2.0, 5  # degrees a second, frames a second, frames
SIZE = ["--width", "64", "--height", "48"]
AUTO_MODES = ("frame", "hold", "adapt")


def _sequence(tmp_path, ctx, monkeypatch, name, **kw) -> dict:
    import app.capture as capture_mod

    monkeypatch.setattr(capture_mod, "create_context", lambda: ctx)
    monkeypatch.setattr(ctx, "release", lambda: None)  # the session's context stays
    (tmp_path / name).mkdir()
    s = Settings(width=64, height=48, edge_aa=False)  # (numpy's tone map below has no edge AA)
    return capture_mod.capture_sequence("cornell", s, str(tmp_path / name / "f_%d.png"), N, fps=FPS,
                                        hdr=str(tmp_path / name / "f_%d.npy"), sun_spin=SPIN, progress=False, **kw)


def _own_evs(ctx) -> list[float]:
    """Each frame's own automatic EV, rendered alone at its time."""
    scene = load_scene("cornell")
    base, f = scene.sun, Frame(ctx, scene, Settings(width=64, height=48, edge_aa=False))
    try:
        evs = []
        for k in range(N):
            f.scene.sun = spun_sun(base, SPIN, k / FPS)
            f.render(camera=camera_at(scene, k / FPS), time_s=k / FPS)
            evs.append(math.log2(f.passes["tonemap"].exposure_scale))
        return evs
    finally:
        f.release()


def _shown_at(tmp_path, name, evs) -> None:
    """Every PNG is its HDR frame tone-mapped (ACES, sRGB) at the EV the run said."""
    for k, ev in enumerate(evs):
        hdr = np.load(tmp_path / name / f"f_{k}.npy")
        png = np.asarray(Image.open(tmp_path / name / f"f_{k}.png"), np.int16)
        want = images.display(hdr, 2.0 ** ev).astype(np.int16)
        assert np.abs(png - want).max() <= 2, (name, k)


def test_hold_shows_every_frame_at_the_first_frames_exposure(tmp_path, ctx, monkeypatch):
    own = _own_evs(ctx)
    assert max(own) - min(own) > 3.0, own  # the light changes strongly
    per_frame = _sequence(tmp_path, ctx, monkeypatch, "frame")  # the default: each frame's own (as before)
    np.testing.assert_allclose(per_frame["exposure_ev"], own, atol=1e-4)
    _shown_at(tmp_path, "frame", own)
    held = _sequence(tmp_path, ctx, monkeypatch, "hold", auto_exposure="hold")
    assert held["exposure_ev"] == [per_frame["exposure_ev"][0]] * N
    _shown_at(tmp_path, "hold", held["exposure_ev"])
    for k in range(N):  # the HDR frames: the radiance before exposure, the same in both
        np.testing.assert_array_equal(np.load(tmp_path / "hold" / f"f_{k}.npy"), np.load(tmp_path / "frame" / f"f_{k}.npy"))


def test_adapt_moves_toward_each_frames_own_by_the_time_constant(tmp_path, ctx, monkeypatch):
    own, tau = _own_evs(ctx), 0.8
    evs = _sequence(tmp_path, ctx, monkeypatch, "adapt", auto_exposure="adapt", adaptation_s=tau)["exposure_ev"]
    rate = 1.0 - math.exp(-1.0 / (FPS * tau))
    assert evs[0] == pytest.approx(own[0], abs=1e-4)
    for k in range(1, N):
        assert evs[k] == pytest.approx(evs[k - 1] + (own[k] - evs[k - 1]) * rate, abs=1e-4), k
        assert min(evs[k - 1], own[k]) - 1e-6 <= evs[k] <= max(evs[k - 1], own[k]) + 1e-6, k  # between, no overshoot
    _shown_at(tmp_path, "adapt", evs)


def test_adaptation_to_a_step_converges_monotonically_with_its_time_constant():
    from app.capture import SequenceExposure

    fps, tau = 30.0, 0.5
    a = SequenceExposure("adapt", fps, tau)
    evs = [a.next(0.0)] + [a.next(4.0) for _ in range(int(3 * fps))]
    steps = np.diff(evs)
    assert (steps > 0).all() and (np.diff(steps) < 0).all() and max(evs) < 4.0  # up, slowing, never past
    t = np.arange(len(evs) - 1) / fps  # frame k + 1 is k / fps after the step's first frame
    np.testing.assert_allclose(evs[1:], 4.0 * (1.0 - np.exp(-(t + 1 / fps) / tau)), rtol=1e-9)
    assert evs[int(tau * fps)] == pytest.approx(4.0 * (1 - math.exp(-1)), rel=1e-9)  # 63% after tau
    h, f = SequenceExposure("hold", fps), SequenceExposure("frame", fps)
    assert [h.next(x) for x in (1.0, 3.0, -2.0)] == [1.0] * 3
    assert [f.next(x) for x in (1.0, 3.0, -2.0)] == [1.0, 3.0, -2.0]
    # a black frame (not metered, its EV 0 a stand-in): no measurement
    h, a = SequenceExposure("hold", fps), SequenceExposure("adapt", fps, tau)
    assert [h.next(0.0, False), h.next(2.0), h.next(0.0, False), h.next(3.0)] == [0.0, 2.0, 2.0, 2.0]
    assert h.used == [2.0] * 4  # (the black first frame: black at any EV)
    assert [a.next(2.0), a.next(0.0, False)] == [2.0, 2.0]


def test_summary_line_says_the_evs():
    from app.capture import exposure_summary

    assert exposure_summary([1.0, 1.0]) == "exposure +1.00 EV"
    assert exposure_summary([0.0, 2.0, 1.5]) == "exposure +0.00 .. +1.50 EV (range +0.00 .. +2.00)"
    assert exposure_summary([0.5, 0.501]) == "exposure +0.50 .. +0.50 EV"  # not one EV: the frames differ
    assert exposure_summary([0.4624601097918759] * 2) == "exposure +0.4624601 EV"  # (the decimals its float32 scale needs)


@pytest.mark.parametrize("samples", [1, 2])
def test_the_printed_ev_passed_back_as_exposure_gives_the_same_frames(tmp_path, capsys, samples):
    """The held EV the summary line prints, given to another run as --exposure, makes the same
    PNGs to the byte (edge AA on with one sample, the mean's display without it with two): the
    re-tone-mapped frames are what the normal path shows at that EV, and the printed value has
    the decimals it takes (2 were up to 0.005 EV off: ~15% of the pixels one level apart)."""
    run = ["capture", "cornell", "--frames", "3", "--fps", "2", "--sun-spin", "60", *SIZE, "--samples", str(samples)]
    (tmp_path / "hold").mkdir()
    (tmp_path / "fixed").mkdir()
    assert main([*run, "--out", str(tmp_path / "hold" / "f_%d.png"), "--auto-exposure", "hold"]) == 0
    line = capsys.readouterr().out.strip()
    assert line.endswith(" EV") and " .. " not in line, line
    ev = line.rsplit("exposure ", 1)[1].split()[0]
    assert main([*run, "--out", str(tmp_path / "fixed" / "f_%d.png"), "--exposure", ev]) == 0
    assert capsys.readouterr().out.strip().endswith(f"exposure {ev} EV")
    for k in range(3):
        held = np.asarray(Image.open(tmp_path / "hold" / f"f_{k}.png"))
        fixed = np.asarray(Image.open(tmp_path / "fixed" / f"f_{k}.png"))
        assert (held != fixed).any(axis=2).sum() == 0, (k, ev)


def test_a_black_frame_neither_sets_nor_moves_the_held_or_adapting_exposure(tmp_path, ctx, monkeypatch):
    """A frame with nothing lit to measure (the camera looks up into a scene without a sky) has
    the stand-in scale 1 (EV 0) for its own: `hold` takes the first frame with light instead (a
    black first frame held EV 0, the lit ones shown 0.8 EV too bright), `adapt` keeps its EV
    through black frames (it went toward 0 and came back)."""
    import json

    import app.capture as capture_mod
    from conftest import TOP_DOWN

    monkeypatch.setattr(capture_mod, "create_context", lambda: ctx)
    monkeypatch.setattr(ctx, "release", lambda: None)  # the session's context stays
    (tmp_path / "top.toml").write_text(TOP_DOWN)
    down, up = {"position": [0.0, 6.0, 0.001], "target": [0.0, 0.0, 0.0]}, {"position": [0.0, 6.0, 0.001], "target": [0.0, 12.0, 0.0]}
    paths = {"black_first": [(0.0, up), (0.49, up), (0.5, down), (2.0, down)],
             "black_between": [(0.0, down), (0.49, down), (0.5, up), (0.99, up), (1.0, down), (2.0, down)]}
    s = Settings(width=64, height=48)
    runs = {}
    for name, keys in paths.items():
        (tmp_path / f"{name}.json").write_text(json.dumps({"scene": "top", "fov_y": 40.0, "up": [0.0, 0.0, -1.0],
                                                           "samples": [{"t": t, **pose} for t, pose in keys]}))
        for mode in AUTO_MODES:
            (tmp_path / name / mode).mkdir(parents=True)
            runs[name, mode] = capture_mod.capture_sequence(
                str(tmp_path / "top.toml"), s, str(tmp_path / name / mode / "f_%d.png"), 6, fps=4.0,
                camera_path=str(tmp_path / f"{name}.json"), progress=False, auto_exposure=mode)["exposure_ev"]
    own = runs["black_first", "frame"]
    assert own[:2] == [0.0, 0.0] and own[2] < -0.5, own  # black: the stand-in; lit: its own (all the same view)
    assert runs["black_between", "frame"][2:4] == [0.0, 0.0]
    for name in paths:
        for mode in ("hold", "adapt"):
            assert runs[name, mode] == [own[2]] * 6, (name, mode, runs[name, mode])
            for k in range(6):  # (the black frames black, the lit ones as their own)
                a = np.asarray(Image.open(tmp_path / name / mode / f"f_{k}.png"))
                b = np.asarray(Image.open(tmp_path / name / "frame" / f"f_{k}.png"))
                assert np.array_equal(a, b), (name, mode, k)


def _show_at_as_it_was(frame, ev: float, samples: int) -> None:
    """capture.show_at as it was, a near-copy of accumulate.show: the display to match bit for bit."""
    import dataclasses

    base = frame.settings
    try:
        frame.settings = dataclasses.replace(base, exposure=ev, edge_aa=base.edge_aa and samples <= 1)
        frame.passes["tonemap"].execute()
    finally:
        frame.settings = base


@pytest.mark.parametrize("edge_aa", [True, False])
def test_a_sequences_exposure_is_shown_by_accumulate_show_as_show_at_showed_it(render, edge_aa, tmp_path, ctx,
                                                                              monkeypatch):
    """capture.show_at (a sequence's frame shown again at its held or adapting EV) was a near-copy
    of accumulate.show: one function now, accumulate.show(ev=, edge_aa=), whose display is show_at's
    bit for bit (edge AA as render() applied it for one sample, without for a mean); the frame's
    radiance and settings as they were."""
    from app import accumulate, capture

    f = render("cornell", width=64, height=48, edge_aa=edge_aa)
    own, settings = f.tex["radiance"], f.settings
    for ev, samples in ((-1.25, 1), (0.5, 4)):
        _show_at_as_it_was(f, ev, samples)
        want = f.image()
        f.render()
        accumulate.show(f, ev=ev, edge_aa=f.settings.edge_aa and samples <= 1)
        np.testing.assert_array_equal(f.image(), want)
        assert f.tex["radiance"] is own and f.settings == settings
    assert not hasattr(capture, "show_at")
    shown, real = [], accumulate.show
    monkeypatch.setattr(accumulate, "show", lambda *a, **k: shown.append(k) or real(*a, **k))
    _sequence(tmp_path, ctx, monkeypatch, "hold", auto_exposure="hold")
    assert len(shown) == N - 1 and {k["edge_aa"] for k in shown} == {False}  # (_sequence: edge_aa off)
