"""Linear radiance files: OpenEXR, Radiance RGBE and .npy written and read back; `--hdr` formats
on the command line; environment maps from .exr files."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import OpenEXR
import pytest

from app import ROOT, images
from app.cli import main
from conftest import TOP_DOWN, write_scene


def _radiance(h=24, w=40, seed=1) -> np.ndarray:
    """Values over many octaves (1e-4 .. 1e3), a black pixel and a row that marks the top."""
    rng = np.random.default_rng(seed)
    img = (10.0 ** rng.uniform(-4, 3, (h, w, 3))).astype(np.float32)
    img[0] = [5.0, 0.5, 0.05]
    img[-1, -1] = 0.0
    return img


def test_exr_round_trip_is_exact(tmp_path):
    img = _radiance()
    images.write_radiance(tmp_path / "a.exr", img)
    back = images.read_radiance(tmp_path / "a.exr")
    assert back.dtype == np.float32 and back.shape == img.shape
    assert np.array_equal(back, img)  # 32-bit float channels, lossless ZIP
    with OpenEXR.File(str(tmp_path / "a.exr"), separate_channels=True) as f:  # what other tools see
        ch = f.channels()
        assert sorted(ch) == ["B", "G", "R"]
        assert np.array_equal(ch["R"].pixels[0], img[0, :, 0])  # top row first, R is red


def test_rgbe_round_trip_keeps_8_bits_of_mantissa(tmp_path):
    img = _radiance()
    images.write_radiance(tmp_path / "a.hdr", img)
    back = images.read_radiance(tmp_path / "a.hdr")
    assert back.shape == img.shape
    mx, mx_back = img.max(axis=2), back.max(axis=2)
    lit = mx > 0
    assert np.all(np.abs(mx_back[lit] - mx[lit]) / mx[lit] < 2.0 ** -7)  # the shared exponent's channel
    assert np.all(np.abs(back - img) <= mx[..., None] * 2.0 ** -7)  # the others relative to it
    assert np.all(back[-1, -1] == 0)
    assert np.allclose(back[0, 0], [5.0, 0.5, 0.05], rtol=0.02, atol=5.0 * 2 ** -7)


def test_rgbe_round_trip_keeps_the_mean(tmp_path):
    """A truncated mantissa is read at its level's centre, as Radiance reads it: the mean comes
    back within 0.1% in every channel (read at the level's floor: 0.5% dark, and 2.4% in a
    channel a fifth of the others, whose mantissas are small)."""
    rng = np.random.default_rng(3)
    img = (10.0 ** rng.uniform(-1, 1, (128, 128, 3))).astype(np.float32)
    img[..., 2] *= 0.2
    images.write_radiance(tmp_path / "a.hdr", img)
    back = images.read_radiance(tmp_path / "a.hdr")
    assert np.allclose(back.mean(axis=(0, 1)) / img.mean(axis=(0, 1)), 1.0, atol=1e-3)


def test_rgbe_radiance_beyond_its_range_is_its_largest_not_black(tmp_path):
    """A pixel at 2^127 or more (float32 goes to 3.4e38, +inf beyond) needs an exponent byte over
    255: it was written wrapped round to 0, black (an emitter of 3e38 W/sr/m^2 captured as a black
    .hdr). It is written at RGBE's largest value, its channels' ratios kept; an infinite channel at
    the largest, the finite ones beside it at their level 0; a pixel below the limit as before."""
    from app.errors import NonFiniteRadiance

    img = np.array([[[3e38, 1e38, 1e36], [np.inf, 2.0, np.inf], [2.0 ** 127, 0.0, 0.0], [1.0, 0.5, -1.0]]], np.float32)
    with pytest.warns(NonFiniteRadiance, match="^1 of its 4 pixels is infinite, written at RGBE's largest"):
        images.write_radiance(tmp_path / "a.hdr", img)
    back = images.read_radiance(tmp_path / "a.hdr")
    largest = 255.5 * 2.0 ** 119  # mantissa 255 at exponent byte 255, read at its level's centre
    assert back[0, :3].max(axis=1) == pytest.approx([largest] * 3, rel=1e-6)
    assert back[0, 0] == pytest.approx([largest, largest / 3, largest / 300], rel=2.0 ** -7, abs=2.0 ** 119)
    assert back[0, 1, 0] == back[0, 1, 2] and back[0, 1, 1] == 0.5 * 2.0 ** 119
    assert back[0, 3].tolist() == [128.5 / 128, 64.5 / 128, 0.5 / 128]  # (a negative value at level 0)


def test_a_float64_pixel_beyond_float32_keeps_its_ratios_in_rgbe(tmp_path):
    """write_radiance cast to float32 first: a float64 pixel (1e39, 1e38, 1e37) became (inf, 1e38,
    1e37), written as (largest, 0, 0); now as a float32 pixel beyond RGBE's range is, its channels'
    ratios kept, and as write_rgbe writes it (and without the cast's overflow RuntimeWarning)."""
    import warnings

    img = np.array([[[1e39, 1e38, 1e37], [1.0, 0.5, 0.25]]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        images.write_radiance(tmp_path / "a.hdr", img)
    back = images.read_radiance(tmp_path / "a.hdr").astype(np.float64)
    largest = 255.5 * 2.0 ** 119
    assert back[0, 0] == pytest.approx([largest, largest / 10, largest / 100], rel=2.0 ** -7, abs=2.0 ** 119)
    images.write_rgbe(tmp_path / "b.hdr", img)
    assert (tmp_path / "a.hdr").read_bytes() == (tmp_path / "b.hdr").read_bytes()


def test_rgbe_every_float32_beyond_its_range_is_its_largest(tmp_path):
    """Scaled down to RGBE's largest, a pixel's brightest channel could round up to 2^127 itself
    (1.7177806e38 did: one float32 in seven above 2^127), whose exponent byte wraps round: it was
    written black still. Every float32 from 2^127 to float32's largest is written at the largest."""
    bits = np.linspace(np.float32(2.0 ** 127).view(np.uint32), np.finfo(np.float32).max.view(np.uint32), 4096)
    v = bits.astype(np.uint32).view(np.float32).reshape(64, 64)
    img = np.stack([v, v * np.float32(0.5), np.zeros_like(v)], axis=-1)
    images.write_radiance(tmp_path / "a.hdr", img)
    back = images.read_radiance(tmp_path / "a.hdr").astype(np.float64)
    assert np.all(back[..., 0] == 255.5 * 2.0 ** 119)  # (mantissa 255 at exponent byte 255)
    assert np.all(np.abs(back[..., 1] / back[..., 0] - 0.5) < 2.0 ** -7)


@pytest.mark.parametrize("shape, nan, said", [((2, 2), 1, "1 of its 4 pixels is NaN"),
                                               ((2, 2), 2, "2 of its 4 pixels are NaN"),
                                               ((1, 1), 1, "its one pixel is NaN")])
def test_the_nan_pixels_rgbe_refuses_are_counted_in_their_number(tmp_path, shape, nan, said):
    """The refusal said '1 of its 4 pixels are NaN'."""
    from app.errors import UnwritableOutput

    img = np.ones((*shape, 3), np.float32)
    img.reshape(-1, 3)[:nan, 1] = np.nan
    with pytest.raises(UnwritableOutput, match=f"^{said}, which RGBE cannot hold"):
        images.write_rgbe(tmp_path / "a.hdr", img)


def test_rgbe_refuses_nan_naming_the_output(tmp_path):
    """NaN (a scene's values overflowing float32 on the GPU made it: inf x 0) has no RGBE: it was
    written black without a word. Refused in one line that names the output and the count, nothing
    written; the formats that hold NaN keep it."""
    from app import outputs
    from app.errors import NonFiniteRadiance, UserError

    img = np.ones((2, 2, 3), np.float32)
    img[1, 0, 2] = np.nan
    with pytest.raises(UserError, match=r"^--hdr .*a\.hdr: 1 of its 4 pixels is NaN, which RGBE cannot hold"):
        with outputs.Outputs() as outs, outs.writing(tmp_path / "a.hdr", "--hdr") as tmp:
            images.write_radiance(tmp, img)
    assert list(tmp_path.iterdir()) == []
    with pytest.warns(NonFiniteRadiance, match="^1 of its 4 pixels is NaN or infinite, kept in the file"):
        images.write_radiance(tmp_path / "a.pfm", img)
    assert np.isnan(images.read_radiance(tmp_path / "a.pfm")[1, 0, 2])


def test_nan_or_inf_pixels_kept_in_a_file_are_said_once_per_output(tmp_path):
    """NaN or inf pixels that .npy, .exr and .pfm keep, a multi-layer EXR's too, and the +inf RGBE
    writes at its largest, were written without a word, though a rendered frame with any has gone
    wrong somewhere. One line each: the output, how many pixels, what became of them; for the
    files of a sequence's flag (--hdr f_0000.exr, f_0001.exr) once, for the first; none for a
    finite image, nor for a float64 value that float32 holds."""
    import warnings

    from app import outputs
    from app.errors import NonFiniteRadiance

    img = np.ones((3, 4, 3), np.float32)
    img[0, 0, 1], img[2, 3] = np.nan, np.inf
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        with outputs.Outputs() as outs:
            for k in range(2):
                for suffix in (".npy", ".exr", ".pfm"):
                    with outs.writing(tmp_path / f"f_{k}{suffix}", f"--{suffix[1:]}") as tmp:
                        images.write_radiance(tmp, img)
            with outs.writing(tmp_path / "a.exr", "--aovs") as tmp:
                images.write_exr_layers(tmp, {"": np.ones((3, 4, 3)), "depth": np.where(img[..., 0] > 1, np.nan, 1.0),
                                              "normal": np.full((3, 4, 3), 1e39)})
            with outs.writing(tmp_path / "b.hdr", "--hdr") as tmp:
                images.write_radiance(tmp, np.where(np.isnan(img), 0.0, img))
            with outs.writing(tmp_path / "c.exr", "--out") as tmp:
                images.write_radiance(tmp, np.full((3, 4, 3), 1e38))
    lines = [str(w.message) for w in said]
    assert all(w.category is NonFiniteRadiance for w in said)
    kept = "NaN or infinite, kept in the file: a rendered frame should have none (a bad scene value or a pass bug)"
    assert lines == [f"--npy {tmp_path / 'f_0.npy'}: 2 of its 12 pixels are {kept}",
                     f"--exr {tmp_path / 'f_0.exr'}: 2 of its 12 pixels are {kept}",
                     f"--pfm {tmp_path / 'f_0.pfm'}: 2 of its 12 pixels are {kept}",
                     f"--aovs {tmp_path / 'a.exr'}: 12 of its 12 pixels are NaN or infinite (layers depth, normal), "
                     "kept in the file: a rendered frame should have none (a bad scene value or a pass bug)",
                     f"--hdr {tmp_path / 'b.hdr'}: 1 of its 12 pixels is infinite, written at RGBE's largest (-inf as "
                     "0): a rendered frame should have none (a bad scene value or a pass bug)"]
    assert np.isnan(images.read_radiance(tmp_path / "f_1.exr")[0, 0, 1])


def test_exr_from_other_tools_half_floats_and_grey(tmp_path):
    """Half-float R, G, B in separate channels (as most tools write), and a luminance-only file."""
    img = _radiance(seed=2).astype(np.float16)
    chans = {c: img[..., i].copy() for i, c in enumerate("RGB")}
    chans["A"] = np.ones(img.shape[:2], np.float16)
    hdr = {"compression": OpenEXR.PIZ_COMPRESSION, "type": OpenEXR.scanlineimage}
    OpenEXR.File(hdr, chans).write(str(tmp_path / "half.exr"))
    assert np.array_equal(images.read_radiance(tmp_path / "half.exr"), img.astype(np.float32))
    OpenEXR.File(hdr, {"Y": img[..., 1].copy()}).write(str(tmp_path / "grey.exr"))
    grey = images.read_radiance(tmp_path / "grey.exr")
    assert np.array_equal(grey, np.repeat(img[..., 1:2].astype(np.float32), 3, axis=2))
    OpenEXR.File(hdr, {"Z": img[..., 0].copy()}).write(str(tmp_path / "depth.exr"))
    with pytest.raises(ValueError, match="no R, G, B"):
        images.read_radiance(tmp_path / "depth.exr")
    (tmp_path / "bad.exr").write_bytes(b"not an exr")
    with pytest.raises(ValueError, match="OpenEXR"):
        images.read_radiance(tmp_path / "bad.exr")


def test_compare_reads_exr_and_refuses_exr_against_png(tmp_path, capsys):
    img = _radiance()
    images.write_radiance(tmp_path / "a.exr", img * 1.1)
    images.write_radiance(tmp_path / "b.hdr", img)
    images.write_png(tmp_path / "c.png", np.zeros((24, 40, 3), np.uint8))
    assert main(["compare", str(tmp_path / "a.exr"), str(tmp_path / "b.hdr")]) == 0
    out = capsys.readouterr().out
    ratio = float(next(line for line in out.splitlines() if line.startswith("mean ratio G")).split()[-1])
    assert ratio == pytest.approx(1.1, rel=0.01)
    assert main(["compare", str(tmp_path / "a.exr"), str(tmp_path / "c.png")]) == 2
    assert "HDR" in capsys.readouterr().err


@pytest.mark.parametrize("suffix", [".exr", ".pfm"])
def test_capture_hdr_formats_agree(tmp_path, render, capsys, suffix):
    """`capture --hdr F.exr` (or F.pfm: once refused, "written as .npy, .exr or .hdr") holds the
    frame's linear radiance, the same as `--hdr F.npy`, and nothing else is left beside it; an
    unknown suffix is refused before anything is rendered or written, naming the formats."""
    scene = write_scene(tmp_path, TOP_DOWN)
    size = ["--width", "64", "--height", "48"]
    r = subprocess.run([sys.executable, "-m", "app", "capture", str(scene), "--out", str(tmp_path / "o.png"),
                        "--hdr", str(tmp_path / f"o{suffix}"), *size], capture_output=True, text=True, timeout=300,
                       cwd=ROOT)
    assert r.returncode == 0, r.stderr
    hdr = images.read_radiance(tmp_path / f"o{suffix}")
    ref = render(scene, width=64, height=48).hdr()
    assert hdr.shape == (48, 64, 3)
    assert np.allclose(hdr, ref, rtol=1e-5, atol=1e-7), np.abs(hdr - ref).max()
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([f"o{suffix}", "o.png", "scene.toml"])
    assert main(["capture", str(scene), "--out", str(tmp_path / "p.png"), "--hdr", str(tmp_path / "p.tiff"),
                 *size]) == 2
    assert ".npy, .exr, .hdr or .pfm, not .tiff" in capsys.readouterr().err
    assert not (tmp_path / "p.png").exists() and not (tmp_path / "p.tiff").exists()


def test_envmap_from_exr_matches_rgbe(tmp_path):
    """An equirectangular .exr sky loads as the same radiance as that sky in RGBE (to RGBE's precision)."""
    from app.scene import load_scene

    env = np.ones((16, 32, 3), np.float32) * np.linspace(0.1, 2.0, 16, dtype=np.float32)[:, None, None]
    images.write_radiance(tmp_path / "sky.exr", env)
    images.write_radiance(tmp_path / "sky.hdr", env)
    skies = {}
    for ext in ("exr", "hdr"):
        p = write_scene(tmp_path, TOP_DOWN + f'\n[sky]\nenvmap = "sky.{ext}"\n', f"s_{ext}.toml")
        skies[ext] = load_scene(p).sky.envmap
    assert np.array_equal(skies["exr"], env)
    assert np.allclose(skies["hdr"], env, rtol=2.0 ** -7)


def test_large_envmap_dome_lights_match_the_full_resolution_sum():
    """A 2048 x 1024 map (a sky with a small bright sun) is summed over 4 x 4 blocks before its
    pixels go to their nearest dome direction: against every pixel assigned at full resolution
    (each light along its cell's irradiance vector), the horizontal irradiance within 0.5%, and
    the brightest light within 0.5 degrees of the full-resolution one for K = 32."""
    from app.lights import dome_directions, dome_lights
    from app.scene import Sky, envmap_directions

    rng = np.random.default_rng(0)
    env = (rng.random((1024, 2048, 3)) * 0.2).astype(np.float32)
    env[200:206, 900:906] = 5000.0
    pix, dw = envmap_directions(1024, 2048)
    flat, keep = pix.reshape(-1, 3), pix.reshape(-1, 3)[:, 1] > 0
    contrib = (env.astype(np.float64) * dw[..., None]).reshape(-1, 3)[:, 0]
    exact = float(np.sum(contrib[keep] * flat[keep, 1]))  # the map's horizontal irradiance (red)
    for k in (32, 256):
        dirs = dome_directions(k, True)
        vec = np.zeros((k, 3))  # each cell's irradiance vector (red), every pixel at full resolution
        for s in range(0, len(flat), 1 << 18):
            owner = np.argmax(flat[s:s + (1 << 18)] @ dirs.T, axis=1)
            kk = keep[s:s + (1 << 18)]
            for a in range(3):
                vec[:, a] += np.bincount(owner[kk], weights=(contrib * flat[:, a])[s:s + (1 << 18)][kk], minlength=k)
        full = vec[:, 1].sum()  # sum over cells of (up . dir)(V . dir) = up . V
        lights = dome_lights(Sky(None, env, 1.0, k, True), k)
        got = sum(L.irradiance[0] * L.direction[1] for L in lights)
        assert got == pytest.approx(full, rel=0.005), k
        assert got == pytest.approx(exact, rel=0.005), k
        if k == 32:
            sun = max(lights, key=lambda L: L.irradiance[0])
            want = vec[int(np.argmax(np.linalg.norm(vec, axis=1)))]
            assert math.degrees(math.acos(min(1.0, float(sun.direction @ want / np.linalg.norm(want))))) < 0.5


AOV_SCENE = """
name = "aovs"
[camera]
position = [0.0, 2.5, 3.5]
target = [0.0, 0.3, 0.0]
fov_y = 50.0
[[mesh]]
primitive = "plane"
size = [6.0, 6.0]
albedo = [0.6, 0.5, 0.4]
[[mesh]]
primitive = "box"
size = [0.6, 0.6, 0.6]
translate = [-0.8, 0.3, 0.0]
albedo = [0.3, 0.3, 0.3]
emission = [2.0, 1.0, 0.5]
[[mesh]]
primitive = "plane"
size = [1.0, 1.0]
rotate_deg = [80.0, 0.0, 0.0]
translate = [0.6, 0.6, 1.2]
transmittance = [0.4, 0.8, 0.9]
[[mesh]]
primitive = "box"
size = [0.5, 1.0, 0.5]
translate = [0.7, 0.5, -0.5]
albedo = [0.8, 0.8, 0.8]
[sun]
direction = [0.3, 1.0, 0.4]
irradiance = [3.0, 3.0, 3.0]
[sky]
radiance = [0.05, 0.06, 0.08]
dome_lights = 8
"""


def test_aovs_are_the_buffers_the_composite_combines(tmp_path):
    """`capture --aovs F.exr`: a multi-layer EXR whose default RGB is the --hdr radiance, and
    whose layers give it back through the composite's formula, radiance = (albedo / pi (direct +
    obscurance occlusion indirect) + emission) glass, on every pixel with a surface; the surfaces
    facing up (+Y normals) lie at the floor's and the boxes' heights."""
    scene = write_scene(tmp_path, AOV_SCENE)
    size = ["--width", "96", "--height", "72", "--vpls", "64", "--rsm-size", "64", "--shadow-size", "512"]
    assert main(["capture", str(scene), "--out", str(tmp_path / "o.png"), "--hdr", str(tmp_path / "o.exr"),
                 "--aovs", str(tmp_path / "aov.exr"), *size]) == 0
    ch = images.read_exr_channels(tmp_path / "aov.exr")

    def layer(name, comps="RGB"):
        return np.stack([ch[f"{name}.{c}" if name else c] for c in comps], axis=-1).astype(np.float64)

    rad = layer("")
    assert np.array_equal(rad.astype(np.float32), images.read_radiance(tmp_path / "o.exr"))
    assert {"emission.R", "glass.R", "depth.Z", "mask.Y", "normal.X", "position.Z", "per_pixel.Y"} <= set(ch)
    mask = ch["mask.Y"] > 0
    assert 0.5 < mask.mean() < 1.0
    want = (layer("albedo") / math.pi * (layer("direct") + (ch["obscurance.Y"] * ch["occlusion.Y"])[..., None]
                                         * layer("indirect")) + layer("emission")) * layer("glass")
    err = np.abs(want - rad)[mask].max() / rad[mask].max()
    assert err < 1e-5, err
    assert np.any(layer("indirect")[mask] > 0) and np.any(ch["obscurance.Y"][mask] < 0.99)
    assert np.any(layer("glass")[mask] < 0.9) and np.any(layer("emission")[mask] > 0.5)
    up = mask & (np.abs(ch["normal.Y"] - 1.0) < 1e-4)  # the floor and the boxes' tops
    heights = ch["position.Y"][up]
    assert up.mean() > 0.3 and np.mean(np.abs(heights) < 1e-4) > 0.8
    assert np.min(np.abs(heights[:, None] - np.array([0.0, 0.6, 1.0])), axis=1).max() < 1e-4
    assert np.all(ch["depth.Z"][mask] > 0) and np.all(ch["depth.Z"][~mask] == 0)


@pytest.mark.parametrize("sky", [True, False])
@pytest.mark.parametrize("indirect, ao", [(True, True), (True, False), (False, False)])
def test_composite_of_what_the_frame_has(indirect, ao, sky, tmp_path, render):
    """The composite leaves out what the frame lacks (composite.frag's defines: no indirect light,
    no obscurance, no sky) and gives the formula all the same on every pixel: radiance =
    (albedo / pi (direct + A occlusion indirect) + emission) glass, the sky's radiance x glass
    where no surface (black without a sky)."""
    body = AOV_SCENE if sky else AOV_SCENE[:AOV_SCENE.index("[sky]")]
    f = render(write_scene(tmp_path, body), width=64, height=48, vpls=64, rsm_size=64, shadow_size=512,
               indirect=indirect, ao=ao)
    rd = lambda name: f.read(name).astype(np.float64)  # noqa: E731
    alb, e = rd("gbuf_albedo"), rd("e_direct")[..., :3]
    if indirect:
        a = rd("obscurance_final")[..., :1] if ao else 1.0
        e = e + a * alb[..., 3:4] * rd("e_indirect")[..., :3]
    mask = rd("gbuf_position")[..., 3] > 0
    sky_rad = np.array([0.05, 0.06, 0.08]) if sky else np.zeros(3)
    want = np.where(mask[..., None], alb[..., :3] / math.pi * e + rd("gbuf_emission")[..., :3], sky_rad)
    glass = rd("view_glass")[..., :3]
    want = want * glass
    got = f.hdr()
    assert 0.5 < mask.mean() < 1.0 and np.any(glass[mask] < 0.9) and np.any(rd("gbuf_emission")[mask] > 0.5)
    assert np.allclose(got, want, rtol=1e-5, atol=1e-7), np.abs(got - want).max()


@pytest.mark.parametrize("mode", [["--shading", "pixel"], ["--no-indirect"], ["--shading", "pixel", "--no-edge-aa"], []])
def test_aovs_per_pixel_says_how_each_pixel_was_shaded(mode, tmp_path):
    """The per_pixel layer: 1 shaded per pixel, 0 interpolated, 0.5 interpolated with the sky per
    pixel, -1 no surface. In pixel shading (and without indirect light) every surface pixel is
    shaded per pixel: it read 0, "interpolated", everywhere, the block pass's unwritten map. The
    edge weights are there in every mode (without edge AA in pixel mode they were all 0: not made)."""
    out = tmp_path / "aov.exr"
    assert main(["capture", "cornell", "--out", str(tmp_path / "o.png"), "--aovs", str(out),
                 "--width", "64", "--height", "48", "--vpls", "16", *mode]) == 0
    ch = images.read_exr_channels(out)
    mask, per_pixel = ch["mask.Y"] > 0, ch["per_pixel.Y"]
    assert 0.5 < mask.mean() and np.all(per_pixel[~mask] == -1)
    assert 0.05 < np.mean(ch["edge_weight.Y"][mask] > 0) < 0.9  # cornell's walls meet, its boxes stand out
    if mode:
        assert np.all(per_pixel[mask] == 1)
    else:  # block shading: some pixels interpolated, the edges per pixel (most, at 64x48)
        assert set(np.unique(per_pixel[mask])) <= {0.0, 0.5, 1.0}
        assert np.any(per_pixel[mask] == 0) and np.any(per_pixel[mask] == 1)


def test_aovs_of_a_plane_at_a_known_distance(tmp_path):
    """A plane 6 m under a camera looking straight down (image right = +x, up = -z): every pixel's
    depth is 6 m (along the view axis: the distance to the eye is up to 6.9 m in the corners),
    its position the ray's point on the plane (top row first), its normal world +Y. A scene
    without emitters or glass has the emission (0) and glass (1) layers all the same (they were
    left out: the formula and a dataset's reader met a KeyError on such scenes), and the
    formula holds with them."""
    scene = write_scene(tmp_path, TOP_DOWN)
    w, h = 64, 48
    assert main(["capture", str(scene), "--out", str(tmp_path / "o.png"), "--aovs", str(tmp_path / "a.exr"),
                 "--width", str(w), "--height", str(h)]) == 0
    ch = images.read_exr_channels(tmp_path / "a.exr")
    assert all(ch[k].dtype == np.float32 and ch[k].shape == (h, w) for k in ch)
    assert np.all(ch["mask.Y"] == 1)
    np.testing.assert_allclose(ch["depth.Z"], 6.0, atol=2e-3)
    t = math.tan(math.radians(20.0))
    x = ((np.arange(w) + 0.5) / w * 2 - 1) * t * w / h * 6.0
    z = -(1 - (np.arange(h) + 0.5) / h * 2) * t * 6.0
    np.testing.assert_allclose(ch["position.X"], np.broadcast_to(x, (h, w)), atol=2e-3)
    np.testing.assert_allclose(ch["position.Z"], np.broadcast_to(z[:, None], (h, w)), atol=2e-3)
    np.testing.assert_allclose(ch["position.Y"], 0.0, atol=1e-5)
    np.testing.assert_allclose(np.stack([ch[f"normal.{c}"] for c in "XYZ"], -1), np.broadcast_to([0, 1, 0], (h, w, 3)),
                               atol=1e-6)
    assert all(np.all(ch[f"emission.{c}"] == 0) and np.all(ch[f"glass.{c}"] == 1) for c in "RGB")

    def layer(name):
        return np.stack([ch[f"{name}.{c}" if name else c] for c in "RGB"], axis=-1).astype(np.float64)

    want = (layer("albedo") / math.pi * (layer("direct") + (ch["obscurance.Y"] * ch["occlusion.Y"])[..., None]
                                         * layer("indirect")) + layer("emission")) * layer("glass")
    assert np.abs(want - layer("")).max() < 1e-5 * layer("").max()


@pytest.mark.parametrize("argv, words", [
    (["--aovs", "AOV.png"], "multi-layer OpenEXR"),
    (["--aovs", "AOV.exr", "--samples", "2"], "not with --samples"),
    (["--aovs", "AOV.exr", "--frames", "3"], "frame-number pattern"),
])
def test_bad_aovs_are_refused(argv, words, tmp_path, capsys):
    scene = write_scene(tmp_path, TOP_DOWN)
    argv = [str(tmp_path / a) if a.startswith("AOV") else a for a in argv]
    out = tmp_path / "o.png"
    assert main(["capture", str(scene), "--out", str(out), "--width", "32", "--height", "24", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err
    assert not out.exists() and not any(tmp_path.glob("AOV*"))


def test_a_file_that_is_no_npy_is_not_taken_for_a_pickle(tmp_path, capsys):
    """A .npy that is not one (text, a truncated download) said 'This file contains pickled
    (object) data. If you trust the file you can load it unsafely using the `allow_pickle=`
    keyword argument': the wrong cause, and advice to load it unsafely. Now: no NumPy header."""
    (tmp_path / "a.npy").write_text("junk\n")
    np.save(tmp_path / "b.npy", np.ones((4, 4, 3), np.float32))
    assert main(["compare", str(tmp_path / "a.npy"), str(tmp_path / "b.npy")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "a.npy: not a .npy file" in err[0] and "pickle" not in err[0], err


def test_npy_that_the_disk_cannot_take_says_why(tmp_path):
    """`reference cornell --out r.npy` (and capture --hdr r.npy) on a full disk said 'cannot write
    (12288 requested and 992 written)': numpy's fwrite() count, no reason. Here a file size
    limit (RLIMIT_FSIZE, its signal ignored) stops the write part way as a full disk does."""
    resource = pytest.importorskip("resource")
    import signal

    old_sig = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    old_lim = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (4096, old_lim[1]))
    try:
        with pytest.raises(OSError) as exc:
            images.write_npy(tmp_path / "r.npy", np.ones((64, 64, 3), np.float32))
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, old_lim)
        signal.signal(signal.SIGXFSZ, old_sig)
    assert exc.value.errno is not None and exc.value.strerror, exc.value
    assert list(tmp_path.iterdir()) == []


def test_write_png_rounds_floats_to_the_nearest_level(tmp_path):
    """images.write_png quantises a float image in [0, 1] to round(255 x), clipped: values a
    hundredth of a level under and over each half-level land on either side of it (truncation
    would put both on the lower level), and out-of-range values clip to 0 and 255."""
    from PIL import Image

    k = np.arange(255, dtype=np.float64)
    x = np.concatenate([(k + 0.49) / 255, (k + 0.51) / 255, [-0.2, 0.0, 1.0, 1.3]])
    img = np.repeat(x.reshape(1, -1, 1), 3, axis=2).astype(np.float32)
    images.write_png(tmp_path / "q.png", img)
    got = np.asarray(Image.open(tmp_path / "q.png"))[0, :, 0]
    want = np.concatenate([k, k + 1, [0, 0, 255, 255]]).astype(np.uint8)
    np.testing.assert_array_equal(got, want)
