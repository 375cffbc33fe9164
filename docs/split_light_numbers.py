"""The numbers docs/scenes.md ("The light cut into pieces") gives for two choices the area-light
sampling did not make, measured on the lights docs/make_split_light.py writes:

    python3 docs/split_light_numbers.py overhang
    python3 docs/split_light_numbers.py strips --reference ref.exr

overhang: how far the rest's samples' patches (squares of their strata's areas in the
emitter's plane) reach past the light's outline, on the Delaunay light (--delaunay 200).

strips: the poked 16 x 16 light (--poked 16), whose triangles pair into a diamond lattice, with
that lattice merged into greedy rectangles (merged_panels(strips=True)) instead of left as its
panels: the strips' sizes in diamonds, and the direct light's relMSE, FLIP and mean ratio
against the reference so merged and as it is, at K = 16 and 64 (320x240, as the doc's table).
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
    from app.capture import capture
    from app.metrics import compare
    from app.settings import Settings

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
    for name, fn in (("as its panels (now)", lights.merged_panels), ("merged into strips", merged)):
        for k in (16, 64):
            original = lights.merged_panels
            lights.merged_panels = fn
            try:
                hdr = tmp / f"poked16_{k}.npy"
                capture(str(obj), Settings(width=320, height=240, indirect=False, ao=False, area_lights=k), None,
                        str(hdr), log=lambda *a, **kw: None)
            finally:
                lights.merged_panels = original
            m = compare(images.read_image(str(hdr)), ref, True)
            print(f"{name}, K = {k}: relMSE {m['rel_mse']:.4g}, FLIP {m['flip']:.4f}, "
                  f"mean ratio {'/'.join(f'{r:.4f}' for r in m['ratio'])}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("what", choices=("overhang", "strips"))
    ap.add_argument("--reference", type=Path, help="(strips) the plain file's 256-spp direct-light reference")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        if a.what == "overhang":
            overhang(Path(tmp))
        else:
            if a.reference is None:
                ap.error("strips needs --reference ref.exr")
            strips(Path(tmp), a.reference)
    return 0


if __name__ == "__main__":
    sys.exit(main())
