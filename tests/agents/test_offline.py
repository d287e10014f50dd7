"""Offline scoring of selection policies on a dataset's rows, on a table small enough to work
out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from agents import offline
from agents.predictor import GraspTable
from analytic_planner.learned import MODEL_FEATURES, SuccessModel
from analytic_planner.ranking import METRICS
from analytic_planner.stats import wilson


def hand_table(empty_scenes: int = 2) -> GraspTable:
    """Three scenes of two candidates and ``empty_scenes`` scenes where none was offered.

    scene 0: slot 0 fails (rfc 0.9, J 5), slot 1 succeeds (rfc 0.2, J 1)
    scene 1: slot 0 succeeds (rfc 0.8, J 1), slot 1 fails (rfc 0.1, J 5)
    scene 2: both fail (rfc 0.5 / 0.4, J 5 / inf: cannot hold the weight)
    Top-1 by robust force closure: fail, success, fail; by gravity (smaller J): success,
    success, fail; some candidate succeeds: scenes 0 and 1.
    """
    y = np.array([False, True, True, False, False, False])
    rfc = np.array([0.9, 0.2, 0.8, 0.1, 0.5, 0.4])
    gravity = np.array([5.0, 1.0, 1.0, 5.0, 5.0, np.inf])
    return GraspTable(
        X=np.zeros((6, len(MODEL_FEATURES))),
        y=y,
        objects=np.array(["a", "a", "a", "a", "b", "b"]),
        scenes=np.array([0, 0, 1, 1, 2, 2]),
        slots=np.array([0, 1, 0, 1, 0, 1]),
        scores={
            "gravity_resistance": gravity,
            "ferrari_canny": np.full(6, 0.01),
            "robust_force_closure": rfc,
        },
        empty_scenes=empty_scenes,
    )


def test_scenes_with_nothing_offered_are_failures_for_every_policy() -> None:
    data = hand_table(empty_scenes=2)
    rfc = offline.analytic(data, "robust_force_closure")
    assert rfc.success.tolist() == [False, True, False, False, False] and rfc.rate == 0.2
    best = offline.oracle(data)
    assert best.success.tolist() == [True, True, False, False, False] and best.rate == 0.4
    first = offline.choose(data, lambda rows: np.arange(len(rows)))  # always slot 0
    assert first.tolist() == [False, True, False, False, False]
    assert offline.oracle(hand_table(empty_scenes=0)).rate == pytest.approx(2 / 3)


def test_gravity_is_scored_with_smaller_resistance_better() -> None:
    """Successes have J = 1, failures 5 or inf: gravity separates them perfectly (AUC 1, not
    0), and its top-1 picks the success in scenes 0 and 1."""
    data = hand_table()
    gravity = offline.analytic(data, "gravity")
    assert gravity.auc == pytest.approx(1.0)
    assert gravity.success.tolist() == [True, True, False, False, False]
    # robust force closure: 4 of the 8 (success, failure) pairs are in order
    assert offline.analytic(data, "robust_force_closure").auc == pytest.approx(4 / 8)


def first_feature_model() -> SuccessModel:
    """A one-layer model whose logit is the first feature: P(success) rises with it."""
    f = len(MODEL_FEATURES)
    w = np.zeros((f, 1))
    w[0, 0] = 1.0
    return SuccessModel([w], [np.zeros(1)], np.zeros(f), np.ones(f))


def test_a_learned_ranking_picks_its_most_likely_candidate_and_reports_its_auc() -> None:
    """Feature 0 puts slot 1 first in scene 0 (a success), slot 1 in scene 1 (a failure) and
    slot 0 in scene 2 (a failure). Its AUC by hand: the successes (rows 1, 2; values 3, 1)
    against the failures (rows 0, 3, 4, 5; values 1, 2, 0, -1): 3 beats all 4, 1 beats 2 of
    them and ties one (half), (4 + 2.5) / 8."""
    data = hand_table(empty_scenes=1)
    data.X[:, 0] = [1.0, 3.0, 1.0, 2.0, 0.0, -1.0]
    result = offline.learned(data, first_feature_model(), "mine")
    assert result.policy == "mine"
    assert offline.learned(data, first_feature_model()).policy == "predictor"
    assert result.success.tolist() == [True, False, False, False]
    assert result.auc == pytest.approx(6.5 / 8)
    everyone = offline.compare(data, {"mine": first_feature_model()})
    assert [r.policy for r in everyone] == [
        *(f"analytic:{m}" for m in METRICS),
        "mine",
        "oracle",
    ]
    assert everyone[-2].success.tolist() == result.success.tolist()
    assert everyone[-2].auc == result.auc


def test_the_table_has_a_row_per_policy_with_its_rate_interval_scenes_and_auc() -> None:
    data = hand_table(empty_scenes=1)
    rows = [offline.analytic(data, "robust_force_closure"), offline.oracle(data)]
    text = offline.table(rows).splitlines()
    assert text[0].split() == ["policy", "success", "95%", "CI", "scenes", "AUC"]
    assert set(text[1]) == {"-"} and len(text[1]) == len(text[0])
    lo, hi = wilson(1, 4)
    assert text[2].split() == [
        "analytic:robust_force_closure",
        "0.250",
        f"{lo:.2f}-{hi:.2f}",
        "4",
        "0.500",
    ]
    lo, hi = wilson(2, 4)
    assert text[3].split() == ["oracle", "0.500", f"{lo:.2f}-{hi:.2f}", "4", "-"]
    assert len(text) == 4
