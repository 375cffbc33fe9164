"""Files real tools write that the loader used to read wrongly, crash on, or drop in silence:
glTF cameras under other nodes or without aspectRatio, meshes under a camera, points and lines,
fans, sparse accessors, mirrored nodes, percent-encoded URIs; vertex colours on meshes without
normals; MTL map options and Windows paths; tiny scenes; values beyond float32."""

from __future__ import annotations

import base64
import math
import re
import warnings

import numpy as np
import pytest

from app.scene import SceneError, load_scene
from conftest import Gltf, load_with_warnings, premultiplied_grey_tiff, write_scene


# a 2 m floor at y = 0 facing +Y (counter-clockwise seen from above)
FLOOR = np.array([[-1, 0, -1], [-1, 0, 1], [1, 0, 1], [1, 0, -1]], np.float32)
FLOOR_TRIS = [[0, 1, 2], [0, 2, 3]]
UP = np.tile([0.0, 1.0, 0.0], (4, 1))


def _quaternion(axis, deg):
    a = math.radians(deg) / 2
    return [*(np.asarray(axis, float) * math.sin(a)).tolist(), math.cos(a)]


def _floor_file(tmp_path, **cameras) -> Gltf:
    g = Gltf()
    g.node(mesh=g.mesh(FLOOR, FLOOR_TRIS, NORMAL=UP, name="floor"))
    g.doc["cameras"] = [cameras.get("camera", {"type": "perspective", "perspective": {"yfov": 0.6, "znear": 0.1}})]
    return g


def _quiet_load(path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return load_scene(path)


# ----------------------------------------------------------------------------------------- 1-3


def test_camera_under_a_parent_node_takes_the_parents_transform(tmp_path):
    g = _floor_file(tmp_path)
    cam = g.node(root=False, camera=0, translation=[0, 0.5, 0])
    g.node(name="rig", translation=[8, 1, 0], rotation=_quaternion([0, 1, 0], 90), children=[cam])
    s = _quiet_load(g.save(tmp_path / "rig.gltf"))
    np.testing.assert_allclose(s.camera.position, [8, 1.5, 0], atol=1e-9)
    np.testing.assert_allclose(s.camera.target - s.camera.position, [-1, 0, 0], atol=1e-9)  # -Z turned to -X
    assert s.camera.fov_y == pytest.approx(math.degrees(0.6))  # yfov alone: no aspectRatio in the file


def test_orthographic_camera_warns_and_frames_the_bounds(tmp_path):
    g = _floor_file(tmp_path, camera={"type": "orthographic", "orthographic": {"xmag": 1, "ymag": 1, "znear": 0.1,
                                                                                  "zfar": 10}})
    g.node(camera=0, translation=[0, 0, 5])
    s, msgs = load_with_warnings(g.save(tmp_path / "ortho.gltf"))
    assert msgs == ["ortho.gltf: camera 0 is orthographic, which is not supported: passed over",
                    "ortho.gltf: no usable camera: the camera frames the bounds instead"], msgs
    assert not np.allclose(s.camera.position, [0, 0, 5])  # the framed camera


def test_mesh_under_the_camera_node_loads_at_its_world_place(tmp_path):
    g = _floor_file(tmp_path)
    box = g.node(root=False, mesh=g.mesh(FLOOR * 0.1, FLOOR_TRIS, NORMAL=UP, name="held"), translation=[0, 0, -1])
    g.node(camera=0, translation=[0, 1, 5], children=[box])
    s = _quiet_load(g.save(tmp_path / "held.gltf"))
    held = next(m for m in s.meshes if m.name == "held")
    np.testing.assert_allclose(held.positions.mean(0), [0, 1, 4], atol=1e-6)
    np.testing.assert_allclose(s.camera.position, [0, 1, 5])


# ----------------------------------------------------------------------------------------- 4-5


def test_points_and_lines_are_left_out_with_one_warning(tmp_path):
    g = Gltf()
    g.node(mesh=g.mesh(FLOOR, FLOOR_TRIS, NORMAL=UP, name="floor"))
    pts = np.random.default_rng(0).random((10, 3))
    g.node(mesh=g.mesh(pts, mode=0, name="dots"))
    g.node(mesh=g.mesh(pts, mode=1, name="wires"))
    g.node(mesh=g.mesh(pts, mode=3, name="strip"))
    s, msgs = load_with_warnings(g.save(tmp_path / "mixed.gltf"))
    assert len(msgs) == 1, msgs
    assert all(n in msgs[0] for n in ("'dots' (points)", "'wires' (lines)", "'strip' (LINE_STRIP)")), msgs[0]
    assert [m.name for m in s.meshes] == ["floor"]

    only = Gltf()
    only.node(mesh=only.mesh(pts, mode=0, name="dots"))
    # nothing left: one error that says what there was, no warning before it
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(SceneError, match=r"has no triangles \(only 'dots' \(points\)\)"):
            load_scene(only.save(tmp_path / "dots.gltf"))
        (tmp_path / "lines.obj").write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nl 1 2 3\n")
        with pytest.raises(SceneError, match=r"has no triangles \(only `l` \(lines\) x 1\)"):  # (not "points")
            load_scene(tmp_path / "lines.obj")


def test_triangle_fan_becomes_triangles(tmp_path):
    g = Gltf()
    centre_first = np.array([[0, 0, 0], [1, 0, 1], [1, 0, -1], [-1, 0, -1], [-1, 0, 1]], np.float32)
    g.node(mesh=g.mesh(centre_first, mode=6, name="fan"))  # no indices: the vertices in order
    g.node(mesh=g.mesh(centre_first + [0, 1, 0], indices=[0, 4, 3, 2, 1], mode=6, name="indexed"))
    s = _quiet_load(g.save(tmp_path / "fan.gltf"))
    fan, indexed = sorted(s.meshes, key=lambda m: m.name)
    for m in (fan, indexed):
        assert len(m.indices) == 3
        p = m.positions[m.indices]
        area = np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum() / 2
        assert area == pytest.approx(3.0)  # three quarters of the square: the fan does not close
    p = fan.positions[fan.indices[0]]
    assert np.cross(p[1] - p[0], p[2] - p[0])[1] > 0  # (v0, v1, v2): counter-clockwise from above
    assert np.all(fan.normals[:, 1] > 0.99)


# ----------------------------------------------------------------------------------------- 6


def _sparse_floor(g: Gltf) -> int:
    """The floor with its vertex 2 moved up to y = 1.5 by a sparse accessor on POSITION."""
    mi = g.mesh(FLOOR, FLOOR_TRIS, NORMAL=UP, name="floor")
    acc = g.doc["accessors"][g.doc["meshes"][mi]["primitives"][0]["attributes"]["POSITION"]]
    acc["sparse"] = {"count": 1, "indices": {"bufferView": g.view(np.array([2], np.uint32)), "componentType": 5125},
                     "values": {"bufferView": g.view(np.array([[1, 1.5, 1]], np.float32))}}
    acc["max"] = [1, 1.5, 1]
    return mi


def test_sparse_accessors_are_applied(tmp_path):
    g = Gltf()
    g.node(mesh=_sparse_floor(g))
    # a triangle whose positions are all sparse, on no bufferView (zeros, then 3 values)
    tri = g.accessor(np.zeros((3, 3), np.float32))
    acc = g.doc["accessors"][tri]
    del acc["bufferView"]
    acc["sparse"] = {"count": 3, "indices": {"bufferView": g.view(np.arange(3, dtype=np.uint32)), "componentType": 5125},
                     "values": {"bufferView": g.view(np.array([[3, 0, 0], [4, 0, 0], [3, 1, 0]], np.float32))}}
    g.doc["meshes"].append({"name": "tri", "primitives": [{"attributes": {"POSITION": tri}}]})
    g.node(mesh=len(g.doc["meshes"]) - 1)
    s = load_scene(g.save(tmp_path / "sparse.gltf"))
    floor, tri = sorted(s.meshes, key=lambda m: m.name)
    np.testing.assert_allclose(floor.positions[2], [1, 1.5, 1])
    np.testing.assert_allclose(np.sort(tri.positions[:, 0]), [3, 3, 4])


def test_a_buffer_is_decoded_once(tmp_path, monkeypatch):
    """The geometry check, the sparse accessors' densifying and the image check (a texture in a
    bufferView) share one reader: a data: URI buffer is decoded once for them all (trimesh
    decodes its own copy)."""
    import io

    from PIL import Image

    from app import gltf

    g = Gltf()
    mi = _sparse_floor(g)
    png = io.BytesIO()
    Image.new("RGB", (4, 4), (200, 100, 50)).save(png, format="PNG")
    g.doc["images"] = [{"bufferView": g.view(np.frombuffer(png.getvalue(), np.uint8)), "mimeType": "image/png"}]
    g.doc["textures"] = [{"source": 0}]
    g.doc["materials"] = [{"name": "tex", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]
    g.doc["meshes"][mi]["primitives"][0]["material"] = 0
    g.node(mesh=mi)
    path = g.save(tmp_path / "sparse.gltf")
    decoded = []
    plain = gltf.Buffers._decoded
    monkeypatch.setattr(gltf.Buffers, "_decoded", staticmethod(lambda i, uri: decoded.append(i) or plain(i, uri)))
    with pytest.warns(UserWarning, match="'tex' has a baseColorTexture but the primitive has no texture coordinates"):
        s = load_scene(path)  # (the floor has no uvs)
    np.testing.assert_allclose(s.meshes[0].positions[2], [1, 1.5, 1])
    assert decoded == [0]


def test_the_shared_reader_is_let_go_before_trimesh_reads_the_file(tmp_path, monkeypatch):
    """The image check reads a GLB's binary chunk (its images are in it) into the shared reader:
    that copy is not kept while trimesh reads the whole file again (a 12.6 MB GLB held 12.6 MB
    more at trimesh.load)."""
    import gc

    import trimesh
    from PIL import Image

    from app import gltf
    from conftest import quad_glb

    path = quad_glb(tmp_path / "textured.glb", 1.0, image=Image.new("RGB", (64, 64), (200, 100, 50)))
    held, load = [], trimesh.load

    def checked(*args, **kw):
        held.extend(sum(map(len, o.data.values())) for o in gc.get_objects() if isinstance(o, gltf.Buffers))
        return load(*args, **kw)

    monkeypatch.setattr(trimesh, "load", checked)
    s = load_scene(path)
    assert s.meshes and not any(held), held


def test_sparse_accessor_in_a_glb_and_one_that_cannot_be_read(tmp_path):
    import trimesh

    from conftest import edit_glb_json

    trimesh.Trimesh(FLOOR, FLOOR_TRIS, process=False).export(tmp_path / "f.glb")
    extra = np.array([2], np.uint32).tobytes() + np.array([[1, 1.5, 1]], np.float32).tobytes()

    def change(doc):  # the sparse data in a second buffer (a data: URI beside the GLB's own chunk)
        doc["buffers"].append({"byteLength": len(extra),
                               "uri": "data:application/octet-stream;base64," + base64.b64encode(extra).decode()})
        doc["bufferViews"] += [{"buffer": 1, "byteOffset": 0, "byteLength": 4},
                               {"buffer": 1, "byteOffset": 4, "byteLength": 12}]
        acc = doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"]]
        acc["sparse"] = {"count": 1, "indices": {"bufferView": len(doc["bufferViews"]) - 2, "componentType": 5125},
                         "values": {"bufferView": len(doc["bufferViews"]) - 1}}
    s = load_scene(edit_glb_json(tmp_path / "f.glb", tmp_path / "sparse.glb", change))
    assert s.meshes[0].positions[:, 1].max() == pytest.approx(1.5)

    def broken(doc):
        change(doc)
        sparse = next(a for a in doc["accessors"] if "sparse" in a)
        sparse["sparse"]["count"] = 100  # more values than its bufferView holds
    edit_glb_json(tmp_path / "f.glb", tmp_path / "broken.glb", broken)
    with pytest.raises(SceneError, match=r"sparse accessor \d cannot be read"):
        load_scene(tmp_path / "broken.glb")


# ----------------------------------------------------------------------------------------- 7


# a unit cube on 8 shared corners (hard edges: 90 degrees), counter-clockwise outward, coloured by corner
CORNERS = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
CUBE = [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4],
        [1, 5, 7], [1, 7, 3]]
CORNER_RGB = CORNERS * 0.5 + 0.25  # a colour per corner, linear


def _assert_corner_colours(mesh, srgb: bool):
    from app.scene import srgb_to_linear

    assert mesh.colors is not None and len(mesh.colors) == len(mesh.positions) > 8  # split along the hard edges
    expect = mesh.positions.astype(float) * 0.5 + 0.25
    if srgb:
        expect = srgb_to_linear(np.round(expect * 255) / 255)
    np.testing.assert_allclose(mesh.colors, expect, atol=2e-3)
    n = mesh.normals[mesh.indices[:, 0]]
    p = mesh.positions[mesh.indices]
    assert np.all(np.sum(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]) * n, axis=1) > 0)  # flat faces, outward


