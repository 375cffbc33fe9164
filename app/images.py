"""Image I/O: atomic writes (temp file + rename), PNG via Pillow, linear radiance as .npy, OpenEXR,
Radiance RGBE (.hdr) or Portable Float Map (.pfm), buffer views."""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np
from PIL import Image

from .errors import UserError
from .outputs import atomic_path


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
    """(H, W, 3) linear radiance, top row first, in the format the suffix names."""
    img = np.ascontiguousarray(np.asarray(img, np.float32)[..., :3])
    suffix = Path(path).suffix.lower()
    if suffix == ".npy":
        write_npy(path, img)
        return
    if suffix not in HDR_SUFFIXES:
        check_hdr_path(path, "output")
    with atomic_path(path) as tmp:
        if suffix == ".exr":
            write_exr(tmp, img)
        elif suffix == ".pfm":
            write_pfm(tmp, img)
        else:
            write_rgbe(tmp, np.maximum(np.nan_to_num(img, nan=0.0, posinf=0.0), 0.0))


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
    channels = {}
    for name, arr in layers.items():
        a = np.asarray(arr, np.float32)
        if a.ndim == 2:
            names = ["Z" if name == "depth" else "Y"]
            a = a[..., None]
        else:
            names = list("XYZ" if name in VECTOR_LAYERS else "RGB")[:a.shape[2]]
        for i, ch in enumerate(names):
            channels[f"{name}.{ch}" if name else ch] = np.ascontiguousarray(a[..., i])
    with atomic_path(path) as tmp:
        _write_exr_file(tmp, channels)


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
# Radiance's RGB: its primaries (Rec.709's, but green at x 0.290) and an equal-energy white
# (X = Y = Z is R = G = B), as its color.h has them; an XYZE file is read through the inverse
# of their RGB -> XYZ matrix, as ra_xyze makes it an RGBE file (whose numbers are read as they are)
RADIANCE_PRIMARIES = ((0.640, 0.330), (0.290, 0.600), (0.150, 0.060))
RADIANCE_WHITE = (1.0 / 3.0, 1.0 / 3.0)


def rgb_to_xyz_matrix(primaries, white) -> np.ndarray:
    """The 3 x 3 matrix taking linear RGB with these primaries' and white's chromaticities (x, y)
    to CIE XYZ, white at R = G = B = 1 to Y = 1."""
    xyz = np.array([[x / y, 1.0, (1.0 - x - y) / y] for x, y in primaries]).T  # each primary at Y = 1
    wx, wy = white
    return xyz * np.linalg.solve(xyz, [wx / wy, 1.0, (1.0 - wx - wy) / wy])


XYZ_TO_RADIANCE_RGB = np.linalg.inv(rgb_to_xyz_matrix(RADIANCE_PRIMARIES, RADIANCE_WHITE))


RGBE_BLOCK_PIXELS = 1 << 18  # pixels read_rgbe converts at a time (some 10 MB of float64 temporaries)


