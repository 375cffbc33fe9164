"""Light probes as they are published: Debevec's angular maps ([sky] projection = "angular") and
the .hdr files of older Radiance tools (every orientation of the resolution line, old-style
run-length scanlines, CIE XYZ pixels), each read against a numpy reference."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app import images
from app.cli import main
from app.scene import angular_to_latlong, angular_uv, envmap_directions, load_scene
from conftest import TOP_DOWN, write_scene

BASE = TOP_DOWN.split("[sun]")[0]  # the plane and camera, lit by the sky alone
SUN_SIGMA = math.radians(2.0)  # the sun's angular width: a Gaussian lobe, smooth enough to sample
E, AZ = math.radians(40.0), math.radians(30.0)
SUN = np.array([math.cos(E) * math.sin(AZ), math.sin(E), -math.cos(E) * math.cos(AZ)])  # ahead, right, up


def _radiance(d: np.ndarray, sun: float = 2000.0) -> np.ndarray:
    """W/sr/m^2 along unit directions d (..., 3): a gradient that differs along +-X, +-Y and +-Z
    (a mirrored or turned map shows) plus a small bright sun along SUN."""
    sky = 0.5 + 0.3 * d[..., 1] + 0.15 * d[..., 0] + 0.1 * d[..., 2]
    gamma = np.arccos(np.clip(d @ SUN, -1.0, 1.0))
    lobe = sun * np.exp(-(gamma / SUN_SIGMA) ** 2)
    return np.stack([sky + lobe, 0.8 * sky + lobe, 0.6 * sky + lobe], axis=-1)


def _rot(axis, a: np.ndarray) -> np.ndarray:
    """Right-handed rotations by angles a (...) about a unit axis: (..., 3, 3) (Rodrigues)."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]], float)
    a = np.asarray(a, float)[..., None, None]
    return np.eye(3) + np.sin(a) * k + (1 - np.cos(a)) * (k @ k)


def _debevec_direction(u, v) -> np.ndarray:
    """The direction (u, v) of an angular map looks along, word for word from Debevec's page:
    (0, 0, -1) rotated by phi = pi sqrt(u^2 + v^2) about y (up), then by theta = atan2(v, u)
    about -z (forward)."""
    u, v = np.asarray(u, float), np.asarray(v, float)
    turn = _rot((0, 0, -1), np.arctan2(v, u)) @ _rot((0, 1, 0), np.pi * np.hypot(u, v))
    return turn @ np.array([0.0, 0.0, -1.0])


def _angular_map(n: int, s: int = 8, outside: float = 1e4) -> np.ndarray:
    """An n x n angular map of _radiance, written from Debevec's definition: pixel (row i, column
    j) covers u in [-1, 1] left to right, v in [1, -1] top to bottom, looking along
    _debevec_direction(u, v). Each pixel is the solid-angle weighted mean over s x s points of
    it; the corners outside the circle hold `outside` (to be ignored)."""
    c = (np.arange(n * s) + 0.5) / (n * s) * 2.0 - 1.0
    u, v = np.meshgrid(c, -c)
    rho = np.hypot(u, v)
    d = _debevec_direction(u, v)
    dw = (np.sin(np.pi * np.minimum(rho, 1.0)) / np.maximum(rho, 1e-12) * (rho <= 1.0))[..., None]  # d(solid angle) / d(u, v), up to a constant
    num = (_radiance(d) * dw).reshape(n, s, n, s, 3).sum(axis=(1, 3))
    den = dw.reshape(n, s, n, s, 1).sum(axis=(1, 3))
    probe = num / np.maximum(den, 1e-30)
    cc = (np.arange(n) + 0.5) / n * 2.0 - 1.0
    probe[cc[None, :] ** 2 + cc[:, None] ** 2 > 1.0] = outside
    return probe.astype(np.float32)


