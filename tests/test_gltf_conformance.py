"""glTF 2.0 files as the specification allows them and exporters write them, read as the
specification says: a file without scenes, meshes no node places, flat normals where a
primitive has none, KHR_mesh_quantization, a texture's second uv set, morph target weights,
skins, maps placed by different texture transforms."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from app.scene import SceneError, load_scene
from conftest import Gltf

# a 2 m floor at y = 0 facing +Y (counter-clockwise seen from above)
FLOOR = np.array([[-1, 0, -1], [-1, 0, 1], [1, 0, 1], [1, 0, -1]], np.float32)
FLOOR_TRIS = [[0, 1, 2], [0, 2, 3]]
UP = np.tile([0.0, 1.0, 0.0], (4, 1))


def _quiet_load(path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return load_scene(path)


def test_a_file_without_scenes_draws_its_root_nodes(tmp_path):
    """No `scenes` (the specification allows it): the nodes that are no node's child are drawn,
    with their transforms, as the file's camera and lights already were (trimesh drew nothing:
    'has no triangles (no faces)')."""
    g = Gltf()
    del g.doc["scene"], g.doc["scenes"]
    child = g.node(root=False, mesh=g.mesh(FLOOR, FLOOR_TRIS, NORMAL=UP, name="floor"), translation=[0, 2, 0])
    g.node(root=False, children=[child], translation=[3, 0, 0])
    (m,) = _quiet_load(g.save(tmp_path / "noscene.gltf")).meshes
    np.testing.assert_allclose(m.positions.min(0), [2, 2, -1])
    np.testing.assert_allclose(m.positions.max(0), [4, 2, 1])


def test_meshes_no_node_places_are_named(tmp_path):
    g = Gltf()
    g.mesh(FLOOR, FLOOR_TRIS, NORMAL=UP, name="orphan")  # in no node
    with pytest.raises(SceneError, match="has 1 mesh but no node of its scene places one"):
        load_scene(g.save(tmp_path / "nonodes.gltf"))


def test_a_primitive_without_normals_is_flat_shaded(tmp_path):
    """glTF 3.7.2.1: without NORMAL, flat normals. Two quads meeting at 20 degrees (smoothed
    across before: the shared vertices had the mean normal, (-0.17, 0.98, 0)); each face's
    vertices now have its own normal, and COLOR_0 stays on its corners."""
    a = math.radians(20)
    v = np.array([[0, 0, 0], [0, 0, 1], [1, 0, 0], [1, 0, 1], [1 + math.cos(a), math.sin(a), 0],
                  [1 + math.cos(a), math.sin(a), 1]], np.float32)
    colours = np.linspace(0.1, 0.9, 18).reshape(6, 3)
    g = Gltf()
    g.node(mesh=g.mesh(v, [[0, 1, 3], [0, 3, 2], [2, 3, 5], [2, 5, 4]], name="bent", COLOR_0=colours))
    (m,) = _quiet_load(g.save(tmp_path / "flat.gltf")).meshes
    p = m.positions[m.indices]
    face = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    face /= np.linalg.norm(face, axis=1, keepdims=True)
    for k in range(3):
        np.testing.assert_allclose(m.normals[m.indices[:, k]], face, atol=1e-6)
    np.testing.assert_allclose(np.unique(m.normals.round(4), axis=0), [[-0.342, 0.9397, 0], [0, 1, 0]], atol=1e-4)
    by_corner = {tuple(q): c for q, c in zip(v.tolist(), colours)}
    np.testing.assert_allclose(m.colors, [by_corner[tuple(q)] for q in m.positions.tolist()], atol=3e-3)


def test_mesh_quantization_is_read(tmp_path):
    """KHR_mesh_quantization (gltfpack, glTF-Transform quantize) required: 16-bit integer
    positions padded to an 8-byte stride, 8-bit normalized normals, 16-bit integer uvs scaled by
    KHR_texture_transform. Was refused ('requires ... which this loader does not read
    (compressed: ...)'), and when only used its integer uvs came out as v = 32768 (trimesh's
    1 - v in uint16)."""
    from PIL import Image

    Image.new("RGB", (2, 2), (255, 255, 255)).save(tmp_path / "white.png")
    g = Gltf()
    pos = np.c_[FLOOR.astype(np.int16), np.zeros(4, np.int16)]
    pv = g.view(pos)
    g.doc["bufferViews"][pv]["byteStride"] = 8
    nv = g.view(np.tile(np.array([0, 127, 0, 0], np.int8), (4, 1)))
    g.doc["bufferViews"][nv]["byteStride"] = 4
    uv = np.array([[0, 0], [0, 2], [2, 2], [2, 1]], np.uint16)
    g.doc["accessors"] += [
        {"bufferView": pv, "componentType": 5122, "count": 4, "type": "VEC3", "min": [-1, 0, -1], "max": [1, 0, 1]},
        {"bufferView": nv, "componentType": 5120, "normalized": True, "count": 4, "type": "VEC3"},
        {"bufferView": g.view(uv), "componentType": 5123, "count": 4, "type": "VEC2"}]
    indices = g.accessor(np.array(FLOOR_TRIS, np.uint32).reshape(-1))
    g.doc["meshes"].append({"name": "q", "primitives": [
        {"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}, "indices": indices, "material": 0}]})
    transform = {"KHR_texture_transform": {"scale": [0.5, 0.5]}}
    g.doc["materials"] = [{"name": "w", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0, "extensions": transform}}}]
    g.doc["textures"], g.doc["images"] = [{"source": 0}], [{"uri": "white.png"}]
    g.node(mesh=0, scale=[2, 2, 2])
    g.doc["extensionsUsed"] = g.doc["extensionsRequired"] = ["KHR_mesh_quantization", "KHR_texture_transform"]
    (m,) = _quiet_load(g.save(tmp_path / "q.gltf")).meshes
    np.testing.assert_allclose(m.positions, FLOOR * 2)
    np.testing.assert_allclose(m.normals, UP, atol=1e-6)
    # glTF uvs (0, 0), (0, 1), (1, 1), (1, 0.5) after the transform; the mesh's v is up
    np.testing.assert_allclose(m.uvs, [[0, 1], [0, 0], [1, 0], [1, 0.5]], atol=1e-6)


@pytest.mark.parametrize("where", ["textureInfo", "KHR_texture_transform"])
def test_a_base_colour_texture_on_the_second_uv_set(tmp_path, where):
    """baseColorTexture.texCoord 1 (Blender writes it for a UV Map node picking the second map;
    KHR_texture_transform's texCoord overrides it): the mesh's uvs are TEXCOORD_1 (were
    TEXCOORD_0, with a warning that the first set is used)."""
    from PIL import Image

    Image.new("RGB", (2, 2), (255, 255, 255)).save(tmp_path / "white.png")
    g = Gltf()
    first, second = np.zeros((4, 2)), [[0, 0], [0, 1], [1, 1], [1, 0.5]]
    g.node(mesh=g.mesh(FLOOR, FLOOR_TRIS, NORMAL=UP, TEXCOORD_0=first, TEXCOORD_1=second, name="floor"))
    g.doc["meshes"][0]["primitives"][0]["material"] = 0
    info = {"index": 0, "texCoord": 1} if where == "textureInfo" else \
        {"index": 0, "extensions": {"KHR_texture_transform": {"texCoord": 1}}}
    g.doc["materials"] = [{"name": "w", "pbrMetallicRoughness": {"baseColorTexture": info}}]
    g.doc["textures"], g.doc["images"] = [{"source": 0}], [{"uri": "white.png"}]
    (m,) = _quiet_load(g.save(tmp_path / "uv1.gltf")).meshes
    np.testing.assert_allclose(m.uvs, [[0, 1], [0, 0], [1, 0], [1, 0.5]], atol=1e-6)  # (the mesh's v is up)


def test_a_base_colour_texture_without_texture_coordinates_is_left_out(tmp_path):
    """A primitive with a baseColorTexture and no TEXCOORD_n (as OBJ faces with a map_Kd and no
    vt): drawn with its baseColorFactor alone and a warning (it was the texel at uv (0, 0) all
    over: here the dark red corner of the texture instead of the factor's grey)."""
    from PIL import Image

    from conftest import load_with_warnings

    img = Image.new("RGB", (2, 2), (255, 255, 255))
    img.putpixel((0, 1), (120, 0, 0))  # (uv (0, 0) is the image's bottom-left texel)
    img.putpixel((0, 0), (120, 0, 0))
    img.save(tmp_path / "tex.png")
    g = Gltf()
    g.node(mesh=g.mesh(FLOOR, FLOOR_TRIS, NORMAL=UP, name="floor"))
    g.doc["meshes"][0]["primitives"][0]["material"] = 0
    g.doc["materials"] = [{"name": "painted", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0},
                                                                       "baseColorFactor": [0.5, 0.5, 0.5, 1]}}]
    g.doc["textures"], g.doc["images"] = [{"source": 0}], [{"uri": "tex.png"}]
    s, msgs = load_with_warnings(g.save(tmp_path / "nouv.gltf"))
    (m,) = s.meshes
    assert m.texture is None
    np.testing.assert_allclose(m.albedo, [0.5, 0.5, 0.5], atol=1e-6)
    assert any("'painted' has a baseColorTexture but the primitive has no texture coordinates" in x for x in msgs), msgs


