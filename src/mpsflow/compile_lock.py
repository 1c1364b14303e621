"""One process at a time compiling into numba's on-disk cache.

numba's cache is not safe for processes that compile into it at the same moment: each picks the
next free file number for a new entry from the index it read, so two processes can give two
different kernels (or two signatures of one kernel) the same number, and the index then points
a kernel at another's machine code (numba issues #4807 and #10128; here a segfault in CI when
two pipeline jobs started on a cold cache).  ``Simulation`` holds this lock while it sets up and
takes its first step, which is when nearly every kernel compiles or loads: the second process
waits, then loads what the first compiled.  With a warm cache the lock is held for the seconds
that loading takes.
"""
from __future__ import annotations

import contextlib
import os
import tempfile
import threading

try:
    import fcntl
except ImportError:  # not POSIX (Windows): no lock, numba's behaviour as it is
    fcntl = None

_depth = 0  # re-entrant within a process: flock on a second descriptor would deadlock
_guard = threading.Lock()


def lock_path() -> str:
    """The lock file, beside the package's numba cache (where numba writes it)."""
    from . import sparse

    cache = getattr(getattr(sparse.pcg_ell, "_cache", None), "_cache_path", None)
    return os.path.join(cache or tempfile.gettempdir(), "mpsflow-compile.lock")


@contextlib.contextmanager
def compile_lock():
    """Hold an exclusive ``flock`` on ``lock_path()`` for the block (no-op where the file
    cannot be opened or locked, e.g. a read-only install, or a file system without locks)."""
    global _depth
    with _guard:
        outer = _depth == 0
        _depth += 1
    fd = None
    try:
        if outer and fcntl is not None:
            path = lock_path()
            try:
                os.makedirs(os.path.dirname(path), exist_ok=True)
                fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
                fcntl.flock(fd, fcntl.LOCK_EX)
            except OSError:
                if fd is not None:
                    os.close(fd)
                fd = None
        yield
    finally:
        if fd is not None:
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)
        with _guard:
            _depth -= 1
