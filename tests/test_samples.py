"""capture --samples N: frames averaged over sub-pixel offsets, VPL sets and turned dome
lights. One sample is the plain frame; the offsets move the image by what they say; a turned
dome keeps the sky's irradiance; the average's VPL noise falls; the display shows the average.
(Against Mitsuba: tests/test_reference.py::test_samples_against_mitsuba.)"""

from __future__ import annotations

import math

import numpy as np
import pytest

from app import images
from app.accumulate import R2, jitter
from app.camera import View
from app.capture import render_samples
from app.lights import dome_lights
from app.scene import Sky


def test_one_sample_is_the_plain_frame(render):
    plain = render("cornell", width=64, height=48).hdr()
    f = render("cornell", frames=0, width=64, height=48)
    assert np.array_equal(render_samples(f, 1), plain)


def test_jitter_moves_the_image_by_that_many_pixels():
    bounds = (np.array([-1.0, -1, -1]), np.array([1.0, 1, 1]))
    p = np.array([[0.3, 0.2, 0.1], [-0.5, 0.4, -0.2]])
    base = View([0, 0, 5], [0, 0, 0], [0, 1, 0], 40, 4 / 3, bounds).project(p, 128, 96)
    moved = View([0, 0, 5], [0, 0, 0], [0, 1, 0], 40, 4 / 3, bounds,
                 jitter_ndc=(2 * 0.25 / 128, 2 * -0.4 / 96)).project(p, 128, 96)
    assert np.allclose(moved - base, [[0.25, 0.4]] * 2)  # NDC y is up, pixel rows go down


def test_offsets_average_to_the_pixel_centre():
    """Any odd number of samples has its offsets' mean exactly at the pixel's centre (the average
    image is not shifted), an even number within 0.5 / N; and the first 2K + 1 are 2K + 1
    consecutive points of the R2 sequence, so they spread over the pixel as well as any."""
    for n in range(1, 130):
        j = np.array([jitter(i) for i in range(n)])
        assert np.all(np.abs(j) <= 0.5)
        bound = 1e-12 if n % 2 else 0.5 / n
        assert np.all(np.abs(j.mean(axis=0)) <= bound), (n, j.mean(axis=0))
    k = np.arange(-8, 9)
    lattice = (0.5 + k[:, None] * np.array(R2)) % 1.0 - 0.5
    got = np.array([jitter(i) for i in range(17)])
    rows = lambda a: a[np.lexsort(a.T[::-1])]  # the points as (u, v) pairs, not each axis sorted alone
    assert np.allclose(rows(got), rows(lattice))
    for axis in (0, 1):  # 17 points: each quarter of the pixel holds 3 to 6 of them
        counts = np.histogram(got[:, axis], bins=4, range=(-0.5, 0.5))[0]
        assert counts.min() >= 3 and counts.max() <= 6, counts


@pytest.mark.parametrize("phi0", [0.0, 0.3, 2.0])
def test_turned_dome_keeps_the_sky_irradiance(phi0):
    sky = Sky(np.array([0.2, 0.3, 0.4]), None, 1.0, 16, True)
    lights = dome_lights(sky, 16, phi0)
    e = sum(L.irradiance * L.direction[1] for L in lights)
    assert np.allclose(e, math.pi * sky.radiance, rtol=1e-9)
    if phi0:
        assert not np.allclose(lights[0].direction, dome_lights(sky, 16)[0].direction)


def test_average_has_less_vpl_noise(render):
    """Two averages of 16 samples from different VPL seeds differ less than two single frames do
    (the indirect light: pixel shading, no obscurance)."""
    kw = dict(width=64, height=48, shading="pixel", ao=False, vpls=64)
    single = [render("cornell", vpl_seed=s, **kw).hdr().astype(np.float64) for s in (0, 1000)]
    avg = [render_samples(render("cornell", frames=0, vpl_seed=s, **kw), 16).astype(np.float64) for s in (0, 1000)]

    def rms(a, b):
        return float(np.sqrt(np.mean((a - b) ** 2)) / np.mean(b))

    r_single, r_avg = rms(*single), rms(*avg)
    assert r_avg < 0.5 * r_single, (r_single, r_avg)


