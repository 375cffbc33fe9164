"""The viewer's pixel probe: the values of the frame's buffers under the cursor, with their units.

`window_to_texel` maps a cursor position (window coordinates, top-left origin, screen units) to a
texel of a texture drawn letterboxed into the framebuffer (`fit_rect`, as the viewer draws it);
`Probe` reads single texels back (a one-texel glReadPixels).
"""

from __future__ import annotations

import math

import numpy as np

# (texture, label, unit, channels shown) of the frame read at the probed pixel, in this order
FRAME_VALUES = (
    ("radiance", "radiance", "W/sr/m^2", 3),
    ("e_direct", "E direct", "W/m^2", 3),
    ("e_indirect", "E indirect", "W/m^2", 3),
    ("gbuf_albedo", "albedo", "", 3),
    ("obscurance_final", "obscurance A", "", 1),
    ("gbuf_position", "position", "m", 3),
    ("gbuf_normal", "normal", "", 3),
)


def fit_rect(tex_size, fb_size) -> tuple[int, int, int, int]:
    """The largest viewport with the texture's aspect, centred in the framebuffer (x, y from the
    bottom left, as GL viewports are)."""
    tw, th = tex_size
    fw, fh = fb_size
    if tw * fh == th * fw:
        return 0, 0, fw, fh
    scale = min(fw / tw, fh / th)
    w, h = max(1, round(tw * scale)), max(1, round(th * scale))
    return (fw - w) // 2, (fh - h) // 2, w, h


def window_to_texel(cursor, window_size, fb_size, tex_size) -> tuple[int, int] | None:
    """The texel (x right, y up from the bottom row, as GL reads it) under `cursor` of a texture
    of `tex_size` drawn by fit_rect into a framebuffer of fb_size pixels shown in a window of
    window_size screen units (they differ on high-DPI displays); None outside the picture."""
    cx, cy = cursor
    ww, wh = window_size
    fw, fh = fb_size
    if ww <= 0 or wh <= 0 or fw <= 0 or fh <= 0:
        return None
    px, py = cx * fw / ww, cy * fh / wh  # framebuffer pixels from the top left
    x, y, w, h = fit_rect(tex_size, fb_size)
    u, v = (px - x) / w, (py - (fh - y - h)) / h  # v from the picture's top
    if not (0.0 <= u < 1.0 and 0.0 <= v < 1.0):
        return None
    tw, th = tex_size
    return min(int(u * tw), tw - 1), th - 1 - min(int(v * th), th - 1)


class Probe:
    """Reads one texel of a texture (float, half, 8-bit, integer or depth) through a framebuffer
    made for the read and released after it (a few per frame: no GL objects are kept)."""

    def __init__(self, ctx):
        self.ctx = ctx

    def read(self, tex, x: int, y: int) -> np.ndarray | None:
        """The texel's raw values (components,), float64; 8-bit textures as 0..1. None for a
        texture no framebuffer takes (three-channel float formats are not colour-renderable)."""
        import moderngl

        depth = bool(getattr(tex, "depth", False))
        try:
            fbo = self.ctx.framebuffer(depth_attachment=tex) if depth else self.ctx.framebuffer(color_attachments=[tex])
        except moderngl.Error:
            return None
        try:
            dtype = {"f1": "f1", "u4": "u4", "i4": "i4"}.get(tex.dtype, "f4")
            comps = 1 if depth else tex.components
            raw = fbo.read(viewport=(int(x), int(y), 1, 1), components=comps, dtype=dtype,
                           attachment=-1 if depth else 0)
        finally:
            fbo.release()
        v = np.frombuffer(raw, {"f1": np.uint8, "u4": np.uint32, "i4": np.int32, "f4": np.float32}[dtype])
        v = v[:comps].astype(np.float64)
        return v / 255.0 if dtype == "f1" else v


def format_values(v, unit: str = "") -> str:
    """Values as the panel prints them: 4 significant digits, the unit after; lengths (unit "m")
    down to the millimetre where that takes more (a position 2e5 m out was "2e+05")."""
    def digits(x: float) -> int:
        return max(4, math.floor(math.log10(abs(x))) + 4) if unit == "m" and math.isfinite(x) and x else 4

    text = "  ".join(f"{float(x):.{digits(float(x))}g}" for x in v)
    return f"{text} {unit}".rstrip()
