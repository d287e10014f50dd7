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