def test_vertex_colours_survive_the_hard_edge_split(tmp_path):
    obj = "".join(f"v {x} {y} {z} {r:.6f} {gr:.6f} {b:.6f}\n" for (x, y, z), (r, gr, b) in zip(CORNERS, CORNER_RGB))
    (tmp_path / "c.obj").write_text(obj + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in CUBE))
    _assert_corner_colours(load_scene(tmp_path / "c.obj").meshes[0], srgb=True)

    import trimesh

    rgba = np.c_[np.round(CORNER_RGB * 255), np.full(8, 255)].astype(np.uint8)
    trimesh.Trimesh(CORNERS, CUBE, vertex_colors=rgba, process=False).export(tmp_path / "c.ply")
    _assert_corner_colours(load_scene(tmp_path / "c.ply").meshes[0], srgb=True)

    g = Gltf()
    g.node(mesh=g.mesh(CORNERS, CUBE, name="cube", COLOR_0=CORNER_RGB))  # COLOR_0 and no NORMAL
    _assert_corner_colours(load_scene(g.save(tmp_path / "c.gltf")).meshes[0], srgb=False)


# ----------------------------------------------------------------------------------------- 8


@pytest.mark.parametrize("normals", [False, True])
def test_mirrored_node_keeps_the_front_side(tmp_path, normals):
    g = Gltf()
    attrs = {"NORMAL": UP} if normals else {}
    g.node(mesh=g.mesh(FLOOR, FLOOR_TRIS, name="mirrored", **attrs), scale=[1, 1, -1])  # det -1
    m = _quiet_load(g.save(tmp_path / "mirror.gltf")).meshes[0]
    assert np.all(m.normals[:, 1] > 0.99)  # still facing up
    p = m.positions[m.indices]
    assert np.all(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])[:, 1] > 0)  # and wound to face up


# ----------------------------------------------------------------------------------------- 9


