"""`radiance capture`: render one frame headless and write PNG / HDR / every pass's buffers; or,
with --frames N, a sequence along a camera path as numbered files or a video."""

from __future__ import annotations

import math
import os
import re
import time
import warnings
from pathlib import Path

import numpy as np

from . import images, outputs
from .context import create_context, release_context
from .errors import UserError, typed
from .frame import Frame
from .passes.direct import check_spot_maps
from .scene import load_scene
from .settings import MAX_SAMPLES, Settings


def buffer_images(frame: Frame) -> dict[str, np.ndarray]:
    """Viewable 8-bit pictures of every pass's output, by file stem."""
    out = {}
    pos = frame.read("gbuf_position")
    cover = pos[..., 3] > 0
    n = frame.read("gbuf_normal")[..., :3]
    out["gbuffer_normal"] = ((np.where(cover[..., None], n * 0.5 + 0.5, 0)) * 255 + 0.5).astype(np.uint8)
    alb = frame.read("gbuf_albedo")[..., :3]
    out["gbuffer_albedo"] = (images.srgb_encode(alb) * 255 + 0.5).astype(np.uint8)
    depth = np.where(cover, pos[..., 3], np.nan)
    out["gbuffer_depth"] = images.normalized(depth)
    out["shadow_atlas"] = images.normalized(frame.read("shadow_atlas")[..., 0], 0.0, 1.0)
    if frame.spot_shadow_keys:  # the spots' perspective maps (their own atlas)
        out["spot_atlas"] = _drawn_depth(frame.read("spot_atlas")[..., 0])
    ed = frame.read("e_direct")[..., :3]
    out["direct_irradiance"] = images.display(np.where(cover[..., None], ed, 0))
    for name, img in frame_extra_buffers(frame).items():
        out[name] = img
    out["radiance"] = frame.image()
    return out


def _drawn_depth(depth: np.ndarray) -> np.ndarray:
    """A perspective depth map over its drawn texels' own range, the cleared ones (1.0: nothing
    there) white as the sun's map shows them: over 0..1 its depths, all near 1, were a white
    picture."""
    drawn = depth < 1.0
    img = images.normalized(np.where(drawn, depth, np.nan))
    img[~drawn] = 255
    return img


# Every file stem buffer_images may write into --buffers DIR (a scene without glass, emitters or
# spots' shadow maps, or a run without indirect light or block shading, writes fewer): known
# before the scene loads, so that a clash of one of them with another output or a scene's file is
# refused before the work, not after the frame rendered (Outputs' own check stays behind it).
BUFFER_NAMES = ("gbuffer_normal", "gbuffer_albedo", "gbuffer_depth", "gbuffer_emission", "view_glass",
                "shadow_atlas", "shadow_glass", "spot_atlas", "spot_glass", "direct_irradiance",
                "rsm_flux", "rsm_normal", "vpls", "light_tiles", "edge_weight", "tile_map",
                "indirect_block", "indirect_pixel", "indirect_irradiance", "obscurance_raw",
                "obscurance_blurred", "radiance")


def check_buffers(buffers: str, named) -> list[tuple[Path, str]]:
    """UserError before any work unless --buffers DIR can hold its files (BUFFER_NAMES as PNGs:
    none an existing directory, each writable) and no output of `named` ((path, flag) pairs) is
    DIR or one of the directories above it. Returns the files as check_distinct's pairs."""
    outputs.check_dir(buffers, "--buffers")
    files = [(Path(buffers) / f"{n}.png", "--buffers") for n in BUFFER_NAMES]
    if Path(buffers).is_dir():
        for f, flag in files:
            outputs.check_file(f, flag)
    where = Path(os.path.realpath(buffers))
    for p, flag in named:
        if p is not None and Path(os.path.realpath(p)) in (where, *where.parents):
            raise UserError(f"{flag} {p}: a file where --buffers {buffers} needs a directory")
    return files


def aov_layers(frame: Frame) -> dict[str, np.ndarray]:
    """The frame's linear buffers as EXR layers (`capture --aovs F.exr`), what the composite
    combines: radiance = (albedo / pi (direct + obscurance occlusion indirect) + emission) glass.
    Units: radiance and emission W/sr/m^2, direct and indirect irradiance W/m^2, position (world)
    and depth (along the view axis, not the distance to the eye) m; normal: world space, unit,
    facing the camera; depth 0 and mask 0 where no surface was drawn (the formula holds where
    mask is 1: elsewhere the radiance is the background, through any glass); per_pixel 1 where
    a pixel was shaded per pixel (every surface pixel in pixel shading), 0 interpolated, 0.5
    interpolated with the sky per pixel, -1 no surface."""
    from .frame import read_texture
    from .passes.block import block_mode

    h, w = frame.size[1], frame.size[0]
    pos = frame.read("gbuf_position")
    cover = (pos[..., 3] > 0).astype(np.float32)
    alb = frame.read("gbuf_albedo").astype(np.float32)

    def full(tex, comps: int) -> np.ndarray:  # a 1 x 1 stand-in (the pass turned off) spread
        a = read_texture(tex).astype(np.float32)[..., :comps]
        return np.broadcast_to(a, (h, w, comps)).copy() if a.shape[:2] != (h, w) else a

    layers = {
        "": frame.hdr(),
        "direct": frame.read("e_direct")[..., :3],
        "indirect": full(frame.indirect_texture(), 3),
        "obscurance": full(frame.obscurance_texture(), 1)[..., 0],
        "occlusion": alb[..., 3],
        "albedo": alb[..., :3],
        "normal": frame.read("gbuf_normal")[..., :3],
        "position": pos[..., :3],
        "depth": pos[..., 3] * cover,
        "mask": cover,
    }
    # in every file, as the composite takes them in a scene without emitters or glass (black,
    # white): one set of layers for every scene of a dataset, and the formula as it stands
    for name, tex, none in (("emission", "gbuf_emission", 0.0), ("glass", "view_glass", 1.0)):
        if tex in frame.tex and frame.tex[tex].size == frame.size:
            layers[name] = frame.read(tex)[..., :3]
        else:
            layers[name] = np.full((h, w, 3), none, np.float32)
    layers["edge_weight"] = frame.passes["discontinuity"].weights()  # (made for the layer where no pass took them)
    if block_mode(frame.settings):
        layers["per_pixel"] = frame.read("pixel_mode")[..., 0]
    else:  # every pixel shaded per pixel: the block pass left its map unwritten (0s)
        layers["per_pixel"] = np.where(cover > 0, 1.0, -1.0)
    return {k: np.ascontiguousarray(v, np.float32) for k, v in layers.items()}