def test_the_angular_map_is_debevecs_mirrored_as_its_mirror_ball():
    """angular_uv inverts Debevec's rotations: the centre is ahead (-Z), halfway up is +Y,
    halfway right is -X (ahead at the centre, the image is mirrored as a mirror ball photographed
    from ahead is: +X at its left), halfway left +X, the rim straight behind; and it is his formula
    r = acos(D.z) / (pi sqrt(D.x^2 + D.y^2)), (u, v) = (D.x r, D.y r), turned 180 degrees about +Y."""
    for (u, v), want in (((0.0, 0.0), (0, 0, -1)), ((0.0, 0.5), (0, 1, 0)), ((0.0, -0.5), (0, -1, 0)),
                         ((0.5, 0.0), (-1, 0, 0)), ((-0.5, 0.0), (1, 0, 0))):
        np.testing.assert_allclose(_debevec_direction(u, v), want, atol=1e-12)
        got = angular_uv(np.array(want, float))
        np.testing.assert_allclose([float(got[0]), float(got[1])], [u, v], atol=1e-12)
    g = np.random.default_rng(5)
    uv = g.uniform(-0.7, 0.7, (200, 2))
    d = _debevec_direction(uv[:, 0], uv[:, 1])
    np.testing.assert_allclose(np.stack(angular_uv(d), axis=-1), uv, atol=1e-9)
    turned = d * [-1, 1, -1]  # R_y(180 degrees) d
    r = np.arccos(turned[:, 2]) / (np.pi * np.hypot(turned[:, 0], turned[:, 1]))
    np.testing.assert_allclose(np.stack([turned[:, 0] * r, turned[:, 1] * r], axis=-1), uv, atol=1e-9)
    rim = angular_uv(np.array([[0.0, 0.0, 1.0], [1e-9, 0.0, 1.0]]))
    np.testing.assert_allclose(np.hypot(*rim), 1.0, atol=1e-6)  # straight behind: the rim


def test_an_angular_map_loads_as_the_equirectangular_map_of_the_same_sky(tmp_path):
    """A 96 x 96 angular map of a known sky, loaded with projection = "angular", is the 96 x 192
    equirectangular map of that sky sampled directly (within 1% away from the sun, 2% within 2
    degrees of straight behind, which the map's rim holds), lights an
    upward plane as the sky does (1%), and its sun is found along SUN (within a texel, 1.875
    degrees); the corners outside the circle (10^4) are not read."""
    n = 96
    images.write_radiance(tmp_path / "probe.pfm", _angular_map(n))
    scene = load_scene(write_scene(tmp_path, BASE + '[sky]\nenvmap = "probe.pfm"\nprojection = "angular"\n'))
    env = scene.sky.envmap
    assert env.shape == (n, 2 * n, 3) and scene.sky.projection == "angular"
    pix, dw = envmap_directions(n, 2 * n)
    want = _radiance(pix)
    away = pix @ SUN < math.cos(math.radians(12.0))
    behind = pix[..., 2] > math.cos(math.radians(2.0))  # (the map's rim: its last pixels, each a ring's arc)
    rel = np.abs(env - want) / want
    assert rel[away & ~behind].max() < 0.01 and rel[behind].max() < 0.02, \
        f"worst {rel[away & ~behind].max():.4f}, straight behind {rel[behind].max():.4f}"

    fine, fdw = envmap_directions(1024, 2048)  # the sky's irradiance on an upward plane, finely
    irradiance = (_radiance(fine) * (np.maximum(fine[..., 1], 0.0) * fdw)[..., None]).sum(axis=(0, 1))
    got = (env * (np.maximum(pix[..., 1], 0.0) * dw)[..., None]).sum(axis=(0, 1))
    np.testing.assert_allclose(got, irradiance, rtol=0.01)

    lit = load_scene(write_scene(tmp_path, BASE + '[sky]\nenvmap = "probe.pfm"\nprojection = "angular"\n'
                                 'sun_from_envmap = true\n', "sun.toml"))
    off = math.degrees(math.acos(min(1.0, float(lit.sun.direction @ SUN))))
    assert off < 180.0 / n, f"the sun is found {off:.2f} degrees off"


