"""Image output: atomic writes (temp file + rename), PNG via Pillow, HDR as .npy, buffer views."""

from __future__ import annotations

import math
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

import numpy as np
from PIL import Image

from .errors import UserError


@contextmanager
def atomic_path(path: str | Path):
    """Yield a temporary path beside `path`; rename it onto `path` only if the block succeeds."""
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise UserError(f"{path}: directory {parent} does not exist")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=parent)
    os.close(fd)
    try:
        yield Path(tmp)
        # mkstemp makes the file 0600: give the output the mode a plain open() would (umask applied)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_png(path, img: np.ndarray) -> None:
    """(H, W, 3|4) uint8 (or float in [0, 1]) -> PNG, top row first."""
    if img.dtype != np.uint8:
        img = (np.clip(img, 0, 1) * 255 + 0.5).astype(np.uint8)
    with atomic_path(path) as tmp:
        Image.fromarray(np.ascontiguousarray(img)).save(tmp, format="PNG")


def write_npy(path, arr: np.ndarray) -> None:
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.save(fh, np.ascontiguousarray(arr, np.float32))


def read_image(path) -> np.ndarray:
    """An HDR .npy (float32 linear) or an 8-bit image as float32 in [0, 1] (still sRGB-encoded)."""
    p = Path(path)
    if not p.is_file():
        raise UserError(f"{path}: file not found")
    if p.suffix.lower() == ".npy":
        try:
            a = np.load(p)
        except Exception as exc:
            raise UserError(f"{path}: not a readable .npy ({exc})") from None
        return a.astype(np.float32)[..., :3]
    try:
        return np.asarray(Image.open(p).convert("RGB"), np.float32) / 255.0
    except Exception as exc:
        raise UserError(f"{path}: not a readable image ({exc})") from None


def srgb_encode(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return np.where(x <= 0.0031308, x * 12.92, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def aces(x: np.ndarray) -> np.ndarray:
    return np.clip((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0)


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


def display(hdr: np.ndarray, exposure_scale: float | None = None) -> np.ndarray:
    """Linear radiance -> 8-bit sRGB with ACES, auto exposure (log-average to 0.18) by default."""
    hdr = np.nan_to_num(np.asarray(hdr, np.float64)[..., :3], nan=0.0, posinf=0.0)
    if exposure_scale is None:
        lum = hdr @ np.array([0.2126, 0.7152, 0.0722])
        exposure_scale = exposure_from_luminance(lum[lum > 0])  # empty pixels would drag it down
    return (srgb_encode(aces(hdr * exposure_scale)) * 255 + 0.5).astype(np.uint8)


def normalized(x: np.ndarray, lo=None, hi=None) -> np.ndarray:
    """A scalar image mapped to 8-bit grey over [lo, hi] (default: its finite range)."""
    x = np.asarray(x, np.float64)
    fin = x[np.isfinite(x)]
    lo = float(fin.min()) if lo is None and fin.size else (lo or 0.0)
    hi = float(fin.max()) if hi is None and fin.size else (hi or 1.0)
    g = np.clip((np.nan_to_num(x, nan=lo) - lo) / max(hi - lo, 1e-12), 0, 1)
    return (np.repeat(g[..., None], 3, axis=2) * 255 + 0.5).astype(np.uint8)