FALSE_COLOUR_QUANTITIES = {
    "luminance": "luminance (cd/m^2)",
    "illuminance": "illuminance on the surfaces (lux)",
}


def photometric(frame: Frame, what: str) -> np.ndarray:
    """(H, W) photometric values at 683 lm/W: the luminance each pixel shows (cd/m^2; the sky's
    too), or the illuminance on its surface (lux: direct + obscurance x occlusion x indirect
    irradiance, NaN where no surface was drawn)."""
    if what == "luminance":
        return images.to_photometric(frame.hdr())
    a = aov_layers(frame)
    e = a["direct"] + (a["obscurance"] * a["occlusion"])[..., None] * a["indirect"]
    return np.where(a["mask"] > 0, images.to_photometric(e), np.nan)


def false_colour_image(values: np.ndarray, label: str, value_range=None) -> tuple[np.ndarray, tuple]:
    """The false-colour picture of `values` (log scale, images.false_colour) with its colour bar
    to the right; the picture's pixels are the file's top-left H x W. Returns (image, (lo, hi))."""
    lo, hi = value_range if value_range is not None else images.false_colour_range(values)
    pic = images.false_colour(values, lo, hi)
    h, w = pic.shape[:2]
    legend = images.false_colour_legend(lo, hi, max(h, 240), label)
    out = np.full((max(h, legend.shape[0]), w + legend.shape[1], 3), 255, np.uint8)
    out[:h, :w] = pic
    out[:legend.shape[0], w:] = legend
    return out, (lo, hi)


def frame_extra_buffers(frame: Frame) -> dict[str, np.ndarray]:
    """Buffers of the passes that add them (indirect, tiles, obscurance), via Pass.buffers()."""
    out = {}
    for p in frame.passes.values():
        fn = getattr(p, "buffers", None)
        if fn is not None:
            out.update(fn())
    return out


def render_samples(frame: Frame, samples: int, camera=None, time_s: float | None = None,
                   progress: bool = False) -> np.ndarray:
    """The mean linear radiance of `samples` frames that differ in what a single frame fixes
    (app/accumulate.set_sample: a sub-pixel offset, the VPL set, a turn of the dome lights); the
    display then shows that mean. One sample is render() as it is. Every light's maps are
    re-rendered for each sample (the pool's budget is lifted: the turned dome lights are new).
    progress: a progress bar on stderr while the samples render."""
    import dataclasses

    from . import accumulate

    if samples <= 1:
        frame.render(camera=camera, time_s=time_s)
        return frame.hdr()
    base = frame.settings
    acc = None
    try:
        frame.update(dataclasses.replace(base, rsm_budget=10 ** 6))
        for i in outputs.progress_bar(range(samples), progress, desc="samples", unit="sample", leave=False):
            accumulate.set_sample(frame, i)
            frame.render(camera=camera, time_s=time_s)
            h = frame.hdr().astype(np.float64)
            acc = h if acc is None else acc + h
    finally:
        accumulate.set_sample(frame, 0)
        frame.update(base)
    mean = (acc / samples).astype(np.float32)
    tex = frame.tex["radiance"]
    rgba = np.concatenate([mean, np.ones(mean.shape[:2] + (1,), np.float32)], axis=2)[::-1]
    tex.write(np.ascontiguousarray(rgba, np.float32).tobytes())
    accumulate.show(frame, tex)
    return mean


def check_samples(samples: int) -> None:
    """--samples N: 1..MAX_SAMPLES frames averaged."""
    if not 1 <= samples <= MAX_SAMPLES:
        raise UserError(f"--samples {samples}: must be 1..{MAX_SAMPLES}")


