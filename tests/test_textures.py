"""glTF texture mapping that trimesh drops: KHR_texture_transform (offset, rotation, scale) on
the uvs, and a warning for a texture on another uv set than the first."""

from __future__ import annotations

import math
import re
import warnings

import numpy as np
import pytest
import trimesh
from PIL import Image

from app.images import write_exr, write_rgbe
from app.scene import load_scene
from conftest import TOP_DOWN_CAMERA, Gltf, edit_glb_json, load_with_warnings, quad_glb, write_scene

# the quadrants of the image (glTF: v = 0 is its top row), each another colour
QUADRANTS = {"top_left": (230, 40, 40), "top_right": (40, 230, 40), "bottom_left": (40, 40, 230),
             "bottom_right": (230, 230, 40)}


def _quad_glb(path, material_name="quad"):
    """A 2 x 2 m quad at y = 0 facing +Y, u along +x and v (OpenGL) along -z, textured with the
    four quadrants (64 x 64)."""
    tex = np.zeros((64, 64, 3), np.uint8)
    tex[:32, :32], tex[:32, 32:] = QUADRANTS["top_left"], QUADRANTS["top_right"]
    tex[32:, :32], tex[32:, 32:] = QUADRANTS["bottom_left"], QUADRANTS["bottom_right"]
    mat = trimesh.visual.material.PBRMaterial(name=material_name, baseColorTexture=Image.fromarray(tex))
    return quad_glb(path, 1.0, mat)


def _with_transform(src, dst, **xf):
    def change(doc):
        doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"].setdefault("extensions", {})[
            "KHR_texture_transform"] = xf
        doc.setdefault("extensionsUsed", []).append("KHR_texture_transform")
    return edit_glb_json(src, dst, change)


def _albedo(render, tmp_path, glb):
    scene = write_scene(tmp_path, 'name = "t"\n' + TOP_DOWN_CAMERA + f'[[mesh]]\nfile = "{glb.name}"\n'
                        '[sun]\ndirection = [0.0, 1.0, 0.0]\nirradiance = [1.0, 1.0, 1.0]\n', f"{glb.stem}.toml")
    f = render(scene, width=64, height=48, indirect=False, ao=False)
    return f.read("gbuf_albedo")[..., :3], f.read("gbuf_position")


