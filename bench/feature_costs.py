"""What this repository's viewer and sky features cost, headless (the numbers in docs/viewer.md,
docs/scenes.md and docs/architecture.md):

    python3 bench/feature_costs.py reload [SCENE ...] [--repeat 3]    # load_scene + Frame, shaders kept
    python3 bench/feature_costs.py probe [SCENE] [--width 1280 --height 720] [--repeat 20]
    python3 bench/feature_costs.py hdri [--rows 1024 2048] [--k 32] [--repeat 2]  # extract_sun, dome_lights
    python3 bench/feature_costs.py soft-sun [SCENE] [--size 0.53] [--frames 12] [--pairs 2]
    python3 bench/feature_costs.py dome                                 # accuracy, not time

reload: what the viewer's reload does (the scene's files read, a new Frame on the same shader
library), medians in s. probe: the pixel probe's one-texel reads of the frame's buffers after a
frame (app/probe.py; the viewer reads the same nine), median and max in ms. hdri: a random map
with a small bright sun, 2:1, `rows` high: the sun taken out and the K dome lights made (each
of `--k`), each repeat in s (the first call is the slower). soft-sun: the scene as it is and with a sun of
`size` degrees, alternated `pairs` times through app.bench.run_one (fenced), median frame and
direct-pass ms. dome: an HDRI with a 3-degree sun (35 degrees up) and a Preetham sky, K = 16,
32, 64 dome lights along their cells' irradiance (app/lights.py) and, as before, along the
lattice centres: the irradiance of planes of 16 tilts against the map's exact sum (median and
max relative error) and how far the brightest light is from the sun (degrees).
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
            made = []
            for k in a.k:
                t2 = time.perf_counter()
                dome_lights(Sky(None, rest, 1.0, k, True), k)
                made.append(f"{k} dome lights {time.perf_counter() - t2:.2f} s")
            print(f"hdri {2 * h}x{h} #{rep}: sun taken out {t1 - t0:.2f} s, {', '.join(made)}")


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


def dome_accuracy(a) -> None:
    import math

    from app.lights import dome_directions, dome_lights
    from app.scene import Sky, envmap_directions
    from app.sky_model import preetham_envmap

    h = 256
    pix, dw = envmap_directions(h, 2 * h)
    e, az = math.radians(35.0), math.radians(70.0)
    sun = np.array([math.cos(e) * math.cos(az), math.sin(e), math.cos(e) * math.sin(az)])
    with_sun = np.full((h, 2 * h, 3), 0.1, np.float32)
    with_sun[pix @ sun > math.cos(math.radians(1.5))] = 2000.0
    p_sun = np.array([0.5, 0.6, 0.62]) / np.linalg.norm([0.5, 0.6, 0.62])
    maps = {"3-degree sun": (with_sun, sun), "Preetham": (preetham_envmap(p_sun, 3.0, h), None)}
    normals = [np.array([math.sin(t) * math.cos(b), math.cos(t), math.sin(t) * math.sin(b)])
               for t in np.radians([0, 30, 60, 85]) for b in np.radians([0, 90, 180, 270])]
    above = pix[..., 1] > 0
    for name, (env, sun_dir) in maps.items():
        exact = [float((env[..., 0] * dw * np.maximum(pix @ n, 0) * above).sum()) for n in normals]
        for k in (16, 32, 64):
            new = [(L.direction, L.irradiance[0]) for L in dome_lights(Sky(None, env, 1.0, k, True), k)]
            cells = dome_directions(k, True)  # before: each pixel's energy along its nearest lattice point
            own = np.argmax(pix[above] @ cells.T, axis=1)
            e_old = np.bincount(own, weights=(env[..., 0] * dw)[above], minlength=k)
            old = [(cells[i], e_old[i]) for i in range(k)]
            line = f"dome {name} K={k}:"
            for label, lights in (("irradiance directions", new), ("lattice centres", old)):
                err = [abs(sum(E * max(float(d @ n), 0.0) for d, E in lights) / x - 1) for n, x in zip(normals, exact)]
                line += f"  {label}: median {np.median(err):.4f}, max {max(err):.4f}"
                if sun_dir is not None:
                    d = max(lights, key=lambda t: t[1])[0]
                    line += f", sun {math.degrees(math.acos(min(1.0, float(d @ sun_dir)))):.2f} deg off"
            print(line)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("what", choices=("reload", "probe", "hdri", "soft-sun", "dome"), help="what to measure (above)")
    ap.add_argument("scenes", nargs="*", metavar="SCENE", help="built-in scenes or scene files (default: each measure's own)")
    ap.add_argument("--repeat", type=int, default=None, metavar="N", help="repeats (default: reload 3, probe 20, hdri 2, else 1)")
    ap.add_argument("--width", type=int, default=1280, metavar="PX", help="(probe, soft-sun) frame width (default %(default)s)")
    ap.add_argument("--height", type=int, default=720, metavar="PX", help="(probe, soft-sun) frame height (default %(default)s)")
    ap.add_argument("--rows", type=int, nargs="+", default=[1024, 2048], metavar="N", help="(hdri) map heights, each in turn (default 1024 2048)")
    ap.add_argument("--k", type=int, nargs="+", default=[32], metavar="K", help="(hdri) dome lights, each in turn (default 32)")
    ap.add_argument("--size", type=float, default=0.53, metavar="DEG", help="(soft-sun) the sun's angular diameter (default %(default)s)")
    ap.add_argument("--frames", type=int, default=12, metavar="N", help="(soft-sun) frames per run (default %(default)s)")
    ap.add_argument("--pairs", type=int, default=2, metavar="N", help="(soft-sun) alternations of the two runs (default %(default)s)")
    a = ap.parse_args()
    a.repeat = a.repeat or {"reload": 3, "probe": 20, "hdri": 2}.get(a.what, 1)
    {"reload": reload_cost, "probe": probe_cost, "hdri": hdri_cost, "soft-sun": soft_sun_cost, "dome": dome_accuracy}[a.what](a)
    return 0


if __name__ == "__main__":
    from app.outputs import run_main

    sys.exit(run_main(main))
