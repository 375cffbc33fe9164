"""The shader library: includes, stage defines, errors that name the original file and line."""

import itertools
from pathlib import Path

import pytest

from app.errors import ShaderError
from app.passes.composite import composite_defines, tonemap_defines
from app.passes.obscurance import obscurance_defines
from app.passes.shadow import RANGE_CELL
from app.settings import TONE_MAPS
from app.shaders import ShaderLibrary
from conftest import sources_matching

FIX = Path(__file__).parent / "fixtures" / "shaders"


@pytest.fixture
def lib(ctx):
    return ShaderLibrary(ctx, FIX)


def test_error_in_main_file_names_file_and_line(lib):
    with pytest.raises(ShaderError) as e:
        lib.program(vertex_shader="../../../shaders/fullscreen.vert", fragment_shader="broken.frag")
    msg = str(e.value)
    assert msg.startswith("shaders/broken.frag:6: "), msg
    assert "undeclared_thing" in msg


def test_error_in_include_names_the_include(lib):
    with pytest.raises(ShaderError) as e:
        lib.program(vertex_shader="../../../shaders/fullscreen.vert", fragment_shader="broken_include.frag")
    msg = str(e.value)
    assert msg.startswith("shaders/include/bad.glsl:4: "), msg


def test_include_cycle_is_refused(lib):
    with pytest.raises(ShaderError, match="cycle"):
        lib.source("cycle.frag")


def test_stage_and_user_defines_follow_version(lib):
    src = lib.source("uses_define.frag", {"FRAGMENT_SHADER": None, "VALUE": "0.5"})
    lines = src.text.splitlines()
    assert lines[0] == "#version 430"
    assert "#define FRAGMENT_SHADER" in lines[1:3] and "#define VALUE 0.5" in lines[1:3]


def test_missing_uniform_is_an_error_naming_it(lib):
    prog = lib.program(vertex_shader="../../../shaders/fullscreen.vert", fragment_shader="uses_define.frag",
                       defines={"VALUE": "1.0"})
    prog.set(gain=2.0)
    with pytest.raises(ShaderError, match="'gian'"):
        prog.set(gian=2.0)


def test_all_product_shaders_compile(ctx):
    """Every shader of the product compiles (a regression net for the GLSL files)."""
    lib = ShaderLibrary(ctx)
    root = Path(lib.root)
    frags = sorted(p.name for p in root.glob("*.frag"))
    assert frags
    own_vertex = {"gbuffer.frag": "gbuffer.vert", "shadow.frag": "shadow.vert", "rsm.frag": "rsm.vert"}
    defines = {"spot_range.frag": {"SPOT_RANGE_CELL": RANGE_CELL}}  # its cell size, from app/passes/shadow.py
    for name in frags:
        lib.program(defines.get(name), vertex_shader=own_vertex.get(name, "fullscreen.vert"), fragment_shader=name).release()
    for comp in sorted(p.name for p in root.glob("*.comp")):
        lib.compute(comp, {"TILE": 8}).release()  # TILE: tile_classify's tile, discontinuity's region
    # the programs made per set of inputs: each #ifdef branch compiles only in its variant (the
    # plain compile above is the composite of a frame with no sky, no indirect light, no glass)
    for key in itertools.product((0, 1, 2), *[(False, True)] * 4):
        if key[2] and not key[1]:  # (obscurance without indirect light: not a frame's set)
            continue
        lib.program(composite_defines(*key), vertex_shader="fullscreen.vert", fragment_shader="composite.frag").release()
    for alpha in (2.0, 1.0):
        lib.program(obscurance_defines(alpha), vertex_shader="fullscreen.vert", fragment_shader="ambient_obscurance.frag").release()
    for tone_map, aa in itertools.product(TONE_MAPS, (False, True)):
        lib.program(tonemap_defines(tone_map, aa), vertex_shader="fullscreen.vert", fragment_shader="tonemap.frag").release()


def test_a_frame_that_fails_to_build_frees_what_it_made(ctx, monkeypatch):
    """A pass that cannot be built (a shader that does not compile, found when the viewer reloads
    a scene) must not leave the passes built before it, and the scene's buffers, on the GPU."""
    from app.frame import Frame
    from app.passes import base
    from app.passes.obscurance import ObscurancePass
    from app.scene import load_scene
    from app.settings import Settings

    released = []
    real = base.Pass.release
    monkeypatch.setattr(base.Pass, "release", lambda self: (released.append(self.name), real(self)))

    def broken(self, frame):
        raise ShaderError("shaders/ambient_obscurance.frag:1: error: (a test)")

    monkeypatch.setattr(ObscurancePass, "__init__", broken)
    with pytest.raises(ShaderError, match="a test"):
        Frame(ctx, load_scene("cornell"), Settings(width=32, height=24))
    assert released[:3] == ["block_gather", "gather", "discontinuity"] and released[-1] == "gbuffer", released


