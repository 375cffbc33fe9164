"""Ctrl-C in the first second of a command, while trimesh (or Mitsuba) imports, ends it as a
Ctrl-C later does: exit 130, nothing printed (app.interrupts)."""

from __future__ import annotations

import signal
import subprocess
import sys

import pytest

from app import ROOT
from app.interrupts import held

# A command whose SIGNAL (SIGINT, SIGTERM, ...) comes the moment module TARGET starts to import
# (signal.raise_signal runs the handler before it returns): where a Ctrl-C typed then lands, on
# any machine's speed.
CHILD = r"""
import signal, sys
from pathlib import Path

target, marker, sig = sys.argv[1], Path(sys.argv[2]), getattr(signal, sys.argv[3])

class InterruptAt:
    def find_spec(self, name, path=None, target_=None):
        if name == target and not marker.exists():
            marker.write_text(name)
            signal.raise_signal(sig)
        return None

sys.meta_path.insert(0, InterruptAt())
from app.cli import main
sys.exit(main(sys.argv[4:]))
"""


def interrupted(tmp_path, target: str, *argv: str, sig: str = "SIGINT") -> subprocess.CompletedProcess:
    marker = tmp_path / "interrupted"
    r = subprocess.run([sys.executable, "-c", CHILD, target, str(marker), sig, *argv], capture_output=True, text=True,
                       timeout=300, cwd=ROOT)
    assert marker.exists(), f"{target} was not imported: nothing interrupted ({r.stderr[-2000:]})"
    return r


def test_ctrl_c_while_trimesh_imports_ends_the_command(tmp_path):
    """trimesh imports scipy.spatial inside `try: ... except BaseException`: a Ctrl-C there was
    taken for a missing scipy and `radiance info cornell` went on and printed the scene (exit 0)."""
    r = interrupted(tmp_path, "scipy.spatial", "info", "cornell")
    assert (r.returncode, r.stdout, r.stderr) == (130, "", "")


@pytest.mark.parametrize("sig, status", [("SIGTERM", 143), ("SIGHUP", 129)])
def test_sigterm_while_trimesh_imports_ends_the_command(tmp_path, sig, status):
    """SIGTERM / SIGHUP end a command by SystemExit (app.cli): trimesh's `except BaseException`
    took it for a missing scipy as it took a Ctrl-C, and `radiance info cornell` printed the
    scene (exit 0)."""
    r = interrupted(tmp_path, "scipy.spatial", "info", "cornell", sig=sig)
    assert (r.returncode, r.stdout, r.stderr) == (status, "", "")


def test_sigterm_while_mitsuba_imports_ends_the_command(tmp_path):
    """A SIGTERM while drjit's extension starts was a NameError's traceback (exit 1)."""
    pytest.importorskip("mitsuba")
    out = tmp_path / "ref.npy"
    r = interrupted(tmp_path, "drjit.llvm", "reference", "cornell", "--out", str(out), "--spp", "1", "--width", "32",
                    "--height", "24", "--quiet", sig="SIGTERM")
    assert (r.returncode, r.stdout, r.stderr) == (143, "", ""), r.stderr[-2000:]
    assert not out.exists()


def test_ctrl_c_while_mitsuba_imports_ends_the_command(tmp_path):
    """A Ctrl-C while drjit's extension starts was a NameError's traceback (exit 1), and in
    Mitsuba's own extension an abort (exit 134)."""
    pytest.importorskip("mitsuba")
    for target in ("drjit.llvm", "mitsuba.python"):
        (tmp_path / "interrupted").unlink(missing_ok=True)
        out = tmp_path / "ref.npy"
        r = interrupted(tmp_path, target, "reference", "cornell", "--out", str(out), "--spp", "1", "--width", "32",
                        "--height", "24", "--quiet")
        assert (r.returncode, r.stdout, r.stderr) == (130, "", ""), (target, r.stderr[-2000:])
        assert not out.exists()


def test_held_raises_after_the_block():
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    ran = []
    with pytest.raises(KeyboardInterrupt):
        with held():
            signal.raise_signal(signal.SIGINT)
            ran.append("on")  # the block goes on to its end
    assert ran == ["on"] and signal.getsignal(signal.SIGINT) is signal.default_int_handler
    with held():  # no Ctrl-C: nothing raised
        pass
    # a handler of the program's own is left to do its work
    seen = []
    old = signal.signal(signal.SIGINT, lambda *a: seen.append(1))
    try:
        with held():
            signal.raise_signal(signal.SIGINT)
        assert seen == [1]
    finally:
        signal.signal(signal.SIGINT, old)


