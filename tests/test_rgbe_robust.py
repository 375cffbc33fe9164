""".hdr files as users have them and as a hostile file may be: new-style run-length scanlines of
any width, a header claiming more pixels than the file can hold or than a map may have (refused
before the pixels are allocated), PRIMARIES= lines (pixels of other primaries made the renderer's
RGB, against a numpy reference), one parse of FORMAT=, headers without their blank line."""

from __future__ import annotations

import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from app import images
from app.cli import main
from conftest import write_scene
from test_light_probes import BASE, HEADER, _read, _rgbe_bytes


def _pixels(h=5, w=7, seed=7) -> np.ndarray:
    """(h, w, 4) RGBE pixels of a random image (a flat run in row 0), top row first."""
    img = (10.0 ** np.random.default_rng(seed).uniform(-2, 2, (h, w, 3))).astype(np.float32)
    img[0, : w // 2] = img[0, 0]
    return _rgbe_bytes(img)


def _new_rle(px: np.ndarray) -> bytes:
    """px's scanlines in new-style run-length, as Radiance's fwritecolrs writes them but for the
    shortest run: (2, 2, width high byte, low byte), then each channel in runs (128 + n, byte) of
    3 to 127 equal bytes (its MINRUN is 4) and literals (n, n bytes) of up to 128."""
    out = bytearray()
    w = px.shape[1]
    for row in px:
        out += bytes([2, 2, w >> 8, w & 255])
        for ch in range(4):
            c, x, lit = row[:, ch].tolist(), 0, []
            while x < w:
                n = 1
                while x + n < w and n < 127 and c[x + n] == c[x]:
                    n += 1
                if n >= 3 or len(lit) == 128:
                    if lit:
                        out += bytes([len(lit)] + lit)
                        lit = []
                if n >= 3:
                    out += bytes([128 + n, c[x]])
                    x += n
                else:
                    lit.append(c[x])
                    x += 1
            if lit:
                out += bytes([len(lit)] + lit)
    return bytes(out)


def _write(tmp_path, data: bytes, name="x.hdr"):
    (tmp_path / name).write_bytes(data)
    return tmp_path / name


def _flat(tmp_path, px: np.ndarray, header: bytes = HEADER) -> np.ndarray:
    h, w = px.shape[:2]
    return _read(tmp_path, header + b"-Y %d +X %d\n" % (h, w) + px.tobytes(), "flat.hdr")


def _refused_in_one_line(tmp_path, capsys, data: bytes, words: str) -> None:
    """read_rgbe raises ValueError with words; `radiance compare` and a [sky] envmap (radiance
    info) say them in one line and exit 2."""
    path = _write(tmp_path, data, "bad.hdr")
    with pytest.raises(ValueError) as exc:
        images.read_rgbe(path)
    assert words in str(exc.value), str(exc.value)
    images.write_rgbe(tmp_path / "ok.hdr", np.ones((2, 2, 3), np.float32))
    assert main(["compare", str(path), str(tmp_path / "ok.hdr")]) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and len(err.splitlines()) == 1, err
    assert main(["info", str(write_scene(tmp_path, BASE + '[sky]\nenvmap = "bad.hdr"\n'))]) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and "sky.envmap" in err and len(err.splitlines()) == 1, err


# ---- new-style run-length scanlines

@pytest.mark.parametrize("w", [8, 255, 256, 300, 1030])
def test_new_style_run_length_of_any_width_reads_as_flat(tmp_path, w):
    """A scanline of 256 pixels or more (a numpy uint8 shifted by 8 was 0: every new-style file
    of such a width, a published HDRI's, was read as old-style and refused or garbled)."""
    px = _pixels(3, w)
    data = _new_rle(px)
    assert data[4] > 128  # (row 0 starts with a run)
    np.testing.assert_array_equal(_read(tmp_path, HEADER + b"-Y 3 +X %d\n" % w + data), _flat(tmp_path, px))


def test_a_file_opencv_wrote_reads_as_opencv_reads_it():
    """A new-style run-length file 300 pixels wide from another writer (OpenCV's imwrite; main
    refused it as truncated: the numpy 2 shift). OpenCV reads a mantissa m as m x 2^(e - 136),
    this reader as Radiance does, m + 0.5: the two differ by half a level of the pixel's
    exponent, at most 1/256 of its largest channel, and by nothing else."""
    data = Path(__file__).parent / "data"
    ours, theirs = images.read_rgbe(data / "opencv_rle_300.hdr"), np.load(data / "opencv_rle_300_read.npy")
    assert ours.shape == theirs.shape == (4, 300, 3)
    level = theirs.max(axis=-1, keepdims=True) / 256
    assert np.all(ours >= theirs) and np.all(ours - theirs <= level * 1.0001)
    big = theirs >= level * 128  # (channels of half the largest or more: mantissas of 64 and over)
    assert big.sum() > 1000 and np.all(ours[big] / theirs[big] - 1 <= 0.5 / 64 * 1.0001)


@pytest.mark.parametrize("cut, words", [
    (lambda d: d[:-1], "truncated pixel data"),  # the last run's byte missing
    (lambda d: d[:20], "truncated pixel data"),  # in a literal
    (lambda d: d[:4], "truncated pixel data"),  # the scanline's start alone
], ids=["in-a-run", "in-a-literal", "after-the-start"])
def test_a_truncated_new_style_file_is_one_line(tmp_path, capsys, cut, words):
    """(A file ending after a run's count raised IndexError: a traceback.)"""
    px = np.zeros((1, 20, 4), np.uint8)
    px[0, :10] = np.arange(10, 20)[:, None]  # each channel a literal of 10, then a run of 10
    px[0, 10:] = 200
    data = _new_rle(px)
    assert len(data) == 4 + 4 * 13 and data[-2] == 128 + 10
    _refused_in_one_line(tmp_path, capsys, HEADER + b"-Y 1 +X 20\n" + cut(data), words)


@pytest.mark.parametrize("body, words", [
    (bytes([2, 2, 0, 10, 128 + 20, 7]), "a run of 20 runs past the end of scanline 0 (10 pixels left)"),
    (bytes([2, 2, 0, 10, 5]) + bytes(5) + bytes([9]) + bytes(9), "a run of 9 runs past the end of scanline 0 (5 pixels left)"),
], ids=["run", "literal"])
def test_a_new_style_run_past_the_scanline_is_refused(tmp_path, capsys, body, words):
    """(A run past the end was taken, a literal one raised numpy's "could not broadcast".)"""
    _refused_in_one_line(tmp_path, capsys, HEADER + b"-Y 1 +X 10\n" + body + bytes(100), words)


def test_a_new_style_start_of_another_length_is_refused(tmp_path, capsys):
    """A scanline starting (2, 2, h < 128, l) of a length other than the width is corrupt, refused
    as Radiance's freadcolrs refuses it ("length mismatch"); it was read as old-style pixels, the
    rest of the file then garbled. The second scanline's start says 11 pixels of a 10-wide map."""
    px = _pixels(2, 10)
    data = bytearray(_new_rle(px))
    second = data.index(bytes([2, 2, 0, 10]), 4)
    data[second + 3] = 11
    _refused_in_one_line(tmp_path, capsys, HEADER + b"-Y 2 +X 10\n" + bytes(data),
                         "scanline 1 says it has 11 pixels, not the resolution line's 10")


def test_a_flat_first_pixel_of_2_2_128_is_a_pixel(tmp_path):
    """(2, 2, h >= 128, e) starts no new-style scanline (Radiance's test: the blue byte under 128):
    a flat map whose first pixel is such is read as its pixels."""
    px = _pixels(2, 10)
    px[:, 0] = (2, 2, 200, 130)
    np.testing.assert_array_equal(images.read_rgbe_pixels(_write(tmp_path, HEADER + b"-Y 2 +X 10\n" + px.tobytes())),
                                  px)


# ---- resolutions beyond the file or beyond a map

def _peak(fn) -> int:
    tracemalloc.start()
    try:
        fn()
    except ValueError:
        pass
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    return peak


@pytest.mark.parametrize("res, body, words", [
    (b"-Y 100000 +X 100000", bytes(64), "resolution 100000x100000 is outside 1..32768 per side"),
    # old-style repeats could make its 20000 x 20000 of a few hundred kB: refused by its count
    (b"-Y 20000 +X 20000", bytes([9, 9, 9, 130]) + bytes([1, 1, 1, 255]) * 3,
     "resolution 20000x20000 is 400000000 pixels, more than the 268435456 (2^28) a .hdr may have"),
    (b"+X 32768 -Y 32768", bytes(16), "resolution 32768x32768 is 1073741824 pixels, more than the 268435456"),
    # new-style scanlines take at least 4 + 8 x 130 bytes each at 16384 pixels
    (b"-Y 16384 +X 16384", bytes([2, 2, 64, 0]) + bytes(200_000),
     "truncated pixel data (200004 bytes for 16384x16384 pixels, new-style run-length: at least 17104896 needed)"),
    # flat (no old-style repeat in it) 4 bytes a pixel
    (b"-Y 8000 +X 8000", bytes([100, 100, 100, 128]) * 250_000,
     "truncated pixel data (1000000 bytes for 8000x8000 pixels, flat: at least 256000000 needed)"),
], ids=["beyond-a-side", "old-style-beyond-the-pixels", "beyond-the-pixels", "new-style-short", "flat-short"])
def test_a_claimed_resolution_the_file_cannot_hold_is_refused_before_allocating(tmp_path, capsys, res, body, words):
    """Refused with the claimed size, its memory some 10 times the file's (not the 256 MB to
    40 GB the claimed pixels' decoded bytes would take, 4 a pixel)."""
    data = HEADER + res + b"\n" + body
    path = _write(tmp_path, data, "bad.hdr")
    peak = _peak(lambda: images.read_rgbe(path))
    assert peak < 10 * len(data) + 1_000_000, f"{peak / 1e6:.1f} MB for a {len(data) / 1e6:.1f} MB file"
    _refused_in_one_line(tmp_path, capsys, data, words)


def test_old_style_repeats_may_still_fill_a_large_scanline(tmp_path):
    """The least an old-style file may hold is a pixel and its repeat digits a scanline: 3 x
    12 bytes hold 3 scanlines of 5000 (4999 = 135 + 19 x 256)."""
    line = bytes([10, 20, 30, 130]) + bytes([1, 1, 1, 135]) + bytes([1, 1, 1, 19])
    got = _read(tmp_path, HEADER + b"-Y 3 +X 5000\n" + line * 3)
    np.testing.assert_array_equal(got, np.broadcast_to(got[0, 0], (3, 5000, 3)))
    np.testing.assert_allclose(got[0, 0], (np.array([10, 20, 30]) + 0.5) / 64.0)


# ---- PRIMARIES=

REC2020 = (0.708, 0.292, 0.170, 0.797, 0.131, 0.046, 0.3127, 0.3290)
SHARP = np.array([[1.2694, -0.0988, -0.1706], [-0.8364, 1.8006, 0.0357], [0.0297, -0.0315, 1.0018]])


def _xyz(x, y) -> np.ndarray:
    return np.array([x / y, 1.0, (1.0 - x - y) / y])


def _to_xyz(p) -> np.ndarray:
    """RGB with primaries and white p (rx ry gx gy bx by wx wy) -> XYZ: each column a primary's
    XYZ, scaled so that R = G = B = 1 is the white at Y = 1."""
    cols = np.stack([_xyz(p[0], p[1]), _xyz(p[2], p[3]), _xyz(p[4], p[5])], axis=1)
    return cols * np.linalg.solve(cols, _xyz(p[6], p[7]))


SRGB = (0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290)  # the working RGB: Rec.709, D65


def _balance(white) -> np.ndarray:
    """XYZ von Kries in Radiance's Sharp space from white (x, y) to D65."""
    return np.linalg.inv(SHARP) @ np.diag((SHARP @ _xyz(*SRGB[6:])) / (SHARP @ _xyz(*white))) @ SHARP


def _reference(p) -> np.ndarray:
    """The file's RGB -> the working RGB as `ra_xyze -r -p` with it (comprgb2rgbWBmat): to XYZ,
    von Kries in Radiance's Sharp space from the file's white to D65, Rec.709's RGB."""
    return np.linalg.inv(_to_xyz(SRGB)) @ _balance(p[6:]) @ _to_xyz(p)


def _with(line: bytes, fmt: bytes = b"32-bit_rle_rgbe") -> bytes:
    return b"#?RADIANCE\n" + line + b"\nFORMAT=" + fmt + b"\n\n"


@pytest.mark.parametrize("prims", [
    b"PRIMARIES= 0.640 0.330 0.290 0.600 0.150 0.060 0.333 0.333",  # Radiance's own, as it writes them
    b"PRIMARIES=0.64 0.33 0.30 0.60 0.15 0.06 0.3127 0.3290",  # Rec.709, D65 (sRGB)
    b"PRIMARIES=0.6401 0.33 0.3 0.6 0.15 0.06 0.312727 0.329024",
    b"PRIMARIES=0 0 0 0 0 0 0 0",  # Photoshop's, Poly Haven's: none said
], ids=["radiance", "srgb", "srgb-more-digits", "zeros"])
def test_primaries_of_the_working_space_read_bit_for_bit(tmp_path, prims):
    px = _pixels(4, 9)
    got = _flat(tmp_path, px, _with(prims))
    assert got.tobytes() == _flat(tmp_path, px).tobytes()


@pytest.mark.parametrize("prims", [
    REC2020,
    (0.7347, 0.2653, 0.0, 1.0, 0.0001, -0.0770, 0.32168, 0.33767),  # ACES AP0: a primary with y < 0
    (0.680, 0.320, 0.265, 0.690, 0.150, 0.060, 0.3127, 0.3290),  # Display P3
    (0.640, 0.330, 0.300, 0.600, 0.150, 0.060, 0.3457, 0.3585),  # Rec.709 primaries, D50 white
], ids=["rec2020", "aces-ap0", "p3-d65", "rec709-d50"])
def test_other_primaries_are_made_the_renderers_rgb(tmp_path, prims):
    """Against the numpy reference (_reference); negative channels (outside the gamut) clipped to
    0; the file's white (R = G = B) grey; EXPOSURE= divided out first."""
    px = _pixels(4, 9)
    line = b"PRIMARIES=" + " ".join(f"{v:g}" for v in prims).encode()
    got = _flat(tmp_path, px, _with(line + b"\nEXPOSURE=2"))
    want = np.maximum(_flat(tmp_path, px) / 2.0 @ _reference(prims).T, 0.0)
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-30)
    grey = np.array([[[128, 128, 128, 130]]], np.uint8)
    g = _flat(tmp_path, grey, _with(line))[0, 0]
    np.testing.assert_allclose(g, g[1], rtol=1e-6)
    np.testing.assert_allclose(g, 2.0078125, rtol=0.01)  # (the file's white goes to D65's at its Y: kept)


