"""The score tables ``sawyer-grasp plan``, ``show`` and ``score`` print (and the report uses)."""

from __future__ import annotations

import math

import numpy as np

from analytic_planner.plan_file import Plan
from analytic_planner.scoring import Scores


def plan_rows(plan: Plan) -> list[dict[str, object]]:
    """One JSON-ready row per grasp of a plan (the keys of :func:`score_rows`)."""
    rows: list[dict[str, object]] = []
    for i, g in enumerate(plan.grasps):
        grav = g.scores["gravity_resistance"]
        rows.append(
            {
                "index": i,
                "width": g.width,
                **{k: g.scores[k] for k in g.scores},
                "gravity_resistance": _finite_or_none(float(grav)) if grav is not None else None,
                "real_success_rate": None,
            }
        )
    return rows


def _finite_or_none(x: float) -> float | None:
    return None if not math.isfinite(x) else float(x)


def score_rows(scores: Scores, real: np.ndarray | None) -> list[dict[str, object]]:
    """One JSON-ready row per scored grasp: ``index``, ``width``, every metric, and the real
    success rate (None without one)."""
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


def score_table(rows: list[dict[str, object]]) -> str:
    """The rows of :func:`score_rows` or :func:`plan_rows` as the table the CLI prints."""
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
