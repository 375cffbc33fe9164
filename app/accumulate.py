"""Averaging frames: the per-sample variations (a sub-pixel offset of the image, another VPL set,
a turned dome-light lattice), the display of a mean radiance, and a GPU running mean for the
viewer's refinement of a still view. `capture --samples N` (app/capture.py) and `radiance view`
(app/viewer.py) use them."""

from __future__ import annotations

import dataclasses
import math

import moderngl
import numpy as np

R2 = (0.7548776662466927, 0.5698402909980532)  # the R2 sequence's steps (Roberts): well spread in 2D
GOLDEN = 0.6180339887498949


def jitter(i: int) -> tuple[float, float]:
    """Sample i's sub-pixel offset (pixels, within the pixel: |u|, |v| <= 0.5): the R2 sequence's points taken
    from the middle out, 0, 1, -1, 2, -2, ... (point k is frac(0.5 + k R2) - 0.5, and point -k is
    point k mirrored through the pixel's centre). Any 2K + 1 first samples are then 2K + 1
    consecutive points of the sequence (as well spread as any) whose mean is exactly the pixel's
    centre: counting up from point 0 instead shifts the average image (16 samples: by -0.088 px
    in x and -0.039 px in y)."""
    k = (i + 1) // 2
    u, v = (0.5 + k * R2[0]) % 1.0 - 0.5, (0.5 + k * R2[1]) % 1.0 - 0.5
    return (-u, -v) if i % 2 == 0 and i else (u, v)


def set_sample(frame, i: int, turn_dome: bool = True) -> None:
    """Make the frame's next render() sample i: sample 0 is the plain frame; sample i is offset by
    jitter(i) within the pixel, uses VPL seed vpl_seed + i and (turn_dome) turns the dome lights'
    lattice by 2 pi frac(i phi) about +Y."""
    frame.jitter = jitter(i)
    frame.vpl_seed_offset = i
    frame.dome_phi = 2.0 * math.pi * ((i * GOLDEN) % 1.0) if turn_dome else 0.0


def show(frame, radiance: moderngl.Texture | None = None, exposure_scale: float | None = None,
         ev: float | None = None, edge_aa: bool = False) -> None:
    """Tone-map `radiance` (a mean; None: the frame's own radiance) into the frame's display as its
    settings say, without edge AA (the sub-pixel offsets anti-alias) unless `edge_aa` (one
    sample's radiance, as render() shows it); exposure_scale: use that instead of the settings'
    (or the automatic) exposure (the viewer passes the last sample's: the mean's is about the
    same, and measuring it again costs a mipmap chain of the mean every frame on llvmpipe); ev:
    show at that EV (a sequence's held or adapting exposure) instead of either."""
    base, own = frame.settings, frame.tex["radiance"]
    if ev is None:
        ev = base.exposure if exposure_scale is None else math.log2(max(exposure_scale, 1e-30))
    try:
        frame.tex["radiance"] = own if radiance is None else radiance
        frame.settings = dataclasses.replace(base, edge_aa=edge_aa, exposure=ev)
        with frame.using_shaders():
            frame.passes["tonemap"].execute()
    finally:
        frame.tex["radiance"], frame.settings = own, base


class Accumulator:
    """The running mean of a frame's radiance over the samples of a still view (GPU)."""

    def __init__(self, frame):
        self.ctx = frame.ctx
        with frame.using_shaders():  # (the frame's program: the viewer releases its mean before the frame)
            self.prog = frame.shaders.compute("accumulate.comp")
        self.tex = None
        self.count = 0

    def add(self, frame) -> None:
        """Fold the frame's radiance into the mean (count 0: start a new one)."""
        size = frame.tex["radiance"].size
        if self.tex is None or self.tex.size != size:
            if self.tex is not None:
                self.tex.release()
            self.tex = self.ctx.texture(size, 4, dtype="f4")
            self.count = 0
        self.count += 1
        self.prog.set(weight=1.0 / self.count)
        self.prog.textures(radiance=frame.tex["radiance"])
        self.tex.bind_to_image(0, read=True, write=True)
        self.prog.run(math.ceil(size[0] / 8), math.ceil(size[1] / 8))
        self.ctx.memory_barrier()

    def reset(self) -> None:
        self.count = 0

    def mean(self) -> np.ndarray:
        from .frame import read_texture

        return np.ascontiguousarray(read_texture(self.tex)[..., :3])

    def release(self) -> None:
        if self.tex is not None:  # (its program is the frame's ShaderLibrary's)
            self.tex.release()
