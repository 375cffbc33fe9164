"""A setting changed on a live Frame, the way the viewer changes it, gives the frame a fresh Frame
made with that setting gives (and A -> B -> A gives A again).

Each case renders a Frame a few frames at the base settings A, changes one setting (or the sun)
through the viewer's own code (`Viewer._apply_pending` -> `Frame.update`, `Viewer._apply_sun` ->
`Frame.set_sun`, `Viewer.reset_sun`) and renders through `Viewer._render_settings`, then compares
the radiance and every buffer of the frame's size with a fresh Frame at B rendered FRAMES
frames. The buffer pool re-renders at most `rsm_budget` stale maps a frame (a never rendered
slot always renders), so the live frame renders until a frame renders no stale map (the scene
has 9 lights with an RSM (its point light's 6 cube faces one), 15 shadow maps of 7 lights: 3
frames at the budget of 4 when all are stale).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.frame import Frame
from app.scene import DirectionalLight, load_scene
from app.settings import MAX_AREA_LIGHTS, Settings
from app.shaders import ShaderLibrary
from app.viewer import Viewer
from app.probe import fit_rect

SCENE = """
name = "live"
[camera]
position = [2.2, 1.6, 2.6]
target = [0.0, 0.3, 0.0]
up = [0.0, 1.0, 0.0]
fov_y = 50.0
[[mesh]]
primitive = "plane"
size = [4.0, 4.0]
albedo = [0.7, 0.7, 0.7]
texture = "checker.png"
uv_scale = [6.0, 6.0]
[[mesh]]
primitive = "box"
size = [0.5, 0.5, 0.05]
translate = [0.6, 0.5, 1.3]
albedo = [0.0, 0.0, 0.0]
transmittance = [0.9, 0.6, 0.3]
[[mesh]]
primitive = "box"
size = [0.8, 0.8, 0.8]
translate = [0.0, 0.4, 0.0]
albedo = [0.8, 0.3, 0.2]
[[mesh]]
primitive = "box"
size = [0.3, 0.05, 0.3]
translate = [-1.2, 1.2, -0.8]
albedo = [0.5, 0.5, 0.5]
emission = [6.0, 6.0, 5.0]
[[mesh]]
primitive = "sphere"
radius = 0.35
translate = [0.9, 0.35, 0.6]
albedo = [0.3, 0.6, 0.8]
[[mesh]]
file = "cutout.glb"
rotate_deg = [70.0, 0.0, 0.0]
translate = [-0.9, 0.7, 0.5]
[sun]
direction = [0.4, 1.0, 0.3]
irradiance = [3.0, 3.0, 3.0]
[sky]
radiance = [0.1, 0.12, 0.15]
dome_lights = 4
[[spot]]
position = [1.0, 2.0, -1.0]
direction = [-0.4, -1.0, 0.4]
intensity = [4.0, 4.0, 4.0]
cutoff_deg = 35.0
[[point]]
position = [-0.8, 0.9, 1.0]
intensity = [1.0, 1.0, 1.0]
"""

# the same scene under an analytic sky, which Frame.set_sun makes again for each sun direction
MODEL_SKY = SCENE.replace("""[sky]
radiance = [0.1, 0.12, 0.15]
""", """[sky]
model = "preetham"
intensity = 0.02
""")
assert MODEL_SKY != SCENE

# buffers a setting leaves unwritten, by design: the pass that fills them does not run, and the
# composite takes black, white or nothing in their place (Frame.indirect_texture,
# Frame.obscurance_texture); a live frame keeps what they held, a fresh one its cleared targets
OBSCURANCE = {"obscurance_raw", "obscurance_blur_h", "obscurance_final"}
UNUSED = {
    "indirect": {"e_indirect", "pixel_mode"} | OBSCURANCE,
    "ao": OBSCURANCE,
    "shading": {"pixel_mode"},
    "ao_blur": {"obscurance_blur_h"},
}

BASE = Settings(width=96, height=64, shadow_size=256, rsm_size=32, vpls=64, area_lights=2, ao_samples=4)
FRAMES = 3  # frames a fresh Frame renders; a live one renders at least as many, until the pool caught up (_settle)

# (id, settings changes) applied through the panel's path
SETTINGS_CASES = [
    ("direct", dict(direct=False)),
    ("indirect", dict(indirect=False)),
    ("ao", dict(ao=False)),
    ("edge_aa", dict(edge_aa=False)),
    ("light_culling", dict(light_culling=False)),
    ("spot_shadows", dict(spot_shadows=True)),
    ("dome_lights_more", dict(dome_lights=8)),
    ("dome_lights_0", dict(dome_lights=0)),
    ("area_lights_more", dict(area_lights=4)),
    ("area_lights_0", dict(area_lights=0)),
    ("soft_area_shadows", dict(soft_area_shadows=False)),
    ("soft_dome_shadows", dict(soft_dome_shadows=True)),
    ("shadow_size", dict(shadow_size=512)),
    ("shadow_bias", dict(shadow_bias=4.0)),
    ("vpls", dict(vpls=32)),
    ("rsm_size_up", dict(rsm_size=64)),
    ("rsm_size_down", dict(rsm_size=16)),
    ("rsm_cache", dict(rsm_cache=False)),
    ("rsm_budget", dict(rsm_budget=1)),
    ("vpl_seed", dict(vpl_seed=7)),
    ("vpl_eps", dict(vpl_eps=1.0)),
    ("vpl_area_clamp", dict(vpl_area_clamp=0.0)),
    ("gather_points", dict(gather_points=1)),
    ("shading", dict(shading="pixel")),
    ("tile_4", dict(tile=4)),
    ("tile_16", dict(tile=16)),
    ("block_sky", dict(block_sky=False)),
    ("depth_threshold", dict(depth_threshold=0.1)),
    ("normal_threshold", dict(normal_threshold=0.05)),
    ("edge_threshold", dict(edge_threshold=0.5)),
    ("block_refine", dict(block_refine=0.0)),
    ("ao_samples", dict(ao_samples=8)),
    ("ao_radius", dict(ao_radius=0.2)),
    ("ao_alpha", dict(ao_alpha=1.0)),
    ("ao_strength", dict(ao_strength=1.0)),
    ("ao_blur", dict(ao_blur=False)),
    ("ao_resolution", dict(ao_resolution="half")),
    ("exposure", dict(exposure=1.5)),
    ("tone_map", dict(tone_map="reinhard")),
    ("anisotropy", dict(anisotropy=1)),
    ("resize", dict(width=80, height=48)),
]

# settings that change how a frame is made, not what it shows: the others must change the
# picture, or their case tests nothing
SAME_PICTURE = {"light_culling", "rsm_cache", "rsm_budget", "gather_points"}

# (id, sun sliders changed: the panel's azimuth / elevation / W/m^2 / size), in both scenes
SUN_CASES = [
    ("sun_azimuth", dict(sun_azimuth=120.0)),
    ("sun_elevation", dict(sun_elevation=25.0)),
    ("sun_intensity", dict(sun_intensity=6.0)),
    ("sun_off", dict(sun_intensity=0.0)),
    ("sun_size", dict(sun_size=2.0)),
]


def test_every_panel_setting_is_a_case():
    """Each field of Settings is changed by some case (a new field gets a case, or fails here)."""
    from dataclasses import fields

    covered = {k for _, changes in SETTINGS_CASES for k in changes}
    assert {f.name for f in fields(Settings)} == covered


@pytest.fixture(scope="module")
def shaders(ctx):
    return ShaderLibrary(ctx)


def _write_scene(path, text: str):
    """The scene file `text` at `path`, beside it its floor's 8x8 checker texture and a 0.8 m
    cut-out quad (alpha-tested checker holes) with a bumpy normal map."""
    from PIL import Image
    from trimesh.visual.material import PBRMaterial

    from conftest import quad_glb

    cells = (np.indices((64, 64)).sum(axis=0) // 8) % 2
    Image.fromarray(np.where(cells[..., None], 220, 40).astype(np.uint8).repeat(3, axis=2)).save(path.parent / "checker.png")
    y, x = np.indices((32, 32)) / 32.0 * 2 * math.pi * 3
    n = np.stack([0.4 * np.sin(x), 0.4 * np.cos(y), np.ones_like(x)], axis=-1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    rgba = np.full((32, 32, 4), 180, np.uint8)
    rgba[..., 3] = np.where(((np.indices((32, 32)) // 8).sum(axis=0) % 2) == 0, 255, 0)
    mat = PBRMaterial(baseColorTexture=Image.fromarray(rgba, "RGBA"), alphaMode="MASK", alphaCutoff=0.5,
                      normalTexture=Image.fromarray(np.round((n * 0.5 + 0.5) * 255).astype(np.uint8)))
    quad_glb(path.parent / "cutout.glb", 0.4, mat, uv_scale=2.0)
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory):
    return _write_scene(tmp_path_factory.mktemp("live") / "live.toml", SCENE)


@pytest.fixture(scope="module")
def model_sky_file(tmp_path_factory):
    return _write_scene(tmp_path_factory.mktemp("live") / "live-model.toml", MODEL_SKY)


def _bare_viewer(frame) -> Viewer:
    """A Viewer without a window: the attributes its settings and sun code reads."""
    v = Viewer.__new__(Viewer)
    v.frame, v.scene, v.pending, v.message = frame, frame.scene, {}, None
    v.refine, v.refine_n, v._still_key, v.accum, v._good_settings = 0, 0, None, None, None
    v._step_timer, v.replay, v.sim_time = None, None, 0.0
    v._sun_home = frame.scene.sun
    v._set_sun_controls(frame.scene.sun)
    return v


def _step(v: Viewer, n: int) -> None:
    for _ in range(n):
        v._render_settings(v.frame.camera)


def _settle(v: Viewer, camera=None) -> None:
    """FRAMES frames, then more until one renders no shadow map or RSM (the pool caught up with
    its budget of stale maps; with the pool off every frame renders them all)."""
    f = v.frame
    for n in range(FRAMES + 8):
        v._render_settings(camera or f.camera)
        caught_up = not f.settings.rsm_cache or not (f.counters.get("shadow_rendered") or f.counters.get("rsm_rendered"))
        if n + 1 >= FRAMES and caught_up:
            return
    raise AssertionError(f"the pool did not catch up in {n + 1} frames: {f.counters}")


def _buffers(frame) -> dict:
    """The radiance and every other texture of the frame's size (the atlases are compared by what they light)."""
    return {name: frame.read(name) for name, tex in frame.tex.items() if tuple(tex.size) == tuple(frame.size)}


