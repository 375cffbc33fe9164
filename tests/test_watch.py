"""The files a scene is made of, and the watcher behind the viewer's reload (no GL here; the
reload itself is tested in the viewer's window worker, tests/test_viewer.py)."""

from __future__ import annotations

import json
import os
from pathlib import Path

from app.watch import FileWatcher, scene_files, stamps

def _names(files, root: Path) -> set[str]:
    return {os.path.relpath(p, root) for p in files}


def test_toml_scene_lists_its_meshes_materials_and_maps(tmp_path):
    (tmp_path / "tex").mkdir()
    for name in ("tex/wood.png", "tex/wood_n.png", "floor.png", "sky.hdr", "box.ply", "room.mtl"):
        (tmp_path / name).write_bytes(b"x")
    (tmp_path / "My Lib.mtl").write_text("newmtl a\nKd 1 1 1\nmap_Kd -s 2 2 1 tex/wood.png\n"
                                         "norm tex/wood_n.png\nmap_Bump tex/missing.png\n")
    (tmp_path / "room.obj").write_text("mtllib My Lib.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n")
    (tmp_path / "scene.toml").write_text(
        '[[mesh]]\nfile = "room.obj"\n[[mesh]]\nfile = "box.ply"\n[[mesh]]\nprimitive = "plane"\n'
        'texture = "floor.png"\n[[mesh]]\nfile = "room.obj"\n[sky]\nenvmap = "sky.hdr"\n')
    files = scene_files(tmp_path / "scene.toml")
    assert files[0] == tmp_path / "scene.toml"
    assert _names(files, tmp_path) == {"scene.toml", "room.obj", "My Lib.mtl", "tex/wood.png", "tex/wood_n.png",
                                      "box.ply", "floor.png", "sky.hdr"}  # once each; the missing map left out
    assert len(files) == 8


def test_gltf_lists_external_buffers_and_images_not_data_uris(tmp_path):
    (tmp_path / "mesh.bin").write_bytes(b"\0" * 12)
    (tmp_path / "base color.png").write_bytes(b"x")
    doc = {"asset": {"version": "2.0"},
           "buffers": [{"uri": "mesh.bin", "byteLength": 12}, {"uri": "data:application/octet-stream;base64,AAAA"}],
           "images": [{"uri": "base%20color.png"}, {"bufferView": 0, "mimeType": "image/png"}]}
    (tmp_path / "m.gltf").write_text(json.dumps(doc))
    assert _names(scene_files(tmp_path / "m.gltf"), tmp_path) == {"m.gltf", "mesh.bin", "base color.png"}
    (tmp_path / "broken.gltf").write_text("{not json")
    assert _names(scene_files(tmp_path / "broken.gltf"), tmp_path) == {"broken.gltf"}


def test_obj_libraries_and_maps_are_the_files_the_loader_reads(tmp_path):
    """`mtllib a.mtl b.mtl` names two libraries, `mtllib mats\\c.mtl` one with a Windows
    separator, a map may be found beside the OBJ rather than its library, and a map's name may
    hold spaces: the loader reads them all so (app/scene.py). The watcher read the mtllib line's
    rest as one file name and its maps beside the library only: here it watched the OBJ alone,
    and an edit of b.mtl (the material the surface uses) did not reload the scene."""
    import warnings

    from app.scene import load_scene

    (tmp_path / "mats").mkdir()
    (tmp_path / "tex").mkdir()
    for name in ("my wood.png", "floor.png", "tex/bump.png"):
        (tmp_path / name).write_bytes(b"x")
    (tmp_path / "a.mtl").write_text("newmtl a\nKd 1 0 0\n")
    (tmp_path / "b.mtl").write_text("newmtl b\nKd 0 1 0\nmap_Ks my wood.png\n")
    (tmp_path / "mats" / "c.mtl").write_text("newmtl c\nKd 0 0 1\nmap_Ks -s 2 2 1 floor.png\nmap_Bump tex\\bump.png\n")
    (tmp_path / "m.obj").write_text("mtllib a.mtl b.mtl\nmtllib mats\\c.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl b\nf 1 2 3\n")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert load_scene(tmp_path / "m.obj").meshes[0].albedo.tolist() == [0.0, 1.0, 0.0]  # b.mtl's, read
    assert _names(scene_files(tmp_path / "m.obj"), tmp_path) == {
        "m.obj", "a.mtl", "b.mtl", os.path.join("mats", "c.mtl"), "my wood.png", "floor.png", os.path.join("tex", "bump.png")}


