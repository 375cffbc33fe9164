"""Meshes from real tools load and render: the McGuire Cornell box (OBJ+MTL) and Embree's (no MTL)."""

from __future__ import annotations

import warnings

import numpy as np

from app.scene import load_scene
from conftest import DATA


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
