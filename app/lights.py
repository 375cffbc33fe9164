"""The sky dome split into K directional lights of equal solid angle (ARCHITECTURE.md)."""

from __future__ import annotations

import math

import numpy as np

from .scene import DirectionalLight, Sky, envmap_directions

GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))


def dome_directions(k: int, hemisphere: bool = True) -> np.ndarray:
    """K unit directions of a spherical Fibonacci lattice, equal-area stratified in y (Y up).

    Cell i covers the band y in [1 - (i+1)/K, 1 - i/K] (times 2 on the sphere), so each cell
    has solid angle 2pi/K (4pi/K), and the midpoint rule in y is exact for cos-weighted sums.
    """
    i = np.arange(k, dtype=np.float64)
    y = 1.0 - (i + 0.5) / k if hemisphere else 1.0 - 2.0 * (i + 0.5) / k
    r = np.sqrt(np.maximum(0.0, 1.0 - y * y))
    phi = i * GOLDEN_ANGLE
    return np.stack([r * np.cos(phi), y, r * np.sin(phi)], axis=1)


def dome_lights(sky: Sky | None, k: int | None = None) -> list[DirectionalLight]:
    """Directional lights whose irradiances are the sky's radiance integrated over each cell."""
    if sky is None:
        return []
    k = sky.dome_lights if k is None else k
    if k <= 0:
        return []
    dirs = dome_directions(k, sky.hemisphere)
    cell = (2 * math.pi if sky.hemisphere else 4 * math.pi) / k
    if sky.envmap is None:
        if not np.any(sky.radiance > 0):
            return []
        return [DirectionalLight(d, sky.radiance * cell) for d in dirs]
    # envmap: every pixel's radiance x solid angle goes to its nearest dome direction
    env = sky.envmap.astype(np.float64) * sky.intensity
    pix_dirs, d_omega = envmap_directions(*env.shape[:2])
    flat = pix_dirs.reshape(-1, 3)
    keep = flat[:, 1] > 0 if sky.hemisphere else np.ones(len(flat), bool)
    owner = np.argmax(flat @ dirs.T, axis=1)
    e = np.zeros((k, 3))
    contrib = (env * d_omega[..., None]).reshape(-1, 3)
    for c in range(3):
        e[:, c] = np.bincount(owner[keep], weights=contrib[keep, c], minlength=k)
    return [DirectionalLight(d, e[i]) for i, d in enumerate(dirs) if np.any(e[i] > 0)]
