"""The `radiance` command: capture, view, bench, reference, compare, info."""

from __future__ import annotations

import argparse
import contextlib
import itertools
import math
import os
import re
import select
import signal
import sys
import warnings

from .errors import UserError
from .outputs import StreamError, say_error
from . import settings as S
from .settings import TONE_MAPS, Settings, listed


VECTOR_FLAGS = ("--camera-position", "--camera-target", "--camera-up")


def _join_negative_vectors(argv: list[str]) -> list[str]:
    """`--camera-position -1.5,0.3,2` as `--camera-position=-1.5,0.3,2`: argparse takes a value
    that starts with '-' for an option unless it is a plain negative number, and refused it
    ('expected one argument')."""
    out, i = [], 0
    while i < len(argv):
        if argv[i] == "--":
            return out + argv[i:]
        if argv[i] in VECTOR_FLAGS and i + 1 < len(argv) and re.match(r"-\.?\d", argv[i + 1]):
            out.append(f"{argv[i]}={argv[i + 1]}")
            i += 2
            continue
        out.append(argv[i])
        i += 1
    return out


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2 (argparse's default prints usage too)
        # main() prints "radiance: error: ", so a subcommand's parser adds its own name alone
        sub = self.prog.partition(" ")[2]
        raise UserError(f"{sub}: {message}" if sub else message)

    def parse_known_args(self, args=None, namespace=None):
        args = list(sys.argv[1:] if args is None else args)
        return super().parse_known_args(_join_negative_vectors(args), namespace)


def _int_at_least(low: int):
    """An argparse type: an integer >= low (a count or size 1, a seed 0)."""
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if v < low:
            raise argparse.ArgumentTypeError(f"{v} is below {low}")
        return v

    return parse


_positive_int = _int_at_least(1)  # sizes and counts
_natural_int = _int_at_least(0)  # seeds, and counts that may be 0


def _on_off(v: bool) -> str:
    """A switch setting as its on|off flag's value."""
    return "on" if v else "off"


def add_render_options(p: argparse.ArgumentParser, window: bool = False) -> None:
    """Options every rendering command shares; they fill one Settings. window: --width/--height
    are the size of a window (the viewer's; its frame follows it), not of an image."""
    d = Settings()
    size = "{}..{}".format(*S.IMAGE_SIZE)  # (the limits are settings.py's, as validate() holds them)
    what = "window" if window else "image"
    p.add_argument("--width", type=_positive_int, default=d.width, metavar="W",
                   help=f"{what} width in pixels, {size} (default %(default)s)")
    p.add_argument("--height", type=_positive_int, default=d.height, metavar="H",
                   help=f"{what} height in pixels, {size} (default %(default)s)")
    p.add_argument("--dome-lights", type=_natural_int, default=None, metavar="K",
                   help=f"K directional lights for the sky, 0..{S.MAX_DOME_LIGHTS} (default: the scene's)")
    p.add_argument("--shadow-size", type=_positive_int, default=d.shadow_size, metavar="N",
                   help=f"texels a side of each light's shadow map: {listed(S.SHADOW_SIZES, ' or ')} (default {d.shadow_size})")
    p.add_argument("--no-direct", action="store_true", help="leave out direct light")
    p.add_argument("--light-culling", choices=("on", "off"), default=_on_off(d.light_culling),
                   help="spot lights through per-tile light lists (off: every pixel loops over every spot; default %(default)s)")
    p.add_argument("--no-indirect", action="store_true", help="direct light only")
    p.add_argument("--spot-shadows", action="store_true", help="shadow maps for every spot and point light (through the buffer pool)")
    p.add_argument("--area-lights", type=int, default=d.area_lights, metavar="K",
                   help=f"shadowed cosine spots sampled on the emissive surfaces (MTL Ke, glTF emissive), "
                        f"0..{S.MAX_AREA_LIGHTS} (default {d.area_lights})")
    p.add_argument("--soft-area-shadows", choices=("on", "off"), default=_on_off(d.soft_area_shadows),
                   help="area-light samples' shadows soft over the patch each stands for (off: hard, cheaper; default %(default)s)")
    p.add_argument("--soft-dome-shadows", choices=("on", "off"), default=_on_off(d.soft_dome_shadows),
                   help="each dome light's shadow soft over the cone of sky its cell stands for (off: one tap, cheaper; default %(default)s)")
    p.add_argument("--vpls", type=_positive_int, default=d.vpls, metavar="N", help=f"virtual point lights, 1..{S.MAX_VPLS} (default {d.vpls})")
    p.add_argument("--vpl-seed", type=_natural_int, default=d.vpl_seed, metavar="S",
                   help=f"seed of the VPL draw (the same seed and scene give the same VPLs; default {d.vpl_seed})")
    p.add_argument("--rsm-size", type=_positive_int, default=d.rsm_size, metavar="N",
                   help=f"texels a side of each light's reflective shadow map, a power of two in "
                        f"{S.RSM_SIZES[0]}..{S.RSM_SIZES[-1]} (default {d.rsm_size})")
    p.add_argument("--rsm-cache", choices=("on", "off"), default=_on_off(d.rsm_cache),
                   help="the buffer pool: a light's maps re-rendered only when it or the geometry changes (off: every frame; default %(default)s)")
    p.add_argument("--rsm-budget", type=_positive_int, default=d.rsm_budget, metavar="N",
                   help=f"most lights whose maps (RSMs, shadow maps) the pool re-renders in a frame, a light's together (default {d.rsm_budget})")
    p.add_argument("--vpl-eps", type=float, default=d.vpl_eps, metavar="M",
                   help=f"minimum VPL distance in the transfer, metres (default {d.vpl_eps:g})")
    p.add_argument("--gather-points", type=_positive_int, default=None, metavar="N",
                   help=f"points per gather invocation, 1..{S.MAX_GATHER_POINTS} (default: 8 on llvmpipe, 1 on a GPU)")
    p.add_argument("--shading", choices=S.SHADING_MODES, default=d.shading,
                   help="block: indirect light once per continuous tile and per pixel on edges; pixel: per pixel (default %(default)s)")
    p.add_argument("--tile", type=_positive_int, default=d.tile, metavar="T",
                   help=f"block shading's tile side in pixels: {listed(S.TILE_SIZES, ' or ')} (default {d.tile})")
    p.add_argument("--block-sky", choices=("on", "off"), default=_on_off(d.block_sky),
                   help="block mode also shades the sky's dome lights per block (off: per pixel in the direct pass; default %(default)s)")
    p.add_argument("--no-edge-aa", action="store_true", help="leave out the edge anti-aliasing of the display image")
    p.add_argument("--no-ao", action="store_true", help="leave out ambient obscurance")
    p.add_argument("--ao-radius", type=float, default=None, metavar="M",
                   help=f"obscurance radius in metres (default: the scene's [ao] radius, else {S.DEFAULT_AO_RADIUS:g})")
    p.add_argument("--ao-resolution", choices=S.AO_RESOLUTIONS, default=d.ao_resolution,
                   help="obscurance at full resolution, or at half (then upsampled along edges): ~1.9x cheaper, the upsampling included (default %(default)s)")
    p.add_argument("--exposure", type=float, default=None, metavar="EV", help=f"EV, -{S.MAX_EV:g}..{S.MAX_EV:g} (default: automatic)")
    p.add_argument("--tone-map", choices=TONE_MAPS, default=d.tone_map,
                   help="aces (Narkowicz's fit), reinhard, linear (clamp) or neutral (Khronos PBR Neutral) (default %(default)s)")
    p.add_argument("--anisotropy", type=int, choices=S.ANISOTROPY, default=d.anisotropy, metavar="N",
                   help=f"anisotropic texture filtering, {'|'.join(map(str, S.ANISOTROPY))} "
                        f"(default {d.anisotropy}; 1 takes a textured scene's G-buffer to ~0.4x the time on llvmpipe)")


def add_camera_options(p: argparse.ArgumentParser) -> None:
    """A camera instead of the scene's (the viewer's C key copies its view as these flags)."""
    from .camera import FOV_DEG

    g = p.add_argument_group("camera (instead of the scene's)")
    g.add_argument("--camera-position", metavar="X,Y,Z", help="where the camera is (m, world space)")
    g.add_argument("--camera-target", metavar="X,Y,Z", help="the point it looks at")
    g.add_argument("--camera-up", metavar="X,Y,Z", help="its up direction (default: the scene's)")
    g.add_argument("--fov", type=float, default=None, metavar="DEG", help="vertical field of view in degrees, {:g}..{:g} (default: the scene's)".format(*FOV_DEG))


def _triple(text: str, flag: str):
    import math

    import numpy as np

    parts = text.replace(" ", "").split(",")
    try:
        v = [float(x) for x in parts]
    except ValueError:
        v = []
    if len(v) != 3 or not all(math.isfinite(x) for x in v):
        raise UserError(f"{flag} {text!r}: expected three finite numbers X,Y,Z")
    return np.array(v, np.float64)


def camera_overrides(a, look: bool = True) -> dict:
    """The camera flags that were given, parsed: {position, target, up, fov_y} (any subset); look:
    a position, target (and up) that cannot look are refused here, before the scene loads."""
    out = {}
    for key, flag in (("position", "--camera-position"), ("target", "--camera-target"), ("up", "--camera-up")):
        text = getattr(a, flag[2:].replace("-", "_"), None)
        if text is not None:
            out[key] = _triple(text, flag)
    if "up" in out and not out["up"].any():  # (it was said to be "parallel to the view direction")
        raise UserError(f"--camera-up {a.camera_up!r}: the zero vector, which points nowhere (give a direction, "
                        "as 0,1,0)")
    fov = getattr(a, "fov", None)
    if fov is not None:
        from .camera import FOV_DEG

        if not (FOV_DEG[0] <= fov <= FOV_DEG[1]):
            raise UserError(f"--fov {fov:g}: outside {FOV_DEG[0]:g}..{FOV_DEG[1]:g} degrees")
        out["fov_y"] = float(fov)
    if look and "position" in out and "target" in out:  # a view that cannot look, refused before the scene loads
        _check_view(out["position"], out["target"], out.get("up"), True)
    return out


def _same_point(a, b) -> bool:
    import numpy as np

    return bool(np.linalg.norm(np.asarray(b, np.float64) - np.asarray(a, np.float64)) < 1e-9)


def _check_view(position, target, up, up_given: bool) -> None:
    """UserError for a camera that cannot look: at its own position, or with its up along the
    view direction (up None: not known yet)."""
    import numpy as np

    from .camera import up_along_view

    if _same_point(position, target):
        raise UserError("--camera-position and --camera-target: the same point (the camera has no direction)")
    if up is None:
        return
    view = np.asarray(target, np.float64) - np.asarray(position, np.float64)
    up = np.asarray(up, np.float64)
    if up_along_view(view, up):
        if up_given:
            raise UserError("--camera-up: parallel to the view direction (give another --camera-up)")
        raise UserError(f"the scene's up [{', '.join(f'{x:g}' for x in up)}]: parallel to the view direction "
                        "(give a --camera-up)")


def with_camera(scene, overrides: dict):
    """The scene with its camera changed by camera_overrides(); a camera that cannot look is refused."""
    import dataclasses

    if not overrides:
        return scene
    cam = dataclasses.replace(scene.camera, **overrides)
    _check_view(cam.position, cam.target, cam.up, "up" in overrides)
    return dataclasses.replace(scene, camera=cam)


def coordinate(x: float) -> str:
    """A camera coordinate as the C key writes it (the flags and the [camera] table): 6 significant
    digits, more over 100 m: down to 1e-4 m (a scene far out)."""
    x = float(x)
    return f"{x:.{max(6, math.floor(math.log10(abs(x))) + 5) if x else 6}g}"


def camera_flags(cam) -> str:
    """The flags that give this camera (what the viewer's C key copies)."""
    def vec(v):
        return ",".join(coordinate(x) for x in v)

    return (f"--camera-position {vec(cam.position)} --camera-target {vec(cam.target)} "
            f"--camera-up {vec(cam.up)} --fov {float(cam.fov_y):.6g}")


# Settings fields and the flags that set them (settings_from_args in reverse): (flag, kind) with
# kind "value" (--flag V), "off" (--flag when False), "on" (--flag when True), "onoff" (--flag on|off)
SETTING_FLAGS = {
    "width": ("--width", "value"), "height": ("--height", "value"), "dome_lights": ("--dome-lights", "value"),
    "shadow_size": ("--shadow-size", "value"), "direct": ("--no-direct", "off"),
    "spot_shadows": ("--spot-shadows", "on"), "area_lights": ("--area-lights", "value"),
    "soft_area_shadows": ("--soft-area-shadows", "onoff"), "soft_dome_shadows": ("--soft-dome-shadows", "onoff"),
    "light_culling": ("--light-culling", "onoff"), "indirect": ("--no-indirect", "off"), "vpls": ("--vpls", "value"),
    "vpl_seed": ("--vpl-seed", "value"), "rsm_size": ("--rsm-size", "value"), "rsm_cache": ("--rsm-cache", "onoff"),
    "rsm_budget": ("--rsm-budget", "value"), "vpl_eps": ("--vpl-eps", "value"),
    "gather_points": ("--gather-points", "value"), "shading": ("--shading", "value"), "tile": ("--tile", "value"),
    "block_sky": ("--block-sky", "onoff"), "edge_aa": ("--no-edge-aa", "off"), "ao": ("--no-ao", "off"),
    "ao_radius": ("--ao-radius", "value"), "ao_resolution": ("--ao-resolution", "value"),
    "exposure": ("--exposure", "value"), "tone_map": ("--tone-map", "value"), "anisotropy": ("--anisotropy", "value"),
}


def settings_flags(s: Settings) -> tuple[list[str], list[str]]:
    """The flags that give these settings where they differ from the defaults, and the names of
    the fields that differ but have no flag (the viewer's panel sets those)."""
    import dataclasses

    default = Settings()
    flags, unflagged = [], []
    for f in dataclasses.fields(s):
        v = getattr(s, f.name)
        if v == getattr(default, f.name):
            continue
        if f.name not in SETTING_FLAGS:
            unflagged.append(f"{f.name} = {v!r}")
            continue
        flag, kind = SETTING_FLAGS[f.name]
        if kind == "value":
            flags += [flag, f"{v:.6g}" if isinstance(v, float) else str(v)]
        elif kind == "onoff":
            flags += [flag, _on_off(v)]
        elif (kind == "off" and not v) or (kind == "on" and v):
            flags.append(flag)
    return flags, unflagged


def settings_from_args(a) -> Settings:
    s = Settings(
        width=a.width, height=a.height, dome_lights=a.dome_lights, shadow_size=a.shadow_size,
        direct=not a.no_direct, spot_shadows=a.spot_shadows, area_lights=a.area_lights, soft_area_shadows=a.soft_area_shadows == "on", soft_dome_shadows=a.soft_dome_shadows == "on", light_culling=a.light_culling == "on", indirect=not a.no_indirect, vpls=a.vpls, vpl_seed=a.vpl_seed, rsm_size=a.rsm_size,
        rsm_cache=a.rsm_cache == "on", rsm_budget=a.rsm_budget, vpl_eps=a.vpl_eps, gather_points=a.gather_points, shading=a.shading, tile=a.tile, block_sky=a.block_sky == "on",
        edge_aa=not a.no_edge_aa, ao=not a.no_ao, ao_radius=a.ao_radius, ao_resolution=a.ao_resolution, exposure=a.exposure, tone_map=a.tone_map,
        anisotropy=a.anisotropy,
    )
    try:
        s.validate()
    except UserError as exc:  # named by the flag the user typed, not the field
        names = getattr(exc, "setting", "").split("/")
        if names[0] and all(n in SETTING_FLAGS for n in names):
            raise UserError(f"{'/'.join(SETTING_FLAGS[n][0] for n in names)}: {exc.why}") from None
        raise
    return s


COMMANDS = ("capture", "view", "bench", "reference", "compare", "info")  # build_parser's, in its order


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    p = _Parser(prog="radiance", description=__doc__)
    p.add_argument("--version", action="version", version=f"radiance {__version__}")
    # (not required: no command is said with the commands, _main; argparse said "the following
    # arguments are required: command", of `radiance --version` too)
    sub = p.add_subparsers(dest="command", parser_class=_Parser)

    c = sub.add_parser("capture", help="render headless (EGL): a frame to PNG / HDR, or a sequence")
    c.add_argument("scene", help="built-in scene name, scene .toml, or mesh file (glTF/GLB/OBJ/PLY/STL/OFF)")
    c.add_argument("--out", required=True, metavar="F.png", help="PNG to write; with --frames N: a pattern (frames/f_%%04d.png), "
                                                 "or a .mp4 or .gif")
    c.add_argument("--hdr", metavar="F.exr", help="write the linear radiance (W/sr/m^2): F.exr (OpenEXR, float), F.hdr (RGBE), F.pfm (Portable Float Map) or F.npy (float32 H x W x 3)")
    c.add_argument("--buffers", metavar="DIR", help="directory for every pass's output as PNG")
    c.add_argument("--false-colour", metavar="F.png",
                   help="a false-colour picture (log scale, with its colour bar) of the luminance (cd/m^2) or illuminance (lux)")
    c.add_argument("--false-colour-of", choices=("luminance", "illuminance"), default=None,
                   help="luminance (the default): what each pixel shows; illuminance: the light falling on its surface")
    c.add_argument("--false-colour-range", metavar="LO,HI", default=None,
                   help="the scale's ends (default: the 1st and 99th percentiles)")
    c.add_argument("--aovs", metavar="F.exr", help="the linear buffers as one multi-layer OpenEXR: radiance, direct and "
                                                  "indirect irradiance, obscurance, occlusion, albedo, emission, glass, "
                                                  "normal, position, depth, mask, edge_weight, per_pixel")
    c.add_argument("--samples", type=_positive_int, default=1, metavar="N",
                   help="average N frames with sub-pixel offsets, other VPL sets and turned dome lights "
                        f"(anti-aliasing, less VPL noise and dome banding; N times the time), 1..{S.MAX_SAMPLES} (default %(default)s)")
    c.add_argument("--frames", type=_positive_int, default=None, metavar="N",
                   help="a sequence of N frames along a camera path (--camera-path, else the scene's bench path)")
    c.add_argument("--fps", type=float, default=None, metavar="FPS", help="frames per second of the sequence (default 30)")
    c.add_argument("--camera-path", metavar="F.json", help="a camera path the viewer recorded (P) for the sequence")
    c.add_argument("--sun-spin", type=float, default=0.0, metavar="DEG_PER_S", help="turn the sun about +Y in the sequence (default 0: still)")
    c.add_argument("--auto-exposure", default=None, metavar="MODE",
                   help="a sequence's automatic exposure: frame (the default: each frame's own), hold (the first "
                        "lit frame's for all) or adapt (eye adaptation toward each frame's, time constant --adaptation)")
    c.add_argument("--adaptation", type=float, default=None, metavar="S",
                   help="the time constant of --auto-exposure adapt in seconds (default 1)")
    add_render_options(c)
    add_camera_options(c)

    for name, (module, help_text) in PLUGINS.items():
        sp = sub.add_parser(name, help=help_text)
        mod = _plugin(module)
        if mod is not None:
            mod.add_arguments(sp)
        else:
            sp.add_argument("rest", nargs="*")
    return p


# Sub-commands that live in their own module: add_arguments(parser) and run(args) -> exit status.
PLUGINS = {
    "view": ("app.viewer", "interactive window with a live panel"),
    "bench": ("app.bench", "frame rate and per-pass timings"),
    "reference": ("app.reference", "path-traced ground truth (Mitsuba 3)"),
    "compare": ("app.compare", "error metrics between two images"),
    "info": ("app.info", "what the loader read from a scene (meshes, materials, lights)"),
}


def _plugin(module: str):
    import importlib.util

    if importlib.util.find_spec(module) is None:
        return None
    return importlib.import_module(module)


def _cmd_capture(a) -> int:
    from .capture import capture, capture_sequence, exposure_summary, is_sequence_path
    from .info import counted

    s = settings_from_args(a)
    frames = 1 if a.frames is None else a.frames
    # a sequence: several frames, or --frames 1 into a video or a pattern, or what moves in time
    sequence = frames > 1 or (a.frames is not None and is_sequence_path(a.out, a.hdr, a.aovs)) or a.camera_path or a.sun_spin
    camera = camera_overrides(a, look=not sequence)  # (a sequence takes none: said so, not how they cannot look)
    if sequence:
        if camera:
            raise UserError("--camera-position/--camera-target/--camera-up/--fov: one view; a sequence follows "
                            "--camera-path or the scene's bench path")
        given = [(a.buffers, "--buffers"), (a.false_colour, "--false-colour"),
                 (a.false_colour_range, "--false-colour-range"), (a.false_colour_of, "--false-colour-of")]
        for value, flag in given:
            if value is not None:
                raise UserError(f"{flag}: one frame's buffers only (not with --frames, --camera-path, --sun-spin)")
        fps = 30.0 if a.fps is None else a.fps
        mode = a.auto_exposure or "frame"
        info = capture_sequence(a.scene, s, a.out, frames, fps, a.hdr, a.camera_path, a.sun_spin,
                                samples=a.samples, aovs=a.aovs, auto_exposure=mode,
                                adaptation_s=a.adaptation)
        n = info["frames"]
        print(f"{a.out}: {counted(n, 'frame')} at {fps:g} FPS, {s.width}x{s.height}, {counted(info['triangles'], 'triangle')}, "
              f"load {info['load_s']:.2f} s, render {info['render_s']:.2f} s, {exposure_summary(info['exposure_ev'])}")
        return 0
    for value, flag in ((a.fps, "--fps"), (a.auto_exposure, "--auto-exposure"), (a.adaptation, "--adaptation")):
        if value is not None:  # (it was taken and left unused)
            raise UserError(f"{flag}: {'the frame rate' if flag == '--fps' else 'the exposure over the frames'} "
                            "of a sequence (give --frames N, --camera-path or --sun-spin)")
    if a.false_colour_of is not None and a.false_colour is None:
        raise UserError(f"--false-colour-of {a.false_colour_of}: what --false-colour F.png pictures (give that too)")
    fc_range = None
    if a.false_colour_range is not None:
        try:
            fc_range = tuple(float(x) for x in a.false_colour_range.split(","))
        except ValueError:
            fc_range = ()
        if len(fc_range) != 2:
            raise UserError(f"--false-colour-range {a.false_colour_range!r}: expected LO,HI")
    info = capture(a.scene, s, a.out, a.hdr, a.buffers, samples=a.samples, camera=camera, aovs=a.aovs,
                   false_colour=a.false_colour, false_colour_of=a.false_colour_of or "luminance",
                   false_colour_range=fc_range)
    print(f"{a.out}: {s.width}x{s.height}, {counted(info['triangles'], 'triangle')}, "
          f"load {info['load_s']:.2f} s, render {info['render_s']:.2f} s")
    return 0


def _dispatch(a) -> int:
    if a.command == "capture":
        return _cmd_capture(a)
    mod = _plugin(PLUGINS[a.command][0])
    if mod is None:
        raise UserError(f"radiance {a.command}: not yet available")
    return mod.run(a)


OUTPUT_FLAGS = ("json", "markdown", "plot", "out", "hdr", "aovs", "false_colour", "png", "screenshot")


def _report_to_stderr(a):
    """outputs.report_to_stderr of the command's outputs (OUTPUT_FLAGS that name a file), a
    capture sequence's frame-number pattern each file of its frames there now, which stdout's
    may be (`--out f_%04d.png > f_0000.png`: the shell made it)."""
    from .outputs import report_to_stderr

    named = [getattr(a, f) for f in OUTPUT_FLAGS if isinstance(getattr(a, f, None), str)]
    if a.command == "capture":
        from .capture import existing_frames

        frames = max(a.frames or 1, 1)
        return report_to_stderr(itertools.chain.from_iterable(existing_frames(p, frames) for p in named))
    return report_to_stderr(named)


def _format_warning(message, category, filename, lineno, line=None):
    from .scene import printable  # (a file's name with a newline in it broke the line: one warning, one line)

    return f"warning: {printable(str(message))}\n"


def _reader_gone(stream) -> bool:
    """Whether `stream` (sys.stdout, sys.stderr) is a pipe whose reader has gone (`radiance info x
    | head -1`)."""
    try:
        poll = select.poll()
        poll.register(stream.fileno(), select.POLLOUT)
        return any(events & select.POLLERR for _, events in poll.poll(0))
    except (AttributeError, OSError, ValueError):
        return False


@contextlib.contextmanager
def unwind_on_termination():
    """SIGTERM and SIGHUP (`timeout`, a closed terminal) end the command in the block by an
    exception, exit 128 + the signal's number, where they killed it at once: a capture left every
    temporary file it had written (180 hidden .h_N.npy.*.npy after 4 s of a sequence). The
    handlers are put back after it; none is set off the main thread or over a handler of the
    program's. (cli.main, outputs.run_script.)"""
    import threading

    from .interrupts import terminated

    kept = {}
    try:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGTERM, signal.SIGHUP):
                if signal.getsignal(sig) is signal.SIG_DFL:
                    kept[sig] = signal.signal(sig, terminated)
        yield
    finally:
        for sig, handler in kept.items():
            signal.signal(sig, handler)


