"""`radiance view`: the frame pipeline in a glfw window, a fly/orbit camera and a live panel.

The window's frame is the same `Frame` that `radiance capture` renders, at the window's
framebuffer size; its "display" texture (or any other pass output, chosen in the panel) is drawn
to the window with one full-screen triangle, and Dear ImGui (imgui-bundle's native glfw/opengl3
backends) draws the panel over it. `imgui_bundle` is imported before `glfw` so that pyglfw loads
imgui-bundle's libglfw and both talk to the same window.
"""

from __future__ import annotations

import ctypes
import json
import math
import os
import sys
import threading
import time
import warnings
from array import array
from collections import deque
from collections.abc import Sequence
from contextlib import contextmanager, nullcontext
from dataclasses import fields
from datetime import datetime
from functools import cache, partial
from pathlib import Path

import numpy as np

from . import outputs
from .errors import ShaderError, UserError, say_gl_error, thread_warnings
from .images import LUMA_709, LUMENS_PER_WATT, to_photometric
from .info import counted as _counted  # (the viewer's lines said '1 meshes', '1 poses')
from .probe import FRAME_VALUES, Probe, fit_rect, format_values, window_to_texel
from .settings import IMAGE_SIZE
from .viewer_input import FLY, ORBIT, CameraController, CameraPath

DEFAULT_WINDOW = (1280, 720)
NO_DISPLAY = ("no display (DISPLAY and WAYLAND_DISPLAY are unset): `radiance view` needs a window; "
              "use `radiance capture` for headless frames")
MAX_DT = 1.0  # seconds: a longer stall (window drag, breakpoint) moves the camera as if 1 s passed
PLOT_FRAMES = 240  # frame times kept for the rolling plot
RENDER_SCALE = (0.25, 1.0)  # the frame's size over the window's (the viewer's --render-scale)
DEFAULT_REFINE = 64  # samples a still view averages (--refine)
# seconds each frame leaves a map dropped on the window to load on its thread (SkyLoad), and
# the most frames a second then: frames drawn at full pace took the GIL and the cores from it
# (docs/viewer.md, `bench/sky_load.py`)
SKY_LOAD_PAUSE = 0.02
SKY_LOAD_FPS = 15
REFINE_RANGE = (0, 4096)  # what --refine and the panel's slider take
STATS_SIZE = (64, 36)  # point samples read back to scale a buffer view (range, exposure)
ERROR_COLOUR = (1.0, 0.45, 0.4, 1.0)  # the panel's lines that say something failed
NOTE_COLOUR = (1.0, 0.75, 0.3, 1.0)  # the panel's notes on what a setting leaves out (nothing lit, a pass off)


# ------------------------------------------------------------------------------------------
# Command line


CONTROLS = """\
controls (docs/viewer.md):
  W/A/S/D, Q/E     fly forward/left/back/right, up/down (world up); Shift: 4x speed
  right drag       look around (fly); scroll: speed x1.25 per notch
  Tab              orbit mode: left drag turns about the scene centre, scroll zooms
  R                back to the scene's camera
  P                start/stop recording a camera path (--camera-path replays it)
  C                copy the `radiance capture` command of the view as shown
  F12 / F11        screenshot PNG (panel included) / the linear radiance as OpenEXR,
                   both into --save-dir
  F5               reload the scene (it also reloads when its files change)
  drop a file      open a scene or mesh; an HDR image (.hdr, .exr, .pfm, .npy) becomes the sky
  Esc              quit"""


def add_arguments(p) -> None:
    """The `radiance view` sub-parser: the scene, the shared render options and scripted runs."""
    import argparse

    from .cli import add_camera_options, add_render_options

    p.description = ("A window that renders the scene as `radiance capture` does, under a live panel\n"
                     "(settings, buffer views, pass timings, a pixel probe). The render options are\n"
                     f"capture's; --width/--height give the window's size (default {DEFAULT_WINDOW[0]}x{DEFAULT_WINDOW[1]}).")
    p.epilog = CONTROLS
    p.formatter_class = argparse.RawDescriptionHelpFormatter  # the controls' lines as written
    p.add_argument("scene", nargs="?", default="cornell",
                   help="built-in scene name, scene .toml, or mesh file (default: cornell)")
    add_render_options(p, window=True)
    add_camera_options(p)
    # the window size unless --width/--height say otherwise (the frame follows the window)
    p.set_defaults(width=DEFAULT_WINDOW[0], height=DEFAULT_WINDOW[1])
    p.add_argument("--frames", type=int, default=None, metavar="N", help="quit after N frames")
    p.add_argument("--screenshot", metavar="F.png", help="save the last frame (panel included) as PNG")
    p.add_argument("--camera-path", metavar="F.json",
                   help="replay a recorded camera path (P records one); with --frames N it is "
                        "sampled at N evenly spaced times, otherwise played in real time")
    p.add_argument("--save-dir", default=".", metavar="DIR", help="where F12 screenshots, F11 OpenEXR images and P camera paths go (default: the current directory)")
    p.add_argument("--no-vsync", action="store_true", help="do not wait for the display's refresh")
    p.add_argument("--refine", type=int, default=DEFAULT_REFINE, metavar="N",
                   help=f"while the view is still, average up to N samples (sub-pixel offsets, other VPL "
                        f"sets), then stop rendering, {REFINE_RANGE[0]}..{REFINE_RANGE[1]} (default {DEFAULT_REFINE}; 0 or 1: off)")
    p.add_argument("--no-watch", action="store_true",
                   help="do not reload the scene when its files change (F5 still reloads it)")
    p.add_argument("--render-scale", type=float, default=1.0, metavar="S",
                   help=f"render at S x the window's size and scale the picture up ({RENDER_SCALE[0]}..1, default 1; "
                        "0.5: 2.6-2.8x the frame rate on llvmpipe, docs/viewer.md)")


def out_of_range(value, bounds) -> str | None:
    """Why value is not in bounds (lo, hi), "V is outside LO..HI", or None where it is: the one
    check of --refine and --render-scale, given as flags (run) or typed into the panel's sliders
    (Viewer.set_refine, set_render_scale)."""
    lo, hi = bounds
    if lo <= value <= hi:
        return None
    shown = f"{value:g}"  # as typed: :g alone rounds to 6 digits (1.0000001 -> "1", 1234567 -> "1.23457e+06")
    return f"{shown if float(shown) == value else value} is outside {lo:g}..{hi:g}"


def run(args) -> int:
    """`radiance view`: open the window, loop until Esc / close / --frames, print a summary line."""
    from .cli import camera_overrides, settings_from_args, with_camera
    from .scene import load_scene

    if args.frames is not None and args.frames < 1:
        raise UserError(f"--frames: {args.frames} is not a positive number of frames")
    if args.screenshot is not None:
        outputs.check_file(args.screenshot, "--screenshot", (".png",))
        outputs.check_distinct(((args.screenshot, "--screenshot"),), inputs=outputs.scene_inputs(args.scene))
    outputs.check_dir(args.save_dir, "--save-dir", made=False)  # there and writable: F12, F11 and P write there
    for flag, value, bounds in (("--refine", args.refine, REFINE_RANGE), ("--render-scale", args.render_scale, RENDER_SCALE)):
        why = out_of_range(value, bounds)
        if why is not None:
            raise UserError(f"{flag}: {why}")
    settings = settings_from_args(args)
    camera = camera_overrides(args)
    path = CameraPath.load(args.camera_path) if args.camera_path else None
    from .passes.direct import check_spot_maps

    check_spot_maps(args.scene, settings)  # (before the window's context and the meshes)
    require_display()
    scene = with_camera(load_scene(args.scene), camera)
    if path is not None and path.scene and path.scene != scene.name:
        warnings.warn(f"{args.camera_path}: recorded in scene {path.scene!r}, replayed in {scene.name!r}")
    viewer = Viewer(scene, settings, vsync=not args.no_vsync, save_dir=args.save_dir, render_scale=args.render_scale,
                    refine=args.refine, watch=not args.no_watch, camera=camera)
    try:
        try:
            summary = viewer.run(frames=args.frames, screenshot=args.screenshot, path=path)
        except UserError:  # (at close: a camera path lost, the --screenshot not written)
            print(viewer.summary().line(), flush=True)  # what ran, before the line that says why it failed
            raise
    finally:
        viewer.close()
    print(summary.line())
    return 0


def require_display() -> None:
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        raise UserError(NO_DISPLAY)


IMGUI_MIN_WINDOW = 32  # imgui's style.window_min_size: no window is smaller
MESSAGE_SHARE = 0.4  # the most of the panel's height the last message takes (a longer one scrolls)


def panel_rect(width: int, height: int) -> tuple[int, int, int, int]:
    """Where the panel opens (x, y, w, h in window pixels, y down): a column on the left."""
    w = int(min(380, max(220, 0.3 * width)))
    return 8, 8, min(w, max(width - 16, 1)), max(height - 16, 1)


def refit_panel(rect, old_size, new_size) -> tuple[int, int, int, int]:
    """Where the panel goes when the window changes from old_size to new_size (imgui keeps a
    window's size, so a shrunk window cut the panel off and a grown one left it short): where it
    was never moved or sized, where it opens in the new window; else as it was, made to fit.
    In a window too small for the opening place (under imgui's least window size, 32x32) imgui
    moves and grows the panel itself, so it counts as never moved (it was taken for moved, and
    stayed 32x32 in the corner once the window grew again)."""
    home = panel_rect(*old_size)
    if tuple(int(round(v)) for v in rect) == home or min(home[2:]) < IMGUI_MIN_WINDOW:
        return panel_rect(*new_size)
    x, y, w, h = rect
    w, h = min(w, max(new_size[0] - 16, 1)), min(h, max(new_size[1] - 16, 1))
    return (int(max(0, min(x, new_size[0] - w))), int(max(0, min(y, new_size[1] - h))), int(w), int(h))


# ------------------------------------------------------------------------------------------
# Buffer views


def view_spec(name: str, tex) -> dict:
    """How the buffer view shows texture `name`: a mode of shaders/view_buffer.frag and its inputs.

    display: as is; normals: n * 0.5 + 0.5; albedo: linear -> sRGB; gbuf_position: its linear
    view depth (w) over the visible range, as gbuf_view_depth; other positions: each axis over its range; one
    channel, depth textures and integer maps: grey over their range (obscurance and weights over
    0..1); glass transmittance as is; other float colour: HDR through an automatic exposure and the frame's tone map.
    """
    dtype, comps = tex.dtype, tex.components
    kind = "u" if dtype.startswith("u") else ("i" if dtype.startswith("i") else "f")
    tokens = set(name.lower().split("_"))
    spec = {"mode": 4, "kind": kind, "channel": 0, "mask": -1, "range": "stats"}
    if name == "display":
        return {**spec, "mode": 0, "range": None}
    if getattr(tex, "depth", False) or kind != "f":
        return spec
    if tokens & {"obscurance", "ao", "weight", "mask"}:
        return {**spec, "range": (0.0, 1.0)}
    if comps == 1:  # gbuf_view_depth: over the visible range, as gbuf_position's w, black where nothing was drawn
        return {**spec, "mask": 0} if {"gbuf", "depth"} <= tokens else spec
    # the reflective shadow maps' atlas: w is 1 where a light's map saw a surface, 0 in the texels
    # no map covers (most of the atlas): those black, and out of the position's range (they showed
    # (0.5, 0.03, 0.5), a purple next to a NaN's magenta, and pulled each axis's range to 0);
    # tile_position's w is 0 in the tiles without a block sample (shaders/include/block.glsl)
    covered = 3 if ("rsm" in tokens or name == "tile_position") and comps == 4 else -1
    if "normal" in tokens and comps >= 3:
        return {**spec, "mode": 1, "range": None, "mask": covered}
    if "albedo" in tokens:
        return {**spec, "mode": 2, "range": None}
    if "glass" in tokens:  # transmittance products in [0, 1]: as they are
        return {**spec, "mode": 0, "range": None}
    if "position" in tokens and "gbuf" in tokens and comps == 4:
        return {**spec, "channel": 3, "mask": 3}  # w: linear view depth, 0 where nothing was drawn
    if "position" in tokens and comps >= 3:
        return {**spec, "mode": 5, "mask": covered}
    if dtype == "f1":
        return {**spec, "mode": 0, "range": None}
    return {**spec, "mode": 3, "range": None}


