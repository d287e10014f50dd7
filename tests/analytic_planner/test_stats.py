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


def test_wilson_at_the_ends_of_the_counts() -> None:
    """No trials is refused; one trial is fine. At 0 or n successes the open end is exactly 0
    or 1 (the formula alone gives 1e-17 or 1 - 1e-16 for some n), and 1 success of 1 has the
    closed-form lower bound 1 / (1 + z^2)."""
    z = 1.959963984540054
    with pytest.raises(ValueError, match="trials > 0"):
        wilson(0, 0)
    assert wilson(1, 1)[0] == pytest.approx(1 / (1 + z * z), rel=1e-12)
    assert wilson(1, 1)[1] == 1.0
    for n in range(1, 50):
        assert wilson(0, n)[0] == 0.0 and wilson(n, n)[1] == 1.0
        assert wilson(1, n)[0] > 0.0


def test_spearman_is_nan_without_a_warning_when_one_side_is_constant() -> None:
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert np.isnan(spearman(np.array([1.0, 1.0, 1.0]), np.array([1.0, 2.0, 3.0])))
        assert np.isnan(spearman(np.array([1.0, 2.0, 3.0]), np.array([4.0, 4.0, 4.0])))
        assert np.isnan(spearman(np.array([1.0]), np.array([2.0])))
    assert spearman(np.array([1.0, 2.0]), np.array([5.0, 3.0])) == pytest.approx(-1.0)


def test_spearman_takes_boolean_outcomes() -> None:
    """Real lifts are booleans: ranked as 0 and 1 (ties averaged), as scipy does."""
    lifted = np.array([True, False, True, True, False])
    score = np.array([0.9, 0.1, 0.7, 0.4, 0.5])
    expected = scipy_stats.spearmanr(lifted.astype(float), score).statistic
    assert spearman(lifted, score) == pytest.approx(expected)
    assert spearman(score, lifted) == pytest.approx(expected)