def _sun_probe(n: int, diameter_deg: float, behind_deg: float, s: int = 8) -> tuple[np.ndarray, float]:
    """An n x n angular map holding a sun alone (a disc of 10^5 W/sr/m^2, behind_deg from straight
    behind), each pixel the solid-angle weighted mean over s x s points of it, its corners 10^6
    (to be ignored); and the sun's power, W/m^2 (its radiance x solid angle)."""
    cc = (np.arange(n) + 0.5) / n * 2.0 - 1.0
    a = math.radians(180.0 - behind_deg)
    sun = np.array([math.sin(a) * math.cos(0.3), math.sin(a) * math.sin(0.3), -math.cos(a)])
    inside = cc[None, :] ** 2 + cc[:, None] ** 2 <= 1.0
    ii, jj = np.nonzero((_debevec_direction(*np.meshgrid(cc, -cc)) @ sun > math.cos(math.radians(diameter_deg + 1.5)))
                        & inside)
    o = (np.arange(s) + 0.5) / s * 2.0 / n - 1.0 / n
    u, v = np.broadcast_arrays(cc[jj][:, None, None] + o[None, None, :], -cc[ii][:, None, None] - o[None, :, None])
    rho = np.hypot(u, v)
    dw = np.pi * np.sin(np.pi * np.minimum(rho, 1.0)) / np.maximum(rho, 1e-12) * (rho <= 1.0)  # sr per unit u v
    lum = 1e5 * (_debevec_direction(u, v) @ sun > math.cos(math.radians(diameter_deg / 2)))
    probe = np.where(inside[..., None], 0.0, 1e6).astype(np.float32) * np.ones(3, np.float32)
    probe[ii, jj] = ((lum * dw).sum(axis=(1, 2)) / dw.sum(axis=(1, 2)))[:, None]
    return probe, float((lum * dw).sum() * (2.0 / n / s) ** 2)


def test_a_sun_keeps_its_power_near_straight_behind_and_a_constant_probe_is_constant():
    """A 1 degree sun in a 256 x 256 probe keeps its power within 1% anywhere from 3 degrees
    off straight behind, where the rim's pixels are thinner across than 3 x 3 directions a
    pixel are apart (ANGULAR_SUPERSAMPLE_BEHIND; at 3 x 3 alone it was 1.4-3% off from 3 to 20
    degrees); the corners (10^6) add nothing; a constant probe is a constant map."""
    n = 256
    t = np.arange(n + 1) / n * np.pi
    sa = ((np.cos(t[:-1]) - np.cos(t[1:])) * np.pi / n)[:, None]  # each map pixel's solid angle
    for behind in (3.0, 4.0, 5.0, 10.0, 15.0, 20.0, 60.0, 150.0):
        probe, power = _sun_probe(n, 1.0, behind)
        kept = float((angular_to_latlong(probe)[..., 0] * sa).sum()) / power
        assert abs(kept - 1.0) < 0.01, f"{behind} degrees from behind: {kept:.4f} of the sun's power"
    flat = angular_to_latlong(np.full((32, 32, 3), 2.5, np.float32))
    np.testing.assert_allclose(flat, 2.5, rtol=1e-6)


def test_a_latlong_map_loads_as_before_and_the_projection_is_named(tmp_path, capsys):
    """projection = "latlong" is the default, the map as the file has it; `radiance info` says
    which one a map was; a non-square angular map, an unknown projection and one without an
    envmap are refused in one line, exit status 2."""
    env = np.random.default_rng(3).uniform(0.1, 2.0, (16, 32, 3)).astype(np.float32)
    images.write_radiance(tmp_path / "sky.npy", env)
    images.write_radiance(tmp_path / "probe.npy", _angular_map(16, s=2))
    plain = load_scene(write_scene(tmp_path, BASE + '[sky]\nenvmap = "sky.npy"\n'))
    named = load_scene(write_scene(tmp_path, BASE + '[sky]\nenvmap = "sky.npy"\nprojection = "latlong"\n', "l.toml"))
    assert np.array_equal(plain.sky.envmap, env) and np.array_equal(named.sky.envmap, env)
    assert main(["info", str(write_scene(tmp_path, BASE + '[sky]\nenvmap = "probe.npy"\nprojection = "angular"\n',
                                         "a.toml"))]) == 0
    assert "envmap 32x16 x 1 (made equirectangular from an angular map)" in capsys.readouterr().out
    for sky, words in (('envmap = "sky.npy"\nprojection = "angular"', "expected an angular map (a square image"),
                       ('envmap = "sky.npy"\nprojection = "mirrorball"', "'mirrorball' is not one of latlong, angular"),
                       ('radiance = [1, 1, 1]\nprojection = "angular"', "sky.projection: is the envmap file's layout")):
        assert main(["info", str(write_scene(tmp_path, BASE + f"[sky]\n{sky}\n", "bad.toml"))]) == 2
        err = capsys.readouterr().err.strip()
        assert words in err and len(err.splitlines()) == 1, err


