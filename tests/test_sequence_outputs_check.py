"""check_sequence_outputs' check of the frames' files (by the files there and arithmetic) refuses
what naming and checking every frame's file refuses, and nothing more: compared with such a
check, written here, over many patterns, directories and files already there."""

from __future__ import annotations

import functools
import itertools
import os
from unittest import mock

import pytest

from app import capture, outputs
from app.errors import UserError

NAMES = ["f_%d.exr", "f_%02d.exr", "f_%04d.exr", "f_%01d.exr", "f_1%d.exr", "f_%d0.exr", "f_%%%d.exr",
         "f_%%1%d.exr", "g_%d.exr", "f_%1d.exr", "f_1.exr"]
FRAMES = [1, 2, 3, 11, 12, 101]


def _by_every_frame(named, frames, single, inputs, known, same_file):
    """The check as it was: every frame's file of every pattern checked and told apart. `known`:
    check_file's outcome by (file, flag), and `same_file` outputs.same_file's by name, kept across
    calls while the files do not change (they only read the directories and probe them: the
    thousands of calls of a test made it slow)."""
    every = list(single)
    for p, flag in named:
        for k in range(frames):
            _check_file_once(known, capture.frame_path(p, k), flag)
            every.append((capture.frame_path(p, k), flag))
    with mock.patch.object(outputs, "same_file", same_file):
        outputs.check_distinct(every, inputs=inputs)


def _check_file_once(known, path, flag):
    """outputs.check_file(path, flag), its UserError raised again from `known` (None: passed)."""
    if (str(path), flag) not in known:
        try:
            outputs.check_file(path, flag)
            known[str(path), flag] = None
        except UserError as exc:
            known[str(path), flag] = exc
    if known[str(path), flag] is not None:
        raise known[str(path), flag]


def _outcome(out, hdr, frames, aovs, inputs):
    try:
        return capture.check_sequence_outputs(out, hdr, frames, aovs, inputs=inputs)
    except UserError as exc:
        return f"refused: {exc}"


def _setups(d, scene):
    """Files there before the check (each a function making them in the directory d)."""
    def ro(name):
        (d / name).write_bytes(b"")
        (d / name).chmod(0o444)

    return {
        "nothing": lambda: None,
        "a directory": lambda: (d / "f_1.exr").mkdir(),
        "a padded directory": lambda: (d / "f_0010.exr").mkdir(),
        "read-only": lambda: ro("f_01.exr"),
        "read-only with a %": lambda: ro("f_%1.exr"),
        "a link to g's frame": lambda: os.symlink("g_3.exr", d / "f_10.exr"),
        "a link to f's frame": lambda: os.symlink("f_1.exr", d / "f_2.exr"),
        "a link to the scene": lambda: os.symlink(scene, d / "f_2.exr"),
        "a link from --out": lambda: os.symlink("f_1.exr", d / "o_1.png"),
        "a link up and back": lambda: os.symlink(f"../{d.name}/f_01.exr", d / "g_0.exr"),
        "dangling, no directory": lambda: os.symlink("nowhere/x.exr", d / "f_0.exr"),
        "a loop": lambda: os.symlink("f_1.exr", d / "f_1.exr"),
        "an input": lambda: (d / "g_5.exr").write_bytes(b""),
        "a link into sub": lambda: os.symlink("sub/g_3.exr", d / "f_10.exr"),
        "a fifo and a link to it": lambda: (os.mkfifo(d / "g_3.exr"), os.symlink("g_3.exr", d / "f_7.exr")),
        "the video a link to a frame": lambda: os.symlink("f_1.exr", d / "v.gif"),
    }


@pytest.mark.parametrize("setup", ["nothing", "a directory", "a padded directory", "read-only", "read-only with a %",
                                   "a link to g's frame", "a link to f's frame", "a link to the scene",
                                   "a link from --out", "a link up and back", "dangling, no directory", "a loop",
                                   "an input", "a link into sub", "a fifo and a link to it",
                                   "the video a link to a frame"])
