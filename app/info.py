"""`radiance info`: what the loader read from a scene: bounds, camera, each mesh's material
(albedo, textures, normal map, glass, cut-outs, emission) and the lights, without rendering.

    radiance info SCENE [--json F]
"""

from __future__ import annotations

import json
import math

import numpy as np

from .images import LUMA_709 as LUMINANCE
from .images import LUMENS_PER_WATT, to_photometric
from .lights import emitter_triangles
from .scene import area_vectors, printable


def counted(n: int, one: str, many: str | None = None) -> str:
    """"1 mesh", "4 meshes": n and the noun in its number (many: one + "s" unless given)."""
    return f"{n} {one if n == 1 else (many or one + 's')}"


def _photometric(rgb) -> float:
    return float(to_photometric(rgb))


def _vec(v, digits: int = 3) -> str:
    return "[" + ", ".join(f"{float(x):.{digits}g}" for x in np.asarray(v).reshape(-1)) + "]"


def _place_digits(lo, hi) -> int:
    """Significant digits that tell places apart within the scene: 3, and one more for each
    power of ten its farthest coordinate is beyond its size (a 10 m room 2e5 m out printed all
    its corners and its camera as 2e+05 with 3)."""
    lo, hi = np.asarray(lo, np.float64), np.asarray(hi, np.float64)
    size, far = float(np.max(hi - lo)), float(np.max(np.abs(np.r_[lo, hi])))
    if not size > 0 or far <= size:
        return 3
    return min(3 + math.ceil(math.log10(far / size)), 9)


def mesh_row(m) -> dict:
    """One mesh as plain data: what the renderer will do with it."""
    area = float(np.linalg.norm(area_vectors(m), axis=1).sum() / 2)
    row = {"name": m.name, "triangles": int(len(m.indices)), "area_m2": area,
           "albedo": [float(x) for x in m.albedo],
           "texture": None if m.texture is None else list(m.texture.shape[1::-1]),
           "vertex_colours": m.colors is not None,
           "normal_map": None if m.normal_map is None else list(m.normal_map.shape[1::-1]),
           "height_map_unused": m.height_map is not None,
           "glass_transmittance": None if m.transmittance is None else [float(x) for x in m.transmittance],
           "cutout_alpha": m.alpha_cutoff, "emission": None if m.emission is None else [float(x) for x in m.emission],
           "emission_texture": None if m.emission_texture is None else list(m.emission_texture.shape[1::-1]),
           "occlusion": None if m.occlusion is None else list(m.occlusion.shape[1::-1]),
           "occlusion_strength": float(m.occlusion_strength)}
    emitter = emitter_triangles([m])
    if emitter is not None:
        # power of a Lambertian emitter: pi L A, a textured one's over the surface its uvs map (the
        # triangles' radiance as the area-light samples carry it; the whole image's mean was not it)
        _, n, rad, _ = emitter
        row["emitted_power_w"] = float(math.pi * np.sum((rad @ LUMINANCE) * np.linalg.norm(n, axis=1) / 2))
    return row


def describe(scene) -> dict:
    lo, hi = scene.bounds
    cam = scene.camera
    out = {"name": scene.name, "source": str(scene.source) if scene.source else None,
           "bounds_m": [lo.tolist(), hi.tolist()], "size_m": (hi - lo).tolist(),
           "camera": {"position": np.asarray(cam.position).tolist(), "target": np.asarray(cam.target).tolist(),
                      "up": np.asarray(cam.up).tolist(), "fov_y_deg": float(cam.fov_y)},
           "triangles": scene.triangle_count, "meshes": [mesh_row(m) for m in scene.meshes],
           "sun": None, "sky": None,
           "spots": [{"position": np.asarray(s.position).tolist(), "direction": np.asarray(s.direction).tolist(),
                      "intensity_w_sr": np.asarray(s.intensity).tolist(), "cutoff_deg": s.cutoff_deg,
                      "beam_deg": s.beam_deg, "spin_deg_per_s": s.spin_deg_per_s, "shadows": s.shadows}
                     for s in scene.spots],
           "points": [{"position": np.asarray(p.position).tolist(), "intensity_w_sr": np.asarray(p.intensity).tolist(),
                       "shadows": p.shadows} for p in scene.points],
           "ao_radius_m": scene.ao_radius,
           "bench": {"seconds": float(scene.bench_seconds),
                     "keyframes": [{"position": np.asarray(k.position).tolist(), "target": np.asarray(k.target).tolist()}
                                   for k in scene.bench_keyframes]},
           "ignored_gltf_extensions": list(scene.ignored_gltf_extensions)}
    if scene.sun is not None:
        out["sun"] = {"direction": np.asarray(scene.sun.direction).tolist(),
                      "irradiance_w_m2": np.asarray(scene.sun.irradiance).tolist(),
                      "angular_diameter_deg": float(scene.sun.angular_diameter_deg)}
    sky = scene.sky
    if sky is not None:
        out["sky"] = {"radiance_w_sr_m2": None if sky.radiance is None else np.asarray(sky.radiance).tolist(),
                      "envmap": None if sky.envmap is None else list(sky.envmap.shape[1::-1]),
                      "sun_from_envmap": sky.source_envmap is not None, "model": sky.model,
                      "projection": None if sky.envmap is None or sky.model else sky.projection,
                      "turbidity": float(sky.turbidity) if sky.model else None,
                      "intensity": float(sky.intensity), "dome_lights": int(sky.dome_lights),
                      "hemisphere": bool(sky.hemisphere)}
    return out