def capture(scene_name: str, settings: Settings, out: str | None, hdr: str | None = None,
            buffers: str | None = None, log=print, samples: int = 1, camera: dict | None = None,
            aovs: str | None = None, false_colour: str | None = None, false_colour_of: str = "luminance",
            false_colour_range=None) -> dict:
    """Render once and write the requested files; returns timing facts. camera: overrides of the
    scene's camera (app.cli.camera_overrides); aovs: a multi-layer EXR of the linear buffers."""
    from .cli import with_camera

    settings.validate()
    check_samples(samples)
    if buffers and samples > 1:
        raise UserError("--buffers: one frame's buffers (not with --samples)")
    if aovs is not None:
        if samples > 1:
            raise UserError("--aovs: one frame's buffers (not with --samples)")
        if Path(aovs).suffix.lower() != ".exr":
            raise UserError(f"--aovs {aovs}: the buffers are written as one multi-layer OpenEXR (.exr)")
    if hdr is not None:
        images.check_hdr_path(hdr, "--hdr")
    if false_colour is not None:
        if Path(false_colour).suffix.lower() != ".png":
            raise UserError(f"--false-colour {false_colour}: the picture is written as PNG")
        if false_colour_of not in FALSE_COLOUR_QUANTITIES:
            raise UserError(f"--false-colour-of {false_colour_of}: one of {', '.join(FALSE_COLOUR_QUANTITIES)}")
        if false_colour_of != "luminance" and samples > 1:
            raise UserError(f"--false-colour-of {false_colour_of}: one frame's buffers (not with --samples)")
        if false_colour_range is not None and not (0 < false_colour_range[0] < false_colour_range[1] < math.inf):
            raise UserError(f"--false-colour-range {false_colour_range[0]:g},{false_colour_range[1]:g}: "
                            "need 0 < LO < HI, both finite (a log scale)")
    elif false_colour_range is not None:
        raise UserError("--false-colour-range: the scale of --false-colour F.png (give that too)")
    named = ((out, "--out"), (hdr, "--hdr"), (aovs, "--aovs"), (false_colour, "--false-colour"))
    for p, flag in named:
        if p is not None:
            check_frame_path(p, flag)
            outputs.check_file(p, flag)
    inputs = outputs.scene_inputs(scene_name)
    # (the buffers first: an output over one of them is named as the one that would overwrite it)
    outputs.check_distinct([*(check_buffers(buffers, named) if buffers else ()), *named], inputs=inputs)
    check_spot_maps(scene_name, settings)  # (before the meshes load and the GL context starts)
    t0 = time.perf_counter()
    scene = with_camera(load_scene(scene_name), camera or {})
    t_load = time.perf_counter() - t0
    ctx = create_context()
    try:
        frame = Frame(ctx, scene, settings)
        t1 = time.perf_counter()
        rad = render_samples(frame, samples, progress=samples > 1)
        ctx.finish()
        t_render = time.perf_counter() - t1
        warn_if_unlit(frame)
        rgb = frame.image()
        with outputs.Outputs(inputs) as outs:  # all land together, or none
            if buffers:
                bdir = outs.directory(buffers, "--buffers")
                for name, img in buffer_images(frame).items():
                    with outs.writing(bdir / f"{name}.png", "--buffers") as tmp:
                        images.write_png(tmp, img)
            if hdr:
                with outs.writing(hdr, "--hdr") as tmp:
                    images.write_radiance(tmp, rad)
            if aovs:
                with outs.writing(aovs, "--aovs") as tmp:
                    images.write_exr_layers(tmp, aov_layers(frame))
            if false_colour:
                values = images.to_photometric(rad) if false_colour_of == "luminance" else photometric(frame, false_colour_of)
                pic, (lo, hi) = false_colour_image(values, FALSE_COLOUR_QUANTITIES[false_colour_of], false_colour_range)
                with outs.writing(false_colour, "--false-colour") as tmp:
                    images.write_png(tmp, pic)
            if out:
                with outs.writing(out, "--out") as tmp:
                    images.write_png(tmp, rgb)
        if false_colour:
            log(f"{false_colour}: {false_colour_of} {lo:.4g} .. {hi:.4g} on a log scale")
        frame.release()
    finally:
        release_context(ctx)
    return {"load_s": t_load, "render_s": t_render, "triangles": scene.triangle_count}


# --auto-exposure: how a sequence's automatic exposure (no --exposure) goes from frame to frame.
AUTO_EXPOSURE_MODES = {
    "frame": "each frame's own (its log-average luminance to 0.18): the brightness follows the light",
    "hold": "the first frame's (with light), held for the whole sequence (pass it as --exposure to another run)",
    "adapt": "eye adaptation: the EV moves toward each frame's own by 1 - exp(-dt / --adaptation S) a frame",
}
DEFAULT_ADAPTATION_S = 1.0  # --adaptation: the time constant of `adapt` (63% of a step in 1 s)


def check_auto_exposure(mode: str, adaptation_s: float | None, settings: Settings) -> float:
    """UserError unless --auto-exposure is one of AUTO_EXPOSURE_MODES, --adaptation S (None: not
    given, DEFAULT_ADAPTATION_S) comes with `adapt` alone and is a finite time constant > 0, and a
    mode other than `frame` comes without --exposure (nothing automatic). The CLI and
    capture_sequence called from Python refuse alike. Returns the time constant (S, or the default)."""
    if mode not in AUTO_EXPOSURE_MODES:
        raise UserError(f"--auto-exposure {mode}: one of {', '.join(AUTO_EXPOSURE_MODES)}")
    if adaptation_s is None:
        adaptation_s = DEFAULT_ADAPTATION_S
    elif mode != "adapt":
        raise UserError(f"--adaptation {adaptation_s:g}: the time constant of --auto-exposure adapt (give that too)")
    if not (0.0 < adaptation_s < math.inf):
        raise UserError(f"--adaptation {adaptation_s:g}: the time constant in seconds, > 0 and finite")
    if mode != "frame" and settings.exposure is not None:
        raise UserError(f"--auto-exposure {mode}: how the automatic exposure goes; --exposure {settings.exposure:g} fixes it")
    return adaptation_s


class SequenceExposure:
    """The EV each frame of a sequence is shown at under an --auto-exposure mode: next(measured)
    takes the frame's own automatic EV (log2 of the tonemap pass's scale) and returns the EV to
    show it at. `adapt` moves in EV (log luminance, as the eye and game engines adapt): the
    first frame is its own; then ev += (measured - ev) (1 - exp(-dt / tau)), so a step of the
    light is 63% made up after tau seconds, whatever the frame rate. A black frame (metered
    False: nothing lit to average, its EV 0 a stand-in) neither sets nor moves the EV: `hold`
    takes the first frame with light (the black ones before it, black at any EV, are said to be
    at that one), `adapt` keeps its EV through it. `used`: the EV of each frame so far."""

    def __init__(self, mode: str, fps: float, adaptation_s: float = DEFAULT_ADAPTATION_S):
        self.mode, self.rate = mode, 1.0 - math.exp(-1.0 / (fps * adaptation_s))
        self.ev: float | None = None
        self.used: list[float] = []

    def next(self, measured: float, metered: bool = True) -> float:
        if self.mode == "frame":
            self.ev = measured
        elif metered and self.ev is None:
            self.ev = measured
            self.used = [measured] * len(self.used)
        elif metered and self.mode == "adapt":
            self.ev += (measured - self.ev) * self.rate
        shown = measured if self.ev is None else self.ev
        self.used.append(shown)
        return shown


