"""Regenerate docs/validation.md: every built-in scene at 320x240, the Mitsuba 3 path-traced
reference beside the renderer in each mode, with the error metrics.

    python3 docs/make_validation.py [--spp 1024] [--scenes cornell cave ...] [--cache DIR]

References: `app.reference.render_reference` (max depth 2 for "direct only", 3 for the modes with
indirect light). The renderer: `app.frame.Frame` with default Settings except the mode's fields,
one frame, as `radiance capture` draws it (one sample at each pixel's centre). The metrics
(`app.metrics.compare`): mean radiance ratio per channel (renderer / reference), relative MSE,
mean LDR FLIP after one exposure (the max-depth-3 reference's) + ACES + sRGB for both. The same
metrics are also given for the renderer supersampled 4x4 (rendered at 1280x960, box-averaged),
which takes the aliasing of a renderer without anti-aliasing out of the comparison.
--cache DIR keeps the references as .npz (keyed by scene, size, spp, depth) for reruns;
--references-only also writes each one's mean of its halves beside it as .npy, for `radiance compare`.
"""

from __future__ import annotations

import argparse
import datetime
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from app import images  # noqa: E402
from app.bench import file_stems, md_cell  # noqa: E402
from app.metrics import compare, error_image, shared_exposure  # noqa: E402
from app.scene import builtin_scenes, load_scene  # noqa: E402
from app.settings import Settings  # noqa: E402

OUT_DIR = ROOT / "docs" / "validation"
DOC = ROOT / "docs" / "validation.md"
W, H = 320, 240
SS = 4

# (key, label, Settings fields, compared with the direct-only reference)
MODES = [
    ("direct", "direct only", dict(indirect=False, ao=False), True),
    ("pixel", "pixel", dict(shading="pixel", ao=False), False),
    ("block", "block", dict(shading="block", ao=False), False),
    ("block_ao", "block + obscurance", dict(shading="block", ao=True), False),
]


