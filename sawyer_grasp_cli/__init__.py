"""The ``sawyer-grasp`` command line: one entry point, one subcommand per job.

Each package registers its own subcommands; heavy imports (PyBullet, torch) happen only inside
the command that needs them.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Sequence
from typing import NoReturn, TextIO

_DESCRIPTION = """\
Plan, score, simulate and execute parallel-jaw grasps for a Rethink Sawyer.
Run "sawyer-grasp COMMAND --help" for the options of each command.
"""


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line: ``sawyer-grasp plan: error: ... (see
    sawyer-grasp plan --help)``, exit code 2. Subcommand parsers inherit the class."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


#: The module that registers each subcommand. A command's own module is the only one imported
#: to run it, so ``plan`` and ``score`` never load gymnasium or PyBullet.
_COMMANDS = {
    "score": "analytic_planner.cli",
    "plan": "analytic_planner.cli",
    "show": "analytic_planner.cli",
    "simulate": "sawyer_grasp_env.cli",
    "env": "sawyer_grasp_env.cli",
    "report": "sawyer_grasp_env.cli",
    "calibrate": "sawyer_grasp_env.calibrate.cli",
    "perceive": "sawyer_grasp_env.perceive_cli",
    "evaluate": "agents.cli",
    "train": "agents.cli",
    "replay": "hardware.cli",
    "trials": "hardware.cli",
    "sim-robot": "hardware.cli",
    "candidates": "scaleout.cli",
    "dataset": "scaleout.cli",
}


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The argument parser of ``sawyer-grasp``: every subcommand, or only ``command``'s module
    when it is given (and known)."""
    import importlib

    from analytic_planner import __version__

    parser: argparse.ArgumentParser = _Parser(
        prog="sawyer-grasp",
        description=_DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"sawyer-grasp {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True, title="commands")
    wanted = (
        [_COMMANDS[command]] if command in _COMMANDS else list(dict.fromkeys(_COMMANDS.values()))
    )
    for name in dict.fromkeys(wanted):
        importlib.import_module(name).register(sub)
    return parser


def _command_of(argv: Sequence[str]) -> str | None:
    """The subcommand named in ``argv`` (its first word that is not an option)."""
    return next((a for a in argv if not a.startswith("-")), None)


def _one_line_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    file: TextIO | None = None,
    line: str | None = None,
) -> None:
    """Warnings reach a CLI user as one ``warning: ...`` line, without file and line."""
    print(f"warning: {message}", file=file or sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI.

    Bad input (:class:`sawyer_grasp_common.errors.InputError`) and file-system errors give one
    line on stderr and exit code 2; anything else is a bug: one line and exit code 1, with the
    traceback only when ``SAWYER_GRASP_DEBUG`` is set.
    """
    from sawyer_grasp_common.errors import InputError

    words = list(sys.argv[1:] if argv is None else argv)
    try:
        args = build_parser(_command_of(words)).parse_args(words)
    except SystemExit as done:  # --help, --version, or a usage error already printed
        return int(done.code or 0)
    try:
        with warnings.catch_warnings():  # restores the warning hook afterwards
            warnings.showwarning = _one_line_warning
            return int(args.func(args))
    except InputError as exc:
        print(f"sawyer-grasp {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"sawyer-grasp {args.command}: error: {_os_error_text(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"sawyer-grasp {args.command}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        if os.environ.get("SAWYER_GRASP_DEBUG"):
            raise
        print(
            f"sawyer-grasp {args.command}: internal error: {type(exc).__name__}: {exc} "
            "(set SAWYER_GRASP_DEBUG=1 to see the traceback, and please report it)",
            file=sys.stderr,
        )
        return 1


def _os_error_text(exc: OSError) -> str:
    """``cannot write out.json: Permission denied`` rather than errno's tuple."""
    if exc.filename is not None and exc.strerror:
        return f"{exc.filename}: {exc.strerror}"
    return str(exc)
