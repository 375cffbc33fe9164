"""`radiance compare A B`: error metrics of image A against image B (the reference).

Relative MSE, mean radiance ratio per channel (mean(A) / mean(B)), mean FLIP (both images after
the same exposure and tone map: B's automatic exposure, ACES, sRGB) and an error-map PNG.
"""

from __future__ import annotations

import json
import warnings

import numpy as np

from . import images, outputs
from .errors import UserError
from .metrics import compare, error_image, worst_share


def load_pair(a_path: str, b_path: str) -> tuple[np.ndarray, np.ndarray, bool]:
    """Both images and whether they are HDR (.npy, .exr, .hdr, .pfm); an HDR file and a PNG, or two
    images of different sizes, are not compared."""
    hdr_a, hdr_b = images.is_hdr_path(a_path), images.is_hdr_path(b_path)
    a, b = images.read_image(a_path), images.read_image(b_path)
    if hdr_a != hdr_b:
        lin, disp = (a_path, b_path) if hdr_a else (b_path, a_path)
        raise UserError(f"{lin} is linear radiance and {disp} a display image (sRGB-encoded values); compare like with "
                        f"like: two HDR files (capture --hdr, reference --out) or two display images")
    for p, img in ((a_path, a), (b_path, b)):
        if img.ndim != 3 or img.shape[2] != 3:
            raise UserError(f"{p}: expected a grey (H, W) or an RGB (H, W, 3) image, got shape {img.shape}")
        if img.size == 0:
            raise UserError(f"{p}: an empty image ({img.shape[1]}x{img.shape[0]} pixels)")
    if b.shape != a.shape:  # (once, before A's pixels are counted; named here: metrics.compare's check names neither)
        raise UserError(f"{a_path} is {a.shape[1]}x{a.shape[0]} pixels and {b_path} {b.shape[1]}x{b.shape[0]}: "
                        f"compare images of one size")
    for p, img in ((a_path, a), (b_path, b)):
        pixels = img.shape[0] * img.shape[1]
        bad = int(np.count_nonzero(~np.isfinite(img).all(axis=2)))
        if bad:
            raise UserError(f"{p}: {images.of_its_pixels(bad, pixels, 'is', 'are')} NaN or infinite")
        neg = int(np.count_nonzero((img < 0).any(axis=2)))
        if neg:
            warnings.warn(f"{p}: {images.of_its_pixels(neg, pixels, 'has', 'have')} negative values (down to "
                          f"{float(img.min()):.4g}), which radiance has not: the ratios and the relative MSE take them "
                          f"as they are, FLIP as black")
    return a, b, hdr_a


def table(m: dict, a_name: str, b_name: str, hdr: bool = True) -> str:
    """The metrics as aligned rows; with m["worst"] = (n, share), a row for the worst n pixels'
    share of the relative MSE; for display images (not hdr) a line saying what their values are."""
    r = m["ratio"]
    rows = [("metric", "value"),
            ("mean ratio R (A/B)", f"{r[0]:.4f}"),
            ("mean ratio G (A/B)", f"{r[1]:.4f}"),
            ("mean ratio B (A/B)", f"{r[2]:.4f}"),
            ("relative MSE", f"{m['rel_mse']:.5f}"),
            ("mean FLIP", f"{m['flip']:.4f}")]
    if m.get("worst") is not None:
        n, share = m["worst"]
        whose = "pixel's" if n == 1 else "pixels'"
        rows.insert(5, (f"worst {n} {whose} share of it", f"{100 * share:.1f}%"))
    w = max(len(k) for k, _ in rows)
    lines = [f"A = {a_name}", f"B = {b_name} (reference)"]
    if not hdr:  # (the ratios and relative MSE of code values are no radiance's)
        lines.append("display images: the metrics are of their sRGB-encoded values in [0, 1], not of radiance")
    lines += [f"{k:<{w}}  {v}" for k, v in rows]
    return "\n".join(lines)


def add_arguments(p) -> None:
    p.description = __doc__.split("\n\n")[0]
    p.add_argument("a", metavar="A", help="test image: linear radiance (.npy, .exr, .hdr, .pfm) or PNG")
    p.add_argument("b", metavar="B", help="reference image, the same kind and size")
    p.add_argument("--out", metavar="F.png", help="write the FLIP error map as a PNG (matplotlib's magma colour map over FLIP 0..1: black 0, pale yellow 1)")
    p.add_argument("--json", metavar="F.json", help="write the metrics as JSON")
    p.add_argument("--worst", type=int, metavar="N",
                   help="also the share of the relative MSE that its worst N pixels carry (N at most the image's pixels)")


def run(a) -> int:
    if a.out is not None:
        outputs.check_file(a.out, "--out", (".png",))
    if a.json is not None:
        outputs.check_file(a.json, "--json")
    outputs.check_distinct(((a.out, "--out"), (a.json, "--json")), inputs=((a.a, "image A"), (a.b, "image B")))
    if a.worst is not None and a.worst < 1:
        raise UserError(f"--worst {a.worst}: give a number of pixels, 1 or more")
    img_a, img_b, hdr = load_pair(a.a, a.b)
    pixels = img_b.shape[0] * img_b.shape[1]
    if a.worst is not None and a.worst > pixels:  # (its share was all of it: 100%, which says nothing)
        raise UserError(f"--worst {a.worst}: the images have {pixels} pixels "
                        f"({img_b.shape[1]} x {img_b.shape[0]}): give at most that many")
    if not np.any(img_b) and np.any(img_a):
        warnings.warn(f"{a.b}: the reference is black everywhere, so the mean ratios (inf) and the relative MSE "
                      f"have nothing to be relative to; FLIP still compares the two")
    else:
        dark = [c for i, c in enumerate("RGB") if not np.any(img_b[..., i]) and np.any(img_a[..., i])]
        if dark:
            warnings.warn(f"{a.b}: the reference's {'/'.join(dark)} channel{'s are' if len(dark) > 1 else ' is'} "
                          f"black everywhere, so that mean ratio is inf")
    m = compare(img_a, img_b, hdr)
    if a.worst is not None:
        m["worst"] = (a.worst, worst_share(img_a, img_b, a.worst))
    print(table(m, a.a, a.b, hdr))
    with outputs.Outputs() as outs:
        if a.out:
            with outs.writing(a.out, "--out") as tmp:
                images.write_png(tmp, error_image(m["flip_map"]))
        if a.json:
            # a ratio over a black reference channel is inf, which JSON has no number for: null
            # (json.dumps wrote Infinity, which JSON.parse refuses and jq reads as 1.8e308)
            data = {"a": a.a, "b": a.b, "hdr": hdr, "rel_mse": m["rel_mse"],
                    "ratio": [float(x) if np.isfinite(x) else None for x in m["ratio"]], "flip": m["flip"]}
            if a.worst is not None:
                data["worst"] = {"pixels": a.worst, "rel_mse_share": m["worst"][1]}
            with outs.writing(a.json, "--json") as tmp:
                tmp.write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")
    outputs.say_written((a.out, a.json))
    return 0
