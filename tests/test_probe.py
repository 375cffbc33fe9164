"""The viewer's pixel probe: cursor -> texel through the letterboxed buffer view, and one-texel
reads of every texture kind the frame has (the window itself is tested in test_viewer.py)."""

from __future__ import annotations

import numpy as np
import pytest

from app.probe import Probe, fit_rect, format_values, window_to_texel


def test_cursor_maps_to_the_texel_under_it():
    # a 200x100 texture in a 400x300 framebuffer: letterboxed to 400x200, 50 px bars above and below
    assert fit_rect((200, 100), (400, 300)) == (0, 50, 400, 200)
    assert window_to_texel((1.0, 1.0), (400, 300), (400, 300), (200, 100)) is None  # on the bar
    assert window_to_texel((0.0, 50.0), (400, 300), (400, 300), (200, 100)) == (0, 99)  # top-left texel
    assert window_to_texel((399.9, 249.9), (400, 300), (400, 300), (200, 100)) == (199, 0)  # bottom right
    assert window_to_texel((201.0, 151.0), (400, 300), (400, 300), (200, 100)) == (100, 49)
    assert window_to_texel((400.0, 150.0), (400, 300), (400, 300), (200, 100)) is None  # off the right edge
    # high DPI: a 200x150 window of 400x300 pixels; the same points in screen units
    assert window_to_texel((100.5, 75.5), (200, 150), (400, 300), (200, 100)) == (100, 49)
    assert window_to_texel((10.0, 10.0), (0, 0), (400, 300), (200, 100)) is None  # minimised


def test_probe_reads_one_texel_of_each_kind(ctx):
    rng = np.random.default_rng(3)
    w, h = 7, 5
    f4 = rng.random((h, w, 4), np.float32)
    f2 = rng.random((h, w, 4)).astype(np.float16)
    f1 = rng.integers(0, 256, (h, w, 4), np.uint8)
    u4 = rng.integers(0, 2**31, (h, w, 1)).astype(np.uint32)
    depth = rng.random((h, w), np.float32)
    texs = {"f4": ctx.texture((w, h), 4, f4.tobytes(), dtype="f4"), "f2": ctx.texture((w, h), 4, f2.tobytes(), dtype="f2"),
            "f1": ctx.texture((w, h), 4, f1.tobytes()), "u4": ctx.texture((w, h), 1, u4.tobytes(), dtype="u4"),
            "depth": ctx.depth_texture((w, h), depth.tobytes())}
    probe = Probe(ctx)
    try:
        for x, y in ((0, 0), (6, 4), (3, 2)):  # GL rows: y = 0 is the first row uploaded
            np.testing.assert_allclose(probe.read(texs["f4"], x, y), f4[y, x], rtol=0, atol=0)
            np.testing.assert_allclose(probe.read(texs["f2"], x, y), f2[y, x].astype(np.float64), rtol=0, atol=0)
            np.testing.assert_allclose(probe.read(texs["f1"], x, y), f1[y, x] / 255.0, atol=1e-12)
            assert probe.read(texs["u4"], x, y)[0] == u4[y, x, 0]
            assert probe.read(texs["depth"], x, y)[0] == pytest.approx(float(depth[y, x]), abs=1e-6)
    finally:
        for t in texs.values():
            t.release()


def test_values_are_printed_with_their_unit():
    assert format_values([0.123456, 2.0, 1e-5], "W/m^2") == "0.1235  2  1e-05 W/m^2"
    assert format_values([0.5]) == "0.5"
    # positions keep millimetres (far out it was "2e+05  1.5  -1.235e+05 m"); under 1 m, 4 digits
    assert format_values([200005.297, 1.5, -123456.789], "m") == "200005.297  1.5  -123456.789 m"
    assert format_values([0.123456, 12.3456, 0.0], "m") == "0.1235  12.346  0 m"
