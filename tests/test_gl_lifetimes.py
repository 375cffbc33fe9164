"""GL objects over a long session: what a Frame, a setting changed live or a scene opened makes
is released when it is replaced, and the shader programs are compiled once per variant (the
ShaderLibrary's), not again by every Frame."""

from __future__ import annotations

import collections
import shutil

import moderngl
import numpy as np
import pytest

from app import SHADER_DIR
from app.errors import ShaderError
from app.frame import Frame
from app.scene import load_scene
from app.settings import Settings
from app.shaders import ShaderLibrary
from test_live_settings import SCENE, _write_scene

MAKERS = ("texture", "depth_texture", "texture_array", "texture_cube", "texture3d", "buffer", "framebuffer",
          "renderbuffer", "depth_renderbuffer", "program", "compute_shader", "vertex_array", "sampler")
SETTINGS = Settings(width=64, height=48, vpls=32, rsm_size=16, shadow_size=256, area_lights=2, ao_samples=4)


@pytest.fixture
def census(monkeypatch):
    """Every GL object made through the context's methods; census() -> ({kind: made}, {kind: alive}:
    made and not released)."""
    made = []
    for name in MAKERS:
        real = getattr(moderngl.Context, name)

        def spy(self, *args, _real=real, **kw):
            made.append(_real(self, *args, **kw))
            return made[-1]

        monkeypatch.setattr(moderngl.Context, name, spy)

    def count() -> tuple[collections.Counter, collections.Counter]:
        kinds = [type(o).__name__ for o in made]
        return (collections.Counter(kinds),
                collections.Counter(k for k, o in zip(kinds, made) if not isinstance(o.mglo, moderngl.InvalidObject)))

    return count


PROGRAMS = ("Program", "ComputeShader")


@pytest.mark.parametrize("shared", [False, True], ids=["own_library", "shared_library"])
def test_frames_made_one_after_another_compile_once_and_release_the_rest(ctx, census, tmp_path, shared):
    """The viewer's reloads and scenes opened (one library passed on to each next Frame): only the
    first Frame compiles programs (each compiled its ~24 again, and the process grew ~0.15 MB a
    reload), and nothing else a Frame made stays after its release. A Frame made without a
    library (a script's, in a loop) makes its own and releases it with everything else."""
    scene = _write_scene(tmp_path / "live.toml", SCENE)  # (glass, cut-outs, maps, spot, point and area lights)
    lib = ShaderLibrary(ctx) if shared else None
    counts = []
    for _ in range(3):
        f = Frame(ctx, load_scene(scene), SETTINGS, shaders=lib)
        f.render()
        f.release()
        counts.append(census())
    (made1, alive1), (made2, alive2), (made3, alive3) = counts
    compiled = [sum(m[k] for k in PROGRAMS) for m in (made1, made2, made3)]
    assert compiled[0] > 10
    if shared:
        assert compiled[2] == compiled[1] == compiled[0], f"programs compiled, in all, after each Frame: {compiled}"
        assert set(alive1) <= set(PROGRAMS)  # the library's programs alone stay
        assert alive3 == alive2 == alive1
        lib.release()
    else:
        assert not (alive1 or alive2 or alive3), (alive1, alive2, alive3)
    assert census()[1] == {}
    assert made3 - made2 == made2 - made1 if not shared else sum((made3 - made2).values()) > 20


