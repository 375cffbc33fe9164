"""The McGuire Cornell box with its ceiling light (the `light` quad) cut into smaller pieces of the
same outline and radiance, as a modeller's subdivided plane light or a tessellated panel is
(docs/scenes.md, "A light cut into pieces"):

    python3 docs/make_split_light.py OUT.obj --grid N       # N x N quads
    python3 docs/make_split_light.py OUT.obj --poked N      # N x N quads, each 4 triangles about its centre
    python3 docs/make_split_light.py OUT.obj --delaunay N   # a Delaunay triangulation of N random points
    ... --shuffle SEED                                      # the faces listed shuffled, corners turned

The box's .mtl is copied beside OUT.obj.
"""

from __future__ import annotations

import random
import shutil
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from app.outputs import run_script  # noqa: E402
BOX = ROOT / "tests" / "data" / "cornell-original" / "CornellBox-Original.obj"
# the light's outline: x0..x1 by z0..z1 at height y, its corners listed (x0, z1), (x0, z0),
# (x1, z0), (x1, z1) in the file (that winding faces down)
X0, X1, Z0, Z1, Y = -0.24, 0.23, -0.22, 0.16, 1.98


def lerp(a: float, b: float, f: float) -> float:
    return (1 - f) * a + f * b  # exact at f = 0 and 1: the outline's corners stay the file's


def grid(n: int):
    """(n + 1)^2 vertices (x, z) and n^2 quads wound as the file's."""
    pts = [(lerp(X0, X1, i / n), lerp(Z0, Z1, j / n)) for i in range(n + 1) for j in range(n + 1)]

    def v(i, j):
        return i * (n + 1) + j

    return pts, [(v(i, j + 1), v(i, j), v(i + 1, j), v(i + 1, j + 1)) for i in range(n) for j in range(n)]


def poked(n: int):
    """The n x n grid's quads each as 4 triangles about a vertex at its centre."""
    pts, quads = grid(n)
    faces = []
    for q in quads:
        c = len(pts)
        pts.append(tuple(np.mean([pts[k] for k in q], axis=0).tolist()))
        faces += [(c, q[k], q[(k + 1) % 4]) for k in range(4)]
    return pts, faces


def delaunay(n: int):
    """A Delaunay triangulation of n random points in the light and its 4 corners."""
    from scipy.spatial import Delaunay

    rng = np.random.default_rng(1)
    pts = np.concatenate([np.stack([rng.uniform(X0, X1, n), rng.uniform(Z0, Z1, n)], 1),
                          [(X0, Z1), (X0, Z0), (X1, Z0), (X1, Z1)]])
    faces = []
    for a, b, c in Delaunay(pts).simplices.tolist():
        (ax, az), (bx, bz), (cx, cz) = pts[a], pts[b], pts[c]
        # facing down: (b - a) x (c - a) has y = (bz - az)(cx - ax) - (bx - ax)(cz - az) < 0
        faces.append((a, b, c) if (bz - az) * (cx - ax) - (bx - ax) * (cz - az) < 0 else (a, c, b))
    return [tuple(p) for p in pts.tolist()], faces


def main() -> int:
    import argparse

    ap = argparse.ArgumentParser(description="Write the McGuire box with its light cut into pieces.")
    ap.add_argument("out", type=Path, help="the .obj to write (the box's .mtl goes beside it)")
    how = ap.add_mutually_exclusive_group(required=True)
    how.add_argument("--grid", type=int, metavar="N", help="N x N quads")
    how.add_argument("--poked", type=int, metavar="N", help="N x N quads, each 4 triangles about its centre")
    how.add_argument("--delaunay", type=int, metavar="N", help="a Delaunay triangulation of N random points")
    ap.add_argument("--shuffle", type=int, metavar="SEED", help="list the faces as triangles, shuffled, corners turned")
    return run_script(run, ap.parse_args(), files=("out",), positional={"out": None})


def run(a, outs) -> None:
    pts, faces = grid(a.grid) if a.grid else poked(a.poked) if a.poked else delaunay(a.delaunay)
    if a.shuffle is not None:
        rng = random.Random(a.shuffle)
        faces = [t for f in faces for t in ([f] if len(f) == 3 else [f[:3], (f[0], f[2], f[3])])]
        rng.shuffle(faces)
        faces = [f[k:] + f[:k] for f, k in ((f, rng.randrange(3)) for f in faces)]
    lines = BOX.read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("## Object light"))
    end = next(i for i, line in enumerate(lines) if i > start and line.startswith("f "))
    body = ["## Object light"] + [f"v {float(x)!r} {Y!r} {float(z)!r}" for x, z in pts]
    body += ["", "g light", "usemtl light"] + ["f " + " ".join(str(v - len(pts)) for v in f) for f in faces]
    outs.write_text(a.out, "\n".join(lines[:start] + body + lines[end + 1:]) + "\n")
    mtl = a.out.resolve().parent / BOX.with_suffix(".mtl").name
    if mtl != BOX.with_suffix(".mtl"):
        outs.write(mtl, lambda tmp: shutil.copy(BOX.with_suffix(".mtl"), tmp))
    print(f"{a.out}: the light as {len(faces)} faces")


if __name__ == "__main__":
    sys.exit(main())
