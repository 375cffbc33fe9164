"""Block shading: discontinuity weights, tile classification, block vs per-pixel gathering."""

from __future__ import annotations

import numpy as np
import pytest

from app.images import LUMA_709
from app.passes.block import edge_weights
from conftest import PLANE_AND_BOX, TOP_DOWN, camera_toml, vpl_sum, write_scene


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


# A wall lit only by a lit floor below the view (smooth indirect light), the wall filling the image.
SMOOTH_WALL = """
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


def test_smooth_indirect_block_equals_pixel(tmp_path, render):
    """A wall lit only by a lit floor below the view (smooth indirect light): the modes agree
    within 2%. The wall fills the image: within half a tile of a silhouette the interpolation
    holds the nearest block's value (a known limit, see docs/block_shading.md)."""
    path = write_scene(tmp_path, SMOOTH_WALL)
    kw = dict(width=128, height=96, vpls=512, ao=False, edge_aa=False)
    p = render(path, shading="pixel", **kw)
    b = render(path, shading="block", tile=8, **kw)
    ref, img = p.read("e_indirect")[..., 0], b.read("e_indirect")[..., 0]
    pos = p.read("gbuf_position")
    wall = (pos[..., 3] > 0) & (pos[..., 0] > 1.99) & (pos[..., 1] > 0.8)
    assert wall.sum() > 2000
    rel = np.abs(img[wall] / ref[wall] - 1)
    assert rel.max() < 0.02, rel.max()


def test_a_frame_one_tile_wide_interpolates_its_blocks(tmp_path, render):
    """One column of tiles: the 4 blocks a pixel interpolates are its column's two, each twice
    (include/block.glsl clamps them into the image), their irradiance too. The smooth wall's
    pixels are interpolated and within 3% of the per-pixel light (2% at 128 x 96 in 8-pixel
    tiles). Looking down at the wall's foot (an edge tile at the crease), the tiles beside it
    weigh the duplicated blocks by tent weights: a block's irradiance read from past the image
    (0) made them steep, and their wall pixels were shaded one by one."""
    kw = dict(width=16, height=96, vpls=256, ao=False, edge_aa=False)
    path = write_scene(tmp_path, SMOOTH_WALL)
    p = render(path, shading="pixel", **kw)
    b = render(path, shading="block", tile=16, **kw)
    assert b.passes["block_gather"].tiles == (1, 6)
    ref, img = p.read("e_indirect")[..., 0], b.read("e_indirect")[..., 0]
    assert (p.read("gbuf_position")[..., 3] > 0).all() and ref.min() > 0
    assert (b.read("pixel_mode")[..., 0] == 0).mean() > 0.9
    rel = np.abs(img / ref - 1)
    assert rel.max() < 0.03, rel.max()
    down = SMOOTH_WALL.replace("target = [2.0, 2.2, 0.0]", "target = [2.0, 1.2, 0.0]")
    f = render(write_scene(tmp_path, down), shading="block", tile=16, **kw)
    assert (f.passes["block_gather"].tile_map() == 1).sum() == 1  # the crease's tile
    wall = f.read("gbuf_position")[..., 0] > 1.99
    assert (f.read("pixel_mode")[..., 0][wall] == 0).mean() > 0.95  # all but the crease's edge pixels


def test_partial_border_tiles_interpolate_from_their_samples_real_position(tmp_path, render):
    """136 x 40 in 16-pixel tiles: the last column and row of tiles are 8 pixels, and their block
    average (tile_classify.comp) sits at the centre of those 8, not at the full tile's centre
    past the border. Interpolating as if it did put the wrong slope between the last two samples
    (4.2% off the per-pixel light here, halving with the view's angle instead of falling to a
    quarter); from the samples' real positions the smooth wall is within 1.5% (0.7%)."""
    path = write_scene(tmp_path, SMOOTH_WALL.replace("fov_y = 50.0", "fov_y = 12.0"))
    kw = dict(width=136, height=40, vpls=256, ao=False, edge_aa=False)
    p = render(path, shading="pixel", **kw)
    b = render(path, shading="block", tile=16, **kw)
    assert b.passes["block_gather"].tiles == (9, 3)
    ref, img = p.read("e_indirect")[..., 0], b.read("e_indirect")[..., 0]
    assert (p.read("gbuf_position")[..., 3] > 0).all() and ref.min() > 0
    assert (b.read("pixel_mode")[..., 0] == 0).all()
    rel = np.abs(img / ref - 1)
    assert rel.max() < 0.015, rel.max()