def _linear(rgb):
    c = np.asarray(rgb, np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _colour_at(albedo, pos, x, z):
    """The albedo of the pixel nearest world (x, 0, z)."""
    d = (pos[..., 0] - x) ** 2 + (pos[..., 2] - z) ** 2 + (pos[..., 3] <= 0) * 1e9
    i = np.unravel_index(np.argmin(d), d.shape)
    return albedo[i]


def test_plain_quad_shows_the_quadrants_where_the_uvs_put_them(tmp_path, render):
    albedo, pos = _albedo(render, tmp_path, _quad_glb(tmp_path / "plain.glb"))
    # u along +x; OpenGL v along -z, so the image's top row (v = 1) is at z = -1
    for (x, z), q in (((-0.5, -0.5), "top_left"), ((0.5, -0.5), "top_right"), ((-0.5, 0.5), "bottom_left"),
                      ((0.5, 0.5), "bottom_right")):
        assert np.allclose(_colour_at(albedo, pos, x, z), _linear(QUADRANTS[q]), atol=0.02), q


@pytest.mark.parametrize("xf, quadrant", [
    (dict(offset=[0.5, 0.0], scale=[0.5, 0.5]), "top_right"),  # the top right quarter, upright
    (dict(offset=[0.0, 0.5], scale=[0.5, 0.5]), "bottom_left"),
    # the specification's example: "only the lower left quadrant of the source image, rotated
    # clockwise 90 degrees"; the rotation the wrong way round would show the top right one
    (dict(offset=[0.0, 1.0], rotation=math.pi / 2, scale=[0.5, 0.5]), "bottom_left"),
])
def test_texture_transform_picks_the_quadrant(tmp_path, render, xf, quadrant):
    glb = _with_transform(_quad_glb(tmp_path / "q.glb"), tmp_path / "xf.glb", **xf)
    albedo, pos = _albedo(render, tmp_path, glb)
    want = _linear(QUADRANTS[quadrant])
    inner = (pos[..., 3] > 0) & (np.abs(pos[..., 0]) < 0.8) & (np.abs(pos[..., 2]) < 0.8)
    assert inner.sum() > 300
    assert np.allclose(np.median(albedo[inner], axis=0), want, atol=0.02), np.median(albedo[inner], axis=0)
    assert np.mean(np.all(np.abs(albedo[inner] - want) < 0.05, axis=1)) > 0.95


def test_rotation_turns_the_image(tmp_path, render):
    """Rotation alone (a quarter turn about the uv origin, offset back into [0, 1]): the quadrant
    at each corner moves round by one."""
    glb = _with_transform(_quad_glb(tmp_path / "q.glb"), tmp_path / "rot.glb", offset=[0.0, 1.0],
                          rotation=math.pi / 2)
    albedo, pos = _albedo(render, tmp_path, glb)
    # uv' = (v, 1 - u) on glTF uvs: the quad's glTF-top-left (u, v) ~ (0, 0) shows (0, 1), the
    # image's bottom left; its top right (1, 0) shows (0, 0), the top left; and so on
    for (x, z), q in (((-0.5, -0.5), "bottom_left"), ((0.5, -0.5), "top_left"), ((0.5, 0.5), "top_right"),
                      ((-0.5, 0.5), "bottom_right")):
        assert np.allclose(_colour_at(albedo, pos, x, z), _linear(QUADRANTS[q]), atol=0.02), q


def test_other_uv_set_warns(tmp_path):
    """texCoord 1 on a mesh with TEXCOORD_0 alone (one that has TEXCOORD_1 uses it:
    test_gltf_conformance.py)."""
    def change(doc):
        doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["texCoord"] = 1
    glb = edit_glb_json(_quad_glb(tmp_path / "q.glb"), tmp_path / "set1.glb", change)
    with pytest.warns(UserWarning, match="uv set 1"):
        load_scene(glb)


@pytest.mark.parametrize("ext, ok", [("KHR_draco_mesh_compression", False), ("EXT_meshopt_compression", False),
                                     ("KHR_materials_unlit", False), ("KHR_texture_transform", True)])
def test_required_extensions(tmp_path, capsys, ext, ok):
    """A file that requires an extension the loader does not read is refused in one line naming
    it (exit 2); one it reads loads."""
    from app.cli import main

    def change(doc):
        doc["extensionsUsed"] = doc["extensionsRequired"] = [ext]
    glb = edit_glb_json(_quad_glb(tmp_path / "q.glb"), tmp_path / "req.glb", change)
    rc = main(["capture", str(glb), "--out", str(tmp_path / "o.png"), "--width", "32", "--height", "24"]) if not ok else None
    if ok:
        assert len(load_scene(glb).meshes) == 1
        return
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and ext in err[0] and "req.glb" in err[0], err
    assert ("decompress" in err[0]) == ("compression" in ext)
    assert not (tmp_path / "o.png").exists()


def _occluded_floor(tmp_path, strength=None):
    """An 8 m floor whose glTF occlusionTexture is 0.5 on its left half (x < 0) and 1 on the
    right, beside a wall whose sunlit side faces the left half and sends it indirect light (lit
    from +x, the wall left the occluded half without any: nothing for the texture to scale)."""
    occ = np.full((8, 8, 3), 255, np.uint8)
    occ[:, :4, 0] = 128
    mat = trimesh.visual.material.PBRMaterial(name="floor", baseColorFactor=[0.6, 0.6, 0.6, 1.0],
                                              occlusionTexture=Image.fromarray(occ))
    glb = quad_glb(tmp_path / "f.glb", 4.0, mat)
    if strength is not None:
        def change(doc):
            doc["materials"][0]["occlusionTexture"]["strength"] = strength
        glb = edit_glb_json(glb, tmp_path / "fs.glb", change)
    return write_scene(tmp_path, 'name = "occ"\n' + TOP_DOWN_CAMERA + f'[[mesh]]\nfile = "{glb.name}"\n'
                       '[[mesh]]\nprimitive = "box"\nsize = [0.4, 3.0, 8.0]\ntranslate = [0.0, 1.5, -2.5]\n'
                       'albedo = [0.8, 0.8, 0.8]\n'
                       '[sun]\ndirection = [-0.6, 0.8, 0.0]\nirradiance = [3.0, 3.0, 3.0]\n', f"occ_{strength}.toml")


@pytest.mark.parametrize("strength, left", [(None, 128 / 255), (0.5, 1 + 0.5 * (128 / 255 - 1))])
def test_occlusion_texture_scales_the_indirect_light_only(tmp_path, render, strength, left):
    """glTF occlusionTexture: L = albedo/pi (E_direct + A occ E_indirect), occ = 1 + strength (R - 1);
    the direct light, the indirect irradiance and the obscurance are as without it."""
    f = render(_occluded_floor(tmp_path, strength), width=64, height=48, ao=False)
    pos, alb = f.read("gbuf_position"), f.read("gbuf_albedo")
    floor = (pos[..., 3] > 0) & (np.abs(pos[..., 1]) < 1e-3) & (np.abs(pos[..., 0]) > 0.6)  # (1 m texels, filtered)
    occ = np.where(pos[..., 0] < 0, left, 1.0)
    assert np.allclose(alb[floor, 3], occ[floor], atol=2e-3)
    ed, ei = f.read("e_direct")[..., :3], f.read("e_indirect")[..., :3]
    want = alb[..., :3] / math.pi * (ed + occ[..., None] * ei)
    assert np.allclose(f.hdr()[floor], want[floor], rtol=2e-3, atol=1e-6)
    assert float(ei[floor & (pos[..., 0] < 0)].mean()) > 0.1  # there is indirect light where it scales it
    assert load_scene(_occluded_floor(tmp_path, strength)).meshes[0].occlusion_strength == (strength or 1.0)


def test_unnamed_and_repeated_material_names(tmp_path):
    """What the loader reads from the glTF JSON by material name (here KHR_materials_emissive_strength
    and KHR_materials_transmission) reaches unnamed materials and each of two with one name."""
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1]], float)
    scene = trimesh.Scene()
    for i in range(3):
        mat = trimesh.visual.material.PBRMaterial(name=f"m{i}", baseColorFactor=[0.5, 0.5, 0.5, 1.0],
                                                  emissiveFactor=[1.0, 1.0, 1.0])
        scene.add_geometry(trimesh.Trimesh(v + [2 * i, 0, 0], [[0, 1, 2]],
                                           visual=trimesh.visual.TextureVisuals(uv=np.zeros((3, 2)), material=mat),
                                           process=False), geom_name=f"g{i}")
    scene.export(tmp_path / "three.glb")

    def change(doc):
        del doc["materials"][0]["name"]  # unnamed
        doc["materials"][1]["name"] = doc["materials"][2]["name"] = "same"
        for k, m in enumerate(doc["materials"]):
            m["extensions"] = {"KHR_materials_emissive_strength": {"emissiveStrength": 2.0 + k}}
    glb = edit_glb_json(tmp_path / "three.glb", tmp_path / "names.glb", change)
    meshes = load_scene(glb).meshes
    strengths = sorted(float(m.emission[0]) for m in meshes)
    assert strengths == [2.0, 3.0, 4.0]


