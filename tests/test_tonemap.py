"""The display pass's tone maps against their numpy twins (app/images.py), and Khronos PBR
Neutral against values worked out from its definition."""

from __future__ import annotations

import numpy as np
import pytest

from app import images
from app.settings import TONE_MAPS
from conftest import PLANE_AND_BOX, camera_toml, one_mesh_scene, write_scene


@pytest.mark.parametrize("tone_map", TONE_MAPS)
def test_display_is_the_numpy_tone_map_of_the_radiance(tmp_path, render, tone_map):
    scene = write_scene(tmp_path, 'name = "tm"\n[camera]\nposition = [0.0, 1.2, 3.0]\ntarget = [0.0, 0.4, 0.0]\n'
                        + PLANE_AND_BOX.replace("irradiance = [3.0, 3.0, 3.0]", "irradiance = [9.0, 6.0, 3.0]"))
    f = render(scene, width=64, height=48, exposure=0.5, tone_map=tone_map, edge_aa=False, vpls=32)
    want = images.display(f.hdr(), 2.0 ** 0.5, tone_map).astype(np.int16)
    got = f.image().astype(np.int16)
    assert np.abs(got - want).max() <= 1, np.abs(got - want).max()
    lin = f.hdr() * 2.0 ** 0.5
    assert lin.max() > 1.0  # some pixels are compressed, so the maps differ there


def test_a_frame_without_edge_aa_draws_the_display_without_the_neighbours(tmp_path, render):
    """Edge AA off compiles the neighbours' fetches and tone maps out of the display program (a
    uniform switch left them running for every pixel on llvmpipe); on again, the frame draws the
    program that reads the discontinuity weights."""
    import dataclasses

    scene = write_scene(tmp_path, 'name = "aa"\n[camera]\nposition = [0.0, 1.2, 3.0]\ntarget = [0.0, 0.4, 0.0]\n' + PLANE_AND_BOX)
    f = render(scene, width=64, height=48, edge_aa=False, vpls=32)
    tonemap = f.passes["tonemap"]
    (off,) = tonemap.programs.values()
    assert "edge_weight" not in list(off[0].glo)
    plain = f.image()
    f.settings = dataclasses.replace(f.settings, edge_aa=True)
    f.render()
    on = [prog for prog, _ in tonemap.programs.values() if prog is not off[0]]
    assert len(on) == 1 and "edge_weight" in list(on[0].glo)
    assert not np.array_equal(f.image(), plain)  # the box's edges are blended


def test_pbr_neutral_values():
    n = images.pbr_neutral
    np.testing.assert_allclose(n(np.array([0.5, 0.5, 0.5])), [0.46] * 3)  # linear below 0.76, minus the 0.04 offset
    np.testing.assert_allclose(n(np.array([0.05, 0.05, 0.05])), [0.05 - (0.05 - 6.25 * 0.05 ** 2)] * 3)  # the toe
    bright = n(np.array([40.0, 40.0, 40.0]))
    assert np.all(bright > 0.99) and np.all(bright <= 1.0)
    ramp = n(np.stack([np.linspace(0, 20, 400)] * 3, axis=1))[:, 0]
    assert np.all(np.diff(ramp) >= -1e-12)  # monotone
    hue = n(np.array([8.0, 2.0, 0.5]))
    assert hue[0] > hue[1] > hue[2] and hue[0] <= 1.0  # the order of the channels is kept


def test_auto_exposure_floors_dark_pixels_at_2_percent_of_the_mean():
    """The log-average takes luminances floored at 2% of their mean: a tenth of a frame of
    luminance 1 at almost 0 (1e-9) counts as 0.02 x 0.9, so the exposure is 0.18 / 0.018^0.1,
    not set by the near-black pixels' logarithms (0.18 / (1e-9)^0.1, 6x brighter)."""
    lum = np.r_[np.ones(90), np.full(10, 1e-9)]
    assert images.exposure_from_luminance(np.ones(100)) == pytest.approx(0.18)
    assert images.exposure_from_luminance(lum) == pytest.approx(0.18 / 0.018 ** 0.1)


def test_auto_exposure_leaves_the_empty_background_out(tmp_path, render):
    """The display pass's automatic exposure is images.display's: the log-average over the pixels
    with light only. Without a sky most of this view is empty (radiance 0); counted, those pixels
    (floored at 2% of the mean) pulled the log-average down and over-exposed the floor. At 128 x 96
    the exposure is read from mip level 0, pixel by pixel, so the two agree to float precision."""
    from app.images import LUMA_709, exposure_from_luminance

    path = one_mesh_scene(tmp_path, 'primitive = "plane"\nsize = [1.5, 1.5]\nalbedo = [0.5, 0.5, 0.5]', sun=(0.2, 1.0, 0.1),
                          camera=camera_toml([0.0, 3.0, 3.0], [0.0, 0.0, 0.0], 45.0))
    f = render(path, indirect=False)
    lum = f.hdr().astype(np.float64) @ LUMA_709
    assert 0.1 < (lum > 0).mean() < 0.7
    assert f.passes["tonemap"].exposure_scale == pytest.approx(exposure_from_luminance(lum[lum > 0]), rel=1e-4)


