"""Which files a scene is made of, and a watcher that says when they have changed (the viewer's
reload: edit a scene .toml, re-export a glTF or repaint a texture, and the window follows).

`scene_files(path)` follows what the loaders read: a scene .toml's mesh files, textures, normal
maps and sky map; a .gltf's external buffers and images; an OBJ's material libraries and the
files their map statements name. (A .glb, PLY or STL is one file.) Files that do not exist are
left out, so a broken reference is the loader's error, not the watcher's.
"""

from __future__ import annotations

import json
import os
import time
import tomllib
from pathlib import Path
from urllib.parse import unquote

MTL_MAPS = ("map_", "bump", "norm", "disp", "decal", "refl")  # MTL statements whose last word is a file


def scene_files(path) -> list[Path]:
    """The scene file and every file it draws from that exists now, without duplicates."""
    path = Path(path)
    out: list[Path] = [path]
    if path.suffix.lower() == ".toml":
        from .scene import toml_text

        try:
            data = tomllib.loads(toml_text(path))
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
            data = {}
        refs = []
        meshes = data.get("mesh", [])
        for e in meshes if isinstance(meshes, list) else []:
            if isinstance(e, dict):
                refs += [e.get(k) for k in ("file", "texture", "normal_map")]
        sky = data.get("sky")
        if isinstance(sky, dict):
            refs.append(sky.get("envmap"))
        for rel in refs:
            if isinstance(rel, str):
                p = path.parent / rel
                out.append(p)
                out += mesh_files(p)
    else:
        out += mesh_files(path)
    seen, files = set(), []
    for p in out:
        key = os.path.normpath(p)
        if key not in seen and _is_file(p):
            seen.add(key)
            files.append(p)
    return files


def _is_file(p: Path) -> bool:
    """Path.is_file, False for a name the system refuses (too long: is_file raises OSError then)."""
    try:
        return p.is_file()
    except (OSError, ValueError):
        return False


def mesh_files(path: Path) -> list[Path]:
    """The files a mesh file reads besides itself (not checked for existence)."""
    suffix = path.suffix.lower()
    try:
        if suffix == ".gltf":
            doc = json.loads(path.read_bytes().decode("utf-8"))  # (UTF-8 as the loader reads it, whatever the locale)
            uris = [b.get("uri") for b in doc.get("buffers", []) if isinstance(b, dict)]
            uris += [i.get("uri") for i in doc.get("images", []) if isinstance(i, dict)]
            return [path.parent / unquote(u) for u in uris if isinstance(u, str) and not u.startswith("data:")]
        if suffix == ".obj":
            out = []
            for lib in _statements(path, ("mtllib",)):
                mtl = path.parent / " ".join(lib[1:])  # a library's name may hold spaces
                out.append(mtl)
                out += [mtl.parent / words[-1] for words in _statements(mtl, MTL_MAPS) if len(words) > 1]
            return out
    except (OSError, UnicodeDecodeError, ValueError, AttributeError):
        return []
    return []


def _statements(path: Path, starts: tuple[str, ...]) -> list[list[str]]:
    """Lines of an OBJ/MTL file whose first word starts with one of `starts`, split into words."""
    from .scene import as_utf8

    try:
        text = as_utf8(path.read_bytes()).decode("utf-8")  # as the loader reads them: a BOM left out, else Latin-1
    except OSError:
        return []
    lines = (line.strip() for line in text.splitlines())
    return [line.split() for line in lines if line.lower().startswith(starts)]


def _stamp(p: Path):
    try:
        st = p.stat()
    except OSError:
        return None  # gone (an editor between its delete and its write, or removed)
    return (st.st_mtime_ns, st.st_size, st.st_ino)


class FileWatcher:
    """Polls the files' modification stamps at most every `interval` seconds. `changed()` is True
    once after a change has settled: the new stamps seen on two polls in a row (an editor that
    writes a file in steps, or an exporter writing .gltf, .bin and images one after another, is
    reloaded once, when it is done)."""

    def __init__(self, files, interval: float = 0.5, clock=time.monotonic):
        self.interval, self.clock = float(interval), clock
        self.watch(files)

    def watch(self, files) -> None:
        """Watch these files from now on (after a reload: the new scene's list)."""
        self.files = [Path(p) for p in files]
        self.stamps = self._stamps()
        self._pending = None
        self._last = self.clock()

    def _stamps(self) -> dict:
        return {str(p): _stamp(p) for p in self.files}

    def changed(self) -> bool:
        now = self.clock()
        if now - self._last < self.interval:
            return False
        self._last = now
        stamps = self._stamps()
        if stamps == self.stamps:
            self._pending = None
            return False
        if stamps != self._pending:  # still changing (or first seen): look again next time
            self._pending = stamps
            return False
        self.stamps, self._pending = stamps, None
        return True
