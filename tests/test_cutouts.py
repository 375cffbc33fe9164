"""Alpha-tested cut-outs (glTF alphaMode MASK, MTL map_d): holes in the G-buffer, the shadow
maps and the RSMs where the texture's alpha is under the cutoff. A 2 x 2 m plane 1 m over a
floor, opaque for x < 0 and cut away for x > 0 (alpha by texture column), a camera looking
straight down and a sun at 45 degrees from -x, so that the plane's shadow is 1 m to +x: the
opaque half's on the floor at 0 < x < 1 (seen through the hole), the hole's light at 1 < x < 2."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from app.scene import load_scene
from conftest import floor_under_camera, quad_glb, write_scene

CAM_H = 6.0
E = 3.0


def _cutout_glb(path, cutoff=0.5, alpha_factor=1.0, tex=None):
    """The cut-out plane's GLB; its RGBA texture `tex`, by default opaque for u < 0.5 only."""
    from PIL import Image
    from trimesh.visual.material import PBRMaterial

    if tex is None:
        tex = np.full((32, 32, 4), 200, np.uint8)
        tex[:, :16, 3] = 255  # u < 0.5: opaque
        tex[:, 16:, 3] = 0    # u > 0.5: a hole
    mat = PBRMaterial(baseColorTexture=Image.fromarray(tex, "RGBA"), baseColorFactor=[1.0, 1.0, 1.0, alpha_factor],
                      alphaMode="MASK", alphaCutoff=cutoff)
    quad_glb(path, 1.0, mat)  # u grows with x


def _scene(tmp_path, name="s.toml", tex=None, cutoff=0.5):
    _cutout_glb(tmp_path / "cutout.glb", cutoff, tex=tex)
    return write_scene(tmp_path, floor_under_camera("cutout", CAM_H) + f"""
    [[mesh]]
    file = "cutout.glb"
    translate = [0.0, 1.0, 0.0]
    [sun]
    direction = [-1.0, 1.0, 0.0]
    irradiance = [{E}, {E}, {E}]
    """, name)



def test_cutouts_in_the_gbuffer_and_the_shadows(tmp_path, render):
    sc = load_scene(_scene(tmp_path))
    cut = [m for m in sc.meshes if m.alpha_cutoff is not None]
    assert len(cut) == 1 and cut[0].alpha_cutoff == pytest.approx(0.5)
    f = render(sc, indirect=False, ao=False, width=160, height=160)
    p = f.read("gbuf_position")
    cover = p[..., 3] > 0
    y, x, z = p[..., 1], p[..., 0], p[..., 2]
    on_plane = cover & (np.abs(y - 1.0) < 1e-3)
    on_floor = cover & (np.abs(y) < 1e-3)
    assert (on_plane | on_floor)[cover].all()
    # the plane is seen only where it is opaque (x < 0), the floor through the hole
    assert on_plane.sum() > 200 and (x[on_plane] < 0.02).all()
    k = (CAM_H - 1.0) / CAM_H  # where a floor pixel's view ray crosses the plane's height
    hx, hz = x * k, z * k
    seen_through = on_floor & (np.abs(hz) < 0.95) & (hx > 0.05) & (hx < 0.95)
    assert seen_through.sum() > 200
    # the sun: the opaque half's shadow at 0 < x < 1, light through the hole at 1 < x < 2
    e = f.read("e_direct")[..., 0]
    inside = on_floor & (np.abs(z) < 0.95)
    shadow = inside & (x > 0.05) & (x < 0.95)
    through = inside & (x > 1.05) & (x < 1.95)
    assert shadow.sum() > 100 and through.sum() > 100
    assert np.allclose(e[through], E * np.sqrt(0.5), rtol=0.01), e[through].min()
    assert e[shadow].max() < 0.01 * E


