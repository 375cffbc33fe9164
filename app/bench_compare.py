"""Two bench reports side by side: `radiance bench --baseline OLD.json ...` (render now, compare)
and `radiance bench --compare OLD.json NEW.json` (compare two files, render nothing).

Runs are matched by scene, sweep label, resolution and sun spin (else by scene, resolution, sun
spin and equal settings: a sweep's run against one given the same settings by flags). For the
frame and for each pass a change is called only where it is both larger than THRESHOLD and
unlikely to be noise, and the noise that matters is the run's, not the frame's: two runs of one
command differ as wholes (on llvmpipe, 2 cores: cornell at 160x90, six plain runs of one
command, every frame of one run ~8% slower than every frame of another; three runs of `building`
minutes apart, frame medians 172.7, 177.0 and 199.6 ms), so frames are not independent draws of
the code's speed, and a test of the two runs' frames (the Mann-Whitney U test this used) called
6 of the 15 pairs of those six runs "slower" or "faster" at p < 0.01. So the sample is the runs:
each run's median (a --rounds N run gives N), compared on a log scale with a two-sample t test
(pooled variance, so one run on one side against several on the other is a prediction test)
under ALPHA. Fewer than MIN_RUNS runs of a pair together (one run each: a plain report against a
plain one) is "too few runs": the ratio is shown, nothing is called. A pair's passes are tested
together, their p-values Holm-adjusted (twelve passes tested at ALPHA each: one called by chance
alone in 11% of the comparisons). The runs of one side still share their process and hour, which
its rounds cannot show: six `--rounds 4` commands of one configuration, 15 pairs, called no
frame but 3 process-CPU times and 3 passes (one process's tone map 1.6x another's in all its
rounds). A machine whose speed changed between the two commands moves every pass, and when the
median pass moved by 2 x THRESHOLD or more a warning says so; settings are best compared within
one process (`--sweep` with `--rounds`), commits with runs interleaved.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .errors import UserError

THRESHOLD = 0.03  # relative change below which no change is called
ALPHA = 0.01  # p-value (a pass's: Holm-adjusted over the pair's passes) under which a change is called
MIN_RUNS = 4  # fewer runs than this of a pair's two sides together: no test (the t test's 2 degrees of freedom)


def load_report(path: str, flag: str) -> dict:
    """A bench report from a file; a missing, unreadable or non-report file is a UserError."""
    from .bench import validate_report

    p = Path(path)
    if not p.is_file():
        raise UserError(f"{flag} {path}: file not found")
    try:
        data = json.loads(p.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise UserError(f"{flag} {path}: not a JSON file ({type(exc).__name__}: {exc})") from None
    problems = validate_report(data, all_settings=False)  # reports from before a setting was added still compare
    if problems:
        raise UserError(f"{flag} {path}: not a `radiance bench --json` report ({problems[0]})")
    return data


def _key(run: dict) -> tuple:
    return (run["scene"], run["label"], tuple(run["resolution"]), float(run["sun_spin_deg_per_s"]))


def _run_name(run: dict) -> str:
    """A run in words, with what matching looks at: scene, label, resolution (and sun spin)."""
    spin = float(run["sun_spin_deg_per_s"])
    return (f"{run['scene']} {run['label']} {run['resolution'][0]}x{run['resolution'][1]}"
            + (f" sun-spin {spin:g}" if spin else ""))


# what a run was asked for besides its Settings: another dt, warm-up or frame count renders
# other frames of the camera path, whose medians need not match
RUN_PARAMETERS = ("dt", "warmup", "frames")

TEST = "two-sample t test of the runs' log medians (pooled variance); a pair's passes Holm-adjusted"


def run_series(run: dict, series) -> list[np.ndarray]:
    """series(plain run) -> per-frame times, for each run of a record: its rounds' (round_view),
    or the one run of a plain record."""
    from .bench import round_count, round_view

    return [np.asarray(series(round_view(run, k)), np.float64) for k in range(round_count(run))]


def change(old, new) -> dict:
    """Two configurations' times (ms), each as its runs' per-frame times (one sequence per run: a
    --rounds N record's N rounds, a plain record's one run): each side's typical run (the geometric
    mean of its runs' medians: a plain run's median), their ratio (new / old), the p-value of a
    two-sample t test of the runs' log medians (pooled variance) and the verdict: faster, slower,
    no clear change, too few runs (fewer than MIN_RUNS together), new (absent before), gone."""
    from scipy.stats import t as student_t

    a = np.array([float(np.median(x)) if len(x) else 0.0 for x in old])
    b = np.array([float(np.median(x)) if len(x) else 0.0 for x in new])

    def centre(m):  # (about the first run, as the test below: runs alike to the bit give that run's median)
        if not m.size:
            return 0.0
        if not np.all(m > 0):
            return float(np.median(m))
        lm = np.log(m)
        return float(m[0] * np.exp(np.mean(lm - lm[0])))

    out = {"old_median": centre(a), "new_median": centre(b), "ratio": None, "p": None, "runs": [int(a.size), int(b.size)]}
    if out["old_median"] <= 0.0 and out["new_median"] <= 0.0:
        return {**out, "verdict": "no clear change"}
    if out["old_median"] <= 0.0:
        return {**out, "verdict": "new"}
    if out["new_median"] <= 0.0:
        return {**out, "ratio": 0.0, "verdict": "gone"}
    out["ratio"] = out["new_median"] / out["old_median"]
    if a.size + b.size < MIN_RUNS or not a.size or not b.size:
        return {**out, "verdict": "too few runs"}
    if not (np.all(a > 0) and np.all(b > 0)):  # a pass that did not run in some run: no log scale
        return {**out, "verdict": "no clear change"}
    # the log medians about each side's first: runs alike to the bit are then exactly 0 apart (a mean
    # of n equal logs is not always that log, and 1e-16 over a spread of 1e-17 made p anything)
    da, db = np.log(a) - math.log(a[0]), np.log(b) - math.log(b[0])
    dof = a.size + b.size - 2
    pooled = (float(np.sum((da - da.mean()) ** 2)) + float(np.sum((db - db.mean()) ** 2))) / dof
    diff = (math.log(b[0]) - math.log(a[0])) + float(db.mean() - da.mean())
    se = math.sqrt(pooled * (1.0 / a.size + 1.0 / b.size))
    if se > 0.0:
        out["p"] = float(2.0 * student_t.sf(abs(diff) / se, dof))
    else:  # every run of both sides alike to the bit
        out["p"] = 0.0 if diff != 0.0 else 1.0
    return {**out, "verdict": _verdict(out, out["p"])}


def _verdict(c: dict, p: float | None) -> str:
    if p is not None and p < ALPHA and abs(c["ratio"] - 1.0) >= THRESHOLD:
        return "faster" if c["ratio"] < 1.0 else "slower"
    return "no clear change"


def holm(changes: dict) -> dict:
    """The changes (name -> change) with their p-values Holm-adjusted over all of them that have one
    (`p_holm`), and the verdicts drawn from those: the chance that any of a run's passes is called
    by noise alone stays under ALPHA."""
    tested = sorted((c["p"], n) for n, c in changes.items() if c["p"] is not None)
    out = dict(changes)
    running = 0.0
    for i, (p, n) in enumerate(tested):
        running = max(running, min(1.0, (len(tested) - i) * p))
        out[n] = {**changes[n], "p_holm": running, "verdict": _verdict(changes[n], running)}
    return out


def compare_reports(old: dict, new: dict) -> dict:
    """Every run of `new` against the run of `old` with the same scene, label, resolution and
    sun spin, or else the same settings (`_match`):
    {"pairs": [...], "only_new": [...], "only_old": [...], "warnings": [...]}."""
    from .bench import pass_cost_ms, round_count

    warnings = []
    for what, get in (("CPU", lambda r: (r["machine"]["cpu_model"], r["machine"]["cores"])),
                      ("GL renderer", lambda r: r["gl"]["renderer"]), ("timer", lambda r: r["timer"]["method"])):
        if get(old) != get(new):
            warnings.append(f"the reports differ in their {what}: {get(old)} vs {get(new)}: the times are not comparable")
    pairs, only_new, unrecorded = [], [], set()
    matches = _match(old["runs"], new["runs"])
    for j, (run, i) in enumerate(zip(new["runs"], matches)):
        if i is None:
            only_new.append(_run_name(run))
            continue
        base = old["runs"][i]
        unrecorded |= set(run["settings"]) ^ set(base["settings"])  # one report is from before the setting
        differ = {s: [base["settings"][s], v] for s, v in run["settings"].items()
                  if s in base["settings"] and base["settings"][s] != v}
        differ.update({p: [base.get(p), run.get(p)] for p in RUN_PARAMETERS if base.get(p) != run.get(p)})
        if differ:
            warnings.append(f"{run['scene']} {run['label']}: the runs differ in "
                            + ", ".join(f"{s} {a!r} -> {b!r}" for s, (a, b) in differ.items())
                            + ": a change may be due to them, not to the code")
        names = list(dict.fromkeys([*base["pass_ms"], *run["pass_ms"]]))
        passes = holm({n: change(run_series(base, lambda r, n=n: pass_cost_ms(r, n)),
                                 run_series(run, lambda r, n=n: pass_cost_ms(r, n))) for n in names})
        # the median pass's ratio (passes of 1 ms or more in both): when most passes moved
        # together, the machine more likely changed speed between the runs than the code did
        ratios = [c["ratio"] for c in passes.values()
                  if c["ratio"] is not None and min(c["old_median"], c["new_median"]) >= 1.0]
        common = float(np.median(ratios)) if len(ratios) >= 3 else None
        if common is not None and abs(common - 1.0) >= 2 * THRESHOLD:
            warnings.append(f"{run['scene']} {run['label']}: the median pass moved by {100 * (common - 1):+.0f}%: "
                            "most passes changed together, as when the machine's speed changes between runs; "
                            "repeat the runs interleaved (or in one --sweep) before believing a pass's change")
        pairs.append({
            "scene": run["scene"], "label": run["label"], "resolution": list(run["resolution"]),
            "baseline_label": base["label"], "runs": [i, j],  # the runs' places in the two reports
            "sun_spin_deg_per_s": float(run["sun_spin_deg_per_s"]),
            "frames": [len(base["frame_ms"]), len(run["frame_ms"])],
            "runs_compared": [round_count(base), round_count(run)],
            "frame": change(run_series(base, lambda r: r["frame_ms"]), run_series(run, lambda r: r["frame_ms"])),
            "frame_cpu": change(run_series(base, lambda r: r["frame_process_cpu_ms"]),
                                run_series(run, lambda r: r["frame_process_cpu_ms"])),
            "passes": passes, "median_pass_ratio": common,
            "settings_differ": differ,
        })
    only_old = [_run_name(r) for i, r in enumerate(old["runs"]) if i not in matches]
    if unrecorded:
        warnings.append(f"settings recorded in one report only (the other is from before them): "
                        f"{', '.join(sorted(unrecorded))}: not compared")
    return {"pairs": pairs, "only_new": only_new, "only_old": only_old, "warnings": warnings,
            "threshold": THRESHOLD, "alpha": ALPHA, "min_runs": MIN_RUNS, "test": TEST, "old_created": old.get("created"), "new_created": new.get("created"),
            "old_code": _code(old), "new_code": _code(new)}


def _match(old_runs: list, new_runs: list) -> list:
    """For each new run, the index of its old run (or None): the first unmatched one with the same
    scene, sweep label, resolution and sun spin, else one with the same scene, resolution, sun spin
    and settings (a sweep's run against a run given the same settings by flags)."""
    def same(run):
        return (run["scene"], tuple(run["resolution"]), float(run["sun_spin_deg_per_s"]),
                json.dumps(run["settings"], sort_keys=True, default=str))

    out: list = [None] * len(new_runs)
    for key in (_key, same):
        free: dict = {}
        for i, run in enumerate(old_runs):
            if i not in out:
                free.setdefault(key(run), []).append(i)
        for j, run in enumerate(new_runs):
            if out[j] is None and free.get(key(run)):
                out[j] = free[key(run)].pop(0)
    return out


def _pair_label(pr: dict) -> str:
    """A pair's sweep label, and the baseline's where it was matched by its settings instead."""
    old = pr.get("baseline_label", pr["label"])
    return pr["label"] if old == pr["label"] else f"{pr['label']} (baseline: {old})"


def _code(report: dict) -> str:
    """The code a report timed, in words (reports before `code` was recorded: unknown)."""
    c = report.get("code") or {}
    if not c.get("commit"):
        return f"version {c['version']}" if c.get("version") else "unknown code"
    return f"commit {c['commit']}{' with changes' if c.get('dirty') else ''}"


def _fmt_change(c: dict) -> str:
    if c["ratio"] is None:
        return c["verdict"]
    pct = 100.0 * (c["ratio"] - 1.0)
    if c.get("p_holm") is not None:
        p = f", p {c['p_holm']:.2g} (Holm)"
    else:
        p = f", p {c['p']:.2g}" if c["p"] is not None else ""
    return f"{pct:+.1f}%{p}: {c['verdict']}"


def _runs_text(pr: dict) -> str:
    """A pair's runs and frames, `runs x frames` where a side has rounds."""
    runs = pr.get("runs_compared", [1, 1])
    return " / ".join(f"{f}" if r == 1 else f"{r} x {f // r}" for r, f in zip(runs, pr["frames"]))


def untested_note(cmp: dict) -> str | None:
    """What to do where pairs had too few runs for a verdict (None where every pair was tested)."""
    few = [pr for pr in cmp["pairs"] if pr["frame"]["verdict"] == "too few runs"]
    if not few:
        return None
    return (f"{len(few)} of {len(cmp['pairs'])} pairs had fewer than {cmp.get('min_runs', MIN_RUNS)} runs between their "
            "two sides (a plain report holds one run of each configuration, a --rounds N report N), too few to "
            "tell a change from the run-to-run noise: their ratios are shown, nothing is called; give both "
            "--rounds 2 or more (with --baseline, the old report's command and this one)")


def compare_markdown(cmp: dict, old_name: str = "baseline", new_name: str = "this run") -> str:
    """The comparison as Markdown: one table of frame medians, then each run's passes."""
    from .bench import md_cell

    out = [f"## Against {old_name}", "",
           f"Times in ms, {old_name} -> {new_name}: each side's run median (with rounds, the geometric mean "
           f"of its rounds' medians). A change is called where it is at least {100 * cmp['threshold']:.0f}% and "
           f"p < {cmp['alpha']} in a {cmp.get('test', TEST)}: the sample is the runs (each round one), not "
           f"the frames, since two runs of one command differ as wholes; fewer than {cmp.get('min_runs', MIN_RUNS)} "
           "runs of a pair together are too few for a test. "
           f"Code: {cmp.get('old_code', 'unknown code')} -> {cmp.get('new_code', 'unknown code')}.", ""]
    note = untested_note(cmp)
    out += [f"- **{w}**" for w in cmp["warnings"] + ([no_match(cmp)] if not cmp["pairs"] else []) + ([note] if note else [])]
    if cmp["warnings"] or not cmp["pairs"] or note:
        out.append("")
    out += ["| scene | run | resolution | frames (runs x frames) | frame ms | change | process CPU ms | change |",
            "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for pr in cmp["pairs"]:
        f, c = pr["frame"], pr["frame_cpu"]
        out.append(f"| {md_cell(pr['scene'])} | {md_cell(_pair_label(pr))} | {pr['resolution'][0]}x{pr['resolution'][1]} | "
                   f"{_runs_text(pr)} | {f['old_median']:.1f} -> {f['new_median']:.1f} | {_fmt_change(f)} | "
                   f"{c['old_median']:.1f} -> {c['new_median']:.1f} | {_fmt_change(c)} |")
    for pr in cmp["pairs"]:
        out += ["", f"### {pr['scene']} {_pair_label(pr)}: passes", ""]
        if pr["settings_differ"]:
            out += ["Settings (and run parameters) that differ: " + ", ".join(f"`{k}` {a!r} -> {b!r}" for k, (a, b) in pr["settings_differ"].items()), ""]
        out += ["| pass | ms | change |", "| --- | --- | --- |"]
        for name, c in pr["passes"].items():
            out.append(f"| {md_cell(name)} | {c['old_median']:.2f} -> {c['new_median']:.2f} | {_fmt_change(c)} |")
    if cmp["only_new"]:
        out += ["", f"Only in {new_name}: " + ", ".join(cmp["only_new"]) + "."]
    if cmp["only_old"]:
        out += ["", f"Only in {old_name}: " + ", ".join(cmp["only_old"]) + "."]
    return "\n".join(out) + "\n"


def compare_lines(cmp: dict) -> list[str]:
    """Short stdout lines: each pair's frame change and the passes that changed."""
    lines = [f"{cmp.get('old_code', 'unknown code')} -> {cmp.get('new_code', 'unknown code')}"]
    lines += [f"warning: {w}" for w in cmp["warnings"]]
    for pr in cmp["pairs"]:
        f = pr["frame"]
        moved = [f"{n} {_fmt_change(c)}" for n, c in pr["passes"].items() if c["verdict"] in ("faster", "slower", "new", "gone")]
        lines.append(f"{pr['scene']} {_pair_label(pr)}: frame median {f['old_median']:.1f} -> {f['new_median']:.1f} ms "
                     f"({_fmt_change(f)})" + (f"; passes: {'; '.join(moved)}" if moved else ""))
    if not cmp["pairs"]:
        lines.append(f"warning: {no_match(cmp)}")
    note = untested_note(cmp)
    if note:
        lines.append(f"note: {note}")
    if cmp["pairs"] and (cmp["only_new"] or cmp["only_old"]):
        lines.append(f"unmatched runs: new: {', '.join(cmp['only_new']) or '-'}; "
                     f"baseline: {', '.join(cmp['only_old']) or '-'}")
    return lines


def no_match(cmp: dict) -> str:
    """Why nothing was compared: the runs of each side, by what matching looks at."""
    return (f"no run matches one of the baseline's by scene, sweep label (or settings), resolution and sun spin "
            f"(baseline: {', '.join(cmp['only_old']) or 'no runs'}; new: {', '.join(cmp['only_new']) or 'no runs'})")


VERDICT_COLOURS = {"faster": "#2a9d3f", "slower": "#d1495b", "new": "#d1495b", "gone": "#2a9d3f"}


def plot_comparison(old: dict, new: dict, cmp: dict, path: str, max_pairs: int = 16, columns: int = 4) -> None:
    """Per matched run (at most max_pairs, in rows of `columns`; the title says how many were
    left out), each pass's median time before and after as paired horizontal bars with the 25-75%
    range of its frames; the after bar green where the pass got faster, red where slower, grey
    where no change is called."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .bench import pass_cost_ms

    pairs = cmp["pairs"][:max_pairs]
    if not pairs:
        raise UserError(f"--plot: {no_match(cmp)}")
    ncol = min(len(pairs), columns)
    nrow = -(-len(pairs) // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(6.5 * ncol, 5.5 * nrow), squeeze=False)
    for ax in axes.flat[len(pairs):]:
        ax.set_visible(False)
    for ax, pr in zip(axes.flat, pairs):
        a, b = old["runs"][pr["runs"][0]], new["runs"][pr["runs"][1]]
        names = sorted(pr["passes"], key=lambda n: pr["passes"][n]["new_median"])
        y = np.arange(len(names))
        for off, run, colours in ((0.2, a, ["#9aa5b1"] * len(names)),
                                  (-0.2, b, [VERDICT_COLOURS.get(pr["passes"][n]["verdict"], "#5c6773") for n in names])):
            costs = [pass_cost_ms(run, n) for n in names]
            med = [float(np.median(c)) for c in costs]
            q1 = [med[i] - float(np.percentile(c, 25)) for i, c in enumerate(costs)]
            q3 = [float(np.percentile(c, 75)) - med[i] for i, c in enumerate(costs)]
            ax.barh(y + off, med, height=0.38, color=colours, xerr=[q1, q3], error_kw={"elinewidth": 0.8, "capsize": 2})
        ax.set_yticks(y)
        ax.set_yticklabels(names, fontsize=8)
        ax.set_xlabel("median ms per frame (whiskers: 25-75% of the frames)")
        f = pr["frame"]
        ax.set_title(f"{pr['scene']} {_pair_label(pr)} {pr['resolution'][0]}x{pr['resolution'][1]}\n"
                     f"frame {f['old_median']:.1f} -> {f['new_median']:.1f} ms: {_fmt_change(f)}", fontsize=9)
    left_out = len(cmp["pairs"]) - len(pairs)
    fig.suptitle(f"{cmp.get('old_code', 'unknown code')} -> {cmp.get('new_code', 'unknown code')}"
                 + (f" (the first {len(pairs)} of {len(cmp['pairs'])} matched runs)" if left_out else "") + "\n"
                 "upper bar before (grey), lower after: green faster, red slower, dark no clear change (or too few runs to test)",
                 fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
