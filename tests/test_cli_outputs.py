"""Output paths and numeric flags: bad ones are refused up front (before rendering) in one line
with exit status 2; a write that fails is one line naming the path and the OS reason; the
outputs of one run land together or not at all (nothing half-written left behind)."""

from __future__ import annotations

import errno
import importlib.util
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from app import ROOT, images
from app import settings as S
from app.cli import main
from app.errors import UserError
from app.settings import Settings

SIZE = ["--width", "64", "--height", "48"]


def refused(capsys, argv, *needles) -> str:
    """main(argv) exits 2 with one stderr line that holds every needle (besides warnings and a
    sequence's progress bar, which a terminal overwrites and clears); returns the line."""
    rc = main(argv)
    err = [e for e in capsys.readouterr().err.strip().splitlines()
           if e.strip() and not e.startswith(("warning:", "capture cornell:"))]
    assert rc == 2 and len(err) == 1, (rc, err)
    for n in needles:
        assert n in err[0], err[0]
    return err[0]


@pytest.fixture
def session_ctx(ctx, monkeypatch):
    """The commands render in the session's EGL context (no new one per test)."""
    import app.capture
    import app.context

    for mod in (app.capture, app.context):
        monkeypatch.setattr(mod, "create_context", lambda: ctx)
    monkeypatch.setattr(ctx, "release", lambda: None)
    return ctx


def _capture(*args):
    return ["capture", "cornell", *args, *SIZE]


# -- 1: paths that cannot be written, refused before rendering --------------------------------

@pytest.mark.parametrize("args, needles", [
    (["--out", "D.png"], ["--out", "is a directory"]),
    (["--out", "/proc/o.png"], ["--out /proc/o.png", "cannot write in /proc"]),
    (["--out", "no/such/o.png"], ["does not exist"]),
    (["--out", "FILE/o.png"], ["FILE is not a directory"]),
    (["--out", "o.png", "--hdr", "D.npy"], ["--hdr", "is a directory"]),
    (["--out", "o.png", "--false-colour", "D.png"], ["--false-colour", "is a directory"]),
    (["--out", "o.png", "--aovs", "D.exr"], ["--aovs", "is a directory"]),
    (["--out", "o.png", "--buffers", "FILE"], ["--buffers", "is a file, not a directory"]),
    (["--out", "o.png", "--buffers", "/proc/x"], ["--buffers /proc/x", "cannot write in /proc"]),
    (["--out", "f_%d.png", "--frames", "2", "--hdr", "h_%d.npy"], ["--hdr h_1.npy", "is a directory"]),
])
def test_capture_refuses_unwritable_outputs_up_front(tmp_path, capsys, monkeypatch, args, needles):
    monkeypatch.chdir(tmp_path)
    for d in ("D.png", "D.npy", "D.exr", "h_1.npy"):
        (tmp_path / d).mkdir()
    (tmp_path / "FILE").write_text("x")
    before = sorted(p.name for p in tmp_path.iterdir())
    t0 = time.perf_counter()
    refused(capsys, _capture(*args), *needles)
    assert time.perf_counter() - t0 < 5.0  # before loading and rendering
    assert sorted(p.name for p in tmp_path.iterdir()) == before


@pytest.mark.parametrize("argv, needles", [
    (["info", "cornell", "--json", "D"], ["--json D", "is a directory"]),
    (["compare", "a.npy", "a.npy", "--out", "D.png"], ["--out D.png", "is a directory"]),
    (["compare", "a.npy", "a.npy", "--json", "D"], ["--json D", "is a directory"]),
    (["compare", "a.npy", "a.npy", "--json", "/proc/m.json"], ["cannot write in /proc"]),
    (["reference", "cornell", "--out", "r.npy", "--png", "D.png"], ["--png D.png", "is a directory"]),
    (["reference", "cornell", "--out", "D.npy"], ["--out D.npy", "is a directory"]),
    (["view", "--screenshot", "D.png"], ["--screenshot D.png", "is a directory"]),
    (["bench", "cornell", "--json", "D", "--no-progress"], ["--json D", "is a directory"]),
    (["bench", "cornell", "--markdown", "/proc/b.md", "--no-progress"], ["cannot write in /proc"]),
])
def test_other_commands_refuse_unwritable_outputs(tmp_path, capsys, monkeypatch, argv, needles):
    monkeypatch.chdir(tmp_path)
    for d in ("D", "D.png", "D.npy"):
        (tmp_path / d).mkdir()
    np.save(tmp_path / "a.npy", np.ones((4, 4, 3), np.float32))
    before = sorted(p.name for p in tmp_path.iterdir())
    refused(capsys, argv, *needles)
    assert sorted(p.name for p in tmp_path.iterdir()) == before


@pytest.mark.parametrize("argv, out", [
    (["info", "cornell", "--json", "stdout"], "stdout"),
    (["compare", "a.npy", "a.npy", "--json", "pipe"], "pipe"),
    (["capture", "cornell", "--out", "o.png", "--hdr", "pipe.npy", *SIZE], "pipe.npy"),
])
def test_an_output_into_a_pipe_is_written_into_it(tmp_path, capsys, monkeypatch, session_ctx, argv, out):
    """An output that is a FIFO, or a link to one (as /dev/stdout is to its pipe), gets the bytes
    a file would, the node and the link left as they were: `info --json /dev/stdout` (or
    /dev/null) renamed a temporary file onto the path, as root replacing the device itself with
    a regular file."""
    monkeypatch.chdir(tmp_path)
    for f in ("pipe", "pipe.npy"):
        os.mkfifo(f)
    os.symlink("pipe", "stdout")
    np.save(tmp_path / "a.npy", np.ones((4, 4, 3), np.float32))
    reader = os.open(os.path.realpath(out), os.O_RDONLY | os.O_NONBLOCK)  # (the writer's open needs one)
    try:
        assert main(argv) == 0
        got = os.read(reader, 1 << 16)
    finally:
        os.close(reader)
    assert main([*argv[:argv.index(out)], "file" + Path(out).suffix, *argv[argv.index(out) + 1:]]) == 0
    assert got == Path("file" + Path(out).suffix).read_bytes() and got
    assert Path("pipe").is_fifo() and Path("pipe.npy").is_fifo() and Path("stdout").is_symlink()
    assert not [p for p in os.listdir(".") if p.startswith(".")]


@pytest.mark.parametrize("to_file", [True, False])
@pytest.mark.parametrize("command", [["info", "cornell", "--json"], ["compare", "a.npy", "a.npy", "--json"]])
def test_an_output_into_stdout_is_all_that_stdout_holds(tmp_path, to_file, command):
    """`info cornell --json /dev/stdout | jq .` (a link to /proc/self/fd/1, as /dev/stdout is):
    the link was once replaced by a regular file (as root /dev/stdout itself); then stdout got
    the lines the command prints, then the JSON, which no JSON reader takes. Now the lines go to
    stderr and stdout (a pipe, or the file it is redirected to) holds the JSON alone, the link
    left as it was."""
    os.symlink("/proc/self/fd/1", tmp_path / "so")
    np.save(tmp_path / "a.npy", np.ones((4, 4, 3), np.float32))
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    argv = [sys.executable, "-m", "app", *command, str(tmp_path / "so")]
    argv = [str(tmp_path / a) if a == "a.npy" else a for a in argv]
    if to_file:
        with open(tmp_path / "f.txt", "wb") as f:
            r = subprocess.run(argv, stdout=f, stderr=subprocess.PIPE, cwd=ROOT, env=env, timeout=120)
        out = (tmp_path / "f.txt").read_text()
    else:
        r = subprocess.run(argv, capture_output=True, cwd=ROOT, env=env, timeout=120)
        out = r.stdout.decode()
    assert r.returncode == 0, r.stderr
    d = json.loads(out)
    if command[0] == "info":
        assert d["name"] == "cornell" and r.stderr.decode().startswith("scene cornell (")
    else:
        assert d["flip"] == 0.0 and "mean FLIP" in r.stderr.decode()
    assert (tmp_path / "so").is_symlink() and os.readlink(tmp_path / "so") == "/proc/self/fd/1"


def test_an_output_that_is_the_file_stdout_is_redirected_to_holds_the_file_alone(tmp_path):
    """`radiance info cornell --json r.json > r.json` (the shell's file, named again): the output
    is taken for stdout itself (the same device and inode, outputs.names_stdout), so the lines
    the command prints go to stderr and r.json holds the JSON alone, as with --json /dev/stdout."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    out = tmp_path / "r.json"
    with open(out, "wb") as f:
        r = subprocess.run([sys.executable, "-m", "app", "info", "cornell", "--json", str(out)], stdout=f,
                           stderr=subprocess.PIPE, cwd=ROOT, env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    assert json.loads(out.read_text())["name"] == "cornell"
    assert r.stderr.decode().startswith("scene cornell (")


@pytest.mark.parametrize("output", ["/dev/null", "LINK"])
def test_stdout_into_dev_null_keeps_the_lines_there(tmp_path, output):
    """`info cornell --json /dev/null > /dev/null` (or --json /dev/stdout, stdout /dev/null): the
    output was taken for stdout itself (the same device), and the lines the command prints went
    to stderr, where a quiet run had nothing. Nothing reads /dev/null: they go there, as before."""
    os.symlink("/proc/self/fd/1", tmp_path / "so")
    argv = [sys.executable, "-m", "app", "info", "cornell", "--json", str(tmp_path / "so") if output == "LINK" else output]
    r = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=ROOT, timeout=120)
    assert r.returncode == 0 and r.stderr == b"", r.stderr


def test_a_command_with_stdout_closed_writes_its_outputs_and_exits_0(tmp_path):
    """`radiance info cornell --json i.json >&-`: with stdout closed Python's sys.stdout is None,
    and the flush after the command was an AttributeError traceback, exit 1, the JSON written.
    The lines have nowhere to go; the command ends as it would with them read."""
    out = tmp_path / "i.json"
    r = subprocess.run(["sh", "-c", 'exec "$@" >&-', "sh", sys.executable, "-m", "app", "info", "cornell",
                        "--json", str(out)], stderr=subprocess.PIPE, cwd=ROOT, timeout=120)
    assert r.returncode == 0 and r.stderr == b"", r.stderr
    assert json.loads(out.read_text())["name"] == "cornell"


@pytest.mark.parametrize("path", ["/dev/fd/1000", "/proc/self/fd/1000"])
def test_an_output_into_a_descriptor_that_is_not_open_says_so(path, capsys):
    """`--json /dev/fd/N` of a descriptor not open said "cannot write in /dev/fd (No such file or
    directory)": a temporary file tried in /proc's directory of descriptors. It names the
    descriptor, not open."""
    refused(capsys, ["info", "cornell", "--json", path], f"--json {path}: names file descriptor 1000, which is not open")


@pytest.mark.parametrize("argv", [["info", "cornell", "--json", "-"], ["bench", "cornell", "--json", "-"],
                                  ["compare", "a.npy", "b.npy", "--json", "-"]])
def test_a_dash_for_stdout_is_refused_not_written_as_a_file(tmp_path, capsys, monkeypatch, argv):
    """`radiance info cornell --json - | jq .` wrote a file named '-' and gave jq nothing."""
    monkeypatch.chdir(tmp_path)
    refused(capsys, argv, "--json -: '-' would be a file of that name, not stdout: give /dev/stdout (or ./- for the "
                          "file)")
    assert not (tmp_path / "-").exists()
    assert main(["info", "cornell", "--json", "./-"]) == 0
    assert json.loads((tmp_path / "-").read_text())["name"] == "cornell"


@pytest.mark.parametrize("argv, said", [
    (["compare", "a.npy", "b.npy", "--out", "-"], "--out -: '-' would be a file of that name, not stdout: give a .png "
                                                  "file (or ./- for the file)"),
    (["capture", "cornell", "--out", "x.png", "--buffers", "-"], "--buffers -: '-' would be a directory of that name, "
                                                                "not stdout: give a directory (or ./- for that one)")])
def test_a_dash_where_stdout_cannot_be_the_output_is_refused(tmp_path, capsys, monkeypatch, argv, said):
    """A '-' for a PNG (which /dev/stdout, without a suffix, is not) is not pointed to /dev/stdout,
    and a '-' for --buffers DIR was made a directory named '-' in silence."""
    monkeypatch.chdir(tmp_path)
    refused(capsys, argv, said)
    assert not (tmp_path / "-").exists() and not (tmp_path / "x.png").exists()


def test_an_output_into_stdout_closed_says_so(tmp_path):
    """`info cornell --json /dev/stdout >&-` said "cannot write in /proc/PID/fd (No such file or
    directory)"; it says that stdout is not open."""
    r = subprocess.run(["sh", "-c", 'exec "$@" >&-', "sh", sys.executable, "-m", "app", "info", "cornell",
                        "--json", "/dev/stdout"], stderr=subprocess.PIPE, cwd=ROOT, timeout=120)
    assert r.returncode == 2
    assert r.stderr.decode() == ("radiance: error: --json /dev/stdout: names file descriptor 1 (stdout), "
                                 "which is not open\n")