def test_a_program_is_compiled_again_when_its_file_changes_or_it_was_released(ctx, tmp_path):
    """The library keys a program by its source text: an edited shader file is compiled again
    (the viewer's F5 after a shader edit), the unchanged one is not; one a caller released is
    made again rather than handed out dead."""
    (tmp_path / "v.vert").write_text("#version 430\nvoid main() { gl_Position = vec4(0.0, 0.0, 0.0, 1.0); }\n")
    frag = tmp_path / "f.frag"
    frag.write_text("#version 430\nout vec4 c;\nvoid main() { c = vec4(1.0); }\n")
    lib = ShaderLibrary(ctx, tmp_path)
    first = lib.program(vertex_shader="v.vert", fragment_shader="f.frag")
    assert lib.program(vertex_shader="v.vert", fragment_shader="f.frag") is first
    assert lib.program({"X": 1}, vertex_shader="v.vert", fragment_shader="f.frag") is not first  # another variant
    frag.write_text("#version 430\nout vec4 c;\nuniform float k;\nvoid main() { c = vec4(k); }\n")
    edited = lib.program(vertex_shader="v.vert", fragment_shader="f.frag")
    assert edited is not first and "k" in edited.glo
    edited.release()
    again = lib.program(vertex_shader="v.vert", fragment_shader="f.frag")
    assert not again.released and again is not edited
    assert lib.compiled == 4
    lib.release()
    assert first.released and again.released


# the panel's settings that replace GL objects of a live Frame (atlases, targets, buffers, programs' vertex arrays)
REPLACING = [dict(width=80, height=40), dict(shadow_size=512), dict(rsm_size=32), dict(spot_shadows=True),
             dict(area_lights=4), dict(dome_lights=8), dict(vpls=300), dict(shading="pixel"), dict(tile=4),
             dict(ao_resolution="half"), dict(ao=False), dict(tone_map="reinhard"), dict(soft_dome_shadows=True)]


def test_settings_changed_back_and_forth_keep_the_gl_objects_alive_the_same(ctx, census, tmp_path):
    """The viewer's panel changes a setting and back, again and again (Viewer._apply_pending ->
    Frame.update, as tests/test_live_settings.py drives it): after the first round trip, which
    makes each variant's objects, every later one leaves the same GL objects alive."""
    from test_live_settings import _bare_viewer, _step

    f = Frame(ctx, load_scene(_write_scene(tmp_path / "live.toml", SCENE)), SETTINGS)
    try:
        v = _bare_viewer(f)
        alive = []
        for _ in range(3):
            for changes in REPLACING:
                v.request(**changes)
                _step(v, 1)
                v.request(**{k: getattr(SETTINGS, k) for k in changes})
                _step(v, 1)
            alive.append(census()[1])
        assert alive[2] == alive[1], f"alive after the 2nd and 3rd rounds: {alive[1]} / {alive[2]}"
    finally:
        f.release()


@pytest.mark.parametrize("command", ["capture", "bench"])
def test_a_command_run_in_process_leaves_the_callers_context_current(ctx, tmp_path, command):
    """capture() and bench make an EGL context of their own and release it: the context current
    before (a script's, this session's) is current again, so a Frame made before renders on
    after it as before. (EGL kept the released one current: the caller's calls went to it, where
    their objects' names were its objects' or none, GL_INVALID_OPERATION: a ShaderLibrary's
    programs kept from one test to the next failed tests/test_bench.py after a bench run.)"""
    from app.cli import main

    lib = ShaderLibrary(ctx)
    f = Frame(ctx, load_scene("cornell"), SETTINGS, shaders=lib)
    try:
        f.render()
        before = f.image()
        argv = {"capture": ["capture", "cornell", "--out", str(tmp_path / "c.png")],
                "bench": ["bench", "cornell", "--frames", "1", "--warmup", "0", "--no-progress"]}[command]
        assert main([*argv, "--width", "32", "--height", "24"]) == 0
        f.render()  # (a GL error fails it: GLErrorWarning)
        assert np.array_equal(f.image(), before)
        g = Frame(ctx, load_scene("cornell"), SETTINGS, shaders=lib)  # its programs, compiled before the command
        g.render()
        assert np.array_equal(g.image(), before)
        g.release()
    finally:
        f.release()
        lib.release()


# pairs of Frames that share one library and use its programs with other uniforms, buffers and images
# (and uniforms alone: eps, thresholds, radii, exposure)
IN_TURN = [(dict(tile=4), dict(tile=16, vpls=96)),
           (dict(ao_resolution="half", ao_radius=0.3, ao_strength=1.0), dict(ao=False, shading="pixel", vpl_area_clamp=0.2)),
           (dict(soft_dome_shadows=True, dome_lights=8, tone_map="reinhard", exposure=1.0),
            dict(dome_lights=4, spot_shadows=True, shadow_bias=3.0, depth_threshold=0.2, normal_threshold=0.05,
                 vpl_eps=0.5))]