def test_base_colour_factor_is_read_as_written(tmp_path):
    """baseColorFactor [0.002, 0.5, 0.9, 0.3]: trimesh keeps it as 8 bits (1/255 = 0.0039, twice
    the dark channel; 128/255), read from the JSON instead; its alpha (BLEND: a pane passing
    1 - alpha) and a transmissive material's tint too."""
    g = Gltf()
    g.node(mesh=g.mesh(FLOOR, FLOOR_TRIS, NORMAL=UP, name="floor"))
    g.node(mesh=g.mesh(FLOOR + [0, 1, 0], FLOOR_TRIS, NORMAL=UP, name="pane"))
    g.node(mesh=g.mesh(FLOOR + [0, 2, 0], FLOOR_TRIS, NORMAL=UP, name="tinted"))
    g.doc["meshes"][0]["primitives"][0]["material"] = 0
    g.doc["meshes"][1]["primitives"][0]["material"] = 1
    g.doc["meshes"][2]["primitives"][0]["material"] = 2
    g.doc["materials"] = [{"name": "dark", "pbrMetallicRoughness": {"baseColorFactor": [0.002, 0.5, 0.9, 1]}},
                          {"name": "pane", "alphaMode": "BLEND", "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 0.3]}},
                          {"name": "glass", "pbrMetallicRoughness": {"baseColorFactor": [0.002, 0.5, 0.9, 1]},
                           "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1.0}}}]
    s = _quiet_load(g.save(tmp_path / "dark.gltf"))
    floor, pane, tinted = sorted(s.meshes, key=lambda m: m.name)
    np.testing.assert_allclose(floor.albedo, [0.002, 0.5, 0.9], rtol=1e-6)
    np.testing.assert_allclose(pane.transmittance, [0.7, 0.7, 0.7], rtol=1e-6)
    np.testing.assert_allclose(tinted.transmittance, [0.002, 0.5, 0.9], rtol=1e-6)  # (tinted glass)


def test_base_colour_factors_of_materials_renamed_apart(tmp_path):
    """Two materials named "A" and a third named "A#2", each its own colour: the baseColorFactor
    is read from the JSON by material name, and the second "A" was renamed "A#2" too, so it had
    the third one's colour."""
    colours = [[0.002, 0.5, 0.9], [0.3, 0.01, 0.6], [0.7, 0.7, 0.05]]
    g = Gltf()
    for k in range(3):
        g.node(mesh=g.mesh(FLOOR + [0, k, 0], FLOOR_TRIS, NORMAL=UP, name=f"m{k}"))
        g.doc["meshes"][k]["primitives"][0]["material"] = k
    g.doc["materials"] = [{"name": n, "pbrMetallicRoughness": {"baseColorFactor": c + [1]}}
                          for n, c in zip(["A", "A", "A#2"], colours)]
    meshes = sorted(_quiet_load(g.save(tmp_path / "names.gltf")).meshes, key=lambda m: m.positions[:, 1].min())
    np.testing.assert_allclose([m.albedo for m in meshes], colours, rtol=1e-6)


def test_vertex_colours_without_a_material_are_read_as_written(tmp_path):
    """COLOR_0 (linear) on a primitive without a material: trimesh made 8-bit vertex colours of
    it (0.002 became 1/255, twice it); now read as the file has it, under glTF's default material
    (white), as it was beside a material. A material of the file named like the one added keeps
    its own colour, and an uncoloured primitive without a material the loader's default albedo."""
    from app.scene import DEFAULT_ALBEDO

    g = Gltf()
    col = np.array([[0.002, 0.5, 0.9, 1.0]] * 4, np.float32)
    g.node(mesh=g.mesh(FLOOR, FLOOR_TRIS, NORMAL=UP, COLOR_0=col, name="scan"))
    g.node(mesh=g.mesh(FLOOR + [0, 1, 0], FLOOR_TRIS, NORMAL=UP, name="named"))
    g.node(mesh=g.mesh(FLOOR + [0, 2, 0], FLOOR_TRIS, NORMAL=UP, name="plain"))
    g.doc["meshes"][1]["primitives"][0]["material"] = 0
    g.doc["materials"] = [{"name": "glTF default material", "pbrMetallicRoughness": {"baseColorFactor": [0.3, 0.2, 0.1, 1]}}]
    named, plain, scan = sorted(_quiet_load(g.save(tmp_path / "scan.gltf")).meshes, key=lambda m: m.name)
    np.testing.assert_allclose(scan.albedo, [1, 1, 1])
    np.testing.assert_allclose(scan.colors, col[:, :3], rtol=1e-6)
    np.testing.assert_allclose(named.albedo, [0.3, 0.2, 0.1], rtol=1e-6)
    np.testing.assert_allclose(plain.albedo, DEFAULT_ALBEDO)
    assert plain.colors is None


def test_morph_targets_at_their_default_weights(tmp_path):
    """A mesh's `weights` (Blender writes a shape key's value there) displace its positions and
    normals; a node's `weights` override them for that node (both were drawn as the base shape)."""
    g = Gltf()
    m = g.mesh(FLOOR, FLOOR_TRIS, NORMAL=UP, name="floor")
    lift = g.accessor(np.tile(np.array([0, 1, 0], np.float32), (4, 1)))
    tilt = g.accessor(np.tile(np.array([1, -1, 0], np.float32), (4, 1)))  # (0, 1, 0) -> (1, 0, 0) at weight 1
    g.doc["meshes"][m]["primitives"][0]["targets"] = [{"POSITION": lift}, {"NORMAL": tilt}]
    g.doc["meshes"][m]["weights"] = [0.5, 0.0]
    g.node(mesh=m)
    g.node(mesh=m, translation=[5, 0, 0], weights=[2.0, 1.0])
    a, b = sorted(_quiet_load(g.save(tmp_path / "morph.gltf")).meshes, key=lambda mesh: mesh.positions[0, 0])
    np.testing.assert_allclose(a.positions, FLOOR + [0, 0.5, 0], atol=1e-6)
    np.testing.assert_allclose(a.normals, UP, atol=1e-6)
    np.testing.assert_allclose(b.positions, FLOOR + [5, 2, 0], atol=1e-6)
    np.testing.assert_allclose(b.normals, np.tile([1.0, 0, 0], (4, 1)), atol=1e-6)


def _quaternion(axis, deg):
    a = math.radians(deg) / 2
    return [*(np.asarray(axis, float) * math.sin(a)).tolist(), math.cos(a)]


@pytest.mark.parametrize("scale", [[1, 1, 1], [-1, 1, 1]])
def test_a_skinned_mesh_takes_its_joints_pose_not_its_nodes_transform(tmp_path, scale):
    """glTF: a skinned mesh's vertices are placed by its joints (joint world x inverseBindMatrix,
    blended by WEIGHTS_0); the skinned mesh node's transform MUST be ignored. Joint 0 at its bind
    pose (y = 5, inverse bind y = -5), joint 1 at y = 2 with no inverse bind; the two far corners
    half on each. Was drawn at the node's transform (x + 100, turned 90 degrees), skin ignored."""
    g = Gltf()
    m = g.mesh(FLOOR, FLOOR_TRIS, NORMAL=UP, name="skinned")
    prim = g.doc["meshes"][m]["primitives"][0]
    g.doc["accessors"].append({"bufferView": g.view(np.array([[0, 1, 0, 0]] * 4, np.uint8)), "componentType": 5121,
                               "count": 4, "type": "VEC4"})
    prim["attributes"]["JOINTS_0"] = len(g.doc["accessors"]) - 1
    prim["attributes"]["WEIGHTS_0"] = g.accessor(np.array([[1, 0, 0, 0], [1, 0, 0, 0], [0.5, 0.5, 0, 0],
                                                           [0.5, 0.5, 0, 0]], np.float32))
    bind = np.tile(np.eye(4, dtype=np.float32), (2, 1, 1))
    bind[0, 1, 3] = -5.0
    g.doc["accessors"].append({"bufferView": g.view(bind.transpose(0, 2, 1).reshape(2, 16)), "componentType": 5126,
                               "count": 2, "type": "MAT4"})
    joints = [g.node(translation=[0, 5, 0]), g.node(translation=[0, 2, 0])]
    g.doc["skins"] = [{"joints": joints, "inverseBindMatrices": len(g.doc["accessors"]) - 1}]
    g.node(mesh=m, skin=0, translation=[100, 0, 0], rotation=_quaternion([1, 0, 0], 90), scale=scale)
    (mesh,) = _quiet_load(g.save(tmp_path / "skin.gltf")).meshes
    want = FLOOR + np.array([[0, 0, 0], [0, 0, 0], [0, 1, 0], [0, 1, 0]], np.float32)
    got = {tuple(np.round(p, 4)) for p in mesh.positions.tolist()}
    assert got == {tuple(p) for p in want.tolist()}
    p = mesh.positions[mesh.indices]
    face = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    assert np.all(face[:, 1] > 0) and np.all(mesh.normals[:, 1] > 0.99)  # up, as the file's normals


@pytest.mark.parametrize("base", [{"scale": [2, 2]}, None])
def test_maps_with_different_texture_transforms_warn(tmp_path, base):
    """The mesh has one set of uvs, so one KHR_texture_transform serves all a material's maps: a
    normal map placed otherwise than the base colour (or a base colour without one, which took
    the normal map's transform) is named (both were drawn with one transform in silence)."""
    from PIL import Image

    Image.new("RGB", (2, 2), (255, 255, 255)).save(tmp_path / "white.png")
    Image.new("RGB", (2, 2), (128, 128, 255)).save(tmp_path / "flat.png")
    g = Gltf()
    g.node(mesh=g.mesh(FLOOR, FLOOR_TRIS, NORMAL=UP, TEXCOORD_0=[[0, 0], [0, 1], [1, 1], [1, 0]], name="floor"))
    g.doc["meshes"][0]["primitives"][0]["material"] = 0
    colour = {"index": 0} if base is None else {"index": 0, "extensions": {"KHR_texture_transform": base}}
    g.doc["materials"] = [{"name": "w", "pbrMetallicRoughness": {"baseColorTexture": colour},
                           "normalTexture": {"index": 1, "extensions": {"KHR_texture_transform": {"scale": [5, 5]}}}}]
    g.doc["textures"], g.doc["images"] = [{"source": 0}, {"source": 1}], [{"uri": "white.png"}, {"uri": "flat.png"}]
    which = "normalTexture has another KHR_texture_transform: its baseColorTexture's" if base else \
        "baseColorTexture has another KHR_texture_transform: its normalTexture's"
    with pytest.warns(UserWarning, match=which):
        load_scene(g.save(tmp_path / "xf.gltf"))


def _skinned_floor(weights, joint_nodes, normals=True):
    """FLOOR skinned to two joints (JOINTS_0 = 0, 1 at every corner, no inverse bind matrices:
    identity), `weights` its WEIGHTS_0 as floats."""
    g = Gltf()
    m = g.mesh(FLOOR, FLOOR_TRIS, name="skinned", **({"NORMAL": UP} if normals else {}))
    prim = g.doc["meshes"][m]["primitives"][0]
    g.doc["accessors"].append({"bufferView": g.view(np.array([[0, 1, 0, 0]] * 4, np.uint8)), "componentType": 5121,
                               "count": 4, "type": "VEC4"})
    prim["attributes"]["JOINTS_0"] = len(g.doc["accessors"]) - 1
    prim["attributes"]["WEIGHTS_0"] = g.accessor(np.asarray(weights, np.float32))
    g.doc["skins"] = [{"joints": [g.node(**n) for n in joint_nodes]}]
    g.node(mesh=m, skin=0)
    return g


def test_a_skin_whose_blend_is_singular_is_drawn(tmp_path):
    """A joint scaled to 0 (rigs hide a part so) and a vertex with no weight (three.js binds it
    to its first joint) give blends without an inverse: the file was refused ('a skin cannot be
    read (LinAlgError: Singular matrix)'); the normals are the blend's cofactor matrix's."""
    g = _skinned_floor([[0, 1, 0, 0], [0, 0, 0, 0], [1, 0, 0, 0], [1, 0, 0, 0]],
                       [{"translation": [0, 1, 0]}, {"scale": [0, 0, 0]}])
    (mesh,) = _quiet_load(g.save(tmp_path / "hidden.gltf")).meshes
    got = {tuple(np.round(p, 4) + 0.0) for p in mesh.positions.tolist()}
    assert got == {(0, 0, 0), (-1, 1, 1), (1, 1, 1), (1, 1, -1)}
    np.testing.assert_allclose(mesh.normals, np.tile([0.0, 1, 0], (len(mesh.normals), 1)), atol=1e-6)


def test_skin_weights_that_do_not_sum_to_one_are_rescaled(tmp_path):
    """Float weights summing to 0.5 (the specification: SHOULD be 1): each vertex is where its
    joints put it, not half way to the joint's origin (as three.js's normalizeSkinWeights)."""
    g = _skinned_floor([[0.25, 0.25, 0, 0]] * 4, [{"translation": [0, 1, 0]}, {"translation": [0, 1, 0]}])
    (mesh,) = _quiet_load(g.save(tmp_path / "half.gltf")).meshes
    np.testing.assert_allclose(np.sort(mesh.positions, 0), np.sort(FLOOR + [0, 1, 0], 0), atol=1e-6)


@pytest.mark.parametrize("normals, mode", [(True, None), (False, None), (False, 6), (False, 5)])
def test_a_mirroring_joint_reverses_its_triangles(tmp_path, normals, mode):
    """A joint scaled by -1 in y mirrors the floor (facing -Y then, the inverse transpose of the
    file's normals): its triangles' winding is reversed as glTF reverses a mirroring node's,
    per triangle (each vertex has its own skin transform), so the winding agrees with the
    normals and a primitive without NORMAL gets flat normals facing -Y (they faced +Y); a fan's
    and a strip's too (made triangles)."""
    g = _skinned_floor([[1, 0, 0, 0]] * 4, [{"scale": [1, -1, 1]}, {}], normals=normals)
    if mode is not None:  # the floor as a TRIANGLE_FAN (0 1 2, 0 2 3) or TRIANGLE_STRIP (1 2 0, 0 2 3)
        prim = g.doc["meshes"][0]["primitives"][0]
        prim["mode"], prim["indices"] = mode, g.accessor(np.array([0, 1, 2, 3] if mode == 6 else [1, 2, 0, 3], np.uint32))
    (mesh,) = _quiet_load(g.save(tmp_path / "mirror.gltf")).meshes
    assert len(mesh.indices) == 2
    p = mesh.positions[mesh.indices]
    face = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    assert np.all(face[:, 1] < 0)
    np.testing.assert_allclose(mesh.normals, np.tile([0.0, -1, 0], (len(mesh.normals), 1)), atol=1e-6)


def test_a_zero_normal_is_repaired_not_the_primitive_flat_shaded(tmp_path):
    """Flat normals are for a primitive without NORMAL: one whose NORMAL has a zero vector (as
    exporters write at degenerate corners) keeps the file's normals, the zero one replaced by
    its faces' mean (the whole primitive was flat-shaded, 12 vertices for 6)."""
    a = math.radians(20)
    v = np.array([[0, 0, 0], [0, 0, 1], [1, 0, 0], [1, 0, 1], [1 + math.cos(a), math.sin(a), 0],
                  [1 + math.cos(a), math.sin(a), 1]], np.float32)
    smooth = [-math.sin(a / 2), math.cos(a / 2), 0]
    normals = np.array([[0, 1, 0], [0, 1, 0], smooth, smooth, [-math.sin(a), math.cos(a), 0], [0, 0, 0]], np.float32)
    g = Gltf()
    g.node(mesh=g.mesh(v, [[0, 1, 3], [0, 3, 2], [2, 3, 5], [2, 5, 4]], NORMAL=normals, name="bent"))
    (m,) = _quiet_load(g.save(tmp_path / "zero.gltf")).meshes
    assert len(m.positions) == 6
    want = normals.copy()
    want[5] = want[4]  # (its two faces are the second quad's)
    by_corner = {tuple(np.round(q, 5)): k for k, q in enumerate(v.tolist())}
    order = [by_corner[tuple(np.round(q, 5))] for q in m.positions.tolist()]
    np.testing.assert_allclose(m.normals, want[order], atol=1e-5)


def test_several_cameras_the_first_usable_one_frames_the_image_and_says_so(tmp_path):
    """A file with an orthographic camera first and two perspective ones (exporters write every
    camera of the scene): the orthographic one is passed over (it used to end the search, so the
    bounds were framed though a usable camera was there) and the one used is named."""
    from conftest import load_with_warnings

    g = Gltf()
    g.node(mesh=g.mesh(FLOOR, FLOOR_TRIS, NORMAL=UP, name="floor"))
    g.doc["cameras"] = [{"type": "orthographic", "orthographic": {"xmag": 1, "ymag": 1, "znear": 0.1, "zfar": 9}},
                        {"type": "perspective", "perspective": {"yfov": 0.7, "znear": 0.1}},
                        {"type": "perspective", "perspective": {"yfov": 0.5, "znear": 0.1}}]
    g.node(camera=0, translation=[0, 0, 9])
    g.node(camera=1, translation=[0, 1, 5], name="Main")
    g.node(camera=2, translation=[0, 2, 7])
    s, msgs = load_with_warnings(g.save(tmp_path / "cams.gltf"))
    np.testing.assert_allclose(s.camera.position, [0, 1, 5])
    assert s.camera.fov_y == pytest.approx(math.degrees(0.7))
    assert any("camera 0 is orthographic" in m and "passed over" in m for m in msgs), msgs
    assert any("3 camera nodes" in m and "camera 1 on node 2 ('Main')" in m for m in msgs), msgs

    for inf in (False, True):  # a scale of 0 (no direction to look in); 1e200 x 1e200 (inf)
        bad = Gltf()
        bad.node(mesh=bad.mesh(FLOOR, FLOOR_TRIS, NORMAL=UP, name="floor"))
        bad.doc["cameras"] = g.doc["cameras"][1:]
        if inf:
            bad.node(scale=[1e200] * 3, children=[3])
        else:
            bad.node(camera=0, translation=[0, 0, 9], scale=[0, 0, 0])
        bad.node(camera=1, translation=[0, 2, 7])
        if inf:
            bad.node(root=False, camera=0, scale=[1e200] * 3)
        with warnings.catch_warnings(record=True) as caught:  # (numpy's overflow as well)
            warnings.simplefilter("always")
            s = load_scene(bad.save(tmp_path / "bad.gltf"))
        msgs = [str(w.message) for w in caught]
        np.testing.assert_allclose(s.camera.position, [0, 2, 7])  # (was the bounds framed, or no direction)
        assert any(f"camera 0 on node {3 if inf else 1} has a world transform that is not finite or scales it to "
                   "nothing: passed over" in m for m in msgs), msgs
        assert any("2 camera nodes" in m and "camera 1 on node 2" in m for m in msgs), msgs

    one = Gltf()  # one camera: no warning
    one.node(mesh=one.mesh(FLOOR, FLOOR_TRIS, NORMAL=UP, name="floor"))
    one.doc["cameras"] = [g.doc["cameras"][2]]
    one.node(camera=0, translation=[0, 2, 7])
    s = _quiet_load(one.save(tmp_path / "one.gltf"))
    np.testing.assert_allclose(s.camera.position, [0, 2, 7])
