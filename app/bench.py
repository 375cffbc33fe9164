"""`radiance bench`: frame rate and per-pass timings along a deterministic camera path.

Every run renders `warmup + frames` frames of one scene with one Settings. Frame k is rendered
at simulated time t = k * dt (not wall time): the camera follows the scene's `[bench]` key
frames (a closed Catmull-Rom loop over `bench_seconds`), or when there are none an orbit: the
scene camera turned about the bounds' centre; spot lights spin by their own rate and `--sun-spin` turns the sun about +Y, both in
simulated time. So two runs see the same frames, and the buffer pool's work depends only on
what moves. Pass times come from app.timing (GL timer queries where believable, else
ctx.finish()-fenced CPU clock), one timer for every run of a report; the output says which.

Per frame the record holds the wall time (`frame_ms`, CPU clock to ctx.finish()), the process's
CPU time (`frame_process_cpu_ms`, all threads: on llvmpipe that is the rendering work itself,
and unlike the wall time it does not grow when other processes share the cores), and per pass
the timed time (`pass_ms`: GPU time with queries, fenced wall time otherwise), the wall time
inside its execute() (`pass_call_ms`) and the process CPU time over it (`pass_process_cpu_ms`).

`--rounds N` runs every configuration of a scene N times in turn (round 1: each configuration's
whole run, round 2: each again, ...), every run a plain one, so that a slow stretch of a shared
machine falls on all configurations alike; a configuration's record then holds the frames of all
its rounds, each round's statistics and the rounds' spread, and ratios between runs in the
Markdown are taken per round, the median round's reported (see "rounds" below).

Outputs: a summary on stdout, JSON (`--json`, checked by `validate_report`), Markdown laid out
like the paper's Tables 1 and 2 (`--markdown`), and a plot (`--plot`: FPS vs VPL count per mode
of the runs with indirect light, stacked per-pass bars). A tqdm progress bar on stderr where it is a
terminal (none in a log or a pipe, as capture's and reference's).
"""

from __future__ import annotations

import dataclasses
import datetime
import itertools
import json
import math
import os
import platform
import shlex
import sys
from pathlib import Path

import numpy as np

from .errors import UserError
from .scene import Camera, DirectionalLight, Scene, load_scene, printable
from .settings import Settings

SCHEMA = "radiance-bench/1"
DEFAULT_SCENES = ("cave", "building")


def _on_off(text: str) -> bool:
    if text not in ("on", "off"):
        raise ValueError(f"{text!r} is not on or off")
    return text == "on"


def _int(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise ValueError(f"{text!r} is not an integer") from None


def _shading(text: str) -> str:
    if text not in ("pixel", "block"):
        raise ValueError(f"{text!r} is not pixel or block")
    return text


def _ao_resolution(text: str) -> str:
    if text not in ("full", "half"):
        raise ValueError(f"{text!r} is not full or half")
    return text


def _tone_map(text: str) -> str:
    from .passes.composite import TONE_MAPS

    if text not in TONE_MAPS:
        raise ValueError(f"{text!r} is not one of {', '.join(TONE_MAPS)}")
    return text


# --sweep KEY -> (Settings field, parser of one value)
SWEEP_KEYS = {
    "vpls": ("vpls", _int),
    "shading": ("shading", _shading),
    "rsm-cache": ("rsm_cache", _on_off),
    "tile": ("tile", _int),
    "block-sky": ("block_sky", _on_off),
    "gather-points": ("gather_points", _int),
    "dome-lights": ("dome_lights", _int),
    "area-lights": ("area_lights", _int),
    "soft-area-shadows": ("soft_area_shadows", _on_off),
    "soft-dome-shadows": ("soft_dome_shadows", _on_off),
    "light-culling": ("light_culling", _on_off),
    "ao": ("ao", _on_off),
    "ao-resolution": ("ao_resolution", _ao_resolution),
    "indirect": ("indirect", _on_off),
    "rsm-budget": ("rsm_budget", _int),
    "rsm-size": ("rsm_size", _int),
    "shadow-size": ("shadow_size", _int),
    "anisotropy": ("anisotropy", _int),
    "spot-shadows": ("spot_shadows", _on_off),
    "edge-aa": ("edge_aa", _on_off),
    "tone-map": ("tone_map", _tone_map),
    "vpl-seed": ("vpl_seed", _int),
    "direct": ("direct", _on_off),
}


def parse_sweeps(items: list[str] | None) -> list[tuple[str, list]]:
    """['vpls=256,512', 'rsm-cache=on,off'] -> [('vpls', [256, 512]), ('rsm-cache', [True, False])]."""
    out: list[tuple[str, list]] = []
    for item in items or []:
        key, sep, values = item.partition("=")
        key = key.strip()
        if not sep or not values.strip():
            raise UserError(f"--sweep {item!r}: expected KEY=V1,V2,...")
        if key not in SWEEP_KEYS:
            raise UserError(f"--sweep {item!r}: unknown key {key!r} (keys: {', '.join(SWEEP_KEYS)})")
        if any(k == key for k, _ in out):
            raise UserError(f"--sweep {key}: given twice")
        parse = SWEEP_KEYS[key][1]
        vals = []
        for v in values.split(","):
            if not v.strip():
                raise UserError(f"--sweep {item!r}: an empty value")
            try:
                val = parse(v.strip())
            except ValueError as exc:
                raise UserError(f"--sweep {key}: {exc}") from None
            if val in vals:  # two runs of one label: --compare could not tell them apart
                raise UserError(f"--sweep {key}: {v.strip()} given twice")
            vals.append(val)
        out.append((key, vals))
    return out


def sweep_configs(base: Settings, sweeps: list[tuple[str, list]]) -> list[tuple[dict, Settings]]:
    """The cartesian product of the sweeps over `base`: [(sweep values by key, Settings)]. A value
    out of its setting's range is a UserError naming the --sweep it came from."""
    for key, vals in sweeps:
        for v in vals:
            try:
                base.with_(**{SWEEP_KEYS[key][0]: v})
            except UserError as exc:
                raise UserError(f"--sweep {key}={_sweep_value(v)}: {exc}") from None
    keys = [k for k, _ in sweeps]
    out = []
    for combo in itertools.product(*[v for _, v in sweeps]):
        chosen = dict(zip(keys, combo))
        s = base.with_(**{SWEEP_KEYS[k][0]: v for k, v in chosen.items()})
        out.append((chosen, s))
    return out


def _sweep_value(v) -> str:
    return ("on" if v else "off") if isinstance(v, bool) else str(v)


def sweep_label(chosen: dict) -> str:
    return " ".join(f"{k}={_sweep_value(v)}" for k, v in chosen.items()) or "default"


# -- the deterministic path ------------------------------------------------------------------

def _catmull_rom(p0, p1, p2, p3, s: float) -> np.ndarray:
    return 0.5 * (2 * p1 + (p2 - p0) * s + (2 * p0 - 5 * p1 + 4 * p2 - p3) * s * s + (3 * p1 - p0 - 3 * p2 + p3) * s ** 3)


def camera_at(scene: Scene, t: float) -> Camera:
    """The bench camera at simulated time t (s): the scene's key frames as a closed Catmull-Rom
    loop with one lap per `bench_seconds`, or without key frames an orbit: the scene camera, its
    position and target, turned about the vertical axis through the bounds' centre, one lap per
    `bench_seconds` (at t = 0 the scene camera; it looked at the centre, so that a sequence of an
    interior whose camera looks elsewhere began with a view the scene never set)."""
    cam = scene.camera
    kfs = scene.bench_keyframes
    period = max(scene.bench_seconds, 1e-6)
    if len(kfs) == 1:
        return Camera(np.array(kfs[0].position, np.float64), np.array(kfs[0].target, np.float64), cam.up, cam.fov_y)
    if kfs:
        n = len(kfs)
        u = (t / period % 1.0) * n
        i = int(math.floor(u)) % n
        s = u - math.floor(u)
        idx = [(i - 1) % n, i, (i + 1) % n, (i + 2) % n]
        pos = _catmull_rom(*[np.asarray(kfs[j].position, np.float64) for j in idx], s)
        tgt = _catmull_rom(*[np.asarray(kfs[j].target, np.float64) for j in idx], s)
    else:
        lo, hi = scene.bounds
        centre = (lo + hi) / 2
        rel = np.asarray(cam.position, np.float64) - centre
        radius = float(np.hypot(rel[0], rel[2]))
        if radius < 1e-6:
            radius = max(float(np.linalg.norm(hi - lo)), 1e-3)
        a = math.atan2(rel[2], rel[0]) + 2 * math.pi * t / period
        pos = np.array([centre[0] + radius * math.cos(a), centre[1] + rel[1], centre[2] + radius * math.sin(a)])
        tgt = _turned_about_y(np.asarray(cam.target, np.float64), centre, 2 * math.pi * t / period) \
            if float(np.hypot(rel[0], rel[2])) >= 1e-6 else centre
    if np.linalg.norm(tgt - pos) < 1e-9:
        tgt = pos + np.array([0.0, 0.0, -1.0])
    return Camera(pos, tgt, np.asarray(cam.up, np.float64), cam.fov_y)


def _turned_about_y(p: np.ndarray, centre: np.ndarray, a: float) -> np.ndarray:
    """p turned by a radians about the vertical axis through centre, in camera_at's orbit's sense
    (+x toward +z)."""
    x, z = p[0] - centre[0], p[2] - centre[2]
    c, s = math.cos(a), math.sin(a)
    return np.array([centre[0] + c * x - s * z, p[1], centre[2] + s * x + c * z])


def spun_sun(sun: DirectionalLight, deg_per_s: float, t: float) -> DirectionalLight:
    """The sun turned about +Y by deg_per_s * t degrees (same sense as SpotLight.at_time)."""
    a = math.radians(deg_per_s * t)
    c, s = math.cos(a), math.sin(a)
    d = sun.direction
    return dataclasses.replace(sun, direction=np.array([c * d[0] + s * d[2], d[1], -s * d[0] + c * d[2]], np.float64))


# -- machine facts ---------------------------------------------------------------------------

def rss_mb() -> float:
    """Resident set size of this process in MB (/proc/self/status; peak RSS where there is no /proc)."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    import resource

    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / (1024.0 * 1024.0) if sys.platform == "darwin" else peak / 1024.0


def code_info() -> dict:
    """The code that ran: the package version and, in a git checkout, its commit and whether the
    tree had changes (so two reports say which code they timed)."""
    import subprocess

    from . import ROOT, __version__

    info = {"version": __version__, "commit": None, "dirty": None}
    try:
        run = dict(cwd=ROOT, capture_output=True, text=True, timeout=10)
        # only the package's own checkout: an installed package inside some other repository
        # (a venv in a project) must not report that project's commit
        top = subprocess.run(["git", "rev-parse", "--show-toplevel"], **run)
        if top.returncode != 0 or Path(top.stdout.strip()).resolve() != Path(ROOT).resolve():
            return info
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], **run)
        if head.returncode == 0:
            info["commit"] = head.stdout.strip()
            status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], **run)
            info["dirty"] = bool(status.stdout.strip()) if status.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        pass
    return info


def machine_info() -> dict:
    model = platform.processor() or "?"
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.lower().startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    info = {"cpu_model": model, "cores": os.cpu_count() or 0, "platform": platform.platform(),
            "python": platform.python_version()}
    if hasattr(os, "sched_getaffinity"):
        info["cores_usable"] = len(os.sched_getaffinity(0))
    return info


# numpy's percentile q of n frames (linear interpolation) lies between the two slowest frames
# while (n - 1) q / 100 > n - 2: up to 20 frames for p95, 100 for p99. The tables mark such
# values (TAIL_MARK); the JSON keeps numpy's number beside the run's frame count.
TAIL_FRAMES = {"p95": 21, "p99": 101}  # the fewest frames whose percentile is not between the two slowest
TAIL_MARK = "*"
MD_MARK = "\\*"  # (Markdown: a literal asterisk)
TAIL_NOTE = (f"{TAIL_MARK} p95 of 20 frames or fewer, p99 of 100 or fewer: numpy's interpolation between the two "
             "slowest frames, not a tail percentile (--frames 21 or 101 and more for one)")


def warmup_note(warmup: int, need: int) -> str:
    """The line said where --warmup is below the frames a run's Frame settles in (`need`,
    Frame.settling_frames): the measured frames then hold its one-off work (a spike of 3x the
    steady frame at frame 2 of an area-lit run at --warmup 1, and no word of why)."""
    one_off = ["a run's first frame renders its light maps (and on llvmpipe compiles each program at its first "
               "draw)"] if warmup < 1 else []
    if need > 1:
        second = "its second frame" if one_off else "a run's second frame"
        one_off.append(f"{second} makes the depth ranges of the soft area shadows' maps (made the frame after them)")
    return f"note: --warmup {warmup} measures one-off work: {'; '.join(one_off)} (--warmup {need} or more leaves it out)"


def percentile_text(run: dict, key: str, width: int = 0, mark: str = TAIL_MARK) -> str:
    """A run's p95 or p99 frame time (ms) for a table, marked when too few frames make it (width:
    the number's, then the mark or a space)."""
    few = measured_frames(run) < TAIL_FRAMES[key]
    return f"{run['stats'][key]:{width}.1f}" + (mark if few else " " if width else "")