class BufferView:
    """Draws one of the frame's textures to the window (or any framebuffer) through view_buffer.frag."""

    def __init__(self, ctx, shaders):
        self.ctx = ctx
        self.shaders = shaders
        self.programs: dict[str, tuple] = {}  # sampler kind -> (Program, vao)
        self._user = object()  # (its programs' user in the library, as a Frame is: ShaderLibrary.using)
        self.stats_tex = ctx.texture(STATS_SIZE, 4, dtype="f4")
        self.stats_fbo = ctx.framebuffer([self.stats_tex])
        self.info = ""  # what the last draw showed, for the panel
        self.idle: str | None = None  # why the last buffer drawn was not written this frame (its pass off)
        import moderngl

        from .images import false_colour_lut

        # the false-colour table (mode 7), bound beside every source (samplers of different types
        # must not share a unit)
        self.lut_colours = false_colour_lut(256)
        self.lut = ctx.texture((256, 1), 3, self.lut_colours.tobytes())
        self.lut.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self.fc_range: tuple[float, float] | None = None  # the last false-colour view's scale

    def _program(self, kind: str):
        if kind not in self.programs:
            defines = {"u": {"SRC_UINT": None}, "i": {"SRC_INT": None}}.get(kind, {})
            with self.shaders.using(self._user):
                prog = self.shaders.program(defines=defines, vertex_shader="fullscreen.vert",
                                            fragment_shader="view_buffer.frag")
            self.programs[kind] = (prog, self.ctx.vertex_array(prog.glo, []))
        return self.programs[kind]

    def reload(self) -> None:
        """Its programs asked for again at the next draw, from view_buffer.frag as it reads then
        (the viewer's reload, as its new Frame asks for the other shaders: an edit of the file was
        never shown, the programs kept for the window's lifetime); those of a text edited since
        go from the library once superseded (ShaderLibrary.let_go)."""
        self._let_programs_go()

    def _let_programs_go(self) -> None:
        """Its vertex arrays released, its programs let go in the library (they are the
        ShaderLibrary's: it releases those superseded that no Frame uses)."""
        for _, vao in self.programs.values():
            vao.release()
        self.programs.clear()
        self.shaders.let_go(self._user)

    def _stats(self, prog, vao, tex, spec) -> np.ndarray:
        """(N, 4) point samples of tex's raw values on a STATS_SIZE grid."""
        self.stats_fbo.use()
        self._set(prog, spec, mode=6)
        prog.textures(src=tex, lut=self.lut)
        vao.render(vertices=3)
        return np.frombuffer(self.stats_fbo.read(components=4, dtype="f4"), np.float32).reshape(-1, 4)

    @staticmethod
    def _set(prog, spec, mode=None, lo=(0.0,) * 4, hi=(1.0,) * 4, exposure=1.0, tone_map=0):
        prog.set(mode=spec["mode"] if mode is None else mode, channel=spec["channel"], mask_channel=spec["mask"],
                 lo=tuple(float(x) for x in lo), hi=tuple(float(x) for x in hi),
                 exposure_scale=float(exposure), tone_map=int(tone_map))

    def draw(self, frame, name: str, target, fb_size, tone_map: int = 0, false_colour=None) -> None:
        """Show frame.tex[name] on `target` (a moderngl framebuffer) sized fb_size, letterboxed.
        false_colour: None, or {"source": a float colour texture, "scale": luminance unit (683:
        cd/m^2 or lux), "range": (lo, hi) or None (the 1st and 99th percentiles of its samples)}:
        the source's luminance on a log scale through the false-colour table instead."""
        import moderngl

        tex = frame.tex[name] if false_colour is None else false_colour["source"]
        spec = view_spec(name, tex)
        self.fc_range = None
        # a buffer no pass wrote this frame (its pass turned off) holds an earlier frame's texels:
        # shown as the composite takes it (A = 1, no indirect light) where it takes a stand-in,
        # else not at all (the window cleared), and the panel says why
        idle = frame.unwritten().get(name) if tex is frame.tex.get(name) else None
        src = frame.composite_stand_ins().get(name) if idle else tex
        if idle and src is None:
            target.viewport = (0, 0, *fb_size)
            target.use()
            target.clear(0.0, 0.0, 0.0, 1.0, viewport=(0, 0, *fb_size))
            self.info = f"not written this frame: {idle}; its texels are an earlier frame's, not shown"
            self.idle = idle
            return
        self.idle = idle
        if false_colour is not None:
            spec = {**spec, "mode": 7, "range": None}
        prog, vao = self._program(spec["kind"])
        self.ctx.disable(moderngl.DEPTH_TEST | moderngl.BLEND | moderngl.CULL_FACE)
        compare = tex.compare_func if getattr(tex, "depth", False) else None
        if compare:
            tex.compare_func = ""  # raw depth, not the PCF comparison the shadow lookups use
        try:
            lo, hi, exposure = (0.0,) * 4, (1.0,) * 4, 1.0
            if spec["mode"] in (4, 5) and spec["range"] == "stats":
                lo, hi = self._range(self._stats(prog, vao, src, spec), spec)
            elif spec["mode"] in (4, 5):
                lo, hi = (spec["range"][0],) * 4, (spec["range"][1],) * 4
            elif spec["mode"] == 7:
                from .images import false_colour_range

                scale = float(false_colour["scale"])
                if false_colour.get("range") is not None:
                    self.fc_range = tuple(float(v) for v in false_colour["range"])
                else:
                    raw = self._stats(prog, vao, src, spec)
                    self.fc_range = false_colour_range(scale * (raw[:, :3].astype(np.float64) @ LUMA_709))
            elif spec["mode"] == 3:
                if name == "radiance" and "tonemap" in frame.passes:
                    exposure = float(getattr(frame.passes["tonemap"], "exposure_scale", 1.0))
                else:
                    exposure = self._auto_exposure(self._stats(prog, vao, src, spec))
            x, y, w, h = fit_rect(tex.size, fb_size)
            if name == "display" and (w, h) != tex.size:
                filt = tex.filter  # scaled (render scale < 1): bilinear, not blocks
                tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
            target.viewport = (0, 0, *fb_size)
            target.use()
            target.clear(0.0, 0.0, 0.0, 1.0, viewport=(0, 0, *fb_size))
            target.viewport = (x, y, w, h)
            target.use()
            self._set(prog, spec, lo=lo, hi=hi, exposure=exposure, tone_map=tone_map)
            if self.fc_range is not None:
                prog.set(fc_scale=float(false_colour["scale"]),
                         fc_log_range=(math.log10(self.fc_range[0]), math.log10(self.fc_range[1])))
            prog.textures(src=src, lut=self.lut)
            vao.render(vertices=3)
            target.viewport = (0, 0, *fb_size)
            if name == "display" and (w, h) != tex.size:
                tex.filter = filt
        finally:
            if compare:
                tex.compare_func = compare
        c = spec["channel"]
        fc = "" if self.fc_range is None else f"false colour of {false_colour['scale']:g} Y: {self.fc_range[0]:.4g} .. {self.fc_range[1]:.4g}, log"
        self.info = {0: "as stored", 1: "n * 0.5 + 0.5", 2: "linear -> sRGB",
                     3: f"exposure x{exposure:.3g}, tone-mapped", 4: f"channel {'rgba'[c]}: {lo[c]:.4g} .. {hi[c]:.4g}",
                     5: "xyz each over its range", 7: fc}[spec["mode"]]
        self.info = f"{tex.size[0]}x{tex.size[1]} {tex.components}x{tex.dtype}{' depth' if getattr(tex, 'depth', False) else ''}, {self.info}"
        if idle:
            value = "A = 1" if name == "obscurance_final" else "0 (black)"
            self.info = f"not written this frame: {idle}; shown as the composite takes it, {value} ({self.info})"

    @staticmethod
    def _range(samples: np.ndarray, spec) -> tuple[tuple, tuple]:
        ok = np.all(np.isfinite(samples), axis=1)
        if spec["mask"] >= 0:
            ok &= samples[:, spec["mask"]] != 0
        if not np.any(ok):
            return (0.0,) * 4, (1.0,) * 4
        lo, hi = samples[ok].min(axis=0), samples[ok].max(axis=0)
        hi = np.where(hi - lo > 1e-12, hi, lo + 1.0)
        return tuple(lo), tuple(hi)

    @staticmethod
    def _auto_exposure(samples: np.ndarray) -> float:
        """Scale that maps the log-average luminance of the lit samples to middle grey (0.18)."""
        lum = samples[:, :3] @ LUMA_709.astype(np.float32)
        lum = lum[np.isfinite(lum) & (lum > 0)]
        if lum.size == 0:
            return 1.0
        return float(0.18 / math.exp(float(np.mean(np.log(lum)))))

    def release(self) -> None:
        from .passes.base import release_gl

        self._let_programs_go()
        release_gl(self.ctx, self.stats_fbo)  # (still bound where a draw stopped after its stats read)
        self.stats_tex.release()
        self.lut.release()


# ------------------------------------------------------------------------------------------
# Panel widgets for the Settings fields (only the fields that exist are shown)


@cache  # (built once, not in every frame's sections; read only)
def _widget_table() -> dict:
    from . import settings as S

    tiles = tuple(S.TILE_SIZES)
    return {
        # name: (group, kind, argument)
        "direct": ("toggles", "bool", "direct"),
        "indirect": ("toggles", "bool", "indirect"),
        "ao": ("toggles", "bool", "obscurance"),
        "edge_aa": ("toggles", "bool", "edge AA"),
        "light_culling": ("Lights", "bool", "spot lights through per-tile lists"),
        "spot_shadows": ("Lights", "bool", "shadow maps for every spot and point light"),
        "dome_lights": ("Lights", "dome", (0, S.MAX_DOME_LIGHTS)),
        "area_lights": ("Lights", "int", (0, S.MAX_AREA_LIGHTS)),
        "soft_area_shadows": ("Lights", "bool", "soft area-light shadows"),
        "soft_dome_shadows": ("Lights", "bool", "soft dome-light shadows"),
        "shadow_size": ("Lights", "choice", S.SHADOW_SIZES),
        "shadow_bias": ("Lights", "float", (0.0, 8.0)),
        "vpls": ("Indirect light (RSM + VPLs)", "int_log", (1, S.MAX_VPLS)),
        "rsm_size": ("Indirect light (RSM + VPLs)", "choice", S.RSM_SIZES),
        "rsm_cache": ("Indirect light (RSM + VPLs)", "bool", "buffer pool (RSM cache)"),
        "rsm_budget": ("Indirect light (RSM + VPLs)", "int", (1, 64)),
        "vpl_seed": ("Indirect light (RSM + VPLs)", "int", (0, 999)),
        "vpl_eps": ("Indirect light (RSM + VPLs)", "float_log", (0.001, 1.0)),
        "gather_points": ("Indirect light (RSM + VPLs)", "gather", (1, S.MAX_GATHER_POINTS)),
        "shading": ("Block shading", "choice", tuple(S.SHADING_MODES)),
        "tile": ("Block shading", "choice", tiles),
        "block_sky": ("Block shading", "bool", "dome lights per block too"),
        "depth_threshold": ("Block shading", "float_log", (0.001, 0.2)),
        "normal_threshold": ("Block shading", "float_log", (0.001, 1.0)),
        "edge_threshold": ("Block shading", "float", (0.0, 0.99)),
        "ao_samples": ("Ambient obscurance", "int", (1, S.MAX_AO_SAMPLES)),
        "ao_radius": ("Ambient obscurance", "float_log", (0.01, 5.0)),
        "ao_alpha": ("Ambient obscurance", "float", (0.1, 8.0)),
        "ao_strength": ("Ambient obscurance", "float", (0.0, 2.0)),
        "ao_blur": ("Ambient obscurance", "bool", "bilateral blur"),
        "ao_resolution": ("Ambient obscurance", "choice", tuple(S.AO_RESOLUTIONS)),
        "exposure": ("Display", "exposure", (-S.MAX_EV, S.MAX_EV)),
        "tone_map": ("Display", "choice", tuple(S.TONE_MAPS)),
        "anisotropy": ("Display", "choice", tuple(S.ANISOTROPY)),
        "width": (None, None, None),  # the window decides
        "height": (None, None, None),
    }


# a slider's tooltip ends with this: typed values are not clamped to the slider's ends (no
# ImGuiSliderFlags_AlwaysClamp), so the panel reaches what a flag takes beyond a common range
TYPE_HINT = "; Ctrl+click to type a value"

C_INT = (-2 ** 31, 2 ** 31 - 1)  # what imgui's integer widgets hold (--vpl-seed, --rsm-budget take more)

# units of the settings whose widget label would otherwise have none (the panel adds them)
SETTING_UNITS = {"shadow_bias": "texels", "vpl_eps": "m", "ao_radius": "m"}


def setting_hint(name: str) -> str:
    """The tooltip of setting `name`'s widget: the command-line flag that sets it (the panel's
    labels are not the flags' names: "obscurance" is --no-ao), or that it has none."""
    from .cli import SETTING_FLAGS

    if name not in SETTING_FLAGS:
        return f"{name}: no command-line flag (C prints it)"
    flag, kind = SETTING_FLAGS[name]
    how = {"value": f"{flag} VALUE", "onoff": f"{flag} on|off",
           "off": f"{flag} turns it off", "on": f"{flag} turns it on"}[kind]
    return f"{name}: {how}"


GROUP_ORDER = ("Lights", "Indirect light (RSM + VPLs)", "Block shading", "Ambient obscurance", "Display", "Other")


# ------------------------------------------------------------------------------------------
# GL object census (leak checks)

_GL_IS = ("glIsTexture", "glIsFramebuffer", "glIsRenderbuffer", "glIsBuffer", "glIsVertexArray",
          "glIsProgram", "glIsShader", "glIsSampler", "glIsQuery")


def live_gl_objects(max_gap: int = 4096) -> dict[str, int]:
    """Names alive in the current GL context, by kind (glIs* over 1, 2, ... until max_gap misses)."""
    import glfw

    out = {}
    for fn in _GL_IS:
        addr = glfw.get_proc_address(fn)
        if not addr:
            continue
        is_alive = ctypes.CFUNCTYPE(ctypes.c_ubyte, ctypes.c_uint)(addr)
        n, name, miss = 0, 1, 0
        while miss < max_gap:
            if is_alive(name):
                n, miss = n + 1, 0
            else:
                miss += 1
            name += 1
        out[fn[4:].lower()] = n
    return out


# ------------------------------------------------------------------------------------------
# The viewer


class Summary:
    """What a viewer run did: frames drawn and their wall-clock times (s), for the exit line."""

    def __init__(self, scene: str, size, times: Sequence[float], renderer: str, vsync: bool,
                 cpu_times: Sequence[float] | None = None, frame_size=None, since: int = 0, compiled=(), loaded=(),
                 paced=()):
        """since: the index of the first frame of `scene` (0, or where another scene opened during
        the run); the mean is over its frames alone. compiled: the indices of the frames that
        compiled shaders (a reload's: the load and its first render; a new shader variant's),
        left out of the mean as the scene's first is (and as the panel's FPS leaves them out);
        loaded: those that loaded a file and compiled nothing (a dropped file or a reload that
        failed: the load's seconds), left out too, as the panel's FPS leaves them out; paced: those
        drawn while a dropped map loaded, paced for its thread (Viewer._pace_for_load), left out
        too (their FPS was the pace's, not the renderer's)."""
        self.scene, self.size, self.times, self.renderer, self.vsync = scene, size, times, renderer, vsync
        self.frame_size = tuple(frame_size) if frame_size is not None else tuple(size)
        self.cpu_times = cpu_times or []  # process CPU seconds per frame (all threads: llvmpipe's too)
        self.since = int(since)
        self.compiled = {int(i) for i in compiled}
        self.loaded = {int(i) for i in loaded} - self.compiled
        self.paced = {int(i) for i in paced} - self.compiled - self.loaded

    def _left_out(self, n: int) -> set[int]:
        """The indices of the frames after the scene's first that compiled shaders, loaded a
        file or were paced while a map loaded, of n."""
        return {i for i in self.compiled | self.loaded | self.paced if self.since < i < n}

    def _measured(self, times: Sequence[float]) -> Sequence[float]:
        """The scene's frames after its first, which compiles and fills the pool (loads it too,
        where it was opened in that frame), less those that compiled shaders (a reload's frame
        took the load, seconds for `building`); its first alone if it has no other."""
        t = times[self.since:]
        if len(t) <= 1:
            return t
        out = self._left_out(len(times))
        kept = [x for i, x in enumerate(times[self.since + 1:], self.since + 1) if i not in out]
        return kept or t[1:]

    @property
    def mean_fps(self) -> float | None:
        t = self._measured(self.times)
        return len(t) / sum(t) if t and sum(t) > 0 else None

    def line(self) -> str:
        n = len(self.times)
        w, h = self.size
        if not n:
            return f"radiance view {self.scene}: no frames drawn"
        scaled = f" (rendered at {self.frame_size[0]}x{self.frame_size[1]})" if self.frame_size != tuple(self.size) else ""
        frames = _counted(n, "frame")
        if self.since:  # (the frames of the scenes before it, their loads and compiles, were in its mean)
            frames += f" ({n - self.since} of {self.scene}, opened after frame {self.since})"
            if self.since >= n:
                return f"radiance view {self.scene}: {w}x{h}{scaled}, {frames}, {self.renderer}"
        fps = self.mean_fps or float("inf")
        first = self.since + 1  # (1-based)
        span = f"frames {first + 1}-{n}" if n > first + 1 else f"frame {n}"  # (2 frames: "frames 2-2")
        out = self._left_out(n)
        if out and len(self._measured(self.times)) == n - first - len(out):  # (all left out: over them all)
            said = [f"{len(out & k)} that {what}" for k, what in ((self.compiled, "compiled shaders"),
                                                                  (self.loaded, "loaded a file that did not open"),
                                                                  (self.paced, "were paced while a map loaded")) if out & k]
            span += " less " + " and ".join(said)
        cpu = self._measured(self.cpu_times)
        cpu_text = f", process CPU {1000.0 * sum(cpu) / len(cpu):.0f} ms/frame" if cpu else ""
        return (f"radiance view {self.scene}: {w}x{h}{scaled}, {frames}, mean {fps:.2f} FPS "
                f"({1000.0 / fps:.1f} ms/frame over {span}{cpu_text}), {self.renderer}"
                f"{'' if self.vsync else ', no vsync'}")


# settings that are one scene's: those whose None is the scene file's value ([ao] radius, [sky]
# dome_lights), and the exposure (None: automatic), an EV set for one scene's brightness (the next
# scene opened was shown white or black on it): a panel change is that scene's, and another scene
# opened takes its own (the command line's, where it gave one)
SCENE_SETTINGS = ("ao_radius", "dome_lights", "exposure")


def fps_text(fps: float, ms: float) -> str:
    """The panel's FPS line (Viewer.panel_fps). Before any frame it counts (a scene's first frames
    compile shaders) it said "0.0 FPS   0.0 ms/frame", as of a renderer stalled: the screenshot
    of a short `--frames 3 --screenshot` run showed it."""
    if ms <= 0.0:
        return "FPS: not timed yet"
    return f"{fps:.1f} FPS   {ms:.1f} ms/frame"


def rerendered_text(counters: dict, settings) -> str:
    """The panel's line of the light maps re-rendered this frame: lights, which `--rsm-budget`
    counts (one plan a frame for the RSMs and shadow maps: a light's render in one frame), then
    those whose RSM tiles (an area-light sample's hemicube is 3, a point light's faces 6) and
    shadow maps (a point light's 6, an area-light sample's 5) were, and the lights the budget left
    stale. It said "RSMs rendered" of the tiles, 3 an area-light sample, past the budget of
    lights it is held to."""
    rsm_l, rsm_t = counters.get("rsm_lights_rendered", 0), counters.get("rsm_rendered", 0)
    sm_l, sm_t = counters.get("shadow_lights_rendered", 0), counters.get("shadow_rendered", 0)
    lights, stale = counters.get("lights_rendered", max(rsm_l, sm_l)), counters.get("stale_lights", 0)
    budget = f"budget {_counted(settings.rsm_budget, 'light')}" if settings.rsm_cache else "pool off: every light"
    waiting = f", {_counted(stale, 'light')} left stale" if stale else ""
    return (f"re-rendered: {_counted(lights, 'light')} (RSMs of {rsm_l}: {_counted(rsm_t, 'tile')}; shadow maps of "
            f"{sm_l}: {_counted(sm_t, 'map')}); {budget}{waiting}")


