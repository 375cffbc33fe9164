"""glTF files beyond what trimesh reads: the JSON chunk (material extensions, texture
transforms, strengths, KHR_lights_punctual lights), unique material names, required extensions.
trimesh loads the geometry and the images; app/scene.py joins the two by material name."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from .camera import FOV_DEG
from .images import LUMENS_PER_WATT  # candela, lux -> W/sr, W/m^2

# glTF extensions the loader reads (trimesh, or the file's JSON here); a file that *requires*
# another one is refused with its name, as the glTF specification asks of a loader
GLTF_EXTENSIONS_READ = {"KHR_texture_transform", "KHR_materials_emissive_strength", "KHR_materials_transmission",
                        "KHR_lights_punctual", "KHR_mesh_quantization"}


GLTF_COMPRESSION = {"KHR_draco_mesh_compression", "EXT_meshopt_compression",
                    "KHR_texture_basisu", "EXT_texture_webp", "EXT_texture_avif"}


GLB_MAGIC, GLB_JSON, GLB_BIN = 0x46546C67, 0x4E4F534A, 0x004E4942  # "glTF", "JSON", "BIN\0"


def read_json(path: Path) -> dict:
    """The JSON of a .glb / .gltf file ({} for other files). ValueError saying what is wrong with
    one that is not glTF: not a GLB (its header), truncated (shorter than its header or a chunk
    says), JSON that does not parse or is not an object."""
    import json
    import struct

    suffix = path.suffix.lower()
    if suffix not in (".glb", ".gltf"):
        return {}
    if suffix == ".gltf":
        raw = path.read_bytes()
    else:
        size = path.stat().st_size
        with open(path, "rb") as fh:  # the header and the JSON chunk only, not the binary one
            head = fh.read(20)
            if len(head) < 20 or head[:4] != b"glTF":
                raise ValueError("not a GLB file (no glTF header)" if head[:4] != b"glTF" else
                                 f"truncated: {size} bytes, too short for a GLB header")
            version, length, n, kind = struct.unpack("<IIII", head[4:20])
            if version != 2:
                raise ValueError(f"GLB version {version}: only glTF 2 is read")
            if length > size or 20 + n > size:
                raise ValueError(f"truncated: {size} bytes of the {max(length, 20 + n)} its header gives")
            if kind != GLB_JSON:
                raise ValueError("its first chunk is not JSON")
            raw = fh.read(n)
    try:
        doc = json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise ValueError("its JSON is not UTF-8 text") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"its JSON does not parse ({exc})") from None
    if not isinstance(doc, dict):
        raise ValueError(f"its JSON is {'an array' if isinstance(doc, list) else 'a ' + type(doc).__name__}, not a "
                         "glTF object")
    return doc


def for_trimesh(path: Path, doc: dict, buffers: "Buffers | None" = None) -> tuple[bytes | None, list[str]]:
    """(the file's bytes for trimesh, or None when it can read the file as it is; the primitives
    it leaves out that are not triangles, as "'mesh' (MODE)").

    What trimesh 5.2 reads wrongly is put right in a copy of the JSON: unnamed and repeated
    material names made unique (`doc` changed to match, see _name_materials); camera nodes made
    plain nodes (trimesh leaves a camera node out of its scene graph, so a mesh under it has no
    path to the world; the loader reads the camera itself, `camera`); URIs percent-decoded (RFC
    3986: "my%20data.bin" is the file "my data.bin"); TRIANGLE_FAN primitives made TRIANGLES and
    sparse accessors made dense (trimesh drops the first and ignores the second) and normalized
    integer accessors float (trimesh reads their integers as they are: texture coordinates of
    65535), their data in one more buffer; an image in a bufferView that does not exist left without one (trimesh
    fails on it). ValueError (naming the accessor) for data that cannot be read."""
    import copy

    changed = _name_materials(doc)
    out = copy.deepcopy(doc)
    if not _list(out, "scenes") and _list(out, "nodes"):  # no scene: the nodes that are no node's child (as walk)
        out["scenes"], out["scene"] = [{"nodes": root_nodes(out)}], 0
        changed = True
    for node in _list(out, "nodes"):
        if isinstance(node, dict) and "camera" in node:
            del node["camera"]
            changed = True
    for item in _list(out, "buffers") + _list(out, "images"):
        uri = item.get("uri") if isinstance(item, dict) else None
        if isinstance(uri, str) and not uri.startswith("data:") and unquote(uri) != uri:
            item["uri"] = unquote(uri)
            changed = True
    for item in _list(out, "images"):  # one in a bufferView that does not exist (warn_unreadable_images): none
        view = item.get("bufferView") if isinstance(item, dict) else None
        if view is not None and not (isinstance(view, int) and 0 <= view < len(_list(out, "bufferViews"))):
            del item["bufferView"]
            changed = True
    extra, dropped = bytearray(), []
    data = Buffers(path, doc) if buffers is None else buffers
    accessors = _list(out, "accessors")
    integers = _integer_attributes(out)
    for i, a in enumerate(accessors):
        normalized = isinstance(a, dict) and a.get("normalized") is True and a.get("componentType") in INTEGER_RANGE
        if isinstance(a, dict) and ("sparse" in a or normalized or i in integers):
            what = "sparse" if "sparse" in a else "normalized" if normalized else "integer"
            try:
                dense = data.accessor(i)
            except (KeyError, IndexError, TypeError, ValueError) as exc:
                raise ValueError(f"{what} accessor {i} cannot be read ({type(exc).__name__}: {exc})") from None
            accessors[i] = {k: v for k, v in a.items() if k not in ("sparse", "byteOffset")}
            if normalized:  # glTF: c / max, at least -1 (trimesh reads the integers as they are: uvs of 65535)
                dense = _as_floats(a, dense)
                accessors[i].update(componentType=5126, normalized=False)
                for key in ("min", "max"):
                    if key in accessors[i]:  # (bounds are in the accessor's own integers)
                        del accessors[i][key]
            elif i in integers:  # KHR_mesh_quantization: the integers as floats (trimesh's 1 - v wraps round in uint16)
                dense = dense.astype(np.float32)
                accessors[i].update(componentType=5126)
            accessors[i]["bufferView"] = _append_view(out, extra, dense)
    try:
        changed |= _apply_morph_weights(out, data, extra)
    except (KeyError, IndexError, TypeError, ValueError) as exc:
        raise ValueError(f"a morph target cannot be read ({type(exc).__name__}: {exc})") from None
    try:
        changed |= _apply_skins(out, data, extra)
    except (KeyError, IndexError, TypeError, ValueError, np.linalg.LinAlgError) as exc:
        raise ValueError(f"a skin cannot be read ({type(exc).__name__}: {exc})") from None
    materials, default, bare = _list(out, "materials"), None, None
    for k, mesh in enumerate(_list(out, "meshes")):
        name = mesh.get("name") if isinstance(mesh, dict) and isinstance(mesh.get("name"), str) else f"mesh {k}"
        for prim in _list(mesh, "primitives") if isinstance(mesh, dict) else []:
            mi = prim.get("material") if isinstance(prim, dict) else None
            sets = texture_sets(materials[mi]) if isinstance(mi, int) and 0 <= mi < len(materials) else set()
            attrs = prim.get("attributes") if isinstance(prim, dict) else None
            if len(sets) == 1 and 0 not in sets and isinstance(attrs, dict) and f"TEXCOORD_{min(sets)}" in attrs:
                attrs["TEXCOORD_0"] = attrs[f"TEXCOORD_{min(sets)}"]  # (trimesh reads TEXCOORD_0 alone)
                changed = True
            if isinstance(attrs, dict) and "COLOR_0" in attrs and not isinstance(mi, int):
                # glTF's default material (white) for a coloured primitive without one: trimesh keeps
                # COLOR_0 as the file has it beside a material, but makes 8-bit vertex colours of it
                # without one (linear 0.002 became 1/255)
                default = _default_material(out) if default is None else default
                prim["material"] = default
                changed = True
            elif isinstance(attrs, dict) and "TEXCOORD_0" in attrs and not isinstance(mi, int):
                # trimesh reads TEXCOORD_0 only beside a material: a stand-in for none keeps the uvs
                # (for a [[mesh]]'s texture), the loader drawing it as no material (NO_MATERIAL)
                bare = _default_material(out, NO_MATERIAL) if bare is None else bare
                prim["material"] = bare
                changed = True
            mode = prim.get("mode", GL_TRIANGLES) if isinstance(prim, dict) else GL_TRIANGLES
            if mode == GL_TRIANGLE_FAN:
                try:
                    fan = (data.accessor(prim["indices"]) if "indices" in prim else
                           np.arange(data.count(prim["attributes"]["POSITION"]))).reshape(-1).astype(np.uint32)
                except (KeyError, IndexError, TypeError, ValueError) as exc:
                    raise ValueError(f"mesh {name!r}: its TRIANGLE_FAN cannot be read ({type(exc).__name__}: {exc})") from None
                if len(fan) >= 3:
                    tris = _triangles(fan, GL_TRIANGLE_FAN).reshape(-1)
                    accessors.append({"bufferView": _append_view(out, extra, tris), "componentType": 5125,
                                      "count": len(tris), "type": "SCALAR"})
                    prim.update(mode=GL_TRIANGLES, indices=len(accessors) - 1)
                    continue
            if mode not in (GL_POINTS, GL_LINES, GL_TRIANGLES, GL_TRIANGLE_STRIP):  # the ones trimesh reads
                dropped.append(f"{name!r} ({GL_MODES.get(mode, f'mode {mode}')})")
    if extra:
        import base64

        out.setdefault("buffers", []).append({"byteLength": len(extra), "uri": "data:application/octet-stream;base64,"
                                              + base64.b64encode(bytes(extra)).decode()})
        changed = True
    if not changed:
        return None, dropped
    if path.suffix.lower() == ".gltf":
        import json

        return json.dumps(out).encode(), dropped
    return glb_with_json(path.read_bytes(), out), dropped


NO_MATERIAL = "glTF no material"  # the stand-in material of primitives with uvs but no material


def made_material_name(doc: dict, base: str) -> str:
    """`base`, else base#2, #3 ...: the first that no material of doc has."""
    names = {m.get("name") for m in _list(doc, "materials") if isinstance(m, dict)}
    name, k = base, 1
    while name in names:
        k += 1
        name = f"{base}#{k}"
    return name


