"""_obj_smoothing_groups over numpy writes, to the byte, the text the Python pass over the lines
it replaced wrote (kept here as the reference), on small files of what OBJ lines can hold."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from app import scene


def _reference(data: bytes) -> bytes:
    """_obj_smoothing_groups as it was before it went over numpy (a Python pass over the
    lines), kept to the letter: the new one must write the same text."""
    import re

    text = b"\n" + scene._obj_joined(data)
    if re.search(rb"\n[ \t]*vn[ \t]", text) or not re.search(rb"\n[ \t]*s[ \t]", text):
        return data
    positions = scene._obj_positions(text)
    if positions is None:
        return data
    lines = scene._obj_joined(data).splitlines()
    group, groups, faces = 0, {b"off": 0, b"0": 0}, []  # faces: (line, refs, group), in order
    for k, raw in enumerate(lines):
        parts = raw.split(b"#", 1)[0].split()
        if parts and parts[0] == b"s":
            name = parts[1].lower() if len(parts) > 1 else b"0"
            group = groups.setdefault(b"%d" % int(name) if name.isdigit() else name, len(groups) - 1)
        elif parts and parts[0] == b"f":
            faces.append((k, parts[1:], group))
    if not faces:
        return data
    try:
        corner_v = np.array([int(r.split(b"/", 1)[0]) - 1 for _, refs, _ in faces for r in refs], np.int64)
    except ValueError:
        return data
    if len(corner_v) == 0 or corner_v.min() < 0 or corner_v.max() >= len(positions):
        return data
    counts = np.array([len(refs) for _, refs, _ in faces], np.int64)
    face_of = np.repeat(np.arange(len(faces)), counts)
    first = np.repeat(np.cumsum(counts) - counts, counts)
    after = first + (np.arange(len(corner_v)) - first + 1) % np.repeat(np.maximum(counts, 1), counts)
    origin = positions[corner_v[first]]  # (about a corner of the face: far from the origin, fewer digits lost)
    area = np.zeros((len(faces), 3))  # Newell: half the sum of p_i x p_i+1, the polygon's vector area
    np.add.at(area, face_of, 0.5 * np.cross(positions[corner_v] - origin, positions[corner_v[after]] - origin))

    def unit(n: np.ndarray, fallback: np.ndarray) -> np.ndarray:
        length = np.linalg.norm(n, axis=1, keepdims=True)
        return np.where(length > 1e-30, n / np.maximum(length, 1e-300), fallback)

    corner_g = np.array([g for _, _, g in faces], np.int64)[face_of]
    smooth = corner_g > 0
    key = np.where(smooth, corner_v * len(groups) + corner_g, -1 - face_of)  # flat: one normal a face
    size = np.linalg.norm(area, axis=1)[face_of]

    def summed(key: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(each corner's key number, each key's sum of its corners' face vector areas, and of
        their lengths)."""
        keys, inverse = np.unique(key, return_inverse=True)
        inverse = inverse.reshape(-1)
        total, length = np.zeros((len(keys), 3)), np.zeros(len(keys))
        np.add.at(total, inverse, area[face_of])
        np.add.at(length, inverse, size)
        return inverse, total, length

    inverse, total, length = summed(key)
    cancel = np.linalg.norm(total, axis=1) <= 1e-6 * length  # faces of a group that cancel there (a sheet
    if cancel.any():  # drawn from both sides on the same vertices): each its own normal there, not a residual's
        inverse, total, length = summed(np.where(cancel[inverse], -1 - face_of, key))
    normals = unit(total, np.array([0.0, 0.0, 1.0]))  # (a face of no area draws nothing: any normal)
    out = list(lines)
    c = 0
    for k, refs, _ in faces:
        fields = [r.split(b"/") for r in refs]
        out[k] = b"f " + b" ".join(b"%s/%s/%d" % (f[0], f[1] if len(f) > 1 else b"", inverse[c + j] + 1)
                                   for j, f in enumerate(fields))
        c += len(refs)
    out += [b"vn %.9g %.9g %.9g" % tuple(n) for n in normals]
    return b"\n".join(out)


