"""An analytic clear sky: Preetham, Shirley and Smits, "A Practical Analytic Model for Daylight"
(SIGGRAPH 1999), as an equirectangular environment map for `[sky] model = "preetham"`.

The model gives the sky's luminance Y (kcd/m^2) and chromaticity (x, y) in every direction from
the sun's direction and the atmosphere's turbidity T: each is its zenith value (the paper's
fitted formulas) times the Perez distribution F(theta, gamma) / F(0, theta_s), where theta is the
direction's angle from the zenith and gamma its angle from the sun. Luminance becomes the
renderer's radiance through 683 lm/W (as the glTF lights are read), chromaticity through CIE XYZ
to the working RGB (linear sRGB, D65: images.XYZ_TO_WORKING_RGB, made from the primaries). The
sun itself is not in the map: the scene's [sun] is that light.
"""

from __future__ import annotations

import math

import numpy as np

from .images import LUMENS_PER_WATT, XYZ_TO_WORKING_RGB

# Perez coefficients A..E as (slope, intercept) in T: Preetham et al., appendix A.2
PEREZ = {
    "Y": ((0.1787, -1.4630), (-0.3554, 0.4275), (-0.0227, 5.3251), (0.1206, -2.5771), (-0.0670, 0.3703)),
    "x": ((-0.0193, -0.2592), (-0.0665, 0.0008), (-0.0004, 0.2125), (-0.0641, -0.8989), (-0.0033, 0.0452)),
    "y": ((-0.0167, -0.2608), (-0.0950, 0.0092), (-0.0079, 0.2102), (-0.0441, -1.6537), (-0.0109, 0.0529)),
}
ZENITH_X = ((0.00166, -0.00375, 0.00209, 0.0), (-0.02903, 0.06377, -0.03202, 0.00394),
            (0.11693, -0.21196, 0.06052, 0.25886))
ZENITH_Y = ((0.00275, -0.00610, 0.00317, 0.0), (-0.04214, 0.08970, -0.04153, 0.00516),
            (0.15346, -0.26756, 0.06670, 0.26688))
TURBIDITY = (1.7, 10.0)  # where the fits hold


def perez(theta: np.ndarray, gamma: np.ndarray, coeffs) -> np.ndarray:
    """F(theta, gamma) = (1 + A exp(B / cos theta)) (1 + C exp(D gamma) + E cos^2 gamma)."""
    a, b, c, d, e = coeffs
    cos_t = np.maximum(np.cos(theta), 1e-3)  # at the horizon exp(B / cos) -> 0 (B < 0)
    return (1.0 + a * np.exp(b / cos_t)) * (1.0 + c * np.exp(d * gamma) + e * np.cos(gamma) ** 2)


def coefficients(turbidity: float) -> dict:
    return {k: tuple(s * turbidity + i for s, i in v) for k, v in PEREZ.items()}


def zenith(turbidity: float, theta_s: float) -> tuple[float, float, float]:
    """(Y_z in kcd/m^2, x_z, y_z) for the sun theta_s radians from the zenith."""
    t = turbidity
    chi = (4.0 / 9.0 - t / 120.0) * (math.pi - 2.0 * theta_s)
    yz = (4.0453 * t - 4.9710) * math.tan(chi) - 0.2155 * t + 2.4192
    powers = np.array([theta_s ** 3, theta_s ** 2, theta_s, 1.0])
    tt = np.array([t * t, t, 1.0])
    xz = float(tt @ (np.array(ZENITH_X) @ powers))
    yz_c = float(tt @ (np.array(ZENITH_Y) @ powers))
    return max(yz, 0.0), xz, yz_c


def sky_radiance(dirs: np.ndarray, sun_dir, turbidity: float = 3.0) -> np.ndarray:
    """Linear sRGB radiance (W/sr/m^2) along unit directions (..., 3) (Y up); 0 below the horizon."""
    s = np.asarray(sun_dir, np.float64)
    s = s / np.linalg.norm(s)
    theta_s = math.acos(min(max(s[1], -1.0), 1.0))
    d = np.asarray(dirs, np.float64)
    theta = np.arccos(np.clip(d[..., 1], -1.0, 1.0))
    gamma = np.arccos(np.clip(d @ s, -1.0, 1.0))
    co = coefficients(turbidity)
    big_y, x_z, y_z = zenith(turbidity, theta_s)
    zero = np.zeros(1)
    lum = big_y * 1000.0 * perez(theta, gamma, co["Y"]) / perez(zero, np.array([theta_s]), co["Y"])[0]  # cd/m^2
    x = x_z * perez(theta, gamma, co["x"]) / perez(zero, np.array([theta_s]), co["x"])[0]
    y = y_z * perez(theta, gamma, co["y"]) / perez(zero, np.array([theta_s]), co["y"])[0]
    y = np.maximum(y, 1e-6)
    xyz = np.stack([x * lum / y, lum, (1.0 - x - y) * lum / y], axis=-1)
    rgb = np.maximum(xyz @ XYZ_TO_WORKING_RGB.T, 0.0) / LUMENS_PER_WATT
    return np.where((d[..., 1] > 0)[..., None], rgb, 0.0)


def preetham_envmap(sun_dir, turbidity: float = 3.0, height: int = 256) -> np.ndarray:
    """The sky as an equirectangular map (height, 2 height, 3) float32 in the renderer's layout
    (app/scene.py envmap_directions: top row +Y)."""
    from .scene import envmap_directions

    dirs, _ = envmap_directions(height, 2 * height)
    return np.ascontiguousarray(sky_radiance(dirs, sun_dir, turbidity), np.float32)