def test_gltf_vertex_colours_are_linear_and_multiply_the_texture(tmp_path, render):
    """glTF COLOR_0 is linear and multiplies the base colour (factor x texture), in the loader and
    in the G-buffer's albedo; a PLY's 8-bit colours stay sRGB-encoded."""
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1]], float)
    grey = np.full((2, 2, 3), 200, np.uint8)
    for name, visual in (
            ("tex", trimesh.visual.TextureVisuals(uv=np.zeros((3, 2)), material=trimesh.visual.material.PBRMaterial(
                name="m", baseColorTexture=Image.fromarray(grey)))),
            ("plain", trimesh.visual.ColorVisuals(vertex_colors=np.tile([128, 64, 255, 255], (3, 1))))):
        m = trimesh.Trimesh(v, [[0, 1, 2]], visual=visual, process=False)
        if name == "tex":
            m.visual.vertex_attributes["color"] = np.tile(np.array([255, 128, 0, 255], np.uint8), (3, 1))
        m.export(tmp_path / f"{name}.glb")
        if name == "plain":
            m.export(tmp_path / "plain.ply")
    tex = load_scene(tmp_path / "tex.glb").meshes[0]
    assert tex.texture is not None and np.allclose(tex.colors, [[1.0, 128 / 255, 0.0]] * 3, atol=1e-6)
    plain = load_scene(tmp_path / "plain.glb").meshes[0]
    assert np.allclose(plain.colors, [[128 / 255, 64 / 255, 1.0]] * 3, atol=1e-6)  # linear, as glTF says
    ply = load_scene(tmp_path / "plain.ply").meshes[0]
    assert np.allclose(ply.colors[0], _linear([128, 64, 255]), atol=1e-6)  # 8-bit sRGB
    for name, mesh, texel in (("tex", tex, _linear([200] * 3)), ("plain", plain, 1.0)):
        albedo, pos = _albedo(render, tmp_path, tmp_path / f"{name}.glb")
        on = pos[..., 3] > 0
        assert on.sum() > 20
        np.testing.assert_allclose(albedo[on], np.broadcast_to(mesh.albedo * mesh.colors[0] * texel, albedo[on].shape),
                                   atol=2e-3)


def test_gltf_float_vertex_colours_are_clipped_to_one(tmp_path, render):
    """A float COLOR_0 is a factor in [0, 1] as the normalized integer ones are: one of
    (2, 0.5, -0.5) under a base colour of 0.5 is clipped to (1, 0.5, 0) in the loader, so the
    G-buffer's albedo is (0.5, 0.25, 0). (Unclipped, the G-buffer, which clips only the product,
    had 1 in red, twice the base colour, and the Mitsuba reference, which takes colours x albedo
    as they are, twice the base colour too: a reflectance over 1 where that is over 0.5.)"""
    g = Gltf()
    quad = np.array([[-1, 0, -1], [-1, 0, 1], [1, 0, 1], [1, 0, -1]], np.float32)
    mesh = g.mesh(quad, [[0, 1, 2], [0, 2, 3]], NORMAL=np.tile([0.0, 1.0, 0.0], (4, 1)),
                  COLOR_0=np.tile([2.0, 0.5, -0.5], (4, 1)))
    g.doc["meshes"][mesh]["primitives"][0]["material"] = 0
    g.doc["materials"] = [{"pbrMetallicRoughness": {"baseColorFactor": [0.5, 0.5, 0.5, 1.0]}}]
    g.node(mesh=mesh)
    gltf = g.save(tmp_path / "bright.gltf")
    (m,) = load_scene(gltf).meshes
    np.testing.assert_allclose(m.colors, [[1.0, 0.5, 0.0]] * 4)
    albedo, pos = _albedo(render, tmp_path, gltf)
    on = pos[..., 3] > 0
    assert on.sum() > 20
    np.testing.assert_allclose(albedo[on], np.broadcast_to([0.5, 0.25, 0.0], albedo[on].shape), atol=2e-3)