def test_a_square_map_read_as_latlong_names_the_key_that_reads_it_as_a_probe(tmp_path, capsys):
    """A square [sky] envmap without `projection` (a light probe as published, read as an
    equirectangular map it would be squashed 2:1) is refused in one line that names the key."""
    images.write_radiance(tmp_path / "probe.npy", _angular_map(16, s=2))
    assert main(["info", str(write_scene(tmp_path, BASE + '[sky]\nenvmap = "probe.npy"\n'))]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "probe.npy: expected an equirectangular image" in err, err
    assert 'a square map looks like an angular light probe: [sky] projection = "angular" reads it as one' in err, err
    # a square map of one channel is no light probe either: the hint is not given
    np.save(tmp_path / "grey.npy", np.ones((16, 16, 1), np.float32))
    assert main(["info", str(write_scene(tmp_path, BASE + '[sky]\nenvmap = "grey.npy"\n'))]) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith("grey.npy: expected an equirectangular image (height x width = 2 height x 3 channels), got "
                        "an array of shape (16, 16, 1)"), err


# ---- Radiance .hdr files as older tools write them

HEADER = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n"


def _pixels(h=5, w=7) -> np.ndarray:
    """(h, w, 4) RGBE pixels of a random image, as write_rgbe stores them, top row first."""
    rng = np.random.default_rng(7)
    img = (10.0 ** rng.uniform(-2, 2, (h, w, 3))).astype(np.float32)
    img[0, 0] = 0.0
    return _rgbe_bytes(img)


def _rgbe_bytes(img: np.ndarray) -> np.ndarray:
    """(h, w, 4) RGBE pixels of (h, w, 3) radiance (mantissas truncated, as writers do)."""
    m = img.max(axis=2)
    mant, exp = np.frexp(m)
    scale = np.where(m > 0, mant * 256.0 / np.maximum(m, 1e-30), 0.0)
    out = np.zeros(img.shape[:2] + (4,), np.uint8)
    out[..., :3] = np.clip(img * scale[..., None], 0, 255).astype(np.uint8)
    out[..., 3] = np.where(m > 0, exp + 128, 0)
    return out


def _read(tmp_path, data: bytes, name="x.hdr") -> np.ndarray:
    (tmp_path / name).write_bytes(data)
    return images.read_rgbe(tmp_path / name)


@pytest.mark.parametrize("line", ["-Y 5 +X 7", "+Y 5 +X 7", "-Y 5 -X 7", "+Y 5 -X 7",
                                  "+X 7 -Y 5", "+X 7 +Y 5", "-X 7 -Y 5", "-X 7 +Y 5"])
def test_every_orientation_reads_as_the_standard_one(tmp_path, line):
    """Scanlines in the order the resolution line says (the first axis steps from one scanline
    to the next, the second along one; -Y: top down, +X: left to right) read as the -Y H +X W
    file of the same image."""
    px = _pixels()
    first, second = line.split()[0::2]
    if first.endswith("Y"):
        scan = px[::-1] if first == "+Y" else px
        scan = scan[:, ::-1] if second == "-X" else scan
    else:
        scan = px.transpose(1, 0, 2)  # scan[j]: column j, top to bottom
        scan = scan[::-1] if first == "-X" else scan
        scan = scan[:, ::-1] if second == "+Y" else scan
    want = _read(tmp_path, HEADER + b"-Y 5 +X 7\n" + px.tobytes(), "flat.hdr")
    got = _read(tmp_path, HEADER + line.encode() + b"\n" + np.ascontiguousarray(scan).tobytes())
    np.testing.assert_array_equal(got, want)


def test_a_transposed_file_by_hand(tmp_path):
    """+X 3 +Y 2: the first scanline is the left column, bottom pixel first."""
    px = _pixels(2, 3)
    order = [px[1, 0], px[0, 0], px[1, 1], px[0, 1], px[1, 2], px[0, 2]]
    got = _read(tmp_path, HEADER + b"+X 3 +Y 2\n" + np.array(order).tobytes())
    np.testing.assert_array_equal(got, _read(tmp_path, HEADER + b"-Y 2 +X 3\n" + px.tobytes(), "flat.hdr"))


def _old_rle(px: np.ndarray) -> bytes:
    """px's scanlines in old-style run-length, as Radiance's fwritecolrs wrote them before 1991:
    a pixel, then its further repeats n as (1, 1, 1, digit) pixels, the low base-256 digit first."""
    out = bytearray()
    for row in px:
        x = 0
        while x < len(row):
            n = 1
            while x + n < len(row) and np.array_equal(row[x + n], row[x]):
                n += 1
            out += row[x].tobytes()
            rest = n - 1
            while rest:
                out += bytes([1, 1, 1, rest & 255])
                rest >>= 8
            x += n
    return bytes(out)


def test_old_style_run_length_reads_as_flat(tmp_path):
    """Runs of 1, 3 and 296 (two shifted counts: 295 repeats = 39 + 1 x 256), a scanline without
    runs and a whole 300-pixel scanline of one pixel read as the flat file does."""
    px = np.repeat(_pixels(3, 300)[:, :1], 300, axis=1)
    px[0, 1:4] = _pixels(1, 2)[0, 1]
    px[1, :] = _pixels(2, 300)[1]
    data = _old_rle(px)
    assert len(data) < px.size // 2  # (it is run-length)
    want = _read(tmp_path, HEADER + b"-Y 3 +X 300\n" + px.tobytes(), "flat.hdr")
    np.testing.assert_array_equal(_read(tmp_path, HEADER + b"-Y 3 +X 300\n" + data), want)
    line = px[2, :2].tobytes() + bytes([1, 1, 1, 42]) + bytes([1, 1, 1, 1])  # 2 + 42 + 256 = 300
    short = _read(tmp_path, HEADER + b"-Y 1 +X 300\n" + line, "one.hdr")
    np.testing.assert_array_equal(short, want[2:])


XYZE = HEADER.replace(b"rgbe", b"xyze")
RA_XYZE_EXPOSURE = b"EXPOSURE=0.005586592\n"  # 1/179, as ra_xyze writes it into an RGBE file's XYZE twin


def test_xyze_reads_as_radiances_rgb(tmp_path):
    """FORMAT=32-bit_rle_xyze: the pixels are CIE XYZ, photometric once their EXPOSURE= is divided
    out (Radiance's convention: Y in cd/m^2, WHTEFFICACY 179 lm/W), read as the RGB Radiance's
    ra_xyze -r makes of them: over EXPOSURE= and 179, by the inverse of its color.c RGB -> XYZ
    matrix (below to 4 digits). An RGBE file and its ra_xyze twin (its RGB's XYZ, EXPOSURE=1/179)
    read the same (a Radiance-made XYZE file read 179 times too bright); one without EXPOSURE= is
    cd/m^2: 1/179 of the same numbers as RGB; X = Y = Z, its equal-energy white, is grey."""
    rgb_to_xyz = np.array([[0.5141, 0.3239, 0.1620], [0.2651, 0.6701, 0.0648], [0.0241, 0.1229, 0.8530]])
    np.testing.assert_allclose(np.linalg.inv(images.XYZ_TO_RADIANCE_RGB), rgb_to_xyz, atol=6e-5)
    px = _pixels()
    xyz = _read(tmp_path, HEADER + b"-Y 5 +X 7\n" + px.tobytes(), "flat.hdr")  # the same numbers, as XYZ
    got = _read(tmp_path, XYZE + b"-Y 5 +X 7\n" + px.tobytes())
    want = np.maximum(xyz @ images.XYZ_TO_RADIANCE_RGB.T, 0.0) / 179.0
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-30)
    rgb = (10.0 ** np.random.default_rng(3).uniform(-2, 2, (4, 6, 1))
           * np.random.default_rng(4).uniform(0.3, 1.0, (4, 6, 3))).astype(np.float32)
    rgbe = _rgbe_bytes(rgb)
    read = _read(tmp_path, HEADER + b"-Y 4 +X 6\n" + rgbe.tobytes(), "rgb.hdr")
    twin = _rgbe_bytes((read.astype(np.float64) @ rgb_to_xyz.T).astype(np.float32))  # ra_xyze: pixels XYZ unchanged
    back = _read(tmp_path, XYZE.replace(b"\n\n", b"\n" + RA_XYZE_EXPOSURE + b"\n") + b"-Y 4 +X 6\n" + twin.tobytes(),
                 "twin.hdr")
    top = read.max(axis=2, keepdims=True)  # (8-bit mantissas of the XYZ, through the matrix)
    assert (np.abs(back - read) <= 0.02 * top).all(), np.abs(back - read).max()
    grey = _rgbe_bytes(np.array([[[2.0, 2.0, 2.0]]], np.float32))
    g = _read(tmp_path, XYZE + b"-Y 1 +X 1\n" + grey.tobytes(), "g.hdr")[0, 0]
    np.testing.assert_allclose(g, g[1], rtol=1e-5)  # (grey, as the RGBE file of it: 2.0078, the mantissa's middle)
    np.testing.assert_allclose(g, 2.0 / 179.0, rtol=0.01)