# published matrices from linear RGB of these primaries to linear Rec.709 (D65): ITU-R BT.2087's
# Rec.2020 one (the same white: no adaptation), ACES's AP1 and AP0 ones (the Academy's white,
# adapted by Bradford's transform, where Radiance's is von Kries in its Sharp space: some 0.01 apart)
PUBLISHED = [
    (REC2020, [[1.6605, -0.5876, -0.0728], [-0.1246, 1.1329, -0.0083], [-0.0182, -0.1006, 1.1187]], 1e-4),
    ((0.713, 0.293, 0.165, 0.830, 0.128, 0.044, 0.32168, 0.33767),
     [[1.70505, -0.62179, -0.08326], [-0.13026, 1.14080, -0.01055], [-0.02400, -0.12897, 1.15297]], 0.015),
    ((0.7347, 0.2653, 0.0, 1.0, 0.0001, -0.0770, 0.32168, 0.33767),
     [[2.52169, -1.13413, -0.38756], [-0.27648, 1.37272, -0.09624], [-0.01538, -0.15298, 1.16835]], 0.015),
]


@pytest.mark.parametrize("prims, matrix, tol", PUBLISHED, ids=["rec2020-bt2087", "aces-ap1", "aces-ap0"])
def test_other_primaries_read_as_the_published_conversion_to_rec709(prims, matrix, tol):
    """(Made Radiance's RGB, green at x 0.290 and an equal-energy white, then read as Rec.709 D65,
    a Rec.2020 file's matrix was [[1.436, -0.389, -0.047], ...]: red 14% low.)"""
    got = images.rgbe_matrix([b"PRIMARIES=" + " ".join(f"{v:g}" for v in prims).encode()])
    np.testing.assert_allclose(got, matrix, atol=tol)


