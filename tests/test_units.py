"""Photometric light values in scene files: lux, candela, lumens and cd/m^2 (with a colour) turned
into the renderer's radiometric RGB through 683 lm/W, so that the RGB's luminance is the value;
and the way back: `capture --false-colour` pictures of luminance and illuminance."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from app.scene import LUMA_709, SceneError, load_scene
from conftest import floor_under_camera, write_scene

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


@pytest.mark.parametrize("body, warned", [
    ("[sun]\ndirection = [0, 1, 0]\nirradiance = [100000.0, 100000.0, 100000.0]\n",
     "sun.irradiance [100000, 100000, 100000] is over 2000 W/m^2 (the sun above the atmosphere gives 1361 W/m^2 over all "
     "wavelengths, a clear day's ~146 here): if these are lux, give illuminance = 100000 instead"),
    ("[sky]\nradiance = [5000.0, 5000.0, 5000.0]\n",
     "sky.radiance [5000, 5000, 5000] is over 500 W/sr/m^2 (a clear or overcast sky's is 3-15 here): if these are cd/m^2, "
     "give luminance = 5000 instead"),
    ("[sun]\ndirection = [0, 1, 0]\nirradiance = [146.0, 146.0, 146.0]\n[sky]\nradiance = [15.0, 15.0, 15.0]\n", None),
    ("[sun]\ndirection = [0, 1, 0]\nilluminance = 100000.0\n[sky]\nluminance = 10000.0\n", None),
], ids=["lux_as_irradiance", "cd_as_radiance", "daylight_in_watts", "daylight_photometric"])
def test_lux_under_the_radiometric_key_warns(tmp_path, body, warned):
    """A sun's irradiance or a uniform sky's radiance given in lux or cd/m^2 (the photometric
    habit) was taken as W in silence: 683 times the other lights, the picture auto-exposed alike."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        load_scene(write_scene(tmp_path, HEAD + body))
    said = [str(w.message) for w in caught]
    assert (said == []) if warned is None else (len(said) == 1 and warned in said[0]), said


@pytest.mark.parametrize("body, key", [
    ("[sun]\ndirection = [0, 1, 0]\nirradiance = [3000.0, 2000.0, 1000.0]\n", "sun"),
    ("[sky]\nradiance = [800.0, 800.0, 800.0]\n", "sky"),
], ids=["sun", "sky"])
def test_a_bright_light_meant_in_watts_has_a_way_without_the_warning(tmp_path, body, key):
    """The warning for a light far above daylight's said what to write if the numbers were lux or
    cd/m^2, not how to keep them as meant (a lamp, a test) without it every run: it gives the
    photometric key and colour of the same light, which load to the same RGB and warn of nothing."""
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        meant = load_scene(write_scene(tmp_path, HEAD + body))
    said = re.search(r"as meant, (\w+ = [\d.e+]+)(?: with (colour = \[[^]]*\]))? is the same light", str(caught[0].message))
    assert len(caught) == 1 and said, [str(w.message) for w in caught]
    table = body.split("\n")[0] + "\n" + ("direction = [0, 1, 0]\n" if key == "sun" else "")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        same = load_scene(write_scene(tmp_path, HEAD + table + "\n".join(g for g in said.groups() if g) + "\n"))
    assert not caught, [str(w.message) for w in caught]
    rgb = (lambda s: s.sun.irradiance) if key == "sun" else (lambda s: s.sky.radiance)
    np.testing.assert_allclose(rgb(same), rgb(meant), rtol=1e-5)


