"""The frame: owns the textures and the passes, runs them in order, reads results back."""

from __future__ import annotations

import dataclasses
import time
from collections import OrderedDict

import moderngl
import numpy as np

from .camera import View, _light_up, directional_light_matrices, spot_light_matrices
from .errors import say_gl_error
from .gpu import GpuScene
from .lights import (CUBE_AXES, HEMICUBE_CUTOFF_DEG, HEMICUBE_RSM_CUTOFF_DEG, area_light_samples, dome_lights,
                     hemicube_axes, hemicube_maps, point_light_faces)
from .passes.composite import CompositePass, TonemapPass
from .passes.direct import DirectPass
from .passes.gbuffer import GBufferPass
from .passes.light_cull import LightCullPass
from .passes.base import Pass
from .passes.block import BlockShadingPass, DiscontinuityPass
from .passes.gather import GatherPass
from .passes.obscurance import ObscurancePass
from .passes.rsm import RsmPass
from .passes.shadow import ShadowPass
from .passes.vpl import VplPass
from .pool import LightPlan
from .scene import Scene
from .settings import DEFAULT_AO_RADIUS, MAX_AREA_LIGHTS, Settings
from .shaders import ShaderLibrary


def _light_key(light) -> tuple:
    return tuple(np.round(light.direction, 9)) + tuple(np.round(light.irradiance, 9))


def _spot_key(s) -> tuple:
    return (tuple(np.round(s.position, 9)) + tuple(np.round(s.direction, 9)) + tuple(np.round(s.intensity, 9))
            + (round(s.cutoff_deg, 9), round(s.beam_deg, 9)))