def _default_material(doc: dict, base: str = "glTF default material") -> int:
    """The index of a material added to doc's materials with no properties (glTF's default
    material: base colour white), under a name no material of the file has (made_material_name)."""
    name = made_material_name(doc, base)
    doc.setdefault("materials", []).append({"name": name})
    return len(doc["materials"]) - 1


MORPHED = ("POSITION", "NORMAL", "TANGENT")  # the attributes glTF morph targets displace


def _apply_morph_weights(out: dict, data: "Buffers", extra: bytearray) -> bool:
    """Morph targets at their default weights (a node's `weights`, else its mesh's) applied to
    the positions, normals and tangents, in new accessors (trimesh draws the base shape alone:
    a Blender shape key left at 0.5 was drawn at 0); a mesh that nodes give other weights is
    copied for them. False when no weight is other than 0."""
    import copy

    meshes, accessors, changed = _list(out, "meshes"), _list(out, "accessors"), False
    originals = len(meshes)
    for node in _list(out, "nodes"):
        k = node.get("mesh") if isinstance(node, dict) else None
        if isinstance(k, int) and 0 <= k < originals and isinstance(node.get("weights"), list) and \
                isinstance(meshes[k], dict) and node["weights"] != meshes[k].get("weights"):
            twin = copy.deepcopy(meshes[k])
            twin["weights"] = node["weights"]
            meshes.append(twin)
            node["mesh"] = len(meshes) - 1
    for mesh in meshes:
        weights = mesh.get("weights") if isinstance(mesh, dict) else None
        if not isinstance(weights, list) or not any(_finite(w, None) and w != 0 for w in weights):
            continue
        for prim in _list(mesh, "primitives"):
            attrs, targets = prim.get("attributes"), _list(prim, "targets")
            if not isinstance(attrs, dict) or not targets:
                continue
            for key in MORPHED:
                if key not in attrs:
                    continue
                values = _floats(data, attrs[key])
                for target, w in zip(targets, weights):
                    if isinstance(target, dict) and key in target and _finite(w, None) and w != 0:
                        values[:, :3] += float(w) * _floats(data, target[key])[:, :3]
                attrs[key] = _append_floats(out, accessors, extra, values, key == "POSITION")
                changed = True
    return changed


