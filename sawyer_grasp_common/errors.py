"""The project's error for invalid input.

Every check of user input in sawyer-grasp (a mesh, a plan file, a course grasp file, a config
value, a command-line number) raises :class:`InputError`. It is a ``ValueError``, so API callers
catch it as one; the command line reports it as bad input (one line, exit code 2), while any
other exception is an internal error (exit code 1, traceback with ``SAWYER_GRASP_DEBUG=1``). It
lives in ``meshes``, the bottom of the package graph, so every package can raise it.
"""

from __future__ import annotations


class InputError(ValueError):
    """Invalid input: the message says what was expected and what came."""


def check_numbers(
    config: object, positive: tuple[str, ...] = (), nonnegative: tuple[str, ...] = ()
) -> None:
    """Refuse a config whose named fields are not finite numbers > 0 (``positive``) or >= 0
    (``nonnegative``); NaN and inf are refused.

    >>> from types import SimpleNamespace
    >>> check_numbers(SimpleNamespace(speed=0.0), positive=("speed",))
    Traceback (most recent call last):
    ...
    sawyer_grasp_common.errors.InputError: speed must be a finite number > 0, got 0.0
    """
    import math

    for name in positive:
        value = getattr(config, name)
        if not 0 < value < math.inf:
            raise InputError(f"{name} must be a finite number > 0, got {value!r}")
    for name in nonnegative:
        value = getattr(config, name)
        if not 0 <= value < math.inf:
            raise InputError(f"{name} must be a finite number >= 0, got {value!r}")
