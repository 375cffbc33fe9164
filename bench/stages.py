"""Time of every shader dispatch and draw of a frame, one by one (fenced with ctx.finish()).

    python3 bench/stages.py building [--frames 10] [--set shading=block --set ao_resolution=half ...]

Prints, per shader program (compute dispatches and full-screen draws, keyed by their shader
files), the median over --frames frames of its wall time and of the process CPU time (all
threads: on llvmpipe the rendering work itself) per frame, summed over the calls in a frame.
The fences slow the frame down a little; use `radiance bench` for frame times.
"""

from __future__ import annotations

import argparse
import collections
import time

import moderngl
import numpy as np

from app import shaders
from app.context import create_context
from app.frame import Frame
from app.scene import load_scene
from app.settings import Settings


def _value(text: str):
    if text in ("on", "off", "true", "false"):
        return text in ("on", "true")
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return text


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scene", nargs="?", default="building", help="built-in scene or scene file (default %(default)s)")
    ap.add_argument("--frames", type=int, default=10, metavar="N", help="timed frames, the median printed (default %(default)s)")
    ap.add_argument("--vpls", type=int, default=256, metavar="N", help="virtual point lights (default %(default)s)")
    ap.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE", help="a Settings field, again for each (default: none)")
    a = ap.parse_args()
    fields = dict(item.split("=", 1) for item in a.set)
    settings = Settings(vpls=a.vpls, **{k: _value(v) for k, v in fields.items()})
    ctx = create_context()

    names: dict[int, str] = {}  # id of a moderngl program -> its shader files
    current: dict[str, list[float]] = collections.defaultdict(lambda: [0.0, 0.0])

    def timed(name: str, call):
        ctx.finish()
        w0, c0 = time.perf_counter(), time.process_time()
        call()
        ctx.finish()
        acc = current[name]
        acc[0] += (time.perf_counter() - w0) * 1e3
        acc[1] += (time.process_time() - c0) * 1e3

    run, render = shaders.Program.run, moderngl.VertexArray.render
    program, compute = shaders.ShaderLibrary.program, shaders.ShaderLibrary.compute

    def named_program(self, *args, **kw):
        p = program(self, *args, **kw)
        names[id(p.glo)] = p.name
        return p

    def named_compute(self, *args, **kw):
        p = compute(self, *args, **kw)
        names[id(p.glo)] = p.name
        return p

    shaders.ShaderLibrary.program = named_program
    shaders.ShaderLibrary.compute = named_compute
    shaders.Program.run = lambda self, *args: timed(self.name, lambda: run(self, *args))
    moderngl.VertexArray.render = lambda self, *args, **kw: timed(
        names.get(id(self.program), "other draws"), lambda: render(self, *args, **kw))

    frame = Frame(ctx, load_scene(a.scene), settings)
    frame.render()  # warm-up: compiles, fills the buffer pool
    per_frame: dict[str, list[tuple[float, float]]] = collections.defaultdict(list)
    for _ in range(a.frames):
        current.clear()
        frame.render()
        for name, (wall, cpu) in current.items():
            per_frame[name].append((wall, cpu))
    total = np.sum([[sum(v[i][j] for v in per_frame.values() if i < len(v)) for j in (0, 1)]
                    for i in range(a.frames)], axis=0) / a.frames
    print(f"{a.scene} {settings.width}x{settings.height}, {a.vpls} VPLs, {' '.join(a.set) or 'defaults'}; "
          f"medians of {a.frames} frames; {frame.counters}")
    print("| program | wall ms | process CPU ms |")
    print("| --- | ---: | ---: |")
    for name, rows in per_frame.items():
        r = np.array(rows)
        print(f"| {name} | {np.median(r[:, 0]):.1f} | {np.median(r[:, 1]):.1f} |")
    print(f"| all timed (mean) | {total[0]:.1f} | {total[1]:.1f} |")
    frame.release()


if __name__ == "__main__":
    from app.outputs import run_main

    raise SystemExit(run_main(main))
