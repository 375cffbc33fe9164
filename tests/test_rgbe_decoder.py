"""The .hdr scanline decoder against a straightforward pure-Python one written from Radiance's
color.c (freadcolrs, oldreadcolrs), on random files of many widths: new-style run-length with
runs of every length (those of 128 or more split at 127), literals of up to 128 and of 0, flat
and old-style run-length scanlines, and files mixing them scanline by scanline, as Radiance's
reader takes them (its writer stores widths under 8 or over 32767 flat)."""

from __future__ import annotations

import numpy as np
import pytest

from app import images
from test_light_probes import _old_rle  # (old-style run-length, as Radiance wrote it before 1991)

MINELEN, MAXELEN = 8, 0x7FFF  # Radiance's color.c: the widths a new-style scanline may have


def reference_decode(data: bytes, ns: int, sl: int) -> np.ndarray:
    """(ns, sl, 4) uint8: ns scanlines of sl pixels from data, one at a time as Radiance's
    freadcolrs reads them: new-style when the width allows it and the scanline starts (2, 2, hi,
    lo) with hi < 128, else oldreadcolrs (a pixel (1, 1, 1, n) repeats the one before it n << shift
    times, shift 8 more for each repeat right before it)."""
    out = [[[0] * 4 for _ in range(sl)] for _ in range(ns)]
    i = 0
    for y in range(ns):
        row = out[y]
        if MINELEN <= sl <= MAXELEN and data[i] == 2 and data[i + 1] == 2 and not data[i + 2] & 0x80:
            assert (data[i + 2] << 8 | data[i + 3]) == sl, "length mismatch"
            i += 4
            for ch in range(4):
                x = 0
                while x < sl:
                    code, literal = data[i], data[i] <= 128  # (over 128: a run of code & 127)
                    i += 1
                    n = code if literal else code & 127
                    assert x + n <= sl, "overrun"
                    for _ in range(n):
                        row[x][ch] = data[i]
                        x += 1
                        i += literal
                    i += not literal
        else:
            x, shift = 0, 0
            while x < sl:
                px = list(data[i:i + 4])
                i += 4
                if px[:3] == [1, 1, 1]:
                    n = px[3] << shift
                    assert 0 < x and x + n <= sl, "bad repeat"
                    for _ in range(n):
                        row[x] = list(row[x - 1])
                        x += 1
                    shift += 8
                else:
                    row[x] = px
                    x += 1
                    shift = 0
    return np.array(out, np.uint8).reshape(ns, sl, 4)


def _random_pixels(rng, ns: int, sl: int) -> np.ndarray:
    """(ns, sl, 4) RGBE pixels with runs of many lengths: each scanline pieces of 1 to 300 equal
    pixels (a run of a channel alone too), zero pixels, none of (1, 1, 1, n) (a repeat)."""
    px = np.zeros((ns, sl, 4), np.uint8)
    for y in range(ns):
        x = 0
        while x < sl:
            n = int(min(sl - x, rng.choice([1, 2, 3, 4, 126, 127, 128, 129, 254, 255, 256, 300])
                        if rng.random() < 0.5 else rng.integers(1, 20)))
            v = rng.integers(0, 256, 4) if rng.random() < 0.9 else np.zeros(4, np.int64)
            v[0] = max(v[0], 128) if v[3] else 0  # (a normalised mantissa or none: no (1, 1, 1, n))
            px[y, x:x + n] = v
            if rng.random() < 0.3:
                px[y, x:x + n, int(rng.integers(1, 4))] = rng.integers(0, 256, n)  # one channel not a run
            x += n
    return px


def _new_style(rng, row: np.ndarray) -> bytes:
    """One scanline in new-style run-length, its channels cut at random into runs (128 + n, b) of
    1 to 127 equal bytes (longer ones split at 127) and literals (n, n bytes) of 0 to 128."""
    sl = len(row)
    out = bytearray([2, 2, sl >> 8, sl & 255])
    for ch in range(4):
        c, x = row[:, ch].tolist(), 0
        while x < sl:
            n = 1
            while x + n < sl and c[x + n] == c[x]:
                n += 1
            if rng.random() < (0.8 if n >= 2 else 0.1):  # (a run of 1, 129 then its byte, is legal too)
                k = min(n, 127)
                out += bytes([128 + k, c[x]])
                x += k
            else:
                k = int(min(sl - x, rng.integers(0, 129)))
                out += bytes([k] + c[x:x + k])
                x += k
    return bytes(out)


