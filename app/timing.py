"""Per-pass timing: GL timer queries where the driver's values are believable, else CPU fences.

`PassTimer.attach(frame)` wraps each pass's `execute` (an instance attribute, so Frame.render()
runs the wrapper; passes a Frame gains later are wrapped on the next attach). Methods:

- "gl_query": a GL_TIME_ELAPSED query around each pass; values are GPU nanoseconds. The frame is
  not fenced per pass, so its wall time is the real one. The CPU time spent inside each
  execute() (uploads, read-backs, numpy work such as VPL selection) is recorded beside it.
- "cpu_fence": ctx.finish() after each pass and a CPU clock (time.perf_counter) around it.

Drivers can answer garbage: Mesa's llvmpipe has been seen to return 4294967295 ns for every
query; Mesa 22.3's llvmpipe answers that for the first query of a new Frame, and without fences
its pass intervals overlap (they sum to more than the frame's wall time). So in "auto" mode the
warm-up frames of a run calibrate: all but the last are timed both ways, each pass's query must
be a plausible number (`query_problem`) and agree with its fenced CPU time
(`calibration_problem`); the last warm-up frame is a trial run with queries alone, whose values
must fit in the frame's wall time and match the fenced per-pass times (`trial_problem`). Queries are used only if the last fenced frame and the trial
pass, else fences. Measured frames are still checked against the wall clock; the first bad one
switches the rest of the run to fences. A report of several runs times them all one way
(`use_fences`, see app.bench.run_bench): per-pass times from two timers are not comparable.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Mapping

from .errors import UserError

# what drivers answer when a query has no result: all ones in 32 or 64 bits
SENTINELS = (0xFFFFFFFF, 0xFFFFFFFFFFFFFFFF)

METHODS = ("auto", "gl_query", "cpu_fence")
LABELS = {"gl_query": "GL timer queries (GL_TIME_ELAPSED, GPU time per pass)",
          "cpu_fence": "ctx.finish()-fenced CPU clock per pass"}


def query_problem(values_ns: Mapping[str, object], wall_s: float) -> str | None:
    """Why one frame's timer-query values (pass -> ns) cannot be true, or None if they can.

    wall_s: CPU wall time of the whole frame (s, up to its ctx.finish()). Passes run one after
    the other on the GPU and the wall clock encloses them all, so their sum cannot exceed it
    (5% + 0.5 ms of slack for the two clocks).
    """
    if not values_ns:
        return "no query values"
    for name, v in values_ns.items():
        if isinstance(v, bool) or not isinstance(v, int):
            return f"pass {name}: query value {v!r} is not an integer"
        if v in SENTINELS:
            return f"pass {name}: query returned {v} ns (an all-ones sentinel)"
        if v < 0:
            return f"pass {name}: query returned a negative time ({v} ns)"
    vals = list(values_ns.values())
    total_s = sum(vals) * 1e-9
    if total_s > 1.05 * wall_s + 5e-4:
        return f"passes sum to {total_s * 1e3:.1f} ms of GPU time in a {wall_s * 1e3:.1f} ms frame"
    if wall_s > 5e-3 and total_s < 1e-3 * wall_s:
        return f"passes sum to {total_s * 1e6:.1f} us in a {wall_s * 1e3:.1f} ms frame (all zero?)"
    if len(vals) >= 3 and len(set(vals)) == 1 and vals[0] > 0:
        return f"every pass took exactly {vals[0]} ns"
    return None


def calibration_problem(values_ns: Mapping[str, object], fenced_s: Mapping[str, float], wall_s: float) -> str | None:
    """query_problem, and each pass's query within its ctx.finish()-fenced CPU time (+25%, +1 ms).
    (A query may be far below it: a pass can spend its time on the CPU, like the VPL selection.)"""
    problem = query_problem(values_ns, wall_s)
    if problem is not None:
        return problem
    for name, v in values_ns.items():
        cpu = fenced_s.get(name, 0.0)
        if v * 1e-9 > 1.25 * cpu + 1e-3:
            return f"pass {name}: query says {v * 1e-6:.2f} ms, fenced CPU clock {cpu * 1e3:.2f} ms"
    return None


def trial_problem(values_ns: Mapping[str, object], wall_s: float, fenced_query_s: Mapping[str, float]) -> str | None:
    """query_problem for an unfenced frame, and every pass whose query said 5 ms or more in the last
    fenced frame (`fenced_query_s`, s) within a third to three times that now, and none over three
    times its fenced value + 0.1 ms. A driver that times its queue, not the passes, moves one
    pass's work into the next once the fences are gone: seen on llvmpipe, where the passes that
    draw nothing (every map in the pool) then share a value of up to a millisecond. The slack is
    for a loaded machine and a moving camera."""
    problem = query_problem(values_ns, wall_s)
    if problem is not None:
        return problem
    for name, ref in fenced_query_s.items():
        if name not in values_ns:
            continue
        q = values_ns[name] * 1e-9
        if (ref >= 5e-3 and not ref / 3 <= q <= 3 * ref) or q > 3 * ref + 1e-4:
            return f"pass {name}: query said {q * 1e3:.3f} ms unfenced, {ref * 1e3:.3f} ms fenced a frame before"
    return None


@dataclass
class FrameTiming:
    """One frame: wall time (s, CPU clock to ctx.finish()), per-pass seconds, how they were taken.

    method: "gl_query" (GPU time from timer queries), "cpu_fence" (ctx.finish() after each pass),
    "calibration" (both; pass_s are the fenced CPU times), or "cpu_unfenced" (the frame whose
    queries were found bad: CPU time spent in each execute(), without fences).
    """

    wall_s: float
    pass_s: dict[str, float]
    cpu_s: dict[str, float]  # wall time spent inside each execute() call (fence included when fenced)
    method: str
    problem: str | None = None
    # process CPU time (all threads: with llvmpipe its rasterizer threads, i.e. the "GPU" work)
    # of the frame and, fenced or not, between each pass's start and its return (s)
    process_cpu_s: float = 0.0
    pass_process_cpu_s: dict[str, float] | None = None


class PassTimer:
    """Times the passes of Frames with timer queries (validated) or ctx.finish() + CPU clock.

    One PassTimer per context: its query objects (moderngl cannot release them) are made once
    per pass name and reused by every Frame it is attached to.
    """

    def __init__(self, ctx, method: str = "auto", clock: Callable[[], float] = time.perf_counter,
                 cpu_clock: Callable[[], float] = time.process_time):
        if method not in METHODS:
            raise ValueError(f"timer method {method!r} is not one of {', '.join(METHODS)}")
        self.ctx = ctx
        self.requested = method
        self.clock = clock
        self.cpu_clock = cpu_clock
        self.method = "cpu_fence" if method == "cpu_fence" else "gl_query"
        self.reason = "requested" if method != "auto" else "not calibrated yet"
        self._queries: dict = {}
        self._mode = self.method
        self._ran: list[str] = []
        self._cpu: dict[str, float] = {}
        self._proc: dict[str, float] = {}
        self._frame_t0 = 0.0
        self._frame_p0 = 0.0
        self._warm_up = False
        self._calibration: list[str | None] = []
        self._trial: list[str | None] = []
        self._last_fenced: dict[str, float] = {}
        self._settled = False  # auto mode after use_fences(): fenced, no more calibration

    @property
    def calibrates(self) -> bool:
        """Whether each run's warm-up frames check the timer queries (auto mode, not settled)."""
        return self.requested == "auto" and not self._settled

    def use_fences(self, reason: str) -> None:
        """Auto mode: time every later run with ctx.finish() fences and skip the calibration
        (a report whose runs must all be timed one way, once one of them refused the queries)."""
        self._settled = True
        self.method, self.reason = "cpu_fence", reason

    # -- wiring ------------------------------------------------------------------------------
    def attach(self, frame) -> None:
        """Wrap every pass of `frame` not yet wrapped by this timer (idempotent)."""
        for name, p in frame.passes.items():
            if getattr(p.execute, "_timed_by", None) is self:
                continue
            p.execute = self._wrap(name, p.execute)

    def _wrap(self, name: str, execute):
        def timed():
            t0, p0 = self.clock(), self.cpu_clock()
            if self._mode in ("gl_query", "calibration", "trial"):
                with self._query(name):
                    execute()
            else:
                execute()
            if self._mode in ("cpu_fence", "calibration"):
                self.ctx.finish()
            self._cpu[name] = self.clock() - t0
            self._proc[name] = self.cpu_clock() - p0
            self._ran.append(name)

        timed._timed_by = self
        timed.__wrapped__ = execute
        return timed

    def _query(self, name: str):
        if name not in self._queries:
            self._queries[name] = self.ctx.query(time=True)
        return self._queries[name]

    # -- a run ---------------------------------------------------------------------------------
    def start_run(self) -> None:
        """Forget the last run's calibration (a new Frame may answer differently)."""
        self._calibration = []
        self._trial = []
        if self.calibrates:
            self.method = "gl_query"
            self.reason = "not calibrated yet"

    def decide(self) -> str:
        """After the calibration frames (auto mode): the method for the measured frames."""
        if not self.calibrates:
            return self.method
        cal, trial = self._calibration, self._trial
        if not cal:
            self.method, self.reason = "cpu_fence", "no warm-up frame to check GL timer queries against the CPU clock"
        elif cal[-1] is not None:
            self.method = "cpu_fence"
            self.reason = f"GL timer queries are not believable here: {cal[-1]}"
        elif trial and trial[-1] is not None:
            self.method = "cpu_fence"
            self.reason = f"GL timer queries are not believable here without fences: {trial[-1]}"
        else:
            self.method = "gl_query"
            self.reason = (f"GL timer queries agreed with the fenced CPU clock in {cal.count(None)} of "
                           f"{len(cal)} warm-up frames, the last included"
                           + (", and matched them in an unfenced one" if trial else ""))
        return self.method

    # -- per frame -----------------------------------------------------------------------------
    def begin_frame(self, calibrate: str | None = None) -> None:
        """Call right before Frame.render(): drains earlier GPU work, starts the frame clock.
        calibrate (auto mode only; see decide()): "fenced" times this frame both ways, "trial"
        with queries alone, checked against the frame's wall time. Any calibrate value marks a
        warm-up frame: with method "gl_query" requested, its unbelievable queries are not fatal."""
        if calibrate not in (None, "fenced", "trial"):
            raise ValueError(f"calibrate={calibrate!r}")
        self._mode = {"fenced": "calibration", "trial": "trial"}.get(calibrate) if (calibrate and self.calibrates) else self.method
        self._warm_up = calibrate is not None
        self.ctx.finish()
        self._ran = []
        self._cpu = {}
        self._proc = {}
        self._frame_t0, self._frame_p0 = self.clock(), self.cpu_clock()

    def end_frame(self) -> FrameTiming:
        """Call right after Frame.render()."""
        self.ctx.finish()
        wall = self.clock() - self._frame_t0
        proc = self.cpu_clock() - self._frame_p0
        cpu = {n: self._cpu[n] for n in self._ran}
        extra = (proc, {n: self._proc[n] for n in self._ran})
        mode = self._mode
        if mode == "cpu_fence":
            return FrameTiming(wall, dict(cpu), cpu, "cpu_fence", None, *extra)
        vals = {n: self._queries[n].elapsed for n in self._ran}
        if mode == "calibration":
            problem = calibration_problem(vals, cpu, wall)
            self._calibration.append(problem)
            self._last_fenced = {n: v * 1e-9 for n, v in vals.items()} if problem is None else {}
            return FrameTiming(wall, dict(cpu), cpu, "calibration", problem, *extra)
        if mode == "trial":
            problem = trial_problem(vals, wall, self._last_fenced)
            self._trial.append(problem)
            return FrameTiming(wall, {n: v * 1e-9 for n, v in vals.items()}, cpu, "calibration", problem, *extra)
        problem = query_problem(vals, wall)
        if problem is None:
            return FrameTiming(wall, {n: v * 1e-9 for n, v in vals.items()}, cpu, "gl_query", None, *extra)
        if self.requested == "gl_query":
            if self._warm_up:  # not measured: the first queries of a new Frame may answer nothing (llvmpipe)
                return FrameTiming(wall, dict(cpu), cpu, "cpu_unfenced", problem, *extra)
            raise UserError(f"--timer gl_query: GL timer queries are not believable here: {problem} "
                            "(--timer auto checks them and falls back to the fenced CPU clock)")
        self.method = "cpu_fence"
        self.reason = f"GL timer queries turned unbelievable mid-run: {problem}"
        return FrameTiming(wall, dict(cpu), cpu, "cpu_unfenced", problem, *extra)

    @property
    def label(self) -> str:
        return LABELS[self.method]
