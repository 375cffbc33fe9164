"""`radiance reference`: path-traced ground truth with Mitsuba 3, same scene, camera and units.

The conversion follows ARCHITECTURE.md's radiometric conventions, one Mitsuba plugin each:

- camera: `perspective`, the same vertical field of view (`fov_axis = "y"`) and look-at, box
  pixel filter; Mitsuba's film is top row first like our HDR arrays.
- meshes: `mi.Mesh` objects from the world-space arrays (positions, normals, faces, uvs) with a
  `twosided` `diffuse` BSDF (the G-buffer turns every normal toward the viewer); the albedo, times
  the base-colour texture decoded from sRGB to linear, or times the vertex colours; the maps
  sampled as the mesh's sampler says (repeat or clamp, bilinear or nearest); a normal map through
  `normalmap` (Y turned for mirrored uvs); an occlusion map left out, with a warning (the path
  tracer's geometry occludes its indirect light).
- sun: `directional` with the same `irradiance`; its `direction` is minus ours (Mitsuba's points
  the way the light travels, ours toward the light).
- sky: `constant` (uniform, whole sphere) or `envmap` of the same radiance, the envmap laid out
  like `app.scene.envmap_uv`; a hemisphere sky is 0 below the horizon. `[sky] dome_lights = 0`
  lights nothing with the sky, as in the renderer (`sky_lighting`): the sky is the background alone.
- spots: `spot` with the same intensity, `cutoff_angle` and `beam_width` (the renderer's
  `spot_profile` uses Mitsuba's falloff: linear in the angle from the beam to the cutoff);
  point lights: `point`. Both always cast shadows (Mitsuba's emitters have no switch for it),
  the renderer's only with `shadows = true` or `--spot-shadows`: a warning counts those without.
- integrator: `path` with max_depth 3 (one indirect bounce, what the renderer approximates),
  2 with `direct_only`.

The background: the renderer shows the sky's radiance wherever no geometry is, below the horizon
of a hemisphere sky too. The lighting render sees the emitters as they light (a hemisphere sky: 0
below its horizon), and for a hemisphere sky a second cheap render (max_depth 1: camera rays only,
every surface black, no emitter but the sky's part below the horizon) adds that part where the
camera sees past the geometry; with `--dome-lights` (directional emitters, which no camera ray
sees) that render shows the whole sphere's sky. (Mitsuba's `hide_emitters` is not used for this: it lets camera
rays pass through area emitters, so an emissive surface would not hide what is behind it.)
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from .errors import UserError
from .settings import IMAGE_SIZE, MAX_DOME_LIGHTS, image_size_problem

VARIANT = "scalar_rgb"  # the LLVM variants abort with the system's LLVM 15
INSTALL_HINT = "pip install -e '.[reference]'"
CHUNK_SPP = 16  # samples per pixel per progress step
MAX_SEED = 2 ** 32 - 1  # --seed: 0..MAX_SEED
ENVMAP_ROWS = 512  # latitude rows of a uniform hemisphere sky's envmap (horizon blur: pi/512)


def require_mitsuba():
    """The `mitsuba` module with the scalar_rgb variant set, or a UserError saying how to install it."""
    from .interrupts import held

    try:
        with held():  # (a Ctrl-C while drjit's extension starts became a NameError's traceback)
            import mitsuba as mi
    except ImportError:
        raise UserError(f"radiance reference needs Mitsuba 3: {INSTALL_HINT}") from None
    if mi.variant() != VARIANT:
        try:
            mi.set_variant(VARIANT)
        except ImportError:  # a Mitsuba build without it: "Requested an unsupported variant ..."
            have = ", ".join(mi.variants()) or "none"
            raise UserError(f"radiance reference needs Mitsuba 3's {VARIANT} variant, which this Mitsuba "
                            f"{getattr(mi, '__version__', '')} lacks (it has: {have}): {INSTALL_HINT}") from None
    return mi


# --------------------------------------------------------------------------------------------
# Scene conversion


def sensor_dict(scene, width: int, height: int, spp: int) -> dict:
    """A perspective camera like the renderer's View: same eye, target, up and vertical fov."""
    from .camera import View, look_at

    mi = require_mitsuba()
    cam = scene.camera
    view = View(cam.position, cam.target, cam.up, cam.fov_y, width / height, scene.bounds)
    # the renderer's look_at replaces an up parallel to the view direction: use its camera up
    up = look_at(cam.position, cam.target, cam.up)[1, :3]
    return {
        "type": "perspective",
        "fov": float(cam.fov_y),
        "fov_axis": "y",
        "near_clip": float(view.near),
        "far_clip": float(view.far * 4.0),
        "to_world": mi.ScalarTransform4f().look_at(origin=[float(x) for x in cam.position],
                                                   target=[float(x) for x in cam.target],
                                                   up=[float(x) for x in up]),
        "film": {"type": "hdrfilm", "width": int(width), "height": int(height),
                 "rfilter": {"type": "box"}, "pixel_format": "rgb", "component_format": "float32"},
        "sampler": {"type": "multijitter", "sample_count": int(spp)},
    }


