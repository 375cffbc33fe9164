"""What the OBJ check costs (app/scene.py _obj_checked: relative indices, comments, concave
polygons ear-clipped before trimesh parses the file) on a grid of N x N quads, convex, and with
one quad made concave. Median of --repeat runs, seconds.

    python3 bench/obj_check.py [--n 400] [--repeat 5]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np


def grid_obj(n: int, concave: bool) -> bytes:
    """An OBJ of an n x n grid of unit quads in the xz plane; with `concave`, one corner of the
    first quad pulled in past its diagonal (an arrowhead)."""
    g = np.arange(n + 1, dtype=np.float64)
    x, z = np.meshgrid(g, g)
    v = np.stack([x.ravel(), np.zeros(x.size), z.ravel()], axis=1)
    if concave:
        v[n + 1] = (0.3, 0.0, 0.2)  # quad 0's second corner pulled past its 0-2 diagonal: an arrowhead
    k = np.arange(n * n)
    r, c = k // n, k % n
    a = r * (n + 1) + c + 1
    quads = np.stack([a, a + n + 1, a + n + 2, a + 1], axis=1)
    lines = [f"v {p[0]:g} {p[1]:g} {p[2]:g}" for p in v] + [f"f {q[0]} {q[1]} {q[2]} {q[3]}" for q in quads]
    return ("\n".join(lines) + "\n").encode()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=400, metavar="N", help="quads along each side of the grid (default %(default)s)")
    ap.add_argument("--repeat", type=int, default=5, metavar="N", help="runs of each, the median printed (default %(default)s)")
    args = ap.parse_args()
    from app.scene import _obj_checked

    for concave in (False, True):
        data = grid_obj(args.n, concave)
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            _obj_checked(data)
            times.append(time.perf_counter() - t0)
        print(f"{args.n * args.n} quads, {'one concave' if concave else 'all convex'}: "
              f"{statistics.median(times):.3f} s (median of {args.repeat})")


if __name__ == "__main__":
    from app.outputs import run_main

    raise SystemExit(run_main(main))