def test_files_named_but_not_there_are_listed_with_missing(tmp_path):
    """scene_files(missing=True) keeps the files the scene names that are not there (yet): the
    viewer watches them, and a mesh exported after the scene file was saved reloads it."""
    (tmp_path / "box.ply").write_bytes(b"x")
    (tmp_path / "s.toml").write_text('[[mesh]]\nfile = "box.ply"\n[[mesh]]\nfile = "later.ply"\n'
                                     '[[mesh]]\nfile = "m.obj"\n')
    (tmp_path / "m.obj").write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    assert _names(scene_files(tmp_path / "s.toml"), tmp_path) == {"s.toml", "box.ply", "m.obj"}
    files = scene_files(tmp_path / "s.toml", missing=True)
    assert _names(files, tmp_path) == {"s.toml", "box.ply", "later.ply", "m.obj", "m.mtl"}
    clock = _Clock()
    w = FileWatcher(files, interval=0.0, clock=clock)
    assert not w.changed() and not w.changed()
    _touch(tmp_path / "later.ply", "ply", 1000)  # exported now
    assert not w.changed()
    assert w.changed()


def test_watch_since_stamps_taken_before_the_files_were_read(tmp_path):
    """watch(files, since): a file saved again after its stamps were taken (while the scene
    loaded) is a change; watch(files) takes the stamps now."""
    a = tmp_path / "a.toml"
    _touch(a, "one", 1000)
    clock = _Clock()
    w = FileWatcher([a], interval=0.0, clock=clock)
    before = stamps([a])
    _touch(a, "two", 1001)  # saved while it loaded
    w.watch([a], before)
    assert not w.changed()
    assert w.changed()
    w.watch([a])
    assert not w.changed() and not w.changed()


def test_broken_toml_still_lists_itself(tmp_path):
    (tmp_path / "s.toml").write_text("[[mesh]\nfile = ")
    assert scene_files(tmp_path / "s.toml") == [tmp_path / "s.toml"]


class _Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def _touch(p: Path, text: str, t: int) -> None:
    p.write_text(text)
    os.utime(p, ns=(t * 10**9, t * 10**9))


def test_watcher_fires_once_after_a_change_settles(tmp_path):
    a, b = tmp_path / "a.toml", tmp_path / "b.png"
    _touch(a, "one", 1000)
    _touch(b, "img", 1000)
    clock = _Clock()
    w = FileWatcher([a, b], interval=0.5, clock=clock)
    clock.t = 1.0
    assert not w.changed()  # nothing changed
    _touch(a, "two", 1001)
    clock.t = 1.2
    assert not w.changed()  # within the interval: not even looked at
    clock.t = 1.6
    assert not w.changed()  # first seen: wait for it to settle
    _touch(b, "img2", 1002)  # the exporter goes on writing
    clock.t = 2.2
    assert not w.changed()
    clock.t = 2.8
    assert w.changed()  # the same stamps twice: reload once
    clock.t = 3.4
    assert not w.changed()


def test_watcher_sees_a_deleted_and_recreated_file(tmp_path):
    a = tmp_path / "a.toml"
    _touch(a, "one", 1000)
    clock = _Clock()
    w = FileWatcher([a], interval=0.0, clock=clock)
    a.unlink()
    assert not w.changed()
    assert w.changed()  # gone, and settled: the loader will say so
    _touch(a, "one", 1000)  # back again (an editor's save by rename)
    assert not w.changed()
    assert w.changed()
    assert not w.changed()