def exact_ev(ev: float) -> str:
    """`ev` in the fewest decimals (at least 2) that --exposure turns into the same exposure scale
    the tonemap pass shows with (2^EV as its float32 uniform): the same PNG. Two decimals alone
    were up to 0.005 EV off, 0.35% of the scale: 15% of cornell's pixels one level apart."""
    scale = np.float32(2.0 ** ev)
    for decimals in range(2, 18):
        text = f"{ev:+.{decimals}f}"
        if np.float32(2.0 ** float(text)) == scale:
            return text
    return f"{ev:+.17g}"


def exposure_summary(evs: list[float]) -> str:
    """The summary line's words for the EVs a sequence was shown at: one value (exact_ev: passed
    as --exposure it gives the same frames), or first .. last to 2 decimals (and the range where
    it went beyond them)."""
    if not evs:
        return "exposure -"
    lo, hi, first, last = min(evs), max(evs), evs[0], evs[-1]
    if hi == lo:
        return f"exposure {exact_ev(first)} EV"
    text = f"exposure {first:+.2f} .. {last:+.2f} EV"
    if lo < min(first, last) - 0.005 or hi > max(first, last) + 0.005:
        text += f" (range {lo:+.2f} .. {hi:+.2f})"
    return text


VIDEO_SUFFIXES = (".mp4", ".gif")
GIF_MAX_FPS = 50.0  # 2 hundredths of a second a frame: browsers play 0 or 1 as 10


def gif_delay_ms(k: int, fps: float) -> int:
    """GIF frame k's delay (ms, whole hundredths of a second as the format stores them), the
    rounding carried from frame to frame so that frame k starts at k / fps to the hundredth:
    30 FPS is 30, 40, 30, ... ms (one delay of 30 ms for all would play 33.3 FPS). Worked out
    alone: a GIF written as it comes asks for each frame's (the whole list made again for each
    frame grew with the square of the count)."""
    return 10 * (round(100.0 * (k + 1) / fps) - round(100.0 * k / fps))


def _in_name(pattern: str) -> bool:
    """Whether the file name (not a directory: `runs/100%/f_%04d.png`) has a '%'."""
    return "%" in os.path.basename(pattern)


# the frame number in a pattern's file name: %d or %0Nd, as ffmpeg's image2 (f_%04d.png) reads it
_FRAME_NUMBER = re.compile(r"%(?:0[1-9][0-9]?)?d")


def _numbered(pattern: str, k: int, flag: str | None = None) -> str:
    """The pattern's file name with k for its one %d or %0Nd ('%%' is a '%'); its directories
    stay as they are. UserError for any other '%' (%s, %x, %f, %c, %5d, two numbers, ...): they
    wrote frames named in hex, with spaces or a NUL byte (a traceback), out of order."""
    head, name = os.path.split(pattern)
    rest = name.replace("%%", "")
    if rest.count("%") != 1 or len(_FRAME_NUMBER.findall(rest)) != 1:
        raise UserError(f"{flag + ' ' if flag else ''}{pattern}: not a frame-number pattern such as frames/f_%04d.png "
                        "(the file name needs one %d or %0Nd for the frame number, and %% for a '%')")
    return os.path.join(head, name % k) if head else name % k


def frame_path(pattern: str, k: int, flag: str | None = None) -> str:
    """Frame k's file of a sequence's --out/--hdr/--aovs (a pattern, or one file for one frame)."""
    return _numbered(pattern, k, flag) if _in_name(pattern) else pattern


def existing_frames(pattern: str, frames: int) -> list[str]:
    """The files of a sequence of `frames` frames for an output `pattern` that are there now (a
    link too), found among the names in the pattern's directory, not by naming every frame (a
    million frames' names were each looked at before a bad --fps was said); the name itself
    where it holds no valid frame number (check_sequence_outputs says what is wrong)."""
    if not _is_pattern(pattern):
        return [pattern]
    return _frames_among(_parts(pattern), _listed(_parts(pattern)[0]) or [], frames)


def _listed(folder: str, most: int | None = None) -> list[str] | None:
    """The names in the directory `folder` ('' the current one), sorted; None where it cannot be
    read (no such directory yet) or holds more than `most` names (read no further)."""
    names = []
    try:
        with os.scandir(folder or ".") as entries:
            for e in entries:
                if most is not None and len(names) == most:
                    return None
                names.append(e.name)
    except OSError:
        return None
    return sorted(names)


def _frames_among(parts: tuple, names: list[str], frames: int) -> list[str]:
    """The paths of those of `names` (in the directory of a pattern's _parts) that are its frames."""
    return [os.path.join(parts[0], n) for n in names if _frame_of(parts, n, frames) is not None]


def _parts(pattern: str) -> tuple[str, str, int, str]:
    """A frame-number pattern's directory, and its file name's text before the number, the
    number's width (%0Nd: N, %d: 0) and the text after it ('%%' as a '%')."""
    head, name = os.path.split(pattern)
    pieces = re.split(f"(%%|{_FRAME_NUMBER.pattern})", name)
    at = next(i for i, t in enumerate(pieces) if t.startswith("%") and t != "%%")
    text = "".join(pieces[:at]).replace("%%", "%"), "".join(pieces[at + 1:]).replace("%%", "%")
    return head, text[0], int(pieces[at][1:-1] or 0), text[1]


def _frame_of(parts: tuple, name: str, frames: int) -> int | None:
    """The frame (under `frames`) whose file name (not its directory) `name` is, of a pattern's
    _parts; None where it is none (f_7.png is no frame of f_%02d.png, f_007.png neither)."""
    _, pre, width, post = parts
    digits = name[len(pre):len(name) - len(post)]
    if len(name) <= len(pre) + len(post) or not (name.startswith(pre) and name.endswith(post)):
        return None
    if not (digits.isascii() and digits.isdigit()) or int(digits) >= frames:
        return None
    return int(digits) if str(int(digits)).zfill(width) == digits else None


