"""Counting VPL over-brightening: "fireflies" in the indirect radiance (paper 3.1.2)."""

from __future__ import annotations

import math

import numpy as np
from scipy.ndimage import median_filter

VISIBLE = 0.05  # a firefly is also brighter than this fraction of the frame's mean indirect radiance


def indirect_radiance(frame) -> np.ndarray:
    """albedo/pi * A * E_indirect per pixel (mean of RGB), A = 1 without obscurance."""
    alb = frame.read("gbuf_albedo")[..., :3]
    ei = frame.read("e_indirect")[..., :3]
    a = frame.read("obscurance_final")[..., :1] if (frame.settings.ao and frame.settings.indirect) else 1.0
    return (alb / math.pi * a * ei).mean(axis=2)


def firefly_mask(li: np.ndarray, cover: np.ndarray, floor: float = 0.0) -> np.ndarray:
    """Pixels over 4x the median of their 9x9 neighbourhood (and over `floor`)."""
    med = median_filter(li, size=9)
    return cover & (li > 4 * med) & (li > floor)


def count(frame, off_edges: bool = False) -> int:
    """Visible fireflies of a rendered frame; off_edges: only where the edge weight is 0."""
    li = indirect_radiance(frame)
    cover = frame.read("gbuf_position")[..., 3] > 0
    m = firefly_mask(li, cover, VISIBLE * float(li[cover].mean()))
    if off_edges:
        m &= frame.passes["discontinuity"].weights() == 0  # (made where no pass of the frame took them)
    return int(m.sum())