def reference(scene, name: str, spp: int, direct_only: bool, cache: Path | None):
    """(the reference, its two halves, seconds): two independent halves of spp/2 samples (seeds 0
    and 1) averaged; the halves' difference measures the reference's own noise."""
    from app.reference import render_reference

    f = cache_file(cache, scene, name, spp, direct_only) if cache else None
    if f is not None and f.is_file():
        d = np.load(f)
        return (d["a"] + d["b"]) / 2, (d["a"], d["b"]), float(d["seconds"])
    t0 = time.perf_counter()
    a = render_reference(scene, W, H, spp // 2, direct_only=direct_only, seed=0, progress=True)
    b = render_reference(scene, W, H, spp - spp // 2, direct_only=direct_only, seed=1, progress=True)
    dt = time.perf_counter() - t0
    if f is not None:
        f.parent.mkdir(parents=True, exist_ok=True)
        np.savez(f, a=a, b=b, seconds=dt)
    return (a + b) / 2, (a, b), dt


def cache_file(cache: Path, scene, name: str, spp: int, direct_only: bool) -> Path:
    """Where --cache keeps a reference's two halves (.npz; with --references-only their mean
    beside it as .npy, for `radiance compare`), named by the scene's file stem (bench.file_stems:
    a scene given as a path stays in `cache`) and its digest."""
    depth = 2 if direct_only else 3
    return cache / f"{file_stems([name])[name]}_{scene_digest(scene)}_{W}x{H}_{spp}spp_depth{depth}.npz"


def scene_digest(scene) -> str:
    """A short hash of everything the reference sees: camera, geometry, materials, lights."""
    import hashlib

    h = hashlib.sha1()
    cam = scene.camera
    for a in (cam.position, cam.target, cam.up, [cam.fov_y]):
        h.update(np.asarray(a, np.float64).tobytes())
    for m in scene.meshes:
        for a in (m.positions, m.normals, m.indices, m.albedo, m.uvs, m.colors, m.texture):
            if a is not None:
                h.update(np.ascontiguousarray(a).tobytes())
    lights = [scene.sun] if scene.sun is not None else []
    for L in lights:
        h.update(np.asarray([*L.direction, *L.irradiance], np.float64).tobytes())
    if scene.sky is not None:
        sk = scene.sky
        h.update(repr((sk.hemisphere, sk.intensity, sk.dome_lights)).encode())
        h.update(np.ascontiguousarray(sk.radiance if sk.envmap is None else sk.envmap).tobytes())
    for sp in scene.spots:
        h.update(np.asarray([*sp.position, *sp.direction, *sp.intensity, sp.cutoff_deg, sp.beam_deg], np.float64).tobytes())
    return h.hexdigest()[:10]


def render(ctx, scene, ss: int = 1, **fields) -> tuple[np.ndarray, list[str]]:
    from app.frame import Frame

    f = Frame(ctx, scene, Settings(width=W * ss, height=H * ss, **fields))
    try:
        f.render()
        ctx.finish()
        hdr = f.hdr().astype(np.float64)
        passes = list(f.passes)
    finally:
        f.release()
    return hdr.reshape(H, ss, W, ss, 3).mean(axis=(1, 3)).astype(np.float32), passes


def label(img: np.ndarray, text: str) -> np.ndarray:
    from PIL import Image, ImageDraw

    im = Image.fromarray(img)
    d = ImageDraw.Draw(im)
    d.rectangle((0, 0, 8 + 6 * len(text), 14), fill=(0, 0, 0))
    d.text((4, 2), text, fill=(255, 255, 255))
    return np.asarray(im)


def grid(tiles: list[np.ndarray], cols: int) -> np.ndarray:
    blank = np.zeros_like(tiles[0])
    tiles = tiles + [blank] * (-len(tiles) % cols)
    rows = [np.concatenate(tiles[i:i + cols], axis=1) for i in range(0, len(tiles), cols)]
    return np.concatenate(rows, axis=0)


def git_state() -> str:
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                              check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown commit"
    return f"commit {head}" + (" with uncommitted changes in the working tree" if dirty else "")


def fmt_ratio(r) -> str:
    return "/".join(f"{x:.3f}" for x in r)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--spp", type=int, default=1024, metavar="SPP", help="reference samples per pixel (at least 256; default %(default)s)")
    p.add_argument("--scenes", nargs="*", default=None, metavar="SCENE", help="built-in scenes (default: all)")
    p.add_argument("--cache", type=Path, default=None, metavar="DIR", help="directory to keep the references in (default: none, rendered again)")
    p.add_argument("--references-only", action="store_true", help="render the references into --cache and stop")
    a = p.parse_args(argv)
    if a.references_only and a.cache is None:
        p.error("--references-only needs --cache")
    if a.spp < 256:
        p.error("--spp: the page promises at least 256 samples per pixel")
    import mitsuba

    from app.context import create_context

    scenes = a.scenes or builtin_scenes()
    if a.references_only:
        for name in scenes:
            scene = load_scene(name)
            for direct_only in (True, False):
                ref, _, dt = reference(scene, name, a.spp, direct_only, a.cache)
                mean = cache_file(a.cache, scene, name, a.spp, direct_only).with_suffix(".npy")
                images.write_npy(mean, ref.astype(np.float32))
                print(f"{name} max depth {2 if direct_only else 3}: {dt:.0f} s, {mean}", flush=True)
        return 0
    state = git_state()  # (before this run's pictures make the tree differ)
    OUT_DIR.mkdir(parents=True, exist_ok=True)
    ctx = create_context()
    results = {}
    passes = []
    stems = file_stems(scenes)
    for name in scenes:
        scene = load_scene(name)
        ref_direct, halves_direct, t_direct = reference(scene, name, a.spp, True, a.cache)
        ref_full, halves_full, t_full = reference(scene, name, a.spp, False, a.cache)
        # one exposure for the whole scene, the full reference's: a mostly black direct-only image
        # would get an automatic exposure that saturates everything it has
        exposure = shared_exposure(ref_full)
        # the reference's own noise: FLIP between its two halves (each spp/2 samples)
        noise = {2: compare(*halves_direct, exposure=exposure)["flip"], 3: compare(*halves_full, exposure=exposure)["flip"]}
        rows = {}
        pictures = []
        flips = []
        for key, text, fields, direct_only in MODES:
            ref = ref_direct if direct_only else ref_full
            img, passes = render(ctx, scene, **fields)
            img_ss, _ = render(ctx, scene, ss=SS, **fields)
            m = compare(img, ref, exposure=exposure)
            m_ss = compare(img_ss, ref, exposure=exposure)
            rows[key] = {"label": text, "settings": fields, "reference_depth": 2 if direct_only else 3,
                         "ratio": [float(x) for x in m["ratio"]], "rel_mse": m["rel_mse"], "flip": m["flip"],
                         "ratio_ss": [float(x) for x in m_ss["ratio"]], "rel_mse_ss": m_ss["rel_mse"],
                         "flip_ss": m_ss["flip"], "reference_noise_flip": noise[2 if direct_only else 3]}
            pictures.append((key, text, img))
            flips.append(label(error_image(m["flip_map"]), f"FLIP {text}: {m['flip']:.3f}"))
            print(f"{name} {text}: ratio {fmt_ratio(m['ratio'])} FLIP {m['flip']:.3f} "
                  f"(4x4 SS: ratio {fmt_ratio(m_ss['ratio'])} FLIP {m_ss['flip']:.3f})", flush=True)
        e = exposure
        tiles = [label(images.display(ref_full, e), "reference (max depth 3)"),
                 label(images.display(ref_direct, e), "reference, direct (max depth 2)")]
        tiles += [label(images.display(img, e), f"renderer: {text}") for _, text, img in pictures]
        images.write_png(OUT_DIR / f"{stems[name]}.png", grid(tiles, 2))
        images.write_png(OUT_DIR / f"{stems[name]}_flip.png", grid(flips, 2))
        results[name] = {"stem": stems[name], "modes": rows, "reference_seconds": {"depth2": t_direct, "depth3": t_full},
                         "triangles": scene.triangle_count, "spots": len(scene.spots)}
    ctx.release()
    meta = {"date": datetime.date.today().isoformat(), "git": state, "spp": a.spp, "size": [W, H],
            "mitsuba": mitsuba.__version__, "passes": passes, "scenes": results}
    old = {}
    mpath = OUT_DIR / "metrics.json"
    if mpath.is_file() and a.scenes:
        old = json.loads(mpath.read_text()).get("scenes", {})
    meta["scenes"] = {**old, **results}
    with images.atomic_path(mpath) as tmp:
        tmp.write_text(json.dumps(meta, indent=1) + "\n")
    write_doc(meta)
    print(f"wrote {DOC} and {OUT_DIR}/")
    return 0


def write_doc(meta: dict) -> None:
    scenes = meta["scenes"]
    lines = [
        "# Validation: the renderer against a path tracer",
        "",
        "Every built-in scene at 320x240, rendered by `radiance` and by Mitsuba 3 (`scalar_rgb`,",
        f"`path` integrator, {meta['spp']} samples per pixel) from the same scene: camera, meshes,",
        "Lambertian albedo, sun, sky and spots in the same units (`app/reference.py` says how each is",
        "converted). The renderer's modes are compared with max depth 3 (one indirect bounce), the",
        "direct-only mode with max depth 2. Regenerate this page, its pictures and `metrics.json` with",
        "",
        "    python3 docs/make_validation.py --spp 1024 --cache /tmp/radiance-references",
        "",
        f"Measured on {meta['date']} at {meta['git']} (Mitsuba {meta['mitsuba']}).",
        f"The renderer's passes then: {', '.join('`' + p + '`' for p in meta['passes'])}.",
        "Each mode is `Settings()`",
        "with only these fields changed: direct only `indirect=False, ao=False`; pixel",
        "`shading=\"pixel\", ao=False`; block `shading=\"block\", ao=False`; block + obscurance",
        "`shading=\"block\", ao=True` (256 VPLs, the scene's K dome lights, 8x8 tiles). A mode whose",
        "pass did not exist yet at that commit renders what the renderer then did.",
        "",
        "Metrics (`radiance compare`): **ratio** = mean radiance of the renderer / the reference, per",
        "channel R/G/B (1 is right); **relMSE** = mean((A-B)^2 / (B^2 + eps)) over every pixel and",
        "channel, eps = (0.01 x mean(B))^2 (`app/metrics.py` `REL_MSE_EPS`); **FLIP** = mean LDR",
        "FLIP (NVIDIA's `flip-evaluator`) of both images after one exposure (the max-depth-3 reference's",
        "automatic exposure, for every row of a scene, so the pictures compare directly), ACES and sRGB",
        "(0 is identical, about 0.05 is hard to see at a glance). That exposure is the one",
        "`images.display` gives the reference: its lit pixels' log-average luminance, each floored at 2%",
        "of their mean, to 0.18. The renderer takes one sample at each pixel's centre",
        "(no anti-aliasing) while the path tracer averages each pixel, so thin lit slivers alias; the",
        "*4x4 SS* columns give the renderer rendered at 1280x960 and box-averaged to 320x240, which",
        "separates the light transport from that aliasing. *Reference noise FLIP* is the FLIP between",
        "the reference's two independent halves (spp/2 samples each, seeds 0 and 1): the part of a",
        "FLIP value that is the path tracer's own noise is about that size or less.",
        "",
        "## Summary",
        "",
        "| scene | " + " | ".join(f"{m[1]} ratio (FLIP)" for m in MODES) + " |",
        "| --- | " + " | ".join("---" for _ in MODES) + " |",
    ]
    for name, r in scenes.items():
        cells = []
        for key, _, _, _ in MODES:
            row = r["modes"][key]
            cells.append(f"{np.mean(row['ratio']):.3f} ({row['flip']:.3f})")
        lines.append(f"| {md_cell(name)} | " + " | ".join(cells) + " |")
    lines += ["", "Ratio averaged over R, G, B; renderer at 320x240 as captured.", ""]
    for name, r in scenes.items():
        t, stem = r["reference_seconds"], r.get("stem", name)  # (the pictures' names: file_stems)
        ts = ", ".join(f"{k}: {v:.0f} s" for k, v in t.items() if v == v)
        lines += [
            f"## {name}",
            "",
            f"{r['triangles']} triangles, {r['spots']} spot lights" + (f"; reference render times {ts} (2 cores)" if ts else "") + ".",
            "",
            f"![{name}: references and the renderer's modes](validation/{stem}.png)",
            "",
            "| mode | ratio R/G/B | relMSE | FLIP | ratio 4x4 SS | FLIP 4x4 SS | reference noise FLIP |",
            "| --- | --- | --- | --- | --- | --- | --- |",
        ]
        for key, text, _, _ in MODES:
            row = r["modes"][key]
            lines.append(f"| {text} (vs depth {row['reference_depth']}) | {fmt_ratio(row['ratio'])} | "
                         f"{row['rel_mse']:.4f} | {row['flip']:.3f} | {fmt_ratio(row['ratio_ss'])} | {row['flip_ss']:.3f} | "
                         f"{row['reference_noise_flip']:.3f} |")
        lines += ["", f"FLIP error maps: ![{name} FLIP maps](validation/{stem}_flip.png)", ""]
    lines += notes_of(DOC)
    with images.atomic_path(DOC) as tmp:
        tmp.write_text("\n".join(lines) + "\n")


NOTES_HEADING = "## What the differences are"


def notes_of(doc: Path) -> list[str]:
    """The page's hand-written part, from NOTES_HEADING to the end, as the page holds it now (the
    measurements beside the tables, each with its own command): kept as it is when the tables are
    made again. A page without it gets the heading alone."""
    text = doc.read_text() if doc.exists() else ""
    if NOTES_HEADING not in text:
        return [NOTES_HEADING, ""]
    return text[text.index(NOTES_HEADING):].rstrip("\n").split("\n")


if __name__ == "__main__":
    from app.outputs import run_main

    sys.exit(run_main(main))