@pytest.mark.parametrize("a, b", IN_TURN, ids=["tiles_vpls", "ao", "dome_spots"])
def test_frames_sharing_programs_render_in_turn_as_each_alone(ctx, tmp_path, a, b):
    """Two Frames of other settings sharing one library, rendered in turn (the viewer's old Frame
    draws on after a reload whose first render failed; a script's Frames side by side): every
    buffer of every frame is, bit for bit, the one the same Frame renders alone with its own
    library: no pass leaves a uniform, a block or an image binding set on a program for the
    next Frame's frame."""
    scene = _write_scene(tmp_path / "live.toml", SCENE)

    def buffers(f) -> dict:
        f.render()
        return {name: f.read(name) for name in sorted(f.tex)}

    settings = [SETTINGS.with_(**a), SETTINGS.with_(**b)]
    alone = []
    for s in settings:
        f = Frame(ctx, load_scene(scene), s)
        alone.append([buffers(f) for _ in range(2)])
        f.release()
    lib = ShaderLibrary(ctx)
    frames = [Frame(ctx, load_scene(scene), s, shaders=lib) for s in settings]
    try:
        for k in range(2):
            for f, seq, changes in zip(frames, alone, (a, b)):
                got = buffers(f)
                assert got.keys() == seq[k].keys()
                differ = [name for name in got if not np.array_equal(got[name], seq[k][name], equal_nan=True)]
                assert not differ, f"frame {k} of the Frame of {changes}: {differ} differ from the Frame alone"
    finally:
        for f in frames:
            f.release()
        lib.release()


def test_a_shader_that_does_not_compile_is_not_kept(ctx, tmp_path):
    """A shader file broken (the viewer's reload after an edit) raises its file:line error each
    time it is asked for, and is not cached: fixed, it compiles and is the library's from then on."""
    comp = tmp_path / "k.comp"
    good = "#version 430\nlayout(local_size_x = 1) in;\nuniform float k;\nvoid main() { float x = k; }\n"
    comp.write_text(good.replace("float x = k;", "float x = k +;"))
    lib = ShaderLibrary(ctx, tmp_path)
    for _ in range(2):
        with pytest.raises(ShaderError, match=r"k\.comp:4: "):
            lib.compute("k.comp")
    assert lib.compiled == 0
    comp.write_text(good)
    prog = lib.compute("k.comp")
    assert not prog.released and lib.compute("k.comp") is prog and lib.compiled == 1
    lib.release()


def _fail_making_at(monkeypatch) -> list:
    """From then on the k-th GL object asked of the context (k: the list's one item, counted
    from 1 since it was set; None: none) is refused with moderngl.Error, as GL refuses one out
    of memory; [k, made so far]."""
    state = [None, 0]
    for name in MAKERS:
        real = getattr(moderngl.Context, name)

        def refuse(self, *args, _real=real, _name=name, **kw):
            state[1] += 1
            if state[1] == state[0]:
                raise moderngl.Error(f"the {state[0]}th GL object ({_name}) refused")
            return _real(self, *args, **kw)

        monkeypatch.setattr(moderngl.Context, name, refuse)
    return state


def _each_failure(state, make) -> list:
    """make() with the k-th GL object refused, for every k of those it makes: the k's it failed at."""
    state[:] = [None, 0]
    make()  # (the count of what it makes)
    failed = []
    for k in range(1, state[1] + 1):
        state[:] = [k, 0]
        if not make():
            failed.append(k)
    state[0] = None
    return failed


