"""The numbers docs/scenes.md ("The light cut into pieces") and docs/architecture.md (area
lights) give for choices the area-light sampling made or did not make, measured on the lights
docs/make_split_light.py writes:

    python3 docs/split_light_numbers.py overhang
    python3 docs/split_light_numbers.py strips --reference ref.exr
    python3 docs/split_light_numbers.py midpoint --reference ref.exr
    python3 docs/split_light_numbers.py orders --reference ref.exr
    python3 docs/split_light_numbers.py textured
    python3 docs/split_light_numbers.py timing

overhang: how far the rest's samples' patches (squares of their strata's areas in the
emitter's plane) reach past the light's outline, on the Delaunay light (--delaunay 200).

strips: the poked 16 x 16 light (--poked 16), whose triangles pair into a diamond lattice, with
that lattice merged into greedy rectangles (merged_panels(strips=True)) instead of left as its
panels: the strips' sizes in diamonds, and the direct light's relMSE, FLIP and mean ratio
against the reference so merged and as it is, at K = 16 and 64 (320x240, as the doc's table).
midpoint: the Delaunay light (--delaunay 200) with each of the rest's samples at its stratum's
CDF midpoint carrying L(x) A_t / (K p_t) at its point (app/lights.py at 4d64b90^, the commit
before the power-weighted centres and the strata's power) against as it is now, at K = 16 and 64,
in today's renderer.

orders: the poked 16 x 16 light in make_split_light.py's order and shuffled with seeds 1-5
(--poked 16 [--shuffle SEED]), sampled as
at 1fbe566 (app/lights.py there: before the merged panels and the Hilbert curve, the file's
order deciding the strata) and as now, at K = 64: how much the file's order moved the old one.

textured: a 1 x 1 m emitter, its texture half white, half sRGB 137, at K = 64: the samples' total
intensity against the texture's integral (L dA), now and with each sample carrying L(x) A_t /
(K p_t) at its point, as at 1fbe566 (the file's order) and at 4d64b90^ (the Hilbert curve's).

timing: area_light_samples on a 128 x 128 emissive grid (32 768 triangles) at K = 64, of one
radiance (one panel) and with neighbouring quads of 7 radiances in turn (no two neighbours
alike: no panels, all of it the rest), now and at --before REV (default 1fbe566), alternated,
--runs times each (seconds, process time).

midpoint, orders, textured and timing run old app/lights.py from the repository's history (git
show, from any working directory): without it (a tarball, a shallow clone) they exit saying so.

The reference is the plain file's, 256 spp, direct light:

    radiance reference tests/data/cornell-original/CornellBox-Original.obj --width 320 --height 240 --spp 256 --direct-only --out ref.exr
"""

from __future__ import annotations

import argparse
import functools
import math
import subprocess
import sys
import tempfile
import types
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from app import images, lights  # noqa: E402
from app.scene import load_scene  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from make_split_light import X0, X1, Z0, Z1  # noqa: E402


def split_light(tmp: Path, how: str, n: int) -> Path:
    """The McGuire box with its light cut as `make_split_light.py OUT --how n`."""
    out = tmp / f"{how}{n}.obj"
    subprocess.run([sys.executable, str(HERE / "make_split_light.py"), str(out), f"--{how}", str(n)], check=True,
                   stdout=subprocess.DEVNULL)
    return out


def overhang(tmp: Path) -> None:
    meshes = load_scene(str(split_light(tmp, "delaunay", 200))).meshes
    for k in (16, 64):
        worst = 0.0
        for s in lights.area_light_samples(meshes, k):
            u, v = s.patch
            for q in (s.position + a * u + b * v for a in (-1, 1) for b in (-1, 1)):
                worst = max(worst, math.hypot(max(X0 - q[0], q[0] - X1, 0.0), max(Z0 - q[2], q[2] - Z1, 0.0)))
        print(f"Delaunay light (--delaunay 200), K = {k}: the rest's square patches reach up to "
              f"{100 * worst:.1f} cm past the light's outline")