def test_a_rec2020_file_reads_as_its_srgb_twin(tmp_path):
    """The same colours in a Rec.2020 file and in a Rec.709 (D65) one, each tagged PRIMARIES=, read
    the same to within RGBE's 8-bit mantissas (the Rec.709 file's pixels as they are)."""
    rgb = 10.0 ** np.random.default_rng(2).uniform(-1, 1, (4, 9, 1)) * np.random.default_rng(3).uniform(0, 1, (4, 9, 3))
    srgb_file = _with(b"PRIMARIES=" + " ".join(map(str, SRGB)).encode())
    srgb = _flat(tmp_path, _rgbe_bytes(rgb), srgb_file)
    assert srgb.tobytes() == _flat(tmp_path, _rgbe_bytes(rgb)).tobytes()
    twin = _rgbe_bytes(srgb @ np.linalg.inv(PUBLISHED[0][1]).T)  # (in Rec.2020's gamut: no channel negative)
    got = _flat(tmp_path, twin, _with(b"PRIMARIES=" + " ".join(map(str, REC2020)).encode()))
    assert (np.abs(got - srgb) <= 0.02 * srgb.max(axis=2, keepdims=True)).all(), np.abs(got - srgb).max()


def test_rec2020_green_is_more_saturated_than_the_working_green(tmp_path):
    """A Rec.2020 green (0, 1, 0) lies outside Rec.709's gamut: its red and blue come out negative,
    clipped to 0, its green above 1 (read as sRGB it was (0, 1, 0): too dull)."""
    px = np.array([[[0, 128, 0, 129]]], np.uint8)  # (0, 1.0, 0) + half a level
    got = _flat(tmp_path, px, _with(b"PRIMARIES=" + " ".join(map(str, REC2020)).encode()))[0, 0]
    assert got[0] == 0.0 and got[2] == 0.0 and got[1] > 1.1, got