def test_a_frame_whose_making_fails_releases_what_it_made(ctx, census, monkeypatch, tmp_path):
    """A Frame whose making or first render fails at any GL object (refused: out of memory, a
    GL error) leaves no GL object alive of those it made: the scene's buffers and textures (a
    mesh's texture refused kept the buffers and textures made before it), a pass's buffers
    when its constructor failed, an atlas's, an RSM's, a tile pass's targets half made (the
    frame's release then failed on them too). A shader that does not compile, likewise."""
    scene = load_scene(_write_scene(tmp_path / "live.toml", SCENE))
    lib = ShaderLibrary(ctx)
    f = Frame(ctx, scene, SETTINGS, shaders=lib)
    f.render()  # (the programs it and its render compile: the library's, alive after)
    f.release()
    before = census()[1]
    state = _fail_making_at(monkeypatch)
    leaks = {}

    def make() -> bool:
        try:
            f = Frame(ctx, scene, SETTINGS, shaders=lib)
        except moderngl.Error:
            ok = False
        else:
            try:
                f.render()
                ok = True
            except moderngl.Error:
                ok = False
            f.release()
        if census()[1] != before:
            leaks[state[0]] = census()[1] - before
        return ok

    failed = _each_failure(state, make)
    assert len(failed) > 50 and not leaks, f"alive after a failure at the k-th GL object, by k: {leaks}"
    broken = tmp_path / "shaders"
    shutil.copytree(SHADER_DIR, broken)
    (broken / "gbuffer.frag").write_text((broken / "gbuffer.frag").read_text().replace("void main", "void main( garbage", 1))
    bad = ShaderLibrary(ctx, broken)
    for _ in range(3):
        with pytest.raises(ShaderError, match="gbuffer.frag"):
            Frame(ctx, scene, SETTINGS, shaders=bad)
    assert census()[1] == before
    lib.release()
    bad.release()


def test_the_viewers_failed_reloads_leave_no_gl_objects(ctx, census, monkeypatch, tmp_path):
    """The viewer's reload (F5, a watched file saved) whose new Frame fails to be made or to
    render leaves the shown scene and its GL objects as they were, and nothing of the new one:
    a user mending a scene with file watching on made and abandoned a partial Frame each save."""
    from test_live_settings import _bare_viewer

    lib = ShaderLibrary(ctx)
    f = Frame(ctx, load_scene(_write_scene(tmp_path / "live.toml", SCENE)), SETTINGS, shaders=lib)
    v = _bare_viewer(f)
    v.ctx, v.shaders, v.watcher, v._loads, v._camera_flags = ctx, lib, None, 0, {}
    try:
        state = _fail_making_at(monkeypatch)
        f.render()
        alive = census()[1]
        v.frame.release()  # (a reload's Frame makes what this one made: their count)
        state[1] = 0
        v.frame = f = Frame(ctx, v.scene, SETTINGS, shaders=lib)
        f.render()
        assert census()[1] == alive
        leaks, made = {}, state[1]
        for k in range(1, made + 1):
            state[:] = [k, 0]
            assert not v.reload()
            if census()[1] != alive:
                leaks[k] = census()[1] - alive
        state[0] = None
        assert made > 50 and not leaks, f"alive after a reload failed at the k-th GL object, by k: {leaks}"
        assert v.message_is_error and v.message.startswith("reload failed")
    finally:
        v.frame.release()
        lib.release()


def test_the_shown_frame_draws_as_before_after_failed_reloads(ctx, monkeypatch, tmp_path):
    """A reload whose new Frame fails at any GL object releases that Frame's objects alone: the
    shown Frame (sharing the viewer's ShaderLibrary) draws on, bit for bit as before."""
    from test_live_settings import _bare_viewer

    lib = ShaderLibrary(ctx)
    f = Frame(ctx, load_scene(_write_scene(tmp_path / "live.toml", SCENE)), SETTINGS.with_(rsm_cache=False), shaders=lib)
    v = _bare_viewer(f)
    v.ctx, v.shaders, v.watcher, v._loads, v._camera_flags = ctx, lib, None, 0, {}
    try:
        for _ in range(3):
            f.render()
        before = f.read("display").copy()
        f.render()
        assert np.array_equal(f.read("display"), before)  # (a still scene: each frame the same)
        state = _fail_making_at(monkeypatch)
        g = Frame(ctx, f.scene, f.settings, shaders=lib)  # (a reload's Frame and render make as many: their count)
        g.render()
        g.release()
        made = state[1]
        for k in range(1, made + 1, 3):
            state[:] = [k, 0]
            assert not v.reload() and v.frame is f
            state[0] = None
            f.render()
            assert np.array_equal(f.read("display"), before), f"the shown frame drew otherwise after a reload failed at {k}"
        assert made > 50
    finally:
        v.frame.release()
        lib.release()