def strips(tmp: Path, reference: Path) -> None:
    obj = split_light(tmp, "poked", 16)
    ref = images.read_image(str(reference))
    merged = functools.partial(lights.merged_panels, strips=True)
    # a diamond's side: half a quad's diagonal
    side = math.hypot((X1 - X0) / 16, (Z1 - Z0) / 16) / 2
    panels = merged(*lights.emitter_triangles(load_scene(str(obj)).meshes))
    diamonds = sum(len(tri) for tri, *_ in panels) // 2
    dims = [sorted((round(np.linalg.norm(U) / side), round(np.linalg.norm(V) / side))) for _, _, U, V in panels]
    print(f"poked 16 x 16 light: its {diamonds} diamonds merged into {len(panels)} rectangles (more than "
          f"sqrt({diamonds}) = {math.sqrt(diamonds):g}: left as its panels now), {min(d[0] for d in dims)} to "
          f"{max(d[0] for d in dims)} diamonds wide and {min(d[1] for d in dims)} to {max(d[1] for d in dims)} long "
          f"({sum(d[1] >= 20 for d in dims)} of them 20 or more)")
    def merged_into_strips(meshes, k):
        original = lights.merged_panels
        lights.merged_panels = merged
        try:
            return lights.area_light_samples(meshes, k)
        finally:
            lights.merged_panels = original

    for name, fn in (("as its panels (now)", None), ("merged into strips", merged_into_strips)):
        for k in (16, 64):
            print(f"{name}, K = {k}: {direct_light(tmp, obj, k, ref, fn)}")


def lights_at(rev: str):
    """app/lights.py as it was at commit rev (git show), a module of the app package; without git
    or without rev in the checkout's history (a tarball, a shallow clone) the script exits saying
    so (midpoint, orders, textured and timing need it)."""
    where = f"app/lights.py at {rev}"
    try:
        got = subprocess.run(["git", "-C", str(HERE.parent), "show", f"{rev}:app/lights.py"], capture_output=True,
                             text=True)
    except FileNotFoundError:
        sys.exit(f"split_light_numbers.py: {where} is read with git, which is not on PATH")
    if got.returncode != 0:
        sys.exit(f"split_light_numbers.py: {where} could not be read ({got.stderr.strip() or 'git show failed'}): "
                 f"this measurement needs the repository's history (a full clone; a shallow one: git fetch --unshallow)")
    src = got.stdout
    mod = types.ModuleType(f"app.lights_at_{rev}")
    mod.__package__ = "app"
    exec(compile(src, f"{rev}:app/lights.py", "exec"), mod.__dict__)
    return mod


def direct_light(tmp: Path, obj: Path, k: int, ref: np.ndarray, sampler=None) -> str:
    """The direct light of obj at 320x240 with K = k (area_light_samples replaced by sampler,
    where given) against the reference: relMSE, FLIP and the mean ratio."""
    from app import frame
    from app.capture import capture
    from app.metrics import compare
    from app.settings import Settings

    original = frame.area_light_samples
    frame.area_light_samples = sampler or original
    try:
        hdr = tmp / f"direct_{k}.npy"
        capture(str(obj), Settings(width=320, height=240, indirect=False, ao=False, area_lights=k), None, str(hdr),
                log=lambda *a, **kw: None)
    finally:
        frame.area_light_samples = original
    m = compare(images.read_image(str(hdr)), ref, True)
    return f"relMSE {m['rel_mse']:.4g}, FLIP {m['flip']:.4f}, mean ratio {'/'.join(f'{r:.4f}' for r in m['ratio'])}"


def midpoint(tmp: Path, reference: Path) -> None:
    obj, ref = split_light(tmp, "delaunay", 200), images.read_image(str(reference))
    old = lights_at("4d64b90^").area_light_samples
    for name, fn in (("at the CDF's midpoint (4d64b90^)", old), ("at the power-weighted centre (now)", None)):
        for k in (16, 64):
            print(f"Delaunay light (--delaunay 200), {name}, K = {k}: {direct_light(tmp, obj, k, ref, fn)}")


def orders(tmp: Path, reference: Path) -> None:
    ref = images.read_image(str(reference))
    old = lights_at("1fbe566").area_light_samples
    for seed in (None, 1, 2, 3, 4, 5):
        out = tmp / f"poked16_s{seed}.obj"
        shuffle = [] if seed is None else ["--shuffle", str(seed)]
        subprocess.run([sys.executable, str(HERE / "make_split_light.py"), str(out), "--poked", "16", *shuffle],
                       check=True, stdout=subprocess.DEVNULL)
        for name, fn in (("1fbe566", old), ("now", None)):
            print(f"poked 16 x 16 light, {' '.join(shuffle) or 'in the file order'}, K = 64, {name}: "
                  f"{direct_light(tmp, out, 64, ref, fn)}")


