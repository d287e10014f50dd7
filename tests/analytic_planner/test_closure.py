"""Force closure: closed form versus the general LP, invariances, monotonicity, golden cases."""

from __future__ import annotations

import numpy as np
import pytest
from grasp_strategies import random_grasps, rigid, seeds
from hypothesis import given

from analytic_planner import GraspConfig, force_closure
from analytic_planner.closure import internal_force_basis
from analytic_planner.contacts import as_grasps, grasp_map


@pytest.mark.parametrize(
    ("cfg", "spread"),
    [(GraspConfig(), 0.3), (GraspConfig(mu=0.2, gamma=0.01, num_facets=8), 0.08)],
)
def test_closed_form_agrees_with_general_lp(cfg: GraspConfig, spread: float) -> None:
    P, N = random_grasps(np.random.default_rng(2), 400, spread=spread)
    closed = force_closure(P, N, cfg, method="closed_form")
    lp = force_closure(P, N, cfg, method="lp")
    np.testing.assert_array_equal(closed, lp)
    assert 0.1 < closed.mean() < 0.9  # both outcomes are exercised


def test_internal_force_basis_is_in_the_null_space() -> None:
    g = as_grasps(*random_grasps(np.random.default_rng(3), 100))
    G = grasp_map(g.points, g.normals, (0.01, 0.02, -0.03))
    N = internal_force_basis(g.points, g.normals)
    scale = np.linalg.norm(G, axis=(1, 2))[:, None, None] * np.linalg.norm(N, axis=1)[:, None]
    assert np.all(np.abs(G @ N) <= 1e-13 * scale)
    assert np.all(np.linalg.matrix_rank(N) == 2)


def test_two_hard_contacts_are_never_force_closure() -> None:
    P, N = random_grasps(np.random.default_rng(4), 200, spread=0.05)
    hard = GraspConfig(gamma=0.0)
    assert not force_closure(P, N, hard).any()
    assert not force_closure(P, N, hard, method="lp").any()
    assert force_closure(P, N).mean() > 0.5


def test_antipodal_and_tangent_golden_cases() -> None:
    p = [[0.0, -0.02, 0.0], [0.0, 0.02, 0.0]]
    assert force_closure(p, [[0, -1.0, 0], [0, 1.0, 0]])
    assert force_closure(p, [[0, 1.0, 0], [0, -1.0, 0]])  # expanding grasp inside a ring
    assert not force_closure(p, [[1.0, 0, 0], [1.0, 0, 0]])  # normals tangent to the line
    assert not force_closure(p, [[0, -1.0, 0], [0, 1.0, 0]], GraspConfig(mu=0.0))


def test_line_inside_both_cones_is_sufficient() -> None:
    """MLS: the squeeze along the contact line is an interior internal force."""
    rng = np.random.default_rng(5)
    P, N = random_grasps(rng, 400)
    g = as_grasps(P, N)
    e = g.points[:, 1] - g.points[:, 0]
    e /= np.linalg.norm(e, axis=1, keepdims=True)
    mu_eff = 0.5 * np.cos(np.pi / 32)
    angle_ok = np.arctan(mu_eff) - 1e-3
    inside1 = np.arccos(np.clip(np.sum(-g.normals[:, 0] * e, 1), -1, 1)) < angle_ok
    inside2 = np.arccos(np.clip(np.sum(g.normals[:, 1] * e, 1), -1, 1)) < angle_ok
    fc = force_closure(P, N)
    assert (inside1 & inside2).sum() > 20
    assert np.all(fc[inside1 & inside2])


def test_discretized_closure_implies_exact_cone_closure() -> None:
    P, N = random_grasps(np.random.default_rng(6), 40)
    cfg = GraspConfig(num_facets=8)
    disc = force_closure(P, N, cfg)
    exact = force_closure(P, N, cfg, method="socp")
    assert np.all(exact[disc])
    fine = force_closure(P, N, GraspConfig(num_facets=256))
    assert np.mean(fine == exact) >= 0.95


@given(seed=seeds)
def test_invariant_under_rigid_transform_and_finger_order(seed: int) -> None:
    P, N = random_grasps(np.random.default_rng(seed), 20)
    R, t = rigid(seed)
    base = force_closure(P, N)
    np.testing.assert_array_equal(force_closure(P @ R.T + t, N @ R.T), base)
    np.testing.assert_array_equal(force_closure(P[:, ::-1], N[:, ::-1]), base)


@given(seed=seeds)
def test_monotone_in_friction(seed: int) -> None:
    P, N = random_grasps(np.random.default_rng(seed), 30)
    previous = np.zeros(30, dtype=bool)
    for mu in (0.1, 0.3, 0.5, 0.8, 1.2):
        now = force_closure(P, N, GraspConfig(mu=mu))
        assert np.all(now[previous])
        previous = now


def test_three_contacts_use_the_lp() -> None:
    angles = 2 * np.pi * np.arange(3) / 3
    P = 0.03 * np.stack([np.cos(angles), np.sin(angles), np.zeros(3)], 1)
    assert force_closure(P, P)  # outward normals of a disc rim
    with pytest.raises(ValueError, match="exactly 2 contacts"):
        force_closure(P, P, method="closed_form")
