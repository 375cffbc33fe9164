"""`radiance capture --frames N`: a sequence along the bench path or a recorded camera path, as
numbered PNG/HDR files, an MP4 or a GIF; bad outputs refused before rendering; a failure part
way removes what the call wrote."""

from __future__ import annotations

import struct
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from app import ROOT, images
from app.bench import camera_at
from app.cli import main
from app.errors import UserError
from app.frame import Frame
from app.scene import load_scene
from app.settings import Settings

SIZE = ["--width", "64", "--height", "48"]


def _run(tmp_path, *args):
    r = subprocess.run([sys.executable, "-m", "app", "capture", "cornell", *args, *SIZE], capture_output=True,
                       text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    return r


def test_numbered_frames_follow_the_bench_path(tmp_path, ctx):
    """PNG, HDR and AOV files per frame (a dataset of buffers and radiance): each is the frame
    rendered at that camera, and the AOV file's default RGB is its radiance."""
    _run(tmp_path, "--frames", "3", "--fps", "2", "--out", str(tmp_path / "f_%02d.png"),
         "--hdr", str(tmp_path / "f_%02d.exr"), "--aovs", str(tmp_path / "aov_%02d.exr"))
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        [f"f_0{k}.{e}" for k in range(3) for e in ("exr", "png")] + [f"aov_0{k}.exr" for k in range(3)])
    for k in range(3):
        ch = images.read_exr_channels(tmp_path / f"aov_0{k}.exr")
        assert {"direct.R", "normal.X", "depth.Z"} <= set(ch)
        np.testing.assert_array_equal(np.stack([ch[c] for c in "RGB"], -1), images.read_radiance(tmp_path / f"f_0{k}.exr"))
    scene = load_scene("cornell")
    f = Frame(ctx, scene, Settings(width=64, height=48))
    try:
        for k in (0, 2):  # the frame at t = k / fps along the scene's bench camera path
            f.render(camera=camera_at(scene, k / 2.0), time_s=k / 2.0)
            hdr = images.read_radiance(tmp_path / f"f_0{k}.exr")
            assert np.allclose(hdr, f.hdr(), rtol=1e-4, atol=1e-6), k
            png = np.asarray(Image.open(tmp_path / f"f_0{k}.png"), np.int16)
            assert np.abs(png - f.image().astype(np.int16)).max() <= 1
    finally:
        f.release()
    a, b = (np.asarray(Image.open(tmp_path / f"f_0{k}.png"), np.float64) for k in (0, 2))
    assert np.abs(a - b).mean() > 1.0  # the camera moved


def test_gif_and_mp4(tmp_path):
    _run(tmp_path, "--frames", "4", "--out", str(tmp_path / "a.gif"))
    with Image.open(tmp_path / "a.gif") as g:
        assert g.n_frames == 4 and g.size == (64, 48)
    _run(tmp_path, "--frames", "4", "--out", str(tmp_path / "f_%d.png"))
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    _run(tmp_path, "--frames", "4", "--out", str(tmp_path / "a.mp4"))
    reader = imageio_ffmpeg.read_frames(str(tmp_path / "a.mp4"))
    meta = next(reader)
    assert tuple(meta["size"]) == (64, 48)
    frames = [np.frombuffer(b, np.uint8).reshape(48, 64, 3) for b in reader]
    assert len(frames) == 4
    for k, fr in enumerate(frames):  # lossy, but the same pictures
        png = np.asarray(Image.open(tmp_path / f"f_{k}.png"), np.float64)
        assert np.abs(fr.astype(np.float64) - png).mean() < 6.0, k
    assert not list(tmp_path.glob(".a.mp4*"))