def _encode(rng, px: np.ndarray, kinds: str) -> bytes:
    """px's scanlines, each of a kind drawn from kinds: n(ew-style), f(lat) or o(ld-style); a
    width outside 8..32767 has no new-style ones."""
    sl, out = px.shape[1], bytearray()
    for row in px:
        kind = rng.choice(list(kinds if MINELEN <= sl <= MAXELEN else kinds.replace("n", "") or "f"))
        if kind == "n":
            out += _new_style(rng, row)
        elif kind == "o":
            out += _old_rle(row[None])
        else:
            out += row.tobytes()
    return bytes(out)


WIDTHS = [1, 2, 7, 8, 9, 127, 128, 129, 255, 256, 257, 383, 1000, 4095, 32767, 32768]


def _check(tmp_path, px: np.ndarray, data: bytes) -> None:
    ns, sl = px.shape[:2]
    want = reference_decode(data, ns, sl)
    np.testing.assert_array_equal(want, px)  # (the encoders' own check)
    (tmp_path / "x.hdr").write_bytes(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y %d +X %d\n" % (ns, sl) + data)
    got = images.read_rgbe_pixels(tmp_path / "x.hdr")
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("sl", WIDTHS)
@pytest.mark.parametrize("kinds", ["n", "f", "o"], ids=["new-style", "flat", "old-style"])
def test_one_kind_of_scanline_decodes_as_the_reference(tmp_path, sl, kinds):
    """Every scanline of one kind (new-style for widths 8..32767; the others flat, as Radiance writes
    them), at widths on both sides of 8, 128, 256 and 32767."""
    rng = np.random.default_rng(sl * 7 + len(kinds))
    px = _random_pixels(rng, 3, sl)
    _check(tmp_path, px, _encode(rng, px, kinds))


@pytest.mark.parametrize("sl", [8, 9, 200, 256, 1000, 4095, 32767])
@pytest.mark.parametrize("seed", [1, 2])
def test_scanlines_of_mixed_kinds_decode_as_the_reference(tmp_path, sl, seed):
    """Radiance's reader takes each scanline's kind by its first bytes: a file may mix new-style,
    flat and old-style scanlines (the first of any kind)."""
    rng = np.random.default_rng(seed * 100003 + sl)
    px = _random_pixels(rng, 6, sl)
    _check(tmp_path, px, _encode(rng, px, "nfo"))


@pytest.mark.parametrize("first, rest", [("f", "n"), ("o", "n"), ("n", "o")],
                         ids=["flat-then-new-style", "old-style-then-new-style", "new-style-then-old-style"])
def test_a_file_whose_scanlines_change_kind_reads(tmp_path, first, rest):
    """A first scanline of one kind, the others of another, in fewer bytes than a file of the
    first kind alone would take (the length check before allocating took the first scanline's
    kind for the file's: a short flat file, or one of too few new-style scanlines)."""
    rng = np.random.default_rng(11)
    px = rng.integers(2, 256, (40, 20, 4)).astype(np.uint8) | np.array([128, 0, 0, 0], np.uint8)  # (no byte 1)
    px = np.repeat(px, 50, axis=1)  # 1000 pixels in runs of 50
    if rest == "o":
        px[1:] = px[1:, :1]  # (a scanline of one pixel: 12 bytes old-style, 68 new-style at least)
    data = _encode(rng, px[:1], first) + _encode(rng, px[1:], rest)
    assert len(data) < 40 * (4 + 8 * 8) if rest == "o" else len(data) < px.size
    _check(tmp_path, px, data)


def test_the_edge_codes_decode_as_the_reference(tmp_path):
    """Each channel of a 300-pixel scanline: a literal of 0, a run of 127 (255), a literal of 128
    (128), a run of 1 (129), a run of 44 (172): 300 pixels."""
    rng = np.random.default_rng(9)
    row = np.zeros((300, 4), np.uint8)
    data = bytearray([2, 2, 300 >> 8, 300 & 255])
    for ch in range(4):
        lit = rng.integers(0, 256, 128).astype(np.uint8)
        a, b, c = rng.integers(0, 256, 3).tolist()
        row[:, ch] = np.concatenate([[a] * 127, lit, [b], [c] * 44])
        data += bytes([0, 255, a, 128]) + lit.tobytes() + bytes([129, b, 172, c])
    _check(tmp_path, row[None], bytes(data))