def _with_sun(text: str, sun) -> str:
    """Scene TOML `text` with its [sun] table replaced by `sun`."""
    start = text.index("[sun]")
    end = text.index("\n[", start) + 1
    table = (f"[sun]\ndirection = {[float(x) for x in sun.direction]}\nirradiance = {[float(x) for x in sun.irradiance]}\n"
        f"angular_diameter_deg = {float(sun.angular_diameter_deg)}\n")
    return text[:start] + table + text[end:]


def _fresh(ctx, shaders, scene_file, settings) -> dict:
    scene = load_scene(scene_file)
    f = Frame(ctx, scene, settings, shaders=shaders)
    try:
        for _ in range(FRAMES):
            f.render()
        return _buffers(f)
    finally:
        f.release()


def _compare(live: dict, fresh: dict, what: str, unused=frozenset()) -> None:
    assert set(live) == set(fresh), f"{what}: buffers {sorted(set(live) ^ set(fresh))}"
    assert "radiance" in fresh and "display" in fresh
    bad = []
    for name in sorted(set(fresh) - set(unused)):
        a, b = live[name].astype(np.float64), fresh[name].astype(np.float64)
        if a.shape != b.shape or not np.allclose(a, b, rtol=1e-5, atol=1e-6, equal_nan=True):
            d = np.abs(a - b).max() if a.shape == b.shape else a.shape
            bad.append(f"{name} ({d})")
    assert not bad, f"{what}: differ from a fresh Frame: {', '.join(bad)}"


