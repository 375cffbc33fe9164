"""`radiance bench`: its JSON schema, the timer-query garbage detection, the camera path, the
tables and plot, and that a long run does not grow the process."""

from __future__ import annotations

import ast
import copy
import dataclasses
import itertools
import json
import io
import math
import os
import shlex
import sys
from pathlib import Path

import numpy as np
import pytest

from app import ROOT, bench
from app.cli import main
from app.errors import UserError
from app.scene import load_scene
from app.settings import Settings
from app.timing import PassTimer, calibration_problem, query_problem, trial_problem

GARBAGE = 4294967295


# -- timer queries ---------------------------------------------------------------------------

def test_query_problem_spots_garbage():
    wall = 0.120
    good = {"gbuffer": 5_000_000, "shadow": 20, "direct": 80_000_000, "tonemap": 3_000_000}
    assert query_problem(good, wall) is None
    assert "sentinel" in query_problem({n: GARBAGE for n in good}, wall)  # llvmpipe's answer
    assert "sentinel" in query_problem({**good, "direct": GARBAGE}, wall)
    assert "sentinel" in query_problem({**good, "direct": 2 ** 64 - 1}, wall)
    assert "negative" in query_problem({**good, "shadow": -5}, wall)
    assert "all zero" in query_problem({n: 0 for n in good}, wall)
    assert "exactly" in query_problem({n: 10_000_000 for n in good}, wall)
    assert "sum to" in query_problem({**good, "direct": 400_000_000}, wall)  # more GPU time than the frame
    assert "not an integer" in query_problem({**good, "direct": None}, wall)
    fenced = {"gbuffer": 0.0055, "shadow": 0.0001, "direct": 0.081, "tonemap": 0.0031}
    assert calibration_problem(good, fenced, wall) is None
    assert "fenced CPU clock" in calibration_problem({**good, "gbuffer": 20_000_000}, fenced, wall)
    # far below the fenced time is fine: a pass may spend its time on the CPU
    assert calibration_problem({**good, "direct": 1_000_000}, fenced, wall) is None
    # a pass's work moved into the next one (llvmpipe without fences)
    fenced_q = {n: v * 1e-9 for n, v in good.items()}
    assert "unfenced" in trial_problem({**good, "direct": 8_000_000, "tonemap": 75_000_000}, wall, fenced_q)
    assert trial_problem(good, wall, fenced_q) is None
    # passes that drew nothing when fenced get time once the fences are gone (llvmpipe: 0.1-1 ms each)
    idle = {**good, "rsm": 15_000, "vpl": 9_000}
    idle_q = {n: v * 1e-9 for n, v in idle.items()}
    assert "pass rsm: query said 0.380 ms unfenced, 0.015 ms fenced" in trial_problem(
        {**idle, "rsm": 380_000, "vpl": 380_000}, wall, idle_q)
    assert trial_problem({**idle, "rsm": 40_000, "vpl": 2_000}, wall, idle_q) is None  # jitter of microseconds


class FakeQuery:
    def __init__(self, answer):
        self.answer = answer
        self.elapsed = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.elapsed = self.answer()


class FakeCtx:
    """Queries answer `answer(name)`; finish() counts calls."""

    def __init__(self, answer):
        self.answer = answer
        self.finishes = 0
        self.made = 0

    def query(self, time=False):
        self.made += 1
        return FakeQuery(self.answer)

    def finish(self):
        self.finishes += 1


class FakePass:
    def execute(self):
        pass


class FakeFrame:
    settling_frames = 1  # (app.frame.Frame's: the frames of one-off work, bench's warm-up note)

    def __init__(self):
        self.passes = {"gbuffer": FakePass(), "direct": FakePass(), "tonemap": FakePass()}

    def render(self):
        for p in self.passes.values():
            p.execute()


class FakeClock:
    """Each read advances 10 ms: every pass takes 10 ms of CPU time."""

    def __init__(self):
        self.t = 0.0

    def __call__(self):
        self.t += 0.010
        return self.t


def _run(timer, frame, warmup, frames):
    timer.start_run()
    out = []
    for k in range(warmup + frames):
        if k == warmup:
            timer.decide()
        cal = None if k >= warmup else "trial" if (k == warmup - 1 and warmup > 1) else "fenced"
        timer.begin_frame(calibrate=cal)
        frame.render()
        out.append(timer.end_frame())
    return out


def test_timer_falls_back_to_fences_on_garbage():
    ctx = FakeCtx(lambda: GARBAGE)
    timer = PassTimer(ctx, "auto", clock=FakeClock())
    frame = FakeFrame()
    timer.attach(frame)
    timer.attach(frame)  # idempotent
    out = _run(timer, frame, warmup=3, frames=4)
    assert timer.method == "cpu_fence" and "4294967295" in timer.reason
    assert [ft.method for ft in out[3:]] == ["cpu_fence"] * 4
    assert all(abs(ft.pass_s["direct"] - 0.010) < 1e-9 for ft in out[3:])
    assert ctx.made == 3  # one query per pass, reused


def test_timer_keeps_believable_queries():
    ticks = itertools.count()
    ctx = FakeCtx(lambda: 9_000_000 + next(ticks))  # 9 ms per pass, under the fake clock's 10 ms
    timer = PassTimer(ctx, "auto", clock=FakeClock())
    frame = FakeFrame()
    timer.attach(frame)
    out = _run(timer, frame, warmup=3, frames=2)
    assert timer.method == "gl_query", timer.reason
    assert [ft.method for ft in out[3:]] == ["gl_query"] * 2
    assert out[-1].pass_s["direct"] == pytest.approx(0.009, rel=1e-4)
    # no warm-up: nothing to check the queries against, so fences
    timer2 = PassTimer(FakeCtx(lambda: 9_000_000), "auto", clock=FakeClock())
    timer2.attach(frame)
    out = _run(timer2, frame, warmup=0, frames=1)
    assert out[0].method == "cpu_fence" and "warm-up" in timer2.reason


def test_timer_switches_when_queries_turn_bad_mid_run():
    answers = iter([9_000_000 + k for k in range(9)] + [GARBAGE] * 100)
    timer = PassTimer(FakeCtx(lambda: next(answers)), "auto", clock=FakeClock())
    frame = FakeFrame()
    timer.attach(frame)
    out = _run(timer, frame, warmup=2, frames=3)
    assert [ft.method for ft in out[2:]] == ["gl_query", "cpu_unfenced", "cpu_fence"]


def test_timer_decides_by_the_last_fenced_frame_and_the_unfenced_trial():
    """Of the warm-up frames the last fenced one decides (llvmpipe's first query of a new Frame
    is the all-ones sentinel: an earlier bad frame is forgiven, so queries are used), and an
    unfenced trial whose passes moved their work into another (believable with fences, not
    without) makes the run use fences."""
    good = [9_000_000 + k for k in range(6)]
    answers = iter([GARBAGE] * 3 + good + [8_000_000 + k for k in range(6)])
    timer = PassTimer(FakeCtx(lambda: next(answers)), "auto", clock=FakeClock())
    frame = FakeFrame()
    timer.attach(frame)
    out = _run(timer, frame, warmup=4, frames=1)  # fenced, fenced, fenced, trial
    assert timer.method == "gl_query" and "in 2 of 3 warm-up frames" in timer.reason, timer.reason
    assert out[-1].method == "gl_query"
    moved = [1_000_000, 9_000_000, 17_000_000]  # gbuffer's 9 ms (fenced) mostly in tonemap's
    answers = iter(good + moved)
    timer, frame = PassTimer(FakeCtx(lambda: next(answers)), "auto", clock=FakeClock()), FakeFrame()
    timer.attach(frame)
    out = _run(timer, frame, warmup=3, frames=1)  # fenced, fenced, trial
    assert timer.method == "cpu_fence" and "without fences" in timer.reason, timer.reason
    assert out[-1].method == "cpu_fence"


def test_queries_of_nanoseconds_in_a_long_frame_are_garbage():
    """Passes summing to under a thousandth of a frame of more than 5 ms: a driver that answers
    (nearly) zero, not the GPU's time."""
    assert "all zero" in query_problem({"gbuffer": 20_000, "direct": 30_000, "tonemap": 40_000}, 0.120)
    assert query_problem({"gbuffer": 20_000, "direct": 30_000, "tonemap": 40_000}, 0.004) is None


def test_forced_queries_forgive_the_warm_up_and_refuse_garbage_in_one_line():
    """--timer gl_query: llvmpipe answers the all-ones sentinel for a new Frame's first queries,
    which the warm-up absorbs; garbage in a measured frame is the user's one-line error."""
    answers = iter([GARBAGE] * 3 + [9_000_000 + k for k in range(6)] + [GARBAGE] * 3)
    timer = PassTimer(FakeCtx(lambda: next(answers)), "gl_query", clock=FakeClock())
    frame = FakeFrame()
    timer.attach(frame)
    out = _run(timer, frame, warmup=1, frames=2)
    assert [ft.method for ft in out] == ["cpu_unfenced", "gl_query", "gl_query"]
    with pytest.raises(UserError, match="--timer gl_query: GL timer queries are not believable here"):
        _run(timer, frame, warmup=0, frames=1)


@pytest.mark.parametrize("case", ["queries everywhere", "the second refuses", "the first refuses", "the second mid-run"])
def test_a_report_times_every_run_one_way(case, monkeypatch):
    """--timer auto decided per run, and a sweep's report mixed GL timer queries and fences (seen
    on llvmpipe at 128x96, --no-indirect), whose per-pass times do not compare. Now the first run
    that refuses the queries, at its warm-up or mid-run, fences every run of the report, and the
    runs timed with queries before it are measured again. Fake queries, one answer per run."""
    from app import frame as frame_module

    ticks = itertools.count()

    def good():
        return 9_000_000 + next(ticks)  # 9 ms per pass, under the fake clock's 10 ms

    def mid_run():  # believable through the warm-up (3 frames of 3 passes) and a measured frame
        return good() if next(asked) < 12 else GARBAGE

    answers = {"queries everywhere": (good, good), "the second refuses": (good, lambda: GARBAGE),
               "the first refuses": (lambda: GARBAGE, good), "the second mid-run": (good, mid_run)}[case]
    asked, now, made, read = itertools.count(), {}, [], []

    class Frame(FakeFrame):  # app.frame.Frame for run_one: run k's queries answer answers[k]
        def __init__(self, ctx, scene, settings):
            super().__init__()
            k = [16, 32].index(settings.vpls)
            made.append(k)
            now["answer"] = answers[k]
            self.counters = {"rsm_rendered": 0, "shadow_rendered": 0}

        def render(self, camera=None, time_s=0.0):
            super().render()

        def release(self):
            pass

    def answer():
        read.append(made[-1])
        return now["answer"]()

    ctx = FakeCtx(answer)
    ctx.info = {}
    monkeypatch.setattr(frame_module, "Frame", Frame)
    report = bench.run_bench(ctx, ["cornell"], Settings(width=64, height=36), [("vpls", [16, 32])], frames=3,
                             warmup=3, progress=False, timer=PassTimer(ctx, "auto", clock=FakeClock()))
    runs, t = report["runs"], report["timer"]
    assert [r["label"] for r in runs] == ["vpls=16", "vpls=32"]  # in the sweep's order, whatever ran again
    method = "gl_query" if case == "queries everywhere" else "cpu_fence"
    assert [r["timer_method"] for r in runs] == [[method] * 3] * 2, [r["timer_method"] for r in runs]
    assert t["method"] == method and t["methods_used"] == [method] and t["requested"] == "auto"
    assert bench.validate_report(report) == []
    if case == "queries everywhere":
        assert made == [0, 1] and t["reason"].endswith("(the first run; those of the other 1 agreed too)")
    elif case == "the first refuses":
        assert made == [0, 1] and 1 not in read  # the second run is fenced without checking its queries
        assert t["reason"].startswith("GL timer queries are not believable here: pass gbuffer: query returned 4294967295 ns")
        assert t["reason"].endswith("(run cornell vpls=16); every run is timed with fences")
        assert runs[1]["timer"]["reason"] == t["reason"]
    elif case == "the second refuses":
        assert made == [0, 1, 0]  # the first run again, fenced
        assert t["reason"].endswith("(run cornell vpls=32); every run is timed with fences; "
                                    "the 1 run timed with queries so far measured again"), t["reason"]
    else:
        assert made == [0, 1, 0, 1]  # both again: the second's own frames were timed both ways
        assert t["reason"].startswith("GL timer queries turned unbelievable mid-run: ")
        assert t["reason"].endswith("the 2 runs timed with queries so far measured again"), t["reason"]


