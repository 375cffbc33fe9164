"""Photometric light values in scene files: lux, candela, lumens and cd/m^2 (with a colour) turned
into the renderer's radiometric RGB through 683 lm/W, so that the RGB's luminance is the value."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from app.scene import LUMA_709, SceneError, load_scene
from conftest import write_scene

HEAD = """
name = "units"
[camera]
position = [0.0, 2.0, 4.0]
target = [0.0, 0.0, 0.0]
[[mesh]]
primitive = "plane"
size = [4.0, 4.0]
"""


def _lum(rgb) -> float:
    """Photometric value of a radiometric RGB (683 lm/W x Rec. 709 luminance)."""
    return 683.0 * float(np.asarray(rgb) @ LUMA_709)


def test_photometric_values_become_radiometric_rgb(tmp_path):
    scene = load_scene(write_scene(tmp_path, HEAD + """
[[mesh]]
primitive = "box"
size = [0.2, 0.2, 0.2]
luminance = 2000.0
colour = [1.0, 0.5, 0.25]
[sun]
direction = [0.0, 1.0, 0.0]
illuminance = 100000.0
[sky]
luminance = 5000.0
colour = [0.6, 0.8, 1.0]
[[spot]]
position = [0.0, 2.0, 0.0]
direction = [0.0, -1.0, 0.0]
luminous_intensity = 1000.0
[[point]]
position = [1.0, 1.0, 0.0]
luminous_power = 800.0
colour = [1.0, 0.8, 0.6]
[[point]]
position = [-1.0, 1.0, 0.0]
luminous_intensity = 50.0
"""))
    np.testing.assert_allclose(scene.sun.irradiance, [100000.0 / 683.0] * 3)  # white: every channel
    assert _lum(scene.sky.radiance) == pytest.approx(5000.0)
    np.testing.assert_allclose(scene.sky.radiance / scene.sky.radiance[2], [0.6, 0.8, 1.0])  # the colour kept
    np.testing.assert_allclose(scene.spots[0].intensity, [1000.0 / 683.0] * 3)
    assert _lum(scene.points[0].intensity) == pytest.approx(800.0 / (4.0 * math.pi))  # isotropic: lm / 4 pi sr
    assert _lum(scene.points[1].intensity) == pytest.approx(50.0)
    emitter = scene.meshes[1].emission
    assert _lum(emitter) == pytest.approx(2000.0)
    np.testing.assert_allclose(emitter / emitter[0], [1.0, 0.5, 0.25])


@pytest.mark.parametrize("body, key, words", [
    ("[sun]\ndirection = [0, 1, 0]\nirradiance = [1, 1, 1]\nilluminance = 1000.0\n", "sun.illuminance", "give one of"),
    ("[sun]\ndirection = [0, 1, 0]\nirradiance = [1, 1, 1]\ncolour = [1, 0, 0]\n", "sun.colour", "only with illuminance"),
    ("[sun]\ndirection = [0, 1, 0]\nilluminance = 1000.0\ncolour = [0, 0, 0]\n", "sun.colour", "no luminance"),
    ("[sun]\ndirection = [0, 1, 0]\nilluminance = -5.0\n", "sun.illuminance", "below 0"),
    ("[sun]\ndirection = [0, 1, 0]\n", "sun.irradiance", "missing"),
    ("[sky]\nradiance = [0.1, 0.1, 0.1]\nluminance = 100.0\n", "sky", "one of radiance, luminance"),
    ("[sky]\nradiance = [0.1, 0.1, 0.1]\ncolour = [1, 1, 1]\n", "sky.colour", "only with luminance"),
    ("[[point]]\nposition = [0, 1, 0]\nluminous_power = 10.0\nluminous_intensity = 1.0\n", "point[0].luminous_power",
     "give one of intensity, luminous_intensity, luminous_power"),
])
def test_bad_photometric_values_are_refused(tmp_path, body, key, words):
    with pytest.raises(SceneError, match=rf"{re.escape(key)}: .*{words}"):
        load_scene(write_scene(tmp_path, HEAD + body))