@pytest.fixture(scope="module")
def fresh_a(ctx, shaders, scene_file):
    return _fresh(ctx, shaders, scene_file, BASE)


@pytest.mark.parametrize("case, changes", SETTINGS_CASES, ids=[i for i, _ in SETTINGS_CASES])
def test_setting_changed_live_equals_fresh(ctx, shaders, scene_file, fresh_a, case, changes):
    b = BASE.with_(**changes)
    f = Frame(ctx, load_scene(scene_file), BASE, shaders=shaders)
    try:
        v = _bare_viewer(f)
        _step(v, 2)
        v.request(**changes)
        _settle(v)
        assert f.settings == b
        fresh_b = _fresh(ctx, shaders, scene_file, b)
        changed = fresh_b["radiance"].shape != fresh_a["radiance"].shape or any(
            not np.array_equal(fresh_b[k], fresh_a[k]) for k in ("radiance", "display"))
        assert changed == (case not in SAME_PICTURE)
        _compare(_buffers(f), fresh_b, "A -> B", UNUSED.get(case, ()))
        v.request(**{k: getattr(BASE, k) for k in changes})
        _settle(v)
        _compare(_buffers(f), fresh_a, "A -> B -> A")
    finally:
        f.release()
    g = Frame(ctx, load_scene(scene_file), b, shaders=shaders)  # and a Frame made at B, changed to A
    try:
        v = _bare_viewer(g)
        _step(v, 2)
        v.request(**{k: getattr(BASE, k) for k in changes})
        _settle(v)
        _compare(_buffers(g), fresh_a, "B -> A")
    finally:
        g.release()


