"""Gravity resistance: golden cases, independent QP, convergence, invariances."""

from __future__ import annotations

import numpy as np
import pytest
from grasp_strategies import random_grasps, rigid, seeds
from handout_reference import gravity_alpha
from hypothesis import given

from analytic_planner import STANDARD_GRAVITY, GraspConfig, gravity_resistance
from analytic_planner.gravity import gravity_forces

WEIGHT = 0.25 * STANDARD_GRAVITY
SIDE = ([[0.0, -0.02, 0.0], [0.0, 0.02, 0.0]], [[0.0, -1.0, 0.0], [0.0, 1.0, 0.0]])


def test_side_grasp_held_by_friction_golden() -> None:
    """Horizontal antipodal grasp: each finger's friction carries half the weight, f3 = W / 2mu."""
    exact = gravity_resistance(*SIDE, cone="exact")
    np.testing.assert_allclose(exact, WEIGHT / 0.5, rtol=1e-5)
    for n in (8, 32, 64):
        disc = gravity_resistance(*SIDE, GraspConfig(num_facets=n))
        # the inscribed polygon's reach in the load direction lies in [mu cos(pi/n), mu]
        assert WEIGHT / 0.5 - 1e-9 <= disc <= WEIGHT / (0.5 * np.cos(np.pi / n)) + 1e-9


def test_vertical_grasp_golden() -> None:
    """Fingers above and below: the lower finger's normal force alone carries the weight."""
    p, n = [[0.0, 0.0, -0.025], [0.0, 0.0, 0.025]], [[0.0, 0.0, -1.0], [0.0, 0.0, 1.0]]
    for cone in ("discretized", "exact"):
        np.testing.assert_allclose(gravity_resistance(p, n, cone=cone), WEIGHT, rtol=1e-5)
    np.testing.assert_allclose(gravity_resistance(p, n, GraspConfig(mu=0.0)), WEIGHT, rtol=1e-9)


def test_infeasible_is_infinite() -> None:
    assert gravity_resistance(*SIDE, GraspConfig(mu=0.0)) == np.inf  # frictionless side grasp
    assert gravity_resistance(*SIDE, GraspConfig(mu=0.0), cone="exact") == np.inf
    pts, nrm = [[0.0, 0.0, 0.025], [0.03, 0.0, 0.025]], [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]]
    assert gravity_resistance(pts, nrm) == np.inf  # both fingers on top only push it down


def test_matches_independent_alpha_qp() -> None:
    P, N = random_grasps(np.random.default_rng(7), 25)
    cfg = GraspConfig(num_facets=16, torque_reference=(0.005, 0.0, -0.01))
    fast = gravity_resistance(P, N, cfg)
    ref = np.array([gravity_alpha(p, n, cfg) for p, n in zip(P, N, strict=True)])
    np.testing.assert_array_equal(np.isinf(fast), np.isinf(ref))
    finite = np.isfinite(ref)
    assert finite.sum() >= 5
    np.testing.assert_allclose(fast[finite], ref[finite], rtol=2e-4)


def test_discretized_converges_to_exact_from_the_conservative_side() -> None:
    P, N = random_grasps(np.random.default_rng(8), 30)
    exact_f = gravity_forces(P, N, cone="exact")
    exact_norm = np.linalg.norm(exact_f, axis=1)
    finite = np.isfinite(exact_norm)
    assert finite.sum() >= 10
    previous, worst = np.full(30, np.inf), np.inf
    for n in (8, 16, 32, 64, 128, 256):  # doubling: each polygon contains the previous one
        norm = np.linalg.norm(gravity_forces(P, N, GraspConfig(num_facets=n)), axis=1)
        assert np.all(norm[finite] <= previous[finite] * (1 + 1e-6))  # monotone
        assert np.all(norm[finite] >= exact_norm[finite] * (1 - 1e-5))  # conservative
        gap = np.max(norm[finite] / exact_norm[finite] - 1)
        assert gap < worst
        previous, worst = norm, gap
    assert worst < 2e-3
    exact_J = gravity_resistance(P, N, cone="exact")
    fine_J = gravity_resistance(P, N, GraspConfig(num_facets=256))
    np.testing.assert_allclose(fine_J[finite], exact_J[finite], rtol=2e-3)
    default_J = gravity_resistance(P, N)
    assert np.median(np.abs(default_J[finite] / exact_J[finite] - 1)) < 0.01


@given(seed=seeds)
def test_invariant_under_rigid_transform_and_finger_order(seed: int) -> None:
    P, N = random_grasps(np.random.default_rng(seed), 6)
    R, t = rigid(seed)
    com = np.array([0.003, -0.002, 0.001])
    cfg = GraspConfig(center_of_mass=com, torque_reference=com)
    moved = GraspConfig(
        gravity_direction=R @ np.array(cfg.gravity_direction),
        center_of_mass=R @ com + t,
        torque_reference=R @ com + t,
    )
    base = gravity_resistance(P, N, cfg)
    np.testing.assert_allclose(gravity_resistance(P @ R.T + t, N @ R.T, moved), base, rtol=1e-6)
    np.testing.assert_allclose(gravity_resistance(P[:, ::-1], N[:, ::-1], cfg), base, rtol=1e-6)


def test_torque_reference_does_not_change_the_physics() -> None:
    P, N = random_grasps(np.random.default_rng(9), 10)
    a = gravity_resistance(P, N, GraspConfig(center_of_mass=(0.01, 0, 0)))
    b = gravity_resistance(
        P, N, GraspConfig(center_of_mass=(0.01, 0, 0), torque_reference=(0.05, -0.02, 0.03))
    )
    np.testing.assert_allclose(a, b, rtol=1e-6)


def test_rejects_unknown_cone() -> None:
    with pytest.raises(ValueError, match="cone must be"):
        gravity_resistance(*SIDE, cone="round")  # type: ignore[arg-type]
