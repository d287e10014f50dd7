"""The grasp metrics by name, and the one ranking of candidates by them.

Every part that names a metric (the ``plan`` CLI, the planner, the environment's offer, the
scripted policies, the offline evaluation, the report) reads :data:`REGISTRY` and ranks through
:func:`rank_order` or :func:`learned_order`, so a metric added here is known everywhere.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np

from analytic_planner._types import FloatArray
from meshes.errors import InputError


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
    """

    name: str
    score: str
    label: str
    higher_is_better: bool

    def key(self, values: FloatArray) -> FloatArray:
        """(n,) float: a sort key, smaller is better (an infinite J last)."""
        v = np.asarray(values, dtype=float)
        if self.higher_is_better:
            return np.asarray(-v)
        return np.asarray(np.where(np.isfinite(v), v, np.inf))


#: The three metrics, in the handout's order.
REGISTRY: dict[str, MetricInfo] = {
    m.name: m
    for m in (
        MetricInfo("gravity", "gravity_resistance", "gravity resistance", False),
        MetricInfo("ferrari_canny", "ferrari_canny", "Ferrari-Canny", True),
        MetricInfo("robust_force_closure", "robust_force_closure", "robust force closure", True),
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
