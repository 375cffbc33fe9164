"""docs/scenes/hdri_sun.hdr: an HDR sky that holds its sun, as a photographed one does: the
Preetham clear sky (turbidity 3) for a sun 28 degrees up plus a 3-degree sun disc whose pixels
add 110/104/95 W/m^2 at normal incidence; black below the horizon; 128 x 256 RGBE.

    python3 docs/make_hdri_sun.py [OUT.hdr]
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from app.images import write_radiance  # noqa: E402
from app.outputs import run_script  # noqa: E402
from app.scene import envmap_directions  # noqa: E402
from app.sky_model import preetham_envmap  # noqa: E402

SUN_ELEVATION, SUN_AZIMUTH = 28.0, -58.0  # degrees; azimuth from +x toward +z
SUN_IRRADIANCE = np.array([110.0, 104.0, 95.0])  # W/m^2 facing the sun
SUN_RADIUS = 1.5  # degrees
ROWS = 128


def main() -> int:
    import argparse

    ap = argparse.ArgumentParser(description="Write the Preetham sky + 3-degree sun disc of docs/scenes/hdri_sun.toml.")
    ap.add_argument("out", nargs="?", type=Path, default=ROOT / "docs" / "scenes" / "hdri_sun.hdr", help="the .hdr to write (default docs/scenes/hdri_sun.hdr)")
    return run_script(run, ap.parse_args(), files=("out",), positional={"out": None})


def run(args, outs) -> None:
    out = args.out
    e, a = math.radians(SUN_ELEVATION), math.radians(SUN_AZIMUTH)
    d = np.array([math.cos(e) * math.cos(a), math.sin(e), math.cos(e) * math.sin(a)])
    env = preetham_envmap(d, 3.0, ROWS).astype(np.float64)
    pix, dw = envmap_directions(ROWS, 2 * ROWS)
    disc = pix @ d > math.cos(math.radians(SUN_RADIUS))
    env[disc] += SUN_IRRADIANCE / float((dw * disc).sum())  # the disc's pixels sum to the irradiance
    env[pix[..., 1] <= 0] = 0.0
    write_radiance(out, env.astype(np.float32))
    print(f"wrote {out}: sun at {d.round(4).tolist()}, {int(disc.sum())} pixels")


if __name__ == "__main__":
    raise SystemExit(main())