def test_xyz_primaries_and_primaries_in_an_xyze_file(tmp_path):
    """PRIMARIES=1 0 0 1 0 0 1/3 1/3 (RGB that are CIE XYZ: two primaries of y = 0) is made the
    working RGB as other primaries are (white balanced from X = Y = Z to D65); a PRIMARIES= line
    in an XYZE file is nothing (ra_xyze ignores it)."""
    px = _pixels(4, 9)
    got = _flat(tmp_path, px, _with(b"PRIMARIES=1 0 0 1 0 0 0.333333 0.333333"))
    want = np.maximum(_flat(tmp_path, px) @ (np.linalg.inv(_to_xyz(SRGB)) @ _balance((1 / 3, 1 / 3))).T, 0.0)
    np.testing.assert_allclose(got, want, rtol=2e-5, atol=1e-30)
    xyze = _flat(tmp_path, px, _with(b"EXPOSURE=0.005586592", b"32-bit_rle_xyze"))
    ignored = _flat(tmp_path, px, _with(b"EXPOSURE=0.005586592\nPRIMARIES=" + " ".join(map(str, REC2020)).encode(),
                                        b"32-bit_rle_xyze"))
    assert ignored.tobytes() == xyze.tobytes()


@pytest.mark.parametrize("prims, why", [
    (b"PRIMARIES=0.64 0.33 0.30 0.60 0.15 0.06", "expected 8 numbers: rx ry gx gy bx by wx wy"),
    (b"PRIMARIES=0.64 0.33 0.30 0.60 0.15 0.06 D65 x", "expected 8 numbers"),
    (b"PRIMARIES=0.64 0.33 0.30 0.60 0.15 0.06 0.3127 nan", "expected 8 numbers"),
    (b"PRIMARIES=0.2 0.2 0.4 0.4 0.6 0.6 0.3127 0.3290", "its primaries lie on one line"),
    (b"PRIMARIES=0.708 0.292 0.170 0.797 0.131 0.046 0.3127 0", "its white's y is 0"),
    (b"PRIMARIES=0.708 0.292 0.170 0.797 0.131 0.046 0.7 0.25", "its white lies outside its primaries' triangle"),
], ids=["six", "words", "nan", "on-a-line", "white-y-0", "white-outside"])
def test_malformed_primaries_are_one_line(tmp_path, capsys, prims, why):
    data = _with(prims) + b"-Y 2 +X 2\n" + _pixels(2, 2).tobytes()
    _refused_in_one_line(tmp_path, capsys, data, f"malformed header line {prims.decode()!r} ({why}")


