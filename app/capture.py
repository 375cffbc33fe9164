"""`radiance capture`: render one frame headless and write PNG / HDR / every pass's buffers."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from . import images
from .context import create_context
from .frame import Frame
from .scene import load_scene
from .settings import Settings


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
    atlas = frame.read("shadow_atlas")[..., 0]
    out["shadow_atlas"] = images.normalized(atlas, 0.0, 1.0)
    ed = frame.read("e_direct")[..., :3]
    out["direct_irradiance"] = images.display(np.where(cover[..., None], ed, 0))
    for name, img in frame_extra_buffers(frame).items():
        out[name] = img
    out["radiance"] = frame.image()
    return out


def frame_extra_buffers(frame: Frame) -> dict[str, np.ndarray]:
    """Buffers of the passes that add them (indirect, tiles, obscurance), via Pass.buffers()."""
    out = {}
    for p in frame.passes.values():
        fn = getattr(p, "buffers", None)
        if fn is not None:
            out.update(fn())
    return out


def capture(scene_name: str, settings: Settings, out: str | None, hdr: str | None = None,
            buffers: str | None = None, log=print) -> dict:
    """Render once and write the requested files; returns timing facts."""
    settings.validate()
    if hdr is not None:
        images.check_hdr_path(hdr, "--hdr")
    for p in (out, hdr):
        if p is not None and not Path(p).parent.resolve().is_dir():
            from .errors import UserError

            raise UserError(f"{p}: directory {Path(p).parent} does not exist")
    t0 = time.perf_counter()
    scene = load_scene(scene_name)
    t_load = time.perf_counter() - t0
    ctx = create_context()
    try:
        frame = Frame(ctx, scene, settings)
        t1 = time.perf_counter()
        frame.render()
        ctx.finish()
        t_render = time.perf_counter() - t1
        rgb = frame.image()
        rad = frame.hdr()
        if buffers:
            bdir = Path(buffers)
            bdir.mkdir(parents=True, exist_ok=True)
            for name, img in buffer_images(frame).items():
                images.write_png(bdir / f"{name}.png", img)
        if hdr:
            images.write_radiance(hdr, rad)
        if out:
            images.write_png(out, rgb)
        frame.release()
    finally:
        ctx.release()
    return {"load_s": t_load, "render_s": t_render, "triangles": scene.triangle_count}