@pytest.mark.parametrize("model_sky", [False, True], ids=["sky", "model_sky"])
@pytest.mark.parametrize("sliders", [c for _, c in SUN_CASES], ids=[i for i, _ in SUN_CASES])
def test_sun_changed_live_equals_fresh(ctx, shaders, scene_file, model_sky_file, fresh_a, sliders, model_sky, tmp_path):
    path = model_sky_file if model_sky else scene_file
    home = fresh_a if not model_sky else _fresh(ctx, shaders, path, BASE)
    f = Frame(ctx, load_scene(path), BASE, shaders=shaders)
    try:
        v = _bare_viewer(f)
        _step(v, 2)
        for k, val in sliders.items():
            setattr(v, k, val)
        v._apply_sun()
        _settle(v)
        sun = f.scene.sun
        assert isinstance(sun, DirectionalLight)
        # the fresh Frame's scene file has that sun (an analytic sky is made for it as the loader makes it)
        fresh_file = _write_scene(tmp_path / "fresh.toml", _with_sun(path.read_text(), sun))
        fresh_b = _fresh(ctx, shaders, fresh_file, BASE)
        assert not np.array_equal(fresh_b["radiance"], home["radiance"])
        _compare(_buffers(f), fresh_b, "sun A -> B")
        v.reset_sun()  # the panel's "reset sun": back to the scene's
        _settle(v)
        _compare(_buffers(f), home, "sun A -> B -> reset")
    finally:
        f.release()