def few_frames(runs: list) -> bool:
    """Whether a run's p95 or p99 is marked (fewer frames than TAIL_FRAMES)."""
    return any(measured_frames(r) < max(TAIL_FRAMES.values()) for r in runs)


def stats_ms(values_ms) -> dict:
    """mean, median, p95, p99, min, max (ms) and FPS (1000 / mean) and FPS at the median."""
    a = np.asarray(values_ms, np.float64)
    if a.size == 0:
        return {k: 0.0 for k in ("mean", "median", "p95", "p99", "min", "max", "fps", "fps_median")}
    mean, med = float(a.mean()), float(np.median(a))
    return {
        "mean": mean, "median": med, "p95": float(np.percentile(a, 95)), "p99": float(np.percentile(a, 99)),
        "min": float(a.min()), "max": float(a.max()),
        "fps": 1000.0 / mean if mean > 0 else 0.0, "fps_median": 1000.0 / med if med > 0 else 0.0,
    }


# -- rounds ------------------------------------------------------------------------------------
# `--rounds N` runs every configuration of a scene N times in turn (round 1: each config's whole
# run, round 2: each again, ...), each round's run a plain run (its own Frame, warm-up and camera
# path from t = 0). A configuration's record then holds every frame of its N runs, round after
# round (`frames` stays the frames of one run: the series have frames x N entries), its stats
# over them all, and `rounds`: each round's statistics, the round medians and their spread.

def round_count(obj: dict) -> int:
    """The rounds of a run or a report (1 for a plain one)."""
    r = obj.get("rounds")
    return int(r["count"]) if isinstance(r, dict) and "count" in r else 1


def measured_frames(run: dict) -> int:
    """The frames a run's statistics are over: frames of one run x rounds."""
    return run["frames"] * round_count(run)


def _spread(values) -> float:
    """(max - min) / median of the round medians: 0 when the rounds agree."""
    med = float(np.median(values))
    return float((max(values) - min(values)) / med) if med > 0 else 0.0


def _pass_stats(pass_ms: dict) -> dict:
    return {n: {k: v for k, v in stats_ms(ms).items() if not k.startswith("fps")}  # a pass has no frame rate
            for n, ms in pass_ms.items()}


SERIES = ("frame_ms", "frame_process_cpu_ms", "timer_method", "time_s", "rsm_rendered")
SERIES_BY_NAME = ("pass_ms", "pass_call_ms", "pass_process_cpu_ms", "counters")


def merge_rounds(recs: list[dict]) -> dict:
    """One configuration's N runs (round order) as one record: every per-frame series the runs'
    one after the other, the statistics over all of them, and `rounds` (validate_report)."""
    if len(recs) == 1:
        return recs[0]
    first = recs[0]
    out = dict(first)
    for key in SERIES:
        out[key] = [x for r in recs for x in r[key]]
    for key in SERIES_BY_NAME:
        names = dict.fromkeys(n for r in recs for n in r[key])  # (a pass absent in a round: zeros there)
        out[key] = {n: [x for r in recs for x in r[key].get(n, [0] * len(r["frame_ms"]))] for n in names}
    out["rss_mb"] = {"start": first["rss_mb"]["start"],
                     "per_frame": [x for r in recs for x in r["rss_mb"]["per_frame"]], "end": recs[-1]["rss_mb"]["end"]}
    out["stats"] = stats_ms(out["frame_ms"])
    out["process_cpu_stats"] = stats_ms(out["frame_process_cpu_ms"])
    out["pass_stats"] = _pass_stats(out["pass_ms"])
    out["timer"] = {**first["timer"], "methods_used": sorted(set(out["timer_method"])),
                    "problems": [p for r in recs for p in r["timer"]["problems"]][:3]}
    medians = [r["stats"]["median"] for r in recs]
    out["rounds"] = {
        "count": len(recs), "medians": medians, "spread": _spread(medians),
        "process_cpu_medians": [r["process_cpu_stats"]["median"] for r in recs],
        "per_round": [{"stats": r["stats"], "process_cpu_stats": r["process_cpu_stats"], "timer": r["timer"],
                       "rss_mb": {"start": r["rss_mb"]["start"], "end": r["rss_mb"]["end"]}} for r in recs],
    }
    return out


def round_view(run: dict, k: int) -> dict:
    """Round k (from 0) of a run as a plain run: every per-frame series (SERIES, SERIES_BY_NAME,
    rss_mb.per_frame) cut to that round's frames, the statistics of those, the round's timer and
    RSS (a plain run: itself). Nothing else is cut, whatever its length (`resolution` has 2
    entries, as many as the series of 1 frame x 2 rounds)."""
    n, count = run["frames"], round_count(run)
    if count == 1:
        return run
    if not 0 <= k < count:
        raise IndexError(f"round {k} of {count}")
    cut = slice(k * n, (k + 1) * n)
    out = {key: v for key, v in run.items() if key not in ("rounds", "stats", "process_cpu_stats", "pass_stats", "timer")}
    for key in SERIES:
        if key in run:
            out[key] = run[key][cut]
    for key in SERIES_BY_NAME:
        if key in run:
            out[key] = {name: v[cut] for name, v in run[key].items()}
    per = (run["rounds"].get("per_round") or [{}] * count)[k]
    if isinstance(run.get("rss_mb"), dict):
        out["rss_mb"] = {**run["rss_mb"], **per.get("rss_mb", {})}
        if "per_frame" in run["rss_mb"]:
            out["rss_mb"]["per_frame"] = run["rss_mb"]["per_frame"][cut]
    if "frame_ms" in run:
        out["stats"] = stats_ms(out["frame_ms"])
    if "frame_process_cpu_ms" in run:
        out["process_cpu_stats"] = stats_ms(out["frame_process_cpu_ms"])
    if "pass_stats" in run:
        out["pass_stats"] = _pass_stats(out["pass_ms"])
    if "timer" in run:
        out["timer"] = per.get("timer", run["timer"])
    return out


def round_reports(report: dict) -> list[dict]:
    """The report as one report per round, each run cut to that round (round_view): [report] for
    a plain one."""
    count = round_count(report)
    if count == 1:
        return [report]
    rest = {key: v for key, v in report.items() if key not in ("rounds", "runs")}
    return [{**rest, "runs": [round_view(r, k) for r in report["runs"]]} for k in range(count)]


