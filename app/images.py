"""Image I/O: atomic writes (temp file + rename), PNG via Pillow, linear radiance as .npy, OpenEXR,
Radiance RGBE (.hdr) or Portable Float Map (.pfm), buffer views."""

from __future__ import annotations

import io
import math
import re
from pathlib import Path

import numpy as np
from PIL import Image

from .errors import NonFiniteRadiance, UnwritableOutput, UserError
from .outputs import atomic_path, warn_of_output


def write_png(path, img: np.ndarray) -> None:
    """(H, W, 3|4) uint8 (or float in [0, 1]) -> PNG, top row first."""
    if img.dtype != np.uint8:
        img = (np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8)
    with atomic_path(path) as tmp:
        Image.fromarray(np.ascontiguousarray(img)).save(tmp, format="PNG")


def write_npy(path, arr: np.ndarray) -> None:
    buf = io.BytesIO()  # np.save into a real file writes with fwrite(), whose short write on a full disk
    np.save(buf, np.ascontiguousarray(arr, np.float32))  # is "12288 requested and 992 written"; write() says ENOSPC
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(buf.getbuffer())


def of_its_pixels(n: int, total: int, one: str, many: str) -> str:
    """How many of an image's `total` pixels a message is about, the verb in their number: '1 of
    its 4 pixels is' (one = 'is'), '2 of its 4 pixels are' (many = 'are'), 'its one pixel is'."""
    if total == 1:
        return f"its one pixel {one}"
    return f"{n} of its {total} pixels {one if n == 1 else many}"


FLOAT32_MAX = float(np.finfo(np.float32).max)  # radiance and scene values go to the GPU as float32

# Linear radiance files: float32 .npy (H, W, 3), OpenEXR (32-bit float R, G, B; ZIP), RGBE .hdr,
# Portable Float Map .pfm (32-bit float R, G, B, little-endian)
HDR_SUFFIXES = (".npy", ".exr", ".hdr", ".pfm")
HDR_FORMATS = ".npy, .exr, .hdr or .pfm"  # HDR_SUFFIXES as the messages name them


# images of display-encoded values (8 or 16 bits): no radiance, though they are images
LDR_IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".webp", ".bmp", ".tga", ".gif")


def is_hdr_path(path) -> bool:
    return Path(path).suffix.lower() in HDR_SUFFIXES


def check_hdr_path(path, flag: str) -> None:
    """UserError unless `path` names a radiance format this module writes (checked before rendering)."""
    if not is_hdr_path(path):
        raise UserError(f"{flag} {path}: the linear radiance is written as {HDR_FORMATS}, "
                        f"not {Path(path).suffix or 'a file without a suffix'}")


def write_radiance(path, img: np.ndarray) -> None:
    """(H, W, 3) linear radiance, top row first, in the format the suffix names. Each writer takes
    the values as given: .npy, .exr and .pfm hold them as float32, RGBE scales a pixel beyond its
    range down, its channels' ratios kept (a float64 pixel cast to float32 first had its channels
    beyond float32 at inf, and then its finite ones written as 0)."""
    img = np.asarray(img)[..., :3]
    suffix = Path(path).suffix.lower()
    if suffix not in HDR_SUFFIXES:
        check_hdr_path(path, "output")
    if suffix != ".hdr":
        with np.errstate(over="ignore"):  # (beyond float32: inf, said as such below)
            img = np.asarray(img, np.float32)
    with atomic_path(path) as tmp:
        if suffix == ".hdr":
            write_rgbe(tmp, img)  # (NaN refused)
            _say_non_finite(np.isinf(img).any(axis=-1), "infinite, written at RGBE's largest (-inf as 0)")
            return
        {".npy": write_npy, ".exr": write_exr, ".pfm": write_pfm}[suffix](tmp, img)
        _say_non_finite(~np.isfinite(img).all(axis=-1), "NaN or infinite, kept in the file")


def _say_non_finite(bad: np.ndarray, what: str) -> None:
    """A NonFiniteRadiance warning where any of an image's pixels are `bad` ((H, W) bools): how many,
    `what` became of them, and that a frame should have none; named after the output being
    written, once per output (outputs.warn_of_output)."""
    n = int(np.count_nonzero(bad))
    if n:
        warn_of_output(f"{of_its_pixels(n, bad.size, 'is', 'are')} {what}: a rendered frame should have none (a "
                       "bad scene value or a pass bug)", NonFiniteRadiance)


def read_radiance(path) -> np.ndarray:
    """A .npy, .exr, .hdr or .pfm file as (H, W, C) float32, top row first (C = 3, or 1..4 for
    .npy; a grey .exr or .pfm repeated in 3); ValueError."""
    suffix = Path(path).suffix.lower()
    if suffix == ".npy":
        with open(path, "rb") as f:
            magic = f.read(6)
        if magic != b"\x93NUMPY":  # else np.load takes it for a pickle and suggests allow_pickle
            raise ValueError("not a .npy file (it does not start with the NumPy header)")
        try:
            a = np.load(path)
        except Exception as exc:
            raise ValueError(f"not a readable .npy ({exc})") from None
        if a.dtype.kind not in "biuf":  # (complex and structured arrays were cast without a word)
            raise ValueError(f"holds {a.dtype} values, not real numbers")
        if a.dtype.kind == "f" and a.dtype.itemsize > 4 and a.size:
            wide = np.where(np.isfinite(a), a, 0.0)
            v = float(wide.flat[np.argmax(np.abs(wide))])
            if abs(v) > FLOAT32_MAX:  # (the cast made it inf, called "non-finite" as if the file held one)
                raise ValueError(f"has a value {v:g}, beyond float32's range (+-{FLOAT32_MAX:.3g}), the "
                                 "precision radiance is computed in")
        if a.ndim == 2:
            a = a[..., None]
        return np.asarray(a, np.float32)
    if suffix == ".exr":
        return read_exr(path)
    if suffix == ".hdr":
        return read_rgbe(path)
    if suffix == ".pfm":
        return read_pfm(path)
    if suffix in LDR_IMAGE_SUFFIXES:  # (a PNG sky was an "unknown radiance format", as if not an image)
        raise ValueError(f"a {suffix} image holds no radiance (its values are display-encoded): radiance is read "
                         f"from {HDR_FORMATS}")
    raise ValueError(f"unknown radiance format {suffix!r} ({HDR_FORMATS})")


def _write_exr_file(path, channels: dict) -> None:
    """channels ({name: float32 array}) as a scanline OpenEXR, ZIP-compressed. OpenEXR reports a
    failed write (disk full, file too large) as RuntimeError: it is raised as the OSError it is."""
    import OpenEXR

    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    exr = OpenEXR.File(header, channels)
    try:
        exr.write(str(path))
    except RuntimeError as exc:  # 'Failed to write pixel data to image file "F". File too large.'
        raise OSError(str(exc).rstrip(".").rsplit(". ", 1)[-1]) from exc


