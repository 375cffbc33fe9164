"""The files a command writes: checked before any work (an existing directory in a file's place,
a parent that is not a writable directory), then written as temporary files beside their
targets and renamed into place together, so that a run that fails leaves nothing half-written.
A device or pipe (/dev/stdout, /dev/null, a FIFO) is written into instead, before the renames; a
symbolic link to a file has that file written (beside it, renamed onto it), the link kept; a file
written again keeps its permissions (and its owner and group, where this process may give
them); a read-only one (no write bit: refuse_read_only) is refused and kept. The clean-up of a
run that fails is not cut short by a second Ctrl-C or SIGTERM, nor by a first one after an
error: that one comes after the clean-up; one during the renames takes them all back, one as a
file is made comes once it is counted (interrupts.deferred)."""

from __future__ import annotations

import os
import shutil
import stat
import sys
import tempfile
import warnings
from contextlib import contextmanager, nullcontext, redirect_stdout
from contextvars import ContextVar
from pathlib import Path

from . import interrupts
from .errors import UnwritableOutput, UserError


def _name(path, flag: str | None) -> str:
    return f"{flag} {path}" if flag else str(path)


def _probe(parent: Path, name: str, target: Path | None = None) -> None:
    """UserError unless a file can be created in the directory `parent` (tried: permissions,
    read-only file systems and /proc all say no only when one is made); with `target`, one named
    as its temporary file will be (Outputs.temp), so that a name too long for it fails here."""
    marks = dict(prefix=f".{_short(target)}.", suffix=target.suffix[:16]) if target is not None else \
        dict(prefix=".radiance-probe.")
    with interrupts.deferred(raise_after=True):  # (a signal as mkstemp returned left the file)
        try:
            fd, tmp = tempfile.mkstemp(dir=parent, **marks)
        except OSError as exc:
            raise UserError(f"{name}: cannot write in {parent} ({exc.strerror or exc})") from None
        os.close(fd)
        os.unlink(tmp)


def _writable_parent(path: Path, name: str, target: Path | None = None) -> None:
    parent = path.parent
    if parent.is_dir():
        _probe(parent, name, target)
    elif parent.exists():
        raise UserError(f"{name}: {parent} is not a directory")
    else:
        raise UserError(f"{name}: directory {parent} does not exist")


def is_stream(path: Path) -> bool:
    """Whether `path` (or what its link names) is a device, pipe or socket (/dev/null,
    /dev/stdout's pipe, a FIFO), or one of this process's file descriptors whatever it is
    (/dev/stdout redirected to a file): written into, not replaced (a file renamed onto it would
    replace the node or the link itself, as root /dev/null or /dev/stdout)."""
    try:
        mode = path.stat().st_mode
    except OSError:
        return False
    return not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)) or _own_fd(path) is not None


def _own_fd(path: Path) -> int | None:
    """The number of this process's file descriptor that `path` names through its links
    (/dev/stdout -> /proc/self/fd/1, /dev/fd/2), else None."""
    p = Path(path)
    for _ in range(40):  # (the kernel's limit of links followed)
        if not p.is_symlink():
            return None
        parent = Path(os.path.realpath(p.parent))  # (/proc/self: /proc/PID)
        if (parent.name == "fd" and p.name.isdigit() and parent.parent.parent == Path("/proc")
                and parent.parent.name == str(os.getpid())):
            return int(p.name)
        p = p.parent / os.readlink(p)
    return None


def names_stdout(path) -> bool:
    """Whether the output `path` is this process's standard output: a link to its descriptor 1
    (/dev/stdout, /dev/fd/1, /proc/self/fd/1), or the very pipe, device or file that it is.
    Not where stdout is the null device (`> /dev/null`: nothing reads it, and the lines that
    would go to stderr instead were news there, `--json /dev/null > /dev/null` no longer quiet)."""
    p = Path(path)
    try:  # (a name too long, a NUL in it: not stdout; the output's own check says what is wrong)
        if _null_device(1):
            return False
        return _own_fd(p) == 1 or os.path.samestat(p.stat(), os.fstat(1))
    except (OSError, ValueError):
        return False