def _first_shared_frame(p: tuple, q: tuple, frames: int, passed=frozenset()) -> tuple[int, int] | None:
    """(k, j): the first frame j of pattern q whose file name is pattern p's frame k's and none of
    `passed` (names there: streams, which two outputs may both write into), of _parts of two
    patterns in one directory (f_%04d.exr and f_%d.exr meet at 1000); None where none is. Worked
    out for each length the names can have (a few) instead of naming every frame: each character
    is one pattern's text, which the other's must match (a digit where it has its number), or a
    digit of both numbers (_least_shared_name)."""
    top = len(str(frames - 1))
    for lp in range(max(p[2], 1), max(p[2], top) + 1):
        lq = len(p[1]) + lp + len(p[3]) - len(q[1]) - len(q[3])
        if not max(q[2], 1) <= lq <= max(q[2], top):
            continue
        chars, free = [], []
        for i, (a, b) in enumerate(zip([*p[1], *[None] * lp, *p[3]], [*q[1], *[None] * lq, *q[3]])):
            if a is None and b is None:
                starts = (i == len(p[1]) and lp > max(p[2], 1)) or (i == len(q[1]) and lq > max(q[2], 1))
                chars.append("1" if starts else "0")
                free.append(i)
            elif a is None or b is None or a == b:
                chars.append(b if a is None else a)  # (_frame_of refuses a text that is not a digit)
            else:
                break
        else:
            shared = _least_shared_name(p, q, frames, chars, free, passed)
            if shared is not None:  # (longer names: later frames of both)
                return shared
    return None


def _least_shared_name(p: tuple, q: tuple, frames: int, chars: list, free: list, passed, at: int = 0):
    """_first_shared_frame's (k, j) among the names of one length: `chars` with its digits at
    the `free` positions from `at` on each at its least (0, or 1 where a number longer than its
    width starts), which makes both numbers the least they can be; those digits counted up from
    there, in order, past the names in `passed`. None where there is none (a name whose least
    digits put a number past `frames` ends the search there: any other is larger)."""
    least = chars[:]
    k, j = _frames_named(p, q, least, frames)
    if k is None or j is None:
        return None
    if at == len(free):
        return None if "".join(least) in passed else (k, j)
    for d in range(int(least[free[at]]), 10):
        least[free[at]] = str(d)
        shared = _least_shared_name(p, q, frames, least, free, passed, at + 1)
        if shared is not None or None in _frames_named(p, q, least, frames):
            return shared
    return None


def _frames_named(p: tuple, q: tuple, chars: list, frames: int) -> tuple[int | None, int | None]:
    """The frames of patterns p and q (_parts) whose file name is `chars` joined (_frame_of)."""
    return _frame_of(p, "".join(chars), frames), _frame_of(q, "".join(chars), frames)


# names of a directory read for each frame before its frames' files are checked by naming them
# instead (a frame's file checked, a file made and removed in its directory, costs more than
# reading tens of names)
LISTED_A_FRAME = 32


def _check_every_frame(named, frames: int, single, inputs) -> None:
    """_check_frame_files' check by naming and checking every frame's file: for a few frames in a
    directory of many names (a frame or two beside a long run's: faster than reading them), or
    one that cannot be read (its files unseen)."""
    every = list(single)
    for p, flag in named:
        for k in range(frames):
            outputs.check_file(frame_path(p, k), flag)
            every.append((frame_path(p, k), flag))
    outputs.check_distinct(every, inputs=inputs)


def _check_frame_files(named, frames: int, single, inputs) -> None:
    """outputs.check_file of the frames' files of `named` ((pattern, flag) pairs; a plain name of
    one frame too) and check_distinct of them, of `single` ((path, flag): a video) and `inputs`,
    as if every frame's name were checked (0.1 ms a name: 38 s for 200 000 frames of two
    patterns) but by the files there now: a pattern's first and last frames (its directory, its
    longest name) and the frames whose files are there (a directory, a read-only file, a link to
    another output's or the scene's file); two patterns in one directory share no name
    (_first_shared_frame)."""
    if frames <= 2:  # (its first and last frames are all)
        return _check_every_frame(named, frames, single, inputs)
    listed = {}
    for p, _ in named:
        folder = _parts(p)[0] if _is_pattern(p) else None
        if folder is not None and folder not in listed:
            listed[folder] = _listed(folder, LISTED_A_FRAME * frames)
    if None in listed.values():  # (a directory of many names for few frames, one not read)
        return _check_every_frame(named, frames, single, inputs)
    points, patterns = [((-1, 0), p, flag) for p, flag in single], []
    for i, (p, flag) in enumerate(named):
        if not _is_pattern(p):
            outputs.check_file(p, flag)
            points.append(((i, 0), p, flag))
            continue
        parts = _parts(p)
        for k in sorted({0, frames - 1}):
            outputs.check_file(frame_path(p, k), flag)
        streams = set()
        for f in _frames_among(parts, listed[parts[0]], frames):
            outputs.check_file(f, flag)
            points.append(((i, _frame_of(parts, os.path.basename(f), frames)), f, flag))
            if outputs.is_stream(Path(f)):
                streams.add(os.path.basename(f))
        patterns.append((i, p, flag, parts, outputs.same_file(parts[0] or "."), streams))
    points.sort(key=lambda e: e[0])
    outputs.check_distinct([(p, flag) for _, p, flag in points], inputs=inputs)

    def clash(first, second):
        (_, a, fa), (_, b, fb) = sorted((first, second), key=lambda e: e[0])
        raise UserError(f"{fb} {b}: the same file as {fa} {a} (one would overwrite the other)")

    for order, p, flag in points:  # (a file there, a link to a frame of another pattern)
        where, name = os.path.split(outputs.same_file(p))
        for i, q, qflag, parts, folder, _ in patterns:
            j = _frame_of(parts, name, frames) if where == folder else None
            if j is not None and (i, j) != order and not outputs.is_stream(Path(p)):
                clash((order, p, flag), ((i, j), frame_path(q, j), qflag))
    for n, (i, p, flag, parts, folder, streams) in enumerate(patterns):
        for _, q, qflag, qparts, qfolder, _ in patterns[n + 1:]:  # (a stream both write into: as two outputs may)
            shared = _first_shared_frame(parts, qparts, frames, streams) if folder == qfolder else None
            if shared is not None:
                clash(((0, 0), frame_path(p, shared[0]), flag), ((1, 0), frame_path(q, shared[1]), qflag))