def test_a_scene_file_with_a_byte_order_mark_or_a_name_too_long_lists_its_files(tmp_path):
    """The loader reads a UTF-8 BOM (Windows editors write one): the watcher too, which saw no
    meshes in such a file; a file name too long for the system raised OSError from is_file (a
    traceback before the loader could say what is wrong)."""
    (tmp_path / "room.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    (tmp_path / "scene.toml").write_bytes(b"\xef\xbb\xbf" + b'[[mesh]]\nfile = "room.obj"\n[[mesh]]\nfile = "'
                                          + b"a" * 300 + b'.obj"\n')
    assert _names(scene_files(tmp_path / "scene.toml"), tmp_path) == {"scene.toml", "room.obj"}


def test_an_obj_the_loader_reads_lists_its_material_files_bom_latin_1_and_cr_line_ends(tmp_path):
    """The loader reads an OBJ or MTL with a byte-order mark, in Latin-1 (Windows tools' accented
    names) or with classic Mac line ends (app.scene.as_utf8); the watcher did not: its mtllib on
    the BOM's line, a Latin-1 name and a CR-ended file's statements were missed, so editing the
    MTL or its texture did not reload."""
    (tmp_path / "caf\u00e9.mtl").write_bytes(b"\xef\xbb\xbfnewmtl m\rmap_Kd t.png\r")
    (tmp_path / "t.png").write_bytes(b"x")
    (tmp_path / "a.obj").write_bytes(b"\xef\xbb\xbfmtllib caf\xe9.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl m\nf 1 2 3\n")
    assert _names(scene_files(tmp_path / "a.obj"), tmp_path) == {"a.obj", "caf\u00e9.mtl", "t.png"}


def test_a_gltfs_images_are_listed_whatever_the_locale(tmp_path):
    """The loader reads a .gltf as UTF-8; the watcher read it in the locale's encoding, so under
    an ASCII locale a non-ASCII name anywhere in it (a material's) left all its files unwatched."""
    import subprocess
    import sys

    (tmp_path / "b.bin").write_bytes(b"\0" * 4)
    (tmp_path / "t.png").write_bytes(b"x")
    doc = {"asset": {"version": "2.0"}, "materials": [{"name": "caf\u00e9"}], "buffers": [{"uri": "b.bin", "byteLength": 4}],
           "images": [{"uri": "t.png"}]}
    (tmp_path / "m.gltf").write_bytes(json.dumps(doc, ensure_ascii=False).encode("utf-8"))
    env = dict(os.environ, LC_ALL="C", LANG="C", PYTHONUTF8="0", PYTHONCOERCECLOCALE="0")
    code = ("import sys; from app.watch import scene_files; "
            "print(sorted(p.name for p in scene_files(sys.argv[1])))")
    got = subprocess.run([sys.executable, "-c", code, str(tmp_path / "m.gltf")], env=env, capture_output=True, text=True,
                         check=True).stdout.strip()
    assert got == "['b.bin', 'm.gltf', 't.png']", got


def test_an_obj_whose_library_is_utf16_still_watches_its_libraries(tmp_path):
    """A material library saved as UTF-16 is an error of the loader (one line); the watcher still
    lists the OBJ's libraries, so that saving the library again as UTF-8 reloads the scene (the
    loader's error escaped the watcher's listing)."""
    (tmp_path / "a.mtl").write_bytes("newmtl a\nKd 1 0 0\nmap_Kd wood.png\n".encode("utf-16"))
    (tmp_path / "b.mtl").write_text("newmtl b\nKd 0 1 0\n")
    (tmp_path / "m.obj").write_text("mtllib b.mtl a.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n")
    assert _names(scene_files(tmp_path / "m.obj"), tmp_path) == {"m.obj", "a.mtl", "b.mtl"}
