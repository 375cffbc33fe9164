"""_obj_indices_in_range answers as it did on references of every kind, and an index of more
digits than an int64 holds is out of range (numpy's conversion raised OverflowError)."""

from __future__ import annotations

import numpy as np
import pytest

from app import scene
from app.scene import load_scene
from test_obj_smoothing_groups import CASES


def _reference(text: bytes) -> bool:
    """_obj_indices_in_range as it was, kept to the letter."""
    import re

    refs = np.array(b" ".join(re.findall(rb"\n[flp] ([^\n]*)", text)).split(), dtype=bytes)
    if refs.size == 0:
        return True
    v, _, rest = np.strings.partition(refs, b"/")
    vt, _, vn = np.strings.partition(rest, b"/")
    for j, (column, kind) in enumerate(zip((v, vt, vn), scene.OBJ_ELEMENTS)):
        given = column if j == 0 else column[np.strings.str_len(column) > 0]  # ("1//3": no texture coordinate)
        if not given.size:
            continue
        if not np.strings.isdigit(given).all():
            return False
        i = given.astype(np.int64)
        if i.min() < 1 or i.max() > text.count(b"\n" + kind + b" "):
            return False
    return True


MORE = {
    "zero": "v 0 0 0\nf 0 1 1\n",
    "beyond": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",
    "vt beyond": "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/2 3/1\n",
    "vn": "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\nf 1//2 2 3\n",
    "vt and vn": "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\nf 1/1/1 2/1/1 3/1/1\n",
    "four fields": "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\nf 1/1/1/1 2 3\n",
    "empty v": "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf /1 2 3\n",
    "letters": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n",
    "sign": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 +3\nf 1 2 -1\n",
    "lines and points": "v 0 0 0\nv 1 0 0\nl 1 2\np 2\np 3\n",
    "crlf": "v 0 0 0\r\nv 1 0 0\r\nv 0 1 0\r\nf 1 2 3\r\nf 3  2 1 \r\n",
    "no faces": "v 0 0 0\n",
    "bare f": "v 0 0 0\nf \nf 1 1 1\n",
    "leading zeros": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 001 02 3\n",
    "long leading zeros": "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/0000000000000000000001 2/1 0000000000000000003\n",
    "odd bytes": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 \xb3\nf 1\x0c2 3\n",
}


@pytest.mark.parametrize("text", list(CASES.values()) + list(MORE.values()), ids=list(CASES) + list(MORE))
def test_indices_in_range_answer_as_the_string_pass(text):
    """Faces, lines and points of every kind of reference: the same answer as before."""
    data = b"\n" + text.encode("latin-1")
    assert scene._obj_indices_in_range(data) == _reference(data)


def test_an_index_of_twenty_digits_is_named_out_of_range(tmp_path):
    """A face index of more digits than an int64 holds: the clear line naming it, where the
    loader failed with a traceback (OverflowError from numpy's string conversion)."""
    (tmp_path / "huge.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999\n")
    with pytest.raises(Exception, match="vertex index 99999999999999999999 is beyond the file's 3 vertices"):
        load_scene(tmp_path / "huge.obj")


def test_an_index_of_twenty_characters_written_with_leading_zeros_is_read(tmp_path):
    """0000000000000000003 is index 3 (trimesh reads it so, as the base did): not out of range
    for its nineteen characters."""
    (tmp_path / "zeros.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0000000000000000003\n")
    assert scene._obj_checked((tmp_path / "zeros.obj").read_bytes())
    load_scene(tmp_path / "zeros.obj")


TRI = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"
WHITESPACE_CASES = {  # what the file ends with: (its out-of-range face's line, as the message shows it)
    # a face led by a form feed or vertical tab (whitespace to bytes.split, tinyobjloader and
    # Blender): trimesh took it for no face and the range check passed it over in silence
    "form feed first": (b"\x0cf 1 2 9\n", "line 5: 'f 1 2 9'"),
    "vertical tab first": (b"\x0bf 1 2 9\n", "line 5: 'f 1 2 9'"),
    # a comment after a face before the bad one: the message named the comment's "#"
    "comment before": (b"f 1 2 3 # half\nf 1 2 9\n", "line 6: 'f 1 2 9'"),
    # a face continued on the next line (OBJ's backslash): the message named the backslash
    "continued": (b"f 1 2 \\\n 9\n", "line 5: 'f 1 2  9'"),
}