def test_display_shows_the_average(render):
    f = render("cornell", frames=0, width=64, height=48)
    mean = render_samples(f, 4)
    assert np.array_equal(f.hdr(), mean)  # the radiance target holds the average too
    want = images.display(mean, f.passes["tonemap"].exposure_scale)
    assert np.abs(f.image().astype(int) - want.astype(int)).max() <= 1


def test_accumulator_is_the_running_mean_and_reset_starts_a_new_one(render):
    """app/accumulate.Accumulator (accumulate.comp; the viewer refines a still view with it): after n
    samples it holds their mean, and reset() (the view moved) starts a new mean, so that the
    moved view's first sample is shown alone, not mixed with the old view's mean."""
    from app.accumulate import Accumulator, set_sample

    f = render("cornell", frames=0, width=64, height=48, shading="pixel", vpls=16, ao=False)
    acc = Accumulator(f)
    try:
        samples = []
        for i in range(3):
            set_sample(f, i)
            f.render()
            samples.append(f.hdr().astype(np.float64))
            acc.add(f)
        assert np.abs(samples[1] - samples[0]).max() > 1e-3  # the samples differ
        assert np.allclose(acc.mean(), np.mean(samples, axis=0), rtol=1e-5, atol=1e-6)
        acc.reset()
        set_sample(f, 3)
        f.render()
        acc.add(f)
        assert np.allclose(acc.mean(), f.hdr(), rtol=1e-6, atol=1e-7)
    finally:
        set_sample(f, 0)
        acc.release()


def test_mean_of_samples_of_a_uniformly_lit_plane_is_its_radiance(tmp_path, render):
    """capture --samples N divides the sum by N: a plane that fills the view under a sun, direct
    light only, has the same radiance albedo/pi E n.l in every sample (the offsets move the image,
    not the light), so the mean of 5 samples is that radiance (within 2e-3: a few pixels' shadow
    lookups differ by 4e-4; one sample too many or too few would be 17% or 25% off)."""
    from conftest import TOP_DOWN, write_scene

    f = render(write_scene(tmp_path, TOP_DOWN), frames=0, width=64, height=48, indirect=False, ao=False)
    sun = np.array([0.2, 1.0, 0.1])
    want = 0.5 / math.pi * 2.0 * sun[1] / np.linalg.norm(sun)
    mean = render_samples(f, 5)
    assert np.allclose(mean, want, rtol=2e-3), (mean.min(), mean.max(), want)


def _show_as_it_was(frame, radiance, exposure_scale=None) -> None:
    """accumulate.show as it was before it took ev= and edge_aa=: the viewer's display to match."""
    import dataclasses

    base, own = frame.settings, frame.tex["radiance"]
    try:
        frame.tex["radiance"] = radiance
        ev = base.exposure if exposure_scale is None else math.log2(max(exposure_scale, 1e-30))
        frame.settings = dataclasses.replace(base, edge_aa=False, exposure=ev)
        frame.passes["tonemap"].execute()
    finally:
        frame.tex["radiance"], frame.settings = own, base


@pytest.mark.parametrize("edge_aa", [True, False])
def test_accumulate_show_as_the_viewer_calls_it_shows_what_it_showed(render, edge_aa):
    """accumulate.show(frame, mean, exposure_scale), as the viewer and render_samples call it,
    shows the mean as it did before ev= and edge_aa= were added (bit for bit; no edge AA whatever
    the settings say), and leaves the frame's radiance and settings as they were."""
    from app.accumulate import Accumulator, set_sample, show

    f = render("cornell", frames=0, width=64, height=48, edge_aa=edge_aa)
    acc = Accumulator(f)
    own, settings = f.tex["radiance"], f.settings
    try:
        for i in range(2):
            set_sample(f, i)
            f.render()
            acc.add(f)
        for args in ((acc.tex, f.passes["tonemap"].exposure_scale), (acc.tex,), (acc.tex, 0.25)):
            _show_as_it_was(f, *args)
            want = f.image()
            f.render()
            show(f, *args)
            np.testing.assert_array_equal(f.image(), want)
            assert f.tex["radiance"] is own and f.settings == settings
    finally:
        set_sample(f, 0)
        acc.release()
