"""OBJ / MTL (and PLY) files as the Wavefront specification and real exporters write them, where
trimesh 5.2 reads them otherwise: each case is a small file written here."""

from __future__ import annotations

import numpy as np
import pytest

from app.errors import SceneError
from app.scene import load_scene
from conftest import load_with_warnings


def _area_and_facing(mesh):
    """(total area, the signs of the triangles' normals along +z) of a mesh in the z = 0 plane."""
    p = mesh.positions.astype(np.float64)[mesh.indices.astype(np.int64)]
    cross = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    return float(np.linalg.norm(cross, axis=1).sum() / 2), set(np.sign(np.round(cross[:, 2], 9)).tolist())


@pytest.mark.parametrize("corners, area", [
    # an arrowhead (concave at its last corner, then at its second): trimesh split it along
    # corners 1 and 3 into a triangle of area 2 and one facing the other way (area 3 in all)
    ("v 0 0 0\nv 2 1 0\nv 0 2 0\nv 1 1 0\nf 1 2 3 4\n", 1.0),
    ("v 1 1 0\nv 0 0 0\nv 2 1 0\nv 0 2 0\nf 1 2 3 4\n", 1.0),
    # a 2 x 2 square notched at its top (1, 1): fanned from the first corner, 5 m^2 with one
    # triangle reversed
    ("v 2 2 0\nv 1 1 0\nv 0 2 0\nv 0 0 0\nv 2 0 0\nf 1 2 3 4 5\n", 3.0),
    # an L of 6 corners, with texture coordinates and normals, by relative indices
    ("v 2 1 0\nv 1 1 0\nv 1 2 0\nv 0 2 0\nv 0 0 0\nv 2 0 0\nvt 0 0\nvn 0 0 1\n"
     "f -6/1/1 -5/1/1 -4/1/1 -3/1/1 -2/1/1 -1/1/1\n", 3.0),
    # the L with a corner written twice (the same vertex, then another at the same place): its
    # zero-length edge hid the notch's turn, and trimesh's fan covered the notch
    ("v 2 1 0\nv 1 1 0\nv 1 2 0\nv 0 2 0\nv 0 0 0\nv 2 0 0\nf 1 2 2 3 4 5 6\n", 3.0),
    ("v 2 1 0\nv 1 1 0\nv 1 1 0\nv 1 2 0\nv 0 2 0\nv 0 0 0\nv 2 0 0\nf 1 2 3 4 5 6 7\n", 3.0),
    # a 4 x 4 square with a 2 x 2 hole, one outline through a cut to the hole and back (the cut's
    # ends, written twice, blocked every ear at them: the rest was fanned, 24 m^2 both ways)
    ("v 0 0 0\nv 4 0 0\nv 4 4 0\nv 0 4 0\nv 1 1 0\nv 1 3 0\nv 3 3 0\nv 3 1 0\nf 1 2 3 4 1 5 6 7 8 5\n", 12.0),
    # convex ones stay as they were
    ("v 0 0 0\nv 2 0 0\nv 3 1 0\nv 2 2 0\nv 0 2 0\nv -1 1 0\nf 1 2 3 4 5 6\n", 6.0),
])
def test_concave_polygons_are_triangulated_inside_their_outline(tmp_path, corners, area):
    (tmp_path / "p.obj").write_text(corners)
    scene, messages = load_with_warnings(tmp_path / "p.obj")
    got, facing = _area_and_facing(scene.meshes[0])
    assert got == pytest.approx(area) and facing == {1.0}, (got, facing)
    assert np.all(scene.meshes[0].normals[:, 2] > 0.99)


def test_a_concave_quad_is_drawn_with_its_notch(tmp_path, render):
    """The arrowhead (0, 0), (2, 1), (0, 2), (1, 1), seen from +z: the notch between (0, 0),
    (1, 1) and (0, 2) is empty (it was drawn)."""
    from conftest import write_scene

    (tmp_path / "p.obj").write_text("v 0 0 0\nv 2 1 0\nv 0 2 0\nv 1 1 0\nf 1 2 3 4\n")
    scene = write_scene(tmp_path, 'name = "t"\n[camera]\nposition = [1.0, 1.0, 6.0]\ntarget = [1.0, 1.0, 0.0]\n'
                        'fov_y = 30.0\n[[mesh]]\nfile = "p.obj"\n[sun]\ndirection = [0.0, 0.0, 1.0]\n'
                        'irradiance = [1.0, 1.0, 1.0]\n')
    pos = render(scene, width=64, height=64, indirect=False, ao=False).read("gbuf_position")
    x, y, hit = pos[..., 0], pos[..., 1], pos[..., 3] > 0
    in_notch = hit & (x > 0.05) & (y > x + 0.05) & (y < 2.0 - x - 0.05)
    assert hit.sum() > 100 and not in_notch.any(), (hit.sum(), in_notch.sum())


QUAD = "mtllib m.mtl\nusemtl t\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\n"


def _png(path, rgb=(200, 100, 50)):
    from PIL import Image

    Image.fromarray(np.full((2, 2, 3), rgb, np.uint8)).save(path)
    return path.name