# ---- FORMAT=

def test_the_format_is_its_format_lines_value(tmp_path):
    """One parse of FORMAT= (Radiance's formatval: white space after '=' skipped, the last line
    kept): 'FORMAT= 32-bit_rle_xyze' is XYZ (it was refused), an XYZE line followed by an RGBE
    one RGB (it was read as XYZ), a comment naming XYZE nothing."""
    px = _pixels()
    rgb, xyz = _flat(tmp_path, px), _flat(tmp_path, px, _with(b"GAMMA=1", b"32-bit_rle_xyze"))
    assert rgb.tobytes() != xyz.tobytes()
    for header, want in [(b"#?RADIANCE\nFORMAT= 32-bit_rle_xyze \n\n", xyz),
                         (b"#?RADIANCE\nFORMAT=32-bit_rle_xyze\nFORMAT=32-bit_rle_rgbe\n\n", rgb),
                         (b"#?RADIANCE\n# FORMAT=32-bit_rle_xyze once\nFORMAT=32-bit_rle_rgbe\n\n", rgb),
                         (b"#?RADIANCE\nSOFTWARE=FORMAT=32-bit_rle_xyze\n\n", rgb)]:
        assert _flat(tmp_path, px, header).tobytes() == want.tobytes(), header


@pytest.mark.parametrize("line, fmt", [(b"FORMAT=32-bit_rle_foo", "32-bit_rle_foo"), (b"FORMAT=", ""),
                                       (b"FORMAT=ascii", "ascii")], ids=["foo", "empty", "ascii"])