def _tiny_quad(tmp_path, sampler=None):
    """The 2 x 2 m quad with a 2 x 2 texel texture (one texel per quadrant), magnified; sampler:
    a glTF sampler for its texture."""
    tex = np.array([[QUADRANTS["top_left"], QUADRANTS["top_right"]],
                    [QUADRANTS["bottom_left"], QUADRANTS["bottom_right"]]], np.uint8)
    mat = trimesh.visual.material.PBRMaterial(name="tiny", baseColorTexture=Image.fromarray(tex))
    quad_glb(tmp_path / "t.glb", 1.0, mat)
    if sampler is None:
        return tmp_path / "t.glb"

    def change(doc):
        doc["samplers"] = [sampler]
        for t in doc["textures"]:
            t["sampler"] = 0
    return edit_glb_json(tmp_path / "t.glb", tmp_path / "ts.glb", change)


def test_gltf_sampler_nearest_and_clamp(tmp_path, render):
    """glTF samplers: magFilter NEAREST shows each texel flat; CLAMP_TO_EDGE keeps the opposite
    edge's texels out of a border; the default (REPEAT, LINEAR) blends both."""
    colours = np.array([_linear(c) for c in QUADRANTS.values()])

    def albedo(glb):
        scene = write_scene(tmp_path, 'name = "t"\n' + TOP_DOWN_CAMERA.replace("6.0", "2.6") + f'[[mesh]]\nfile = "{glb.name}"\n'
                            '[sun]\ndirection = [0.0, 1.0, 0.0]\nirradiance = [1.0, 1.0, 1.0]\n', f"{glb.stem}.toml")
        f = render(scene, width=64, height=48, indirect=False, ao=False)
        pos = f.read("gbuf_position")
        on = (pos[..., 3] > 0) & (np.abs(pos[..., 0]) < 0.98) & (np.abs(pos[..., 2]) < 0.98)
        return f.read("gbuf_albedo")[..., :3][on], pos[on]

    def off_texels(a):  # each pixel's distance to the nearest texel colour
        return np.min(np.abs(a[:, None, :] - colours[None]).max(axis=2), axis=1)

    a, _ = albedo(_tiny_quad(tmp_path))
    assert np.mean(off_texels(a) > 0.02) > 0.3  # linear: blends
    a, _ = albedo(_tiny_quad(tmp_path, {"magFilter": 9728, "wrapS": 33071, "wrapT": 33071}))
    assert off_texels(a).max() < 2e-3  # nearest: every pixel one texel
    a, p = albedo(_tiny_quad(tmp_path, {"wrapS": 33071, "wrapT": 33071}))
    corner = (p[:, 0] < -0.75) & (p[:, 2] < -0.75)  # the top left texel's outer quarter: clamped, not wrapped
    assert corner.sum() > 3 and np.allclose(a[corner], _linear(QUADRANTS["top_left"]), atol=2e-3)


@pytest.mark.parametrize("wrap", [(33648, 33648), (33648, 10497), (10497, 33648), (33071, 33648)])
def test_gltf_sampler_mirrored_repeat(tmp_path, render, wrap):
    """MIRRORED_REPEAT (moderngl has no such wrap; it was drawn as REPEAT with a warning): the
    2 x 2-texel texture over uvs 0 .. 2, unfiltered, shows the image and then its mirror image
    along a mirrored axis, the image again along a repeated one."""
    tmp_path = tmp_path / f"{wrap[0]}-{wrap[1]}"
    tmp_path.mkdir()
    tex = np.array([[QUADRANTS["top_left"], QUADRANTS["top_right"]],
                    [QUADRANTS["bottom_left"], QUADRANTS["bottom_right"]]], np.uint8)
    quad_glb(tmp_path / "t.glb", 1.0, trimesh.visual.material.PBRMaterial(name="tiny", baseColorTexture=Image.fromarray(tex)),
             uv_scale=2.0)

    def change(doc):
        doc["samplers"] = [{"magFilter": 9728, "wrapS": wrap[0], "wrapT": wrap[1]}]
        for t in doc["textures"]:
            t["sampler"] = 0
    glb = edit_glb_json(tmp_path / "t.glb", tmp_path / "m.glb", change)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_scene(glb)
    albedo, pos = _albedo(render, tmp_path, glb)

    def wrapped(t, mode):
        return (2.0 - t if t > 1.0 else t) if mode == 33648 else min(t, 0.99) if mode == 33071 else t % 1.0

    for x in (-0.75, -0.25, 0.25, 0.75):
        for z in (-0.75, -0.25, 0.25, 0.75):
            u = wrapped(x + 1.0, wrap[0])  # u along +x, OpenGL v along -z (quad_glb)
            v = 1.0 - wrapped(1.0 - z, wrap[1])  # glTF's v (down): the image's rows
            want = _linear(tex[min(int(v * 2), 1), min(int(u * 2), 1)])
            assert np.allclose(_colour_at(albedo, pos, x, z), want, atol=2e-3), (x, z)