@pytest.mark.parametrize("mtl, albedo, textured", [
    ("Kd 0.001 0.73 0.999", [0.001, 0.73, 0.999], False),  # (trimesh's 8 bits: 0, 0.7294, 1)
    ("Kd 0.5", [0.5, 0.5, 0.5], False),  # "Kd r": g and b are r (trimesh dropped the material)
    ("Ks 0.2", [0.8, 0.8, 0.8], False),  # no Kd: the default albedo (trimesh's 0.4 before)
    ("map_Kd {png}", [1.0, 1.0, 1.0], True),  # no Kd under a map: the map is the colour (was 0.4 x)
    ("Kd 0.5 0.5 0.5\nKs 0.5\nmap_Kd {png}", [0.5, 0.5, 0.5], True),  # (Ks of one value dropped it all)
    ("KD 0.5 0.25 0.125  # a comment\nillum 2 # another", [0.5, 0.25, 0.125], False),  # (a SceneError before)
    # Ka, Ks and Ns are not drawn: one trimesh made no colour or number of failed its material,
    # which dropped every material of the library (the default albedo 0.8, no emission, no glass)
    ("Kd 0.5 0.25 0.125\nKs 1 2 3 4 5", [0.5, 0.25, 0.125], False),
    ("Kd 0.5 0.25 0.125\nKa 1 2 3 4 5\nmap_Kd {png}", [0.5, 0.25, 0.125], True),
    ("Kd 0.5 0.25 0.125\nNs 1 2", [0.5, 0.25, 0.125], False),
    ("Kd 0.5 0.25 0.125\nKa x\nKs nan nan nan\nNs abc\nNi abc", [0.5, 0.25, 0.125], False),  # (unused: no error)
    ("Kd 0.5 0.25 0.125\nimage foo", [0.5, 0.25, 0.125], False),  # (not MTL: trimesh's parameter, a traceback)
    ("Kd 0.5 0.25 0.125\nname other", [0.5, 0.25, 0.125], False),  # (its material's name: the library dropped)
    ("Kd 0.5 0.25 0.125\nself 1", [0.5, 0.25, 0.125], False),  # (its constructor's `self`: the library dropped)
])
def test_mtl_diffuse_colour_as_written(tmp_path, mtl, albedo, textured):
    (tmp_path / "m.mtl").write_text("NEWMTL t\n" + mtl.format(png=_png(tmp_path / "a.png")) + "\n")
    (tmp_path / "q.obj").write_text(QUAD)
    scene, messages = load_with_warnings(tmp_path / "q.obj")
    m = scene.meshes[0]
    assert messages == []  # (NEWMTL in capitals: "usemtl 't' not defined" before)
    assert np.allclose(m.albedo, albedo, atol=1e-9) and (m.texture is not None) == textured, (m.albedo, m.texture)


def test_mtl_emission_with_a_comment(tmp_path):
    (tmp_path / "m.mtl").write_text("newmtl t\nKd 0 0 0\nKe 17 12 4 # the lamp\n")
    (tmp_path / "q.obj").write_text(QUAD)
    scene, messages = load_with_warnings(tmp_path / "q.obj")
    assert messages == [] and np.allclose(scene.meshes[0].emission, [17, 12, 4])  # (not emissive before)


@pytest.mark.parametrize("newline", ["\n", "\r\n"])
def test_mtl_lines_continued_with_a_backslash_read_as_one(tmp_path, newline):
    """A line ending in a backslash goes on on the next, as in an OBJ: `Kd 0.5 \\` then
    `0.25 0.125` was an error ("Kd '0.5 \\\\' is not a colour"), `map_Kd \\` then its image a map
    named "/" not found; errors after them name the line a statement begins on."""
    png = _png(tmp_path / "a.png")
    mtl = ["NEWMTL t", "Kd 0.5 \\", "  0.25 0.125", "map_Kd \\", f"  {png}", "Ke 1 \\", "1 1", ""]
    (tmp_path / "m.mtl").write_bytes(newline.join(mtl).encode())
    (tmp_path / "q.obj").write_text(QUAD)
    scene, messages = load_with_warnings(tmp_path / "q.obj")
    m = scene.meshes[0]
    assert messages == [] and np.allclose(m.albedo, [0.5, 0.25, 0.125]) and m.texture is not None, messages
    assert np.allclose(m.emission, [1, 1, 1])
    (tmp_path / "m.mtl").write_bytes(newline.join(mtl[:-1] + ["newmtl u", "Kd 0.5 \\", "nan 0.5", ""]).encode())
    with pytest.raises(SceneError, match=r"m\.mtl: line 9: material 'u': Kd '0\.5 nan 0\.5' is not a colour"):
        load_scene(tmp_path / "q.obj")


@pytest.mark.parametrize("newline", ["\n", "\r\n"])
def test_obj_mtllib_and_usemtl_continued_with_a_backslash_read_as_one(tmp_path, newline):
    """`mtllib \\` and `usemtl \\` each go on on the next line, as the OBJ's geometry does (and
    trimesh joins them): the loader's own reading of the libraries and material names took the
    backslash for the name, a library "\\" not found (a warning) and every part the default albedo."""
    (tmp_path / "m.mtl").write_text("newmtl red\nKd 0.8 0.1 0.1\nnewmtl blue\nKd 0.1 0.1 0.8\n")
    obj = ["mtllib \\", "  m.mtl", "v 0 0 0", "v 1 0 0", "v 0 1 0", "v 1 1 0",
           "usemtl \\", "  red", "f 1 2 3", "usemtl blue", "f 2 4 3", ""]
    (tmp_path / "q.obj").write_bytes(newline.join(obj).encode())
    scene, messages = load_with_warnings(tmp_path / "q.obj")
    albedo = {m.name: m.albedo.tolist() for m in scene.meshes}
    assert messages == [] and np.allclose(albedo["red"], [0.8, 0.1, 0.1]), (messages, albedo)
    assert np.allclose(albedo["blue"], [0.1, 0.1, 0.8])


