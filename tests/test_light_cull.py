"""Tiled light culling: the same image as the plain loop, lists that never drop a spot that lights
a pixel of the tile, and far fewer spots per tile than the scene has."""

from __future__ import annotations

import numpy as np
import pytest

from app.passes.light_cull import TILE
from app.scene import load_scene
from conftest import save_failure

W, H = 160, 90  # 10 x 6 tiles, the last row 10 pixels high


@pytest.fixture(scope="module")
def spotlights():
    return load_scene("spotlights")


def _spot_reaches(spots, pos, nrm):
    """(pixels, spots) bool: the spot's cone profile and cosine are both > 0 at the pixel (numpy)."""
    P = np.array([s.position for s in spots])
    D = np.array([s.direction for s in spots])
    cos_cut = np.cos(np.radians([s.cutoff_deg for s in spots]))
    d = pos[:, None, :] - P[None]
    r = np.linalg.norm(d, axis=-1)
    c = np.einsum("psk,sk->ps", d, D) / np.maximum(r, 1e-9)
    facing = np.einsum("psk,pk->ps", -d, nrm) > 0
    return (c > cos_cut[None]) & facing


@pytest.mark.parametrize("t", [0.0, 1.7])
def test_tiled_culling_matches_the_plain_loop(render, spotlights, t):
    loop = render(spotlights, width=W, height=H, indirect=False, light_culling=False)
    tiled = render(spotlights, width=W, height=H, indirect=False, light_culling=True)
    for f in (loop, tiled):
        f.render(time_s=t)
    assert not loop.passes["light_cull"].active and tiled.passes["light_cull"].active
    a = loop.read("e_direct")[..., :3]
    b = tiled.read("e_direct")[..., :3]
    cover = loop.read("gbuf_position")[..., 3] > 0
    assert cover.mean() > 0.5 and a[cover].max() > 0
    rel = np.abs(b - a) / np.maximum(np.abs(a), 1e-6)
    if rel.max() > 1e-4:
        save_failure(f"light_cull_t{t}", loop=a, tiled=b, error=rel.max(axis=-1))
    assert rel.max() <= 1e-4, f"max relative difference {rel.max():.2e}"
    assert np.allclose(tiled.hdr(), loop.hdr(), rtol=1e-4, atol=0)


