"""What the simulator needs of its process: the cache folder, atomic file writes, C-level
output control (PyBullet prints from C) and handing freed memory back to the system.

No simulator here: the collision shapes, the scene and the command-line tools all use these, so
they live below all of them (before, in :mod:`sawyer_grasp_env.sim.scene`, they tied it and
:mod:`sawyer_grasp_env.sim.collision_shape` in an import circle).
"""

from __future__ import annotations

import atexit
import contextlib
import ctypes
import ctypes.util
import functools
import os
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any


def cache_dir() -> Path:
    """Where generated URDFs and convex decompositions are kept (``SAWYER_GRASP_CACHE``)."""
    root = os.environ.get("SAWYER_GRASP_CACHE") or Path.home() / ".cache" / "sawyer-grasp"
    path = Path(root)
    path.mkdir(parents=True, exist_ok=True)
    return path


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in its folder, renamed into place:
    a reader (another worker) never sees a half-written file."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    with os.fdopen(fd, "w") as fh:
        fh.write(text)
    os.replace(tmp, path)


def release_freed_memory() -> None:
    """Hand the C heap's freed pages back to the operating system (glibc ``malloc_trim``).

    A closed PyBullet client frees its memory, but glibc keeps the freed pages; a worker that
    opens and closes clients for hundreds of different objects then grows by fragmentation
    alone (measured: ~170 MB to ~290 MB over 400 objects, back to ~185 MB after a trim). A
    no-op where the C library has no ``malloc_trim`` (macOS, musl).
    """
    trim = _malloc_trim()
    if trim is not None:
        trim(0)


@functools.cache
def _malloc_trim() -> Any:
    """glibc's ``malloc_trim``, or None (looked up once: ``find_library`` runs ldconfig)."""
    name = ctypes.util.find_library("c")
    try:
        return ctypes.CDLL(name).malloc_trim if name else None
    except (OSError, AttributeError):
        return None


@contextlib.contextmanager
def quiet_stdout(stderr: bool = False) -> Iterator[None]:
    """Silence output written to file descriptor 1 (by C code too) inside the block, and with
    ``stderr`` descriptor 2 as well (PyBullet prints its build time there on import; Python's
    own errors in the block are exceptions, raised after the streams are restored)."""
    fds = (1, 2) if stderr else (1,)
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(fd) for fd in fds]
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        for fd in fds:
            os.dup2(devnull, fd)
        yield
    finally:
        _flush_c_stdio()
        for fd, keep in zip(fds, saved, strict=True):
            os.dup2(keep, fd)
            os.close(keep)
        os.close(devnull)


def _flush_c_stdio() -> None:
    """Flush C stdio buffers, so text printed by C code inside the block is dropped with it."""
    try:
        import ctypes

        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):  # no libc symbols (not Linux/macOS): nothing to flush
        pass


def c_stdout_to_stderr() -> None:
    """From now on, text that C code writes to file descriptor 1 goes to stderr, while Python's
    ``sys.stdout`` keeps writing to the real standard output.

    PyBullet prints its build time from C at unpredictable moments (import, connect, exit); a
    command whose standard output is machine-read (``--json``) calls this first. It does nothing
    when ``sys.stdout`` is not file descriptor 1 (already redirected, or captured by a test).
    """
    try:
        if sys.stdout.fileno() != 1:
            return
    except (AttributeError, OSError, ValueError):
        return
    sys.stdout.flush()
    real_stdout = os.dup(1)
    os.dup2(2, 1)
    sys.stdout = os.fdopen(real_stdout, "w", buffering=1)


_SILENCED = False


def silence_stdout_at_exit() -> None:
    """PyBullet prints its build time again while the process exits, after Python is done; send
    file descriptor 1 to /dev/null by then so that machine-read output (``--json``) stays clean."""
    global _SILENCED
    if _SILENCED:
        return
    _SILENCED = True

    def _silence() -> None:
        with contextlib.suppress(OSError, ValueError):  # a closed pipe (| head) is no error
            sys.stdout.flush()
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 1)
        _flush_c_stdio()

    atexit.register(_silence)
