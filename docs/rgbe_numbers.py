"""How dark an RGBE (.hdr) frame reads when each mantissa m is taken as the bottom of its level
[m, m + 1) x 2^(e - 136) instead of its centre m + 0.5 (the number app/images.py's read_rgbe
gives for reading the centre, as Radiance and Blender do):

    python3 docs/rgbe_numbers.py [SCENE] [--width 96] [--height 64]

It renders SCENE (default cornell) as `radiance capture SCENE --hdr F.exr` does, writes the
frame with write_rgbe (mantissas truncated, as Radiance writes them), reads it back both ways and
prints each one's mean ratio (R/G/B) against the float frame, as `radiance compare` gives it
(`radiance capture cornell --width 96 --height 64 --out a.png --hdr a.hdr`, the same with
`--hdr a.exr`, then `radiance compare a.hdr a.exr`, prints the centre's).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from app import images  # noqa: E402


def level_bottoms(path: Path) -> np.ndarray:
    """An RGBE file with each mantissa read as m alone (read_rgbe reads m + 0.5)."""
    px = images.read_rgbe_pixels(path)
    e = px[..., 3].astype(np.int32)
    scale = np.where(e > 0, np.ldexp(1.0, e - 136), 0.0)
    return (px[..., :3].astype(np.float64) * scale[..., None]).astype(np.float32)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scene", nargs="?", default="cornell", help="built-in scene or scene file (default %(default)s)")
    ap.add_argument("--width", type=int, default=96, metavar="PX", help="frame width (default %(default)s)")
    ap.add_argument("--height", type=int, default=64, metavar="PX", help="frame height (default %(default)s)")
    a = ap.parse_args()

    from app.capture import capture
    from app.metrics import compare
    from app.settings import Settings

    with tempfile.TemporaryDirectory() as tmp:
        frame = Path(tmp) / "frame.npy"
        capture(a.scene, Settings(width=a.width, height=a.height), None, str(frame), log=lambda *x, **kw: None)
        img = images.read_image(str(frame))
        hdr = Path(tmp) / "frame.hdr"
        images.write_rgbe(hdr, img)
        for name, got in (("at each level's centre (read_rgbe)", images.read_rgbe(hdr)),
                          ("at each level's bottom (m alone)", level_bottoms(hdr))):
            ratio = compare(got, img, True)["ratio"]
            print(f"{a.scene} at {a.width}x{a.height}, RGBE read {name}: mean ratio "
                  f"{'/'.join(f'{r:.4f}' for r in ratio)} against the float frame")
    return 0


if __name__ == "__main__":
    from app.outputs import run_main

    sys.exit(run_main(main))
