"""GLSL files under shaders/: #include with a cycle guard, stage defines, errors in file:line form.

The flattened text keeps a line map (flattened line -> file, line), so the driver's error log
("0:12(3): error: ...") maps back to `shaders/<file>:<line>` of the original file. (`#line L N`
source numbers were tried first: Mesa reports source 0 for errors inside included functions.)
"""

from __future__ import annotations

import re
from contextlib import contextmanager
from pathlib import Path

import moderngl
import numpy as np

from . import SHADER_DIR
from .errors import ShaderError

_INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"\s*$')
_VERSION = re.compile(r"^\s*#\s*version\b")
# Mesa: "0:12(3): error: ..."; NVIDIA: "0(12) : error C1008: ..."; AMD/others: "ERROR: 0:12: ..."
_LOG_LINE = [
    re.compile(r"^(?P<src>\d+):(?P<line>\d+)\(\d+\):\s*(?P<msg>.*)$"),
    re.compile(r"^(?P<src>\d+)\((?P<line>\d+)\)\s*:\s*(?P<msg>.*)$"),
    re.compile(r"^(?:ERROR|WARNING):\s*(?P<src>\d+):(?P<line>\d+):\s*(?P<msg>.*)$"),
]

STAGE_DEFINES = {
    "vertex_shader": "VERTEX_SHADER",
    "fragment_shader": "FRAGMENT_SHADER",
    "geometry_shader": "GEOMETRY_SHADER",
    "compute_shader": "COMPUTE_SHADER",
}


class Source:
    """A flattened GLSL source and, for each of its lines, the original (file, line)."""

    def __init__(self, text: str, files: list[str], line_map: list[tuple[str, int]]):
        self.text = text
        self.files = files
        self.line_map = line_map

    def origin(self, flat_line: int) -> tuple[str, int]:
        if 1 <= flat_line <= len(self.line_map):
            return self.line_map[flat_line - 1]
        return (self.files[0], flat_line)

    def explain(self, log: str) -> str:
        """The driver log rewritten as `shaders/<file>:<line>: <message>`, first error first."""
        out = []
        for raw in log.splitlines():
            raw = raw.strip()
            for pat in _LOG_LINE:
                m = pat.match(raw)
                if m:
                    name, line = self.origin(int(m.group("line")))
                    out.append(f"{name}:{line}: {m.group('msg')}")
                    break
        errors = [o for o in out if "error" in o.lower()]
        return (errors or out or [log.strip().splitlines()[0] if log.strip() else "unknown error"])[0]


