"""Shared fixtures: one EGL context per test session, scene builders, image-failure output."""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import numpy as np
import pytest

from app.context import create_context
from app.frame import Frame
from app.scene import load_scene
from app.settings import Settings

DATA = Path(__file__).parent / "data"
OUT = Path(__file__).resolve().parent.parent / "test-output"


def pytest_addoption(parser):
    parser.addoption("--update-golden", action="store_true", help="rewrite the golden images")


@pytest.fixture(scope="session")
def ctx():
    c = create_context()
    yield c
    c.release()


@pytest.fixture(autouse=True)
def no_released_framebuffer_bound(request):
    """A test of the shared context must not leave a released framebuffer bound (one drawn into,
    then released as it was, not through app.passes.base.release_gl): moderngl binds it again
    after making the next framebuffer, GL_INVALID_OPERATION, and the next test's Frame failed
    with a GLErrorWarning while it was made. Fails the test that left it (and binds framebuffer 0,
    so the tests after it are not blamed)."""
    yield
    if "ctx" not in request.fixturenames:
        return
    c = request.getfixturevalue("ctx")
    bound = c.fbo
    if bound is not None and type(bound.mglo).__name__ == "InvalidObject":
        c.detect_framebuffer(0).use()
        pytest.fail("the test left a released framebuffer bound (release it through release_gl)")


@pytest.fixture
def render(ctx):
    """render(scene_or_path, **settings) -> Frame (rendered once); frames are released after the test."""
    made = []

    def _render(scene, frames: int = 1, **kw):
        if isinstance(scene, (str, Path)):
            scene = load_scene(scene)
        base = dict(width=128, height=96)
        base.update(kw)
        f = Frame(ctx, scene, Settings(**base))
        made.append(f)
        for _ in range(frames):
            f.render()
        return f

    yield _render
    for f in made:
        f.release()


# A camera 6 m straight above the origin, looking down (image right = +x, image up = -z).
TOP_DOWN_CAMERA = """
[camera]
position = [0.0, 6.0, 0.001]
target = [0.0, 0.0, 0.0]
up = [0.0, 0.0, -1.0]
fov_y = 40.0
"""

# That camera over a 30 m grey plane lit by a sun: the base of several image tests.
TOP_DOWN = """
name = "top"
""" + TOP_DOWN_CAMERA + """[[mesh]]
primitive = "plane"
size = [30.0, 30.0]
albedo = [0.5, 0.5, 0.5]
[sun]
direction = [0.2, 1.0, 0.1]
irradiance = [2.0, 2.0, 2.0]
"""


# An 8 x 8 m floor of albedo 0.6 at y = 0, as a scene file's [[mesh]] entry.
# a grey 4 m plane with a red 0.8 m box on it, a sun and a 4-light sky (no camera, no name)
PLANE_AND_BOX = """\
[[mesh]]
primitive = "plane"
size = [4.0, 4.0]
albedo = [0.7, 0.7, 0.7]
[[mesh]]
primitive = "box"
size = [0.8, 0.8, 0.8]
translate = [0.0, 0.4, 0.0]
albedo = [0.8, 0.3, 0.2]
[sun]
direction = [0.4, 1.0, 0.3]
irradiance = [3.0, 3.0, 3.0]
[sky]
radiance = [0.1, 0.12, 0.15]
dome_lights = 4
"""

FLOOR = """
[[mesh]]
primitive = "plane"
size = [8.0, 8.0]
albedo = [0.6, 0.6, 0.6]
"""


def floor_under_camera(name: str, cam_h: float = 6.0, rho: float = 0.6, size: float = 8.0, fov: float = 50.0) -> str:
    """Scene TOML: a camera cam_h m straight above a size x size m floor of albedo rho (fov in degrees)."""
    return textwrap.dedent(f"""
    name = "{name}"
    [camera]
    position = [0.0, {cam_h}, 0.001]
    target = [0.0, 0.0, 0.0]
    up = [0.0, 0.0, -1.0]
    fov_y = {fov}
    [[mesh]]
    primitive = "plane"
    size = [{size}, {size}]
    albedo = [{rho}, {rho}, {rho}]
    """)


def quad_glb(path: Path, half: float, material=None, image=None, uv_scale: float = 1.0, uv=None) -> Path:
    """A square 2 half wide at y = 0 facing +Y as GLB, its uvs (0, 0) .. (1, 1) x uv_scale with u
    along +x and v (OpenGL) along -z; textured by a trimesh material, or by an image alone."""
    import numpy as np
    import trimesh

    v = np.array([[-half, 0, half], [half, 0, half], [half, 0, -half], [-half, 0, -half]], float)
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float) * uv_scale if uv is None else uv
    visual = trimesh.visual.TextureVisuals(uv=uv, material=material, image=image)
    trimesh.Trimesh(v, np.array([[0, 1, 2], [0, 2, 3]]), vertex_normals=np.tile([0.0, 1.0, 0.0], (4, 1)),
                    visual=visual, process=False).export(path)
    return Path(path)