@pytest.mark.parametrize("newline", ["\n", "\r\n"])
def test_a_backslash_in_an_mtl_comment_continues_nothing(tmp_path, newline):
    """A comment that ends in a backslash (an exporter's `# from C:\\models\\`, a `# red \\` after a
    Kd) is the comment's: it took the next line into the comment, the newmtl under it (its
    material "not defined") or the material's next statement (no emission), without a word."""
    mtl = ["# exported from C:\\models\\", "newmtl t", "Kd 1 0 0  # red \\", "Ke 1 1 1", ""]
    (tmp_path / "m.mtl").write_bytes(newline.join(mtl).encode())
    (tmp_path / "q.obj").write_text(QUAD)
    scene, messages = load_with_warnings(tmp_path / "q.obj")
    m = scene.meshes[0]
    assert messages == [] and np.allclose(m.albedo, [1, 0, 0]) and np.allclose(m.emission, [1, 1, 1]), messages


def test_a_material_defined_twice_is_its_last_definition(tmp_path):
    """`newmtl t` twice: trimesh keeps the last definition, while the loader's Kd and map options
    came from any (the first's Kd over the last's map_Kd made a red-tinted map, where trimesh
    and the last definition say an untinted one). The last is read whole, everywhere, with a
    warning naming the library, the material and both lines; in two libraries, both."""
    png = _png(tmp_path / "a.png")
    (tmp_path / "m.mtl").write_text(f"newmtl t\nKd 0.9 0.1 0.1\nmap_Kd -s 2 2 {png}\nnewmtl u\nKd 0.5 0.5 0.5\n"
                                    f"newmtl t\nmap_Kd {png}\n")
    (tmp_path / "q.obj").write_text(QUAD)
    scene, messages = load_with_warnings(tmp_path / "q.obj")
    m = scene.meshes[0]
    assert messages == ["m.mtl: material 't' is defined twice, at lines 1 and 6: the last definition is used "
                        "(line 6), the earlier one left out whole, as trimesh reads it"], messages
    assert np.allclose(m.albedo, [1.0, 1.0, 1.0]) and m.texture is not None, m.albedo
    assert np.allclose(m.uvs.max(0), [1.0, 1.0]), m.uvs  # (not the first's -s 2 2)
    (tmp_path / "n.mtl").write_text("newmtl t\nKe 1 1 1\n")
    (tmp_path / "q.obj").write_text(QUAD.replace("mtllib m.mtl", "mtllib m.mtl n.mtl"))
    scene, messages = load_with_warnings(tmp_path / "q.obj")
    m = scene.meshes[0]
    assert ("m.mtl: material 't' is defined 3 times, at line 1, line 6 and in n.mtl line 1: the last definition is "
            "used (n.mtl line 1)") in messages[-1]
    assert np.allclose(m.albedo, [0.8, 0.8, 0.8]) and m.texture is None and np.allclose(m.emission, [1, 1, 1])


def test_a_material_defined_three_times_is_said_once(tmp_path):
    """`newmtl t` three times: one warning naming every line (it was one per repeat, each saying
    "defined twice"); a library named twice on its mtllib line (`mtllib m.mtl m.mtl`) is read
    once (each of its materials was "defined twice, at lines 1 and 1"); definitions alike say nothing."""
    (tmp_path / "m.mtl").write_text("newmtl t\nKd 1 0 0\nnewmtl t\nKd 0 1 0\nnewmtl t\nKd 0 0 1\n")
    (tmp_path / "q.obj").write_text(QUAD)
    scene, messages = load_with_warnings(tmp_path / "q.obj")
    assert messages == ["m.mtl: material 't' is defined 3 times, at lines 1, 3 and 5: the last definition is used "
                        "(line 5), the earlier ones left out whole, as trimesh reads it"], messages
    assert np.allclose(scene.meshes[0].albedo, [0, 0, 1])
    (tmp_path / "m.mtl").write_text("newmtl t\nKd 1 0 0\n")
    (tmp_path / "q.obj").write_text(QUAD.replace("mtllib m.mtl", "mtllib m.mtl m.mtl"))
    scene, messages = load_with_warnings(tmp_path / "q.obj")
    assert messages == [] and np.allclose(scene.meshes[0].albedo, [1, 0, 0]), messages
    # two exports' libraries merged, each with the same `newmtl Material` (Blender's default): alike, nothing said
    (tmp_path / "m.mtl").write_text("newmtl Material\nKd 0.8 0.8 0.8\nnewmtl t\nKd 1 0 0\n")
    (tmp_path / "n.mtl").write_text("newmtl Material\r\nKd 0.8 0.8 0.8\r\nnewmtl t\r\nKd  1 0 0 # red\r\n")
    (tmp_path / "q.obj").write_text(QUAD.replace("mtllib m.mtl", "mtllib m.mtl n.mtl"))
    scene, messages = load_with_warnings(tmp_path / "q.obj")
    assert messages == [] and np.allclose(scene.meshes[0].albedo, [1, 0, 0]), messages