def test_the_lines_stay_on_stdout_beside_an_output_that_is_not_stdout(tmp_path, capfd):
    """Only an output that is stdout sends the printed lines to stderr: beside a file (or another
    stream) they stay on stdout."""
    from app.outputs import names_stdout

    assert main(["info", "cornell", "--json", str(tmp_path / "i.json")]) == 0
    got = capfd.readouterr()
    assert got.out.startswith("scene cornell (") and not got.err
    assert not names_stdout(tmp_path / "i.json") and not names_stdout(tmp_path / "missing.json")


def test_a_failing_write_into_a_pipe_leaves_no_file(tmp_path, monkeypatch):
    """The stream is written before the files are renamed: its failure (/dev/full) leaves none of
    them, and no temporary file."""
    from app.outputs import Outputs

    os.mkfifo(tmp_path / "p")
    real_open = open
    monkeypatch.setattr("builtins.open", lambda f, m="r", *a, **k: (_ for _ in ()).throw(
        OSError(errno.ENOSPC, "No space left on device")) if str(f) == str(tmp_path / "p") else real_open(f, m, *a, **k))
    with pytest.raises(UserError, match="--json .*p: cannot write \\(No space left on device\\)"), Outputs() as outs:
        outs.temp(tmp_path / "a.png").write_bytes(b"A")
        outs.temp(tmp_path / "p", "--json").write_bytes(b"B")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p"]


@pytest.mark.parametrize("argv, needles", [
    (_capture("--out", "o.png", "--false-colour", "./o.png"), ["--false-colour ./o.png", "the same file as --out o.png"]),
    (_capture("--out", "o.png", "--hdr", "a.exr", "--aovs", "a.exr"), ["--aovs a.exr", "the same file as --hdr a.exr"]),
    (_capture("--out", "f_%d.png", "--frames", "12", "--hdr", "h_%d.exr", "--aovs", "h_%02d.exr"),
     ["--aovs h_10.exr", "the same file as --hdr h_10.exr"]),
    (["compare", "a.npy", "a.npy", "--out", "m.png", "--json", "m.png"], ["--json m.png", "the same file as --out"]),
    (["compare", "a.png", "a.png", "--out", "a.png"], ["--out a.png", "the same file as image A"]),
])
def test_two_outputs_of_one_file_are_refused_up_front(tmp_path, capsys, monkeypatch, argv, needles):
    """Two outputs of a run that name one file (the second overwrote the first), or compare's
    error map over its own input, are refused before any work; nothing is written."""
    monkeypatch.chdir(tmp_path)
    np.save(tmp_path / "a.npy", np.ones((4, 4, 3), np.float32))
    images.write_png(tmp_path / "a.png", np.zeros((4, 4, 3), np.uint8))
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    t0 = time.perf_counter()
    refused(capsys, argv, *needles)
    assert time.perf_counter() - t0 < 5.0  # before loading and rendering
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


@pytest.mark.parametrize("argv, needles", [
    (["capture", "s.toml", "--out", "tex.png", *SIZE], ["--out tex.png", "the same file as the scene's file"]),
    (["capture", "s.toml", "--out", "o.png", "--hdr", "./env.npy", *SIZE], ["--hdr ./env.npy", "env.npy"]),
    (["capture", "s.toml", "--out", "o.gif", "--frames", "1", "--hdr", "env.npy", *SIZE], ["--hdr env.npy"]),
    (["capture", "quad.obj", "--out", "o.png", "--aovs", "quad.obj", *SIZE], ["--aovs"]),
    (["reference", "s.toml", "--out", "env.npy"], ["--out env.npy", "the scene's file"]),
    (["info", "s.toml", "--json", "s.toml"], ["--json s.toml", "the scene's file s.toml"]),
    (["info", "quad.obj", "--json", "quad.obj"], ["--json quad.obj"]),
    (["bench", "s.toml", "--json", "tex.png", "--no-progress"], ["--json tex.png", "the scene's file"]),
    (["bench", "s.toml", "--markdown", "s.toml", "--no-progress"], ["--markdown s.toml"]),
    (["view", "s.toml", "--screenshot", "tex.png"], ["--screenshot tex.png", "the scene's file"]),
])
def test_an_output_over_one_of_the_scenes_files_is_refused(tmp_path, capsys, monkeypatch, argv, needles):
    """An output that names a file the scene is read from (the scene .toml, a mesh, its texture,
    the sky map) is refused before any work: `radiance info s.toml --json s.toml` and
    `bench s.toml --json s.toml` used to write their JSON over the scene, `capture --out
    tex.png` its picture over the scene's texture."""
    monkeypatch.chdir(tmp_path)
    images.write_png(tmp_path / "tex.png", np.full((4, 4, 3), 200, np.uint8))
    np.save(tmp_path / "env.npy", np.ones((8, 16, 3), np.float32))
    (tmp_path / "quad.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    (tmp_path / "s.toml").write_text('name = "s"\n[[mesh]]\nprimitive = "plane"\nsize = [2.0, 2.0]\n'
                                     'texture = "tex.png"\n[sky]\nenvmap = "env.npy"\n')
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    t0 = time.perf_counter()
    refused(capsys, argv, *needles)
    assert time.perf_counter() - t0 < 5.0  # before loading and rendering
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


@pytest.fixture
def no_work(monkeypatch):
    """A capture that loads its scene or starts its GL context fails the test: what it refuses,
    it refuses before the work."""
    import app.capture

    def work(*a, **kw):
        raise AssertionError("the scene loaded or the GL context started before the refusal")

    for name in ("load_scene", "create_context"):
        monkeypatch.setattr(app.capture, name, work)


def test_an_output_over_a_buffer_file_is_refused(tmp_path, capsys, no_work):
    """--out DIR/radiance.png beside --buffers DIR, which writes its own radiance.png: refused in
    one line, nothing written, before the scene loads (it was found as the buffers were written,
    after the render)."""
    refused(capsys, _capture("--out", str(tmp_path / "radiance.png"), "--buffers", str(tmp_path)),
            "--out", "the same file as --buffers")
    assert list(tmp_path.iterdir()) == []