# -- the command and its JSON ----------------------------------------------------------------------

def test_the_markdown_command_runs_again_as_it_stands(tmp_path):
    """The Markdown's `Command:` line joined the arguments with spaces: a scene or output path with
    a space in it (`radiance bench "my scenes/box.obj"`) read back as two words. It is
    shell-quoted now: split as a shell would, it is the command that ran."""
    import shlex

    d = tmp_path / "my scenes"
    d.mkdir()
    argv = ["bench", "cornell", "--frames", "1", "--warmup", "0", "--width", "32", "--height", "24",
            "--json", str(d / "b.json"), "--markdown", str(d / "it's.md"), "--no-progress"]
    assert main(argv) == 0
    line = next(x for x in (d / "it's.md").read_text().splitlines() if x.startswith("Command: "))
    assert line.startswith("Command: `") and line.endswith("`")
    assert shlex.split(_code_span_text(line[len("Command: "):])) == ["radiance", *argv]
    # a backtick in an argument, and two in a row (the fence of two closed at the path's own two)
    report = json.loads((d / "b.json").read_text())
    for name in ("a`b.md", "a``b.md", "`a.md"):
        command = ["radiance", *argv[:-2], str(d / name), "--no-progress"]
        line = next(x for x in bench.markdown_report({**report, "command": command}).splitlines()
                    if x.startswith("Command: "))
        assert shlex.split(_code_span_text(line[len("Command: "):])) == command, line


def test_the_markdown_command_is_one_line_whatever_its_arguments_hold(tmp_path):
    """A path with a newline in it (`radiance bench $'a\\nb.toml'`) broke the `Command:` line in
    two: shlex quotes the newline as it is. Such a word is ANSI-C quoted now (`$'a\\nb'`): the
    line is one, and bash reads it back as the command that ran."""
    import subprocess

    d = tmp_path / "two\nlines"
    d.mkdir()
    argv = ["bench", "cornell", "--frames", "1", "--warmup", "0", "--width", "32", "--height", "24",
            "--json", str(d / "b.json"), "--markdown", str(d / "tab\there's.md"), "--no-progress"]
    assert main(argv) == 0
    text = (d / "tab\there's.md").read_text()
    line = next(x for x in text.splitlines() if x.startswith("Command: "))
    assert line.startswith("Command: `") and line.endswith("`"), line
    report = json.loads((d / "b.json").read_text())
    for command in (["radiance", *argv], ["radiance", "bench", "e\x1b\u2028\x85\\'.toml", "--no-progress"]):
        line = next(x for x in bench.markdown_report({**report, "command": command}).splitlines()
                    if x.startswith("Command: "))
        words = _code_span_text(line[len("Command: "):])
        show = "import sys; sys.stdout.buffer.write(repr(sys.argv[1:]).encode())"
        read = subprocess.run(["bash", "-c", f"{sys.executable} -c {shlex.quote(show)} {words.split(' ', 1)[1]}"],
                              capture_output=True, env={**os.environ, "LC_ALL": "C.UTF-8"}, timeout=60)
        assert ast.literal_eval(read.stdout.decode()) == command[1:], (line, read)


def _code_span_text(span: str) -> str:
    """What a Markdown reader shows of the code span `span` (CommonMark: the opening run of
    backticks closes at the next run of the same length; one space inside each end stripped
    where both are there); AssertionError where `span` is not one code span."""
    import re

    n = len(span) - len(span.lstrip("`"))
    assert n, span
    closing = next(m for m in re.finditer("`+", span[n:]) if len(m.group()) == n)
    assert n + closing.end() == len(span), f"the code span ends early: {span}"
    inner = span[n:n + closing.start()]
    return inner[1:-1] if len(inner) > 2 and inner[0] == inner[-1] == " " and inner.strip() else inner


@pytest.mark.parametrize("scene, warmup, need", [("MCGUIRE", 1, 2), ("MCGUIRE", 0, 2), ("MCGUIRE", 2, None),
                                                 ("cornell", 0, 1), ("cornell", 1, None)])
def test_a_warmup_too_short_for_a_runs_one_off_frames_is_said(scene, warmup, need, capsys):
    """`bench --warmup 1` of an area-lit scene measured a second frame ~3x the others (320x180 on
    llvmpipe: 345 ms, then 107) without a word: the soft area shadows' depth ranges are made the
    frame after their maps (a frame rendered once does not pay for them). A warm-up shorter than
    a run's one-off frames (Frame.settling_frames: the first, and that one) is said in a line."""
    if scene == "MCGUIRE":
        scene = str(ROOT / "tests" / "data" / "cornell-original" / "CornellBox-Original.obj")
    assert main(["bench", scene, "--frames", "1", "--warmup", str(warmup), "--width", "32", "--height", "24",
                 "--no-progress"]) == 0
    notes = [x for x in capsys.readouterr().out.splitlines() if x.startswith("note: ")]
    assert notes == ([] if need is None else [bench.warmup_note(warmup, need)])
    if need is not None:
        assert f"--warmup {need} or more leaves it out" in notes[0]
        assert ("depth ranges of the soft area shadows" in notes[0]) == (need == 2)
        assert ("first frame renders" in notes[0]) == (warmup == 0)


def test_bench_cornell_json_follows_the_schema(tmp_path, capsys):
    out = tmp_path / "b.json"
    argv = ["bench", "cornell", "--frames", "3", "--json", str(out), "--no-progress"]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "timer:" in printed and ("GL timer queries" in printed or "fenced CPU clock" in printed)
    # the pool with the lights still: no light, no tile, no map
    assert "RSM lights/frame  0.00  RSM tiles/frame  0.00  shadow maps/frame   0.00" in printed
    # p95 and p99 of 3 frames lie between the two slowest: marked, with the note once
    assert "* p99 " in printed and "* FPS " in printed
    assert printed.count(bench.TAIL_NOTE) == 1 and bench.TAIL_NOTE.startswith("* p95 of 20 frames or fewer")
    d = json.loads(out.read_text())
    assert bench.validate_report(d) == []
    assert d["command"] == ["radiance", *argv]  # what was run, also through main() or python -m app
    md = bench.markdown_report(d)
    assert f"Command: `radiance {' '.join(argv)}`" in md
    st = d["runs"][0]["stats"]  # the JSON keeps numpy's numbers; the table marks them
    assert f"| {st['p95']:.1f}\\* | {st['p99']:.1f}\\* |" in md and "\n\\* p95 of 20 frames or fewer" in md
    for frames, marks in ((20, 2), (21, 1), (100, 1), (101, 0)):
        many = {**d, "runs": [{**d["runs"][0], "frames": frames}]}
        assert bench.markdown_report(many).count("\\*") == marks + (marks > 0), frames
        assert bench.summary_line(many["runs"][0]).count("*") == marks, frames
    run = d["runs"][0]
    assert run["scene"] == "cornell" and run["resolution"] == [640, 360] and len(run["frame_ms"]) == 3
    assert {"gbuffer", "shadow", "rsm", "vpl", "direct", "light_cull"} <= set(run["pass_ms"])
    direct = np.asarray(run["pass_ms"]["direct"])
    assert run["pass_stats"]["direct"] == pytest.approx(
        {"mean": direct.mean(), "median": np.median(direct), "p95": np.percentile(direct, 95),
         "p99": np.percentile(direct, 99), "min": direct.min(), "max": direct.max()})  # no "fps" of a pass
    assert d["gl"]["renderer"] and d["machine"]["cores"] >= 1
    assert d["rss_mb"]["end"] > 0
    # the check notices what is wrong
    broken = copy.deepcopy(d)
    del broken["runs"][0]["frame_ms"][0]
    broken["runs"][0]["pass_ms"]["direct"] = "fast"
    del broken["gl"]["renderer"]
    problems = bench.validate_report(broken)
    assert any("frame_ms" in p for p in problems) and any("pass_ms.direct" in p for p in problems)
    assert any("gl.renderer" in p for p in problems)


def test_no_progress_bar_goes_into_a_log(tmp_path, capsys):
    """A stderr that is no terminal (`2> log`, a pipe) gets no progress bar, as capture's and
    reference's do not: the bar's every redraw went into the log, hundreds of \\r-joined lines."""
    assert main(["bench", "cornell", "--frames", "2", "--warmup", "1", "--width", "64", "--height", "48",
                 "--timer", "cpu_fence"]) == 0
    out, err = capsys.readouterr()
    assert "frame/s" not in err and "%|" not in err, err[-300:]
    assert "cornell    default" in out


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_a_terminal_gets_the_progress_bar_by_the_rule_capture_and_reference_share(monkeypatch, capsys):
    """One rule for bench's, capture's and reference's bars (outputs.progress_bar; it was written
    out in each): on stderr where it is a terminal, unless --no-progress; none in a log."""
    from app import outputs

    for stream, progress, shown in ((_Terminal(), True, True), (_Terminal(), False, False), (io.StringIO(), True, False)):
        monkeypatch.setattr(sys, "stderr", stream)
        for _ in outputs.progress_bar(range(3), progress, desc="samples"):
            pass
        assert ("3/3" in stream.getvalue()) is shown, (progress, stream.getvalue())
    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    assert main(["bench", "cornell", "--frames", "2", "--warmup", "1", "--width", "64", "--height", "48",
                 "--timer", "cpu_fence"]) == 0
    assert "frame/s" in terminal.getvalue() and "3/3" in terminal.getvalue(), terminal.getvalue()[-300:]


def test_printed_lines_keep_their_columns_past_a_long_scene_name(tmp_path, capsys):
    """A scene named past 10 characters (CornellBox-Original, a bare file's own name) pushed its
    lines' numbers out of line with the other scenes'."""
    long = tmp_path / "long.toml"
    long.write_text('name = "a-scene-of-a-long-name"\n[[mesh]]\nprimitive = "plane"\nsize = [2.0, 2.0]\n'
                    '[sun]\ndirection = [0.3, 1.0, 0.2]\nirradiance = [3.0, 3.0, 3.0]\n')
    argv = ["bench", "cornell", str(long), "--frames", "1", "--warmup", "0", "--width", "64", "--height", "48",
            "--no-progress", "--sweep", "vpls=16,32", "--rounds", "2"]
    assert main(argv) == 0
    lines = capsys.readouterr().out.splitlines()
    for word in (" 64x48 ", " 2 rounds x "):
        at = {x.index(word) for x in lines if word in x}
        assert len(at) == 1, [x for x in lines if word in x]
    assert len([x for x in lines if " 64x48 " in x]) == 8