def _null_device(fd: int) -> bool:
    """Whether the descriptor `fd` is open on the null device (/dev/null: its device number)."""
    try:
        st = os.fstat(fd)
        return stat.S_ISCHR(st.st_mode) and st.st_rdev == os.stat(os.devnull).st_rdev
    except OSError:
        return False


def _write_into(tmp: Path, target: Path) -> None:
    """Copy the temporary file `tmp` into the stream `target`; into one of this process's file
    descriptors through that descriptor, after what Python holds for stdout and stderr (opened
    anew, a file stdout is redirected to was written from its start, over the lines printed, and
    a pipe got the bytes before the lines still buffered)."""
    fd = _own_fd(target)
    for f in (sys.stdout, sys.stderr) if fd is not None else ():
        if f is not None:
            f.flush()
    with open(tmp, "rb") as src, (open(target, "wb") if fd is None else os.fdopen(os.dup(fd), "wb")) as dst:
        shutil.copyfileobj(src, dst)


@contextmanager
def _as_user_error(name: str, keep=()):
    """An OSError in the block (a name too long, a full disk) or an UnwritableOutput as a UserError
    naming the output; those of the types `keep` left as they are."""
    try:
        yield
    except keep:
        raise
    except UnwritableOutput as exc:
        raise UserError(f"{name}: {exc}") from None
    except OSError as exc:
        raise UserError(f"{name}: cannot write ({exc.strerror or exc})") from None


def check_file(path, flag: str | None = None, suffixes: tuple[str, ...] | None = None) -> None:
    """UserError before any work unless `path` can be written as a file: not an existing
    directory, in a writable directory (or a device or pipe it may write into: /dev/stdout),
    with one of `suffixes` (lower case, '.png') if given."""
    p, name = Path(path), _name(path, flag)
    if str(path) == "-":  # (written as a file named '-', as `radiance info SCENE --json - | jq .` would not expect)
        give = "/dev/stdout" if suffixes is None else f"a {' or '.join(suffixes)} file"  # (/dev/stdout has no suffix)
        raise UserError(f"{name}: '-' would be a file of that name, not stdout: give {give} (or ./- for the file)")
    if suffixes is not None and p.suffix.lower() not in suffixes:
        raise UserError(f"{name}: written as {' or '.join(suffixes)}, not "
                        f"{p.suffix or 'a file without a suffix'}")
    with _as_user_error(name):
        _check_file(p, name)


def _check_file(p: Path, name: str) -> None:
    if p.is_dir():
        raise UserError(f"{name}: is a directory (give a file name)")
    if is_stream(p):
        if not os.access(p, os.W_OK):
            raise UserError(f"{name}: cannot write (Permission denied)")
        return
    real = _through_links(p, name)
    # (/dev/stdout, /dev/fd/N, /proc/self/fd/N of a descriptor that is open: is_stream)
    if real.name.isdigit() and Path(os.path.realpath(real.parent)) == Path(f"/proc/{os.getpid()}/fd"):
        what = {"0": " (stdin)", "1": " (stdout)", "2": " (stderr)"}.get(real.name, "")
        raise UserError(f"{name}: names file descriptor {real.name}{what}, which is not open")
    _writable_parent(real, name, real)
    refuse_read_only(real, name)  # (after: a directory that cannot be written in says so first)