def _apply_skins(out: dict, data: "Buffers", extra: bytearray) -> bool:
    """Skinned meshes in the pose their joints' nodes give (glTF: jointMatrix = the joint's world
    transform x its inverseBindMatrix, blended by WEIGHTS_n over JOINTS_n; the skinned mesh
    node's own transform MUST be ignored). trimesh ignores skins and applies the node's
    transform, which is the skin's pose only when the two agree; the skinned positions and
    normals go in new accessors of a copy of the mesh, through the inverse of the node's world
    transform, which trimesh then applies."""
    import copy

    nodes, meshes, skins = _list(out, "nodes"), _list(out, "meshes"), _list(out, "skins")
    accessors, changed = _list(out, "accessors"), False
    parent = {c: i for i, n in enumerate(nodes) for c in _list(n, "children") if isinstance(c, int)}
    worlds: dict = {}

    def world(i: int, seen=()) -> np.ndarray:  # (any node's, in a scene or not: a skin's joints may be in none)
        if i not in worlds:
            p = parent.get(i)
            above = world(p, seen + (i,)) if p is not None and p not in seen else np.eye(4)
            worlds[i] = above @ _node_matrix(nodes[i] if isinstance(nodes[i], dict) else {})
        return worlds[i]

    for k, node in enumerate(nodes):
        if not isinstance(node, dict) or not isinstance(node.get("skin"), int) or not isinstance(node.get("mesh"), int):
            continue
        skin = skins[node["skin"]]
        joints = [world(j) for j in skin["joints"]]
        ibm = _floats(data, skin["inverseBindMatrices"]).reshape(-1, 4, 4).transpose(0, 2, 1) \
            if "inverseBindMatrices" in skin else np.tile(np.eye(4), (len(joints), 1, 1))
        joint_m = np.stack([j @ b for j, b in zip(joints, ibm)])
        to_node = np.linalg.inv(world(k))
        mesh = copy.deepcopy(meshes[node["mesh"]])
        for prim in _list(mesh, "primitives"):
            attrs = prim.get("attributes")
            if not isinstance(attrs, dict) or "POSITION" not in attrs or "JOINTS_0" not in attrs:
                continue
            pos = _out_floats(out, data, extra, attrs["POSITION"])
            blend, total = np.zeros((len(pos), 4, 4)), np.zeros(len(pos))
            first = None  # each vertex's first joint (a vertex without weight is bound to it)
            n_set = 0
            while f"JOINTS_{n_set}" in attrs and f"WEIGHTS_{n_set}" in attrs:
                j = data.accessor(attrs[f"JOINTS_{n_set}"]).astype(np.int64)
                w = _floats(data, attrs[f"WEIGHTS_{n_set}"]).astype(np.float64)
                blend += np.einsum("vk,vkij->vij", w, joint_m[j])
                total += w.sum(1)
                first = j[:, 0] if first is None else first
                n_set += 1
            # weights that do not sum to 1 (the specification: they SHOULD, to 1 / 255 in 8 bits)
            # are rescaled, as three.js does, rather than shrinking the vertex to the joint origin
            weighed = total > 1e-12
            blend[weighed] /= total[weighed, None, None]
            if first is not None:
                blend[~weighed] = joint_m[first[~weighed]]
            m = np.einsum("ij,vjk->vik", to_node, blend)
            pos = np.einsum("vij,vj->vi", m[:, :3, :3], pos[:, :3]) + m[:, :3, 3]
            values = {"POSITION": pos.astype(np.float32)}
            lin = blend[:, :3, :3]
            det = np.linalg.det(lin)
            if "NORMAL" in attrs:
                # the inverse transpose as the cofactor matrix x sign(det), defined where the blend is
                # singular too (a joint scaled to 0 to hide a part, a 180 degree twist half way); in
                # the world, then through the node's world transform's transpose, which trimesh's
                # inverse transpose (scene.py) undoes
                nrm = _out_floats(out, data, extra, attrs["NORMAL"])[:, :3].astype(np.float64)
                rows = [lin[:, 0], lin[:, 1], lin[:, 2]]
                cof = np.stack([np.cross(rows[1], rows[2]), np.cross(rows[2], rows[0]), np.cross(rows[0], rows[1])], 1)
                nw = np.einsum("vij,vj->vi", cof, nrm) * np.where(det < 0, -1.0, 1.0)[:, None]
                flat = np.linalg.norm(nw, axis=1) < 1e-12  # (squashed to a line or a point: the blend itself)
                nw[flat] = np.einsum("vij,vj->vi", lin[flat], nrm[flat])
                flat = np.linalg.norm(nw, axis=1) < 1e-12
                nw[flat] = nrm[flat]
                values["NORMAL"] = np.einsum("ji,vj->vi", np.linalg.inv(to_node[:3, :3]), nw).astype(np.float32)
            for key, v in values.items():
                attrs[key] = _append_floats(out, accessors, extra, v, key == "POSITION")
            attrs.pop("TANGENT", None)  # (the loader makes its tangent frames itself)
            mode = prim.get("mode", GL_TRIANGLES)
            if mode in (GL_TRIANGLES, GL_TRIANGLE_STRIP, GL_TRIANGLE_FAN):
                # glTF: a mirroring transform reverses the winding. A skin's transform is each
                # vertex's own: a triangle is reversed where its corners' blends mirror (the sign of
                # their determinants' sum), and the loader reverses a mirroring node's (scene.py),
                # which the skinned positions do not have; strips and fans made triangles for it
                order = (data.accessor(prim["indices"]).reshape(-1) if "indices" in prim else
                         np.arange(len(pos))).astype(np.int64)
                tris = _triangles(order, mode)
                turned = (det[tris].sum(1) < 0) != (np.linalg.det(to_node[:3, :3]) < 0)
                if turned.any() or mode != GL_TRIANGLES:
                    tris = np.where(turned[:, None], tris[:, ::-1], tris)
                    flipped = np.ascontiguousarray(tris.reshape(-1).astype(np.uint32))
                    accessors.append({"bufferView": _append_view(out, extra, flipped), "componentType": 5125,
                                      "count": len(flipped), "type": "SCALAR"})
                    prim.update(indices=len(accessors) - 1, mode=GL_TRIANGLES)
            changed = True
        meshes.append(mesh)
        node["mesh"] = len(meshes) - 1
        del node["skin"]
    return changed


def _append_floats(out: dict, accessors: list, extra: bytearray, values: np.ndarray, bounds: bool) -> int:
    """A new float32 VECn accessor (its min and max with `bounds`, as POSITION needs) holding
    `values` (n, 2..4) in `extra`: its index."""
    acc = {"bufferView": _append_view(out, extra, values), "componentType": 5126, "count": len(values),
           "type": f"VEC{values.shape[1]}"}
    if bounds:
        acc.update(min=values.min(0).tolist(), max=values.max(0).tolist())
    accessors.append(acc)
    return len(accessors) - 1