def _quadrant_png(tmp_path):
    tex = np.zeros((64, 64, 3), np.uint8)
    tex[:32, :32], tex[:32, 32:] = QUADRANTS["top_left"], QUADRANTS["top_right"]
    tex[32:, :32], tex[32:, 32:] = QUADRANTS["bottom_left"], QUADRANTS["bottom_right"]
    Image.fromarray(tex).save(tmp_path / "q.png")
    return "q.png"


@pytest.mark.parametrize("uv_scale", [None, [2.0, 2.0]])
def test_scene_file_texture_on_a_plane(tmp_path, render, uv_scale):
    """[[mesh]] texture = "q.png" on a plane primitive: the image upright seen from above (its top
    toward -Z, as a glTF quad's); uv_scale repeats it."""
    extra = f"uv_scale = {uv_scale}\n" if uv_scale else ""
    scene = write_scene(tmp_path, 'name = "t"\n' + TOP_DOWN_CAMERA + '[[mesh]]\nprimitive = "plane"\nsize = [2.0, 2.0]\n'
                        f'albedo = [1.0, 1.0, 1.0]\ntexture = "{_quadrant_png(tmp_path)}"\n{extra}'
                        '[sun]\ndirection = [0.0, 1.0, 0.0]\nirradiance = [1.0, 1.0, 1.0]\n')
    f = render(scene, width=64, height=48, indirect=False, ao=False)
    albedo, pos = f.read("gbuf_albedo")[..., :3], f.read("gbuf_position")
    spots = (((-0.5, -0.5), "top_left"), ((0.5, -0.5), "top_right"), ((-0.5, 0.5), "bottom_left"),
             ((0.5, 0.5), "bottom_right"))
    if uv_scale:  # twice across: each quadrant of the plane shows the whole image
        spots = (((-0.75, -0.75), "top_left"), ((-0.25, -0.75), "top_right"), ((0.25, -0.75), "top_left"),
                 ((0.75, 0.75), "bottom_right"), ((0.75, 0.25), "top_right"))
    for (x, z), q in spots:
        assert np.allclose(_colour_at(albedo, pos, x, z), _linear(QUADRANTS[q]), atol=0.02), (x, z, q)