def refuse_read_only(p: Path, name: str) -> None:
    """UserError where the existing file or directory `p` is protected: no write bit in its mode
    (`chmod a-w`, 0444; root, whom the bits do not stop, and a rename, which replaces a file
    whatever its mode, wrote over it), or one this process may not write. Kept as it is, as cp
    refuses it; nothing is said of a path that does not exist."""
    try:
        st = os.stat(p)
    except OSError:
        return
    if not st.st_mode & 0o222:
        what = "directory" if stat.S_ISDIR(st.st_mode) else "file"
        raise UserError(f"{name}: the {what}{'' if name.endswith(str(p)) else f' {p}'} is read-only "
                        f"(mode {stat.S_IMODE(st.st_mode):04o}), left as it is (chmod u+w it to write it again)")
    if not os.access(p, os.W_OK):
        raise UserError(f"{name}: cannot write (Permission denied)")


def _through_links(path: Path, name: str) -> Path:
    """The file that `path` names through its symbolic links, `path` itself where it is none: the
    new content goes there, the link stays a link (as a shell's `>` and most tools do; renamed
    onto the link's own name, the file replaced the link). A dangling link names the file it
    would be, made in that directory (GNU cp refuses it; `>` and open() make it); UserError
    where that directory does not exist, or for a loop of links."""
    if not os.path.islink(path):
        return path
    try:
        os.stat(path)
    except FileNotFoundError:
        real = Path(os.path.realpath(path))
        if not real.parent.is_dir():
            to = os.readlink(path)
            if os.path.islink(path.parent / to):  # (a chain: the directory is the last one's, not to's)
                to = f"{to}, a link to {real}"
            raise UserError(f"{name}: a symbolic link to {to}, whose directory {real.parent} does not exist") from None
        return real
    except OSError as exc:  # (ELOOP: a loop of links)
        raise UserError(f"{name}: cannot write ({exc.strerror or exc})") from None
    return Path(os.path.realpath(path))


def same_file(path) -> str:
    """The key that two names of one file share (through links, `..` and linked directories)."""
    # (realpath: Path.resolve raised RuntimeError, a traceback, on a loop of links)
    return os.path.normcase(os.path.realpath(path))


def check_distinct(named, inputs=()) -> None:
    """UserError before any work when two outputs of one run are one file (the second would
    overwrite the first) or an output is one of the run's inputs: `named` and `inputs` are
    (path, flag) pairs; None paths are left out."""
    _distinct([(p, _name(p, flag)) for p, flag in named if p is not None],
              [(p, _name(p, flag)) for p, flag in inputs if p is not None])


def _distinct(named, inputs=(), seen=None) -> None:
    """check_distinct's check, of (path, its name for errors) pairs; `seen` (file key -> name,
    added to): the paths already checked, which `named` must not repeat either."""
    seen = {} if seen is None else seen
    read = set()
    for p, name in inputs:
        key = same_file(p)
        seen.setdefault(key, name)
        read.add(key)
    for p, name in named:
        key = same_file(p)
        if key in seen and (key in read or not is_stream(Path(p))):  # (two outputs into /dev/null
            # or one pipe follow each other there: neither overwrites the other)
            raise UserError(f"{name}: the same file as {seen[key]} (one would overwrite the other)")
        seen[key] = name


def scene_inputs(*scenes) -> list[tuple[Path, str]]:
    """The files the scenes are read from (the scene file, its meshes, material libraries,
    textures and sky map) as check_distinct's inputs: an output must not overwrite one of them.
    A scene that does not resolve gives none (the loader says why, later)."""
    from .errors import SceneError
    from .scene import resolve_scene_path
    from .watch import scene_files

    found = []
    for s in scenes:
        try:
            path = resolve_scene_path(str(s))
        except SceneError:
            continue
        found += [(f, "the scene's file") for f in scene_files(path)]
    return found


def check_dir(path, flag: str | None = None, made: bool = True) -> None:
    """UserError before any work unless `path` is, or (`made`: it will be made) can be made as, a
    writable directory."""
    p, name = Path(path), _name(path, flag)
    if str(path) == "-":  # (made as a directory named '-', as check_file refuses a file of that name)
        raise UserError(f"{name}: '-' would be a directory of that name, not stdout: give a directory (or ./- for "
                        "that one)")
    with _as_user_error(name):
        _check_dir(p, name, made)