def _triangles(order: np.ndarray, mode: int) -> np.ndarray:
    """(n, 3) corners of a TRIANGLES, TRIANGLE_STRIP or TRIANGLE_FAN primitive's vertex order
    (glTF 3.7.2.1: a strip's triangle i is v_i, v_(i + 1 + i % 2), v_(i + 2 - i % 2))."""
    if mode == GL_TRIANGLES:
        return order[:len(order) // 3 * 3].reshape(-1, 3)
    i = np.arange(max(len(order) - 2, 0))
    if mode == GL_TRIANGLE_FAN:
        return np.stack([np.full(len(i), order[0] if len(order) else 0), order[i + 1], order[i + 2]], 1)
    return np.stack([order[i], order[i + 1 + i % 2], order[i + 2 - i % 2]], 1)


def _out_floats(out: dict, data: "Buffers", extra: bytearray, i: int) -> np.ndarray:
    """Accessor i as floats: the file's (_floats), or one for_trimesh made in `extra`."""
    if i < len(_list(data.doc, "accessors")):
        return _floats(data, i)
    a = out["accessors"][i]
    bv = out["bufferViews"][a["bufferView"]]
    width = WIDTHS[a["type"]]
    return np.frombuffer(bytes(extra), np.float32, int(a["count"]) * width, int(bv["byteOffset"])).reshape(-1, width).copy()


def _floats(data: "Buffers", i: int) -> np.ndarray:
    """Accessor i of the file as float32 values (_as_floats)."""
    return _as_floats(data.doc["accessors"][i], data.accessor(i))


def _as_floats(a: dict, values: np.ndarray) -> np.ndarray:
    """Accessor a's values as float32: a normalized one's integers over their range (c / max, at least -1)."""
    values = values.astype(np.float32)
    if a.get("normalized") is True and a.get("componentType") in INTEGER_RANGE:
        values = np.maximum(values / INTEGER_RANGE[a["componentType"]], -1.0)
    return values


def _integer_attributes(doc: dict) -> set[int]:
    """The accessors of vertex attributes in integers that are not normalized
    (KHR_mesh_quantization's positions and texture coordinates), which for_trimesh makes floats
    of the same values; joints aside, and colours (only normalized ones are glTF, and trimesh
    reads an 8-bit one without the flag as the 8-bit colour it means)."""
    accessors, out = _list(doc, "accessors"), set()
    for mesh in _list(doc, "meshes"):
        for prim in _list(mesh, "primitives"):
            attrs = prim.get("attributes") if isinstance(prim, dict) else None
            for key, i in (attrs.items() if isinstance(attrs, dict) else ()):
                if not str(key).startswith(("JOINTS_", "COLOR_")) and isinstance(i, int) and 0 <= i < len(accessors) and \
                        isinstance(accessors[i], dict) and accessors[i].get("componentType") in INTEGER_RANGE and \
                        accessors[i].get("normalized") is not True:
                    out.add(i)
    return out


GL_POINTS, GL_LINES, GL_TRIANGLES, GL_TRIANGLE_STRIP, GL_TRIANGLE_FAN = 0, 1, 4, 5, 6
GL_MODES = {0: "POINTS", 1: "LINES", 2: "LINE_LOOP", 3: "LINE_STRIP", 4: "TRIANGLES", 5: "TRIANGLE_STRIP",
            6: "TRIANGLE_FAN"}


def _list(d: dict, key: str) -> list:
    v = d.get(key) if isinstance(d, dict) else None
    return v if isinstance(v, list) else []


def _append_view(doc: dict, extra: bytearray, a: np.ndarray) -> int:
    """A bufferView on the buffer the loader adds (index len(buffers), `extra`) holding `a`."""
    while len(extra) % 4:
        extra.append(0)
    doc.setdefault("bufferViews", []).append({"buffer": len(_list(doc, "buffers")), "byteOffset": len(extra),
                                              "byteLength": a.nbytes})
    extra += np.ascontiguousarray(a).tobytes()
    return len(doc["bufferViews"]) - 1


def unquote(uri: str) -> str:
    """A relative glTF URI as a file name (percent-decoded, RFC 3986)."""
    from urllib.parse import unquote as decode

    return decode(uri)


# the accessor types the specification gives the vertex attributes (3.7.2.1)
ATTRIBUTE_TYPES = {"POSITION": ("VEC3",), "NORMAL": ("VEC3",), "TANGENT": ("VEC4",), "TEXCOORD": ("VEC2",),
                   "COLOR": ("VEC3", "VEC4")}
COMPONENTS = {5120: "i1", 5121: "u1", 5122: "<i2", 5123: "<u2", 5125: "<u4", 5126: "<f4"}
INTEGER_RANGE = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0}  # a normalized one's largest value
WIDTHS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}


class Buffers:
    """A glTF file's accessors as numpy arrays (sparse ones applied), its buffers read when first
    needed, each once: the GLB's binary chunk, data: URIs, files beside it. One for a file is
    shared by check, for_trimesh and warn_unreadable_images (their `buffers`)."""

    def __init__(self, path: Path, doc: dict):
        self.path, self.doc, self.data = path, doc, {}

    def buffer(self, i: int) -> bytes:
        if i not in self.data:
            uri = self.doc["buffers"][i].get("uri")
            if uri is None:  # the GLB's binary chunk (that chunk read, not the whole file)
                start, n = self._glb_chunk(i)
                with open(self.path, "rb") as fh:
                    fh.seek(start)
                    self.data[i] = fh.read(n)
            elif uri.startswith("data:"):
                self.data[i] = self._decoded(i, uri)
            else:
                self.data[i] = (self.path.parent / unquote(uri)).read_bytes()
        return self.data[i]

    def size(self, i: int) -> int:
        """Buffer i's length in bytes, its file not read; ValueError naming what is not there
        (the GLB's binary chunk, the file, base64 data)."""
        uri = self.doc["buffers"][i].get("uri")
        if uri is None:
            return self._glb_chunk(i)[1]
        if not isinstance(uri, str):
            raise ValueError(f"buffer {i}: its uri {uri!r} is not a string")
        if uri.startswith("data:"):
            return len(self.buffer(i))
        file = self.path.parent / unquote(uri)
        if not file.is_file():
            raise ValueError(f"buffer {i}: file {uri!r} not found")
        return file.stat().st_size

    def _glb_chunk(self, i: int) -> tuple[int, int]:
        """(offset, length) of the GLB's binary chunk, which a buffer without a uri is."""
        import struct

        if self.path.suffix.lower() != ".glb":
            raise ValueError(f"buffer {i} has no uri (only a GLB's buffer 0 may be its binary chunk)")
        with open(self.path, "rb") as fh:
            n = struct.unpack("<I", fh.read(16)[12:16])[0]
            fh.seek(20 + n)
            head = fh.read(8)
        if len(head) < 8 or struct.unpack("<I", head[4:8])[0] != GLB_BIN:
            raise ValueError(f"buffer {i}: the GLB has no binary chunk")
        return 28 + n, struct.unpack("<I", head[:4])[0]

    @staticmethod
    def _decoded(i: int, uri: str) -> bytes:
        import base64
        import binascii

        head, _, data = uri.partition(",")
        if not head.endswith(";base64"):
            raise ValueError(f"buffer {i}: its data: URI is not base64 ({head[:40]!r})")
        try:
            return base64.b64decode("".join(data.split()), validate=True)
        except binascii.Error as exc:
            raise ValueError(f"buffer {i}: its data: URI is not base64 ({exc})") from None

    def count(self, i: int) -> int:
        return int(self.doc["accessors"][i]["count"])

    def view(self, v: int, offset: int, dtype: np.dtype, count: int, width: int) -> np.ndarray:
        bv = self.doc["bufferViews"][v]
        start = int(bv.get("byteOffset", 0)) + int(offset)
        stride = int(bv.get("byteStride") or dtype.itemsize * width)
        if count > 0 and start + (count - 1) * stride + dtype.itemsize * width > \
                int(bv.get("byteOffset", 0)) + int(bv["byteLength"]):
            raise ValueError(f"bufferView {v} is too short")
        data = self.buffer(int(bv["buffer"]))
        return np.ndarray((count, width), dtype, buffer=data, offset=start, strides=(stride, dtype.itemsize)).copy()

    def accessor(self, i: int) -> np.ndarray:
        """(count, width) in the accessor's own component type."""
        a = self.doc["accessors"][i]
        dtype, width, count = np.dtype(COMPONENTS[a["componentType"]]), WIDTHS[a["type"]], int(a["count"])
        out = self.view(a["bufferView"], a.get("byteOffset", 0), dtype, count, width) if "bufferView" in a \
            else np.zeros((count, width), dtype)
        sparse = a.get("sparse")
        if isinstance(sparse, dict):
            n, ind, val = int(sparse["count"]), sparse["indices"], sparse["values"]
            idx = self.view(ind["bufferView"], ind.get("byteOffset", 0), np.dtype(COMPONENTS[ind["componentType"]]),
                            n, 1).reshape(-1)
            if n and idx.max() >= count:
                raise ValueError(f"a sparse index is over the count {count}")
            out[idx] = self.view(val["bufferView"], val.get("byteOffset", 0), dtype, n, width)
        return out