@pytest.mark.parametrize("obj_lib, mtl_at, image_at, ref", [
    ("mats/m.mtl", "mats/m.mtl", "tex/a.png", "../tex/a.png"),  # beside the library, a folder up from it
    ("mats/m.mtl", "mats/m.mtl", "mats/a.png", "a.png"),  # beside the library (trimesh looked beside the OBJ)
    ("mats/m.mtl", "mats/m.mtl", "a.png", "a.png"),  # beside the OBJ ("not found; untextured" though it was)
    ("m.mtl", "m.mtl", "a.png", "C:\\Users\\me\\textures\\a.png"),  # another machine's path: its name beside
    ("../m.mtl", "../m.mtl", "../tex/a.png", "tex/a.png"),  # a library above the OBJ (trimesh refused it)
])
def test_mtl_images_are_found_where_the_library_points(tmp_path, obj_lib, mtl_at, image_at, ref):
    """Every map of a library in another folder, found from the library (as Blender reads it),
    else from the OBJ: map_Kd (trimesh's), map_Ke and map_d (the loader's)."""
    root = tmp_path / "scene" / "obj"
    for rel in (mtl_at, image_at):
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
    _png(root / image_at)
    (root / mtl_at).write_text(f"newmtl t\nKd 1 1 1\nKe 1 1 1\nmap_Kd {ref}\nmap_Ke {ref}\nmap_d -imfchan r {ref}\n")
    (root / "q.obj").write_text(QUAD.replace("m.mtl", obj_lib))
    scene, messages = load_with_warnings(root / "q.obj")
    m = scene.meshes[0]
    assert messages == []
    assert m.texture is not None and m.texture[0, 0, :3].tolist() == [200, 100, 50]
    assert m.emission_texture is not None and m.alpha_cutoff == 0.5


@pytest.mark.parametrize("vt", ["vt 0\nvt 1\nvt 1\nvt 0\n", "vt 0 0 0\nvt 1 0 0\nvt 1 1 0.5\nvt 0 1 1\n"])
def test_texture_coordinates_of_one_or_three_values(tmp_path, render, vt):
    """`vt u [v [w]]`: v is 0 when absent (one column of uvs was drawn as garbage), w is left
    out. With u only, the quad shows the image's bottom edge, where a repeating texture's
    filter takes half of its bottom row and half of its top one: red + blue on the left half,
    green + white on the right one."""
    from PIL import Image
    from conftest import write_scene

    img = np.zeros((64, 64, 3), np.uint8)
    img[:32, :32], img[:32, 32:], img[32:, :32], img[32:, 32:] = (255, 0, 0), (0, 255, 0), (0, 0, 255), 255
    Image.fromarray(img).save(tmp_path / "a.png")
    (tmp_path / "m.mtl").write_text("newmtl t\nKd 1 1 1\nmap_Kd a.png\n")
    (tmp_path / "q.obj").write_text("mtllib m.mtl\nusemtl t\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n" + vt
                                    + "f 1/1 2/2 3/3 4/4\n")
    m = load_scene(tmp_path / "q.obj").meshes[0]
    assert m.uvs.shape == (4, 2)
    if vt.startswith("vt 0\n"):
        assert np.allclose(m.uvs, [[0, 0], [1, 0], [1, 0], [0, 0]])
        scene = write_scene(tmp_path, 'name = "t"\n[camera]\nposition = [0.5, 0.5, 3.0]\ntarget = [0.5, 0.5, 0.0]\n'
                            '[[mesh]]\nfile = "q.obj"\n[sun]\ndirection = [0.0, 0.0, 1.0]\nirradiance = [1.0, 1.0, 1.0]\n')
        f = render(scene, width=64, height=48, indirect=False, ao=False)
        albedo, pos = f.read("gbuf_albedo")[..., :3], f.read("gbuf_position")
        hit = pos[..., 3] > 0
        left = hit & (pos[..., 0] < 0.2)
        right = hit & (pos[..., 0] > 0.8)
        assert np.allclose(np.median(albedo[left], 0), [0.5, 0, 0.5], atol=0.05)  # (the edge's pixels filter wider)
        assert np.allclose(np.median(albedo[right], 0), [0.5, 1, 0.5], atol=0.05)
    else:
        assert np.allclose(m.uvs, [[0, 0], [1, 0], [1, 1], [0, 1]])


@pytest.mark.parametrize("normals", [False, True])
def test_ply_face_colours(tmp_path, normals):
    """A PLY's colour per face (MeshLab writes them) colours its face: each corner of it, sRGB
    decoded (they were left out: the default albedo). Two pieces, their faces interleaved in the
    file, which the smoothing of a file without normals reorders."""
    nprop = "property float nx\nproperty float ny\nproperty float nz\n" if normals else ""
    nval = " 0 0 1" if normals else ""
    corners = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (5, 0, 0), (6, 0, 0), (6, 1, 0), (0, 1, 0)]
    faces = [((0, 1, 2), (255, 0, 0)), ((3, 4, 5), (0, 255, 0)), ((0, 2, 6), (0, 0, 255))]
    (tmp_path / "c.ply").write_text(
        f"ply\nformat ascii 1.0\nelement vertex {len(corners)}\nproperty float x\nproperty float y\nproperty float z\n"
        f"{nprop}element face {len(faces)}\nproperty list uchar int vertex_indices\nproperty uchar red\n"
        "property uchar green\nproperty uchar blue\nend_header\n"
        + "".join(f"{x} {y} {z}{nval}\n" for x, y, z in corners)
        + "".join(f"3 {a} {b} {c} {r} {g} {bl}\n" for (a, b, c), (r, g, bl) in faces))
    scene, messages = load_with_warnings(tmp_path / "c.ply")
    m = scene.meshes[0]
    assert messages == [] and np.allclose(m.albedo, 1.0) and m.colors is not None
    centre = m.positions[m.indices].mean(axis=1)
    for (a, b, c), rgb in faces:
        want = np.mean([corners[a], corners[b], corners[c]], axis=0)
        k = int(np.argmin(np.linalg.norm(centre - want, axis=1)))
        assert np.allclose(m.colors[m.indices[k]], np.array(rgb) / 255.0), (rgb, m.colors[m.indices[k]])