class Gltf:
    """A small glTF file built in memory: its data in one buffer (embedded, or a file beside it)."""

    def __init__(self):
        self.buf = bytearray()
        self.doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": []}], "nodes": [], "meshes": [],
                    "accessors": [], "bufferViews": []}

    def view(self, a) -> int:
        a = np.ascontiguousarray(a)
        while len(self.buf) % 4:
            self.buf.append(0)
        self.doc["bufferViews"].append({"buffer": 0, "byteOffset": len(self.buf), "byteLength": a.nbytes})
        self.buf += a.tobytes()
        return len(self.doc["bufferViews"]) - 1

    def accessor(self, a, **kw) -> int:
        a = np.asarray(a)
        kind = "SCALAR" if a.ndim == 1 else f"VEC{a.shape[1]}"
        acc = {"bufferView": self.view(a), "componentType": {"f": 5126, "u": 5125}[a.dtype.kind], "count": len(a),
               "type": kind}
        if kind == "VEC3" and a.dtype.kind == "f":
            acc.update(min=a.min(0).tolist(), max=a.max(0).tolist())
        acc.update(kw)
        self.doc["accessors"].append(acc)
        return len(self.doc["accessors"]) - 1

    def mesh(self, positions, indices=None, mode=None, name="m", **attributes) -> int:
        prim = {"attributes": {"POSITION": self.accessor(np.asarray(positions, np.float32))}}
        for key, a in attributes.items():
            prim["attributes"][key] = self.accessor(np.asarray(a, np.float32))
        if indices is not None:
            prim["indices"] = self.accessor(np.asarray(indices, np.uint32).reshape(-1))
        if mode is not None:
            prim["mode"] = mode
        self.doc["meshes"].append({"name": name, "primitives": [prim]})
        return len(self.doc["meshes"]) - 1

    def node(self, root: bool = True, **node) -> int:
        self.doc["nodes"].append(node)
        if root:
            self.doc["scenes"][0]["nodes"].append(len(self.doc["nodes"]) - 1)
        return len(self.doc["nodes"]) - 1

    def save(self, path: Path, buffer_uri: str | None = None) -> Path:
        """Write the .gltf; its buffer as a data: URI, or as the file `buffer_uri` (percent-decoded) beside it."""
        import base64
        import json
        from urllib.parse import unquote

        if buffer_uri is None:
            uri = "data:application/octet-stream;base64," + base64.b64encode(bytes(self.buf)).decode()
        else:
            uri = buffer_uri
            (path.parent / unquote(buffer_uri)).parent.mkdir(parents=True, exist_ok=True)
            (path.parent / unquote(buffer_uri)).write_bytes(bytes(self.buf))
        self.doc["buffers"] = [{"byteLength": len(self.buf), "uri": uri}]
        path.write_text(json.dumps(self.doc))
        return path


def edit_glb_json(src: Path, dst: Path, change) -> Path:
    """Copy the GLB `src` to `dst` with change(doc) applied to its JSON chunk (for the glTF
    extensions trimesh neither writes nor reads)."""
    import json
    import struct

    from app.gltf import glb_with_json

    b = Path(src).read_bytes()
    n = struct.unpack("<I", b[12:16])[0]
    doc = json.loads(b[20:20 + n])
    change(doc)
    Path(dst).write_bytes(glb_with_json(b, doc))
    return Path(dst)


def camera_toml(position, target, fov_y: float, up=None) -> str:
    """A scene file's [camera] table."""
    rows = [f"position = {[float(v) for v in position]}", f"target = {[float(v) for v in target]}"]
    if up is not None:
        rows.append(f"up = {[float(v) for v in up]}")
    return "[camera]\n" + "\n".join(rows) + f"\nfov_y = {float(fov_y)}\n"