def text(d: dict) -> str:
    lo, hi = d["bounds_m"]
    k = _place_digits(lo, hi)
    lines = [f"scene {d['name']}" + (f" ({printable(d['source'])})" if d["source"] else ""),  # (the JSON: as it is)
             f"bounds {_vec(lo, k)} .. {_vec(hi, k)} m, {' x '.join(f'{s:.3g}' for s in d['size_m'])} m",
             f"camera at {_vec(d['camera']['position'], k)} looking at {_vec(d['camera']['target'], k)}, "
             f"fov {d['camera']['fov_y_deg']:.3g} deg",
             f"{counted(len(d['meshes']), 'mesh', 'meshes')}, {counted(d['triangles'], 'triangle')}"]
    rows = [("mesh", "triangles", "albedo", "texture", "normal map", "glass", "cut-out", "emission")]
    for m in d["meshes"]:
        emission = "-" if m["emission"] is None else _vec(m["emission"]) + (" x texture" if m["emission_texture"] else "") \
            + f" (~{_photometric(m['emission']):.4g} cd/m^2)" \
            + (f", {m['emitted_power_w']:.3g} W" if "emitted_power_w" in m else "")
        rows.append((m["name"], str(m["triangles"]), _vec(m["albedo"], 2) + (" x colours" if m["vertex_colours"] else ""),
                     ("x".join(map(str, m["texture"])) if m["texture"] else "-")
                     + (f", occlusion {'x'.join(map(str, m['occlusion']))}" if m["occlusion"] else ""),
                     "x".join(map(str, m["normal_map"])) if m["normal_map"] else
                     ("height map, unused" if m["height_map_unused"] else "-"),
                     _vec(m["glass_transmittance"], 2) if m["glass_transmittance"] else "-",
                     f"alpha < {m['cutout_alpha']:g}" if m["cutout_alpha"] is not None else "-", emission))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines += ["  " + "  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
    if d["sun"]:
        lines.append(f"sun toward {_vec(d['sun']['direction'])}, {_vec(d['sun']['irradiance_w_m2'])} W/m^2 "
                     f"(~{_photometric(d['sun']['irradiance_w_m2']):.4g} lux at {LUMENS_PER_WATT:g} lm/W)"
                     + (f", {d['sun']['angular_diameter_deg']:.3g} deg across (soft shadows)"
                        if d["sun"].get("angular_diameter_deg") else ""))
    if d["sky"]:
        s = d["sky"]
        if s["radiance_w_sr_m2"] is not None:
            what = f"radiance {_vec(s['radiance_w_sr_m2'])} W/sr/m^2 (~{_photometric(s['radiance_w_sr_m2']):.4g} cd/m^2)"
        elif s.get("model"):
            what = f"{s['model']} (turbidity {s['turbidity']:g}) for the sun's direction, as an envmap " \
                   f"{'x'.join(map(str, s['envmap']))} x {s['intensity']:g}"
        else:
            what = f"envmap {'x'.join(map(str, s['envmap']))} x {s['intensity']:g}" \
                + (" (made equirectangular from an angular map)" if s.get("projection") == "angular" else "") \
                + (" (its sun taken out as the sun)" if s.get("sun_from_envmap") else "")
        lines.append(f"sky {what}, {counted(s['dome_lights'], 'dome light')}, {'hemisphere' if s['hemisphere'] else 'sphere'}")
    for kind, items in (("spot", d["spots"]), ("point", d["points"])):
        if items:
            cd = [_photometric(x["intensity_w_sr"]) for x in items]
            span = f"{min(cd):.4g} cd" if max(cd) - min(cd) <= 1e-9 * max(cd) else f"{min(cd):.4g} .. {max(cd):.4g} cd"
            lines.append(f"{counted(len(items), kind + ' light')} ({sum(x['shadows'] for x in items)} with shadow maps), ~{span}")
    emitters = [m for m in d["meshes"] if "emitted_power_w" in m]
    if emitters:
        power = sum(m["emitted_power_w"] for m in emitters)
        lines.append(f"{counted(len(emitters), 'emissive mesh', 'emissive meshes')} (area lights), {power:.3g} W (~{power * LUMENS_PER_WATT:.4g} lm "
                     f"at {LUMENS_PER_WATT:g} lm/W)")
    if not (d["sun"] or d["sky"] or d["spots"] or d["points"] or emitters):
        lines.append("no lights: the frame will be black")
    if d.get("ao_radius_m") is not None:
        lines.append(f"obscurance radius {d['ao_radius_m']:.3g} m ([ao] radius; --ao-radius overrides it)")
    bench = d.get("bench")
    if bench is not None and bench["keyframes"]:
        n = len(bench["keyframes"])
        lines.append(f"bench path: {counted(n, 'key frame')}, {bench['seconds']:.3g} s a lap")
    if d["ignored_gltf_extensions"]:
        lines.append("glTF extensions used but not read (a Lambertian renderer): "
                     + ", ".join(d["ignored_gltf_extensions"]))
    return "\n".join(lines)


def add_arguments(p) -> None:
    p.description = __doc__.split("\n\n")[0]
    p.add_argument("scene", help="built-in scene name, scene .toml, or mesh file (glTF/GLB/OBJ/PLY/STL/OFF)")
    p.add_argument("--json", metavar="F.json", help="also write it as JSON")


def run(a) -> int:
    from . import outputs
    from .scene import load_scene

    if a.json is not None:
        outputs.check_file(a.json, "--json")
        outputs.check_distinct(((a.json, "--json"),), inputs=outputs.scene_inputs(a.scene))
    d = describe(load_scene(a.scene))
    print(text(d))
    if a.json:
        with outputs.Outputs() as outs, outs.writing(a.json, "--json") as tmp:
            tmp.write_text(json.dumps(d, indent=1) + "\n")
    return 0
