"""What a refined (averaged) frame costs beyond its sample: the GPU running mean and the second
tone map of the viewer's still-view refinement (app/accumulate.py), fenced, headless.

    python3 bench/refine_cost.py [SCENE] [--width 1280 --height 720] [--repeat 4]

Prints the medians (ms) of: a plain frame, a sample frame (offset, another VPL set), the
running mean's update, and the tone map of the mean.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from app.accumulate import Accumulator, set_sample, show  # noqa: E402
from app.context import create_context  # noqa: E402
from app.frame import Frame  # noqa: E402
from app.scene import load_scene  # noqa: E402
from app.settings import Settings  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scene", nargs="?", default="cornell", help="built-in scene or scene file (default %(default)s)")
    ap.add_argument("--width", type=int, default=1280, metavar="PX", help="frame width (default %(default)s)")
    ap.add_argument("--height", type=int, default=720, metavar="PX", help="frame height (default %(default)s)")
    ap.add_argument("--repeat", type=int, default=4, metavar="N", help="timed runs of each, the median printed (default %(default)s)")
    a = ap.parse_args()
    ctx = create_context()
    f = Frame(ctx, load_scene(a.scene), Settings(width=a.width, height=a.height))
    f.render()
    acc = Accumulator(f)
    acc.add(f)

    def timed(fn) -> float:
        ts = []
        for _ in range(a.repeat):
            ctx.finish()
            t0 = time.perf_counter()
            fn()
            ctx.finish()
            ts.append(time.perf_counter() - t0)
        return float(np.median(ts)) * 1e3

    i = [1]

    def sample():
        set_sample(f, i[0], turn_dome=False)
        i[0] += 1
        f.render()

    print(f"{a.scene} {a.width}x{a.height}, medians of {a.repeat} (ms):")
    print(f"  plain frame       {timed(f.render):8.1f}")
    print(f"  sample frame      {timed(sample):8.1f}")
    print(f"  running mean      {timed(lambda: acc.add(f)):8.1f}")
    print(f"  tone map of mean  {timed(lambda: show(f, acc.tex, 1.0)):8.1f}")
    acc.release()
    f.release()
    ctx.release()
    return 0


if __name__ == "__main__":
    from app.outputs import run_main

    sys.exit(run_main(main))