def _check_dir(p: Path, name: str, made: bool) -> None:
    if p.exists() and not p.is_dir():
        raise UserError(f"{name}: is a file, not a directory")
    if p.is_dir():
        _probe(p, name)
        refuse_read_only(p, name)
        return
    top = p
    while True:
        if os.path.islink(p):  # (not there: mkdir could not make it, 'File exists' after the work)
            raise UserError(f"{name}: {p} is a symbolic link to {os.readlink(p)}, which does not exist")
        if p.parent.exists() or p.parent == p:
            break
        p = p.parent
    if not made and p.parent.is_dir():  # (else, a file above it: _writable_parent names that)
        raise UserError(f"{name}: directory {top} does not exist")
    _writable_parent(p, name)


def _open_mode(path, target: Path) -> None:
    """The mode of the file `target` is now (as writing into it, or cp, keeps it: a file made
    0600 or group-writable on purpose became 0644), and its owner and group where this process
    may give them (root: a user's 0600 file became root's, unreadable to that user); else the
    mode a plain open() would give (mkstemp makes files 0600), the umask applied. A group that
    cannot be kept gets no more than a new file's group bits (they would be another group's)."""
    try:
        st = os.stat(target)
    except OSError:
        st = None
    if st is None or not stat.S_ISREG(st.st_mode):
        os.chmod(path, _new_mode())
        return
    mode = stat.S_IMODE(st.st_mode)
    try:  # (before the chmod: a chown clears the set-user-ID and set-group-ID bits)
        os.chown(path, st.st_uid if os.geteuid() == 0 else -1, st.st_gid)
    except PermissionError:  # (a group this user is not in, a file system without owners)
        pass
    if os.stat(path).st_gid != st.st_gid:
        mode &= ~0o070 | _new_mode()
    os.chmod(path, mode)