def test_obj_lines_and_points_are_named_when_left_out(tmp_path):
    quad = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
    (tmp_path / "a.obj").write_text(quad + "l 1 2 3\nl 3 4\np 4\nf 1 2 3\ncstype bspline\ndeg 3\ncurv 0 1 1 2 3 4\n"
                                    "parm u 0 0 0 0 1 1 1 1\nend\n")
    scene, messages = load_with_warnings(tmp_path / "a.obj")  # (left out in silence before)
    assert len(scene.meshes[0].indices) == 1
    assert messages == ["a.obj: 3 part(s) are not triangles and are left out: `l` (lines) x 2, `p` (points) x 1, "
                        "`curv` (free-form curves) x 1"]
    (tmp_path / "b.obj").write_text(quad + "l 1 2 3 4 1\n")
    from app.errors import SceneError

    with pytest.raises(SceneError, match=r"b\.obj: has no triangles \(only `l` \(lines\) x 1\)$"):  # ("points" before)
        load_scene(tmp_path / "b.obj")


@pytest.mark.parametrize("faces", ["f 1 2 3\nf 1 3 4\n", "f 1/1 2/2 3/3\nf 1 3 4\n"])
def test_a_map_kd_without_texture_coordinates_warns_and_is_left_out(tmp_path, faces):
    """Drawn, a map_Kd on faces without vt was its texel at uv (0, 0) all over (and the
    path-traced reference left it out): now left out, with a warning."""
    _png(tmp_path / "a.png")
    (tmp_path / "m.mtl").write_text("newmtl t\nKd 0.5 0.5 0.5\nmap_Kd a.png\n")
    (tmp_path / "q.obj").write_text(QUAD.split("f ")[0] + faces)
    scene, messages = load_with_warnings(tmp_path / "q.obj")
    m = scene.meshes[0]
    assert m.texture is None and np.allclose(m.albedo, 0.5)
    assert messages == ["q.obj: material 't' has a map_Kd but the mesh has no texture coordinates (vt), or not on every "
                        "face: drawn without it"]


@pytest.mark.parametrize("header", [b"\0" * 80, b"solid written by a CAD tool".ljust(80, b" ")])
def test_a_truncated_binary_stl_says_so(tmp_path, header):
    import struct

    from app.errors import SceneError

    tri = struct.pack("<12fH", 0, 0, 1, 0, 0, 0, 1, 0, 0, 1, 1, 0, 0)
    (tmp_path / "whole.stl").write_bytes(header + struct.pack("<I", 2) + tri * 2)
    assert len(load_scene(tmp_path / "whole.stl").meshes[0].indices) == 2
    (tmp_path / "cut.stl").write_bytes(header + struct.pack("<I", 2) + tri + tri[:30])
    with pytest.raises(SceneError, match=r"cut\.stl: truncated: 1 of the 2 triangles its binary STL header declares$"):
        load_scene(tmp_path / "cut.stl")  # ("has no triangles (no faces)" before)


def test_material_names_with_spaces(tmp_path):
    """Names with spaces (3ds Max, Rhino), two in a row too: trimesh reads a newmtl's words
    joined by one space and a usemtl's as written, so "my  green" was not found (and warned)."""
    (tmp_path / "m.mtl").write_text("newmtl my red mat\nKd 1 0 0\nnewmtl my  green\nKd 0 1 0\n")
    (tmp_path / "q.obj").write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                                    "usemtl my red mat\nf 1 2 3\nusemtl my  green\nf 1 3 4\n")
    scene, messages = load_with_warnings(tmp_path / "q.obj")
    assert messages == []
    assert sorted(m.albedo.tolist() for m in scene.meshes) == [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]


@pytest.mark.parametrize("binary", [False, True])
def test_ply_concave_quads(tmp_path, binary):
    """A PLY of quads (MeshLab, Blender): trimesh splits them along corners 0-2, which for the
    arrowhead covered 3 m^2 (one half reversed); its normals (here the file's -z, against the
    winding) and colours are kept. A convex square beside it stays as it was."""
    import struct

    corners = [(0, 0, 0), (2, 1, 0), (0, 2, 0), (1, 1, 0), (3, 0, 0), (4, 0, 0), (4, 1, 0), (3, 1, 0)]
    quads = [(0, 1, 2, 3), (4, 5, 6, 7)]
    head = (f"ply\nformat {'binary_little_endian' if binary else 'ascii'} 1.0\nelement vertex {len(corners)}\n"
            "property float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\n"
            "property float nz\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
            f"element face {len(quads)}\nproperty list uchar int vertex_indices\nend_header\n").encode()
    if binary:
        body = b"".join(struct.pack("<6f3B", *c, 0, 0, -1, 255, 0, 0) for c in corners)
        body += b"".join(struct.pack("<B4i", 4, *q) for q in quads)
    else:
        body = "".join(f"{x} {y} {z} 0 0 -1 255 0 0\n" for x, y, z in corners).encode()
        body += "".join("4 " + " ".join(map(str, q)) + "\n" for q in quads).encode()
    (tmp_path / "q.ply").write_bytes(head + body)
    scene, messages = load_with_warnings(tmp_path / "q.ply")
    m = scene.meshes[0]
    area, facing = _area_and_facing(m)
    assert area == pytest.approx(2.0) and facing == {1.0}, (area, facing)
    assert np.allclose(m.normals, [0, 0, -1]) and np.allclose(m.colors, [1, 0, 0])


