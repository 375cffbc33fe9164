"""What a VPL loop costs on this driver: uniform-block loads vs arithmetic, and batching points.

    python3 bench/uniform_loads.py [--width 640 --height 360 --vpls 256 --repeat 5]

A synthetic G-buffer (a plane) and N random VPLs in a uniform block, the transfer of
include/vpl_transfer.glsl summed per pixel. Part 1 (fragment shaders): the same loop loading
0, 1, 4, 5, 7 or 10 floats of each VPL's record (the rest constants), so the difference per float
is the cost of one uniform-block load per pixel and VPL. Part 2 (compute shaders): the full
loop shading K pixels per invocation with one load of each record for all K (what
include/vpl_gather.glsl does); every K gives the same sum. Medians of --repeat runs, fenced.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from app.context import create_context, describe

VS = """#version 430
out vec2 uv;
void main() { vec2 p = vec2((gl_VertexID << 1) & 2, gl_VertexID & 2); uv = p; gl_Position = vec4(p * 2.0 - 1.0, 0, 1); }"""
HEAD = """#version 430
uniform sampler2D gp; uniform sampler2D gn; uniform int n_vpl;
struct Vpl { vec4 position; vec4 normal; vec4 flux; };
layout(std140, binding = 2) uniform VplBlock { Vpl vpls[%d]; };
"""
VPL_BYTES = 48  # a Vpl of HEAD: three vec4s
# part 1: which floats of the record are loaded (the others are constants of the same size)
LOADS = {
    0: ("vec3(float(i) * 0.01, 1.0, 0.5)", "vec3(0.0, -1.0, 0.0)", "vec3(0.5, 0.2, float(i))", "0.01"),
    1: ("vec3(vpls[i].position.x, 1.0, 0.5)", "vec3(0.0, -1.0, 0.0)", "vec3(0.5, 0.2, float(i))", "0.01"),
    4: ("vpls[i].position.xyz", "vec3(0.0, -1.0, 0.0)", "vec3(0.5, 0.2, float(i))", "vpls[i].position.w"),
    5: ("vpls[i].position.xyz", "vec3(vpls[i].normal.x, -1.0, 0.0)", "vec3(0.5, 0.2, float(i))", "vpls[i].position.w"),
    7: ("vpls[i].position.xyz", "vpls[i].normal.xyz", "vec3(0.5, 0.2, float(i))", "vpls[i].position.w"),
    10: ("vpls[i].position.xyz", "vpls[i].normal.xyz", "vpls[i].flux.rgb", "vpls[i].position.w"),
}
FRAG = """in vec2 uv; out vec4 o;
void main() {
    vec3 P = texture(gp, uv).xyz, n = texture(gn, uv).xyz, e = vec3(0.0);
    for (int i = 0; i < n_vpl; ++i) {
        vec3 xp = %s, np = %s, fl = %s; float ee = %s;
        vec3 d = P - xp; float r2 = max(dot(d, d), ee);
        e += fl * (max(dot(np, d), 0.0) * max(-dot(n, d), 0.0) / (r2 * r2));
    }
    o = vec4(e, 1.0);
}"""
COMP = """#define K %d
layout(local_size_x = 8, local_size_y = 8) in;
layout(rgba32f, binding = 0) writeonly uniform image2D o;
void main() {
    ivec2 c0 = ivec2(gl_GlobalInvocationID.x * uint(K), gl_GlobalInvocationID.y);
    vec3 P[K], n[K], e[K];
    for (int k = 0; k < K; ++k) {
        P[k] = texelFetch(gp, c0 + ivec2(k, 0), 0).xyz; n[k] = texelFetch(gn, c0 + ivec2(k, 0), 0).xyz; e[k] = vec3(0.0);
    }
    for (int i = 0; i < n_vpl; ++i) {
        vec3 xp = vpls[i].position.xyz, np = vpls[i].normal.xyz, fl = vpls[i].flux.rgb; float ee = vpls[i].position.w;
        for (int k = 0; k < K; ++k) {
            vec3 d = P[k] - xp; float r2 = max(dot(d, d), ee);
            e[k] += fl * (max(dot(np, d), 0.0) * max(-dot(n[k], d), 0.0) / (r2 * r2));
        }
    }
    for (int k = 0; k < K; ++k) imageStore(o, c0 + ivec2(k, 0), vec4(e[k], 1.0));
}"""


def median_ms(ctx, fn, repeat: int) -> float:
    fn()
    ctx.finish()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ctx.finish()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)) * 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--width", type=int, default=640, metavar="PX", help="pixels, rounded down to whole 128-wide workgroups (at least 128; default %(default)s)")
    ap.add_argument("--height", type=int, default=360, metavar="PX", help="pixels, rounded down to a multiple of 8 (at least 8; default %(default)s)")
    ap.add_argument("--vpls", type=int, default=256, metavar="N", help="VPLs in the uniform block, at most what one holds (1365 in llvmpipe's 64 KiB; default %(default)s)")
    ap.add_argument("--repeat", type=int, default=5, metavar="N", help="runs of each, the median printed (default %(default)s)")
    a = ap.parse_args()

    def refuse(why: str) -> None:  # one line, exit 2 (argparse's error() prints the usage too)
        print(f"{ap.prog}: error: {why}", file=sys.stderr)
        raise SystemExit(2)

    least = {"width": 128, "height": 8, "vpls": 1, "repeat": 1}  # (a 0-wide target ended in a GL traceback)
    bad = [f"--{k} {getattr(a, k)} is under {v}" for k, v in least.items() if getattr(a, k) < v]
    if bad:
        refuse("; ".join(bad))
    W, H, N = a.width - a.width % 128, a.height - a.height % 8, a.vpls  # whole workgroups for K <= 16
    ctx = create_context()
    most = ctx.info["GL_MAX_UNIFORM_BLOCK_SIZE"] // VPL_BYTES  # (more ended in the linker's traceback)
    if N > most:
        refuse(f"--vpls {N} is over {most}, the VPLs a uniform block holds on this driver "
               f"({ctx.info['GL_MAX_UNIFORM_BLOCK_SIZE']} bytes, {VPL_BYTES} a VPL)")
    rng = np.random.default_rng(1)
    ys, xs = np.mgrid[0:H, 0:W]
    pos = np.stack([xs / W * 4 - 2, np.zeros_like(xs, float), ys / H * 3, np.ones_like(xs, float)], -1).astype("f4")
    nrm = np.zeros((H, W, 4), "f4")
    nrm[..., 1] = 1.0
    tex = [ctx.texture((W, H), 4, arr.tobytes(), dtype="f4") for arr in (pos, nrm)]
    vp = np.zeros((N, 3, 4), "f4")
    vp[:, 0, :3] = rng.uniform([-2, 0.5, 0], [2, 2, 3], (N, 3))
    vp[:, 0, 3] = 0.0025
    vp[:, 1, :3] = [0, -1, 0]
    vp[:, 2, :3] = rng.uniform(0, 1, (N, 3))
    ubo = ctx.buffer(vp.tobytes())
    head = HEAD % N

    def bind(prog):
        prog["gp"], prog["gn"], prog["n_vpl"] = 0, 1, N
        tex[0].use(0)
        tex[1].use(1)
        ubo.bind_to_uniform_block(2)

    print(f"{W}x{H}, {N} VPLs, {describe(ctx).get('renderer', '?')}")
    print("| floats loaded per VPL | loop ms |")
    print("| ---: | ---: |")
    fbo = ctx.framebuffer([ctx.texture((W, H), 4, dtype="f4")])
    for floats, exprs in LOADS.items():
        prog = ctx.program(vertex_shader=VS, fragment_shader=head + FRAG % exprs)
        vao = ctx.vertex_array(prog, [])
        bind(prog)
        fbo.use()
        print(f"| {floats} | {median_ms(ctx, lambda: vao.render(vertices=3), a.repeat):.1f} |")
        vao.release()
        prog.release()
    out = ctx.texture((W, H), 4, dtype="f4")
    print()
    print("| points per invocation K (10 floats loaded) | loop ms | sum |")
    print("| ---: | ---: | ---: |")
    for k in (1, 2, 4, 8, 16):
        prog = ctx.compute_shader(head + COMP % k)
        bind(prog)
        out.bind_to_image(0, read=False, write=True)
        ms = median_ms(ctx, lambda: prog.run(W // (8 * k), H // 8), a.repeat)
        total = float(np.frombuffer(out.read(), "f4").reshape(H, W, 4)[..., :3].sum())
        print(f"| {k} | {ms:.1f} | {total:.6g} |")
        prog.release()


if __name__ == "__main__":
    from app.outputs import run_main

    sys.exit(run_main(main))