def test_a_mesh_texture_whose_mipmaps_fail_is_released(ctx, census, monkeypatch, tmp_path):
    """A mesh's texture made but then refused its mipmaps (out of memory) went unreleased: the
    scene's objects made before it were freed, it was not."""
    scene = load_scene(_write_scene(tmp_path / "live.toml", SCENE))
    before = census()[1]

    def refused(self):
        raise moderngl.Error("out of memory")

    monkeypatch.setattr(moderngl.Texture, "build_mipmaps", refused)
    with pytest.raises(moderngl.Error, match="out of memory"):
        Frame(ctx, scene, SETTINGS)
    assert census()[1] == before


@pytest.mark.parametrize("settings", [SETTINGS, SETTINGS.with_(spot_shadows=True, shading="pixel", ao_resolution="half")],
                         ids=["block", "pixel"])
def test_a_frame_whose_shader_fails_says_so_and_releases_what_it_made(ctx, census, tmp_path, settings):
    """Each shader file broken in turn (an edit being mended, the viewer's reload): the Frame, in
    its making or its first render, raises that file's own error (its release of what it made
    raised nothing of its own in its place) and leaves no GL object but the library's programs."""
    scene = load_scene(_write_scene(tmp_path / "live.toml", SCENE))
    broken = tmp_path / "shaders"
    failed = []
    for source in sorted(p.name for p in SHADER_DIR.iterdir() if p.suffix in (".vert", ".frag", ".comp")):
        shutil.rmtree(broken, ignore_errors=True)
        shutil.copytree(SHADER_DIR, broken)
        (broken / source).write_text((broken / source).read_text().replace("void main", "void main( garbage", 1))
        lib = ShaderLibrary(ctx, broken)
        before = census()[1]
        try:
            f = Frame(ctx, scene, settings, shaders=lib)
            try:
                f.render()
            finally:
                f.release()
        except ShaderError as exc:
            assert source in str(exc), exc
            failed.append(source)
        alive = census()[1] - before
        assert set(alive) <= set(PROGRAMS), f"{source} broken: {alive} alive"
        lib.release()
    # (all but the viewer's accumulate.comp and view_buffer.frag, and the other shading's gather)
    assert len(failed) >= 19 and {"gbuffer.frag", "shadow.frag", "rsm.frag", "composite.frag", "tonemap.frag"} <= set(failed)


def _edit(root, name: str, k: int) -> None:
    """Shader file `name` under root edited as a user saves it: a comment added (another text, the same program)."""
    path = root / name
    path.write_text(path.read_text() + f"// edit {k}\n")


# files edited in turn: an include most programs read, a vertex shader, one compute shader, one fragment shader
EDITED = ["include/common.glsl", "fullscreen.vert", "discontinuity.comp", "tonemap.frag"]


