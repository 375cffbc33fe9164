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