def _srgb_decode(img_u8: np.ndarray) -> np.ndarray:
    from .scene import srgb_to_linear

    return srgb_to_linear(np.asarray(img_u8, np.float64)[..., :3] / 255.0)


def bsdf_dict(mesh, black: bool = False) -> dict:
    """twosided(diffuse) with the mesh's albedo (x linear texture or x vertex colours), inside
    a `normalmap` where the mesh has one."""
    mi = require_mitsuba()
    albedo = np.asarray(mesh.albedo, np.float64)[:3]
    if black:
        refl = {"type": "rgb", "value": [0.0, 0.0, 0.0]}
    elif mesh.texture is not None and mesh.uvs is not None:
        if mesh.colors is not None:
            warnings.warn(f"mesh {mesh.name!r}: texture and vertex colours; the reference uses the texture only",
                          stacklevel=2)
        refl = bitmap_texture(mi, _srgb_decode(mesh.texture) * albedo, mesh)
    elif mesh.colors is not None:
        refl = {"type": "mesh_attribute", "name": "vertex_albedo"}  # colours x albedo, see mitsuba_mesh
    else:
        refl = {"type": "rgb", "value": [float(a) for a in albedo]}
    bsdf = {"type": "diffuse", "reflectance": refl}
    if mesh.normal_map is not None and mesh.uvs is not None and not black:
        w = np.sign(np.asarray(mesh.tangents, np.float64)[:, 3]) if mesh.tangents is not None else np.ones(1)
        if np.any(w < 0) and np.any(w > 0):
            warnings.warn(f"mesh {mesh.name!r}: its uvs are mirrored in part (tangents' w both +1 and -1); the "
                          "reference's normal map takes them all as not mirrored", stacklevel=2)
        bsdf = {"type": "normalmap", "bsdf": bsdf, "normalmap": bitmap_texture(
            mi, normal_map_bitmap(mesh.normal_map, mesh.normal_scale, mirrored=bool(np.all(w < 0))), mesh)}
    return {"type": "twosided", "material": bsdf}


def bitmap_texture(mi, img: np.ndarray, mesh) -> dict:
    """A linear float image as a Mitsuba `bitmap` texture, sampled as the renderer samples the
    mesh's maps (Mesh.sampler: repeat or clamp to the edge, bilinear or nearest; Mitsuba has one
    wrap mode for both axes, so a map that repeats along one axis only is repeated, with a warning)."""
    sampler = mesh.sampler or {}
    repeat = tuple(sampler.get("repeat", (True, True)))
    if repeat[0] != repeat[1]:
        warnings.warn(f"mesh {mesh.name!r}: its texture repeats along one axis and is clamped along the other; "
                      "the reference repeats it along both", stacklevel=3)
    return {"type": "bitmap", "bitmap": mi.Bitmap(np.ascontiguousarray(img, np.float32)), "raw": True,
            "filter_type": "nearest" if sampler.get("nearest") else "bilinear",
            "wrap_mode": "repeat" if any(repeat) else "clamp"}


