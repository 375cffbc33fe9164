"""Every measured claim of the method in one run: the paper's speed-ups and the project's own
accuracy bounds, measured on this machine, each against its target.

    python3 bench/targets.py --out DIR [--frames 20] [--width 640 --height 360] [--timer auto]

Runs, each as its own process (outputs in DIR, their console output in DIR/log.txt):
- `bench/block_vs_pixel.py building`: the indirect gather per pixel and per block (T = 4, 8, 16),
  the edge-pixel fraction, the block vs pixel RMSE (block shading: >= 8x at T = 8, RMSE < 5%);
- `bench/fireflies.py cave cornell` at 320x180: fireflies with and without the obscurance (at
  least 80% fewer, the mean indirect radiance within 15%);
- `radiance bench cave building --sweep rsm-cache=off,on --sweep vpls=256,512`: Tables 1 and 2
  (RSM + VPL work per frame, camera moving, lights still: the pool >= 10x);
- `radiance bench building --sweep shading=pixel,block --rounds 3` at 256 VPLs (the frame >= 3x
  faster in block mode: the median round's ratio, each round's shown; that round's block run is
  also the whole frame's median FPS and the obscurance + blur time);
- `radiance bench spotlights --no-indirect --sweep light-culling=off,on` (the direct pass
  >= 3x faster with tiled culling).
Then writes DIR/targets.md (and .json): each claim, what was measured, the target, met or not.
On llvmpipe the whole run takes about 2 minutes at 640x360 on 2 free cores (its last calm run took 1 min 58 s,
docs/targets.md; ~10 minutes when the cores are shared); `--frames 3 --width 160 --height 90` checks
the script in a minute.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path


ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from app.bench import GLOBAL_PASSES, cache_pairs, md_cell, median_round, pass_mean, round_reports  # noqa: E402
from app.outputs import run_script  # noqa: E402


SHADING_ROUNDS = 3  # the pixel / block frame sweep's --rounds (its ratio: the median round's)


def _run(label: str, args: list[str], log) -> None:
    """One measurement as its own process (its GL context, its memory), its output into the log."""
    t0 = time.perf_counter()
    print(f"[targets] {label}: {' '.join(args)}", file=sys.stderr, flush=True)
    log.write(f"$ {' '.join(args)}\n")
    log.flush()
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, (str(ROOT), os.environ.get("PYTHONPATH")))))
    # (this checkout's package, installed or not: `python3 bench/x.py` puts bench/ first on the path, not ROOT)
    done = subprocess.run([sys.executable, *args], cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT)
    log.write(f"(exit {done.returncode}, {time.perf_counter() - t0:.0f} s)\n\n")
    log.flush()
    if done.returncode != 0:
        raise SystemExit(f"targets: {label} failed (exit {done.returncode}); see {log.name}")


def _find(report: dict, scene: str, **sweep) -> dict:
    def text(v):  # (a report keeps on/off sweep values as booleans)
        return ("on" if v else "off") if isinstance(v, bool) else str(v)

    for r in report["runs"]:
        if r["scene"] == scene and all(text(r["sweep"].get(k)) == v for k, v in sweep.items()):
            return r
    raise SystemExit(f"targets: no run {scene} {sweep} in the report")


def beside(value: float, bound: float, spec: str) -> str:
    """`value` formatted by `spec` ("+.1%", ".2f", ...), with more digits where it would read as
    its target's bound: a relative RMSE of 4.999% against "< 5%" showed 5.00%, met, and a 7.96x
    against ">= 8x" 8.0x, not met."""
    sign, rest = ("+", spec[1:]) if spec.startswith("+") else ("", spec)
    digits, kind = int(rest[1:-1]), rest[-1]
    for extra in range(5):
        text = format(value, f"{sign}.{digits + extra}{kind}")
        if abs(value) == bound or format(abs(value), f".{digits + extra}{kind}") != format(bound, f".{digits + extra}{kind}"):
            return text
    return text


def summarise(gather: dict, fireflies: dict, tables: dict, shading: dict | list[dict], culling: dict) -> list[dict]:
    """The claims as rows: {issue, claim, measured, target, met} (numbers from the reports).
    shading: the report of the pixel / block sweep (with --rounds: its rounds), or several
    reports (rounds run as separate commands): the frame's ratio is the median round's, whose
    block run also gives the FPS and the obscurance time."""
    rows = []

    def row(issue, claim, value, target, met, text):
        rows.append({"issue": issue, "claim": claim, "value": value, "target": target, "met": bool(met),
                     "measured": text})

    t8 = next(r for r in gather["rows"] if r["tile"] == 8)
    row(4, "indirect gather, pixel / block at T = 8", t8["speedup"], ">= 8x", t8["speedup"] >= 8,
        f"{beside(t8['speedup'], 8, '.1f')}x ({t8['pixel_ms']:.1f} / {t8['block_ms']:.1f} ms; edge pixels "
        f"{t8['edge_pixel_fraction']:.1%}, shaded per pixel {t8['per_pixel_fraction']:.1%})")
    row(4, "block vs pixel indirect irradiance at T = 8, relative RMSE", t8["relative_rmse"], "< 5%",
        t8["relative_rmse"] < 0.05, beside(t8["relative_rmse"], 0.05, ".2%"))
    row(4, "edge pixels, block vs pixel, max relative difference", t8["edge_max_rel_err"], "<= 1e-4",
        t8["edge_max_rel_err"] <= 1e-4, beside(t8["edge_max_rel_err"], 1e-4, ".1e"))
    for scene, r in fireflies["scenes"].items():
        n0, n1 = r["no_ao"]["visible"], r["ao"]["visible"]
        drop = 1 - n1 / n0 if n0 else (0.0 if n1 == 0 else -float("inf"))  # (none to remove: met if none appear)
        row(5, f"{scene}: fireflies, obscurance on vs off", drop, ">= 80% fewer", drop >= 0.8 or n0 == n1 == 0,
            f"{n0} -> {n1}" + (f" ({beside(drop, 0.8, '.0%')} fewer)" if n0 else ""))
        change = r["ao"]["mean"] / r["no_ao"]["mean"] - 1
        row(5, f"{scene}: mean indirect radiance, obscurance on vs off", change, "within 15%", abs(change) < 0.15,
            beside(change, 0.15, "+.1%"))
    for off, on in cache_pairs(tables):
        a, b = pass_mean(off, GLOBAL_PASSES), pass_mean(on, GLOBAL_PASSES)
        ratio = a / b if b > 0 else float("inf")
        row(7, f"{off['scene']}, {off['settings']['vpls']} VPLs: RSM + VPL per frame, per-frame / pool", ratio,
            ">= 10x", ratio >= 10, f"{beside(ratio, 10, '.0f')}x ({a:.2f} / {b:.3f} ms)")
    rounds = shading if isinstance(shading, list) else round_reports(shading)
    pairs = [(_find(r, "building", shading="pixel"), _find(r, "building", shading="block")) for r in rounds]
    ratios = [p["stats"]["median"] / b["stats"]["median"] for p, b in pairs]
    k = median_round(ratios)  # the round of the median ratio
    (pixel, block), ratio = pairs[k], ratios[k]
    shown = [beside(x, 3, ".2f") + "x" for x in ratios]  # (each as the median round's: 2.996x read 3.00x there)
    each = f"; rounds: {', '.join(shown)}" if len(ratios) > 1 else ""
    row(7, "building: frame, pixel / block shading (median)", ratio, ">= 3x", ratio >= 3,
        f"{beside(ratio, 3, '.2f')}x ({pixel['stats']['median']:.1f} / {block['stats']['median']:.1f} ms{each})")
    loop, tiled = _find(culling, "spotlights", **{"light-culling": "off"}), _find(culling, "spotlights", **{"light-culling": "on"})
    a, b = pass_mean(loop, ("direct",)), pass_mean(tiled, ("direct",))
    with_cull = b + pass_mean(tiled, ("light_cull",))
    ratio = a / b if b > 0 else float("inf")
    row(7, "spotlights: direct pass, loop / tiled culling", ratio, ">= 3x", ratio >= 3,
        f"{beside(ratio, 3, '.1f')}x ({a:.1f} / {b:.1f} ms; with the culling pass {a / with_cull if with_cull > 0 else float('inf'):.1f}x)")
    fps = 1000.0 / block["stats"]["median"]
    row(7, "building, block shading, obscurance on: median FPS", fps, "report", True,
        f"{fps:.1f} FPS ({block['stats']['median']:.1f} ms median)")
    ao = pass_mean(block, ("obscurance",))
    row(5, "building: obscurance + blur, mean", ao, "report", True, f"{ao:.1f} ms")
    return rows


def markdown(rows: list[dict], head: str) -> str:
    out = [head, "", "| issue | claim | measured | target | met |", "| ---: | --- | --- | --- | --- |"]
    for r in rows:
        met = "yes" if r["met"] else "**no**"
        out.append(f"| {r['issue']} | {md_cell(r['claim'])} | {md_cell(r['measured'])} | {r['target']} | "
                   f"{met if r['target'] != 'report' else ''} |")
    return "\n".join(out) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, required=True, metavar="DIR", help="directory for the reports and targets.md")
    ap.add_argument("--frames", type=int, default=20, metavar="N", help="measured frames per bench run (default %(default)s)")
    ap.add_argument("--width", type=int, default=640, metavar="PX", help="frame width (default %(default)s; the targets are stated at 640x360)")
    ap.add_argument("--height", type=int, default=360, metavar="PX", help="frame height (default %(default)s)")
    ap.add_argument("--timer", default="auto", choices=("auto", "gl_query", "cpu_fence"), help="how passes are timed, as radiance bench --timer (default %(default)s)")
    a = ap.parse_args()
    if a.frames < 1 or a.width < 16 or a.height < 16:
        ap.error("--frames must be >= 1, --width and --height >= 16")
    return run_script(run, a, dirs=("out",))


def run(a, outs) -> None:
    out = outs.directory(a.out, "--out").resolve()
    size = ["--width", str(a.width), "--height", str(a.height)]
    bench = ["-m", "app", "bench", "--frames", str(a.frames), "--warmup", "3", "--timer", a.timer, "--no-progress", *size]
    with open(out / "log.txt", "w") as log:
        _run("block vs pixel gather", ["bench/block_vs_pixel.py", "building", *size, "--vpls", "256",
                                       "--repeat", str(max(3, min(a.frames, 9))), "--json", str(out / "gather.json")], log)
        _run("fireflies", ["bench/fireflies.py", "cave", "cornell", "--vpls", "256",
                           "--json", str(out / "fireflies.json")], log)
        _run("Tables 1 and 2", [*bench, "cave", "building", "--sweep", "rsm-cache=off,on", "--sweep", "vpls=256,512",
                                "--json", str(out / "tables.json"), "--markdown", str(out / "tables.md")], log)
        # rounds: a slow stretch of a shared machine falls on both modes, not on one
        _run("block vs pixel frame", [*bench, "building", "--vpls", "256", "--sweep", "shading=pixel,block",
                                      "--rounds", str(SHADING_ROUNDS),
                                      "--json", str(out / "shading.json"), "--markdown", str(out / "shading.md")], log)
        _run("light culling", [*bench, "spotlights", "--no-indirect", "--sweep", "light-culling=off,on",
                               "--json", str(out / "culling.json"), "--markdown", str(out / "culling.md")], log)
    reports = {k: json.loads((out / f"{k}.json").read_text()) for k in ("gather", "fireflies", "tables", "shading", "culling")}
    rows = summarise(**reports)
    gl, m, ff = reports["tables"]["gl"], reports["tables"]["machine"], reports["fireflies"]
    head = (f"Measured by `python3 bench/targets.py --frames {a.frames} --width {a.width} --height {a.height} "
            f"--timer {a.timer}` on {m['cpu_model']} ({m['cores']} cores), GL: {gl['renderer']}, {gl['version']}; "
            f"timer: {reports['tables']['timer']['label']}. Fireflies at {ff['resolution'][0]}x{ff['resolution'][1]}, "
            f"{ff['vpls']} VPLs, {ff['shading']} shading.")
    outs.write_text(out / "targets.md", markdown(rows, head), "--out")
    outs.write_text(out / "targets.json", json.dumps({"gl": gl, "machine": m, "rows": rows}, indent=1), "--out")
    print(markdown(rows, head))


if __name__ == "__main__":
    sys.exit(main())
