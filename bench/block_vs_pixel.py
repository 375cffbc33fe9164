"""Indirect gather time, pixel vs block shading, per tile size; edge-pixel fraction and RMSE.

    python3 bench/block_vs_pixel.py building --width 640 --height 360 --vpls 256 [--images docs/block]

Times are fenced with ctx.finish() and a CPU clock (GL timer queries are garbage on llvmpipe);
each is the median of --repeat frames with the lights still (the pool keeps RSMs and VPLs). The
four frames (pixel, block at T = 4, 8, 16) are rendered in turn, one timed frame each per round,
so that a slow stretch of a shared machine falls on all of them alike rather than on one mode.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys

import numpy as np

from app import images
from app.bench import file_stems
from app.outputs import run_script
from app.context import create_context, describe
from app.frame import Frame
from app.scene import load_scene
from app.settings import Settings


def gather_times(frames: list[Frame], repeat: int) -> list[float]:
    """Each frame's median indirect-gather time (s) over `repeat` rounds that render the frames in
    turn (after one untimed frame each)."""
    times: list[list[float]] = [[] for _ in frames]
    for f in frames:
        f.render()
        f.timing = True
    for _ in range(repeat):
        for f, ts in zip(frames, times):
            f.render()
            t = f.timings
            ts.append(t.get("gather", 0.0) + t.get("block_gather", 0.0) + t.get("discontinuity", 0.0))
    return [statistics.median(ts) for ts in times]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scene", nargs="?", default="building", help="built-in scene or scene file (default %(default)s)")
    ap.add_argument("--width", type=int, default=640, metavar="PX", help="frame width (default %(default)s)")
    ap.add_argument("--height", type=int, default=360, metavar="PX", help="frame height (default %(default)s)")
    ap.add_argument("--vpls", type=int, default=256, metavar="N", help="virtual point lights (default %(default)s)")
    ap.add_argument("--repeat", type=int, default=3, metavar="N", help="timed rounds, one frame of each mode per round (default %(default)s)")
    ap.add_argument("--eps", type=float, default=Settings().vpl_eps, metavar="M", help="vpl_eps, the VPL distance clamp in metres (default %(default)s)")
    ap.add_argument("--refine", type=float, default=Settings().block_refine, metavar="X", help="block_refine (0: off; default %(default)s)")
    ap.add_argument("--images", metavar="DIR", help="directory for block / pixel / difference images")
    ap.add_argument("--json", metavar="F.json", help="also write the table as JSON")
    return run_script(run, ap.parse_args(), files=("json",), dirs=("images",))


def run(a, outs) -> None:
    ctx = create_context()
    scene = load_scene(a.scene)
    # block_sky off: the indirect gather alone (with it the block pass also shades the dome lights)
    base = Settings(width=a.width, height=a.height, vpls=a.vpls, ao=False, edge_aa=False, vpl_eps=a.eps,
                    block_refine=a.refine, block_sky=False)
    rows = []
    pf = Frame(ctx, scene, base.with_(shading="pixel"))
    tiles = (4, 8, 16)
    blocks = [Frame(ctx, scene, base.with_(shading="block", tile=tile)) for tile in tiles]
    t_pixel, *t_blocks = gather_times([pf, *blocks], a.repeat)
    ref = pf.read("e_indirect")[..., :3]
    ref_img = pf.image()
    cover = pf.read("gbuf_position")[..., 3] > 0
    for tile, bf, t_block in zip(tiles, blocks, t_blocks):
        img = bf.read("e_indirect")[..., :3]
        rmse = float(np.sqrt(np.mean((img[cover] - ref[cover]) ** 2)) / np.sqrt(np.mean(ref[cover] ** 2)))
        edge = bf.read("edge_weight")[..., 0] > 0
        edge_err = float(np.max(np.abs(img[edge] - ref[edge]) / np.maximum(np.abs(ref[edge]), 1e-6))) if edge.any() else 0.0
        frac = bf.counters["edge_pixels"] / max(int(cover.sum()), 1)
        edge_frac = float(edge[cover].mean())
        rows.append({"tile": tile, "pixel_ms": t_pixel * 1e3, "block_ms": t_block * 1e3, "speedup": t_pixel / t_block,
                     "per_pixel_fraction": frac, "edge_pixel_fraction": edge_frac, "relative_rmse": rmse, "edge_max_rel_err": edge_err})
        if a.images and tile == 8:
            out, stem = outs.directory(a.images, "--images"), file_stems([a.scene])[a.scene]
            images.write_png(out / f"{stem}_block_t8.png", bf.image())
            images.write_png(out / f"{stem}_pixel.png", ref_img)
            diff = np.abs(img - ref).mean(axis=2) / max(float(ref[cover].mean()), 1e-9)
            images.write_png(out / f"{stem}_indirect_difference_x10.png", images.normalized(np.clip(diff * 10, 0, 1), 0, 1))
            images.write_png(out / f"{stem}_indirect_block_t8.png", images.display(img))
            images.write_png(out / f"{stem}_indirect_pixel.png", images.display(ref))
        bf.release()
    pf.release()
    info = describe(ctx)
    print(f"{a.scene} {a.width}x{a.height}, {a.vpls} VPLs, {info['renderer']}")
    print("| tile | pixel gather ms | block gather ms | speed-up | per-pixel fraction | edge-pixel fraction | relative RMSE | edge max rel. err |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        print(f"| {r['tile']} | {r['pixel_ms']:.1f} | {r['block_ms']:.1f} | {r['speedup']:.1f}x | "
              f"{r['per_pixel_fraction']:.3f} | {r['edge_pixel_fraction']:.3f} | {r['relative_rmse']:.4f} | {r['edge_max_rel_err']:.1e} |")
    if a.json:
        outs.write_text(a.json, json.dumps({"gl": info, "rows": rows}, indent=1), "--json")


if __name__ == "__main__":
    sys.exit(main())