def test_false_colour_scale():
    from app import images

    lut = images.false_colour_lut()
    img = images.false_colour(np.array([[1.0, 1000.0, math.sqrt(1000.0)], [0.01, 1e6, np.nan]]), 1.0, 1000.0)
    assert np.array_equal(img[0, 0], lut[0]) and np.array_equal(img[0, 1], lut[-1])
    assert np.array_equal(img[0, 2], lut[len(lut) // 2])  # half way on the log scale
    assert np.array_equal(img[1, 0], lut[0]) and np.array_equal(img[1, 1], lut[-1])  # clipped
    assert np.array_equal(img[1, 2], [0, 0, 0])  # no value: black
    lo, hi = images.false_colour_range(np.logspace(0, 4, 1001))
    assert lo == pytest.approx(10 ** 0.04) and hi == pytest.approx(10 ** 3.96)


def test_capture_false_colour_shows_the_lux_the_scene_gives(tmp_path, render):
    """A sun of 2000 lux straight down on a plane (no sky, no indirect light): the illuminance
    map reads 2000 lux on the plane; the luminance picture is the log-scaled 683 Y(radiance) of
    the --hdr output, pixel for pixel, with the colour bar beside it."""
    from PIL import Image

    from app import images
    from app.capture import photometric

    body = HEAD + "[sun]\ndirection = [0.0, 1.0, 0.0]\nilluminance = 2000.0\n"
    scene = write_scene(tmp_path, body)
    f = render(scene, width=64, height=48, indirect=False, ao=False)
    lux = photometric(f, "illuminance")
    covered = np.isfinite(lux)
    assert covered.mean() > 0.3
    np.testing.assert_allclose(lux[covered], 2000.0, rtol=2e-3)
    from app.cli import main

    out, fc, hdr = tmp_path / "o.png", tmp_path / "fc.png", tmp_path / "o.npy"
    assert main(["capture", str(scene), "--out", str(out), "--hdr", str(hdr), "--width", "64", "--height", "48",
                 "--false-colour", str(fc), "--false-colour-range", "0.5,500"]) == 0
    pic = np.asarray(Image.open(fc).convert("RGB"))
    want = images.false_colour(683.0 * (np.load(hdr).astype(np.float64) @ LUMA_709), 0.5, 500.0)
    assert np.array_equal(pic[:48, :64], want)
    assert pic.shape[1] > 64 + 100 and pic.shape[0] >= 48  # the colour bar


@pytest.mark.parametrize("argv, words", [
    (["--false-colour", "FC.jpg"], "written as PNG"),
    (["--false-colour", "FC.png", "--false-colour-range", "10,1"], "0 < LO < HI"),
    (["--false-colour", "FC.png", "--false-colour-range", "abc"], "expected LO,HI"),
    (["--false-colour", "FC.png", "--false-colour-of", "illuminance", "--samples", "2"], "not with --samples"),
    (["--false-colour", "FC.png", "--frames", "2"], "one frame's buffers"),
    # given without --false-colour it was taken and left unused (exit 0, no picture)
    (["--false-colour-of", "illuminance"], "--false-colour-of illuminance: what --false-colour F.png pictures"),
    (["--false-colour-of", "luminance", "--frames", "2", "--out", "f_%d.png"], "--false-colour-of: one frame's buffers"),
    # so was --fps without a sequence
    (["--fps", "24"], "--fps: the frame rate of a sequence"),
])
def test_bad_false_colour_is_refused(argv, words, tmp_path, capsys):
    from app.cli import main

    scene = write_scene(tmp_path, HEAD + "[sun]\ndirection = [0.0, 1.0, 0.0]\nilluminance = 2000.0\n")
    # (outputs into tmp_path: a relative f_%d.png went to the working directory when the refusal failed)
    argv = [str(tmp_path / a) if a.startswith(("FC", "f_")) else a for a in argv]
    out = tmp_path / "o.png"
    assert main(["capture", str(scene), "--out", str(out), "--width", "32", "--height", "24", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err
    assert not out.exists() and not any(tmp_path.glob("FC*")) and not any(tmp_path.glob("f_*"))


def test_info_prints_the_lights_photometric_values(tmp_path, capsys):
    from app.cli import main

    scene = write_scene(tmp_path, HEAD + "[sun]\ndirection = [0.0, 1.0, 0.0]\nilluminance = 2000.0\n"
                        "angular_diameter_deg = 0.53\n[sky]\nluminance = 300.0\n[[spot]]\nposition = [0, 2, 0]\ndirection = [0, -1, 0]\n"
                        "luminous_intensity = 150.0\n")
    assert main(["info", str(scene)]) == 0
    out = capsys.readouterr().out
    assert "(~2000 lux at 683 lm/W), 0.53 deg across" in out and "(~300 cd/m^2)" in out and "1 spot light (0 with shadow maps), ~150 cd" in out


TOP_DOWN_PLANE = floor_under_camera("plane", rho=0.5, size=30.0, fov=40.0)


def _plane_points(scene_path, width: int, height: int) -> np.ndarray:
    """The point of the plane y = 0 each pixel centre sees, (height, width, 3), by the capture's camera."""
    from app.camera import View

    scene = load_scene(scene_path)
    cam = scene.camera
    view = View(cam.position, cam.target, cam.up, cam.fov_y, width / height, scene.bounds)
    ys, xs = np.mgrid[0:height, 0:width]
    ndc = np.stack([(xs + 0.5) / width * 2 - 1, 1 - (ys + 0.5) / height * 2], -1)

    def unproject(z):
        p = np.concatenate([ndc, np.full((height, width, 1), z), np.ones((height, width, 1))], -1) @ view.inv_view_proj.T
        return p[..., :3] / p[..., 3:]

    near, far = unproject(-1.0), unproject(1.0)
    t = -near[..., 1] / (far[..., 1] - near[..., 1])
    return near + t[..., None] * (far - near)


@pytest.mark.parametrize("light, irradiance", [
    # a sun 60 degrees from the zenith: E cos 60
    ("[sun]\ndirection = [0.8660254, 0.5, 0.0]\nirradiance = [2.0, 2.0, 2.0]\n", lambda x: np.full(x.shape[:2], 1.0)),
    ("[sun]\ndirection = [0.0, 1.0, 0.0]\nilluminance = 1366.0\n", lambda x: np.full(x.shape[:2], 2.0)),  # 2 W/m^2
    # a point light 1.5 m up: I cos / r^2, I in W/sr (4 W/sr given as such and as lumens, 4 x 683 x 4 pi lm)
    ("[[point]]\nposition = [0.3, 1.5, 0.2]\nintensity = [4.0, 4.0, 4.0]\n", None),
    (f"[[point]]\nposition = [0.3, 1.5, 0.2]\nluminous_power = {4.0 * 683.0 * 4.0 * math.pi!r}\n", None),
    # a spot as wide as the view, in candela (4 W/sr x 683); a uniform sky of 1366 cd/m^2 (2 W/sr/m^2): E = pi L
    ("[[spot]]\nposition = [0.3, 1.5, 0.2]\ndirection = [0, -1, 0]\nluminous_intensity = 2732.0\ncutoff_deg = 80.0\n"
     "beam_deg = 80.0\n", None),
    ("[sky]\nluminance = 1366.0\n", lambda x: np.full(x.shape[:2], 2.0 * math.pi)),
])
def test_the_hdr_output_is_the_lights_irradiance_on_a_plane_as_the_docs_state_it(tmp_path, light, irradiance):
    """What the scene file says, through `radiance capture --hdr --no-indirect --no-ao`, against the
    plane's analytic radiance albedo / pi x E: the units the docs give each key (W/m^2 and lux for
    the sun, W/sr and lumens for a point light, candela for a spot, cd/m^2 for a uniform sky)."""
    from app.cli import main

    scene, hdr = write_scene(tmp_path, TOP_DOWN_PLANE + light), tmp_path / "o.npy"
    assert main(["capture", str(scene), "--out", str(tmp_path / "o.png"), "--hdr", str(hdr), "--width", "64",
                 "--height", "48", "--no-indirect", "--no-ao"]) == 0
    x = _plane_points(scene, 64, 48)
    if irradiance is None:
        r2 = ((x - np.array([0.3, 0.0, 0.2])) ** 2).sum(-1) + 1.5 ** 2
        e = 4.0 * (1.5 / np.sqrt(r2)) / r2
    else:
        e = irradiance(x)
    img = np.load(hdr).astype(np.float64)
    np.testing.assert_allclose(img, np.repeat((0.5 / math.pi * e)[..., None], 3, axis=-1), rtol=2e-3)
