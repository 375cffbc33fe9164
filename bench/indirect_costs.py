"""Gather time per VPL count (pixel shading) and shadow-map + RSM + VPL generation per frame, pool vs
no pool, for a camera that moves while the lights stand still.

    python3 bench/indirect_costs.py building --width 640 --height 360
"""

import argparse
import statistics

import numpy as np

from app.context import create_context
from app.frame import Frame
from app.scene import Camera, load_scene
from app.settings import Settings


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scene", nargs="?", default="building", help="built-in scene or scene file (default %(default)s)")
    ap.add_argument("--width", type=int, default=640, metavar="PX", help="frame width (default %(default)s)")
    ap.add_argument("--height", type=int, default=360, metavar="PX", help="frame height (default %(default)s)")
    ap.add_argument("--frames", type=int, default=5, metavar="N", help="timed frames of each case (default %(default)s)")
    a = ap.parse_args()
    ctx = create_context()
    scene = load_scene(a.scene)
    base = Settings(width=a.width, height=a.height, shading="pixel", ao=False)
    print("| VPLs | gather ms (pixel) |")
    print("| --- | --- |")
    for n in (64, 256, 512, 1024):
        f = Frame(ctx, scene, base.with_(vpls=n))
        f.timing = True
        ts = []
        for _ in range(3):
            f.render()
            ts.append(f.timings["gather"])
        print(f"| {n} | {statistics.median(ts) * 1e3:.1f} |")
        f.release()
    cam = scene.camera
    print("\n| RSM cache | shadow + RSM + VPL ms per frame (median) | RSM lights per frame | RSM tiles per frame |")
    print("| --- | --- | --- | --- |")
    for cache in (False, True):
        f = Frame(ctx, scene, base.with_(vpls=256, rsm_cache=cache))
        f.timing = True
        f.render()
        ts, lights, counts = [], [], []
        for i in range(a.frames):
            pos = cam.position + np.array([0.3 * (i + 1), 0.0, 0.0])
            f.render(camera=Camera(pos, cam.target, cam.up, cam.fov_y))
            ts.append(f.timings["rsm"] + f.timings["vpl"] + f.timings["shadow"])
            lights.append(f.counters["rsm_lights_rendered"])
            counts.append(f.counters["rsm_rendered"])
        print(f"| {'on' if cache else 'off'} | {statistics.median(ts) * 1e3:.2f} | {statistics.mean(lights):.0f} "
              f"| {statistics.mean(counts):.0f} |")
        f.release()


if __name__ == "__main__":
    from app.outputs import run_main

    raise SystemExit(run_main(main))
