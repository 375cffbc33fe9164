"""Pictures for docs/scenes.md: a scene as the renderer draws it; with glass, also its glass
drawn as the opaque black surfaces a Kd-only loader sees and the glass filter buffers; with
--reference SPP, Mitsuba's path-traced reference (max depth 3) beside it, and the metrics; with
--bump-depth M, the scene with its height (bump) maps displaced M metres at height 1 beside it
without them.

    python3 docs/make_scenes.py SCENE [--out docs/scenes] [--width 640 --height 360] [--reference SPP]
        [--camera X,Y,Z:TX,TY,TZ --suffix _close] [--bump-depth M]

Writes <name>.png and, when they apply, <name>_opaque_glass.png, <name>_view_glass.png,
<name>_sun_glass.png (the sun's tile of the shadow-glass atlas), <name>_reference.png,
<name>_bump.png under --out (each stem + --suffix). --camera looks from X,Y,Z at TX,TY,TZ
(Y up) instead of the scene's camera, and then writes no glass pictures. Default settings
otherwise (block shading).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from app import images  # noqa: E402
from app.context import create_context  # noqa: E402
from app.frame import Frame  # noqa: E402
from app.bench import safe_stem  # noqa: E402
from app.scene import Camera, load_scene, use_height_maps  # noqa: E402
from app.outputs import run_script  # noqa: E402
from app.settings import Settings  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scene", help="built-in scene or scene file")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "scenes", metavar="DIR", help="directory for the pictures (default docs/scenes)")
    ap.add_argument("--width", type=int, default=640, metavar="PX", help="frame width (default %(default)s)")
    ap.add_argument("--height", type=int, default=360, metavar="PX", help="frame height (default %(default)s)")
    ap.add_argument("--reference", type=int, metavar="SPP", help="also render Mitsuba's reference with SPP samples")
    ap.add_argument("--camera", metavar="X,Y,Z:TX,TY,TZ", help="look from X,Y,Z at TX,TY,TZ instead")
    ap.add_argument("--suffix", default="", metavar="TEXT", help="added to every file's stem (default: none)")
    ap.add_argument("--bump-depth", type=float, metavar="M", help="also draw the height maps displaced M m at height 1")
    return run_script(run, ap.parse_args(), dirs=("out",))


def run(a, outs) -> None:
    outs.directory(a.out, "--out")
    ctx = create_context()
    scene = load_scene(a.scene)
    if a.camera:
        pos, target = (np.array([float(x) for x in part.split(",")]) for part in a.camera.split(":"))
        scene.camera = Camera(pos, target, np.array([0.0, 1.0, 0.0]), scene.camera.fov_y)
    scene.name += a.suffix
    name = safe_stem(scene.name)  # (the files' stem: a scene's name is its file's text, `a/b` too)
    settings = Settings(width=a.width, height=a.height)
    # a Kd-only loader: glass becomes an opaque surface with the material's Kd (black for Sibenik's)
    opaque = dataclasses.replace(scene, meshes=[
        dataclasses.replace(m, transmittance=None, albedo=np.zeros(3) if m.transmittance is not None else m.albedo)
        for m in scene.meshes])
    has_glass = any(m.transmittance is not None for m in scene.meshes) and not a.camera  # (close-ups: the frame only)
    ours = None
    for sc, stem in ((scene, name), (opaque, f"{name}_opaque_glass"))[:2 if has_glass else 1]:
        f = Frame(ctx, sc, settings)
        f.render()
        images.write_png(a.out / f"{stem}.png", f.image())
        if sc is scene:
            ours = f.hdr()
        if sc is scene and has_glass:
            images.write_png(a.out / f"{stem}_view_glass.png", np.clip(f.read("view_glass")[..., :3], 0, 1))
            shadow = f.passes["shadow"]
            x, y, w, h = shadow.dir.tile_rect(0)
            g = f.read("shadow_glass")[::-1][y:y + h, x:x + w][::-1]  # GL rows: tile 0 is at the bottom
            images.write_png(a.out / f"{stem}_sun_glass.png", np.ascontiguousarray(g[..., :3]))
        f.release()
        print(f"wrote {a.out / stem}.png")
    if a.bump_depth:
        bumped = dataclasses.replace(scene, meshes=use_height_maps(scene.meshes, a.bump_depth, None))
        f = Frame(ctx, bumped, settings)
        f.render()
        images.write_png(a.out / f"{name}_bump.png", f.image())
        f.release()
        print(f"wrote {a.out / name}_bump.png")
    if a.reference:
        from app.metrics import compare, describe
        from app.reference import render_reference

        ref = render_reference(scene, a.width, a.height, a.reference)
        images.write_png(a.out / f"{name}_reference.png", images.display(ref))
        print(f"wrote {a.out / name}_reference.png; renderer vs reference: {describe(compare(ours, ref))}")


if __name__ == "__main__":
    sys.exit(main())