def _textured(tmp_path, image_uri: str) -> Gltf:
    g = Gltf()
    uv = [[0, 0], [0, 1], [1, 1], [1, 0]]
    g.node(mesh=g.mesh(FLOOR, FLOOR_TRIS, NORMAL=UP, TEXCOORD_0=uv, name="floor"))
    g.doc["meshes"][0]["primitives"][0]["material"] = 0
    g.doc["materials"] = [{"name": "wood", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]
    g.doc["textures"] = [{"source": 0}]
    g.doc["images"] = [{"uri": image_uri}]
    return g


def test_percent_encoded_uris_are_decoded(tmp_path):
    from PIL import Image

    (tmp_path / "my maps").mkdir()
    Image.new("RGB", (4, 2), (200, 10, 10)).save(tmp_path / "my maps" / "wood 1.png")
    g = _textured(tmp_path, "my%20maps/wood%201.png")
    m = _quiet_load(g.save(tmp_path / "t.gltf", buffer_uri="sub/my%20data.bin")).meshes[0]
    assert (tmp_path / "sub" / "my data.bin").is_file()
    assert m.texture is not None and m.texture.shape == (2, 4, 4)


def test_a_missing_gltf_texture_warns(tmp_path):
    g = _textured(tmp_path, "textures/none.png")
    with pytest.warns(UserWarning, match=r"'textures/none.png'.*cannot be read.*'wood'"):
        m = load_scene(g.save(tmp_path / "t.gltf")).meshes[0]
    assert m.texture is None


@pytest.mark.parametrize("good", [True, False])
def test_an_image_in_a_buffer_view_that_is_no_image_warns(tmp_path, good):
    """An image stored in a bufferView (as GLB exporters write them) that holds no image: trimesh
    drops the texture in silence; the loader names it. A good one loads without a word."""
    import io

    from PIL import Image

    g = _textured(tmp_path, "unused.png")
    png = io.BytesIO()
    Image.new("RGB", (4, 2), (200, 10, 10)).save(png, format="PNG")
    data = png.getvalue() if good else b"\x89PNG garbage" + bytes(40)
    g.doc["images"] = [{"bufferView": g.view(np.frombuffer(data, np.uint8)), "mimeType": "image/png"}]
    path = g.save(tmp_path / "t.gltf")
    if good:
        m = _quiet_load(path).meshes[0]
        assert m.texture is not None and m.texture.shape == (2, 4, 4)
    else:
        with pytest.warns(UserWarning, match=r"image 0 \('bufferView \d+'\) cannot be read.*'wood' drawn without it"):
            assert load_scene(path).meshes[0].texture is None


# ----------------------------------------------------------------------------------------- 10

QUAD_OBJ = "mtllib m.mtl\nusemtl wood\nv -1 0 0\nv 1 0 0\nv 1 2 0\nv -1 2 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\n"


@pytest.mark.parametrize("statement, warns", [
    ("map_Kd -mm 0.2 0.8 textures/wood.png", None),  # applied (test_mtl_colour_map_mm)
    ("map_Kd -mm 0.2 textures/wood.png", None),  # (gain optional: the name is not taken for it)
    ("map_Kd -imfchan r textures/wood.png", "map_Kd -imfchan r"),  # a colour map has no one channel
    ("map_Kd -t 0.1 0 -cc on textures/wood.png", "map_Kd -t.*map_Kd -cc"),
    ("map_Kd -s 2 2 1 -clamp on -o 0.5 0 textures/wood.png", None),  # applied (tests/test_textures.py)
    ("map_Kd -blendu off -bm 1 -clamp off textures/wood.png", None),  # these change nothing
    ("map_Kd textures\\wood.png", None),  # Windows separators
    ("map_Kd textures/my wood.png", None),  # a space in the name
])
def test_mtl_map_options_and_windows_paths(tmp_path, statement, warns):
    from PIL import Image

    (tmp_path / "textures").mkdir()
    for name in ("wood.png", "my wood.png"):
        Image.new("RGB", (4, 2), (200, 120, 40)).save(tmp_path / "textures" / name)
    (tmp_path / "m.mtl").write_text(f"newmtl wood\nKd 1 1 1\n{statement}\n")
    (tmp_path / "q.obj").write_text(QUAD_OBJ)
    scene, msgs = load_with_warnings(tmp_path / "q.obj")
    m = scene.meshes[0]
    assert m.texture is not None and m.texture.shape == (2, 4, 4), msgs
    if warns is None:
        assert not msgs
    else:
        assert len(msgs) == 1 and re.search(warns + ".*'wood'", msgs[0]), msgs


RGBA = (200, 100, 30, 150)  # a uniform image's channels; its luminance (Rec. 601, PIL's "L"):
LUMA = round(0.299 * RGBA[0] + 0.587 * RGBA[1] + 0.114 * RGBA[2])  # 122


def _quad_with(tmp_path, material: str, image=RGBA):
    """The OBJ quad of material 'wood' (`material`: its MTL lines), beside c.png, a uniform image
    of `image` (RGBA, or RGB without alpha); the mesh it loads to and the warnings' texts."""
    from PIL import Image

    Image.new("RGBA" if len(image) == 4 else "RGB", (4, 2), tuple(image)).save(tmp_path / "c.png")
    (tmp_path / "m.mtl").write_text(f"newmtl wood\nKd 1 1 1\n{material}\n")
    (tmp_path / "q.obj").write_text(QUAD_OBJ)
    scene, msgs = load_with_warnings(tmp_path / "q.obj")
    return scene.meshes[0], [m for m in msgs if "bump_depth" not in m]


@pytest.mark.parametrize("options, alpha", [
    ("", RGBA[3]),  # an image with alpha: its alpha (as Blender reads map_d)
    ("-imfchan r", RGBA[0]), ("-imfchan g", RGBA[1]), ("-imfchan b", RGBA[2]), ("-imfchan m", RGBA[3]),
    ("-imfchan L", LUMA),  # (the letter in either case)
    ("-imfchan r -mm 0.2 0.5", 0.2 * 255 + 0.5 * RGBA[0]),  # base + gain x value
    ("-mm 0.1 -imfchan g", 0.1 * 255 + RGBA[1]),  # (gain 1 when only base is given)
    ("-imfchan b -mm 0.5 10", 255),  # clipped to 1
])
def test_mtl_map_d_channel_and_range(tmp_path, options, alpha):
    """map_d -imfchan r|g|b|m|l picks the cut-out's channel, -mm base gain rescales it (the MTL
    specification), without a warning."""
    m, msgs = _quad_with(tmp_path, f"map_d {options} c.png")
    assert not msgs
    assert m.alpha_cutoff == 0.5
    assert np.allclose(m.texture[..., 3], alpha, atol=1), (m.texture[0, 0], alpha)


def test_mtl_map_d_of_an_image_without_alpha(tmp_path):
    """Without alpha the map's luminance ("l", the MTL specification's default); -imfchan m on it
    has no matte to read: opaque, with a warning; -imfchan z (no image has a depth channel) is not
    applied, with a warning."""
    m, msgs = _quad_with(tmp_path, "map_d c.png", RGBA[:3])
    assert not msgs and np.all(m.texture[..., 3] == LUMA)
    m, msgs = _quad_with(tmp_path, "map_d -imfchan m c.png", RGBA[:3])
    assert np.all(m.texture[..., 3] == 255)
    assert len(msgs) == 1 and "map_d -imfchan m: 'c.png' has no alpha (matte) channel: drawn opaque" in msgs[0], msgs
    m, msgs = _quad_with(tmp_path, "map_d -imfchan z c.png")
    assert np.all(m.texture[..., 3] == RGBA[3])
    assert len(msgs) == 1 and re.search(r"not applied.*map_d -imfchan z \('wood'\)", msgs[0]), msgs


@pytest.mark.parametrize("statement, height", [
    ("bump c.png", LUMA / 255),  # luminance, the MTL specification's default for bump maps
    ("bump -imfchan g -bm 0.5 c.png", 0.5 * RGBA[1] / 255),
    ("map_Bump -mm 0.25 2 -imfchan b c.png", 0.25 + 2 * RGBA[2] / 255),
    ("bump -imfchan m -mm -0.5 c.png", RGBA[3] / 255 - 0.5),  # (heights are not clipped)
])
def test_mtl_bump_channel_and_range(tmp_path, statement, height):
    m, msgs = _quad_with(tmp_path, statement)
    assert not msgs and m.normal_map is None
    assert np.allclose(m.height_map, height, atol=1e-6), (m.height_map[0, 0], height)


def test_mtl_bump_channel_of_a_normal_map_image_is_a_height_map(tmp_path):
    """An image that looks like a normal map is one, unless -imfchan picks a channel of it: then
    that channel is a height map. -mm on a normal map (no heights to rescale) warns."""
    flat = (128, 128, 255)
    m, msgs = _quad_with(tmp_path, "map_Bump c.png", flat)
    assert not msgs and m.normal_map is not None and m.height_map is None
    m, msgs = _quad_with(tmp_path, "map_Bump -imfchan r c.png", flat)
    assert not msgs and m.normal_map is None and np.allclose(m.height_map, 128 / 255)
    m, msgs = _quad_with(tmp_path, "map_Bump -mm 0 2 c.png", flat)
    assert m.normal_map is not None
    assert len(msgs) == 1 and "map_Bump 'c.png' is a normal map: its -mm (for heights) is not applied" in msgs[0], msgs


def test_mtl_colour_map_mm(tmp_path):
    """-mm base gain on map_Kd and map_Ke: their 8-bit values base + gain x value (clipped), the
    alpha kept; no warning."""
    m, msgs = _quad_with(tmp_path, "map_Kd -mm 0.2 0.5 c.png\nKe 1 1 1\nmap_Ke -mm 0 3 c.png")
    assert not msgs
    assert np.all(m.texture[..., :3] == [151, 101, 66]) and np.all(m.texture[..., 3] == RGBA[3])
    assert np.all(m.emission_texture == [255, 255, 90])


# ----------------------------------------------------------------------------------------- 11


def test_a_centimetre_scene_warns_with_the_fix(tmp_path):
    (tmp_path / "tiny.obj").write_text("v 0 0 0\nv 0.01 0 0\nv 0 0 0.01\nf 1 3 2\n")
    with pytest.warns(UserWarning, match=r"0.01 m across.*--vpl-eps 0.0001 and --ao-radius 0.0025"):
        load_scene(tmp_path / "tiny.obj")
    scene = write_scene(tmp_path, """
    [[mesh]]
    file = "tiny.obj"
    [ao]
    radius = 0.002
    """)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        load_scene(scene)
    assert len(caught) == 1 and "--vpl-eps" in str(caught[0].message)
    assert "--ao-radius" not in str(caught[0].message)  # the scene has set its radius
    (tmp_path / "metre.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 0 1\nf 1 3 2\n")
    _quiet_load(tmp_path / "metre.obj")


def test_a_scene_far_from_the_origin_warns_with_the_move(tmp_path):
    """An 8 m scene 1e5 m out has float32 positions 7.8 mm apart (a 1024 shadow map's texel over
    it is 11 mm): its shadows speckled on 1.2% of the pixels without a word (3 km out: 0.02%, and
    no warning)."""
    (tmp_path / "room.obj").write_text("v 0 0 0\nv 8 0 0\nv 0 0 8\nv 0 3 0\nf 1 3 2\nf 1 2 4\n")
    for far, warns in ((1e5, True), (3000.0, False), (0.0, False)):
        scene = write_scene(tmp_path, f"""
        [[mesh]]
        file = "room.obj"
        translate = [{far}, 0, {far}]
        """)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            load_scene(scene)
        said = [str(w.message) for w in caught]
        if warns:
            assert len(said) == 1 and "8 m across but 1e+05 m from the origin" in said[0], said
            assert "0.0078 m apart" in said[0] and "by [-100004, -1.5, -100004]" in said[0], said
        else:
            assert not said, said
    (tmp_path / "far.obj").write_text("v 1e5 0 0\nv 100008 0 0\nv 1e5 0 8\nf 1 3 2\n")
    with pytest.warns(UserWarning, match=r"far.obj: 8 m across but 1e\+05 m from the origin") as caught:
        load_scene(tmp_path / "far.obj")
    # a bare mesh file has no [[mesh]] to translate: the warning says to give it a scene file that does
    said = str(caught[0].message)
    assert 'a scene file with a [[mesh]] file = "far.obj" and translate = [-100004, 0, -4]' in said, said
    (tmp_path / "s.toml").write_text('[[mesh]]\nfile = "far.obj"\ntranslate = [-100004, 0, -4]\n')
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_scene(tmp_path / "s.toml")  # (the move it says brings the scene back: no warning)


# ----------------------------------------------------------------------------------------- 12

PLANE = '[[mesh]]\nprimitive = "plane"\n'
TRI_OBJ = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"
BAD_VALUES = {
    "obj_vertex": (PLANE + '[[mesh]]\nfile = "big.obj"\n', {"big.obj": TRI_OBJ.replace("v 1 0 0", "v 1e39 0 0")},
                   ["mesh[1].file", "float32"]),
    "translate": (PLANE + "translate = [1e39, 0, 0]\n", {}, ["mesh[0].translate", "float32"]),
    "scale": (PLANE + "scale = 1e300\n", {}, ["mesh[0].scale", "float32"]),
    "scaled_vertices": (PLANE + "scale = 1e20\n" + '[[mesh]]\nfile = "far.obj"\nscale = 1e20\n',
                        {"far.obj": TRI_OBJ.replace("v 1 0 0", "v 1e20 0 0")}, ["mesh[1]", "float32"]),
    "irradiance": (PLANE + "[sun]\ndirection = [0, 1, 0]\nirradiance = [1e39, 1, 1]\n", {}, ["sun.irradiance", "float32"]),
    "emission": (PLANE + "emission = [1e39, 1, 1]\n", {}, ["mesh[0].emission", "float32"]),
    "empty_envmap": (PLANE + '[sky]\nenvmap = "e.npy"\n', {"e.npy": np.zeros((0, 0, 3), np.float32)},
                     ["sky.envmap", "empty"]),
    "1d_envmap": (PLANE + '[sky]\nenvmap = "e.npy"\n', {"e.npy": np.ones(5, np.float32)}, ["sky.envmap", "shape (5,)"]),
    # what is wrong, said as such: a float64 value float32 cannot hold (the cast made it inf: it was
    # "negative or non-finite radiance"), NaN, a negative value, complex numbers (cast without a word)
    "huge_envmap": (PLANE + '[sky]\nenvmap = "e.npy"\n', {"e.npy": np.full((2, 4, 3), 1e300)},
                    ["sky.envmap", "e.npy: has a value 1e+300, beyond float32's range"]),
    "nan_envmap": (PLANE + '[sky]\nenvmap = "e.npy"\n', {"e.npy": np.full((2, 4, 3), np.nan, np.float32)},
                   ["sky.envmap", "e.npy: has 24 NaN values"]),
    "negative_envmap": (PLANE + '[sky]\nenvmap = "e.npy"\n', {"e.npy": np.full((2, 4, 3), -0.5, np.float32)},
                        ["sky.envmap", "e.npy: has 24 negative values, down to -0.5"]),
    # a PNG is no sky, said as the viewer says it of one dropped (it was "unknown radiance format")
    "png_envmap": (PLANE + '[sky]\nenvmap = "e.png"\n', {"e.png": "(not read)"},
                   ["sky.envmap: e.png: a .png image holds no radiance (its values are display-encoded): radiance "
                    "is read from .npy, .exr, .hdr or .pfm"]),
    "complex_envmap": (PLANE + '[sky]\nenvmap = "e.npy"\n', {"e.npy": np.ones((2, 4, 3), np.complex64)},
                       ["sky.envmap", "e.npy: holds complex64 values, not real numbers"]),
    "keyframe_no_direction": (PLANE + "[bench]\n[[bench.keyframe]]\nposition = [0, 1, 2]\ntarget = [0, 1, 2]\n", {},
                              ["bench.keyframe[0].target", "equals bench.keyframe[0].position"]),
}


@pytest.mark.parametrize("case", sorted(BAD_VALUES))
def test_values_beyond_float32_and_bad_envmaps_are_one_line(tmp_path, capsys, case):
    from app.cli import main

    body, files, needles = BAD_VALUES[case]
    for name, content in files.items():
        if isinstance(content, np.ndarray):
            np.save(tmp_path / name, content)
        else:
            (tmp_path / name).write_text(content)
    assert main(["info", str(write_scene(tmp_path, body))]) == 2
    err = [e for e in capsys.readouterr().err.strip().splitlines() if not e.startswith("warning:")]
    assert len(err) == 1 and all(n in err[0] for n in needles), err


@pytest.mark.parametrize("name", ["e.hdr", "e.exr", "f16.npy", "f32.npy", "f64.npy", "int.npy", "uint8.npy",
                                  "rgba.npy", "tiny.npy"])
def test_envmaps_of_every_format_and_type_load(tmp_path, name):
    """RGBE, OpenEXR and .npy maps of float16, 32 and 64, integers, four channels, 1 x 2 pixels:
    [sky] envmap reads each as its radiance (a float64 map is refused only beyond float32)."""
    from app.images import write_exr, write_rgbe

    want = np.full((1, 2, 3) if name == "tiny.npy" else (2, 4, 3), 2.0)
    if name == "e.hdr":
        write_rgbe(tmp_path / name, want)
    elif name == "e.exr":
        write_exr(tmp_path / name, want.astype(np.float32))
    else:
        dtype = {"f16": np.float16, "f32": np.float32, "int": np.int64, "uint8": np.uint8}.get(name[:-4], np.float64)
        np.save(tmp_path / name, np.concatenate([want, want[..., :1]], axis=2) if name == "rgba.npy" else
                want.astype(dtype))
    sky = load_scene(write_scene(tmp_path, PLANE + f'[sky]\nenvmap = "{name}"\n')).sky
    assert sky.envmap.dtype == np.float32 and sky.envmap.shape == want.shape, sky.envmap.shape
    assert np.allclose(sky.envmap, want, rtol=0.01), sky.envmap[0, 0]  # (RGBE reads a level's centre)


# ----------------------------------------------------------------------------------------- 13


@pytest.mark.parametrize("head", ["", "mtllib gone.mtl\nusemtl a\n", "mtllib m.mtl\nusemtl other\n"])
def test_obj_without_a_material_has_the_default_albedo(tmp_path, head):
    """Faces with texture coordinates and no material (none given, its library missing, its name
    not defined): the default albedo, untextured, not trimesh's stand-in (a grey of 0.4 times a
    2 x 2 texture of sRGB 100: albedo 0.05)."""
    (tmp_path / "m.mtl").write_text("newmtl a\nKd 0.2 0.4 0.6\n")
    (tmp_path / "q.obj").write_text(head + QUAD_OBJ.split("\n", 2)[2])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # (the missing library, the undefined name: tests/test_assets.py)
        m = load_scene(tmp_path / "q.obj").meshes[0]
    assert m.texture is None and np.allclose(m.albedo, 0.8)


@pytest.mark.parametrize("mode", ["I;16", "I;16 dark", "F", "LA", "La", "P", "RGB;16"])
def test_textures_of_16_bits_grey_alpha_and_palette(tmp_path, mode):
    """A 16-bit grey texture (which PIL's convert clips to white), a dark one (all its values
    under 256 of 65535: it was read as 8 bits, 257 times too bright), a 32-bit float TIFF (PIL's
    convert rounds [0, 1] to 0 or 1: it was near black), grey + alpha, grey + premultiplied alpha
    (a TIFF's associated alpha, mode La, which PIL converts to LA alone: it was "not a readable
    image", or the load failed), a palette, 16-bit RGB: the colour they show, as map_Kd, glTF base
    colour and a [[mesh]] texture."""
    from PIL import Image

    if mode == "La":
        premultiplied_grey_tiff(tmp_path / "t.png", 40, 100)
        want = [102, 102, 102, 100]  # 40 / 100 x 255, unpremultiplied
    elif mode == "I;16":
        Image.fromarray(np.full((2, 4), 100 * 257, np.uint16)).save(tmp_path / "t.png")
        want = [100, 100, 100, 255]
    elif mode == "I;16 dark":
        Image.fromarray(np.full((2, 4), 200, np.uint16)).save(tmp_path / "t.png")
        want = [1, 1, 1, 255]  # 200 / 65535 x 255 = 0.78
    elif mode == "F":
        Image.fromarray(np.full((2, 4), 100 / 255, np.float32)).save(tmp_path / "t.tif")
        (tmp_path / "t.tif").rename(tmp_path / "t.png")  # (PIL reads the file by its content)
        want = [100, 100, 100, 255]
    elif mode == "LA":
        Image.new("LA", (4, 2), (100, 40)).save(tmp_path / "t.png")
        want = [100, 100, 100, 40]
    elif mode == "P":
        img = Image.new("P", (4, 2), 1)
        img.putpalette([0, 0, 0, 200, 120, 40] + [0] * 762)
        img.save(tmp_path / "t.png")
        want = [200, 120, 40, 255]
    else:  # 16-bit RGB, as PNG writes it (PIL reads it as 8 bits)
        import struct
        import zlib

        row = b"\0" + np.tile(np.array([200 * 257, 120 * 257, 40 * 257], ">u2"), 4).tobytes()
        chunk = lambda kind, data: struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
        (tmp_path / "t.png").write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 4, 2, 16, 2, 0, 0, 0))
                                         + chunk(b"IDAT", zlib.compress(row * 2)) + chunk(b"IEND", b""))
        want = [200, 120, 40, 255]
    (tmp_path / "m.mtl").write_text("newmtl wood\nKd 1 1 1\nmap_Kd t.png\n")
    (tmp_path / "q.obj").write_text(QUAD_OBJ)
    g = _textured(tmp_path, "t.png")
    scene = write_scene(tmp_path, '[[mesh]]\nprimitive = "plane"\ntexture = "t.png"\n')
    for path in (tmp_path / "q.obj", g.save(tmp_path / "t.gltf"), scene):
        m = _quiet_load(path).meshes[0]
        assert m.texture is not None and np.all(m.texture == want), (path.name, m.texture[0, 0], want)