def check(path: Path, doc: dict, buffers: "Buffers | None" = None) -> None:
    """ValueError naming the first reference of a glTF's geometry that points nowhere, or data
    that is not there (trimesh fails on them with a bare IndexError or AssertionError, or reads
    other data in silence): a scene's or a node's nodes, a node's mesh, a primitive's accessors
    and material, an accessor's type, count and bufferView (long enough for it), a bufferView's
    buffer (long enough for it), a buffer's file or data (as long as its byteLength)."""
    def listed(key: str) -> list:
        v = doc.get(key, [])
        if not isinstance(v, list):
            raise ValueError(f"{key} is not a list")
        return v

    def ref(i, key: str, where: str) -> dict:
        items, one = listed(key), "mesh" if key == "meshes" else key[:-1]
        if isinstance(i, bool) or not isinstance(i, int) or not 0 <= i < len(items):
            raise ValueError(f"{where} refers to {one} {i!r}, which does not exist ({len(items)} in the file)")
        if not isinstance(items[i], dict):
            raise ValueError(f"{one} {i} is not a JSON object")
        return items[i]

    def whole(d: dict, key: str, where: str, default=None) -> int:
        v = d.get(key, default)
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise ValueError(f"{where}: {key} {v!r} is not a whole number")
        return v

    def numbers(d: dict, key: str, where: str, n: int) -> None:
        if key in d and not _finite(d[key], n):
            raise ValueError(f"{where}: {key} {json_text(d[key])} is not {n} finite numbers")

    if "scene" in doc:
        ref(doc["scene"], "scenes", "the file's scene")
    for k, scene in enumerate(listed("scenes")):
        for n in _list(scene, "nodes"):
            ref(n, "nodes", f"scene {k}")
    for k in range(len(listed("nodes"))):
        node = ref(k, "nodes", "the file")
        for n in _list(node, "children"):
            ref(n, "nodes", f"node {k}'s children")
        if "mesh" in node:
            ref(node["mesh"], "meshes", f"node {k}")
        for key, n in (("matrix", 16), ("translation", 3), ("rotation", 4), ("scale", 3)):
            numbers(node, key, f"node {k}", n)
    for k in range(len(listed("materials"))):
        m = ref(k, "materials", "the file")
        numbers(m.get("pbrMetallicRoughness") if isinstance(m.get("pbrMetallicRoughness"), dict) else {},
                "baseColorFactor", f"material {k}", 4)
        numbers(m, "emissiveFactor", f"material {k}", 3)
    for k in range(len(listed("meshes"))):
        for j, prim in enumerate(_list(ref(k, "meshes", "the file"), "primitives")):
            where = f"mesh {k} primitive {j}"
            attributes = prim.get("attributes") if isinstance(prim, dict) else None
            if not isinstance(attributes, dict):
                raise ValueError(f"{where} has no attributes")
            if "POSITION" not in attributes:  # (trimesh: KeyError: 'POSITION')
                raise ValueError(f"{where} has no POSITION attribute")
            for name, a in attributes.items():
                acc = ref(a, "accessors", f"{where} {name}")
                want = ATTRIBUTE_TYPES.get(name.split("_")[0] if name.startswith(("TEXCOORD_", "COLOR_")) else name)
                if want is not None and isinstance(acc, dict) and acc.get("type") not in want:
                    # (a VEC2 POSITION: trimesh made 2-D vertices and the loader failed later)
                    raise ValueError(f"{where} {name}: accessor {a} is {json_text(acc.get('type'))}, "
                                     f"glTF's {name} is {' or '.join(want)}")
            for key, target in (("indices", "accessors"), ("material", "materials")):
                if key in prim:
                    ref(prim[key], target, f"{where} {key}")
    buffers, sizes = Buffers(path, doc) if buffers is None else buffers, {}
    for v in range(len(listed("bufferViews"))):
        bv = ref(v, "bufferViews", "the file")
        b = bv.get("buffer")
        declared = whole(ref(b, "buffers", f"bufferView {v}"), "byteLength", f"buffer {b}")
        if b not in sizes:
            sizes[b] = buffers.size(b)
            if sizes[b] < declared:
                raise ValueError(f"buffer {b} holds {sizes[b]} bytes, its byteLength says {declared}")
        start, n = whole(bv, "byteOffset", f"bufferView {v}", 0), whole(bv, "byteLength", f"bufferView {v}")
        if start + n > sizes[b]:
            raise ValueError(f"bufferView {v} spans bytes {start}..{start + n} of buffer {b}, which has {sizes[b]}")
    for a in range(len(listed("accessors"))):
        acc, where = ref(a, "accessors", "the file"), f"accessor {a}"
        if acc.get("componentType") not in COMPONENTS:
            raise ValueError(f"{where}: componentType {acc.get('componentType')!r} is not one of glTF's "
                             f"({', '.join(map(str, COMPONENTS))})")
        if acc.get("type") not in WIDTHS:
            raise ValueError(f"{where}: type {acc.get('type')!r} is not one of {', '.join(WIDTHS)}")
        count = whole(acc, "count", where)
        if "bufferView" in acc and count:
            bv = ref(acc["bufferView"], "bufferViews", where)
            item = np.dtype(COMPONENTS[acc["componentType"]]).itemsize * WIDTHS[acc["type"]]
            need = whole(acc, "byteOffset", where, 0) + (count - 1) * (whole(bv, "byteStride", where, 0) or item) + item
            if need > bv["byteLength"]:
                raise ValueError(f"{where} ({count} x {acc['type']}) needs {need} bytes of bufferView "
                                 f"{acc['bufferView']}, which has {bv['byteLength']}")


def json_text(v) -> str:
    """A JSON value as the file has it, cut to a line's worth."""
    import json

    text = json.dumps(v)
    return text if len(text) <= 40 else text[:37] + "..."