def test_shader_edits_and_reloads_keep_a_bounded_number_of_programs(ctx, census, tmp_path):
    """The viewer's live shader editing (a shader saved, then F5 or a watched scene file saved:
    the reload's Frame, first rendered, then the old one released, as Viewer._swap_scene does):
    the programs the old Frame alone used are released with it. The library kept every text it
    ever compiled until the window closed, the GL objects growing with each edit; the picture
    stays bit for bit the same."""
    root = tmp_path / "shaders"
    shutil.copytree(SHADER_DIR, root)
    lib = ShaderLibrary(ctx, root)
    scene = load_scene(_write_scene(tmp_path / "live.toml", SCENE))
    settings = SETTINGS.with_(rsm_cache=False)
    f = Frame(ctx, scene, settings, shaders=lib)
    try:
        f.render()
        first = f.read("display").copy()
        programs = sum(census()[1][k] for k in PROGRAMS)
        compiled, alive = [], []
        for k in range(2 * len(EDITED)):
            _edit(root, EDITED[k % len(EDITED)], k)
            before = lib.compiled
            g = Frame(ctx, scene, settings, shaders=lib)
            g.render()
            f.release()
            f = g
            assert np.array_equal(f.read("display"), first), f"edit {k}: the picture changed"
            compiled.append(lib.compiled - before)
            alive.append(sum(census()[1][k] for k in PROGRAMS))
        assert all(n > 0 for n in compiled), compiled  # (each edit compiled the programs that read the file)
        assert alive == [programs] * len(alive), f"programs alive after each edit (before: {programs}): {alive}"
        assert lib.alive == programs
    finally:
        f.release()
        lib.release()
    assert census()[1] == {}


def test_a_live_frame_keeps_the_programs_an_edit_superseded(ctx, census, tmp_path):
    """Two Frames sharing a library, one made before a shader edit and one after: the old one
    renders on with its programs, bit for bit, while the new one lives and after it is released;
    its superseded programs go when it is released, not before. A program asked for outside any
    Frame (a script's) is kept until the library is released."""
    root = tmp_path / "shaders"
    shutil.copytree(SHADER_DIR, root)
    lib = ShaderLibrary(ctx, root)
    scene = load_scene(_write_scene(tmp_path / "live.toml", SCENE))
    settings = SETTINGS.with_(rsm_cache=False)

    def alive() -> int:
        return sum(census()[1][k] for k in PROGRAMS)

    kept = lib.program(vertex_shader="fullscreen.vert", fragment_shader="tonemap.frag")
    old = Frame(ctx, scene, settings, shaders=lib)
    try:
        old.render()
        want = old.read("display").copy()
        alone = alive()
        _edit(root, "include/common.glsl", 0)
        _edit(root, "tonemap.frag", 0)
        new = Frame(ctx, scene, settings, shaders=lib)
        new.render()
        both = alive()
        assert both > alone
        for f in (old, new, old):
            f.render()
            assert np.array_equal(f.read("display"), want)
        new.release()
        assert alive() == both  # (the new texts are current: kept for the next Frame)
        old.render()
        assert np.array_equal(old.read("display"), want)
        old.release()
        left = alive()
        fresh = ShaderLibrary(ctx, root)  # what one Frame of the edited files compiles
        g = Frame(ctx, scene, settings, shaders=fresh)
        g.render()
        g.release()
        edited = alive() - left
        fresh.release()
        assert left == edited + 1 and lib.alive == left, (left, edited)  # and the one asked for outside any Frame
        assert not kept.released
    finally:
        lib.release()
    assert kept.released and census()[1] == {}


def test_the_buffer_view_shows_an_edited_view_buffer_frag_after_a_reload(ctx, census, tmp_path):
    """The viewer's buffer view asks for its programs again at a reload (BufferView.reload, as the
    reload's Frame asks for the other shaders): an edit of view_buffer.frag is shown after it (the
    programs were kept for the window's lifetime: never shown), and the programs of the texts
    edited away go (alive stays bounded over edits and reloads)."""
    from app.frame import read_texture
    from app.passes.base import release_gl
    from app.viewer import BufferView

    root = tmp_path / "shaders"
    shutil.copytree(SHADER_DIR, root)
    lib = ShaderLibrary(ctx, root)
    scene = load_scene(_write_scene(tmp_path / "live.toml", SCENE))
    f = Frame(ctx, scene, SETTINGS, shaders=lib)
    view = BufferView(ctx, lib)
    out = ctx.texture(f.size, 4)
    fbo = ctx.framebuffer([out])
    frag = root / "view_buffer.frag"
    try:
        f.render()

        def shown():
            view.draw(f, "display", fbo, f.size)
            return read_texture(out)[..., :3].astype(np.int32)

        plain = shown()
        assert plain.max() > 0
        frag.write_text(frag.read_text().replace("color = vec4(c, 1.0);", "color = vec4(1.0 - c, 1.0);"))
        assert np.array_equal(shown(), plain)  # (no reload yet: the programs it has)
        view.reload()
        assert np.abs(shown() - (255 - plain)).max() <= 1, "the edit was not shown after the reload"
        alive = lib.alive
        for k in range(4):
            _edit(root, "view_buffer.frag", k)
            view.reload()
            assert np.abs(shown() - (255 - plain)).max() <= 1
            assert lib.alive == alive, f"edit {k}: {lib.alive} programs alive, {alive} before"
    finally:
        release_gl(ctx, fbo)
        out.release()
        view.release()
        f.release()
        lib.release()
    assert census()[1] == {}


