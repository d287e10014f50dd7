"""The metric registry and the one ranking: names agree everywhere, each metric's direction,
the combined rank, ties."""

from __future__ import annotations

import typing

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from analytic_planner.ranking import (
    METRICS,
    PLAN_METRICS,
    REGISTRY,
    PlanMetric,
    RankMetric,
    rank_order,
    rank_scores,
    ranking_key,
)
from sawyer_grasp_common.errors import InputError


def test_the_type_names_are_the_registry_names() -> None:
    assert typing.get_args(RankMetric) == METRICS == (*REGISTRY, "combined")
    assert typing.get_args(PlanMetric) == PLAN_METRICS


def test_every_part_that_lists_metrics_lists_the_registry() -> None:
    import argparse

    from analytic_planner.scoring import Scores
    from sawyer_grasp_cli import build_parser
    from sawyer_grasp_env.report import METRICS as REPORTED

    assert tuple(REGISTRY) == REPORTED
    fields = set(Scores.__dataclass_fields__)
    assert all(m.score in fields for m in REGISTRY.values())
    parser = build_parser("plan")
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    metric = next(a for a in sub.choices["plan"]._actions if a.dest == "metric")
    assert tuple(metric.choices or ()) == PLAN_METRICS


G = np.array([2.0, np.inf, 1.0, 3.0])  # J, N: smaller holds the weight with less force
FC = np.array([0.01, 0.03, 0.02, 0.0])
RFC = np.array([0.5, 0.9, 0.7, 0.1])


@pytest.mark.parametrize(
    ("metric", "best_first"),
    [
        ("gravity", [2, 0, 3, 1]),  # J ascending, the infinite J last
        ("ferrari_canny", [1, 2, 0, 3]),
        ("robust_force_closure", [1, 2, 0, 3]),
    ],
)
def test_each_metric_ranks_its_own_way(metric: str, best_first: list[int]) -> None:
    assert rank_order(G, FC, RFC, metric).tolist() == best_first
    scores = {"gravity_resistance": G, "ferrari_canny": FC, "robust_force_closure": RFC}
    assert rank_scores(scores, metric).tolist() == best_first


def test_combined_is_the_weighted_mean_percentile() -> None:
    # percentile ranks (higher better): gravity 2/3, 0, 1, 1/3; fc 1/3, 1, 2/3, 0;
    # rfc 1/3, 1, 2/3, 0. Equal weights: 4/9, 6/9, 7/9, 1/9
    np.testing.assert_allclose(ranking_key(G, FC, RFC, "combined"), -np.array([4, 6, 7, 1]) / 9)
    # gravity alone
    np.testing.assert_allclose(
        ranking_key(G, FC, RFC, "combined", (1.0, 0.0, 0.0)), -np.array([2, 0, 3, 1]) / 3
    )


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=2, max_size=8))
def test_ties_fall_to_robust_force_closure_then_ferrari_canny(rfc: list[float]) -> None:
    n = len(rfc)
    order = rank_order(np.ones(n), np.zeros(n), np.asarray(rfc), "gravity")
    assert np.all(np.diff(np.asarray(rfc)[order]) <= 0)


def test_an_unknown_metric_names_the_choices() -> None:
    with pytest.raises(InputError, match="gravity, ferrari_canny, robust_force_closure, combined"):
        ranking_key(G, FC, RFC, "epsilon")


def test_each_metrics_feature_is_its_score_on_a_unit_scale() -> None:
    """The numbers models and the env read: gravity's load ratio (1 when the normal forces
    alone carry the weight, 0 when nothing holds it, capped at 10), Ferrari-Canny over 0.02
    (capped at 1), robust force closure as it is."""
    from analytic_planner.ranking import REGISTRY

    g, fc, rfc = (REGISTRY[m].feature for m in ("gravity", "ferrari_canny", "robust_force_closure"))
    weight = 2.4525
    assert g(weight, weight) == 1.0 and g(2 * weight, weight) == 0.5
    assert g(float("inf"), weight) == 0.0 and g(weight / 100, weight) == 10.0
    assert fc(0.01, weight) == 0.5 and fc(0.05, weight) == 1.0 and fc(0.0, weight) == 0.0
    assert rfc(0.37, weight) == 0.37
