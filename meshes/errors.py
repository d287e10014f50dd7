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