def test_a_buffer_file_over_one_of_the_scenes_files_is_refused(tmp_path, capsys, no_work, monkeypatch):
    """--buffers DIR beside a scene whose texture is DIR/radiance.png: the buffer of that name
    was written over the texture (exit 0); then refused after the render. Refused in one line
    before the scene loads, nothing written."""
    monkeypatch.chdir(tmp_path)
    images.write_png("radiance.png", np.full((4, 4, 3), 200, np.uint8))
    Path("s.toml").write_text('name = "s"\n[[mesh]]\nprimitive = "plane"\nsize = [2.0, 2.0]\n'
                              'texture = "radiance.png"\n')
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    refused(capsys, ["capture", "s.toml", "--out", "o.png", "--buffers", ".", *SIZE],
            "--buffers radiance.png", "the same file as the scene's file")
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def _long_dir(tmp_path) -> str:
    """A directory under tmp_path, relative, whose absolute path (what mkstemp opens) is 4060
    bytes: room for its buffers' names and for check_dir's probe file in it (4085, under Linux's
    4096), not for the longer buffers' temporary files (.gbuffer_emission.png.XXXXXXXX.png: 4096)."""
    n = 4060 - len(os.fsencode(tmp_path)) - 1
    parts = [("d" * 200)] * (n // 201)
    return "/".join(parts + ["e" * (n - 201 * len(parts))])


@pytest.mark.parametrize("args, needles", [
    (["--out", "o.png", "--false-colour", "b/edge_weight.png", "--buffers", "b"],
     ["--false-colour b/edge_weight.png", "the same file as --buffers b/edge_weight.png"]),
    (["--out", "o.png", "--buffers", "D"], ["--buffers D/radiance.png", "is a directory"]),
    (["--out", "o.png", "--buffers", "L"], ["--buffers L/vpls.png", "is a directory"]),
    (["--out", "o.png", "--hdr", "new.exr", "--buffers", "new.exr/sub"],
     ["--hdr new.exr", "a file where --buffers new.exr/sub needs a directory"]),
    (["--out", "o.png", "--buffers", "gone/sub"], ["--buffers gone/sub", "gone is a symbolic link to nowhere, which does not exist"]),
    (["--out", "o.png", "--buffers", "LONG"], ["--buffers", ".png: cannot write in", "File name too long"]),
])
def test_buffer_clashes_are_refused_before_the_work(tmp_path, capsys, monkeypatch, no_work, args, needles):
    """What --buffers DIR would fail on (one of its files over another output, or an existing
    directory in a buffer's place, here D/radiance.png and a link L/vpls.png to one; an output
    where DIR needs a directory; a DIR under a dangling link, which mkdir could not make: 'File
    exists'; a DIR whose path leaves no room for a buffer's temporary file
    beside it, where the check's own probe file fitted) was found only as the buffers were written, after the scene
    loaded and rendered: now before either, one line, exit 2, nothing written."""
    monkeypatch.chdir(tmp_path)
    long = _long_dir(tmp_path)
    os.makedirs(long)
    args = [long if a == "LONG" else a for a in args]
    (tmp_path / "D" / "radiance.png").mkdir(parents=True)
    (tmp_path / "L").mkdir()
    (tmp_path / "b").mkdir()
    os.symlink("nowhere", "gone")
    (tmp_path / "L" / "vpls.png").symlink_to(tmp_path / "D" / "radiance.png")
    def tree():  # (relative: LONG's absolute path is over the limit)
        return sorted(os.path.join(d, n) for d, dirs, files in os.walk(".") for n in dirs + files)

    before = tree()
    try:
        refused(capsys, _capture(*args), *needles)
        assert tree() == before
    finally:
        shutil.rmtree(long.split("/")[0])  # (by file descriptors, as pytest's clean-up does not)


def test_buffer_names_cover_what_the_passes_write(ctx, tmp_path):
    """BUFFER_NAMES, which the early clash check takes for --buffers DIR's files, holds every
    buffer a frame writes: glass, emitters and spots' shadow maps, block and pixel shading."""
    from app.capture import BUFFER_NAMES, buffer_images
    from app.frame import Frame
    from app.scene import load_scene

    scene = tmp_path / "s.toml"
    scene.write_text('name = "s"\n[camera]\nposition = [0, 1.5, 3]\ntarget = [0, 0, 0]\n'
                     '[[mesh]]\nprimitive = "plane"\nsize = [4, 4]\n'
                     '[[mesh]]\nprimitive = "box"\nsize = [0.5, 0.5, 0.5]\ntransmittance = [0.2, 0.5, 0.9]\n'
                     'translate = [0, 0.5, 0]\n[[mesh]]\nprimitive = "sphere"\nradius = 0.2\n'
                     'emission = [5, 5, 5]\ntranslate = [1, 0.3, 0]\n'
                     '[sun]\ndirection = [0.3, 1, 0.2]\nirradiance = [3, 3, 3]\n[sky]\nradiance = [0.1, 0.1, 0.1]\n'
                     '[[spot]]\nposition = [0, 2, 0]\ndirection = [0, -1, 0]\nintensity = [5, 5, 5]\nshadows = true\n')
    seen = set()
    for shading in ("block", "pixel"):
        frame = Frame(ctx, load_scene(str(scene)), Settings(width=64, height=48, shading=shading, area_lights=4,
                                                           shadow_size=256, rsm_size=32))
        try:
            frame.render()
            seen |= set(buffer_images(frame))
        finally:
            frame.release()
    assert seen <= set(BUFFER_NAMES), seen - set(BUFFER_NAMES)


def test_real_process_writing_into_a_directory_has_no_traceback(tmp_path):
    (tmp_path / "o.png").mkdir()
    r = subprocess.run([sys.executable, "-m", "app", "capture", "cornell", "--out", str(tmp_path / "o.png"), *SIZE],
                       capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "is a directory" in r.stderr


def test_real_process_failing_to_write_an_exr_has_no_traceback(tmp_path):
    """OpenEXR reports a write that fails (here: over the process's file size limit, EFBIG) as a
    RuntimeError; it is the OS error it is: one line, exit 2, nothing left."""
    import resource

    def small_files():  # (Python ignores SIGXFSZ: the write fails instead of killing the process)
        resource.setrlimit(resource.RLIMIT_FSIZE, (4096, resource.getrlimit(resource.RLIMIT_FSIZE)[1]))

    r = subprocess.run([sys.executable, "-m", "app", "capture", "cornell", "--out", str(tmp_path / "o.png"),
                        "--hdr", str(tmp_path / "o.exr"), *SIZE],
                       capture_output=True, text=True, timeout=120, cwd=ROOT, preexec_fn=small_files)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr[-2000:]
    lines = [e for e in r.stderr.strip().splitlines() if not e.startswith("warning:")]
    assert lines == [f"radiance: error: --hdr {tmp_path / 'o.exr'}: cannot write (File too large)"]
    assert list(tmp_path.iterdir()) == []


# -- 1 + 2: a write that fails: one line, and no output of the run stays -----------------------

def _fail_writes_to(monkeypatch, name: str, err=errno.ENOSPC):
    """images.write_png / write_radiance fail (an OSError) when they write the temporary file of `name`."""
    for fn in ("write_png", "write_radiance"):
        real = getattr(images, fn)

        def failing(path, *a, _real=real, **kw):
            if Path(path).name.startswith(f".{name}."):
                raise OSError(err, "No space left on device")
            return _real(path, *a, **kw)

        monkeypatch.setattr(images, fn, failing)


def test_failed_capture_leaves_no_output_and_keeps_earlier_files(tmp_path, capsys, session_ctx, monkeypatch):
    """Buffers, HDR, AOVs and false colour are written before --out; --out failing removes them all
    (and the --buffers directory the run made); a file of an earlier run is left as it was."""
    old = np.full((2, 2, 3), 7.0, np.float32)
    np.save(tmp_path / "o.npy", old)
    _fail_writes_to(monkeypatch, "o.png")
    refused(capsys, ["capture", "cornell", "--out", str(tmp_path / "o.png"), "--hdr", str(tmp_path / "o.npy"),
                     "--buffers", str(tmp_path / "bufs" / "sub"), "--aovs", str(tmp_path / "a.exr"),
                     "--false-colour", str(tmp_path / "fc.png"), *SIZE],
            f"--out {tmp_path / 'o.png'}: cannot write (No space left on device)")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o.npy"]
    assert np.array_equal(np.load(tmp_path / "o.npy"), old)


def test_successful_capture_writes_every_output(tmp_path, capsys, session_ctx):
    assert main(["capture", "cornell", "--out", str(tmp_path / "o.png"), "--hdr", str(tmp_path / "o.npy"),
                 "--buffers", str(tmp_path / "b"), *SIZE]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b", "o.npy", "o.png"]
    assert (tmp_path / "b" / "radiance.png").is_file() and not list(tmp_path.glob("b/.*"))


def test_sequence_failing_on_a_directory_made_part_way(tmp_path, capsys, session_ctx, monkeypatch):
    """A frame's target turns into a directory after the checks: one line naming it; the
    directory is not touched and no frame of the run stays (the ones renamed already removed)."""
    from app.frame import Frame

    real = Frame.render

    def render(self, *a, **kw):
        (tmp_path / "h_01.npy").mkdir(exist_ok=True)
        return real(self, *a, **kw)

    monkeypatch.setattr(Frame, "render", render)
    refused(capsys, ["capture", "cornell", "--out", str(tmp_path / "f_%02d.png"), "--frames", "2",
                     "--hdr", str(tmp_path / "h_%02d.npy"), *SIZE], "--hdr", "h_01.npy", "cannot write")
    assert [p.name for p in tmp_path.iterdir()] == ["h_01.npy"]
    assert list((tmp_path / "h_01.npy").iterdir()) == []


def test_sequence_write_error_removes_only_the_runs_files(tmp_path, capsys, session_ctx, monkeypatch):
    (tmp_path / "f_00.png").write_bytes(b"an earlier run's frame")
    _fail_writes_to(monkeypatch, "h_01.npy")
    refused(capsys, ["capture", "cornell", "--out", str(tmp_path / "f_%02d.png"), "--frames", "2",
                     "--hdr", str(tmp_path / "h_%02d.npy"), *SIZE], "--hdr", "h_01.npy", "No space left")
    assert [p.name for p in tmp_path.iterdir()] == ["f_00.png"]
    assert (tmp_path / "f_00.png").read_bytes() == b"an earlier run's frame"


def test_sequence_into_a_directory_made_read_only_part_way(tmp_path, capsys, session_ctx, monkeypatch):
    """The output directory turns read-only after the first frame (as for `chmod a-w` on it, which
    root's tests cannot feel: its two refusals, a new file and a removal, are made here): one
    line naming the frame's file and the reason, exit 2; the first frame's temporaries, which
    can no longer be removed, are named in a warning. A PermissionError of the clean-up ended
    the run in a traceback (exit 1), the real error only its context."""
    import tempfile

    from app import outputs
    from app.frame import Frame

    out = tmp_path / "out"
    out.mkdir()
    real_render, real_mkstemp, real_unlink = Frame.render, tempfile.mkstemp, Path.unlink
    state = {"frames": 0}

    def render(self, *a, **kw):
        state["frames"] += 1
        return real_render(self, *a, **kw)

    def read_only(p) -> bool:
        return state["frames"] >= 2 and Path(p).parent == out

    def mkstemp(*a, dir=None, **kw):
        if read_only(Path(dir) / "x"):
            raise PermissionError(errno.EACCES, "Permission denied")
        return real_mkstemp(*a, dir=dir, **kw)

    def unlink(self, *a, **kw):
        if read_only(self):
            raise PermissionError(errno.EACCES, "Permission denied", str(self))
        return real_unlink(self, *a, **kw)

    monkeypatch.setattr(Frame, "render", render)
    monkeypatch.setattr(outputs.tempfile, "mkstemp", mkstemp)
    monkeypatch.setattr(Path, "unlink", unlink)
    with pytest.warns(UserWarning, match=r"could not remove .*\.f_0\.png\..*\.h_0\.npy\."):
        refused(capsys, ["capture", "cornell", "--out", str(out / "f_%d.png"), "--frames", "3",
                         "--hdr", str(out / "h_%d.npy"), *SIZE], f"--out {out / 'f_1.png'}: cannot write (Permission denied)")
    assert all(p.name.startswith((".f_0.png.", ".h_0.npy.")) for p in out.iterdir())  # no frame's file


@pytest.mark.parametrize("links", [True, False])
def test_a_rename_failing_part_way_puts_back_the_earlier_files(tmp_path, capsys, session_ctx, monkeypatch, links):
    """The renames into place fail at the fourth file (f_00, h_00, f_01 renamed): the three are
    taken back and the files of an earlier run that three of them replaced or would have are as
    they were (they were removed with this run's). Also where no hard link can be made (a file
    system without them, or protected_hardlinks on a file of another user): the earlier files
    were lost then. And a target that is a directory by the end fails before any rename."""
    from app import outputs

    earlier = {"f_00.png": b"an earlier run's frame", "h_00.npy": b"an earlier run's radiance",
               "h_01.npy": b"an earlier run's second radiance"}
    for name, data in earlier.items():
        (tmp_path / name).write_bytes(data)
    real = os.replace

    def replace(src, dst, *a, **kw):
        if Path(dst).name == "h_01.npy" and Path(src).name.startswith(".h_01.npy.") and Path(src).suffix == ".npy":
            raise OSError(errno.EIO, "Input/output error")
        return real(src, dst, *a, **kw)

    def link(*a, **kw):
        raise PermissionError(errno.EPERM, "Operation not permitted")

    monkeypatch.setattr(outputs.os, "replace", replace)
    if not links:
        monkeypatch.setattr(outputs.os, "link", link)
    refused(capsys, ["capture", "cornell", "--out", str(tmp_path / "f_%02d.png"), "--frames", "2",
                     "--hdr", str(tmp_path / "h_%02d.npy"), *SIZE], "--hdr", "h_01.npy", "Input/output error")
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == earlier
    monkeypatch.setattr(outputs.os, "replace", real)

    from app.frame import Frame

    real_render = Frame.render

    def render(self, *a, **kw):  # h_01.npy becomes a directory while the frames render
        (tmp_path / "h_01.npy").mkdir(exist_ok=True)
        return real_render(self, *a, **kw)

    monkeypatch.setattr(Frame, "render", render)
    (tmp_path / "h_01.npy").unlink()
    del earlier["h_01.npy"]
    refused(capsys, ["capture", "cornell", "--out", str(tmp_path / "f_%02d.png"), "--frames", "2",
                     "--hdr", str(tmp_path / "h_%02d.npy"), *SIZE], "--hdr", "h_01.npy", "cannot write")
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()} == earlier


def test_compare_outputs_land_together(tmp_path, capsys, monkeypatch):
    import app.compare

    np.save(tmp_path / "a.npy", np.random.default_rng(1).random((8, 8, 3)).astype(np.float32))
    real = app.compare.compare

    def compare(*a, **kw):  # the --json target becomes a directory after the checks
        (tmp_path / "m.json").mkdir()
        return real(*a, **kw)

    monkeypatch.setattr(app.compare, "compare", compare)
    a = str(tmp_path / "a.npy")
    refused(capsys, ["compare", a, a, "--out", str(tmp_path / "e.png"), "--json", str(tmp_path / "m.json")],
            "--json", "m.json", "cannot write")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.npy", "m.json"]


def test_reference_outputs_land_together(tmp_path, capsys, monkeypatch):
    pytest.importorskip("mitsuba")
    import app.reference

    def render_reference(*a, **kw):  # no path tracing: the --png write fails
        return np.ones((24, 32, 3), np.float32)

    monkeypatch.setattr(app.reference, "render_reference", render_reference)
    _fail_writes_to(monkeypatch, "r.png")
    refused(capsys, ["reference", "cornell", "--out", str(tmp_path / "r.npy"), "--png", str(tmp_path / "r.png"),
                     "--width", "32", "--height", "24"], "--png", "No space left")
    assert list(tmp_path.iterdir()) == []


def test_bench_outputs_land_together(tmp_path, capsys, session_ctx, monkeypatch):
    import app.bench

    def plot_report(report, path):
        raise OSError(errno.EACCES, "Permission denied")

    monkeypatch.setattr(app.bench, "plot_report", plot_report)
    refused(capsys, ["bench", "cornell", "--frames", "1", "--warmup", "0", "--no-progress", *SIZE,
                     "--json", str(tmp_path / "r.json"), "--markdown", str(tmp_path / "r.md"),
                     "--plot", str(tmp_path / "p.png")], "--plot", "p.png", "Permission denied")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("plot", ["p.xyz", "p"])
def test_bench_plot_suffix_is_checked_first(tmp_path, capsys, plot):
    refused(capsys, ["bench", "cornell", "--no-progress", "--json", str(tmp_path / "r.json"),
                     "--plot", str(tmp_path / plot)], "--plot", ".png or .pdf or .svg")
    assert list(tmp_path.iterdir()) == []


# -- 4, 5: frame counts and the format the suffix names -----------------------------------------

@pytest.mark.parametrize("args, needles", [
    (["--out", "o.png", "--frames", "0"], ["--frames", "below 1"]),
    (["--out", "o.png", "--frames", "-3"], ["--frames", "below 1"]),
    (["--out", "v.gif"], ["a single frame is written as .png; give --frames N for a GIF/MP4 sequence"]),
    (["--out", "v.mp4"], ["give --frames N for a GIF/MP4"]),
    (["--out", "f_%04d.png"], ["frame-number pattern", "--frames N"]),
    (["--out", "o.png", "--hdr", "h_%d.npy"], ["--hdr", "frame-number pattern"]),
    (["--out", "o.jpg"], ["--out o.jpg", "written as .png, not .jpg"]),
    (["--out", "o"], ["written as .png, not a file without a suffix"]),
])
def test_capture_counts_and_suffixes(tmp_path, capsys, monkeypatch, args, needles):
    monkeypatch.chdir(tmp_path)
    refused(capsys, _capture(*args), *needles)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("argv, needles", [
    (["compare", "a.npy", "a.npy", "--out", "e.jpg"], ["--out e.jpg", "written as .png"]),
    (["reference", "cornell", "--out", "r.npy", "--png", "r.jpg"], ["--png r.jpg", "written as .png"]),
    (["view", "--screenshot", "s.jpg"], ["--screenshot s.jpg", "written as .png"]),
])
def test_other_png_outputs_need_png(tmp_path, capsys, monkeypatch, argv, needles):
    monkeypatch.chdir(tmp_path)
    np.save(tmp_path / "a.npy", np.ones((4, 4, 3), np.float32))
    refused(capsys, argv, *needles)
    assert [p.name for p in tmp_path.iterdir()] == ["a.npy"]


def test_one_frame_sequence_into_a_pattern(tmp_path, capsys, session_ctx):
    """--frames 1 with a pattern is a sequence of one: f_0000.png, not a file named with %04d."""
    assert main(["capture", "cornell", "--frames", "1", "--out", str(tmp_path / "f_%04d.png"), *SIZE]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["f_0000.png"]


# -- 6-12: numbers -------------------------------------------------------------------------------

@pytest.mark.parametrize("args, needles", [
    (["--vpl-seed", "-1"], ["--vpl-seed", "below 0"]),
    (["--dome-lights", "-2"], ["--dome-lights", "below 0"]),
    (["--rsm-budget", "0"], ["--rsm-budget", "below 1"]),
    (["--exposure", "nan"], ["--exposure:", "finite"]),  # (named by the flag, not the settings field)
    (["--exposure", "inf"], ["--exposure:", "finite"]),
    (["--exposure", "1e6"], ["--exposure:", "-30..30"]),
    (["--ao-radius", "inf"], ["--ao-radius:", "finite"]),
    (["--ao-radius", "0"], ["--ao-radius:", "> 0"]),
    (["--vpl-eps", "inf"], ["--vpl-eps:", "finite"]),
    (["--shadow-size", "7"], ["--shadow-size:", "not one of 256"]),
    (["--frames", "2", "--out", "v.gif", "--sun-spin", "nan"], ["--sun-spin", "finite"]),
    (["--frames", "2", "--out", "v.gif", "--sun-spin", "inf"], ["--sun-spin", "finite"]),
    (["--false-colour", "fc.png", "--false-colour-range", "1,inf"], ["--false-colour-range", "finite"]),
    (["--false-colour", "fc.png", "--false-colour-range", "nan,5"], ["--false-colour-range"]),
    (["--false-colour", "fc.png", "--false-colour-range", "0,5"], ["0 < LO < HI"]),
    (["--false-colour-range", "1,3"], ["--false-colour-range", "--false-colour F.png"]),
])
def test_capture_refuses_bad_numbers(tmp_path, capsys, monkeypatch, args, needles):
    monkeypatch.chdir(tmp_path)
    if "--out" not in args:
        args = ["--out", "o.png", *args]
    refused(capsys, _capture(*args), *needles)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("change", [dict(exposure=float("nan")), dict(exposure=float("-inf")), dict(exposure=31.0),
                                    dict(ao_radius=float("inf")), dict(vpl_eps=float("inf")), dict(vpl_seed=-1)])
def test_settings_validate_covers_every_entry_point(change):
    with pytest.raises(UserError):
        Settings(**change).validate()
    Settings(exposure=-30.0).validate()


@pytest.mark.parametrize("field, ok, bad", [
    ("vpls", 1, 0), ("vpls", S.MAX_VPLS, S.MAX_VPLS + 1), ("rsm_budget", 1, 0), ("dome_lights", 0, -1),
    ("dome_lights", S.MAX_DOME_LIGHTS, S.MAX_DOME_LIGHTS + 1), ("edge_threshold", 0.0, 1.0),
    ("ao_samples", S.MAX_AO_SAMPLES, S.MAX_AO_SAMPLES + 1), ("ao_samples", 1, 0),
    ("gather_points", S.MAX_GATHER_POINTS, S.MAX_GATHER_POINTS + 1), ("area_lights", S.MAX_AREA_LIGHTS, S.MAX_AREA_LIGHTS + 1),
])
def test_settings_hold_each_bound_where_it_is_stated(field, ok, bad):
    """Settings.validate() itself (the viewer, a bench --sweep and the API reach it past the
    command line's own checks) takes each limit and refuses the value just past it, naming it."""
    Settings(**{field: ok}).validate()
    with pytest.raises(UserError, match=f"setting {field}:"):
        Settings(**{field: bad}).validate()


def test_help_states_each_default():
    """Every option of capture, view and bench that has a default says it in its --help, an on|off
    switch the Settings' own (the five on|off switches said none, so --soft-dome-shadows, off
    unlike the other four, read as on; --samples, --vpl-seed, --ao-resolution, --sun-spin and
    view's --render-scale said none either)."""
    import argparse
    import re

    from app.cli import SETTING_FLAGS, build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    switch = {flag: field for field, (flag, kind) in SETTING_FLAGS.items() if kind == "onoff"}
    silent, wrong = [], []
    for name in ("capture", "view", "bench"):
        for a in sub.choices[name]._actions:
            if not a.option_strings or isinstance(a, (argparse._HelpAction, argparse._StoreTrueAction)):
                continue
            if a.default is None:
                continue
            text = " ".join(sub.choices[name]._get_formatter()._expand_help(a).split())
            if "default" not in text:
                silent.append(f"{name} {a.option_strings[-1]}")
            flag = a.option_strings[-1]
            if flag in switch:
                want = "on" if getattr(Settings(), switch[flag]) else "off"
                if a.default != want or not re.search(rf"default {want}\b", text):
                    wrong.append(f"{name} {flag}: {a.default!r}, {text!r}")
    assert silent == [] and wrong == []


def test_help_defaults_follow_the_settings(monkeypatch):
    """--help's defaults are the Settings' own, not words of their own: with every default of
    Settings changed, each option that fills one says the new default (--shading said "block, the
    default" and --tone-map "aces (..., the default)" whatever Settings held)."""
    import argparse
    import dataclasses
    import re

    from app import cli

    def capture_parser():
        sub = next(a for a in cli.build_parser()._actions if isinstance(a, argparse._SubParsersAction))
        p = sub.choices["capture"]
        return p, {a.option_strings[-1]: a for a in p._actions if a.option_strings}

    d, (_, before) = Settings(), capture_parser()
    changed = {}
    for field, (flag, kind) in cli.SETTING_FLAGS.items():
        v = getattr(d, field)
        if kind not in ("value", "onoff") or v is None:
            continue
        if isinstance(v, bool):
            changed[field] = not v
        elif isinstance(v, str):  # another of its choices
            changed[field] = next(c for c in before[flag].choices if c != v)
        else:
            changed[field] = v * 2 + 1
    monkeypatch.setattr(cli, "Settings", lambda: dataclasses.replace(d, **changed))
    capture, actions = capture_parser()
    stale = []
    for field, v in changed.items():
        a = actions[cli.SETTING_FLAGS[field][0]]
        want = ("on" if v else "off") if isinstance(v, bool) else (f"{v:g}" if isinstance(v, float) else str(v))
        text = " ".join(capture._get_formatter()._expand_help(a).split())
        if not re.search(rf"default {re.escape(want)}\b", text):
            stale.append(f"{a.option_strings[-1]}: {text!r} (Settings: {want})")
    assert len(changed) > 15 and stale == []


def test_help_says_whose_size_width_and_height_are():
    """--width/--height said "image width in pixels (view: the window's)" under capture and bench
    too, where no window is. Each command says its own: the image's, the viewer's window's."""
    import argparse

    from app.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    for name, what in (("capture", "image"), ("bench", "image"), ("view", "window")):
        p = sub.choices[name]
        for a in p._actions:
            if a.dest in ("width", "height"):
                text = " ".join(p._get_formatter()._expand_help(a).split())
                assert text.startswith(f"{what} {a.dest} in pixels, ") and "view:" not in text, (name, text)


def test_help_names_what_each_option_takes():
    """Every option of every command that takes a value shows what it takes (F.png, DIR, N, a
    choice), as the README writes it, not argparse's upper-cased name (`--buffers BUFFERS`,
    `--out OUT`, `--hdr HDR`, compare's `--json JSON`, its images `a b`)."""
    import argparse

    from app.cli import build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    bare = []
    for name, p in sub.choices.items():
        for a in p._actions:
            if a.nargs == 0 or a.metavar is not None or a.choices or isinstance(a, argparse._HelpAction):
                continue
            if a.option_strings or len(a.dest) == 1:  # (a positional shows its name: `scene`, but `a`?)
                bare.append(f"{name} {a.option_strings[-1] if a.option_strings else a.dest}")
    assert bare == []


def test_help_states_the_limits_the_settings_hold():
    """The help's ranges and choices are the ones Settings.validate() holds the flags to (both
    made from app/settings.py's constants): each flag's stated ends are taken, one past them refused."""
    import argparse

    from app.cli import build_parser, settings_from_args

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    capture = sub.choices["capture"]
    helps = {a.dest: " ".join((a.help or "").split()) for a in capture._actions}
    lo, hi = S.IMAGE_SIZE
    bounded = {  # flag's dest: (what its help says, values taken, values refused)
        "width": (f"{lo}..{hi}", (lo, hi), (lo - 1, hi + 1)),
        "dome_lights": (f"0..{S.MAX_DOME_LIGHTS}", (0, S.MAX_DOME_LIGHTS), (S.MAX_DOME_LIGHTS + 1,)),
        "shadow_size": (S.listed(S.SHADOW_SIZES, " or "), S.SHADOW_SIZES, (S.SHADOW_SIZES[0] // 2, S.SHADOW_SIZES[-1] * 2)),
        "area_lights": (f"0..{S.MAX_AREA_LIGHTS}", (0, S.MAX_AREA_LIGHTS), (S.MAX_AREA_LIGHTS + 1,)),
        "vpls": (f"1..{S.MAX_VPLS}", (1, S.MAX_VPLS), (S.MAX_VPLS + 1,)),
        "rsm_size": (f"{S.RSM_SIZES[0]}..{S.RSM_SIZES[-1]}", S.RSM_SIZES, (S.RSM_SIZES[0] // 2, S.RSM_SIZES[-1] * 2)),
        "gather_points": (f"1..{S.MAX_GATHER_POINTS}", (1, S.MAX_GATHER_POINTS), (S.MAX_GATHER_POINTS + 1,)),
        "tile": (S.listed(S.TILE_SIZES, " or "), S.TILE_SIZES, (2, 32)),
        "exposure": (f"-{S.MAX_EV:g}..{S.MAX_EV:g}", (-S.MAX_EV, S.MAX_EV), (S.MAX_EV + 1,)),
        "anisotropy": ("|".join(map(str, S.ANISOTROPY)), S.ANISOTROPY, ()),
    }
    for dest, (text, taken, beyond) in bounded.items():
        assert text in helps[dest], (dest, helps[dest])
        flag = "--" + dest.replace("_", "-")
        for v in taken:
            settings_from_args(capture.parse_args(["s", "--out", "o.png", flag, str(v)]))
        for v in beyond:
            with pytest.raises(UserError, match=flag):
                settings_from_args(capture.parse_args(["s", "--out", "o.png", flag, str(v)]))
    assert f"else {S.DEFAULT_AO_RADIUS:g})" in helps["ao_radius"]
    from app.capture import check_samples  # --samples: checked before the scene loads, against the same constant
    assert f"1..{S.MAX_SAMPLES}" in helps["samples"]
    check_samples(S.MAX_SAMPLES)
    with pytest.raises(UserError, match="--samples"):
        check_samples(S.MAX_SAMPLES + 1)


@pytest.mark.parametrize("args, needles", [
    (["--dt", "inf"], ["--dt", "finite"]),
    (["--dt", "nan"], ["--dt"]),
    (["--sun-spin", "nan"], ["--sun-spin", "finite"]),
])
def test_bench_refuses_bad_numbers(tmp_path, capsys, session_ctx, args, needles):
    refused(capsys, ["bench", "cornell", "--frames", "1", "--no-progress", "--json", str(tmp_path / "r.json"),
                     *SIZE, *args], *needles)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("seed", ["-5", "99999999999", str(2 ** 32)])
def test_reference_seed_range(tmp_path, capsys, seed):
    refused(capsys, ["reference", "cornell", "--out", str(tmp_path / "r.npy"), "--seed", seed], "--seed", "0..4294967295")
    assert list(tmp_path.iterdir()) == []


def test_compare_refuses_an_empty_image(tmp_path, capsys):
    np.save(tmp_path / "e.npy", np.zeros((0, 0, 3), np.float32))
    e = str(tmp_path / "e.npy")
    refused(capsys, ["compare", e, e, "--json", str(tmp_path / "m.json")], "e.npy", "empty image")
    assert [p.name for p in tmp_path.iterdir()] == ["e.npy"]


@pytest.mark.parametrize("res, needle", [(b"-Y 200000 +X 400000", "outside 1..32768"),
                                         (b"-Y 20000 +X 20000", "more than the 268435456"),
                                         (b"-Y 10000 +X 10000", "truncated"), (b"-Y 0 +X 4", "outside")])
def test_rgbe_header_is_checked_before_allocating(tmp_path, capsys, res, needle):
    p = tmp_path / "big.hdr"
    p.write_bytes(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n" + res + b"\n\x02\x02")
    with pytest.raises(ValueError, match=needle):
        images.read_rgbe(p)
    refused(capsys, ["compare", str(p), str(p)], "big.hdr", needle)


def test_a_scene_that_nothing_lights_is_warned_of(tmp_path, capsys, session_ctx):
    """A scene without a sun, sky, spot, point light or emitter was captured as a black PNG with
    exit 0 and not a word (`radiance info` says 'no lights', the viewer shows a note)."""
    (tmp_path / "dark.toml").write_text('name = "dark"\n[[mesh]]\nprimitive = "plane"\nsize = [2.0, 2.0]\n')
    with pytest.warns(UserWarning, match="dark: nothing lights the surfaces"):
        assert main(["capture", str(tmp_path / "dark.toml"), "--out", str(tmp_path / "d.png"), *SIZE]) == 0
    import warnings

    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        assert main(["capture", "cornell", "--out", str(tmp_path / "c.png"), *SIZE]) == 0
    assert not [w for w in got if "nothing lights" in str(w.message)]


@pytest.mark.parametrize("buffered", [False, True])
@pytest.mark.parametrize("argv", [["info", "cornell"], ["info", "building", "--json", "STDOUT"]])
def test_a_reader_that_stops_reading_ends_the_command_quietly(argv, buffered, tmp_path):
    """`radiance info x | head -1`: the pipe's reader gone before the output is written is the
    status of a process killed by SIGPIPE (141) and not a word on stderr (it was a
    BrokenPipeError traceback, exit 1). Python's stdout buffered (no PYTHONUNBUFFERED), the
    JSON written into /dev/stdout met the closed pipe first: 'cannot write (Broken pipe)', exit 2.
    STDOUT: a link as /dev/stdout is (code that renames onto it, as root, replaces only this one)."""
    os.symlink("/proc/self/fd/1", tmp_path / "stdout")
    argv = [str(tmp_path / "stdout") if a == "STDOUT" else a for a in argv]
    env = {k: v for k, v in os.environ.items() if not (buffered and k == "PYTHONUNBUFFERED")}
    p = subprocess.Popen([sys.executable, "-m", "app", *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT,
                         env=env)
    p.stdout.close()  # the only read end: the child's first write finds no reader
    err = p.stderr.read().decode()
    assert p.wait(timeout=120) == 141, err
    # (with --json into stdout the printed lines go to stderr: they are there, and nothing else)
    assert (err.startswith("scene building (") and "error" not in err if "--json" in argv else err == "")
    assert (tmp_path / "stdout").is_symlink()


def test_stderr_gone_under_an_output_into_stdout_ends_the_command_quietly(tmp_path):
    """`info building --json /dev/stdout > f 2> >(head -c 1)`: the printed lines go to stderr
    beside an output into stdout, and its reader gone was a BrokenPipeError traceback (into the
    closed pipe), exit 1. It is the quiet status of a process killed by SIGPIPE, as for stdout."""
    os.symlink("/proc/self/fd/1", tmp_path / "so")
    with open(tmp_path / "f.json", "wb") as f:
        p = subprocess.Popen([sys.executable, "-m", "app", "info", "building", "--json", str(tmp_path / "so")],
                             stdout=f, stderr=subprocess.PIPE, cwd=ROOT)
        p.stderr.close()  # the only read end: the child's first line finds no reader
        assert p.wait(timeout=120) == 141


def test_stdout_gone_is_not_blamed_on_an_output_into_a_pipe(tmp_path):
    """`info cornell --json FIFO | head -1`, the head gone and stdout buffered: writing into the
    FIFO flushed stdout first, and its BrokenPipeError was '--json FIFO: cannot write (Broken
    pipe)', exit 2. Only stdout's own descriptor is flushed first; the reader gone is the quiet 141."""
    os.mkfifo(tmp_path / "p.json")
    reader = os.open(tmp_path / "p.json", os.O_RDONLY | os.O_NONBLOCK)
    try:
        env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
        p = subprocess.Popen([sys.executable, "-m", "app", "info", "cornell", "--json", str(tmp_path / "p.json")],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=ROOT, env=env)
        p.stdout.close()
        err = p.stderr.read().decode()
        assert p.wait(timeout=120) == 141 and err == "", err
    finally:
        os.close(reader)


def test_a_broken_pipe_not_on_stdout_is_not_hidden(monkeypatch, capsys):
    """Only a reader gone from stdout is quiet: a BrokenPipeError from another pipe (ffmpeg's, a
    child's) still goes up as the error it is."""
    import app.cli as cli

    def dispatch(args):
        raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(cli, "_dispatch", dispatch)
    with pytest.raises(BrokenPipeError):
        main(["info", "cornell"])


@pytest.mark.parametrize("command", ["capture", "reference"])
def test_an_image_size_out_of_range_names_the_side(tmp_path, capsys, command):
    """16x12 was refused as "16x12 is outside 16..8192", as if 16 were wrong too: the refusal
    names the side (or sides) out of range, in capture (Settings.validate) and reference alike."""
    out = str(tmp_path / ("o.png" if command == "capture" else "o.exr"))
    for size, said in (((16, 12), "(the height 12)"), ((9000, 8), "(the width 9000 and the height 8)")):
        assert main([command, "cornell", "--out", out, "--width", str(size[0]), "--height", str(size[1])]) == 2
        err = capsys.readouterr().err.strip()
        assert err.endswith(f"{size[0]}x{size[1]} is outside 16..8192 pixels a side {said}") and "\n" not in err, err
    assert not list(tmp_path.iterdir())


def test_capture_counts_a_single_triangle_in_the_singular(tmp_path, capsys):
    """capture's summary line of a one-triangle mesh: "1 triangle" (it printed "1 triangles", as
    info printed "1 meshes"), a frame's and a sequence's of one frame ("1 frame at 30 FPS")."""
    mesh = tmp_path / "tri.obj"
    mesh.write_text("v -1 0 -1\nv 1 0 -1\nv 0 0 1\nf 1 2 3\n")
    size = ["--width", "32", "--height", "24", "--vpls", "4"]
    assert main(["capture", str(mesh), "--out", str(tmp_path / "a.png"), *size]) == 0
    assert main(["capture", str(mesh), "--out", str(tmp_path / "f_%04d.png"), "--frames", "1", *size]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert ", 1 triangle, load " in lines[0] and ": 1 frame at 30 FPS, 32x24, 1 triangle, load " in lines[1], lines


@pytest.mark.parametrize("write, name", [
    (lambda p: images.write_png(p, np.zeros((24, 32, 3), np.uint8)), "o.png"),
    (lambda p: images.write_radiance(p, np.ones((24, 32, 3), np.float32)), "o.exr"),
    (lambda p: images.write_npy(p, np.ones((24, 32, 3), np.float32)), "o.npy"),
])
def test_a_failing_rename_names_the_output_not_a_temporary_file(tmp_path, monkeypatch, write, name):
    """images.write_png(tmp) inside Outputs.writing wrote through a second temporary file beside
    the first: a rename failing there (a full disk) said '/.../.o.png.x1.png.y2.png: cannot write'.
    Now it writes into the run's temporary file itself; the error names the flag and the output,
    and nothing is left."""
    from app.outputs import Outputs

    made = []
    real_mkstemp = __import__("tempfile").mkstemp
    monkeypatch.setattr("tempfile.mkstemp", lambda *a, **k: made.append(k) or real_mkstemp(*a, **k))
    monkeypatch.setattr(os, "replace", lambda *a, **k: (_ for _ in ()).throw(OSError(errno.ENOSPC, "No space left on device")))
    with pytest.raises(UserError) as e, Outputs() as outs, outs.writing(tmp_path / name, "--out") as tmp:
        write(tmp)
    assert str(e.value) == f"--out {tmp_path / name}: cannot write (No space left on device)"
    assert len(made) == 1 and list(tmp_path.iterdir()) == []


def test_a_file_name_that_is_not_utf8_is_printed_as_its_bytes(tmp_path):
    """A UTF-8 locale's stdout is strict: `capture --out $'\\xff.png'` wrote the file, then its
    line 'F: 32x24, ...' raised UnicodeEncodeError (a traceback, exit 1)."""
    out = os.fsdecode(bytes(tmp_path) + b"/\xff.png")
    r = subprocess.run([sys.executable, "-m", "app", "capture", "cornell", "--out", out, "--width", "32", "--height", "24"],
                       capture_output=True, cwd=ROOT, timeout=300, env={**os.environ, "PYTHONIOENCODING": "utf-8"})
    assert r.returncode == 0 and r.stderr == b"", r.stderr[-2000:]
    assert r.stdout.startswith(bytes(tmp_path) + b"/\xff.png: 32x24") and os.listdir(tmp_path) == ["\udcff.png"]


def test_a_long_file_name_is_written_and_one_too_long_refused(tmp_path, capsys, monkeypatch):
    """A name of 244 bytes (the limit is 255) was refused after the work, 'cannot write (File
    name too long)': its temporary file '.NAME.XXXXXXXX.json' was longer; written twice now (the
    second keeps the first beside it till the end), nothing else left. One of 300 bytes was a
    traceback (Path.is_dir's OSError): now one line, exit 2."""
    monkeypatch.chdir(tmp_path)
    name = "n" * 239 + ".json"
    for _ in range(2):
        assert main(["info", "cornell", "--json", name]) == 0
    assert os.listdir(".") == [name] and Path(name).read_text().startswith("{")
    capsys.readouterr()
    refused(capsys, ["info", "cornell", "--json", "n" * 300 + ".json"], "cannot write (File name too long)")
    refused(capsys, _capture("--out", "o.png", "--buffers", "d" * 300), "--buffers", "File name too long")
    assert os.listdir(".") == [name]


def test_an_output_through_a_symbolic_link_writes_the_file_it_names(tmp_path, capsys, session_ctx, monkeypatch):
    """--out link.png, a link to real/target.png: the temporary file was renamed onto the link's
    own name, the link replaced by a regular file and real/target.png left as it was. Now the
    target gets the picture (its temporary file beside it) and the link stays; a run that fails
    leaves the target's earlier content and the link as they were."""
    from PIL import Image

    monkeypatch.chdir(tmp_path)
    Path("real").mkdir()
    Path("real/target.png").write_bytes(b"an earlier run's picture")
    os.symlink("real/target.png", "link.png")
    os.symlink("real/new.npy", "dangling.npy")  # (its directory there: made, as `>` and open() do)
    assert main(_capture("--out", "link.png", "--hdr", "dangling.npy")) == 0
    assert os.readlink("link.png") == "real/target.png" and os.readlink("dangling.npy") == "real/new.npy"
    assert np.asarray(Image.open("real/target.png")).shape == (48, 64, 3)
    assert np.load("real/new.npy").shape == (48, 64, 3)
    assert sorted(os.listdir("real")) == ["new.npy", "target.png"]
    assert sorted(os.listdir(".")) == ["dangling.npy", "link.png", "real"]
    before = {p: Path(p).read_bytes() for p in ("real/target.png", "real/new.npy")}
    _fail_writes_to(monkeypatch, "target.png")
    refused(capsys, _capture("--out", "link.png", "--hdr", "dangling.npy"), "--out link.png", "No space left")
    assert os.readlink("link.png") == "real/target.png" and os.readlink("dangling.npy") == "real/new.npy"
    assert {p: Path(p).read_bytes() for p in before} == before
    assert sorted(os.listdir("real")) == ["new.npy", "target.png"]


@pytest.mark.parametrize("link, needles", [
    ("nowhere/x.png", ["--out o.png", "a symbolic link to nowhere/x.png", "does not exist"]),
    ("o.png", ["--out o.png", "cannot write (Too many levels of symbolic links)"]),
    ("sub/l.png", ["--out o.png", "a symbolic link to sub/l.png, a link to ", "nowhere/x.png, whose directory"]),
])
def test_a_link_that_cannot_be_written_through_is_refused_up_front(tmp_path, capsys, monkeypatch, no_work, link, needles):
    """A dangling link into a directory that does not exist, or a loop of links: one line, exit
    2, before the work (they were replaced by a regular file, exit 0); the link left as it was.
    Through a chain, the line names the file the last link names (it named the first's target,
    whose directory exists, with the missing directory of another)."""
    monkeypatch.chdir(tmp_path)
    os.symlink(link, "o.png")
    if link.startswith("sub/"):  # (a chain, the link's own target a link that dangles elsewhere)
        os.mkdir("sub")
        os.symlink("../nowhere/x.png", "sub/l.png")
    before = sorted(os.walk("."))
    refused(capsys, _capture("--out", "o.png"), *needles)
    assert sorted(os.walk(".")) == before and os.readlink("o.png") == link


def test_an_output_over_a_file_keeps_its_mode(tmp_path, capsys, monkeypatch):
    """Written again, a file keeps the permissions it has (as cp, or writing into it, does): a
    report made 0600 (private) or 0664 (the group's) became 0644, the umask's default; where the
    earlier file is moved aside rather than hard-linked (no hard links there, or Linux's
    protected_hardlinks), it still did, the mode read after the move."""
    monkeypatch.chdir(tmp_path)
    for mode in (0o600, 0o664):
        Path("r.json").write_text("{}")
        os.chmod("r.json", mode)
        assert main(["info", "cornell", "--json", "r.json"]) == 0
        assert Path("r.json").read_text().startswith("{\n") and (os.stat("r.json").st_mode & 0o777) == mode
    real_link = os.link

    def no_link(*a, **kw):  # (a file system without hard links: _keep moves the earlier file aside)
        raise OSError(errno.EPERM, "Operation not permitted")

    monkeypatch.setattr(os, "link", no_link)
    assert main(["info", "cornell", "--json", "r.json"]) == 0
    assert (os.stat("r.json").st_mode & 0o777) == 0o664 and sorted(os.listdir(".")) == ["r.json"]
    monkeypatch.setattr(os, "link", real_link)
    os.unlink("r.json")
    old = os.umask(0o027)
    try:
        assert main(["info", "cornell", "--json", "r.json"]) == 0
    finally:
        os.umask(old)
    assert os.stat("r.json").st_mode & 0o777 == 0o640  # a new file: as open() makes it


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0, reason="gives a file to another user: root only")
def test_root_writing_a_users_file_keeps_its_owner(tmp_path, capsys, monkeypatch):
    """Root writing over another user's file (through a link too): the file became root's with
    its mode kept, so a 0600 file was no longer readable to the user it belonged to. Now it keeps
    its owner and group as well."""
    monkeypatch.chdir(tmp_path)
    Path("r.json").write_text("{}")
    os.chown("r.json", 12345, 23456)
    os.chmod("r.json", 0o600)
    os.symlink("r.json", "l.json")
    for name in ("r.json", "l.json"):
        assert main(["info", "cornell", "--json", name]) == 0
        st = os.stat("r.json")
        assert (st.st_uid, st.st_gid, st.st_mode & 0o7777) == (12345, 23456, 0o600)
        assert Path("r.json").read_text().startswith("{\n")


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0, reason="gives a file to another group: root only")
def test_a_group_that_cannot_be_kept_gets_no_group_access(tmp_path, capsys, monkeypatch):
    """A file of a group the writer is not in (chown refuses it, as for a user outside that group):
    the new file is the writer's group's, and the kept group bits gave that group read and write
    (0660 stayed 0660, for another group). Now those bits are no more than a new file's: 0640
    with the umask 022."""
    monkeypatch.chdir(tmp_path)
    Path("r.json").write_text("{}")
    os.chown("r.json", -1, 23456)
    os.chmod("r.json", 0o660)

    def refuse(*a, **kw):
        raise PermissionError(errno.EPERM, "Operation not permitted")

    monkeypatch.setattr(os, "chown", refuse)
    old = os.umask(0o022)
    try:
        assert main(["info", "cornell", "--json", "r.json"]) == 0
    finally:
        os.umask(old)
    st = os.stat("r.json")
    assert st.st_gid != 23456 and st.st_mode & 0o777 == 0o640


def _buffered_env(**more) -> dict:
    """os.environ without PYTHONUNBUFFERED: stdout buffered, as a user's is, so that what a run
    printed meets a full stdout at a flush (the run's, or the interpreter's at its exit), not at
    the print."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    return dict(env, **more)


def _run_into(argv, stdout, stderr, cwd=ROOT):
    p = subprocess.run([sys.executable, "-m", "app", *argv], stdout=stdout, stderr=stderr, cwd=cwd, timeout=300,
                       env=_buffered_env())
    return p.returncode, (p.stderr.decode() if isinstance(p.stderr, bytes) else None)


@pytest.mark.parametrize("argv", [
    ["info", "cornell"],
    ["compare", "A.npy", "A.npy"],
    ["capture", "cornell", "--out", "OUT", *SIZE, "--no-indirect"],
    ["bench", "cornell", "--frames", "1", "--warmup", "0", "--width", "32", "--height", "24", "--no-progress"],
    pytest.param(["reference", "cornell", "--out", "R.npy", "--width", "32", "--height", "24", "--spp", "1"],
                 marks=pytest.mark.skipif(importlib.util.find_spec("mitsuba") is None, reason="no Mitsuba 3")),
])
def test_a_stdout_that_cannot_be_written_is_one_line_and_exit_2(argv, tmp_path):
    """`radiance info cornell > /dev/full` (a full disk, EIO) was an OSError traceback, exit 1:
    it is one line naming stdout and the cause, exit 2; a capture's image, renamed into place
    before the line that says so was printed, is whole."""
    np.save(tmp_path / "a.npy", np.ones((8, 8, 3), np.float32))
    named = {"A.npy": tmp_path / "a.npy", "OUT": tmp_path / "o.png", "R.npy": tmp_path / "r.npy"}
    argv = [str(named.get(a, a)) for a in argv]
    with open(os.devnull.replace("null", "full"), "wb") as full:
        rc, err = _run_into(argv, full, subprocess.PIPE)
    lines = [e for e in err.splitlines() if e.strip() and not e.startswith("warning:")]
    assert rc == 2 and lines == ["radiance: cannot write to stdout: No space left on device"], (rc, err)
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
    if "capture" in argv:
        from PIL import Image

        assert Image.open(tmp_path / "o.png").size == (64, 48)
    if "reference" in argv:
        assert np.load(tmp_path / "r.npy").shape == (24, 32, 3)


@pytest.mark.parametrize("argv, code", [
    (["info", "no-such-scene"], 2),
    (["info", "cornell", "--json", "STDOUT"], 0),
    (["bench", "cornell", "--frames", "2", "--warmup", "0", "--width", "32", "--height", "24"], 0),
])
def test_a_stderr_that_cannot_be_written_is_left_out(argv, code, tmp_path):
    """`2>/dev/full`: the error line, a warning, bench's progress bar or the report lines beside an
    output into stdout that stderr cannot take are left out (an OSError traceback into the full
    stderr, exit 1, before): the command ends as it would have, its status says how."""
    os.symlink("/proc/self/fd/1", tmp_path / "so")
    argv = [str(tmp_path / "so") if a == "STDOUT" else a for a in argv]
    with open(os.devnull.replace("null", "full"), "wb") as full, open(tmp_path / "out", "wb") as out:
        rc, _ = _run_into(argv, out, full)
    assert rc == code
    text = (tmp_path / "out").read_text()
    if "--json" in argv:
        assert json.loads(text)["meshes"]
    elif "bench" in argv:
        assert text.startswith("cornell ")


def _script_env() -> dict:
    """A dev script's environment: this checkout's package first (`python3 bench/x.py`), buffered."""
    return _buffered_env(PYTHONPATH=os.pathsep.join(filter(None, (str(ROOT), os.environ.get("PYTHONPATH")))))


def _script(argv, **kw):
    return subprocess.run([sys.executable, *argv], cwd=ROOT, env=_script_env(), timeout=300, **kw)


def test_a_dev_script_writes_its_outputs_as_the_cli_does(tmp_path):
    """bench/, docs/ and tools/ scripts wrote with Path.write_text: `--json /dev/stdout` mixed the
    table and the JSON, a --json in a missing directory was a traceback after the work, a full
    stdout a traceback. Through outputs.run_script: stdout holds the JSON alone (the table on
    stderr), a bad output is one line before any work, exit 2, as is a stdout that fails."""
    small = ["bench/block_vs_pixel.py", "cornell", "--width", "32", "--height", "24", "--vpls", "4", "--repeat", "1"]
    p = _script([*small, "--json", "/dev/stdout", "--images", str(tmp_path / "im")], capture_output=True)
    assert p.returncode == 0, p.stderr
    assert [r["tile"] for r in json.loads(p.stdout)["rows"]] == [4, 8, 16]
    assert "| tile |" in p.stderr.decode() and len(list((tmp_path / "im").glob("*.png"))) == 5
    p = _script([*small, "--json", str(tmp_path / "no" / "b.json")], capture_output=True)
    assert p.returncode == 2 and p.stderr.decode().splitlines() == [
        f"block_vs_pixel.py: error: --json {tmp_path / 'no' / 'b.json'}: directory {tmp_path / 'no'} does not exist"]
    with open(os.devnull.replace("null", "full"), "wb") as full:
        p = _script([*small, "--json", str(tmp_path / "b.json")], stdout=full, stderr=subprocess.PIPE)
    assert p.returncode == 2 and p.stderr.decode().splitlines() == [
        "block_vs_pixel.py: cannot write to stdout: No space left on device"]
    assert not (tmp_path / "b.json").exists() and not list(tmp_path.glob(".*"))


def test_the_firefly_script_on_a_frame_without_indirect_light_says_n_a():
    """bench/fireflies.py's table divided by the frame's mean indirect radiance: a frame with none
    (cave at 64x48 with 8 VPLs, none of them seen) ended in a ZeroDivisionError traceback."""
    p = _script(["bench/fireflies.py", "cave", "--width", "64", "--height", "48", "--vpls", "8", "--json", "/dev/stdout"],
                capture_output=True)
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["scenes"]["cave"]["no_ao"]["mean"] == 0.0
    assert "| cave | 0 | 0 | n/a | n/a | 0 / 0 | 0 / 0 | n/a |" in p.stderr.decode().splitlines()


def _scene_named_with_a_pipe(tmp_path) -> Path:
    """cave as a scene file `a|b.toml` (its meshes named by their full paths)."""
    scene = tmp_path / "a|b.toml"
    scene.write_text((ROOT / "scenes" / "cave.toml").read_text().replace('file = "meshes/', f'file = "{ROOT}/scenes/meshes/'))
    return scene


def _one_row_of(p, scene: Path, cells: int) -> None:
    """The dev script's run `p` printed one Markdown table, header, rule and the row of `scene`,
    each row `cells` cells (GFM: a cell ends at a `|` not escaped), the name escaped (md_cell)."""
    import re

    assert p.returncode == 0, p.stderr
    rows = [ln for ln in p.stdout.decode().splitlines() if ln.startswith("|")]
    assert len(rows) == 3 and {len(re.findall(r"(?<!\\)\|", ln.replace("\\\\", ""))) - 1 for ln in rows} == {cells}, rows
    assert rows[2].startswith(f"| {str(scene).replace('|', chr(92) + '|')} | "), rows


def test_the_firefly_scripts_table_keeps_a_scene_file_named_with_a_pipe_in_its_cell(tmp_path):
    """bench/fireflies.py's row of a scene file `a|b.toml` (the name as given) had one cell more
    than its header (GFM ends a cell at an unescaped `|`); escaped as bench --markdown's (md_cell)."""
    scene = _scene_named_with_a_pipe(tmp_path)
    p = _script(["bench/fireflies.py", str(scene), "--width", "64", "--height", "48", "--vpls", "8"], capture_output=True)
    _one_row_of(p, scene, 8)


def test_the_obscurance_scripts_table_keeps_a_scene_file_named_with_a_pipe_in_its_cell(tmp_path):
    """bench/obscurance_images.py's row of a scene file `a|b.toml`: as fireflies.py's, escaped."""
    scene = _scene_named_with_a_pipe(tmp_path)
    p = _script(["bench/obscurance_images.py", str(scene), "--out", str(tmp_path / "out"), "--width", "64",
                 "--height", "48", "--repeat", "1"], capture_output=True)
    _one_row_of(p, scene, 2)


def test_file_stems_are_safe_and_distinct():
    """A scene argument's stem for the files a dev script names after it (bench.file_stems)."""
    from app.bench import file_stems

    assert file_stems(["cave", "scenes/x.toml", "../foo/x.toml", "/abs/a|b.toml", "cave", "x-2.obj", "..", ".h.toml"]) == {
        "cave": "cave", "scenes/x.toml": "x", "../foo/x.toml": "x-2", "/abs/a|b.toml": "a_b", "x-2.obj": "x-2-2",
        "..": "scene", ".h.toml": "h"}


def test_file_stems_differ_in_more_than_case():
    """`a/X.toml` and `b/x.toml` were `X` and `x`: one image where the file system does not tell
    names' case apart (macOS, Windows); a stem with -2 of its own stays apart from the second x."""
    from app.bench import file_stems

    assert file_stems(["a/X.toml", "b/x.toml", "cave", "d/CAVE.obj"]) == {
        "a/X.toml": "X", "b/x.toml": "x-2", "cave": "cave", "d/CAVE.obj": "CAVE-2"}
    assert file_stems(["a/x.toml", "X-2.toml", "b/x.toml"]) == {"a/x.toml": "x", "X-2.toml": "X-2", "b/x.toml": "x-3"}
    assert file_stems(["a/x.toml", "b/x.toml", "x-2.toml"]) == {"a/x.toml": "x", "b/x.toml": "x-2", "x-2.toml": "x-2-2"}


def test_the_validation_pages_cache_of_a_scene_file_is_in_the_cache(tmp_path):
    """docs/make_validation.py named a reference's cache file after the scene argument: an
    absolute path dropped --cache from the join (the .npz beside the scene file)."""
    import importlib.util

    from app.scene import load_scene

    spec = importlib.util.spec_from_file_location("make_validation", ROOT / "docs" / "make_validation.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    scene = str(ROOT / "scenes" / "cornell.toml")
    f = mod.cache_file(tmp_path, load_scene(scene), scene, 256, True)
    assert f.parent == tmp_path and f.name.startswith("cornell_")


@pytest.mark.parametrize("script, flag, names", [
    ("bench/obscurance_images.py", "--out", ("{}_ao.png", "{}_no_ao.png", "{}_obscurance.png")),
    ("bench/fireflies.py", "--images", ("{}_fireflies_ao.png", "{}_fireflies_no_ao.png")),
])
def test_a_dev_scripts_images_of_scene_files_are_named_by_their_stems_in_its_directory(tmp_path, script, flag, names):
    """The images were named after the scene argument as given: `../a/x.toml` wrote beside the
    scene (outside the directory), an absolute path too (the directory dropped by the join), and
    two scene files of one stem would be one image; now each scene file's stem (bench.file_stems),
    x and x-2, in the directory alone."""
    text = (ROOT / "scenes" / "cave.toml").read_text().replace('file = "meshes/', f'file = "{ROOT}/scenes/meshes/')
    for d in ("a", "b"):
        (tmp_path / d).mkdir()
        (tmp_path / d / "x.toml").write_text(text)
    out = tmp_path / "out"
    rel = os.path.relpath(tmp_path / "a" / "x.toml", ROOT)  # (the scripts run in the checkout)
    argv = [script, rel, str(tmp_path / "b" / "x.toml"), flag, str(out), "--width", "32", "--height", "24"]
    p = _script([*argv, *(["--repeat", "1"] if "obscurance" in script else ["--vpls", "4"])], capture_output=True)
    assert p.returncode == 0, p.stderr
    assert sorted(f.name for f in out.iterdir()) == sorted(n.format(s) for s in ("x", "x-2") for n in names)
    assert sorted(str(f.relative_to(tmp_path)) for f in tmp_path.rglob("*") if f.is_file() and f.parent != out) == [
        "a/x.toml", "b/x.toml"]


def test_run_script_checks_the_outputs_before_the_work(tmp_path, capsys):
    """run_script's outputs are checked before run() is called, and what run() wrote goes (nothing
    half-written) when it fails."""
    import argparse

    from app.outputs import run_script

    calls = []

    def run(a, outs):
        calls.append(a)
        outs.write_text(a.json, "{}", "--json")
        raise UserError("failed after writing")

    assert run_script(run, argparse.Namespace(json=str(tmp_path / "d")), files=("json",), dirs=()) == 2
    assert calls and not (tmp_path / "d").exists() and list(tmp_path.iterdir()) == []
    (tmp_path / "d").mkdir()
    calls.clear()
    assert run_script(run, argparse.Namespace(json=str(tmp_path / "d")), files=("json",)) == 2
    assert not calls and "--json" in capsys.readouterr().err


def test_a_dev_scripts_images_land_with_its_other_outputs(tmp_path, capsys):
    """images.write_png inside run_script's run writes through the run's Outputs: a run that fails
    after an image leaves none (each image was renamed into place as it was written)."""
    import argparse

    from app.outputs import run_script

    def run(a, outs):
        d = outs.directory(a.images, "--images")
        images.write_png(d / "one.png", np.zeros((4, 4, 3), np.uint8))
        assert not (d / "one.png").exists()  # (not yet: at the end, with the rest)
        if a.fail:
            raise UserError("the table failed")

    for fail in (True, False):
        assert run_script(run, argparse.Namespace(images=str(tmp_path / "im"), fail=fail), dirs=("images",)) == 2 * fail
        assert (tmp_path / "im" / "one.png").exists() != fail
        assert sorted(p.name for p in tmp_path.rglob(".*")) == []
    assert "error: the table failed" in capsys.readouterr().err


def test_a_dev_script_that_only_prints_ends_cleanly_on_a_full_stdout():
    """bench/obj_check.py and the other print-only scripts: `> /dev/full` was an OSError
    traceback; through outputs.run_main it is one line, exit 2."""
    with open(os.devnull.replace("null", "full"), "wb") as full:
        p = _script(["bench/obj_check.py", "--n", "4", "--repeat", "1"], stdout=full, stderr=subprocess.PIPE)
    assert p.returncode == 2 and p.stderr.decode().splitlines() == [
        "obj_check.py: cannot write to stdout: No space left on device"]


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_a_dev_script_ended_by_sigterm_leaves_no_temporaries(sig, tmp_path):
    """run_script's outputs are temporary files till the end: SIGTERM (`timeout`) or SIGHUP killed
    the script at once, its hidden .NAME.*.png left in --images. As the CLI's, they end it by an
    exception (exit 128 + the signal), the temporaries and the directory made removed."""
    script = tmp_path / "slow.py"
    script.write_text(
        "import argparse, sys, time\n"
        "import numpy as np\n"
        "from app import images\n"
        "from app.outputs import run_script\n"
        "def run(a, outs):\n"
        "    d = outs.directory(a.images, '--images')\n"
        "    images.write_png(d / 'one.png', np.zeros((4, 4, 3), np.uint8))\n"
        "    print('ready', flush=True)\n"
        "    time.sleep(60)\n"
        "sys.exit(run_script(run, argparse.Namespace(images=sys.argv[1]), dirs=('images',)))\n")
    p = subprocess.Popen([sys.executable, str(script), str(tmp_path / "im")], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, cwd=ROOT, env=_script_env())
    try:
        assert p.stdout.readline() == b"ready\n", p.stderr.read()
        p.send_signal(sig)
        p.wait(timeout=60)
    finally:
        p.kill()
        p.wait()
    assert p.returncode == 128 + sig
    assert sorted(p.name for p in tmp_path.iterdir()) == ["slow.py"]


def test_a_dev_script_that_writes_an_image_again_keeps_the_last(tmp_path, capsys):
    """An image a run_script run writes twice (`obscurance_images.py cornell cornell`, two scene
    files of one name) was "X: the same file as X", exit 2, after all the work, nothing written
    (as plain files, before run_script, the second replaced the first): the last one lands."""
    import argparse

    from PIL import Image

    from app.outputs import run_script

    def run(a, outs):
        d = outs.directory(a.images, "--images")
        for side in (4, 8):
            images.write_png(d / "one.png", np.zeros((side, side, 3), np.uint8))

    assert run_script(run, argparse.Namespace(images=str(tmp_path / "im")), dirs=("images",)) == 0, capsys.readouterr().err
    assert Image.open(tmp_path / "im" / "one.png").size == (8, 8)
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["im", "one.png"]


@pytest.mark.parametrize("ending, code, line", [
    ("raise UserError('the json could not be written')", 2, "failing.py: error: the json could not be written"),
    ("raise KeyboardInterrupt", 130, None),
])
def test_a_run_that_fails_after_printing_into_a_full_stdout_keeps_its_status(ending, code, line, tmp_path):
    """A dev script that printed its table (buffered) and then failed, or was interrupted, with
    stdout full: the interpreter's final flush failed, "Exception ignored ... OSError", exit 120
    over the error line's 2 (Ctrl-C's 130). What it printed is silenced, its status stands."""
    script = tmp_path / "failing.py"
    script.write_text(
        "import argparse, sys\n"
        "from app.errors import UserError\n"
        "from app.outputs import run_script\n"
        "def run(a, outs):\n"
        "    print('| table |')\n"
        f"    {ending}\n"
        "sys.exit(run_script(run, argparse.Namespace()))\n")
    with open(os.devnull.replace("null", "full"), "wb") as full:
        p = _script([str(script)], stdout=full, stderr=subprocess.PIPE)
    assert p.returncode == code and p.stderr.decode().splitlines() == ([line] if line else []), p.stderr


# -- read-only outputs: kept, refused in one line ------------------------------------------------

def test_a_read_only_output_file_is_refused_and_kept(tmp_path, capsys, monkeypatch):
    """`chmod a-w r.json`, then `info cornell --json r.json`: the file was replaced (a rename
    over it, which its mode does not stop; nor do the bits stop root): a protected file lost.
    Now one line names it read-only, exit 2, the file as it was; through a link too."""
    monkeypatch.chdir(tmp_path)
    Path("r.json").write_text("kept")
    os.chmod("r.json", 0o444)
    os.symlink("r.json", "l.json")
    refused(capsys, ["info", "cornell", "--json", "r.json"],
            "--json r.json: the file is read-only (mode 0444), left as it is")
    refused(capsys, ["info", "cornell", "--json", "l.json"], "--json l.json: the file", "r.json is read-only")
    Path("r.npy").write_text("kept")
    os.chmod("r.npy", 0o444)
    refused(capsys, _capture("--out", "r.png", "--hdr", "r.npy"), "--hdr r.npy", "read-only")
    assert sorted(os.listdir(".")) == ["l.json", "r.json", "r.npy"]
    for name in ("r.json", "r.npy"):
        assert Path(name).read_text() == "kept" and os.stat(name).st_mode & 0o777 == 0o444


def test_a_read_only_buffers_directory_or_a_file_in_it_is_refused(tmp_path, capsys, monkeypatch):
    """--buffers DIR: a directory with no write bit (0555) is protected as a file is (root could
    write in it); a read-only file of a buffer's name in a writable DIR likewise (a name of
    capture.BUFFER_NAMES, checked with the other outputs): both refused before rendering,
    nothing of the run left (its --out neither)."""
    from app.frame import Frame

    def render(self, *args, **kwargs):
        raise AssertionError("rendered before the outputs were refused")

    monkeypatch.setattr(Frame, "render", render)
    monkeypatch.chdir(tmp_path)
    Path("b").mkdir()
    os.chmod("b", 0o555)
    refused(capsys, _capture("--out", "o.png", "--buffers", "b"),
            "--buffers b: the directory is read-only (mode 0555)")
    os.chmod("b", 0o755)
    Path("b/radiance.png").write_text("kept")
    os.chmod("b/radiance.png", 0o444)
    refused(capsys, _capture("--out", "o.png", "--buffers", "b"), "radiance.png", "read-only (mode 0444)")
    assert sorted(os.listdir(".")) == ["b"] and os.listdir("b") == ["radiance.png"]
    assert Path("b/radiance.png").read_text() == "kept"


def test_a_file_made_read_only_while_the_run_wrote_is_kept(tmp_path):
    """Made read-only after its temporary file was written: the commit refuses it before any
    rename, the other outputs of the run not written either."""
    from app.outputs import Outputs

    (tmp_path / "a.txt").write_text("kept")
    with pytest.raises(UserError, match="read-only"):
        with Outputs() as outs:
            outs.write_text(tmp_path / "b.txt", "new", "--b")
            outs.write_text(tmp_path / "a.txt", "new", "--a")
            os.chmod(tmp_path / "a.txt", 0o400)
    assert sorted(os.listdir(tmp_path)) == ["a.txt"] and (tmp_path / "a.txt").read_text() == "kept"


def test_buffers_spot_atlas_shows_its_depths(render, tmp_path):
    """capture --buffers' spot_atlas.png: the spots' perspective depths (all near 1) over their
    drawn texels' own range, not over 0..1 (a nearly white picture); cleared texels white. (A box
    over a floor under one spot: the spotlights scene's 100 maps took 15 s.)"""
    from app.capture import buffer_images
    from test_direct import BOX_UNDER_SPOT, plane_scene

    path = plane_scene(tmp_path, extra=BOX_UNDER_SPOT)
    f = render(path, width=64, height=48, indirect=False, spot_shadows=True)
    grey = buffer_images(f)["spot_atlas"][..., 0]
    drawn = f.read("spot_atlas")[..., 0] < 1.0
    assert drawn.any()
    assert grey[drawn].min() == 0 and grey[drawn].max() == 255
    assert (grey[drawn] < 200).mean() > 0.01, (grey[drawn] < 200).mean()  # (the box; over 0..1: none)
    assert (grey[~drawn] == 255).all()