def test_cutouts_in_the_rsm(tmp_path, render):
    """No RSM texel (so no VPL) on the hole; the floor the sun sees through it is in the RSM."""
    f = render(_scene(tmp_path), ao=False, width=64, height=64, rsm_size=256)
    t = f.passes["rsm"].mirror[0].reshape(-1, 12)
    t = t[t[:, 3] > 0]
    pos = t[:, 8:11]
    plane = np.abs(pos[:, 1] - 1.0) < 1e-3
    assert plane.sum() > 100 and (pos[plane, 0] < 0.02).all()
    floor = (np.abs(pos[:, 1]) < 1e-3) & (np.abs(pos[:, 2]) < 0.95)
    through = floor & (pos[:, 0] > 1.05) & (pos[:, 0] < 1.95)  # the sun sees it through the hole
    shadow = floor & (pos[:, 0] > 0.05) & (pos[:, 0] < 0.95)   # behind the opaque half
    assert through.sum() > 100 and shadow.sum() == 0


def test_gltf_cutoff_and_factor(tmp_path):
    _cutout_glb(tmp_path / "a.glb", cutoff=0.3, alpha_factor=0.5)
    m, = load_scene(tmp_path / "a.glb").meshes
    assert m.alpha_cutoff == pytest.approx(0.3) and m.transmittance is None
    assert m.texture[:, :16, 3].min() in (127, 128) and m.texture[:, 16:, 3].max() == 0  # alpha x factor


OBJ = """mtllib m.mtl
v -1 0 -1
v 1 0 -1
v 1 0 1
v -1 0 1
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 1 0
usemtl leaf
f 1/1/1 3/3/1 2/2/1
f 1/1/1 4/4/1 3/3/1
"""


@pytest.mark.parametrize("kind", ["grey", "rgba", "missing"])
def test_obj_map_d(tmp_path, kind):
    from PIL import Image

    alpha = np.zeros((8, 8), np.uint8)
    alpha[:, :4] = 255
    if kind == "grey":
        Image.fromarray(alpha, "L").save(tmp_path / "d.png")
    elif kind == "rgba":  # the colour map itself, its alpha the mask (its grey would be opaque)
        Image.fromarray(np.dstack([np.full((8, 8, 3), 250, np.uint8), alpha]), "RGBA").save(tmp_path / "d.png")
    (tmp_path / "m.mtl").write_text("newmtl leaf\nKd 0.3 0.6 0.2\nmap_d d.png\n")
    (tmp_path / "m.obj").write_text(OBJ)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        m, = load_scene(tmp_path / "m.obj").meshes
    if kind == "missing":
        assert m.alpha_cutoff is None
        assert any("map_d" in str(w.message) and "opaque" in str(w.message) for w in caught)
        return
    assert m.alpha_cutoff == pytest.approx(0.5) and m.uvs is not None
    assert (m.texture[:, :4, 3] == 255).all() and (m.texture[:, 4:, 3] == 0).all()
    assert np.allclose(m.albedo, [0.3, 0.6, 0.2], atol=0.01)


