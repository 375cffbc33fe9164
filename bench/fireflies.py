"""Firefly count with and without ambient obscurance (same clamp), and the mean indirect change.

    python3 bench/fireflies.py cave cornell --width 320 --height 180 --vpls 256

A firefly is a pixel whose indirect radiance (albedo/pi * A * E_indirect) exceeds 4x the median of
its 9x9 neighbourhood.
"""

import argparse
import math

import numpy as np
from scipy.ndimage import median_filter

from app.context import create_context
from app.frame import Frame
from app.scene import load_scene
from app.settings import Settings


def indirect_radiance(frame: Frame) -> np.ndarray:
    alb = frame.read("gbuf_albedo")[..., :3]
    ei = frame.read("e_indirect")[..., :3]
    a = frame.read("obscurance_final")[..., :1] if frame.settings.ao else 1.0
    return (alb / math.pi * a * ei).mean(axis=2)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scenes", nargs="+")
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=180)
    ap.add_argument("--vpls", type=int, default=256)
    a = ap.parse_args()
    ctx = create_context()
    print("| scene | fireflies, no AO | fireflies, AO | drop | mean indirect change |")
    print("| --- | --- | --- | --- | --- |")
    for name in a.scenes:
        scene = load_scene(name)
        res = {}
        for ao in (False, True):
            f = Frame(ctx, scene, Settings(width=a.width, height=a.height, vpls=a.vpls, ao=ao, shading="pixel"))
            f.render()
            li = indirect_radiance(f)
            cover = f.read("gbuf_position")[..., 3] > 0
            med = median_filter(li, size=9)
            res[ao] = (int(np.sum(cover & (li > 4 * med) & (li > 0))), float(li[cover].mean()))
            f.release()
        (n0, m0), (n1, m1) = res[False], res[True]
        drop = 1 - n1 / n0 if n0 else float("nan")
        print(f"| {name} | {n0} | {n1} | {drop:.0%} | {m1 / m0 - 1:+.1%} |")


if __name__ == "__main__":
    main()