def _scene_values(frame) -> dict:
    """The SCENE_SETTINGS values a frame uses where its settings leave them to the scene (None;
    the exposure's None is automatic, not the scene's)."""
    sky = frame.scene.sky
    return {"ao_radius": frame.ao_radius, "dome_lights": sky.dome_lights if sky is not None else 0}


def _scene_setting_text(name: str, value) -> str:
    """A SCENE_SETTINGS value as the open's line gives it: 4 digits (a panel slider's float32
    0.8 is 0.800000011920929), the radius in m, the exposure in EV (None: automatic)."""
    if name == "exposure":
        return "automatic" if value is None else f"{value:.3g} EV"
    return f"{value:.4g} m" if name == "ao_radius" else f"{value}"


def scene_settings_text(old, new, scene_values: dict) -> str:
    """The open's words on the SCENE_SETTINGS that another scene opened changed, from settings
    `old` (the panel's) to `new` (the command line's, None the scene's: scene_values), or ''."""
    back = []
    for n in SCENE_SETTINGS:
        was, now = getattr(old, n), getattr(new, n)
        if was == now:
            continue
        scenes = n in scene_values  # (its None is the scene's value)
        was_text = "the last scene's" if was is None and scenes else _scene_setting_text(n, was)
        now_text = (f"{_scene_setting_text(n, now)} (the command line's)" if now is not None
                    else f"{_scene_setting_text(n, scene_values[n])} (the scene's)" if scenes
                    else _scene_setting_text(n, now))
        back.append(f"{n.replace('_', ' ')} {was_text} -> {now_text}")
    return f"; {', '.join(back)}: the panel's were the last scene's" if back else ""


def _file_part(name: str) -> str:
    """A scene's name as part of a file name: characters other than letters, digits, '.', '-'
    and '_' (a path separator in a glTF scene's name, ...) become '_'."""
    return "".join(c if c.isalnum() or c in "._-" else "_" for c in name).strip(".") or "scene"


def _why(exc: BaseException) -> str:
    """A failure in one line: a UserError's own words, else the exception's type and text."""
    if isinstance(exc, UserError):
        return str(exc)
    return f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__  # (KeyboardInterrupt: no text)


def read_sky(path: Path) -> tuple:
    """What a map dropped on the window gives the sky, read as the scene loader reads a [sky]
    envmap (a map it refuses is refused here too, in its words): (the image's shape, the
    equirectangular map, its projection (a square map of 3 or more channels is an angular light
    probe, made equirectangular), its distinct sun or None, the map without it). numpy alone, no
    GL: SkyLoad runs it off the window's thread."""
    from .images import read_radiance
    from .lights import extract_sun
    from .scene import envmap_from_image, looks_angular

    try:
        image = read_radiance(path)
        projection = "angular" if looks_angular(image) else "latlong"  # (square: a light probe's layout)
        env = envmap_from_image(image, projection)
    except (OSError, ValueError) as exc:  # (an OSError's reason alone: its str() repeated the path, with [Errno 2])
        raise UserError(f"{path.name}: {getattr(exc, 'strerror', None) or exc}") from None
    sun, rest = extract_sun(env, True)
    return image.shape, env, projection, sun, rest


class SkyLoad:
    """read_sky(path) on a thread of its own, the window drawing on meanwhile (a 1000x1000 light
    probe takes seconds to make equirectangular; the window froze, undrawn, its panel silent);
    `done` once it has its `result` or its `error`. A daemon thread: a window closed while it reads
    does not wait for it, and what it reads then is dropped."""

    def __init__(self, path, start: bool = True):
        self.path = Path(path)
        self.result, self.error = None, None
        self.done = threading.Event()
        self.resumed = None  # (when the window last went on drawing after leaving it time: Viewer._pace_for_load)
        if start:
            threading.Thread(target=self.run, name=f"radiance sky load {self.path.name}", daemon=True).start()

    def run(self) -> None:
        try:
            self.result = read_sky(self.path)
        except Exception as exc:  # (said by the window's thread, Viewer._show_sky)
            self.error = exc
        except BaseException as exc:  # (raised on this thread, not the user's Ctrl-C: said as a failed read; it
            # ended the thread with a traceback, and the window said "cannot unpack non-iterable NoneType")
            self.error = UserError(f"{self.path.name}: its read stopped: {_why(exc)}")
        finally:
            self.done.set()


def _where(exc: BaseException) -> str:
    """Where an exception was raised: file:line of the innermost Python frame of its traceback."""
    import traceback

    tb = traceback.extract_tb(exc.__traceback__)
    return f"{Path(tb[-1].filename).name}:{tb[-1].lineno}" if tb else "?"


def _same_light(a, b) -> bool:
    """Two DirectionalLights (or None) with the same direction, irradiance and size."""
    if a is None or b is None:
        return a is b
    return bool(np.array_equal(np.asarray(a.direction), np.asarray(b.direction))
                and np.array_equal(np.asarray(a.irradiance), np.asarray(b.irradiance))
                and a.angular_diameter_deg == b.angular_diameter_deg)


class StepTimer:
    """The viewer's own work in one frame (the still view's refinement, the buffer view, the
    panel, the swap, ...), timed as the panel's pass table times the passes (Frame.timing): each
    part fenced with ctx.finish() and read on the CPU clock. Off: nothing is timed or fenced."""

    def __init__(self, ctx, on: bool):
        self.ctx, self.on = ctx, bool(on)
        self.rows: dict[str, float] = {}  # part -> seconds in this frame

    @contextmanager
    def part(self, name: str):
        t0 = time.perf_counter()
        try:
            yield
        finally:
            if self.on:
                self.ctx.finish()
                self.rows[name] = self.rows.get(name, 0.0) + time.perf_counter() - t0


# the panel's timing rows of the viewer's own work, in the frame's order (the passes come after
# PASSES_AFTER), and what each holds
STEP_ROWS = {
    "events": "events",
    "reload": "reload",
    "set-up": "set-up (settings, lights, view)",  # the render call less its passes and refinement
    "refine": "refine (mean, tone map)",
    "buffer view": "buffer view (to the window)",
    "probe": "pixel probe",
    "panel": "panel (this table)",
    "screenshot": "screenshot (read back, write)",
    "swap": "swap buffers",
}
PASSES_AFTER = "set-up"


