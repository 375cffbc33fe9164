"""Portable Float Map (.pfm) radiance: written and read back, both byte orders, the bottom row
stored first, grey "Pf", malformed files refused in one line; as a sky, a `compare` input, a
map dropped on the viewer (`capture --hdr F.pfm`: tests/test_images.py)."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from app import images
from app.cli import main
from app.scene import load_scene
from conftest import TOP_DOWN, write_scene
from test_images import _radiance


def _pfm(img: np.ndarray, big_endian: bool = False, scale: float = 1.0) -> bytes:
    """A .pfm built here, by the format's description (not by images.write_pfm): "PF" or "Pf",
    "W H", the scale (its sign the byte order), rows bottom first."""
    grey = img.ndim == 2
    h, w = img.shape[:2]
    head = f"{'Pf' if grey else 'PF'}\n{w} {h}\n{scale if big_endian else -scale}\n".encode()
    return head + np.ascontiguousarray(img[::-1], ">f4" if big_endian else "<f4").tobytes()


def test_pfm_round_trip_is_exact_and_stores_the_bottom_row_first(tmp_path):
    img = _radiance()
    images.write_radiance(tmp_path / "a.pfm", img)
    data = (tmp_path / "a.pfm").read_bytes()
    head = b"PF\n40 24\n-1.0\n"
    assert data.startswith(head) and len(data) == len(head) + img.size * 4
    stored = np.frombuffer(data, "<f4", offset=len(head)).reshape(img.shape)
    assert np.array_equal(stored[-1], img[0]) and np.array_equal(stored[0], img[-1])  # as other tools read it
    back = images.read_radiance(tmp_path / "a.pfm")
    assert back.dtype == np.float32 and back.shape == img.shape
    assert np.array_equal(back, img)


@pytest.mark.parametrize("big_endian", [False, True])
def test_pfm_of_either_byte_order_is_read_top_row_first(tmp_path, big_endian):
    """A file whose stored last row (the image's top) differs from the rest: read as the first
    row, in either byte order; the scale's magnitude (here 4) is not applied."""
    img = np.full((4, 8, 3), 0.25, np.float32)
    img[0] = [1.0, 2.0, 3.0]
    img[2, 5] = [7.5, 0.125, 1e-5]
    (tmp_path / "a.pfm").write_bytes(_pfm(img, big_endian, scale=4.0))
    assert np.array_equal(images.read_radiance(tmp_path / "a.pfm"), img)


def test_grey_pfm_is_three_equal_channels_as_pillow_reads_it(tmp_path):
    """A "Pf" file (one channel): each value in R, G and B, as an OpenEXR's Y alone is; the same
    values and orientation as Pillow's reader (which reads only this kind), and Pillow's own
    writing read back."""
    grey = _radiance(seed=2)[..., 1]
    (tmp_path / "g.pfm").write_bytes(_pfm(grey, big_endian=True))
    back = images.read_radiance(tmp_path / "g.pfm")
    assert back.shape == grey.shape + (3,)
    assert all(np.array_equal(back[..., i], grey) for i in range(3))
    with Image.open(tmp_path / "g.pfm") as im:
        assert np.array_equal(np.asarray(im), grey)
    Image.fromarray(grey, "F").save(tmp_path / "pillow.pfm")
    assert np.array_equal(images.read_radiance(tmp_path / "pillow.pfm")[..., 2], grey)


def test_one_channel_written_as_a_grey_pfm_that_pillow_reads(tmp_path):
    """write_pfm of (H, W) or (H, W, 1) writes a grey "Pf" (it wrote a "PF" header over one
    channel's bytes: a file a third as long as its header says); 2 channels are refused."""
    grey = _radiance(seed=3)[..., 0]
    for i, img in enumerate((grey, grey[..., None])):
        images.write_pfm(tmp_path / f"g{i}.pfm", img)
        assert (tmp_path / f"g{i}.pfm").read_bytes().startswith(b"Pf\n")
        with Image.open(tmp_path / f"g{i}.pfm") as im:
            assert np.array_equal(np.asarray(im), grey)
        assert np.array_equal(images.read_radiance(tmp_path / f"g{i}.pfm")[..., 1], grey)
    with pytest.raises(ValueError, match="1 or 3 channels"):
        images.write_pfm(tmp_path / "two.pfm", np.zeros((2, 2, 2)))


def test_pfm_whose_header_lines_end_in_crlf_is_read_right(tmp_path):
    """A header written in Windows text mode ("PF\\r\\n4 2\\r\\n-1\\r\\n", the pixels binary): the
    "\\n" after the scale's "\\r" is no pixel byte (the file is one byte longer than the pixels
    take); it was read as the first, every value shifted a byte: garbage, without a word."""
    img = _radiance(seed=3)
    for big_endian in (False, True):
        lf = _pfm(img, big_endian)
        head = lf[:len(lf) - img.size * 4]
        (tmp_path / "w.pfm").write_bytes(head.replace(b"\n", b"\r\n") + lf[len(head):])
        assert np.array_equal(images.read_radiance(tmp_path / "w.pfm"), img)


GOOD = _pfm(np.ones((2, 4, 3), np.float32))
BAD_PFM = {
    "magic": (b"P6\n4 2\n255\n" + bytes(24), "no PF or Pf header"),
    "magic_only": (b"PF", "truncated or malformed header"),
    "no_space": (b"PFX4 2 -1.0\n" + bytes(96), "no PF or Pf header"),
    "header_cut": (b"PF\n4 2", "truncated or malformed header"),
    "size_word": (b"PF\nfour 2\n-1.0\n" + bytes(96), "malformed size four x 2"),
    "negative_size": (b"PF\n-4 2\n-1.0\n" + bytes(96), "malformed size -4 x 2"),
    "zero_size": (b"PF\n0 2\n-1.0\n", "resolution 0x2 is outside 1..32768"),
    "huge_size": (b"PF\n40000 20000\n-1.0\n" + bytes(96), "resolution 40000x20000 is outside 1..32768"),
    "scale_zero": (b"PF\n4 2\n0.0\n" + bytes(96), "malformed scale '0.0'"),
    "scale_word": (b"PF\n4 2\nlittle\n" + bytes(96), "malformed scale 'little'"),
    "scale_nan": (b"PF\n4 2\nnan\n" + bytes(96), "malformed scale 'nan'"),
    "pixels_cut": (GOOD[:-4], "truncated pixel data (92 bytes for 4x2 pixels x 3 channels, 96 needed)"),
    "grey_cut": (b"Pf\n4 2\n-1.0\n" + bytes(31), "truncated pixel data (31 bytes for 4x2 pixels x 1 channel, 32"),
}


@pytest.mark.parametrize("case", sorted(BAD_PFM))
def test_malformed_pfm_is_refused_in_one_line(tmp_path, capsys, case):
    """Each said as such, at `compare` (exit 2, one line naming the file) and as a [sky] envmap."""
    data, words = BAD_PFM[case]
    (tmp_path / "bad.pfm").write_bytes(data)
    (tmp_path / "good.pfm").write_bytes(GOOD)
    assert main(["compare", str(tmp_path / "bad.pfm"), str(tmp_path / "good.pfm")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bad.pfm: " in err[0] and words in err[0], err
    scene = write_scene(tmp_path, TOP_DOWN + '\n[sky]\nenvmap = "bad.pfm"\n')
    assert main(["info", str(scene)]) == 2
    err = [e for e in capsys.readouterr().err.strip().splitlines() if not e.startswith("warning:")]
    assert len(err) == 1 and "sky.envmap" in err[0] and words in err[0], err


@pytest.mark.parametrize("value, words", [(np.nan, "has 1 NaN values"), (-0.5, "has 1 negative values, down to -0.5"),
                                          (np.inf, "has 1 infinite values")])
def test_pfm_sky_of_nan_or_negative_radiance_is_refused(tmp_path, capsys, value, words):
    """As an .npy or .exr sky of such values is (scene.read_envmap): one line, exit 2."""
    env = np.ones((2, 4, 3), np.float32)
    env[1, 2, 0] = value
    (tmp_path / "e.pfm").write_bytes(_pfm(env))
    assert main(["info", str(write_scene(tmp_path, TOP_DOWN + '\n[sky]\nenvmap = "e.pfm"\n'))]) == 2
    err = [e for e in capsys.readouterr().err.strip().splitlines() if not e.startswith("warning:")]
    assert len(err) == 1 and "sky.envmap" in err[0] and f"e.pfm: {words}" in err[0], err


def test_pfm_sky_is_the_same_as_that_sky_in_npy(tmp_path):
    """An equirectangular .pfm (either byte order) lights the scene with the very radiance of
    the same data as .npy: the same map, top row up; a grey "Pf" sky is that map's grey in 3."""
    rng = np.random.default_rng(4)
    env = rng.uniform(0.0, 3.0, (8, 16, 3)).astype(np.float32)
    env[0] = [9.0, 8.0, 7.0]  # the zenith row
    np.save(tmp_path / "sky.npy", env)
    (tmp_path / "sky.pfm").write_bytes(_pfm(env))
    (tmp_path / "big.pfm").write_bytes(_pfm(env, big_endian=True))
    (tmp_path / "grey.pfm").write_bytes(_pfm(env[..., 1]))
    skies = {}
    for name in ("sky.npy", "sky.pfm", "big.pfm", "grey.pfm"):
        p = write_scene(tmp_path, TOP_DOWN + f'\n[sky]\nenvmap = "{name}"\n', f"s_{name[:-4]}_{name[-3:]}.toml")
        skies[name] = load_scene(p).sky.envmap
    assert np.array_equal(skies["sky.npy"], env)
    assert np.array_equal(skies["sky.pfm"], skies["sky.npy"])
    assert np.array_equal(skies["big.pfm"], skies["sky.npy"])
    assert np.array_equal(skies["grey.pfm"], np.repeat(env[..., 1:2], 3, axis=2))


def test_compare_reads_pfm_and_refuses_pfm_against_png(tmp_path, capsys):
    img = _radiance()
    images.write_radiance(tmp_path / "a.pfm", img * 1.1)
    np.save(tmp_path / "b.npy", img)
    images.write_png(tmp_path / "c.png", np.zeros(img.shape, np.uint8))
    assert main(["compare", str(tmp_path / "a.pfm"), str(tmp_path / "b.npy")]) == 0
    out = capsys.readouterr().out
    ratio = float(next(line for line in out.splitlines() if line.startswith("mean ratio G")).split()[-1])
    assert ratio == pytest.approx(1.1, rel=1e-6)
    assert main(["compare", str(tmp_path / "a.pfm"), str(tmp_path / "c.png")]) == 2
    assert "HDR" in capsys.readouterr().err


def test_pfm_dropped_on_the_viewer_becomes_the_sky():
    """The viewer takes a dropped .pfm for a sky (load_sky, read as scene.read_envmap reads it),
    as a .hdr or .exr, not for a scene to open ("unknown scene type")."""
    from app.viewer import Viewer

    class Stub:
        def __init__(self):
            self.calls = []
            self.sky_load = None

        def load_sky(self, path):
            self.calls.append(("sky", path))

        def open_scene(self, path):
            self.calls.append(("scene", path))

    for name in ("probe.pfm", "probe.PFM", "probe.exr"):
        stub = Stub()
        Viewer.on_drop(stub, None, [name])
        assert stub.calls == [("sky", name)]


def test_pfm_that_the_disk_cannot_take_leaves_nothing(tmp_path):
    """A write stopped part way (a file size limit, as a full disk does) is an OSError, and no
    partial .pfm (nor its temporary) is left."""
    resource = pytest.importorskip("resource")
    import signal

    old_sig = signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    old_lim = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (4096, old_lim[1]))
    try:
        with pytest.raises(OSError):
            images.write_radiance(tmp_path / "r.pfm", np.ones((64, 64, 3), np.float32))
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, old_lim)
        signal.signal(signal.SIGXFSZ, old_sig)
    assert list(tmp_path.iterdir()) == []