def test_old_style_run_length_is_looked_at_once_a_scanline(tmp_path, monkeypatch):
    """A scanline of many repeats is searched for them once, not once a repeat (a 1000 x 1000
    file of 500 repeats a scanline took 4.8 s, 0.7 s now): 40 scanlines of 150 repeats each."""
    px = np.repeat(_pixels(40, 150), 2, axis=1)
    data = HEADER + b"-Y 40 +X 300\n" + _old_rle(px)
    looks = []
    real = np.flatnonzero
    monkeypatch.setattr(images.np, "flatnonzero", lambda a: looks.append(1) or real(a))
    got = _read(tmp_path, data)
    monkeypatch.undo()
    np.testing.assert_array_equal(got, _read(tmp_path, HEADER + b"-Y 40 +X 300\n" + px.tobytes(), "flat.hdr"))
    assert len(looks) <= 40, f"{len(looks)} searches for 40 scanlines"


@pytest.mark.parametrize("res, body, words", [
    (b"-Y 2 -Y 2", b"", "malformed resolution line '-Y 2 -Y 2'"),
    (b"+Z 2 +X 2", b"", "malformed resolution line '+Z 2 +X 2'"),
    (b"-Y 1 +X 4", bytes([1, 1, 1, 3]) * 2, "scanline 0 starts with a repeat"),
    (b"-Y 1 +X 4", bytes([9, 9, 9, 130]) + bytes([1, 1, 1, 9]), "a repeat of 9 runs past the end of scanline 0"),
    (b"-Y 2 +X 4", bytes([9, 9, 9, 130]) + bytes([1, 1, 1, 3]) + bytes([9, 9, 9, 130]), "truncated pixel data"),
])
def test_a_malformed_file_is_one_line(tmp_path, capsys, res, body, words):
    (tmp_path / "bad.hdr").write_bytes(HEADER + res + b"\n" + body)
    with pytest.raises(ValueError, match=words.replace("+", r"\+")):
        images.read_rgbe(tmp_path / "bad.hdr")
    scene = write_scene(tmp_path, BASE + '[sky]\nenvmap = "bad.hdr"\n')
    assert main(["info", str(scene)]) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and len(err.splitlines()) == 1, err


