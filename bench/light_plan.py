"""What planning the lights' maps costs a frame: app/pool.py's LightPlan alone, on the CPU.

    python3 bench/light_plan.py [--frames 400 --rounds 3 --budget 4] [--scene building]

Synthetic pools, every light changed every frame (spinning spots, a turning sun), the slots a
plan picks marked rendered as the passes mark them: `spotlights --spot-shadows`' 108 spots (an
RSM tile and a shadow map each: 216 slots), and 256 dome lights with 300 spots (the RSM atlas
556 tiles, the directional shadow atlas 256 maps, the spot one 300). The median of --frames
frames after as many again to settle, per round; the rounds' medians are printed. Run against
an older checkout (PYTHONPATH=that tree) where SlotPool.plan planned each pool apart (before
the one LightPlan for all pools), it times that planning alike. With --scene, also the plan of
that scene's frame as Frame.light_plan makes it (its passes' pools, 128x96, the lights still:
a bench pool run's frame, nothing to re-render after the first).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

from app import pool as P
from app.errors import UserError

# (name, [each pool's light per slot]): the RSM atlas first, then the directional and spot shadow atlases
CASES = [
    ("108 spots, 216 slots", [list(range(108)), [], list(range(108))]),
    ("256 dome lights + 300 spots, 1112 slots", [list(range(556)), list(range(256)), list(range(256, 556))]),
]


def plan_together(pools, keys, lights, budget: int, t: int) -> None:
    """One frame of the LightPlan all pools share; its slots marked rendered in frame t."""
    uses = [P.PoolUse(p, k, 0, g) for p, k, g in zip(pools, keys, lights)]
    plan = P.LightPlan(uses, budget, True, t)
    for u in uses:
        for i in plan.todo(u.pool):
            u.pool.mark(i, u.keys[i], 0, t)


def plan_apart(pools, keys, lights, budget: int, t: int) -> None:
    """One frame of the pools planned apart (SlotPool.plan, the shadow atlases sharing a budget
    by shared_budgets), as the passes planned them before LightPlan."""
    rsm, *shadow = pools
    todos = [rsm.plan(keys[0], 0, budget, True, lights[0])]
    shares = P.shared_budgets([p.dirty_ages(k, 0, g) for p, k, g in zip(shadow, keys[1:], lights[1:])], budget)
    todos += [p.plan(k, 0, b, True, g) for p, k, g, b in zip(shadow, keys[1:], lights[1:], shares)]
    for p, k, todo in zip(pools, keys, todos):
        for i in todo:
            p.mark(i, k[i], 0)
        p.end_frame(todo)


def median_ms(lights, budget: int, frames: int) -> float:
    """The median time of one frame's planning (and marking) over `frames` frames, after as many."""
    plan = plan_together if hasattr(P, "LightPlan") else plan_apart
    pools = [P.SlotPool() for _ in lights]
    times = []
    for t in range(2 * frames):
        keys = [[(light, t) for light in g] for g in lights]
        t0 = time.perf_counter()
        plan(pools, keys, lights, budget, t)
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times[frames:])


def scene_median_ms(ctx, name: str, budget: int, frames: int) -> float:
    """The median time of Frame.light_plan's work (its passes' pool_uses and the LightPlan) in
    the scene's frame after one render, over `frames` frames: the lights still, nothing dirty."""
    from app.frame import Frame
    from app.scene import load_scene
    from app.settings import Settings

    f = Frame(ctx, load_scene(name), Settings(width=128, height=96, rsm_budget=budget))
    f.render()
    times = []
    for t in range(frames):
        t0 = time.perf_counter()
        uses = [u for p in f.passes.values() if hasattr(p, "pool_uses") for u in p.pool_uses()]
        P.LightPlan(uses, budget, True, f.frame_index + t)
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=400, metavar="N", help="timed frames a round (default %(default)s)")
    ap.add_argument("--rounds", type=int, default=3, metavar="N", help="rounds, each case once a round (default %(default)s)")
    ap.add_argument("--budget", type=int, default=4, metavar="N",
                    help="lights re-rendered a frame, --rsm-budget (default %(default)s)")
    ap.add_argument("--scene", metavar="NAME", help="also time the plan of this scene's frame (default: none)")
    a = ap.parse_args()
    few = [f"--{k} {getattr(a, k)}" for k in ("frames", "rounds", "budget") if getattr(a, k) < 1]
    if few:  # (--frames 0 ended in a traceback, no median of nothing; --rounds 0 in a table of blanks)
        raise UserError(f"{', '.join(few)}: at least 1")
    got = {name: [] for name, _ in CASES}
    if a.scene:
        from app.context import create_context

        ctx = create_context()
        got[f"{a.scene}'s frame, lights still"] = []
    for _ in range(a.rounds):
        for name, lights in CASES:
            got[name].append(median_ms(lights, a.budget, a.frames))
        if a.scene:
            got[f"{a.scene}'s frame, lights still"].append(scene_median_ms(ctx, a.scene, a.budget, a.frames))
    print(f"| pools | planning ms a frame, median (each of {a.rounds} rounds) |")
    print("| --- | --- |")
    for name, ms in got.items():
        print(f"| {name} | {' / '.join(f'{m:.3f}' for m in ms)} |")


if __name__ == "__main__":
    try:
        from app.outputs import run_main
    except ImportError:  # (an older tree's app, PYTHONPATH=old, as the docs time planning apart)
        main()
    else:
        sys.exit(run_main(main))  # (a UserError, --scene's too, one line and exit 2, as the CLI's)