def _new_mode() -> int:
    """The mode open() gives a new file: 0666, the umask applied."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def _short(target: Path) -> str:
    """The start of `target`'s name for a file beside it: a name near the file system's 255
    bytes long fits, with the marks around it (a temporary file of the whole name did not)."""
    return target.name.encode("utf-8", "surrogateescape")[:100].decode("utf-8", "ignore")


def _keep(target: Path) -> tuple[Path, bool] | None:
    """Keep the file `target` is now (a file of an earlier run), so that a failed run can put it
    back: a hard link beside it, else (a file system without hard links, or Linux's
    protected_hardlinks refusing a file of another user) the file itself renamed beside it.
    Returns (the kept path, whether it was moved: `target` is gone till it is put back), or
    None where there is no file."""
    if not os.path.lexists(target) or os.path.isdir(target):
        return None
    for i in range(100):
        old = target.with_name(f".{_short(target)}.{os.getpid()}-{i}.old")
        if os.path.lexists(old):
            continue
        try:
            os.link(target, old, follow_symlinks=False)
            return old, False
        except FileExistsError:
            continue
        except OSError:
            os.replace(target, old)  # (an OSError here: this target fails, nothing renamed yet)
            return old, True
    return None


# The temporary files of the Outputs now open in this process: images.write_png(tmp) and the
# like write into one of them directly (atomic_path), not through a second temporary file whose
# failing rename would be reported under that hidden name instead of the output's flag and path.
_TEMPS: set[Path] = set()
_AMBIENT: list = []  # the Outputs of run_script's run: images.write_png and the like write through it
# the file an Outputs.writing block writes: (its Outputs, its name for messages, the output it is
# one file of: its flag, or the file where none was given), for warn_of_output
_WRITING: ContextVar[tuple | None] = ContextVar("writing", default=None)


def warn_of_output(message: str, category: type[Warning]) -> None:
    """warnings.warn(message) about the file being written: in an Outputs.writing block named
    before the message ('--hdr f.exr: ...'), and once per output of that Outputs (a sequence's
    --hdr frames: the first file it concerns); elsewhere as it is."""
    writing = _WRITING.get()
    if writing is None:
        warnings.warn(message, category, stacklevel=3)
        return
    outs, name, output = writing
    if (output, category) not in outs._warned:
        outs._warned.add((output, category))
        warnings.warn(f"{name}: {message}", category, stacklevel=3)


class Outputs:
    """The outputs of one run. temp()/writing()/write() give a temporary file beside each target;
    leaving the `with` block without an error renames them all into place, an error removes them
    (and the directories directory() made). An OSError while writing becomes one UserError line
    naming the target and the reason."""

    def __init__(self, inputs=()):
        """inputs: (path, flag) pairs, as check_distinct's: files no output may be (--buffers DIR
        holding a scene's texture named like a buffer, found only as the buffers are written)."""
        self._pending: list[tuple[Path, Path, str]] = []  # (temporary, target, its name for errors)
        self._streams: list[tuple[Path, Path, str]] = []  # the same, of targets written into (is_stream)
        self._made: list[Path] = []
        self._targets: dict[str, str] = {}  # the pending targets' file keys -> their names (_distinct)
        self._warned: set[tuple] = set()  # (output, warning category) said once already: warn_of_output
        _distinct([], [(p, _name(p, flag)) for p, flag in inputs], seen=self._targets)

    def temp(self, target, flag: str | None = None) -> Path:
        """A new empty temporary file beside `target` (with its suffix), renamed onto it on commit."""
        target, name = Path(target), _name(target, flag)
        stream = is_stream(target)  # (its temporary file in the system's: /dev may not be writable)
        if not stream:
            target = _through_links(target, name)  # (renamed onto the file a link names, not the link)
            refuse_read_only(target, name)  # (made read-only since check_file, or never checked)
        parent = target.parent if str(target.parent) else Path(".")
        if not parent.is_dir():
            raise UserError(f"{name}: directory {parent} does not exist")
        # (a signal as mkstemp returned, before the file was counted, left it: discard knew none)
        with interrupts.deferred(raise_after=True):
            try:
                fd, tmp = tempfile.mkstemp(prefix=f".{_short(target)}.", suffix=target.suffix[:16],
                                           dir=None if stream else parent)
            except OSError as exc:
                raise UserError(f"{name}: cannot write ({exc.strerror or exc})") from None
            os.close(fd)
            (self._streams if stream else self._pending).append((Path(tmp), target, name))
            _TEMPS.add(Path(tmp))
        _distinct([(target, name)], seen=self._targets)  # what check_distinct could not know before
        return Path(tmp)

    def pending(self, target) -> Path | None:
        """The temporary file of `target` where this run wrote it already (a file, not a stream:
        those take each write in turn), else None."""
        key = same_file(target)
        return next((tmp for tmp, t, _ in self._pending if same_file(t) == key), None)

    @contextmanager
    def guard(self, target, flag: str | None = None):
        """An OSError in the block becomes a UserError naming `target` and the reason."""
        with _as_user_error(_name(target, flag)):
            yield

    @contextmanager
    def writing(self, target, flag: str | None = None):
        """Yield the temporary file for `target`; write it in the block (what warn_of_output
        says there names the target)."""
        tmp = self.temp(target, flag)
        token = _WRITING.set((self, _name(target, flag), flag or same_file(target)))
        try:
            with self.guard(target, flag):
                yield tmp
        finally:
            _WRITING.reset(token)

    def write(self, target, write, flag: str | None = None) -> None:
        """write(temporary path) writes what goes to `target`."""
        with self.writing(target, flag) as tmp:
            write(tmp)

    def write_text(self, target, text: str, flag: str | None = None) -> None:
        """`text` is what goes to `target`."""
        self.write(target, lambda tmp: Path(tmp).write_text(text), flag)

    def directory(self, path, flag: str | None = None) -> Path:
        """`path` as a directory, made (with missing parents) if need be; removed again on failure."""
        path = Path(path)
        missing = [p for p in [path, *path.parents] if not p.exists()]
        with self.guard(path, flag), interrupts.deferred(raise_after=True):  # (as temp's files)
            for p in reversed(missing):
                p.mkdir()
                self._made.append(p)
        return path

    def commit(self) -> None:
        """Rename every temporary file onto its target. A target that is a directory by now
        fails before any rename; a rename that fails part way removes the targets already
        renamed (this run's, half a set) and puts back the files of an earlier run they
        replaced (kept beside them till the end: _keep), and removes the remaining
        temporaries."""
        done: list[Path] = []
        kept: dict[Path, tuple[Path, bool]] = {}  # target -> the file it held before this run (_keep)
        try:
            for tmp, target, name in self._pending:
                if target.is_dir():  # (os.replace would fail on it after the others had landed)
                    raise UserError(f"{name}: cannot write (Is a directory)")
                if is_stream(target):  # (one made while the run rendered)
                    raise UserError(f"{name}: cannot write (a device, pipe or socket made meanwhile)")
                refuse_read_only(target, name)  # (made read-only meanwhile)
            for tmp, target, name in self._streams:  # (before the renames: a failure leaves none)
                # (stdout's reader gone: quiet, as when a line is printed: cli.main)
                with _as_user_error(name, BrokenPipeError if _own_fd(target) == 1 else ()):
                    _write_into(tmp, target)
            # (a signal waits for the renames' end, then rolls them all back: one that came during
            # a rename, run as it returned, left that file out of `done` and in place, or an
            # earlier file _keep had moved aside out of `kept`, and so out of the roll-back)
            with interrupts.deferred(raise_after=True):
                for tmp, target, name in self._pending:
                    with self.guard(name):
                        _open_mode(tmp, target)  # (before _keep, which may move the target aside)
                        old = _keep(target)
                        if old is not None:
                            kept[target] = old
                        os.replace(tmp, target)
                    done.append(target)
        except BaseException as exc:
            with interrupts.deferred(raise_after=not interrupts.ends(exc)):  # (nor does a signal stop the roll-back)
                self._roll_back(done, kept)
            raise
        with interrupts.deferred(raise_after=True):  # (landed: the earlier files kept beside them go first)
            self._unlink([old for old, _ in kept.values()], [])
            _TEMPS.difference_update(tmp for tmp, _, _ in self._pending)
            self._pending, self._made = [], []
            self.discard()  # (the streams' temporary files)

    def _roll_back(self, done: list[Path], kept: dict) -> None:
        """commit's undoing: `done` (the targets renamed) removed or given back their earlier files
        (`kept`), the remaining temporaries removed."""
        left = []
        moved = [t for t, (_, m) in kept.items() if m and t not in done]  # the one that failed
        for target in [*reversed(done), *moved]:
            try:
                if target in kept:
                    os.replace(kept[target][0], target)
                    del kept[target]
                else:
                    target.unlink(missing_ok=True)
            except OSError:  # (the earlier file, if kept, stays beside it: named too)
                left += [target, *([kept.pop(target)[0]] if target in kept else [])]
        _TEMPS.difference_update(tmp for tmp, _, _ in self._pending[:len(done)])
        self._pending = self._pending[len(done):]
        self._unlink([old for old, _ in kept.values()], left)
        self.discard(left)

    @staticmethod
    def _unlink(paths, left: list) -> None:
        for p in paths:
            try:
                p.unlink(missing_ok=True)
            except OSError:
                left.append(p)

    def discard(self, left: list | None = None) -> None:
        """Remove the temporary files and the directories this run made, as far as they can be
        removed (a directory made read-only meanwhile keeps them: a warning names them; the
        error that ended the run is the one reported); `left`: more such files to name. A signal
        while they go waits till they are gone: dropped where a signal ends the run already
        (interrupts.ends), else raised then, over an error that failed the run (which a caller
        may catch and go on after: the viewer's write_file, where the Ctrl-C was lost)."""
        left = [] if left is None else left
        with interrupts.deferred(raise_after=not interrupts.ends(sys.exc_info()[1])):
            self._unlink([tmp for tmp, _, _ in self._pending + self._streams], left)
            _TEMPS.difference_update(tmp for tmp, _, _ in self._pending + self._streams)
            self._streams = []
            for d in reversed(self._made):
                try:
                    d.rmdir()
                except OSError:
                    pass
            self._pending, self._made = [], []
        if left:
            import warnings

            warnings.warn(f"the run failed and could not remove {', '.join(map(str, left))}", stacklevel=3)

    def __enter__(self) -> "Outputs":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.discard()