def write_exr(path, img: np.ndarray) -> None:
    """(H, W, 3) float32 as a scanline OpenEXR with FLOAT R, G, B channels, ZIP-compressed."""
    _write_exr_file(path, {"RGB": np.ascontiguousarray(img, np.float32)})


def write_exr_layers(path, layers: dict) -> None:
    """A multi-layer OpenEXR (32-bit float, ZIP): {layer: (H, W, C) or (H, W) array}. Layer ""
    gives the default R, G, B (what viewers show first); others are `layer.R/G/B` for 3 channels
    named like colour, `layer.X/Y/Z` for vectors (a name in VECTOR_LAYERS), `layer.Y` for one."""
    channels, bad, where = {}, None, []
    for name, arr in layers.items():
        with np.errstate(over="ignore"):  # (beyond float32: inf, said as such below)
            a = np.asarray(arr, np.float32)
        if a.ndim == 2:
            names = ["Z" if name == "depth" else "Y"]
            a = a[..., None]
        else:
            names = list("XYZ" if name in VECTOR_LAYERS else "RGB")[:a.shape[2]]
        for i, ch in enumerate(names):
            channels[f"{name}.{ch}" if name else ch] = np.ascontiguousarray(a[..., i])
        layer_bad = ~np.isfinite(a).all(axis=-1)
        if layer_bad.any():
            where.append(name or "RGB")
        bad = layer_bad if bad is None else bad | layer_bad
    with atomic_path(path) as tmp:
        _write_exr_file(tmp, channels)
        if bad is not None:
            _say_non_finite(bad, f"NaN or infinite (layer{'s' if len(where) > 1 else ''} {', '.join(where)}), "
                                 "kept in the file")


VECTOR_LAYERS = ("normal", "position")


def read_exr_channels(path) -> dict[str, np.ndarray]:
    """Every channel of an OpenEXR file's first part by its full name, (H, W) float32."""
    import OpenEXR

    with OpenEXR.File(str(path), separate_channels=True) as f:
        return {k: np.asarray(v.pixels, np.float32) for k, v in f.channels().items()}


def read_exr(path) -> np.ndarray:
    """An OpenEXR file's first part as (H, W, 3) float32 (R, G, B; a Y-only file is grey)."""
    import OpenEXR

    try:
        with OpenEXR.File(str(path), separate_channels=True) as f:
            ch = {k: np.asarray(v.pixels, np.float32) for k, v in f.channels().items()}
    except Exception as exc:
        raise ValueError(f"not a readable OpenEXR file ({exc})") from None
    if all(k in ch for k in "RGB"):
        return np.stack([ch["R"], ch["G"], ch["B"]], axis=-1)
    if "Y" in ch:
        return np.repeat(ch["Y"][..., None], 3, axis=-1)
    raise ValueError(f"no R, G, B (or Y) channels, only {sorted(ch)}")


MAX_RGBE_SIDE = 32768  # pixels per side a .hdr file may have (a header claiming more is refused)
# pixels a .hdr file may have in all (a header claiming more is refused before any is read): 2^28,
# a 16384 x 16384 map or a 2:1 one of 23170 x 11585, 1 GB of decoded bytes and 3 GB of float32
# radiance; old-style run-length repeats fill 32768 x 32768 from 384 KiB (a pixel and two repeats
# a scanline: 12 bytes x 32768)
MAX_RGBE_PIXELS = 1 << 28
# Radiance's RGB: its primaries (Rec.709's, but green at x 0.290) and an equal-energy white
# (X = Y = Z is R = G = B), as its color.h has them; an XYZE file is read through the inverse
# of their RGB -> XYZ matrix, as ra_xyze makes it an RGBE file (whose numbers are read as they are)
RADIANCE_PRIMARIES = ((0.640, 0.330), (0.290, 0.600), (0.150, 0.060))
RADIANCE_WHITE = (1.0 / 3.0, 1.0 / 3.0)
# the renderer's working RGB as a PRIMARIES= line has it (rx ry gx gy bx by wx wy): Rec.709's
# primaries with D65 white (sRGB's)
WORKING_RGB = (0.640, 0.330, 0.300, 0.600, 0.150, 0.060, 0.3127, 0.3290)
# PRIMARIES= lines whose pixels are read as they are, to within RGBE_PRIMARIES_TOLERANCE a
# coordinate: Radiance's own (what a file without the line has) and the working RGB
UNCONVERTED_PRIMARIES = (sum(RADIANCE_PRIMARIES, ()) + RADIANCE_WHITE, WORKING_RGB)
RGBE_PRIMARIES_TOLERANCE = 1e-3
# Radiance's von Kries white balance (its spec_rgb.c vkmat, "Sharp primary matrix"): XYZ -> the
# cone-like space whose channels are scaled from one white to another
SHARP_MATRIX = np.array([[1.2694, -0.0988, -0.1706], [-0.8364, 1.8006, 0.0357], [0.0297, -0.0315, 1.0018]])


def _white_xyz(white) -> np.ndarray:
    """A white's chromaticity (x, y) as CIE XYZ at Y = 1."""
    wx, wy = white
    return np.array([wx / wy, 1.0, (1.0 - wx - wy) / wy])


def _chromaticities(primaries, white) -> tuple[np.ndarray, np.ndarray]:
    """The 3 x 3 matrix whose columns are the primaries' (x, y, 1 - x - y), of their chromaticities
    (x, y), and the white's CIE XYZ at Y = 1 (_white_xyz)."""
    return np.array([[x, y, 1.0 - x - y] for x, y in primaries]).T, _white_xyz(white)


def rgb_to_xyz_matrix(primaries, white) -> np.ndarray:
    """The 3 x 3 matrix taking linear RGB with these primaries' and white's chromaticities (x, y)
    to CIE XYZ, white at R = G = B = 1 to Y = 1 (a primary may have y = 0: XYZ's own do)."""
    xyz, w = _chromaticities(primaries, white)
    return xyz * np.linalg.solve(xyz, w)


def _primaries_and_white(v) -> tuple[list[tuple[float, float]], tuple[float, float]]:
    """A PRIMARIES= line's 8 numbers (rx ry gx gy bx by wx wy) as rgb_to_xyz_matrix takes them:
    the three primaries' (x, y), and the white's."""
    return list(zip(v[0:6:2], v[1:6:2])), tuple(v[6:8])


XYZ_TO_RADIANCE_RGB = np.linalg.inv(rgb_to_xyz_matrix(RADIANCE_PRIMARIES, RADIANCE_WHITE))
XYZ_TO_WORKING_RGB = np.linalg.inv(rgb_to_xyz_matrix(*_primaries_and_white(WORKING_RGB)))
# Radiance's WHTEFFICACY (color.h), lm/W: its XYZE pixels over their EXPOSURE= are photometric
# (Y in cd/m^2), these lumens a watt its radiometric RGB's (ra_xyze writes EXPOSURE=1/179 beside
# the radiometric XYZ of an RGBE file, ra_xyze -r EXPOSURE=179 with the RGB of an XYZE one)
WHITE_EFFICACY = 179.0


