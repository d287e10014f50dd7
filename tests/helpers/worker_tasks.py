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