@contextmanager
def atomic_path(path):
    """Yield a temporary path beside `path`; rename it onto `path` only if the block succeeds.
    `path` an Outputs' temporary file already: itself (that Outputs renames it into place); in
    run_script, a temporary file of the script's Outputs."""
    if Path(path) in _TEMPS:
        yield Path(path)
        return
    if _AMBIENT:  # (in run_script: the script's Outputs, renamed into place with its other files)
        outs = _AMBIENT[-1]
        again = outs.pending(path)
        if again is not None:  # (written again: the last one lands, as a file written twice; a scene
            with outs.guard(path):  # named twice failed the run after the work, "X: the same file as X")
                yield again
            return
        with outs.writing(path) as tmp:
            yield tmp
        return
    with Outputs() as outs:
        yield outs.temp(path)


class StreamError(Exception):
    """stdout failed to take what the command printed (a full disk, /dev/full, EIO): not an
    OSError, so that no output's guard names it as that output's failure."""

    def __init__(self, name: str, exc: OSError, stream):
        super().__init__(f"cannot write to {name}: {exc.strerror or exc}")
        self.stream = stream


class _Guarded:
    """sys.stdout or sys.stderr, whose failing writes (not a reader gone: BrokenPipeError stays,
    cli.main's quiet 141) are a StreamError for stdout, and dropped for stderr: a warning, a
    progress bar or an error line that cannot be shown does not change how the command ends (as
    coreutils do); the exit status still says it."""

    def __init__(self, stream, name: str):
        self._stream, self._name = stream, name

    def _call(self, method, *args):
        try:
            return getattr(self._stream, method)(*args)
        except BrokenPipeError:
            raise
        except OSError as exc:
            if self._name == "stdout":
                raise StreamError(self._name, exc, self._stream) from None
            _silence(self._stream)
            return len(args[0]) if args and method == "write" else None

    def write(self, text):
        return self._call("write", text)

    def writelines(self, lines):
        for line in lines:
            self.write(line)

    def flush(self):
        return self._call("flush")

    def __getattr__(self, name):
        return getattr(self._stream, name)