def test_the_frames_check_refuses_what_checking_every_frame_refuses(tmp_path, monkeypatch, setup):
    d = tmp_path / "d"
    (d / "sub").mkdir(parents=True)
    os.symlink("d", tmp_path / "link")
    scene = tmp_path / "scene.toml"
    scene.write_text("")
    _setups(d, scene)[setup]()
    inputs = [(f, name) for f, name in ((scene, "the scene"), (d / "g_5.exr", "a texture")) if f.exists()]  # (as
    # outputs.scene_inputs: the files there)
    dirs = [f"{d}/", f"{tmp_path}/link/", f"{d}/sub/../", f"{d}/sub/"]
    fast, every_frame = capture._check_frame_files, functools.partial(_by_every_frame, known={},
                                                                       same_file=functools.cache(outputs.same_file))
    differ = []
    for hdr, aovs, (dh, da), frames in itertools.product(NAMES, NAMES, [(0, 0), (0, 1), (2, 0), (0, 3), (3, 3)], FRAMES):
        if frames > 3 and (hdr, aovs) not in {(hdr, hdr), ("f_%d.exr", "f_%04d.exr"), ("f_1%d.exr", "f_%d.exr")}:
            continue  # (the many-frame cases for a few pairs: naming every frame is slow)
        out = f"{d}/v.gif" if (dh, da) == (0, 3) else f"{d}/o_%d.png"
        args = out, dirs[dh] + hdr, frames, dirs[da] + aovs, inputs
        monkeypatch.setattr(capture, "_check_frame_files", fast)
        new = _outcome(*args)
        monkeypatch.setattr(capture, "_check_frame_files", every_frame)
        old = _outcome(*args)
        if new.startswith("refused") != old.startswith("refused"):
            differ.append((args[1], args[3], frames, new, old))
    assert differ == []


def _counting_listings(monkeypatch):
    """The names read from directories (os.listdir and os.scandir) while the test runs, counted."""
    read, listdir, scandir = [0], os.listdir, os.scandir

    def counted(entries):
        for e in entries:
            read[0] += 1
            yield e

    class Scan:
        def __init__(self, path="."):
            self.it = scandir(path)

        def __enter__(self):
            return counted(self.it)

        def __exit__(self, *exc):
            self.it.close()

        def __iter__(self):
            return counted(self.it)

    monkeypatch.setattr(os, "listdir", lambda path=".": (names := listdir(path)) and read.__setitem__(0, read[0] + len(names))
                        or names)
    monkeypatch.setattr(os, "scandir", Scan)
    return read


@pytest.mark.parametrize("frames", [1, 3, 20])
def test_a_few_frames_beside_many_files_are_checked_without_reading_them_all(tmp_path, monkeypatch, frames):
    """A short sequence into a directory of a long run's frames (a rerun of its first frames)
    read every name there (a million frames' names before one frame was rendered, where the
    check by every frame's name was under a millisecond): its frames are named instead."""
    for k in range(2000):
        (tmp_path / f"f_{k:04d}.png").write_bytes(b"")
    read = _counting_listings(monkeypatch)
    out = str(tmp_path / "f_%04d.png")
    assert capture.check_sequence_outputs(out, str(tmp_path / "f_%04d.exr"), frames) == "files"
    assert read[0] <= capture.LISTED_A_FRAME * frames + 1
    (tmp_path / f"f_{frames - 1:04d}.png").chmod(0o444)
    with pytest.raises(UserError, match="read-only"):
        capture.check_sequence_outputs(out, None, frames)


def test_the_frames_in_a_directory_that_cannot_be_listed_are_checked_by_name(tmp_path, monkeypatch):
    """A directory that cannot be read (mode -wx, not root: its files can be written, not
    listed) showed no frame there: a read-only frame's file or a directory of a frame's name was
    not refused (the render stopped at that frame); its frames are named instead."""
    (tmp_path / "f_0005.png").mkdir()

    def refused(path="."):
        raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(os, "listdir", refused)
    monkeypatch.setattr(os, "scandir", refused)
    with pytest.raises(UserError, match="is a directory"):
        capture.check_sequence_outputs(str(tmp_path / "f_%04d.png"), None, 10)


def test_two_patterns_may_share_a_frame_name_that_is_a_fifo(tmp_path, monkeypatch):
    """Two patterns meeting at a name that is a FIFO there (f_1%d.exr's frame 0 and f_%d.exr's
    frame 10: f_10.exr) both write into it, as two outputs of one frame may into one FIFO (and as
    naming every frame allowed): the arithmetic refused the first shared name without looking at
    it. The first shared name that is no stream is still refused (f_11.exr of 12 frames)."""
    os.mkfifo(tmp_path / "f_10.exr")
    out, hdr, aovs = (str(tmp_path / n) for n in ("o_%d.png", "f_1%d.exr", "f_%d.exr"))
    assert capture.check_sequence_outputs(out, hdr, 11, aovs) == "files"
    with pytest.raises(UserError, match=r"--aovs \S*f_11\.exr: the same file as --hdr \S*f_11\.exr"):
        capture.check_sequence_outputs(out, hdr, 12, aovs)
    monkeypatch.setattr(capture, "_check_frame_files",
                        functools.partial(_by_every_frame, known={}, same_file=outputs.same_file))
    assert capture.check_sequence_outputs(out, hdr, 11, aovs) == "files"
    assert (tmp_path / "f_10.exr").is_fifo() and sorted(p.name for p in tmp_path.iterdir()) == ["f_10.exr"]
