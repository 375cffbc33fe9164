"""Which files a scene is made of, and a watcher that says when they have changed (the viewer's
reload: edit a scene .toml, re-export a glTF or repaint a texture, and the window follows).

`scene_files(path)` follows what the loaders read: a scene .toml's mesh files, textures, normal
maps and sky map; a .gltf's external buffers and images; an OBJ's material libraries and the
files their map statements name, found as the loader finds them (app/scene.py: `mtllib a.mtl
b.mtl`, Windows separators, a map beside the OBJ rather than its library). (A .glb, PLY or STL
is one file.) Files that do not exist are left out, so a broken reference is the loader's error,
not the watcher's; `missing=True` keeps them (the viewer watches them: a mesh the scene names
before it is exported reloads the scene when it appears).
"""

from __future__ import annotations

import json
import os
import time
import tomllib
from pathlib import Path
from urllib.parse import unquote


def scene_files(path, missing: bool = False) -> list[Path]:
    """The scene file and every file it draws from that exists now, without duplicates; with
    `missing`, also those it names that are not there (yet)."""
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
        try:
            key = os.path.realpath(p)  # (the loader names some files by their resolved path)
        except ValueError:  # (a NUL in the name: no file has it)
            continue
        if key not in seen and (missing or _is_file(p)):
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
            # the loader's own reading of the libraries and their maps (a reading of its own here
            # watched "a.mtl b.mtl" as one file, `mats\room.mtl` and a map beside the OBJ not at all)
            from .scene import MTL_VALUES, _mtl_file, _mtl_libraries, _mtl_statements

            libs, _ = _mtl_libraries(path, path.read_bytes())
            out = [path.parent / lib.replace("\\", "/") for lib in libs]
            try:
                for lib, _, keyword, _, ref in _mtl_statements(path, libs):
                    if keyword is not None and keyword not in MTL_VALUES.values() and ref:  # (maps: their files)
                        found = _mtl_file(path, lib, ref)
                        out.append(found if found is not None else (path.parent / lib.replace("\\", "/")).parent / ref)
            except ValueError:  # (a library it cannot read, UTF-16: the libraries still watched, for the fix)
                pass
            return out
    except (OSError, UnicodeDecodeError, ValueError, AttributeError):
        return []
    return []


def _stamp(p: Path):
    try:
        st = p.stat()
    except (OSError, ValueError):
        return None  # gone (an editor between its delete and its write, or removed)
    return (st.st_mtime_ns, st.st_size, st.st_ino)


def stamps(files) -> dict:
    """The files' modification stamps now (None: not there), for FileWatcher.watch(files, stamps)."""
    return {str(p): _stamp(Path(p)) for p in files}


class FileWatcher:
    """Polls the files' modification stamps at most every `interval` seconds. `changed()` is True
    once after a change has settled: the new stamps seen on two polls in a row (an editor that
    writes a file in steps, or an exporter writing .gltf, .bin and images one after another, is
    reloaded once, when it is done)."""

    def __init__(self, files, interval: float = 0.5, clock=time.monotonic):
        self.interval, self.clock = float(interval), clock
        self.watch(files)

    def watch(self, files, since: dict | None = None) -> None:
        """Watch these files from now on (after a reload: the new scene's list), against the
        stamps `since` (stamps(), taken before the files were read: a file saved again while the
        scene loaded is a change, seen at the next looks) where it has them, else their stamps now."""
        self.files = [Path(p) for p in files]
        now = self._stamps()
        self.stamps = now if since is None else {k: since.get(k, v) for k, v in now.items()}
        self._pending = None
        self._last = self.clock()

    def _stamps(self) -> dict:
        return stamps(self.files)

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