def test_only_the_quads_split_wrongly_are_ear_clipped(tmp_path, monkeypatch):
    """One concave quad among many: the others are not each run through the ear clipping (one
    among 160 000 quads took 15 s more to load), and stay as they were."""
    import app.scene as scene_module

    tried = []
    clip = scene_module._polygon_triangles
    monkeypatch.setattr(scene_module, "_polygon_triangles", lambda refs, p: tried.append(refs) or clip(refs, p))
    n = 30
    x, y = np.meshgrid(np.arange(n + 1.0), np.arange(n + 1.0))
    v = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)
    v[1] = (0.4, 0.6, 0)  # (the first quad concave at its second corner, where trimesh's split is wrong)
    a = (np.arange(n)[:, None] * (n + 1) + np.arange(n)[None, :]).ravel() + 1
    quads = np.stack([a, a + 1, a + n + 2, a + n + 1], axis=1)
    (tmp_path / "g.obj").write_text("".join("v %g %g %g\n" % tuple(p) for p in v)
                                    + "".join("f %d %d %d %d\n" % tuple(q) for q in quads))
    scene, messages = load_with_warnings(tmp_path / "g.obj")
    assert len(tried) <= 2, len(tried)  # (the folded quads: the concave one, its neighbour bent too)
    got, facing = _area_and_facing(scene.meshes[0])
    assert got == pytest.approx(n * n - 0.6) and facing == {1.0}, (got, facing)  # (the notch: 2 x 0.6 / 2)


@pytest.mark.parametrize("faces", ["3 0 1 2\n3 2 3 0\n", "4 0 1 2 3\n"])
def test_ply_folds_stay_as_written(tmp_path, faces):
    """Two triangles (0, 1, 2), (2, 3, 0) as a PLY of triangles writes them (trimesh's order for
    split quads), and a quad convex in its plane, both folded along 0-2 to a ridge sharper than
    90 degrees: their halves face apart, but they are no concave quads, and were resplit along
    1-3 into another surface (a valley)."""
    corners = [(0, 0, 0), (1, 1, -2), (0, 2, 0), (-1, 1, -2)]
    (tmp_path / "f.ply").write_text(
        f"ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
        f"element face {faces.count(chr(10))}\nproperty list uchar int vertex_indices\nend_header\n"
        + "".join("%g %g %g\n" % c for c in corners) + faces)
    m = load_scene(tmp_path / "f.ply").meshes[0]
    assert sorted(sorted(map(tuple, t)) for t in m.positions[m.indices].round(6).tolist()) == \
        sorted(sorted(corners[k] for k in t) for t in ((0, 1, 2), (2, 3, 0)))


@pytest.mark.parametrize("polygons", [[4, 4], [4, 3, 5, 4]])
def test_ply_face_colours_of_quads_and_polygons(tmp_path, polygons):
    """A PLY's colours per face on quads and larger polygons (MeshLab's quad meshes): trimesh
    kept one colour per face of the file for its twice as many triangles, so none were used."""
    rng = np.random.default_rng(1)
    corners, faces = [], []
    for k, size in enumerate(polygons):  # (each face convex, 3 m to the right of the one before)
        a = 2 * np.pi * np.arange(size) / size
        faces.append(list(range(len(corners), len(corners) + size)))
        corners += [(3.0 * k + np.cos(t), np.sin(t), 0.0) for t in a]
    colours = rng.integers(0, 256, (len(faces), 3))
    (tmp_path / "c.ply").write_text(
        f"ply\nformat ascii 1.0\nelement vertex {len(corners)}\nproperty float x\nproperty float y\nproperty float z\n"
        f"element face {len(faces)}\nproperty list uchar int vertex_indices\nproperty uchar red\n"
        "property uchar green\nproperty uchar blue\nend_header\n" + "".join("%g %g %g\n" % c for c in corners)
        + "".join(f"{len(f)} {' '.join(map(str, f))} {r} {g} {b}\n" for f, (r, g, b) in zip(faces, colours)))
    scene, messages = load_with_warnings(tmp_path / "c.ply")
    m = scene.meshes[0]
    assert messages == [] and m.colors is not None and np.allclose(m.albedo, 1.0)
    from app.scene import srgb_to_linear

    face = np.round(m.positions[m.indices].mean(axis=1)[:, 0] / 3.0).astype(int)
    assert len(m.indices) == sum(n - 2 for n in polygons)
    assert np.allclose(m.colors[m.indices[:, 0]], srgb_to_linear(colours[face] / 255.0), atol=1e-6)


@pytest.mark.parametrize("start", ["\n", "  ", "\ufeff", "solid " + "n" * 1100 + "\n"])
def test_a_text_stl_is_no_truncated_binary_one(tmp_path, start):
    """A text STL that starts with a blank line, an indent, a byte order mark, or a long solid
    name (no "facet" in its first 1024 bytes) was taken for a binary one and failed as truncated
    ('0 of the 807416096 triangles'); trimesh reads it."""
    tri = "facet normal 0 0 1\n outer loop\n  vertex 0 0 0\n  vertex 1 0 0\n  vertex 0 1 0\n endloop\nendfacet\n"
    head = start if start.startswith("solid") else start + "solid x\n"
    (tmp_path / "t.stl").write_text(head + tri * 2 + "endsolid x\n", encoding="utf-8")
    assert len(load_scene(tmp_path / "t.stl").meshes[0].indices) == 2