class Viewer:
    """A window that renders `scene` with the frame pipeline under a live panel.

    Input arrives through the glfw callbacks (on_key, on_mouse_button, on_cursor, on_scroll,
    on_framebuffer_size), which tests may call directly; step() draws one frame.
    """

    def __init__(self, scene, settings, *, title: str | None = None, vsync: bool = True, save_dir=".",
                 visible: bool = True, render_scale: float = 1.0, refine: int = 0, watch: bool = True,
                 camera: dict | None = None):
        """`camera`: the command line's camera flags (cli.camera_overrides), which `scene` has
        already: a reload of it applies them again (another scene opened is without them)."""
        require_display()
        self._gl_error_said = False  # (_check_gl: said once a window)
        # the scene's files are watched and a settled change reloads it (app/watch.py)
        self.watch, self.watcher = bool(watch), None
        self.render_scale = float(render_scale)  # the frame is this fraction of the window, scaled up
        # a still view is refined: up to `refine` samples averaged (app/accumulate.py), then no more
        # rendering until something changes
        self.refine, self.refine_n, self._still_key, self.accum = int(refine), 0, None, None
        self._scene_text = None  # the panel's "Scene" section (app/info.py), made when first opened
        self._dropped_sky = None  # (the HDR file dropped on the window, whether its sun became the scene's, its projection)
        self.sky_load: SkyLoad | None = None  # a map dropped and being read, shown by the step after it is (load_sky)
        self._message_scrolled = None  # (the message its child was last scrolled to the top for)
        from imgui_bundle import imgui  # before glfw: pyglfw then loads imgui-bundle's libglfw

        import glfw

        self.imgui, self.glfw = imgui, glfw
        self.scene = scene
        # the scene-scaled settings as the command line gave them (None: the scene file's): another
        # scene opened goes back to them (a radius tuned in the panel was one scene's length)
        self._scene_settings = {name: getattr(settings, name) for name in SCENE_SETTINGS}
        # the command line's --camera-* and --fov, over the scene file's camera at each reload of
        # it (a reload showed the file's fov_y in place of a --fov, and R went to the file's view)
        self._camera_flags = dict(camera or {})
        self.save_dir = Path(save_dir)
        self.vsync = vsync
        self.window = None
        self.ctx = self.frame = self.bufview = self.shaders = None
        self._screen_copy = None  # (renderbuffer, framebuffer) read_screen copies the window into
        self._imgui_ready = self._imgui_glfw = self._imgui_gl = False
        self._ui_rect, self._ui_popup = None, False  # the panel's last window rectangle, popup open
        self._ui_letting_go: int | None = None  # panel frames since a left press outside it let an active item go
        self._glfw_errors: list[str] = []
        glfw.set_error_callback(self._on_glfw_error)
        if not glfw.init():
            raise UserError(f"cannot open a window ({self._glfw_error()}); use `radiance capture` for headless frames")
        try:
            self._open(settings, title or f"radiance - {scene.name}", visible)
        except BaseException:
            self.close()
            raise

    # -- setup -------------------------------------------------------------------------------
    def _on_glfw_error(self, code, description) -> None:
        text = description.decode(errors="replace") if isinstance(description, bytes) else str(description)
        self._glfw_errors.append(f"{text} (GLFW error {code:#x})")

    def _glfw_error(self) -> str:
        return self._glfw_errors[-1] if self._glfw_errors else "unknown GLFW error"

    def _open(self, settings, title: str, visible: bool) -> None:
        glfw, imgui = self.glfw, self.imgui
        from .context import create_context
        from .frame import Frame
        from .scene import DEFAULT_SUN
        from .shaders import ShaderLibrary

        glfw.window_hint(glfw.CONTEXT_VERSION_MAJOR, 4)
        glfw.window_hint(glfw.CONTEXT_VERSION_MINOR, 3)
        glfw.window_hint(glfw.OPENGL_PROFILE, glfw.OPENGL_CORE_PROFILE)
        glfw.window_hint(glfw.OPENGL_FORWARD_COMPAT, True)
        glfw.window_hint(glfw.VISIBLE, bool(visible))
        self.window = glfw.create_window(settings.width, settings.height, title, None, None)
        if not self.window:
            raise UserError(f"cannot create an OpenGL 4.3 core window ({self._glfw_error()}); "
                            "use `radiance capture` for headless frames")
        glfw.make_context_current(self.window)
        glfw.swap_interval(1 if self.vsync else 0)
        self.ctx = create_context(window=True)
        self.fb_size = tuple(glfw.get_framebuffer_size(self.window))
        self.panel_now = None  # the panel's rect (x, y, w, h) as last drawn, and the window size then
        self.minimised = self.fb_size[0] == 0 or self.fb_size[1] == 0
        self.iconified = False
        if not self.minimised:
            settings = settings.with_(**self._frame_size(self.fb_size))
        # the programs of every Frame this window shows, compiled once per variant (a reload or
        # another scene opened compiles none the last one had); released at close
        self.shaders = ShaderLibrary(self.ctx)
        self.frame = Frame(self.ctx, self.scene, settings, shaders=self.shaders)
        self.bufview = BufferView(self.ctx, self.shaders)
        self.probe, self.probe_on, self.probe_values = Probe(self.ctx), True, None  # values under the cursor
        self.false_colour, self.fc_fixed = False, None  # the buffer view's false colour; its fixed (lo, hi)
        self.fc_unit = None  # the unit the range was fixed in (a buffer of another unit: automatic again)
        if self.scene.source is not None:
            from .watch import FileWatcher, scene_files

            self.watcher = FileWatcher(scene_files(self.scene.source, missing=True))
        self.renderer = self.ctx.info.get("GL_RENDERER", "?")

        lo, hi = self.frame.gpu.bounds
        self.controller = CameraController(self.scene.camera, (lo + hi) / 2, float(np.linalg.norm(hi - lo)) / 2)
        self._sun_home = self.scene.sun
        if self._sun_home is not None:
            self._set_sun_controls(self._sun_home)
        else:  # no sun in the scene: the sliders start from the default sun, switched off
            self._set_sun_controls(DEFAULT_SUN)
            self.sun_intensity = 0.0

        # panel state
        self.view = "display"
        self.time_passes = True
        self._step_timer, self.step_timings = None, None  # the frame being drawn's parts; the last drawn's rows
        self.pending: dict = {}
        self._good_settings = None  # the settings of the last frame drawn (a failed change goes back to them)
        self.message, self.message_is_error = "", False
        self._failed_sections: dict[str, tuple] = {}  # panel section -> (_panel_state(), frame, line) when it raised
        self.frame_times: deque[float] = deque(maxlen=PLOT_FRAMES)
        # beside frame_times: whether it is left out of the FPS and plot (it compiled shaders, loaded
        # a file or was paced while a map loaded)
        self.frames_left_out: deque[bool] = deque(maxlen=PLOT_FRAMES)
        self._drawn_frame = None  # the Frame the last step drew
        self._loads = 0  # scene and sky files loaded, or tried (a frame in which one was: left out of the plot)
        self._start_record()
        self._scene_since = 0  # the index of the shown scene's first frame (another opened: the exit line's mean is its)
        self.sim_time = 0.0
        self._last_start = None
        self.want_screenshot: Path | None = None  # F12's file, written after the next frame
        self.recording: CameraPath | None = None
        self._record_t = 0.0
        self.replay: CameraPath | None = None
        self.replay_clock = 0.0
        self.replay_fixed: tuple[int, int] | None = None  # (frame index, frames) with --frames
        self.last_pixels: np.ndarray | None = None
        self.cursor = None
        self.cursor_inside = True  # (glfw reports no positions outside the window: the last one stays)
        self.drag = None  # "look" / "orbit" while a button held outside the panel
        self._key_actions = {
            glfw.KEY_W: "forward", glfw.KEY_S: "back", glfw.KEY_A: "left", glfw.KEY_D: "right",
            glfw.KEY_Q: "up", glfw.KEY_E: "down", glfw.KEY_LEFT_SHIFT: "fast", glfw.KEY_RIGHT_SHIFT: "fast",
        }

        # our callbacks first: imgui's backend installs its own and chains to these
        w = self.window
        glfw.set_key_callback(w, self.on_key)
        glfw.set_mouse_button_callback(w, self.on_mouse_button)
        glfw.set_cursor_pos_callback(w, self.on_cursor)
        glfw.set_cursor_enter_callback(w, self.on_cursor_enter)
        glfw.set_scroll_callback(w, self.on_scroll)
        glfw.set_framebuffer_size_callback(w, self.on_framebuffer_size)
        glfw.set_window_focus_callback(w, self.on_focus)
        glfw.set_drop_callback(w, self.on_drop)
        glfw.set_window_iconify_callback(w, self.on_iconify)
        imgui.create_context()
        self._imgui_ready = True
        io = imgui.get_io()
        io.set_ini_filename(None)  # no imgui.ini in the user's directory
        imgui.style_colors_dark()
        address = ctypes.cast(self.window, ctypes.c_void_p).value
        if not imgui.backends.glfw_init_for_opengl(address, True):
            raise RuntimeError("imgui glfw backend did not initialise")
        self._imgui_glfw = True
        if not imgui.backends.opengl3_init("#version 430"):
            raise RuntimeError("imgui opengl3 backend did not initialise")
        self._imgui_gl = True

    def _frame_size(self, fb_size) -> dict:
        """The frame's size for a window of fb_size: render_scale of it, within the settings' IMAGE_SIZE."""
        lo, hi = IMAGE_SIZE
        w, h = (max(int(round(v * self.render_scale)), 1) for v in fb_size)
        return {"width": min(max(w, lo), hi), "height": min(max(h, lo), hi)}

    def _in_range(self, what: str, value, bounds) -> bool:
        """Whether value lies in bounds (lo, hi); if not (typed into a slider with Ctrl+click,
        which does not clamp), it is refused in one line, as the settings' own checks are."""
        why = out_of_range(value, bounds)
        if why is not None:
            self._say(f"{what}: {why}", error=True)
        return why is None

    def set_refine(self, n: int) -> None:
        """Average up to n samples of a still view (--refine); a value outside REFINE_RANGE is
        refused in one line."""
        if self._in_range("refine", int(n), REFINE_RANGE):
            self.refine = int(n)

    def set_render_scale(self, scale: float) -> None:
        """Render at `scale` x the window's size from the next frame on; a value outside
        RENDER_SCALE is refused in one line (it used to be clamped without a word)."""
        if not self._in_range("render scale", float(scale), RENDER_SCALE):
            return
        self.render_scale = float(scale)
        if not self.minimised:
            self.request(**self._frame_size(self.fb_size))

    def _set_sun_controls(self, sun) -> None:
        d = np.asarray(sun.direction, np.float64)
        d = d / max(np.linalg.norm(d), 1e-12)
        e = np.asarray(sun.irradiance, np.float64)
        peak = float(e.max()) if e.size else 0.0
        self.sun_colour = e / peak if peak > 0 else np.ones(3)
        self.sun_intensity = peak  # W/m^2 in the brightest channel
        self.sun_max = max(4.0 * peak, 10.0)
        self.sun_elevation = math.degrees(math.asin(max(-1.0, min(1.0, d[1]))))
        self.sun_size = float(getattr(sun, "angular_diameter_deg", 0.0))  # degrees: soft shadows when > 0
        self.sun_azimuth = math.degrees(math.atan2(d[2], d[0]))  # from +x toward +z

    def _apply_sun(self) -> None:
        from .scene import DirectionalLight

        e, a = math.radians(self.sun_elevation), math.radians(self.sun_azimuth)
        d = np.array([math.cos(e) * math.cos(a), math.sin(e), math.cos(e) * math.sin(a)])
        self.frame.set_sun(DirectionalLight(d, self.sun_colour * self.sun_intensity, float(self.sun_size)))  # (re-makes a model sky)

    @property
    def settings(self):
        return self.frame.settings

    def request(self, **changes) -> None:
        """Ask for new settings values; they are validated and take effect on the next frame."""
        self.pending.update(changes)

    def _apply_pending(self) -> None:
        if not self.pending:
            return
        changes, self.pending = self.pending, {}
        try:
            new = self.settings.with_(**changes)
        except UserError as exc:
            # the refused value alone is not applied: the others asked for in the same frame (the
            # window's new size above all) are, each as it validates (the whole lot used to be
            # dropped, and the frame kept its old size in the resized window)
            self._say(str(exc), error=True)
            new = self.settings
            for name, value in changes.items():
                try:
                    new = new.with_(**{name: value})
                except UserError:
                    pass
        if new != self.settings:
            self.frame.update(new)

    def _say(self, text: str, error: bool = False) -> None:
        from .scene import printable  # (the panel's line and stderr's: a file's name with a newline broke them)

        text = printable(text)
        self.message, self.message_is_error = text, error
        if error:
            print(f"radiance view: {text}", file=sys.stderr)

    # -- input -------------------------------------------------------------------------------
    def _ui_wants(self, what: str) -> bool:
        """Whether the panel takes this input. The mouse: where the cursor is now against the
        panel's last rectangle (imgui's own flag is a frame old, and at a few FPS a move and a
        click often arrive in one frame), or any open popup (a click outside closes it)."""
        if not self._imgui_ready:
            return False
        if what == "keyboard":
            # the item active as the last frame's panel ended (a text field, a slider held), not
            # imgui's want_capture_keyboard: that is set in new_frame, a frame old both ways (a
            # slider Ctrl+clicked in the last frame is a text field now while it said the keys were
            # free; a field a click let go in the last frame still had it say they were taken, and
            # the W pressed next was lost). Nothing else takes keys here: no modal windows, no
            # keyboard navigation. A left press outside the panel since lets the field go as imgui
            # reads it, before the keys after it (its input queue trickles them a frame later),
            # so those keys are the camera's already.
            return self._ui_letting_go is None and bool(self.imgui.is_any_item_active())
        if self._ui_popup:
            return True
        if self._ui_rect is None or self.window is None:
            return False
        x, y = self.cursor if self.cursor is not None else self.glfw.get_cursor_pos(self.window)
        rx, ry, rw, rh = self._ui_rect
        return rx <= x < rx + rw and ry <= y < ry + rh

    def on_key(self, window, key, scancode, action, mods) -> None:
        glfw = self.glfw
        if action == glfw.RELEASE:
            if key in self._key_actions:
                self.controller.release(self._key_actions[key])
            return
        if action != glfw.PRESS or self._ui_wants("keyboard"):
            return
        if key == glfw.KEY_ESCAPE:
            glfw.set_window_should_close(self.window, True)
        elif key == glfw.KEY_TAB:
            self.controller.toggle_mode()
            self.drag = None
        elif key == glfw.KEY_R:
            self.controller.reset()
        elif key == glfw.KEY_P:
            self.toggle_recording()
        elif key == glfw.KEY_F12:
            self.screenshot()
        elif key == glfw.KEY_F11:
            self.save_hdr()
        elif key == glfw.KEY_F5:
            self.reload()
        elif key == glfw.KEY_C:
            self.copy_camera()
        elif key in self._key_actions:
            self.controller.press(self._key_actions[key])

    def on_mouse_button(self, window, button, action, mods) -> None:
        glfw = self.glfw
        if action == glfw.RELEASE:
            self.drag = None
            return
        if self._ui_wants("mouse"):
            # a press on the panel may make a field active again (a click out, then into a field, in
            # one poll): the keys after it are the panel's until its frame says otherwise
            self._ui_letting_go = None
            return
        if button == glfw.MOUSE_BUTTON_LEFT and self._imgui_ready and self.imgui.is_any_item_active():
            self._ui_letting_go = 0  # a text field this click lets go in imgui's next frame or the one after
        if button == glfw.MOUSE_BUTTON_RIGHT and self.controller.mode == FLY:
            self.drag = "look"
        elif button == glfw.MOUSE_BUTTON_LEFT and self.controller.mode == ORBIT:
            self.drag = "orbit"
        if self.cursor is None:  # no motion seen yet: drags measure from here
            self.cursor = tuple(self.glfw.get_cursor_pos(self.window))

    def on_cursor(self, window, x, y) -> None:
        if self.cursor is not None and self.drag is not None:
            dx, dy = x - self.cursor[0], y - self.cursor[1]
            if self.drag == "look":
                self.controller.look(dx, dy)
            else:
                self.controller.orbit(dx, dy)
        self.cursor = (x, y)

    def on_cursor_enter(self, window, entered) -> None:
        self.cursor_inside = bool(entered)

    def on_scroll(self, window, dx, dy) -> None:
        if not self._ui_wants("mouse"):
            self.controller.scroll(dy)

    def on_focus(self, window, focused) -> None:
        if not focused:
            self.controller.release_all()  # a key released in another window never reaches us
            self.drag = None

    def on_framebuffer_size(self, window, width, height) -> None:
        self.handle_resize(width, height)

    def on_iconify(self, window, iconified) -> None:
        """Iconified (on X11 the framebuffer keeps its size): no drawing until restored."""
        self.iconified = bool(iconified)

    def handle_resize(self, width: int, height: int) -> None:
        """A new framebuffer size; 0 in either (minimised) keeps the targets and pauses drawing."""
        self.fb_size = (int(width), int(height))
        self.minimised = self.fb_size[0] <= 0 or self.fb_size[1] <= 0
        if not self.minimised:
            self.request(**self._frame_size(self.fb_size))

    # -- actions -----------------------------------------------------------------------------
    def _stamp(self) -> str:
        return datetime.now().strftime("%Y%m%d-%H%M%S")

    def new_file(self, what: str, prefix: str, suffix: str, failed: str = "") -> Path | None:
        """A file name in --save-dir for a save the user asked for, checked before any work:
        PREFIX-SCENE-YYYYmmdd-HHMMSS.SUFFIX, with -2, -3 ... after it when that second already has
        one (a second F12 must not replace the first). None, said in one line (`failed` after
        it), when it cannot be written there (outputs.check_file)."""
        path = self._free_path(self.save_dir, prefix, suffix)
        try:
            outputs.check_file(path)
        except UserError as exc:
            self._say(f"{what} not saved: {exc}{failed}", error=True)
            return None
        return path

    def _free_path(self, directory: Path, prefix: str, suffix: str) -> Path:
        """DIRECTORY/PREFIX-SCENE-YYYYmmdd-HHMMSS.SUFFIX, with -2, -3 ... when taken."""
        base = f"{prefix}-{_file_part(self.scene.name)}-{self._stamp()}"
        path, n = directory / f"{base}{suffix}", 1
        while path.exists():
            n += 1
            path = directory / f"{base}-{n}{suffix}"
        return path

    @staticmethod
    def _write(path: Path, write) -> None:
        """write(temporary path), renamed onto `path` when complete; a failure is a UserError."""
        with outputs.Outputs() as outs, outs.writing(path) as tmp:
            write(tmp)

    def write_file(self, what: str, path: Path, write, failed: str = "") -> Path | None:
        """write(temporary path) writes `what`; the file is renamed onto `path` when complete
        (outputs.Outputs, as `radiance capture` writes). An OS error (disk full, the directory
        gone) is one line in the panel and on stderr, and nothing is left behind. A warning while
        it writes (NaN or inf pixels kept in an HDR file: images.warn_non_finite's) is said in the
        same line, as an error, not on stderr alone behind the window. The path, or None."""
        try:
            with thread_warnings() as caught:
                self._write(path, write)
        except UserError as exc:
            self._say(f"{what} not saved: {exc}{failed}", error=True)
            return None
        note = f"; {_counted(len(caught), 'warning')}: {caught[0].message}" if caught else ""
        self._say(f"saved {path}{note}", error=bool(caught))
        return path

    def screenshot(self) -> None:
        """F12: the window, panel included, as PNG in --save-dir after the next frame is drawn."""
        path = self.new_file("screenshot", "radiance", ".png")
        if path is not None:
            self.want_screenshot = path

    def shown_radiance(self) -> np.ndarray:
        """The linear radiance (H, W, 3) of what the window shows: a still view's mean of its
        samples while it refines, else the frame's."""
        if self.accum is not None and self.refine >= 2 and self.refine_n > 1 and self.accum.count > 1:
            return self.accum.mean()
        return self.frame.hdr()

    def save_hdr(self) -> Path | None:
        """F11: the shown linear radiance as OpenEXR in --save-dir (the frame's size, no panel),
        with the frame's buffers as further layers (as `capture --aovs` writes them; those are
        the last sample's while a still view refines, the default RGB its mean). The file, or
        None when it could not be written (said in one line)."""
        from .capture import aov_layers
        from .images import write_exr_layers

        out = self.new_file("HDR image", "radiance", ".exr")
        if out is None:
            return None
        layers = aov_layers(self.frame)
        layers[""] = self.shown_radiance()
        return self.write_file("HDR image", out, lambda tmp: write_exr_layers(tmp, layers))

    def toggle_recording(self) -> Path | None:
        """P: start recording the camera path, or stop and save it; returns the file when saved.
        A path that cannot be saved stays recorded (the next P tries again)."""
        if self.recording is None:
            self.recording = CameraPath(scene=self.scene.name)
            self._record_t = 0.0
            self._say("recording camera path (P stops)")
            return None
        path = self.recording
        if len(path) == 0:
            self.recording = None
            self._say("camera path empty: nothing saved")
            return None
        failed = f"; still recording ({_counted(len(path), 'pose')}), P saves again"
        out = self.new_file("camera path", "camera-path", ".json", failed)
        if out is None or self.write_file("camera path", out, path.save, failed) is None:
            return None
        self.recording = None
        self._say(f"saved {out} ({_counted(len(path), 'pose')}, {path.duration:.1f} s)")
        return out

    def save_recording_at_close(self, when: str = "at close") -> str | None:
        """The camera path still being recorded when the viewer closes (or opens another scene), saved: into --save-dir,
        or where that fails (the directory gone, the disk full) into the current directory, else
        the temporary directory, said in one line on stderr that names the file. None when saved
        (or nothing was recording), else the one line that says it was lost and why."""
        import tempfile

        path = self.recording
        if path is None or len(path) == 0:
            self.recording = None
            return None
        tried, seen = [], set()
        for directory in (self.save_dir, Path.cwd(), Path(tempfile.gettempdir())):
            if directory.resolve() in seen:
                continue
            seen.add(directory.resolve())
            out = self._free_path(directory, "camera-path", ".json")
            try:
                outputs.check_file(out)
                self._write(out, path.save)
            except UserError as exc:
                tried.append(str(exc))
                continue
            self.recording = None
            poses = f"{_counted(len(path), 'pose')}, {path.duration:.1f} s"
            if tried:
                self._say(f"camera path not saved: {tried[0]}; saved {out} instead ({poses})", error=True)
            else:
                self._say(f"saved {out} ({poses})")
            return None
        return f"camera path of {_counted(len(path), 'pose')} lost {when}: " + "; ".join(tried)

    def _check_gl(self) -> None:
        """glGetError after the buffer view, the probe and the panel (the frame checks its own
        passes, Frame._check_gl; what these draw after it would be cleared unread by the next
        frame): said once a window, as a GLErrorWarning."""
        self._gl_error_said = say_gl_error(self.ctx, "while the window's buffer view or panel was drawn",
                                           self._gl_error_said)

    def read_screen(self) -> np.ndarray:
        """The window's back buffer as (H, W, 3) uint8, top row first. Copied into a framebuffer
        of its own and read there: moderngl's read of the window's framebuffer asks for its
        GL_COLOR_ATTACHMENT0, which the window's has not got (GL_INVALID_OPERATION, read right
        all the same; the next render cleared it unsaid, but after a still view's last sample no
        render comes, and the next frame said it while its buffer view or panel was drawn)."""
        w, h = self.fb_size
        fbo = self._screen_copy_fbo()
        self.ctx.copy_framebuffer(fbo, self.ctx.screen)
        data = fbo.read(components=3, alignment=1)
        return np.frombuffer(data, np.uint8).reshape(h, w, 3)[::-1].copy()

    def _screen_copy_fbo(self):
        """The framebuffer read_screen copies the window into, of its size: kept from one read to
        the next (a --screenshot run reads every frame; one was made and released each read),
        made again when the window's size changed, released with the viewer (close)."""
        if self._screen_copy is not None and tuple(self._screen_copy[1].size) != tuple(self.fb_size):
            self._release_screen_copy()
        if self._screen_copy is None:
            from .passes.base import released_on_error

            with released_on_error(self.ctx) as made:
                rb = made(self.ctx.renderbuffer(tuple(self.fb_size), 4))
                self._screen_copy = (rb, made(self.ctx.framebuffer([rb])))
        return self._screen_copy[1]

    def _release_screen_copy(self) -> None:
        from .passes.base import release_gl

        if self._screen_copy is not None:
            rb, fbo = self._screen_copy
            self._screen_copy = None
            release_gl(self.ctx, fbo)
            rb.release()

    def _camera(self, dt: float):
        if self.replay is not None:
            if self.replay_fixed is not None:
                i, n = self.replay_fixed
                t = self.replay.duration * (i / (n - 1) if n > 1 else 1.0)
            else:
                t = self.replay_clock
                self.replay_clock += dt
            cam = self.replay.at(t)
            self.controller.set_pose(cam.position, cam.target)
            return cam
        self.controller.update(dt)
        return self.controller.camera()

    def copy_camera(self) -> str:
        """C: the command that captures this view as the window shows it (the scene as
        scene_argument gives it: a built-in's name, else its file; the camera's flags, every
        setting that differs from the defaults), to the clipboard and stdout, with the scene
        file's [camera] table for the view. Returns the command."""
        import shlex

        from .cli import camera_flags, coordinate, settings_flags
        from .scene import scene_argument

        cam = self.controller.camera()
        flags, unflagged = settings_flags(self.settings)
        source = scene_argument(self.scene)
        command = " ".join(["radiance", "capture", shlex.quote(source), "--out", shlex.quote(f"{self.scene.name}.png"),
                            camera_flags(cam), *(shlex.quote(f) for f in flags)])
        self.glfw.set_clipboard_string(self.window, command)

        def vec(v):
            return "[" + ", ".join(f"{float(x):.6g}" for x in v) + "]"

        def place(v):  # (the camera's: to 1e-4 m, as its flags, in a scene far out too)
            return "[" + ", ".join(coordinate(x) for x in v) + "]"

        print(f"{command}\n[camera]\nposition = {place(cam.position)}\ntarget = {place(cam.target)}\n"
              f"up = {place(cam.up)}\nfov_y = {float(cam.fov_y):.6g}")
        if unflagged:
            print(f"(set in the panel, no flag for them: {', '.join(unflagged)})")
        sun = self.frame.scene.sun
        sun_moved = sun is not None and not _same_light(sun, self._sun_home)
        if self._dropped_sky is not None:  # scene data too: a [sky] table (capture would render the file's sky)
            path, its_sun, projection = self._dropped_sky
            print(f"(the sky is the map dropped on the window: [sky]\nenvmap = {json.dumps(str(path))}\n"
                  + ("projection = \"angular\"\n" if projection == "angular" else "")
                  + f"dome_lights = {self.frame.scene.sky.dome_lights}"
                  + ("\nsun_from_envmap = true\nin the scene file, without its [sun])" if its_sun else "\nin the scene file)"))
            if its_sun and sun_moved:  # (its [sun] table too made a file the loader refuses: one or the other)
                print("(the sun changed in the panel has no table beside sun_from_envmap: the capture has the map's sun)")
                sun_moved = False
        if sun_moved:  # scene data: a [sun] table, not a flag
            print(f"(the sun was changed in the panel: [sun]\ndirection = {vec(sun.direction)}\n"
                  f"irradiance = {vec(sun.irradiance)}\nangular_diameter_deg = {sun.angular_diameter_deg:.6g})")
        self._say("capture command copied (stdout also has the view's [camera] table)")
        return command

    def false_colour_source(self) -> dict | None:
        """What the false-colour view shows for the chosen buffer: the display's radiance (a still
        view's refined mean) in cd/m^2, an irradiance in lux, another float colour buffer as 683 Y;
        None for buffers that are not linear colour (normals, depths, masks)."""
        name = self.view if self.view in self.frame.tex else "display"
        if name == "display":
            mean = self.accum.tex if (self.accum is not None and self.refine_n > 1 and self.accum.tex is not None) else None
            tex, unit = (mean if mean is not None and mean.size == self.frame.tex["radiance"].size
                         else self.frame.tex["radiance"]), "cd/m^2"
        else:
            tex = self.frame.tex[name]
            if view_spec(name, tex)["mode"] != 3:
                return None
            unit = "lux" if name.startswith("e_") or "irradiance" in name else "cd/m^2" if "radiance" in name else "683 Y"
        if self.fc_fixed is not None and self.fc_unit not in (None, unit):
            # a range fixed in cd/m^2 over a buffer in lux (or the reverse) was shown on numbers of
            # another quantity; buffers of one unit (e_direct, e_indirect) keep it, to compare them
            self._say(f"the false-colour range fixed at {self.fc_fixed[0]:.3g} .. {self.fc_fixed[1]:.3g} "
                      f"{self.fc_unit} is not one of {name} ({unit}): automatic again")
            self.fc_fixed = self.fc_unit = None
        return {"source": tex, "scale": LUMENS_PER_WATT, "range": self.fc_fixed, "unit": unit}

    def unlit_note(self) -> str | None:
        """Why the picture is black when nothing lights the surfaces in the frame last drawn (no
        sun or one of 0 W/m^2, no dome lights, spots, point lights or area-light samples), and
        what lights it; None when something does."""
        f = self.frame
        if f.frame_index == 0 or f.dir_lights or f.spots:
            return None
        return ("nothing lights the surfaces (no sun, dome lights, spots, point or area lights): "
                "raise the sun's W/m^2 under Lights, or give the scene a light")

    # -- pixel probe -------------------------------------------------------------------------
    def probe_pixel(self, cursor=None) -> dict | None:
        """The shown buffer's texel under the cursor (window coordinates; default: where the
        cursor is) and, for buffers of the frame's size, the frame's values there with their
        units: {"pixel": (x, y from the top left), "size": (w, h), "rows": [(label, values, unit)]}.
        None when the cursor is off the picture or over the panel."""
        if self.window is None or self.drag is not None:
            return None
        if cursor is None:
            # off the window the last position glfw gave stays: the probe read that pixel on as if
            # the cursor were there
            if self._ui_wants("mouse") or not self.cursor_inside:
                return None
            cursor = self.cursor if self.cursor is not None else self.glfw.get_cursor_pos(self.window)
        name = self.view if self.view in self.frame.tex else "display"
        tex = self.frame.tex[name]
        texel = window_to_texel(cursor, self.glfw.get_window_size(self.window), self.fb_size, tex.size)
        if texel is None:
            return None
        x, y = texel
        rows = []
        if name == "display":
            v = self.probe.read(tex, x, y)
            rows.append(("display (sRGB)", None if v is None else np.round(v[:3] * 255.0), "/255"))
        elif name not in {n for n, *_ in FRAME_VALUES}:
            idle = self.frame.unwritten().get(name)  # an earlier frame's texel: not read as current
            rows.append((name, np.zeros(0), f"not written this frame: {idle}") if idle else
                        (name, self.probe.read(tex, x, y), ""))
        rows = [r for r in rows if r[1] is not None]
        if tex.size == tuple(self.frame.size):
            mean = self.accum.tex if (self.accum is not None and self.refine_n > 1 and self.accum.tex is not None) else None
            if mean is not None and mean.size == tex.size:
                v = self.probe.read(mean, x, y)
                if v is not None:
                    rows.append((f"radiance, mean of {self.refine_n}", v[:3], "W/sr/m^2"))
            # the indirect light and the obscurance as the composite takes them (a 1 x 1 black or
            # white stand-in when they are off)
            used = {"e_indirect": self.frame.indirect_texture(), "obscurance_final": self.frame.obscurance_texture()}
            for buf, label, unit, n in FRAME_VALUES:
                src = used.get(buf, self.frame.tex.get(buf))
                if src is None or src.size not in (tex.size, (1, 1)):
                    continue
                v = self.probe.read(src, *((x, y) if src.size == tex.size else (0, 0)))
                if v is None:
                    continue
                if buf == "gbuf_position":
                    if v[3] <= 0.0:  # nothing drawn here: the sky
                        rows.append(("position", np.zeros(0), "sky (no surface)"))
                        continue
                    rows.append(("view depth", v[3:4], "m"))
                rows.append((label, v[:n], unit))
        got = {label: v for label, v, _ in rows}
        if "radiance" in got:  # the photometric equivalents at 683 lm/W
            rows.append(("luminance", np.array([float(to_photometric(got["radiance"]))]), "cd/m^2"))
        if {"E direct", "E indirect", "obscurance A", "albedo"} <= set(got):
            occ = self.probe.read(self.frame.tex["gbuf_albedo"], x, y)  # .a: baked occlusion of the indirect light
            e = got["E direct"] + float(got["obscurance A"][0]) * float(occ[3]) * got["E indirect"]
            rows.append(("illuminance", np.array([float(to_photometric(e))]), "lux"))
        return {"pixel": (x, tex.size[1] - 1 - y), "size": tuple(tex.size), "buffer": name, "rows": rows}

    # -- reload ------------------------------------------------------------------------------
    def reload(self) -> bool:
        """Load the scene from its file again (F5, or its files changed) and render it from the
        next frame on, keeping the camera's pose (the field of view is the file's, or --fov's; R
        goes to the file's camera under the command line's --camera-* and --fov), the settings,
        a fixed false-colour range and, unless the file's sun changed, the sun controls. A file that does not load leaves the shown scene as it was and says why
        in the panel (red) and on stdout. True when the new scene is shown."""
        if self.scene.source is None:
            self._say("this scene has no file to reload", error=True)
            return False
        return self._swap_scene(self.scene.source, keep_view=True)

    def open_scene(self, path) -> bool:
        """Show another scene (a file dropped on the window): its camera, its sun; the settings
        stay but SCENE_SETTINGS, which go back to the command line's (one asked for in the old
        scene's panel and not applied yet is dropped). A camera path being replayed stops (its
        poses are the old scene's), and one being recorded is saved. The panel's FPS and plot
        start over, a fixed false-colour range goes back to the automatic one, the animation
        clock to 0. A file that does not load leaves the shown scene as it was and says why. A map
        dropped and still loading is dropped (it was for the last scene; a built-in scene opened in
        the panel got it as its sky after it opened)."""
        stale, self.sky_load = self.sky_load, None
        opened = self._swap_scene(Path(path), keep_view=False)
        if stale is not None:
            self._say(f"{self.message}; the sky {stale.path.name} still loading was dropped", error=self.message_is_error)
        return opened

    def on_drop(self, window, paths) -> None:
        """A scene or mesh file opens; an HDR image (.hdr, .exr, .pfm, .npy) becomes the sky, read
        off the window's thread (load_sky)."""
        from .images import HDR_SUFFIXES, LDR_IMAGE_SUFFIXES

        if paths:
            if len(paths) > 1:
                self._say(f"{len(paths)} files dropped: opening the first, {Path(paths[0]).name}")
            # a PNG or JPEG is refused as the scene loader refuses it as a [sky] envmap, in its words
            # (it was "unknown scene type": as if images were not understood)
            if Path(paths[0]).suffix.lower() in HDR_SUFFIXES + LDR_IMAGE_SUFFIXES:
                self.load_sky(paths[0])
                return
            if self.open_scene(paths[0]) and self.want_screenshot is not None:  # (a map still loading dropped)
                # F12 before the drop in this frame's events (glfw calls both while it polls, before
                # the frame is drawn): the frame it is taken after is the new scene's, and so is its
                # name (it was the old one's; a scene opened in the panel's list opens after the
                # frame is drawn, the old scene's)
                self.want_screenshot = self._free_path(self.want_screenshot.parent, "radiance", ".png")

    def load_sky(self, path) -> SkyLoad:
        """A map dropped on the window: read and made the sky's map off the window's thread
        (SkyLoad), the window drawing on and its line saying `loading NAME ...`; the step after it
        is read shows it as use_sky does (Frame and upload here, on the window's thread), or says
        why not. A map dropped while another still loads takes its place (the other's result is
        dropped), and so does a scene dropped."""
        stale, self.sky_load = self.sky_load, SkyLoad(path)
        self._say(f"loading {self.sky_load.path.name} ..."
                  + (f" (in place of {stale.path.name}, still loading)" if stale is not None else ""))
        return self.sky_load

    def _pace_for_load(self) -> None:
        """A frame while a map loads: SKY_LOAD_PAUSE s at least left to its thread, and frames at
        most SKY_LOAD_FPS a second (drawn at full pace they took the GIL and the cores from it)."""
        resumed = self.sky_load.resumed
        pause = SKY_LOAD_PAUSE
        if resumed is not None:  # (and until 1 / SKY_LOAD_FPS s after the last frame went on)
            pause = max(pause, resumed + 1.0 / SKY_LOAD_FPS - time.perf_counter())
        time.sleep(pause)
        self.sky_load.resumed = time.perf_counter()

    def _sky_loaded(self) -> None:
        """Show the map load_sky read (step, once it is read), or say why not."""
        load, self.sky_load = self.sky_load, None
        self._show_sky(load)

    def use_sky(self, path) -> bool:
        """Light the scene with an environment map, read here and now (an HDR file dropped on the
        window is read off its thread, load_sky, and then shown as here): its distinct sun, if it
        has one, becomes the scene's sun (app/lights.extract_sun) in place of the scene's; the
        dome keeps its K. Not written to the scene's file: a reload goes back to the file's sky.
        A file that is no map leaves the sky as it was and says why."""
        load = SkyLoad(path, start=False)
        load.run()
        return self._show_sky(load)

    def _show_sky(self, load: SkyLoad) -> bool:
        """The sky of a map read (SkyLoad), shown from the next frame on (use_sky), or why not."""
        import dataclasses

        from .frame import Frame
        from .scene import Sky

        path = load.path
        self._loads += 1
        try:
            if load.error is not None:
                raise load.error
            shape, env, projection, sun, rest = load.result
            old = self.scene.sky
            sky = Sky(None, rest if sun is not None else env, 1.0, old.dome_lights if old is not None else 32, True,
                      source_envmap=env if sun is not None else None, projection=projection)
            scene = dataclasses.replace(self.scene, sky=sky, sun=sun if sun is not None else self.scene.sun)
            frame = self._first_render(Frame(self.ctx, scene, self.settings, shaders=self.shaders))
        except Exception as exc:
            self._say(f"sky not changed: {_why(exc)}", error=True)
            return False
        self._show(frame, scene)
        self._dropped_sky = (path.resolve(), sun is not None, projection)
        if sun is not None:
            self._sun_home = sun
            self._set_sun_controls(sun)
        note = "" if sun is None else (f"; its sun ({sun.angular_diameter_deg:.2g} deg, "
                                       f"{float(to_photometric(sun.irradiance)):.3g} lux) is the sun")
        size = f"{env.shape[1]}x{env.shape[0]}"
        if projection == "angular":
            size = f"{shape[1]}x{shape[0]} angular light probe, made {size} equirectangular"
        self._say(f"sky: {path.name} ({size}){note}")
        return True

    @staticmethod
    def _first_render(frame):
        """`frame` after one render: the shader variants a scene needs (its cut-outs, normal maps,
        area lights, ...) compile there, and one that does not must fail the open or reload (the
        last good scene staying) rather than the next frame drawn."""
        try:
            frame.render()
        except BaseException:
            frame.release()
            raise
        return frame

    def _show(self, frame, scene) -> None:
        """Render `scene` with `frame` from the next frame on; the old frame and a still view's
        mean are released."""
        if self.accum is not None:
            self.accum.release()
            self.accum = None
        self.frame.release()
        self.frame, self.scene = frame, scene
        self.bufview.reload()  # (view_buffer.frag as it reads now, as the new frame's shaders)
        self._scene_text, self._still_key, self.refine_n = None, None, 0

    def _swap_scene(self, source: Path, keep_view: bool) -> bool:
        from .cli import with_camera
        from .frame import Frame
        from .scene import load_scene
        from .watch import FileWatcher, scene_files, stamps

        verb = "reload" if keep_view else "open"
        self._loads += 1
        t0 = time.perf_counter()
        # the files and their stamps before they are read: one saved again while the scene loads
        # (a second save, an exporter's next file) reloads it once more (it was taken as loaded)
        files = scene_files(source, missing=True)
        before = stamps(files)
        settings = self.settings if keep_view else self.settings.with_(**self._scene_settings)
        try:
            with thread_warnings() as caught:  # (not a map's read meanwhile on its thread: SkyLoad)
                scene = with_camera(load_scene(source), self._camera_flags if keep_view else {})
                frame = self._first_render(Frame(self.ctx, scene, settings, shaders=self.shaders))
        except Exception as exc:  # (a viewer that a bad edit closes would lose the user's view)
            if keep_view and self.watcher is not None:  # keep watching the last good scene's files, and the file's
                # (those it names that are not there too: a mesh named before it is exported reloads when it appears)
                self.watcher.watch(dict.fromkeys([*self.watcher.files, *files]), before)
            self._say(f"{verb} failed, the last good scene stays: {_why(exc)}", error=True)
            return False
        recorded = None
        if not keep_view and self.recording is not None:
            # a path being recorded is the old scene's: saved as it is (named after it, with its
            # poses alone) before the new scene's poses join it under the old name
            empty = len(self.recording) == 0
            lost = self.save_recording_at_close(when=f"as {source.name} opened")
            self.recording = None  # (a path lost is said so; the new scene's are not added to it)
            said = "empty, nothing saved" if empty else (lost or self.message)
            # (saved elsewhere than --save-dir: said so in red, on stderr already; red in the open's line too)
            recorded = (f"; the camera path being recorded stopped: {said}", lost is not None, not empty and self.message_is_error)
        replayed = ""
        if not keep_view and self.replay is not None:
            # a path replayed is the old scene's poses: it drove the new scene's camera (and a
            # real-time replay's end closed the window on it); the new scene gets its own camera
            # (a reload keeps the replay: the same scene file, the path still fits it)
            was = self.replay
            self.replay, self.replay_fixed = None, None
            replayed = (f"; the camera path replay stopped ({was.duration:.1f} s"
                        f"{f', recorded in {was.scene}' if was.scene else ''})")
        reset = scene_settings_text(self.settings, settings, _scene_values(frame))
        fixed = ""
        if not keep_view:
            # the old scene's: its frame times (the FPS and its plot start over; the open's frame,
            # which loaded the scene, is left out of them as a frame that compiled shaders), the
            # false-colour range fixed for its luminances (the new scene's were shown saturated or
            # black on it; a reload keeps it: the same scene, an edit compared on one scale), a
            # SCENE_SETTINGS change asked for in its panel and not yet applied, its animation clock
            self.frame_times.clear()
            self.frames_left_out.clear()
            if self.fc_fixed is not None:
                fixed = (f"; the false-colour range fixed at {self.fc_fixed[0]:.3g} .. {self.fc_fixed[1]:.3g} "
                         "was the last scene's: automatic again")
                self.fc_fixed = self.fc_unit = None
            for name in SCENE_SETTINGS:
                self.pending.pop(name, None)
            self.sim_time = 0.0
        old_home_sun = self._sun_home
        user_sun = self.frame.scene.sun
        self._show(frame, scene)
        if not keep_view:
            self._good_settings = settings  # (its first render drew with them)
            self._camera_flags = {}  # (the command line's view was the first scene's)
        view = ""
        if self.view not in frame.tex:  # (a buffer this scene has none of: gbuf_emission without emitters)
            view = f"; it has no {self.view}: the window shows display"
            self.view = "display"
        self._dropped_sky = None  # (the file's sky)
        if self.watcher is None:
            self.watcher = FileWatcher(files)
        self.watcher.watch(files, before)
        lo, hi = frame.gpu.bounds
        pivot, radius = (lo + hi) / 2, float(np.linalg.norm(hi - lo)) / 2
        self._sun_home = scene.sun
        if keep_view:
            # the camera stays where the user put it; R goes to the file's (new) camera
            c = self.controller
            c.home, c.world_up = scene.camera, np.asarray(scene.camera.up, np.float64) / max(
                float(np.linalg.norm(scene.camera.up)), 1e-12)
            c.pivot, c.scene_radius = pivot, max(radius, 1e-3)
            # the field of view is the file's (the command line's --fov where it gave one): no
            # control changes it (it stayed the old file's until R, a [camera] fov_y edited and
            # saved not shown)
            c.fov_y = float(scene.camera.fov_y)
            # R's speed is the new bounds' (it stayed the old scene's: a file whose meshes grew
            # 100x flew at the old pace after R); the speed flown now stays the user's
            c.base_speed = 0.5 * c.scene_radius
            if _same_light(scene.sun, old_home_sun):  # the file's sun is as it was: keep the user's
                if user_sun is not scene.sun:
                    frame.set_sun(user_sun)
            elif scene.sun is not None:
                self._set_sun_controls(scene.sun)
            else:
                self.sun_intensity = 0.0
        else:
            from .scene import DEFAULT_SUN

            mode = self.controller.mode
            self.controller = CameraController(scene.camera, pivot, radius)
            self.controller.mode = mode
            self._set_sun_controls(scene.sun if scene.sun is not None else DEFAULT_SUN)
            if scene.sun is None:
                self.sun_intensity = 0.0
        self.glfw.set_window_title(self.window, f"radiance - {scene.name}")
        if not keep_view:  # (the exit line's mean is over the frames of the scene shown at close)
            self._scene_since = len(self.times)
        note = f"; {len(caught)} warning(s): {caught[0].message}" if caught else ""
        self._say(f"{verb}ed {source.name}: {_counted(len(scene.meshes), 'mesh', 'meshes')}, {_counted(scene.triangle_count, 'triangle')} "
                  f"({time.perf_counter() - t0:.2f} s){note}{reset}{fixed}{view}{replayed}{recorded[0] if recorded else ''}", error=bool(recorded and recorded[1]))
        self.message_is_error |= bool(recorded and recorded[2])
        return True

    # -- one frame ---------------------------------------------------------------------------
    def step(self, dt: float | None = None, capture: bool = False) -> bool:
        """Poll input and draw one frame with the panel; False when nothing was drawn (minimised
        or closing). dt: seconds to advance the camera (default: the wall time since the last step).
        With the pass timing on, `step_timings` holds this frame's rows for the panel's table."""
        glfw = self.glfw
        start, cpu_start = time.perf_counter(), time.process_time()
        compiled = self.frame.shaders.compiled if self.frame is not None else 0
        loads = self._loads
        timer = self._step_timer = StepTimer(self.ctx, self.time_passes)
        # a frame paced for a map's load (its sleep in the events row) is left out of the FPS
        paced = self.sky_load is not None and not self.sky_load.done.is_set()
        with timer.part("events"):
            if paced:
                self._pace_for_load()
            glfw.poll_events()
        if dt is None:
            dt = 0.0 if self._last_start is None else min(start - self._last_start, MAX_DT)
        self._last_start = start
        if glfw.window_should_close(self.window):
            return False
        if self.minimised or self.iconified:
            self.controller.release_all()
            glfw.wait_events_timeout(0.05)
            return False
        if self.sky_load is not None and self.sky_load.done.is_set():  # (a dropped map read meanwhile)
            with timer.part("reload"):
                self._sky_loaded()
        if self.watch and self.watcher is not None and self.watcher.changed():
            with timer.part("reload"):
                self.reload()
        cam = self._camera(dt)
        self.sim_time += dt
        self.frame.timing = self.time_passes
        self.frame.timings = {}  # (filled only if this frame renders: a refined still view may not)
        with timer.part("set-up"):
            self._render_settings(cam)
        passes = dict(self.frame.timings)
        if timer.on:  # the render call's own work besides its passes and the refinement
            timer.rows["set-up"] = max(timer.rows["set-up"] - sum(passes.values()) - timer.rows.get("refine", 0.0), 0.0)
        if self.view not in self.frame.tex:
            self.view = "display"
        tone_map = self._tone_map_index()
        with timer.part("buffer view"):
            fc = self.false_colour_source() if self.false_colour else None
            self.bufview.draw(self.frame, self.view, self.ctx.screen, self.fb_size, tone_map, false_colour=fc)
        with timer.part("probe"):
            self.probe_values = self.probe_pixel() if self.probe_on else None
        with timer.part("panel"):
            self._draw_panel()
        self._check_gl()
        if self.want_screenshot is not None or capture:
            with timer.part("screenshot"):
                if self.want_screenshot is not None:
                    path, self.want_screenshot = self.want_screenshot, None
                    said = (self.message, self.message_is_error)
                    self._save_screenshot(path)
                    if self._loads != loads and said[0]:  # (a file opened in this frame's events: its line stays, the save after it)
                        self.message, self.message_is_error = f"{said[0]}; {self.message}", said[1] or self.message_is_error
                if capture:
                    self.last_pixels = self.read_screen()
        with timer.part("swap"):
            glfw.swap_buffers(self.window)
        if self.recording is not None:
            self._record_t += dt
            self.recording.add(self._record_t, cam)
        took = time.perf_counter() - start
        # the next panel's table: this frame's passes and the viewer's parts, and its wall time
        self.step_timings = {"passes": passes, "viewer": dict(timer.rows), "frame": took} if timer.on else None
        self.frame_times.append(took)
        # the panel's FPS leaves out frames that compiled shaders (the first of a scene, a new variant)
        fresh = self.frame is not self._drawn_frame  # a new Frame: its first frame JIT-compiles on llvmpipe
        self._drawn_frame = self.frame
        compiling = fresh or (self.frame is not None and self.frame.shaders.compiled != compiled)
        # ... and those that loaded a file which then failed to open (its load's seconds in the
        # plot, as a reload's were; the scene shown is the last one, its frames kept)
        loaded = self._loads != loads
        self.frames_left_out.append(compiling or loaded or paced)
        self._record(took, time.process_time() - cpu_start, compiling, loaded, paced)
        return True

    def _start_record(self) -> None:
        """The session's per-frame record, for the exit line's Summary: wall and process CPU
        seconds, 8 bytes a frame each (lists of floats took 32 each: ~14 MB an hour at 60 FPS,
        ~350 MB over a day left open)."""
        self.times, self.cpu_times = array("d"), array("d")
        self.compiled_at: list[int] = []  # indices in times of the frames that compiled shaders
        self.loaded_at: list[int] = []  # ... and of those that loaded a file which did not open
        self.paced_at: list[int] = []  # ... and of those paced while a dropped map loaded (_pace_for_load)

    def _record(self, took: float, cpu: float, compiling: bool, loaded: bool, paced: bool = False) -> None:
        """A frame drawn in `took` s (`cpu` s of process CPU) into the record."""
        if compiling:  # (the exit line's mean leaves it out too: a reload's frame took its load)
            self.compiled_at.append(len(self.times))
        elif loaded:  # (and a failed load's frame)
            self.loaded_at.append(len(self.times))
        elif paced:  # (and a frame paced for a map's load: its FPS is the pace's)
            self.paced_at.append(len(self.times))
        self.times.append(took)
        self.cpu_times.append(cpu)

    def _render_settings(self, cam) -> None:
        """The settings asked for, then _render(cam). A shader that does not compile, a GL error
        or a pass's refusal (a UserError: more spot shadow maps than the atlas holds) under
        settings changed since the last frame drawn (a new shader variant, larger targets, more
        area-light samples) puts the last good settings back, says why in one line, and renders
        with them: the viewer goes on (a shader edited while it runs is compiled when a setting
        needs it; a refusal used to end the viewer, exit 2, at a slider's move)."""
        import moderngl

        refused = (ShaderError, UserError, moderngl.Error)
        good = self._good_settings
        try:
            self._apply_pending()
            self._render(cam)
        except refused as exc:
            asked = self.settings
            if good is None or good == asked:
                raise
            # first the last good settings at the window's new size (a resize in the same frame is
            # not what failed: it used to be taken back too, the frame keeping its old size in the
            # resized window), then, if that fails as well (the targets refused), the last good ones
            sized = good.with_(width=asked.width, height=asked.height)
            for back in ([sized] if sized not in (good, asked) else []) + [good]:
                self.frame.update(back)
                try:
                    self._render(cam)
                except refused:
                    if back is good:
                        raise
                    continue
                break
            changed = [f.name for f in fields(back) if getattr(back, f.name) != getattr(asked, f.name)]
            self._say(f"{', '.join(changed)} not applied: {_why(exc)}", error=True)
        self._good_settings = self.settings

    def _view_key(self, cam) -> tuple:
        """What a frame depends on besides the samples' variations: equal keys, a still view."""
        sun = self.frame.scene.sun
        animated = self.replay is not None or any(sp.spin_deg_per_s for sp in self.scene.spots)
        return (tuple(np.asarray(cam.position, float)), tuple(np.asarray(cam.target, float)),
                tuple(np.asarray(cam.up, float)), float(cam.fov_y), self.settings, self.frame.size,
                None if sun is None else (tuple(np.asarray(sun.direction, float)), tuple(np.asarray(sun.irradiance, float)),
                                          float(sun.angular_diameter_deg)),
                self.sim_time if animated else None)

    def _render(self, cam) -> None:
        """One frame, or the next sample of a still view (its running mean shown), or nothing
        when the still view has its `refine` samples."""
        from .accumulate import Accumulator, set_sample, show

        key = self._view_key(cam) if self.refine >= 2 else None  # (off: the next view starts afresh)
        if key is None or key != self._still_key:
            self._still_key, self.refine_n = key, 0
        elif self.refine_n >= self.refine:
            return  # converged: the display keeps the mean
        if self.refine_n == 1:  # the view stayed: the last frame (sample 0) starts the mean
            with self._timed("refine"):
                if self.accum is None:
                    self.accum = Accumulator(self.frame)
                self.accum.reset()
                self.accum.add(self.frame)
        set_sample(self.frame, self.refine_n, turn_dome=False)  # (turned dome lights: new shadow maps each time)
        try:
            self.frame.render(camera=cam, time_s=self.sim_time)
        finally:
            set_sample(self.frame, 0, turn_dome=False)
        if key is not None and self.frame.stale_maps:
            # the buffer pool is still re-rendering changed light maps (its budget a frame): this
            # frame is not yet the view's, and the mean starts after it (the samples of a light
            # or setting just changed stayed in it for good, unlike a fresh view's)
            self.refine_n = 0
            return
        self.refine_n += 1
        if self.refine_n > 1:  # (a moving view costs nothing more)
            with self._timed("refine"):
                self.accum.add(self.frame)
                show(self.frame, self.accum.tex, self.frame.passes["tonemap"].exposure_scale)

    def _timed(self, part: str):
        """A part of the StepTimer of the frame being drawn (or of the last one drawn)."""
        return self._step_timer.part(part) if self._step_timer is not None else nullcontext()

    def _tone_map_index(self) -> int:
        from . import settings as S

        maps = tuple(S.TONE_MAPS)
        tm = getattr(self.settings, "tone_map", "aces")
        return maps.index(tm) if tm in maps else 0

    def _save_screenshot(self, path) -> None:
        from .images import write_png

        pixels = self.read_screen()
        self.write_file("screenshot", path, lambda tmp: write_png(tmp, pixels))

    def run(self, frames: int | None = None, screenshot=None, path: CameraPath | None = None) -> Summary:
        """Loop until the window closes, Esc, `frames` frames, or the end of a real-time replay."""
        from .images import write_png

        self.replay = path
        drawn = 0
        while frames is None or drawn < frames:
            # (self.replay, not path: another scene opened stops the replay, and the run goes on
            # without it, the window open until closed or --frames)
            if self.replay is not None and frames is not None:
                self.replay_fixed = (drawn, frames)
            # every frame: the window may close before the last one
            if self.step(capture=screenshot is not None):
                drawn += 1
            elif self.glfw.window_should_close(self.window):
                break
            if self.replay is not None and frames is None and self.replay_clock > self.replay.duration:
                break
        lost = self.save_recording_at_close()
        if screenshot is not None:
            if self.last_pixels is None:
                raise UserError(f"--screenshot {screenshot}: no frame was drawn")
            with outputs.Outputs() as outs, outs.writing(screenshot, "--screenshot") as tmp:
                write_png(tmp, self.last_pixels)
        if lost is not None:
            raise UserError(lost)
        return self.summary()

    def summary(self) -> Summary:
        """What this viewer has drawn so far, for the exit line."""
        return Summary(self.scene.name, self.fb_size, self.times, self.renderer, self.vsync, self.cpu_times,
                       self.frame.size, since=self._scene_since, compiled=self.compiled_at,
                       loaded=self.loaded_at, paced=self.paced_at)

    # -- the panel ---------------------------------------------------------------------------
    def _draw_panel(self) -> None:
        imgui = self.imgui
        imgui.backends.opengl3_new_frame()
        imgui.backends.glfw_new_frame()
        imgui.new_frame()
        # the panel is placed in imgui's coordinates: the window's size, not the framebuffer's (on a
        # high-DPI display the framebuffer has 2x the pixels, and a panel sized from it ran off the window)
        shown = imgui.get_io().display_size
        size_now = (int(shown.x), int(shown.y))
        if self.panel_now is not None and self.panel_now[1] != size_now:  # the window changed size
            x, y, w, h = refit_panel(self.panel_now[0], self.panel_now[1], size_now)
            cond = imgui.Cond_.always
        else:
            (x, y, w, h), cond = panel_rect(*size_now), imgui.Cond_.first_use_ever
        imgui.set_next_window_pos((x, y), cond)
        imgui.set_next_window_size((w, h), cond)
        try:
            # (the sections guard themselves; this is for the lines between them)
            with self._imgui_recovery():
                # (the sections scroll in a child window of their own: the window itself does not)
                imgui.begin("radiance", None, imgui.WindowFlags_.no_scrollbar | imgui.WindowFlags_.no_scroll_with_mouse)
                pos, size = imgui.get_window_pos(), imgui.get_window_size()
                if imgui.is_window_collapsed():  # its size is its title bar's: refit the size it opens to
                    # (the title bar's was set as its size after a resize, and it opened 32 px high)
                    size = imgui.internal.get_current_window_read().size_full
                self.panel_now = ((pos.x, pos.y, size.x, size.y), size_now)  # (refit_panel after a resize)
                # the last message (an edit that does not load, a file not saved) is pinned under the
                # sections, which scroll above it: as the last section it was out of sight at 1280x720
                if imgui.begin_child("sections", (0.0, -self._message_height())):
                    imgui.push_item_width(imgui.get_content_region_avail().x * 0.55)  # room for the labels
                    # Tab is the camera's fly/orbit key: imgui must not also take it to focus the next
                    # widget (a slider turns into a text field that then swallows WASD and Esc)
                    imgui.push_item_flag(imgui.ItemFlags_.no_tab_stop, True)
                    self._panel_contents()
                    imgui.pop_item_flag()
                    imgui.pop_item_width()
                imgui.end_child()
                self._section("message", self._message_section)
                pos, size = imgui.get_window_pos(), imgui.get_window_size()
                self._ui_rect = (pos.x, pos.y, size.x, size.y)
                self._ui_popup = imgui.is_popup_open("", imgui.PopupFlags_.any_popup)
                imgui.end()
        except BaseException:
            imgui.end_frame()  # (the next new_frame, or the shutdown, finds the frame ended)
            raise
        imgui.render()
        imgui.backends.opengl3_render_draw_data(imgui.get_draw_data())
        if self._ui_letting_go is not None:  # the field let go (or, in case, two frames on: imgui's again)
            self._ui_letting_go += 1
            if not imgui.is_any_item_active() or self._ui_letting_go > 2:
                self._ui_letting_go = None

    @contextmanager
    def _imgui_recovery(self):
        """On an exception inside: end and pop what the code inside opened in imgui (imgui's
        error recovery: windows, tables, trees, ids, styles, item flags; then the item widths and
        text wrap positions of the window, which it leaves), quietly, and let the exception go on
        (instead of imgui's "Missing End..." assert that would hide it)."""
        imgui = self.imgui
        state = imgui.internal.ErrorRecoveryState()
        imgui.internal.error_recovery_store_state(state)
        window = imgui.internal.get_current_window_read()  # (get_current_window() would show the implicit "Debug" window)
        widths, wraps = window.dc.item_width_stack.size(), window.dc.text_wrap_pos_stack.size()
        try:
            yield
        except BaseException:
            io = imgui.get_io()
            said = (io.config_error_recovery_enable_assert, io.config_error_recovery_enable_debug_log,
                    io.config_error_recovery_enable_tooltip)
            io.config_error_recovery_enable_assert = io.config_error_recovery_enable_debug_log = False
            io.config_error_recovery_enable_tooltip = False
            try:
                imgui.internal.error_recovery_try_to_recover_state(state)
            finally:
                (io.config_error_recovery_enable_assert, io.config_error_recovery_enable_debug_log,
                 io.config_error_recovery_enable_tooltip) = said
            now = imgui.internal.get_current_window_read()
            if now.id_ == window.id_:
                while now.dc.text_wrap_pos_stack.size() > wraps:
                    imgui.pop_text_wrap_pos()
                while now.dc.item_width_stack.size() > widths:
                    imgui.pop_item_width()
            raise

    def _section(self, name: str, draw) -> None:
        """draw() one section of the panel. A widget's code that raises there does not end the
        viewer: what the section opened is ended (_imgui_recovery), the cause is one line in the
        panel and on stderr, and the section shows a line in its place until the settings, the
        scene or the panel's state change (or its retry button is pressed), then is drawn again."""
        imgui = self.imgui
        failed = self._failed_sections.get(name)
        if failed is not None:
            state, frame, line = failed
            if state == self._panel_state() and frame is self.frame:
                imgui.push_text_wrap_pos(0.0)
                imgui.text_colored(ERROR_COLOUR, line)
                imgui.pop_text_wrap_pos()
                if imgui.small_button(f"retry##{name}"):
                    del self._failed_sections[name]
                return
            del self._failed_sections[name]
        try:
            with self._imgui_recovery():
                draw()
        except Exception as exc:  # (said in one line, with where it was raised)
            why = f"{_why(exc)} ({_where(exc)})"
            self._failed_sections[name] = (self._panel_state(), self.frame, f"{name}: not shown, it failed: {why}")
            self._say(f"the panel's {name} section failed and is skipped until a setting changes: {why}", error=True)

    def _same_line_if_fits(self, width: float) -> None:
        """Before an item `width` px wide: on the line of the last one where it fits, else on the
        next line (imgui's new_line undoes a same_line): a row of buttons ran past a narrow
        panel's edge, cut off there."""
        imgui = self.imgui
        imgui.same_line()
        if imgui.get_content_region_avail().x < width:
            imgui.new_line()

    def _button_width(self, label: str) -> float:
        return self.imgui.calc_text_size(label).x + 2.0 * self.imgui.get_style().frame_padding.x

    def _checkbox_width(self, label: str) -> float:
        imgui = self.imgui
        return imgui.get_frame_height() + imgui.get_style().item_inner_spacing.x + imgui.calc_text_size(label).x

    def _text_toggles(self, text: str, value: bool, disabled: bool = False) -> tuple[bool, bool]:
        """A checkbox's text drawn after it, wrapped at the panel's edge, that toggles it when
        clicked as imgui's own label does (a note split from its label did not): an invisible
        button over the text, so that as on the label it toggles at the release of a press on it,
        over it, and a press on it is no drag of the panel (on bare text it was: the panel moved
        with the mouse, and the note had toggled at the press). (changed, value)"""
        imgui = self.imgui
        self._wrapped(imgui.text_disabled if disabled else imgui.text, text)
        lo, hi = imgui.get_item_rect_min(), imgui.get_item_rect_max()
        imgui.set_cursor_screen_pos(lo)
        clicked = imgui.invisible_button(f"##toggles {text}", (max(hi.x - lo.x, 1.0), max(hi.y - lo.y, 1.0)))
        return clicked, (not value) if clicked else value

    def _checkbox(self, label: str, value: bool) -> tuple[bool, bool]:
        """imgui's checkbox, its label wrapped beside it where the label would run past the
        panel's edge (it was cut off there). (changed, value)"""
        imgui = self.imgui
        if self._checkbox_width(label) <= imgui.get_content_region_avail().x:
            return imgui.checkbox(label, value)
        changed, value = imgui.checkbox(f"##{label}", value)
        imgui.same_line()
        clicked, value = self._text_toggles(label, value)
        return changed or clicked, value

    def _checkbox_noted(self, label: str, note: str, value: bool) -> bool:
        """A checkbox and its note in grey after it, on its line where it fits, else wrapped
        under it (one label of both ran past a narrow panel's edge); a click on the note toggles
        it, as on its label. Returns the value."""
        imgui = self.imgui
        _, value = self._checkbox(label, value)
        self._same_line_if_fits(imgui.calc_text_size(note).x)
        return self._text_toggles(note, value, disabled=True)[1]

    def _header(self, title: str, rest: str) -> bool:
        """A collapsing header reading title + rest where that fits the panel beside its arrow, else
        `title` alone and `rest` wrapped under it in grey (imgui cut the label off at the panel's
        edge: the Scene header's counts, "Indirect light (RSM + VPLs)"); one id for both, so that it
        stays open as the panel narrows or widens. Whether it is open."""
        imgui = self.imgui
        pad = imgui.get_style().frame_padding.x
        room = imgui.get_content_region_avail().x - imgui.get_font_size() - 4.0 * pad  # (the arrow's, the frame's)
        fits = imgui.calc_text_size(title + rest).x <= room
        opened = imgui.collapsing_header(f"{title + rest if fits else title}###{title}")
        if not fits and rest:
            self._wrapped(imgui.text_disabled, rest.lstrip(": "))
        return opened

    def _label_above_if_long(self, label: str) -> str:
        """The label to give the next slider or combo: its own where it fits beside the widget,
        else drawn wrapped above it, the widget the panel's width and its label hidden (one cut off
        at a narrow panel's edge)."""
        imgui = self.imgui
        shown = label.split("##")[0]
        room = imgui.get_content_region_avail().x - imgui.calc_item_width() - imgui.get_style().item_inner_spacing.x
        if imgui.calc_text_size(shown).x <= room:
            return label
        self._wrapped(imgui.text, shown)
        imgui.set_next_item_width(-1.0e-6)
        return f"##{label}"

    def _fit_label(self, label: str) -> None:
        """The next widget narrower where its label would run past the panel's edge."""
        imgui = self.imgui
        room = imgui.get_content_region_avail().x - imgui.get_style().item_inner_spacing.x - imgui.calc_text_size(label).x
        imgui.set_next_item_width(max(min(imgui.calc_item_width(), room), 3.0 * imgui.get_font_size()))

    def _columns_fit(self, columns: list[list[str]]) -> bool:
        """Whether a table of these columns' texts, each as wide as its widest, fits the panel's
        width (else imgui cut its columns to it, their texts' ends cut off). With a margin of half a
        line's height: imgui sizes a table's columns from the last frame's texts and draws a border
        between them, so one judged to fit by a pixel or two this frame still ran 2 px past the
        edge now and then (the pass timings at 800x450, their numbers changing)."""
        imgui = self.imgui
        pad = 2.0 * imgui.get_style().cell_padding.x + 1.0  # (+ 1: the border beside the column)
        wanted = sum(self._widest(texts) + pad for texts in columns)
        return wanted + 0.5 * imgui.get_font_size() <= imgui.get_content_region_avail().x

    def _widest(self, texts: list[str]) -> float:
        """The width in pixels of the widest of these texts."""
        return max(self.imgui.calc_text_size(t).x for t in texts)

    def _cell_text(self, text: str, wrap: bool) -> None:
        """A table cell's text, wrapped at the cell's edge where `wrap` (a narrow table's)."""
        if wrap:
            self._wrapped(self.imgui.text, text)
        else:
            self.imgui.text(text)

    def _wrapped(self, draw, *args) -> None:
        """draw(*args) (imgui.text, text_disabled, text_colored) wrapped at the panel's edge, or a
        table cell's."""
        self.imgui.push_text_wrap_pos(0.0)
        draw(*args)
        self.imgui.pop_text_wrap_pos()

    def _panel_state(self) -> tuple:
        """What the panel's sections show besides the frame: the settings and the panel's own choices."""
        return (self.settings, self.view, self.false_colour, self.fc_fixed, self.probe_on, self.time_passes,
                self.render_scale, self.refine, self.watch)

    def timing_rows(self) -> list[tuple[str, float]]:
        """The pass table's rows (label, seconds) of the last frame drawn with the timing on, in
        the frame's order: the viewer's own parts (STEP_ROWS, each fenced as the passes are) with
        the frame's passes after the set-up (none when a refined still view rendered nothing).
        They add up to that frame's wall time less the few lines between them. Empty with the
        timing off."""
        t = self.step_timings
        if t is None:
            return []
        rows = []
        for k, label in STEP_ROWS.items():
            if k in t["viewer"]:
                rows.append((label, t["viewer"][k]))
            if k == PASSES_AFTER:
                rows += t["passes"].items()
        return rows

    def plot_times(self) -> np.ndarray:
        """The frame times (ms) the panel's plot draws: of the last PLOT_FRAMES frames drawn of
        the scene shown (another scene opened starts them over: the plot mixed both scenes'),
        those that did not compile shaders (a scene's first frame, which loaded it when it opened
        in that frame; a reload's; a new shader variant's: seconds that flattened the rest) nor
        load a file that did not open (a dropped file or a reload that failed), nor were paced
        while a dropped map loaded (Viewer._pace_for_load: the pace's FPS, not the renderer's)."""
        ft = np.asarray(self.frame_times, np.float64) * 1000.0
        if len(self.frames_left_out) == len(ft):
            ft = ft[~np.asarray(self.frames_left_out, bool)]
        return ft

    def panel_fps(self) -> tuple[float, float]:
        """The panel's FPS and mean frame time (ms) over the last 30 frames of the plot
        (plot_times: the scene shown, less the frames that compiled shaders)."""
        recent = self.plot_times()[-30:]
        ms = float(recent.mean()) if recent.size else 0.0
        return (1000.0 / ms if ms > 0 else 0.0), ms

    def _panel_contents(self) -> None:
        """The panel's sections in order, each through _section (one that raises is said and
        skipped, the others drawn)."""
        sections = [("performance", self._performance_section), ("camera", self._camera_section),
                    ("toggles", self._toggles_section), ("buffer view", self._buffer_section),
                    ("pixel probe", self._probe_section), ("scene", self._scene_section),
                    ("pass timings", self._timings_section)]
        for group, names in self._setting_groups():
            sections.append((group, partial(self._settings_section, group, names)))
        for name, draw in sections:  # (the message is pinned under them: _draw_panel)
            self._section(name, draw)

    def _performance_section(self) -> None:
        """FPS, the frame-time plot, the render scale and refinement, the renderer."""
        imgui = self.imgui
        imgui.push_text_wrap_pos(0.0)  # (every line: past a narrow panel's edge they were cut off)
        self._performance_lines()
        imgui.pop_text_wrap_pos()

    def _performance_lines(self) -> None:
        imgui = self.imgui
        ft = self.plot_times().astype(np.float32)
        fps, ms = self.panel_fps()
        imgui.text(fps_text(fps, ms))
        if ft.size:
            imgui.plot_lines("##frame_time", ft, overlay_text=f"frame time (ms), max {ft.max():.0f}",
                             scale_min=0.0, scale_max=float(ft.max()) * 1.1, graph_size=(-1, 50))
        fw, fh = self.settings.width, self.settings.height
        imgui.text(f"{fw}x{fh}")
        imgui.text_disabled(rerendered_text(self.frame.counters, self.settings))  # (~90 characters: wrapped)
        self._fit_label("render scale")
        changed, scale = imgui.slider_float("render scale", self.render_scale, RENDER_SCALE[0], RENDER_SCALE[1], "%.2f")
        imgui.set_item_tooltip(f"--render-scale S, {RENDER_SCALE[0]:g}..{RENDER_SCALE[1]:g}{TYPE_HINT}")
        if changed:
            self.set_render_scale(scale)
        self._fit_label("refine (samples)")
        changed, refine = imgui.slider_int("refine (samples)", self.refine, *REFINE_RANGE, "%d",
                                           imgui.SliderFlags_.logarithmic)
        imgui.set_item_tooltip(f"--refine N, {REFINE_RANGE[0]}..{REFINE_RANGE[1]}{TYPE_HINT}")
        if changed:
            self.set_refine(refine)
        if self.refine >= 2 and self.refine_n > 1:
            done = " (still: no more rendering)" if self.refine_n >= self.refine else ""
            imgui.text(f"still view: {self.refine_n} samples averaged{done}")
        counters = self.frame.counters
        if "edge_pixels" in counters:  # block mode: how much was shaded per pixel
            n = max(fw * fh, 1)
            line = f"per pixel: {counters['edge_pixels']} ({100.0 * counters['edge_pixels'] / n:.1f}%)"
            if "sky_pixels" in counters:
                line += f", dome: {counters['sky_pixels']} ({100.0 * counters['sky_pixels'] / n:.1f}%)"
            imgui.text(line)
        imgui.text_disabled(self.renderer)
        note = self.unlit_note()
        if note:
            imgui.text_colored(NOTE_COLOUR, note)

    def _camera_section(self) -> None:
        """The camera's mode and position, and the action buttons."""
        imgui = self.imgui
        c = self.controller
        imgui.separator()
        p = c.position
        imgui.push_text_wrap_pos(0.0)
        if c.mode == ORBIT:
            imgui.text("orbit: left drag turns, scroll zooms")
        else:
            imgui.text(f"fly: WASD, Q/E up/down, right drag, {c.speed:.2g} m/s")
        imgui.text_disabled(f"camera at ({p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f}) m")
        imgui.pop_text_wrap_pos()
        record = "Stop recording (P)" if self.recording is not None else "Record path (P)"
        buttons = [("Fly/Orbit (Tab)", c.toggle_mode), ("Reset (R)", c.reset), ("Copy command (C)", self.copy_camera),
                   ("Screenshot (F12)", self.screenshot), ("HDR (F11)", self.save_hdr), (record, self.toggle_recording)]
        for i, (label, action) in enumerate(buttons):
            if i % 3:  # (three a row where they fit, as they were laid out)
                self._same_line_if_fits(self._button_width(label))
            if imgui.button(label):
                action()
        if self.replay is not None:
            imgui.text(f"replaying a path of {self.replay.duration:.1f} s")
        if self.watcher is not None:
            if imgui.button("Reload (F5)"):
                self.reload()
            n = sum(stamp is not None for stamp in self.watcher.stamps.values())  # (those there: the others are awaited)
            self._same_line_if_fits(self._checkbox_width("reload on change"))
            self.watch = self._checkbox_noted("reload on change", f"({n} file{'s' if n != 1 else ''})", self.watch)

    def _toggles_section(self) -> None:
        """The settings' on/off switches in a row, going on to the next where one does not fit."""
        imgui = self.imgui
        imgui.separator()
        s, table = self.settings, _widget_table()
        names = {f.name for f in fields(s)}
        toggles = [n for n in names if table.get(n, (None,))[0] == "toggles"]
        for i, n in enumerate(n for n in table if n in toggles):
            if i:
                self._same_line_if_fits(self._checkbox_width(table[n][2]))
            changed, v = imgui.checkbox(table[n][2], bool(getattr(s, n)))
            imgui.set_item_tooltip(setting_hint(n))
            if changed:
                self.request(**{n: v})

    def _buffer_section(self) -> None:
        """Which buffer the window shows, and the false-colour view."""
        imgui = self.imgui
        items = ["display"] + sorted(k for k in self.frame.tex if k != "display")
        idx = items.index(self.view) if self.view in items else 0
        off = self.frame.unwritten()  # (marked in the list: a buffer its pass does not write now)
        changed, idx = imgui.combo("buffer", idx, [f"{k} (not written)" if k in off else k for k in items])
        if changed:
            self.view = items[idx]
        self.false_colour = self._checkbox_noted("false colour", "(luminance, log scale)", self.false_colour)
        if self.false_colour:
            self._false_colour_legend()
        if self.view != "display" or self.false_colour:
            imgui.push_text_wrap_pos(0.0)
            if self.bufview.idle:  # its pass is off: said in the note's orange, not greyed out
                imgui.text_colored(NOTE_COLOUR, self.bufview.info)
            else:
                imgui.text_disabled(self.bufview.info)
            imgui.pop_text_wrap_pos()

    def _probe_section(self) -> None:
        """The values under the cursor."""
        imgui = self.imgui
        if imgui.collapsing_header("Pixel probe", imgui.TreeNodeFlags_.default_open):
            self.probe_on = self._checkbox_noted("read the buffers", "under the cursor", self.probe_on)
            pv = self.probe_values
            if not self.probe_on:
                pass
            elif pv is None:
                self._wrapped(imgui.text_disabled, "(the cursor is not over the picture)")
            else:
                x, y = pv["pixel"]  # (the line wrapped; the table below wraps its own where it does not fit)
                self._wrapped(imgui.text, f"{pv['buffer']} pixel ({x}, {y}) of {pv['size'][0]}x{pv['size'][1]}, from the top left")
                rows = [(label, format_values(values, unit)) for label, values, unit in pv["rows"]]
                wrap = not self._columns_fit([[r[0] for r in rows], [r[1] for r in rows]])
                if rows and imgui.begin_table("probe (wrapped)" if wrap else "probe", 2, imgui.TableFlags_.row_bg | imgui.TableFlags_.sizing_fixed_fit):
                    if wrap:  # (a narrow panel: the values wrap in what is left beside the labels; they were cut off;
                        # a table of its own: the wide one's column widths, kept by imgui, held it wide)
                        imgui.table_setup_column("buffer")
                        imgui.table_setup_column("values", imgui.TableColumnFlags_.width_stretch)
                    for label, text in rows:
                        imgui.table_next_row()
                        imgui.table_next_column()
                        imgui.text(label)
                        imgui.table_next_column()
                        self._cell_text(text, wrap)
                    imgui.end_table()

    def _scene_section(self) -> None:
        """What the loader read (radiance info), and the built-in scenes to open."""
        imgui = self.imgui
        counts = f"{_counted(len(self.scene.meshes), 'mesh', 'meshes')}, {_counted(self.scene.triangle_count, 'triangle')}"
        if self._header("Scene", f": {counts}"):
            from .scene import builtin_scenes, resolve_scene_path

            names = builtin_scenes()
            current = names.index(self.scene.name) if self.scene.name in names else -1
            changed, pick = imgui.combo(self._label_above_if_long("open a built-in scene"), current, names)
            if changed and 0 <= pick < len(names) and pick != current:
                self.open_scene(resolve_scene_path(names[pick]))
            imgui.push_text_wrap_pos(0.0)
            imgui.text_disabled("(or drop a scene or mesh file on the window)")
            if self._scene_text is None:
                from .info import describe, text

                self._scene_text = text(describe(self.scene))
            imgui.text_unformatted(self._scene_text)
            imgui.pop_text_wrap_pos()

    def _timings_section(self) -> None:
        """The last frame's pass table."""
        imgui = self.imgui
        if imgui.collapsing_header("Pass timings", imgui.TreeNodeFlags_.default_open):
            # (the timer named: perf_counter between glFinish fences; GL timer queries are garbage on llvmpipe)
            self.time_passes = self._checkbox_noted("time passes", "(glFinish after each, CPU clock)", self.time_passes)
            rows = self.timing_rows()
            if not rows:
                return
            frame_s = self.step_timings["frame"]
            rows += [("total", sum(sec for _, sec in rows)), ("frame (wall)", frame_s)]
            ms = [f"{sec * 1000:.2f}" for _, sec in rows]
            # a narrow panel: the names wrap, ms's header is short (the clock is named above) and the
            # share's bar as wide as its header (columns, names and numbers were cut off at 800x450)
            names = ["last frame"] + [n for n, _ in rows]
            wrap = not self._columns_fit([names, ["ms (CPU clock)"] + ms, ["share"]])
            # the fixed columns as wide as this frame's texts: fitted by imgui they took the last
            # frame's, and a number a digit wider than it ran into the share column (2 px at 800x450)
            ms_head = "ms" if wrap else "ms (CPU clock)"
            if imgui.begin_table("passes (wrapped)" if wrap else "passes", 3, imgui.TableFlags_.row_bg | imgui.TableFlags_.sizing_fixed_fit):
                if wrap:
                    imgui.table_setup_column("last frame", imgui.TableColumnFlags_.width_stretch)
                else:
                    imgui.table_setup_column("last frame", imgui.TableColumnFlags_.width_fixed, self._widest(names))
                imgui.table_setup_column(ms_head, imgui.TableColumnFlags_.width_fixed, self._widest([ms_head] + ms))
                imgui.table_setup_column("share", imgui.TableColumnFlags_.width_fixed if wrap else imgui.TableColumnFlags_.width_stretch,
                                         imgui.calc_text_size("share").x if wrap else 0.0)
                imgui.table_headers_row()
                for i, ((name, sec), text) in enumerate(zip(rows, ms)):
                    imgui.table_next_row()
                    imgui.table_next_column()
                    self._cell_text(name, wrap)
                    imgui.table_next_column()
                    imgui.text(text)
                    if i < len(rows) - 2:  # (not the total's and the frame's rows)
                        imgui.table_next_column()
                        imgui.progress_bar(sec / frame_s if frame_s > 0 else 0.0, (-1, 0), "")
                imgui.end_table()

    def _setting_groups(self) -> list[tuple[str, list[str]]]:
        """The settings' groups in GROUP_ORDER with their fields; fields the table does not know
        go under Other, and Lights is there for the sun's sliders even without a field."""
        table = _widget_table()
        groups: dict[str, list[str]] = {}
        for f in fields(self.settings):
            group = table.get(f.name, ("Other",))[0]
            if group is None or group == "toggles":
                continue
            groups.setdefault(group, []).append(f.name)
        return [(g, groups.get(g, [])) for g in GROUP_ORDER if g in groups or g == "Lights"]

    def _settings_section(self, group: str, names: list[str]) -> None:
        """One group of settings under its header."""
        imgui = self.imgui
        title, paren, rest = group.partition(" (")
        if not self._header(title, paren + rest):
            return
        imgui.push_text_wrap_pos(0.0)  # (a value shown as text: cut off at a narrow panel's edge)
        if group == "Lights":
            self._sun_widgets()
        table = _widget_table()
        for n in names:
            kind, arg = table.get(n, (None, None, None))[1:] if n in table else (None, None)
            self._field_widget(n, getattr(self.settings, n), kind, arg)
        imgui.pop_text_wrap_pos()

    def _message_height(self) -> float:
        """The height the last message takes under the sections (_message_section), 0 without one:
        its text's, but at most MESSAGE_SHARE of the panel's room (a long one scrolls in a child of
        its own: a loader's line with a long path took the whole panel below 1280x720, the sections
        squeezed to 4 px, and ran out of the panel's bottom, unreadable)."""
        imgui = self.imgui
        if not self.message:
            return 0.0
        extra = 2.0 * imgui.get_style().item_spacing.y + 2.0  # (the space after the sections, the separator)
        avail = imgui.get_content_region_avail()
        text = imgui.calc_text_size(self.message, False, avail.x).y
        return min(text, max(imgui.get_text_line_height(), MESSAGE_SHARE * avail.y - extra)) + extra

    def _message_section(self) -> None:
        """The last message (red: an error), under a separator, in a child that scrolls when the
        text is taller than _message_height gave it."""
        imgui = self.imgui
        if self.message:
            colour = ERROR_COLOUR if self.message_is_error else (0.6, 0.9, 0.6, 1.0)
            imgui.separator()
            if imgui.begin_child("message", (0.0, 0.0)):
                if self._message_scrolled != self.message:  # (a new message is read from its start)
                    self._message_scrolled = self.message
                    imgui.set_scroll_y(0.0)
                imgui.push_text_wrap_pos(0.0)
                imgui.text_colored(colour, self.message)
                imgui.pop_text_wrap_pos()
            imgui.end_child()

    def _false_colour_legend(self) -> None:
        """The false-colour table as a bar with its ends and middle in the view's unit, and the
        choice between the automatic range and a fixed one."""
        imgui = self.imgui
        fc = self.false_colour_source()
        rng = self.bufview.fc_range
        if fc is None or rng is None:
            imgui.text_disabled("(this buffer is not linear colour)")
            return
        lut = self.bufview.lut_colours
        pos, width = imgui.get_cursor_screen_pos(), imgui.get_content_region_avail().x
        draw, n = imgui.get_window_draw_list(), 64
        for i in range(n):
            r, g, b = (int(v) for v in lut[i * len(lut) // n])
            draw.add_rect_filled((pos.x + width * i / n, pos.y), (pos.x + width * (i + 1) / n + 1, pos.y + 14),
                                 imgui.get_color_u32((r / 255, g / 255, b / 255, 1.0)))
        imgui.dummy((width, 16))
        lo, hi = rng
        imgui.text(f"{lo:.3g}")
        imgui.same_line(width * 0.5 - 20)
        imgui.text(f"{math.sqrt(lo * hi):.3g}")
        imgui.same_line(max(width - 60, 0))
        imgui.text(f"{hi:.3g}")
        imgui.text_disabled(f"(values in {fc['unit']}, 683 lm/W)" if fc["unit"] != "683 Y" else "(683 x luminance Y)")
        fixed = self.fc_fixed is not None
        changed, fixed = imgui.checkbox("fix the range", fixed)
        if changed:
            self.fc_fixed = (lo, hi) if fixed else None
            self.fc_unit = fc["unit"] if fixed else None
        if self.fc_fixed is not None:
            a, b = (math.log10(v) for v in self.fc_fixed)
            ch1, a = imgui.slider_float("log10 low", a, -4.0, 8.0, "%.2f")
            ch2, b = imgui.slider_float("log10 high", b, -4.0, 8.0, "%.2f")
            if (ch1 or ch2) and b > a + 0.01:
                self.fc_fixed = (10.0 ** a, 10.0 ** b)

    def _sun_widgets(self) -> None:
        imgui = self.imgui
        a = imgui.slider_float(self._label_above_if_long("sun azimuth (deg)"), self.sun_azimuth, -180.0, 180.0, "%.1f")
        e = imgui.slider_float(self._label_above_if_long("sun elevation (deg)"), self.sun_elevation, 0.0, 90.0, "%.1f")
        i = imgui.slider_float(self._label_above_if_long("sun W/m^2 (peak)"), self.sun_intensity, 0.0, self.sun_max, "%.2f")
        z = imgui.slider_float(self._label_above_if_long("sun size (deg; 0.53 the sun's)"), self.sun_size, 0.0, 5.0, "%.2f")
        if a[0] or e[0] or i[0] or z[0]:
            self.sun_azimuth, self.sun_elevation, self.sun_intensity, self.sun_size = a[1], e[1], i[1], z[1]
            self._apply_sun()
        if imgui.button("reset sun"):
            self.reset_sun()

    def reset_sun(self) -> None:
        """The panel's "reset sun": the scene's own sun, and the sliders at it; a scene without a
        sun has none again, its sliders at the default sun switched off (they kept the sun the
        user had set, and the next slider move brought it back)."""
        from .scene import DEFAULT_SUN

        self.frame.set_sun(self._sun_home)
        self._set_sun_controls(self._sun_home if self._sun_home is not None else DEFAULT_SUN)
        if self._sun_home is None:
            self.sun_intensity = 0.0

    def _field_widget(self, name: str, value, kind, arg) -> None:
        imgui = self.imgui
        label = name.replace("_", " ") + (f" ({SETTING_UNITS[name]})" if name in SETTING_UNITS else "")
        new = value
        beyond = kind in ("int", "int_log") and not C_INT[0] <= value <= C_INT[1]  # (a flag's, past imgui's ints)
        if kind == "bool":
            changed, new = self._checkbox(arg, bool(value))
        elif kind == "choice":
            opts = list(arg)
            if value not in opts:
                opts.append(value)
            changed, i = imgui.combo(self._label_above_if_long(label), opts.index(value), [str(o) for o in opts])
            new = opts[i]
        elif kind == "dome":
            sky = self.scene.sky
            shown = value if value is not None else (sky.dome_lights if sky is not None else 0)
            changed, new = imgui.slider_int(self._label_above_if_long("dome lights K"), int(shown), arg[0], arg[1])
        elif kind == "gather":  # None: the driver's choice, shown as the number in use
            shown = value if value is not None else self.frame.gather_points
            changed, new = imgui.slider_int(self._label_above_if_long("points per gather invocation"), int(shown), arg[0], arg[1])
        elif beyond:
            imgui.text(f"{label}: {value}")
            changed = False
        elif kind in ("int", "int_log"):
            flags = imgui.SliderFlags_.logarithmic if kind == "int_log" else 0
            changed, new = imgui.slider_int(self._label_above_if_long(label), int(value), arg[0], arg[1], "%d", flags)
        elif kind in ("float", "float_log"):
            flags = imgui.SliderFlags_.logarithmic if kind == "float_log" else 0
            if value is None and name == "ao_radius":  # show (and start from) the scene's radius
                value = self.frame.ao_radius
            changed, new = imgui.slider_float(self._label_above_if_long(label), float(value), arg[0], arg[1], "%.4g", flags)
        elif kind == "exposure":
            auto = value is None
            changed_auto, auto = self._checkbox("auto exposure", auto)
            current = value
            if current is None:  # show (and start from) the EV the automatic exposure chose
                scale = float(getattr(self.frame.passes.get("tonemap"), "exposure_scale", 1.0))
                current = math.log2(scale) if scale > 0 else 0.0
            self._same_line_if_fits(imgui.calc_item_width() + imgui.get_style().item_inner_spacing.x + imgui.calc_text_size("EV").x)
            changed_ev, ev = imgui.slider_float(self._label_above_if_long("EV"), float(current), arg[0], arg[1], "%.2f")
            changed = changed_auto or changed_ev
            new = None if auto and not changed_ev else float(ev)
        else:  # a field the panel does not know yet: a plain widget for its type
            if isinstance(value, bool):
                changed, new = self._checkbox(label, value)
            elif isinstance(value, int):
                changed, new = imgui.input_int(self._label_above_if_long(label), value)
            elif isinstance(value, float):
                changed, new = imgui.input_float(self._label_above_if_long(label), value, 0.0, 0.0, "%.4g")
            elif isinstance(value, str):
                changed, new = imgui.input_text(self._label_above_if_long(label), value, imgui.InputTextFlags_.enter_returns_true)
            else:
                imgui.text(f"{label}: {value!r}")
                changed = False
        slider = kind in ("dome", "gather", "int", "int_log", "float", "float_log", "exposure") and not beyond
        imgui.set_item_tooltip(setting_hint(name) + (TYPE_HINT if slider else ""))
        if changed and new != value:
            self.request(**{name: new})

    # -- teardown ----------------------------------------------------------------------------
    def close(self) -> None:
        """Release everything in reverse order of creation; safe after a failed start. A map still
        loading is dropped, its thread not waited for (SkyLoad)."""
        glfw = self.glfw
        self.sky_load = None
        if self._imgui_gl:
            self.imgui.backends.opengl3_shutdown()
            self._imgui_gl = False
        if self._imgui_glfw:
            self.imgui.backends.glfw_shutdown()
            self._imgui_glfw = False
        if self._imgui_ready:
            self.imgui.destroy_context()
            self._imgui_ready = False
        if self.bufview is not None:
            self.bufview.release()
            self.bufview = None
        if self.ctx is not None:
            self._release_screen_copy()
        if self.accum is not None:
            self.accum.release()
            self.accum = None
        if self.frame is not None:
            self.frame.release()
            self.frame = None
        if self.shaders is not None:
            self.shaders.release()
            self.shaders = None
        if self.ctx is not None:
            self.ctx.release()
            self.ctx = None
        if self.window is not None:
            glfw.destroy_window(self.window)
            self.window = None
        glfw.terminate()