def test_tile_lists_are_conservative_and_short(render, spotlights):
    f = render(spotlights, width=W, height=H, indirect=False, light_culling=True)
    f.render(time_s=0.9)
    cull = f.passes["light_cull"]
    tx, ty = cull.tiles
    assert (tx, ty) == (10, 6) and cull.words == 4
    masks = np.frombuffer(cull.tiles_buf.read(), np.uint32).reshape(ty, tx, cull.words)
    listed = np.unpackbits(masks.view(np.uint8), axis=-1, bitorder="little")[..., :len(f.spots)].astype(bool)
    pos = f.read("gbuf_position")[::-1]  # bottom row first, like the tiles
    nrm = f.read("gbuf_normal")[::-1, :, :3]
    cover = pos[..., 3] > 0
    reach = _spot_reaches(f.spots, pos[..., :3].reshape(-1, 3), nrm.reshape(-1, 3)).reshape(H, W, -1)
    reach &= cover[..., None]
    yy, xx = np.mgrid[0:H, 0:W]
    missed = reach & ~listed[yy // TILE, xx // TILE]
    assert not missed.any(), f"{missed.sum()} pixel-spot pairs lit but culled"
    counts = cull.light_counts()
    assert counts.max() > 0
    assert counts.mean() < 0.3 * len(f.spots), f"{counts.mean():.1f} spots per tile of {len(f.spots)}"
    # tiles with no geometry list nothing
    empty_tiles = ~np.array([[cover[y * TILE:(y + 1) * TILE, x * TILE:(x + 1) * TILE].any() for x in range(tx)]
                             for y in range(ty)])
    assert not listed[empty_tiles].any()


def test_culling_off_or_no_spots_keeps_the_plain_loop(render, spotlights):
    f = render("cornell", width=64, height=48, indirect=False, light_culling=True)
    assert not f.passes["light_cull"].active  # cornell has no spots
    g = render(spotlights, width=64, height=48, indirect=False, direct=False, light_culling=True)
    assert not g.passes["light_cull"].active


def test_direct_pass_storage_buffer_fallback_gives_the_same_image(render, spotlights, monkeypatch):
    """Where a uniform block cannot hold every directional light the pass reads a storage buffer."""
    import app.passes.direct as direct

    ubo = render("building", width=96, height=54, indirect=False)
    assert ubo.passes["direct"].ubo
    monkeypatch.setattr(direct, "MAX_DIR_LIGHTS", 10 ** 6)
    ssbo = render("building", width=96, height=54, indirect=False)
    assert not ssbo.passes["direct"].ubo
    assert np.array_equal(ubo.read("e_direct"), ssbo.read("e_direct"))


def test_tiles_behind_a_spots_apex_keep_it_where_their_slice_reaches_past_it(tmp_path, render):
    """A wide spot 10 cm over a floor, aimed along it (+x), seen from above: the tiles whose depth slice
    straddles the plane through its apex (their bounding sphere's centre behind the apex, part of
    the sphere in front, in the cone) keep it, and the floor in front of the apex there is lit as
    in the plain loop. A test that wants the sphere's centre in front of the apex (v_axis >= 0,
    not >= -radius) culled those tiles and left the brightest floor, just past the spot, dark:
    the spotlights scene's spots are all meters above their tiles."""
    from conftest import floor_under_camera, write_scene

    body = floor_under_camera("apex") + """
    [[spot]]
    position = [-0.2, 0.1, 0.3]
    direction = [1.0, -0.15, 0.0]
    intensity = [1.0, 1.0, 1.0]
    cutoff_deg = 80.0
    beam_deg = 70.0
    """
    path = write_scene(tmp_path, body)
    loop = render(path, indirect=False, ao=False, light_culling=False)
    tiled = render(path, indirect=False, ao=False, light_culling=True)
    assert tiled.passes["light_cull"].active
    a, b = loop.read("e_direct")[..., 0], tiled.read("e_direct")[..., 0]
    pos = loop.read("gbuf_position")
    # the apex 0.2 m into the 16-pixel tile column [-0.73, 0] m (0.045 m a pixel): the floor
    # brightest just past the apex, in the tiles whose centre is behind it
    lit = (pos[..., 3] > 0) & (pos[..., 0] > -0.2) & (pos[..., 0] < 0.0) & (a > 1.0)
    assert lit.sum() > 10, lit.sum()
    rel = np.abs(b - a) / np.maximum(a, 1e-6)
    if rel.max() > 1e-4:
        save_failure("light_cull_apex", loop=a, tiled=b)
    assert rel.max() <= 1e-4, f"max relative difference {rel.max():.2e} ({(rel > 1e-4).sum()} pixels)"


@pytest.mark.parametrize("W, H, at", [(128, 96, TILE - 1), (120, 90, 0)])
def test_a_tiles_first_and_last_pixel_columns_and_rows_are_in_its_slice(tmp_path, render, W, H, at):
    """A hard-edged spot of 0.3 degrees 1 m over the centre of the top-right pixel of a tile (GL
    pixel (79, 63), tile (4, 3)) lights that pixel alone, and the tiled image equals the plain loop
    there: the tile's frustum slice spans its 16 pixels' edges, so its bounding sphere reaches
    that pixel's centre, 8 sqrt 2 pixels from the tile's centre. Spanning 15 (`+ 15` for the far
    edges) the sphere's radius is 15 / sqrt 2 pixels and the spot was culled from its tile; the
    spotlights scene's soft-edged cones never hit a tile's corner alone. The same over the
    bottom-left pixel (GL (64, 48)) in an image 120 x 90 (7.5 x 5.6 tiles): the slice starts at
    the tile's first pixel's edge, and the tiles' rows are 8 long, as the direct pass reads them."""
    from conftest import floor_under_camera, write_scene

    base = floor_under_camera("corner")
    probe = render(write_scene(tmp_path, base, "floor.toml"), width=W, height=H, indirect=False, ao=False)
    row, col = H - 1 - (3 * TILE + at), 4 * TILE + at  # read() is top row first
    x, y, z = (float(v) for v in probe.read("gbuf_position")[row, col, :3])
    path = write_scene(tmp_path, base + f"""
    [[spot]]
    position = [{x}, {y + 1.0}, {z}]
    direction = [0.0, -1.0, 0.0]
    intensity = [1.0, 1.0, 1.0]
    cutoff_deg = 0.3
    beam_deg = 0.3
    """)
    loop = render(path, width=W, height=H, indirect=False, ao=False, light_culling=False)
    tiled = render(path, width=W, height=H, indirect=False, ao=False, light_culling=True)
    assert tiled.passes["light_cull"].active
    a, b = loop.read("e_direct")[..., 0], tiled.read("e_direct")[..., 0]
    assert a[row, col] == pytest.approx(1.0, rel=0.01) and (a > 0).sum() == 1  # I / r^2 at 1 m
    assert np.abs(b - a).max() <= 1e-4 * a.max(), (float(a[row, col]), float(b[row, col]))