def _is_pattern(p: str) -> bool:
    try:
        return _in_name(p) and _numbered(p, 0) != _numbered(p, 1)
    except UserError:
        return False


def warn_if_unlit(frame: Frame) -> None:
    """A warning when nothing lit the surfaces of the frame just rendered (no sun, or one of
    0 W/m^2, no dome lights, spots, point lights or area-light samples): its picture is black
    (but for emitters), which a capture wrote without a word."""
    if not (frame.dir_lights or frame.spots):
        warnings.warn(f"{frame.scene.name}: nothing lights the surfaces (no sun, sky, spots, point or area lights): "
                      "the image is black but for emissive surfaces", stacklevel=2)


def is_sequence_path(out: str, *more: str | None) -> bool:
    """Whether --out and `more` (--hdr, --aovs) with --frames name a sequence: --out a .mp4/.gif,
    or any of them a file name with a '%' (a frame-number pattern such as f_%04d.exr, which
    check_sequence_outputs holds to that)."""
    return any(_in_name(p) for p in (out, *more) if p is not None) or Path(out).suffix.lower() in VIDEO_SUFFIXES


def check_frame_path(path: str, flag: str) -> None:
    """UserError unless an output of a single frame names one file (not a frame-number
    pattern), and its --out a plain .png (not a video)."""
    if _is_pattern(path):
        raise UserError(f"{flag} {path}: a frame-number pattern is for a sequence (give --frames N)")
    suffix = Path(path).suffix.lower()
    if flag == "--out" and suffix in VIDEO_SUFFIXES:
        raise UserError(f"--out {path}: a single frame is written as .png; give --frames N for a GIF/MP4 sequence")
    if flag == "--out" and suffix != ".png":
        raise UserError(f"--out {path}: a single frame is written as .png, not {suffix or 'a file without a suffix'}")


def check_sequence_outputs(out: str, hdr: str | None, frames: int, aovs: str | None = None, inputs=()) -> str:
    """'video' or 'files' for a sequence's --out (a .mp4/.gif, or a pattern with %d; one frame
    may be a plain .png); --hdr and --aovs must be patterns too; no file is one of `inputs`
    ((path, name) pairs: the scene's files). UserError otherwise, before rendering."""
    def numbered(p, flag):
        return _in_name(p) and _numbered(p, 0, flag) != _numbered(p, 1, flag)

    kind = "video" if Path(out).suffix.lower() in VIDEO_SUFFIXES else "files"
    if kind == "files":
        if frames > 1 and not numbered(out, "--out"):
            raise UserError(f"--out {out}: a sequence needs a frame-number pattern (frames/f_%04d.png) or a .mp4 or .gif")
        if Path(out).suffix.lower() != ".png":
            raise UserError(f"--out {out}: the frames are PNG files (or give a .mp4 or .gif)")
    if hdr is not None:
        if frames > 1 and not numbered(hdr, "--hdr"):
            raise UserError(f"--hdr {hdr}: a sequence needs a frame-number pattern (frames/f_%04d.exr)")
        images.check_hdr_path(frame_path(hdr, 0, "--hdr"), "--hdr")
    if aovs is not None:
        if frames > 1 and not numbered(aovs, "--aovs"):
            raise UserError(f"--aovs {aovs}: a sequence needs a frame-number pattern (frames/aov_%04d.exr)")
        if Path(frame_path(aovs, 0, "--aovs")).suffix.lower() != ".exr":
            raise UserError(f"--aovs {aovs}: the buffers are written as one multi-layer OpenEXR (.exr) a frame")
    if kind == "files":
        frame_path(out, 0, "--out")  # one frame into a name with a '%': a pattern all the same
    if kind == "video":
        outputs.check_file(out, "--out")
    named = ((None if kind == "video" else out, "--out"), (hdr, "--hdr"), (aovs, "--aovs"))
    _check_frame_files([(p, flag) for p, flag in named if p is not None], frames,
                       [(out, "--out")] if kind == "video" else [], inputs)
    if kind == "video" and Path(out).suffix.lower() == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise UserError(f"--out {out}: writing MP4 needs imageio-ffmpeg "
                            "(python3 -m pip install 'radiance[video]'); a .gif or PNG frames need nothing more") from None
    return kind


# The frames are sRGB: converted to YUV by the BT.709 matrix (ffmpeg's default is BT.601's) into
# limited range, and the stream says so (primaries BT.709, transfer sRGB, matrix BT.709), so that
# a player does not guess the matrix from the frame size (BT.601 under 720 lines, a colour shift
# where it guesses other than the encoder used). Set on the frames (setparams), the tags go into
# both the H.264 stream (VUI) and the MP4 file's colour box (colr, nclx), which players that read
# the container take (given to x264 alone, the file had no colour box).
MP4_COLOUR = ("-vf", "scale=out_color_matrix=bt709:out_range=tv,"
                     "setparams=color_primaries=bt709:color_trc=iec61966-2-1:colorspace=bt709:range=tv")


def _free_index(index: np.ndarray, colours: int) -> int | None:
    """A palette index that `index` (a GIF frame's, of a palette of `colours`) does not use, for
    its transparent pixels: past its colours where the colour table's padding (to a power of
    two) has room, else one of its colours it does not use, else past its colours (the table
    grows); None where all 256 are used."""
    if colours < max(2, 1 << (colours - 1).bit_length()):
        return colours
    unused = np.flatnonzero(np.bincount(index.ravel(), minlength=colours) == 0)
    return int(unused[-1]) if unused.size else colours if colours < 256 else None


