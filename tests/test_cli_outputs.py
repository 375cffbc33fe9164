"""Output paths and numeric flags: bad ones are refused up front (before rendering) in one line
with exit status 2; a write that fails is one line naming the path and the OS reason; the
outputs of one run land together or not at all (nothing half-written left behind)."""

from __future__ import annotations

import errno
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from app import ROOT, images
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


@pytest.mark.parametrize("args, needles", [
    (["--out", "o.png", "--frames", "0"], ["--frames", "below 1"]),
    (["--out", "o.png", "--frames", "-3"], ["--frames", "below 1"]),
])
def test_capture_frame_count(tmp_path, capsys, monkeypatch, args, needles):
    monkeypatch.chdir(tmp_path)
    refused(capsys, _capture(*args), *needles)
    assert list(tmp_path.iterdir()) == []


# -- 6-12: numbers -------------------------------------------------------------------------------

@pytest.mark.parametrize("args, needles", [
    (["--vpl-seed", "-1"], ["--vpl-seed", "below 0"]),
    (["--dome-lights", "-2"], ["--dome-lights", "below 0"]),
    (["--rsm-budget", "0"], ["--rsm-budget", "below 1"]),
    (["--exposure", "nan"], ["exposure", "finite"]),
    (["--exposure", "inf"], ["exposure", "finite"]),
    (["--exposure", "1e6"], ["exposure", "-30..30"]),
    (["--ao-radius", "inf"], ["ao_radius", "finite"]),
    (["--vpl-eps", "inf"], ["vpl_eps", "finite"]),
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
                                         (b"-Y 20000 +X 20000", "truncated"), (b"-Y 0 +X 4", "outside")])
def test_rgbe_header_is_checked_before_allocating(tmp_path, capsys, res, needle):
    p = tmp_path / "big.hdr"
    p.write_bytes(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n" + res + b"\n\x02\x02")
    with pytest.raises(ValueError, match=needle):
        images.read_rgbe(p)
    refused(capsys, ["compare", str(p), str(p)], "big.hdr", needle)