def test_raw_depth_samplers_are_made_in_one_place(tmp_path, render, monkeypatch):
    """The sampler objects over the depth atlases' raw depths (the soft shadows' blocker search in
    the direct pass, the spot atlas's depth ranges) all come from base.raw_depth_sampler: nearest,
    clamped, no comparison."""
    import moderngl

    from app.passes import base
    from conftest import FLOOR, PLANE_AND_BOX, write_scene

    emitter = ('[[mesh]]\nprimitive = "plane"\nsize = [0.5, 0.5]\nrotate_deg = [180.0, 0.0, 0.0]\n'
               'translate = [0.0, 2.0, 0.0]\nalbedo = [0.0, 0.0, 0.0]\nemission = [5.0, 5.0, 5.0]\n')
    body = 'name = "raw"\n[camera]\nposition = [0.0, 2.0, 4.0]\ntarget = [0.0, 0.0, 0.0]\n' + FLOOR + PLANE_AND_BOX + emitter
    made = []
    real = base.raw_depth_sampler

    def spy(ctx, texture=None):
        made.append(real(ctx, texture))
        return made[-1]

    monkeypatch.setattr("app.passes.direct.raw_depth_sampler", spy)
    monkeypatch.setattr("app.passes.shadow.raw_depth_sampler", spy)
    f = render(write_scene(tmp_path, body), frames=2, soft_dome_shadows=True, area_lights=2, indirect=False,
               ao=False, shadow_size=256, width=32, height=24)
    owned = [f.passes["shadow"].ranges.depth, *f.passes["direct"].depth_samplers.values()]
    assert len(owned) == 3 and all(any(s is m for m in made) for s in owned)
    for s in owned:
        # (moderngl reads a sampler without a comparison back as "?")
        assert s.filter == (moderngl.NEAREST, moderngl.NEAREST) and s.compare_func in ("", "?")
        assert not s.repeat_x and not s.repeat_y


def test_an_error_names_the_variant_of_the_defines(lib):
    """A file compiled with several sets of defines (the composite's INDIRECT, AO, GLASS, SKY_MODE,
    the obscurance's ALPHA_2) names the set that failed: the message named the file and line alone,
    though the line may compile in every other variant."""
    with pytest.raises(ShaderError) as e:
        lib.program(vertex_shader="../../../shaders/fullscreen.vert", fragment_shader="broken.frag",
                    defines={"GLASS": None, "SKY_MODE": 1})
    msg = str(e.value)
    assert msg.startswith("shaders/broken.frag:6: "), msg
    assert msg.endswith(" (with GLASS, SKY_MODE=1)") and "\n" not in msg, msg
    prog = lib.program(vertex_shader="../../../shaders/fullscreen.vert", fragment_shader="uses_define.frag",
                       defines={"VALUE": "1.0"})
    with pytest.raises(ShaderError, match=r"uses_define.frag \(with VALUE=1.0\): uniform 'gian'"):
        prog.set(gian=2.0)


def test_one_definition_of_the_rec709_luminance():
    """images.LUMA_709 is the luminance of linear RGB in Python, include/common.glsl's luminance()
    in GLSL (the two the same coefficients); no source file of the renderer, its shaders or its
    scripts (app/, shaders/, bench/, tools/, docs/) writes one of them out again, in any spelling
    of the number (`.7152` is GLSL's and Python's too; composite's exposure metering, the
    viewer's, the VPL draw and the false colour view did). Tests may: they check the two."""
    import re

    from app import ROOT
    from app.images import LUMA_709

    glsl = (ROOT / "shaders" / "include" / "common.glsl").read_text()
    m = re.search(r"float\s+luminance\s*\(\s*vec3\s+(\w+)\s*\)\s*\{\s*return\s+dot\s*\(\s*\1\s*,\s*vec3\s*\(([^)]*)\)\s*\)\s*;\s*\}",
                  glsl)
    assert m, "common.glsl: luminance() not found"
    assert [float(x) for x in m.group(2).split(",")] == LUMA_709.tolist()
    coefficient = re.compile(r"(?<![\w.])0*\.(?:2126|7152|0722)0*(?![\d.])")  # (GLSL: 0.7152f too)
    copies = sources_matching(coefficient)
    assert copies == ["app/images.py", "shaders/include/common.glsl"], copies