def _print_any_file_name() -> None:
    """A file name that is not UTF-8 (its bytes decoded as surrogates) printed as its bytes, as in
    the C locale: a UTF-8 locale's strict stdout raised UnicodeEncodeError after the file was
    written (`capture --out $'\\xff.png'`: a traceback, exit 1)."""
    if getattr(sys.stdout, "errors", None) == "strict" and hasattr(sys.stdout, "reconfigure"):
        sys.stdout.reconfigure(errors="surrogateescape")


def _flush_stdout() -> None:
    """sys.stdout flushed where there is one: a command run with stdout closed (`>&-`) has None,
    and its flush was an AttributeError traceback, exit 1, after the outputs were written."""
    if sys.stdout is not None:
        sys.stdout.flush()


def main(argv: list[str] | None = None) -> int:
    from .outputs import guard_streams

    warnings.formatwarning = _format_warning
    _print_any_file_name()
    with unwind_on_termination(), guard_streams():
        return _main(argv)


def _main(argv: list[str] | None) -> int:
    def body() -> int:
        try:
            args = build_parser().parse_args(argv)
        except SystemExit:  # --help, or argparse's usage error
            _flush_stdout()
            raise
        if args.command is None:
            raise UserError(f"give a command: {', '.join(COMMANDS)} (radiance COMMAND --help says what it takes)")
        args.argv = list(sys.argv[1:] if argv is None else argv)  # what was asked (bench records it)
        with _report_to_stderr(args):
            code = _dispatch(args)
        _flush_stdout()  # here, so that a reader gone is seen in exit_status, not at the interpreter's exit
        return code

    return exit_status("radiance", body)


