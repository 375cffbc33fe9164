"""What a light probe dropped on the viewer's window costs it (the numbers in docs/viewer.md);
needs a display (`xvfb-run -a python3 bench/sky_load.py`):

    python3 bench/sky_load.py [--size 1000] [--width 480 --height 270]

A random `size` x `size` angular map with a small bright sun, saved as .npy, dropped on a
Viewer of the test scene (tests/conftest.PLANE_AND_BOX) as the window's drop callback drops it,
with the command line's defaults (vsync, --refine 64: the still view's samples drawn first) and
with every frame rendered (--refine 0, no vsync): the seconds from the drop to the sky shown,
the frames drawn meanwhile and the longest of them (the last: the new Frame made and first
rendered on the window's thread), then the same map read in place (Viewer.use_sky, as a drop
read it before: no frame drawn until it is shown).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from app.scene import load_scene  # noqa: E402
from app.settings import Settings  # noqa: E402
from app.viewer import Viewer  # noqa: E402
from conftest import PLANE_AND_BOX  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--size", type=int, default=1000, metavar="PX", help="the light probe's side (default: %(default)s)")
    ap.add_argument("--width", type=int, default=480, metavar="PX", help="the window's width (default: %(default)s)")
    ap.add_argument("--height", type=int, default=270, metavar="PX", help="the window's height (default: %(default)s)")
    a = ap.parse_args()
    d = Path(tempfile.mkdtemp(prefix="sky-load-"))
    scene = d / "scene.toml"
    scene.write_text('name = "sky_load"\n[camera]\nposition = [0.0, 1.2, 3.0]\ntarget = [0.0, 0.4, 0.0]\n' + PLANE_AND_BOX)
    probe = (np.random.default_rng(1).random((a.size, a.size, 3)) + 0.05).astype(np.float32)
    c = a.size // 2
    probe[c - 20:c - 10, c:c + 10] = 500.0  # a sun
    path = d / "probe.npy"
    np.save(path, probe)
    settings = Settings(width=a.width, height=a.height, vpls=32, rsm_size=32, shadow_size=256)
    for label, vsync, refine in (("vsync, --refine 64", True, 64), ("no vsync, --refine 0", False, 0)):
        v = Viewer(load_scene(scene), settings, save_dir=d, vsync=vsync, refine=refine)
        try:
            for _ in range(refine + 3):  # (a still view refined: what the window draws while nothing moves)
                v.step(dt=0.0)
            t0, times = time.perf_counter(), []
            v.on_drop(v.window, [str(path)])
            while v.sky_load is not None:
                t = time.perf_counter()
                v.step(dt=0.0)
                times.append(time.perf_counter() - t)
            took = time.perf_counter() - t0
            print(f"{label}: dropped, shown after {took:.2f} s, {len(times)} frames drawn meanwhile "
                  f"({len(times) / took:.1f} a second), the longest {max(times):.2f} s")
            t0 = time.perf_counter()
            v.use_sky(path)
            print(f"{label}: read in place (use_sky) in {time.perf_counter() - t0:.2f} s, no frame drawn")
        finally:
            v.close()


if __name__ == "__main__":
    main()