def write_scene(tmp_path: Path, body: str, name: str = "scene.toml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(body))
    return p


def in_sphere(tmp_path, rho, light: str):
    """A scene of `light` (its TOML table) inside a sphere of radius 3 m and albedo rho, the camera
    inside too."""
    return write_scene(tmp_path, f"""
    name = "inside"
    [camera]
    position = [0.0, 0.0, 1.0]
    target = [0.0, 0.0, 0.0]
    [[mesh]]
    primitive = "sphere"
    radius = 3.0
    albedo = [{rho}, {rho}, {rho}]
    {light}
    """)


def one_mesh_scene(tmp_path: Path, mesh: str, sun=(0.0, 1.0, 0.0), camera: str = "", name: str = "scene.toml") -> Path:
    """A scene file of one primitive (`mesh`: the [[mesh]] table's lines) under a sun of
    irradiance 1 W/m^2 from `sun`, seen from the scene's default camera or `camera` (camera_toml)."""
    return write_scene(tmp_path, f'name = "{Path(name).stem}"\n{camera}[[mesh]]\n{textwrap.dedent(mesh).strip()}\n'
                                 f"[sun]\ndirection = {[float(v) for v in sun]}\nirradiance = [1.0, 1.0, 1.0]\n", name)


def sun_dir(elevation_deg: float, azimuth_deg: float = 0.0) -> list[float]:
    e, a = math.radians(elevation_deg), math.radians(azimuth_deg)
    return [math.cos(e) * math.cos(a), math.sin(e), math.cos(e) * math.sin(a)]


def vpl_sum(x, n, vpls, eps, area_clamp):
    """The VPL sum (include/vpl_gather.glsl) at points x (m, 3) with normals n (n = 0: nothing),
    from a frame's VPL rows (app/passes/vpl.py select_vpls): (m, 3) float64 irradiance."""
    from app.passes.vpl import transfer

    clamp = np.maximum(eps, area_clamp * vpls[:, 3].astype(np.float64))
    tr = transfer(x[:, None, :], n[:, None, :], vpls[None, :, 0:3], vpls[None, :, 4:7], clamp[None, :])
    return tr @ vpls[:, 8:11].astype(np.float64)


def save_failure(name: str, **images):
    """Write images (HDR arrays or uint8) under test-output/ for a failing image test."""
    from app import images as im

    OUT.mkdir(exist_ok=True)
    for key, img in images.items():
        img = np.asarray(img)
        if img.ndim == 2:
            img = im.normalized(img)
        elif img.dtype != np.uint8:
            img = im.display(img)
        im.write_png(OUT / f"{name}.{key}.png", img)


def sources_matching(pattern) -> list[str]:
    """The renderer's source files (its code, shaders and scripts under app/, shaders/, bench/,
    tools/ and docs/) in which the compiled regex pattern matches, relative to the repository."""
    from app import ROOT

    return [str(p.relative_to(ROOT)) for d in ("app", "shaders", "bench", "tools", "docs") for p in sorted((ROOT / d).rglob("*"))
            if p.is_file() and p.suffix in (".py", ".glsl", ".frag", ".vert", ".comp") and pattern.search(p.read_text())]


def load_with_warnings(path):
    """load_scene(path) and the messages of every warning it gave."""
    import warnings

    from app.scene import load_scene

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scene = load_scene(path)
    return scene, [str(w.message) for w in caught]


def premultiplied_grey_tiff(path, grey: int, alpha: int) -> None:
    """A TIFF of grey + associated (premultiplied) alpha, which PIL opens as mode La (PIL writes LA
    as unassociated alpha: its ExtraSamples tag is set to 1 here)."""
    import io

    from PIL import Image

    buf = io.BytesIO()
    Image.new("LA", (4, 2), (grey, alpha)).save(buf, format="TIFF")
    entry = (338).to_bytes(2, "little") + b"\x03\x00\x01\x00\x00\x00"  # ExtraSamples, SHORT, 1 value
    data = buf.getvalue()
    assert data.count(entry + b"\x02\x00") == 1
    Path(path).write_bytes(data.replace(entry + b"\x02\x00", entry + b"\x01\x00"))
    with Image.open(path) as im:
        assert im.mode == "La"


def pool_slots(f) -> dict:
    """Each light's slots in the buffer pools after f's last render: {light: {"rsm" / "shadow":
    [its Slots there]}} (app/pool.py: every pool numbers a light alike, Frame.rsm_lights,
    shadow_lights, spot_shadow_lights)."""
    shadow, rsm = f.passes["shadow"], f.passes["rsm"]
    out: dict = {}
    for kind, pool, lights in (("shadow", shadow.dir.pool, f.shadow_lights), ("shadow", shadow.spot.pool, f.spot_shadow_lights),
                               ("rsm", rsm.pool, f.rsm_lights)):
        for slot, light in zip(pool.slots, lights):
            out.setdefault(light, {}).setdefault(kind, []).append(slot)
    return out


def assert_one_state_a_light(f, when=None) -> None:
    """No light's maps are of two of its states: its slots, RSM tiles and shadow maps alike, saw
    one geometry version, and its RSM tiles were rendered for the light states its shadow maps
    were (a slot's key less a hemicube tile's or face's index: the light's key)."""
    n_dir = len(f.dir_lights)
    for light, kinds in pool_slots(f).items():
        n = len((f.light_keys if light < n_dir else f.spot_keys)[0])
        states = {kind: {(s.key[:n], s.geometry[0]) for s in slots} for kind, slots in kinds.items()}
        assert len({g for st in states.values() for _, g in st}) == 1, (when, light, states)
        assert len(set(map(frozenset, states.values()))) == 1, (when, light, states)