def progress_bar(iterable=None, progress: bool = True, **kw):
    """A tqdm progress bar on stderr where stderr is a terminal and `progress` (--no-progress: none);
    none in a log or a pipe (`2> log`: its every redraw went into it). Bench, capture and reference."""
    from tqdm import tqdm

    return tqdm(iterable, file=sys.stderr, disable=None if progress else True, **kw)


def say_written(paths) -> None:
    """A line 'wrote PATH' for each of the files `paths` (None: not given) a command wrote besides
    its report (bench's --json/--markdown/--plot, compare's --out/--json), once they landed."""
    for path in paths:
        if path is not None:
            print(f"wrote {path}")


def report_to_stderr(paths):
    """The lines a command prints sent to stderr in the block where one of the outputs `paths`
    (None: not given) is stdout itself (`info x --json /dev/stdout | jq .`): stdout then holds
    that file alone, as a file would (cli's commands, run_script)."""
    if any(p is not None and names_stdout(p) for p in paths):
        return redirect_stdout(sys.stderr)
    return nullcontext()


def _silence(stream) -> None:
    """The stream's descriptor pointed at the null device, so that what it still buffers (flushed
    as the interpreter exits: 'Exception ignored', exit 120) goes nowhere."""
    try:
        fd = os.open(os.devnull, os.O_WRONLY)
        os.dup2(fd, stream.fileno())
        os.close(fd)
    except (AttributeError, OSError, ValueError):  # (no descriptor: pytest's capture, a StringIO)
        pass