def warn_unreadable_images(path: Path, doc: dict, buffers: "Buffers | None" = None) -> set:
    """One warning per image a material uses that cannot be read (a missing file, a data: URI or
    a bufferView that holds no image), and per texture reference that points nowhere: trimesh
    leaves such a texture out in silence. The names of the materials warned of."""
    import io

    from PIL import Image

    textures, images = _list(doc, "textures"), _list(doc, "images")
    users: dict = {}
    warned = set()
    for k, m in enumerate(_list(doc, "materials")):
        if not isinstance(m, dict):
            continue
        name = str(m.get("name") or f"material {k}")
        pbr = m.get("pbrMetallicRoughness") if isinstance(m.get("pbrMetallicRoughness"), dict) else {}
        for slot, ref in (("baseColorTexture", pbr.get("baseColorTexture")), ("normalTexture", m.get("normalTexture")),
                          ("emissiveTexture", m.get("emissiveTexture")), ("occlusionTexture", m.get("occlusionTexture"))):
            if not isinstance(ref, dict):
                continue
            t = ref.get("index")
            ok = isinstance(t, int) and 0 <= t < len(textures) and isinstance(textures[t], dict)
            src = textures[t].get("source") if ok else None
            missing = None if ok else f"texture {t!r} ({len(textures)} in the file)"
            if ok and src is not None and not (isinstance(src, int) and 0 <= src < len(images)
                                               and isinstance(images[src], dict)):
                missing = f"texture {t}, whose image {src!r} ({len(images)} in the file)"
            if missing:
                warned.add(name)
                warnings.warn(f"{path.name}: material {name!r}: its {slot} refers to {missing}, which does not exist: "
                              "drawn without it", stacklevel=3)
            elif src is not None:
                users.setdefault(src, []).append(name)
    buffers = Buffers(path, doc) if buffers is None else buffers
    for i, names in sorted(users.items()):
        uri = images[i].get("uri")
        view = images[i].get("bufferView")
        if not isinstance(uri, str) and not isinstance(view, int):
            continue
        label = uri if isinstance(uri, str) else f"bufferView {view}"
        try:
            if not isinstance(uri, str):  # in a bufferView (a GLB's binary chunk, mostly)
                if not 0 <= view < len(_list(doc, "bufferViews")):
                    raise IndexError(f"no bufferView {view}")
                bv = doc["bufferViews"][view]
                start = int(bv.get("byteOffset", 0))
                data = buffers.buffer(int(bv["buffer"]))[start:start + int(bv["byteLength"])]
            elif uri.startswith("data:"):
                import base64

                data = base64.b64decode(uri.split(",", 1)[1], validate=True)
            else:
                data = (path.parent / unquote(uri)).read_bytes()
            with Image.open(io.BytesIO(data)) as img:
                img.verify()
        except Exception as exc:  # missing, unreadable or not an image
            shown = ", ".join(repr(n) for n in dict.fromkeys(names))
            warned.update(names)
            warnings.warn(f"{path.name}: image {i} ({label[:60]!r}) cannot be read ({type(exc).__name__}): {shown} "
                          "drawn without it", stacklevel=3)
    return warned


def _name_materials(doc: dict) -> bool:
    """Unnamed and repeated material names in `doc` made unique ("material 3", "Wood#2"); False
    when they already are.

    What trimesh drops from a material (extensions, texture transforms, strengths) is read from
    the JSON by material name, which is the one thing trimesh keeps: an unnamed material (three.js
    and CAD converters write them) or two of the same name would lose it or share it."""
    mats = doc.get("materials")
    if not isinstance(mats, list) or not mats:
        return False
    names = [m.get("name") if isinstance(m, dict) and isinstance(m.get("name"), str) and m.get("name") else None
             for m in mats]
    if all(names) and len(set(names)) == len(names):
        return False
    taken, given = {n for n in names if n}, set()  # (a made name is none of the file's: "A", "A", "A#2")
    for i, (m, n) in enumerate(zip(mats, names)):
        if not isinstance(m, dict):
            continue
        if n and names.index(n) == i:  # the first material of a name keeps it
            name = n
        else:
            base, k = n or f"material {i}", 2
            name = base if n is None else f"{base}#2"
            while name in taken or name in given:
                name, k = f"{base}#{k}", k + 1
        m["name"] = name
        given.add(name)
    return True


def glb_with_json(data: bytes, doc: dict) -> bytes:
    """A GLB file's bytes with its JSON chunk replaced by `doc` (the binary chunk kept)."""
    import json
    import struct

    n = struct.unpack("<I", data[12:16])[0]
    js = json.dumps(doc).encode()
    js += b" " * ((4 - len(js) % 4) % 4)  # chunks are 4-byte aligned
    body = struct.pack("<II", len(js), GLB_JSON) + js + data[20 + n:]
    return struct.pack("<III", GLB_MAGIC, 2, 12 + len(body)) + body