def _display_as_it_was(hdr, exposure_scale=None, tone_map="aces"):
    """images.display as it was written before it copied the radiance once (two copies in
    _displayed, and both made again for the automatic exposure): the results to match bit for bit."""
    def shown(x):
        return np.maximum(np.nan_to_num(np.asarray(x, np.float64)[..., :3], nan=0.0, posinf=0.0), 0.0)

    x = shown(hdr)
    if exposure_scale is None:
        lum = shown(x) @ images.LUMA_709
        exposure_scale = images.exposure_from_luminance(lum[lum > 0])
    return (images.srgb_encode(images.TONE_MAP_FUNCTIONS[tone_map](x * exposure_scale)) * 255 + 0.5).astype(np.uint8)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("tone_map", sorted(images.TONE_MAP_FUNCTIONS))
@pytest.mark.parametrize("exposure", [None, 0.7, np.float32(2.5)])
def test_display_copies_the_radiance_once_with_the_same_pixels(tone_map, exposure, dtype, monkeypatch):
    """images.display cleaned the radiance (NaN, +inf, -inf and negative values as 0) into one
    copy and then another, and the automatic exposure cleaned that again: now one copy, cleaned
    and exposed in place; the pixels are the same bit for bit, the caller's array untouched."""
    import tracemalloc

    rng = np.random.default_rng(5)
    hdr = rng.normal(0.5, 2.0, (24, 40, 4)).astype(dtype)  # (a fourth channel: left out)
    hdr[1, 2, 0], hdr[3, 4, 1], hdr[5, 6, 2], hdr[7, 8] = np.nan, np.inf, -np.inf, -0.0
    before = hdr.copy()
    want = _display_as_it_was(hdr, exposure, tone_map)
    made, real = [], images._displayed
    monkeypatch.setattr(images, "_displayed", lambda x: made.append(1) or real(x))
    got = images.display(hdr, exposure, tone_map)
    assert got.dtype == np.uint8 and np.array_equal(got, want)
    assert len(made) == 1, "the radiance cleaned again for its exposure"
    assert np.array_equal(hdr, before, equal_nan=True)
    lum = np.maximum(np.nan_to_num(hdr[..., :3].astype(np.float64), nan=0.0, posinf=0.0), 0.0) @ images.LUMA_709
    assert images.auto_exposure(hdr) == images.exposure_from_luminance(lum[lum > 0])
    tracemalloc.start()
    real(hdr)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 1.9 * hdr[..., :3].size * 8, "more than one float64 copy of the radiance at once"


@pytest.mark.parametrize("tone_map", TONE_MAPS)
def test_edge_aa_blends_the_tone_mapped_neighbours_before_the_srgb_clamp(render, tone_map):
    """tonemap.frag on a synthetic radiance (a checkerboard of 100 and 1e-4 .. 0.05 W/sr/m^2, down
    to the sRGB curve's linear segment) and edge weights (0 in the darker half, else 0, 0.02, 0.15,
    0.3 or 1) against numpy, within 0.6 of a level: each pixel's tone-mapped colour blended with the
    mean of its 4 neighbours' (clamped at the image's border) by half its weight, then sRGB. The
    tone maps are clamped to 1 before the blend (ACES's fit alone is 1.03 at 100); any weight
    over 0 blends (the edge threshold, 0.1 by default, may be set lower: a blend of weights over
    0.25 only, say, went unnoticed)."""
    from app.passes.base import target

    f = render("cornell", width=32, height=24, vpls=16, exposure=0.0, tone_map=tone_map, edge_aa=True)
    h, w = 24, 32
    rng = np.random.default_rng(3)
    y, x = np.mgrid[0:h, 0:w]
    dark = np.geomspace(1e-4, 0.05, h * w).reshape(h, w)
    lin = np.where((x + y) % 2 == 0, 100.0, dark)[..., None] * [1.0, 0.8, 0.6]
    wt = np.where(y < h // 2, 0.0, rng.choice([0.0, 0.02, 0.15, 0.3, 1.0], size=(h, w)))
    own = f.tex["radiance"], f.tex["edge_weight"]
    rad, edge = target(f.ctx, (w, h), 4, "f4"), target(f.ctx, (w, h), 1, "f4")
    try:
        rad.write(np.concatenate([lin, np.ones((h, w, 1))], axis=-1).astype(np.float32).tobytes())
        edge.write(wt.astype(np.float32).tobytes())
        f.tex["radiance"], f.tex["edge_weight"] = rad, edge
        f.passes["tonemap"].execute()
        got = f.image()[::-1].astype(np.float64)  # (GL order, as written)
    finally:
        f.tex["radiance"], f.tex["edge_weight"] = own
        rad.release()
        edge.release()
    m = images.TONE_MAP_FUNCTIONS[tone_map](lin)
    pad = np.pad(m, ((1, 1), (1, 1), (0, 0)), mode="edge")
    nb = 0.25 * (pad[:-2, 1:-1] + pad[2:, 1:-1] + pad[1:-1, :-2] + pad[1:-1, 2:])
    want = images.srgb_encode(m + (nb - m) * (0.5 * wt)[..., None]) * 255
    assert np.abs(got - want).max() <= 0.6, np.abs(got - want).max()
