"""The grasp metrics by name, and the one ranking of candidates by them.

Every part that names a metric (the ``plan`` CLI, the planner, the environment's offer, the
scripted policies, the offline evaluation, the report) reads :data:`REGISTRY` and ranks through
:func:`rank_order` or :func:`learned_order`, so a metric added here is known everywhere.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np

from analytic_planner._types import FloatArray
from sawyer_grasp_common.errors import InputError

if TYPE_CHECKING:  # the table and the planner's settings build on the registry above
    from analytic_planner.candidates import Candidates
    from analytic_planner.config import PlannerConfig


@dataclass(frozen=True)
class MetricInfo:
    """One grasp metric of the handout.

    Attributes
    ----------
    name : str
        As ``--metric`` spells it.
    score : str
        Its field in :class:`analytic_planner.scoring.Scores`, the plan file and the env's
        offer.
    label : str
        For people (tables, plots).
    higher_is_better : bool
        False for gravity resistance (J, N: the least of the largest contact force that holds
        the weight; ``inf`` when nothing does).
    feature : callable
        ``feature(score, weight)``: the score as the number a learned model and the env's
        observation read (about 0 to 1; :func:`analytic_planner.features.grasp_features`), for
        an object of ``weight`` newtons (only gravity resistance depends on it).
    """

    name: str
    score: str
    label: str
    higher_is_better: bool
    feature: Callable[[float, float], float]

    def key(self, values: FloatArray) -> FloatArray:
        """(n,) float: a sort key, smaller is better (an infinite J last)."""
        v = np.asarray(values, dtype=float)
        if self.higher_is_better:
            return np.asarray(-v)
        return np.asarray(np.where(np.isfinite(v), v, np.inf))


#: The feature ranges: a load ratio above 10 is capped there, an epsilon of 0.02 maps to 1.
LOAD_CAP, FERRARI_CANNY_SCALE = 10.0, 0.02


def _load_ratio(J: float, weight: float) -> float:
    """``m g / J`` (0 when J is infinite: nothing holds the weight), capped at :data:`LOAD_CAP`
    (1 for a load carried by normal forces alone)."""
    return min(weight / J if np.isfinite(J) else 0.0, LOAD_CAP)


def _epsilon_share(eps: float, weight: float) -> float:
    """Ferrari-Canny epsilon over :data:`FERRARI_CANNY_SCALE`, capped at 1."""
    return min(eps / FERRARI_CANNY_SCALE, 1.0)


def _probability(p: float, weight: float) -> float:
    return p


#: The three metrics, in the handout's order.
REGISTRY: dict[str, MetricInfo] = {
    m.name: m
    for m in (
        MetricInfo("gravity", "gravity_resistance", "gravity resistance", False, _load_ratio),
        MetricInfo("ferrari_canny", "ferrari_canny", "Ferrari-Canny", True, _epsilon_share),
        MetricInfo(
            "robust_force_closure",
            "robust_force_closure",
            "robust force closure",
            True,
            _probability,
        ),
    )
}
#: What the analytic rankings are named: each metric, and ``combined`` (their mean rank).
METRICS: tuple[str, ...] = (*REGISTRY, "combined")
#: What ``plan`` ranks by: the analytic rankings, or a learned success model's P(success).
PLAN_METRICS: tuple[str, ...] = (*METRICS, "learned")
#: The same names for the type checker (a test holds them equal to the tuples above).
RankMetric = Literal["gravity", "ferrari_canny", "robust_force_closure", "combined"]
PlanMetric = Literal["gravity", "ferrari_canny", "robust_force_closure", "combined", "learned"]


def ranking_key(
    gravity: FloatArray,
    ferrari_canny: FloatArray,
    robust_force_closure: FloatArray,
    metric: str,
    weights: tuple[float, float, float] = (1.0, 1.0, 1.0),
) -> FloatArray:
    """Sort key per grasp, smaller is better: gravity resistance (N; infinite last), minus
    Ferrari-Canny, minus robust force closure, or for ``"combined"`` minus the ``weights``-mean
    of the three percentile ranks. The one ranking of the planner and the environment."""
    values = (gravity, ferrari_canny, robust_force_closure)
    if metric in REGISTRY:
        return REGISTRY[metric].key(values[list(REGISTRY).index(metric)])
    if metric != "combined":
        raise InputError(f"metric must be one of {', '.join(METRICS)}, got {metric!r}")
    ranks = [_percentile(-info.key(v)) for info, v in zip(REGISTRY.values(), values, strict=True)]
    w = np.asarray(weights, dtype=float)
    return np.asarray(-(w @ np.stack(ranks)) / w.sum())


def rank_order(
    gravity: FloatArray,
    ferrari_canny: FloatArray,
    robust_force_closure: FloatArray,
    metric: str,
    weights: tuple[float, float, float] = (1.0, 1.0, 1.0),
) -> np.ndarray:
    """Indices best first by :func:`ranking_key`; values equal to 6 significant digits are ties,
    broken by robust force closure, then Ferrari-Canny."""
    key = quantize(ranking_key(gravity, ferrari_canny, robust_force_closure, metric, weights))
    return np.lexsort((-np.asarray(ferrari_canny), -np.asarray(robust_force_closure), key))


def rank_scores(
    scores: Mapping[str, FloatArray],
    metric: str,
    weights: tuple[float, float, float] = (1.0, 1.0, 1.0),
) -> np.ndarray:
    """:func:`rank_order` of scores given by their names (``gravity_resistance``,
    ``ferrari_canny``, ``robust_force_closure``: a dataset's columns, the env's offer)."""
    g, fc, rfc = (np.asarray(scores[info.score], dtype=float) for info in REGISTRY.values())
    return rank_order(g, fc, rfc, metric, weights)


def learned_order(
    success: FloatArray, ferrari_canny: FloatArray, robust_force_closure: FloatArray
) -> np.ndarray:
    """Indices best first by a success model's P(``success``), ties (6 significant digits)
    broken as :func:`rank_order` breaks them: the one learned ranking of the planner, the
    predictor policy and the offline evaluation."""
    key = quantize(-np.asarray(success, dtype=float))
    return np.lexsort((-np.asarray(ferrari_canny), -np.asarray(robust_force_closure), key))


def quantize(key: FloatArray, digits: int = 6) -> FloatArray:
    """``key`` rounded to ``digits`` significant digits of its largest finite magnitude, so
    that solver noise is not a preference (infinite values kept)."""
    finite = np.isfinite(key)
    if not finite.any():
        return key
    scale = float(np.max(np.abs(key[finite]))) or 1.0
    out = key.copy()
    out[finite] = np.round(key[finite] / scale, digits)
    return out


def _percentile(values: FloatArray) -> FloatArray:
    """Rank of each value among all, in [0, 1] (ties share the mean rank); higher is better."""
    from scipy.stats import rankdata

    finite = np.where(np.isfinite(values), values, -np.inf)
    return np.asarray((rankdata(finite) - 1) / max(len(values) - 1, 1))


# ----------------------------------------------------------------------------- selection
#: A robot check: the limit each of the grasps' object-frame tip poses (n, 4, 4) breaks, or None.
RobotCheck = Callable[[FloatArray], list[str | None]]


class RobotVerdicts:
    """A robot check's verdicts: each pose asked once (a refill round ranks the earlier
    candidates again), many at a time, and the refusals the ranking meets counted by limit in
    ``rejected`` (a pose asked ahead that the ranking never reaches is not counted)."""

    def __init__(self, check: RobotCheck, rejected: dict[str, int]) -> None:
        self.check, self.rejected = check, rejected
        self.known: dict[bytes, str | None] = {}
        self.counted: set[bytes] = set()

    def ask(self, T: FloatArray) -> None:
        """Check the poses (n, 4, 4) not asked yet, together."""
        T = np.asarray(T, dtype=np.float64).reshape(-1, 4, 4)
        new = {t.tobytes(): t for t in T if t.tobytes() not in self.known}
        if new:
            limits = self.check(np.array(list(new.values())))
            self.known.update(zip(new, limits, strict=True))

    def met(self, T: FloatArray) -> str | None:
        """The verdict of a pose the ranking has reached (asked now if it was not)."""
        key = np.asarray(T, dtype=np.float64).tobytes()
        if key not in self.known:
            self.ask(T)
        limit = self.known[key]
        if limit is not None and key not in self.counted:
            self.counted.add(key)
            self.rejected[limit] = self.rejected.get(limit, 0) + 1
        return limit


def select(
    candidates: Candidates,
    cfg: PlannerConfig,
    learned: FloatArray | None = None,
    robot_check: RobotCheck | RobotVerdicts | None = None,
) -> np.ndarray:
    """Indices of the top-K grasps, best first, skipping near-duplicates of better ones and,
    with ``robot_check``, the grasps the robot cannot carry out (met in ranking order, until K
    are kept; checked ahead in batches of twice the open places, among the grasps that are not
    duplicates of those kept).

    Values of the ranking metric equal to 6 significant digits are ties (solver noise is not a
    preference: on a cube with the course's gamma = 0.1 m every perpendicular side grasp holds the
    weight with exactly ``m g / mu``); ties are broken by robust force closure, then Ferrari-Canny.
    ``metric="learned"`` ranks by ``learned`` (P(success) per candidate), ties broken likewise.
    """
    s = candidates.scores
    if cfg.metric == "learned":
        if learned is None:
            raise InputError("metric learned needs the candidates' P(success)")
        order = learned_order(learned, s.ferrari_canny, s.robust_force_closure)
    else:
        order = rank_order(
            s.gravity_resistance, s.ferrari_canny, s.robust_force_closure, cfg.metric, cfg.weights
        )
    order = order[s.force_closure[order] | (cfg.metric == "combined")]
    robot = (
        None
        if robot_check is None
        else robot_check
        if isinstance(robot_check, RobotVerdicts)
        else RobotVerdicts(robot_check, {})
    )
    picked: list[int] = []
    for n, i in enumerate(order):
        if any(duplicate(candidates, int(i), j, cfg) for j in picked):
            continue
        if robot is not None:
            if candidates.T_obj_tip[i].tobytes() not in robot.known:
                robot.ask(candidates.T_obj_tip[_ahead(candidates, order[n:], picked, cfg)])
            if robot.met(candidates.T_obj_tip[i]) is not None:
                continue
        picked.append(int(i))
        if len(picked) == cfg.top_k:
            break
    return np.asarray(picked, dtype=np.int64)


def _ahead(
    candidates: Candidates, order: np.ndarray, picked: list[int], cfg: PlannerConfig
) -> np.ndarray:
    """The next ``2 (top_k - kept)`` grasps of ``order`` that are not duplicates of those kept:
    the robot check's next batch."""
    want = 2 * (cfg.top_k - len(picked))
    out: list[int] = []
    for i in order:
        if not any(duplicate(candidates, int(i), j, cfg) for j in picked):
            out.append(int(i))
            if len(out) == want:
                break
    return np.asarray(out, dtype=np.int64)


def duplicate(c: Candidates, i: int, j: int, cfg: PlannerConfig) -> bool:
    """Whether grasps ``i`` and ``j`` are near-duplicates: every contact within
    ``cfg.dedupe_distance`` of the other's (in either finger order) and approaches within
    ``cfg.dedupe_angle``."""
    a, b = c.points[i], c.points[j]
    same = max(np.linalg.norm(a - b, axis=1))
    swapped = max(np.linalg.norm(a - b[::-1], axis=1))
    cos = float(c.T_obj_tip[i, :3, 2] @ c.T_obj_tip[j, :3, 2])
    return bool(min(same, swapped) <= cfg.dedupe_distance and cos >= np.cos(cfg.dedupe_angle))