def test_a_buffer_view_released_after_a_draw_stopped_unbinds_its_stats_framebuffer(ctx, tmp_path, monkeypatch):
    """A draw that reads the view's stats (a position buffer's range) and stops before it binds
    its target (Ctrl-C, an error) leaves the stats framebuffer bound: the context holds it.
    BufferView.release released it as it was, a released framebuffer bound (moderngl binds it
    again after the next framebuffer is made: GL_INVALID_OPERATION); it unbinds it first
    (release_gl), and releases its framebuffer and textures."""
    from app import viewer
    from app.passes.base import release_gl

    f = Frame(ctx, load_scene(_write_scene(tmp_path / "s.toml", SCENE)), SETTINGS)
    out = ctx.texture(f.size, 4)
    fbo = ctx.framebuffer([out])
    view = viewer.BufferView(ctx, f.shaders)
    try:
        f.render()

        def stopped(*args):
            raise KeyboardInterrupt

        monkeypatch.setattr(viewer, "fit_rect", stopped)  # (after the stats read, before the target's use)
        with pytest.raises(KeyboardInterrupt):
            view.draw(f, "gbuf_position", fbo, f.size)
        assert ctx.fbo.glo == view.stats_fbo.glo
    finally:
        view.release()
        bound = ctx.fbo
        assert bound is None or not isinstance(bound.mglo, moderngl.InvalidObject), "a released framebuffer is bound"
        assert all(isinstance(o.mglo, moderngl.InvalidObject) for o in (view.stats_fbo, view.stats_tex, view.lut))
        release_gl(ctx, fbo)
        out.release()
        f.release()


def test_the_viewers_screen_reads_keep_one_framebuffer(ctx, census, monkeypatch):
    """Viewer.read_screen copies the window into a framebuffer of its own: one kept from read to
    read (a --screenshot run reads every frame; each read made a renderbuffer and a framebuffer
    and released them), made again at another window size, released with the viewer."""
    from app.passes.base import release_gl
    from app.viewer import Viewer

    windows = {}
    for size, colour in (((32, 24), (1.0, 0.0, 0.0)), ((20, 12), (0.0, 0.0, 1.0))):
        fbo = windows[size] = ctx.simple_framebuffer(size)
        fbo.clear(*colour, 1.0)
    shown = {}
    monkeypatch.setattr(moderngl.Context, "screen", property(lambda self: shown["fbo"]))  # (the window's)
    v = Viewer.__new__(Viewer)
    v.ctx, v._screen_copy = ctx, None
    made, alive = census()
    try:
        for k, (size, colour) in enumerate((((32, 24), [255, 0, 0]), ((20, 12), [0, 0, 255]))):
            v.fb_size, shown["fbo"] = size, windows[size]
            for _ in range(20):
                image = v.read_screen()
                assert image.shape == (size[1], size[0], 3) and (image == colour).all()
            assert census()[0] - made == {"Renderbuffer": k + 1, "Framebuffer": k + 1}  # (one each a size)
            assert census()[1] - alive == {"Renderbuffer": 1, "Framebuffer": 1}
        v._release_screen_copy()
        assert census()[1] == alive
    finally:
        for fbo in windows.values():
            attached = fbo.color_attachments
            release_gl(ctx, fbo)
            for a in attached:
                a.release()