SHEET = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
CASES = {
    "groups": SHEET + "v 0 0 1\nv 1 0 1\ns 1\nf 1 2 3\nf 1 3 4\ns 2\nf 1 2 6 5\ns off\nf 4 3 2\ns 0\nf 5 6 3\n",
    "names": SHEET + "f 1 2 3\ns 01\nf 1 3 4\ns 00\nf 1 2 4\ns\nf 2 3 4\ns On\nf 1 2 3\ns on\nf 3 4 1\n"
             "s 1 # a comment\nf 4 1 2\ns 12 7\nf 1 2 3\n",
    "relative": SHEET + "s 1\nf -4 -3 -2\nf -4 -2 -1\nv 2 0 0\ns 3\nf 2 -1 3\n",
    "polygons": SHEET + "v 2 0 0\nv 2 1 0\ns 1\nf 1 2 3 4\ns 2\nf 2 5 6 3 \ns 1\nf 1 2 5 6 3 4\n",
    "uvs": SHEET + "vt 0 0\nvt 1 0\nvt 1 1\ns 1\nf 1/1 2/2 3/3\nf 1 3/3 4\nf 1/ 2/1 4\n",
    "slashes": SHEET + "vt 0 0\ns 1\nf 1//1 2/1/ 3//\nf 1/1/1/1 3 4\n",
    "continued": SHEET + "s 1\nf 1 2 \\\n3\nf 1 \\\r\n3 4\n",
    "comments": "# a file\n" + SHEET + "# s 2\ns 1\n#f 1 2 3\nf 1 2 3 # half\nf 1 3 4#\ng a # b\nusemtl m\n",
    "spaces": SHEET.replace("v ", "  v\t") + "\ts 1\n f  1\t2   3  \nf\x0c1 3 4\n\x0bs 2\nf 1 2 4\n",
    "crlf": (SHEET + "s 1\nf 1 2 3\nf 1 3 4\n").replace("\n", "\r\n"),
    "sheet": SHEET + "s 1\nf 1 2 3\nf 3 2 1\nf 1 3 4\nf 4 3 1\nv 2 0 0\nf 2 5 3\n",
    "degenerate": SHEET + "s 1\nf 1 1 2\nf 1 2 3\ns off\nf 2 2 2\n",
    "signs": SHEET + "s 1\nf +1 2 3\nf 1 3 4\n",
    "latin": "o caf\xe9\n" + SHEET + "s 1\nf 1 2 3\nf 1 3 4\n",
    "after": SHEET + "s 1\nf 1 2 3\nf 1 3 4\nl 1 2\np 3\n# end",
    "no group": SHEET + "f 1 2 3\nf 1 3 4\ns 1\n",
    "normals": SHEET + "vn 0 0 1\ns 1\nf 1//1 2//1 3//1\n",
    "out of range": SHEET + "s 1\nf 1 2 9\n",
}


@pytest.mark.parametrize("name", CASES)
def test_smoothing_groups_write_what_the_line_pass_wrote(name):
    """Groups, `s off` / `s 0` / named ones, relative indices, polygons, v/vt and v//
    references, continued lines, comments, tabs and odd spaces, CRLF, a sheet drawn from both
    sides, faces of no area: the same text, byte for byte (so the same normals)."""
    data = CASES[name].encode("latin-1")
    try:
        fixed = scene._obj_checked(data)
    except ValueError:
        fixed = data  # (a file _obj_checked names an error in: still the same text back)
    assert scene._obj_smoothing_groups(fixed) == _reference(fixed)


def test_smoothing_groups_of_a_random_mesh_write_what_the_line_pass_wrote():
    """A few hundred triangles and quads in random groups (some off), some faces with uvs: the
    same text."""
    rng = np.random.default_rng(7)
    lines = [f"v {x:.4f} {y:.4f} {z:.4f}" for x, y, z in rng.normal(size=(60, 3))] + ["vt 0 0", "vt 1 1"]
    for k in range(400):
        if k % 9 == 0:
            lines.append(f"s {rng.choice(['off', '0', '1', '2', '3', '17'])}")
        refs = rng.choice(60, size=rng.choice([3, 4, 5]), replace=False) + 1
        lines.append("f " + " ".join(f"{r}/{k % 2 + 1}" if k % 3 == 0 else str(r) for r in refs))
    data = scene._obj_checked("\n".join(lines).encode())
    assert scene._obj_smoothing_groups(data) == _reference(data)


def _lines_run(data: bytes) -> int:
    """How many lines of app/scene.py run while _obj_smoothing_groups reads data."""
    count = 0

    def trace(frame, event, arg):
        nonlocal count
        if frame.f_code.co_filename == scene.__file__:
            if event == "line":
                count += 1
            return trace
        return None

    sys.settrace(trace)
    try:
        scene._obj_smoothing_groups(data)
    finally:
        sys.settrace(None)
    return count


def test_smoothing_groups_take_no_python_pass_over_the_faces():
    """The text is read as arrays: as many lines of Python run for 2000 faces as for 20 (a pass
    over the lines, ~8 s of a 1M-triangle file's load, ran some for each)."""
    def grid(n: int) -> bytes:
        v = "".join(f"v {i} {j} 0\n" for i in range(n + 1) for j in range(2))
        f = "".join(f"f {2 * i + 1} {2 * i + 3} {2 * i + 4}\nf {2 * i + 1} {2 * i + 4} {2 * i + 2}\n" for i in range(n))
        return ("s 1\n" + v + f + "s off\nf 1 2 3\n").encode()

    small, large = _lines_run(grid(10)), _lines_run(grid(1000))
    assert large < small + 60, (small, large)