def test_mp4_is_bt709_and_says_so(tmp_path):
    """The MP4's stream is tagged BT.709 (primaries, matrix, limited range) with the sRGB transfer,
    and its luma is that matrix's: Y = 16 + 219 (0.2126 R + 0.7152 G + 0.0722 B) / 255 of the PNG
    frames on the saturated walls of the box, within ~1 level (by ffmpeg's default BT.601 matrix
    the luma is ~7 levels off that there)."""
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    _run(tmp_path, "--frames", "2", "--out", str(tmp_path / "f_%d.png"))
    _run(tmp_path, "--frames", "2", "--out", str(tmp_path / "a.mp4"))
    exe = imageio_ffmpeg.get_ffmpeg_exe()
    probe = subprocess.run([exe, "-hide_banner", "-i", str(tmp_path / "a.mp4")], capture_output=True, text=True).stderr
    assert "yuv420p(tv, bt709/bt709/iec61966-2-1" in probe, probe
    data = (tmp_path / "a.mp4").read_bytes()  # the file's colour box too: primaries 1, transfer 13, matrix 1, not full
    box = data.find(b"colrnclx")
    assert box > 0 and struct.unpack(">HHHB", data[box + 8:box + 15]) == (1, 13, 1, 0)
    raw = subprocess.run([exe, "-v", "error", "-i", str(tmp_path / "a.mp4"), "-f", "rawvideo", "-pix_fmt", "yuv420p", "-"],
                         capture_output=True, check=True).stdout
    planes = np.frombuffer(raw, np.uint8).reshape(2, 48 * 64 * 3 // 2)
    for k in range(2):
        luma = planes[k, :48 * 64].reshape(48, 64).astype(np.float64)
        png = np.asarray(Image.open(tmp_path / f"f_{k}.png"), np.float64)
        saturated = (png.max(axis=2) - png.min(axis=2)) > 60
        assert saturated.mean() > 0.1  # the red and green walls
        bt709 = 16 + 219 * (png @ [0.2126, 0.7152, 0.0722]) / 255
        assert np.abs(luma - bt709)[saturated].mean() < 2.5, k


@pytest.mark.parametrize("size", [(33, 48), (64, 31)])
def test_mp4_of_an_odd_size_is_refused(tmp_path, capsys, monkeypatch, size):
    """H.264 in yuv420p has no odd sizes: a 33x31 sequence came out as a 34x32 MP4, every frame
    stretched by imageio's resize under a library warning, while the summary said 33x31."""
    monkeypatch.chdir(tmp_path)
    w, h = size
    assert main(["capture", "cornell", "--frames", "2", "--out", "a.mp4", "--width", str(w), "--height", str(h)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "even width and height" in err[0] and f"{w}x{h}" in err[0], err
    assert list(tmp_path.iterdir()) == []


def test_no_progress_bar_into_a_log(tmp_path):
    """Progress bars are for a terminal: with stderr a pipe or a file, the sequence's and the
    samples' bars leave nothing there (they wrote their carriage-return updates into logs)."""
    r = _run(tmp_path, "--frames", "2", "--samples", "2", "--out", str(tmp_path / "f_%d.png"))
    assert r.stderr == "", r.stderr
    r = subprocess.run([sys.executable, "-m", "app", "capture", "cornell", "--samples", "2", "--out",
                        str(tmp_path / "one.png"), *SIZE], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0 and r.stderr == "", r.stderr


def test_gif_plays_at_its_frame_rate(tmp_path, capsys):
    """A GIF stores delays in hundredths of a second: at 30 FPS they alternate so that 30 frames
    take one second (one rounded delay for all played 33.3 FPS); past 50 FPS the delays would be
    0 or 1 hundredth, which players slow to a tenth of a second (60 FPS played at 10): refused."""
    from app.capture import _VideoWriter

    w = _VideoWriter(tmp_path / "a.gif", "a.gif", 30.0)
    for k in range(30):
        w.add(np.full((8, 8, 3), 8 * k, np.uint8))
    w.finish()
    with Image.open(tmp_path / "a.gif") as g:
        delays = []
        for k in range(g.n_frames):
            g.seek(k)
            delays.append(g.info["duration"])
    assert len(delays) == 30 and sum(delays) == 1000 and set(delays) == {30, 40}, delays
    assert main(["capture", "cornell", "--frames", "3", "--fps", "60", "--out", str(tmp_path / "b.gif"), *SIZE]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--fps 60" in err[0] and "50" in err[0], err
    assert not (tmp_path / "b.gif").exists()


@pytest.mark.parametrize("fps", [30.0, 29.97, 24.0, 7.0, 0.5])
def test_gif_delays_add_up_to_the_sequences_length(fps):
    """gif_delay_ms(k), each frame's alone: the delays add up to the sequence's length to the
    hundredth and each is the frame's period rounded down or up to a hundredth."""
    from app.capture import gif_delay_ms

    n = 1000
    delays = [gif_delay_ms(k, fps) for k in range(n)]
    assert sum(delays) == 10 * round(100.0 * n / fps)
    assert all(10 * int(100 / fps) <= d <= 10 * (int(100 / fps) + 1) for d in delays)


@pytest.mark.parametrize("shades", [[0, 0, 90, 90, 90], [40, 40, 40]])
def test_gif_keeps_equal_frames(tmp_path, shades):
    """A frame equal to the one before (a still camera, a pause on the path) is a frame of its
    own with its own delay: Pillow's save merged it into the one before (a still camera's 3
    frames were one GIF frame of 100 ms, not animated)."""
    from app.capture import _VideoWriter, gif_delay_ms

    w = _VideoWriter(tmp_path / "a.gif", "a.gif", 30.0)
    for v in shades:
        w.add(np.full((6, 8, 3), v, np.uint8))
    w.finish()
    with Image.open(tmp_path / "a.gif") as g:
        assert g.n_frames == len(shades) and g.info["loop"] == 0
        for k, v in enumerate(shades):
            g.seek(k)
            assert g.info["duration"] == gif_delay_ms(k, 30.0)
            assert (np.asarray(g.convert("RGB")) == v).all(), k


def test_gif_frames_go_to_the_file_as_they_come(tmp_path):
    """Each frame is written to the GIF when it is added, not held till the end (300 frames of
    640x480 held 490 MB of images, 62 MB now: a long sequence would not fit)."""
    from app.capture import _VideoWriter

    w = _VideoWriter(tmp_path / "a.gif", "a.gif", 30.0)
    sizes = []
    for v in (0, 120, 240):
        w.add(np.full((6, 8, 3), v, np.uint8))
        sizes.append((tmp_path / "a.gif").stat().st_size)
    w.finish()
    assert 0 < sizes[0] < sizes[1] < sizes[2] < (tmp_path / "a.gif").stat().st_size, sizes
    with Image.open(tmp_path / "a.gif") as g:
        assert g.n_frames == 3


@pytest.mark.parametrize("count", [1, 3])
def test_gif_frames_hold_only_what_changed(tmp_path, count):
    """After the first frame a GIF frame is the rectangle that changed, its pixels shown already
    transparent, as Pillow's save wrote it: writing whole frames, each with a colour table (the
    first twice), made a 128x96 capture of 12 frames 84451 bytes, not 77850, and 1 frame 1941,
    not 1173. The frames read back as they were given."""
    from app.capture import _VideoWriter, gif_delay_ms

    rng = np.random.default_rng(1)
    colours = rng.integers(0, 256, (8, 3), dtype=np.uint8)
    first = colours[rng.integers(0, 8, (24, 32))]
    frames = [first]
    for k in range(1, count):  # a 5x4 patch changes, a pixel of it stays as it was
        f = frames[-1].copy()
        f[10:14, 3 * k:3 * k + 5] = colours[(k + 1) % 8]
        f[10, 3 * k] = frames[-1][10, 3 * k]
        frames.append(f)
    w = _VideoWriter(tmp_path / "a.gif", "a.gif", 30.0)
    for f in frames:
        w.add(f)
    w.finish()
    ims = [Image.fromarray(f) for f in frames]
    ims[0].save(tmp_path / "pillow.gif", save_all=True, append_images=ims[1:], loop=0,
                duration=[gif_delay_ms(k, 30.0) for k in range(count)])
    assert (tmp_path / "a.gif").stat().st_size <= (tmp_path / "pillow.gif").stat().st_size
    with Image.open(tmp_path / "a.gif") as g:
        assert g.n_frames == count and g.info["loop"] == 0
        for k, f in enumerate(frames):
            g.seek(k)
            assert g.tile[0][1] == ((3 * k, 10, 3 * k + 5, 14) if k else (0, 0, 32, 24)), k  # (before it loads)
            assert (np.asarray(g.convert("RGB")) == f).all(), k


def test_gif_transparent_index_is_one_the_frame_does_not_show():
    """The index for a frame's unchanged pixels: past its colours where the colour table's
    padding has room (6 colours: a table of 8), else one of its colours the rectangle does not
    use (8 of 8; 256), else past them (the table grows), none where all 256 are in it."""
    from app.capture import _free_index

    some = np.array([[0, 1, 5]], np.uint8)
    assert [_free_index(some, 6), _free_index(some, 8), _free_index(some, 256)] == [6, 7, 255]
    assert _free_index(np.arange(8, dtype=np.uint8)[None], 8) == 8
    assert _free_index(np.arange(256, dtype=np.uint8)[None], 256) is None


def test_recorded_camera_path(tmp_path, ctx):
    from app.viewer_input import CameraPath

    scene = load_scene("cornell")
    path = CameraPath(scene="cornell", fov_y=scene.camera.fov_y)
    path.add(0.0, scene.camera)
    moved = camera_at(scene, 1.0)
    path.add(1.0, moved)
    path.save(tmp_path / "p.json")
    r = _run(tmp_path, "--frames", "2", "--fps", "1", "--camera-path", str(tmp_path / "p.json"),
             "--out", str(tmp_path / "p_%d.exr.png"), "--hdr", str(tmp_path / "p_%d.exr"))
    assert "recorded in scene" not in r.stderr
    path.scene = "building"  # a path of another scene still renders, with a word
    path.save(tmp_path / "other.json")
    r = _run(tmp_path, "--camera-path", str(tmp_path / "other.json"), "--out", str(tmp_path / "other.png"))
    assert "recorded in scene 'building', rendered in 'cornell'" in r.stderr
    f = Frame(ctx, scene, Settings(width=64, height=48))
    try:
        f.render(camera=path.at(1.0), time_s=1.0)
        assert np.allclose(images.read_radiance(tmp_path / "p_1.exr"), f.hdr(), rtol=1e-4, atol=1e-6)
    finally:
        f.release()


@pytest.mark.parametrize("args, needle", [
    (["--frames", "3", "--out", "x.png"], "frame-number pattern"),
    (["--frames", "3", "--out", "x_%d.jpg"], "PNG"),
    (["--frames", "3", "--out", "x_%d.png", "--hdr", "x.exr"], "--hdr"),
    (["--frames", "3", "--out", "x_%d.png", "--hdr", "x_%d.tiff"], ".npy, .exr, .hdr or .pfm"),
    (["--frames", "3", "--out", "x.mp4", "--buffers", "b"], "--buffers"),
    (["--frames", "3", "--out", "x_%d.png", "--aovs", "a.exr"], "--aovs"),
    (["--frames", "3", "--out", "x_%d.png", "--aovs", "a_%d.npy"], "multi-layer OpenEXR"),
    (["--frames", "3", "--out", "x.gif", "--fps", "0"], "--fps"),
    (["--frames", "2", "--out", "x_%d.png", "--camera-path", "nope.json"], "not found"),
    (["--frames", "2", "--out", "no/dir/x_%d.png"], "does not exist"),
    (["--frames", "2", "--out", "x.gif", "--auto-exposure", "sequence"], "--auto-exposure sequence: one of frame, hold, adapt"),
    (["--frames", "2", "--out", "x.gif", "--auto-exposure", "adapt", "--adaptation", "0"], "--adaptation 0:"),
    (["--frames", "2", "--out", "x.gif", "--auto-exposure", "adapt", "--adaptation", "nan"], "--adaptation nan:"),
    (["--frames", "2", "--out", "x.gif", "--adaptation", "1"], "--adaptation 1: the time constant of --auto-exposure adapt"),
    (["--frames", "2", "--out", "x.gif", "--auto-exposure", "hold", "--exposure", "1"], "--exposure 1 fixes it"),
    (["--out", "x.png", "--auto-exposure", "hold"], "--auto-exposure: the exposure over the frames of a sequence"),
])
def test_bad_sequence_options(tmp_path, capsys, monkeypatch, args, needle):
    monkeypatch.chdir(tmp_path)
    assert main(["capture", "cornell", *args, *SIZE]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err
    assert list(tmp_path.iterdir()) == []


def _fail_at_third_frame(ctx, monkeypatch, exc: BaseException) -> dict:
    """Captures render in the session's context and raise `exc` at the third frame rendered;
    returns the count of frames rendered (set "n" to 0 to count again)."""
    import app.capture as capture_mod

    monkeypatch.setattr(capture_mod, "create_context", lambda: ctx)
    monkeypatch.setattr(ctx, "release", lambda: None)  # the session's context stays
    calls = {"n": 0}
    real = Frame.render

    def render(self, *a, **kw):
        calls["n"] += 1
        if calls["n"] == 3:
            raise exc
        return real(self, *a, **kw)

    monkeypatch.setattr(Frame, "render", render)
    return calls


def test_failure_part_way_removes_the_frames(tmp_path, ctx, monkeypatch):
    """The third frame fails: the two already written (PNG and HDR) are removed, and a video's
    temporary file too."""
    import app.capture as capture_mod

    calls = _fail_at_third_frame(ctx, monkeypatch, RuntimeError("the third frame fails"))
    s = Settings(width=64, height=48)
    with pytest.raises(RuntimeError):
        capture_mod.capture_sequence("cornell", s, str(tmp_path / "f_%d.png"), 4, hdr=str(tmp_path / "f_%d.npy"),
                                     progress=False)
    assert list(tmp_path.iterdir()) == []
    calls["n"] = 0
    with pytest.raises(RuntimeError):
        capture_mod.capture_sequence("cornell", s, str(tmp_path / "v.gif"), 4, progress=False)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("out", ["v.mp4", "v.gif", "f_%d.png"])
def test_ctrl_c_part_way_exits_130_and_leaves_nothing(tmp_path, ctx, monkeypatch, capsys, out):
    """Ctrl-C at the third frame: exit 130, nothing printed, none of the frames, the video's
    temporary file or the HDR/AOV frames left. (Into an MP4, closing the stopped ffmpeg's pipe
    raised BrokenPipeError over the KeyboardInterrupt: a traceback.)"""
    if out.endswith(".mp4"):
        pytest.importorskip("imageio_ffmpeg")
    _fail_at_third_frame(ctx, monkeypatch, KeyboardInterrupt())
    rc = main(["capture", "cornell", "--frames", "4", "--out", str(tmp_path / out), "--hdr", str(tmp_path / "h_%d.exr"),
               "--aovs", str(tmp_path / "a_%d.exr"), "--width", "32", "--height", "24"])
    assert (rc, capsys.readouterr().err) == (130, "")
    assert list(tmp_path.iterdir()) == []


def test_sequence_frames_average_samples(tmp_path, ctx, monkeypatch):
    """--frames N --samples S: each frame is the mean of S samples at its camera."""
    import app.capture as capture_mod
    from app.capture import render_samples

    monkeypatch.setattr(capture_mod, "create_context", lambda: ctx)
    monkeypatch.setattr(ctx, "release", lambda: None)  # the session's context stays
    s = Settings(width=64, height=48)
    capture_mod.capture_sequence("cornell", s, str(tmp_path / "f_%d.png"), 2, fps=2.0, hdr=str(tmp_path / "f_%d.npy"),
                                 progress=False, samples=3)
    scene = load_scene("cornell")
    f = Frame(ctx, scene, s)
    try:
        want = render_samples(f, 3, camera_at(scene, 0.5), 0.5)
    finally:
        f.release()
    assert np.allclose(np.load(tmp_path / "f_1.npy"), want, rtol=1e-5, atol=1e-7)


def test_mp4_without_imageio_ffmpeg_says_what_to_install(tmp_path, monkeypatch):
    from app.capture import check_sequence_outputs
    from app.errors import UserError

    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import fails as if not installed
    with pytest.raises(UserError, match=r"radiance\[video\]"):
        check_sequence_outputs(str(tmp_path / "a.mp4"), None, 3)
    assert check_sequence_outputs(str(tmp_path / "a.gif"), None, 3) == "video"  # a GIF needs nothing more


def test_mp4_that_ffmpeg_cannot_finish_is_an_error(tmp_path, capsys, ctx, monkeypatch):
    """On a full disk ffmpeg fails writing the MP4's trailer: capture printed ffmpeg's two lines,
    exited 0 and left a truncated .mp4 (a 48 KiB tmpfs, 30 frames at 320x240). Now one line with
    ffmpeg's reason, exit 2, no file. (An ffmpeg stand-in that fails as that one did.)"""
    import app.capture as capture_mod
    import imageio_ffmpeg

    fake = tmp_path / "ffmpeg"
    fake.write_text("#!/bin/sh\ncat > /dev/null\n"
                    "echo '[out#0/mp4 @ 0x55d0] Error writing trailer: No space left on device' >&2\nexit 1\n")
    fake.chmod(0o755)
    monkeypatch.setattr(imageio_ffmpeg, "get_ffmpeg_exe", lambda: str(fake))
    monkeypatch.setattr(capture_mod, "create_context", lambda: ctx)
    monkeypatch.setattr(ctx, "release", lambda: None)
    out = tmp_path / "v" / "a.mp4"
    out.parent.mkdir()
    assert main(["capture", "cornell", "--frames", "2", "--out", str(out), *SIZE]) == 2
    err = [e for e in capsys.readouterr().err.strip().splitlines() if not e.startswith("capture cornell")]
    assert len(err) == 1 and f"--out {out}: cannot write (ffmpeg: Error writing trailer: No space left on device)" in err[0], err
    assert list(out.parent.iterdir()) == []


@pytest.mark.parametrize("args, flag", [
    (["--out", "f_%c.png"], "--out"),  # chr(0) in the name: a traceback (embedded null byte)
    (["--out", "f_%s.png"], "--out"),
    (["--out", "f_%x.png"], "--out"),  # f_a.png after f_9.png
    (["--out", "f_%5.2f.png"], "--out"),  # 'f_ 0.00.png'
    (["--out", "f_%4d.png"], "--out"),  # spaces (ffmpeg reads %4d as %04d)
    (["--out", "f_%d_%d.png"], "--out"),
    (["--out", "f_%%d.png"], "--out"),  # a '%' and no number
    (["--out", "f_%d.png", "--hdr", "h_%c.exr"], "--hdr"),
    (["--out", "f_%d.png", "--aovs", "a_%e.exr"], "--aovs"),
    (["--out", "1%.png", "--frames", "1"], "--out"),  # with --frames, a '%' in the name is a pattern's
])
def test_frame_number_patterns_have_one_decimal_number(tmp_path, capsys, monkeypatch, args, flag):
    """A pattern's file name has one %d or %0Nd ('%%' for a '%'); anything else is refused before
    rendering in one line naming the flag, nothing written: %c ended in a traceback, and %s, %x,
    %f, %e and %4d wrote frames named 'f_ 0.00.png', 'f_0.000000e+00.png' or in hex."""
    monkeypatch.chdir(tmp_path)
    argv = ["capture", "cornell", *args, *SIZE]
    if "--frames" not in args:
        argv += ["--frames", "2"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{flag} " in err[0] and "not a frame-number pattern" in err[0] and "%0Nd" in err[0], err
    assert list(tmp_path.iterdir()) == []


def test_a_literal_percent_sign_in_a_pattern(tmp_path, ctx, monkeypatch):
    """'%%' is a '%' in the file name beside the frame number (as in printf and ffmpeg)."""
    import app.capture as capture_mod

    monkeypatch.setattr(capture_mod, "create_context", lambda: ctx)
    monkeypatch.setattr(ctx, "release", lambda: None)  # the session's context stays
    assert main(["capture", "cornell", "--frames", "2", "--out", str(tmp_path / "f_%03d_100%%.png"), *SIZE]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f_000_100%.png", "f_001_100%.png"]


@pytest.mark.parametrize("flag, pattern, first", [("--hdr", "h_%04d.exr", "h_0000.exr"), ("--aovs", "a_%d.exr", "a_0.exr")])
def test_one_frame_into_a_pattern_of_hdr_or_aovs_alone(tmp_path, ctx, monkeypatch, flag, pattern, first):
    """--frames 1 with a plain --out and a pattern in --hdr or --aovs is a sequence of one, as a
    pattern in --out makes it: it was refused with '--hdr h_%04d.exr: a frame-number pattern is
    for a sequence (give --frames N)', --frames given."""
    import app.capture as capture_mod

    monkeypatch.setattr(capture_mod, "create_context", lambda: ctx)
    monkeypatch.setattr(ctx, "release", lambda: None)  # the session's context stays
    assert main(["capture", "cornell", "--frames", "1", "--out", str(tmp_path / "f.png"),
                 flag, str(tmp_path / pattern), *SIZE]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([first, "f.png"])


def test_a_percent_sign_in_a_directory_is_not_the_frame_number(tmp_path):
    """`--out 'runs/100%/f_%03d.png' --frames 2` was refused: 'not a frame-number pattern ...
    (unsupported format character '/' (0x2f) at index 4)', the whole path being %-formatted. The
    number goes into the file name; a directory's '%' stays as it is."""
    from app.capture import check_sequence_outputs, frame_path

    d = tmp_path / "100%"
    d.mkdir()
    assert frame_path(str(d / "f_%03d.png"), 7) == str(d / "f_007.png")
    assert check_sequence_outputs(str(d / "f_%03d.png"), str(d / "h_%d.npy"), 2) == "files"
    assert frame_path(str(d / "one.png"), 3) == str(d / "one.png")


def test_a_sequence_of_one_frame_says_one_frame(tmp_path, capsys):
    """--sun-spin alone is a sequence of one frame (what moves in time): its line says '1 frame'."""
    out = tmp_path / "o.png"
    assert main(["capture", "cornell", "--sun-spin", "10", "--out", str(out), "--width", "32", "--height", "24"]) == 0
    assert capsys.readouterr().out.startswith(f"{out}: 1 frame at 30 FPS, 32x24")


def test_sun_spin_on_a_scene_without_a_sun_is_refused(tmp_path, capsys, monkeypatch):
    """spotlights has no sun: --sun-spin would turn nothing (it was taken in silence, as it was
    by bench, which refuses it too); one line, exit 2, no frame written. Its file says so: the
    refusal comes before the meshes load (it came after), and before a GL context."""
    from app import capture as capture_mod

    monkeypatch.setattr(capture_mod, "load_scene", lambda *a: pytest.fail("loaded the scene before refusing"))
    monkeypatch.setattr(capture_mod, "create_context", lambda: pytest.fail("made a GL context before refusing"))
    out = tmp_path / "f_%02d.png"
    assert main(["capture", "spotlights", "--frames", "2", "--sun-spin", "30", "--out", str(out), *SIZE]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["radiance: error: --sun-spin 30: spotlights has no sun to turn; capture it without --sun-spin"]
    assert list(tmp_path.iterdir()) == []


def test_sun_spin_on_a_mesh_file_without_a_sun_is_refused_once_loaded(tmp_path, capsys):
    """A bare mesh file's lights are known once it is read (an emissive one has no default sun):
    refused then, before a GL context, in the same words."""
    import trimesh

    box = trimesh.creation.box((1.0, 1.0, 1.0))
    box.visual = trimesh.visual.TextureVisuals(material=trimesh.visual.material.PBRMaterial(emissiveFactor=[1, 1, 1]))
    box.export(tmp_path / "glow.glb")
    assert load_scene(tmp_path / "glow.glb").sun is None
    out = tmp_path / "f_%02d.png"
    assert main(["capture", str(tmp_path / "glow.glb"), "--frames", "2", "--sun-spin", "30", "--out", str(out),
                 *SIZE]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["radiance: error: --sun-spin 30: glow has no sun to turn; capture it without --sun-spin"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["glow.glb"]


@pytest.mark.parametrize("frame", [0, 1])
def test_a_frame_that_is_the_file_stdout_is_redirected_to_gets_the_lines_on_stderr(tmp_path, frame):
    """`capture --frames 2 --out f_%04d.png > f_0001.png`: a frame's file is stdout's (as with
    `--out x.png > x.png`, outputs.names_stdout), so the summary line goes to stderr; it was
    printed into the file the frame's rename then replaced, lost, since the pattern's name was
    looked at, not the files it expands to."""
    target = tmp_path / f"f_{frame:04d}.png"
    with open(target, "wb") as f:
        r = subprocess.run([sys.executable, "-m", "app", "capture", "cornell", "--frames", "2", *SIZE,
                            "--out", str(tmp_path / "f_%04d.png")], stdout=f, stderr=subprocess.PIPE,
                           cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "2 frames at 30 FPS" in r.stderr.decode(), r.stderr
    with Image.open(target) as im:
        assert im.size == (64, 48)


def test_existing_frames_are_the_patterns_frames_in_its_directory(tmp_path):
    """The files of the frames 0..frames-1 of a pattern that are there (a link too); not a name of
    another padding, a frame past the last, another pattern's file; a plain name is itself."""
    from app.capture import existing_frames

    d = tmp_path / "d"
    d.mkdir()
    for n in ("f_00.png", "f_02.png", "f_3.png", "f_03.png", "f_100.png", "g_01.png", "f_01.png.tmp"):
        (d / n).write_bytes(b"")
    (d / "f_01.png").symlink_to(d / "nowhere.png")
    assert existing_frames(str(d / "f_%02d.png"), 3) == [str(d / n) for n in ("f_00.png", "f_01.png", "f_02.png")]
    assert existing_frames(str(d / "f_%02d.png"), 101) == [str(d / n) for n in ("f_00.png", "f_01.png", "f_02.png",
                                                                                   "f_03.png", "f_100.png")]
    assert existing_frames(str(d / "f_%d.png"), 4) == [str(d / "f_3.png")]
    assert existing_frames(str(tmp_path / "none" / "f_%02d.png"), 3) == []
    assert existing_frames("out.mp4", 3) == ["out.mp4"] and existing_frames("f_%s.png", 3) == ["f_%s.png"]


def test_a_long_sequence_is_refused_without_looking_at_each_frames_name(tmp_path, capsys, monkeypatch):
    """`--frames 100000000 --fps 1000`: refused at once, the --fps as typed (not 1000.0); the check
    of whether a frame's file is stdout's named each of the 10^8 frames first (tens of microseconds each: minutes before the
    line), now it looks at the files of the pattern that are there (f_0003.png here) alone."""
    from app import outputs

    looked, real = [], outputs.names_stdout

    def names_stdout(p):
        looked.append(str(p))
        assert len(looked) < 100, "each frame's name looked at"
        return real(p)

    monkeypatch.setattr(outputs, "names_stdout", names_stdout)
    (tmp_path / "f_0003.png").write_bytes(b"")
    assert main(["capture", "cornell", "--frames", "100000000", "--fps", "1000",
                 "--out", str(tmp_path / "f_%04d.png"), *SIZE]) == 2
    assert capsys.readouterr().err.startswith("radiance: error: --frames 100000000 / --fps 1000: need")
    assert looked == [str(tmp_path / "f_0003.png")]


@pytest.mark.parametrize("mode, tau, needle", [
    ("frame", 2.0, "--adaptation 2: the time constant of --auto-exposure adapt (give that too)"),
    ("hold", 0.5, "--adaptation 0.5: the time constant of --auto-exposure adapt (give that too)"),
    ("adapt", -1.0, "--adaptation -1: the time constant in seconds, > 0 and finite"),
])
def test_capture_sequence_refuses_an_adaptation_as_the_cli_does(tmp_path, capsys, mode, tau, needle):
    """--adaptation without `adapt` was refused by the CLI alone: capture_sequence, called from
    Python, took adaptation_s=2 with auto_exposure="frame" and left it unused without a word.
    Both refuse it now with one line, before anything is rendered or written."""
    from app.capture import capture_sequence

    out = str(tmp_path / "x_%d.png")
    with pytest.raises(UserError) as e:
        capture_sequence("cornell", Settings(width=64, height=48), out, 2, auto_exposure=mode, adaptation_s=tau)
    assert str(e.value) == needle
    assert main(["capture", "cornell", "--frames", "2", "--out", out, "--auto-exposure", mode,
                 "--adaptation", f"{tau:g}", *SIZE]) == 2
    assert capsys.readouterr().err == f"radiance: error: {needle}\n"
    assert list(tmp_path.iterdir()) == []


def _shared_by_naming_every_frame(p, q, frames):
    """_first_shared_frame's answer found by naming every frame of both patterns."""
    from app.capture import frame_path

    first = {frame_path(p, k): k for k in range(frames)}
    return next(((first[n], j) for j in range(frames) if (n := frame_path(q, j)) in first), None)


@pytest.mark.parametrize("p, q", [
    ("f_%04d.exr", "f_%d.exr"), ("f_%d.exr", "f_%04d.exr"), ("h_%d.exr", "h_%02d.exr"), ("f_%02d.exr", "f_%03d.exr"),
    ("f_%d.exr", "f_1%d.exr"), ("f_1%d.exr", "f_%d.exr"), ("f_%d0.exr", "f_%d.exr"), ("f%d_0.exr", "f1%d_0.exr"),
    ("f_%d.exr", "f_%d%%.exr"), ("%d1.exr", "1%d.exr"), ("f_%03d.exr", "f_0%02d.exr"), ("%%%d.exr", "%%1%d.exr"),
    ("f_%02d.exr", "f_1%d.exr"), ("a_%d.exr", "b_%d.exr"), ("f_%d.exr", "f_-%d.exr"), ("f_%010d.exr", "f_%d.exr"),
])
@pytest.mark.parametrize("frames", [1, 2, 11, 100, 101, 1000, 1001, 1234])
def test_two_patterns_share_a_frame_file_by_arithmetic_as_by_naming_every_frame(p, q, frames):
    """Which frame of one pattern is first named as a frame of another (f_%04d.exr and f_%d.exr
    meet at frame 1000), worked out from the names' lengths, is what naming every frame finds."""
    from app.capture import _first_shared_frame, _parts

    assert _first_shared_frame(_parts(p), _parts(q), frames) == _shared_by_naming_every_frame(p, q, frames)


def test_a_long_sequences_outputs_are_checked_by_the_files_there(tmp_path, monkeypatch):
    """check_sequence_outputs checked every frame's file (~0.1 ms each: 38 s for 200 000 frames
    of two patterns, before the first frame): now the first and last frames' and those of the
    files there (counted: outputs.check_file), with every refusal it made: a frame's file that
    is a directory or read-only, a link from a frame to another output's frame or to the
    scene's file, two patterns that name one file (f_%04d.exr and f_%d.exr at frame 1000)."""
    import os
    import re

    from app import outputs
    from app.capture import check_sequence_outputs
    from app.errors import UserError

    checked, real = [], outputs.check_file
    monkeypatch.setattr(outputs, "check_file", lambda p, *a, **k: checked.append(str(p)) or real(p, *a, **k))
    d, n = tmp_path, 200_000
    out, hdr = str(d / "f_%06d.png"), str(d / "h_%06d.exr")

    def refused(needle, *more, **kw):
        checked.clear()
        with pytest.raises(UserError, match=needle):
            check_sequence_outputs(out, hdr, n, *more, **kw)
        assert len(checked) <= 8, checked

    (d / "f_000007.png").write_bytes(b"an earlier run's")
    assert check_sequence_outputs(out, hdr, n, str(d / "a_%d.exr")) == "files"
    assert len(checked) <= 8, checked  # (2 a pattern, 1 a file there)
    (d / "h_150000.exr").mkdir()
    refused(re.escape(f"--hdr {d / 'h_150000.exr'}: is a directory"))
    (d / "h_150000.exr").rmdir()
    (d / "h_150000.exr").write_bytes(b"")
    (d / "h_150000.exr").chmod(0o444)
    refused(re.escape(f"--hdr {d / 'h_150000.exr'}: the file is read-only"))
    (d / "h_150000.exr").unlink()
    os.symlink(d / "a_12.exr", d / "h_000003.exr")  # (a_12.exr not there yet: --aovs' frame 12)
    refused(re.escape(f"--aovs {d / 'a_12.exr'}: the same file as --hdr {d / 'h_000003.exr'}"), str(d / "a_%d.exr"))
    (d / "h_000003.exr").unlink()
    scene = d / "scene.toml"
    scene.write_text("")
    os.symlink(scene, d / "h_199999.exr")
    refused(re.escape(f"--hdr {d / 'h_199999.exr'}: the same file as the scene's file"),
            inputs=[(scene, "the scene's file")])
    (d / "h_199999.exr").unlink()
    hdr = str(d / "f_%04d.exr")
    refused(re.escape(f"--aovs {d / 'f_1000.exr'}: the same file as --hdr {d / 'f_1000.exr'}"), str(d / "f_%d.exr"))
    assert check_sequence_outputs(out, hdr, 1000, str(d / "f_%d.exr")) == "files"  # (frames 0..999: none shared)


@pytest.mark.parametrize("fps, out, needle", [
    ("240.0000001", "f_%02d.png", "--frames 3 / --fps 240.0000001: need at least 1 frame and 0.1..240"),
    ("0.0999999", "f_%02d.png", "--frames 3 / --fps 0.0999999: need"),
    ("1000", "f_%02d.png", "--frames 3 / --fps 1000: need"),
    ("50.0000001", "a.gif", "--fps 50.0000001: a GIF's frame delays"),
])
def test_an_fps_out_of_range_is_echoed_in_the_digits_that_tell_it_from_the_limit(tmp_path, capsys, fps, out, needle):
    """--fps just over a limit was echoed in 6 significant digits ({:g}): `--fps 240` refused as
    over 240; now whole numbers without '.0' and others in the digits that read back as it."""
    assert main(["capture", "cornell", "--frames", "3", "--fps", fps, "--out", str(tmp_path / out), *SIZE]) == 2
    assert capsys.readouterr().err.startswith(f"radiance: error: {needle}")
    assert list(tmp_path.iterdir()) == []