def white_balance_matrix(white, to) -> np.ndarray:
    """The 3 x 3 von Kries transform of CIE XYZ from the white (x, y) to the white `to`, in
    SHARP_MATRIX's space, as Radiance's compxyzWBmat makes it (the one white's XYZ at Y = 1 to
    the other's; back through the matrix's exact inverse, where Radiance has one to 4 digits, ivkmat)."""
    cone = SHARP_MATRIX @ _white_xyz(white)
    return np.linalg.solve(SHARP_MATRIX, ((SHARP_MATRIX @ _white_xyz(to)) / cone)[:, None] * SHARP_MATRIX)


def _last_header_line(lines: list[bytes], key: bytes) -> bytes | None:
    """The last of a Radiance header's lines that starts with key (b"FORMAT="), as its readers
    keep the last; None without one."""
    return next((line for line in reversed(lines) if line.startswith(key)), None)


def rgbe_primaries(lines: list[bytes]) -> tuple[float, ...] | None:
    """The 8 chromaticities (rx ry gx gy bx by wx wy) of a Radiance RGBE file's last PRIMARIES=
    line (the one its readers keep); None without one, for one of eight zeros (Photoshop's, Poly
    Haven's and ImageMagick's files say so: unknown, read as Radiance's own) and for one within
    RGBE_PRIMARIES_TOLERANCE of UNCONVERTED_PRIMARIES. Raises ValueError for one that is not 8
    numbers, a white's y of 0, primaries on one line or a white outside their triangle."""
    key = b"PRIMARIES="
    found = _last_header_line(lines, key)
    if found is None:
        return None
    bad = f"malformed header line {found.decode(errors='replace')!r}"
    try:
        v = tuple(float(x) for x in found[len(key):].split())
    except ValueError:
        v = ()
    if len(v) != 8 or not all(map(math.isfinite, v)):
        raise ValueError(f"{bad} (expected 8 numbers: rx ry gx gy bx by wx wy)")
    if not any(v) or any(max(abs(a - b) for a, b in zip(v, w)) <= RGBE_PRIMARIES_TOLERANCE for w in UNCONVERTED_PRIMARIES):
        return None
    if abs(v[7]) < 1e-4:
        raise ValueError(f"{bad} (its white's y is 0)")
    xyz, w = _chromaticities(*_primaries_and_white(v))
    if abs(np.linalg.det(xyz)) < 1e-4:
        raise ValueError(f"{bad} (its primaries lie on one line: no colours between them)")
    if (np.linalg.solve(xyz, w) <= 0).any():
        raise ValueError(f"{bad} (its white lies outside its primaries' triangle)")
    return v


def rgbe_format(lines: list[bytes]) -> str:
    """The pixel format a Radiance RGBE file's header lines name: its last FORMAT= line's value
    (up to white space, as Radiance's formatval reads it), 32-bit_rle_rgbe without one. Raises
    ValueError for any other than 32-bit_rle_rgbe and 32-bit_rle_xyze."""
    key = b"FORMAT="
    line = _last_header_line(lines, key)
    fmt = "32-bit_rle_rgbe" if line is None else (line[len(key):].split() or [b""])[0].decode(errors="replace")
    if fmt not in ("32-bit_rle_rgbe", "32-bit_rle_xyze"):
        raise ValueError(f"unsupported FORMAT={fmt} (a .hdr holds 32-bit_rle_rgbe or 32-bit_rle_xyze pixels)")
    return fmt


def rgbe_matrix(lines: list[bytes]) -> np.ndarray | None:
    """The 3 x 3 matrix taking a Radiance RGBE file's pixels to the renderer's RGB. XYZE pixels as
    Radiance's `ra_xyze -r` makes them its RGB (read as the renderer's, as a file without
    PRIMARIES= is, so that an RGBE file and its XYZE twin read the same): XYZ_TO_RADIANCE_RGB
    (their white, X = Y = Z, is Radiance's: none balanced) over WHITE_EFFICACY (they are
    photometric once their header's factor is divided out). RGB pixels of other primaries
    (rgbe_primaries) as `ra_xyze -r -p` with WORKING_RGB makes them (its comprgb2rgbWBmat): theirs
    to XYZ, white balanced from their white to D65 (white_balance_matrix), then WORKING_RGB, so
    that a Rec.2020 file reads as its sRGB twin (made Radiance's RGB instead, read as the working
    RGB, its red was 14% low). None: the pixels are read as they are. Raises ValueError
    (rgbe_format, rgbe_primaries)."""
    if rgbe_format(lines) == "32-bit_rle_xyze":
        return XYZ_TO_RADIANCE_RGB / WHITE_EFFICACY  # (a PRIMARIES= line says nothing of XYZ: ra_xyze ignores it)
    v = rgbe_primaries(lines)
    if v is None:
        return None
    primaries, white = _primaries_and_white(v)
    balance = white_balance_matrix(white, _primaries_and_white(WORKING_RGB)[1])
    return XYZ_TO_WORKING_RGB @ balance @ rgb_to_xyz_matrix(primaries, white)


RGBE_BLOCK_PIXELS = 1 << 18  # pixels read_rgbe converts at a time (some 10 MB of float64 temporaries)