def normal_map_bitmap(normal_map: np.ndarray, scale: float = 1.0, mirrored: bool = False) -> np.ndarray:
    """Our 8-bit tangent-space normal map as the float image Mitsuba's `normalmap` reads (it
    decodes x 2 - 1 and normalises), with the scale applied to X and Y first as our shader does.
    Mitsuba takes the tangent along dP/du and the bitangent as n x tangent: for a mirrored uv
    layout (tangent w = -1, our bitangent -n x tangent) Y is turned the other way round."""
    m = np.asarray(normal_map, np.float64)[..., :3] / 255.0 * 2.0 - 1.0
    m[..., :2] *= scale
    if mirrored:
        m[..., 1] *= -1.0
    m /= np.maximum(np.linalg.norm(m, axis=-1, keepdims=True), 1e-12)
    return np.ascontiguousarray((m * 0.5 + 0.5).astype(np.float32))


def mitsuba_mesh(mesh, black: bool = False):
    """An `mi.Mesh` from our world-space arrays; uvs flipped to Mitsuba's v (0 at the image's top
    row); an emissive mesh (Mesh.emission) is an `area` emitter (its radiance x its emission
    texture, if any); black: no emission and a black BSDF."""
    mi = require_mitsuba()
    props = mi.Properties()
    props["bsdf"] = mi.load_dict(bsdf_dict(mesh, black))
    if mesh.emission is not None and not black:
        p = np.asarray(mesh.positions, np.float64)[mesh.indices]
        area = float(np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum() / 2)
        radiance = {"type": "rgb", "value": _vec(mesh.emission)}
        mean = np.asarray(mesh.emission, np.float64)
        if mesh.emission_texture is not None and mesh.uvs is not None:  # factor x the linear texture
            lin = (_srgb_decode(mesh.emission_texture) * mean).astype(np.float32)
            radiance = bitmap_texture(mi, lin, mesh)
            mean = lin.reshape(-1, 3).mean(axis=0)
        props["emitter"] = mi.load_dict({"type": "area", "radiance": radiance,
                                         "sampling_weight": _weight(np.pi * float(np.sum(mean)) * area)})
    emissive_texture = mesh.emission is not None and mesh.emission_texture is not None and not black
    textured = ((mesh.texture is not None or mesh.normal_map is not None) and not black or emissive_texture) \
        and mesh.uvs is not None
    out = mi.Mesh(mesh.name or "mesh", len(mesh.positions), len(mesh.indices), props,
                  has_vertex_normals=True, has_vertex_texcoords=textured)
    params = mi.traverse(out)
    params["vertex_positions"] = np.ascontiguousarray(mesh.positions, np.float32).ravel()
    params["vertex_normals"] = np.ascontiguousarray(mesh.normals, np.float32).ravel()
    params["faces"] = np.ascontiguousarray(mesh.indices, np.uint32).ravel()
    if textured:
        uv = np.asarray(mesh.uvs, np.float32).copy()
        uv[:, 1] = 1.0 - uv[:, 1]  # GL: v = 0 is the bottom row; Mitsuba's bitmap: the top row
        params["vertex_texcoords"] = uv.ravel()
    params.update()
    if mesh.colors is not None and not black and not (mesh.texture is not None and mesh.uvs is not None):
        vals = (np.asarray(mesh.colors, np.float64) * np.asarray(mesh.albedo, np.float64)[:3]).astype(np.float32)
        out.add_attribute("vertex_albedo", 3, vals.ravel())
    return out