class Frame:
    """Renders `scene` with `settings`; the window, the capture and the bench all drive this."""

    def __init__(self, ctx: moderngl.Context, scene: Scene, settings: Settings, shaders: ShaderLibrary | None = None):
        settings.validate()
        self.ctx = ctx
        ctx.error  # (clears what came before the Frame: its making is checked, _check_gl)
        self._gl_error_said = False
        self.scene = scene
        self.settings = settings
        # a library given is shared (the viewer's, across its reloads) and its owner's; one made here is this Frame's
        self._own_shaders = shaders is None
        self.shaders = shaders or ShaderLibrary(ctx)
        self._shader_user = object()  # (the programs its passes ask for are this Frame's: ShaderLibrary.using)
        self.gpu = self.black = self.white = None  # (made below, where a failure releases what was made)
        self.tex: dict[str, moderngl.Texture] = {}
        self.time = 0.0
        self.frame_index = 0
        self.timing = False
        self.timings: dict[str, float] = {}
        self.counters: dict[str, int] = {}
        self.camera = scene.camera
        self._dome_key, self._dome = object(), []
        # per-sample variations for averaged frames (capture --samples, the viewer's refinement):
        # a sub-pixel offset of the projection (pixels, x right, y up), a turn of the dome lights'
        # lattice about +Y (radians) and an offset added to the VPL seed
        self.jitter = (0.0, 0.0)
        self.dome_phi = 0.0
        self.vpl_seed_offset = 0
        self._area_key, self._area = None, []  # area-light samples, for settings.area_lights
        self._hemicubes: dict = {}  # (sample's key, cutoff, bounds) -> its hemicube's axes and matrices
        self.spots: list = []  # this frame's spots (_lights)
        self._faces = [f for p in scene.points for f in point_light_faces(p)]  # point lights' cube faces
        self.passes: OrderedDict = OrderedDict()
        self.unfinished_pass = None  # a pass being made (Pass.__init__)
        self._plan = None  # this frame's LightPlan (light_plan)
        self.size = None
        try:
            self.gpu = GpuScene(ctx, scene)
            self.black = ctx.texture((1, 1), 4, np.zeros(4, np.float32).tobytes(), dtype="f4")
            self.white = ctx.texture((1, 1), 4, np.ones(4, np.float32).tobytes(), dtype="f4")
            with self.using_shaders():
                self._build_passes()
            self.resize(settings.width, settings.height)
        except BaseException:  # a shader that does not compile, out of memory: free what was made
            self.release()
            raise

    # -- setup -------------------------------------------------------------------------------
    def _build_passes(self):
        for cls in (GBufferPass, ShadowPass, RsmPass, VplPass, LightCullPass, DirectPass, DiscontinuityPass, GatherPass, BlockShadingPass,
                    ObscurancePass, CompositePass, TonemapPass):
            p = cls(self)
            self.passes[p.name] = p
            self.unfinished_pass = None

    def resize(self, width: int, height: int) -> None:
        if self.size == (width, height):
            return
        if self.size is not None:  # (what came before, not this Frame's; a first one checks its making too)
            self.ctx.error
        self.size = (width, height)
        with self.using_shaders():
            for p in self.passes.values():
                p.resize(width, height)
        # (a framebuffer or texture GL refused here was cleared unsaid by the next render's start)
        self._check_gl("while the frame was made or resized")

    def using_shaders(self):
        """The programs asked for inside (its passes', a pass run from outside render()) are this
        Frame's: its library keeps them while the Frame is not released (ShaderLibrary.using)."""
        return self.shaders.using(self._shader_user)

    def update(self, settings: Settings) -> None:
        """New settings take effect on the next render()."""
        settings.validate()
        self.settings = settings
        self.resize(settings.width, settings.height)

    # -- per-frame state ---------------------------------------------------------------------
    def _lights(self):
        s, sc = self.settings, self.scene
        self.has_sun = sc.sun is not None and np.any(sc.sun.irradiance > 0)
        lights = [sc.sun] if self.has_sun else []
        lights += self._dome_lights()
        self.dir_lights = lights
        self.spots = [sp.at_time(self.time) for sp in sc.spots] + self._faces + self._area_lights()
        bounds = self.gpu.bounds
        mats, width = directional_light_matrices([L.direction for L in lights], bounds)
        self.light_matrices = list(mats)
        self.light_footprints = [width] * len(lights)
        self.light_keys = [_light_key(L) for L in lights]
        self.spot_matrices = list(spot_light_matrices([sp.position for sp in self.spots], [sp.direction for sp in self.spots],
                                                      [sp.cutoff_deg for sp in self.spots], bounds))
        self.spot_keys = [_spot_key(sp) for sp in self.spots]
        # the RSM tiles: one per directional light and per spot, and a hemicube for a cone wider
        # than one map holds and for an area light's sample, whose cosine lobe reaches 90 degrees
        # (one 170-degree map gave the rim past 85 degrees no VPLs: 0.62% of a sample's power, 12%
        # at rsm_size 16). A hemicube takes 3 tiles: its top face, then its side faces' upper halves
        # (their lower halves look behind the emitter, where neither a lobe nor a cone under 90
        # degrees sends light) two to a tile; 5 whole faces were 5 tiles, 40% of them black.
        # Each: (light index, directional lights then spots; its cutoff; its parts, each (the
        # hemicube face or -1, the map's axis, its matrix, None for the whole tile or 0 / 1 for its
        # lower / upper half)); rsm_lights: each tile's light, the pool's budget counts them
        self.rsm_tiles = [(i, 0.0, [(-1, np.asarray(L.direction, np.float64), m, None)])
                          for i, (L, m) in enumerate(zip(lights, self.light_matrices))]
        self.rsm_keys = list(self.light_keys)
        # a point light's cube faces: 90-degree RSM maps (HEMICUBE_RSM_CUTOFF_DEG), so the boundaries
        # of the directions each face owns lie on texel edges (their shadows' 92-degree maps cut
        # through texels: the RSM flux of a sphere round a point light 4.0% high at rsm_size 16,
        # 3.2% low at 32, 0.35% high at 64 and 128)
        faces = [j for j, sp in enumerate(self.spots) if sp.face]
        face_rsm = dict(zip(faces, spot_light_matrices([self.spots[j].position for j in faces],
                                                       [self.spots[j].direction for j in faces],
                                                       [HEMICUBE_RSM_CUTOFF_DEG] * len(faces), bounds))) if faces else {}
        for j, sp in enumerate(self.spots):
            light = len(lights) + j
            if hemicube_maps(sp):
                axes, cube = self._hemicube(sp, self.spot_keys[j], bounds, HEMICUBE_RSM_CUTOFF_DEG, sides_up_normal=True)
                parts = [[(0, axes[0], cube[0], None)]]
                parts += [[(face, axes[face], upper_half(cube[face]), half) for half, face in enumerate(pair)]
                          for pair in ((1, 2), (3, 4))]
                self.rsm_tiles += [(light, HEMICUBE_RSM_CUTOFF_DEG, p) for p in parts]
                self.rsm_keys += [self.spot_keys[j] + (t,) for t in range(len(parts))]
            else:
                cutoff = HEMICUBE_RSM_CUTOFF_DEG if sp.face else sp.cutoff_deg
                self.rsm_tiles.append((light, cutoff, [(-1, np.asarray(sp.direction, np.float64),
                                                        face_rsm.get(j, self.spot_matrices[j]), None)]))
                self.rsm_keys.append(self.spot_keys[j])
        # each spot's light for the budgets: a point light's 6 faces are one light (its first
        # face's index), so that they re-render in one frame, as an area sample's tiles do
        n_spots = len(sc.spots)  # (self.spots: the scene's spots, the point lights' faces, the area samples)
        per = len(CUBE_AXES)  # (point_light_faces: a face per cube axis)
        self.spot_owner = [n_spots + (j - n_spots) // per * per if n_spots <= j < n_spots + len(self._faces) else j
                           for j in range(len(self.spots))]
        self.rsm_lights = [t[0] if t[0] < len(lights) else len(lights) + self.spot_owner[t[0] - len(lights)]
                           for t in self.rsm_tiles]
        # the shadow-mapped lights: every directional light (the shadow atlas), then the spots
        # that cast shadows (the spot atlas): one perspective map each, five for an area-light
        # sample (a hemicube: its 180 degrees in one map would give texels of over a degree)
        self.shadow_keys = self.light_keys
        self.shadow_matrices = self.light_matrices
        self.shadow_spots = [i for i, sp in enumerate(self.spots) if sp.shadows or s.spot_shadows]
        self.spot_shadow_first, self.spot_shadow_axes = [], []
        keys, mats = [], []
        for i in self.shadow_spots:
            sp = self.spots[i]
            self.spot_shadow_first.append(len(keys))
            if hemicube_maps(sp):
                axes, cube = self._hemicube(sp, self.spot_keys[i], bounds)
                keys += [self.spot_keys[i] + (face,) for face in range(len(axes))]
                mats += cube
                self.spot_shadow_axes += axes
            else:
                keys.append(self.spot_keys[i])
                mats.append(self.spot_matrices[i])
                self.spot_shadow_axes.append(np.asarray(sp.direction, np.float64))
        self.spot_shadow_keys, self.spot_shadow_matrices = keys, mats
        # each map's light, numbered as rsm_lights (the directional lights, then the spots'
        # owners after them): the frame's LightPlan counts them, one light for all its maps
        self.shadow_lights = list(range(len(lights)))
        self.spot_shadow_lights = [len(lights) + self.spot_owner[i] for i, first, end, _ in self.spot_shadow_maps()
                                   for _ in range(first, end)]

    def spot_shadow_maps(self) -> list[tuple[int, int, int, float]]:
        """(spot index, first map, end map, soft radius) of each shadowed spot: its maps in the spot
        atlas, [first, end), and the radius (m) its shadow is soft over (0: hard, also with
        `soft_area_shadows` off or no direct light)."""
        s = self.settings
        ends = self.spot_shadow_first[1:] + [len(self.spot_shadow_keys)]
        return [(i, first, end, self.spots[i].radius if s.soft_area_shadows and s.direct else 0.0)
                for i, first, end in zip(self.shadow_spots, self.spot_shadow_first, ends)]

    def _hemicube(self, sp, key, bounds, cutoff=HEMICUBE_CUTOFF_DEG, sides_up_normal=False) -> tuple[list, list]:
        """An area-light sample's (or a wide cone's) 5 hemicube axes and map matrices, maps of
        spot_map_fov_deg(cutoff) (made once per sample, bounds and cutoff: ~0.3 ms of numpy a
        sample, every frame otherwise). sides_up_normal: the side faces' maps have the emitter's
        normal as their up (their upper halves the directions in front of it; the RSM's)."""
        k = (key, cutoff, tuple(np.concatenate(bounds).round(9)), sides_up_normal)
        if k not in self._hemicubes:
            axes = hemicube_axes(sp.direction)
            # each map's edges along the frame (its up the frame axis nearest +Y's, +Z's when
            # vertical): a face's directions (direct.frag spot_map) are then the square of its 90
            # degrees in its 92-degree map; rolled, a tilted emitter's corners lay outside it
            ups = [max((s * b for b in axes if abs(b @ a) < 0.5 for s in (1.0, -1.0)), key=lambda u: float(u @ lu))
                   for a, lu in zip(axes, _light_up(np.array(axes)))]
            if sides_up_normal:
                ups[1:] = [axes[0]] * 4
            self._hemicubes[k] = axes, list(spot_light_matrices([sp.position] * len(axes), axes, cutoff, bounds, ups))
            # another K or new bounds: drop the old ones (past what a frame uses, two per spot: a
            # wide cone's RSM and shadow hemicubes; under that, 509 wide spots made theirs anew
            # every frame, dropped each time)
            if len(self._hemicubes) > 4 * MAX_AREA_LIGHTS + 2 * len(self.spots):
                self._hemicubes = {k: self._hemicubes[k]}
        return self._hemicubes[k]

    def _area_lights(self):
        """The emissive meshes sampled into `area_lights` shadowed cosine spots (computed once per K)."""
        k = self.settings.area_lights
        if self._area_key != k:
            self._area_key, self._area = k, area_light_samples(self.scene.meshes, k)
        return self._area

    def _dome_lights(self):
        """The sky's K dome lights, recomputed only when the sky or K changed (an envmap's
        integration over its pixels is too slow for every frame)."""
        sky, k = self.scene.sky, self.settings.dome_lights
        key = None if sky is None else (
            k, sky.dome_lights, sky.hemisphere, sky.intensity, id(sky.envmap),
            None if sky.radiance is None else tuple(np.asarray(sky.radiance, np.float64)), self.dome_phi)
        if key != self._dome_key:
            self._dome_key, self._dome = key, dome_lights(sky, k, self.dome_phi)
        return self._dome

    def set_sun(self, sun) -> None:
        """A new sun (a DirectionalLight, or None) for the next render(); an analytic sky
        (`[sky] model`) is made again for its direction, background included."""
        self.scene.sun = sun
        sky = self.scene.sky
        if sky is None or sky.model is None or sun is None or sun.direction[1] <= 0.0:
            return
        from .sky_model import preetham_envmap

        env = preetham_envmap(sun.direction, sky.turbidity, sky.envmap.shape[0])
        self.scene.sky = dataclasses.replace(sky, envmap=env)
        self.passes["composite"].set_envmap(env)

    @property
    def ao_radius(self) -> float:
        """The obscurance radius (m) in use: the setting, else the scene's [ao] radius, else the default."""
        if self.settings.ao_radius is not None:
            return float(self.settings.ao_radius)
        return float(self.scene.ao_radius if self.scene.ao_radius is not None else DEFAULT_AO_RADIUS)

    @property
    def gather_points(self) -> int:
        """Points per invocation of the VPL and dome-light gathers (include/vpl_gather.glsl): the
        setting, else 8 on llvmpipe (it loads each light record per lane, so one load serves 8
        points: the gather is ~4x faster) and 1 on a GPU (which loads a uniform index once)."""
        if self.settings.gather_points is not None:
            return int(self.settings.gather_points)
        return 8 if "llvmpipe" in self.ctx.info.get("GL_RENDERER", "") else 1

    def view_for(self, camera=None) -> View:
        cam = camera or self.camera
        w, h = self.size
        return View(cam.position, cam.target, cam.up, cam.fov_y, w / h, self.gpu.bounds,
                    jitter_ndc=(2.0 * self.jitter[0] / w, 2.0 * self.jitter[1] / h))

    def render(self, camera=None, time_s: float | None = None) -> None:
        """Run every pass once. camera: a scene Camera (default: the scene's). time_s: light animation."""
        if time_s is not None:
            self.time = time_s
        self.view = self.view_for(camera)
        self._lights()
        self.timings = {}
        self.counters = {}
        self._plan = None  # (light_plan: made by the first pass that asks)
        self.ctx.error  # (clears what came before the frame)
        with self.using_shaders():
            for name, p in self.passes.items():
                t0 = time.perf_counter()
                p.execute()
                if self.timing:
                    self.ctx.finish()
                    self.timings[name] = time.perf_counter() - t0
        self._check_gl("during the frame")
        self.frame_index += 1

    def light_plan(self) -> LightPlan:
        """This frame's one plan of the lights whose maps re-render (app/pool.py), for the RSM
        atlas and both shadow atlases together: made when a pass first asks, from every pass's
        pools (`pool_uses`, which also makes their storage), so that which of them runs first
        does not change it. Counts the lights re-rendered (any map) and those left stale."""
        if self._plan is None:
            uses = [u for p in self.passes.values() if hasattr(p, "pool_uses") for u in p.pool_uses()]
            s = self.settings
            self._plan = LightPlan(uses, s.rsm_budget, s.rsm_cache, self.frame_index)
            self.counters["lights_rendered"] = len(self._plan.rendered)
            self.counters["stale_lights"] = self._plan.stale_lights
        return self._plan

    @property
    def settling_frames(self) -> int:
        """Frames a fresh Frame renders that do one-off work (its lights and geometry still): the
        first (every light map; on llvmpipe each program's first draw compiles it), and where a
        spot's shadow is soft also the second, which makes the depth ranges of the maps the
        first rendered (passes.shadow.DepthRanges: made the frame after their maps, so that a
        frame rendered once does not pay for them). Known after the first render()."""
        return 2 if self.passes["shadow"].ranges is not None else 1

    @property
    def stale_maps(self) -> int:
        """Light maps (shadow maps, RSMs) the last render() used stale: changed, but over the
        buffer pool's per-frame budget (`rsm_budget`), re-rendered in the next frames. While it is
        above 0 the frame is not yet that of a fresh Frame with the same lights and settings."""
        shadow, rsm = self.passes["shadow"], self.passes["rsm"]
        return shadow.dir.pool.stale + shadow.spot.pool.stale + rsm.pool.stale

    def _check_gl(self, when: str) -> None:
        """glGetError, said once a Frame (the viewer renders it on and on) as a GLErrorWarning."""
        self._gl_error_said = say_gl_error(self.ctx, when, self._gl_error_said)

    def indirect_texture(self) -> moderngl.Texture:
        """The indirect irradiance the composite uses (black when indirect light is off)."""
        return self.tex.get("e_indirect", self.black) if self.settings.indirect else self.black

    def unwritten(self) -> dict[str, str]:
        """frame.tex names the last render() did not write (a pass its settings turned off: the
        texels are an earlier frame's), each with why."""
        out: dict[str, str] = {}
        for p in self.passes.values():
            out.update(p.unwritten())
        return out

    def composite_stand_ins(self) -> dict[str, moderngl.Texture]:
        """The buffers as the composite takes them: a 1 x 1 black or white stand-in for one that is
        off (the composite's program leaves that term out, the same radiance)."""
        return {"e_indirect": self.indirect_texture(), "obscurance_final": self.obscurance_texture()}

    def obscurance_texture(self) -> moderngl.Texture:
        """The ambient-obscurance factor the composite uses (1 when off)."""
        return self.tex.get("obscurance_final", self.white) if (self.settings.ao and self.settings.indirect) else self.white

    # -- read back ---------------------------------------------------------------------------
    def read(self, name: str, components: int | None = None) -> np.ndarray:
        """A texture as a numpy array (H, W, C), top row first, float32 (or uint8 for 8-bit)."""
        tex = self.tex[name]
        return read_texture(tex, components)

    def hdr(self) -> np.ndarray:
        """The linear radiance (H, W, 3) float32, top row first."""
        return np.ascontiguousarray(self.read("radiance")[..., :3])

    def image(self) -> np.ndarray:
        """The display image (H, W, 3) uint8, sRGB, top row first."""
        return np.ascontiguousarray(self.read("display")[..., :3])

    def release(self) -> None:
        if self.unfinished_pass is not None:  # (its own release() would look for what it did not make yet)
            Pass.release(self.unfinished_pass)
            self.unfinished_pass = None
        for p in reversed(list(self.passes.values())):
            p.release()
        self.passes.clear()
        for o in (self.gpu, self.black, self.white):
            if o is not None:
                o.release()
        if self._own_shaders:
            self.shaders.release()
        else:  # (a shared library's programs superseded by a shader edit, no other Frame's, go with it)
            self.shaders.let_go(self._shader_user)


def upper_half(m: np.ndarray) -> np.ndarray:
    """A view-projection whose clip space holds only the upper half of m's (NDC y from 0 to 1 of
    m's, stretched over -1..1): its map is half as tall, its texels the same directions."""
    half = np.eye(4)
    half[1, 1], half[1, 3] = 2.0, -1.0  # y' = 2 y - w
    return half @ np.asarray(m, np.float64)


def read_texture(tex: moderngl.Texture, components: int | None = None) -> np.ndarray:
    dtype = {"f1": np.uint8, "f2": np.float16, "f4": np.float32, "u4": np.uint32, "i4": np.int32}[tex.dtype]
    comps = tex.components
    w, h = tex.size
    arr = np.frombuffer(tex.read(), dtype).reshape(h, w, comps)[::-1]
    if dtype == np.float16:
        arr = arr.astype(np.float32)
    if components is not None:
        arr = arr[..., :components]
    return np.ascontiguousarray(arr)
