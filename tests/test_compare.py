"""`radiance compare`: the metrics on cases with known answers, and the command's files and errors."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from app import images
from app.cli import main
from app.metrics import compare, flip, mean_ratio, rel_mse, to_display, worst_share

pytest.importorskip("flip_evaluator")


def _image(seed=3, h=48, w=64) -> np.ndarray:
    """A smooth HDR image with some structure (gradients, a bright disc, a dark corner)."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:h, 0:w] / np.array([h, w])[:, None, None]
    base = np.stack([0.2 + x, 0.1 + 0.5 * y, 0.3 + 0.2 * x * y], axis=-1)
    disc = ((x - 0.6) ** 2 + (y - 0.4) ** 2 < 0.03)[..., None] * np.array([4.0, 3.5, 3.0])
    img = base + disc + rng.uniform(0, 0.02, (h, w, 3))
    img[: h // 4, : w // 5] *= 0.01
    return img.astype(np.float32)


def test_identical_images_have_zero_error():
    a = _image()
    m = compare(a, a.copy())
    assert m["rel_mse"] == 0.0
    assert np.array_equal(m["ratio"], np.ones(3))
    assert m["flip"] == pytest.approx(0.0, abs=1e-6)
    assert float(np.max(m["flip_map"])) == pytest.approx(0.0, abs=1e-6)


def test_ten_percent_brighter_copy_has_ratio_1_1():
    b = _image()
    a = b * 1.1
    m = compare(a, b)
    assert np.allclose(m["ratio"], 1.1, rtol=1e-5), m["ratio"]
    assert rel_mse(a, b) == pytest.approx(0.01, rel=0.06)  # (0.1 b)^2 / b^2, less in the near-black corner
    assert 0.0 < m["flip"] < 0.2  # visible, small
    # and the other way round
    assert np.allclose(compare(b, a)["ratio"], 1 / 1.1, rtol=1e-5)


def test_both_images_are_shown_at_the_references_exposure():
    """FLIP sees both images after one exposure, the reference's automatic one (log-average
    luminance to 0.18): 0.36 for a grey reference of luminance 0.5 whatever the test image (twice
    as bright here, whose own would be 0.18), and the FLIP is that of the two displays at 0.36."""
    ref = np.full((32, 32, 3), 0.5, np.float32)
    m = compare(2.0 * ref, ref)
    assert m["exposure"] == pytest.approx(0.36)
    want, _ = flip(to_display(2.0 * ref, True, 0.36), to_display(ref, True, 0.36))
    assert m["flip"] == pytest.approx(want) and want > 0.05


def test_the_exposure_is_the_displays_for_a_reference_with_black_pixels():
    """A reference half black (a shadow, no sky) and half 0.5: display() exposes it by its lit
    pixels (0.36); compare took the log-average over every pixel with each floored at 1e-6 (254.6),
    which saturated both images to white: a copy 10% brighter had FLIP 0."""
    from app.metrics import shared_exposure

    ref = np.full((32, 32, 3), 0.5, np.float32)
    ref[:, :16] = 0.0
    assert shared_exposure(ref) == pytest.approx(0.36)
    assert np.array_equal(to_display(ref, True, shared_exposure(ref)), images.display(ref) / np.float32(255.0))
    assert compare(1.1 * ref, ref)["flip"] > 0.02


def test_flip_grows_with_the_difference():
    b = _image()
    small = compare(b * 1.05, b)["flip"]
    large = compare(b * 1.5, b)["flip"]
    blurred = b.copy()
    blurred[:, 1:] = 0.5 * (b[:, 1:] + b[:, :-1])
    assert 0 < small < large
    assert compare(blurred, b)["flip"] > 0


def test_mean_ratio_of_black_images():
    z = np.zeros((4, 4, 3), np.float32)
    assert np.array_equal(mean_ratio(z, z), np.ones(3))
    assert np.all(np.isinf(mean_ratio(z + 1, z)))


def test_compare_command_writes_error_map_and_json(tmp_path, capsys):
    b = _image()
    images.write_npy(tmp_path / "b.npy", b)
    images.write_npy(tmp_path / "a.npy", b * 1.1)
    rc = main(["compare", str(tmp_path / "a.npy"), str(tmp_path / "b.npy"), "--out", str(tmp_path / "err.png"),
               "--json", str(tmp_path / "m.json")])
    assert rc == 0
    out = capsys.readouterr().out
    assert "mean FLIP" in out and "1.1000" in out
    err = images.read_image(tmp_path / "err.png")
    assert err.shape == b.shape
    data = json.loads((tmp_path / "m.json").read_text())
    assert np.allclose(data["ratio"], 1.1, rtol=1e-5) and data["hdr"] is True


def test_the_files_compare_writes_are_said_as_bench_says_its(tmp_path, capsys):
    """compare --out F.png --json F.json wrote both without a word, where bench says 'wrote F'
    of each file it writes (outputs.say_written); the table first, then a line a file given."""
    b = _image(h=12, w=16)
    images.write_npy(tmp_path / "b.npy", b)
    images.write_npy(tmp_path / "a.npy", b * 1.1)
    ab = [str(tmp_path / "a.npy"), str(tmp_path / "b.npy")]
    assert main(["compare", *ab, "--out", str(tmp_path / "err.png"), "--json", str(tmp_path / "m.json")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[-2:] == [f"wrote {tmp_path / 'err.png'}", f"wrote {tmp_path / 'm.json'}"] and "mean FLIP" in lines[-3]
    assert main(["compare", *ab, "--json", str(tmp_path / "n.json")]) == 0
    assert capsys.readouterr().out.splitlines()[-2:] == [lines[-3], f"wrote {tmp_path / 'n.json'}"]
    assert main(["compare", *ab]) == 0
    assert "wrote" not in capsys.readouterr().out


def test_compare_command_pngs(tmp_path, capsys):
    b = images.display(_image())
    images.write_png(tmp_path / "b.png", b)
    images.write_png(tmp_path / "a.png", b)
    assert main(["compare", str(tmp_path / "a.png"), str(tmp_path / "b.png")]) == 0
    assert "0.0000" in capsys.readouterr().out


def test_worst_share_of_rel_mse():
    b = _image()
    a = b * 1.01
    a[5, 7] += 2.0  # one pixel off by far more than the rest together
    a[9, 3, 1] += 1.0  # a second, in one channel
    se = (a.astype(np.float64) - b) ** 2 / (b.astype(np.float64) ** 2 + (1e-2 * b.mean()) ** 2)
    per_pixel = se.sum(axis=2).ravel()
    top2 = np.sort(per_pixel)[-2:].sum() / per_pixel.sum()
    assert 0.9 < top2 < 1.0
    assert worst_share(a, b, 2) == pytest.approx(top2, rel=1e-9)
    assert worst_share(a, b, 1) == pytest.approx(per_pixel.max() / per_pixel.sum(), rel=1e-9)
    assert worst_share(a, b, b.shape[0] * b.shape[1] + 10) == pytest.approx(1.0)
    assert worst_share(b, b.copy(), 5) == 0.0


def test_compare_command_worst(tmp_path, capsys):
    b = _image()
    a = b * 1.01
    a[5, 7] += 2.0
    images.write_npy(tmp_path / "b.npy", b)
    images.write_npy(tmp_path / "a.npy", a)
    rc = main(["compare", str(tmp_path / "a.npy"), str(tmp_path / "b.npy"), "--worst", "1",
               "--json", str(tmp_path / "m.json")])
    assert rc == 0
    share = worst_share(a, b, 1)
    assert f"worst 1 pixel's share of it  {100 * share:.1f}%" in capsys.readouterr().out  # (it said "1 pixels'")
    data = json.loads((tmp_path / "m.json").read_text())
    assert data["worst"] == {"pixels": 1, "rel_mse_share": pytest.approx(share)}
    assert main(["compare", str(tmp_path / "a.npy"), str(tmp_path / "b.npy"), "--worst", "2"]) == 0
    assert f"worst 2 pixels' share of it  {100 * worst_share(a, b, 2):.1f}%" in capsys.readouterr().out
    assert main(["compare", str(tmp_path / "a.npy"), str(tmp_path / "b.npy"), "--worst", "0"]) == 2
    assert "--worst 0" in capsys.readouterr().err


@pytest.mark.parametrize("case", ["size", "missing", "mixed"])
def test_compare_command_refuses_bad_input(tmp_path, capsys, case):
    images.write_npy(tmp_path / "b.npy", _image())
    images.write_npy(tmp_path / "small.npy", _image(h=24, w=32))
    images.write_png(tmp_path / "b.png", images.display(_image()))
    a = {"size": "small.npy", "missing": "nope.npy", "mixed": "b.png"}[case]
    rc = main(["compare", str(tmp_path / a), str(tmp_path / "b.npy")])
    assert rc == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error" in err


@pytest.mark.parametrize("order", ["test", "reference"])
def test_compare_names_the_image_with_nan(tmp_path, capsys, order):
    """NaN or infinite pixels: the one line names the file that has them and how many."""
    bad = _image()
    bad[3, 4] = np.nan
    bad[5, 6, 1] = np.inf
    images.write_exr(tmp_path / "bad.exr", bad)
    images.write_npy(tmp_path / "good.npy", _image())
    pair = ["bad.exr", "good.npy"] if order == "test" else ["good.npy", "bad.exr"]
    assert main(["compare", *(str(tmp_path / p) for p in pair)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{tmp_path / 'bad.exr'}: 2 of its 3072 pixels are NaN or infinite" in err[0], err


def test_one_nan_or_negative_pixel_is_said_in_the_singular(tmp_path, capsys):
    """'1 of its 192 pixels are NaN or infinite', '... have negative values': now 'is', 'has'."""
    good, bad = _image(h=12, w=16), _image(h=12, w=16)
    bad[3, 4, 0] = np.nan
    images.write_npy(tmp_path / "good.npy", good)
    images.write_npy(tmp_path / "bad.npy", bad)
    assert main(["compare", str(tmp_path / "bad.npy"), str(tmp_path / "good.npy")]) == 2
    assert f"{tmp_path / 'bad.npy'}: 1 of its 192 pixels is NaN or infinite" in capsys.readouterr().err
    bad[3, 4, 0] = -0.5
    images.write_npy(tmp_path / "bad.npy", bad)
    with pytest.warns(UserWarning, match=r"bad\.npy: 1 of its 192 pixels has negative values"):
        assert main(["compare", str(tmp_path / "bad.npy"), str(tmp_path / "good.npy")]) == 0


@pytest.mark.parametrize("flaw", ["nan", "negative"])
def test_images_of_two_sizes_are_refused_before_their_pixels_are_looked_at(tmp_path, capsys, flaw):
    """The size check was in the loop over the two images, after A's pixels were counted: a
    smaller A with a NaN was refused for its NaN, one with negative values warned of them first;
    now the sizes are compared once, before either image's values, with the same line."""
    a = _image(h=24, w=32)
    a[1, 2] = np.nan if flaw == "nan" else -1.0
    images.write_npy(tmp_path / "a.npy", a)
    images.write_npy(tmp_path / "b.npy", _image())
    import warnings

    with warnings.catch_warnings(record=True) as warned:
        warnings.simplefilter("always")
        assert main(["compare", str(tmp_path / "a.npy"), str(tmp_path / "b.npy")]) == 2
    assert not [str(w.message) for w in warned]
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"radiance: error: {tmp_path / 'a.npy'} is 32x24 pixels and {tmp_path / 'b.npy'} 64x48: "
                   "compare images of one size"], err


def test_written_files_get_the_umask_mode_and_no_temporary_stays(tmp_path):
    """Outputs are written to a temporary file and renamed; they get the mode open() would give."""
    import os
    import stat

    old = os.umask(0o022)
    try:
        images.write_png(tmp_path / "a.png", images.display(_image()))
        images.write_npy(tmp_path / "a.npy", _image())
    finally:
        os.umask(old)
    for name in ("a.png", "a.npy"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o644
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.npy", "a.png"]


def test_a_16_bit_grey_png_is_read_at_its_scale(tmp_path, capsys):
    """A 16-bit grey PNG against the same picture at 8 bits: compare said mean ratio 1.9958,
    relative MSE 270 (Pillow's convert('RGB') clips 16-bit values at 255); now the same picture."""
    from PIL import Image

    grey = np.linspace(0, 65535, 64 * 48).reshape(48, 64).astype(np.uint16)
    Image.fromarray(grey).save(tmp_path / "a16.png")
    images.write_png(tmp_path / "b8.png", np.repeat((grey >> 8).astype(np.uint8)[..., None], 3, axis=2))
    img = images.read_image(tmp_path / "a16.png")
    assert img.shape == (48, 64, 3) and abs(float(img.max()) - 1.0) < 1e-6
    assert main(["compare", str(tmp_path / "a16.png"), str(tmp_path / "b8.png"), "--json", str(tmp_path / "m.json")]) == 0
    m = json.loads((tmp_path / "m.json").read_text())
    assert all(abs(r - 1.0) < 0.01 for r in m["ratio"]) and m["flip"] < 0.05, m


def test_a_premultiplied_grey_tiff_is_read(tmp_path):
    """A grey + premultiplied alpha TIFF (PIL's mode La, which it converts to LA alone): its grey,
    unpremultiplied (it was "not a readable image (conversion from La to RGB not supported)")."""
    from conftest import premultiplied_grey_tiff

    premultiplied_grey_tiff(tmp_path / "a.tif", 40, 100)
    img = images.read_image(tmp_path / "a.tif")
    assert img.shape == (2, 4, 3) and np.allclose(img, 102 / 255.0), img[0, 0]


def test_a_black_reference_is_said_to_be_one(tmp_path, capsys):
    """Against a reference of zeros the ratios are inf and the relative MSE ~1e28: a warning says
    why; two black images compare as identical, without it."""
    z = np.zeros((8, 8, 3), np.float32)
    images.write_npy(tmp_path / "zero.npy", z)
    images.write_npy(tmp_path / "a.npy", _image()[:8, :8])
    with pytest.warns(UserWarning, match="reference is black everywhere"):
        assert main(["compare", str(tmp_path / "a.npy"), str(tmp_path / "zero.npy")]) == 0
    assert "inf" in capsys.readouterr().out
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert main(["compare", str(tmp_path / "zero.npy"), str(tmp_path / "zero.npy")]) == 0
    assert "1.0000" in capsys.readouterr().out


def test_a_reference_black_in_one_channel_is_said_to_be(tmp_path, capsys):
    """A reference with no blue (a red-lit scene) against a test image with some: its blue ratio is
    inf, which a warning names."""
    b = _image()[:8, :8].copy()
    b[..., 2] = 0.0
    images.write_npy(tmp_path / "b.npy", b)
    images.write_npy(tmp_path / "a.npy", _image()[:8, :8])
    with pytest.warns(UserWarning, match="the reference's B channel is black everywhere, so that mean ratio is inf"):
        assert main(["compare", str(tmp_path / "a.npy"), str(tmp_path / "b.npy")]) == 0
    assert "inf" in capsys.readouterr().out


def test_an_inf_ratio_is_null_in_the_json(tmp_path):
    """The JSON of a reference black in one channel: its ratio was written as Infinity, which is no
    JSON (JSON.parse refuses it, jq reads 1.8e308); now null, the other two as numbers."""
    b = _image()[:8, :8].copy()
    b[..., 2] = 0.0
    images.write_npy(tmp_path / "b.npy", b)
    images.write_npy(tmp_path / "a.npy", _image()[:8, :8])
    with pytest.warns(UserWarning, match="B channel is black everywhere"):
        assert main(["compare", str(tmp_path / "a.npy"), str(tmp_path / "b.npy"), "--json", str(tmp_path / "m.json")]) == 0

    def refuse(word):
        raise ValueError(f"not JSON: {word}")

    m = json.loads((tmp_path / "m.json").read_text(), parse_constant=refuse)
    assert m["ratio"][2] is None and m["ratio"][:2] == pytest.approx([1.0, 1.0]), m


def test_a_grey_npy_is_compared_as_grey(tmp_path, capsys):
    """A 2-D .npy (one channel, as np.save writes a grey buffer) against the same values in RGB:
    compare said 'expected an (H, W, 3) image, got shape (48, 64, 1)'; now grey in each channel.
    Two channels stay refused."""
    grey = _image()[..., 0]
    np.save(tmp_path / "g.npy", grey)
    images.write_npy(tmp_path / "rgb.npy", np.repeat(grey[..., None], 3, axis=2))
    assert main(["compare", str(tmp_path / "g.npy"), str(tmp_path / "rgb.npy"), "--json", str(tmp_path / "m.json")]) == 0
    m = json.loads((tmp_path / "m.json").read_text())
    assert m["ratio"] == [1.0, 1.0, 1.0] and m["rel_mse"] == 0.0, m
    np.save(tmp_path / "two.npy", np.stack([grey, grey], axis=2))
    assert main(["compare", str(tmp_path / "two.npy"), str(tmp_path / "rgb.npy")]) == 2
    assert "got shape (48, 64, 2)" in capsys.readouterr().err


def _png16(path, arr: np.ndarray, colour_type: int) -> None:
    """A 16-bit PNG of (H, W, C) uint16 values written by hand (Pillow writes no 16-bit colour)."""
    import struct
    import zlib

    h, w = arr.shape[:2]
    raw = b"".join(b"\x00" + arr[y].astype(">u2").tobytes() for y in range(h))

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 16, colour_type, 0, 0, 0))
                     + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


@pytest.mark.parametrize("colour_type, channels", [(2, 3), (6, 4), (4, 2)])
def test_a_16_bit_colour_png_is_read_at_16_bits(tmp_path, colour_type, channels):
    """16-bit RGB, RGBA and grey + alpha PNGs: Pillow kept each value's high byte (1000 / 65535 =
    0.0153 read as 3 / 255 = 0.0118, 32768 as 0.50196); now every bit, alpha left out."""
    pytest.importorskip("mitsuba")
    rng = np.random.default_rng(1)
    vals = rng.integers(0, 65536, (12, 16, channels)).astype(np.uint16)
    vals[0, 0, :] = 1000
    _png16(tmp_path / "a.png", vals, colour_type)
    want = vals.astype(np.float32) / 65535.0
    want = np.repeat(want[..., :1], 3, axis=2) if channels == 2 else want[..., :3]
    img = images.read_image(tmp_path / "a.png")
    assert img.shape == (12, 16, 3) and np.allclose(img, want, atol=1e-7), (img[0, 0], want[0, 0])


def test_a_16_bit_colour_png_without_a_loadable_mitsuba_variant_is_read_at_8_bits(tmp_path, monkeypatch):
    """A Mitsuba whose only variants do not load here (a GPU build on a machine without one):
    set_variant's ImportError was a traceback out of read_image; now Pillow's 8 bits, with a warning."""
    import types

    def set_variant(name):
        raise ImportError(f'Requested an unsupported variant "{name}".')

    monkeypatch.setitem(sys.modules, "mitsuba", types.SimpleNamespace(variant=lambda: None, set_variant=set_variant,
                                                                      variants=lambda: ["cuda_ad_rgb"]))
    vals = np.full((4, 5, 3), 32768, np.uint16)
    _png16(tmp_path / "a.png", vals, 2)
    with pytest.warns(UserWarning, match="read at 8 bits .*no variant that loads here"):
        img = images.read_image(tmp_path / "a.png")
    assert img.shape == (4, 5, 3) and np.allclose(img, 128 / 255.0)


def test_an_rgbe_files_exposure_and_colour_correction_are_divided_out(tmp_path, capsys):
    """A .hdr whose header says its pixels were scaled (EXPOSURE=, COLORCORR=, as `pfilt -e 2`
    writes them; cumulative) against the same pixels without those lines: compare said mean ratio
    1.0000 per channel, as if the two held the same radiance; now 1 / (2 x 1.5) x (1, 1/2, 2)."""
    images.write_rgbe(tmp_path / "b.hdr", _image())
    raw = (tmp_path / "b.hdr").read_bytes()
    (tmp_path / "a.hdr").write_bytes(raw.replace(b"FORMAT=", b"EXPOSURE=2\nCOLORCORR=1 2 0.5\nEXPOSURE= 1.5\n"
                                                            b"FORMAT=", 1))
    assert main(["compare", str(tmp_path / "a.hdr"), str(tmp_path / "b.hdr"), "--json", str(tmp_path / "m.json")]) == 0
    m = json.loads((tmp_path / "m.json").read_text())
    assert m["ratio"] == pytest.approx([1 / 3, 1 / 6, 2 / 3], rel=1e-6), m
    (tmp_path / "bad.hdr").write_bytes(raw.replace(b"FORMAT=", b"EXPOSURE=0\nFORMAT=", 1))
    assert main(["compare", str(tmp_path / "bad.hdr"), str(tmp_path / "b.hdr")]) == 2
    assert "bad.hdr: malformed header line 'EXPOSURE=0' (expected 1 positive number)" in capsys.readouterr().err


def test_an_rgbe_exposure_that_overflows_float32_is_named(tmp_path, capsys):
    """EXPOSURE=1e-300 divided out takes every pixel beyond float32: compare said 'N of its pixels
    are NaN or infinite' (with an overflow RuntimeWarning), as if the file held them; now the header's
    factor is named."""
    images.write_rgbe(tmp_path / "b.hdr", _image())
    raw = (tmp_path / "b.hdr").read_bytes()
    (tmp_path / "a.hdr").write_bytes(raw.replace(b"FORMAT=", b"EXPOSURE=1e-300\nFORMAT=", 1))
    assert main(["compare", str(tmp_path / "a.hdr"), str(tmp_path / "b.hdr")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "a.hdr: its header's EXPOSURE=/COLORCORR= factor 1e-300 divided out puts values beyond " \
                             "float32's range" in err[0], err


def test_negative_values_are_black_to_flip_and_named(tmp_path, capsys):
    """A test image with negative pixels (a denoiser's ringing): ACES took -1 to 1.25, so FLIP and
    the display showed them white, and nothing said they were there; now black, with a warning."""
    b = _image()
    a = b.copy()
    a[20:24, 30:34] = -1.0
    assert np.all(images.display(a, 1.0)[20:24, 30:34] == 0)
    images.write_npy(tmp_path / "a.npy", a)
    images.write_npy(tmp_path / "b.npy", b)
    with pytest.warns(UserWarning, match=r"a\.npy: 16 of its 3072 pixels have negative values \(down to -1\)"):
        assert main(["compare", str(tmp_path / "a.npy"), str(tmp_path / "b.npy"), "--json", str(tmp_path / "m.json")]) == 0
    black = np.where(a < 0, 0.0, a)
    assert json.loads((tmp_path / "m.json").read_text())["flip"] == pytest.approx(compare(black, b)["flip"], abs=1e-6)


def test_display_images_are_said_to_be_compared_as_code_values(tmp_path, capsys):
    """Two PNGs: the table gave 'mean ratio' and 'relative MSE' of sRGB-encoded values as it does
    of radiance, without a word; now a line says so (not for HDR files). A PNG against an HDR file
    and images of two sizes: the one line names which file is which."""
    images.write_png(tmp_path / "b.png", images.display(_image()))
    images.write_npy(tmp_path / "b.npy", _image())
    images.write_npy(tmp_path / "small.npy", _image(h=24, w=32))
    note = "display images: the metrics are of their sRGB-encoded values in [0, 1], not of radiance"
    assert main(["compare", str(tmp_path / "b.png"), str(tmp_path / "b.png")]) == 0
    assert note in capsys.readouterr().out
    assert main(["compare", str(tmp_path / "b.npy"), str(tmp_path / "b.npy")]) == 0
    assert note not in capsys.readouterr().out
    assert main(["compare", str(tmp_path / "b.png"), str(tmp_path / "b.npy")]) == 2
    assert f"{tmp_path / 'b.npy'} is linear radiance and {tmp_path / 'b.png'} a display image" in capsys.readouterr().err
    assert main(["compare", str(tmp_path / "small.npy"), str(tmp_path / "b.npy")]) == 2
    assert f"{tmp_path / 'small.npy'} is 32x24 pixels and {tmp_path / 'b.npy'} 64x48" in capsys.readouterr().err


def test_the_exposure_is_the_displays_for_a_reference_with_negative_values():
    """A reference whose green channel rings below 0 under a lit red one: display() shows the
    negative values as 0 and exposed the image by that luminance, while compare's FLIP took the
    luminance with them (0.34 against 0.67): the FLIP saw another exposure than the PNG showed."""
    from app.metrics import shared_exposure

    ref = _image()
    ref[:24, :, 1] = -0.5
    want = shared_exposure(np.maximum(ref, 0.0))
    assert shared_exposure(ref) == pytest.approx(want, rel=1e-12)
    assert np.array_equal(to_display(ref, True, shared_exposure(ref)), images.display(ref) / np.float32(255.0))


def test_compare_worst_past_the_pixel_count_is_refused(tmp_path, capsys):
    """--worst N beyond the image's pixels: one line, exit 2 (it printed a share of 100%, which
    says nothing); N = every pixel still answers."""
    b = _image(h=4, w=5)
    images.write_npy(tmp_path / "b.npy", b)
    images.write_npy(tmp_path / "a.npy", b * 1.01)
    pair = [str(tmp_path / "a.npy"), str(tmp_path / "b.npy")]
    assert main(["compare", *pair, "--worst", "21", "--json", str(tmp_path / "m.json")]) == 2
    err = capsys.readouterr().err
    assert "--worst 21: the images have 20 pixels (5 x 4)" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "m.json").exists()
    assert main(["compare", *pair, "--worst", "20"]) == 0