def test_an_rgbe_file_is_made_float32_without_a_float64_copy_of_the_map(tmp_path, monkeypatch):
    """read_rgbe's peak allocation is the decoded bytes (4 a pixel) and the float32 result (12),
    not those and float64 temporaries of the whole map (some 40 bytes a pixel more: a legal
    16384 x 8192 map took some 5 GB beyond its 1.5 GB); the values as before (the float64
    arithmetic, a block of rows at a time): bit for bit those of one block, the whole map, with
    a header factor and XYZ pixels too."""
    import tracemalloc

    monkeypatch.setattr(images, "RGBE_BLOCK_PIXELS", 4096)  # blocks of 8 rows here
    img = (10.0 ** np.random.default_rng(5).uniform(-3, 3, (256, 512, 3))).astype(np.float32)
    images.write_rgbe(tmp_path / "big.hdr", img)
    tracemalloc.start()
    try:
        got = images.read_rgbe(tmp_path / "big.hdr")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert got.dtype == np.float32 and got.shape == img.shape
    assert (np.abs(got - img) <= img.max(axis=2, keepdims=True) / 128).all()  # (8-bit mantissas, one exponent)
    # (tracemalloc sees numpy's arrays: the result's 12 bytes a pixel are in the peak, so a build
    # whose numpy allocated untraced would fail here, not pass for want of seeing them)
    assert got.nbytes <= peak < 20 * img.shape[0] * img.shape[1], f"peak {peak / img[..., 0].size:.1f} bytes a pixel"
    data = (tmp_path / "big.hdr").read_bytes().replace(b"FORMAT=32-bit_rle_rgbe", b"FORMAT=32-bit_rle_xyze\n"
                                                          b"EXPOSURE=0.3\nCOLORCORR=0.7 1.3 0.11")
    (tmp_path / "xyz.hdr").write_bytes(data)
    blocks = images.read_rgbe(tmp_path / "xyz.hdr")
    monkeypatch.setattr(images, "RGBE_BLOCK_PIXELS", 1 << 40)
    assert blocks.tobytes() == images.read_rgbe(tmp_path / "xyz.hdr").tobytes()