@pytest.mark.parametrize("tile", [4, 8, 16])
def test_every_pixel_written(render, tile):
    """The per-pixel target starts as NaN each frame; the resolved image has none left."""
    f = render("building", width=96, height=54, shading="block", tile=tile, vpls=64)
    e = f.read("e_indirect")
    assert np.isfinite(e).all()
    assert np.isfinite(f.hdr()).all()


# The shadow map size of the two tests below, which read what the VPLs light (e_indirect,
# edge_weight, the G-buffer) alone: the shadow maps light e_direct, and building's e_indirect and
# edge_weight at 256 texels are those at the default 1024 bit for bit (pixel and block, 64 to
# 1100 VPLs); its 1024-texel map was half of each frame's time.
INDIRECT_SHADOW_SIZE = 256


@pytest.mark.parametrize("vpls", [64, 1100])  # 1100: past the uniform block, from a storage buffer
def test_edge_pixels_equal_per_pixel_mode(render, vpls):
    kw = dict(width=128, height=72, vpls=vpls, shadow_size=INDIRECT_SHADOW_SIZE)
    p = render("building", shading="pixel", **kw)
    b = render("building", shading="block", tile=8, **kw)
    edge = b.read("edge_weight")[..., 0] > 0
    assert edge.sum() > 100
    ref, img = p.read("e_indirect")[..., :3][edge], b.read("e_indirect")[..., :3][edge]
    assert np.all(np.abs(img - ref) <= 1e-4 * np.maximum(np.abs(ref), 1e-3))


def test_building_block_vs_pixel_rmse(render):
    """The issue's accuracy bar: relative RMSE of block vs pixel indirect irradiance under 5% on
    `building` at 256x144, and edge pixels within 1e-4."""
    kw = dict(width=256, height=144, vpls=256, ao=False, edge_aa=False, shadow_size=INDIRECT_SHADOW_SIZE)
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


def _box(size, translate, albedo=(0.9, 0.2, 0.1), rotate=(0.0, 0.0, 0.0)) -> str:
    return (f'[[mesh]]\nprimitive = "box"\nsize = {list(size)}\ntranslate = {list(translate)}\n'
            f'rotate_deg = {list(rotate)}\nalbedo = {list(albedo)}\n')


# Over TOP_DOWN's floor: a ramp at 25 degrees that dips into it (a shallow crease: 1 - cos 25 is
# 0.31 of normal_threshold, a weight between edge_threshold and 1) and a box turned 4 degrees,
# whose long sides cross the image almost along its rows (so they cross each of the weight passes'
# 8-row regions' first rows somewhere: a window off by a row shows there).
CREASE_AND_SLANTED_STEP = """
[[mesh]]
primitive = "plane"
size = [3.0, 2.0]
rotate_deg = [25.0, 0.0, 0.0]
translate = [-0.4, 0.4, -0.6]
albedo = [0.5, 0.8, 0.3]
""" + _box([6.0, 0.6, 0.8], [0.3, 0.3, 1.1], rotate=[0.0, 4.0, 0.0])


@pytest.mark.parametrize("meshes", [_box([1.5, 1.0, 8.0], [0.37, 0.5, 0.0]), _box([8.0, 1.0, 1.5], [0.0, 0.5, 0.37]),
                                    CREASE_AND_SLANTED_STEP], ids=["down", "across", "crease"])
def test_edge_aa_blends_edge_pixels_with_their_neighbours(tmp_path, render, meshes):
    """The step runs down the image, then across it: all four neighbours count; and weights under
    1 (the crease) blend by half of what they are."""
    body = TOP_DOWN + meshes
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


# numpy twins of the block-shading shaders (tile_classify.comp, block_gather.comp, pixel_list.comp
# with include/block.glsl), on arrays in GL order (row 0 at the bottom)