def textured(tmp: Path) -> None:
    from PIL import Image

    from app.scene import srgb_to_linear

    le, dim = 5.0, 137
    tex = np.full((64, 64, 3), 255, np.uint8)
    tex[:, 32:] = dim
    Image.fromarray(tex).save(tmp / "lamp.png")
    (tmp / "e.mtl").write_text(f"newmtl lamp\nKd 0 0 0\nKe {le} {le} {le}\nmap_Ke lamp.png\n")
    (tmp / "lamp.obj").write_text("mtllib e.mtl\nv -0.5 2 0.5\nv 0.5 2 0.5\nv 0.5 2 -0.5\nv -0.5 2 -0.5\n"
                                  "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 -1 0\nusemtl lamp\n"
                                  "f 1/1/1 3/3/1 2/2/1\nf 1/1/1 4/4/1 3/3/1\n")
    meshes = load_scene(str(tmp / "lamp.obj")).meshes
    # the 1 x 1 m square's integral of L dA: the texture's mean, decoded
    want = le * float(np.mean(srgb_to_linear(tex[..., 0] / 255.0)))
    for name, fn in (("now", lights.area_light_samples),
                     ("as at 1fbe566 (L(x) A_t / (K p_t), the file's order)", lights_at("1fbe566").area_light_samples),
                     ("as at 4d64b90^ (L(x) A_t / (K p_t), along the Hilbert curve)",
                      lights_at("4d64b90^").area_light_samples)):
        total = sum(float(s.intensity[0]) for s in fn(meshes, 64))
        print(f"textured emitter (half white, half sRGB {dim}), K = 64, {name}: the samples' total "
              f"{total / want:.4f} of the texture's integral")


def grid_meshes(n: int, radiances: int) -> list:
    """An n x n grid of quads over 1 x 1 m at y = 2 facing down, quad i of radiances meshes'
    (i mod radiances: along a row and across them no two neighbours alike when radiances is 7)."""
    from app.scene import Mesh

    g = np.linspace(-0.5, 0.5, n + 1)
    out = []
    for r in range(radiances):
        tris = []
        for q in range(r, n * n, radiances):
            i, j = divmod(q, n)
            a, b, c, d = ((g[i + di], 2.0, g[j + dj]) for di, dj in ((0, 0), (1, 0), (1, 1), (0, 1)))
            tris += [(a, c, b), (a, d, c)]
        pos = np.array(tris, np.float32).reshape(-1, 3)
        ind = np.arange(len(pos), dtype=np.uint32).reshape(-1, 3)
        out.append(Mesh(f"light{r}", pos, np.tile(np.float32([0, -1, 0]), (len(pos), 1)), ind,
                        np.zeros(3, np.float32), emission=np.full(3, 5.0 - 0.5 * r, np.float32)))
    return out


def timing(before: str, runs: int) -> None:
    import time

    old = lights_at(before).area_light_samples
    for radiances in (1, 7):
        meshes = grid_meshes(128, radiances)
        tris = sum(len(m.indices) for m in meshes)
        times = {"now": [], before: []}
        for _ in range(runs):
            for name, fn in (("now", lights.area_light_samples), (before, old)):
                t0 = time.process_time()
                fn(meshes, 64)
                times[name].append(time.process_time() - t0)
        for name, t in times.items():
            print(f"128 x 128 grid ({tris} triangles), {radiances} radiance{'s' * (radiances > 1)}, K = 64, {name}: "
                  f"{min(t):.2f}-{max(t):.2f} s of process time ({runs} runs, alternated)")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("what", choices=("overhang", "strips", "midpoint", "orders", "textured", "timing"), help="which numbers to print (above)")
    ap.add_argument("--reference", type=Path, metavar="F.exr", help="(strips, midpoint, orders) the plain file's 256-spp direct-light "
                    "reference")
    ap.add_argument("--before", default="1fbe566", metavar="COMMIT", help="(timing) the commit to time against (default 1fbe566)")
    ap.add_argument("--runs", type=int, default=3, metavar="N", help="(timing) runs of each (default 3)")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        if a.what == "overhang":
            overhang(Path(tmp))
        elif a.what == "textured":
            textured(Path(tmp))
        elif a.what == "timing":
            timing(a.before, a.runs)
        else:
            if a.reference is None:
                ap.error(f"{a.what} needs --reference ref.exr")
            {"strips": strips, "midpoint": midpoint, "orders": orders}[a.what](Path(tmp), a.reference)
    return 0


if __name__ == "__main__":
    from app.outputs import run_main

    sys.exit(run_main(main))