@pytest.mark.parametrize("case", sorted(WHITESPACE_CASES))
def test_out_of_range_faces_are_named_whatever_the_whitespace(tmp_path, capsys, case):
    """An out-of-range index after whitespace of every kind bytes.split knows, a lone CR, a
    comment or a continued line: the one line (exit 2) naming its line, as anywhere else."""
    from app.cli import main

    tail, where = WHITESPACE_CASES[case]
    (tmp_path / "w.obj").write_bytes(TRI + tail)
    assert main(["info", str(tmp_path / "w.obj")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{where}: vertex index 9 is beyond the file's 3 vertices" in err[0], err


@pytest.mark.parametrize("lead", [b"\x0c", b"\x0b"])
def test_statements_led_by_a_form_feed_or_vertical_tab_are_read(tmp_path, lead):
    """A vertex and a face led by a form feed or vertical tab are read, as after spaces (trimesh
    dropped both: a file of too few vertices, a face missing)."""
    (tmp_path / "w.obj").write_bytes(b"v 0 0 0\n" + lead + b"v 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\n" + lead + b"f 2 4 3\n")
    mesh = load_scene(tmp_path / "w.obj").meshes[0]
    assert len(mesh.indices) == 2 and len(np.unique(mesh.positions, axis=0)) == 4


def test_a_carriage_return_alone_among_newlines_ends_a_line(tmp_path):
    """A CR alone between lines of a "\\n" file (an editor's paste) ends a line, as it does in
    a file of CRs alone: trimesh read the two faces as one line, and the loader failed ("a face
    index is out of range") on a file without one."""
    (tmp_path / "m.obj").write_bytes(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\rf 2 4 3\n")
    assert len(load_scene(tmp_path / "m.obj").meshes[0].indices) == 2


def _rewritten_line_by_line(data: bytes) -> bytes:
    """_obj_checked's rewrite as it was (a Python pass over the lines), kept to the letter."""
    counts = [0, 0, 0]
    out = []
    for raw in scene._obj_joined(data).splitlines():
        parts = raw.split()
        if parts and (parts[0] in scene.OBJ_ELEMENTS or parts[0] in (b"f", b"l", b"p")):
            parts = raw.split(b"#", 1)[0].split()
        if parts and parts[0] in scene.OBJ_ELEMENTS:
            counts[scene.OBJ_ELEMENTS[parts[0]]] += 1
        elif parts and parts[0] in (b"f", b"l", b"p"):
            for k, ref in enumerate(parts[1:], 1):
                fields = ref.split(b"/")
                for j, index in enumerate(fields[:3]):
                    if index.startswith(b"-") and index[1:].isdigit():
                        fields[j] = b"%d" % (counts[j] + 1 + int(index))
                parts[k] = b"/".join(fields)
        out.append(b" ".join(parts))
    return b"\n".join(out)


@pytest.mark.parametrize("piece", [1 << 21, 7])
def test_the_rewrite_writes_what_the_line_pass_wrote(monkeypatch, piece):
    """_obj_rewritten (numpy and bytes operations; ~10 s of a 1M-triangle file's load was the
    line pass) gives the bytes the line pass gave, on random words, whitespace, comments,
    continuations and relative indices (ones of more digits than an int64 holds too), taken
    whole and in pieces of a few bytes."""
    import re

    monkeypatch.setattr(scene, "_OBJ_PIECE", piece)
    rng = np.random.default_rng(piece)
    words = [b"v", b"vt", b"vn", b"f", b"l", b"p", b"s", b"usemtl", b"#", b"o", b"1", b"-1", b"-2", b"-12", b"3", b"/",
             b"//", b"-", b"--3", b"#c", b"-9999999999999999999999", b"0.5", b"-0.5", b"x", b"\\", b"-0", b"-007"]
    gaps = [b" ", b"  ", b"\t", b"\x0b", b"\x0c", b"\n", b"\r\n", b"\\\n", b"\\\r\n", b""]
    lines = [b"v 1 2 3\n", b"vt 0 0\n", b"vn 0 0 1\n", b"f -1/-1/-1 -2//-1 -3/-1\n", b"f -3 -2 -1 # c -1\n", b"\n",
             b"  f\t-1 -2 -3\n", b"v\n", b"#x\n"]
    for _ in range(1500):
        data = b"".join(words[rng.integers(len(words))] + (gaps[rng.integers(len(gaps))] if rng.random() < 0.6 else b"")
                        for _ in range(rng.integers(0, 40)))
        data += b"".join(lines[rng.integers(len(lines))] for _ in range(rng.integers(0, 12)))
        if rng.random() < 0.5:
            data = data.rstrip(b"\n")
        if re.search(rb"\r(?!\n)", data):  # (as _obj_checked gives it: no CR alone)
            data = data.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
        assert scene._obj_rewritten(data) == _rewritten_line_by_line(data), data


@pytest.mark.parametrize("tail, corners", [(b"f -1 2 3\n", [3, 1, 2]), (b"f -1/-1 2/1 3/1\n", [3, 1, 2]),
                                           (b"f -1//-1 2//1 3//1\n", [3, 1, 2]), (b"p -1\nf 1 2 3\n", [0, 1, 2]),
                                           (b"l -1 2\nf 1 2 3\n", [0, 1, 2])])
def test_a_relative_index_only_in_a_statements_first_reference_is_made_absolute(tail, corners):
    """A face, line or point whose only relative (negative) index is its first reference's
    vertex (`p -1`, `f -1 2 3`): made absolute as any other (the rewrite was not done, and the
    file failed with "a face index is out of range", naming no line, though every index is in it)."""
    data = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvn 0 0 1\n" + tail
    fixed = scene._obj_checked(data)
    face = [line for line in fixed.split(b"\n") if line.startswith(b"f ")][0]
    assert [int(ref.split(b"/")[0]) - 1 for ref in face.split()[1:]] == corners


@pytest.mark.parametrize("encoding, bom", [("utf-16-le", True), ("utf-16-be", True), ("utf-16-le", False),
                                           ("utf-32-le", True), ("utf-32-be", False)])
def test_a_utf16_obj_is_one_error_line_naming_its_encoding(tmp_path, capsys, encoding, bom):
    """An OBJ saved as UTF-16 (Notepad's "Unicode") or UTF-32: one line naming the encoding, exit 2
    (it was "has no triangles (no faces)": trimesh read no statement of it; UTF-32 was named
    UTF-16)."""
    from app.cli import main

    text = ("\ufeff" if bom else "") + TRI.decode()
    (tmp_path / "u.obj").write_bytes(text.encode(encoding))
    assert main(["info", str(tmp_path / "u.obj")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    wide = encoding[:6].upper()
    assert len(err) == 1 and f"u.obj: the file is {wide} text" in err[0] and "UTF-8" in err[0], err


@pytest.mark.parametrize("end", [b"\n", b"\r\n"])
def test_a_short_vertex_after_a_continued_line_is_named_by_its_own_line(end):
    """A `v` of two coordinates after a statement continued on the next line (OBJ's backslash):
    the message names the vertex's line as an editor shows it (it named the line before: the
    joined lines were counted as one)."""
    data = end.join([b"v 0 0 0", b"f 1 \\", b"1 1", b"v 1 2", b""])
    with pytest.raises(ValueError, match=r"^line 4: 'v 1 2': a vertex needs x, y and z$"):
        scene._obj_checked(data)


@pytest.mark.parametrize("encoding, bom", [("utf-16-le", True), ("utf-16-be", False), ("utf-32-le", False)])
def test_a_utf16_mtl_is_one_error_line_naming_its_encoding(tmp_path, capsys, encoding, bom):
    """An OBJ's material library saved as UTF-16: one line naming the library and its encoding,
    exit 2 (trimesh read no material of it: a warning that 'red' is not defined, the default
    albedo drawn)."""
    from app.cli import main

    (tmp_path / "u.obj").write_bytes(b"mtllib u.mtl\nusemtl red\n" + TRI)
    (tmp_path / "u.mtl").write_bytes((("\ufeff" if bom else "") + "newmtl red\nKd 1 0 0\n").encode(encoding))
    assert main(["info", str(tmp_path / "u.obj")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"u.mtl: the file is {encoding[:6].upper()} text" in err[0] and "UTF-8" in err[0], err


def test_a_utf16_mtl_of_a_scene_files_mesh_names_the_scene_files_entry(tmp_path, capsys):
    """A UTF-16 material library of a [[mesh]] file is named after the scene file and its mesh
    entry, as a UTF-16 OBJ is: it was named after the OBJ's full path alone ('/.../u.obj: u.mtl:
    ...'), the scene file and its entry left out."""
    from app.cli import main

    (tmp_path / "u.obj").write_bytes(b"mtllib u.mtl\nusemtl red\n" + TRI)
    (tmp_path / "u.mtl").write_bytes("\ufeffnewmtl red\nKd 1 0 0\n".encode("utf-16-le"))
    (tmp_path / "s.toml").write_text('name = "s"\n[camera]\nposition = [0.0, 1.0, 3.0]\ntarget = [0.0, 0.0, 0.0]\n'
                                     '[[mesh]]\nfile = "u.obj"\n')
    assert main(["info", str(tmp_path / "s.toml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].endswith(f"{tmp_path / 's.toml'}: mesh[0].file: u.obj: u.mtl: the file is UTF-16 "
                                             "text: MTL is read as UTF-8 (or Latin-1); save it as UTF-8"), err
