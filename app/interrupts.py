"""Ctrl-C held over the imports of libraries that would lose it.

trimesh wraps its own imports (scipy, networkx, its path and voxel modules, ...) in
`except BaseException`: a Ctrl-C there, in the first second of a command, was taken for a
missing module and the command went on. Mitsuba's drjit turns one during its extension's start
into an ImportError and then a NameError (a traceback, exit 1). Held, it ends the command after
the import as a Ctrl-C anywhere else does (app.cli: exit 130, no traceback).
SIGTERM and SIGHUP, which app.cli turns into SystemExit (exit 143 / 129: `terminated`), are
held alike.
"""

from __future__ import annotations

import contextlib
import signal
import threading


def terminated(signum, frame):
    """The handler app.cli sets for SIGTERM and SIGHUP: ends the command by an exception (exit
    128 + the signal's number) that unwinds as Ctrl-C does, so a run's temporary files go."""
    raise SystemExit(128 + signum)


def _ours() -> dict:
    """The signals whose handler is the one app.cli ends a command by (Python's default for
    SIGINT, `terminated`), with that handler."""
    ours = {signal.SIGINT: signal.default_int_handler, signal.SIGTERM: terminated, signal.SIGHUP: terminated}
    return {sig: h for sig, h in ours.items() if signal.getsignal(sig) is h}


def _set(handlers: dict) -> None:
    """Set each signal's handler (signal -> handler), all of them even where a signal's handler
    raises part way (a Ctrl-C just after SIGINT's was put back): one set by one, an exception
    between two left a handler of the block's in place for good (Ctrl-C or SIGTERM did nothing).
    (Not a signal mask: another thread's, a tqdm monitor's, would take the signal all the same.)"""
    todo = list(handlers.items())
    try:
        while todo:
            signal.signal(*todo[0])
            todo.pop(0)
    finally:
        for sig, h in todo:  # (only a second signal stops these)
            signal.signal(sig, h)


@contextlib.contextmanager
def held():
    """SIGINT inside the block is held until the block ends, then raised as KeyboardInterrupt
    (an error of the block's own then comes as its context); a second one is raised at once, and
    the block's end raises it again if the block caught it. SIGTERM and SIGHUP are held alike
    where their handler is `terminated` (their SystemExit, caught by trimesh's `except
    BaseException`, was taken for a missing module too). Off the main thread, or where the
    program has a handler of its own (not Python's default for SIGINT, not `terminated`), a
    signal is left as it is."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    handlers = _ours()
    came = []

    def hold(signum, frame):
        came.append(signum)
        if len(came) > 1:  # a second signal: the import hangs (a slow disk), and it is stopped now
            handlers[signum](signum, frame)

    try:
        _set(dict.fromkeys(handlers, hold))  # (in the try: a signal as they are set puts all back)
        yield
    finally:
        _set(handlers)
        if came:
            handlers[came[-1]](came[-1], None)


def ends(exc: BaseException | None) -> bool:
    """Whether `exc` ends the command already as a signal does (Ctrl-C's KeyboardInterrupt,
    `terminated`'s SystemExit, an exit): a signal during its clean-up adds nothing to it. Any
    other error may be caught and the program go on (the viewer, after a file it could not
    save): a Ctrl-C dropped there was lost."""
    return isinstance(exc, (KeyboardInterrupt, SystemExit))


@contextlib.contextmanager
def deferred(raise_after: bool):
    """SIGINT, SIGTERM and SIGHUP inside the block (a run's clean-up: its temporary files removed)
    wait till it ends: a second Ctrl-C or SIGTERM while the first one's clean-up ran stopped it
    part way, and the files it had not reached stayed. raise_after: the first that came is then
    raised (as `held` does), an error of the block's as its context; else it is dropped (the
    clean-up of a command that a signal ends already, `ends`: that one's status stands). Off the
    main thread, or where the program has a handler of its own, a signal is left as it is."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    handlers = _ours()
    came = []
    try:
        _set(dict.fromkeys(handlers, lambda signum, frame: came.append(signum)))  # (as held's)
        yield
    finally:
        _set(handlers)
        if came and raise_after:  # (over an error of the block's too: it may be caught, the signal not)
            handlers[came[0]](came[0], None)
