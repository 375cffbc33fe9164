"""The Preetham clear sky ([sky] model = "preetham"): its zenith is the paper's zenith luminance
and chromaticity (through 683 lm/W and sRGB back to xyY), it is brightest about the sun, bluer
at the zenith than at the horizon and less blue in a hazier atmosphere, black below the
horizon, and a scene file gets it as an environment map."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from app.images import XYZ_TO_WORKING_RGB
from app.scene import load_scene
from app.sky_model import LUMENS_PER_WATT, sky_radiance, zenith
from conftest import sources_matching, write_scene

SUN = np.array([0.0, math.sin(math.radians(40)), -math.cos(math.radians(40))])


def _xyY(rgb):
    xyz = np.linalg.solve(XYZ_TO_WORKING_RGB, np.asarray(rgb, np.float64) * LUMENS_PER_WATT)
    return xyz[0] / xyz.sum(), xyz[1] / xyz.sum(), xyz[1]


@pytest.mark.parametrize("turbidity", [2.0, 3.0, 6.0])
def test_zenith_is_the_papers(turbidity):
    x, y, lum = _xyY(sky_radiance(np.array([0.0, 1.0, 0.0]), SUN, turbidity))
    yz, xz, yz_c = zenith(turbidity, math.radians(50))
    assert lum == pytest.approx(yz * 1000.0, rel=1e-6)  # cd/m^2
    assert (x, y) == pytest.approx((xz, yz_c), abs=1e-6)
    assert 1000.0 < lum < 20000.0  # a clear day's zenith: a few kcd/m^2


def test_one_xyz_to_working_rgb_matrix():
    """The sky's XYZ -> RGB is images.XYZ_TO_WORKING_RGB (made from the Rec.709 primaries and D65
    white), not a copy: no source file of the renderer, its shaders or its scripts writes one of
    that matrix's coefficients out (the sky model had its own, 5.2e-4 off the working RGB's)."""
    coefficient = re.compile(r"(?<![\w.])-?(?:3\.240|1\.53[78]|1\.87[56]|1\.0569|1\.0572)\d")
    assert sources_matching(coefficient) == []


def test_sky_shape():
    def at(elev, azim_from_sun):
        e, a = math.radians(elev), math.radians(azim_from_sun)
        s = math.atan2(SUN[0], -SUN[2])
        d = np.array([math.cos(e) * math.sin(s + a), math.sin(e), -math.cos(e) * math.cos(s + a)])
        return sky_radiance(d, SUN, 3.0)

    near_sun, away = at(40, 10), at(40, 90)
    assert near_sun.sum() > 2 * away.sum()  # brightest about the sun
    zen, hor = at(90, 0), at(3, 180)
    assert zen[2] / zen[0] > hor[2] / hor[0]  # bluer overhead than at the horizon
    hazy = sky_radiance(np.array([0.0, 1.0, 0.0]), SUN, 8.0)
    assert hazy[2] / hazy[0] < zen[2] / zen[0]  # haze whitens the sky
    assert np.all(sky_radiance(np.array([0.0, -0.5, math.sqrt(0.75)]), SUN, 3.0) == 0)


SCENE = """
name = "sky"
[camera]
position = [0.0, 1.0, 4.0]
target = [0.0, 1.0, 0.0]
[[mesh]]
primitive = "plane"
size = [4.0, 4.0]
"""


def test_scene_file_sky_model(tmp_path):
    body = SCENE + f"[sun]\ndirection = {SUN.tolist()}\nirradiance = [100.0, 100.0, 100.0]\n" \
                   '[sky]\nmodel = "preetham"\nturbidity = 4.0\ndome_lights = 16\n'
    sky = load_scene(write_scene(tmp_path, body)).sky
    assert sky.envmap is not None and sky.envmap.shape == (256, 512, 3)
    assert np.allclose(sky.sample(np.array([[0.0, 1.0, 0.0]]))[0], sky_radiance(np.array([0.0, 1.0, 0.0]), SUN, 4.0),
                       rtol=0.02)


@pytest.mark.parametrize("sky, sun, needle", [
    ('model = "preetham"', None, "needs a [sun]"),
    ('model = "preetham"', [0.3, -0.2, 0.5], "below the horizon"),
    ('model = "preetham"\nturbidity = 20.0', [0.3, 0.5, 0.5], "sky.turbidity"),
    ('model = "hosek"', [0.3, 0.5, 0.5], "sky.model"),
    ('model = "preetham"\nradiance = [1.0, 1.0, 1.0]', [0.3, 0.5, 0.5], "one of radiance, luminance, envmap or model"),
    ("turbidity = 3.0\nradiance = [1.0, 1.0, 1.0]", [0.3, 0.5, 0.5], "only with model"),
])
def test_bad_sky_model(tmp_path, capsys, sky, sun, needle):
    from app.cli import main

    body = SCENE + (f"[sun]\ndirection = {sun}\nirradiance = [1.0, 1.0, 1.0]\n" if sun else "") + f"[sky]\n{sky}\n"
    assert main(["capture", str(write_scene(tmp_path, body)), "--out", str(tmp_path / "o.png")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err


def test_a_new_sun_remakes_the_model_sky(tmp_path, render):
    """Frame.set_sun (the viewer's sun controls) makes the analytic sky again for the new
    direction: the dome lights and the background follow the sun."""
    from app.scene import DirectionalLight

    body = SCENE + f"[sun]\ndirection = {SUN.tolist()}\nirradiance = [100.0, 100.0, 100.0]\n" \
                   '[sky]\nmodel = "preetham"\ndome_lights = 16\n'
    f = render(write_scene(tmp_path, body), width=64, height=48)
    before = f.hdr().copy()
    low = np.array([0.8, 0.15, 0.58])
    f.set_sun(DirectionalLight(low / np.linalg.norm(low), np.array([100.0, 100.0, 100.0])))
    f.render()
    env = f.scene.sky.envmap
    assert np.allclose(f.scene.sky.sample(np.array([[0.0, 1.0, 0.0]]))[0],
                       sky_radiance(np.array([0.0, 1.0, 0.0]), low / np.linalg.norm(low), 3.0), rtol=0.02)
    sky_px = f.read("gbuf_position")[..., 3] <= 0
    assert sky_px.sum() > 100 and not np.allclose(f.hdr()[sky_px], before[sky_px], rtol=0.05)
    assert env.shape == (256, 512, 3)


def test_luminance_off_the_zenith_follows_the_perez_distribution():
    """Away from the zenith the luminance is Y_z F(theta, gamma) / F(0, theta_s), with Perez's
    F = (1 + A e^(B / cos theta)) (1 + C e^(D gamma) + E cos^2 gamma) and the paper's luminance
    coefficients (appendix A.2) for T = 3, at directions near and far from the sun."""
    t = 3.0
    a, b, c, d, e = 0.1787 * t - 1.4630, -0.3554 * t + 0.4275, -0.0227 * t + 5.3251, 0.1206 * t - 2.5771, -0.0670 * t + 0.3703

    def f(theta, gamma):
        return (1 + a * math.exp(b / math.cos(theta))) * (1 + c * math.exp(d * gamma) + e * math.cos(gamma) ** 2)

    theta_s = math.radians(50)
    zenith_lum = _xyY(sky_radiance(np.array([0.0, 1.0, 0.0]), SUN, t))[2]
    for elev, azim in ((40, 10), (40, 90), (20, 180), (70, 45)):
        el, az = math.radians(elev), math.radians(azim)
        direction = np.array([math.cos(el) * math.sin(az), math.sin(el), -math.cos(el) * math.cos(az)])
        gamma = math.acos(float(direction @ SUN))
        want = f(math.pi / 2 - el, gamma) / f(0.0, theta_s)
        assert _xyY(sky_radiance(direction, SUN, t))[2] / zenith_lum == pytest.approx(want, rel=1e-6), (elev, azim)