def test_a_premultiplied_grey_cut_out_is_its_alpha(tmp_path):
    """map_d of a grey + premultiplied alpha TIFF (mode La): its alpha is the cut-out (PIL
    converts La to LA alone: the map was "cannot be read", drawn opaque)."""
    premultiplied_grey_tiff(tmp_path / "d.tif", 40, 100)
    (tmp_path / "m.mtl").write_text("newmtl wood\nKd 1 1 1\nmap_d d.tif\n")
    (tmp_path / "q.obj").write_text(QUAD_OBJ)
    scene, msgs = load_with_warnings(tmp_path / "q.obj")
    m = scene.meshes[0]
    assert not msgs and m.alpha_cutoff == 0.5 and np.all(m.texture[..., 3] == 100), (msgs, m.texture)


def test_an_unsigned_32_bit_texture_is_read_over_2_to_the_32(tmp_path):
    """A 32-bit unsigned integer TIFF (PIL reads it as signed mode I): its values over 2^32 - 1
    (those from 2^31 were negative: white came out black)."""
    import io

    from PIL import Image

    v = np.array([[0, 2 ** 31, 3_000_000_000, 2 ** 32 - 1]] * 2, np.uint32)
    buf = io.BytesIO()
    Image.fromarray(v.view(np.int32)).save(buf, format="TIFF")  # (PIL writes I as signed: SampleFormat 2)
    entry = (339).to_bytes(2, "little") + b"\x03\x00\x01\x00\x00\x00"  # SampleFormat, SHORT, 1 value
    assert buf.getvalue().count(entry + b"\x02\x00") == 1
    (tmp_path / "t.tif").write_bytes(buf.getvalue().replace(entry + b"\x02\x00", entry + b"\x01\x00"))
    scene = _quiet_load(write_scene(tmp_path, '[[mesh]]\nprimitive = "plane"\ntexture = "t.tif"\n'))
    want = np.round(v / (2.0 ** 32 - 1) * 255.0)  # 0, 128, 178, 255
    assert np.all(scene.meshes[0].texture[..., 0] == want), scene.meshes[0].texture[..., 0]


