"""Block shading: discontinuity weights, tile classification, block vs per-pixel gathering."""

from __future__ import annotations

import numpy as np
import pytest

from app.passes.block import edge_weights
from conftest import TOP_DOWN, write_scene


def tiles_of(mask: np.ndarray, t: int) -> np.ndarray:
    h, w = mask.shape
    th, tw = -(-h // t), -(-w // t)
    pad = np.zeros((th * t, tw * t), bool)
    pad[:h, :w] = mask
    return pad.reshape(th, t, tw, t).any(axis=(1, 3))


def test_flat_plane_all_tiles_continuous(tmp_path, render):
    f = render(write_scene(tmp_path, TOP_DOWN), shading="block", tile=8)
    assert f.read("edge_weight")[..., 0].max() == 0.0
    tm = f.passes["block_gather"].tile_map()
    assert np.all(tm == 0), np.unique(tm)
    assert f.counters["edge_pixels"] == 0


@pytest.mark.parametrize("tile", [4, 8, 16])
def test_depth_step_marks_exactly_the_step_tiles(tmp_path, render, tile):
    body = TOP_DOWN + """
[[mesh]]
primitive = "box"
size = [1.5, 1.0, 8.0]
translate = [0.37, 0.5, 0.0]
albedo = [0.5, 0.5, 0.5]
"""
    f = render(write_scene(tmp_path, body), shading="block", tile=tile)
    s = f.settings
    pos = f.read("gbuf_position")
    nrm = f.read("gbuf_normal")[..., :3]
    gpu_w = f.read("edge_weight")[..., 0]
    want_w = edge_weights(pos, nrm, s.depth_threshold, s.normal_threshold, s.edge_threshold)
    assert np.allclose(gpu_w, want_w, atol=1e-4)
    edge = want_w > 0
    # the step: the box's long sides run along z through the whole image
    cols = np.nonzero(edge.any(axis=0))[0]
    assert edge.sum() > 0 and edge.any(axis=0).sum() < 0.4 * edge.shape[1]
    assert edge[:, cols].any(axis=1).all(), "the step crosses every row"
    tm = f.passes["block_gather"].tile_map()  # top row first, like the masks
    assert np.array_equal(tm == 1, tiles_of(edge, tile))
    # the edge-pixel list covers every edge pixel
    xy = f.passes["block_gather"].edge_pixel_list()
    listed = np.zeros_like(edge)
    listed[edge.shape[0] - 1 - xy[:, 1], xy[:, 0]] = True
    assert np.all(listed[edge])


def test_smooth_indirect_block_equals_pixel(tmp_path, render):
    """A wall lit only by a lit floor below the view (smooth indirect light): the modes agree
    within 2%. The wall fills the image: within half a tile of a silhouette the interpolation
    holds the nearest block's value (a known limit, see docs/block_shading.md)."""
    body = """
name = "floor-wall"
[camera]
position = [-1.0, 2.2, 0.0]
target = [2.0, 2.2, 0.0]
fov_y = 50.0
[[mesh]]
primitive = "plane"
size = [4.0, 4.0]
albedo = [0.8, 0.8, 0.8]
[[mesh]]
primitive = "plane"
size = [8.0, 12.0]
rotate_deg = [0.0, 0.0, 90.0]
translate = [2.0, 4.0, 0.0]
albedo = [0.5, 0.5, 0.5]
[sun]
direction = [0.0, 1.0, 0.0]
irradiance = [10.0, 10.0, 10.0]
"""
    path = write_scene(tmp_path, body)
    kw = dict(width=128, height=96, vpls=512, ao=False, edge_aa=False)
    p = render(path, shading="pixel", **kw)
    b = render(path, shading="block", tile=8, **kw)
    ref, img = p.read("e_indirect")[..., 0], b.read("e_indirect")[..., 0]
    pos = p.read("gbuf_position")
    wall = (pos[..., 3] > 0) & (pos[..., 0] > 1.99) & (pos[..., 1] > 0.8)
    assert wall.sum() > 2000
    rel = np.abs(img[wall] / ref[wall] - 1)
    assert rel.max() < 0.02, rel.max()


@pytest.mark.parametrize("tile", [4, 8, 16])
def test_every_pixel_written(render, tile):
    """The per-pixel target starts as NaN each frame; the resolved image has none left."""
    f = render("building", width=96, height=54, shading="block", tile=tile, vpls=64)
    e = f.read("e_indirect")
    assert np.isfinite(e).all()
    assert np.isfinite(f.hdr()).all()


@pytest.mark.parametrize("vpls", [64, 1100])  # 1100: past the uniform block, from a storage buffer
def test_edge_pixels_equal_per_pixel_mode(render, vpls):
    kw = dict(width=128, height=72, vpls=vpls)
    p = render("building", shading="pixel", **kw)
    b = render("building", shading="block", tile=8, **kw)
    edge = b.read("edge_weight")[..., 0] > 0
    assert edge.sum() > 100
    ref, img = p.read("e_indirect")[..., :3][edge], b.read("e_indirect")[..., :3][edge]
    assert np.all(np.abs(img - ref) <= 1e-4 * np.maximum(np.abs(ref), 1e-3))


def test_building_block_vs_pixel_rmse(render):
    """The issue's accuracy bar: relative RMSE of block vs pixel indirect irradiance under 5% on
    `building` at 256x144, and edge pixels within 1e-4."""
    kw = dict(width=256, height=144, vpls=256, ao=False, edge_aa=False)
    p = render("building", shading="pixel", **kw)
    b = render("building", shading="block", tile=8, **kw)
    ref, img = p.read("e_indirect")[..., :3], b.read("e_indirect")[..., :3]
    cover = p.read("gbuf_position")[..., 3] > 0
    rmse = float(np.sqrt(np.mean((img[cover] - ref[cover]) ** 2)) / np.sqrt(np.mean(ref[cover] ** 2)))
    assert rmse < 0.05, f"relative RMSE {rmse:.4f}"
    edge = b.read("edge_weight")[..., 0] > 0
    assert np.all(np.abs(img[edge] - ref[edge]) <= 1e-4 * np.maximum(np.abs(ref[edge]), 1e-3))


def _srgb_decode(u8):
    c = u8.astype(np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _srgb_encode(x):
    x = np.clip(x, 0, 1)
    return np.where(x <= 0.0031308, x * 12.92, 1.055 * x ** (1 / 2.4) - 0.055) * 255


def test_edge_aa_blends_edge_pixels_with_their_neighbours(tmp_path, render):
    body = TOP_DOWN + """
[[mesh]]
primitive = "box"
size = [1.5, 1.0, 8.0]
translate = [0.37, 0.5, 0.0]
albedo = [0.9, 0.2, 0.1]
"""
    path = write_scene(tmp_path, body)
    off = render(path, edge_aa=False, indirect=False, exposure=0.0)
    on = render(path, edge_aa=True, indirect=False, exposure=0.0)
    assert np.array_equal(off.hdr(), on.hdr())  # the HDR output is not blended
    w = on.read("edge_weight")[..., 0]
    m = _srgb_decode(off.image())
    pad = np.pad(m, ((1, 1), (1, 1), (0, 0)), mode="edge")
    nb = 0.25 * (pad[:-2, 1:-1] + pad[2:, 1:-1] + pad[1:-1, :-2] + pad[1:-1, 2:])
    want = _srgb_encode(m + (nb - m) * (0.5 * w)[..., None])
    got = on.image().astype(np.float64)
    assert (w > 0).sum() > 50
    assert np.abs(got - want).max() <= 2.0
    assert np.array_equal(got[w == 0], off.image()[w == 0].astype(np.float64))
    assert np.abs(got - off.image()).max() > 20  # something was blended at the step


def test_block_sky_agrees_with_per_pixel_sky(render):
    """Block mode shades the sky's dome lights per block too (the sun and spots stay per pixel in
    the direct pass): on `building` at 256x144 the direct irradiance is within 2% relative RMSE
    of the per-pixel dome lights (measured 0.35%), the pixels of the sky's list (the listed pixels,
    and where only the sky changes fast between blocks) are identical, and
    `block_sky` off leaves the direct pass exactly as in pixel mode. (Counting the dome twice, or
    not at all, would put the RMSE far over 2%.)"""
    kw = dict(width=256, height=144, vpls=64, ao=False, edge_aa=False)
    p = render("building", shading="pixel", **kw)
    b = render("building", shading="block", tile=8, **kw)
    off = render("building", shading="block", tile=8, block_sky=False, **kw)
    cover = p.read("gbuf_position")[..., 3] > 0
    ref, img = p.read("e_direct")[..., :3], b.read("e_direct")[..., :3]
    assert np.isfinite(img).all()
    rmse = float(np.sqrt(np.mean((img[cover] - ref[cover]) ** 2)) / np.sqrt(np.mean(ref[cover] ** 2)))
    print(f"direct irradiance, dome lights per block vs per pixel: relative RMSE {rmse:.4f}")
    assert 0 < rmse < 0.02, rmse
    mode = b.read("pixel_mode")[..., 0]
    listed = mode > 0.25  # 1: everything per pixel, 0.5: the sky per pixel
    assert listed.sum() == b.counters["sky_pixels"] and (mode == 0.5).sum() > 0
    assert np.all(np.abs(img[listed] - ref[listed]) <= 1e-4 * np.maximum(np.abs(ref[listed]), 1e-3))
    assert np.array_equal(off.read("e_direct"), p.read("e_direct"))


def test_block_sky_every_pixel_written(render):
    """A NaN in the direct target would survive into the image: none with the sky per block."""
    for tile in (4, 16):
        f = render("cave", width=96, height=54, shading="block", tile=tile, vpls=64)
        assert np.isfinite(f.read("e_direct")).all() and np.isfinite(f.hdr()).all()


def test_gather_points_per_invocation_do_not_change_block_mode(render):
    """The block samples, the listed pixels and their dome lights are gathered `gather_points` per
    invocation: 1, 3 and 8 give the same indirect and direct irradiance (list tails included)."""
    kw = dict(width=103, height=59, vpls=64, shading="block", tile=8)
    ref = render("building", gather_points=1, **kw)
    e_ind, e_dir = ref.read("e_indirect"), ref.read("e_direct")
    n, n_sky = ref.counters["edge_pixels"], ref.counters["sky_pixels"]
    assert n % 8 and n % 3 and n_sky % 8 and n_sky % 3  # both lists end in a partial batch
    for g in (3, 8):
        f = render("building", gather_points=g, **kw)
        assert np.allclose(f.read("e_indirect"), e_ind, rtol=1e-5, atol=1e-7), f"gather_points={g}"
        assert np.allclose(f.read("e_direct"), e_dir, rtol=1e-5, atol=1e-7), f"gather_points={g}"
