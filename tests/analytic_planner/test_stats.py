"""Reporting statistics against independent computations."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy import stats as scipy_stats

from analytic_planner.stats import roc_auc, spearman, wilson


@given(k=st.integers(0, 40), extra=st.integers(0, 40))
def test_wilson_bounds_solve_the_score_equation(k: int, extra: int) -> None:
    """The Wilson bounds are the two p where |p_hat - p| = z sqrt(p (1 - p) / n)."""
    n = k + extra
    if n == 0:
        return
    lo, hi = wilson(k, n)
    z, phat = 1.959963984540054, k / n
    for p in (lo, hi):
        if 1e-6 < p < 1 - 1e-6:  # at 0 or n successes a bound is 0 or 1 itself
            assert abs(phat - p) == pytest.approx(z * np.sqrt(p * (1 - p) / n), abs=1e-9)
    assert 0 <= lo <= phat <= hi <= 1


def test_wilson_refuses_impossible_counts() -> None:
    with pytest.raises(ValueError, match="successes"):
        wilson(3, 2)


@given(st.lists(st.tuples(st.floats(-5, 5), st.booleans()), min_size=2, max_size=30))
def test_auc_is_the_share_of_correctly_ordered_pairs(pairs: list[tuple[float, bool]]) -> None:
    scores = np.array([p[0] for p in pairs])
    labels = np.array([p[1] for p in pairs])
    pos, neg = scores[labels], scores[~labels]
    if len(pos) == 0 or len(neg) == 0:
        assert np.isnan(roc_auc(scores, labels))
        return
    wins = sum(1.0 if a > b else 0.5 if a == b else 0.0 for a, b in itertools.product(pos, neg))
    assert roc_auc(scores, labels) == pytest.approx(wins / (len(pos) * len(neg)))


@given(st.lists(st.tuples(st.integers(0, 5), st.integers(0, 5)), min_size=3, max_size=20))
def test_spearman_matches_scipy(pairs: list[tuple[int, int]]) -> None:
    x = np.array([p[0] for p in pairs], dtype=float)
    y = np.array([p[1] for p in pairs], dtype=float)
    ours = spearman(x, y)
    if np.ptp(x) == 0 or np.ptp(y) == 0:
        assert np.isnan(ours)
    else:
        assert ours == pytest.approx(scipy_stats.spearmanr(x, y).statistic)
