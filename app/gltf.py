"""glTF files beyond what trimesh reads: the JSON chunk (material extensions, texture
transforms, strengths, KHR_lights_punctual lights), unique material names, required extensions.
trimesh loads the geometry and the images; app/scene.py joins the two by material name."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np

from .images import LUMENS_PER_WATT  # candela, lux -> W/sr, W/m^2

# glTF extensions the loader reads (trimesh, or the file's JSON here); a file that *requires*
# another one is refused with its name, as the glTF specification asks of a loader
GLTF_EXTENSIONS_READ = {"KHR_texture_transform", "KHR_materials_emissive_strength", "KHR_materials_transmission",
                        "KHR_lights_punctual"}


GLTF_COMPRESSION = {"KHR_draco_mesh_compression", "EXT_meshopt_compression", "KHR_mesh_quantization",
                    "KHR_texture_basisu", "EXT_texture_webp", "EXT_texture_avif"}


def read_json(path: Path) -> dict:
    """The JSON of a .glb / .gltf file ({} for other files, or one that cannot be taken apart)."""
    import json
    import struct

    doc = {}
    try:
        if path.suffix.lower() == ".glb":
            with open(path, "rb") as fh:  # the header and the JSON chunk only, not the binary one
                n, kind = struct.unpack("<II", fh.read(20)[12:20])
                if kind != 0x4E4F534A:  # "JSON"
                    return {}
                doc = json.loads(fh.read(n))
        elif path.suffix.lower() == ".gltf":
            doc = json.loads(path.read_text(encoding="utf-8"))
        else:
            return {}
    except (OSError, ValueError, struct.error):
        return {}  # trimesh has read it: a JSON it cannot take apart here just has no extensions
    return doc if isinstance(doc, dict) else {}


def unique_material_names(path: Path, doc: dict) -> bytes | None:
    """The glTF file's bytes with its unnamed and repeated material names made unique ("material
    3", "Wood#2"), and `doc` changed to match; None when they already are (or for other files).

    What trimesh drops from a material (extensions, texture transforms, strengths) is read from
    the JSON by material name, which is the one thing trimesh keeps: an unnamed material (three.js
    and CAD converters write them) or two of the same name would lose it or share it."""
    import json

    mats = doc.get("materials")
    if not isinstance(mats, list) or not mats:
        return None
    names = [m.get("name") if isinstance(m, dict) and isinstance(m.get("name"), str) and m.get("name") else None
             for m in mats]
    if all(names) and len(set(names)) == len(names):
        return None
    seen: dict = {}
    for i, (m, n) in enumerate(zip(mats, names)):
        if not isinstance(m, dict):
            continue
        base = n or f"material {i}"
        seen[base] = seen.get(base, 0) + 1
        m["name"] = base if seen[base] == 1 and base not in names[:i] else f"{base}#{seen[base]}"
    if path.suffix.lower() == ".gltf":
        return json.dumps(doc).encode()
    return glb_with_json(path.read_bytes(), doc)


def glb_with_json(data: bytes, doc: dict) -> bytes:
    """A GLB file's bytes with its JSON chunk replaced by `doc` (the binary chunk kept)."""
    import json
    import struct

    n = struct.unpack("<I", data[12:16])[0]
    js = json.dumps(doc).encode()
    js += b" " * ((4 - len(js) % 4) % 4)  # chunks are 4-byte aligned
    body = struct.pack("<II", len(js), 0x4E4F534A) + js + data[20 + n:]
    return struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body