def material_extensions(doc: dict) -> dict:
    """{material name: {"base_color": baseColorFactor as floats, "strength": KHR_materials_emissive_strength, "transmission":
    KHR_materials_transmission's factor, "normal_scale": normalTexture.scale, "uv_transform": its
    textures' KHR_texture_transform as a 3 x 3 matrix, "tex_coord": the uv set other than 0 of
    a material whose maps use more than one (texture_sets; one alone is read, for_trimesh), "sampler": its texture's wrap and filter when not glTF's default}} of a glTF file's JSON (trimesh drops all of them; Blender writes the first for emission
    stronger than 1, the second for glass, the third for a normal map's strength, the fourth for a
    mapping node); {} for none."""
    out = {}
    materials = doc.get("materials")
    lacking = set()  # materials with a primitive that lacks the one uv set other than 0 their maps use
    for mesh in _list(doc, "meshes"):
        for prim in _list(mesh, "primitives"):
            mi = prim.get("material") if isinstance(prim, dict) else None
            attrs = prim.get("attributes") if isinstance(prim.get("attributes"), dict) else {}
            if isinstance(mi, int) and 0 <= mi < len(_list(doc, "materials")):
                sets = texture_sets(doc["materials"][mi])
                if len(sets) == 1 and f"TEXCOORD_{min(sets)}" not in attrs:
                    lacking.add(mi)
    for k, m in enumerate(materials if isinstance(materials, list) else []):
        if not isinstance(m, dict) or not m.get("name"):
            continue
        pbr = m.get("pbrMetallicRoughness") if isinstance(m.get("pbrMetallicRoughness"), dict) else {}
        if _finite(pbr.get("baseColorFactor"), 4):  # (trimesh keeps it as 8 bits: 0.002 became 1/255)
            out.setdefault(m["name"], {})["base_color"] = [float(x) for x in pbr["baseColorFactor"]]
        placed = {}  # each map's texture transform (identity without one)
        for slot, tex in (("baseColorTexture", pbr.get("baseColorTexture")), ("normalTexture", m.get("normalTexture")),
                          ("emissiveTexture", m.get("emissiveTexture")), ("occlusionTexture", m.get("occlusionTexture"))):
            if not isinstance(tex, dict):
                continue
            ext = tex.get("extensions")
            xf = ext.get("KHR_texture_transform") if isinstance(ext, dict) else None
            placed[slot] = _texture_transform(xf) if isinstance(xf, dict) else np.eye(3)
            if slot == "occlusionTexture":  # (its sampler and transform are not the ones drawn: listed only)
                continue
            sampler = _sampler(doc, tex)
            if sampler is not None and "sampler" not in out.get(m["name"], {}):
                out.setdefault(m["name"], {})["sampler"] = sampler
            if isinstance(xf, dict) and "uv_transform" not in out.get(m["name"], {}):
                out.setdefault(m["name"], {})["uv_transform"] = placed[slot]
                out[m["name"]]["uv_transform_of"] = slot
        used = out.get(m["name"], {}).get("uv_transform", np.eye(3))
        differ = [slot for slot, xf in placed.items() if not np.allclose(xf, used)]
        if differ:  # (the mesh has one set of uvs: one transform for all its maps)
            out.setdefault(m["name"], {})["uv_transform_differs"] = differ
        sets = texture_sets(m)
        if len(sets) > 1 or (sets and 0 not in sets and k in lacking):  # (one set other than 0, which its
            out.setdefault(m["name"], {})["tex_coord"] = max(sets)  # primitives have: for_trimesh reads it)
        nt = m.get("normalTexture")
        if isinstance(nt, dict) and isinstance(nt.get("scale"), (int, float)) and math.isfinite(nt["scale"]):
            out.setdefault(m["name"], {})["normal_scale"] = float(nt["scale"])
        ot = m.get("occlusionTexture")
        if isinstance(ot, dict) and isinstance(ot.get("strength"), (int, float)) and math.isfinite(ot["strength"]):
            out.setdefault(m["name"], {})["occlusion_strength"] = min(max(float(ot["strength"]), 0.0), 1.0)
        mext = m.get("extensions")
        if not isinstance(mext, dict):
            continue
        for key, field_, out_key in (("KHR_materials_emissive_strength", "emissiveStrength", "strength"),
                                     ("KHR_materials_transmission", "transmissionFactor", "transmission")):
            ext = mext.get(key)
            if isinstance(ext, dict):
                v = ext.get(field_, 0.0 if out_key == "transmission" else 1.0)
                if isinstance(v, (int, float)) and math.isfinite(v):
                    out.setdefault(m["name"], {})[out_key] = float(v)
    return out


TEXTURE_SLOTS = (("pbrMetallicRoughness", "baseColorTexture"), ("pbrMetallicRoughness", "metallicRoughnessTexture"),
                 (None, "normalTexture"), (None, "occlusionTexture"), (None, "emissiveTexture"))


def texture_sets(material) -> set[int]:
    """The uv sets (TEXCOORD_n) a glTF material's maps use: textureInfo.texCoord, or the one
    its KHR_texture_transform gives instead."""
    out = set()
    if not isinstance(material, dict):
        return out
    for outer, key in TEXTURE_SLOTS:
        holder = material.get(outer) if outer else material
        tex = holder.get(key) if isinstance(holder, dict) else None
        if not isinstance(tex, dict):
            continue
        ext = tex.get("extensions")
        xf = ext.get("KHR_texture_transform") if isinstance(ext, dict) else None
        coord = xf.get("texCoord", tex.get("texCoord", 0)) if isinstance(xf, dict) else tex.get("texCoord", 0)
        if isinstance(coord, int) and not isinstance(coord, bool) and coord >= 0:
            out.add(coord)
    return out


GL_NEAREST, GL_CLAMP_TO_EDGE, GL_MIRRORED_REPEAT = 9728, 33071, 33648


def _sampler(doc: dict, tex: dict) -> dict | None:
    """A textureInfo's sampler as {"repeat": (s, t), "mirrored": (s, t), "nearest": magnification
    without filtering}, or None for glTF's default (repeat, linear)."""
    textures, samplers = doc.get("textures"), doc.get("samplers")
    i = tex.get("index")
    if not (isinstance(textures, list) and isinstance(samplers, list) and isinstance(i, int) and 0 <= i < len(textures)):
        return None
    j = textures[i].get("sampler") if isinstance(textures[i], dict) else None
    if not isinstance(j, int) or not 0 <= j < len(samplers) or not isinstance(samplers[j], dict):
        return None
    s = samplers[j]
    wrap = (s.get("wrapS", 10497), s.get("wrapT", 10497))
    out = {"repeat": tuple(w != GL_CLAMP_TO_EDGE for w in wrap), "mirrored": tuple(w == GL_MIRRORED_REPEAT for w in wrap),
           "nearest": s.get("magFilter") == GL_NEAREST}
    return None if out == {"repeat": (True, True), "mirrored": (False, False), "nearest": False} else out


def _texture_transform(xf: dict) -> np.ndarray:
    """KHR_texture_transform as the 3 x 3 matrix T R S of the extension's specification (on glTF
    uvs, v down): offset, rotation (radians), scale."""
    def num(v, n, default):
        try:
            a = [float(x) for x in (v if isinstance(v, (list, tuple)) else [v])][:n]
        except (TypeError, ValueError):
            return default
        return a if len(a) == n and all(math.isfinite(x) for x in a) else default

    ox, oy = num(xf.get("offset"), 2, [0.0, 0.0])
    (r,) = num(xf.get("rotation"), 1, [0.0])
    sx, sy = num(xf.get("scale"), 2, [1.0, 1.0])
    t = np.array([[1, 0, ox], [0, 1, oy], [0, 0, 1]], np.float64)
    rot = np.array([[math.cos(r), math.sin(r), 0], [-math.sin(r), math.cos(r), 0], [0, 0, 1]], np.float64)
    return t @ rot @ np.diag([sx, sy, 1.0])


def light_list(doc: dict) -> list:
    ext = doc.get("extensions")
    punctual = ext.get("KHR_lights_punctual") if isinstance(ext, dict) else None
    lights = punctual.get("lights") if isinstance(punctual, dict) else None
    return lights if isinstance(lights, list) else []


def _node_matrix(node: dict) -> np.ndarray:
    """A glTF node's local transform: `matrix` (column-major) or translation x rotation (xyzw) x scale."""
    if isinstance(node.get("matrix"), list) and len(node["matrix"]) == 16:
        return np.asarray(node["matrix"], np.float64).reshape(4, 4).T
    t = np.asarray(node.get("translation", [0, 0, 0]), np.float64)
    x, y, z, w = np.asarray(node.get("rotation", [0, 0, 0, 1]), np.float64)
    s = np.asarray(node.get("scale", [1, 1, 1]), np.float64)
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    m = np.eye(4)
    m[:3, :3] = r * s
    m[:3, 3] = t
    return m


