"""The ``sawyer-grasp`` command line: one entry point, one subcommand per job."""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence

import numpy as np

_DESCRIPTION = """\
Plan, score, simulate and execute parallel-jaw grasps for a Rethink Sawyer.

Subcommands:
  score    score grasps in the course .npz format with every analytic metric
"""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``sawyer-grasp`` and its subcommands."""
    parser = argparse.ArgumentParser(
        prog="sawyer-grasp",
        description=_DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    score = sub.add_parser(
        "score",
        help="score course-format grasps with every metric",
        description=(
            "Score grasps from a course grasp file (.npz with grasp_vertices, normals and "
            "optionally tip_poses and results) on a mesh: width, force closure, gravity "
            "resistance (N, lower is better), Ferrari-Canny (exact hull epsilon and the "
            "handout's Monte Carlo form), robust force closure with its standard error, and the "
            "recorded real success rate."
        ),
    )
    src = score.add_mutually_exclusive_group(required=True)
    src.add_argument("--mesh", help="mesh file (OBJ/STL/PLY), metres, object frame")
    src.add_argument("--object", help="bundled object: pawn, nozzle or cube")
    score.add_argument("--grasps", required=True, help="course grasp file (.npz)")
    score.add_argument("--json", action="store_true", help="print JSON instead of a table")
    score.add_argument("--seed", type=int, default=0, help="seed of every random draw (0)")
    score.add_argument("--mu", type=float, default=0.5, help="friction coefficient (0.5)")
    score.add_argument("--gamma", type=float, default=0.1, help="torsional friction, m (0.1)")
    score.add_argument("--mass", type=float, default=0.25, help="object mass, kg (0.25)")
    score.add_argument("--num-facets", type=int, default=32, help="friction pyramid edges (32)")
    score.add_argument("--mc-samples", type=int, default=1000, help="Ferrari-Canny MC wrenches")
    score.add_argument("--robust-samples", type=int, default=100, help="robust FC draws (100)")
    score.add_argument(
        "--perturbation",
        choices=("pose", "contacts", "tangent"),
        default="pose",
        help="robust FC disturbance: gripper pose (default), contacts, tangent-plane contacts",
    )
    score.set_defaults(func=_cmd_score)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; bad input gives one line on stderr and exit code 2."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except ValueError as exc:
        print(f"sawyer-grasp {args.command}: error: {exc}", file=sys.stderr)
        return 2


def _cmd_score(args: argparse.Namespace) -> int:
    import meshes
    from analytic_planner.config import GraspConfig, RobustConfig
    from analytic_planner.grasp_data import load_grasp_data
    from analytic_planner.scoring import score_grasps

    loaded = meshes.load(meshes.bundled_path(args.object) if args.object else args.mesh)
    data = load_grasp_data(args.grasps)
    robust = RobustConfig(perturbation=args.perturbation, n_samples=args.robust_samples)
    cfg = GraspConfig(
        mu=args.mu, gamma=args.gamma, mass=args.mass, num_facets=args.num_facets, robust=robust
    )
    if not args.json:
        print(f"{loaded.name}: {loaded.report.summary()}", file=sys.stderr)
    scores = score_grasps(
        loaded.mesh,
        data.grasp_vertices,
        data.normals,
        rng=np.random.default_rng(args.seed),
        config=cfg,
        tip_poses=data.tip_poses,
        mc_samples=args.mc_samples,
    )
    rows = _score_rows(scores, data.success_rates)
    print(json.dumps(rows, indent=2) if args.json else _score_table(rows))
    return 0


def _finite_or_none(x: float) -> float | None:
    return None if not math.isfinite(x) else float(x)


def _score_rows(scores: object, real: np.ndarray | None) -> list[dict[str, object]]:
    from analytic_planner.scoring import Scores

    assert isinstance(scores, Scores)
    rows: list[dict[str, object]] = []
    for i in range(len(scores.width)):
        rows.append(
            {
                "index": i,
                "width": float(scores.width[i]),
                "force_closure": bool(scores.force_closure[i]),
                "gravity_resistance": _finite_or_none(float(scores.gravity_resistance[i])),
                "ferrari_canny": float(scores.ferrari_canny[i]),
                "ferrari_canny_mc": float(scores.ferrari_canny_mc[i]),
                "robust_force_closure": float(scores.robust_force_closure[i]),
                "robust_force_closure_stderr": float(scores.robust_force_closure_stderr[i]),
                "real_success_rate": None if real is None else float(real[i]),
            }
        )
    return rows


def _score_table(rows: list[dict[str, object]]) -> str:
    head = (
        f"{'#':>3} {'width cm':>8} {'FC':>3} {'gravity N':>10} {'FC eps':>8} {'FC MC':>8} "
        f"{'robust FC':>13} {'real':>5}"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        grav, real = r["gravity_resistance"], r["real_success_rate"]
        width = 100.0 * float(r["width"])  # type: ignore[arg-type]
        closed = "yes" if r["force_closure"] else "no"
        grav_text = "inf" if grav is None else f"{grav:.3f}"
        real_text = "-" if real is None else f"{real:.2f}"
        lines.append(
            f"{r['index']:>3} {width:>8.2f} {closed:>3} {grav_text:>10} "
            f"{r['ferrari_canny']:>8.5f} {r['ferrari_canny_mc']:>8.5f} "
            f"{r['robust_force_closure']:>6.2f} ± {r['robust_force_closure_stderr']:<4.2f} "
            f"{real_text:>5}"
        )
    lines.append(
        "gravity: sum of normal forces holding the object (lower is better, inf = cannot hold); "
        "FC eps: hull epsilon; FC MC: handout Monte Carlo form; robust FC: P(force closure)"
    )
    return "\n".join(lines)