@pytest.mark.parametrize("values, span", [(200.0, "from 200 to 200"), (-1.0, "from -1 to -1"),
                                          (np.nan, "none finite")])
def test_a_float_texture_outside_0_1_is_clipped_with_a_warning(tmp_path, values, span):
    """A 32-bit float TIFF texture whose values are outside [0, 1] (one written as 0-255, a
    negative one, NaN): clipped to [0, 1], and said (it came out white or black without a word)."""
    from PIL import Image

    Image.fromarray(np.full((2, 4), values, np.float32)).save(tmp_path / "t.tif")
    scene, msgs = load_with_warnings(write_scene(tmp_path, '[[mesh]]\nprimitive = "plane"\ntexture = "t.tif"\n'))
    want = 255 if values == 200.0 else 0
    assert np.all(scene.meshes[0].texture[..., :3] == want), scene.meshes[0].texture[0, 0]
    assert any(f"t.tif: 8 of its 8 float values are outside [0, 1] ({span}): clipped" in m for m in msgs), msgs


def _signed_16_bit_tiff(path, values) -> None:
    """An int16 array as a TIFF of signed 16-bit samples (BitsPerSample 16, SampleFormat 2, as
    libtiff, OpenCV and tifffile write one): Pillow writes its bits as I;16, told they are signed."""
    from PIL import Image

    Image.fromarray(np.asarray(values, np.int16).view(np.uint16)).save(path, tiffinfo={339: 2})
    with Image.open(path) as im:
        assert im.tag_v2[258] == (16,) and im.tag_v2[339] == (2,) and np.array_equal(np.asarray(im), values)