def root_nodes(doc: dict) -> list[int]:
    """The nodes that are no node's child: what a file without scenes draws (glTF leaves that
    to the loader; three.js and Blender export a scene, some converters none)."""
    nodes = _list(doc, "nodes")
    children = {c for n in nodes for c in _list(n, "children")}
    return [i for i in range(len(nodes)) if i not in children]


def unplaced_meshes(doc: dict) -> bool:
    """Whether a glTF has meshes but no node of its scene (walk) refers to one."""
    return bool(_list(doc, "meshes")) and not any("mesh" in node for _, node, _ in walk(doc))


def walk(doc: dict):
    """(index, node, world matrix) of the default scene's nodes, each after its parent, in the
    file's order."""
    nodes = _list(doc, "nodes")
    scenes = _list(doc, "scenes")
    k = doc.get("scene", 0)
    if isinstance(k, int) and 0 <= k < len(scenes) and isinstance(scenes[k], dict):
        roots = _list(scenes[k], "nodes")
    else:  # no scene: the nodes that are no node's child
        roots = root_nodes(doc)
    stack = [(i, np.eye(4)) for i in reversed(roots) if isinstance(i, int) and 0 <= i < len(nodes)]
    seen = set()
    while stack:
        i, parent = stack.pop()
        if i in seen or not isinstance(nodes[i], dict):
            continue
        seen.add(i)
        world = parent @ _node_matrix(nodes[i])
        yield i, nodes[i], world
        stack += [(c, world) for c in reversed(_list(nodes[i], "children")) if isinstance(c, int) and 0 <= c < len(nodes)]


def camera(doc: dict, path: Path) -> tuple[np.ndarray, float] | None:
    """(world matrix, vertical field of view in degrees) of the default scene's first usable
    camera node (depth first, the scene's node order): its parents' transforms included, `yfov`
    alone enough (aspectRatio is optional in glTF; the image's aspect is the renderer's). None
    without one. An orthographic camera, a perspective one without a usable yfov, or one whose
    world transform is not finite or scales it to nothing, is passed over with a warning; when
    the file has more camera nodes than the one used, a warning names the one that frames the
    image."""
    cams = _list(doc, "cameras")
    found, seen = None, 0
    for n, node, world in walk(doc):
        i = node.get("camera")
        if not isinstance(i, int) or not 0 <= i < len(cams) or not isinstance(cams[i], dict):
            continue
        seen += 1
        if found is not None:
            continue
        if cams[i].get("type") == "orthographic" or "orthographic" in cams[i]:
            warnings.warn(f"{path.name}: camera {i} is orthographic, which is not supported: passed over",
                          stacklevel=3)
            continue
        persp = cams[i].get("perspective") if isinstance(cams[i].get("perspective"), dict) else {}
        yfov = persp.get("yfov")
        if isinstance(yfov, bool) or not isinstance(yfov, (int, float)) or not FOV_DEG[0] <= math.degrees(yfov) <= FOV_DEG[1]:
            warnings.warn(f"{path.name}: camera {i} has no usable perspective yfov ({yfov!r}): passed over",
                          stacklevel=3)
            continue
        if not np.all(np.isfinite(world)) or min(np.linalg.norm(world[:3, 1]), np.linalg.norm(world[:3, 2])) < 1e-12:
            # (a scale of 0 on its path: no direction to look in; one that overflows: inf)
            warnings.warn(f"{path.name}: camera {i} on node {n} has a world transform that is not finite or scales "
                          "it to nothing: passed over", stacklevel=3)
            continue
        found = (world, math.degrees(yfov), i, n)
    if found is None:
        if seen:
            warnings.warn(f"{path.name}: no usable camera: the camera frames the bounds instead", stacklevel=3)
        return None
    world, fov, i, n = found
    if seen > 1:
        name = doc["nodes"][n].get("name")
        label = f"node {n}" + (f" ({name!r})" if isinstance(name, str) and name else "")
        warnings.warn(f"{path.name}: {seen} camera nodes: the first usable one, camera {i} on {label}, frames "
                      "the image (the others are not used)", stacklevel=3)
    return world, fov


def lights(doc: dict, path: Path):
    """(suns, spots, points) from a glTF's KHR_lights_punctual lights on the default scene's nodes.
    Units: candela (point, spot) and lux (directional) over LUMENS_PER_WATT give W/sr and W/m^2.
    A light shines down its node's -Z; a spot's outerConeAngle is the cutoff, innerConeAngle the
    beam; `range` is not modelled (1/r^2 everywhere)."""
    from .scene import DirectionalLight, PointLight, SpotLight

    defs = light_list(doc)
    suns, spots, points = [], [], []
    for _, node, world in walk(doc):
        ref = (node.get("extensions") or {}).get("KHR_lights_punctual") if isinstance(node.get("extensions"), dict) else None
        li = ref.get("light") if isinstance(ref, dict) else None
        if not isinstance(li, int) or not 0 <= li < len(defs) or not isinstance(defs[li], dict):
            continue
        d = defs[li]
        kind = d.get("type")
        cone = d.get("spot") if isinstance(d.get("spot"), dict) else {}
        values = {"color": d.get("color", [1.0, 1.0, 1.0]), "intensity": d.get("intensity", 1.0),
                  "outerConeAngle": cone.get("outerConeAngle", math.pi / 4), "innerConeAngle": cone.get("innerConeAngle", 0.0)}
        bad = next((k for k, v in values.items() if not _finite(v, 3 if k == "color" else None)), None)
        if kind not in ("directional", "point", "spot") or bad is not None:
            why = f" has an unknown type {kind!r}" if bad is None else f": its {bad} {json_text(values[bad])} is not " + \
                ("3 finite numbers" if bad == "color" else "a finite number")
            warnings.warn(f"{path.name}: glTF light {li}{why}: left out", stacklevel=3)
            continue
        colour = np.clip(np.asarray(values["color"], np.float64), 0.0, None)
        power = colour * max(float(values["intensity"]), 0.0) / LUMENS_PER_WATT
        pos = world[:3, 3]
        axis = -world[:3, 2] / max(np.linalg.norm(world[:3, 2]), 1e-12)  # where it shines
        if kind == "directional":
            suns.append(DirectionalLight(-axis, power))
        elif kind == "point":
            points.append(PointLight(pos, power))
        else:
            outer = min(math.degrees(float(values["outerConeAngle"])), 89.9)
            inner = min(math.degrees(float(values["innerConeAngle"])), outer)
            spots.append(SpotLight(pos, axis, power, max(outer, 0.1), max(inner, 0.0)))
    return suns, spots, points


def _finite(v, n: int | None) -> bool:
    """Whether a JSON value is a finite number (n None) or a list of n of them."""
    items = v if n is not None and isinstance(v, list) and len(v) == n else [v] if n is None else None
    return items is not None and all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
                                     for x in items)
