"""Ctrl-C held over the imports of libraries that would lose it.

trimesh wraps its own imports (scipy, networkx, its path and voxel modules, ...) in
`except BaseException`: a Ctrl-C there, in the first second of a command, was taken for a
missing module and the command went on. Mitsuba's drjit turns one during its extension's start
into an ImportError and then a NameError (a traceback, exit 1). Held, it ends the command after
the import as a Ctrl-C anywhere else does (app.cli: exit 130, no traceback).
"""

from __future__ import annotations

import contextlib
import signal
import threading


@contextlib.contextmanager
def held():
    """SIGINT inside the block is held until the block ends, then raised as KeyboardInterrupt
    (an error of the block's own then comes as its context); a second one is raised at once, and
    the block's end raises it again if the block caught it. Off the main thread, or where the
    program has a SIGINT handler of its own (not Python's default), the block runs as it is."""
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
        yield
        return
    came = []

    def hold(signum, frame):
        came.append(signum)
        if len(came) > 1:  # a second Ctrl-C: the import hangs (a slow disk), and it is stopped now
            raise KeyboardInterrupt

    signal.signal(signal.SIGINT, hold)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
        if came:
            raise KeyboardInterrupt