def test_reference_refuses_cutouts(tmp_path, capsys):
    from app.cli import main

    assert main(["reference", str(_scene(tmp_path)), "--out", str(tmp_path / "r.npy"), "--spp", "1", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "alpha-tested" in err


@pytest.mark.parametrize("cutoff", [0.5, 0.3])
def test_shadow_holes_are_the_surface_holes_along_v_and_at_the_cutoff(tmp_path, render, cutoff):
    """The shadow map's cut-outs are the G-buffer's: alpha that varies along v (rows of the
    texture), and an alpha of 0.35, neither 0 nor 1, against the mesh's own cutoff. The opaque
    half (x < 0) is opaque for z > 0 (v < 0.5); for z < 0 its alpha is 0.35: a hole at cutoff
    0.5, opaque at 0.3. So the plane is seen and casts its shadow (1 m to +x) at z > 0, and at
    z < 0 too at cutoff 0.3 only: a shadow pass that read v flipped or tested alpha against
    another cutoff, or a G-buffer that took 0.5 for every mesh's cutoff, got one of them wrong."""
    hole = cutoff > 0.35
    tex = np.zeros((32, 32, 4), np.uint8)
    tex[..., :3] = 200
    tex[16:, :16, 3] = 255  # the image's bottom rows (v < 0.5, z > 0), u < 0.5: opaque
    tex[:16, :16, 3] = 90   # its top rows (v > 0.5, z < 0): alpha 0.35
    f = render(load_scene(_scene(tmp_path, tex=tex, cutoff=cutoff)), indirect=False, ao=False, width=160, height=160)
    p = f.read("gbuf_position")
    cover = p[..., 3] > 0
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    on_plane = cover & (np.abs(y - 1.0) < 1e-3)
    on_floor = cover & (np.abs(y) < 1e-3)
    # the G-buffer: the plane only where it is opaque, x < 0 (and z > 0 at cutoff 0.5)
    assert on_plane.sum() > 100 and (x[on_plane] < 0.02).all()
    assert (z[on_plane] > -0.02).all() if hole else (z[on_plane] < -0.05).sum() > 100
    e = f.read("e_direct")[..., 0]
    band = on_floor & (x > 0.05) & (x < 0.95)  # under the opaque half's shadow, 1 m to +x
    shadow, back = band & (z > 0.05) & (z < 0.95), band & (z < -0.05) & (z > -0.95)
    assert shadow.sum() > 100 and back.sum() > 100
    assert e[shadow].max() < 0.01 * E
    if hole:
        assert np.allclose(e[back], E * np.sqrt(0.5), rtol=0.01), e[back].min()
    else:
        assert e[back].max() < 0.01 * E


def _keyed_png(path, kind, grey):
    """`grey` (H, W) uint8 as a PNG whose tRNS makes the grey 77 transparent: an 8-bit grey, an
    RGB or a 16-bit grey image (one transparent colour, not a palette)."""
    from PIL import Image

    if kind == "L":
        Image.fromarray(grey, "L").save(path, transparency=77)
    elif kind == "RGB":
        Image.fromarray(np.dstack([grey] * 3), "RGB").save(path, transparency=(77, 77, 77))
    else:
        Image.fromarray(grey.astype(np.uint16) * 257).save(path, transparency=77 * 257)


@pytest.mark.parametrize("kind", ["L", "RGB", "I16"])
def test_png_transparent_colour_is_alpha(tmp_path, kind):
    """A PNG's tRNS colour is alpha 0 where alpha is used: an MTL map_d (it read the image's grey
    instead, 77 / 255: cut, but the grey 200 beside it was not a texel of alpha 1) and a glTF
    MASK's base colour texture (a 16-bit grey's transparent colour was opaque)."""
    from conftest import Gltf

    grey = np.full((8, 8), 200, np.uint8)
    grey[:, 4:] = 77
    _keyed_png(tmp_path / "d.png", kind, grey)
    (tmp_path / "m.mtl").write_text("newmtl leaf\nKd 0.3 0.6 0.2\nmap_d d.png\n")
    (tmp_path / "m.obj").write_text(OBJ)
    m, = load_scene(tmp_path / "m.obj").meshes
    assert m.alpha_cutoff == pytest.approx(0.5)
    assert (m.texture[:, :4, 3] == 255).all() and (m.texture[:, 4:, 3] == 0).all()
    g = Gltf()
    g.node(mesh=g.mesh([[-1, 0, 1], [1, 0, 1], [1, 0, -1]], [0, 1, 2], TEXCOORD_0=[[0, 0], [1, 0], [1, 1]]))
    g.doc["meshes"][0]["primitives"][0]["material"] = 0
    g.doc.update(images=[{"uri": "d.png"}], textures=[{"source": 0}],
                 materials=[{"alphaMode": "MASK", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}])
    m, = load_scene(g.save(tmp_path / "t.gltf")).meshes
    assert m.alpha_cutoff == pytest.approx(0.5)
    assert (m.texture[:, :4, 3] == 255).all() and (m.texture[:, 4:, 3] == 0).all()