def _classify(pos, nrm, edge, t):
    """Per tile: (sample position, w: -1 block average, 1 + the sample pixel's x + 32 y in the tile, 0 none;
    sample normal, w: 0 continuous, 0.5 edge with a sample, 1 edge, -1 empty)."""
    h, w = pos.shape[:2]
    th, tw = -(-h // t), -(-w // t)
    tp, tn = np.zeros((th, tw, 4)), np.zeros((th, tw, 4))
    c = (np.arange(t) + 0.5 - 0.5 * t) ** 2
    key = c[:, None] + c[None, :]  # (y, x) in the tile: squared distance to its centre
    for ty in range(th):
        for tx in range(tw):
            P = pos[ty * t:(ty + 1) * t, tx * t:(tx + 1) * t]
            cover = P[..., 3] > 0
            if not cover.any():
                tn[ty, tx, 3] = -1.0
                continue
            e = edge[ty * t:(ty + 1) * t, tx * t:(tx + 1) * t] > 0
            if not (e & cover).any():
                s = nrm[ty * t:(ty + 1) * t, tx * t:(tx + 1) * t][cover].sum(axis=0)
                tp[ty, tx] = [*P[cover][:, :3].mean(axis=0), -1.0]
                tn[ty, tx] = [*(s / np.linalg.norm(s)), 0.0]
                continue
            k = np.where(cover & ~e, key[:P.shape[0], :P.shape[1]], np.inf)
            if not np.isfinite(k).any():
                tn[ty, tx, 3] = 1.0
                continue
            ly, lx = np.unravel_index(np.argmin(k), k.shape)  # the first of equals, row by row
            n = nrm[ty * t + ly, tx * t + lx]
            tp[ty, tx] = [*P[ly, lx, :3], 1 + lx + 32 * ly]
            tn[ty, tx] = [*(n / np.linalg.norm(n)), 0.5]
    return tp, tn


def _interpolate(pos, nrm, edge, tp, tn, irr, t, depth_threshold, refine, min_weight):
    """pixel_list.comp: (mode: 1 per pixel, 0 interpolated, -1 empty; the interpolated irradiance)."""
    h, w = pos.shape[:2]
    tiles = np.array(tp.shape[1::-1])  # (x, y)
    cy, cx = np.mgrid[0:h, 0:w]
    c = np.stack([cx, cy], axis=-1)
    f = (c + 0.5) / t - 0.5
    b0 = np.clip(np.floor(f).astype(int), 0, np.maximum(tiles - 2, 0))
    p, n = pos.astype(np.float64), nrm[..., :3].astype(np.float64)
    ok, s, bs, regular = [], [], [], np.ones((h, w), bool)
    for off in ((0, 0), (1, 0), (0, 1), (1, 1)):
        b = np.minimum(b0 + off, tiles - 1)
        bp, bn, e = tp[b[..., 1], b[..., 0]], tn[b[..., 1], b[..., 0]], irr[b[..., 1], b[..., 0], :3]
        usable = (bn[..., 3] >= 0) & (bn[..., 3] <= 0.75)
        on_plane = np.abs(np.sum((p[..., :3] - bp[..., :3]) * bn[..., :3], axis=-1)) < depth_threshold * p[..., 3]
        ok.append(usable & (np.sum(n * bn[..., :3], axis=-1) >= 0.97) & on_plane)
        k = bp[..., 3:4] - 1.0
        ly = np.floor(k / 32.0)
        average = 0.5 * (b * t + np.minimum((b + 1) * t, (w, h)))  # the tile's part inside the image
        s.append(np.where(k < 0, average, b * t + np.concatenate([k - 32.0 * ly, ly], axis=-1) + 0.5))
        bs.append(e)
        regular &= ok[-1] & (bn[..., 3] == 0)
    d = s[3] - s[0]  # 0 in a single row or column of tiles (its blocks twice)
    tt = (d >= 0.5) * (c + 0.5 - s[0]) / np.maximum(d, 1.0)
    bilinear = [(1 - tt[..., 0]) * (1 - tt[..., 1]), tt[..., 0] * (1 - tt[..., 1]), (1 - tt[..., 0]) * tt[..., 1],
                tt[..., 0] * tt[..., 1]]
    tent = [np.where(ok[k], np.prod(np.maximum(1 - np.abs(c + 0.5 - s[k]) / t, 0), axis=-1), 0) for k in range(4)]
    wts = [np.where(regular, bilinear[k], tent[k]) for k in range(4)]
    total = np.where(regular, 1.0, sum(tent))
    e = sum(wts[k][..., None] * bs[k] for k in range(4))
    lo = np.min([np.where(wts[k] != 0, bs[k] @ LUMA_709, 1e30) for k in range(4)], axis=0)
    hi = np.max([np.where(wts[k] != 0, bs[k] @ LUMA_709, 0.0) for k in range(4)], axis=0)
    steep = (refine > 0) & (hi > lo * (1 + refine) + 1e-20)
    per_pixel = (edge > 0) | (total < min_weight) | steep
    mode = np.where(p[..., 3] <= 0, -1.0, np.where(per_pixel, 1.0, 0.0))
    return mode, e / np.where(total > 0, total, 1.0)[..., None]


def _blocks_scene(tmp_path):
    """A box on a floor seen at an angle: edges in every direction."""
    body = 'name = "blocks"\n' + camera_toml([2.5, 2.2, 3.0], [0.0, 0.3, 0.0], 50.0) + PLANE_AND_BOX.replace(
        "size = [4.0, 4.0]", "size = [30.0, 30.0]").replace("translate = [0.0, 0.4, 0.0]",
                                                          "translate = [0.0, 0.4, 0.0]\nrotate_deg = [0.0, 30.0, 0.0]")
    return write_scene(tmp_path, body)


@pytest.mark.parametrize("tile", [4, 16])
def test_edge_weights_of_both_passes_match_numpy(tmp_path, render, tile):
    """The weights come from discontinuity.comp without block mode (for edge AA) and from the
    tile classification's own dispatch in block mode (tile_classify.comp): both equal the numpy
    twin, and each other, at a size with partial tiles and regions (T = 8 in the test below)."""
    path = _blocks_scene(tmp_path)
    kw = dict(width=124, height=90, vpls=64, ao=False)
    b = render(path, shading="block", tile=tile, **kw)
    p = render(path, shading="pixel", **kw)
    s = b.settings
    gl = lambda f, name: f.read(name)[::-1].astype(np.float64)  # noqa: E731
    pos, nrm = gl(b, "gbuf_position"), gl(b, "gbuf_normal")[..., :3]
    want = edge_weights(pos, nrm, s.depth_threshold, s.normal_threshold, s.edge_threshold)
    got_b, got_p = gl(b, "edge_weight")[..., 0], gl(p, "edge_weight")[..., 0]
    assert (want > 0).sum() > 100
    assert np.allclose(got_b, want, atol=1e-4) and np.array_equal(got_b, got_p)


@pytest.mark.parametrize("shading", ["pixel", "block"])
def test_weights_under_one_and_a_slanted_step_match_numpy(tmp_path, render, shading):
    """Weights between edge_threshold and 1 (a shallow crease), not only the 1 of the steps and
    right-angle creases above, and a step that runs almost along the rows (it passes through the
    first row of every 8-row region of the weight passes): discontinuity.comp (pixel mode, for edge
    AA) and tile_classify.comp (block mode) equal the numpy twin, and in block mode the edge tiles
    are the tiles with any weight."""
    f = render(write_scene(tmp_path, TOP_DOWN + CREASE_AND_SLANTED_STEP), shading=shading, tile=8, vpls=16, ao=False)
    s = f.settings
    pos, nrm = f.read("gbuf_position").astype(np.float64), f.read("gbuf_normal")[..., :3].astype(np.float64)
    want = edge_weights(pos, nrm, s.depth_threshold, s.normal_threshold, s.edge_threshold)
    assert ((want > 0) & (want < 0.9)).sum() > 50 and (want == 1).sum() > 500
    got = f.read("edge_weight")[..., 0]
    assert np.abs(got - want).max() < 1e-4, np.abs(got - want).max()
    if shading == "block":  # a tile whose only edge pixels have weights under 1 is an edge tile too
        assert np.array_equal(f.passes["block_gather"].tile_map() == 1, tiles_of(want > 0, 8))


def _slab_scene(tmp_path):
    """A low slab seen from straight above: its top is parallel to the floor and 0.3 m over it
    (the floor pixels beside it lie behind the top's plane, which the blocks' plane test must
    tell from in front of it), under a sun and a sky."""
    return write_scene(tmp_path, TOP_DOWN + _box([1.6, 0.3, 1.6], [0.2, 0.15, 0.1]) + PLANE_AND_BOX[
        PLANE_AND_BOX.index("[sky]"):], "slab.toml")


@pytest.mark.parametrize("scene", [_blocks_scene, _slab_scene], ids=["box", "slab"])
def test_block_passes_match_numpy(tmp_path, render, scene):
    """Each block-mode pass against its numpy twin on a box on a floor seen at an angle (edges in
    every direction), and on a slab seen from above, at a size that is not a multiple of the tile
    (partial tiles at the image's right and top): edge weights, tile classification and samples,
    the block gather, the choice of the per-pixel pixels, the interpolation between blocks, and the
    listed pixels' gather."""
    from app.passes.block import MIN_BLOCK_WEIGHT

    t = 8
    f = render(scene(tmp_path), width=124, height=90, shading="block", tile=t, vpls=64,
               block_sky=False, ao=False)
    s = f.settings
    gl = lambda name: f.read(name)[::-1].astype(np.float64)  # noqa: E731
    pos, nrm, edge = gl("gbuf_position"), gl("gbuf_normal")[..., :3], gl("edge_weight")[..., 0]
    # the discontinuity weights (tile_classify.comp's dispatch in block mode)
    want_w = edge_weights(pos, nrm, s.depth_threshold, s.normal_threshold, s.edge_threshold)
    assert np.allclose(edge, want_w, atol=1e-4) and (edge > 0).sum() > 100
    # tile_classify.comp (partial tiles included)
    tp, tn = gl("tile_position"), gl("tile_normal")
    wtp, wtn = _classify(pos, nrm, edge, t)
    assert tp.shape == (12, 16, 4)
    assert np.array_equal(tn[..., 3], wtn[..., 3]) and set(np.unique(tn[..., 3])) >= {0.0, 0.5}
    assert np.allclose(tn[..., :3], wtn[..., :3], atol=1e-4)
    assert np.array_equal(tp[..., 3], wtp[..., 3]) and np.allclose(tp[..., :3], wtp[..., :3], atol=1e-4)
    # block_gather.comp: the full VPL sum at each tile's sample
    vpls = f.passes["vpl"].vpls
    sampled = (tn[..., 3] >= 0) & (tn[..., 3] <= 0.75)
    irr = gl("block_irradiance")
    want_irr = vpl_sum(tp[sampled][:, :3], tn[sampled][:, :3], vpls, s.vpl_eps, s.vpl_area_clamp)
    assert np.allclose(irr[sampled][:, :3], want_irr, rtol=1e-3, atol=1e-4 * want_irr.max())
    assert np.array_equal(irr[..., 3], sampled.astype(float))
    # pixel_list.comp: which pixels are listed, and the interpolated ones' irradiance
    mode, interp = _interpolate(pos, nrm, edge, tp, tn, irr, t, s.depth_threshold, s.block_refine, MIN_BLOCK_WEIGHT)
    got_mode = gl("pixel_mode")[..., 0]
    assert (got_mode != mode).sum() <= 5, (got_mode != mode).sum()  # (llvmpipe: none; float ties at the thresholds)
    assert (mode == 0).mean() > 0.5 and (mode == 1).sum() > 100
    e = gl("e_indirect")[..., :3]
    both = (mode == 0) & (got_mode == 0)
    assert np.allclose(e[both], interp[both], rtol=1e-4, atol=1e-6 * interp.max())
    # pixel_gather.comp: the listed pixels' full VPL sum
    listed = got_mode == 1
    want_px = vpl_sum(pos[listed][:, :3], nrm[listed], vpls, s.vpl_eps, s.vpl_area_clamp)
    assert np.allclose(e[listed], want_px, rtol=1e-3, atol=1e-4 * want_px.max())


def test_block_sky_interpolation_matches_numpy(tmp_path, render):
    """block_sky: pixel_list.comp interpolates the blocks' dome-light irradiance into e_direct with
    the weights of the indirect light, normalised by their sum (the tent weights beside the box do
    not sum to 1). A sky without a sun, so that e_direct is the dome lights alone: at the pixels
    whose dome light is interpolated (mode 0) it equals the numpy twin's interpolation of
    block_sky."""
    from app.passes.block import MIN_BLOCK_WEIGHT

    t = 8
    path = _blocks_scene(tmp_path)
    body = path.read_text()
    sun = '[sun]\ndirection = [0.4, 1.0, 0.3]\nirradiance = [3.0, 3.0, 3.0]\n'
    assert body.count(sun) == 1
    path.write_text(body.replace(sun, "").replace("dome_lights = 4", "dome_lights = 16"))
    f = render(path, width=124, height=90, shading="block", tile=t, vpls=16, ao=False)
    s = f.settings
    gl = lambda name: f.read(name)[::-1].astype(np.float64)  # noqa: E731
    pos, nrm, edge = gl("gbuf_position"), gl("gbuf_normal")[..., :3], gl("edge_weight")[..., 0]
    tp, tn, sky = gl("tile_position"), gl("tile_normal"), gl("block_sky")
    _, interp = _interpolate(pos, nrm, edge, tp, tn, sky, t, s.depth_threshold, s.block_refine, MIN_BLOCK_WEIGHT)
    mode = gl("pixel_mode")[..., 0]
    both = mode == 0  # the indirect light and the dome lights interpolated
    assert both.mean() > 0.5
    e = gl("e_direct")[..., :3]
    assert np.allclose(e[both], interp[both], rtol=1e-4, atol=1e-6 * interp.max())


def test_a_tile_without_a_sample_is_told_from_one_sampled_at_its_first_pixel(ctx):
    """tile_classify.comp on a made-up G-buffer of three 8 x 8 tiles: an edge tile whose only
    non-edge pixel, its sample, is its pixel (0, 0), an empty tile and an edge tile without a
    sample. tile_position's w was the sample pixel's x + 32 y: 0 for the first as for the other
    two (xyz 0), so the buffer view could not blank the tiles without a sample (shown
    (65, 0, 127), a purple beside a NaN's magenta, on `building`) without blanking it; w is now
    1 + x + 32 y, 0 only where there is no sample, and the view blanks those."""
    from types import SimpleNamespace

    from app.passes.base import target
    from app.passes.block import edge_thresholds
    from app.settings import Settings
    from app.shaders import ShaderLibrary
    from app.viewer import BufferView, view_spec

    pos, nrm = np.zeros((8, 24, 4), np.float32), np.zeros((8, 24, 4), np.float32)
    for x, y in ((0, 0), (1, 0), (0, 1)):  # (1, 0) and (0, 1) border empty pixels: edges
        pos[y, x], nrm[y, x] = (1.0 + x, 2.0 + y, 3.0, 2.0), (0.0, 0.0, 1.0, 0.0)
    pos[3, 19], nrm[3, 19] = (4.0, 5.0, 6.0, 2.0), (0.0, 0.0, 1.0, 0.0)  # a lone pixel: an edge
    prog = ShaderLibrary(ctx).compute("tile_classify.comp", {"TILE": 8})
    made = [ctx.texture((24, 8), 4, pos.tobytes(), dtype="f4"), ctx.texture((24, 8), 4, nrm.tobytes(), dtype="f4"),
            target(ctx, (3, 1)), target(ctx, (3, 1)), target(ctx, (24, 8), 1)]
    try:
        prog.set(**edge_thresholds(Settings())).textures(gbuf_position=made[0], gbuf_normal=made[1])
        for unit, tex in enumerate(made[2:]):
            tex.bind_to_image(unit, read=False, write=True)
        prog.run(1, 1)
        ctx.memory_barrier()
        tp, tn = (np.frombuffer(t.read(), np.float32).reshape(3, 4) for t in made[2:4])
    finally:
        for o in (*made, prog):
            o.release()
    assert list(tn[:, 3]) == [0.5, -1.0, 1.0]  # edge with a sample, empty, edge without one
    assert list(tp[0]) == [1.0, 2.0, 3.0, 1.0] and not tp[1:].any()
    spec = view_spec("tile_position", SimpleNamespace(dtype="f4", components=4))
    assert spec["mask"] == 3  # (view_buffer.frag: black where w = 0)
    assert BufferView._range(np.vstack([tp, [[5.0, 6.0, 8.0, -1.0]]]), spec) == ((1.0, 2.0, 3.0, -1.0),
                                                                                (5.0, 6.0, 8.0, 1.0))


def _v_fold_scene(tmp_path, half_angle_deg=3.0, length=4.0):
    """A card folded along the y axis to a V of this half-angle, its opening toward a camera on
    +z: across the crease the two inner faces' normals (each facing the camera) are nearly opposite."""
    import math

    a = math.radians(half_angle_deg)
    sx, cz = length * math.sin(a), length * math.cos(a)
    v = [(0, -2, 0), (0, 2, 0), (-sx, 2, cz), (-sx, -2, cz), (sx, 2, cz), (sx, -2, cz)]
    (tmp_path / "fold.obj").write_text("".join(f"v {x} {y} {z}\n" for x, y, z in v)
                                       + "f 1 2 3\nf 1 3 4\nf 1 6 5\nf 1 5 2\n")
    return write_scene(tmp_path, 'name = "fold"\n' + camera_toml([0.0, 0.0, 7.0], [0.0, 0.0, 0.0], 30.0) + """
[[mesh]]
file = "fold.obj"
albedo = [0.8, 0.8, 0.8]
[sun]
direction = [0.05, 0.2, 1.0]
irradiance = [3.0, 3.0, 3.0]
""")


@pytest.mark.parametrize("shading", ["pixel", "block"])
def test_opposite_normals_across_a_fold_weigh_one(tmp_path, render, shading):
    """Across the crease of a sharply folded card seen into its opening, neighbours' normals are
    nearly opposite (n.n' < -0.9): the normal term 1 - n.n' is then ~2 / normal_threshold, weight
    1, in both weight passes as in the numpy twin. A term of 1 - |n.n'| took them for one
    orientation, and left only the depth term (~0.5 here): the edge AA's blend at the crease
    moved by up to 28 of 255 levels."""
    f = render(_v_fold_scene(tmp_path), shading=shading, tile=8, vpls=16, ao=False)
    s = f.settings
    pos, nrm = f.read("gbuf_position").astype(np.float64), f.read("gbuf_normal")[..., :3].astype(np.float64)
    cover = pos[..., 3] > 0
    opposite = cover[:, 1:] & cover[:, :-1] & (np.sum(nrm[:, 1:] * nrm[:, :-1], axis=-1) < -0.9)
    assert opposite.sum() > 50
    want = edge_weights(pos, nrm, s.depth_threshold, s.normal_threshold, s.edge_threshold)
    assert np.all(want[:, 1:][opposite] == 1.0)
    got = f.read("edge_weight")[..., 0]
    assert np.abs(got - want).max() < 1e-4, np.abs(got - want).max()


def test_a_continuous_tile_samples_the_normalised_mean_normal(tmp_path, render):
    """A continuous tile's block sample normal is the unit mean of its pixels' normals: on a
    sphere the mean of unit normals is shorter than 1 (here under 0.995 in some tiles), and a
    mean divided by the count instead of its length shaded the blocks dark (the VPL and sky
    transfers scale with |n|; up to 46 of 255 levels on this sphere)."""
    body = ('name = "sphere"\n'
            + 'mesh = [{primitive = "plane", size = [6.0, 6.0], albedo = [0.7, 0.7, 0.7]},\n'
            + '        {primitive = "sphere", radius = 0.6, translate = [0.0, 0.6, 0.0], albedo = [0.8, 0.8, 0.8]}]\n'
            + camera_toml([0.0, 1.0, 3.0], [0.0, 0.6, 0.0], 40.0)
            + "[sun]\ndirection = [0.5, 1.0, 0.3]\nirradiance = [3.0, 3.0, 3.0]\n")
    t = 8
    f = render(write_scene(tmp_path, body), shading="block", tile=t, vpls=16, ao=False, width=160, height=120)
    gl = lambda name: f.read(name)[::-1].astype(np.float64)  # noqa: E731  (GL rows: tile t covers t * T ..)
    pos, nrm = gl("gbuf_position"), gl("gbuf_normal")[..., :3]
    tn = gl("tile_normal")
    h, w = pos.shape[:2]
    short = 0
    checked = 0
    for ty, tx in zip(*np.nonzero(tn[..., 3] == 0.0)):
        sl = (slice(ty * t, min(h, ty * t + t)), slice(tx * t, min(w, tx * t + t)))
        cover = pos[sl][..., 3] > 0
        n = nrm[sl][cover]
        mean = n.sum(axis=0)
        short += np.linalg.norm(mean) / len(n) < 0.995
        assert np.allclose(tn[ty, tx, :3], mean / np.linalg.norm(mean), atol=1e-4), (ty, tx, tn[ty, tx])
        checked += 1
    assert checked > 100 and short >= 5, (checked, short)
