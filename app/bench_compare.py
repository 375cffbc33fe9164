"""Two bench reports side by side: `radiance bench --baseline OLD.json ...` (render now, compare)
and `radiance bench --compare OLD.json NEW.json` (compare two files, render nothing).

Runs are matched by scene, sweep label, resolution and sun spin (else by scene, resolution, sun
spin and equal settings: a sweep's run against one given the same settings by flags). For the
frame and for each pass the medians are compared, and a change is called only where it is both
larger than THRESHOLD and unlikely to be noise: a two-sided Mann-Whitney U test of the two runs' per-frame times
(scipy) under ALPHA. The test takes each run's frames as independent draws; it cannot see a
machine whose speed changed between the two runs (on llvmpipe, 2 cores: three runs of `building`
with the same settings minutes apart, frame medians 172.7, 177.0 and 199.6 ms; passes that a
setting does not touch 20-35% slower in a separate run, not in one `--sweep`), so when the median
pass moved by 2 x THRESHOLD or more a warning says so; settings are best compared within one
process (`--sweep`), runs of two commits interleaved.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .errors import UserError

THRESHOLD = 0.03  # relative change in the median below which no change is called
ALPHA = 0.01  # p-value under which a change is called
MIN_FRAMES = 5  # fewer frames than this in either run: no test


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


def change(old, new) -> dict:
    """Medians of two samples of times (ms), their ratio (new / old), the test's p-value and the
    verdict: faster, slower, no clear change, too few frames, new (absent before), gone."""
    from scipy.stats import mannwhitneyu

    a, b = np.asarray(old, np.float64), np.asarray(new, np.float64)
    out = {"old_median": float(np.median(a)) if a.size else 0.0, "new_median": float(np.median(b)) if b.size else 0.0,
           "ratio": None, "p": None}
    if out["old_median"] <= 0.0 and out["new_median"] <= 0.0:
        return {**out, "verdict": "no clear change"}
    if out["old_median"] <= 0.0:
        return {**out, "verdict": "new"}
    if out["new_median"] <= 0.0:
        return {**out, "ratio": 0.0, "verdict": "gone"}
    out["ratio"] = out["new_median"] / out["old_median"]
    if a.size < MIN_FRAMES or b.size < MIN_FRAMES:
        return {**out, "verdict": "too few frames"}
    out["p"] = float(mannwhitneyu(a, b, alternative="two-sided").pvalue)
    if out["p"] < ALPHA and abs(out["ratio"] - 1.0) >= THRESHOLD:
        return {**out, "verdict": "faster" if out["ratio"] < 1.0 else "slower"}
    return {**out, "verdict": "no clear change"}


def compare_reports(old: dict, new: dict) -> dict:
    """Every run of `new` against the run of `old` with the same scene, label, resolution and
    sun spin, or else the same settings (`_match`):
    {"pairs": [...], "only_new": [...], "only_old": [...], "warnings": [...]}."""
    from .bench import pass_cost_ms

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
        passes = {n: change(pass_cost_ms(base, n), pass_cost_ms(run, n)) for n in names}
        # the median pass's ratio (passes of 1 ms or more in both): when most passes moved
        # together, the machine more likely changed speed between the runs than the code did
        ratios = [c["ratio"] for c in passes.values()
                  if c["ratio"] is not None and min(c["old_median"], c["new_median"]) >= 1.0]
        enough = min(len(base["frame_ms"]), len(run["frame_ms"])) >= MIN_FRAMES
        common = float(np.median(ratios)) if len(ratios) >= 3 and enough else None
        if common is not None and abs(common - 1.0) >= 2 * THRESHOLD:
            warnings.append(f"{run['scene']} {run['label']}: the median pass moved by {100 * (common - 1):+.0f}%: "
                            "most passes changed together, as when the machine's speed changes between runs; "
                            "repeat the runs interleaved (or in one --sweep) before believing a pass's change")
        pairs.append({
            "scene": run["scene"], "label": run["label"], "resolution": list(run["resolution"]),
            "baseline_label": base["label"], "runs": [i, j],  # the runs' places in the two reports
            "sun_spin_deg_per_s": float(run["sun_spin_deg_per_s"]),
            "frames": [len(base["frame_ms"]), len(run["frame_ms"])],
            "frame": change(base["frame_ms"], run["frame_ms"]),
            "frame_cpu": change(base["frame_process_cpu_ms"], run["frame_process_cpu_ms"]),
            "passes": passes, "median_pass_ratio": common,
            "settings_differ": differ,
        })
    only_old = [_run_name(r) for i, r in enumerate(old["runs"]) if i not in matches]
    if unrecorded:
        warnings.append(f"settings recorded in one report only (the other is from before them): "
                        f"{', '.join(sorted(unrecorded))}: not compared")
    return {"pairs": pairs, "only_new": only_new, "only_old": only_old, "warnings": warnings,
            "threshold": THRESHOLD, "alpha": ALPHA, "old_created": old.get("created"), "new_created": new.get("created"),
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
    p = f", p {c['p']:.2g}" if c["p"] is not None else ""
    return f"{pct:+.1f}%{p}: {c['verdict']}"


def compare_markdown(cmp: dict, old_name: str = "baseline", new_name: str = "this run") -> str:
    """The comparison as Markdown: one table of frame medians, then each run's passes."""
    out = [f"## Against {old_name}", "",
           f"Medians in ms, {old_name} -> {new_name}; a change is called where the median moved by at least "
           f"{100 * cmp['threshold']:.0f}% and a Mann-Whitney U test of the per-frame times gives p < {cmp['alpha']}. "
           f"Code: {cmp.get('old_code', 'unknown code')} -> {cmp.get('new_code', 'unknown code')}.", ""]
    out += [f"- **{w}**" for w in cmp["warnings"] + ([no_match(cmp)] if not cmp["pairs"] else [])]
    if cmp["warnings"] or not cmp["pairs"]:
        out.append("")
    out += ["| scene | run | resolution | frames | frame ms | change | process CPU ms | change |",
            "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for pr in cmp["pairs"]:
        f, c = pr["frame"], pr["frame_cpu"]
        out.append(f"| {pr['scene']} | {_pair_label(pr)} | {pr['resolution'][0]}x{pr['resolution'][1]} | "
                   f"{pr['frames'][0]} / {pr['frames'][1]} | {f['old_median']:.1f} -> {f['new_median']:.1f} | {_fmt_change(f)} | "
                   f"{c['old_median']:.1f} -> {c['new_median']:.1f} | {_fmt_change(c)} |")
    for pr in cmp["pairs"]:
        out += ["", f"### {pr['scene']} {_pair_label(pr)}: passes", ""]
        if pr["settings_differ"]:
            out += ["Settings (and run parameters) that differ: " + ", ".join(f"`{k}` {a!r} -> {b!r}" for k, (a, b) in pr["settings_differ"].items()), ""]
        out += ["| pass | ms | change |", "| --- | --- | --- |"]
        for name, c in pr["passes"].items():
            out.append(f"| {name} | {c['old_median']:.2f} -> {c['new_median']:.2f} | {_fmt_change(c)} |")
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
    elif cmp["only_new"] or cmp["only_old"]:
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
                 "upper bar before (grey), lower after: green faster, red slower, dark no clear change", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