class ShaderLibrary:
    """Loads and caches programs from GLSL files under `root`.

    A program is compiled once per source text (its files, includes and defines as they read
    now: a shader file edited is compiled again, the next time a pass asks for it) and is the
    library's: the passes and every Frame made with the library share it, none releases it;
    release() does, with the library (a Frame made without one makes its own and releases it;
    the viewer keeps one for all the Frames it shows). (Each Frame compiled its programs again,
    18 in a built-in scene at the default settings (`compiled` after its first render): a viewer
    reload grew the process in the driver, and took the compile time again.)

    A program a Frame asked for (inside using(), as a Frame's passes do) whose source text was
    superseded since (its files edited: the same files and defines read to another text) is
    released once every Frame that asked for it is released (let_go): a long session of shader
    edits and reloads kept every text ever compiled, without bound (the viewer's buffer view is a
    user too, let go at each reload). One asked for outside any user's (a script's) is kept
    until release()."""

    def __init__(self, ctx: moderngl.Context, root: Path = SHADER_DIR):
        self.ctx = ctx
        self.root = Path(root)
        self.compiled = 0  # programs compiled so far (the viewer leaves frames that compiled out of its FPS)
        self._programs: dict[tuple, Program] = {}  # (stage, source text) pairs -> its program
        self._latest: dict[tuple, tuple] = {}  # a request (its files and defines) -> the key of its text as read last
        self._users: dict[tuple, set] = {}  # key -> the users (Frames) that asked for it and are not let go
        self._kept: set[tuple] = set()  # keys asked for outside any user's using(): kept until release()
        self._user = None  # the user asking now (using())

    def _label(self, path: Path) -> str:
        try:
            return "shaders/" + path.resolve().relative_to(self.root.resolve()).as_posix()
        except ValueError:
            return str(path)

    def source(self, name: str, defines: dict | None = None) -> Source:
        """Flatten `name` (relative to root) with its includes; defines go right after #version."""
        files: list[str] = []
        chunks: list[str] = []
        line_map: list[tuple[str, int]] = []
        defines = defines or {}

        def emit(text: str, label: str, no: int) -> None:
            chunks.append(text)
            line_map.append((label, no))

        def expand(path: Path, stack: tuple[Path, ...]) -> None:
            if not path.is_file():
                where = self._label(stack[-1]) if stack else "shader"
                raise ShaderError(f"{where}: include file {self._label(path)} not found")
            if path.resolve() in stack:
                chain = " -> ".join(self._label(p) for p in (*stack, path.resolve()))
                raise ShaderError(f"{self._label(path)}: #include cycle: {chain}")
            label = self._label(path)
            files.append(label)
            lines = path.read_text().splitlines()
            seen_version = False
            for no, line in enumerate(lines, start=1):
                m = _INCLUDE.match(line)
                if m:
                    expand(path.parent / m.group(1), (*stack, path.resolve()))
                elif not stack and _VERSION.match(line) and not seen_version:
                    seen_version = True
                    emit(line, label, no)
                    for key, val in defines.items():
                        emit(f"#define {key} {val}" if val is not None else f"#define {key}", label, no)
                else:
                    emit(line, label, no)
            if not stack and not seen_version:
                raise ShaderError(f"{self._label(path)}:1: missing #version")

        expand(self.root / name, ())
        return Source("\n".join(chunks) + "\n", files, line_map)

    def program(self, defines: dict | None = None, **stages: str) -> "Program":
        """The program of these files and defines, compiled and linked when first asked for (the
        library's: see the class), e.g. program(vertex_shader="fullscreen.vert", fragment_shader="x.frag")."""
        sources = {}
        for stage, name in stages.items():
            d = {STAGE_DEFINES[stage]: None, **(defines or {})}
            sources[stage] = self.source(name, d)

        def make():
            try:
                prog = self.ctx.program(**{k: s.text for k, s in sources.items()})
            except moderngl.Error as exc:
                raise ShaderError(_explain_any(str(exc), sources) + _variant(defines)) from None
            return Program(prog, "+".join(stages.values()) + _variant(defines))

        request = (tuple(stages.items()), _defines_key(defines))
        return self._cached(tuple((stage, s.text) for stage, s in sources.items()), make, request)

    def compute(self, name: str, defines: dict | None = None) -> "Program":
        """A compute program (cached as program() caches)."""
        src = self.source(name, {"COMPUTE_SHADER": None, **(defines or {})})

        def make():
            try:
                prog = self.ctx.compute_shader(src.text)
            except moderngl.Error as exc:
                raise ShaderError(_explain_any(str(exc), {"compute_shader": src}) + _variant(defines)) from None
            return Program(prog, name + _variant(defines))

        return self._cached((("compute_shader", src.text),), make, ((("compute_shader", name),), _defines_key(defines)))

    def _cached(self, key: tuple, make, request: tuple) -> "Program":
        """The program of these sources, compiled by make() when there is none (or it was released),
        and the user's (using()); `request`'s text read last: one it read before is superseded."""
        prog = self._programs.get(key)
        if prog is None or prog.released:
            prog = self._programs[key] = make()
            self.compiled += 1
        if self._user is None:
            self._kept.add(key)
        else:
            self._users.setdefault(key, set()).add(self._user)
        old, self._latest[request] = self._latest.get(request), key
        if old not in (None, key):
            self._sweep()
        return prog

    @contextmanager
    def using(self, user):
        """The programs asked for inside are `user`'s (a Frame's token, the buffer view's): see the class."""
        outer, self._user = self._user, user
        try:
            yield self
        finally:
            self._user = outer

    def let_go(self, user) -> None:
        """`user` (a Frame being released, the buffer view at a reload) holds none of its programs
        now: those superseded that no other user asked for are released."""
        for users in self._users.values():
            users.discard(user)
        self._sweep()

    def _sweep(self) -> None:
        """Release the programs whose text was superseded and that no user holds, none kept."""
        current = set(self._latest.values())
        for key in [k for k, users in self._users.items() if not users and k not in current and k not in self._kept]:
            del self._users[key]
            prog = self._programs.pop(key, None)
            if prog is not None:
                prog.release()

    @property
    def alive(self) -> int:
        """How many programs the library holds now (compiled and not released)."""
        return sum(not p.released for p in self._programs.values())

    def release(self) -> None:
        """Release every program compiled (the Frames that used them released first)."""
        for prog in self._programs.values():
            prog.release()
        self._programs.clear()
        self._latest.clear()
        self._users.clear()
        self._kept.clear()