@pytest.mark.parametrize("mesh, needle", [
    ('primitive = "sphere"\ntexture = "q.png"', "no texture coordinates"),
    ('primitive = "plane"\ntexture = "nope.png"', "not found"),
    ('primitive = "plane"\ntexture = "bad.png"', "not a readable image"),
    # a radiance file said "not a readable image (UnidentifiedImageError)" of a .hdr that reads
    ('primitive = "plane"\ntexture = "sky.hdr"', "sky.hdr holds radiance, not a texture: a texture is an image of "
                                                "display values (PNG, JPEG, TIFF ...)"),
    ('primitive = "plane"\nnormal_map = "n.exr"', "n.exr holds radiance, not a texture"),
    ('primitive = "plane"\nuv_scale = [0.0, 1.0]', "uv_scale"),
])
def test_scene_file_texture_errors(tmp_path, capsys, mesh, needle):
    from app.cli import main

    _quadrant_png(tmp_path)
    (tmp_path / "bad.png").write_bytes(b"not a png")
    write_rgbe(tmp_path / "sky.hdr", np.full((4, 8, 3), 0.5, np.float32))
    write_exr(tmp_path / "n.exr", np.full((4, 8, 3), 0.5, np.float32))
    scene = write_scene(tmp_path, 'name = "t"\n' + TOP_DOWN_CAMERA + f"[[mesh]]\n{mesh}\n")
    assert main(["capture", str(scene), "--out", str(tmp_path / "o.png")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0] and "mesh[0]" in err[0], err


def test_scene_file_texture_on_a_box_face_is_upright(tmp_path, render):
    """A box's side seen from outside shows the image upright and unmirrored (+Y up)."""
    scene = write_scene(tmp_path, 'name = "t"\n[camera]\nposition = [4.0, 0.5, 0.0]\ntarget = [0.0, 0.5, 0.0]\n'
                        'fov_y = 30.0\n[[mesh]]\nprimitive = "box"\nsize = [1.0, 1.0, 1.0]\ntranslate = [0.0, 0.5, 0.0]\n'
                        f'albedo = [1.0, 1.0, 1.0]\ntexture = "{_quadrant_png(tmp_path)}"\n'
                        '[sun]\ndirection = [1.0, 0.3, 0.0]\nirradiance = [1.0, 1.0, 1.0]\n')
    f = render(scene, width=64, height=48, indirect=False, ao=False)
    albedo, pos = f.read("gbuf_albedo")[..., :3], f.read("gbuf_position")
    on_face = (pos[..., 3] > 0) & (np.abs(pos[..., 0] - 0.5) < 1e-3)
    for (y, z), q in (((0.75, 0.25), "top_left"), ((0.75, -0.25), "top_right"), ((0.25, 0.25), "bottom_left")):
        d = (pos[..., 1] - y) ** 2 + (pos[..., 2] - z) ** 2 + (~on_face) * 1e9
        i = np.unravel_index(np.argmin(d), d.shape)
        assert np.allclose(albedo[i], _linear(QUADRANTS[q]), atol=0.02), (y, z, q)


@pytest.mark.parametrize("mirror", [1, -1])
def test_scene_file_normal_map_on_a_plane(tmp_path, render, mirror):
    """[[mesh]] normal_map on a plane primitive: tangent +x, bitangent -z (as the texture), so a
    map tilting toward +u and +v turns the plane's normal toward +x and -z: the light from +x and
    -z brightens it. Mirrored by a scale of -1 in x, the plane's +u runs along -x and its +v still
    along -z, and so does the tilt: the light from -x and -z brightens it as much (a tangent frame
    that kept its handedness through the mirror would tilt it toward +z)."""
    rgb = np.array([191, 160, 228], np.uint8)  # 32 degrees toward +u, 18 toward +v
    Image.fromarray(np.tile(rgb, (4, 4, 1))).save(tmp_path / "n.png")
    m = rgb / 255.0 * 2 - 1
    n = np.array([m[0], m[2], -m[1]]) / np.linalg.norm(m)
    sun = np.array([0.5, 0.8, -0.4]) / math.sqrt(1.05)
    scene = write_scene(tmp_path, 'name = "t"\n' + TOP_DOWN_CAMERA + '[[mesh]]\nprimitive = "plane"\nsize = [8.0, 8.0]\n'
                        f'scale = [{mirror}, 1, 1]\nnormal_map = "n.png"\n'
                        f'[sun]\ndirection = {(sun * [mirror, 1, 1]).tolist()}\nirradiance = [2.0, 2.0, 2.0]\n')
    f = render(scene, width=64, height=48, indirect=False, ao=False)
    e = f.read("e_direct")[..., 0][f.read("gbuf_position")[..., 3] > 0]
    assert np.allclose(e, 2.0 * float(n @ sun), rtol=0.01), (float(e.mean()), 2.0 * float(n @ sun))


# an OBJ quad as _quad_glb's: 2 x 2 m at y = 0 facing +Y, u along +x, v (up in OBJ) along -z
QUAD_OBJ = ("mtllib q.mtl\nusemtl quad\nv -1 0 1\nv 1 0 1\nv 1 0 -1\nv -1 0 -1\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
            "vn 0 1 0\nf 1/1/1 2/2/1 3/3/1 4/4/1\n")


@pytest.mark.parametrize("options, where", [
    ("", {(-0.5, -0.5): "top_left", (0.5, -0.5): "top_right", (-0.5, 0.5): "bottom_left", (0.5, 0.5): "bottom_right"}),
    # uv' = s uv + o: s 0.5 and o (0.5, 0) keep u in the right half and v in the bottom half
    ("-s 0.5 0.5 1 -o 0.5 0 0", {(x, z): "bottom_right" for x in (-0.7, 0.7) for z in (-0.7, 0.7)}),
    ("-o 0 0.5 -s 0.5 0.5", {(x, z): "top_left" for x in (-0.7, 0.7) for z in (-0.7, 0.7)}),  # (options in any order)
    # s 2: the image twice across (v' = 1.3 at z = -0.3: repeated, the bottom half again); clamped,
    # beyond 1 the edge texels stretched
    ("-s 2 2", {(-0.8, -0.3): "bottom_left", (-0.3, -0.3): "bottom_right", (0.3, -0.3): "bottom_left"}),
    ("-clamp on -s 2 2", {(-0.8, -0.3): "top_left", (0.3, -0.3): "top_right", (0.8, 0.8): "bottom_right",
                          (-0.8, 0.8): "bottom_left"}),
])
def test_mtl_map_scale_offset_and_clamp_place_the_texture(tmp_path, render, options, where):
    """MTL map_Kd -s / -o / -clamp (the MTL specification): the texture scaled and moved on the
    surface, one copy clamped at its edges instead of repeated; no warning for them."""
    import warnings

    (tmp_path / "q.mtl").write_text(f"newmtl quad\nKd 1 1 1\nmap_Kd {options} {_quadrant_png(tmp_path)}\n")
    (tmp_path / "q.obj").write_text(QUAD_OBJ)
    scene = write_scene(tmp_path, 'name = "t"\n' + TOP_DOWN_CAMERA + '[[mesh]]\nfile = "q.obj"\n'
                        '[sun]\ndirection = [0.0, 1.0, 0.0]\nirradiance = [1.0, 1.0, 1.0]\n', "q.toml")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        f = render(scene, width=64, height=48, indirect=False, ao=False)
    albedo, pos = f.read("gbuf_albedo")[..., :3], f.read("gbuf_position")
    for (x, z), q in where.items():
        assert np.allclose(_colour_at(albedo, pos, x, z), _linear(QUADRANTS[q]), atol=0.02), ((x, z), q)


def test_mtl_maps_placed_differently_warn(tmp_path):
    """A mesh has one set of uvs: a bump map placed unlike the material's map_Kd warns, and the
    map_Kd's placement is the one used."""
    (tmp_path / "q.mtl").write_text(f"newmtl quad\nmap_Bump -s 3 3 {_quadrant_png(tmp_path)}\n"
                                    f"map_Kd -o 0.5 0 {_quadrant_png(tmp_path)}\n")
    (tmp_path / "q.obj").write_text(QUAD_OBJ)
    scene, said = load_with_warnings(tmp_path / "q.obj")
    m = scene.meshes[0]
    assert any(re.search(r"q.mtl: map_Bump of 'quad': its -s/-o/-clamp differ .* drawn with those", w) for w in said), said
    assert any("height (bump) maps" in w for w in said), said  # (not drawn without bump_depth: said too)
    assert np.allclose(np.sort(m.uvs[:, 0]), [0.5, 0.5, 1.5, 1.5]) and np.allclose(np.sort(m.uvs[:, 1]), [0, 0, 1, 1])


def test_mtl_map_placement_that_is_no_number_warns(tmp_path):
    (tmp_path / "q.mtl").write_text(f"newmtl quad\nmap_Kd -s inf 1 {_quadrant_png(tmp_path)}\n")
    (tmp_path / "q.obj").write_text(QUAD_OBJ)
    with pytest.warns(UserWarning, match=r"material 'quad': map -s/-o inf 1 / 0 0 are not usable numbers"):
        m = load_scene(tmp_path / "q.obj").meshes[0]
    assert np.all(np.isfinite(m.uvs)) and m.uvs.max() <= 1.0


def test_an_image_larger_than_gl_takes_is_drawn_smaller_not_black(tmp_path, render, ctx):
    """A texture wider than GL_MAX_TEXTURE_SIZE: GL refuses it (GL_INVALID_VALUE, which moderngl
    does not raise) and the quad was drawn with an incomplete texture, black, in silence. It is
    box-filtered down by 2 with a warning: the left half keeps its colour, the right half its."""
    from app.gpu import fit_texture

    limit = int(ctx.info["GL_MAX_TEXTURE_SIZE"])
    left, right = (230, 40, 40), (40, 40, 230)
    tex = np.zeros((4, limit + 16, 3), np.uint8)
    tex[:, : tex.shape[1] // 2], tex[:, tex.shape[1] // 2:] = left, right
    mat = trimesh.visual.material.PBRMaterial(name="wide", baseColorTexture=Image.fromarray(tex))
    glb = quad_glb(tmp_path / "wide.glb", 1.0, mat)
    with pytest.warns(UserWarning, match=rf"its {limit + 16}x4 image is larger than this OpenGL's {limit}-texel "
                                         rf"textures: drawn at {limit // 2 + 8}x2"):
        albedo, pos = _albedo(render, tmp_path, glb)
    for x, colour in ((-0.5, left), (0.5, right)):
        assert np.allclose(_colour_at(albedo, pos, x, 0.0), _linear(colour), atol=0.02), x
    small = np.arange(2 * 6 * 3, dtype=np.uint8).reshape(2, 6, 3)
    assert fit_texture(small, 6, "x") is small  # (within the limit: untouched)
    with pytest.warns(UserWarning):
        half = fit_texture(small, 5, "x")  # 6 -> 3 x 1: each output texel the mean of a 2 x 2 box
    assert half.shape == (1, 3, 3) and np.allclose(half, small.reshape(1, 2, 3, 2, 3).mean(axis=(1, 3)), atol=1)


def test_an_environment_map_larger_than_gl_takes_still_shows(tmp_path, render, monkeypatch):
    """The sky's background texture goes through the same fit: an equirectangular map wider than
    GL_MAX_TEXTURE_SIZE (a 2:1 map over 16384 texels wide: 1.6 GB, so the limit is made 32 here)
    is drawn at half width, the background's radiance kept."""
    from app import gpu
    from app.images import write_radiance

    write_radiance(tmp_path / "wide.npy", np.full((24, 48, 3), 0.25, np.float32))
    scene = write_scene(tmp_path, 'name = "sky"\n[camera]\nposition = [0.0, 1.0, 0.0]\ntarget = [0.0, 1.5, -4.0]\n'
                        '[[mesh]]\nprimitive = "plane"\nsize = [2.0, 2.0]\n[sky]\nenvmap = "wide.npy"\ndome_lights = 4\n',
                        "sky.toml")
    monkeypatch.setattr(gpu, "max_texture_size", lambda ctx: 32)
    with pytest.warns(UserWarning, match="the sky's environment map .*: its 48x24 image is larger than this OpenGL's "
                                         "32-texel textures: drawn at 24x12"):
        f = render(scene, width=32, height=24, indirect=False, ao=False)
    sky = f.read("gbuf_position")[..., 3] <= 0
    assert sky.mean() > 0.5
    assert np.allclose(f.hdr()[sky], 0.25, rtol=1e-3)


def test_fit_texture_repeats_the_edge_texels_into_the_last_boxes_and_rounds():
    """An image whose sides are not multiples of the factor: the last row's and column's boxes
    are filled with the edge texels repeated (not zeros, which darkened the texture's far edge),
    an 8-bit mean is rounded to the nearest level (not truncated: half a level dark on average),
    and the factor is the least that fits the rounded-up side (a side of 2 x limit + 1 at factor 2
    is limit + 1 texels: refused by GL, drawn black)."""
    from app.gpu import fit_texture

    img = np.array([[0, 10, 20, 31, 200], [1, 12, 23, 35, 100], [3, 91, 7, 9, 50]], np.uint8)[..., None].repeat(3, axis=2)
    with pytest.warns(UserWarning, match="its 5x3 image .* drawn at 3x2"):
        got = fit_texture(img, 4, "x")
    h, w = img.shape[:2]
    want = np.array([[np.mean([img[min(2 * i + a, h - 1), min(2 * j + b, w - 1), 0] for a in (0, 1) for b in (0, 1)])
                      for j in range(3)] for i in range(2)])
    assert want[0, 0] % 1 == 0.75 and want[1, 2] == 50  # (a mean to round up; the corner's one texel, 4 times)
    assert got.dtype == np.uint8 and np.array_equal(got[..., 0], np.floor(want + 0.5)), (got[..., 0], want)
    with pytest.warns(UserWarning):
        assert np.array_equal(fit_texture(img.astype(np.float32), 4, "x")[..., 0], want.astype(np.float32))
    for n in (9, 15, 17):  # a side one past twice (or four times) the limit still has to fit it
        with pytest.warns(UserWarning):
            assert max(fit_texture(np.zeros((1, n, 3), np.uint8), 4, "x").shape[:2]) <= 4, n


_QUAD_V = "v -1 0 1\nv 1 0 1\nv 1 0 -1\nv -1 0 -1\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 1 0\n"
_QUAD_F = "f 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\n"


def _materialless_file(tmp_path, kind):
    """A 2 x 2 m quad at y = 0 with uvs: without a material (an OBJ with vt and no mtllib, a PLY
    with uvs and no colours, a glTF primitive with TEXCOORD_0 and no material) or with an MTL Kd 0.8."""
    from conftest import Gltf

    if kind == "obj":
        (tmp_path / "q.obj").write_text(_QUAD_V + _QUAD_F)
    elif kind == "kd":
        (tmp_path / "m.mtl").write_text("newmtl grey\nKd 0.8 0.8 0.8\n")
        (tmp_path / "q.obj").write_text("mtllib m.mtl\n" + _QUAD_V + "usemtl grey\n" + _QUAD_F)
    elif kind == "ply":
        (tmp_path / "q.ply").write_text(
            "ply\nformat ascii 1.0\nelement vertex 4\n" + "".join(f"property float {p}\n" for p in "xyzst")
            + "element face 2\nproperty list uchar int vertex_indices\nend_header\n"
            "-1 0 1 0 0\n1 0 1 1 0\n1 0 -1 1 1\n-1 0 -1 0 1\n3 0 1 2\n3 0 2 3\n")
    else:
        g = Gltf()
        g.node(mesh=g.mesh([[-1, 0, 1], [1, 0, 1], [1, 0, -1], [-1, 0, -1]], [0, 1, 2, 0, 2, 3],
                           NORMAL=[[0, 1, 0]] * 4, TEXCOORD_0=[[0, 1], [1, 1], [1, 0], [0, 0]]))
        g.save(tmp_path / "q.gltf")
    return {"obj": "q.obj", "kd": "q.obj", "ply": "q.ply", "gltf": "q.gltf"}[kind]


@pytest.mark.parametrize("kind", ["obj", "ply", "gltf", "kd"])
def test_scene_file_texture_on_a_file_without_a_material(tmp_path, render, kind):
    """[[mesh]] texture on a file mesh without a material: the image alone, as on a primitive
    (albedo white; it was the default 0.8 x the image, and a glTF primitive without a material
    lost its TEXCOORD_0 in trimesh: "has no texture coordinates"); a material's Kd 0.8 still
    multiplies it."""
    Image.fromarray(np.full((8, 8, 3), (200, 120, 40), np.uint8)).save(tmp_path / "c.png")
    scene = write_scene(tmp_path, 'name = "t"\n' + TOP_DOWN_CAMERA + f'[[mesh]]\nfile = "{_materialless_file(tmp_path, kind)}"\n'
                        'texture = "c.png"\n[sun]\ndirection = [0.0, 1.0, 0.0]\nirradiance = [1.0, 1.0, 1.0]\n')
    m, = load_scene(scene).meshes
    f = render(scene, width=64, height=48, indirect=False, ao=False)
    albedo, pos = f.read("gbuf_albedo")[..., :3], f.read("gbuf_position")
    want = _linear((200, 120, 40)) * (0.8 if kind == "kd" else 1.0)
    assert np.allclose(m.albedo, 0.8 if kind == "kd" else 1.0)
    assert np.allclose(_colour_at(albedo, pos, 0.3, -0.2), want, atol=0.01)