# a unit cube on 8 shared corners, each face a counter-clockwise (outward) quad, by name
SG_CUBE_V = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
SG_CUBE_F = {"-z": "1 4 3 2", "+z": "5 6 7 8", "-y": "1 2 6 5", "+y": "3 4 8 7", "+x": "2 3 7 6", "-x": "1 5 8 4"}
# two unit quads folded 20 degrees apart along their shared edge (y = 1): under the 30-degree crease
S20, C20 = np.sin(np.radians(20)), np.cos(np.radians(20))
SG_ROOF = f"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 1 {1 + C20} {S20}\nv 0 {1 + C20} {S20}\n"


def _corner_normals(mesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(position, normal, its triangle's face normal) of every triangle corner, (3M, 3) each."""
    i = mesh.indices.astype(np.int64)
    p = mesh.positions.astype(np.float64)[i]
    face = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    face /= np.linalg.norm(face, axis=1, keepdims=True)
    return p.reshape(-1, 3), mesh.normals.astype(np.float64)[i].reshape(-1, 3), np.repeat(face, 3, axis=0)


def _cube(groups: dict, uvs: bool = False) -> str:
    """The cube with its faces in smoothing groups ({face: the `s` value}, in SG_CUBE_F's order);
    with uvs, each face its own four texture coordinates (every edge a uv seam)."""
    out = SG_CUBE_V + ("vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n" if uvs else "")
    for face, refs in SG_CUBE_F.items():
        refs = " ".join(f"{r}/{k}" for k, r in enumerate(refs.split(), 1)) if uvs else refs
        out += f"s {groups[face]}\nf {refs}\n"
    return out


@pytest.mark.parametrize("off", ["off", "0", "OFF", "00"])
def test_obj_smoothing_group_off_makes_faces_flat(tmp_path, off):
    """`s off` (or `s 0`) in a file without normals: flat faces, each corner its face's normal,
    where the 30-degree crease smoothed across the fold of 20 degrees (trimesh skips `s`); the
    same file without `s` is smoothed there, as before."""
    roof = SG_ROOF + f"s {off}\nf 1 2 3 4\nf 4 3 5 6\n"
    (tmp_path / "flat.obj").write_text(roof)
    (tmp_path / "plain.obj").write_text(roof.replace(f"s {off}\n", ""))
    _, n, face = _corner_normals(load_scene(tmp_path / "flat.obj").meshes[0])
    np.testing.assert_allclose(n, face, atol=1e-6)
    p, n, face = _corner_normals(load_scene(tmp_path / "plain.obj").meshes[0])
    on_fold = np.isclose(p[:, 1], 1.0)
    assert np.all(np.abs(np.einsum("ij,ij->i", n[on_fold], face[on_fold])) < 0.999)  # (not flat: smoothed)


def test_obj_smoothing_group_is_smooth_whatever_the_angle(tmp_path):
    """`s 1` on the whole cube: one group, smooth across its 90-degree edges (the crease kept them
    hard): each corner the mean of its three faces' normals, (+-1, +-1, +-1) / sqrt(3); on the
    fold, the mean of both quads' normals (equal areas)."""
    (tmp_path / "c.obj").write_text(_cube(dict.fromkeys(SG_CUBE_F, 1)))
    m = load_scene(tmp_path / "c.obj").meshes[0]
    p, n, _ = _corner_normals(m)
    assert len(m.positions) == 8
    np.testing.assert_allclose(n, (p - 0.5) * 2 / np.sqrt(3), atol=1e-6)
    (tmp_path / "r.obj").write_text(SG_ROOF + "s 1\nf 1 2 3 4\nf 4 3 5 6\n")
    p, n, _ = _corner_normals(load_scene(tmp_path / "r.obj").meshes[0])
    fold = np.array([0.0, -S20, 1.0 + C20]) / np.linalg.norm([0.0, -S20, 1.0 + C20])
    on_fold = np.isclose(p[:, 1], 1.0)
    np.testing.assert_allclose(n[on_fold], np.tile(fold, (on_fold.sum(), 1)), atol=1e-6)


def test_obj_smoothing_groups_meet_at_hard_edges(tmp_path):
    """The cube's top (+z) in group 2, a side (-x) flat, the rest in group 1: the top's corners
    face +z, the flat side's its own way, and the group-1 faces at each corner the mean of those
    of them that meet there (two or three)."""
    groups = dict.fromkeys(SG_CUBE_F, 1) | {"+z": 2, "-x": "off"}
    (tmp_path / "c.obj").write_text(_cube(groups))
    p, n, face = _corner_normals(load_scene(tmp_path / "c.obj").meshes[0])
    top, flat = face[:, 2] > 0.5, face[:, 0] < -0.5
    np.testing.assert_allclose(n[top], np.tile([0.0, 0.0, 1.0], (top.sum(), 1)), atol=1e-6)
    np.testing.assert_allclose(n[flat], np.tile([-1.0, 0.0, 0.0], (flat.sum(), 1)), atol=1e-6)
    rest = ~top & ~flat
    want = (p[rest] - 0.5) * 2  # (+-1, +-1, +-1): the faces of group 1 at each corner
    want[:, 0] = np.where(want[:, 0] < 0, 0.0, want[:, 0])  # (not the flat -x side)
    want[:, 2] = np.where(want[:, 2] > 0, 0.0, want[:, 2])  # (nor the top of group 2)
    np.testing.assert_allclose(n[rest], want / np.linalg.norm(want, axis=1, keepdims=True), atol=1e-6)


def test_obj_smoothing_group_is_smooth_across_uv_seams_and_keeps_the_uvs(tmp_path):
    """A textured cube, every face its own texture coordinates (trimesh splits each corner into
    three vertices, one a face), `s 1`: smooth across the seams all the same (the normals are a
    vertex's by its index in the file), each corner's uv the one its face gives it."""
    _png(tmp_path / "t.png")
    (tmp_path / "m.mtl").write_text("newmtl t\nKd 1 1 1\nmap_Kd t.png\n")
    (tmp_path / "c.obj").write_text("mtllib m.mtl\nusemtl t\n" + _cube(dict.fromkeys(SG_CUBE_F, 1), uvs=True))
    m = load_scene(tmp_path / "c.obj").meshes[0]
    p, n, _ = _corner_normals(m)
    np.testing.assert_allclose(n, (p - 0.5) * 2 / np.sqrt(3), atol=1e-6)
    assert m.uvs is not None and len(m.positions) > 8  # (split where a corner's uvs differ)
    uv = m.uvs.astype(np.float64)[m.indices.astype(np.int64)]  # (per triangle: 2 of each quad's 4)
    assert {tuple(t) for t in np.round(uv.reshape(-1, 2), 6)} == {(0, 0), (1, 0), (1, 1), (0, 1)}
    seen = {tuple(sorted(map(tuple, np.round(t, 6)))) for t in uv}
    assert seen == {((0, 0), (1, 0), (1, 1)), ((0, 0), (0, 1), (1, 1))}


def test_obj_smoothing_groups_leave_a_files_normals_and_faces_before_them(tmp_path):
    """A file with `vn` keeps its normals (`s` is for files without); faces before the first `s`
    are of no group: flat."""
    vn = SG_CUBE_V + "vn 0 0 1\n" + "".join(f"s 1\nf {' '.join(r + '//1' for r in refs.split())}\n"
                                            for refs in SG_CUBE_F.values())
    (tmp_path / "vn.obj").write_text(vn)
    _, n, _ = _corner_normals(load_scene(tmp_path / "vn.obj").meshes[0])
    np.testing.assert_allclose(n, np.tile([0.0, 0.0, 1.0], (len(n), 1)), atol=1e-6)
    (tmp_path / "r.obj").write_text(SG_ROOF + "f 1 2 3 4\ns 1\nf 4 3 5 6\n")
    p, n, face = _corner_normals(load_scene(tmp_path / "r.obj").meshes[0])
    first = face[:, 2] > 0.999  # (the quad in z = 0, before the `s`)
    np.testing.assert_allclose(n[first], face[first], atol=1e-6)
    np.testing.assert_allclose(n[~first], face[~first], atol=1e-6)  # (alone in its group: its own normal)


def test_obj_smoothing_group_of_a_double_sided_sheet_gives_each_face_its_own_normal(tmp_path):
    """A sheet drawn from both sides on the same vertices (front quads and the same quads wound
    the other way), all `s 1`: where the group's normals cancel, each face keeps its own normal,
    so both sides face out; the back faces had their front's normal (facing away from them) and
    two vertices a direction the residual of the cancelling sums gave, (0, 1, 0)."""
    v = "v 0.1 0.3 0.7\nv 1.3 0.2 0.9\nv 2.7 0.1 1.1\nv 0.2 1.7 0.3\nv 1.1 1.3 0.6\nv 2.3 1.9 0.2\n"
    (tmp_path / "d.obj").write_text(v + "s 1\nf 1 2 5 4\nf 2 3 6 5\nf 1 4 5 2\nf 2 5 6 3\n")
    _, n, face = _corner_normals(load_scene(tmp_path / "d.obj").meshes[0])
    facing = np.einsum("ij,ij->i", n, face)
    assert len(n) == 24 and np.all(facing > 0.95), facing.round(3)  # (each quad a little bent: not 1)


def test_double_sided_sheet_without_normals_or_groups_faces_out_on_both_sides(tmp_path):
    """The same sheet with neither vn nor s (the 30-degree crease): trimesh's smooth shading gave
    the shared vertices the zero sum of the two sides' normals, so the sheet had no normal at
    all; now each face whose corner normal cancelled or faces away keeps its own normal, and a
    bent sheet drawn once stays smooth across its crease."""
    v = "v 0.1 0.3 0.7\nv 1.3 0.2 0.9\nv 2.7 0.1 1.1\nv 0.2 1.7 0.3\nv 1.1 1.3 0.6\nv 2.3 1.9 0.2\n"
    (tmp_path / "d.obj").write_text(v + "f 1 2 5 4\nf 2 3 6 5\nf 1 4 5 2\nf 2 5 6 3\n")
    _, n, face = _corner_normals(load_scene(tmp_path / "d.obj").meshes[0])
    facing = np.einsum("ij,ij->i", n, face)
    assert len(n) == 24 and np.all(facing > 0.95), facing.round(3)
    (tmp_path / "s.obj").write_text(v + "f 1 2 5 4\nf 2 3 6 5\n")
    p, n, face = _corner_normals(load_scene(tmp_path / "s.obj").meshes[0])
    for shared in ([1.3, 0.2, 0.9], [1.1, 1.3, 0.6]):  # one smooth normal at each vertex the two quads share
        at = np.isclose(p, shared).all(axis=1)
        assert at.sum() == 3 and np.ptp(n[at], axis=0).max() < 1e-6