def _defines_key(defines: dict | None) -> tuple:
    """Defines as a key of a request (ShaderLibrary._latest), their order kept (the text's)."""
    return tuple((k, repr(v)) for k, v in (defines or {}).items())


def _variant(defines: dict | None) -> str:
    """' (with GLASS, SKY_MODE=1)': which of a shader's variants an error is of (a pass may compile
    one file with several sets of defines); '' without defines."""
    if not defines:
        return ""
    return " (with " + ", ".join(k if v is None else f"{k}={v}" for k, v in defines.items()) + ")"


def _explain_any(log: str, sources: dict[str, Source]) -> str:
    low = log.lower()
    for stage, src in sources.items():
        if stage.split("_")[0] in low:
            return src.explain(log)
    if "link" in low:
        names = "+".join(s.files[0] for s in sources.values())
        return f"{names}: link error: {log.strip().splitlines()[-1]}"
    return next(iter(sources.values())).explain(log)


class Program:
    """A compiled program whose uniforms must exist: setting a missing one is an error with its name."""

    def __init__(self, glo, name: str):
        self.glo = glo
        self.name = name
        self._units: dict[str, int] = {}

    def _member(self, key: str):
        try:
            return self.glo[key]
        except KeyError:
            raise ShaderError(f"{self.name}: uniform '{key}' is not an active uniform of the program") from None

    def set(self, **values) -> "Program":
        """Set uniforms by name; numpy matrices are given row-major (M @ v) and sent transposed."""
        for key, val in values.items():
            member = self._member(key)
            if isinstance(val, np.ndarray):
                arr = np.ascontiguousarray(val.T if val.ndim == 2 else val, dtype=member_dtype(member, val))
                member.write(arr.tobytes())
            elif isinstance(val, (bool, np.bool_)):
                member.value = int(val)
            else:
                member.value = val
        return self

    def textures(self, **textures) -> "Program":
        """Bind textures to the samplers of the same names, one unit each in declaration order."""
        for key, tex in textures.items():
            unit = self._units.setdefault(key, len(self._units))
            self._member(key).value = unit
            tex.use(location=unit)
        return self

    def unit(self, name: str) -> int:
        """The texture unit of sampler `name` (set on the program), for a sampler object bound by hand."""
        unit = self._units.setdefault(name, len(self._units))
        self._member(name).value = unit
        return unit

    def run(self, gx: int, gy: int = 1, gz: int = 1) -> None:
        self.glo.run(gx, gy, gz)

    @property
    def released(self) -> bool:
        """True once release() ran (a caller that released a library's program: compiled again)."""
        return isinstance(self.glo.mglo, moderngl.InvalidObject)

    def release(self) -> None:
        self.glo.release()


def member_dtype(member, val: np.ndarray):
    gl_type = getattr(member, "gl_type", None)
    if gl_type in (0x1404, 0x8B53, 0x8B54, 0x8B55):  # int, ivec2..4
        return np.int32
    if gl_type in (0x1405, 0x8DC6, 0x8DC7, 0x8DC8):  # uint, uvec2..4
        return np.uint32
    return np.float32