def median_round(values: list[float]) -> int:
    """The round whose value is the median (of an even count the upper one of the middle two)."""
    return sorted(range(len(values)), key=values.__getitem__)[len(values) // 2]


def round_ratios(a: dict, b: dict, value) -> tuple[float, list[float]]:
    """value(round of a) / value(round of b) in each round, and the median round's ratio (the
    runs' own ratio for plain runs)."""
    count = min(round_count(a), round_count(b))
    ratios = []
    for k in range(count):
        x, y = value(round_view(a, k)), value(round_view(b, k))
        ratios.append(x / y if y > 0 else math.inf)
    return ratios[median_round(ratios)], ratios


# -- running ---------------------------------------------------------------------------------

def run_one(ctx, timer, scene: Scene, settings: Settings, frames: int, warmup: int = 3, dt: float = 1 / 30,
            sun_spin: float = 0.0, progress=None, label: str = "default", sweep: dict | None = None,
            settling: list | None = None) -> dict:
    """Render warmup + frames frames of `scene` and return one run's record (see validate_report);
    `settling` (a list): the Frame's settling_frames appended where the warm-up is shorter."""
    from .frame import Frame

    scene = dataclasses.replace(scene)  # --sun-spin assigns scene.sun: keep the caller's scene as loaded
    base_sun = scene.sun
    frame = Frame(ctx, scene, settings)
    rec = {
        "scene": scene.name, "label": label, "sweep": dict(sweep or {}), "settings": settings.as_dict(),
        "resolution": [settings.width, settings.height], "frames": frames, "warmup": warmup, "dt": dt,
        "sun_spin_deg_per_s": sun_spin, "frame_ms": [], "frame_process_cpu_ms": [], "pass_ms": {}, "pass_call_ms": {},
        "pass_process_cpu_ms": {}, "counters": {},
        "timer_method": [], "time_s": [], "rss_mb": {"start": rss_mb(), "per_frame": []},
    }
    problems = []
    try:
        timer.attach(frame)
        timer.start_run()
        for k in range(warmup + frames):
            t = k * dt
            if k == warmup:
                timer.decide()
                rec["timer"] = {"method": timer.method, "reason": timer.reason}
            if sun_spin and base_sun is not None:
                frame.scene.sun = spun_sun(base_sun, sun_spin, t)
            cam = camera_at(scene, t)
            timer.begin_frame(calibrate=None if k >= warmup else "trial" if (k == warmup - 1 and warmup > 1) else "fenced")
            frame.render(camera=cam, time_s=t)
            ft = timer.end_frame()
            if ft.problem and k >= warmup:
                problems.append(ft.problem)
            if k >= warmup:
                i = k - warmup
                rec["frame_ms"].append(ft.wall_s * 1e3)
                rec["frame_process_cpu_ms"].append(ft.process_cpu_s * 1e3)
                rec["timer_method"].append(ft.method)
                rec["time_s"].append(t)
                for name in ft.pass_s:
                    rec["pass_ms"].setdefault(name, [0.0] * i).append(ft.pass_s[name] * 1e3)
                    rec["pass_call_ms"].setdefault(name, [0.0] * i).append(ft.cpu_s[name] * 1e3)
                    rec["pass_process_cpu_ms"].setdefault(name, [0.0] * i).append(ft.pass_process_cpu_s[name] * 1e3)
                for name, v in frame.counters.items():
                    rec["counters"].setdefault(name, [0] * i).append(int(v))
                for d in (rec["pass_ms"], rec["pass_call_ms"], rec["pass_process_cpu_ms"], rec["counters"]):
                    for v in d.values():
                        v.extend([0] * (i + 1 - len(v)))
                rec["rss_mb"]["per_frame"].append(rss_mb())
            if progress is not None:
                progress.update(1)
        if settling is not None and warmup < frame.settling_frames:
            settling.append(frame.settling_frames)
    finally:
        frame.release()
    rec["rss_mb"]["end"] = rss_mb()
    rec["rsm_rendered"] = list(rec["counters"].get("rsm_rendered", [0] * frames))
    rec["stats"] = stats_ms(rec["frame_ms"])
    rec["process_cpu_stats"] = stats_ms(rec["frame_process_cpu_ms"])
    rec["pass_stats"] = _pass_stats(rec["pass_ms"])
    rec["timer"]["methods_used"] = sorted(set(rec["timer_method"]))
    rec["timer"]["problems"] = problems[:3]
    return rec


def check_scene_list(names: list[str]) -> None:
    """UserError for a scene file given twice (`cornell` and `scenes/cornell.toml` too) or two files
    of one scene name, since the report, --compare and --baseline tell runs apart by the scene's
    name: from the files (scene.peek_scene), before any is loaded."""
    from .scene import peek_scene, resolve_scene_path

    first: dict = {}
    for name in names:
        path = resolve_scene_path(name).resolve()
        if path in first:
            same = "" if first[path] == name else f" (as {first[path]})"
            raise UserError(f"SCENE {name}: given twice{same}; each scene is benched once")
        first[path] = name
    by_name: dict = {}
    for name in names:
        scene_name = peek_scene(name)[0]  # (None: a file that load_scene refuses)
        if scene_name is not None and scene_name in by_name:
            raise UserError(f"SCENE {by_name[scene_name]} and {name}: both scenes are named {scene_name!r}, "
                            "and the report tells runs apart by the scene's name")
        by_name[scene_name] = name


def refuse_sunless(sun_spin: float, sunless: list[str], command: str = "bench") -> None:
    """UserError for --sun-spin where these scenes have no sun: nothing would turn there (and a
    bench report would say the sun turned)."""
    if sun_spin and sunless:
        raise UserError(f"--sun-spin {sun_spin:g}: {', '.join(sunless)} {'has' if len(sunless) == 1 else 'have'} "
                        f"no sun to turn; {command} it without --sun-spin")


def check_sun_spin(sun_spin: float, scenes: list[str], command: str = "bench") -> None:
    """UserError for a --sun-spin that is not finite, or given for scenes whose files say they
    have no sun (scene.peek_scene): before the GL context starts and the meshes load (the rest
    are refused once loaded, refuse_sunless)."""
    from .scene import peek_scene

    if not math.isfinite(sun_spin):
        raise UserError(f"--sun-spin {sun_spin:g}: not a finite number of degrees per second")
    if sun_spin:
        refuse_sunless(sun_spin, [n for n, has in map(peek_scene, scenes) if has is False], command)


def check_run(scenes: list[str], frames: int, warmup: int, dt: float, sun_spin: float, rounds: int,
              configs: list = ()) -> None:
    """UserError for what run_bench would refuse before it renders, from the flags and the scene
    files alone: bench.run asks before it makes a GL context and loads the meshes. configs:
    sweep_configs' settings, each checked for too many spot shadow maps (direct.check_spot_maps)."""
    if frames < 1:
        raise UserError(f"--frames {frames}: must be at least 1")
    if warmup < 0:
        raise UserError(f"--warmup {warmup}: must be at least 0")
    if not (0 < dt < math.inf):
        raise UserError(f"--dt {dt:g}: must be > 0 and finite")
    if isinstance(rounds, bool) or not isinstance(rounds, int) or rounds < 1:
        raise UserError(f"--rounds {rounds}: must be at least 1")
    check_scene_list(scenes)
    check_sun_spin(sun_spin, scenes)
    from .passes.direct import check_spot_maps

    for name in scenes:
        for _, settings in configs:
            check_spot_maps(name, settings)


def run_bench(ctx, scenes: list[str], base: Settings, sweeps: list[tuple[str, list]], frames: int, warmup: int = 3,
              dt: float = 1 / 30, sun_spin: float = 0.0, timer_method: str = "auto", progress: bool = True,
              log=None, command: list[str] | None = None, timer=None, rounds: int = 1) -> dict:
    """Every scene x every sweep combination; returns the whole report (validate_report's schema).
    timer: the app.timing.PassTimer to time with (default: a new one of timer_method on ctx).

    rounds: per scene, every combination's run `rounds` times in turn (round 1: each combination,
    round 2: each again, ...), each run a plain one; a combination's record holds them all
    (merge_rounds) and the report's `rounds` the order they ran in. 1: one run each, no `rounds`.

    With timer_method "auto" every run of the report is timed one way, since per-pass times of
    two timers do not compare: GL timer queries while each run's warm-up frames find them
    believable; from the first run that refuses them (at its warm-up or mid-run) ctx.finish()
    fences for every run, the runs timed with queries before it measured again with fences."""
    from .context import describe
    from .outputs import progress_bar
    from .timing import LABELS, PassTimer

    configs = sweep_configs(base, sweeps)
    check_run(scenes, frames, warmup, dt, sun_spin, rounds, configs)
    loaded = [load_scene(name) for name in scenes]
    refuse_sunless(sun_spin, [sc.name for sc in loaded if sc.sun is None])
    report = {
        "schema": SCHEMA,
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "command": list(command or []),
        "machine": machine_info(),
        "code": code_info(),
        "gl": describe(ctx),
        "rss_mb": {"start": rss_mb()},
        "runs": [],
    }
    timer = PassTimer(ctx, timer_method) if timer is None else timer
    jobs = [(scene, chosen, s) for scene in loaded for chosen, s in configs]
    widths = name_widths([(scene.name, sweep_label(chosen)) for scene, chosen, _ in jobs])
    # (job, round) in the order they run: per scene, round after round of all its combinations
    order = [(i * len(configs) + j, r) for i in range(len(loaded)) for r in range(rounds) for j in range(len(configs))]
    bar = progress_bar(total=len(order) * (warmup + frames), progress=progress, unit="frame", dynamic_ncols=True)
    ran: list[dict] = []  # what ran, in order (re-measured runs too): the report's rounds.order
    settling: list[int] = []  # the settling frames of runs whose warm-up was shorter (warmup_note)

    def measure(key) -> dict:
        (scene, chosen, s), r = jobs[key[0]], key[1]
        label = sweep_label(chosen)
        bar.set_description(f"{scene.name} {label}" + (f" (round {r + 1}/{rounds})" if rounds > 1 else ""))
        rec = run_one(ctx, timer, scene, s, frames, warmup, dt, sun_spin, bar, label, chosen, settling)
        ran.append({"scene": scene.name, "label": label, "round": r + 1})
        if log is not None:
            bar.write((f"round {r + 1}/{rounds} " if rounds > 1 else "") + summary_line(rec, widths), file=sys.stdout)
        return rec

    done: dict = {}  # (job, round) -> its run
    try:
        for key in order:
            rec = measure(key)
            done[key] = rec
            if timer.calibrates and set(rec["timer_method"]) != {"gl_query"}:  # this run refused the queries
                again = [k for k, r in done.items() if set(r["timer_method"]) != {"cpu_fence"}]
                where = f"{rec['scene']} {rec['label']}" + (f" round {key[1] + 1}" if rounds > 1 else "")
                runs_again = f"{len(again)} run{'s' if len(again) != 1 else ''} timed with queries so far"
                redo = f"; the {runs_again} measured again" if again else ""
                timer.use_fences(f"{timer.reason} (run {where}); every run is timed with fences{redo}")
                if again and log is not None:
                    bar.write(f"timer: run {where} refused GL timer queries: measuring the {runs_again} again "
                              "with fences, so that every run is timed one way", file=sys.stdout)
                bar.total += len(again) * (warmup + frames)
                bar.refresh()
                for k in again:
                    done[k] = measure(k)
    finally:
        bar.close()
    runs = report["runs"]
    runs += [merge_rounds([done[(j, r)] for r in range(rounds)]) for j in range(len(jobs))]
    if rounds > 1:
        report["rounds"] = {"count": rounds, "mode": "runs in turn", "order": ran}
        if log is not None:
            for rec in runs:
                log(rounds_line(rec, widths))
    if log is not None and few_frames(runs):
        log(TAIL_NOTE)
    if log is not None and settling:
        log(warmup_note(warmup, max(settling)))
    report["rss_mb"]["end"] = rss_mb()
    used = sorted({m for r in runs for m in r["timer_method"]})
    method = timer.method  # every run's: one timer for the report (auto: use_fences)
    reason = timer.reason  # requested, or why every run is fenced
    if timer.calibrates:  # auto, and the warm-up of every run found the queries believable
        n = len(runs) * rounds
        reason = runs[0]["timer"]["reason"] + (f" (the first run; those of the other {n - 1} agreed too)"
                                               if n > 1 else "")
    report["timer"] = {"method": method, "methods_used": used, "requested": timer.requested,
                       "label": LABELS[method],
                       "reason": reason}
    return report


def rounds_line(rec: dict, widths: tuple[int, int] = (10, 34)) -> str:
    """A configuration over its rounds: the median of all its frames, each round's, their spread."""
    ro = rec["rounds"]
    return (f"{_name_columns(rec, widths)} {ro['count']} rounds x {rec['frames']} frames: median "
            f"{rec['stats']['median']:8.1f} ms; rounds {' / '.join(f'{m:.1f}' for m in ro['medians'])} "
            f"(spread {ro['spread']:.0%})")


def name_widths(names: list[tuple[str, str]]) -> tuple[int, int]:
    """The scene and label columns of the printed lines, as wide as the longest (scene, label) of a
    report: a scene named past 10 characters pushed the rest of its lines out of line."""
    return max([10] + [len(n) for n, _ in names]), max([34] + [len(lab) for _, lab in names])


def _name_columns(rec: dict, widths: tuple[int, int]) -> str:
    return f"{rec['scene']:<{widths[0]}} {rec['label']:<{widths[1]}}"


def summary_line(rec: dict, widths: tuple[int, int] = (10, 34)) -> str:
    st = rec["stats"]
    return (f"{_name_columns(rec, widths)} {rec['resolution'][0]}x{rec['resolution'][1]}  "
            f"mean {st['mean']:8.1f} ms  median {st['median']:8.1f}  p95 {percentile_text(rec, 'p95', 8)} "
            f"p99 {percentile_text(rec, 'p99', 8)} "
            f"FPS {st['fps']:6.2f}  RSM lights/frame {_per_frame(rec, 'rsm_lights_rendered'):>5}  "
            f"RSM tiles/frame {_per_frame(rec, 'rsm_rendered'):>5}  "
            f"shadow maps/frame {_per_frame(rec, 'shadow_rendered'):>6}  "
            f"process CPU median {rec['process_cpu_stats']['median']:8.1f} ms")


# -- the report's schema -----------------------------------------------------------------------

def _num(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def validate_report(d, all_settings: bool = True) -> list[str]:
    """Problems with a bench report (empty when it follows the schema). A hand-written check.
    all_settings=False: runs may lack Settings fields added after the report was written (an
    earlier report read for --compare or --baseline)."""
    bad: list[str] = []

    def need(obj, key, kind, where):
        if not isinstance(obj, dict) or key not in obj:
            bad.append(f"{where}.{key}: missing")
            return None
        v = obj[key]
        ok = _num(v) if kind == "number" else (isinstance(v, int) and not isinstance(v, bool)) if kind is int \
            else isinstance(v, kind)
        if not ok:
            bad.append(f"{where}.{key}: expected {kind if isinstance(kind, str) else kind.__name__}, got {type(v).__name__}")
            return None
        return v

    if not isinstance(d, dict):
        return ["report: expected an object"]
    if d.get("schema") != SCHEMA:
        bad.append(f"schema: expected {SCHEMA!r}, got {d.get('schema')!r}")
    need(d, "created", str, "report")
    need(d, "command", list, "report")
    m = need(d, "machine", dict, "report")
    if m is not None:
        need(m, "cpu_model", str, "machine")
        need(m, "cores", int, "machine")
    g = need(d, "gl", dict, "report")
    if g is not None:
        need(g, "renderer", str, "gl")
        need(g, "version", str, "gl")
    t = need(d, "timer", dict, "report")
    if t is not None:
        meth = need(t, "method", str, "timer")
        if meth is not None and meth not in ("gl_query", "cpu_fence", "mixed"):  # mixed: reports from before one timer a report
            bad.append(f"timer.method: {meth!r} is not gl_query, cpu_fence or mixed")
        need(t, "reason", str, "timer")
        need(t, "methods_used", list, "timer")
    if "code" in d:  # (reports from before it have none)
        need(d, "code", dict, "report")
    r = need(d, "rss_mb", dict, "report")
    if r is not None:
        need(r, "start", "number", "rss_mb")
        need(r, "end", "number", "rss_mb")
    runs = need(d, "runs", list, "report")
    if "rounds" in d:  # --rounds N (N > 1); reports without it: one run each
        ro = need(d, "rounds", dict, "report")
        if ro is not None:
            count = need(ro, "count", int, "rounds")
            if count is not None and count < 2:
                bad.append(f"rounds.count: {count}, expected 2 or more (a plain report has no rounds)")
            need(ro, "mode", str, "rounds")
            order = need(ro, "order", list, "rounds")
            if order is not None and not all(isinstance(o, dict) and isinstance(o.get("round"), int) and
                                             isinstance(o.get("scene"), str) and isinstance(o.get("label"), str)
                                             for o in order):
                bad.append("rounds.order: expected {scene, label, round} per run")
                order = None
            if count is not None:
                ran = {(o["scene"], o["label"], o["round"]) for o in order or ()}
                for i, run in enumerate(runs or []):
                    own = run.get("rounds") if isinstance(run, dict) else None
                    if isinstance(run, dict) and (own.get("count") if isinstance(own, dict) else 1) != count:
                        bad.append(f"runs[{i}].rounds: expected {count} rounds like the report")
                    elif isinstance(run, dict) and order is not None and isinstance(run.get("scene"), str) \
                            and isinstance(run.get("label"), str):  # (else: said below)
                        missing = [k for k in range(1, count + 1) if (run.get("scene"), run.get("label"), k) not in ran]
                        if missing:
                            bad.append(f"rounds.order: no round {', '.join(map(str, missing))} of runs[{i}] "
                                       f"({run.get('scene')} {run.get('label')})")
    else:
        for i, run in enumerate(runs or []):
            if isinstance(run, dict) and "rounds" in run:
                bad.append(f"runs[{i}].rounds: the report has no rounds (a plain report's runs have none)")
    seen: dict = {}
    for i, run in enumerate(runs or []):
        w = f"runs[{i}]"
        if not isinstance(run, dict):
            bad.append(f"{w}: expected an object")
            continue
        scene = need(run, "scene", str, w)
        label = need(run, "label", str, w)
        if scene is not None and label is not None:  # --compare and --baseline tell runs apart by these
            if (scene, label) in seen:
                bad.append(f"{w}: the same scene and label as runs[{seen[scene, label]}] ({scene} {label})")
            seen.setdefault((scene, label), i)
        sweep = need(run, "sweep", dict, w)
        s = need(run, "settings", dict, w)
        if s is not None:  # (a NaN here went on into --baseline's comparison, and its JSON was no JSON)
            nan = [k for k, v in s.items() if isinstance(v, float) and not math.isfinite(v)]
            if nan:
                bad.append(f"{w}.settings: {', '.join(nan)} not a finite number")
        if s is not None and all_settings:
            missing = [f.name for f in dataclasses.fields(Settings) if f.name not in s]
            if missing:
                bad.append(f"{w}.settings: missing {', '.join(missing)}")
        if sweep is not None:
            unknown = [k for k in sweep if k not in SWEEP_KEYS]
            if unknown:
                bad.append(f"{w}.sweep: unknown keys {', '.join(map(str, unknown))}")
            elif label is not None and label != sweep_label(sweep):
                bad.append(f"{w}.label: {label!r} is not its sweep's {sweep_label(sweep)!r}")
            elif s is not None:
                differ = [k for k, v in sweep.items() if SWEEP_KEYS[k][0] in s and s[SWEEP_KEYS[k][0]] != v]
                if differ:
                    bad.append(f"{w}.sweep: {', '.join(differ)} not as in its settings")
        res = need(run, "resolution", list, w)
        if res is not None and not (len(res) == 2 and all(isinstance(x, int) and not isinstance(x, bool) and x > 0
                                                         for x in res)):
            bad.append(f"{w}.resolution: expected [width, height], got {res!r}")
        elif res is not None and s is not None and [s.get("width", res[0]), s.get("height", res[1])] != res:
            bad.append(f"{w}.resolution: {res!r} is not its settings' width and height")
        n = need(run, "frames", int, w)
        if n is not None and n < 1:
            bad.append(f"{w}.frames: {n}, expected 1 or more")
            n = None
        n_run = n  # one run's frames (a round's)
        if n is not None and "rounds" in run:
            count = _check_rounds(run, w, bad)
            n = None if count is None else n * count  # every series: the rounds' frames one after the other
        warmup = need(run, "warmup", int, w)
        if warmup is not None and warmup < 0:
            bad.append(f"{w}.warmup: {warmup}, expected 0 or more")
        dt = need(run, "dt", "number", w)
        if dt is not None and dt <= 0:
            bad.append(f"{w}.dt: {dt}, expected more than 0")
        need(run, "sun_spin_deg_per_s", "number", w)

        def series(v, where, n=n):
            if not isinstance(v, list) or (n is not None and len(v) != n) or not all(_num(x) and x >= 0 for x in v):
                bad.append(f"{where}: expected {n} non-negative numbers")

        series(run.get("frame_ms"), f"{w}.frame_ms")
        series(run.get("rsm_rendered"), f"{w}.rsm_rendered")
        series(run.get("frame_process_cpu_ms"), f"{w}.frame_process_cpu_ms")
        series(run.get("time_s"), f"{w}.time_s")
        times = run.get("time_s")
        if n_run is not None and warmup is not None and dt is not None and isinstance(times, list) \
                and len(times) == (n or 0) and all(_num(x) for x in times):
            # frame k of a run (from 0, warm-up included) at k dt: the measured ones from k = warmup, each round anew
            off = [j for j, t in enumerate(times) if not math.isclose(t, (warmup + j % n_run) * dt, rel_tol=1e-9, abs_tol=1e-12)]
            if off:
                bad.append(f"{w}.time_s[{off[0]}]: {times[off[0]]}, expected {(warmup + off[0] % n_run) * dt} "
                           "((warmup + frame) x dt)")
        for key in ("pass_ms", "pass_call_ms", "pass_process_cpu_ms", "counters"):
            dd = need(run, key, dict, w)
            for name, v in (dd or {}).items():
                series(v, f"{w}.{key}.{name}")
        if isinstance(run.get("pass_ms"), dict) and not run["pass_ms"]:
            bad.append(f"{w}.pass_ms: no passes")
        for key in ("pass_call_ms", "pass_process_cpu_ms"):  # every pass timed three ways (pass_cost_ms reads two)
            if isinstance(run.get("pass_ms"), dict) and isinstance(run.get(key), dict) \
                    and set(run[key]) != set(run["pass_ms"]):
                bad.append(f"{w}.{key}: passes {sorted(run[key])}, expected pass_ms's {sorted(run['pass_ms'])}")
        if isinstance(run.get("counters"), dict) and "rsm_rendered" not in run["counters"]:
            bad.append(f"{w}.counters: rsm_rendered missing")
        elif isinstance(run.get("counters"), dict) and run.get("rsm_rendered") != run["counters"]["rsm_rendered"]:
            bad.append(f"{w}.rsm_rendered: not counters.rsm_rendered")
        # lights re-rendered beside their tiles and maps (absent from reports before they were counted)
        for lights, tiles in (("rsm_lights_rendered", "rsm_rendered"), ("shadow_lights_rendered", "shadow_rendered")):
            cs = run.get("counters")
            if isinstance(cs, dict) and isinstance(cs.get(lights), list) and isinstance(cs.get(tiles), list) \
                    and all(_num(a) and _num(b) for a, b in zip(cs[lights], cs[tiles])):
                if any(a > b for a, b in zip(cs[lights], cs[tiles])):
                    bad.append(f"{w}.counters.{lights}: more lights than {tiles} in a frame")
                elif any(a == 0 < b for a, b in zip(cs[lights], cs[tiles])):  # (a tile or map is a light's)
                    bad.append(f"{w}.counters.{lights}: no light in a frame whose {tiles} is not 0")
            # (the lights with any map re-rendered, one plan for both kinds: absent from older reports)
            if isinstance(cs, dict) and isinstance(cs.get("lights_rendered"), list) and isinstance(cs.get(lights), list) \
                    and all(_num(a) and _num(b) for a, b in zip(cs["lights_rendered"], cs[lights])) \
                    and any(a < b for a, b in zip(cs["lights_rendered"], cs[lights])):
                bad.append(f"{w}.counters.lights_rendered: fewer lights than {lights} in a frame")
        methods = run.get("timer_method")
        if not isinstance(methods, list) or len(methods) != (n or 0) or \
                not all(x in ("gl_query", "cpu_fence", "cpu_unfenced") for x in methods):
            bad.append(f"{w}.timer_method: expected {n} of gl_query, cpu_fence, cpu_unfenced")
        rt = need(run, "timer", dict, w)
        if rt is not None:
            need(rt, "method", str, f"{w}.timer")
            need(rt, "reason", str, f"{w}.timer")
        for key, frames_key in (("stats", "frame_ms"), ("process_cpu_stats", "frame_process_cpu_ms")):
            st = need(run, key, dict, w)
            if st is not None:
                _check_stats(st, run.get(frames_key), f"{w}.{key}", bad)
        ps = need(run, "pass_stats", dict, w)
        if ps is not None and isinstance(run.get("pass_ms"), dict):
            if set(ps) != set(run["pass_ms"]):
                bad.append(f"{w}.pass_stats: passes {sorted(ps)}, expected pass_ms's {sorted(run['pass_ms'])}")
            else:
                for name, v in ps.items():
                    if not isinstance(v, dict):
                        bad.append(f"{w}.pass_stats.{name}: expected an object")
                    else:
                        _check_stats(v, run["pass_ms"][name], f"{w}.pass_stats.{name}", bad, STAT_KEYS[:-2])
        rr = need(run, "rss_mb", dict, w)
        if rr is not None:
            need(rr, "start", "number", f"{w}.rss_mb")
            need(rr, "end", "number", f"{w}.rss_mb")
            series(rr.get("per_frame"), f"{w}.rss_mb.per_frame")
    return bad


STAT_KEYS = ("mean", "median", "p95", "p99", "min", "max", "fps", "fps_median")  # stats_ms's (a pass's: no fps)


def _check_stats(st: dict, values, where: str, bad: list, keys=STAT_KEYS) -> None:
    """Statistics (stats_ms) against the series they are of: every key a number, and each the
    series' own (a report whose tables and --compare would say two things)."""
    got = [k for k in keys if _num(st.get(k))]
    bad.extend(f"{where}.{k}: missing or not a number" for k in keys if k not in got)
    if not (isinstance(values, list) and values and all(_num(x) for x in values)):
        return  # (the series' own problem, reported beside)
    want = stats_ms(values)
    for k in got:
        if not math.isclose(st[k], want[k], rel_tol=1e-9, abs_tol=1e-9):
            bad.append(f"{where}.{k}: {st[k]} is not its frames' {want[k]}")
            return


def _check_rounds(run: dict, w: str, bad: list) -> int | None:
    """A run's `rounds` (merge_rounds): its count, or None (the problems in `bad`)."""
    ro = run["rounds"]
    if not isinstance(ro, dict):
        bad.append(f"{w}.rounds: expected an object")
        return None
    count = ro.get("count")
    if not (isinstance(count, int) and not isinstance(count, bool) and count >= 2):
        bad.append(f"{w}.rounds.count: expected an integer of 2 or more, got {count!r}")
        return None
    meds = ro.get("medians")
    if not (isinstance(meds, list) and len(meds) == count and all(_num(x) and x >= 0 for x in meds)):
        bad.append(f"{w}.rounds.medians: expected {count} non-negative numbers")
        meds = None
    if not _num(ro.get("spread")):
        bad.append(f"{w}.rounds.spread: expected a number")
    elif meds is not None and not math.isclose(ro["spread"], _spread(meds), rel_tol=1e-9, abs_tol=1e-12):
        bad.append(f"{w}.rounds.spread: {ro['spread']} is not (max - min) / median of the round medians")
    per = ro.get("per_round")
    if not (isinstance(per, list) and len(per) == count and all(
            isinstance(p, dict) and isinstance(p.get("stats"), dict) and _num(p["stats"].get("median")) for p in per)):
        bad.append(f"{w}.rounds.per_round: expected {count} objects with stats")
        per = None
    cpu = ro.get("process_cpu_medians")
    if not (isinstance(cpu, list) and len(cpu) == count and all(_num(x) and x >= 0 for x in cpu)):
        bad.append(f"{w}.rounds.process_cpu_medians: expected {count} non-negative numbers")
        cpu = None
    for k, p in enumerate(per or []):  # what round_view takes from a round besides its frames: its timer and RSS
        if not (isinstance(p.get("timer"), dict) and isinstance(p["timer"].get("method"), str)):
            bad.append(f"{w}.rounds.per_round[{k}].timer: expected an object with a method")
        rr = p.get("rss_mb")
        if not (isinstance(rr, dict) and _num(rr.get("start")) and _num(rr.get("end"))):
            bad.append(f"{w}.rounds.per_round[{k}].rss_mb: expected an object with start and end numbers")
    n = run.get("frames")
    for key, values, what, stats in (("frame_ms", meds, "medians", "stats"),
                                      ("frame_process_cpu_ms", cpu, "process_cpu_medians", "process_cpu_stats")):
        fm = run.get(key)
        if not (isinstance(fm, list) and isinstance(n, int) and len(fm) == n * count and all(_num(x) for x in fm)):
            continue
        for k, m in enumerate(values or []):  # each round's median: of its own frames
            own = float(np.median(fm[k * n:(k + 1) * n]))
            if not math.isclose(m, own, rel_tol=1e-9, abs_tol=1e-9):
                bad.append(f"{w}.rounds.{what}[{k}]: {m} is not the median of round {k + 1}'s {key} ({own})")
        for k, p in enumerate(per or []):  # and each round's statistics: of them too
            where = f"{w}.rounds.per_round[{k}].{stats}"
            if isinstance(p.get(stats), dict):
                _check_stats(p[stats], fm[k * n:(k + 1) * n], where, bad)
            else:
                bad.append(f"{where}: missing or not an object")
    if per is not None and meds is not None:
        for k, (p, m) in enumerate(zip(per, meds)):  # a round's stats: its median's
            if not math.isclose(p["stats"]["median"], m, rel_tol=1e-9, abs_tol=1e-9):
                bad.append(f"{w}.rounds.per_round[{k}].stats.median: {p['stats']['median']} is not "
                           f"rounds.medians[{k}] ({m})")
    return count


# -- Markdown: the paper's Tables 1 and 2 --------------------------------------------------------

PAPER_TABLE1 = {"cave": (2.9, 9.1, 50.1), "building": (8.5, 2.6, 40.7)}  # direct ms, FPS per-frame SM, FPS pool
PAPER_TABLE2 = {("cave", 256): (5.3, 1.0), ("cave", 512): (40.2, 1.2),
                ("building", 256): (60.3, 1.3), ("building", 512): (110.2, 2.0)}  # ms per-frame SM, ms pool

DIRECT_PASSES = ("shadow", "light_cull", "direct")
GLOBAL_PASSES = ("rsm", "vpl")


def pass_cost_ms(run: dict, name: str) -> np.ndarray:
    """Per frame, what a pass cost: the larger of its timed time (GPU time with queries) and the
    CPU time spent in its execute() (uploads, read-backs, numpy work the GPU clock misses)."""
    if name not in run["pass_ms"]:
        return np.zeros(len(run["frame_ms"]))
    return np.maximum(np.asarray(run["pass_ms"][name], float), np.asarray(run["pass_call_ms"][name], float))


def pass_names(runs: list) -> list[str]:
    """Every pass of the runs, in the order they first appear."""
    return list(dict.fromkeys(n for r in runs for n in r["pass_ms"]))


def pass_mean(run: dict, names) -> float:
    return float(sum(pass_cost_ms(run, n).mean() for n in names))


def _pairs(report: dict, setting: str, a, b) -> list[tuple[dict, dict]]:
    """(run with `setting` a, run with b) pairs: same scene, sun spin and other settings."""
    def key(run):
        s = dict(run["settings"])
        s.pop(setting, None)
        return (run["scene"], run["sun_spin_deg_per_s"], json.dumps(s, sort_keys=True, default=str))

    groups: dict = {}
    for run in report["runs"]:
        groups.setdefault(key(run), {})[run["settings"].get(setting)] = run
    return [(g[a], g[b]) for g in groups.values() if a in g and b in g]


def cache_pairs(report: dict) -> list[tuple[dict, dict]]:
    """(per-frame run, pool run) pairs: same scene and settings except rsm_cache off / on."""
    return _pairs(report, "rsm_cache", False, True)


def shading_pairs(report: dict) -> list[tuple[dict, dict]]:
    """(pixel run, block run) pairs: same scene and settings except the shading."""
    return _pairs(report, "shading", "pixel", "block")


def _median_frame(run: dict) -> float:
    return run["stats"]["median"]


def _median_cpu(run: dict) -> float:
    return run["process_cpu_stats"]["median"]


def _ratio_rounds(text: str, ratios: list[float], fmt) -> str:
    """The median round's ratio, then every round's (a plain run: the ratio alone)."""
    return text if len(ratios) < 2 else f"{text} (rounds: {', '.join(fmt(x) for x in ratios)})"


TABLE_KEYS = ("rsm-cache", "vpls", "shading")  # sweep keys that Tables 1 and 2 have columns for


def _per_frame(run: dict, counter: str) -> str:
    """A counter's mean per measured frame, to 2 decimals in every table (blank for reports from
    before it was counted)."""
    v = run["counters"].get(counter)
    return f"{np.mean(v):.2f}" if v else ""


def _resolutions(report: dict) -> str:
    return ", ".join(dict.fromkeys(f"{r['resolution'][0]}x{r['resolution'][1]}" for r in report["runs"]))


def _ratio(a: float, b: float) -> str:
    if not (b > 0 and math.isfinite(a / b)):  # (round_ratios: a round over a run of 0 ms is inf)
        return "inf"
    return f"{a / b:.0f}x" if a / b >= 10 else f"{a / b:.1f}x"


def _times(x: float) -> str:
    """A ratio to 2 decimals, `inf` where the divisor was 0."""
    return f"{x:.2f}x" if math.isfinite(x) else "inf"


def code_span(text: str) -> str:
    """`text` as a Markdown code span: fenced by a run of backticks longer than any in it, with a
    space inside each fence where it holds one (CommonMark strips them), so that it reads back
    as it is (a fence of two closed at a path's own two backticks)."""
    import re

    longest = max((len(r) for r in re.findall("`+", text)), default=0)
    fence, pad = "`" * (longest + 1), " " if longest else ""
    return f"{fence}{pad}{text}{pad}{fence}"


def safe_stem(text: str) -> str:
    """`text` (a scene's name: user text) as a file-name stem inside a directory: characters other
    than ASCII letters, digits, `.`, `_` and `-` as `_` (no `/`), no leading dot (`..`: `scene`)."""
    import re

    return re.sub(r"[^A-Za-z0-9._-]", "_", text).lstrip(".") or "scene"


def file_stems(scenes) -> dict[str, str]:
    """Each scene argument's stem for the files a script names after it: a built-in name as it
    is, a scene or mesh file's stem (safe_stem): `../x.toml` or `/abs/x.toml` as given named
    files outside the script's directory. Two arguments of one stem (`a/x.toml`, `b/x.toml`)
    are told apart (`x`, `x-2`), or the second overwrote the first; stems that differ in case
    alone too (`X`, `x-2`: one file where names' case is not told apart, macOS, Windows); the
    same one twice: one stem."""
    stems: dict[str, str] = {}
    for s in scenes:
        if s not in stems:
            base = safe_stem(Path(s).stem)
            stem, n, taken = base, 1, {v.casefold() for v in stems.values()}
            while stem.casefold() in taken:
                n += 1
                stem = f"{base}-{n}"
            stems[s] = stem
    return stems


def md_cell(text) -> str:
    """`text` (a scene's name, a run's label: user text) as one cell of a Markdown table: on one line
    (its control characters escaped, scene.printable), its backslashes and `|` backslash-escaped
    (GFM ends a cell at an unescaped `|`, so that `a|b.toml` broke the row into one cell more)."""
    return printable(str(text)).replace("\\", "\\\\").replace("|", "\\|")


def shell_join(argv: list[str]) -> str:
    """`argv` as one line of a POSIX shell that runs it again: shlex.join, but a word with a
    control character (a newline or a tab in a path, scene.control_characters) ANSI-C quoted
    (`$'a\\nb'`, as bash, zsh and ksh read it), since shlex quotes it as it is and the line
    broke there."""
    from .scene import control_characters

    def word(w: str) -> str:
        if not control_characters(w):
            return shlex.quote(w)
        named = {"\\": "\\\\", "'": "\\'", "\n": "\\n", "\t": "\\t", "\r": "\\r"}
        return "$'" + "".join(named.get(ch) or (f"\\x{ord(ch):02x}" if ord(ch) < 0x80 else f"\\u{ord(ch):04x}")
                              if ch in named or control_characters(ch) else ch for ch in w) + "'"

    return " ".join(word(w) for w in argv)


def markdown_report(report: dict) -> str:
    """The runs as Markdown: the paper's Tables 1 and 2 (where the sweep has rsm-cache on and off),
    every run's frame statistics and its per-pass means."""
    m, g, t = report["machine"], report["gl"], report["timer"]
    out = [
        f"Machine: {m['cpu_model']}, {m['cores']} cores; GL: {g['renderer']}, {g['version']}.",
        f"Timer: {t['label']} ({t['reason']}).",
        "",
    ]
    if report.get("command") and report["command"][0] == "radiance":  # (older reports: python -m app's __main__.py)
        # (shell-quoted, so that it runs again as it stands: a path with a space was two words)
        out += ["Command: " + code_span(shell_join(report["command"])), ""]
    rounds = round_count(report)
    if rounds > 1:
        out += [f"**Rounds.** {rounds} rounds: per scene, every run's configuration ran once per round, in "
                "turn, each run a plain one (its own warm-up and camera path from t = 0). The statistics are "
                "over the frames of all rounds; *round medians* are each round's median frame, *spread* "
                "(max - min) / median of them; a ratio between two runs is each round's, the median "
                "round's first (of an even number of rounds the upper of the middle two).", ""]
        head, rule = " round medians | spread |", " ---: | ---: |"
    else:
        head, rule = "", ""
    pairs = cache_pairs(report)
    if pairs:
        # sweep keys besides the tables' own columns (rsm-cache, vpls, shading) tell the rows apart
        other = {id(off): sweep_label({k: v for k, v in off["sweep"].items() if k not in TABLE_KEYS}) for off, _ in pairs}
        extra = any(v != "default" for v in other.values())
        col, sep = (" run |", " --- |") if extra else ("", "")

        def row_head(off):
            return (f"| {md_cell(off['scene'])} | {off['settings']['vpls']} | {off['settings']['shading']} |"
                    + (f" {md_cell(other[id(off)])} |" if col else ""))

        out += [f"Runs at {_resolutions(report)}, the camera moving along the scene's bench path (an orbit where it has none)"
                + "".join(f", the sun turning {v:g} degrees per simulated second (--sun-spin)"
                          for v in sorted({float(off["sun_spin_deg_per_s"]) for off, _ in pairs}) if v) + ".", "",
                "**Table 1 (direct lighting).** Direct lighting = shadow maps + light culling + direct pass, mean "
                "ms per frame; FPS = 1000 / mean frame time. Per-frame SM: `rsm-cache off` (every shadow map "
                "and RSM re-rendered every frame); buffer pool: `rsm-cache on`.", "",
                "| Test model | VPLs | shading |" + col + " Direct lighting (ms), per-frame SM | Direct lighting (ms), "
                "buffer pool | FPS, per-frame SM | FPS, buffer pool | shadow maps per frame, SM / pool "
                "| paper: direct ms / FPS SM / FPS pool |",
                "| --- | ---: | --- |" + sep + " ---: | ---: | ---: | ---: | --- | --- |"]
        for off, on in pairs:
            p = PAPER_TABLE1.get(off["scene"])
            paper = f"{p[0]} / {p[1]} / {p[2]}" if p else ""
            out.append(f"{row_head(off)} {pass_mean(off, DIRECT_PASSES):.1f} | {pass_mean(on, DIRECT_PASSES):.1f} "
                       f"| {off['stats']['fps']:.2f} | {on['stats']['fps']:.2f} "
                       f"| {_per_frame(off, 'shadow_rendered')} / {_per_frame(on, 'shadow_rendered')} | {paper} |")
        out += ["", "**Table 2 (global lighting).** Global lighting = RSM rendering + VPL selection (passes "
                "`rsm` + `vpl`), mean ms per frame over the measured frames, camera moving."
                + (" Per-frame / pool: the median round's ratio, then every round's (not the ratio of the "
                   "two means beside it, which are over all rounds)." if rounds > 1 else ""), "",
                "| Test model | VPLs | shading |" + col + " Global lighting (ms), per-frame SM "
                "| Global lighting (ms), buffer pool | per-frame / pool | RSM lights per frame, SM / pool "
                "| paper: SM / pool (ms) |",
                "| --- | ---: | --- |" + sep + " ---: | ---: | ---: | --- | --- |"]
        for off, on in pairs:
            a, b = pass_mean(off, GLOBAL_PASSES), pass_mean(on, GLOBAL_PASSES)
            p = PAPER_TABLE2.get((off["scene"], off["settings"]["vpls"]))
            paper = f"{p[0]} / {p[1]}" if p else ""
            ratio = _ratio(a, b)
            if round_count(off) > 1 and round_count(on) > 1:  # the median round's ratio, every round's beside it
                med, each = round_ratios(off, on, lambda r: pass_mean(r, GLOBAL_PASSES))
                ratio = _ratio_rounds(_ratio(med, 1.0), each, lambda x: _ratio(x, 1.0))
            out.append(f"{row_head(off)} {a:.2f} | {b:.2f} | {ratio} "
                       f"| {_per_frame(off, 'rsm_lights_rendered')} / {_per_frame(on, 'rsm_lights_rendered')} | {paper} |")
        out.append("")
    out += ["**Frame time** (ms over the measured frames; FPS = 1000 / mean).", "",
            "| scene | run | resolution | frames | mean | median | p95 | p99 | FPS | RSM lights/frame | RSM tiles/frame "
            "| shadow maps/frame | process CPU ms, median |" + head,
            "| --- | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |" + rule]
    for r in report["runs"]:
        st = r["stats"]
        ro = r.get("rounds")
        frames = f"{round_count(r)} x {r['frames']}" if ro else f"{r['frames']}"
        more = (f" {' / '.join(f'{m:.1f}' for m in ro['medians'])} | {ro['spread']:.0%} |" if ro
                else " | |" if head else "")
        out.append(f"| {md_cell(r['scene'])} | {md_cell(r['label'])} | {r['resolution'][0]}x{r['resolution'][1]} | {frames} "
                   f"| {st['mean']:.1f} | {st['median']:.1f} | {percentile_text(r, 'p95', mark=MD_MARK)} "
                   f"| {percentile_text(r, 'p99', mark=MD_MARK)} "
                   f"| {st['fps']:.2f} "
                   f"| {_per_frame(r, 'rsm_lights_rendered')} | {_per_frame(r, 'rsm_rendered')} | {_per_frame(r, 'shadow_rendered')} "
                   f"| {r['process_cpu_stats']['median']:.1f} |" + more)
    shading = shading_pairs(report)
    if shading:
        out += ["", "**Pixel / block shading** (median frame of the pixel run / of the block run, wall and "
                "process CPU: " + ("the median round's ratio, then every round's)." if rounds > 1 else
                                   "one run each, so one ratio of two medians, with nothing to show how much "
                                   "it moves from run to run; `--rounds 3` gives a ratio per round)."), "",
                "| scene | pixel run | block run | frame, wall | frame, process CPU |", "| --- | --- | --- | --- | --- |"]
        for px, bl in shading:
            cells = []
            for value in (_median_frame, _median_cpu):
                med, each = round_ratios(px, bl, value)
                cells.append(_ratio_rounds(_times(med), each, _times) if len(each) > 1 else f"{_times(med)} (one run)")
            out.append(f"| {md_cell(px['scene'])} | {md_cell(px['label'])} | {md_cell(bl['label'])} | {cells[0]} | {cells[1]} |")
    if few_frames(report["runs"]):
        out += ["", MD_MARK + TAIL_NOTE[len(TAIL_MARK):]]
    names = pass_names(report["runs"])

    def pass_table(caption, cell, extra=None):
        """One row a run, one column a pass (blank where the run has no such pass); `extra`: more
        (header, value of a run) columns after the passes."""
        extra = extra or []
        rows = ["", caption, "", "| scene | run | " + " | ".join([*map(md_cell, names), *(h for h, _ in extra)]) + " |",
                "| --- | --- | " + " | ".join("---:" for _ in [*names, *extra]) + " |"]
        for r in report["runs"]:
            cells = [cell(r, n) if n in r["pass_ms"] else "" for n in names] + [f(r) for _, f in extra]
            rows.append(f"| {md_cell(r['scene'])} | {md_cell(r['label'])} | " + " | ".join(cells) + " |")
        return rows

    def passes_sum(r):
        return pass_mean(r, r["pass_ms"])

    out += pass_table(
        "**Per pass** (mean ms per frame; with timer queries the larger of the GPU time and the CPU time spent "
        "in the pass's execute()). *frame - passes* is the frame's mean wall time less the passes' sum: with "
        "fences the CPU work of a frame outside its passes (Frame.render's view and lights' matrices before "
        "them); with timer queries it can be negative, where a pass's execute() waits for earlier passes' GPU "
        "work that their queries count too.",
        lambda r, n: f"{pass_cost_ms(r, n).mean():.1f}",
        [("all passes", lambda r: f"{passes_sum(r):.1f}"), ("frame", lambda r: f"{r['stats']['mean']:.1f}"),
         ("frame - passes", lambda r: f"{r['stats']['mean'] - passes_sum(r):.1f}")])
    if any("gl_query" in r["timer_method"] for r in report["runs"]):
        out += pass_table(
            "**Per pass, GPU time** (mean ms per frame of the timer queries alone, in the runs they timed; "
            "each frame's are checked to fit in its wall time).",
            lambda r, n: f"{np.mean(r['pass_ms'][n]):.1f}" if "gl_query" in r["timer_method"] else "",
            [("all passes", lambda r: f"{sum(np.mean(v) for v in r['pass_ms'].values()):.1f}"
              if "gl_query" in r["timer_method"] else "")])
    out += pass_table(
        "**Per pass, process CPU time** (median ms per frame, all threads; with fenced timing on llvmpipe this "
        "is the pass's rendering work, whatever else shares the cores).",
        lambda r, n: f"{np.median(r['pass_process_cpu_ms'][n]):.1f}")
    return "\n".join(out) + "\n"


# -- plot --------------------------------------------------------------------------------------

LINE_STYLES = ("-", "--", ":", "-.")  # one per scene in the FPS panel (the colour is the mode)
MARKERS = ("o", "s", "^", "D", "v", "P", "X")


def _fps_panel(ax1, runs: list, left_out: int, many: bool) -> None:
    """FPS vs VPL count, one line per (scene, mode) of `runs` (those with indirect light); the
    title counts the `left_out` runs without it."""
    import matplotlib.pyplot as plt

    lines: dict = {}
    for r in runs:
        mode = sweep_label({k: v for k, v in r["sweep"].items() if k != "vpls"})
        lines.setdefault((r["scene"], mode), []).append((r["settings"]["vpls"], r["stats"]["fps"]))
    scenes = list(dict.fromkeys(sc for sc, _ in lines))
    modes = list(dict.fromkeys(m for _, m in lines))
    colours = plt.get_cmap("tab10" if len(modes) <= 10 else "tab20")
    for (scene, mode), pts in lines.items():
        pts.sort()
        i, j = modes.index(mode), scenes.index(scene)
        ax1.plot([p[0] for p in pts], [p[1] for p in pts], color=colours(i % colours.N),
                 linestyle=LINE_STYLES[j % len(LINE_STYLES)],
                 marker=MARKERS[(j + i // colours.N) % len(MARKERS)], label=f"{scene}: {mode}")
    ax1.set_xscale("log", base=2)
    ticks = sorted({r["settings"]["vpls"] for r in runs})
    ax1.set_xticks(ticks, [str(v) for v in ticks])
    ax1.minorticks_off()
    ax1.set_xlabel("VPLs")
    ax1.set_ylabel("FPS (1000 / mean frame ms)")
    ax1.set_ylim(bottom=0.0)  # from 0: a difference of 1% looks like one, not like the whole panel
    if left_out:
        ax1.set_title(f"FPS vs VPL count ({left_out} run{'s' if left_out > 1 else ''} without indirect light "
                      "left out)", fontsize=9)
    else:
        ax1.set_title("FPS vs VPL count")
    ax1.grid(True, alpha=0.3)
    if many:
        ax1.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), ncol=1 + (len(lines) - 1) // 16)
    else:
        ax1.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2 if len(lines) > 6 else 1)


def report_figure(report: dict):
    """The plot's figure: FPS vs VPL count per (scene, mode) of the runs with indirect light (the
    VPL count means nothing without it: with no such run the panel is left out), and each run's
    mean per-pass times stacked, with its mean frame time marked. Legends stand beside the
    panels, never on the data; the figure widens with the runs, whose labels turn upright when
    there are many."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = report["runs"]
    lit = [r for r in runs if r["settings"].get("indirect", True)]  # (a VPL count to plot against)
    many = len(runs) > 8
    if not lit:
        fig, ax2 = plt.subplots(1, 1, figsize=(min(max(9.0, 3.0 + 0.22 * len(runs)), 30.0), 6.0 if many else 5.5),
                                layout="constrained")
    elif many:  # the bars below the FPS panel, as wide as their runs need
        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(min(max(14.0, 6.0 + 0.22 * len(runs)), 30.0), 12.0),
                                       layout="constrained", gridspec_kw={"height_ratios": [1, 1.3]})
    else:
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(14, 5.5), layout="constrained",
                                       gridspec_kw={"width_ratios": [1, 1.6]})
    if lit:
        _fps_panel(ax1, lit, len(runs) - len(lit), many)

    names = pass_names(runs)
    x = np.arange(len(runs))
    bottom = np.zeros(len(runs))
    cmap = plt.get_cmap("tab20")
    bars = []
    for j, n in enumerate(names):
        vals = np.array([pass_cost_ms(r, n).mean() for r in runs])
        if not np.any(vals > 0):
            continue
        bars.append(ax2.bar(x, vals, bottom=bottom, label=n, color=cmap(j % 20)))
        bottom += vals
    frame_mark = ax2.scatter(x, [r["stats"]["mean"] for r in runs], marker="_", s=300 if not many else 60,
                             color="black", linewidths=1.5, zorder=3, label="frame (mean wall)")
    ax2.set_xticks(x)
    if many:  # one upright line per run
        ax2.set_xticklabels([f"{r['scene']} {r['label']}" for r in runs], fontsize=6, rotation=90)
    else:
        ax2.set_xticklabels([f"{r['scene']}\n{r['label']}".replace(" ", "\n") for r in runs], fontsize=6)
    ax2.set_xlim(-0.6, len(runs) - 0.4)
    ax2.set_ylabel("mean ms per frame")
    ax2.set_title(f"Per-pass time ({report['timer']['label']})", fontsize=9)
    # the legend top-down as the stack: the frame's mark, then the passes from the top bar down
    ax2.legend(handles=[frame_mark, *bars[::-1]], fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    renderer = report["gl"]["renderer"]
    rounds = round_count(report)
    fig.suptitle(f"radiance bench: {renderer}, {report['machine']['cores']} cores, {_resolutions(report)}"
                 + (f"; {rounds} rounds, each run's times over all of them" if rounds > 1 else ""), fontsize=10)
    return fig


def plot_report(report: dict, path: str) -> None:
    """report_figure, written to `path` (.png, .pdf or .svg)."""
    import matplotlib.pyplot as plt

    fig = report_figure(report)
    fig.savefig(path, dpi=110)
    plt.close(fig)


# -- the command -------------------------------------------------------------------------------

def add_arguments(p) -> None:
    from .cli import add_render_options

    p.add_argument("scenes", nargs="*", metavar="SCENE",
                   help=f"built-in names, scene .toml or mesh files, each scene once (default: {' '.join(DEFAULT_SCENES)})")
    p.add_argument("--frames", type=int, default=30, metavar="N", help="measured frames per run (default 30)")
    p.add_argument("--warmup", type=int, default=3, metavar="N", help="frames rendered first and not measured (default 3)")
    p.add_argument("--dt", type=float, default=1 / 30, metavar="S", help="simulated seconds per frame (default 1/30)")
    p.add_argument("--sweep", action="append", metavar="KEY=V1,V2",
                   help="a setting's values to run (on/off for switches); repeat for more keys, every "
                        "combination runs, e.g. --sweep rsm-cache=off,on --sweep vpls=256,512; keys: "
                        f"{', '.join(SWEEP_KEYS)}")
    p.add_argument("--rounds", type=int, default=1, metavar="N",
                   help="run every configuration of a scene N times in turn (round 1: each, round 2: each "
                        "again, ...; each run a plain one), so that a slow stretch of a shared machine falls on "
                        "all configurations alike; reports each configuration over all its frames, each "
                        "round's median and their spread, ratios between runs per round (default 1)")
    p.add_argument("--sun-spin", type=float, default=0.0, metavar="DEG_PER_S",
                   help="turn the sun about +Y, degrees per simulated second (default 0: still; a scene "
                        "without a sun, as spotlights, is refused)")
    p.add_argument("--timer", choices=("auto", "gl_query", "cpu_fence"), default="auto",
                   help="per-pass timing: gl_query (GPU time from GL timer queries), cpu_fence (ctx.finish() "
                        "after each pass, CPU clock), or auto (the default: queries where the warm-up frames "
                        "of every run find them believable, else fences for every run)")
    p.add_argument("--json", metavar="F.json", help="write every frame's numbers here")
    p.add_argument("--markdown", metavar="F.md", help="write the tables (paper's Tables 1-2 layout) here")
    p.add_argument("--plot", metavar="F.png",
                   help="write a plot (.png, .pdf or .svg): FPS vs VPLs (runs with indirect light) and stacked per-pass bars; with --compare "
                        "the two reports' passes; with --baseline also F_vs_baseline.png")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr (there is none where stderr is not a terminal)")
    p.add_argument("--baseline", metavar="OLD.json",
                   help="compare with an earlier --json report (per run and pass, with a noise test over the runs: "
                        "a verdict needs 4 runs between the two, as --rounds 2 on both sides)")
    p.add_argument("--compare", nargs=2, metavar=("OLD.json", "NEW.json"),
                   help="compare two --json reports and render nothing (--markdown and --plot write the comparison; "
                        "a verdict needs 4 runs between the two, as --rounds 2 on both sides)")
    add_render_options(p)


PLOT_SUFFIXES = (".png", ".pdf", ".svg")  # what --plot may be (matplotlib writes each)


COMPARE_OPTIONS = ("compare", "markdown", "plot", "no_progress")  # the options --compare uses (and --no-progress)


def run_flags_given(a) -> list[str]:
    """The options of a benchmark run given other than as their defaults, as typed (SCENE,
    --frames, --vpls, ...): all but COMPARE_OPTIONS, which --compare alone reads."""
    import argparse

    p = argparse.ArgumentParser()
    add_arguments(p)
    defaults = vars(p.parse_args([]))
    return ["SCENE" if dest == "scenes" else "--" + dest.replace("_", "-")
            for dest, default in defaults.items() if dest not in COMPARE_OPTIONS and getattr(a, dest, default) != default]


def _baseline_plot(plot: str) -> str:
    """The second plot of --plot with --baseline: the change against the baseline."""
    return str(Path(plot).with_name(Path(plot).stem + "_vs_baseline" + Path(plot).suffix))


def _baseline_timer(ctx, a, baseline):
    """With --baseline and --timer auto, a baseline timed with fences is met with fences (auto
    picks per command: it took the queries for the new run now and then, and per-pass times of
    two timers do not compare); else None (run_bench's own timer)."""
    if baseline is None or a.timer != "auto" or baseline["timer"]["method"] != "cpu_fence":
        return None
    from .timing import PassTimer

    timer = PassTimer(ctx, "auto")  # (settled on fences: the report's `requested` stays the --timer given)
    timer.use_fences(f"as the baseline {Path(a.baseline).name} was timed; --timer auto would pick per run")
    return timer


def run(a) -> int:
    from . import outputs
    from .cli import settings_from_args
    from .context import create_context, release_context

    from . import bench_compare as bc

    for path, flag in ((a.json, "--json"), (a.markdown, "--markdown")):
        if path is not None:
            outputs.check_file(path, flag)
    if a.plot is not None:
        outputs.check_file(a.plot, "--plot", PLOT_SUFFIXES)
        if a.baseline:
            outputs.check_file(_baseline_plot(a.plot), "--plot")
    outputs.check_distinct(
        [(a.json, "--json"), (a.markdown, "--markdown"), (a.plot, "--plot"),
         (_baseline_plot(a.plot) if a.plot and a.baseline else None, "--plot (vs baseline)")],
        inputs=[(a.baseline, "--baseline")] + [(f, "--compare") for f in (a.compare or ())]
        + outputs.scene_inputs(*(a.scenes or (() if a.compare else DEFAULT_SCENES))))
    if a.compare:
        given = run_flags_given(a)
        if given:  # (the render flags and --frames, --dt, ... were taken and had no effect)
            raise UserError("--compare OLD.json NEW.json reads two reports and renders nothing: "
                            f"leave out {', '.join(given[:-1]) + ' and ' if len(given) > 1 else ''}{given[-1]}")
        old, new = (bc.load_report(f, "--compare") for f in a.compare)
        cmp = bc.compare_reports(old, new)
        if not cmp["pairs"]:
            raise UserError(f"--compare: {bc.no_match(cmp)}")
        for line in bc.compare_lines(cmp):
            print(line)
        with outputs.Outputs() as outs:  # both land together, or neither
            if a.markdown:
                with outs.writing(a.markdown, "--markdown") as tmp:
                    tmp.write_text(bc.compare_markdown(cmp, Path(a.compare[0]).name, Path(a.compare[1]).name))
            if a.plot:
                with outs.writing(a.plot, "--plot") as tmp:
                    bc.plot_comparison(old, new, cmp, str(tmp))
        outputs.say_written((a.markdown, a.plot))
        return 0
    baseline = bc.load_report(a.baseline, "--baseline") if a.baseline else None
    base = settings_from_args(a)
    sweeps = parse_sweeps(a.sweep)
    configs = sweep_configs(base, sweeps)  # a value out of range: refused before the GL context starts
    scenes = a.scenes or list(DEFAULT_SCENES)
    # and so are bad --frames, --warmup, --dt, --sun-spin, scenes given twice, too many spot maps
    # (once after the context)
    check_run(scenes, a.frames, a.warmup, a.dt, a.sun_spin, a.rounds, configs)
    ctx = create_context()
    try:
        report = run_bench(ctx, scenes, base, sweeps, a.frames, a.warmup, a.dt, a.sun_spin, a.timer,
                           progress=not a.no_progress, log=print, command=["radiance", *getattr(a, "argv", sys.argv[1:])],
                           rounds=a.rounds, timer=_baseline_timer(ctx, a, baseline))
    finally:
        release_context(ctx)
    t = report["timer"]
    print(f"timer: {t['label']} ({t['reason']})")
    problems = validate_report(report)
    if problems:  # a bug of the program, not the user's
        raise RuntimeError("bench report does not follow its schema: " + "; ".join(problems[:5]))
    cmp = None
    if baseline is not None:
        cmp = bc.compare_reports(baseline, report)
        report["baseline"] = {"path": str(a.baseline), "comparison": cmp}
        for line in bc.compare_lines(cmp):
            print(line)
    written = []
    with outputs.Outputs() as outs:  # all land together, or none
        if a.json:
            with outs.writing(a.json, "--json") as tmp:
                tmp.write_text(json.dumps(report, indent=1) + "\n")
            written.append(a.json)
        if a.markdown:
            text = markdown_report(report)
            if cmp is not None:
                text += "\n" + bc.compare_markdown(cmp, Path(a.baseline).name)
            with outs.writing(a.markdown, "--markdown") as tmp:
                tmp.write_text(text)
            written.append(a.markdown)
        if a.plot:
            with outs.writing(a.plot, "--plot") as tmp:
                plot_report(report, str(tmp))
            written.append(a.plot)
            if baseline is not None and cmp["pairs"]:
                extra = _baseline_plot(a.plot)
                with outs.writing(extra, "--plot") as tmp:
                    bc.plot_comparison(baseline, report, cmp, str(tmp))
                written.append(extra)
    outputs.say_written(written)
    return 0