def read_rgbe(path) -> np.ndarray:
    """Read a Radiance RGBE (.hdr) file: (H, W, 3) float32, top row first. Raises ValueError.

    Written by hand: the registries' image libraries (Pillow, imageio without FreeImage) do not
    read RGBE, and the format is small: flat, old-style or new-style run-length scanlines, in any
    of the 8 orientations of the resolution line, FORMAT=32-bit_rle_rgbe or 32-bit_rle_xyze
    (CIE XYZ, made Radiance's RGB with XYZ_TO_RADIANCE_RGB, as its ra_xyze does).
    """
    out, header = _rgbe_pixels(Path(path).read_bytes())
    applied = rgbe_header_scale(header)
    # a mantissa m stands for [m, m + 1) x 2^(e - 136): writers truncate (Radiance's, Blender's,
    # write_rgbe), so the centre m + 0.5 is read, as Radiance and Blender read it (m alone is
    # half a level low: the mean 0.3-0.6% dark, cornell at 96x64 0.997/0.996/0.994 of the float
    # frame, the centre 1.000/1.000/0.999: python3 docs/rgbe_numbers.py)
    # converted a block of rows at a time into the float32 result: the float64 arithmetic (a
    # header factor divided out in float64, then rounded once) on the whole map took some 40
    # bytes a pixel of temporaries besides the result's 12 (a 16384 x 8192 map: 5 GB more)
    xyze = b"FORMAT=32-bit_rle_xyze" in header
    rad = np.empty(out.shape[:2] + (3,), np.float32)
    rows = max(1, RGBE_BLOCK_PIXELS // max(1, out.shape[1]))
    top = 0.0
    for y in range(0, out.shape[0], rows):
        block = out[y:y + rows]
        e = block[..., 3].astype(np.int32)
        scale = np.where(e > 0, np.ldexp(1.0, e - 136), 0.0)
        part = (block[..., :3].astype(np.float64) + 0.5) * scale[..., None] / applied
        if xyze:
            # CIE XYZ -> Radiance's RGB, read as the renderer's as an RGBE file's numbers are; colours
            # outside its gamut come out with a negative channel, clipped to 0 (radiance is 0 or more)
            part = np.maximum(part @ XYZ_TO_RADIANCE_RGB.T, 0.0)
        top = max(top, float(part.max())) if part.size else top
        if top <= FLOAT32_MAX:  # (beyond it: refused below, not cast to inf)
            rad[y:y + rows] = part
    if top > FLOAT32_MAX:  # (a tiny EXPOSURE= made them inf, called the file's own)
        factor = "/".join(f"{v:g}" for v in np.unique(applied))
        raise ValueError(f"its header's EXPOSURE=/COLORCORR= factor {factor} divided out puts values beyond float32's "
                         f"range (up to {top:.3g})")
    return rad


def _rgbe_header(data: bytes) -> tuple[list[bytes], int]:
    """The header lines of a Radiance RGBE file's bytes (stripped, up to the blank line) and the
    offset of the resolution line after them. Raises ValueError."""
    if not (data.startswith(b"#?RADIANCE") or data.startswith(b"#?RGBE")):
        raise ValueError("not a Radiance .hdr file (no #?RADIANCE header)")
    lines, pos = [], 0
    while True:
        end = data.find(b"\n", pos)
        if end < 0:
            raise ValueError("truncated header")
        line = data[pos:end].strip()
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


def _rgbe_pixels(data: bytes) -> tuple[np.ndarray, list[bytes]]:
    """read_rgbe_pixels of a file's bytes, and its header lines."""
    lines, pos = _rgbe_header(data)
    fmt = None
    for line in lines:
        if line.startswith(b"FORMAT="):
            fmt = line[7:].decode(errors="replace")
    if fmt not in (None, "32-bit_rle_rgbe", "32-bit_rle_xyze"):
        raise ValueError(f"unsupported format {fmt}")
    end = data.find(b"\n", pos)
    if end < 0:
        raise ValueError("no resolution line after the header")
    (major, ns), (minor, sl) = _rgbe_resolution(data[pos:end])
    pos = end + 1
    buf = np.frombuffer(data, np.uint8, offset=pos)
    # the fewest bytes a scanline can take, checked before the (ns, sl, 4) allocation: new-style
    # run-length (8 <= sl < 32768) 4 + 4 channels x 2 bytes a run of up to 127; old-style one
    # pixel and a repeat pixel per base-256 digit of the rest (flat is 4 bytes a pixel)
    least = 4 * (1 + ((sl - 1).bit_length() + 7) // 8)
    if 8 <= sl < 32768:
        least = min(least, 4 + 8 * -(-sl // 127))
    if len(buf) < ns * least:
        raise ValueError(f"truncated pixel data ({len(buf)} bytes for {sl}x{ns} pixels)")
    out = np.empty((ns, sl, 4), np.uint8)
    i = 0
    for y in range(ns):
        if 8 <= sl < 32768 and i + 4 <= len(buf) and buf[i] == 2 and buf[i + 1] == 2 and (buf[i + 2] << 8 | buf[i + 3]) == sl:
            i += 4
            for ch in range(4):
                x = 0
                while x < sl:
                    if i >= len(buf):
                        raise ValueError("truncated pixel data")
                    n = int(buf[i])
                    i += 1
                    if n > 128:
                        n -= 128
                        out[y, x:x + n, ch] = buf[i]
                        i += 1
                    else:
                        out[y, x:x + n, ch] = buf[i:i + n]
                        i += n
                    x += n
        else:
            i = _old_rle_scanline(buf, i, out[y], y)
    # scanlines as stored -> the image, top row first, left column first
    out = out[::-1] if major in (b"+Y", b"-X") else out
    out = out[:, ::-1] if minor in (b"-X", b"+Y") else out
    return np.ascontiguousarray(out if major.endswith(b"Y") else out.transpose(1, 0, 2)), lines


def _rgbe_resolution(line: bytes) -> tuple[tuple[bytes, int], tuple[bytes, int]]:
    """A Radiance resolution line's two axes, the major (one scanline per step) first: ((b"-Y",
    number of scanlines), (b"+X", pixels a scanline)); any of -Y/+Y with -X/+X, in either order
    (+Y: the bottom scanline first, -X: each right to left, X first: scanlines are columns).
    Raises ValueError."""
    res = line.split()
    axes = res[0::2]
    if (len(res) != 4 or not all(a in (b"-Y", b"+Y", b"-X", b"+X") for a in axes) or axes[0][1:] == axes[1][1:]
            or not (res[1].isdigit() and res[3].isdigit())):
        raise ValueError(f"malformed resolution line {line.decode(errors='replace')!r} (expected -Y H +X W, or "
                         "another order or direction of the Y and X axes)")
    ns, sl = int(res[1]), int(res[3])
    h, w = (ns, sl) if axes[0].endswith(b"Y") else (sl, ns)
    if not (1 <= h <= MAX_RGBE_SIDE and 1 <= w <= MAX_RGBE_SIDE):
        raise ValueError(f"resolution {w}x{h} is outside 1..{MAX_RGBE_SIDE} per side")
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


def write_rgbe(path, img: np.ndarray) -> None:
    """Write (H, W, 3) float radiance as flat (uncompressed) RGBE, mantissas truncated as
    Radiance writes them (read_rgbe reads each level's centre)."""
    img = np.asarray(img, np.float64)
    h, w, _ = img.shape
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