def test_an_unknown_format_is_one_line(tmp_path, capsys, line, fmt):
    data = b"#?RADIANCE\n" + line + b"\n\n-Y 2 +X 2\n" + _pixels(2, 2).tobytes()
    _refused_in_one_line(tmp_path, capsys, data, f"unsupported FORMAT={fmt} (a .hdr holds 32-bit_rle_rgbe or "
                                                 "32-bit_rle_xyze pixels)")


# ---- headers as writers write them

@pytest.mark.parametrize("header", [
    b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n",  # no blank line before the resolution line
    b"#?RGBE\r\nFORMAT=32-bit_rle_rgbe\r\n\r\n",  # CR LF, the #?RGBE magic
    b"#?RADIANCE\n# Made with Adobe Photoshop\nGAMMA=1\nPRIMARIES=0 0 0 0 0 0 0 0\nFORMAT=32-bit_rle_rgbe\n\n",
    b"#?RADIANCE\nSOFTWARE=x\nEXPOSURE=1\nFORMAT=32-bit_rle_rgbe\n",
], ids=["no-blank-line", "crlf-rgbe-magic", "photoshop", "no-blank-line-2"])
def test_headers_as_writers_write_them(tmp_path, header):
    """(A header without its blank line took the resolution line and the pixels for header lines.)"""
    px = _pixels(3, 200)
    data = header + b"-Y 3 +X 200\n" + _new_rle(px)
    assert _read(tmp_path, data).tobytes() == _flat(tmp_path, px).tobytes()
