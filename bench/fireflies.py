"""Firefly count with and without ambient obscurance (same clamp), and the mean indirect change.

    python3 bench/fireflies.py cave cornell --width 320 --height 180 --vpls 256 [--area-clamp 1.0] [--images DIR]

A firefly is a pixel whose indirect radiance (albedo/pi * A * E_indirect) exceeds 4x the median of
its 9x9 neighbourhood and is visible: brighter than 5% of the frame's mean indirect radiance
(without that floor, specks of 1e-5 on an unlit floor whose neighbours are exactly 0 count; the
count without it is printed too). Also printed: the count off geometric edges (edge weight 0),
since a thin face whose normal differs from its surroundings is legitimately brighter or darker.

With `--reference SPP` (Mitsuba 3; `--cache DIR` keeps the renders) the same count is taken on the
path-traced one-bounce indirect radiance (max depth 3 less max depth 2, each in two independent
halves of SPP/2 samples): a reference pixel counts when it is a firefly in both halves, so that the
reference's own noise does not; printed with how many of the renderer's fireflies (obscurance off)
are among them, and the renderer's mean indirect radiance over its fireflies against the
reference's there (obscurance off and on).
"""

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from app import images
from app.bench import file_stems, md_cell
from app.context import create_context
from app.frame import Frame
from app.outputs import run_script
from app.scene import load_scene
from app.settings import Settings

from app.fireflies import VISIBLE, firefly_mask, indirect_radiance


def fireflies(li, cover, floor, mask=None) -> int:
    hit = firefly_mask(li, cover, floor)
    return int(np.sum(hit if mask is None else hit & mask))


def firefly_image(frame, hit: np.ndarray) -> np.ndarray:
    """The displayed frame, dimmed, with geometric edges grey and fireflies red (edge) or yellow (off edges)."""
    img = frame.image().astype(np.float32) * 0.5
    edge = frame.read("edge_weight")[..., 0] > 0
    img[edge] = img[edge] * 0.5 + 40.0
    img[hit & edge] = (255.0, 30.0, 30.0)
    img[hit & ~edge] = (255.0, 230.0, 0.0)
    return np.repeat(np.repeat(img.astype(np.uint8), 2, axis=0), 2, axis=1)  # 2x, nearest: the pixels show