def read_rgbe(path) -> np.ndarray:
    """Read a Radiance RGBE (.hdr) file: (H, W, 3) float32, top row first. Raises ValueError.

    Written by hand: the registries' image libraries (Pillow, imageio without FreeImage) do not
    read RGBE, and the format is small: flat, old-style or new-style run-length scanlines, in any
    of the 8 orientations of the resolution line, FORMAT=32-bit_rle_rgbe or 32-bit_rle_xyze
    (CIE XYZ), RGB of other PRIMARIES=, each made the renderer's RGB by rgbe_matrix.
    """
    out, header, matrix = _rgbe_pixels(Path(path).read_bytes())
    applied = rgbe_header_scale(header)
    # a mantissa m stands for [m, m + 1) x 2^(e - 136): writers truncate (Radiance's, Blender's,
    # write_rgbe), so the centre m + 0.5 is read, as Radiance and Blender read it (m alone is
    # half a level low: the mean 0.3-0.6% dark, cornell at 96x64 0.997/0.996/0.994 of the float
    # frame, the centre 1.000/1.000/0.999: python3 docs/rgbe_numbers.py)
    # converted a block of rows at a time into the float32 result: the float64 arithmetic (a
    # header factor divided out in float64, then rounded once) on the whole map took some 40
    # bytes a pixel of temporaries besides the result's 12 (a 16384 x 8192 map: 5 GB more)
    rad = np.empty(out.shape[:2] + (3,), np.float32)
    rows = max(1, RGBE_BLOCK_PIXELS // max(1, out.shape[1]))
    top = 0.0
    for y in range(0, out.shape[0], rows):
        block = out[y:y + rows]
        e = block[..., 3].astype(np.int32)
        scale = np.where(e > 0, np.ldexp(1.0, e - 136), 0.0)
        part = (block[..., :3].astype(np.float64) + 0.5) * scale[..., None] / applied
        if matrix is not None:
            # XYZ -> Radiance's RGB (read as the renderer's, as an RGBE file's numbers are), other primaries -> the
            # working RGB; colours outside its gamut come out with a negative channel, clipped to 0 (radiance >= 0)
            part = np.maximum(part @ matrix.T, 0.0)
        top = max(top, float(part.max())) if part.size else top
        if top <= FLOAT32_MAX:  # (beyond it: refused below, not cast to inf)
            rad[y:y + rows] = part
    if top > FLOAT32_MAX:  # (a tiny EXPOSURE= made them inf, called the file's own)
        factor = "/".join(f"{v:g}" for v in np.unique(applied))
        raise ValueError(f"its header's EXPOSURE=/COLORCORR= factor {factor} divided out puts values beyond float32's "
                         f"range (up to {top:.3g})")
    return rad


RGBE_RESOLUTION = re.compile(rb"[-+][XY]\s+\d+\s+[-+][XY]\s+\d+")


def _rgbe_header(data: bytes) -> tuple[list[bytes], int]:
    """The header lines of a Radiance RGBE file's bytes (stripped, up to the blank line) and the
    offset of the resolution line after them; a header without the blank line (some writers
    leave it out) ends at a line that is a resolution line. Raises ValueError."""
    if not (data.startswith(b"#?RADIANCE") or data.startswith(b"#?RGBE")):
        raise ValueError("not a Radiance .hdr file (no #?RADIANCE header)")
    lines, pos = [], 0
    while True:
        end = data.find(b"\n", pos)
        if end < 0:
            raise ValueError("truncated header")
        line = data[pos:end].strip()
        if lines and RGBE_RESOLUTION.fullmatch(line):
            return lines, pos
        pos = end + 1
        if not line:
            return lines, pos
        lines.append(line)


def rgbe_header_scale(lines: list[bytes]) -> np.ndarray:
    """(3,) the factor a Radiance RGBE file's header lines say its pixels carry: the product of its
    EXPOSURE= lines times that of its COLORCORR= lines (per channel), which the format's readers
    divide out to get the radiance back (a picture that `pfilt -e 2` brightened has EXPOSURE=2).
    Raises ValueError for one that is not a positive finite number (three for COLORCORR)."""
    factor = np.ones(3)
    for line in lines:
        key, _, value = line.partition(b"=")
        if key.strip() not in (b"EXPOSURE", b"COLORCORR"):
            continue
        n = 1 if key.strip() == b"EXPOSURE" else 3
        try:
            v = np.array([float(x) for x in value.split()], np.float64)
        except ValueError:
            v = np.array([])
        if v.size != n or not np.all(np.isfinite(v) & (v > 0)):
            raise ValueError(f"malformed header line {line.decode(errors='replace')!r} (expected {n} positive "
                             f"number{'s' if n > 1 else ''})")
        factor *= v
    return factor


def read_rgbe_pixels(path) -> np.ndarray:
    """A Radiance RGBE (.hdr) file's pixels as stored: (H, W, 4) uint8 (R, G, B mantissas and the
    shared exponent), top row first, run-length scanlines expanded (read_rgbe decodes them)."""
    return _rgbe_pixels(Path(path).read_bytes())[0]


def _rgbe_pixels(data: bytes) -> tuple[np.ndarray, list[bytes], np.ndarray | None]:
    """read_rgbe_pixels of a file's bytes, its header lines and its rgbe_matrix (the header
    refused before the pixels are read)."""
    lines, pos = _rgbe_header(data)
    matrix = rgbe_matrix(lines)
    end = data.find(b"\n", pos)
    if end < 0:
        raise ValueError("no resolution line after the header")
    (major, ns), (minor, sl) = _rgbe_resolution(data[pos:end])
    pos = end + 1
    _check_rgbe_length(data, pos, ns, sl)
    buf = np.frombuffer(data, np.uint8, offset=pos)
    codes = memoryview(data)[pos:]  # (its bytes as ints: a memoryview indexes faster than numpy)
    out = np.empty((ns, sl, 4), np.uint8)
    i = 0
    for y in range(ns):
        if _new_rle_at(codes, i, sl, y):
            i = _new_rle_scanline(codes, i + 4, out[y], y)
        else:
            i = _old_rle_scanline(buf, i, out[y], y)
    # scanlines as stored -> the image, top row first, left column first
    out = out[::-1] if major in (b"+Y", b"-X") else out
    out = out[:, ::-1] if minor in (b"-X", b"+Y") else out
    return np.ascontiguousarray(out if major.endswith(b"Y") else out.transpose(1, 0, 2)), lines, matrix


def _new_rle_at(codes: memoryview, i: int, sl: int, y: int) -> bool:
    """Whether a new-style run-length scanline of sl pixels starts at codes[i]: (2, 2, sl's high
    byte, its low byte), for 8 <= sl < 32768 (any other width is stored flat or old-style). A
    start (2, 2, h < 128, l) whose length is not sl is refused (ValueError), as Radiance's
    freadcolrs refuses it ("length mismatch"): a corrupt scanline, not pixels to read."""
    if not (8 <= sl < 32768 and i + 4 <= len(codes) and codes[i] == 2 and codes[i + 1] == 2
            and codes[i + 2] < 128):
        return False
    if (codes[i + 2] << 8 | codes[i + 3]) != sl:
        raise ValueError(f"new-style run-length: scanline {y} says it has {codes[i + 2] << 8 | codes[i + 3]} "
                         f"pixels, not the resolution line's {sl}")
    return True


def _check_rgbe_length(data: bytes, pos: int, ns: int, sl: int) -> None:
    """ValueError naming the claimed size when the pixel bytes (data[pos:]) cannot hold ns
    scanlines of sl pixels (checked before the (ns, sl, 4) allocation). Each scanline takes at
    least the fewest bytes of the kinds the data may hold (a reader takes each scanline's kind
    by its first bytes, so a file may mix them): flat 4 a pixel; new-style run-length, where its
    start (2, 2, sl's high byte, its low byte) is in the data, 4 bytes + 4 channels x 2 a run of
    up to 127; old-style, where a repeat's (1, 1, 1) is, one pixel and a repeat pixel per base-256
    digit of the rest (12 bytes fill any scanline, of MAX_RGBE_SIDE pixels at most)."""
    size = len(data) - pos
    if size >= 4 * ns * sl:
        return
    least = {"flat": 4 * sl}
    if 8 <= sl < 32768 and data.find(bytes([2, 2, sl >> 8, sl & 255]), pos) >= 0:
        least["new-style run-length"] = 4 + 8 * -(-sl // 127)
    if data.find(b"\x01\x01\x01", pos) >= 0:
        least["old-style run-length"] = 4 * (1 + ((sl - 1).bit_length() + 7) // 8)
    kind = min(least, key=least.get)
    if size < ns * least[kind]:
        raise ValueError(f"truncated pixel data ({size} bytes for {sl}x{ns} pixels, {kind}: at least "
                         f"{ns * least[kind]} needed)")


RUN_BYTES = [bytes([v]) for v in range(256)]  # a new-style run's byte, repeated by its count


def _new_rle_scanline(codes: memoryview, i: int, row: np.ndarray, y: int) -> int:
    """Read one new-style run-length scanline's 4 channels, one after the other, from codes[i:] (its
    4-byte start read) into row (n, 4); the offset after it. In each a count n over 128 is a run
    of n - 128 of the byte after it, any other a run of n bytes as they are. Raises ValueError
    for a run past the scanline's end and truncated data."""
    w, size = len(row), len(codes)
    for ch in range(4):
        got, x = bytearray(), 0  # (bytes appended, then copied into the row at once: faster than numpy slices)
        while x < w and i < size:
            n = codes[i]
            if n > 128:
                n -= 128
                got += RUN_BYTES[codes[i + 1] if i + 1 < size else 0] * n  # (its byte cut off: refused below)
                i += 2
            else:
                got += codes[i + 1:i + 1 + n]
                i += n + 1
            x += n
        if i > size or x < w:
            raise ValueError(f"truncated pixel data (scanline {y} of {w} pixels)")
        if x > w:
            raise ValueError(f"new-style run-length: a run of {n} runs past the end of scanline {y} "
                             f"({w - x + n} pixels left)")
        row[:, ch] = np.frombuffer(got, np.uint8)
    return i


def _rgbe_resolution(line: bytes) -> tuple[tuple[bytes, int], tuple[bytes, int]]:
    """A Radiance resolution line's two axes, the major (one scanline per step) first: ((b"-Y",
    number of scanlines), (b"+X", pixels a scanline)); any of -Y/+Y with -X/+X, in either order
    (+Y: the bottom scanline first, -X: each right to left, X first: scanlines are columns).
    Raises ValueError, for a side beyond MAX_RGBE_SIDE and pixels beyond MAX_RGBE_PIXELS too."""
    res = line.split()
    axes = res[0::2]
    # (numbers of 40 digits or more are malformed, not read: no int() of thousands of digits, whose
    # own ValueError Python raises past 4300, and no such number in the message below)
    if (len(res) != 4 or not all(a in (b"-Y", b"+Y", b"-X", b"+X") for a in axes) or axes[0][1:] == axes[1][1:]
            or not (res[1].isdigit() and res[3].isdigit() and len(res[1]) + len(res[3]) < 40)):
        raise ValueError(f"malformed resolution line {line.decode(errors='replace')[:80]!r} (expected -Y H +X W, or "
                         "another order or direction of the Y and X axes)")
    ns, sl = int(res[1]), int(res[3])
    h, w = (ns, sl) if axes[0].endswith(b"Y") else (sl, ns)
    if not (1 <= h <= MAX_RGBE_SIDE and 1 <= w <= MAX_RGBE_SIDE):
        raise ValueError(f"resolution {w}x{h} is outside 1..{MAX_RGBE_SIDE} per side")
    if w * h > MAX_RGBE_PIXELS:
        raise ValueError(f"resolution {w}x{h} is {w * h} pixels, more than the {MAX_RGBE_PIXELS} (2^28) a .hdr may "
                         "have")
    return (axes[0], ns), (axes[1], sl)


def _old_rle_scanline(buf: np.ndarray, i: int, row: np.ndarray, y: int) -> int:
    """Read one flat or old-style run-length scanline from buf[i:] into row (n, 4); the offset
    after it. As Radiance's oldreadcolrs: a pixel (1, 1, 1, n) repeats the one before it n times,
    n shifted up 8 bits for each repeat pixel right before it (n = 300: (1, 1, 1, 44), (1, 1, 1, 1)).
    Raises ValueError for a repeat at a scanline's start or past its end, and truncated data."""
    x, shift, w = 0, 0, len(row)
    while x < w:
        # the scanline's pixels and repeats, as many as it has pixels left (a repeat gives one or
        # more: one look at them for the repeats, however many); a (1, 1, 1, 0) takes a second look
        m = min(w - x, (len(buf) - i) // 4)
        if m == 0:
            raise ValueError("truncated pixel data")
        q = buf[i:i + 4 * m].reshape(m, 4)
        at = 0  # pixels of q read
        for r in np.flatnonzero((q[:, 0] == 1) & (q[:, 1] == 1) & (q[:, 2] == 1)).tolist():
            k = min(r - at, w - x)
            row[x:x + k] = q[at:at + k]
            x, at, shift = x + k, at + k, 0 if k else shift
            if x == w:
                break
            if x == 0:
                raise ValueError(f"old-style run-length: scanline {y} starts with a repeat (1, 1, 1, n): there is no "
                                 "pixel before it to repeat")
            n = int(q[r, 3]) << shift
            if x + n > w:
                raise ValueError(f"old-style run-length: a repeat of {n} runs past the end of scanline {y} "
                                 f"({w - x} pixels left)")
            row[x:x + n] = row[x - 1]
            x, at, shift = x + n, r + 1, shift + 8
            if x == w:
                break
        else:
            k = min(m - at, w - x)
            row[x:x + k] = q[at:at + k]
            x, at, shift = x + k, at + k, 0 if k else shift
        i += 4 * at
    return i


# the largest radiance RGBE holds: a pixel's largest channel at 2^127 or more would need an
# exponent byte over 255 (Radiance's setcolr lets the byte wrap: black, or a speck 2^-128 bright)
RGBE_LARGEST = float(np.nextafter(2.0 ** 127, 0.0))


def write_rgbe(path, img: np.ndarray) -> None:
    """Write (H, W, 3) float radiance as flat (uncompressed) RGBE, mantissas truncated as
    Radiance writes them (read_rgbe reads each level's centre). Negative values are written as 0;
    a pixel beyond RGBE_LARGEST (+inf too) is scaled down to it, its channels' ratios kept (an
    infinite channel at the largest, the finite ones of that pixel at 0). UnwritableOutput for
    NaN, which RGBE cannot hold."""
    img = np.asarray(img, np.float64)
    h, w, _ = img.shape
    nan = int(np.count_nonzero(np.isnan(img).any(axis=2)))
    if nan:
        raise UnwritableOutput(f"{of_its_pixels(nan, h * w, 'is', 'are')} NaN, which RGBE cannot hold "
                               "(.exr, .pfm and .npy keep them)")
    img = np.maximum(img, 0.0)
    inf = np.isposinf(img)
    img = np.where(inf.any(axis=2, keepdims=True), np.where(inf, np.finfo(np.float64).max, 0.0), img)
    # (the product may round up to 2^127 itself, whose exponent byte wraps: capped at the largest)
    img = np.minimum(img * (RGBE_LARGEST / np.maximum(img.max(axis=2), RGBE_LARGEST))[..., None], RGBE_LARGEST)
    m = img.max(axis=2)
    mant, exp = np.frexp(m)
    scale = np.where(m > 1e-32, mant * 256.0 / np.maximum(m, 1e-300), 0.0)
    rgbe = np.zeros((h, w, 4), np.uint8)
    rgbe[..., :3] = np.clip(img * scale[..., None], 0, 255).astype(np.uint8)
    rgbe[..., 3] = np.where(m > 1e-32, exp + 128, 0).astype(np.uint8)
    header = f"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y {h} +X {w}\n".encode()
    Path(path).write_bytes(header + rgbe.tobytes())


MAX_PFM_SIDE = MAX_RGBE_SIDE  # pixels per side a .pfm file may have


def read_pfm(path) -> np.ndarray:
    """Read a Portable Float Map (.pfm): (H, W, 3) float32, top row first (the file stores the
    bottom row first); "PF" is R, G, B, "Pf" grey (repeated in the 3 channels, as an OpenEXR's Y
    alone is). The scale's sign gives the byte order (negative: little-endian); its magnitude is
    not applied: the values are the radiance, as Pillow reads them (OpenCV's reader divides them
    by it; a map in other units is scaled by [sky] intensity). Header lines may end in CR LF
    (Windows text mode). Raises ValueError: no PF/Pf
    header, a header that is not "width height scale", a side outside 1..MAX_PFM_SIDE, fewer
    bytes than the pixels take.

    Written by hand: Pillow reads only the grey "Pf" kind, and the format is small.
    """
    data = Path(path).read_bytes()
    if data[:2] not in (b"PF", b"Pf") or (len(data) > 2 and not data[2:3].isspace()):
        raise ValueError("not a Portable Float Map (no PF or Pf header)")
    channels = 3 if data[:2] == b"PF" else 1
    tokens, pos = [], 2
    while len(tokens) < 3:  # width, height and scale, separated by white space
        while pos < len(data) and data[pos:pos + 1].isspace():
            pos += 1
        end = pos
        while end < len(data) and not data[end:end + 1].isspace() and end - pos < 32:
            end += 1
        if end >= len(data) or end == pos or end - pos >= 32:
            raise ValueError("truncated or malformed header (expected width, height and scale)")
        tokens.append(data[pos:end])
        pos = end + 1  # exactly one white space character ends the scale: the pixels follow it
    w_tok, h_tok, s_tok = tokens
    if not (w_tok.isdigit() and h_tok.isdigit()):
        raise ValueError(f"malformed size {w_tok.decode(errors='replace')} x {h_tok.decode(errors='replace')} "
                         "(expected two whole numbers)")
    w, h = int(w_tok), int(h_tok)
    if not (1 <= h <= MAX_PFM_SIDE and 1 <= w <= MAX_PFM_SIDE):
        raise ValueError(f"resolution {w}x{h} is outside 1..{MAX_PFM_SIDE} per side")
    try:
        scale = float(s_tok)
    except ValueError:
        scale = math.nan
    if not (math.isfinite(scale) and scale != 0.0):
        raise ValueError(f"malformed scale {s_tok.decode(errors='replace')!r} (a non-zero number: negative for "
                         "little-endian, positive for big-endian)")
    need = w * h * channels * 4
    if data[pos - 1:pos + 1] == b"\r\n" and len(data) - pos == need + 1:
        pos += 1  # (a header in Windows text mode: the scale's line ends in CR LF, the pixels follow the LF)
    if len(data) - pos < need:
        raise ValueError(f"truncated pixel data ({len(data) - pos} bytes for {w}x{h} pixels x {channels} "
                         f"channel{'s' if channels > 1 else ''}, {need} needed)")
    a = np.frombuffer(data, "<f4" if scale < 0 else ">f4", w * h * channels, pos).reshape(h, w, channels)
    a = np.ascontiguousarray(a[::-1], np.float32)
    return np.repeat(a, 3, axis=2) if channels == 1 else a


def write_pfm(path, img: np.ndarray) -> None:
    """Write (H, W, 3) float radiance as a little-endian colour Portable Float Map (PF, scale -1),
    bottom row first as the format stores it; float32 values as they are (read_pfm reads them back
    to the bit). (H, W) or (H, W, 1) is written as a grey one (Pf); more than 3 channels, their
    first 3; 2 channels are refused (ValueError): PFM has no such layout."""
    img = np.asarray(img, np.float32)
    if img.ndim == 2:
        img = img[:, :, None]
    if img.ndim != 3 or img.shape[2] == 2 or img.shape[2] == 0:
        raise ValueError(f"a .pfm holds 1 or 3 channels, not an image of shape {img.shape}")
    h, w, c = img.shape
    kind, img = ("Pf", img[:, :, :1]) if c == 1 else ("PF", img[:, :, :3])
    header = f"{kind}\n{w} {h}\n-1.0\n".encode()
    Path(path).write_bytes(header + np.ascontiguousarray(img[::-1], "<f4").tobytes())


WIDE_MODES = ("I", "I;16", "I;16B", "I;16L", "I;16N", "F")  # PIL's modes of 16-bit, 32-bit and float greys


def wide_grey(im) -> np.ndarray | None:
    """A PIL image of 16-bit, 32-bit integer or float grey (WIDE_MODES) as float64 in [0, 1]: a
    16-bit one over 65535 (Pillow reads a 16-bit PNG as I;16, or I), whatever its values (a dark
    16-bit image is not an 8-bit one: taking one whose values are all under 256 as 8 bits made
    it 257 times too bright), a 32-bit integer one over 65535 unless a value exceeds it (then
    over 2^32 - 1, an unsigned TIFF's values read as unsigned), a float one (a 32-bit TIFF) as it
    is, clipped to [0, 1] (Pillow's convert rounds it to 0 or 1: near black), NaN as 0, with a
    warning when a value is outside [0, 1] (a float TIFF of 0-255 came out white without a word).
    A TIFF of signed samples (SampleFormat 2) as OpenGL, Vulkan and glTF read signed normalised
    integers, value / (2^(bits - 1) - 1) (32767 for 16 bits), then clipped to [0, 1] with a
    warning when a value is negative; 32-bit ones so unless no value exceeds 65535 (then over
    65535 as above, negative values 0 with the warning: Pillow writes every mode I image as signed
    32 bits, whatever it holds; one of 0..65535 with a -1 was black over 2^31 - 1). (Over
    65535 or 2^32 - 1, a signed TIFF's top value was 0.5 and its negative ones 0 without a word.)
    None for any other mode (8 bits a channel)."""
    if im.mode not in WIDE_MODES:
        return None
    a = np.asarray(im, np.float64)
    if im.mode == "F":
        return _clipped(im, a, a, ~(np.abs(a - 0.5) <= 0.5), "float", "outside [0, 1]",  # (NaN included)
                        "clipped to [0, 1] (NaN as 0)")
    bits, signed = _tiff_samples(im)
    if im.mode == "I" and a.size and a.min() < 0 and bits == 32 and not signed:
        a %= 2.0 ** 32  # (PIL's I is signed: an unsigned TIFF's values from 2^31 came out negative, black)
    in_16_bits = not a.size or a.max() <= 65535.0
    if signed and bits in (16, 32):  # (a 32-bit one of values up to 65535, a negative one too: over 65535)
        top = 2 ** (bits - 1) - 1 if bits == 16 or not in_16_bits else 65535
        return _clipped(im, a / top, a, a < 0, f"signed {bits}-bit", "negative", f"read over {top}, clipped to 0")
    top = 65535.0 if im.mode != "I" or in_16_bits else 4294967295.0
    return np.clip(a / top, 0.0, 1.0)


def _clipped(im, a: np.ndarray, raw: np.ndarray, out: np.ndarray, kind: str, outside: str, fix: str) -> np.ndarray:
    """`a` clipped to [0, 1] (NaN as 0), with a warning when any of the `out` values are: the
    image's name, how many of its `kind` values are `outside`, the span of its `raw` values and
    what was done (`fix`)."""
    if out.any():
        import warnings

        fin = raw[np.isfinite(raw)]
        span = f"from {fin.min():g} to {fin.max():g}" if fin.size else "none finite"
        warnings.warn(f"{Path(getattr(im, 'filename', '') or f'a {kind} image').name}: {int(out.sum())} of its "
                      f"{a.size} {kind} values are {outside} ({span}): {fix}", stacklevel=3)
    return np.clip(np.nan_to_num(a, nan=0.0), 0.0, 1.0)


def _tiff_samples(im) -> tuple[int | None, bool]:
    """(bits a sample, whether signed) of a PIL image read from a TIFF (its BitsPerSample and
    SampleFormat: 2 is signed, 1 or absent unsigned); (None, False) for another image."""
    tags = getattr(im, "tag_v2", None)
    if tags is None:
        return None, False
    one = lambda v: v[0] if isinstance(v, tuple) and v else v
    return one(tags.get(258)), one(tags.get(339, 1)) == 2


def straight_alpha(img):
    """A PIL image of grey + premultiplied alpha (mode La: a TIFF's associated alpha) as grey +
    straight alpha (LA), the one mode PIL converts La to (convert("RGBA") or "L" of it is a
    ValueError: a texture failed to load); any other image as it is."""
    return img.convert("LA") if img.mode == "La" else img


def key_alpha(img) -> np.ndarray | None:
    """The alpha (H, W) uint8 of a PIL image of one transparent colour (a PNG's tRNS on a grey,
    16-bit grey or RGB image: Pillow's info["transparency"]): 0 on the texels of that colour,
    255 elsewhere, as browsers and Blender show it; None for any other image (a palette's tRNS
    is Pillow's own: convert("RGBA") applies it, as it does for 8-bit grey and RGB but not for a
    16-bit grey, whose transparency was lost)."""
    key = img.info.get("transparency")
    if img.mode not in ("L", "RGB") + WIDE_MODES or key is None or isinstance(key, bytes):
        return None
    a = np.asarray(img)
    match = a == key if a.ndim == 2 else np.all(a[..., :3] == np.asarray(key).reshape(-1)[:3], axis=-1)
    return np.where(match, 0, 255).astype(np.uint8)


def read_image(path) -> np.ndarray:
    """Linear radiance (.npy, .exr, .hdr, .pfm) as float32, or an 8- or 16-bit image as float32 in
    [0, 1] (still sRGB-encoded); (H, W, 3), grey repeated in each channel and alpha left out."""
    p = Path(path)
    if not p.is_file():
        raise UserError(f"{path}: file not found")
    if is_hdr_path(p):
        try:
            a = read_radiance(p)
        except ValueError as exc:
            raise UserError(f"{path}: {exc}") from None
        if a.ndim == 3 and a.shape[2] == 1:  # grey (a 2-D .npy, an EXR's Y alone): as grey PNGs are
            return np.repeat(a, 3, axis=2)
        return a[..., :3]
    deep = _png16_colour(p)
    if deep is not None:
        return deep
    try:
        with Image.open(p) as im:
            grey = wide_grey(im)  # (convert("RGB") clips a 16-bit grey at 255 of 65535)
            if grey is not None:
                return np.repeat(grey[..., None], 3, axis=2).astype(np.float32)
            return np.asarray(straight_alpha(im).convert("RGB"), np.float32) / 255.0
    except Exception as exc:
        raise UserError(f"{path}: not a readable image ({exc})") from None


def _png16_colour(p: Path) -> np.ndarray | None:
    """A 16-bit PNG with colour or alpha (RGB, RGBA, grey + alpha) as (H, W, 3) float32 in [0, 1],
    alpha left out; None for any other file. Pillow has no 16-bit modes with more than one channel
    and keeps the high byte of each value (1000 of 65535 read as 3 of 255: 0.0118 for 0.0153), so
    these are read with Mitsuba's PNG reader (`radiance compare`'s FLIP needs the same extra),
    without it at Pillow's 8 bits, with a warning."""
    with open(p, "rb") as f:
        head = f.read(26)
    if len(head) < 26 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[24] != 16 or head[25] not in (2, 4, 6):
        return None
    from .reference import require_mitsuba

    try:
        mi = require_mitsuba()  # the reference's variant
    except UserError as exc:  # none installed, or its variant does not load here
        import sys
        import warnings

        why = "with Mitsuba installed it is read at 16" if sys.modules.get("mitsuba") is None else \
            f"Mitsuba, which reads it at 16, has no variant that loads here ({exc})"
        warnings.warn(f"{p}: a 16-bit PNG read at 8 bits (Pillow); {why}", stacklevel=3)
        return None
    try:
        a = np.array(mi.Bitmap(str(p)), np.float32) / 65535.0
    except Exception as exc:
        raise UserError(f"{p}: not a readable image ({exc})") from None
    return np.repeat(a[..., :1], 3, axis=2) if head[25] == 4 else np.ascontiguousarray(a[..., :3])


LUMENS_PER_WATT = 683.0  # photometric <-> radiometric: lm/W at 555 nm (Blender's glTF exporter uses it too)
LUMA_709 = np.array([0.2126, 0.7152, 0.0722])  # linear Rec. 709 RGB -> luminance Y


def to_photometric(rgb) -> np.ndarray:
    """683 lm/W x the Rec. 709 luminance of radiometric RGB (..., 3): W/sr/m^2 -> cd/m^2,
    W/m^2 -> lux, W/sr -> cd."""
    return LUMENS_PER_WATT * (np.asarray(rgb, np.float64)[..., :3] @ LUMA_709)


def srgb_encode(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return np.where(x <= 0.0031308, x * 12.92, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def aces(x: np.ndarray) -> np.ndarray:
    return np.clip((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0)


def pbr_neutral(x: np.ndarray) -> np.ndarray:
    """Khronos PBR Neutral (shaders/include/tonemap.glsl), on (..., 3) linear RGB."""
    start, desaturation = 0.8 - 0.04, 0.15
    x = np.asarray(x, np.float64)
    lo = x.min(axis=-1, keepdims=True)
    c = x - np.where(lo < 0.08, lo - 6.25 * lo * lo, 0.04)
    peak = c.max(axis=-1, keepdims=True)
    d = 1.0 - start
    new_peak = 1.0 - d * d / (peak + d - start)
    squeezed = c * new_peak / np.maximum(peak, 1e-30)
    g = 1.0 - 1.0 / (desaturation * (peak - new_peak) + 1.0)
    out = np.where(peak < start, c, squeezed * (1.0 - g) + new_peak * g)
    return np.clip(out, 0.0, 1.0)


# numpy twins of the display pass's tone maps, by name (app.settings.TONE_MAPS)
TONE_MAP_FUNCTIONS = {
    "aces": aces,
    "reinhard": lambda x: x / (1.0 + x),
    "linear": lambda x: np.clip(x, 0.0, 1.0),
    "neutral": pbr_neutral,
}

KEY_VALUE = 0.18  # middle grey the automatic exposure maps the log-average luminance to


def exposure_from_luminance(lum: np.ndarray) -> float:
    """KEY_VALUE over the log-average of luminances floored at 2% of their mean: one bounce leaves
    some surfaces near 0, and their logarithms would otherwise set the exposure by themselves."""
    lum = np.asarray(lum, np.float64)
    lum = lum[np.isfinite(lum)]
    mean = float(lum.mean()) if lum.size else 0.0
    if not mean > 0:
        return 1.0
    return KEY_VALUE / math.exp(float(np.mean(np.log(np.maximum(lum, 0.02 * mean)))))


def _displayed(hdr: np.ndarray) -> np.ndarray:
    """The radiance `display` shows, float64 (H, W, 3): NaN and +inf as 0, negative values as 0.
    One copy of `hdr` (its own: `hdr` is left as it is), cleaned in place."""
    # (ACES of -1 is 1.25: a negative pixel came out white; Reinhard's divides by 0 at -1)
    x = np.array(np.asarray(hdr)[..., :3], np.float64)
    np.nan_to_num(x, copy=False, nan=0.0, posinf=0.0)
    return np.maximum(x, 0.0, out=x)


def _exposure_of(shown: np.ndarray) -> float:
    """auto_exposure of radiance `_displayed` made already."""
    lum = shown @ LUMA_709
    return exposure_from_luminance(lum[lum > 0])  # empty pixels would drag it down


def auto_exposure(hdr: np.ndarray) -> float:
    """The linear scale `display` exposes radiance by when given none: the log-average luminance
    of the pixels it shows lit (negative values as 0) to KEY_VALUE (exposure_from_luminance)."""
    return _exposure_of(_displayed(hdr))


def display(hdr: np.ndarray, exposure_scale: float | None = None, tone_map: str = "aces") -> np.ndarray:
    """Linear radiance -> 8-bit sRGB through a tone map (TONE_MAP_FUNCTIONS; ACES by default),
    auto exposure (log-average to 0.18) by default; negative values (a denoiser's ringing) as 0.
    The radiance is copied once (_displayed) and exposed in that copy."""
    shown = _displayed(hdr)
    if exposure_scale is None:
        exposure_scale = _exposure_of(shown)
    shown *= exposure_scale
    return (srgb_encode(TONE_MAP_FUNCTIONS[tone_map](shown)) * 255 + 0.5).astype(np.uint8)


FALSE_COLOUR_MAP = "turbo"  # matplotlib's; the viewer's false-colour view uses the same table


def false_colour_lut(n: int = 256) -> np.ndarray:
    """(n, 3) uint8: the false-colour table, low values first."""
    from matplotlib import colormaps

    return (colormaps[FALSE_COLOUR_MAP](np.linspace(0.0, 1.0, n))[:, :3] * 255 + 0.5).astype(np.uint8)


def false_colour(values: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """(H, W) values -> (H, W, 3) uint8 on a log scale from lo (the table's first entry) to hi
    (its last), clipped at both ends; not finite or not positive: black."""
    v = np.asarray(values, np.float64)
    ok = np.isfinite(v) & (v > 0)
    t = (np.log10(np.where(ok, v, lo)) - math.log10(lo)) / max(math.log10(hi) - math.log10(lo), 1e-12)
    lut = false_colour_lut()
    idx = np.clip(np.floor(t * len(lut)), 0, len(lut) - 1).astype(np.int64)
    return np.where(ok[..., None], lut[idx], 0).astype(np.uint8)


def false_colour_range(values: np.ndarray) -> tuple[float, float]:
    """The 1st and 99th percentiles of the finite positive values (a decade if they are equal)."""
    v = np.asarray(values, np.float64)
    v = v[np.isfinite(v) & (v > 0)]
    if v.size == 0:
        return 1.0, 10.0
    lo, hi = (float(x) for x in np.percentile(v, [1.0, 99.0]))
    return (lo, hi) if hi > lo * 1.0001 else (lo / 3.0, lo * 3.0)


def false_colour_legend(lo: float, hi: float, height: int, label: str, width: int = 150) -> np.ndarray:
    """(height, width, 3) uint8: the colour bar from lo (bottom) to hi (top), log ticks, the label."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import colors

    dpi = 100
    fig = plt.figure(figsize=(width / dpi, height / dpi), dpi=dpi, facecolor="white")
    try:
        ax = fig.add_axes([0.12, 0.04, 0.16, 0.92])
        fig.colorbar(matplotlib.cm.ScalarMappable(colors.LogNorm(lo, hi), FALSE_COLOUR_MAP), cax=ax)
        ax.tick_params(labelsize=7)
        ax.set_ylabel(label, fontsize=8)
        fig.canvas.draw()
        img = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    finally:
        plt.close(fig)
    return img


def normalized(x: np.ndarray, lo=None, hi=None) -> np.ndarray:
    """A scalar image mapped to 8-bit grey over [lo, hi] (default: its finite range)."""
    x = np.asarray(x, np.float64)
    fin = x[np.isfinite(x)]
    lo = float(fin.min()) if lo is None and fin.size else (lo or 0.0)
    hi = float(fin.max()) if hi is None and fin.size else (hi or 1.0)
    g = np.clip((np.nan_to_num(x, nan=lo) - lo) / max(hi - lo, 1e-12), 0, 1)
    return (np.repeat(g[..., None], 3, axis=2) * 255 + 0.5).astype(np.uint8)