def test_a_second_ctrl_c_in_held_stops_the_block_at_once():
    """An import that hangs (a slow disk) could not be stopped: every Ctrl-C was held until it
    ended. The second is raised where the block is; where the block catches it, as trimesh's
    imports catch BaseException, the block's end raises it all the same."""
    ran, caught = [], []
    with pytest.raises(KeyboardInterrupt):
        with held():
            signal.raise_signal(signal.SIGINT)
            ran.append("after the first")
            signal.raise_signal(signal.SIGINT)
            ran.append("after the second")
    assert ran == ["after the first"] and signal.getsignal(signal.SIGINT) is signal.default_int_handler
    with pytest.raises(KeyboardInterrupt):
        with held():
            signal.raise_signal(signal.SIGINT)
            try:
                signal.raise_signal(signal.SIGINT)
            except BaseException:  # (trimesh: taken for a missing module)
                caught.append(1)
    assert caught == [1] and signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_held_holds_sigterm_where_it_unwinds():
    """SIGTERM with app.cli's handler (`terminated`) is held as Ctrl-C is, the second raised at
    once; with Python's default (a process killed at once) it is left alone."""
    from app.interrupts import terminated

    old = signal.signal(signal.SIGTERM, terminated)
    try:
        ran, caught = [], []
        with pytest.raises(SystemExit) as e:
            with held():
                signal.raise_signal(signal.SIGTERM)
                ran.append("on")
                try:
                    signal.raise_signal(signal.SIGTERM)
                except BaseException:  # (trimesh: taken for a missing module)
                    caught.append(1)
        assert (e.value.code, ran, caught) == (143, ["on"], [1])
        assert signal.getsignal(signal.SIGTERM) is terminated
    finally:
        signal.signal(signal.SIGTERM, old)
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    with held():
        assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL


def test_sigterm_mid_capture_removes_the_temporary_files(tmp_path):
    """SIGTERM (`timeout`, a job's end) while a sequence renders: exit 143, and none of the
    temporary frames it had written beside their targets left (the signal killed the process at
    once: 145 hidden .h_N.npy.*.npy files stayed)."""
    import os
    import time

    p = subprocess.Popen([sys.executable, "-m", "app", "capture", "cornell", "--width", "32", "--height", "24",
                          "--frames", "3000", "--out", str(tmp_path / "v.gif"), "--hdr", str(tmp_path / "h_%d.npy")],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        while not any(n.startswith(".h_") for n in os.listdir(tmp_path)) and p.poll() is None:
            time.sleep(0.05)  # till the first frame's temporary file is there
        p.send_signal(signal.SIGTERM)
        out, err = p.communicate(timeout=120)
    finally:
        p.kill()
    assert (p.returncode, err) == (143, "")
    assert os.listdir(tmp_path) == []


def test_main_sets_the_termination_handlers_for_its_run_only(monkeypatch, capsys):
    """main() sets `terminated` for SIGTERM and SIGHUP while it runs and puts the handlers back
    (tests call it in-process), an error's exit too; one the program set, or SIG_IGN (nohup),
    it leaves."""
    import app.cli as cli
    from app.interrupts import terminated

    seen = []
    monkeypatch.setattr(cli, "_dispatch", lambda a: seen.append((signal.getsignal(signal.SIGTERM),
                                                                   signal.getsignal(signal.SIGHUP))) or 0)
    assert cli.main(["info", "cornell"]) == 0
    assert cli.main(["--no-such-flag"]) == 2
    with pytest.raises(SystemExit):
        cli.main(["--help"])
    assert signal.getsignal(signal.SIGTERM) is signal.getsignal(signal.SIGHUP) is signal.SIG_DFL
    own = signal.signal(signal.SIGTERM, lambda *a: None)
    old_hup = signal.signal(signal.SIGHUP, signal.SIG_IGN)
    try:
        mine = signal.getsignal(signal.SIGTERM)
        assert cli.main(["info", "cornell"]) == 0
        assert (signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGHUP)) == (mine, signal.SIG_IGN)
    finally:
        signal.signal(signal.SIGTERM, own)
        signal.signal(signal.SIGHUP, old_hup)
    assert seen == [(terminated, terminated), (mine, signal.SIG_IGN)]