class _VideoWriter:
    """Frames (H, W, 3) uint8 into `tmp` as an MP4 (H.264, yuv420p, BT.709, by imageio-ffmpeg's ffmpeg)
    or an animated GIF (Pillow), by the suffix of `path`. ffmpeg runs as a pipe whose exit
    status finish() checks: an MP4 it could not finish (a full disk fails the trailer) is an
    OSError with ffmpeg's reason, not a truncated file."""

    def __init__(self, tmp: Path, path: str, fps: float):
        self.tmp, self.gif, self.fps = tmp, Path(path).suffix.lower() == ".gif", fps
        self.frames, self._gif, self._shown, self._ffmpeg, self._log = 0, None, None, None, None

    def add(self, rgb: np.ndarray) -> None:
        self.frames += 1
        if self.gif:
            self._add_gif(rgb)
            return
        if self._ffmpeg is None:
            import subprocess
            import tempfile

            import imageio_ffmpeg

            h, w = rgb.shape[:2]
            cmd = [imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-f", "rawvideo", "-vcodec", "rawvideo", "-s", f"{w}x{h}",
                   "-pix_fmt", "rgb24", "-r", repr(float(self.fps)), "-i", "-", "-an", "-vcodec", "libx264",
                   *MP4_COLOUR, "-pix_fmt", "yuv420p", "-crf", "10", "-v", "error", "-f", "mp4", str(self.tmp)]
            self._log = tempfile.TemporaryFile()  # ffmpeg's messages: the reason if it fails
            self._ffmpeg = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=self._log)
        try:
            self._ffmpeg.stdin.write(np.ascontiguousarray(rgb, np.uint8).tobytes())
        except BrokenPipeError:  # ffmpeg quit: its reason
            self._finish_ffmpeg()
            raise OSError("ffmpeg stopped taking frames") from None

    def _add_gif(self, rgb: np.ndarray) -> None:
        """Append a frame to the GIF as it comes (kept in memory till the end, 300 frames of
        640x480 held 490 MB), as Pillow's save(save_all=True) wrote it: quantized to its own
        palette of at most 256 colours, and after the first only the rectangle that differs from
        the frame before, its unchanged pixels transparent. A frame equal to the one before is a
        frame all the same (one pixel of it): Pillow merged it into the one before, adding the
        delays (a still camera's 4 frames were 1)."""
        from PIL import GifImagePlugin, Image

        im = Image.fromarray(rgb).convert("P", palette=Image.Palette.ADAPTIVE)  # as Pillow's save does
        # (getheader drops the palette's unused colours, in place, as save's optimize does)
        header = GifImagePlugin.getheader(im, info={"loop": 0, "optimize": True})[0]
        palette = im.getpalette()
        shown = np.frombuffer(bytes(palette), np.uint8).reshape(-1, 3)[np.asarray(im)]
        params = {"duration": gif_delay_ms(self.frames - 1, self.fps)}
        if self._gif is None:  # the first frame's palette is the file's (global) one
            self._gif = open(self.tmp, "wb")
            self._gif.writelines(header)
            self._gif.writelines(GifImagePlugin.getdata(im, **params))
        else:
            changed = (shown != self._shown).any(axis=2)
            rows, cols = np.flatnonzero(changed.any(axis=1)), np.flatnonzero(changed.any(axis=0))
            y0, y1, x0, x1 = (rows[0], rows[-1] + 1, cols[0], cols[-1] + 1) if rows.size else (0, 1, 0, 1)
            index, changed = np.asarray(im)[y0:y1, x0:x1].copy(), changed[y0:y1, x0:x1]
            if not changed.all():  # the pixels shown already: transparent (smaller)
                free = _free_index(index, len(palette) // 3)
                if free is not None:
                    palette += [0, 0, 0] * (free + 1 - len(palette) // 3)  # (the colour table covers it)
                    index[~changed] = params["transparency"] = free
            part = Image.fromarray(index, "P")
            part.putpalette(palette)
            self._gif.writelines(GifImagePlugin.getdata(part, (int(x0), int(y0)), include_color_table=True, **params))
        self._gif.flush()  # (the frame on disk, not in a buffer: what a full disk fails, it fails now)
        self._shown = shown

    def finish(self) -> None:
        if self._gif is not None:
            self._gif.write(b";")  # the GIF's trailer
            self._gif.close()
            self._gif = None
        if self._ffmpeg is not None:
            self._finish_ffmpeg()

    def _finish_ffmpeg(self) -> None:
        """Close ffmpeg's input, wait for it; OSError (its last message) unless it exited 0."""
        p, log = self._ffmpeg, self._log
        self._ffmpeg = self._log = None
        try:
            try:
                p.stdin.close()
            except BrokenPipeError:
                pass
            rc = p.wait()
            if rc != 0:
                log.seek(0)
                lines = [ln.strip() for ln in log.read().decode("utf-8", "replace").splitlines() if ln.strip()]
                why = lines[-1] if lines else f"exit status {rc}"
                if why.startswith("[") and "] " in why:  # '[out#0/mp4 @ 0x55...] Error writing trailer: ...'
                    why = why.split("] ", 1)[1]
                raise OSError(f"ffmpeg: {why}")
        finally:
            log.close()

    def close(self) -> None:
        """Stop ffmpeg without a check (a run that failed elsewhere discards the file)."""
        if self._gif is not None:
            self._gif.close()
            self._gif = None
        if self._ffmpeg is not None:
            p, self._ffmpeg = self._ffmpeg, None
            p.kill()
            p.wait()
            try:
                p.stdin.close()
            except BrokenPipeError:  # (frames still buffered for it: it replaced a Ctrl-C's exit 130 by a traceback)
                pass
            self._log.close()
            self._log = None


def capture_sequence(scene_name: str, settings: Settings, out: str, frames: int, fps: float = 30.0,
                     hdr: str | None = None, camera_path: str | None = None, sun_spin: float = 0.0,
                     progress: bool = True, samples: int = 1, aovs: str | None = None,
                     auto_exposure: str = "frame", adaptation_s: float | None = None) -> dict:
    """Render `frames` frames at 1/fps apart along a camera path: --camera-path's (a file the
    viewer records with P), else the scene's bench path (its [bench] key frames, else an orbit);
    spots spin at their rate and the sun turns by sun_spin degrees per second. Writes numbered
    PNGs (and HDR files, and multi-layer EXRs of the buffers: a dataset of G-buffers and
    radiance) or one video, each beside its target first and all renamed into place at the end:
    on failure none is left (and files of an earlier run stay as they were). auto_exposure: how
    the automatic exposure goes from frame to frame (AUTO_EXPOSURE_MODES; adaptation_s: the time
    constant of `adapt`, None for DEFAULT_ADAPTATION_S, refused with another mode as the CLI
    refuses it: check_auto_exposure); the HDR outputs are the radiance before exposure whatever
    it is. The result's "exposure_ev" is the EV each frame was shown at."""
    import contextlib
    import dataclasses

    from . import accumulate
    from .bench import camera_at, check_sun_spin, refuse_sunless, spun_sun
    settings.validate()
    check_samples(samples)
    adaptation_s = check_auto_exposure(auto_exposure, adaptation_s, settings)
    if frames < 1 or not (0.1 <= fps <= 240.0):
        raise UserError(f"--frames {frames} / --fps {typed(fps)}: need at least 1 frame and 0.1..240 frames per second")
    if Path(out).suffix.lower() == ".gif" and fps > GIF_MAX_FPS:
        raise UserError(f"--fps {typed(fps)}: a GIF's frame delays are whole hundredths of a second and players slow "
                        f"those under 0.02 s to 0.1 s: at most {GIF_MAX_FPS:g} for a .gif (or give a .mp4 or PNG frames)")
    if Path(out).suffix.lower() == ".mp4" and (settings.width % 2 or settings.height % 2):
        raise UserError(f"--out {out}: an MP4 (H.264, yuv420p) needs an even width and height, not "
                        f"{settings.width}x{settings.height} (ffmpeg would stretch every frame; or give a .gif or PNG frames)")
    if aovs is not None and samples > 1:
        raise UserError("--aovs: one frame's buffers (not with --samples)")
    inputs = outputs.scene_inputs(scene_name)
    kind = check_sequence_outputs(out, hdr, frames, aovs, inputs=inputs)
    check_sun_spin(sun_spin, [scene_name], "capture")  # before the meshes load
    check_spot_maps(scene_name, settings)
    path = None
    if camera_path is not None:
        from .viewer_input import CameraPath

        path = CameraPath.load(camera_path)
    t0 = time.perf_counter()
    scene = dataclasses.replace(load_scene(scene_name))
    t_load = time.perf_counter() - t0
    refuse_sunless(sun_spin, [scene.name] if scene.sun is None else [], "capture")  # (it turned nothing, in silence)
    if path is not None and path.scene and path.scene != scene.name:
        warnings.warn(f"--camera-path {camera_path}: recorded in scene {path.scene!r}, rendered in {scene.name!r}",
                      stacklevel=2)
    base_sun = scene.sun
    ctx = create_context()
    try:
        with contextlib.ExitStack() as stack:
            # every file is written beside its target and all are renamed into place at the end
            outs = stack.enter_context(outputs.Outputs(inputs))  # (inputs: check_sequence_outputs' check again)
            video = None
            if kind == "video":
                video = _VideoWriter(outs.temp(out, "--out"), out, fps)
                stack.callback(video.close)
            bar = None
            if progress:
                bar = stack.enter_context(outputs.progress_bar(total=frames, unit="frame", desc=f"capture {scene.name}",
                                                               leave=False))
            frame = Frame(ctx, scene, settings)
            stack.callback(frame.release)
            exposure = SequenceExposure(auto_exposure, fps, adaptation_s)
            t1 = time.perf_counter()
            for k in range(frames):
                t = k / fps
                if sun_spin and base_sun is not None:
                    frame.scene.sun = spun_sun(base_sun, sun_spin, t)
                rad = render_samples(frame, samples, path.at(t) if path is not None else camera_at(scene, t), t)
                if k == 0:
                    warn_if_unlit(frame)
                tonemap = frame.passes["tonemap"]
                measured = math.log2(max(float(tonemap.exposure_scale), 1e-30))
                ev = exposure.next(measured, tonemap.metered)
                if ev != measured:  # (held or adapting: shown again at the sequence's EV, edge AA
                    # as render() (one sample) or render_samples (a mean: without) applied it)
                    accumulate.show(frame, ev=ev, edge_aa=frame.settings.edge_aa and samples <= 1)
                rgb = frame.image()
                if video is not None:
                    with outs.guard(out, "--out"):
                        video.add(rgb)
                else:
                    with outs.writing(frame_path(out, k), "--out") as tmp:
                        images.write_png(tmp, rgb)
                if hdr is not None:
                    with outs.writing(frame_path(hdr, k), "--hdr") as tmp:
                        images.write_radiance(tmp, rad)
                if aovs is not None:
                    with outs.writing(frame_path(aovs, k), "--aovs") as tmp:
                        images.write_exr_layers(tmp, aov_layers(frame))
                if bar is not None:
                    bar.update(1)
            ctx.finish()
            t_render = time.perf_counter() - t1
            if video is not None:
                with outs.guard(out, "--out"):
                    video.finish()
    finally:
        release_context(ctx)
    return {"load_s": t_load, "render_s": t_render, "triangles": scene.triangle_count, "frames": frames,
            "exposure_ev": exposure.used}
