"""What this repository's viewer and sky features cost, headless (the numbers in docs/viewer.md,
docs/scenes.md and docs/architecture.md):

    python3 bench/feature_costs.py reload [SCENE ...] [--repeat 3]    # load_scene + Frame, shaders kept
    python3 bench/feature_costs.py probe [SCENE] [--width 1280 --height 720] [--repeat 20]
    python3 bench/feature_costs.py hdri [--rows 1024 2048] [--repeat 2]  # extract_sun, dome_lights
    python3 bench/feature_costs.py soft-sun [SCENE] [--size 0.53] [--frames 12] [--pairs 2]

reload: what the viewer's reload does (the scene's files read, a new Frame on the same shader
library), medians in s. probe: the pixel probe's one-texel reads of the frame's buffers after a
frame (app/probe.py; the viewer reads the same nine), median and max in ms. hdri: a random map
with a small bright sun, 2:1, `rows` high: the sun taken out and the 32 dome lights made, each
repeat in s (the first call is the slower). soft-sun: the scene as it is and with a sun of
`size` degrees, alternated `pairs` times through app.bench.run_one (fenced), median frame and
direct-pass ms.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from app.context import create_context  # noqa: E402
from app.frame import Frame  # noqa: E402
from app.scene import load_scene  # noqa: E402
from app.settings import Settings  # noqa: E402


def reload_cost(a) -> None:
    ctx = create_context()
    for name in a.scenes or ["cornell", "building"]:
        first = Frame(ctx, load_scene(name), Settings(width=128, height=96))
        ts = []
        for _ in range(a.repeat):
            t0 = time.perf_counter()
            frame = Frame(ctx, load_scene(name), first.settings, shaders=first.shaders)
            ts.append(time.perf_counter() - t0)
            frame.release()
        print(f"reload {name}: median {np.median(ts):.2f} s over {a.repeat} (min {min(ts):.2f}, max {max(ts):.2f})")
        first.release()
    ctx.release()


def probe_cost(a) -> None:
    from app.probe import FRAME_VALUES, Probe

    ctx = create_context()
    f = Frame(ctx, load_scene(a.scenes[0] if a.scenes else "cornell"), Settings(width=a.width, height=a.height))
    f.render()
    probe, names = Probe(ctx), ["display"] + [n for n, *_ in FRAME_VALUES] + ["gbuf_albedo"]
    ts = []
    for i in range(a.repeat):
        ctx.finish()
        t0 = time.perf_counter()
        for n in names:
            probe.read(f.tex[n], (37 * i) % a.width, (23 * i) % a.height)
        ts.append(time.perf_counter() - t0)
    print(f"probe {len(names)} reads at {a.width}x{a.height}: median {np.median(ts) * 1e3:.2f} ms, "
          f"max {max(ts) * 1e3:.2f} ms over {a.repeat}")
    f.release()
    ctx.release()


def hdri_cost(a) -> None:
    from app.lights import dome_lights, extract_sun
    from app.scene import Sky

    for h in a.rows:
        env = (np.random.default_rng(0).random((h, 2 * h, 3)) * 0.2).astype(np.float32)
        env[h // 5:h // 5 + 6, h:h + 6] = 50000.0
        for rep in range(a.repeat):
            t0 = time.perf_counter()
            sun, rest = extract_sun(env)
            t1 = time.perf_counter()
            dome_lights(Sky(None, rest, 1.0, 32, True), 32)
            t2 = time.perf_counter()
            print(f"hdri {2 * h}x{h} #{rep}: sun taken out {t1 - t0:.2f} s, 32 dome lights {t2 - t1:.2f} s")


def soft_sun_cost(a) -> None:
    from app.bench import run_one
    from app.timing import PassTimer

    ctx = create_context()
    timer = PassTimer(ctx, "cpu_fence")
    hard = load_scene(a.scenes[0] if a.scenes else "building")
    if hard.sun is None:
        raise SystemExit(f"{hard.name}: no [sun]")
    soft = dataclasses.replace(hard, sun=dataclasses.replace(hard.sun, angular_diameter_deg=a.size))
    s = Settings()
    for i in range(a.pairs):
        for label, scene in (("hard", hard), (f"{a.size:g} deg", soft)):
            rec = run_one(ctx, timer, scene, s, a.frames, warmup=2)
            print(f"soft-sun {hard.name} {label} #{i}: frame median {np.median(rec['frame_ms']):.1f} ms, "
                  f"direct {np.median(rec['pass_ms']['direct']):.1f} ms")
    ctx.release()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=("reload", "probe", "hdri", "soft-sun"))
    ap.add_argument("scenes", nargs="*")
    ap.add_argument("--repeat", type=int, default=None)
    ap.add_argument("--width", type=int, default=1280)
    ap.add_argument("--height", type=int, default=720)
    ap.add_argument("--rows", type=int, nargs="+", default=[1024, 2048])
    ap.add_argument("--size", type=float, default=0.53)
    ap.add_argument("--frames", type=int, default=12)
    ap.add_argument("--pairs", type=int, default=2)
    a = ap.parse_args()
    a.repeat = a.repeat or {"reload": 3, "probe": 20, "hdri": 2}.get(a.what, 1)
    {"reload": reload_cost, "probe": probe_cost, "hdri": hdri_cost, "soft-sun": soft_sun_cost}[a.what](a)
    return 0


if __name__ == "__main__":
    sys.exit(main())