def reference_indirect(scene, stem: str, width: int, height: int, spp: int, cache: Path | None):
    """Two independent halves (seeds 0 and 1) of the path-traced one-bounce indirect radiance, mean of RGB;
    kept in `cache` under the scene's file stem (bench.file_stems)."""
    from app.reference import render_reference

    halves = []
    for seed in (0, 1):
        parts = []
        for direct_only in (False, True):
            f = cache / f"{stem}_{width}x{height}_{spp}spp_seed{seed}_depth{2 if direct_only else 3}.npy" if cache else None
            if f is not None and f.is_file():
                img = np.load(f)
            else:
                img = render_reference(scene, width, height, spp // 2, direct_only=direct_only, seed=seed)
                if f is not None:
                    f.parent.mkdir(parents=True, exist_ok=True)
                    np.save(f, img)
            parts.append(img.astype(np.float64))
        halves.append((parts[0] - parts[1]).mean(axis=2))
    return halves


def measure(ctx, name: str, settings: Settings, image_dir: Path | None = None, reference_spp: int = 0,
            cache: Path | None = None, outs=None, stem: str | None = None) -> dict:
    """outs: the run's Outputs (app.outputs) that write the images into image_dir, named by `stem`
    (the scene's file stem, bench.file_stems; default: that of `name` alone)."""
    stem = file_stems([name])[name] if stem is None else stem
    scene = load_scene(name)
    res = {}
    lis = {}
    for ao in (False, True):
        f = Frame(ctx, scene, settings.with_(ao=ao))
        f.render()
        li = indirect_radiance(f)
        cover = f.read("gbuf_position")[..., 3] > 0
        mean = float(li[cover].mean())
        smooth = f.read("edge_weight")[..., 0] == 0
        if image_dir is not None:
            outs.directory(image_dir, "--images")
            hit = firefly_mask(li, cover, VISIBLE * mean)
            images.write_png(image_dir / f"{stem}_fireflies_{'ao' if ao else 'no_ao'}.png", firefly_image(f, hit))
        res[ao] = {"visible": fireflies(li, cover, VISIBLE * mean), "any": fireflies(li, cover, 0.0), "mean": mean,
                   "off_edges": fireflies(li, cover, VISIBLE * mean, smooth)}
        lis[ao] = li
        f.release()
    if reference_spp:
        a, b = reference_indirect(scene, stem, settings.width, settings.height, reference_spp, cache)
        ref = (a + b) / 2
        in_ref = (firefly_mask(a, cover, VISIBLE * float(a[cover].mean()))
                  & firefly_mask(b, cover, VISIBLE * float(b[cover].mean())))
        ours = firefly_mask(lis[False], cover, VISIBLE * res[False]["mean"])
        res["reference"] = {"spp": reference_spp, "fireflies": int(in_ref.sum()), "shared": int(np.sum(ours & in_ref)),
                            "mean_ratio": res[False]["mean"] / float(ref[cover].mean()),
                            "at_fireflies_no_ao": float(lis[False][ours].mean() / ref[ours].mean()) if ours.any() else None,
                            "at_fireflies_ao": float(lis[True][ours].mean() / ref[ours].mean()) if ours.any() else None}
    # the clamp's bias: mean indirect radiance (no AO) against the fixed eps clamp alone
    f = Frame(ctx, scene, settings.with_(ao=False, vpl_area_clamp=0.0))
    f.render()
    li = indirect_radiance(f)
    res["eps_only_mean"] = float(li[f.read("gbuf_position")[..., 3] > 0].mean())
    f.release()
    return res


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenes", nargs="+", metavar="SCENE", help="built-in scenes or scene files")
    ap.add_argument("--width", type=int, default=320, metavar="PX", help="frame width (default %(default)s)")
    ap.add_argument("--height", type=int, default=180, metavar="PX", help="frame height (default %(default)s)")
    ap.add_argument("--vpls", type=int, default=256, metavar="N", help="virtual point lights (default %(default)s)")
    ap.add_argument("--area-clamp", type=float, default=Settings().vpl_area_clamp, metavar="X", help="vpl_area_clamp, the same with and without the obscurance (default %(default)s)")
    ap.add_argument("--shading", default="pixel", choices=("pixel", "block"), help="indirect shading (default %(default)s)")
    ap.add_argument("--ao-radius", type=float, metavar="M", help="obscurance radius (m); default: the scene's")
    ap.add_argument("--images", type=Path, metavar="DIR", help="directory for <stem>_fireflies_{no_ao,ao}.png (fireflies marked; a scene file's stem)")
    ap.add_argument("--json", type=Path, metavar="F.json", help="the counts and means as JSON (bench/targets.py reads it)")
    ap.add_argument("--reference", type=int, default=0, metavar="SPP",
                    help="also count the fireflies of a Mitsuba one-bounce reference of SPP samples (two halves; default 0: none)")
    ap.add_argument("--cache", type=Path, metavar="DIR", help="directory to keep the reference renders in")
    return run_script(run, ap.parse_args(), files=("json",), dirs=("images",))


def _change(value: float, against: float) -> str:
    """value against `against` as a signed percentage; n/a where nothing was lit to compare with
    (a frame of no indirect light: few VPLs, none seen)."""
    return f"{value / against - 1:+.1%}" if against > 0 else "n/a"


def run(a, outs) -> None:
    ctx = create_context()
    base = Settings(width=a.width, height=a.height, vpls=a.vpls, shading=a.shading, vpl_area_clamp=a.area_clamp,
                    ao_radius=a.ao_radius)
    print(f"{a.width}x{a.height}, {a.vpls} VPLs, {a.shading} shading, vpl_eps {base.vpl_eps} m, area clamp {a.area_clamp}")
    print("| scene | fireflies, no AO | fireflies, AO | drop | mean indirect change | off geometric edges: no AO / AO | any brightness: no AO / AO | mean vs eps-only clamp (no AO) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    report = {"resolution": [a.width, a.height], "vpls": a.vpls, "shading": a.shading, "scenes": {}}
    stems = file_stems(a.scenes)
    for name in a.scenes:
        r = measure(ctx, name, base, a.images, a.reference, a.cache, outs, stems[name])
        report["scenes"][name] = {"no_ao": r[False], "ao": r[True], "eps_only_mean": r["eps_only_mean"]}
        if "reference" in r:
            report["scenes"][name]["reference"] = r["reference"]
        n0, n1 = r[False]["visible"], r[True]["visible"]
        drop = f"{1 - n1 / n0:.0%}" if n0 else "n/a"
        print(f"| {md_cell(name)} | {n0} | {n1} | {drop} | {_change(r[True]['mean'], r[False]['mean'])} | "
              f"{r[False]['off_edges']} / {r[True]['off_edges']} | {r[False]['any']} / {r[True]['any']} | "
              f"{_change(r[False]['mean'], r['eps_only_mean'])} |")
    if a.reference:
        print(f"\nAgainst Mitsuba (one-bounce indirect radiance, {a.reference} spp in two halves; a reference firefly is one in both halves):")
        print("| scene | reference's fireflies | ours (no AO) among them | mean indirect, ours / reference (no AO) | at our fireflies, ours / reference: no AO / AO |")
        print("| --- | --- | --- | --- | --- |")
        for name, r in report["scenes"].items():
            q, n0 = r["reference"], r["no_ao"]["visible"]
            at = f"{q['at_fireflies_no_ao']:.2f} / {q['at_fireflies_ao']:.2f}" if n0 else "n/a"
            print(f"| {md_cell(name)} | {q['fireflies']} | {q['shared']} of {n0} | {q['mean_ratio']:.3f} | {at} |")
    if a.json:
        outs.write_text(a.json, json.dumps(report, indent=1), "--json")


if __name__ == "__main__":
    sys.exit(main())
