"""Tasks for worker processes in tests (importable by name, as forkserver workers need)."""

from __future__ import annotations

import warnings


def warn_and_return(x: int) -> int:
    """Warn once naming ``x``, as the env does for an object it leaves out."""
    warnings.warn(f"object {x} left out: no contact pair fits", stacklevel=1)
    return x
