"""Indirect light: RSM energy, the VPL transfer (GLSL vs numpy), one bounce vs a form factor,
convergence in N, and the buffer pool's behaviour."""

from __future__ import annotations

import math
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest

from app.camera import View
from app.lights import wide_cone
from app.passes.vpl import select_vpls, transfer
from app.scene import DirectionalLight, load_scene
from app.shaders import ShaderLibrary
from conftest import floor_under_camera, in_sphere, save_failure, sun_dir, vpl_sum, write_scene

FIX = Path(__file__).parent / "fixtures" / "shaders"


def test_glsl_transfer_matches_numpy(ctx):
    rng = np.random.default_rng(7)
    n = 4096
    x, xp = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    nn = rng.normal(size=(n, 3))
    nn /= np.linalg.norm(nn, axis=1, keepdims=True)
    npp = rng.normal(size=(n, 3))
    npp /= np.linalg.norm(npp, axis=1, keepdims=True)
    eps = rng.uniform(0.01, 0.5, size=n)
    rows = np.zeros((n, 4, 4), np.float32)
    rows[:, 0, :3], rows[:, 0, 3] = x, eps
    rows[:, 1, :3], rows[:, 2, :3], rows[:, 3, :3] = nn, xp, npp
    prog = ShaderLibrary(ctx, FIX).compute("transfer_probe.comp")
    inp = ctx.buffer(rows.tobytes())
    out = ctx.buffer(reserve=n * 4)
    inp.bind_to_storage_buffer(0)
    out.bind_to_storage_buffer(1)
    prog.set(count=n)
    prog.run((n + 63) // 64)
    got = np.frombuffer(out.read(), np.float32)
    want = transfer(rows[:, 0, :3], rows[:, 1, :3], rows[:, 2, :3], rows[:, 3, :3], rows[:, 0, 3].astype(np.float64))
    nz = want > 1e-12
    assert nz.sum() > n // 5
    assert np.all(got[~nz] < 1e-10)
    # float32 dot products of near-perpendicular vectors cancel catastrophically in any
    # implementation: compare where both cosines are at least 1e-2 (the rest is checked above)
    d = rows[:, 0, :3].astype(np.float64) - rows[:, 2, :3]
    dn = d / np.linalg.norm(d, axis=1, keepdims=True)
    well = nz & (np.sum(rows[:, 3, :3] * dn, axis=1) > 1e-2) & (-np.sum(rows[:, 1, :3] * dn, axis=1) > 1e-2)
    assert well.sum() > n // 6
    rel = np.abs(got[well] / want[well] - 1)
    assert rel.max() < 1e-5, rel.max()
    for o in (prog, inp, out):
        o.release()


def lit_plane(tmp_path, elevation=60.0, size=6.0, rho=0.5, e=2.0):
    return write_scene(tmp_path, f"""
    name = "plane"
    [camera]
    position = [0.0, 5.0, 5.0]
    target = [0.0, 0.0, 0.0]
    [[mesh]]
    primitive = "plane"
    size = [{size}, {size}]
    albedo = [{rho}, {rho}, {rho}]
    [sun]
    direction = {sun_dir(elevation, 20.0)}
    irradiance = [{e}, {e}, {e}]
    """)


@pytest.mark.parametrize("elevation", [60.0, 20.0])  # 20: a cosine under 0.5 (the clamp is 0.05)
def test_rsm_flux_equals_rho_e_projected_area(tmp_path, render, elevation):
    size, rho, e = 6.0, 0.5, 2.0
    f = render(lit_plane(tmp_path, elevation, size, rho, e), rsm_size=256)
    rsm = f.passes["rsm"]
    flux = rsm.mirror[0].reshape(-1, 12)
    total = flux[flux[:, 3] > 0, 0:3].sum(axis=0)
    want = rho * e * size * size * math.sin(math.radians(elevation))  # lit area seen by the light
    assert np.allclose(total, want, rtol=0.01), (total, want)
    # each texel's w: the surface area it covers (its footprint / cos), the plane's in all
    assert flux[flux[:, 3] > 0, 3].sum() == pytest.approx(size * size, rel=0.01)
    vpls = f.passes["vpl"].vpls
    assert np.allclose(vpls[:, 8:11].sum(axis=0), total, rtol=0.01)


def test_rsm_normals_face_the_light(tmp_path, render):
    """A plane whose normal points away from the sun (its back side is lit, as with real assets'
    inconsistent winding): its RSM texels and VPLs take the normal of the lit side, so they send
    their light to that side (the same reflected light as the plane the right way up)."""
    elevation = 60.0
    up = render(lit_plane(tmp_path, elevation), rsm_size=128, vpls=64)
    path = lit_plane(tmp_path, elevation)
    path.write_text(path.read_text().replace("size = [6.0, 6.0]", "size = [6.0, 6.0]\nrotate_deg = [180.0, 0.0, 0.0]"))
    down = render(path, rsm_size=128, vpls=64)
    assert load_scene(path).meshes[0].normals[:, 1].max() < -0.99
    sun = np.array(sun_dir(elevation, 20.0))
    for f in (up, down):
        t = f.passes["rsm"].mirror[0].reshape(-1, 12)
        t = t[t[:, 3] > 0]
        assert len(t) > 1000 and np.allclose(t[:, 4:7] @ sun, math.sin(math.radians(elevation)), atol=1e-4)
        assert np.allclose(f.passes["vpl"].vpls[:, 4:7], [0.0, 1.0, 0.0], atol=1e-5)
    assert np.allclose(up.passes["vpl"].vpls, down.passes["vpl"].vpls, rtol=1e-4, atol=1e-6)


def test_rsm_normals_of_a_sphere_point_outward_up_to_its_silhouette(tmp_path, render):
    """As in the G-buffer: seen from the light, a sphere's rim texels keep their outward normal
    (their interpolated normal turns from the light while the facet faces it); flipped, their
    VPLs sent the light into the sphere."""
    from conftest import one_mesh_scene

    path = one_mesh_scene(tmp_path, 'primitive = "sphere"\nradius = 0.5', sun=sun_dir(50.0, 20.0), name="sphere.toml")
    f = render(path, rsm_size=256, vpls=64)
    t = f.passes["rsm"].mirror[0].reshape(-1, 12)
    t = t[t[:, 3] > 0]
    outward = np.sum(t[:, 4:7] * t[:, 8:11], axis=1) / np.linalg.norm(t[:, 8:11], axis=1)
    assert len(t) > 1000 and outward.min() > 0.5, np.sort(outward)[:5]


def test_vpl_weights_preserve_energy_in_expectation():
    rng = np.random.default_rng(3)
    t = 5000
    texels = np.zeros((t, 12), np.float32)
    texels[:, 0:3] = rng.uniform(0, 1, (t, 3)) * rng.uniform(0, 1, (t, 1)) ** 3
    texels[:, 3] = rng.random(t) > 0.2
    total = texels[texels[:, 3] > 0, 0:3].sum(axis=0)
    sums = np.array([select_vpls(texels, 256, seed)[:, 8:11].sum(axis=0) for seed in range(200)])
    assert np.allclose(sums.mean(axis=0), total, rtol=0.01), (sums.mean(axis=0), total)
    a, b = select_vpls(texels, 256, 5), select_vpls(texels, 256, 5)
    assert a.tobytes() == b.tobytes()  # same seed: bit-identical


def test_vpl_draw_by_tiles_is_the_draw_over_all_texels():
    """The RSM pass keeps each light's running luminance sum; drawing a tile by the tiles' totals
    and then a texel in it must pick what one search of the whole running sum picks: the
    stratified draw of the luminance CDF over every texel, written out here in numpy. Tiles
    without light (and a light's last texels dark) are never drawn."""
    from app.images import LUMA_709 as LUMA
    from app.passes.vpl import luminance_cdf

    rng = np.random.default_rng(11)
    lights, m = 9, 400
    texels = np.zeros((lights, m, 12), np.float32)
    texels[..., 0:3] = rng.uniform(0, 1, (lights, m, 3)) * rng.uniform(0, 1, (lights, m, 1)) ** 4
    texels[..., 3] = rng.random((lights, m)) > 0.3
    texels[[2, 5]] = 0.0  # lights that light nothing
    texels[:, -40:, 3] = 0.0  # every tile ends with uncovered texels
    texels[..., 4:] = rng.normal(size=(lights, m, 8))
    flat = texels.reshape(-1, 12)
    lum = np.where(flat[:, 3] > 0, np.maximum(flat[:, 0:3].astype(np.float64) @ LUMA, 0), 0)
    cdf = luminance_cdf(texels)
    for n, seed in ((1, 0), (256, 4), (4096, 9)):
        got = select_vpls(flat, n, seed, cdf)
        u = (np.arange(n) + np.random.default_rng(seed).random(n)) / n * lum.sum()
        idx = np.searchsorted(np.cumsum(lum), u, side="right")
        assert np.all(lum[idx] > 0)
        np.testing.assert_array_equal(got[:, 0:3], flat[idx, 8:11])
        np.testing.assert_array_equal(got[:, 4:7], flat[idx, 4:7])
        np.testing.assert_allclose(got[:, 8:11], flat[idx, 0:3] * (lum.sum() / (n * lum[idx]))[:, None], rtol=1e-6)
        # the clamp radius: of a disc of the texel's area times the texels the VPL stands for
        np.testing.assert_allclose(got[:, 3], np.sqrt(flat[idx, 3] * lum.sum() / (n * lum[idx]) / np.pi), rtol=1e-6)
        assert got.tobytes() == select_vpls(flat, n, seed).tobytes()  # the same without the tiles' sums
        assert not np.any(np.isin(idx // m, [2, 5]))
    empty = np.zeros((0, 12), np.float32)  # a scene without lights
    assert not select_vpls(empty, 8, 0, luminance_cdf(empty.reshape(0, m, 12))).any()
    assert not select_vpls(empty, 8, 0).any()


def floor_wall_form_factor(p, half=2.0, n_grid=800):
    """Point-to-floor form factor for a point p on the wall x = half (normal -X): midpoint rule."""
    xs = (np.arange(n_grid) + 0.5) / n_grid * 2 * half - half
    X, Z = np.meshgrid(xs, xs, indexing="ij")
    d = np.stack([X - p[0], -p[1] * np.ones_like(X), Z - p[2]], axis=-1)  # from p to the floor
    r2 = np.sum(d * d, axis=-1)
    cos_wall = -d[..., 0] / np.sqrt(r2)   # wall normal (-1, 0, 0)
    cos_floor = p[1] / np.sqrt(r2)        # floor normal (0, 1, 0)
    da = (2 * half / n_grid) ** 2
    return float(np.sum(np.maximum(cos_wall, 0) * cos_floor / (np.pi * r2)) * da)


def floor_wall(tmp_path, rho_f=0.8, e=10.0, half=2.0):
    """A floor 2 half m a side lit from straight above and a 2 m wall of albedo 0.5 standing on its
    edge x = half, the camera looking at the wall."""
    return write_scene(tmp_path, f"""
    name = "floor-wall"
    [camera]
    position = [-1.5, 1.0, 0.0]
    target = [2.0, 1.0, 0.0]
    fov_y = 70.0
    [[mesh]]
    primitive = "plane"
    size = [{2 * half}, {2 * half}]
    albedo = [{rho_f}, {rho_f}, {rho_f}]
    [[mesh]]
    primitive = "plane"
    size = [2.0, {2 * half}]
    rotate_deg = [0.0, 0.0, 90.0]
    translate = [{half}, 1.0, 0.0]
    albedo = [0.5, 0.5, 0.5]
    [sun]
    direction = [0.0, 1.0, 0.0]
    irradiance = [{e}, {e}, {e}]
    """)


def test_one_bounce_matches_form_factor(tmp_path, render):
    """Floor lit from straight above, a wall beside it: E_ind(wall) = rho_f * E * F(point, floor)."""
    rho_f, e, half = 0.8, 10.0, 2.0
    path = floor_wall(tmp_path, rho_f, e, half)
    W, H = 160, 120
    f = render(path, width=W, height=H, vpls=1024, rsm_size=256, shading="pixel", ao=False)
    scene = load_scene(path)
    view = View(scene.camera.position, scene.camera.target, scene.camera.up, scene.camera.fov_y, W / H, scene.bounds)
    e_ind = f.read("e_indirect")[..., 0]
    errs = []
    for y in (0.4, 0.7, 1.0, 1.4):
        for z in (-0.6, 0.0, 0.6):
            p = np.array([half, y, z])
            u, v = view.project(p[None], W, H)[0]
            got = e_ind[int(v), int(u)]
            want = rho_f * e * floor_wall_form_factor(p, half)
            errs.append(got / want - 1)
    errs = np.array(errs)
    if np.abs(errs).max() > 0.05:
        save_failure("one_bounce", indirect=f.read("e_indirect")[..., :3])
    assert np.abs(errs).max() <= 0.05, errs.round(4)


def test_pixel_gather_is_the_vpl_sum_at_every_pixel(tmp_path, render):
    """--shading pixel (gather.comp): every covered pixel's E_indirect is the sum over the frame's
    VPLs of flux x transfer at its G-buffer point and normal (numpy, include/vpl_gather.glsl's
    twin), each VPL counted once; the background is 0. The form-factor test allows 5% and the
    block test's listed pixels 1e-3 of a sum over 64 VPLs: a loop that stops one VPL short
    (i < n_vpl - 1) passed them both. Here every VPL is on the floor, which the wall sees whole, so
    each of the 32 lights part of the image (cornell's last VPL lit none of its pixels)."""
    f = render(floor_wall(tmp_path), width=62, height=45, vpls=32, rsm_size=128, shading="pixel", ao=False)
    f.passes["gather"].fbo.clear(*[float("nan")] * 4)  # a pixel the gather leaves out shows (at 62 x 45, past whole groups)
    f.render()
    s = f.settings
    vpls = f.passes["vpl"].vpls
    assert len(vpls) == 32 and vpls[:, 8:11].min() > 0 and np.abs(vpls[:, 1]).max() < 1e-4  # all on the floor
    pos, nrm = f.read("gbuf_position"), f.read("gbuf_normal")[..., :3]
    cover = pos[..., 3] > 0
    got = f.read("e_indirect")
    want = vpl_sum(pos[cover][:, :3], nrm[cover], vpls, s.vpl_eps, s.vpl_area_clamp)
    assert cover.mean() > 0.5 and want.max() > 0
    rel = np.abs(got[cover][:, :3] - want) / np.maximum(want, 1e-3 * want.max())
    if rel.max() > 1e-3:
        save_failure("pixel_gather_sum", got=got[..., :3])
    assert rel.max() <= 1e-3, f"max relative difference {rel.max():.2e}"
    assert not got[~cover].any()


def test_convergence_in_vpl_count(render):
    ref = render("cornell", vpls=4096, shading="pixel", ao=False).read("e_indirect")[..., :3]
    errs = []
    for n in (64, 256, 1024):
        img = render("cornell", vpls=n, shading="pixel", ao=False, vpl_seed=11).read("e_indirect")[..., :3]
        errs.append(float(np.sqrt(np.mean((img - ref) ** 2)) / np.mean(ref)))
    assert errs[0] > errs[1] > errs[2], errs


def test_colour_bleeding_in_cornell(render):
    """The white floor next to the red wall is redder than next to the green one."""
    f = render("cornell", width=160, height=120, vpls=256, shading="pixel", ao=False)
    hdr = f.hdr()
    pos = f.read("gbuf_position")
    nrm = f.read("gbuf_normal")[..., :3]
    floor = (nrm[..., 1] > 0.9) & (pos[..., 3] > 0) & (pos[..., 1] < 0.01)
    x = pos[..., 0]
    near_red = floor & (x < -0.2)
    near_green = floor & (x > 0.2)
    assert near_red.sum() > 20 and near_green.sum() > 20
    r_red = hdr[near_red][:, 0].mean() / hdr[near_red][:, 1].mean()
    r_green = hdr[near_green][:, 0].mean() / hdr[near_green][:, 1].mean()
    print(f"floor R/G next to the red wall {r_red:.3f}, next to the green wall {r_green:.3f}")
    assert r_red > r_green * 1.05, (r_red, r_green)


def test_pool_renders_only_what_changed(tmp_path, render):
    f = render("cornell", frames=1, width=64, height=48)
    n_lights = len(f.dir_lights)
    assert f.counters["rsm_rendered"] == n_lights and f.counters["vpls_rebuilt"] == 1
    for _ in range(2):
        f.render()
        assert f.counters["rsm_rendered"] == 0 and f.counters["shadow_rendered"] == 0
        assert f.counters["vpls_rebuilt"] == 0
    sun = f.scene.sun
    f.scene.sun = DirectionalLight(sun_vec := np.array(sun_dir(70.0, 40.0)), sun.irradiance)
    f.render()
    assert f.counters["rsm_rendered"] == 1 and f.counters["shadow_rendered"] == 1 and f.counters["vpls_rebuilt"] == 1
    # the sky changes: every dome light is dirty, at most `budget` per frame, oldest first
    budget = f.settings.rsm_budget
    f.scene.sky.radiance = f.scene.sky.radiance * 2.0
    done = 0
    while done < n_lights - 1:
        f.render()
        assert 0 < f.counters["rsm_rendered"] <= budget
        done += f.counters["rsm_rendered"]
    f.render()
    assert f.counters["rsm_rendered"] == 0
    assert sun_vec is not None


def _plan_and_render(uses, budget, t, cache=True):
    """One frame of app/pool.py's LightPlan over these PoolUses: each pool's slots to render,
    marked rendered in frame t as a pass marks them."""
    from app.pool import LightPlan

    plan = LightPlan(uses, budget, cache, t)
    todo = [plan.todo(u.pool) for u in uses]
    for u, slots in zip(uses, todo):
        for i in slots:
            u.pool.mark(i, u.keys[i], u.geometry, t)
    return plan, todo


def test_pool_budget_goes_round_the_dirty_slots_oldest_first():
    """Lights that change every frame (spinning spots) under a budget of 3 of 10 slots: the oldest
    are re-rendered first, so every slot's map is at most ceil(10 / 3) frames old."""
    from app.pool import PoolUse, SlotPool

    pool, n, budget = SlotPool(), 10, 3
    for t in range(13):
        keys = [(i, t) for i in range(n)]
        _, (todo,) = _plan_and_render([PoolUse(pool, keys, 0, list(range(n)))], budget, t)
        assert todo == list(range(n)) if t == 0 else len(todo) == budget  # never rendered: all at once
        assert max(t - s.frame for s in pool.slots) < math.ceil(n / budget), [s.frame for s in pool.slots]


def test_a_pool_keeps_no_record_that_only_tests_read():
    """SlotPool.rendered_last (each frame's slots rendered, set by end_frame) was read by tests
    alone: which slots of a pool render is the frame's LightPlan.todo, what the passes render by
    (and the counters bench reports count), so the tests read that, and the pool keeps no such
    record (the names alone asked after: a pool may come to hold other state)."""
    from app.pool import SlotPool

    pool = SlotPool()
    assert not hasattr(pool, "rendered_last") and not hasattr(pool, "end_frame")


def test_one_light_plan_for_the_rsm_and_shadow_pools():
    """The RSM pool holds 5 lights (light 1 a spot without shadows; light 3 a hemicube of 3
    tiles), the shadow pools 4 (light 3: 5 maps; light 4 only a shadow map, as none of the
    scene's); every light changes every frame under a budget of 2: each frame 2 lights, oldest
    first across the pools, render all their slots in every pool; a light with maps of one kind
    costs the budget one light as the others; every map is at most ceil(lights / budget) frames
    old. Planned apart, the RSM pool went round its 5 lights and the shadow pools round theirs:
    lights were drawn from an RSM and shadow maps of two frames."""
    from app.pool import PoolUse, SlotPool

    rsm_lights, dir_lights, spot_lights = [0, 1, 2, 3, 3, 3], [0], [2, 3, 3, 3, 3, 3, 4]
    pools = [SlotPool() for _ in range(3)]
    n, budget = 5, 2
    for t in range(12):
        uses = [PoolUse(p, [(g, t) for g in lights], 0, lights)
                for p, lights in zip(pools, (rsm_lights, dir_lights, spot_lights))]
        plan, todo = _plan_and_render(uses, budget, t)
        if t == 0:  # never rendered: every slot, no budget spent
            assert todo == [list(range(len(u.keys))) for u in uses] and plan.rendered == set(range(n))
            continue
        assert len(plan.chosen) == budget and plan.rendered == plan.chosen and plan.stale_lights == n - budget
        for u, slots in zip(uses, todo):
            assert slots == [i for i, g in enumerate(u.lights) if g in plan.chosen], (t, slots)
        frames = {}
        for u in uses:
            for s, g in zip(u.pool.slots, u.lights):
                frames.setdefault(g, set()).add(s.frame)
        assert all(len(v) == 1 for v in frames.values()), (t, frames)
        assert max(t - min(v) for v in frames.values()) < math.ceil(n / budget), (t, frames)


def test_the_light_plan_takes_the_oldest_slot_of_any_pool():
    """A light's age is its oldest dirty slot's frame in any pool, one clock for all: with light
    1's shadow map rendered in frame 2 and its RSM in frame 9 (as two pools planned apart left
    them), light 0's both in frame 5, budget 1 takes light 1, both its maps. A light with a never
    rendered slot renders it and its other dirty slots without the budget; caching off renders
    every slot."""
    from app.pool import PoolUse, SlotPool

    rsm, shadow = SlotPool(), SlotPool()
    for pool, frames in ((rsm, (5, 9)), (shadow, (5, 2))):
        pool.fit(2)
        for i, t in enumerate(frames):
            pool.mark(i, ("old", i), 0, t)
    uses = [PoolUse(p, [("new", 0), ("new", 1)], 0, [0, 1]) for p in (rsm, shadow)]
    plan, todo = _plan_and_render(uses, 1, 10)
    assert plan.chosen == {1} and todo == [[1], [1]] and rsm.stale == shadow.stale == 1
    assert plan.stale_lights == 1
    # light 0 changes again and its shadow map is gone (a new atlas): it renders both, light 1 the budget
    uses = [PoolUse(rsm, [("newer", 0), ("newer", 1)], 0, [0, 1]), PoolUse(SlotPool(), [("newer", 0)], 0, [0])]
    plan, todo = _plan_and_render(uses, 1, 11)
    assert plan.chosen == {0, 1} and todo == [[0, 1], [0]] and plan.stale_lights == 0
    # caching off: every slot of every pool, whatever the budget
    uses = [PoolUse(rsm, [("newer", 0), ("newer", 1)], 0, [0, 1])]
    plan, todo = _plan_and_render(uses, 1, 12, cache=False)
    assert todo == [[0, 1]] and rsm.stale == 0


def test_cache_off_renders_everything_every_frame(render):
    f = render("cornell", frames=2, width=64, height=48, rsm_cache=False)
    assert f.counters["rsm_rendered"] == len(f.dir_lights) + len(f.spots)
    assert f.counters["shadow_rendered"] == len(f.dir_lights)


def test_pool_image_equals_no_pool_image(render):
    a = render("cornell", frames=3, width=96, height=72, rsm_cache=True).hdr()
    b = render("cornell", frames=3, width=96, height=72, rsm_cache=False).hdr()
    assert np.array_equal(a, b) or np.abs(a - b).max() <= 1e-6 * max(a.max(), 1e-9)


def test_same_seed_same_image(render):
    a = render("cornell", width=64, height=48, vpl_seed=4).hdr()
    b = render("cornell", width=64, height=48, vpl_seed=4).hdr()
    c = render("cornell", width=64, height=48, vpl_seed=5).hdr()
    assert a.tobytes() == b.tobytes()
    assert a.tobytes() != c.tobytes()


def test_gather_points_per_invocation_do_not_change_the_sum(render):
    """Pixel mode's VPL gather and the dome lights (dome.comp) shade `gather_points` pixels of a
    row per invocation (each light record loaded once for all of them): 1, 3 and 8 give the same
    irradiance, the row tails of an odd width included, and background pixels stay 0."""
    kw = dict(width=101, height=57, vpls=64, shading="pixel")
    ref = render("building", gather_points=1, **kw)
    e_ind, e_dir = ref.read("e_indirect"), ref.read("e_direct")
    assert e_ind[..., :3].max() > 0 and e_dir[..., :3].max() > 0
    first, end = ref.passes["direct"].dome_range()
    assert end - first > 1  # the sky's dome lights are there to batch
    for g in (3, 8):
        f = render("building", gather_points=g, **kw)
        assert np.allclose(f.read("e_indirect"), e_ind, rtol=1e-5, atol=1e-7), f"gather_points={g}"
        assert np.allclose(f.read("e_direct"), e_dir, rtol=1e-5, atol=1e-7), f"gather_points={g}"


def test_more_lights_within_the_same_atlas_layout(ctx):
    """3 and 4 lights share a 2 x 2 RSM atlas: adding a dome light keeps the layout, and the pass's
    CPU copies must have a row for the new light (an IndexError ended the viewer's dome slider)."""
    from app.frame import Frame
    from app.settings import Settings

    s = Settings(width=64, height=48, shadow_size=256, rsm_size=32, dome_lights=2, vpls=32)
    f = Frame(ctx, load_scene("cornell"), s)
    try:
        f.render()
        layout = f.passes["rsm"].layout
        f.update(s.with_(dome_lights=3))
        f.render()
        assert f.passes["rsm"].layout == layout and f.passes["rsm"].n_lights == 4
        assert np.isfinite(f.hdr()).all() and f.passes["vpl"].vpls[:, 8:11].sum() > 0
    finally:
        f.release()


def _same_image(a, b) -> bool:
    return np.array_equal(a, b) or np.abs(a - b).max() <= 1e-5 * max(float(b.max()), 1e-9)


def test_a_new_map_size_renders_every_map_again(render):
    """The viewer's rsm_size and shadow_size widgets reallocate the atlases: every slot's map is
    gone (app/pool.py invalidate), so every light renders again in that frame and the image is the
    one of a Frame made at that size, not the old keys' "nothing changed" over empty atlases."""
    f = render("cornell", frames=2, width=64, height=48)
    n = len(f.dir_lights)
    assert f.counters["rsm_rendered"] == 0 and n > f.settings.rsm_budget
    f.update(f.settings.with_(rsm_size=64, shadow_size=512))
    f.render()
    assert f.counters["rsm_rendered"] == n + len(f.spots) and f.counters["shadow_rendered"] == n
    fresh = render("cornell", width=64, height=48, rsm_size=64, shadow_size=512)
    assert _same_image(f.hdr(), fresh.hdr())


def test_indirect_turned_off_leaves_no_indirect_light(render):
    """Indirect light switched off after frames with it (the viewer's checkbox): the composite
    adds no indirect irradiance, though the gather's texture still holds the last frame's."""
    f = render("cornell", width=64, height=48)
    f.update(f.settings.with_(indirect=False))
    f.render()
    assert _same_image(f.hdr(), render("cornell", width=64, height=48, indirect=False).hdr())


def test_a_new_vpl_count_or_seed_draws_a_new_vpl_set(render):
    """Another VPL count or vpl_seed (the viewer's fields; capture --samples adds one to the seed
    per sample) with nothing else changed: the VPLs are drawn again, those of a Frame made so."""
    f = render("cornell", width=64, height=48)
    before = f.passes["vpl"].vpls.copy()
    f.update(f.settings.with_(vpl_seed=7))
    f.render()
    assert f.counters["rsm_rendered"] == 0 and f.counters["vpls_rebuilt"] == 1
    fresh = render("cornell", width=64, height=48, vpl_seed=7)
    assert np.array_equal(f.passes["vpl"].vpls, fresh.passes["vpl"].vpls)
    assert not np.array_equal(f.passes["vpl"].vpls, before)
    f.vpl_seed_offset = 3  # (an averaged sample's)
    f.render()
    assert f.counters["vpls_rebuilt"] == 1
    assert np.array_equal(f.passes["vpl"].vpls, render("cornell", width=64, height=48, vpl_seed=10).passes["vpl"].vpls)
    f.update(f.settings.with_(vpls=128))
    f.render()
    assert f.counters["vpls_rebuilt"] == 1 and len(f.passes["vpl"].vpls) == 128


def test_a_turned_dome_lattice_turns_the_dome_lights(render):
    """capture --samples turns the dome's lattice per sample (Frame.dome_phi): the frame's dome
    lights are then the turned lattice's (lights.dome_lights with that turn), their maps
    re-rendered, not the first sample's lights again."""
    from app.lights import dome_lights

    f = render("cornell", width=64, height=48, rsm_budget=64)
    k = f.scene.sky.dome_lights
    first = [L.direction for L in f.dir_lights[1:]]
    f.dome_phi = 0.9
    f.render()
    want = dome_lights(f.scene.sky, k, 0.9)
    got = f.dir_lights[1:]
    assert len(got) == len(want) == k
    assert np.allclose([L.direction for L in got], [L.direction for L in want])
    assert np.allclose([L.irradiance for L in got], [L.irradiance for L in want])
    assert not np.allclose([L.direction for L in got], first, atol=1e-3)
    assert f.counters["rsm_rendered"] == k and f.counters["shadow_rendered"] == k


def _spot_over_floor(tmp_path, rho: float, spot: str):
    """An 8 m floor of albedo rho under a camera, lit by one [[spot]] (its table's lines)."""
    return write_scene(tmp_path, floor_under_camera("spot", rho=rho) + "[[spot]]\n" + textwrap.dedent(spot).strip() + "\n")


@pytest.mark.parametrize("change", [dict(intensity=np.array([30.0, 20.0, 10.0])), dict(cutoff_deg=25.0),
                                    dict(beam_deg=5.0), dict(position=np.array([0.5, 2.5, 0.0]))])
def test_a_changed_spot_renders_its_rsm_again(tmp_path, render, change):
    """A spot whose intensity, cone or position changed has a stale RSM (its texels' flux is
    I x the texel's solid angle within the cone): the pool renders it again and the frame is the
    one of a Frame made with the changed spot."""
    import dataclasses

    path = _spot_over_floor(tmp_path, 0.6, """
    position = [-1.0, 3.0, 0.5]
    direction = [0.3, -1.0, 0.0]
    intensity = [10.0, 10.0, 10.0]
    cutoff_deg = 40.0
    beam_deg = 30.0
    """)
    f = render(path, frames=2, width=64, height=48, vpls=64)
    assert f.counters["rsm_rendered"] == 0
    f.scene.spots[0] = dataclasses.replace(f.scene.spots[0], **change)
    f.render()
    assert f.counters["rsm_rendered"] == 1
    fresh_scene = load_scene(path)
    fresh_scene.spots[0] = dataclasses.replace(fresh_scene.spots[0], **change)
    fresh = render(fresh_scene, width=64, height=48, vpls=64)
    assert np.allclose(f.passes["rsm"].mirror[0], fresh.passes["rsm"].mirror[0])
    assert _same_image(f.hdr(), fresh.hdr())


def test_spot_rsm_flux_is_rho_times_the_cone_integral(tmp_path, render):
    """A tilted spot over a plane that catches its whole cone: the RSM's flux sums to the floor
    integral of rho I(theta) cos / r^2, the profile 1 inside the beam, 0 past the cutoff, linear
    in the angle between (include/lights.glsl spot_falloff), in numpy; each texel's w (the area
    it covers: the VPL's clamp radius) sums to the cone's footprint on the floor. (The spot's
    to-light vector, its cos^3 and the texel area's r^2 were caught by the spotlights golden
    image alone, or not at all.)"""
    pos, axis, cutoff, beam, rho, inten = np.array([0.2, 1.5, -0.1]), np.array([0.3, -1.0, 0.2]), 30.0, 10.0, 0.5, 4.0
    path = _spot_over_floor(tmp_path, rho, f"""
    position = {pos.tolist()}
    direction = {axis.tolist()}
    intensity = [{inten}, {inten}, {inten}]
    cutoff_deg = {cutoff}
    beam_deg = {beam}
    """)
    f = render(path, width=64, height=48, rsm_size=256, vpls=64)
    t = f.passes["rsm"].mirror[0].reshape(-1, 12)
    t = t[t[:, 3] > 0]
    floor = np.abs(t[:, 9]) < 1e-3
    g = (np.arange(1600) + 0.5) / 1600 * 8 - 4
    x, z = np.meshgrid(g, g)
    d = np.stack([x - pos[0], np.full_like(x, -pos[1]), z - pos[2]], axis=-1)
    r = np.linalg.norm(d, axis=-1)
    theta = np.degrees(np.arccos(np.clip(d @ (axis / np.linalg.norm(axis)) / r, -1, 1)))
    profile = np.clip((cutoff - theta) / (cutoff - beam), 0.0, 1.0)
    want = rho * np.sum(inten * profile * pos[1] / r / r ** 2) * (8 / 1600) ** 2
    assert np.allclose(t[floor, 0:3].sum(axis=0), want, rtol=0.02), (t[floor, 0:3].sum(axis=0), want)
    lit = floor & (t[:, 0] > 0)
    assert t[lit, 3].sum() == pytest.approx(np.sum(theta < cutoff) * (8 / 1600) ** 2, rel=0.02)


def test_a_sun_turned_by_a_tenth_of_a_degree_renders_its_maps_again(render):
    """The viewer's sun slider and bench --sun-spin move the sun by fractions of a degree a frame:
    its shadow map and RSM are stale then too (the pool's key is the direction to 1e-9), so both
    render again and the frame is the one of a Frame made with that sun."""
    from app.bench import spun_sun

    f = render("cornell", frames=2, width=64, height=48)
    f.scene.sun = spun_sun(f.scene.sun, 1.0, 0.1)
    f.render()
    assert f.counters["rsm_rendered"] == 1 and f.counters["shadow_rendered"] == 1
    fresh = load_scene("cornell")
    fresh.sun = f.scene.sun
    assert _same_image(f.hdr(), render(fresh, width=64, height=48).hdr())


def test_rsm_albedo_is_the_texture_and_the_vertex_colours_where_each_texel_lies(tmp_path, render):
    """Each RSM texel's flux is albedo(x) E a at its own surface point: a quad whose base-colour
    texture changes along u only (left half one colour, right half another) and a quad with
    glTF vertex colours (COLOR_0, linear) of three different channels, under a sun straight
    above (a = the texel's area w). A texel's flux / (E w) is the texture's colour on its half,
    and the vertex colour, channel by channel: the RSM pass that read the texture at (v, u), or
    the colours' channels in another order, sent the VPLs' light in the wrong colour."""
    from PIL import Image
    from trimesh.visual.material import PBRMaterial

    from conftest import Gltf, quad_glb
    from app.scene import srgb_to_linear

    left, right = (200, 120, 40), (40, 120, 200)
    tex = np.zeros((16, 16, 3), np.uint8)
    tex[:, :8], tex[:, 8:] = left, right
    quad_glb(tmp_path / "tex.glb", 1.0, PBRMaterial(baseColorTexture=Image.fromarray(tex)))
    g = Gltf()
    quad = [[-1, 0, 1], [1, 0, 1], [1, 0, -1], [-1, 0, -1]]
    colour = (0.9, 0.5, 0.2)
    g.node(mesh=g.mesh(quad, [0, 1, 2, 0, 2, 3], NORMAL=[[0, 1, 0]] * 4, COLOR_0=[colour] * 4))
    g.save(tmp_path / "col.gltf")
    e = 2.0
    path = write_scene(tmp_path, f"""
    name = "rsm_albedo"
    [camera]
    position = [0.0, 6.0, 0.001]
    target = [0.0, 0.0, 0.0]
    up = [0.0, 0.0, -1.0]
    [[mesh]]
    file = "tex.glb"
    translate = [-1.5, 0.0, 0.0]
    [[mesh]]
    file = "col.gltf"
    translate = [1.5, 0.0, 0.0]
    [sun]
    direction = [0.0, 1.0, 0.0]
    irradiance = [{e}, {e}, {e}]
    """)
    f = render(path, rsm_size=128, vpls=64, ao=False)
    t = f.passes["rsm"].mirror[0].reshape(-1, 12)
    t = t[t[:, 3] > 0]
    x, z = t[:, 8], t[:, 10]
    rho = t[:, 0:3] / (e * t[:, 3:4])
    lin = srgb_to_linear(np.array([left, right]) / 255.0)
    for sel, want in (((x > -2.4) & (x < -1.6), lin[0]), ((x > -1.4) & (x < -0.6), lin[1]),
                      ((x > 0.6) & (x < 2.4), colour)):
        sel &= np.abs(z) < 0.9
        assert sel.sum() > 50
        assert np.allclose(rho[sel], want, rtol=0.03, atol=0.005), (want, rho[sel].min(0), rho[sel].max(0))


def test_a_scene_a_hundred_times_smaller_gives_the_same_image(tmp_path, render):
    # Lengths x s, spot intensity x s^2 (W/sr: the same irradiance at s times the distance), the
    # VPL clamp and the obscurance radius x s: every pixel's radiance is the same. The spots'
    # maps had a near plane of 2 cm, which at s = 0.01 left the whole scene out of the spot's
    # RSM (99% of the indirect light here gone) and its shadow map.
    def scene(s):
        return write_scene(tmp_path, f"""
name = "scaled"
[camera]
position = [0.0, {2.0 * s}, {4.0 * s}]
target = [0.0, {0.5 * s}, 0.0]
fov_y = 50.0
[[mesh]]
primitive = "plane"
size = [{4.0 * s}, {4.0 * s}]
albedo = [0.6, 0.6, 0.6]
[[mesh]]
primitive = "box"
size = [{0.8 * s}, {0.8 * s}, {0.8 * s}]
translate = [{0.6 * s}, {0.4 * s}, 0.0]
albedo = [0.8, 0.2, 0.2]
[ao]
radius = {0.5 * s}
[[spot]]
position = [{-0.5 * s}, {1.5 * s}, {0.5 * s}]
direction = [0.4, -1.0, -0.2]
intensity = [{8.0 * s * s}, {8.0 * s * s}, {8.0 * s * s}]
cutoff_deg = 60.0
beam_deg = 50.0
shadows = true
""", f"s{s}.toml")

    images = []
    for s in (1.0, 0.01):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the 5.7 cm scene's warning about its lengths
            f = render(scene(s), width=64, height=48, vpl_eps=0.05 * s, dome_lights=0)
        images.append((f.hdr(), f.read("e_indirect")[..., :3]))
    (a, ia), (b, ib) = images
    assert ia.mean() > 0.01
    assert abs(ib.mean() / ia.mean() - 1) < 1e-3, (ia.mean(), ib.mean())
    assert np.abs(b - a).max() < 1e-3 * a.max(), np.abs(b - a).max()


def _cone_power(inten: float, cutoff: float, beam: float) -> float:
    """The power (W) a spot of intensity `inten` sends into its cone: 2 pi x the integral of its
    profile (spot_falloff: 1 inside the beam, linear in the angle to 0 at the cutoff) sin(theta)."""
    th = (np.arange(200000) + 0.5) / 200000 * math.radians(cutoff)
    profile = np.clip((math.radians(cutoff) - th) / math.radians(cutoff - beam), 0.0, 1.0)
    return inten * 2 * math.pi * float(np.sum(profile * np.sin(th))) * math.radians(cutoff) / 200000


def _spot_in_sphere(tmp_path, rho, inten, cutoff, beam):
    """A tilted spot at the centre of a sphere of radius 3 m and albedo rho: every direction of its
    cone meets the sphere."""
    return in_sphere(tmp_path, rho, f"""[[spot]]
    position = [0.0, 0.0, 0.0]
    direction = [0.2, -1.0, 0.3]
    intensity = [{inten}, {inten}, {inten}]
    cutoff_deg = {cutoff}
    beam_deg = {beam}""")


@pytest.mark.parametrize("cutoff, beam, tiles", [(40.0, 30.0, 1), (84.0, 75.0, 1), (89.0, 80.0, 3), (89.9, 60.0, 3)])
def test_spot_rsm_carries_its_whole_cone_also_past_84_degrees(tmp_path, render, cutoff, beam, tiles):
    """A spot at the centre of a sphere (every direction of its cone meets it): its RSM's flux,
    and its VPLs', is rho x its power into the cone, for a cone too wide for one map too (over 84
    degrees: the 3 tiles of a hemicube, its top face and its side faces' upper halves, each face's
    texels the directions nearest its axis). One
    170-degree map gave such a cone's rim from 85 degrees out no VPLs: up to ~8.6% of its power
    (89.9 degrees, uniform) was missing from the bounce light."""
    rho, inten = 0.5, 4.0
    path = _spot_in_sphere(tmp_path, rho, inten, cutoff, beam)
    f = render(path, width=32, height=24, rsm_size=128, vpls=256)
    rsm = f.passes["rsm"]
    assert rsm.n_lights == tiles and f.counters["rsm_rendered"] == tiles
    t = rsm.mirror[:tiles].reshape(-1, 12)
    want = rho * _cone_power(inten, cutoff, beam)
    assert np.allclose(t[:, 0:3].sum(axis=0), want, rtol=0.02), (t[:, 0:3].sum(axis=0), want)
    assert np.allclose(f.passes["vpl"].vpls[:, 8:11].sum(axis=0), want, rtol=0.02)


def test_a_spot_whose_cutoff_crosses_84_degrees_plans_its_rsm_tiles_again(tmp_path, render):
    """A spot widened past 84 degrees at runtime (1 RSM tile -> the 5 of a hemicube) and back,
    under a budget of one tile a frame: every tile renders again at once (the pool's slots
    changed) and the RSM and the frame are those of a Frame made with that cutoff."""
    import dataclasses

    path = _spot_over_floor(tmp_path, 0.6, """
    position = [-1.0, 0.8, 0.5]
    direction = [0.3, -1.0, 0.2]
    intensity = [10.0, 10.0, 10.0]
    cutoff_deg = 60.0
    beam_deg = 50.0
    """)
    f = render(path, frames=2, width=48, height=36, vpls=64, rsm_budget=1)
    for cutoff, tiles in ((88.0, 3), (60.0, 1)):
        f.scene.spots[0] = dataclasses.replace(f.scene.spots[0], cutoff_deg=cutoff)
        f.render()
        assert f.counters["rsm_rendered"] == tiles and f.passes["rsm"].n_lights == tiles
        fresh_scene = load_scene(path)
        fresh_scene.spots[0] = dataclasses.replace(fresh_scene.spots[0], cutoff_deg=cutoff)
        fresh = render(fresh_scene, width=48, height=36, vpls=64, rsm_budget=1)
        assert np.array_equal(f.passes["rsm"].mirror[:tiles], fresh.passes["rsm"].mirror[:tiles])
        assert _same_image(f.hdr(), fresh.hdr())


def _low_wide_spot(tmp_path, rho, inten, cutoff, beam, h):
    """A 16 m floor of albedo rho under a downward spot h m over its centre."""
    return write_scene(tmp_path, floor_under_camera("rim", rho=rho, size=16.0) + textwrap.dedent(f"""
    [[spot]]
    position = [0.0, {h}, 0.0]
    direction = [0.0, -1.0, 0.0]
    intensity = [{inten}, {inten}, {inten}]
    cutoff_deg = {cutoff}
    beam_deg = {beam}
    """))


def test_a_wide_spots_rim_on_the_floor_has_its_flux_in_the_rsm(tmp_path, render):
    """A spot 10 cm over a 16 m floor, its cone 89 degrees: the RSM flux of the floor's texels,
    binned by their angle off the axis, is rho x the power the spot sends into each band of
    angles (2 pi I x the integral of its profile sin(theta)), the rim from 85 degrees out
    included (one 170-degree map gave it none: ~6% of the power, 1.1 to 5.7 m from the foot)."""
    rho, inten, cutoff, beam, h = 0.5, 2.0, 89.0, 88.0, 0.1
    path = _low_wide_spot(tmp_path, rho, inten, cutoff, beam, h)
    f = render(path, width=32, height=24, rsm_size=256, vpls=64)
    t = f.passes["rsm"].mirror[: f.passes["rsm"].n_lights].reshape(-1, 12)
    t = t[t[:, 0] > 0]
    d = t[:, 8:11] - [0.0, h, 0.0]
    theta = np.degrees(np.arccos(-d[:, 1] / np.linalg.norm(d, axis=1)))
    for lo, hi in ((0.0, 45.0), (45.0, 70.0), (70.0, 85.0), (85.0, 89.0)):
        th = lo + (np.arange(20000) + 0.5) / 20000 * (hi - lo)
        profile = np.clip((cutoff - th) / (cutoff - beam), 0.0, 1.0)
        want = rho * inten * 2 * math.pi * float(np.sum(profile * np.sin(np.radians(th)))) * math.radians(hi - lo) / 20000
        got = t[(theta >= lo) & (theta < hi), 0].sum()
        assert got == pytest.approx(want, rel=0.03), (lo, hi, got, want)


def test_a_wide_spots_rim_on_the_floor_lights_a_wall(tmp_path, render):
    """The bounce light that the floor under a low wide spot sends to a wall 3 m from its foot
    (points 0.3 to 0.8 m up, facing the spot): the VPL sum of the frame's 4096 VPLs at those
    points is the floor's, in numpy (the floor's flux rho I profile d omega per direction, a
    Lambertian emitter where the direction meets the floor, cut to the floor and in front of the
    wall), to 4% on average (measured 1.4%). The rim past 85 degrees (1.1 to 5.7 m out) had no
    VPLs: the wall 10% darker on average, 15% at its lowest points."""
    from conftest import vpl_sum

    rho, inten, cutoff, beam, h, wall = 0.5, 2.0, 89.0, 88.0, 0.1, 3.0
    path = _low_wide_spot(tmp_path, rho, inten, cutoff, beam, h)
    f = render(path, width=32, height=24, rsm_size=256, vpls=4096)
    ys, zs = np.meshgrid([0.3, 0.5, 0.8], [-1.0, 0.0, 1.0])
    x = np.stack([np.full(ys.size, wall), ys.ravel(), zs.ravel()], axis=1)
    n = np.tile([-1.0, 0.0, 0.0], (len(x), 1))
    got = vpl_sum(x, n, f.passes["vpl"].vpls, f.settings.vpl_eps, f.settings.vpl_area_clamp)[:, 0]
    th = (np.arange(3000) + 0.5) / 3000 * math.radians(cutoff)
    ph = (np.arange(720) + 0.5) / 720 * 2 * math.pi
    th, ph = np.meshgrid(th, ph)
    profile = np.clip((cutoff - np.degrees(th)) / (cutoff - beam), 0.0, 1.0)
    phi = rho * inten * profile * np.sin(th) * (math.radians(cutoff) / 3000) * (2 * math.pi / 720)
    y = np.stack([h * np.tan(th) * np.cos(ph), np.zeros_like(th), h * np.tan(th) * np.sin(ph)], axis=-1).reshape(-1, 3)
    phi = np.where((np.abs(y[:, 0]) < 8) & (np.abs(y[:, 2]) < 8) & (y[:, 0] < wall), phi.ravel(), 0.0)
    want = []
    for p in x:
        d = p - y
        r2 = np.sum(d * d, axis=1)
        want.append(np.sum(phi / math.pi * d[:, 1] * np.maximum(d[:, 0], 0.0) / r2 ** 2))
    want = np.array(want)
    assert np.allclose(got.mean(), want.mean(), rtol=0.04) and np.allclose(got, want, rtol=0.1), (got, want)


@pytest.mark.parametrize("rsm_size", [16, 32, 64])
def test_a_wide_spots_rsm_flux_is_its_cones_also_in_small_maps(tmp_path, render, rsm_size):
    """A wide cone's RSM faces are 90-degree maps, the boundaries between the faces' squares of
    directions on texel edges: the flux of the sphere around the spot is rho x its power to 0.3%
    also at rsm_size 16 (measured 0.1%, 0.01% at 32). With the 92-degree maps of its shadow the
    boundaries cut through texels, each counted whole by the face owning its centre: 4.7% too
    much at 16, 3.8% too little at 32, 0.4% too much at 64 and 128."""
    rho, inten, cutoff, beam = 0.5, 4.0, 88.0, 60.0
    path = _spot_in_sphere(tmp_path, rho, inten, cutoff, beam)
    f = render(path, width=16, height=16, rsm_size=rsm_size, vpls=16)
    rsm = f.passes["rsm"]
    assert rsm.n_lights == 3
    got = rsm.mirror[:3].reshape(-1, 12)[:, 0:3].sum(axis=0)
    assert np.allclose(got, rho * _cone_power(inten, cutoff, beam), rtol=0.003), (got, rho * _cone_power(inten, cutoff, beam))


@pytest.mark.parametrize("x", [0.9 - 1e-9, -(0.9 - 1e-9)])
def test_a_wide_spots_hemicube_frame_is_the_shaders_where_its_x_rounds_to_0_9(tmp_path, render, x):
    """The hemicube's tangent frame takes +X as its helper axis where the axis's |x| < 0.9, +Y
    else, in Python (lights.hemicube_axes: the faces' maps) and in the shaders (hemicube_face: which
    face a direction is in, for the RSM's faces and the shadow lookup). An x of 0.9 - 1e-9 is under
    0.9 in float64 but 0.9f on the GPU: two frames, and the RSM faces kept 33.8% (x > 0) and 56.1%
    (x < 0) of the cone's flux (the shadow lookup, direct.frag spot_map, picks its map by the same
    hemicube_face). Decided on the float32 direction in both, the flux is rho x its power to 0.3%."""
    rho, inten, cutoff, beam = 0.5, 4.0, 89.0, 80.0
    path = in_sphere(tmp_path, rho, f"""[[spot]]
    position = [0.0, 0.0, 0.0]
    direction = [{x!r}, {0.6 * math.sqrt(1.0 - x * x)!r}, {0.8 * math.sqrt(1.0 - x * x)!r}]
    intensity = [{inten}, {inten}, {inten}]
    cutoff_deg = {cutoff}
    beam_deg = {beam}""")
    f = render(path, width=16, height=16, rsm_size=32, vpls=16)
    rsm = f.passes["rsm"]
    (sp,) = f.spots
    assert wide_cone(sp) and abs(sp.direction[0]) < 0.9 and abs(np.float32(sp.direction[0])) == np.float32(0.9)
    got = rsm.mirror[:rsm.n_lights].reshape(-1, 12)[:, 0:3].sum(axis=0)
    want = rho * _cone_power(inten, cutoff, beam)
    assert np.allclose(got, want, rtol=0.003), got / want


def test_many_wide_spots_keep_their_hemicubes_from_frame_to_frame(ctx, monkeypatch):
    """The hemicubes Frame._hemicube made (~0.3 ms of numpy each) are kept for every spot of a
    frame, however many: with 520 wide spots (one RSM hemicube each; their shadows too with
    spot_shadows) the next frame makes none. The cache's bound was 508, all area-light samples':
    past it each new hemicube dropped the others, and every frame made every one again."""
    import app.frame as frame_mod
    from app.frame import Frame
    from app.scene import SpotLight, load_scene
    from app.settings import Settings

    scene = load_scene("cornell")
    scene.spots = [SpotLight(np.array([0.01 * i, 1.0, 0.0]), np.array([0.0, -1.0, 0.0]), np.ones(3), 88.0, 80.0)
                   for i in range(520)]
    made = []
    axes = frame_mod.hemicube_axes
    monkeypatch.setattr(frame_mod, "hemicube_axes", lambda n: made.append(1) or axes(n))
    for shadows in (False, True):
        f = Frame(ctx, scene, Settings(width=16, height=16, spot_shadows=shadows))
        try:
            f._lights()
            assert len(made) == 520 * (1 + shadows)
            made.clear()
            f._lights()
            assert not made
        finally:
            f.release()


@pytest.mark.parametrize("rsm_size", [16, 32, 64])
def test_a_point_lights_rsm_flux_is_its_power_also_in_small_maps(tmp_path, render, rsm_size):
    """A point light at the centre of a sphere of albedo rho: the flux of its 6 cube faces' RSMs is
    rho x 4 pi I to 0.3% at every map size. The faces' RSMs are 90-degree maps (the boundaries of
    the directions each owns on texel edges); in their shadows' 92-degree maps each texel counted
    whole for the face owning its centre: 4.0% too much at rsm_size 16, 3.2% too little at 32."""
    rho, inten = 0.5, 4.0
    path = in_sphere(tmp_path, rho, f"""[[point]]
    position = [0.1, -0.2, 0.3]
    intensity = [{inten}, {inten}, {inten}]""")
    f = render(path, width=16, height=16, rsm_size=rsm_size, vpls=16)
    rsm = f.passes["rsm"]
    assert rsm.n_lights == 6
    got = rsm.mirror[:6].reshape(-1, 12)[:, 0:3].sum(axis=0)
    assert np.allclose(got, rho * 4 * np.pi * inten, rtol=0.003), (got, rho * 4 * np.pi * inten)


def test_the_rsm_atlas_is_at_most_8192_texels_a_side():
    """The RSM atlas (3 RGBA32F targets and their CPU mirror, ~104 bytes a texel) is at most 8192
    texels a side, as the shadow atlas is: 1024 tiles of 512 took GL's 16384 (~28 GB with the
    mirror); now their tiles are 256. Below the cap each tile keeps its size."""
    from app.passes.rsm import rsm_layout

    assert rsm_layout(100, 512) == (10, 10, 512)
    assert rsm_layout(4096, 128) == (64, 64, 128)
    for n, size in ((1024, 512), (300, 512), (5000, 128), (1, 1024)):
        cols, rows, tile = rsm_layout(n, size)
        assert cols * rows >= n and max(cols, rows) * tile <= 8192 and tile <= size
    assert rsm_layout(1024, 512) == (32, 32, 256)


def test_the_rsm_pass_lays_its_atlas_out_by_the_cap(render, monkeypatch):
    """The RSM pass takes its atlas from rsm_layout (the cap above): with the cap made 64 texels,
    cornell's tiles (its sky's dome lights) shrink to fit 64 a side, and their flux stays finite."""
    import app.passes.rsm as rsm_mod

    monkeypatch.setattr(rsm_mod, "RSM_ATLAS_MAX", 64)
    f = render("cornell", width=32, height=24, rsm_size=32, vpls=16)
    rsm = f.passes["rsm"]
    cols, rows, tile = rsm.layout
    assert rsm.n_lights > 4 and cols * rows >= rsm.n_lights and max(cols, rows) * tile <= 64 and tile < 32
    assert np.isfinite(rsm.mirror).all() and rsm.mirror[..., 0:3].sum() > 0