def test_buffer_view_leaves_the_frame_as_it_was(ctx, shaders, scene_file, fresh_a):
    """The panel's buffer selection and pixel probe: drawing each buffer (its depth comparison
    turned off for the view, the display scaled with bilinear filtering, a false-colour view) and
    reading a texel of it between frames changes nothing the next frames render."""
    from app.probe import Probe
    from app.viewer import BufferView

    f = Frame(ctx, load_scene(scene_file), BASE, shaders=shaders)
    bv = BufferView(ctx, shaders)
    target_tex = ctx.texture((150, 90), 4)
    target = ctx.framebuffer([target_tex])
    try:
        v = _bare_viewer(f)
        _step(v, 1)
        probe = Probe(ctx)
        for name in sorted(f.tex):
            bv.draw(f, name, target, (150, 90), tone_map=1)
            probe.read(f.tex[name], f.tex[name].size[0] // 2, f.tex[name].size[1] // 2)
            _step(v, 1)
        bv.draw(f, "display", target, (150, 90), false_colour={"source": f.tex["radiance"], "scale": 683.0, "range": None})
        _settle(v)
        _compare(_buffers(f), fresh_a, "after the buffer view")
    finally:
        target.release()
        target_tex.release()
        bv.release()
        f.release()


# (a pass turned off, the buffers it no longer writes, what the view shows: a stand-in value or nothing)
IDLE_CASES = [
    ("ao", dict(ao=False), {"obscurance_final": 1.0, "obscurance_raw": 0.0, "obscurance_blur_h": 0.0}),
    ("ao_blur", dict(ao_blur=False), {"obscurance_blur_h": 0.0}),
    ("indirect", dict(indirect=False), {"e_indirect": 0.0, "obscurance_final": 1.0, "tile_normal": 0.0,
                                        "pixel_mode": 0.0, "rsm_flux": 0.0, "edge_weight": None}),
    ("pixel", dict(shading="pixel"), {"tile_position": 0.0, "tile_normal": 0.0, "block_irradiance": 0.0,
                                      "pixel_mode": 0.0, "e_indirect": None}),
    ("pixel_no_edge_aa", dict(shading="pixel", edge_aa=False), {"edge_weight": 0.0}),
]


@pytest.mark.parametrize("case, changes, shown", IDLE_CASES, ids=[c for c, *_ in IDLE_CASES])
def test_buffer_view_of_a_pass_turned_off_shows_no_old_texels(ctx, shaders, scene_file, case, changes, shown):
    """A buffer its pass no longer writes (obscurance, block shading, indirect light or edge AA
    turned off) is not shown with the texels of the frame before as if current: the view shows
    what the composite takes instead (A = 1, no indirect light: white, black) or nothing, and its
    line says the pass is off. None: still written (shown as before)."""
    from app.passes.base import release_gl
    from app.viewer import BufferView

    f = Frame(ctx, load_scene(scene_file), BASE, shaders=shaders)
    bv = BufferView(ctx, shaders)
    size = (150, 90)
    target_tex = ctx.texture(size, 4)
    target = ctx.framebuffer([target_tex])

    def view(name):
        bv.draw(f, name, target, size, tone_map=1)
        return np.frombuffer(target_tex.read(), np.uint8).reshape(size[1], size[0], 4)[..., :3].astype(int)

    try:
        v = _bare_viewer(f)
        _step(v, 2)
        before = {name: view(name) for name in shown}
        for name in shown:
            assert np.ptp(before[name]) > 0, f"{name}: flat before the change, the test shows nothing"
        v.request(**changes)
        _step(v, 2)
        for name, value in shown.items():
            got = view(name)
            if value is None:
                assert name not in f.unwritten() and bv.idle is None, f"{name} is written, and was said not to be"
                continue
            x, y, w, h = fit_rect(f.tex[name].size, size)
            inside = got[size[1] - y - h: size[1] - y, x: x + w]
            assert np.all(inside == round(255 * value)), f"{name}: shows {np.unique(inside)[:8]}, not {value}"
            assert not np.array_equal(got, before[name])
            assert f.unwritten().get(name), f"{name}: not said to be unwritten"
            assert "not written this frame" in bv.info and bv.idle, bv.info
        v.request(**{k: getattr(BASE, k) for k in changes})  # back on: shown as before
        _step(v, 2)
        for name in shown:
            view(name)
            assert bv.idle is None and name not in f.unwritten(), name
    finally:
        release_gl(ctx, target)
        target_tex.release()
        bv.release()
        f.release()


# settings that stop a pass writing some of its buffers, alone and with others
UNWRITTEN_CASES = [dict(indirect=False), dict(shading="pixel"), dict(shading="pixel", edge_aa=False), dict(edge_aa=False),
                   dict(indirect=False, edge_aa=False), dict(ao=False), dict(ao_blur=False), dict(ao_resolution="half"),
                   dict(ao_resolution="half", ao_blur=False), dict(block_sky=False), dict(direct=False),
                   dict(dome_lights=0), dict(direct=False, shading="pixel")]


def test_unwritten_lists_exactly_the_buffers_no_pass_wrote(ctx, shaders, scene_file):
    """Frame.unwritten() against what the passes write: every float buffer filled with NaN
    after a settings change, then one frame rendered; the buffers still all NaN are the ones it
    lists, and no other is left partly NaN. A buffer listed wrongly hides real data in the buffer
    view (and its probe); one left out shows an earlier frame's texels as if current. (The RSM
    atlas's tiles no light uses and the spot atlas's depth ranges, made for the soft-shadowed
    maps alone, are partly not written by design: not checked for part.)"""
    base = BASE.with_(rsm_cache=False, rsm_budget=64)  # (every map every frame: a cached map is no stale one)
    f = Frame(ctx, load_scene(scene_file), base, shaders=shaders)
    wrong = []
    try:
        for case in UNWRITTEN_CASES:
            for a, b in ((base, base.with_(**case)), (base.with_(**case), base)):
                f.update(a)
                f.render()
                f.update(b)
                f.render()
                filled = {}
                for name, tex in f.tex.items():
                    if tex.dtype in ("f4", "f2") and not getattr(tex, "depth", False) and tex.size != (1, 1):
                        tex.write(np.full(tex.width * tex.height * tex.components, np.nan, np.dtype(tex.dtype)).tobytes())
                        filled[name] = tex
                f.render()
                listed = f.unwritten()
                for name, tex in filled.items():
                    nan = float(np.isnan(np.frombuffer(tex.read(), np.dtype(tex.dtype))).mean())
                    part = 0.0 < nan < 1.0 and not name.startswith("rsm_") and name != "spot_range"
                    if (nan == 1.0) != (name in listed) or part:
                        wrong.append((case, "on" if b is base else "off", name, f"{nan:.3f} NaN", listed.get(name)))
    finally:
        f.release()
    assert not wrong, wrong


@pytest.mark.parametrize("changes", [dict(shading="pixel"), dict(shading="pixel", edge_aa=False), dict(indirect=False)],
                         ids=["pixel", "pixel_no_aa", "no_indirect"])
def test_aov_layers_after_a_live_change_are_a_fresh_frames(ctx, shaders, scene_file, changes):
    """`capture --aovs` and the viewer's F11 wrote the edge_weight and per_pixel layers from their
    textures whatever the settings: after block shading (or edge AA) was turned off in the viewer
    they were the last block-mode frame's. Now every layer after the change is a fresh Frame's."""
    from app.capture import aov_layers

    f = Frame(ctx, load_scene(scene_file), BASE, shaders=shaders)
    try:
        v = _bare_viewer(f)
        _step(v, 2)
        before = aov_layers(f)
        assert np.ptp(before["per_pixel"]) > 0 and np.ptp(before["edge_weight"]) > 0
        v.request(**changes)
        _step(v, 2)
        live = aov_layers(f)
    finally:
        f.release()
    g = Frame(ctx, load_scene(scene_file), BASE.with_(**changes), shaders=shaders)
    try:
        g.render()
        fresh = aov_layers(g)
    finally:
        g.release()
    assert set(live) == set(fresh) == set(before)
    assert not np.array_equal(live["per_pixel"], before["per_pixel"]), "per_pixel: the block-mode frame's layer"
    for k in ("per_pixel", "edge_weight"):
        np.testing.assert_allclose(live[k], fresh[k], atol=1e-6, err_msg=k)


def test_camera_moved_live_equals_fresh(ctx, shaders, scene_file):
    """A camera the controller moved (fly, orbit, R) is handed to render(): no view-dependent state stays."""
    import dataclasses

    scene = load_scene(scene_file)
    moved = dataclasses.replace(scene.camera, position=np.array([-2.0, 2.5, 1.0]), fov_y=40.0)
    g = Frame(ctx, load_scene(scene_file), BASE, shaders=shaders)
    try:
        for _ in range(FRAMES):
            g.render(camera=moved)
        fresh = _buffers(g)
    finally:
        g.release()
    f = Frame(ctx, scene, BASE, shaders=shaders)
    try:
        v = _bare_viewer(f)
        _step(v, 2)
        _settle(v, moved)
        _compare(_buffers(f), fresh, "camera moved")
    finally:
        f.release()


def test_refused_setting_taken_back_equals_fresh(ctx, shaders, scene_file, tmp_path):
    """A change a pass refuses as it renders (more spot shadow maps than the atlas holds) is taken
    back by the viewer; the frames after it are those of a fresh Frame at the settings kept, though
    the refused frame got partway (its lights planned, its atlases sized)."""
    points = "".join(f"[[point]]\nposition = [{-1.5 + 0.04 * i:.3f}, 1.5, -1.5]\nintensity = [0.01, 0.01, 0.01]\n"
                     for i in range(70))
    path = _write_scene(tmp_path / "many-points.toml", SCENE + points)
    a = BASE.with_(spot_shadows=True)
    f = Frame(ctx, load_scene(path), a, shaders=shaders)
    try:
        v = _bare_viewer(f)
        said = []
        v._say = lambda text, error=False: said.append((text, error))
        _step(v, 2)
        v.request(area_lights=MAX_AREA_LIGHTS)
        _step(v, 1)
        assert f.settings == a and said and said[-1][1] and "area_lights not applied" in said[-1][0]
        _settle(v)
        _compare(_buffers(f), _fresh(ctx, shaders, path, a), "refused, taken back")
    finally:
        f.release()


def test_refined_still_view_after_a_live_change_equals_fresh(ctx, shaders, model_sky_file, tmp_path):
    """A still view's refined mean (`--refine`) after the sun moved under an analytic sky (the sun
    and its 12 dome lights changed: 13 stale maps, 4 re-rendered a frame) is a fresh view's: the
    frames the pool still re-rendered maps in are not samples of the view (they stayed in the mean)."""
    s = BASE.with_(dome_lights=12)

    def converged(v, n=6):
        v.refine = n
        for _ in range(n + 8):
            v._render_settings(v.frame.camera)
            if v.refine_n >= n:
                return v.accum.mean()
        raise AssertionError(f"{v.refine_n} of {n} samples")

    f = Frame(ctx, load_scene(model_sky_file), s, shaders=shaders)
    try:
        v = _bare_viewer(f)
        converged(v)
        v.sun_azimuth = 120.0
        v._apply_sun()
        live = converged(v)
        fresh_file = _write_scene(tmp_path / "fresh.toml", _with_sun(model_sky_file.read_text(), f.scene.sun))
    finally:
        f.release()
    g = Frame(ctx, load_scene(fresh_file), s, shaders=shaders)
    try:
        fresh = converged(_bare_viewer(g))
    finally:
        g.release()
    assert np.allclose(live, fresh, rtol=1e-5, atol=1e-6), np.abs(live - fresh).max()


def test_anisotropy_changed_live_re_renders_the_rsms_and_only_cut_out_shadow_maps(ctx, shaders, tmp_path):
    """The texture filtering changed live re-renders every RSM (they sample the base colours);
    the shadow maps sample a texture only in a cut-out's alpha test: without cut-outs none is
    re-rendered (they all were: at the default settings this scene's 85 shadow maps took 22
    frames at 4 a frame before the still view refined), and the frame is still a fresh one's.
    The budget counts lights, an area-light sample's 3 RSM tiles (its hemicube) one: at the
    default settings this scene's 23 lights (60 tiles; its point light's 6 faces one light, 28
    lights when each face was one) take 6 frames at 4 a frame; counting tiles, its 92 of 5 a
    sample took 23."""
    start = SCENE.index('[[mesh]]\nfile = "cutout.glb"')
    path = _write_scene(tmp_path / "no-cutout.toml", SCENE[:start] + SCENE[SCENE.index("[sun]"):])
    f = Frame(ctx, load_scene(path), BASE, shaders=shaders)
    try:
        assert not f.gpu.has_cutouts
        v = _bare_viewer(f)
        _step(v, 2)
        n_rsm = len(f.rsm_keys)  # (its area-light samples' RSMs: a hemicube of 3 tiles each)
        n_lights = len(set(f.rsm_lights))
        assert n_lights > BASE.rsm_budget and n_rsm > n_lights
        v.request(anisotropy=1)
        rendered = []
        for _ in range(-(-n_lights // BASE.rsm_budget)):
            _step(v, 1)
            rendered.append((f.counters["shadow_rendered"], f.counters["rsm_rendered"]))
        assert f.stale_maps == 0, (f.stale_maps, rendered)
        assert all(shadow == 0 for shadow, _ in rendered) and sum(r for _, r in rendered) == n_rsm, rendered
        _settle(v)
        _compare(_buffers(f), _fresh(ctx, shaders, path, BASE.with_(anisotropy=1)), "anisotropy, no cut-outs")
    finally:
        f.release()


def test_anisotropy_over_the_devices_limit_leaves_the_light_maps_cached(ctx, shaders, scene_file, monkeypatch):
    """A device whose most anisotropy is under the setting (the default 8 where GL allows 4)
    clamps what a texture takes (moderngl: to ctx.max_anisotropy): the G-buffer pass, which
    compared the setting with the texture's value, set it again every frame and took each for a
    change of filtering. Every RSM and cut-out shadow map was stale every frame, 4 re-rendered a
    frame for good, and a still view never refined."""
    import moderngl

    most = 4.0
    prop = moderngl.Texture.anisotropy
    monkeypatch.setattr(moderngl.Texture, "anisotropy",
                        property(prop.fget, lambda tex, value: prop.fset(tex, min(value, most))))
    f = Frame(ctx, load_scene(scene_file), BASE, shaders=shaders)
    try:
        v = _bare_viewer(f)
        v.refine = 4
        _step(v, 2)
        assert f.gpu.meshes[0].texture.anisotropy == most
        rendered = []
        for _ in range(6):
            _step(v, 1)
            rendered.append((f.counters["shadow_rendered"], f.counters["rsm_rendered"], f.stale_maps))
        assert rendered == [(0, 0, 0)] * 6, rendered
        assert v.refine_n == 4
    finally:
        f.release()