@pytest.mark.parametrize("argv, words", [
    (["--sweep", "colour=1,2"], "unknown key"),
    (["--sweep", "vpls=12,abc"], "not an integer"),
    (["--sweep", "vpls=99999"], "vpls"),
    (["--sweep", "vpls"], "KEY=V1"),
    (["--sweep", "shading=fast"], "pixel or block"),
    (["--sweep", "vpls=16,16"], "--sweep vpls: 16 given twice"),  # two runs of one label
    (["--sweep", "vpls=16,,32"], "an empty value"),
    (["--sweep", "tile=5"], "--sweep tile=5: setting tile: 5 is not one of 4, 8, 16"),
    (["--sweep", "rsm-size=32,33"], "--sweep rsm-size=33: setting rsm_size"),
    (["--frames", "0"], "--frames 0: must be at least 1"),
    (["--warmup", "-1"], "--warmup -1: must be at least 0"),
    (["--dt", "0"], "--dt 0: must be > 0 and finite"),  # (as typed: not 0.0)
    (["--sun-spin", "nan"], "--sun-spin nan: not a finite number"),
    (["--rounds", "0"], "--rounds 0: must be at least 1"),
    (["--json", "/nonexistent/dir/b.json"], "does not exist"),
])
def test_bench_refuses_bad_input_in_one_line(argv, words, capsys, monkeypatch):
    """Before a GL context is made and the scene loads (--frames, --warmup, --dt and --sun-spin
    were refused after both)."""
    import app.context

    monkeypatch.setattr(app.context, "create_context", lambda: pytest.fail("made a GL context before refusing"))
    monkeypatch.setattr(bench, "load_scene", lambda *a: pytest.fail("loaded a scene before refusing"))
    assert main(["bench", "cornell", "--no-progress", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err


def test_bench_refuses_two_outputs_in_one_file_before_it_runs(tmp_path, capsys, monkeypatch):
    """--json and --markdown on one file kept the Markdown only, and said so after the whole run."""
    monkeypatch.setattr(bench, "run_bench", lambda *a, **k: pytest.fail("benched before refusing"))
    r = str(tmp_path / "r.json")
    for argv, words in ((["--json", r, "--markdown", r], f"--markdown {r}: the same file as --json {r}"),
                        (["--plot", r[:-4] + "png", "--markdown", r[:-4] + "png"], "the same file as --markdown")):
        assert main(["bench", "cornell", "--no-progress", *argv]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and words in err[0], err
    assert not list(tmp_path.iterdir())


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0, reason="mknod of a character device needs root")
def test_bench_takes_two_outputs_into_one_device(tmp_path, capsys):
    """--json and --markdown both into a null device (as /dev/null) follow each other there, and
    neither overwrites the other: it was refused as 'the same file'. Two into one regular file
    are still refused (above); the device stays a device."""
    import stat

    null = tmp_path / "null"
    os.mknod(null, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    argv = ["bench", "cornell", "--no-progress", "--frames", "1", "--warmup", "0", "--width", "32", "--height", "24"]
    assert main([*argv, "--json", str(null), "--markdown", str(null)]) == 0, capsys.readouterr().err
    assert stat.S_ISCHR(null.stat().st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["null"]


def test_bench_refuses_a_scene_given_twice(tmp_path, capsys, monkeypatch):
    """The report, --compare and --baseline tell runs apart by the scene's name: one scene is
    benched once, whether given twice by one name, by its name and its file, or as two files of
    one name. Refused before a GL context is made and the scenes load (two files of one name
    were refused after both)."""
    import app.context

    monkeypatch.setattr(app.context, "create_context", lambda: pytest.fail("made a GL context before refusing"))
    monkeypatch.setattr(bench, "load_scene", lambda *a: pytest.fail("loaded a scene before refusing"))
    toml = ROOT / "scenes" / "cornell.toml"
    copy_ = tmp_path / "other.toml"  # another file, the same `name = "cornell"` (its meshes beside it)
    copy_.write_text((ROOT / "scenes" / "cornell.toml").read_text())
    for f in (ROOT / "scenes").iterdir():
        if f.is_dir():
            (tmp_path / f.name).symlink_to(f)
    for scenes, words in ((["cornell", "cornell"], "SCENE cornell: given twice; each scene is benched once"),
                          (["cornell", str(toml)], f"SCENE {toml}: given twice (as cornell)"),
                          (["cornell", str(copy_)], f"SCENE cornell and {copy_}: both scenes are named 'cornell'")):
        assert main(["bench", *scenes, "--no-progress", "--frames", "1"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and words in err[0], err


def test_help_says_what_each_option_takes(capsys):
    with pytest.raises(SystemExit):
        main(["bench", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for words in ("--sweep rsm-cache=off,on --sweep vpls=256,512", "cpu_fence (ctx.finish() after each pass",
                  "degrees per simulated second", "(.png, .pdf or .svg)", "virtual point lights, 1..4096 (default 256)"):
        assert words in text, words


def test_sweeps_make_the_cartesian_product():
    sweeps = bench.parse_sweeps(["vpls=256,512", "rsm-cache=on,off", "shading=pixel"])
    configs = bench.sweep_configs(Settings(), sweeps)
    assert len(configs) == 4
    chosen, s = configs[1]
    assert chosen == {"vpls": 256, "rsm-cache": False, "shading": "pixel"}
    assert (s.vpls, s.rsm_cache, s.shading) == (256, False, "pixel")
    assert bench.sweep_label(chosen) == "vpls=256 rsm-cache=off shading=pixel"
    with pytest.raises(UserError):
        bench.parse_sweeps(["vpls=1", "vpls=2"])
    # every key sets its own setting, each value parsed as the flag's
    sweeps = bench.parse_sweeps(["spot-shadows=on,off", "edge-aa=off", "tone-map=neutral,aces", "vpl-seed=3",
                                 "direct=off"])
    chosen, s = bench.sweep_configs(Settings(), sweeps)[0]
    assert (s.spot_shadows, s.edge_aa, s.tone_map, s.vpl_seed, s.direct) == (True, False, "neutral", 3, False)
    assert bench.sweep_label(chosen) == "spot-shadows=on edge-aa=off tone-map=neutral vpl-seed=3 direct=off"
    with pytest.raises(UserError, match="not one of aces"):
        bench.parse_sweeps(["tone-map=filmic"])


def test_camera_path_follows_the_key_frames():
    scene = load_scene("building")
    kfs, T = scene.bench_keyframes, scene.bench_seconds
    for i, kf in enumerate(kfs):
        cam = bench.camera_at(scene, i * T / len(kfs))
        assert np.allclose(cam.position, kf.position) and np.allclose(cam.target, kf.target)
    a, b = bench.camera_at(scene, 1.234), bench.camera_at(scene, 1.234)
    assert np.array_equal(a.position, b.position)
    # smooth: a small time step moves the camera a little
    c = bench.camera_at(scene, 1.234 + 1 / 30)
    assert 0 < np.linalg.norm(c.position - a.position) < 0.5
    # no key frames: an orbit at the scene camera's height and distance
    cornell = load_scene("cornell")
    orbit = type(cornell)(**{**cornell.__dict__, "bench_keyframes": []})
    p0, p1 = bench.camera_at(orbit, 0).position, bench.camera_at(orbit, orbit.bench_seconds / 4).position
    assert np.allclose(p0, cornell.camera.position) and p1[1] == pytest.approx(p0[1])


def test_the_orbit_starts_at_the_scene_camera_and_turns_its_view(tmp_path):
    """Without key frames the orbit looked at the bounds' centre: `capture --frames` of an interior
    whose camera looks along the nave began looking at a pillar, not at what the scene set."""
    p = tmp_path / "s.toml"
    p.write_text('name = "s"\n[camera]\nposition = [3.0, 1.0, 0.0]\ntarget = [3.0, 1.0, -2.0]\n'
                 '[[mesh]]\nprimitive = "plane"\nsize = [4.0, 4.0]\n')
    scene = load_scene(str(p))
    assert not scene.bench_keyframes
    start = bench.camera_at(scene, 0.0)
    assert np.allclose(start.position, scene.camera.position) and np.allclose(start.target, scene.camera.target)
    quarter = bench.camera_at(scene, scene.bench_seconds / 4)  # +x toward +z: (3, 1, 0) to (0, 1, 3)
    assert np.allclose(quarter.position, [0.0, 1.0, 3.0], atol=1e-9)
    assert np.allclose(quarter.target, [2.0, 1.0, 3.0], atol=1e-9)
    # a bare file's framed camera looks at the centre: its orbit as before
    bare = load_scene("cornell")
    bare = type(bare)(**{**bare.__dict__, "bench_keyframes": [], "camera": dataclasses.replace(
        bare.camera, target=(bare.bounds[0] + bare.bounds[1]) / 2)})
    assert np.allclose(bench.camera_at(bare, 1.7).target, (bare.bounds[0] + bare.bounds[1]) / 2)


def test_sun_spin_turns_about_y():
    sun = load_scene("building").sun
    s = bench.spun_sun(sun, 90.0, 1.0)
    assert s.direction[1] == pytest.approx(sun.direction[1])
    assert np.dot(s.direction[[0, 2]], sun.direction[[0, 2]]) == pytest.approx(0.0, abs=1e-12)


def test_sun_spin_refuses_a_scene_without_a_sun(tmp_path, capsys, monkeypatch):
    """`--sun-spin` on spotlights (spot lights, no sun) turned nothing, and its Markdown said "the
    sun turning 30 degrees per simulated second": refused, in one line naming the scene, and nothing
    written. Its file says so: refused before a GL context is made and the meshes load (it was
    refused after both)."""
    import app.context

    monkeypatch.setattr(app.context, "create_context", lambda: pytest.fail("made a GL context before refusing"))
    monkeypatch.setattr(bench, "load_scene", lambda *a: pytest.fail("loaded a scene before refusing"))
    out = tmp_path / "b.json"
    small = ["--width", "32", "--height", "24", "--frames", "1", "--warmup", "0", "--no-progress", "--json", str(out)]
    for scenes in (["spotlights"], ["cornell", "spotlights"]):
        assert main(["bench", *scenes, "--sun-spin", "30", *small]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert err == ["radiance: error: --sun-spin 30: spotlights has no sun to turn; bench it without --sun-spin"], err
        assert not out.exists()


def test_peek_scene(tmp_path, capsys):
    """What a scene file says of its name and sun without loading it: a [sun], none, or only
    loading tells; the name load_scene gives the scene."""
    from app.scene import peek_scene

    assert peek_scene("spotlights") == ("spotlights", False)
    assert peek_scene("cornell") == ("cornell", True)
    (tmp_path / "e.toml").write_text('name = "env"\n[[mesh]]\nprimitive = "plane"\n'
                                     '[sky]\nenvmap = "sky.hdr"\nsun_from_envmap = true\n')
    assert peek_scene(str(tmp_path / "e.toml")) == ("env", None)  # the map's sun: found on loading
    (tmp_path / "anon.toml").write_text('[[mesh]]\nprimitive = "plane"\n')
    assert peek_scene(str(tmp_path / "anon.toml")) == ("anon", False)
    assert load_scene(tmp_path / "anon.toml").name == "anon"
    (tmp_path / "bad.toml").write_text("name = \n")
    assert peek_scene(str(tmp_path / "bad.toml")) == (None, None)  # load_scene says what is wrong
    (tmp_path / "cornell.toml").write_text("name = 5\n")  # not taken for a second cornell: refused as it is
    assert peek_scene(str(tmp_path / "cornell.toml")) == (None, None)
    assert main(["bench", "cornell", str(tmp_path / "cornell.toml"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cornell.toml: name" in err[0] and "both scenes" not in err[0], err
    (tmp_path / "m.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    assert peek_scene(str(tmp_path / "m.obj")) == ("m", None)  # a bare mesh: its lights are in the file
    assert load_scene(tmp_path / "m.obj").name == "m"


def test_peek_scene_leaves_a_misspelt_sun_to_the_loader(tmp_path, capsys):
    """A [Sun], or a sun = {...} that TOML put under [sky], is no [sun] to peek_scene, but a key
    load_scene refuses and names (with where it belongs): --sun-spin said "has no sun to turn"
    instead. So did a name of false (load_scene: not a string). The loader's line is the one seen."""
    from app.scene import peek_scene

    plane = '[[mesh]]\nprimitive = "plane"\n'
    files = {"typo": (plane + "[Sun]\ndirection = [0, 1, 0]\nirradiance = [1, 1, 1]\n", "typo.toml: Sun: unknown key"),
             "under": (plane + "[sky]\nradiance = [0.1, 0.1, 0.1]\nsun = { direction = [0, 1, 0] }\n",
                       "under.toml: sky.sun: unknown key"),
             "kf": (plane + "[[bench.keyframe]]\nposition = [0, 1, 5]\ntarget = [0, 0, 0]\nsun = 1\n",
                    "kf.toml: bench.keyframe[0].sun: unknown key"),
             "nameless": ("name = false\n" + plane, "nameless.toml: name: expected a string")}
    for stem, (text, says) in files.items():
        (tmp_path / f"{stem}.toml").write_text(text)
        assert peek_scene(str(tmp_path / f"{stem}.toml"))[1] is None, stem
        for cmd in (["capture", "--frames", "2", "--out", str(tmp_path / "f_%02d.png")], ["bench", "--no-progress"]):
            assert main([cmd[0], str(tmp_path / f"{stem}.toml"), *cmd[1:], "--sun-spin", "30"]) == 2
            err = capsys.readouterr().err.strip().splitlines()
            assert len(err) == 1 and says in err[0], (stem, err)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(f"{stem}.toml" for stem in files)
    assert peek_scene(str(tmp_path / "nameless.toml")) == (None, None)


def test_peek_scene_leaves_empty_and_unknown_files_to_the_loader(tmp_path, capsys):
    """An empty scene file was "no sun to turn" to --sun-spin, and two .txt files of one stem
    "both scenes are named": load_scene refuses each first, in its own words, and so it still does."""
    from app.scene import peek_scene

    (tmp_path / "empty.toml").write_bytes(b"")
    for d in ("a", "b"):
        (tmp_path / d).mkdir()
        (tmp_path / d / "x.txt").write_text((ROOT / "scenes" / "cornell.toml").read_text())
    assert [peek_scene(str(tmp_path / f)) for f in ("empty.toml", "a/x.txt")] == [(None, None)] * 2
    assert main(["capture", str(tmp_path / "empty.toml"), "--frames", "2", "--sun-spin", "30",
                 "--out", str(tmp_path / "f_%02d.png")]) == 2
    assert capsys.readouterr().err.strip() == f"radiance: error: {tmp_path / 'empty.toml'}: file is empty (0 bytes)"
    assert main(["bench", str(tmp_path / "a/x.txt"), str(tmp_path / "b/x.txt"), "--no-progress"]) == 2
    assert capsys.readouterr().err.strip().startswith(f"radiance: error: {tmp_path / 'a/x.txt'}: unknown scene type '.txt'")


def test_tables_and_plot(ctx, tmp_path):
    base = Settings(width=64, height=36, vpls=32, shadow_size=256, rsm_size=32, shading="pixel")
    sweeps = bench.parse_sweeps(["rsm-cache=off,on", "vpls=32,64", "tile=8,16"])
    report = bench.run_bench(ctx, ["cornell"], base, sweeps, frames=2, warmup=1, progress=False)
    assert bench.validate_report(report) == []
    by = {(r["settings"]["rsm_cache"], r["settings"]["vpls"], r["settings"]["tile"]): r for r in report["runs"]}
    # per-frame maps re-render every light every frame; the pool renders none with the lights still
    n_lights = len(load_scene("cornell").spots) + 1 + (load_scene("cornell").sky.dome_lights if load_scene("cornell").sky else 0)
    assert by[(False, 32, 8)]["rsm_rendered"] == [n_lights] * 2
    assert by[(True, 32, 8)]["rsm_rendered"] == [0, 0]
    for r in report["runs"]:  # the statistics are numpy's of the measured frames, the warm-up left out
        f = np.asarray(r["frame_ms"])
        assert len(f) == 2 and r["time_s"][0] == pytest.approx(1 / 30)
        want = {"mean": f.mean(), "median": np.median(f), "p95": np.percentile(f, 95), "p99": np.percentile(f, 99),
                "fps": 1000 / f.mean()}
        assert {k: r["stats"][k] for k in want} == pytest.approx(want)
    md = bench.markdown_report(report)
    assert "Table 1" in md and "Table 2" in md and md.count("| cornell |") >= 4 + 4 + 8 + 8
    # the tables' rows are told apart by the sweep key they have no column for; shadow maps per frame
    assert "| cornell | 32 | pixel | tile=16 |" in md and md.count("| cornell | 32 | pixel | tile=8 |") == 2
    # the maps per frame of both runs to the same 2 decimals, in Table 1 and in Table 2 (they read "17.0 / 0.00")
    assert md.count(f"| {n_lights:.2f} / 0.00 |") == 2 * 4 and f"| {n_lights:.1f} / " not in md
    assert "Runs at 64x36, the camera moving" in md and "sun turning" not in md
    # per pass: the passes' sum and the frame beside them
    head = next(ln for ln in md.splitlines() if ln.endswith("| all passes | frame | frame - passes |"))
    names = head.split(" | ")[2:-3]
    row = next(ln for ln in md.splitlines()[md.splitlines().index(head):] if ln.startswith("| cornell | rsm-cache=off"))
    cells = [float(c) for c in row.strip("| ").split(" | ")[2:]]
    assert len(cells) == len(names) + 3
    assert cells[-3] == pytest.approx(sum(cells[:-3]), abs=0.1 * len(names))
    assert cells[-3] + cells[-1] == pytest.approx(cells[-2], abs=0.2)
    assert cells[-2] == pytest.approx(by[(False, 32, 8)]["stats"]["mean"], abs=0.05)
    png = tmp_path / "b.png"
    bench.plot_report(report, str(png))
    assert png.stat().st_size > 10_000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert _layout_problems(bench.report_figure(report)) == []
    # the bars' legend reads top-down as the stack: the frame's mark, then the top pass down to the bottom one
    import matplotlib.pyplot as plt

    fig = bench.report_figure(report)
    legend = [t.get_text() for t in fig.axes[1].get_legend().get_texts()]
    plt.close(fig)
    drawn = [n for n in bench.pass_names(report["runs"]) if any(bench.pass_cost_ms(r, n).mean() > 0 for r in report["runs"])]
    assert legend == ["frame (mean wall)", *drawn[::-1]] and drawn[0] == "gbuffer", legend
    # a sweep of many values: 2 scenes x 6 VPL counts x 4 modes, 48 bars and 8 lines
    runs = []
    for scene, vpls, (shading, tile) in itertools.product(("cave", "building"), (16, 32, 64, 128, 256, 512),
                                                          itertools.product(("pixel", "block"), (8, 16))):
        r = copy.deepcopy(report["runs"][0])
        r["scene"], r["sweep"] = scene, {"vpls": vpls, "shading": shading, "tile": tile}
        r["settings"].update(r["sweep"])
        r["label"] = bench.sweep_label(r["sweep"])
        r["stats"] = {**r["stats"], "fps": 1000 / (vpls ** 0.5 + tile)}
        runs.append(r)
    fig = bench.report_figure({**report, "runs": runs})
    assert _layout_problems(fig) == []
    styles = [(ln.get_color(), ln.get_linestyle(), ln.get_marker()) for ln in fig.axes[0].get_lines()]
    assert len(styles) == 8 and len(set(styles)) == 8  # every (scene, mode) line told apart
    # the FPS axis from 0 (here 26-50 FPS, which it spread over the whole panel from 25 up)
    assert fig.axes[0].get_ylim()[0] == 0.0 and fig.axes[0].get_ylim()[1] > 50.0
    # the VPL count means nothing without indirect light: no FPS-vs-VPL panel for such runs
    dark = copy.deepcopy(report["runs"])
    for r in dark:
        r["settings"]["indirect"] = False
    fig = bench.report_figure({**report, "runs": dark})
    assert [ax.get_title() for ax in fig.axes] == [f"Per-pass time ({report['timer']['label']})"]
    assert len(fig.axes[0].patches) > 0 and _layout_problems(fig) == []
    fig = bench.report_figure({**report, "runs": report["runs"] + dark[:3]})  # some with it, some without
    assert fig.axes[0].get_title() == "FPS vs VPL count (3 runs without indirect light left out)"
    assert sum(len(ln.get_xdata()) for ln in fig.axes[0].get_lines()) == len(report["runs"])
    assert len(fig.axes[1].get_xticklabels()) == len(report["runs"]) + 3 and _layout_problems(fig) == []


def test_markdown_of_a_timer_query_run_shows_the_gpu_times():
    """docs/bench/whole_frame.json (timer queries): the larger-of rule counts block_gather's wait
    for earlier passes, so its passes sum past the frame; the queries alone are shown beside."""
    from app import ROOT

    md = bench.markdown_report(json.loads((ROOT / "docs" / "bench" / "whole_frame.json").read_text()))
    lines = md.splitlines()
    cost = lines[lines.index(next(ln for ln in lines if ln.startswith("**Per pass** ("))) + 4]
    gpu = lines[lines.index(next(ln for ln in lines if ln.startswith("**Per pass, GPU time**"))) + 4]
    assert cost.endswith("| 66.3 | 27.9 | 6.9 | 7.4 | 140.7 | 126.1 | -14.6 |"), cost
    assert gpu.endswith("| 51.6 | 27.9 | 4.7 | 7.4 | 123.3 |"), gpu
    fenced = json.loads((ROOT / "docs" / "bench" / "tables.json").read_text())
    assert "**Per pass, GPU time**" not in bench.markdown_report(fenced)


def _layout_problems(fig) -> list[str]:
    """What a reader could not read: text outside the figure, overlapping tick labels, a legend on
    a panel's data."""
    import matplotlib.pyplot as plt

    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    drawn, box = fig.get_tightbbox(r), fig.bbox_inches  # (inches) what was drawn, the page
    bad = [] if (drawn.x0 >= -0.01 and drawn.y0 >= -0.01 and drawn.x1 <= box.x1 + 0.01 and drawn.y1 <= box.y1 + 0.01) \
        else [f"cut off: drawn {drawn} on a page of {box}"]
    for ax in fig.axes:
        ticks = sorted((t.get_window_extent(r) for t in ax.get_xticklabels() if t.get_text()), key=lambda e: e.x0)
        bad += [f"tick labels overlap: {a} {b}" for a, b in zip(ticks, ticks[1:]) if a.x1 > b.x0 + 0.5]
        legend = ax.get_legend()
        for other in fig.axes if legend is not None else []:
            if legend.get_window_extent(r).overlaps(other.get_window_extent(r)):
                bad.append(f"a legend stands on a panel: {[t.get_text() for t in legend.get_texts()][:2]}")
    plt.close(fig)
    return bad


def test_300_frames_do_not_grow_the_process(ctx):
    """A leak test: small frames so 300 of them are quick; the spinning sun makes the pool
    re-render a shadow map and an RSM and rebuild the VPLs every frame."""
    s = Settings(width=64, height=36, vpls=16, shadow_size=256, rsm_size=32)
    report = bench.run_bench(ctx, ["building"], s, [], frames=300, warmup=0, sun_spin=20.0, progress=False)
    run = report["runs"][0]
    rss = run["rss_mb"]["per_frame"]
    assert len(rss) == 300
    assert min(run["rsm_rendered"][1:]) >= 1  # the pool really worked every frame
    growth = rss[299] - rss[49]
    assert growth < 20.0, f"RSS grew {growth:.1f} MB between frame 50 and frame 300"


# -- comparing reports (--baseline, --compare) -------------------------------------------------

def _runs(rng, medians, frames=30, sd=0.01):
    """One per-frame sequence per run: run k's frames scattered by `sd` (relative) about medians[k]."""
    return [m * (1.0 + rng.normal(0.0, sd, frames)) for m in medians]


def test_change_tests_the_runs_not_the_frames():
    """Two runs of one command differ as wholes (llvmpipe, cornell 160x90: every frame of one run
    ~8% slower than every frame of another), so frames are no independent draws of the code's
    speed: the Mann-Whitney U test of two runs' frames called 6 of 15 pairs of six runs of one
    command "slower" or "faster". The sample is the runs: each run's median (a round each)."""
    from app.bench_compare import ALPHA, MIN_RUNS, change

    rng = np.random.default_rng(0)
    # one run each, 8% apart with tight frames: the U test's p would be ~1e-11; no verdict from one run a side
    one = change(_runs(rng, [100.0]), _runs(rng, [108.0]))
    assert one["verdict"] == "too few runs" and one["p"] is None and one["ratio"] == pytest.approx(1.08, rel=0.01)
    assert one["runs"] == [1, 1] and MIN_RUNS == 4
    # rounds whose medians scatter by ~5% from run to run: 4% apart is that noise, not a change
    same = change(_runs(rng, [100.0, 95.0, 106.0, 99.0]), _runs(rng, [104.0, 108.0, 97.0, 103.0]))
    assert same["verdict"] == "no clear change" and same["p"] > ALPHA
    slower = change(_runs(rng, [100.0, 102.0, 98.0, 101.0]), _runs(rng, [120.0, 123.0, 118.0, 121.0]))
    assert slower["verdict"] == "slower" and slower["p"] < 1e-4 and slower["ratio"] == pytest.approx(1.2, rel=0.01)
    assert change(_runs(rng, [120.0, 123.0, 118.0]), _runs(rng, [100.0, 102.0, 98.0]))["verdict"] == "faster"
    # the typical run: the geometric mean of the runs' medians (a plain run: its median)
    assert change([[1.0, 2.0, 4.0]], [[2.0], [8.0]])["new_median"] == pytest.approx(4.0)
    # significant but under the 3% threshold: not called
    tight = change(_runs(rng, [100.0, 100.1, 99.9], sd=1e-4), _runs(rng, [101.0, 101.1, 100.9], sd=1e-4))
    assert tight["p"] < 1e-3 and tight["verdict"] == "no clear change"
    # one run against four: a prediction test, its variance from the four
    assert change([np.full(10, 130.0)], _runs(rng, [100.0, 102.0, 98.0, 101.0]))["verdict"] == "faster"
    assert change([np.full(10, 103.0)], _runs(rng, [100.0, 106.0, 96.0, 101.0]))["verdict"] == "no clear change"
    assert change(_runs(rng, [1.0, 1.0]), [np.zeros(5), np.zeros(5)])["verdict"] == "gone"
    assert change([np.zeros(5)] * 2, _runs(rng, [1.0, 1.0]))["verdict"] == "new"
    # every run alike to the bit on both sides: a difference is certain, none is none
    assert change([[5.0]] * 2, [[5.0]] * 2)["p"] == 1.0 and change([[5.0]] * 2, [[6.0]] * 2)["verdict"] == "slower"


def test_change_p_is_the_pooled_t_tests_and_runs_alike_give_p_1():
    """The p-value: scipy's pooled two-sample t test of the log run medians (one run a side: the
    prediction test, its variance from the other side's runs). Runs alike to the bit on both sides
    gave p anywhere in 0-1 (0.16 for 7 runs against 3 at 199.90045 ms): the mean of n equal logs is
    not always that log, and a difference of 1e-16 over a spread of 1e-17 is a t of ~1."""
    from scipy import stats

    from app.bench_compare import change

    rng = np.random.default_rng(5)
    for na, nb in ((2, 2), (3, 5), (4, 4), (5, 2)):
        a, b = _runs(rng, 100.0 * np.exp(rng.normal(0, 0.05, na))), _runs(rng, 104.0 * np.exp(rng.normal(0, 0.05, nb)))
        la, lb = (np.log([np.median(x) for x in s]) for s in (a, b))
        assert change(a, b)["p"] == pytest.approx(stats.ttest_ind(la, lb).pvalue, rel=1e-9)
    one, many = _runs(rng, [97.0]), _runs(rng, [100.0, 104.0, 98.0])
    lm = np.log([np.median(x) for x in many])
    t = (math.log(np.median(one[0])) - lm.mean()) / (lm.std(ddof=1) * math.sqrt(1 + 1 / 3))
    assert change(one, many)["p"] == pytest.approx(2 * stats.t.sf(abs(t), 2), rel=1e-9)
    for x in (199.90045022511256, 17.3, 1e-3):
        for na, nb in ((7, 3), (3, 2), (5, 5)):
            same = change([[x]] * na, [[x]] * nb)
            assert same["p"] == 1.0 and same["verdict"] == "no clear change", (x, na, nb, same)
            apart = change([[x]] * na, [[1.05 * x]] * nb)
            assert apart["p"] == 0.0 and apart["verdict"] == "slower"


def test_runs_alike_to_the_bit_have_that_median_and_a_ratio_of_1():
    """Each side's typical run, the geometric mean of its run medians, is taken about its first run
    as the p-value is: of 3 runs alike to the bit against 7 it was 199.90045022511248 against
    199.9004502251123 ms (the mean of n equal logs is not always that log), a ratio of 1 - 9e-16,
    and the comparison line said "-0.0%"."""
    from app.bench_compare import _fmt_change, change

    for x in (199.90045022511256, 17.3, 699.2279486256472):
        for na, nb in ((3, 7), (7, 3), (2, 1), (5, 5)):
            c = change([[x]] * na, [[x]] * nb)
            assert c["old_median"] == x and c["new_median"] == x and c["ratio"] == 1.0, (x, na, nb, c)
            assert _fmt_change(c).startswith("+0.0%")
    medians = [100.0, 110.0, 95.0]  # runs that differ: still their geometric mean
    assert change([[m] for m in medians], [[1.0]] * 2)["old_median"] == pytest.approx(
        math.exp(np.mean(np.log(medians))), rel=1e-12)


def test_the_test_calls_noise_about_as_often_as_alpha_says():
    """Simulated commands of one configuration: each run ~5% off by itself (run-to-run noise),
    its frames 1% about that. The run test calls a change in about ALPHA of them; the U test of
    the frames called most. A pair's 12 passes, Holm-adjusted, call any at all about as rarely."""
    from scipy.stats import mannwhitneyu

    from app.bench_compare import ALPHA, change, holm

    rng = np.random.default_rng(1)

    def command(rounds):
        return _runs(rng, 100.0 * np.exp(rng.normal(0.0, 0.05, rounds)))

    trials = 400
    called = sum(change(command(4), command(4))["verdict"] != "no clear change" for _ in range(trials))
    assert called <= 3 * ALPHA * trials, called  # (expected: under ALPHA x trials, the 3% threshold too)
    frames = 0
    for _ in range(100):
        a, b = command(1)[0], command(1)[0]
        frames += mannwhitneyu(a, b).pvalue < ALPHA and abs(np.median(b) / np.median(a) - 1) >= 0.03
    assert frames > 30  # the old test of the frames: noise called "slower" or "faster"
    any_pass = 0
    for _ in range(200):
        passes = holm({f"p{i}": change(command(3), command(3)) for i in range(12)})
        assert all(c["p_holm"] >= c["p"] for c in passes.values())
        any_pass += any(c["verdict"] != "no clear change" for c in passes.values())
    assert any_pass <= 8, any_pass  # (12 passes unadjusted: about 1 - 0.99^12 = 11% of the pairs, 23 of 200)


@pytest.fixture(scope="module")
def small_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "old.json"
    assert main(["bench", "cornell", "--frames", "6", "--warmup", "1", "--width", "128", "--height", "96",
                 "--json", str(out), "--no-progress"]) == 0
    return out


def _slowed(report: dict, pass_name: str, factor: float) -> dict:
    """The report with one pass (and the frame) slower by what the pass gained."""
    new = copy.deepcopy(report)
    for run in new["runs"]:
        for key in ("pass_ms", "pass_call_ms"):
            run[key][pass_name] = [v * factor for v in run[key][pass_name]]
        extra = [v * (factor - 1.0) for v in run["pass_ms"][pass_name]]
        run["frame_ms"] = [f + e for f, e in zip(run["frame_ms"], extra)]
    return _restat(new)


def _restat(report: dict) -> dict:
    """The report's statistics again from its (edited) per-frame series; a rounds run's through its
    rounds (round_view, merge_rounds)."""
    for i, run in enumerate(report["runs"]):
        if "rounds" in run:
            report["runs"][i] = bench.merge_rounds([bench.round_view(run, k) for k in range(bench.round_count(run))])
        else:
            run["stats"], run["process_cpu_stats"] = bench.stats_ms(run["frame_ms"]), bench.stats_ms(run["frame_process_cpu_ms"])
            run["pass_stats"] = bench._pass_stats(run["pass_ms"])
    return report


TIMES = ("frame_ms", "frame_process_cpu_ms")
PASS_TIMES = ("pass_ms", "pass_call_ms", "pass_process_cpu_ms")


def _as_rounds(plain: dict, factors: list[float]) -> dict:
    """The plain report's runs as len(factors) rounds, round k's every time x factors[k] (a run
    slower or faster as a whole: the run-to-run noise)."""
    runs = []
    for run in plain["runs"]:
        recs = []
        for f in factors:
            rec = copy.deepcopy(run)
            for key in TIMES:
                rec[key] = [f * v for v in rec[key]]
            for key in PASS_TIMES:
                rec[key] = {n: [f * v for v in vals] for n, vals in rec[key].items()}
            recs.append(_restat({"runs": [rec]})["runs"][0])
        runs.append(bench.merge_rounds(recs))
    order = [{"scene": r["scene"], "label": r["label"], "round": k + 1} for k in range(len(factors)) for r in runs]
    return {**copy.deepcopy(plain), "runs": runs, "rounds": {"count": len(factors), "mode": "runs in turn", "order": order}}


def test_compare_names_the_pass_that_got_slower(small_report, tmp_path, capsys):
    plain = json.loads(small_report.read_text())
    # make the direct pass dominate the frame, so that the frame's change is larger than its noise
    for run in plain["runs"]:
        for key in ("pass_ms", "pass_call_ms"):
            run[key]["direct"] = [100.0 + i % 3 for i in range(len(run["frame_ms"]))]
        run["frame_ms"] = [f + 100.0 + i % 3 for i, f in enumerate(run["frame_ms"])]
    _restat(plain)
    # three rounds a side, each a few percent off as a whole (the same three: the same typical run)
    old, new = _as_rounds(plain, [1.0, 1.03, 0.98]), _as_rounds(_slowed(plain, "direct", 1.5), [0.98, 1.0, 1.03])
    assert bench.validate_report(old) == [] and bench.validate_report(new) == []
    old_path, new_path, md = tmp_path / "old.json", tmp_path / "new.json", tmp_path / "cmp.md"
    old_path.write_text(json.dumps(old))
    new_path.write_text(json.dumps(new))
    assert main(["bench", "--compare", str(old_path), str(new_path), "--markdown", str(md)]) == 0
    printed = capsys.readouterr().out
    line = next(ln for ln in printed.splitlines() if ln.startswith("cornell default"))
    assert "slower" in line.split(";")[0] and "passes: direct +50.0%" in line and "(Holm): slower" in line
    assert "gbuffer" not in line and "note:" not in printed
    text = md.read_text()
    assert "## Against old.json" in text and "| direct |" in text and "+50.0%" in text
    assert "| 3 x 6 / 3 x 6 |" in text and "the sample is the runs" in text
    png = tmp_path / "cmp.png"
    assert main(["bench", "--compare", str(old_path), str(new_path), "--plot", str(png)]) == 0
    capsys.readouterr()
    from PIL import Image

    with Image.open(png) as im:
        assert im.size[0] >= 600 and im.size[1] >= 500
        pixels = np.asarray(im.convert("RGB")).reshape(-1, 3)
    assert np.any(np.all(pixels == [0xd1, 0x49, 0x5b], axis=1))  # the slower pass's bar is red
    assert "no clear change" in text  # the other passes
    assert "moved together" not in printed  # one pass changed, not the machine
    # the same report against itself: nothing called
    assert main(["bench", "--compare", str(old_path), str(old_path)]) == 0
    assert "passes:" not in capsys.readouterr().out
    # one run each (plain reports): the ratios, nothing called, and what to do for a verdict
    plain_path = tmp_path / "plain.json"
    plain_path.write_text(json.dumps(plain))
    new_path.write_text(json.dumps(_slowed(plain, "direct", 1.5)))
    assert main(["bench", "--compare", str(plain_path), str(new_path), "--markdown", str(md)]) == 0
    printed = capsys.readouterr().out
    assert "cornell default: frame median" in printed and "%: too few runs)" in printed and "passes:" not in printed
    assert "note: 1 of 1 pairs had fewer than 4 runs" in printed and "--rounds 2 or more" in printed
    assert "| direct | 101.00 -> 151.50 | +50.0%: too few runs |" in md.read_text()
    # every pass 30% slower: the machine, more likely than the code (one run each too)
    drift = copy.deepcopy(plain)
    for run in drift["runs"]:
        for key in ("pass_ms", "pass_call_ms"):
            run[key] = {n: [1.0 + 1.3 * v for v in vals] for n, vals in run[key].items()}
        run["frame_ms"] = [1.3 * f for f in run["frame_ms"]]
    new_path.write_text(json.dumps(_restat(drift)))
    assert main(["bench", "--compare", str(plain_path), str(new_path)]) == 0
    assert "most passes changed together" in capsys.readouterr().out


def test_two_runs_of_one_command_are_not_called_different(small_report):
    """The frames of one run against another's: llvmpipe gives two runs of one command whose every
    frame differs by ~8% (here: 16.9 vs 15.6 ms medians, frames 0.3 ms about them). The U test of
    the frames called that "slower" (p ~1e-7); one run a side is too few to tell it from the
    run-to-run noise, and three rounds a side that scatter as much say no clear change."""
    from app.bench_compare import compare_reports

    rng = np.random.default_rng(3)
    plain = json.loads(small_report.read_text())

    def run_at(report, median):
        out = copy.deepcopy(report)
        for run in out["runs"]:
            n = len(run["frame_ms"])
            run["frame_ms"] = list(median + rng.normal(0.0, 0.3, n))
            run["frame_process_cpu_ms"] = list(run["frame_ms"])
        return _restat(out)

    a, b = run_at(plain, 15.6), run_at(plain, 16.9)
    pair = compare_reports(a, b)["pairs"][0]
    assert pair["frame"]["verdict"] == "too few runs" and pair["frame"]["ratio"] == pytest.approx(1.08, abs=0.02)
    noisy_a = _as_rounds(plain, [1.0, 1.08, 0.95])
    noisy_b = _as_rounds(plain, [1.07, 0.97, 1.03])
    for key in TIMES:  # the rounds' frames scattered a little, as a run's are
        for run in (*noisy_a["runs"], *noisy_b["runs"]):
            run[key] = [v * (1.0 + rng.normal(0.0, 0.01)) for v in run[key]]
    pair = compare_reports(_restat(noisy_a), _restat(noisy_b))["pairs"][0]
    assert pair["runs_compared"] == [3, 3] and pair["frame"]["verdict"] == "no clear change", pair["frame"]


def test_the_published_reports_compare(capsys):
    """docs/benchmarks.md's --compare of its own reports (written before later settings existed)."""
    from app import ROOT

    bench_dir = ROOT / "docs" / "bench"
    assert main(["bench", "--compare", str(bench_dir / "compare_gather8.json"), str(bench_dir / "compare_gather1.json")]) == 0
    printed = capsys.readouterr().out
    assert "building default: frame median 172.7 -> 269.8 ms" in printed and "median pass moved by +27%" in printed


def _first_frames(report: dict, n: int) -> dict:
    out = copy.deepcopy(report)
    for run in out["runs"]:
        run["frames"] = n
        for key in ("frame_ms", "frame_process_cpu_ms", "rsm_rendered", "timer_method", "time_s"):
            run[key] = run[key][:n]
        run["rss_mb"]["per_frame"] = run["rss_mb"]["per_frame"][:n]
        for key in ("pass_ms", "pass_call_ms", "pass_process_cpu_ms", "counters"):
            run[key] = {name: v[:n] for name, v in run[key].items()}
    return _restat(out)


def test_compare_says_what_differs_and_refuses_runs_that_match_nothing(small_report, tmp_path, capsys):
    old = json.loads(small_report.read_text())
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text(json.dumps(old))
    other = copy.deepcopy(old)
    for run in other["runs"]:
        run["dt"], run["settings"]["tile"] = 0.05, 16
        run["time_s"] = [(run["warmup"] + k) * 0.05 for k in range(run["frames"])]  # (frame k of the run at k dt)
    b.write_text(json.dumps(other))
    assert main(["bench", "--compare", str(a), str(b)]) == 0
    printed = capsys.readouterr().out
    assert "warning: cornell default: the runs differ in tile 8 -> 16, dt 0.03333333333333333 -> 0.05" in printed
    b.write_text(json.dumps(_first_frames(old, 5)))  # fewer frames: a shorter stretch of the camera path
    assert main(["bench", "--compare", str(a), str(b)]) == 0
    assert "warning: cornell default: the runs differ in frames 6 -> 5" in capsys.readouterr().out
    # a sweep's run matches a run given the same settings by flags
    swept = copy.deepcopy(old)
    swept["runs"][0].update(label="vpls=256", sweep={"vpls": 256})
    b.write_text(json.dumps(swept))
    assert main(["bench", "--compare", str(a), str(b), "--plot", str(tmp_path / "swept.png")]) == 0
    printed = capsys.readouterr().out
    assert "cornell vpls=256 (baseline: default): frame median" in printed and "unmatched" not in printed
    # a report from before a setting was added still compares, and says so
    older = copy.deepcopy(old)
    for run in older["runs"]:
        del run["settings"]["anisotropy"]
    b.write_text(json.dumps(older))
    assert main(["bench", "--compare", str(b), str(a)]) == 0
    printed = capsys.readouterr().out
    assert "warning: settings recorded in one report only (the other is from before them): anisotropy" in printed
    assert "differ in" not in printed and "cornell default: frame median" in printed
    # six matched runs: all six plotted, in rows of four (the plot showed the first four alone)
    from PIL import Image

    from app.bench_compare import compare_reports, plot_comparison

    six = copy.deepcopy(old)
    six["runs"] = [{**copy.deepcopy(old["runs"][0]), "label": f"vpls={v}"} for v in (16, 32, 64, 128, 256, 512)]
    plot_comparison(six, six, compare_reports(six, six), str(tmp_path / "six.png"))
    with Image.open(tmp_path / "six.png") as im:
        assert im.size == (2600, 1100)
    # another resolution: nothing to compare, said in one line with what each side has
    for run in other["runs"]:
        run["resolution"] = [160, 90]
        run["settings"].update(width=160, height=90)
    b.write_text(json.dumps(other))
    assert main(["bench", "--compare", str(a), str(b)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "(baseline: cornell default 128x96; new: cornell default 160x90)" in err[0], err
    from app.bench_compare import compare_markdown

    assert "- **no run matches" in compare_markdown(compare_reports(old, other))  # a --baseline run's Markdown


def _run_against(small_report, path: Path, edit, frames: str, *flags) -> Path:
    """Runs cornell at 128x96 with --baseline the small report edited by `edit` (written to
    `path`); the new report's path."""
    old = json.loads(small_report.read_text())
    edit(old)
    path.write_text(json.dumps(old))
    out = path.with_name("new.json")
    assert main(["bench", "cornell", "--frames", frames, "--warmup", "1", "--width", "128", "--height", "96",
                 *flags, "--baseline", str(path), "--json", str(out), "--no-progress"]) == 0
    return out


def test_baseline_runs_and_compares_and_warns_across_machines(small_report, tmp_path, capsys):
    out = _run_against(small_report, tmp_path / "base.json", lambda old: old["machine"].update(cpu_model="another CPU"),
                       "6", "--vpls", "64", "--plot", str(tmp_path / "p.png"))
    assert (tmp_path / "p.png").is_file() and (tmp_path / "p_vs_baseline.png").is_file()
    printed = capsys.readouterr().out
    assert "warning: the reports differ in their CPU" in printed
    assert "warning: cornell default: the runs differ in vpls 256 -> 64" in printed  # not only in the JSON
    assert "cornell default: frame median" in printed
    d = json.loads(out.read_text())
    assert bench.validate_report(d) == []
    from app import __version__

    assert d["code"]["version"] == __version__  # and, in a git checkout, the commit it timed
    assert d["code"]["commit"] is None or len(d["code"]["commit"]) >= 7
    cmp = d["baseline"]["comparison"]
    assert cmp["new_code"].startswith(("commit ", "version ")) and f"{cmp['old_code']} -> {cmp['new_code']}" in printed
    pair = d["baseline"]["comparison"]["pairs"][0]
    assert pair["settings_differ"]["vpls"] == [256, 64]
    assert set(pair["passes"]) >= {"gbuffer", "direct"}


def test_a_baseline_timed_with_fences_is_met_with_fences(small_report, tmp_path, capsys):
    """`--baseline` with the default `--timer auto`: a baseline that was fenced times the new run
    with fences too (auto picks per command: the docs' two commands now and then compared GPU
    query times with fenced ones, which do not compare, under a timer warning)."""
    out = _run_against(small_report, tmp_path / "fenced.json", lambda old: old["timer"].update(method="cpu_fence"), "3")
    printed = capsys.readouterr().out
    d = json.loads(out.read_text())
    assert d["timer"]["method"] == "cpu_fence" and set(d["runs"][0]["timer_method"]) == {"cpu_fence"}
    assert d["timer"]["requested"] == "auto", d["timer"]  # (the --timer given: it said cpu_fence, never asked for)
    assert "as the baseline fenced.json was timed" in printed
    assert "differ in their timer" not in printed


def test_lights_re_rendered_are_counted_beside_tiles_and_an_older_report_still_reads(small_report, tmp_path, capsys):
    """"RSMs/frame" was the RSM tiles re-rendered, 3 an area-light sample, against a budget of
    lights. A report now has the lights (counters.rsm_lights_rendered, shadow_lights_rendered)
    beside the tiles and maps, the Markdown a column for each; a report from before they were
    counted still validates, compares, and leaves the lights' cells blank."""
    good = json.loads(small_report.read_text())
    for r in good["runs"]:
        c = r["counters"]
        assert len(c["rsm_lights_rendered"]) == len(c["rsm_rendered"]) == r["frames"]
        assert all(0 <= a <= b for a, b in zip(c["rsm_lights_rendered"], c["rsm_rendered"]))
        assert all(0 <= a <= b for a, b in zip(c["shadow_lights_rendered"], c["shadow_rendered"]))
        # and the lights with any map (one plan for both kinds: a light's RSM and shadow maps together)
        assert all(max(a, b) <= n for a, b, n in zip(c["rsm_lights_rendered"], c["shadow_lights_rendered"], c["lights_rendered"]))
    md = bench.markdown_report(good)
    head = next(ln for ln in md.splitlines() if ln.startswith("| scene | run | resolution |"))
    cols = head.strip("| ").split(" | ")
    i, j = cols.index("RSM lights/frame"), cols.index("RSM tiles/frame")
    row = next(ln for ln in md.splitlines() if ln.startswith(f"| {good['runs'][0]['scene']} | {good['runs'][0]['label']} |"))
    cells = row.strip("| ").split(" | ")
    c = good["runs"][0]["counters"]
    assert cells[i] == f"{np.mean(c['rsm_lights_rendered']):.2f}" and cells[j] == f"{np.mean(c['rsm_rendered']):.2f}", cells
    older = copy.deepcopy(good)
    for r in older["runs"]:
        del r["counters"]["rsm_lights_rendered"], r["counters"]["shadow_lights_rendered"]
    assert bench.validate_report(older) == []
    row = next(ln for ln in bench.markdown_report(older).splitlines() if ln.startswith(row.split(" | ")[0] + " | " + row.split(" | ")[1]))
    cells = row.strip("| ").split(" | ")
    assert cells[i] == "" and cells[j] == f"{np.mean(c['rsm_rendered']):.2f}", cells
    (tmp_path / "older.json").write_text(json.dumps(older))
    assert main(["bench", "--compare", str(tmp_path / "older.json"), str(small_report)]) == 0
    assert "frame median" in capsys.readouterr().out


def test_the_schema_check_holds_a_report_to_its_own_numbers(small_report, tmp_path, capsys):
    """validate_report checked that statistics were numbers, not that they were their frames'; a
    pass timed in pass_ms but not pass_call_ms passed it and --compare of that file ended in a
    KeyError traceback (exit 1)."""
    good = json.loads(small_report.read_text())
    assert bench.validate_report(good) == []
    run = lambda d: d["runs"][0]  # noqa: E731

    def set_(obj, key, value):
        obj[key] = value

    cases = {
        "pass_call_ms: passes": lambda d: run(d)["pass_call_ms"].pop("direct"),
        "pass_process_cpu_ms: passes": lambda d: run(d)["pass_process_cpu_ms"].pop("gbuffer"),
        "stats.median: 999.0 is not its frames'": lambda d: set_(run(d)["stats"], "median", 999.0),
        "stats.p95: ": lambda d: set_(run(d)["stats"], "p95", run(d)["stats"]["p95"] + 1.0),
        "stats.fps_median: missing": lambda d: run(d)["stats"].pop("fps_median"),
        "process_cpu_stats: missing": lambda d: run(d).pop("process_cpu_stats"),
        "process_cpu_stats.mean: ": lambda d: set_(run(d)["process_cpu_stats"], "mean", 0.5),
        "pass_stats.direct.max: ": lambda d: set_(run(d)["pass_stats"]["direct"], "max", 1e6),
        "pass_stats: passes": lambda d: run(d)["pass_stats"].pop("tonemap"),
        "time_s[0]: ": lambda d: set_(run(d), "time_s", [t - run(d)["dt"] for t in run(d)["time_s"]]),
        "time_s: expected 6": lambda d: run(d)["time_s"].pop(),
        "rsm_rendered: not counters.rsm_rendered": lambda d: set_(run(d), "rsm_rendered", [5] * 6),
        "counters.rsm_lights_rendered: more lights than rsm_rendered": lambda d: set_(run(d)["counters"], "rsm_lights_rendered", [9] * 6),
        "counters.shadow_lights_rendered: more lights than shadow_rendered":
            lambda d: set_(run(d)["counters"], "shadow_lights_rendered", [run(d)["counters"]["shadow_rendered"][0] + 1] * 6),
        # (the lights with any map re-rendered: at least those with RSMs, those with shadow maps)
        "counters.lights_rendered: fewer lights than rsm_lights_rendered in a frame":
            lambda d: set_(run(d)["counters"], "lights_rendered", [-1] * 6),
        # (tiles or maps re-rendered with no light: the lights' counter lost, 0 where it counts)
        "counters.rsm_lights_rendered: no light in a frame whose rsm_rendered is not 0":
            lambda d: (set_(run(d)["counters"], "rsm_rendered", [3] * 6), set_(run(d), "rsm_rendered", [3] * 6),
                       set_(run(d)["counters"], "rsm_lights_rendered", [1, 0, 1, 1, 1, 1])),
        "resolution: expected [width, height], got [True, 96]": lambda d: set_(run(d), "resolution", [True, 96]),
        "resolution: [160, 96] is not its settings'": lambda d: set_(run(d), "resolution", [160, 96]),
        "label: 'vpls=64' is not its sweep's 'default'": lambda d: set_(run(d), "label", "vpls=64"),
        "sweep: vpls not as in its settings": lambda d: run(d).update(sweep={"vpls": 64}, label="vpls=64"),
        "sweep: unknown keys colour": lambda d: set_(run(d), "sweep", {"colour": 1}),
        "runs[1]: the same scene and label as runs[0]": lambda d: d["runs"].append(copy.deepcopy(run(d))),
        "warmup: -1, expected 0 or more": lambda d: set_(run(d), "warmup", -1),
        "dt: 0.0, expected more than 0": lambda d: set_(run(d), "dt", 0.0),
        "frames: 0, expected 1 or more": lambda d: set_(run(d), "frames", 0),
        "settings: ao_radius not a finite number": lambda d: set_(run(d)["settings"], "ao_radius", math.nan),
        "settings: exposure not a finite number": lambda d: set_(run(d)["settings"], "exposure", -math.inf),
    }
    for words, change in cases.items():
        bad = copy.deepcopy(good)
        change(bad)
        found = bench.validate_report(bad)
        assert any(words in p for p in found), (words, found)
    # such a file is refused in one line, not a traceback
    bad = copy.deepcopy(good)
    run(bad)["pass_call_ms"].pop("direct")
    (tmp_path / "bad.json").write_text(json.dumps(bad))
    assert main(["bench", "--compare", str(small_report), str(tmp_path / "bad.json")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a `radiance bench --json` report (runs[0].pass_call_ms: passes" in err[0], err


@pytest.mark.parametrize("argv, words", [
    (["--compare", "/nonexistent.json", "/nonexistent2.json"], "file not found"),
    (["--compare", "NOTJSON", "NOTJSON"], "not a JSON file"),
    (["--compare", "NOTREPORT", "NOTREPORT"], "not a `radiance bench --json` report"),
    (["cornell", "--compare", "NOTREPORT", "NOTREPORT"], "renders nothing"),
    (["--rounds", "3", "--compare", "NOTREPORT", "NOTREPORT"], "renders nothing: leave out --rounds"),
    # a run's flags were taken and had no effect (the reports' runs were compared as they are)
    (["--shading", "pixel", "--vpls", "64", "--frames", "5", "--compare", "NOTREPORT", "NOTREPORT"],
     "renders nothing: leave out --frames, --vpls and --shading"),
    (["--compare", "NOTREPORT", "NOTREPORT", "--warmup", "0", "--dt", "0.05", "--sun-spin", "10", "--timer",
      "cpu_fence", "--no-ao", "--width", "64", "--dome-lights", "4", "--sweep", "vpls=8,16", "--json", "x.json"],
     "leave out --warmup, --dt, --sweep, --sun-spin, --timer, --json, --width, --dome-lights and --no-ao"),
    (["cornell", "--baseline", "/nonexistent.json"], "--baseline /nonexistent.json: file not found"),
])
def test_compare_refuses_bad_input_in_one_line(argv, words, tmp_path, capsys):
    (tmp_path / "bad.json").write_text("{not json")
    (tmp_path / "other.json").write_text('{"runs": []}')
    argv = [{"NOTJSON": str(tmp_path / "bad.json"), "NOTREPORT": str(tmp_path / "other.json")}.get(x, x) for x in argv]
    assert main(["bench", "--no-progress", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err


# -- --rounds ------------------------------------------------------------------------------------

ROUND_LABELS = ["shading=pixel", "shading=block"]


@pytest.fixture(scope="module")
def round_runs(ctx):
    """cornell at 64x48, --sweep shading=pixel,block, 2 frames after 1 of warm-up: 3 rounds, then
    a plain run; every Frame.render call recorded (the Frame, its shading, simulated time, camera)."""
    from app import frame as frame_module

    calls: list = []
    render = frame_module.Frame.render

    def recorded(self, camera=None, time_s=0.0, **kw):
        calls.append((id(self), self.settings.shading, time_s, tuple(np.round(camera.position, 12))))
        return render(self, camera=camera, time_s=time_s, **kw)

    base = Settings(width=64, height=48, vpls=16, shadow_size=256, rsm_size=32)
    sweeps = bench.parse_sweeps(["shading=pixel,block"])
    out = {}
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(frame_module.Frame, "render", recorded)
        for rounds in (3, 1):
            calls.clear()
            report = bench.run_bench(ctx, ["cornell"], base, sweeps, frames=2, warmup=1, timer_method="cpu_fence",
                                     progress=False, rounds=rounds)
            out[rounds] = (report, list(calls))
    return out


def _per_frame_object(calls):
    """The render calls grouped by Frame, in the order the Frames were made: [(shading, [(t, camera)])]."""
    groups: dict = {}
    for fid, shading, t, pos in calls:
        groups.setdefault(fid, (shading, []))[1].append((t, pos))
    return list(groups.values())


def test_rounds_run_every_configuration_in_turn_each_as_a_plain_run(round_runs):
    report, calls = round_runs[3]
    plain, plain_calls = round_runs[1]
    assert "rounds" not in plain and all("rounds" not in r for r in plain["runs"])  # --rounds 1: as before
    assert report["rounds"]["count"] == 3 and report["rounds"]["mode"] == "runs in turn"
    assert report["rounds"]["order"] == [{"scene": "cornell", "label": label, "round": k}
                                         for k in (1, 2, 3) for label in ROUND_LABELS]
    # six Frames (pixel, block, pixel, block, ...), each rendering the plain run's frames of its mode
    frames = _per_frame_object(calls)
    assert [shading for shading, _ in frames] == ["pixel", "block"] * 3
    plain_frames = dict(_per_frame_object(plain_calls))
    assert len(plain_frames["pixel"]) == 3 and plain_frames["pixel"] == plain_frames["block"]
    for shading, seq in frames:
        assert seq == plain_frames[shading]  # warm-up + measured: same times, same camera
    assert [r["label"] for r in report["runs"]] == ROUND_LABELS
    for run, one in zip(report["runs"], plain["runs"]):
        assert run["frames"] == 2 and len(run["frame_ms"]) == 6 and len(run["time_s"]) == 6
        assert all(len(v) == 6 for key in ("pass_ms", "pass_call_ms", "counters") for v in run[key].values())
        assert run["time_s"] == one["time_s"] * 3 and bench.measured_frames(run) == 6
        ro = run["rounds"]
        assert ro["count"] == 3 and len(ro["per_round"]) == 3
        for k in range(3):
            view = bench.round_view(run, k)
            assert view["frame_ms"] == run["frame_ms"][2 * k:2 * k + 2] and "rounds" not in view
            assert view["stats"] == ro["per_round"][k]["stats"]
            assert ro["medians"][k] == view["stats"]["median"]
            assert set(view["pass_ms"]) == set(one["pass_ms"]) and bench.validate_report({**plain, "runs": [view]}) == []
        assert run["stats"] == bench.stats_ms(run["frame_ms"])  # over every frame of every round
        assert ro["spread"] == pytest.approx((max(ro["medians"]) - min(ro["medians"])) / np.median(ro["medians"]))
    assert bench.validate_report(report) == [] and bench.validate_report(plain) == []
    views = bench.round_reports(report)
    assert len(views) == 3 and all("rounds" not in v and bench.validate_report(v) == [] for v in views)
    assert bench.round_reports(plain) == [plain]


def test_the_schema_check_rejects_malformed_rounds(round_runs):
    report = round_runs[3][0]
    for path in sorted((ROOT / "docs" / "bench").glob("*.json")):  # reports from before --rounds
        old = json.loads(path.read_text())
        if old.get("schema") == bench.SCHEMA:
            assert bench.validate_report(old, all_settings=False) == [], path

    def problems(change):
        bad = copy.deepcopy(report)
        change(bad)
        return bench.validate_report(bad)

    def set_(obj, key, value):
        obj[key] = value

    run = lambda d: d["runs"][0]  # noqa: E731
    cases = {
        "medians[1]: ": lambda d: run(d)["rounds"]["medians"].__setitem__(1, 1e6),  # not its round's median
        "rounds.medians: expected 3": lambda d: run(d)["rounds"]["medians"].pop(),
        "rounds.count: expected an integer of 2 or more": lambda d: set_(run(d)["rounds"], "count", 1),
        "runs[0].frame_ms: expected 6": lambda d: run(d)["frame_ms"].pop(),  # one round's frames only: 2 x 3 needed
        "per_round: expected 3": lambda d: run(d)["rounds"]["per_round"].pop(),
        "rounds.spread: expected a number": lambda d: set_(run(d)["rounds"], "spread", "wide"),
        "rounds.spread: 9.0 is not": lambda d: set_(run(d)["rounds"], "spread", 9.0),
        "runs[0].rounds: expected an object": lambda d: set_(run(d), "rounds", [1, 2, 3]),
        "runs[1].rounds: expected 3 rounds like the report": lambda d: [
            d["runs"].__setitem__(1, bench.round_view(d["runs"][1], 0))],
        "rounds.count: 1, expected 2 or more": lambda d: set_(d["rounds"], "count", 1),
        "rounds.order": lambda d: set_(d["rounds"], "order", ["pixel"]),
        "rounds.order: no round 3 of runs[1] (cornell shading=block)": lambda d: d["rounds"]["order"].pop(),
        "runs[0].rounds: the report has no rounds": lambda d: d.pop("rounds"),  # rounds in a plain report
        "per_round[1].stats.median: 1000000.0 is not rounds.medians[1]":
            lambda d: set_(run(d)["rounds"]["per_round"][1]["stats"], "median", 1e6),
        "rounds.process_cpu_medians: expected 3": lambda d: run(d)["rounds"].pop("process_cpu_medians"),
        "rounds.process_cpu_medians[2]: ": lambda d: run(d)["rounds"]["process_cpu_medians"].__setitem__(2, 1e6),
        # a round's statistics its own frames', and the timer and RSS that round_view makes its run's objects
        "per_round[0].stats.p95: ": lambda d: set_(run(d)["rounds"]["per_round"][0]["stats"], "p95", 1e6),
        "per_round[2].process_cpu_stats.mean: ":
            lambda d: set_(run(d)["rounds"]["per_round"][2]["process_cpu_stats"], "mean", 1e6),
        "per_round[1].process_cpu_stats: missing": lambda d: run(d)["rounds"]["per_round"][1].pop("process_cpu_stats"),
        "per_round[0].rss_mb: expected an object": lambda d: set_(run(d)["rounds"]["per_round"][0], "rss_mb", 5),
        "per_round[1].timer: expected an object": lambda d: set_(run(d)["rounds"]["per_round"][1], "timer", "fences"),
    }
    for words, change in cases.items():
        found = problems(change)
        assert any(words in p for p in found), (words, found)


def test_a_rounds_report_with_a_broken_round_is_refused_in_one_line(round_runs, tmp_path, capsys):
    """A round's rss_mb that is not an object passed validate_report, and --compare ended in a
    TypeError traceback (exit 1) where round_view merged it into the round's run."""
    good, bad = tmp_path / "good.json", tmp_path / "bad.json"
    good.write_text(json.dumps(round_runs[3][0]))
    broken = copy.deepcopy(round_runs[3][0])
    broken["runs"][0]["rounds"]["per_round"][0]["rss_mb"] = 5
    bad.write_text(json.dumps(broken))
    assert main(["bench", "--compare", str(good), str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "runs[0].rounds.per_round[0].rss_mb: expected an object" in err[0], err


@pytest.mark.parametrize("where, value, words", [
    (("code",), 5, "report.code: expected dict, got int"),
    (("runs", 0, "scene"), ["cornell"], "runs[0].scene: expected str, got list"),
    (("runs", 1, "label"), {"shading": "block"}, "runs[1].label: expected str, got dict"),
    (("runs", 0, "rounds", "count"), "three", "runs[0].rounds: expected 3 rounds like the report"),
    (("rounds", "order", 0, "scene"), ["cornell"], "rounds.order: expected {scene, label, round} per run"),
])
def test_a_report_of_odd_types_is_refused_in_one_line(round_runs, tmp_path, capsys, where, value, words):
    """Values of the wrong type where the schema check hashed or converted them (a scene or label
    that is a list, a round count that is a string) or --compare read them (a `code` that is not
    an object) ended in a TypeError, ValueError or AttributeError traceback (exit 1)."""
    good, bad = tmp_path / "good.json", tmp_path / "bad.json"
    good.write_text(json.dumps(round_runs[3][0]))
    broken = copy.deepcopy(round_runs[3][0])
    obj = broken
    for key in where[:-1]:
        obj = obj[key]
    obj[where[-1]] = value
    bad.write_text(json.dumps(broken))
    assert main(["bench", "--compare", str(good), str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"not a `radiance bench --json` report ({words}" in err[0], err


def _with_medians(run: dict, per_round: list[float]) -> None:
    """Every frame of round k of the (3-round, 2-frame) run at per_round[k] ms."""
    run["frame_ms"] = [m for m in per_round for _ in range(run["frames"])]
    run["rounds"]["medians"] = list(per_round)
    median = float(np.median(per_round))
    run["rounds"]["spread"] = (max(per_round) - min(per_round)) / median if median > 0 else 0.0
    run["stats"] = bench.stats_ms(run["frame_ms"])
    for p, m in zip(run["rounds"]["per_round"], per_round):
        p["stats"] = bench.stats_ms([m] * run["frames"])


def test_ratios_between_runs_are_the_median_rounds(round_runs):
    report = copy.deepcopy(round_runs[3][0])
    pixel, block = report["runs"]
    _with_medians(pixel, [300.0, 300.0, 300.0])
    _with_medians(block, [100.0, 200.0, 80.0])  # ratios 3, 1.5, 3.75: the median round's is the first's
    assert bench.validate_report(report) == []
    med, each = bench.round_ratios(pixel, block, lambda r: r["stats"]["median"])
    assert each == [3.0, 1.5, 3.75] and med == 3.0
    assert bench.median_round([3.0, 1.5, 3.75]) == 0 and bench.median_round([4.0, 1.0, 3.0, 2.0]) == 2  # (upper middle)
    md = bench.markdown_report(report)
    assert "| cornell | shading=pixel | shading=block | 3.00x (rounds: 3.00x, 1.50x, 3.75x) |" in md
    assert "| 64x48 | 3 x 2 |" in md and "| 100.0 / 200.0 / 80.0 | 120% |" in md  # (200 - 80) / 100
    # the plain report's Markdown: no rounds columns; its pixel / block ratios are of one run each, and say so
    report = round_runs[1][0]
    plain = bench.markdown_report(report)
    assert "round medians" not in plain and "| 64x48 | 2 |" in plain and "(rounds:" not in plain
    pixel, block = report["runs"]
    assert "**Pixel / block shading**" in plain and "one run each, so one ratio of two medians" in plain
    wall = pixel["stats"]["median"] / block["stats"]["median"]
    cpu = pixel["process_cpu_stats"]["median"] / block["process_cpu_stats"]["median"]
    assert f"| cornell | shading=pixel | shading=block | {wall:.2f}x (one run) | {cpu:.2f}x (one run) |" in plain


def test_a_rounds_report_compares_with_a_plain_one(round_runs):
    from app import bench_compare as bc

    report, plain = round_runs[3][0], round_runs[1][0]
    cmp = bc.compare_reports(plain, report)
    assert [p["label"] for p in cmp["pairs"]] == ROUND_LABELS
    assert all(p["frames"] == [2, 6] and not p["settings_differ"] for p in cmp["pairs"])  # the same frames of the path
    assert bc.compare_markdown(cmp) and bc.compare_reports(report, report)["pairs"]


def _one_frame_rounds(plain: dict, count: int = 2) -> dict:
    """The plain report's first frame of each run as `count` rounds of 1 frame (merge_rounds): the
    series have `count` entries, as many as `resolution` has for 2."""
    one = _first_frames(plain, 1)
    for run in one["runs"]:
        run["stats"], run["process_cpu_stats"] = bench.stats_ms(run["frame_ms"]), bench.stats_ms(run["frame_process_cpu_ms"])
    order = [{"scene": r["scene"], "label": r["label"], "round": k} for k in range(1, count + 1) for r in one["runs"]]
    return {**one, "rounds": {"count": count, "mode": "runs in turn", "order": order},
            "runs": [bench.merge_rounds([copy.deepcopy(r) for _ in range(count)]) for r in one["runs"]]}


def test_a_round_of_one_frame_keeps_the_resolution(round_runs):
    report = _one_frame_rounds(round_runs[1][0])
    assert bench.validate_report(report) == []
    for view in bench.round_reports(report):
        assert [r["resolution"] for r in view["runs"]] == [[64, 48], [64, 48]]
        assert all(r["settings"] == p["settings"] for r, p in zip(view["runs"], round_runs[1][0]["runs"]))
        assert bench.validate_report(view) == [], bench.validate_report(view)
    view = bench.round_view(round_runs[3][0]["runs"][0], 1)  # a round's own RSS at its start and end
    assert view["rss_mb"]["start"] == round_runs[3][0]["runs"][0]["rounds"]["per_round"][1]["rss_mb"]["start"]


def test_a_rounds_reports_tables_say_first_what_their_ratios_are(round_runs):
    """Rounds with rsm-cache off / on: the Rounds paragraph before Tables 1 and 2 (whose numbers
    are over all rounds too), Table 2 saying that its ratio is the median round's, and a round
    over a run of 0 ms an `inf` ratio as in a plain report."""
    report = copy.deepcopy(round_runs[3][0])
    off, on = report["runs"]
    for run, cache in ((off, False), (on, True)):
        run["settings"] = {**run["settings"], "shading": "block", "rsm_cache": cache}
        run["sweep"] = {"rsm-cache": cache}
    assert bench.cache_pairs(report) == [(off, on)]
    md = bench.markdown_report(report)
    assert md.index("**Rounds.**") < md.index("**Table 1") < md.index("**Table 2")
    assert "Per-frame / pool: the median round's ratio, then every round's" in md
    assert bench._ratio(math.inf, 1.0) == "inf" and bench._ratio(1.0, 0.0) == "inf" and bench._ratio(30.0, 2.0) == "15x"
    pixel, block = copy.deepcopy(round_runs[3][0])["runs"]
    _with_medians(pixel, [300.0, 300.0, 300.0])
    _with_medians(block, [0.0, 0.0, 80.0])  # ratios inf, inf, 3.75: the median round's inf
    md = bench.markdown_report({**round_runs[3][0], "runs": [pixel, block]})
    assert "| cornell | shading=pixel | shading=block | inf (rounds: inf, inf, 3.75x) |" in md
    assert "infx" not in md


def test_the_plot_of_a_rounds_report_says_its_times_are_over_all_rounds(round_runs):
    import matplotlib.pyplot as plt

    for rounds, words in ((3, "; 3 rounds, each run's times over all of them"), (1, "")):
        fig = bench.report_figure(round_runs[rounds][0])
        title = fig._suptitle.get_text()
        plt.close(fig)
        assert title.endswith("64x48" + words), title


@pytest.mark.parametrize("args, why", [
    (["--width", "64"], "--width 64 is under 128"),
    (["--vpls", "100000"], "--vpls 100000 is over "),
])
def test_uniform_loads_script_refuses_what_it_cannot_measure_in_one_line(args, why):
    """bench/uniform_loads.py rounds the width down to whole 128-wide workgroups: --width 64 made a
    0-wide target and ended in moderngl's 'invalid color attachment' traceback; more VPLs than a
    uniform block holds (65536 bytes, 1365 VPLs on llvmpipe) in the linker's. Now one line (not
    argparse's usage too), exit 2."""
    import os
    import subprocess
    import sys

    run = subprocess.run([sys.executable, str(ROOT / "bench" / "uniform_loads.py"), *args],
                         capture_output=True, text=True, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert run.returncode == 2 and run.stdout == "", run.stdout
    assert run.stderr.count("\n") == 1 and run.stderr.startswith(f"uniform_loads.py: error: {why}"), run.stderr


def _table_cells(md: str) -> list[list[int]]:
    """Each Markdown table of `md` as the number of cells of each of its rows (GFM: a cell ends at
    a `|` not escaped by a backslash)."""
    import re

    tables, rows = [], []
    for line in [*md.splitlines(), ""]:
        if line.startswith("|"):
            rows.append(len(re.findall(r"(?<!\\)\|", line.replace("\\\\", ""))) - 1)
        elif rows:
            tables, rows = [*tables, rows], []
    return tables


@pytest.mark.parametrize("name", ["tables.json", "sibenik.json"])
def test_markdown_cells_escape_a_pipe_in_a_scene_name_and_a_label(name):
    """A scene file named `a|b.toml` (and a label, a pass of that text): each row of every table
    keeps its header's cells, the name read back as it is; a newline is escaped onto the line."""
    from app import bench_compare as bc

    report = json.loads((ROOT / "docs" / "bench" / name).read_text())
    for run in report["runs"]:
        run["scene"] = "a|b\\|c\nd"
    md = bench.markdown_report(report)
    cmp = bc.compare_reports(report, report)
    for pr in cmp["pairs"]:
        pr["label"] += " x|y"
    for text in (md, bc.compare_markdown(cmp)):
        tables = _table_cells(text)
        assert tables and all(len(set(t)) == 1 for t in tables), tables
        assert "| a\\|b\\\\\\|c\\\\nd |" in text
    assert bench.md_cell("a|b") == "a\\|b" and bench.md_cell("plain") == "plain"


@pytest.mark.parametrize("args, why", [
    (["--frames", "0"], "--frames 0: at least 1"),
    (["--rounds", "0", "--budget", "-1"], "--rounds 0, --budget -1: at least 1"),
    (["--frames", "1", "--rounds", "1", "--scene", "nosuch"], "nosuch: no such scene file or built-in scene"),
])
def test_light_plan_script_refuses_what_it_cannot_measure_in_one_line(args, why):
    """bench/light_plan.py --frames 0 ended in a StatisticsError traceback, --rounds 0 printed a
    table of empty cells with exit 0, an unknown --scene a SceneError traceback: one line, exit 2."""
    import subprocess

    run = subprocess.run([sys.executable, "bench/light_plan.py", *args], capture_output=True, text=True, cwd=ROOT,
                         env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=120)
    assert run.returncode == 2 and run.stdout == "", run.stdout
    assert run.stderr.count("\n") == 1 and run.stderr.startswith(f"light_plan.py: error: {why}"), run.stderr


def test_light_plan_script_times_the_older_tree_the_docs_name(tmp_path):
    """docs/architecture.md runs bench/light_plan.py on `d220807`'s tree (PYTHONPATH=old: each
    pool planned apart, SlotPool.plan, no LightPlan nor outputs.run_main there): it runs and
    prints its table. Skipped in a copy without that commit (a tarball)."""
    import subprocess
    import tarfile

    git = subprocess.run(["git", "archive", "d220807", "app"], cwd=ROOT, capture_output=True)
    if git.returncode != 0:
        pytest.skip("no d220807 in this checkout's history")
    old = tmp_path / "old"
    old.mkdir()
    (tmp_path / "app.tar").write_bytes(git.stdout)
    with tarfile.open(tmp_path / "app.tar") as t:
        t.extractall(old, filter="data")
    run = subprocess.run([sys.executable, "bench/light_plan.py", "--frames", "3", "--rounds", "1"], cwd=ROOT,
                         env={**os.environ, "PYTHONPATH": str(old)}, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0 and run.stdout.count("\n") == 4 and "| 108 spots, 216 slots | " in run.stdout, run