@pytest.mark.parametrize("bits", [16, 32])
def test_a_signed_integer_texture_is_read_as_signed_normalised(tmp_path, bits):
    """A TIFF texture of signed 16- or 32-bit samples: value / (2^(bits-1) - 1), as OpenGL and
    glTF read signed normalised integers (the top value white, half of it mid grey), negative
    values 0, said in a warning (over 65535 or 2^32 - 1, the top value was 0.5, at 128 of 255,
    and the negative ones black without a word)."""
    from PIL import Image

    top = 2 ** (bits - 1) - 1
    v = np.array([[-top - 1, -7, 0, top // 4, top // 2 + 1, top]] * 2, np.int64)
    if bits == 16:
        _signed_16_bit_tiff(tmp_path / "t.tif", v)
    else:
        Image.fromarray(v.astype(np.int32)).save(tmp_path / "t.tif")  # (Pillow writes I as signed 32 bits)
    scene, msgs = load_with_warnings(write_scene(tmp_path, '[[mesh]]\nprimitive = "plane"\ntexture = "t.tif"\n'))
    assert np.all(scene.meshes[0].texture[..., 0] == [0, 0, 0, 64, 128, 255]), scene.meshes[0].texture[..., 0]
    want = f"t.tif: 4 of its 12 signed {bits}-bit values are negative (from {-top - 1:g} to {top:g}): " \
           f"read over {top}, clipped to 0"
    assert any(want in m for m in msgs), msgs


def test_a_signed_16_bit_height_map_and_image_keep_their_full_range(tmp_path, capsys):
    """An MTL bump map of signed 16 bits (0 .. 32767, no negative value: no warning) is its
    heights over 32767, the top one 1 (it was 0.5: half the relief); `radiance compare` reads two
    such TIFFs alike; a signed 32-bit TIFF whose values are all in 0..65535 (what Pillow writes
    for any 32-bit integer image) is still read over 65535."""
    from PIL import Image

    from app.images import read_image

    h = np.array([[0, 100, 16384, 32767]] * 2, np.int16)
    _signed_16_bit_tiff(tmp_path / "h.tif", h)
    (tmp_path / "m.mtl").write_text("newmtl wood\nKd 1 1 1\nbump h.tif\n")
    (tmp_path / "q.obj").write_text(QUAD_OBJ)
    scene, msgs = load_with_warnings(tmp_path / "q.obj")
    assert [m for m in msgs if "bump_depth" not in m] == [], msgs  # (a bare file's heights are not used)
    m = scene.meshes[0]
    assert m.height_map is not None and np.allclose(m.height_map, h / 32767.0, atol=1e-6), m.height_map
    assert np.allclose(read_image(tmp_path / "h.tif")[..., 1], h / 32767.0, atol=1e-6)
    Image.fromarray(np.array([[0, 1000, 65535]], np.int32)).save(tmp_path / "w.tif")
    assert np.allclose(read_image(tmp_path / "w.tif")[0, :, 0], [0, 1000 / 65535, 1], atol=1e-6)


def test_a_signed_32_bit_texture_of_16_bit_values_with_a_negative_one_keeps_its_range(tmp_path):
    """A signed 32-bit TIFF (what Pillow writes for any int32 array) of values up to 65535 with a
    negative one among them (a -1 "no data"): still over 65535, the negative value 0 with a
    warning; it was read over 2^31 - 1, every texel black (65535 at 3e-5)."""
    from PIL import Image

    Image.fromarray(np.array([[-1, 0, 32768, 65535]] * 2, np.int32)).save(tmp_path / "t.tif")
    scene, msgs = load_with_warnings(write_scene(tmp_path, '[[mesh]]\nprimitive = "plane"\ntexture = "t.tif"\n'))
    assert np.all(scene.meshes[0].texture[..., 0] == [0, 0, 128, 255]), scene.meshes[0].texture[..., 0]
    want = "t.tif: 2 of its 8 signed 32-bit values are negative (from -1 to 65535): read over 65535, clipped to 0"
    assert any(want in m for m in msgs), msgs


def test_a_dark_16_bit_height_map_is_read_over_65535(tmp_path):
    """An MTL bump map of 16 bits whose heights are all under 256 of 65535 (a shallow relief): its
    heights as the file has them, not 257 times higher (it was read as 8 bits)."""
    from PIL import Image

    h = np.array([[0, 100, 200, 250]] * 2, np.uint16)
    Image.fromarray(h).save(tmp_path / "h.png")
    (tmp_path / "m.mtl").write_text("newmtl wood\nKd 1 1 1\nbump h.png\n")
    (tmp_path / "q.obj").write_text(QUAD_OBJ)
    with pytest.warns(UserWarning, match="bump_depth"):  # (a bare file's heights are not used)
        m = load_scene(tmp_path / "q.obj").meshes[0]
    assert m.height_map is not None and np.allclose(m.height_map, h / 65535.0, atol=1e-6), m.height_map


@pytest.mark.parametrize("encoding", ["utf-8", "latin-1"])
def test_obj_and_mtl_names_with_accents(tmp_path, encoding):
    """Material and texture names with accents, in UTF-8 or in Latin-1 (Windows tools): the
    usemtl finds its material, the map_Kd its file, and the material's map options apply."""
    from PIL import Image

    Image.new("RGB", (4, 2), (200, 100, 50)).save(tmp_path / "bois clair é.png")
    (tmp_path / "m.mtl").write_bytes("newmtl Matériau\nKd 1 1 1\nmap_Kd -mm 0.2 0.5 bois clair é.png\n".encode(encoding))
    (tmp_path / "q.obj").write_bytes(QUAD_OBJ.replace("usemtl wood", "usemtl Matériau").encode(encoding))
    m = _quiet_load(tmp_path / "q.obj").meshes[0]
    assert m.texture is not None and np.all(m.texture[..., :3] == [151, 101, 76])  # (-mm: 51 + 0.5 x value)


def test_obj_comments_after_vertices_and_faces_are_dropped(tmp_path):
    """`v 1 0 0 # corner`, `f 1 2 3 # half`: tinyobjloader and Blender read them; trimesh failed
    on the whole file. The same quad as without the comments."""
    plain = "v 0 0 0\nv 1 0 0\nv 1 0 1\nv 0 0 1\nvn 0 1 0\nf 1//1 2//1 3//1\nf 1//1 3//1 4//1\n"
    (tmp_path / "plain.obj").write_text(plain)
    (tmp_path / "notes.obj").write_text("# a quad\n" + plain.replace("v 1 0 0\n", "v 1 0 0 # corner\n")
                                        .replace("vn 0 1 0\n", "vn 0 1 0#up\n")
                                        .replace("3//1\nf", "3//1   # half\nf") + "f 1//1 4//1 3//1 # one more\n")
    a, b = (load_scene(tmp_path / n).meshes[0] for n in ("plain.obj", "notes.obj"))
    assert len(b.indices) == len(a.indices) + 1
    assert np.array_equal(a.positions, b.positions[:len(a.positions)]) and np.allclose(b.normals, [0, 1, 0])


@pytest.mark.parametrize("fov, ok", [(175.0, True), (179.0, True), (179.5, False), (0.5, False)])
def test_one_field_of_view_range_for_flags_scene_files_and_camera_paths(tmp_path, fov, ok, capsys):
    """--fov took 1..179 degrees, a scene file's fov_y and a camera path's 1..170: a view the
    viewer's C key copied as flags could not be written into a scene file."""
    import json

    from app.cli import main
    from app.errors import UserError
    from app.viewer_input import CameraPath
    from conftest import camera_toml, one_mesh_scene

    scene = one_mesh_scene(tmp_path, 'primitive = "plane"', camera=camera_toml([0, 2, 2], [0, 0, 0], fov))
    path = tmp_path / "path.json"
    path.write_text(json.dumps({"fov_y": fov, "samples": [{"t": 0, "position": [0, 2, 2], "target": [0, 0, 0]}]}))
    if ok:
        assert load_scene(scene).camera.fov_y == fov and CameraPath.load(path).fov_y == fov
    else:
        with pytest.raises(SceneError, match="fov_y"):
            load_scene(scene)
        with pytest.raises(UserError, match="fov_y"):
            CameraPath.load(path)
    assert main(["capture", "nope", "--fov", str(fov), "--out", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err
    assert ("--fov" in err) != ok, err


@pytest.mark.parametrize("bom_in", ["obj", "mtl", "both"])
def test_obj_and_mtl_with_a_byte_order_mark(tmp_path, bom_in):
    """A UTF-8 byte order mark at the start (Windows Notepad, some exporters): the first vertex
    is still a vertex (the face kept, not refused as beyond the file's vertices) and the first
    material is still defined."""
    bom = b"\xef\xbb\xbf"
    mtl = b"newmtl wood\nKd 0.2 0.4 0.6\n"
    (tmp_path / "m.mtl").write_bytes((bom if bom_in != "obj" else b"") + mtl)
    obj = b"v -1 0 0\nv 1 0 0\nv 1 2 0\nv -1 2 0\nmtllib m.mtl\nusemtl wood\nf 1 2 3 4\n"
    (tmp_path / "q.obj").write_bytes((bom if bom_in != "mtl" else b"") + obj)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # (no "usemtl 'wood' not defined")
        m = load_scene(tmp_path / "q.obj").meshes[0]
    assert len(m.indices) == 2 and np.allclose(np.sort(m.positions[:, 0]), [-1, -1, 1, 1])
    assert np.allclose(m.albedo, [0.2, 0.4, 0.6])


@pytest.mark.parametrize("component", ["float", "unsigned short", "unsigned byte"])
def test_gltf_vertex_colours_of_a_textured_mesh(tmp_path, component):
    """COLOR_0 beside a base colour texture (trimesh keeps it as the raw accessor): float in
    [0, 1], or normalized 16-bit and 8-bit integers, all the same linear colours (float was
    read over 255, near black; 16-bit 257 times too bright)."""
    from PIL import Image

    Image.new("RGB", (2, 2), (255, 255, 255)).save(tmp_path / "white.png")
    rgba = np.array([[1.0, 0.0, 0.0, 1.0], [0.0, 0.5, 0.0, 1.0], [0.0, 0.0, 1.0, 1.0], [0.25, 0.25, 0.25, 1.0]])
    g = _textured(tmp_path, "white.png")
    if component == "float":
        colours = {"bufferView": g.view(rgba.astype(np.float32)), "componentType": 5126}
    else:
        dtype, code = (np.uint16, 5123) if component == "unsigned short" else (np.uint8, 5121)
        top = np.iinfo(dtype).max
        colours = {"bufferView": g.view(np.round(rgba * top).astype(dtype)), "componentType": code, "normalized": True}
    g.doc["accessors"].append(dict(colours, count=4, type="VEC4"))
    g.doc["meshes"][0]["primitives"][0]["attributes"]["COLOR_0"] = len(g.doc["accessors"]) - 1
    m = _quiet_load(g.save(tmp_path / "c.gltf")).meshes[0]
    assert m.texture is not None and m.colors is not None
    by_corner = {tuple(p): c for p, c in zip(FLOOR.tolist(), rgba[:, :3])}
    want = np.array([by_corner[tuple(p)] for p in m.positions.tolist()])
    np.testing.assert_allclose(m.colors, want, atol=3e-3)


@pytest.mark.parametrize("component", ["unsigned short", "unsigned byte"])
def test_gltf_normalized_texture_coordinates_interleaved(tmp_path, component):
    """TEXCOORD_0 as normalized integers (glTF 2.0 allows 8- and 16-bit ones), interleaved with
    the positions in one bufferView with a byteStride: the same uvs as floats (trimesh read the
    integers themselves: uvs of 0..65535)."""
    from PIL import Image

    Image.new("RGB", (2, 2), (255, 255, 255)).save(tmp_path / "white.png")
    uv = np.array([[0, 0], [0, 1], [1, 1], [1, 0.5]])
    dtype, code = (np.uint16, 5123) if component == "unsigned short" else (np.uint8, 5121)
    packed = np.round(uv * np.iinfo(dtype).max).astype(dtype)
    stride = 12 + 4
    rows = b"".join(FLOOR[k].tobytes() + packed[k].tobytes().ljust(4, b"\0") for k in range(4))
    g = _textured(tmp_path, "white.png")
    prim = g.doc["meshes"][0]["primitives"][0]
    view = g.view(np.frombuffer(rows, np.uint8))
    g.doc["bufferViews"][view]["byteStride"] = stride
    g.doc["accessors"][prim["attributes"]["POSITION"]].update(bufferView=view)
    g.doc["accessors"].append({"bufferView": view, "byteOffset": 12, "componentType": code, "normalized": True,
                               "count": 4, "type": "VEC2"})
    prim["attributes"]["TEXCOORD_0"] = len(g.doc["accessors"]) - 1
    m = _quiet_load(g.save(tmp_path / "n.gltf")).meshes[0]
    assert m.uvs is not None
    by_corner = {tuple(p): t for p, t in zip(FLOOR.tolist(), uv)}
    want = np.array([by_corner[tuple(p)] for p in m.positions.tolist()])
    np.testing.assert_allclose(m.uvs[:, 0], want[:, 0], atol=3e-3)
    np.testing.assert_allclose(m.uvs[:, 1], 1.0 - want[:, 1], atol=3e-3)  # (glTF's v down, the mesh's up)


def test_obj_indented_statements_are_read(tmp_path):
    """`  v 1 0 0`, `\tf 1 2 3`: trimesh skipped them (the file had no triangles)."""
    (tmp_path / "i.obj").write_text("o quad\n  v 0 0 0\n  v 1 0 0\n  v 1 0 1\n v 0 0 1\n  f 1 2 3\n  f 1 3 4\n")
    m = load_scene(tmp_path / "i.obj").meshes[0]
    assert len(m.indices) == 2 and np.allclose(m.positions.max(axis=0), [1, 0, 1])


@pytest.mark.parametrize("head", ["mtllib a.mtl b.mtl\n", "mtllib a.mtl\nmtllib b.mtl\n", "mtllib my lib.mtl\n"])
def test_obj_with_several_material_libraries(tmp_path, head):
    """`mtllib a.mtl b.mtl` (the OBJ specification lists several) and two mtllib lines: trimesh
    read the first line's rest as one file name (nothing found, or the first library only); a
    name with a space that is one file stays one."""
    (tmp_path / "a.mtl").write_text("newmtl red\nKd 0.6 0.1 0.1\n")
    (tmp_path / "b.mtl").write_text("\ufeffnewmtl green\nKd 0.1 0.6 0.1\n", encoding="utf-8")
    (tmp_path / "my lib.mtl").write_text("newmtl red\nKd 0.6 0.1 0.1\nnewmtl green\nKd 0.1 0.6 0.1\n")
    quad = "v 0 0 0\nv 1 0 0\nv 1 0 1\nv 0 0 1\nv 2 0 0\nv 2 0 1\n"
    (tmp_path / "q.obj").write_text(head + quad + "usemtl red\nf 1 2 3\nf 1 3 4\nusemtl green\nf 2 5 6\nf 2 6 3\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # (no library or material reported missing)
        meshes = load_scene(tmp_path / "q.obj").meshes
    albedo = sorted(tuple(float(x) for x in np.round(m.albedo, 2)) for m in meshes)  # (trimesh keeps Kd in 8 bits)
    assert albedo == [(0.1, 0.6, 0.1), (0.6, 0.1, 0.1)], albedo


def test_mtl_decal_and_displacement_maps_are_named_as_not_drawn(tmp_path):
    """A decal or displacement map changes the picture a renderer draws; they were ignored without a word."""
    (tmp_path / "m.mtl").write_text("newmtl a\nKd 0.5 0.5 0.5\ndecal -o 0.1 0 0 logo.png\ndisp bumps.png\n"
                                    "newmtl b\nKd 0.5 0.5 0.5\nmap_Ks spec.png\n")
    (tmp_path / "q.obj").write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 0 1\nusemtl a\nf 1 2 3\nusemtl b\nf 1 3 2\n")
    said = load_with_warnings(tmp_path / "q.obj")[1]
    drawn = [m for m in said if "not drawn" in m]
    assert len(drawn) == 1 and "decal ('a')" in drawn[0] and "disp ('a')" in drawn[0] and "map_Ks" not in drawn[0], said
    assert not any("options not applied" in m for m in said)  # (the decal's -o: said once, above)


def test_obj_with_classic_mac_line_ends(tmp_path):
    """CR alone between lines (classic Mac OS tools): trimesh read the file as one line."""
    (tmp_path / "cr.obj").write_bytes(b"v 0 0 0\rv 1 0 0\rv 1 0 1\rv 0 0 1\rf 1 2 3\rf 1 3 4\r")
    m = load_scene(tmp_path / "cr.obj").meshes[0]
    assert len(m.indices) == 2 and np.allclose(m.positions.max(axis=0), [1, 0, 1])


def test_a_mesh_entrys_albedo_replaces_the_files_vertex_colours(tmp_path):
    """[[mesh]] albedo is an override: it replaced the file's base colour and texture but kept its
    vertex (or PLY face) colours, which then multiplied it: albedo [1, 0, 0] over green faces was
    black. Without the override the face colours stay."""
    (tmp_path / "c.ply").write_text(
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
        "element face 2\nproperty list uchar int vertex_indices\nproperty uchar red\nproperty uchar green\n"
        "property uchar blue\nend_header\n-1 0 -1\n1 0 -1\n1 0 1\n-1 0 1\n3 0 2 1 0 255 0\n3 0 3 2 0 255 0\n")
    coloured = load_scene(write_scene(tmp_path, '[[mesh]]\nfile = "c.ply"\n', "a.toml")).meshes[0]
    assert coloured.colors is not None and np.allclose(coloured.colors, [0.0, 1.0, 0.0])
    red = load_scene(write_scene(tmp_path, '[[mesh]]\nfile = "c.ply"\nalbedo = [1.0, 0.0, 0.0]\n', "b.toml")).meshes[0]
    assert red.colors is None and red.texture is None and np.array_equal(red.albedo, [1.0, 0.0, 0.0])


def test_a_textured_primitive_without_an_albedo_is_the_image(tmp_path):
    """A primitive has no material: `texture` alone was the image x the default albedo 0.8 (a
    fifth darker than the file); as under an MTL map_Kd without Kd, the image is the colour.
    An albedo given still multiplies it, and an untextured primitive keeps the default."""
    from PIL import Image

    Image.new("RGB", (4, 4), (200, 100, 50)).save(tmp_path / "t.png")
    plane = '[[mesh]]\nprimitive = "plane"\n'
    assert np.array_equal(load_scene(write_scene(tmp_path, plane + 'texture = "t.png"\n')).meshes[0].albedo, [1, 1, 1])
    given = load_scene(write_scene(tmp_path, plane + 'texture = "t.png"\nalbedo = [0.5, 0.5, 0.5]\n')).meshes[0]
    assert np.array_equal(given.albedo, [0.5, 0.5, 0.5]) and given.texture is not None
    assert np.allclose(load_scene(write_scene(tmp_path, plane)).meshes[0].albedo, 0.8)


def test_a_mesh_entrys_transform_scales_then_turns_about_x_y_z_then_moves(tmp_path):
    """docs/architecture.md: scale, then rotate_deg about X, then Y, then Z (fixed, right-handed
    axes: +90 about Y turns +x toward -z), then translate; normals follow (inverse transpose)."""
    (tmp_path / "t.obj").write_text("v 1 0 0\nv 1 1 0\nv 1 0 1\nf 1 2 3\n")
    m = load_scene(write_scene(tmp_path, '[[mesh]]\nfile = "t.obj"\nscale = [2, 3, 1]\nrotate_deg = [90, 90, 0]\n'
                                         'translate = [10, 0, 0]\n')).meshes[0]
    # (1, 0, 0) -> scale (2, 0, 0) -> X: (2, 0, 0) -> Y: (0, 0, -2) -> +10 x
    # (1, 1, 0) -> (2, 3, 0) -> X: (2, 0, 3) -> Y: (3, 0, -2);  (1, 0, 1) -> (2, 0, 1) -> X: (2, -1, 0) -> Y: (0, -1, -2)
    got = {tuple(np.round(p, 5)) for p in m.positions.astype(np.float64)}
    assert got == {(10.0, 0.0, -2.0), (13.0, 0.0, -2.0), (10.0, -1.0, -2.0)}
    assert np.allclose(np.abs(m.normals), [0.0, 0.0, 1.0], atol=1e-6)  # the face's plane z = -2


def test_a_mesh_entrys_texture_on_a_file_uses_the_files_texture_coordinates(tmp_path):
    """The loader dropped a file's uvs where none of its own maps was drawn, so `texture` (or
    normal_map, uv_scale) on an OBJ with vt but no map_Kd, or with albedo on a textured file
    (the override drops the file's map), was "has no texture coordinates"."""
    from PIL import Image

    Image.new("RGB", (4, 4), (200, 100, 50)).save(tmp_path / "t.png")
    (tmp_path / "uv.obj").write_text("v -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
                                     "f 1/1 3/3 2/2\nf 1/1 4/4 3/3\n")
    (tmp_path / "m.mtl").write_text("newmtl m\nKd 0.5 0.5 0.5\nmap_Kd t.png\n")
    (tmp_path / "tex.obj").write_text("mtllib m.mtl\nusemtl m\n" + (tmp_path / "uv.obj").read_text())
    for file, extra in (("uv.obj", ""), ("uv.obj", "albedo = [1.0, 0.0, 0.0]\n"), ("tex.obj", "albedo = [1.0, 0.0, 0.0]\n"),
                        ("uv.obj", "uv_scale = [2.0, 2.0]\n")):
        body = f'[[mesh]]\nfile = "{file}"\n{extra}' + ('' if "uv_scale" in extra else 'texture = "t.png"\n')
        m = load_scene(write_scene(tmp_path, body, "s.toml")).meshes[0]
        assert m.uvs is not None and len(m.uvs) == len(m.positions), (file, extra)
        assert "uv_scale" in extra or (m.texture is not None and m.texture.shape[:2] == (4, 4)), (file, extra)
    assert np.allclose(sorted(set(m.uvs[:, 0].round(3))), [0.0, 2.0])  # uv_scale on the file's own uvs


_COLOURED_V = "v -1 0 1 1 0 0\nv 1 0 1 0 1 0\nv 1 0 -1 0 0 1\nv -1 0 -1 1 1 0\nvn 0 1 0\n"


@pytest.mark.parametrize("extra", ["vt", "material", "both"])
def test_obj_vertex_colours_beside_uvs_or_a_material(tmp_path, extra):
    """An OBJ's vertex colours (`v x y z r g b`) beside vt or a material multiply the albedo as
    they do without them (trimesh keeps them only on a mesh with neither: they were dropped, the
    faces drawn in the default 0.8 or the Kd). The vt split vertex 1 (two uvs): its copies keep its colour."""
    (tmp_path / "plain.obj").write_text(_COLOURED_V + "f 1//1 2//1 3//1\nf 1//1 3//1 4//1\n")
    want, = _quiet_load(tmp_path / "plain.obj").meshes
    assert want.colors is not None and np.allclose(want.albedo, 1.0)
    head, faces = _COLOURED_V, "f 1//1 2//1 3//1\nf 1//1 3//1 4//1\n"
    if extra in ("vt", "both"):
        head += "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvt 0.5 0.5\n"
        faces = "f 1/1/1 2/2/1 3/3/1\nf 1/5/1 3/3/1 4/4/1\n"
    if extra in ("material", "both"):
        (tmp_path / "m.mtl").write_text("newmtl half\nKd 0.5 0.5 0.5\n")
        head, faces = "mtllib m.mtl\n" + head, "usemtl half\n" + faces
    (tmp_path / "m.obj").write_text(head + faces)
    m, = _quiet_load(tmp_path / "m.obj").meshes
    assert m.colors is not None and len(m.colors) == len(m.positions) >= 4
    kd = 0.5 if extra != "vt" else 1.0
    assert np.allclose(m.albedo, kd)
    for p, col in zip(m.positions, m.colors):  # each vertex its position's colour
        k = np.flatnonzero(np.all(np.isclose(want.positions, p), axis=1))[0]
        assert np.allclose(col, want.colors[k])
    if extra != "material":
        assert len(m.positions) == 5  # (vertex 1 twice)


@pytest.mark.parametrize("extra", ["vt", "material", "both", "vt, two objects"])
def test_obj_vertex_colours_of_v_lines_at_one_position_are_each_their_own(tmp_path, extra):
    """Two `v` lines at one position of different colours (an exporter's split at a colour seam),
    beside vt or a material: each corner has the colour of the `v` line its face names, as without
    vt (all corners took the last line's colour: the red triangle's corner at the origin was blue)."""
    head = "v 0 0 0 1 0 0\nv 1 0 0 1 0 0\nv 0 1 0 1 0 0\nv 0 0 0 0 0 1\nv 0 -1 0 0 0 1\nv 1 0 0 0 0 1\nvn 0 0 1\n"
    faces = ["f 1//1 2//1 3//1\n", "f 4//1 5//1 6//1\n"]
    if "vt" in extra or extra == "both":
        head += "vt 0 0\nvt 1 0\n"
        faces = ["f 1/1/1 2/2/1 3/1/1\n", "f 4/1/1 5/2/1 6/1/1\n"]
    if extra in ("material", "both"):
        (tmp_path / "m.mtl").write_text("newmtl half\nKd 0.5 0.5 0.5\n")
        head, faces[0] = "mtllib m.mtl\n" + head, "usemtl half\n" + faces[0]
    if "two objects" in extra:
        faces = ["o a\n" + faces[0], "o b\n" + faces[1]]
    (tmp_path / "m.obj").write_text(head + "".join(faces))
    meshes = _quiet_load(tmp_path / "m.obj").meshes
    seen = 0
    for m in meshes:
        assert m.colors is not None and len(m.colors) == len(m.positions)
        for tri in np.asarray(m.indices).reshape(-1, 3):
            p = m.positions[tri]
            if np.any(np.all(np.isclose(p, (0, 1, 0)), axis=1)):
                want, seen = (1, 0, 0), seen + 1  # (the red triangle)
            else:
                assert np.any(np.all(np.isclose(p, (0, -1, 0)), axis=1))
                want, seen = (0, 0, 1), seen + 1
            assert np.allclose(m.colors[tri], want), (extra, p, m.colors[tri])
    assert seen == 2


@pytest.mark.parametrize("form", ["v/vt", "v//vn", "v/vt/vn", "v (a material)", "quads and triangles"])
def test_obj_vertex_colours_per_corner_match_a_reference(tmp_path, form):
    """A grid of cells, each written with `v` lines of its own (a colour of its own per corner, on
    positions the neighbouring cells share), faces in two materials, relative indices: each
    drawn corner has the colour of the `v` line its face names (numpy reference over the faces as
    written), whichever reference form the faces use."""
    from app.scene import srgb_to_linear

    rng = np.random.default_rng(7)
    (tmp_path / "m.mtl").write_text("newmtl a\nKd 0.5 0.5 0.5\nnewmtl b\nKd 0.25 0.25 0.25\n")
    lines, want = ["mtllib m.mtl", "vn 0 0 1", "vt 0 0", "vt 1 0", "vt 1 1"], {}
    for cell in range(24):
        x, y = cell % 6, cell // 6
        corners = [(x, y), (x + 1, y), (x + 1, y + 1), (x, y + 1)]
        colours = rng.integers(0, 256, (4, 3))
        lines.append(f"usemtl {'ab'[cell % 2]}")
        for (px, py), c in zip(corners, colours):
            lines.append(f"v {px} {py} 0 " + " ".join(f"{k / 255:.6f}" for k in c))
        if form == "quads and triangles" and cell % 3:
            lines.append("f -4 -3 -2 -1")
            tris = [(0, 1, 2), (0, 2, 3)]
        else:
            ref = {"v/vt": "{}/{}", "v//vn": "{}//1", "v/vt/vn": "{}/{}/1"}.get(form, "{}")
            lines.append("f " + " ".join(ref.format(k - 4, (k % 3) + 1) for k in range(4)[:3]))
            lines.append("f " + " ".join(ref.format(k - 4, (k % 3) + 1) for k in (0, 2, 3)))
            tris = [(0, 1, 2), (0, 2, 3)]
        for t in tris:  # (each triangle by its centre: the corners' colours, by position)
            centre = tuple(int(k) for k in np.sum([corners[k] for k in t], axis=0))  # (3 x the centre)
            want[centre] = {corners[k]: srgb_to_linear(colours[k] / 255.0) for k in t}
    (tmp_path / "m.obj").write_text("\n".join(lines) + "\n")
    seen = 0
    for m in _quiet_load(tmp_path / "m.obj").meshes:
        assert m.colors is not None and len(m.colors) == len(m.positions)
        for tri in np.asarray(m.indices).reshape(-1, 3):
            p = m.positions[tri]
            corners = want[tuple(int(k) for k in p[:, :2].sum(axis=0).round())]
            for q, col in zip(p, m.colors[tri]):
                assert np.allclose(col, corners[(round(float(q[0])), round(float(q[1])))], atol=2e-3), (form, p)
            seen += 1
    assert seen == len(want) == 48