def exit_status(prog: str, body) -> int:
    """body()'s exit status, and the command's failures as the CLI ends them (the dev scripts'
    outputs.run_script too): a UserError one line `PROG: error: ...`, exit 2; a stdout or stderr
    full or failing (EIO) said where stderr can say it, exit 2; Ctrl-C 130; a reader gone 141."""
    try:
        return body()
    except UserError as exc:
        from .scene import printable  # (one line, whatever the names in it hold: scene.printable)

        return say_error(f"{prog}: error: {printable(str(exc))}")
    except StreamError as exc:
        return say_error(f"{prog}: {exc}")
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        return reader_gone_status()


def reader_gone_status() -> int:
    """In an `except BrokenPipeError`: where the reader of stdout or stderr went away, as `head`
    does, stop quietly with the status of a process killed by SIGPIPE (Python ignores the
    signal), the rest of the output to /dev/null; else the error goes up as it is."""
    # (stderr too: with an output into stdout the printed lines go there, _report_to_stderr)
    gone = [f for f in (sys.stdout, sys.stderr) if _reader_gone(f)]
    if not gone:
        raise
    for f in gone:
        os.dup2(os.open(os.devnull, os.O_WRONLY), f.fileno())
    return 128 + signal.SIGPIPE


if __name__ == "__main__":
    sys.exit(main())
