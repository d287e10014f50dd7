"""Selection policies scored on a dataset of every offered candidate's outcome, without running
the simulator again.

A dataset made with ``sawyer-grasp dataset --episodes N --seed S`` holds, for each of the
episodes ``sawyer-grasp evaluate --episodes N --seed S`` runs, the outcome of every offered
candidate from the episode's state, and the env gives a chosen candidate exactly that outcome
(:meth:`SawyerGraspEnv.simulate_candidate`). So the success of any policy that only selects
(analytic top-1, a learned ranking, the oracle) is read off the rows: the same number
``evaluate`` measures, for many policies at the cost of one pass.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from agents.predictor import GraspTable
from analytic_planner.learned import SuccessModel
from analytic_planner.ranking import METRICS, REGISTRY, learned_order, rank_scores
from analytic_planner.stats import roc_auc, wilson


@dataclass(frozen=True)
class OfflineResult:
    """One policy's success over a dataset's scenes.

    Attributes
    ----------
    policy : str
    success : (s,) bool
        Per scene, in scene order.
    auc : float or None
        AUC of the policy's score for per-candidate success (None for the oracle).
    """

    policy: str
    success: np.ndarray
    auc: float | None

    @property
    def rate(self) -> float:
        """Success rate over the scenes."""
        return float(np.mean(self.success))

    @property
    def ci95(self) -> tuple[float, float]:
        """95% Wilson interval."""
        return wilson(int(self.success.sum()), len(self.success))


def choose(data: GraspTable, order_of: object) -> np.ndarray:
    """(s,) bool: success of the candidate each scene's ``order_of(rows)`` puts first (scenes
    with no candidate offered last, failures)."""
    out = []
    for scene in np.unique(data.scenes):
        rows = np.flatnonzero(data.scenes == scene)
        rows = rows[np.argsort(data.slots[rows], kind="stable")]
        first = rows[int(order_of(rows)[0])]  # type: ignore[operator]
        out.append(bool(data.y[first]))
    return np.asarray(out + [False] * data.empty_scenes)


def analytic(data: GraspTable, metric: str) -> OfflineResult:
    """Top-1 by an analytic metric, ranked by the planner's function."""
    s = data.scores

    def order(rows: np.ndarray) -> np.ndarray:
        return rank_scores({k: v[rows] for k, v in s.items()}, metric)

    return OfflineResult(f"analytic:{metric}", choose(data, order), _metric_auc(data, metric))


def _metric_auc(data: GraspTable, metric: str) -> float | None:
    s = data.scores
    if metric == "combined":
        return None
    info = REGISTRY[metric]  # larger is better for the AUC; J = inf cannot hold the weight
    return roc_auc(-info.key(s[info.score]), data.y)


def learned(data: GraspTable, model: SuccessModel, name: str = "predictor") -> OfflineResult:
    """Top-1 by the model's P(success)."""
    return by_probability(data, model.predict(data.X), name)


def by_probability(data: GraspTable, p: np.ndarray, name: str) -> OfflineResult:
    """Top-1 by ``p`` (n,), a P(success) per row (ties as the planner breaks them)."""
    s = data.scores

    def order(rows: np.ndarray) -> np.ndarray:
        return learned_order(p[rows], s["ferrari_canny"][rows], s["robust_force_closure"][rows])

    return OfflineResult(name, choose(data, order), roc_auc(p, data.y))


def oracle(data: GraspTable) -> OfflineResult:
    """Some offered candidate succeeds."""
    scenes = np.unique(data.scenes)
    some = [bool(data.y[data.scenes == s].any()) for s in scenes]
    return OfflineResult("oracle", np.array(some + [False] * data.empty_scenes), None)


def compare(data: GraspTable, models: dict[str, SuccessModel]) -> list[OfflineResult]:
    """Analytic top-1 for every metric, each model, and the oracle, on the same scenes."""
    out = [analytic(data, m) for m in METRICS]
    out += [learned(data, model, name) for name, model in models.items()]
    return [*out, oracle(data)]


def table(results: list[OfflineResult]) -> str:
    """The comparison as text: success, 95% interval, scenes, AUC."""
    head = f"{'policy':<34} {'success':>8} {'95% CI':>13} {'scenes':>7} {'AUC':>6}"
    lines = [head, "-" * len(head)]
    for r in results:
        lo, hi = r.ci95
        auc = "-" if r.auc is None else f"{r.auc:.3f}"
        lines.append(
            f"{r.policy:<34} {r.rate:>8.3f} {f'{lo:.2f}-{hi:.2f}':>13} {len(r.success):>7} {auc:>6}"
        )
    return "\n".join(lines)
