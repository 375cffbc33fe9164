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
--cache DIR keeps the references as .npy (keyed by scene, size, spp, depth) for reruns.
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

    depth = 2 if direct_only else 3
    f = cache / f"{name}_{scene_digest(scene)}_{W}x{H}_{spp}spp_depth{depth}.npz" if cache else None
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
    p.add_argument("--spp", type=int, default=1024, help="reference samples per pixel (at least 256)")
    p.add_argument("--scenes", nargs="*", default=None, help="built-in scenes (default: all)")
    p.add_argument("--cache", type=Path, default=None, help="directory to keep the references in")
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
                _, _, dt = reference(scene, name, a.spp, direct_only, a.cache)
                print(f"{name} max depth {2 if direct_only else 3}: {dt:.0f} s", flush=True)
        return 0
    OUT_DIR.mkdir(parents=True, exist_ok=True)
    ctx = create_context()
    results = {}
    passes = []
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
        images.write_png(OUT_DIR / f"{name}.png", grid(tiles, 2))
        images.write_png(OUT_DIR / f"{name}_flip.png", grid(flips, 2))
        results[name] = {"modes": rows, "reference_seconds": {"depth2": t_direct, "depth3": t_full},
                         "triangles": scene.triangle_count, "spots": len(scene.spots)}
    ctx.release()
    meta = {"date": datetime.date.today().isoformat(), "git": git_state(), "spp": a.spp, "size": [W, H],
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
        "channel R/G/B (1 is right); **relMSE** = mean((A-B)^2 / (B^2 + eps)); **FLIP** = mean LDR",
        "FLIP of both images after one exposure (the max-depth-3 reference's automatic exposure, for",
        "every row of a scene, so the pictures compare directly), ACES and sRGB (0 is identical,",
        "about 0.05 is hard to see at a glance). The renderer takes one sample at each pixel's centre",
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
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += ["", "Ratio averaged over R, G, B; renderer at 320x240 as captured.", ""]
    for name, r in scenes.items():
        t = r["reference_seconds"]
        ts = ", ".join(f"{k}: {v:.0f} s" for k, v in t.items() if v == v)
        lines += [
            f"## {name}",
            "",
            f"{r['triangles']} triangles, {r['spots']} spot lights" + (f"; reference render times {ts} (2 cores)" if ts else "") + ".",
            "",
            f"![{name}: references and the renderer's modes](validation/{name}.png)",
            "",
            "| mode | ratio R/G/B | relMSE | FLIP | ratio 4x4 SS | FLIP 4x4 SS | reference noise FLIP |",
            "| --- | --- | --- | --- | --- | --- | --- |",
        ]
        for key, text, _, _ in MODES:
            row = r["modes"][key]
            lines.append(f"| {text} (vs depth {row['reference_depth']}) | {fmt_ratio(row['ratio'])} | "
                         f"{row['rel_mse']:.4f} | {row['flip']:.3f} | {fmt_ratio(row['ratio_ss'])} | {row['flip_ss']:.3f} | "
                         f"{row['reference_noise_flip']:.3f} |")
        lines += ["", f"FLIP error maps: ![{name} FLIP maps](validation/{name}_flip.png)", ""]
    lines += NOTES
    with images.atomic_path(DOC) as tmp:
        tmp.write_text("\n".join(lines) + "\n")


NOTES = [
    "## What the differences are",
    "",
    "Measured beside this page (128x96 unless said; SS: the renderer supersampled 4x4 or 8x8):",
    "",
    "- **Aliasing.** The renderer has no anti-aliasing: it takes one sample at each pixel's centre.",
    "  On cornell, sun only, direct: ratio 1.015 and FLIP 0.111 as captured, 1.000 and 0.022 with",
    "  SS 8x8. Where lit parts are slivers a pixel or two high the captured mean can be off by 10%.",
    "- **Dome lights.** The sky is K directional lights with hard shadow maps; their overlapping",
    "  shadows band where the sky's light comes through an opening. The mean is right for any K;",
    "  FLIP falls with K (cornell, direct, sun + sky, SS, against the continuous sky: K = 16, 32,",
    "  64, 128, 256 give FLIP 0.077, 0.055, 0.038, 0.030, 0.025; ratio 1.000 for all). In the",
    "  cave, where all the sky comes through one opening, K = 16 puts the sky's light in 16 patches",
    "  (sky only: ratio 0.72 at K = 16, 1.006 at K = 64).",
    "- **Shadow-map bias.** The sun's and dome lights' lookups (`include/dir_lights.glsl`",
    "  `shadow_lookup`) leave the surface by `shadow_bias` (1.5) texels x sin(theta) along the normal",
    "  plus half a texel toward the light, and each of the sun's 3x3 PCF taps compares against the",
    "  receiver's plane where it looks (a receiver-plane depth bias from the normal, Isidoro 2006).",
    "  The normal offset still moves shadow boundaries toward the light, by shadow_bias x sin(theta)",
    "  x tan(theta) texels as the receiver sees them; the tan(theta)-scaled offset before (1.5 x",
    "  (0.5 + 0.5 tan(theta)) texels, 3x3 taps against one depth) moved them 1.6-2x as far.",
    "  Direct light only, 128x96, ours `--samples 17` against 256-spp references (`radiance",
    "  reference SCENE --width 128 --height 96 --spp 256 --direct-only`, `radiance capture SCENE",
    "  --width 128 --height 96 --samples 17 --no-indirect --no-ao --hdr a.exr`, `radiance compare`),",
    "  relative MSE / mean ratio G / FLIP, before -> after: cornell 2.25 / 1.003 / 0.040 -> 0.58 /",
    "  1.002 / 0.039 (the tall block's sunlit face under a sun-shadow boundary); cave 593 / 1.038 /",
    "  0.277 -> 298 / 1.025 / 0.276 (the excess light, nearly all at the sun patch's edges, 3.8% -> 2.5%; 2.2% at",
    "  `shadow_size` 2048 before); building 2.92 / 1.011 / 0.074 -> 0.86 / 1.001 / 0.070. One sample",
    "  (the goldens' setting): cornell 0.153 -> 0.045, cave 275 -> 81, building 3.39 -> 0.99.",
    "  Variants that lost (same measurement): a smaller coefficient gives acne, and the mean ratio",
    "  shows it first (sin(theta) offset + plane taps: 1.0 -> cornell 0.999, cave 0.977; 0.7 ->",
    "  0.966, 0.924; the old offset at 1.0: 0.969, at 0.5: 0.80); without the half texel toward the",
    "  light, interpolated normals at the cave's floor-wall crease, which face the sun more than their",
    "  triangles, darken that row by ~20% (cave 1.002 only by cancelling the patch's excess); a",
    "  constant part in the normal offset instead (0.25 + sin(theta)) moves the boundaries back",
    "  (cave 1.032); a receiver-side slope-scaled depth bias instead of the normal offset (0.5 + 1.5",
    "  tan(theta) texels toward the light: cornell 0.10, cave 40 / 0.998, building 0.32) lets light",
    "  through thin occluders near walls lit at grazing angles (building's back wall at the light's",
    "  ndl 0.17: 20 cm of bias, bright lines across the arcade's openings); exact plane depths per",
    "  texel (4 gathers of raw depths, 16 comparisons: cornell 0.053, building 0.16) but concave creases",
    "  then shadow the 2.5-texel footprint (cave 0.982, building 0.988). The PCF taps' plane is bounded at",
    "  the light's ndl 0.05 (at 0.2 a plane lit at 5 degrees lost 0.6%; `tests/test_direct.py`",
    "  checks 5 and 12 degrees, and a slab's shadow edges within 0.65 px of the geometry's, which the",
    "  old offset missed by 0.67-0.81 px). Cost: none measurable (building 640x360, block, 256 VPLs,",
    "  `radiance bench building --frames 10 --warmup 3 --vpls 256 --shading block --timer cpu_fence`,",
    "  6 alternated runs: median 219.5 ms before, 203.7 ms after, each run 173-240 ms). Spot maps",
    "  (`direct.frag` `spot_shadow`: `[[spot]]` shadows, point lights' cube faces, area lights'",
    "  hemicubes) now leave the surface by `shadow_bias` texels x sin of the normal's angle to the",
    "  map's axis (a perspective map compares depths along its axis: the receiver's plane changes z by",
    "  z (n.u du + n.v dv) / |n.(p - spot)|, so that offset, the texel taken at the point's distance",
    "  along the axis, covers the bilinear footprint as sin(theta) does for an orthographic map) plus",
    "  half a texel toward the spot; the soft area-light shadows' taps (`spot_soft`) compare against",
    "  the receiver's exact plane (1 / its axis distance is linear across the map, the spot's ndl",
    "  bounded at 0.05) instead of the distance less tan(theta) x the tap's reach. Before: 1.5 x (0.5",
    "  + 0.5 tan(theta)) texels at the distance to the spot, theta against the ray. Direct light,",
    "  128x96, ours `--samples 17` against 4096-spp references (the same commands; the area light:",
    "  `radiance capture tests/data/cornell-original/CornellBox-Original.obj ... --soft-area-shadows",
    "  off|on`; the point light: `tests/test_point_lights.py` `_scene(shadows=True, box=True)`, the",
    "  validation table's; `spotlights --spot-shadows`), relative MSE / mean ratio G / FLIP, before",
    "  -> after: point light 0.040 / 0.9997 / 0.0050 -> 0.0066 / 0.9995 / 0.0042 (the box shadow's far",
    "  edge, moved into the shadow); McGuire box hard 0.0092 / 1.0001 / 0.0290 -> 0.0092 / 0.9993 /",
    "  0.0287, soft 0.0085 / 0.9995 / 0.0228 -> 0.0083 / 0.9984 / 0.0222 (in the pixels the change",
    "  moves by over 1% of the mean: hard sum |error| 0.233 -> 0.180, signed +0.104 -> +0.013; soft",
    "  0.300 -> 0.264, +0.064 -> -0.053; the rest of the box's error is the 16 samples' own); spotlights",
    "  0.0102 / 0.9993 / 0.0297 -> 0.0098 / 0.9992 / 0.0296. Against 256-spp references the point",
    "  light 0.068 -> 0.013, the box hard 0.0096 -> 0.0093, soft 0.0187 -> 0.0164 (spotlights'",
    "  relative MSE there is the reference's fireflies: 13.15 both). One sample: point 0.018 -> 0.012,",
    "  box hard 0.0258 -> 0.0252, soft 0.0246 -> 0.0241, spotlights 0.0259 -> 0.0260. Variants that",
    "  lost: sin(theta) against the ray, the texel at the distance to the spot (as the sun's): point",
    "  0.0086, box hard 0.0091, spotlights 0.0099, but the soft taps' old isotropic plane then",
    "  shadows tilted receivers (soft ratio 0.9974, the tall block's front face darker, sum |error|",
    "  0.323 -> 0.459, the axis-angle offset alike: 0.9968); shadow_bias x 0.67 or 0.5 for the spots",
    "  (point 0.0057 / 0.0055, the box's hard ratio 0.9993 / 0.9984: acne starts; at shadow_bias 0.5",
    "  29-40% of a spot-lit floor at 5-54 degrees is off by over 1%); without the half texel: no",
    "  change here (kept as the sun's, for interpolated normals at creases); the ndl bound 0.2 for",
    "  the soft plane: ratio 0.9967. `tests/test_direct.py` checks a slab's shadow edge from a spot",
    "  within 0.2 px of the geometry's (0.12 px; the old offset 0.39 px) and a shadowed spot's floor",
    "  at 5-54 degrees within 1% of I cos / r^2. Cost: none measurable (5 alternated runs of",
    "  `radiance bench spotlights --frames 10 --warmup 3 --spot-shadows --timer cpu_fence`: direct",
    "  pass median 75.6 ms before and after, frame 208.6 / 215.9 ms, runs 177-287 ms; the McGuire box",
    "  (soft): direct 129.5 / 133.8 ms, runs 96-166 ms).",
    "- **Spot shadows are off by default** (`Settings.spot_shadows`, or `shadows = true` per",
    "  spot) and the spotlights scene turns none on; the path tracer's spots are always occluded.",
    "  spotlights, direct, SS 4x4: ratio 1.047 as on this page, 1.003 with `spot_shadows=True`;",
    "  the same spots on the floor alone: 1.000 (the cone, intensity and falloff agree).",
    "- **Indirect light without visibility.** A VPL lights every point it faces, through the",
    "  geometry between them too, and near a VPL the 1/r^2 transfer is only clamped. On cornell",
    "  (pixel, 1024 VPLs, no obscurance, SS) the indirect light is 1.06x the reference's overall,",
    "  0.97x on the red wall and 0.96x on the floor but 1.4-1.5x on the green wall, which the",
    "  blocks hide from the sunlit red wall; mean FLIP 0.18. Obscurance (the method's correction)",
    "  with a 0.5 m radius brings the green wall to 1.16-1.25x and FLIP to 0.12, and darkens the",
    "  rest (0.75-0.92x). `cornell.toml` now sets 0.15 m (`[ao] radius`), since the obscurance",
    "  must not darken a frame's indirect light by 15% or more: FLIP 0.147 in that comparison.",
]


if __name__ == "__main__":
    sys.exit(main())
