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
from typing import TextIO

_DESCRIPTION = """\
Plan, score, simulate and execute parallel-jaw grasps for a Rethink Sawyer.

Subcommands:
  plan      plan grasps on a mesh (analytic-only mode): sample, place the gripper, reject
            collisions, score with every metric, rank, write a plan file and a picture
  show      draw an existing plan file
  score     score grasps in the course .npz format with every analytic metric
  simulate  execute a plan's grasps (or course grasp data) on the simulated Sawyer:
            lift, and place without toppling
  env       run the SawyerGrasp-v0 Gymnasium environment with scripted baseline policies

Run "sawyer-grasp COMMAND --help" for the options of each.
"""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``sawyer-grasp`` and all its subcommands."""
    from analytic_planner import cli as analytic_cli
    from sawyer_grasp_env import cli as sim_cli

    parser = argparse.ArgumentParser(
        prog="sawyer-grasp",
        description=_DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    analytic_cli.register(sub)
    sim_cli.register(sub)
    return parser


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

    Bad input (``ValueError``) and file-system errors give one line on stderr and exit code 2;
    anything else is a bug: one line and exit code 1, with the traceback only when
    ``SAWYER_GRASP_DEBUG`` is set.
    """
    args = build_parser().parse_args(argv)
    try:
        with warnings.catch_warnings():  # restores the warning hook afterwards
            warnings.showwarning = _one_line_warning
            return int(args.func(args))
    except (ValueError, OSError) as exc:
        print(f"sawyer-grasp {args.command}: error: {exc}", file=sys.stderr)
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