def material_extensions(doc: dict) -> dict:
    """{material name: {"strength": KHR_materials_emissive_strength, "transmission":
    KHR_materials_transmission's factor, "normal_scale": normalTexture.scale, "uv_transform": its
    textures' KHR_texture_transform as a 3 x 3 matrix, "tex_coord": a texture's uv set other than
    0, "sampler": its texture's wrap and filter when not glTF's default}} of a glTF file's JSON (trimesh drops all of them; Blender writes the first for emission
    stronger than 1, the second for glass, the third for a normal map's strength, the fourth for a
    mapping node); {} for none."""
    out = {}
    materials = doc.get("materials")
    for m in materials if isinstance(materials, list) else []:
        if not isinstance(m, dict) or not m.get("name"):
            continue
        pbr = m.get("pbrMetallicRoughness") if isinstance(m.get("pbrMetallicRoughness"), dict) else {}
        for tex in (pbr.get("baseColorTexture"), m.get("normalTexture"), m.get("emissiveTexture")):
            if not isinstance(tex, dict):
                continue
            sampler = _sampler(doc, tex)
            if sampler is not None and "sampler" not in out.get(m["name"], {}):
                out.setdefault(m["name"], {})["sampler"] = sampler
            xf = (tex.get("extensions") or {}).get("KHR_texture_transform") if isinstance(tex.get("extensions"), dict) else None
            coord = xf.get("texCoord", tex.get("texCoord", 0)) if isinstance(xf, dict) else tex.get("texCoord", 0)
            if isinstance(coord, int) and coord != 0:
                out.setdefault(m["name"], {})["tex_coord"] = coord
            if isinstance(xf, dict) and "uv_transform" not in out.get(m["name"], {}):
                out.setdefault(m["name"], {})["uv_transform"] = _texture_transform(xf)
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


def lights(doc: dict, path: Path):
    """(suns, spots, points) from a glTF's KHR_lights_punctual lights on the default scene's nodes.
    Units: candela (point, spot) and lux (directional) over LUMENS_PER_WATT give W/sr and W/m^2.
    A light shines down its node's -Z; a spot's outerConeAngle is the cutoff, innerConeAngle the
    beam; `range` is not modelled (1/r^2 everywhere)."""
    from .scene import DirectionalLight, PointLight, SpotLight

    defs = light_list(doc)
    nodes = doc.get("nodes") if isinstance(doc.get("nodes"), list) else []
    scenes = doc.get("scenes") if isinstance(doc.get("scenes"), list) else []
    roots = scenes[doc.get("scene", 0)].get("nodes", []) if scenes and isinstance(doc.get("scene", 0), int) \
        and doc.get("scene", 0) < len(scenes) else list(range(len(nodes)))
    suns, spots, points = [], [], []
    stack = [(int(i), np.eye(4)) for i in roots if isinstance(i, int) and 0 <= i < len(nodes)]
    seen = set()
    while stack:
        i, parent = stack.pop()
        if i in seen or not isinstance(nodes[i], dict):
            continue
        seen.add(i)
        node = nodes[i]
        world = parent @ _node_matrix(node)
        stack += [(int(k), world) for k in node.get("children", []) if isinstance(k, int) and 0 <= k < len(nodes)]
        ref = (node.get("extensions") or {}).get("KHR_lights_punctual") if isinstance(node.get("extensions"), dict) else None
        li = ref.get("light") if isinstance(ref, dict) else None
        if not isinstance(li, int) or not 0 <= li < len(defs) or not isinstance(defs[li], dict):
            continue
        d = defs[li]
        colour = np.clip(np.asarray(d.get("color", [1, 1, 1]), np.float64)[:3], 0.0, None)
        power = colour * max(float(d.get("intensity", 1.0)), 0.0) / LUMENS_PER_WATT
        pos = world[:3, 3]
        axis = -world[:3, 2] / max(np.linalg.norm(world[:3, 2]), 1e-12)  # where it shines
        kind = d.get("type")
        if kind == "directional":
            suns.append(DirectionalLight(-axis, power))
        elif kind == "point":
            points.append(PointLight(pos, power))
        elif kind == "spot":
            cone = d.get("spot") if isinstance(d.get("spot"), dict) else {}
            outer = min(math.degrees(float(cone.get("outerConeAngle", math.pi / 4))), 89.9)
            inner = min(math.degrees(float(cone.get("innerConeAngle", 0.0))), outer)
            spots.append(SpotLight(pos, axis, power, max(outer, 0.1), max(inner, 0.0)))
        else:
            warnings.warn(f"{path.name}: glTF light {li} has an unknown type {kind!r}: left out", stacklevel=3)
    return suns, spots, points