@contextmanager
def guard_streams():
    """sys.stdout and sys.stderr as _Guarded in the block (cli.main, run_script)."""
    kept = sys.stdout, sys.stderr
    if sys.stdout is not None and not isinstance(sys.stdout, _Guarded):
        sys.stdout = _Guarded(sys.stdout, "stdout")
    if sys.stderr is not None and not isinstance(sys.stderr, _Guarded):
        sys.stderr = _Guarded(sys.stderr, "stderr")
    try:
        yield
    finally:
        sys.stdout, sys.stderr = kept
        # (what a run that failed, or was interrupted, had printed: written now, or silenced where
        # the stream cannot take it; the interpreter's final flush failed on it, "Exception ignored
        # ... OSError", exit 120 over the error line's 2 or Ctrl-C's 130)
        for f in kept:
            try:
                if f is not None:
                    f.flush()
            except (OSError, ValueError):
                _silence(f)


def say_error(line: str, code: int = 2) -> int:
    """Print the error line on stderr (where it can be: a failing stderr drops it) and return
    `code`; after a StreamError its stream is silenced (_silence) first."""
    exc = sys.exc_info()[1]
    if isinstance(exc, StreamError):
        _silence(exc.stream)
    if sys.stderr is not None:
        print(line, file=sys.stderr)
        try:
            sys.stderr.flush()
        except OSError:
            pass
    return code


def run_script(run, a, files=(), dirs=(), positional=None) -> int:
    """A dev script's (bench/, docs/) main as the CLI's: the outputs named by the argparse
    attributes `files` (--json F) and `dirs` (--images DIR) checked before any work (check_file,
    check_dir), the printed lines sent to stderr where an output is stdout (`--json /dev/stdout`:
    stdout holds the file alone), run(a, outs) writing through one Outputs (outs.write_text,
    outs.directory, and images.write_png and the other writers of app.images through atomic_path:
    all renamed into place together at the end, nothing half-written), and a bad output, a failed write or a
    stdout that cannot be written one line with exit status 2. Returns the exit status."""
    from .cli import exit_status, unwind_on_termination

    prog = Path(sys.argv[0]).name
    flag = {f: "--" + f.replace("_", "-") for f in (*files, *dirs)}
    flag.update(positional or {})

    def body() -> int:
        given = [(getattr(a, f, None), flag[f]) for f in (*files, *dirs)]
        for f in files:
            if getattr(a, f, None) is not None:
                check_file(getattr(a, f), flag[f])
        for f in dirs:
            if getattr(a, f, None) is not None:
                check_dir(getattr(a, f), flag[f])
        check_distinct([(p, name) for p, name in given if p is not None])
        with report_to_stderr([p for p, _ in given]):
            with Outputs() as outs:
                _AMBIENT.append(outs)
                try:
                    code = run(a, outs)
                finally:
                    _AMBIENT.remove(outs)
                # (before the renames: a stdout that cannot take the table fails the run with
                # nothing written, buffered or not; the interpreter's buffer met it after them)
                if sys.stdout is not None:
                    sys.stdout.flush()
        if sys.stdout is not None:
            sys.stdout.flush()
        return code or 0

    # (SIGTERM, SIGHUP as the CLI's: the run's temporary files removed; they killed it at once,
    # its hidden .NAME.*.png left beside the outputs)
    with unwind_on_termination(), guard_streams():
        return exit_status(prog, body)


def run_main(main) -> int:
    """A dev script's main() that writes no file, only prints (its tables), run as run_script
    runs one: a stdout that cannot be written is one line, exit 2, not a traceback."""
    return run_script(lambda a, outs: main(), None)