def envmap_bitmap(env: np.ndarray, hemisphere: bool) -> np.ndarray:
    """Our equirectangular map (cell-centred rows and columns, `envmap_uv`) in Mitsuba's layout.

    Mitsuba's `envmap` puts u = atan2(x, -z) / 2pi (ours is that + 0.5: the columns roll by half
    the width) and its rows on the grid theta_j = pi j / (rows - 1) (ours: pixel centres), so the
    rows are resampled at those angles: 2 h + 1 of them, row k's centre and the midpoints between
    centres (the mean of two rows), which Mitsuba's bilinear lookup joins into the map's linear
    interpolation, each row's integral kept. A hemisphere sky is 0 below the horizon (half at it).
    """
    env = np.asarray(env, np.float32)[..., :3]
    h, w, _ = env.shape
    if hemisphere:
        env = env.copy()
        env[(h + 1) // 2:] = 0.0  # the rows whose centres lie below the horizon
    rows = 2 * h + 1  # odd: one row lies on the horizon
    y = np.clip(np.arange(rows) / 2.0 - 0.5, 0.0, h - 1.0)  # theta_j in our rows (centres at integers), exact
    k0 = np.floor(y).astype(int)
    t = (y - k0)[:, None, None]
    out = env[k0] * (1.0 - t) + env[np.minimum(k0 + 1, h - 1)] * t
    out = np.roll(out, -(w // 2), axis=1) if w % 2 == 0 else _half_turn(out)
    if hemisphere:
        if h % 2:  # the middle row is centred on the horizon (an even map's horizon is half its row above)
            out[rows // 2] *= 0.5
        out[rows // 2 + 1:] = 0.0
    return np.ascontiguousarray(out, np.float32)


def _half_turn(img: np.ndarray) -> np.ndarray:
    """Columns shifted by half the width for odd widths (linear interpolation)."""
    w = img.shape[1]
    x = (np.arange(w) + 0.5 + w / 2) % w - 0.5
    x0 = np.floor(x).astype(int) % w
    t = (x - np.floor(x))[None, :, None]
    return img[:, x0] * (1 - t) + img[:, (x0 + 1) % w] * t


def sky_emitter(sky, below_horizon: bool = False, whole_sphere: bool = False) -> dict | None:
    """The sky as a Mitsuba emitter: constant or envmap radiance in W/sr/m^2 (the map as its file
    has it: with its sun, where `sun_from_envmap` took that out as the scene's sun); 0 below the
    horizon of a hemisphere sky. below_horizon: only what a hemisphere sky leaves out there (the
    background the renderer shows; None for a whole-sphere sky), so that the two add up to the
    whole sphere's map. whole_sphere: the whole sphere's map, a hemisphere sky's too (the
    background alone, where dome lights light the scene)."""
    mi = require_mitsuba()
    hemi = sky is not None and sky.hemisphere and not whole_sphere
    if sky is None or (below_horizon and not hemi):
        return None
    if sky.envmap is None:
        rad = np.asarray(sky.radiance, np.float64)
        if not np.any(rad > 0):
            return None
        if not hemi:
            return {"type": "constant", "radiance": {"type": "rgb", "value": [float(x) for x in rad]}}
        env, scale = np.broadcast_to(rad.astype(np.float32), (ENVMAP_ROWS, 8, 3)), 1.0
    else:
        env = sky.source_envmap if sky.source_envmap is not None else sky.envmap
        scale = float(sky.intensity)
    bitmap = envmap_bitmap(env, hemi)
    if below_horizon:
        bitmap = np.maximum(envmap_bitmap(env, False) - bitmap, 0.0)
    return {"type": "envmap", "bitmap": mi.Bitmap(np.ascontiguousarray(bitmap, np.float32)), "scale": scale}


def _vec(a) -> list[float]:
    return [float(x) for x in np.asarray(a, np.float64)[:3]]


def emitter_dicts(scene, dome_lights: int | None = None) -> dict:
    """Every light of the scene as Mitsuba emitters, by key.

    dome_lights: None for the continuous sky; K for the renderer's K dome lights as directional
    emitters (app.lights.dome_lights), which isolates the dome's discretisation. Each emitter's
    sampling weight is the power it sends into the scene (less noise, the same mean).
    """
    mi = require_mitsuba()
    out = {}
    lo, hi = scene.bounds
    area = np.pi * (float(np.linalg.norm(hi - lo)) / 2) ** 2  # m^2: the scene's cross-section
    # a sun taken out of the envmap is in the map the path tracer sees (sky_emitter)
    sun_in_map = scene.sky is not None and scene.sky.source_envmap is not None and dome_lights is None
    if scene.sun is not None and np.any(np.asarray(scene.sun.irradiance) > 0) and not sun_in_map:
        if scene.sun.angular_diameter_deg > 0:
            warnings.warn(f"reference: the sun's {scene.sun.angular_diameter_deg:g}-degree size is left out "
                          "(Mitsuba's directional emitter is a point: hard shadows)", stacklevel=2)
        out["sun"] = {"type": "directional", "direction": _vec(-np.asarray(scene.sun.direction)),
                      "irradiance": {"type": "rgb", "value": _vec(scene.sun.irradiance)},
                      "sampling_weight": _weight(np.sum(scene.sun.irradiance) * area)}
    if dome_lights is None:
        sky = sky_emitter(scene.sky)
        if sky is not None:
            env = scene.sky.source_envmap if scene.sky.source_envmap is not None else scene.sky.envmap
            rad = scene.sky.radiance if env is None else env.mean(axis=(0, 1)) * scene.sky.intensity
            sky["sampling_weight"] = _weight(np.pi * np.sum(rad) * area)
            out["sky"] = sky
    else:
        from .lights import dome_lights as make_dome

        for i, L in enumerate(make_dome(scene.sky, dome_lights)):
            out[f"dome_{i:03d}"] = {"type": "directional", "direction": _vec(-np.asarray(L.direction)),
                                    "irradiance": {"type": "rgb", "value": _vec(L.irradiance)},
                                    "sampling_weight": _weight(np.sum(L.irradiance) * area)}
    _warn_unshadowed(scene)
    for i, s in enumerate(scene.spots):
        pos = np.asarray(s.position, np.float64)
        d = np.asarray(s.direction, np.float64)
        up = [0.0, 1.0, 0.0] if abs(d[1]) < 0.99 else [0.0, 0.0, 1.0]
        cone = 2 * np.pi * (1 - np.cos(np.radians(s.cutoff_deg)))  # sr
        out[f"spot_{i:03d}"] = {
            "type": "spot",
            "intensity": {"type": "rgb", "value": _vec(s.intensity)},
            "cutoff_angle": float(s.cutoff_deg),
            "beam_width": float(s.beam_deg),
            "to_world": mi.ScalarTransform4f().look_at(origin=_vec(pos), target=_vec(pos + d), up=up),
            "sampling_weight": _weight(np.sum(s.intensity) * cone),
        }
    for i, p in enumerate(scene.points):
        out[f"point_{i:03d}"] = {"type": "point", "position": _vec(p.position),
                                 "intensity": {"type": "rgb", "value": _vec(p.intensity)},
                                 "sampling_weight": _weight(np.sum(p.intensity) * 4 * np.pi)}
    return out


def _warn_unshadowed(scene) -> None:
    """Mitsuba's spot and point emitters always cast shadows; the renderer's only with their
    `shadows = true` (or `--spot-shadows`): say how many of the scene's do not, and how to match."""
    counts = [(sum(not s.shadows for s in scene.spots), "spot light"),
              (sum(not p.shadows for p in scene.points), "point light")]
    named = [f"{n} {what}{'s' if n > 1 else ''}" for n, what in counts if n]
    if named:
        casts, does, them = ("casts", "does", "it") if sum(n for n, _ in counts) == 1 else ("cast", "do", "them")
        warnings.warn(f"reference: {' and '.join(named)} of the scene {casts} no shadows in the renderer but {does} "
                      "here (Mitsuba's emitters always do): compare with `radiance capture --spot-shadows`, or set "
                      f"`shadows = true` on {them} in the scene file", stacklevel=3)


def _weight(power: float) -> float:
    """Mitsuba picks one emitter per light sample in proportion to this: the power (W) it sends in."""
    return float(max(power, 1e-9))


def scene_dict(scene, width: int, height: int, direct_only: bool = False, dome_lights: int | None = None,
               spp: int = CHUNK_SPP) -> dict:
    """The Mitsuba scene (a dict for mi.load_dict) that lights the scene like the renderer."""
    d = {"type": "scene",
         "integrator": {"type": "path", "max_depth": 2 if direct_only else 3},
         "sensor": sensor_dict(scene, width, height, spp)}
    for i, m in enumerate(scene.meshes):
        d[f"mesh_{i:04d}"] = mitsuba_mesh(m)
    baked = [m.name for m in scene.meshes if m.occlusion is not None]
    if baked:  # the renderer darkens the indirect light with it; the path tracer's geometry occludes it
        warnings.warn(f"reference: the occlusion map of mesh {baked[0]!r} ({len(baked)} mesh{'es' if len(baked) > 1 else ''} "
                      "with one) is left out: the path tracer's indirect light is occluded by the geometry itself",
                      stacklevel=2)
    d.update(emitter_dicts(scene, dome_lights))
    return d


def background_dict(scene, width: int, height: int, spp: int = CHUNK_SPP,
                    dome_lights: int | None = None) -> dict | None:
    """Black geometry, emitting nothing, in front of a hemisphere sky's part below the horizon,
    camera rays only: the background there, which the main pass (its sky 0 below the horizon)
    leaves out; with dome lights (which no camera ray sees) the whole sphere's sky; None without
    such a part."""
    sky = sky_emitter(scene.sky, below_horizon=dome_lights is None, whole_sphere=dome_lights is not None)
    if sky is None:
        return None
    d = {"type": "scene", "integrator": {"type": "path", "max_depth": 1},
         "sensor": sensor_dict(scene, width, height, spp), "sky": sky}
    for i, m in enumerate(scene.meshes):
        d[f"mesh_{i:04d}"] = mitsuba_mesh(m, black=True)
    return d


# --------------------------------------------------------------------------------------------
# Rendering


def sky_lighting(scene, dome_lights: int | None) -> int | None:
    """The dome_lights render_reference lights the sky with, as the renderer does with the same
    scene and --dome-lights: None (the continuous sky) stays None but where the scene's `[sky]
    dome_lights = 0` says the sky lights nothing, 0 then (the sky only the background), with a
    warning; a count for a scene without a sky (nothing to light with) gets a warning."""
    sky = scene.sky
    if dome_lights is None and sky is not None and sky.dome_lights == 0:
        # (the continuous sky lit it: mean ratio 0.45 of the renderer against it, unsaid)
        warnings.warn(f"reference: {scene.name}'s [sky] dome_lights = 0: the sky lights nothing here, as in the "
                      f"renderer (it is only the background); --dome-lights K lights it with K dome lights",
                      stacklevel=3)
        return 0
    if dome_lights is not None and sky is None:
        warnings.warn(f"reference: --dome-lights {dome_lights}: {scene.name} has no sky, so the flag changes nothing "
                      f"(in the renderer neither)", stacklevel=3)
    return dome_lights


def render_reference(scene, width: int = 320, height: int = 240, spp: int = 256, direct_only: bool = False,
                     dome_lights: int | None = None, seed: int = 0, progress: bool = True) -> np.ndarray:
    """Path-traced linear radiance (H, W, 3) float32, top row first, in W/sr/m^2.

    dome_lights: as `emitter_dicts` takes it (None: the continuous sky), after `sky_lighting`.
    Rendered in chunks of CHUNK_SPP samples with seeds seed*100003 + chunk mod 2^32 (deterministic for a
    given seed and spp), averaged; a tqdm bar on stderr when `progress`.
    """
    for kind, names in (("glass (a thin filter)", [m.name for m in scene.meshes if m.transmittance is not None]),
                        ("alpha-tested (cut-outs)", [m.name for m in scene.meshes if m.alpha_cutoff is not None])):
        # the renderer's glass and cut-outs pass delta lights (sun, spots, dome lights); Mitsuba's
        # path tracer reaches those only through null surfaces, so it would shade their shadows
        # black: refuse rather than give a wrong reference
        if names:
            raise UserError(f"{scene.name}: mesh {names[0]!r} is {kind}, which the Mitsuba reference does not model "
                            f"({len(names)} such mesh{'es' if len(names) > 1 else ''})")
    mi = require_mitsuba()
    if spp < 1:
        raise UserError(f"--spp {spp}: must be at least 1")
    dome_lights = sky_lighting(scene, dome_lights)
    chunks = [CHUNK_SPP] * (spp // CHUNK_SPP) + ([spp % CHUNK_SPP] if spp % CHUNK_SPP else [])
    main = mi.load_dict(scene_dict(scene, width, height, direct_only, dome_lights))
    bg_d = background_dict(scene, width, height, dome_lights=dome_lights)
    bg = mi.load_dict(bg_d) if bg_d is not None else None
    acc = np.zeros((height, width, 3), np.float64)
    bar = None
    if progress:
        from .outputs import progress_bar

        bar = progress_bar(total=spp, unit="spp", desc=f"reference {scene.name} {width}x{height}", leave=True)
    try:
        for i, n in enumerate(chunks):
            s = (seed * 100003 + i) % (MAX_SEED + 1)  # Mitsuba's seeds are 32-bit
            img = np.asarray(mi.render(main, spp=n, seed=s), np.float64)
            if bg is not None:
                img = img + np.asarray(mi.render(bg, spp=n, seed=s), np.float64)
            acc += img[..., :3] * n
            if bar is not None:
                bar.update(n)
    finally:
        if bar is not None:
            bar.close()
    return (acc / spp).astype(np.float32)


# --------------------------------------------------------------------------------------------
# Command line


def add_arguments(p) -> None:
    from .cli import add_camera_options

    p.description = ("Path-traced ground truth with Mitsuba 3 (scalar_rgb): the scene's camera, meshes, "
                     "Lambertian albedo, sun, sky, spots, point lights and emitters in the same units; max depth 3 "
                     "(one indirect bounce) or 2 with --direct-only. Scenes with glass or cut-outs are refused. "
                     "Every spot and point light casts shadows here (the renderer's only with their `shadows = true` "
                     "or --spot-shadows: a warning says how many do not).")
    p.add_argument("scene", help="built-in scene name, scene .toml, or mesh file")
    p.add_argument("--out", required=True, metavar="F.exr", help="linear radiance to write: .exr, .hdr, .pfm or .npy (float32 H x W x 3)")
    p.add_argument("--png", metavar="F.png", help="also write a tone-mapped PNG (auto exposure + ACES, like capture)")
    p.add_argument("--spp", type=int, default=256, metavar="N", help="samples per pixel (default 256)")
    size = "{}..{}".format(*IMAGE_SIZE)
    p.add_argument("--width", type=int, default=320, metavar="W", help=f"image width in pixels, {size} (default %(default)s)")
    p.add_argument("--height", type=int, default=240, metavar="H", help=f"image height in pixels, {size} (default %(default)s)")
    p.add_argument("--direct-only", action="store_true", help="max depth 2: direct light only")
    p.add_argument("--dome-lights", type=int, default=None, metavar="K",
                   help=f"light the sky as the renderer's K directional dome lights (0..{MAX_DOME_LIGHTS}) instead of "
                        "the continuous sky")
    p.add_argument("--seed", type=int, default=0, metavar="S",
                   help=f"the path tracer's seed, 0..{MAX_SEED} (default 0; another seed gives independent noise)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_camera_options(p)


def run(a) -> int:
    from . import images, outputs
    from .scene import load_scene

    why = image_size_problem(a.width, a.height)
    if why:
        raise UserError(f"--width/--height: {why}")
    if a.spp < 1:
        raise UserError(f"--spp: {a.spp} must be at least 1")
    if a.dome_lights is not None and not (0 <= a.dome_lights <= MAX_DOME_LIGHTS):
        raise UserError(f"--dome-lights: {a.dome_lights} is outside 0..{MAX_DOME_LIGHTS}")
    if not 0 <= a.seed <= MAX_SEED:
        raise UserError(f"--seed: {a.seed} is outside 0..{MAX_SEED}")
    images.check_hdr_path(a.out, "--out")
    outputs.check_file(a.out, "--out")
    if a.png is not None:
        outputs.check_file(a.png, "--png", (".png",))
    outputs.check_distinct(((a.out, "--out"), (a.png, "--png")), inputs=outputs.scene_inputs(a.scene))
    from .cli import camera_overrides, with_camera

    camera = camera_overrides(a)
    require_mitsuba()
    scene = with_camera(load_scene(a.scene), camera)
    t0 = time.perf_counter()
    img = render_reference(scene, a.width, a.height, a.spp, a.direct_only, a.dome_lights, a.seed,
                           progress=not a.quiet)
    dt = time.perf_counter() - t0
    with outputs.Outputs() as outs:  # both land together, or neither
        with outs.writing(a.out, "--out") as tmp:
            images.write_radiance(tmp, img)
        if a.png:
            with outs.writing(a.png, "--png") as tmp:
                images.write_png(tmp, images.display(img))
    depth = 2 if a.direct_only else 3
    print(f"{a.out}: {a.width}x{a.height}, {a.spp} spp, max depth {depth}, {dt:.1f} s, "
          f"mean radiance {', '.join(f'{v:.4g}' for v in img.reshape(-1, 3).mean(axis=0))} W/sr/m^2")
    return 0


__all__ = ["render_reference", "scene_dict", "envmap_bitmap", "require_mitsuba", "add_arguments", "run"]
