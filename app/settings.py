"""One frozen settings record, filled by the CLI, the viewer panel and the benchmark."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

from .errors import UserError

# The limits validate() holds the settings to; the command line's help texts and the viewer's
# widgets are made from these too (app/cli.py add_render_options, app/viewer.py _widget_table).
TONE_MAPS = ("aces", "reinhard", "linear", "neutral")  # index order: shaders/include/tonemap.glsl
SHADING_MODES = ("block", "pixel")
TILE_SIZES = (4, 8, 16)
AO_RESOLUTIONS = ("full", "half")
ANISOTROPY = (1, 2, 4, 8, 16)
IMAGE_SIZE = (16, 8192)  # pixels a side (width, height): the least and the most


def image_size_problem(width: int, height: int) -> str | None:
    """Why width x height is no image size the renderer takes (IMAGE_SIZE a side, naming the side
    out of it: "16x12" alone read as if 16 were wrong), or None."""
    lo, hi = IMAGE_SIZE
    sides = [f"the {name} {v}" for name, v in (("width", width), ("height", height)) if not lo <= v <= hi]
    return f"{width}x{height} is outside {lo}..{hi} pixels a side ({' and '.join(sides)})" if sides else None
MAX_DOME_LIGHTS = 256
SHADOW_SIZES = (256, 512, 1024, 2048)  # texels a side of a light's shadow map
RSM_SIZES = (16, 32, 64, 128, 256, 512)  # texels a side of a light's reflective shadow map
MAX_VPLS = 4096
MAX_SAMPLES = 4096  # capture --samples: frames averaged
MAX_AREA_LIGHTS = 127  # each sample is a shadowed spot with 5 maps (app/passes/direct.py MAX_SPOT_MAPS)
MAX_GATHER_POINTS = 16
MAX_AO_SAMPLES = 64
DEFAULT_AO_RADIUS = 0.5  # metres, for scenes without an [ao] radius
MAX_EV = 30.0  # --exposure: -MAX_EV..MAX_EV (2^30 is already ~1e9; beyond it the scale overflows)


def listed(values, last: str = ", ") -> str:
    """(256, 512, 1024) -> "256, 512, 1024"; with last=" or ": "256, 512 or 1024"."""
    words = [str(v) for v in values]
    return ", ".join(words[:-1]) + last + words[-1] if len(words) > 1 else "".join(words)


@dataclass(frozen=True)
class Settings:
    """Every knob of the frame. Units: degrees for angles, metres for lengths, EV for exposure."""

    width: int = 640
    height: int = 360
    # direct light
    dome_lights: int | None = None  # None: the scene's [sky] dome_lights
    shadow_size: int = 1024  # texels per side of each light's shadow map
    shadow_bias: float = 1.5  # normal offset in shadow-map texels, x sin(theta) (sun, dome; spots: theta to the map's axis)
    direct: bool = True
    spot_shadows: bool = False  # shadow maps for every spot (scene spots with `shadows = true` always get one)
    area_lights: int = 16  # shadowed cosine spots sampled on the emissive meshes (area lights); 0: emitters light nothing
    soft_area_shadows: bool = True  # area-light samples' shadows soft over the patch each stands for (PCSS); False: hard
    soft_dome_shadows: bool = False  # each dome light's shadow soft over the cone of sky its cell stands for (PCSS); False: one tap
    light_culling: bool = True  # spot lights through per-16x16-tile lists (light_cull pass); False: every pixel loops over every spot
    # indirect light (RSM + VPLs)
    indirect: bool = True
    vpls: int = 256
    vpl_seed: int = 0
    rsm_size: int = 128  # texels per side of each light's reflective shadow map
    rsm_cache: bool = True  # buffer pool on; False re-renders every RSM every frame
    rsm_budget: int = 4  # most lights whose maps are re-rendered per frame with the pool on (a light's maps together)
    vpl_eps: float = 0.05  # metres: minimum distance in the 1/r^4 transfer
    vpl_area_clamp: float = 1.0  # x each VPL's own radius (of the area it stands for) as its clamp; 0: eps only
    gather_points: int | None = None  # points per gather invocation; None: 8 on llvmpipe, 1 on a GPU (Frame.gather_points)
    # block shading
    shading: str = "block"
    tile: int = 8
    depth_threshold: float = 0.02  # neighbour's distance off the pixel's tangent plane / depth, for weight 1
    normal_threshold: float = 0.3  # 1 - cos(normal angle to a neighbour), for weight 1
    edge_threshold: float = 0.1  # edge weights under this are removed: the pixel is continuous
    block_refine: float = 0.5  # blocks a pixel would interpolate differing more than this (relative): shade it itself; 0 off
    edge_aa: bool = True
    block_sky: bool = True  # block mode also shades the sky's dome lights per block (not the sun or spots)
    # ambient obscurance
    ao: bool = True
    ao_samples: int = 12
    ao_radius: float | None = None  # metres; None: the scene's [ao] radius, else DEFAULT_AO_RADIUS
    ao_alpha: float = 2.0
    ao_strength: float = 2.0
    ao_blur: bool = True
    ao_resolution: str = "full"  # "half": obscurance + blur on every second pixel and row, then a joint bilateral upsampling
    # display
    exposure: float | None = None  # EV; None: automatic from the log-average luminance
    tone_map: str = "aces"
    # textures
    anisotropy: int = 8  # anisotropic filtering samples of the base-colour textures (1: trilinear only)

    def with_(self, **changes) -> "Settings":
        """A copy with some fields changed, validated."""
        s = replace(self, **changes)
        s.validate()
        return s

    def validate(self) -> None:
        """Refuse out-of-range values with a UserError naming the setting."""
        def bad(name, why):
            err = UserError(f"setting {name}: {why}")
            err.setting, err.why = name, why  # (the command line names its flag instead: cli.settings_from_args)
            raise err

        for f in fields(self):  # a float setting (vpl_eps, ao_radius, exposure, ...) is finite
            v = getattr(self, f.name)
            if isinstance(v, float) and not math.isfinite(v):
                bad(f.name, f"{v} is not a finite number")
        why = image_size_problem(self.width, self.height)
        if why:
            bad("width/height", why)
        if self.dome_lights is not None and not (0 <= self.dome_lights <= MAX_DOME_LIGHTS):
            bad("dome_lights", f"{self.dome_lights} is outside 0..{MAX_DOME_LIGHTS}")
        if self.shadow_size not in SHADOW_SIZES:
            bad("shadow_size", f"{self.shadow_size} is not one of {listed(SHADOW_SIZES)}")
        if not (0 <= self.area_lights <= MAX_AREA_LIGHTS):
            bad("area_lights", f"{self.area_lights} is outside 0..{MAX_AREA_LIGHTS}")
        if not (1 <= self.vpls <= MAX_VPLS):
            bad("vpls", f"{self.vpls} is outside 1..{MAX_VPLS}")
        if self.vpl_seed < 0:
            bad("vpl_seed", f"{self.vpl_seed} is negative")
        if self.rsm_size not in RSM_SIZES:
            bad("rsm_size", f"{self.rsm_size} is not a power of two in {RSM_SIZES[0]}..{RSM_SIZES[-1]}")
        if self.rsm_budget < 1:
            bad("rsm_budget", "must be at least 1")
        if not (self.vpl_area_clamp >= 0):
            bad("vpl_area_clamp", "must be >= 0")
        if not (self.vpl_eps > 0):
            bad("vpl_eps", "must be > 0")
        if self.gather_points is not None and not (1 <= self.gather_points <= MAX_GATHER_POINTS):
            bad("gather_points", f"{self.gather_points} is outside 1..{MAX_GATHER_POINTS}")
        if self.shading not in SHADING_MODES:
            bad("shading", f"{self.shading!r} is not one of {listed(SHADING_MODES)}")
        if self.tile not in TILE_SIZES:
            bad("tile", f"{self.tile} is not one of {listed(TILE_SIZES)}")
        for name in ("depth_threshold", "normal_threshold"):
            if not (getattr(self, name) > 0):
                bad(name, "must be > 0")
        if not (self.block_refine >= 0):
            bad("block_refine", "must be >= 0")
        if not (0 <= self.edge_threshold < 1):
            bad("edge_threshold", f"{self.edge_threshold} is outside [0, 1)")
        if not (1 <= self.ao_samples <= MAX_AO_SAMPLES):
            bad("ao_samples", f"{self.ao_samples} is outside 1..{MAX_AO_SAMPLES}")
        if self.ao_radius is not None and not (self.ao_radius > 0):
            bad("ao_radius", "must be > 0")
        if self.ao_resolution not in AO_RESOLUTIONS:
            bad("ao_resolution", f"{self.ao_resolution!r} is not one of {listed(AO_RESOLUTIONS)}")
        if self.exposure is not None and not (-MAX_EV <= self.exposure <= MAX_EV):
            bad("exposure", f"{self.exposure:g} EV is outside -{MAX_EV:g}..{MAX_EV:g}")
        if self.anisotropy not in ANISOTROPY:
            bad("anisotropy", f"{self.anisotropy} is not one of {listed(ANISOTROPY)}")
        if self.tone_map not in TONE_MAPS:
            bad("tone_map", f"{self.tone_map!r} is not one of {listed(TONE_MAPS)}")

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}
