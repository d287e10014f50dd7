"""Tasks for worker processes in tests (importable by name, as forkserver workers need)."""

from __future__ import annotations

import contextlib
import io
import warnings


def warn_and_return(x: int) -> tuple[int, str]:
    """Warn once naming ``x``, as the env does for an object it leaves out; returns ``x`` and
    what the worker's warning display wrote to stderr (captured here: a shared forkserver's
    workers do not write to the test's captured stderr)."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        warnings.warn(f"object {x} left out: no contact pair fits", stacklevel=1)
    return x, err.getvalue()


def fail_first_else_sleep(x: int) -> int:
    """Task 0 fails at once; every other task takes 2 s."""
    import time

    if x == 0:
        raise ValueError("task 0 fails")
    time.sleep(2.0)
    return x


def die_the_first_times(x: int, tally: str, deaths: int) -> int:
    """Kill this worker process outright (as a segfault in PyBullet would) on each of the first
    ``deaths`` runs, counted in the file ``tally`` across processes; then return ``x``."""
    import os
    from pathlib import Path

    path = Path(tally)
    runs = int(path.read_text()) if path.exists() else 0
    path.write_text(str(runs + 1))
    if runs < deaths:
        os._exit(1)
    return x
