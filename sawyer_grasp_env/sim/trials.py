"""Repeated simulated trials of planned grasps, summarized per grasp."""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from robot_core.outcome import place_success_rate
from sawyer_grasp_env.sim.execute import GraspSimulator
from sawyer_grasp_env.sim.outcome import AttemptOutcome


@dataclass(frozen=True)
class GraspTrials:
    """Outcomes of the trials of one grasp.

    Attributes
    ----------
    index : int
        Grasp index in its plan or grasp file.
    outcomes : list of AttemptOutcome
    placing : bool
        Whether the trials included the place phase.
    """

    index: int
    outcomes: list[AttemptOutcome]
    placing: bool = True

    @property
    def lift_success_rate(self) -> float:
        """Fraction of trials that lifted and held the object."""
        return float(np.mean([o.lifted for o in self.outcomes]))

    @property
    def place_success_rate(self) -> float | None:
        """Fraction of all trials that also placed it upright (None without the place phase;
        :func:`robot_core.outcome.place_success_rate`)."""
        return place_success_rate([o.placed_upright for o in self.outcomes], self.placing)

    def summary(self) -> dict[str, object]:
        """JSON-ready per-grasp record."""
        failures = Counter(o.failure.value for o in self.outcomes if o.failure)
        return {
            "index": self.index,
            "trials": len(self.outcomes),
            "lift_success_rate": self.lift_success_rate,
            "place_success_rate": self.place_success_rate,
            "failures": dict(failures),
            "collided_before_closing": int(sum(o.collided_before_closing for o in self.outcomes)),
            "mean_slip": _nanmean([o.slip for o in self.outcomes]),
            "mean_contact_error": _nanmean([o.contact_error for o in self.outcomes]),
            "mean_grip_force": _nanmean([float(np.mean(o.grip_forces)) for o in self.outcomes]),
            "max_ik_error": _nanmax([o.ik_error for o in self.outcomes]),
        }


def _nanmean(values: Sequence[float]) -> float | None:
    finite = [v for v in values if math.isfinite(v)]
    return float(np.mean(finite)) if finite else None


def _nanmax(values: Sequence[float]) -> float | None:
    finite = [v for v in values if math.isfinite(v)]
    return float(np.max(finite)) if finite else None


def run_trials(
    sim: GraspSimulator,
    tip_poses: Sequence[np.ndarray],
    widths: Sequence[float],
    trials: int,
    rng: np.random.Generator,
    progress: Callable[[int, int], None] | None = None,
) -> list[GraspTrials]:
    """``trials`` attempts of each grasp; each grasp's draws come from its own child generator.

    Parameters
    ----------
    tip_poses : sequence of (4, 4) float
        Tip poses in the object frame.
    widths : sequence of float
        Planned contact widths, m (for the contact-error diagnostic).
    """
    out = []
    children = rng.spawn(len(tip_poses))
    total, done = len(tip_poses) * trials, 0
    for i, (T, w, child) in enumerate(zip(tip_poses, widths, children, strict=True)):
        outcomes = []
        for _ in range(trials):
            outcomes.append(sim.attempt(T, child, planned_width=float(w)))
            done += 1
            if progress:
                progress(done, total)
        out.append(GraspTrials(i, outcomes, sim.cfg.place))
    return out


def trials_table(rows: list[dict[str, object]], place: bool) -> str:
    """The per-grasp summaries of :meth:`GraspTrials.summary` as the table ``simulate`` prints."""
    head = (
        f"{'#':>3} {'trials':>6} {'lift':>6} {'place':>6} {'slip mm':>8} {'contact mm':>10} "
        f"{'grip N':>7}  failures"
    )
    lines = [head, "-" * len(head)]
    for r in rows:
        place_rate = r["place_success_rate"]
        slip, err, grip = r["mean_slip"], r["mean_contact_error"], r["mean_grip_force"]
        fails = ", ".join(f"{k} {v}" for k, v in r["failures"].items()) or "-"  # type: ignore[attr-defined]
        lines.append(
            f"{r['index']:>3} {r['trials']:>6} {r['lift_success_rate']:>6.2f} "
            f"{'-' if place_rate is None or not place else f'{place_rate:.2f}':>6} "
            f"{'-' if slip is None else f'{1000 * slip:.1f}':>8} "  # type: ignore[operator]
            f"{'-' if err is None else f'{1000 * err:.1f}':>10} "  # type: ignore[operator]
            f"{'-' if grip is None else f'{grip:.1f}':>7}  {fails}"
        )
    return "\n".join(lines)
