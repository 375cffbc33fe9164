"""Meshes from real tools load and render: the McGuire Cornell box (OBJ+MTL) and Embree's (no MTL)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from app.scene import load_scene
from conftest import DATA, load_with_warnings, quad_glb, write_scene


def test_cornell_original_materials_are_linear_kd():
    scene = load_scene(DATA / "cornell-original" / "CornellBox-Original.obj")
    by_name = {m.name: m for m in scene.meshes}
    # MTL Kd 0.63 0.065 0.05 is linear: trimesh's x255 undone, not sRGB-decoded (0.35 would be wrong)
    assert np.allclose(by_name["leftWall"].albedo, [0.63, 0.065, 0.05], atol=0.004)
    assert np.allclose(by_name["rightWall"].albedo, [0.14, 0.45, 0.09], atol=0.004)
    # tab-separated vertices and relative indices resolve to the real 2 m box
    lo, hi = scene.bounds
    assert np.allclose(lo, [-1.02, 0.0, -1.04], atol=0.01) and np.allclose(hi, [1.0, 1.99, 0.99], atol=0.01)


def test_cornell_original_renders_red_wall_red(render):
    f = render(DATA / "cornell-original" / "CornellBox-Original.obj", width=160, height=120, indirect=False, ao=False)
    alb = f.read("gbuf_albedo")[..., :3]
    hdr = f.hdr()
    red_wall = (np.abs(alb - [0.63, 0.065, 0.05]).max(axis=2) < 0.01)
    assert red_wall.sum() > 100
    px = hdr[red_wall]
    assert np.all(np.isfinite(hdr))
    assert np.median(px[:, 0] / np.maximum(px[:, 1], 1e-9)) > 3.0, "red wall radiance is red-dominant"


def test_cornell_embree_missing_mtl_warns_and_renders(render):
    path = DATA / "cornell-embree" / "cornell_box.obj"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scene = load_scene(path)
    assert any("cornell_box.mtl" in str(w.message) for w in caught)
    assert all(np.allclose(m.albedo, 0.8) for m in scene.meshes)
    lo, hi = scene.bounds
    assert hi.max() > 500  # millimetres, kept as given
    f = render(scene, width=128, height=96, indirect=False, ao=False)
    hdr = f.hdr()
    cover = f.read("gbuf_position")[..., 3] > 0
    assert cover.mean() > 0.2 and np.all(np.isfinite(hdr)) and hdr[cover].mean() > 0


def test_an_obj_without_its_mtl_names_its_parts_by_their_usemtl_names(tmp_path):
    """The Embree box's MTL is missing, so trimesh, which names parts by material only where the
    libraries give it two or more, called its red wall 'floor', the green wall 'floor_1', the
    light 'floor_2' and everything white 'floor_3' (`radiance info`, the messages). Each part is
    named by its usemtl name now; faces before any usemtl keep trimesh's name."""
    scene, _ = load_with_warnings(DATA / "cornell-embree" / "cornell_box.obj")
    parts = {m.name: m for m in scene.meshes}
    assert sorted(parts) == ["green", "light", "red", "white"]
    assert parts["red"].positions[:, 0].min() >= 549.0 and np.allclose(parts["green"].positions[:, 0], 0.0)
    assert np.allclose(parts["light"].positions[:, 1], 548.0) and len(parts["white"].positions) == 60
    named = load_scene(DATA / "cornell-original" / "CornellBox-Original.obj")  # (its MTL there: as before)
    assert [m.name for m in named.meshes] == ["light", "tallBox", "shortBox", "leftWall", "rightWall", "ceiling",
                                              "floor"]
    (tmp_path / "t.obj").write_text("mtllib missing.mtl\no first\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
                                    "f 1 2 3\nusemtl a\nf 1 2 4\nusemtl b\nf 1 3 4\n")
    names = [m.name for m in load_with_warnings(tmp_path / "t.obj")[0].meshes]
    assert sorted(names)[:2] == ["a", "b"] and len(set(names)) == 3


def _checker_plane(path, n=256, check=16, repeat=4.0):
    """A 20 x 20 m plane (normal +Y) as GLB whose texture is a fine black/white checker, repeated."""
    from PIL import Image

    y, x = np.mgrid[0:n, 0:n] // check
    tex = np.where(((x + y) % 2 == 0)[..., None], 255, 0).astype(np.uint8).repeat(3, axis=2)
    quad_glb(path, 10.0, image=Image.fromarray(tex), uv_scale=repeat)


def test_anisotropy_keeps_a_grazing_texture_sharp(tmp_path, render):
    """At a grazing angle trilinear filtering (anisotropy 1) blurs a fine checker to grey; 16
    anisotropic samples keep its contrast; the setting takes effect on a frame already made."""
    _checker_plane(tmp_path / "checker.glb")
    path = write_scene(tmp_path, """
    name = "grazing"
    [camera]
    position = [0.0, 0.6, 9.0]
    target = [0.0, 0.0, 0.0]
    fov_y = 40.0
    [[mesh]]
    file = "checker.glb"
    [sky]
    radiance = [0.5, 0.5, 0.5]
    dome_lights = 8
    """)
    from app.settings import Settings

    f = render(path, indirect=False, ao=False, anisotropy=1, exposure=0.0, tone_map="linear", width=160, height=120)
    far = lambda fr: fr.hdr()[56:62, 20:140].mean(axis=2)  # a band of the plane far away
    blurred = far(f).std()
    f.update(Settings(**{**f.settings.as_dict(), "anisotropy": 16}))
    f.render()
    sharp = far(f).std()
    assert sharp > 3 * blurred + 0.003, (blurred, sharp)


def test_a_gltf_camera_is_the_bare_files_camera(tmp_path):
    """A bare glTF with a camera node (Blender exports the scene camera) is seen through it."""
    import trimesh

    s = trimesh.Scene(trimesh.creation.box())
    s.set_camera(angles=(0.3, 0.2, 0.0), distance=5.0, fov=(60.0, 45.0))
    want = np.asarray(s.camera_transform, np.float64)
    s.export(tmp_path / "cam.glb")
    cam = load_scene(tmp_path / "cam.glb").camera
    assert np.allclose(cam.position, want[:3, 3], atol=1e-5)
    d = (cam.target - cam.position) / np.linalg.norm(cam.target - cam.position)
    assert np.allclose(d, -want[:3, 2], atol=1e-5) and np.allclose(cam.up, want[:3, 1], atol=1e-5)
    assert cam.fov_y == pytest.approx(45.0)
    # without one, the camera frames the bounds
    trimesh.creation.box().export(tmp_path / "plain.glb")
    plain = load_scene(tmp_path / "plain.glb").camera
    assert np.allclose(plain.target, 0.0, atol=1e-6) and not np.allclose(plain.position, cam.position, atol=0.1)


def test_obj_missing_texture_and_undefined_material_warn(tmp_path):
    """trimesh passes over both in silence; the loader names them and renders anyway."""
    (tmp_path / "a.obj").write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\n"
                                    "usemtl nothere\nf 1/1 2/2 3/3\nusemtl tex\nf 1/1 3/3 2/2\n")
    (tmp_path / "m.mtl").write_text("newmtl tex\nKd 0.5 0.5 0.5\nmap_Kd -bm 1 missing.png\n")
    sc, msgs = load_with_warnings(tmp_path / "a.obj")
    assert any("'missing.png' not found" in m and "'tex'" in m for m in msgs), msgs
    assert any("'nothere' not defined" in m for m in msgs), msgs
    assert len(sc.meshes) == 2