# A sequence whose first signal (FIRST) comes as its third frame's radiance is written, and a
# second (SECOND) as the clean-up that the first started removes its first temporary file: where
# a second Ctrl-C typed (or a second `kill`) lands while the files go, on any machine's speed.
TWICE = r"""
import signal, sys
from pathlib import Path

from app import images

first, second = getattr(signal, sys.argv[1]), getattr(signal, sys.argv[2])
real_write, real_unlink, state = images.write_radiance, Path.unlink, {"frames": 0, "sent": 0}

def write_radiance(path, img):
    real_write(path, img)
    state["frames"] += 1
    if state["frames"] == 3:
        state["sent"] = 1
        signal.raise_signal(first)

def unlink(self, *a, **kw):
    if state["sent"] == 1:
        state["sent"] = 2
        signal.raise_signal(second)
    return real_unlink(self, *a, **kw)

images.write_radiance, Path.unlink = write_radiance, unlink
from app.cli import main
sys.exit(main(sys.argv[3:]))
"""


@pytest.mark.parametrize("first, second, status", [("SIGTERM", "SIGINT", 143), ("SIGINT", "SIGINT", 130),
                                                   ("SIGINT", "SIGTERM", 130)])
def test_a_second_signal_during_the_clean_up_leaves_no_file(tmp_path, first, second, status):
    """A second signal while the first one's clean-up removed the run's temporary files stopped
    the clean-up there: the frames it had not reached stayed, hidden (.f_0.png.*.png, ...), and
    the exit status was the second's. Now it waits for the clean-up (Outputs.discard,
    interrupts.deferred) and is dropped: the first one's status, nothing printed, nothing left."""
    r = subprocess.run([sys.executable, "-c", TWICE, first, second, "capture", "cornell", "--width", "32",
                        "--height", "24", "--frames", "6", "--out", str(tmp_path / "f_%d.png"),
                        "--hdr", str(tmp_path / "h_%d.npy")], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert (r.returncode, r.stdout, r.stderr) == (status, "", ""), r.stderr[-2000:]
    assert sorted(tmp_path.iterdir()) == []


def test_deferred_holds_signals_till_the_block_ends():
    """interrupts.deferred: a Ctrl-C in the block waits for its end, then is raised (raise_after)
    or dropped; the handlers are put back; a handler of the program's own is left to work."""
    from app.interrupts import deferred

    ran = []
    with pytest.raises(KeyboardInterrupt):
        with deferred(raise_after=True):
            signal.raise_signal(signal.SIGINT)
            signal.raise_signal(signal.SIGINT)
            ran.append("on")
    with deferred(raise_after=False):
        signal.raise_signal(signal.SIGINT)
        ran.append("dropped")
    assert ran == ["on", "dropped"] and signal.getsignal(signal.SIGINT) is signal.default_int_handler
    seen = []
    old = signal.signal(signal.SIGINT, lambda *a: seen.append(1))
    try:
        with deferred(raise_after=True):
            signal.raise_signal(signal.SIGINT)
        assert seen == [1]
    finally:
        signal.signal(signal.SIGINT, old)


def test_a_ctrl_c_while_a_failed_writes_files_go_is_not_lost(tmp_path, monkeypatch):
    """A write that fails (a UserError the viewer's write_file catches, shows, and goes on after)
    and a Ctrl-C while its temporary file is removed: the Ctrl-C was dropped, as if the error
    ended the command (the viewer went on, the Ctrl-C lost). Now it comes after the clean-up, a
    KeyboardInterrupt over the error, and nothing is left."""
    from pathlib import Path

    from app import outputs
    from app.errors import UserError

    real_unlink, sent = Path.unlink, []

    def unlink(self, *a, **kw):
        if not sent:
            sent.append(self)
            signal.raise_signal(signal.SIGINT)
        return real_unlink(self, *a, **kw)

    with pytest.raises(KeyboardInterrupt):
        try:
            with outputs.Outputs() as outs, outs.writing(tmp_path / "x.json") as tmp:
                Path(tmp).write_text("{}")
                monkeypatch.setattr(Path, "unlink", unlink)
                raise UserError("x.json: cannot write (No space left on device)")
        except UserError:
            pass  # (what the viewer does with it: a line in its panel)
    assert sent and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("block", ["held", "deferred"])
@pytest.mark.parametrize("when, sig, raised", [("set", "SIGTERM", SystemExit), ("put back", "SIGINT", KeyboardInterrupt)])
def test_a_signal_while_a_block_sets_its_handlers_leaves_none_of_them(monkeypatch, block, when, sig, raised):
    """A SIGTERM that came after held's or deferred's handler for SIGINT was set and before its
    own was, or a Ctrl-C just after SIGINT's handler was put back and before SIGTERM's was: its
    exception ended the setting there and left a handler of the block's in place for good (every
    Ctrl-C, or SIGTERM, after it did nothing). Now all are set all the same: the signal ends the
    block, and SIGINT and SIGTERM have their handlers again."""
    from app import interrupts
    from app.interrupts import terminated

    real, fired = signal.signal, []

    def setting(s, handler):
        old = real(s, handler)
        if s == signal.SIGINT and (handler is signal.default_int_handler) == (when == "put back") and not fired:
            fired.append(s)
            signal.raise_signal(getattr(signal, sig))  # (its handler runs here)
        return old

    old_term = real(signal.SIGTERM, terminated)
    try:
        monkeypatch.setattr(signal, "signal", setting)
        with pytest.raises(raised):
            with getattr(interrupts, block)(*(() if block == "held" else (True,))):
                pass
        monkeypatch.undo()
        assert fired
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
        assert signal.getsignal(signal.SIGTERM) is terminated
    finally:
        real(signal.SIGINT, signal.default_int_handler)
        real(signal.SIGTERM, old_term)


@pytest.mark.parametrize("first", ["e.png", "m.json"])
def test_a_ctrl_c_during_a_rename_rolls_the_whole_set_back(tmp_path, monkeypatch, capsys, first):
    """A Ctrl-C that comes while commit renames a file onto its target runs as that rename
    returns, before the target was counted as landed: the roll-back left that file in place, the
    other output not written (exit 130, half a set), or an earlier file moved aside gone. Now the
    signal waits for the renames, then all of them are rolled back: the earlier file as it was,
    nothing new, nothing hidden left."""
    import os
    from pathlib import Path

    import numpy as np

    from app import images
    from app.cli import main

    monkeypatch.chdir(tmp_path)
    images.write_png("A.png", np.full((8, 8, 3), 100, np.uint8))
    images.write_png("B.png", np.full((8, 8, 3), 110, np.uint8))
    Path("m.json").write_text("an earlier run's")
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    real, sent = os.replace, []

    def replace(src, dst, *a, **kw):
        real(src, dst, *a, **kw)
        if not sent and Path(dst).name == first:
            sent.append(dst)
            signal.raise_signal(signal.SIGINT)  # (its handler runs here, as after the system call)

    monkeypatch.setattr(os, "replace", replace)
    assert main(["compare", "A.png", "B.png", "--out", "e.png", "--json", "m.json"]) == 130
    assert sent and {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


@pytest.mark.parametrize("n", range(4))
def test_a_ctrl_c_as_a_temporary_file_is_made_leaves_none(tmp_path, monkeypatch, n):
    """A Ctrl-C that comes while mkstemp makes a file (the check's probe, an output's temporary
    file) runs as it returns, before the file was counted or removed: it stayed, hidden
    (.e.png.XXXXXXXX.png). Now it comes once the file is counted (or gone): exit 130, nothing left.
    n: which of the run's mkstemp calls (two probes, two temporary files)."""
    import tempfile
    from pathlib import Path

    import numpy as np

    from app import images
    from app.cli import main

    monkeypatch.chdir(tmp_path)
    images.write_png("A.png", np.full((8, 8, 3), 100, np.uint8))
    images.write_png("B.png", np.full((8, 8, 3), 110, np.uint8))
    before = sorted(tmp_path.iterdir())
    real, calls = tempfile.mkstemp, []

    def mkstemp(*a, **kw):
        made = real(*a, **kw)
        calls.append(made[1])
        if len(calls) == n + 1:
            signal.raise_signal(signal.SIGINT)
        return made

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    assert main(["compare", "A.png", "B.png", "--out", "e.png", "--json", "m.json"]) == 130
    assert len(calls) == n + 1 and sorted(tmp_path.iterdir()) == before


def test_a_ctrl_c_as_a_directory_is_made_leaves_none(tmp_path, monkeypatch):
    """Outputs.directory (capture --buffers DIR's): a Ctrl-C as mkdir returned, before the
    directory was counted, left it after the run. Now it is removed with the rest."""
    from pathlib import Path

    from app import outputs

    real, sent = Path.mkdir, []

    def mkdir(self, *a, **kw):
        real(self, *a, **kw)
        if not sent:
            sent.append(self)
            signal.raise_signal(signal.SIGINT)

    monkeypatch.setattr(Path, "mkdir", mkdir)
    with pytest.raises(KeyboardInterrupt):
        with outputs.Outputs() as outs:
            outs.directory(tmp_path / "a" / "b", "--buffers")
    assert sent and list(tmp_path.iterdir()) == []
