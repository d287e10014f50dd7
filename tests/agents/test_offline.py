"""Offline scoring of selection policies on a dataset's rows, on a table small enough to work
out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from agents import offline
from agents.predictor import GraspTable
from analytic_planner.learned import MODEL_FEATURES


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
