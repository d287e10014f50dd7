"""Force closure: closed form versus the general LP, invariances, monotonicity, golden cases."""

from __future__ import annotations

import numpy as np
import pytest
from grasp_strategies import random_grasps, rigid, seeds
from hypothesis import given

from analytic_planner import GraspConfig, force_closure
from analytic_planner.closure import internal_force_basis, separating_direction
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


def _rows(degrees: list[float], scale: float = 1.0) -> np.ndarray:
    a = np.radians(degrees)
    return scale * np.stack([np.cos(a), np.sin(a)], axis=-1)


def test_the_separating_direction_bisects_the_widest_gap_per_batch_item() -> None:
    """Three items of five rows each (batch and row axes of different lengths):
    - rows at 0..60 degrees: the widest gap (300 degrees) is bisected at 210 degrees;
    - rows all round: no direction;
    - rows at 0 and 180 degrees and between: a gap of exactly pi is not enough.
    Each item on its own gives the same answer."""
    rows = np.stack(
        [
            _rows([0, 15, 30, 45, 60], scale=1e3),
            _rows([0, 72, 144, 216, 288]),
            _rows([0, 45, 90, 135, 180], scale=1e-3),
        ]
    )
    x = separating_direction(rows)
    np.testing.assert_allclose(x[0], [np.cos(np.radians(210)), np.sin(np.radians(210))])
    assert np.all(rows[0] @ x[0] < 0)
    assert np.isnan(x[1]).all() and np.isnan(x[2]).all()
    for i in range(3):
        np.testing.assert_array_equal(separating_direction(rows[i : i + 1])[0], x[i])


def test_a_zero_row_is_judged_against_its_own_items_scale() -> None:
    """A 1e-10 row beside rows of length 1e3 is zero (the strict system has no solution);
    beside rows of length 1e-3 it is a real row, and the cone still separates."""
    big = _rows([0, 15, 30, 45, 60], scale=1e3)
    small = _rows([0, 15, 30, 45, 60], scale=1e-3)
    big[2] *= 1e-13
    small[2] *= 1e-7
    x = separating_direction(np.stack([big, small]))
    assert np.isnan(x[0]).all() and not np.isnan(x[1]).any()


def test_batches_of_two_contact_grasps_equal_the_grasps_one_by_one() -> None:
    """interior_internal_force on 40 random grasps (lines of every length and direction, some
    in force closure, some not) equals the grasps one at a time, and each force found has zero
    net wrench and pushes on both contacts."""
    from analytic_planner.closure import interior_internal_force

    rng = np.random.default_rng(11)
    P, N = random_grasps(rng, 40)
    g = as_grasps(P, N)
    cfg = GraspConfig(mu=0.5)
    f = interior_internal_force(g.points, g.normals, cfg)
    assert 5 < np.isfinite(f[:, 0]).sum() < 40
    for i in range(40):
        one = interior_internal_force(g.points[i : i + 1], g.normals[i : i + 1], cfg)[0]
        np.testing.assert_allclose(one, f[i], atol=1e-12)
    G = grasp_map(g.points, g.normals, cfg.torque_reference, cfg.torque_scale)
    ok = np.isfinite(f[:, 0])
    np.testing.assert_allclose((G @ f[:, :, None])[ok, :, 0], 0.0, atol=1e-9)
    assert np.all(f[ok][:, [0, 4]] > 0)  # pushing on both contacts


def test_the_general_lp_force_pushes_with_unit_total_normal_force() -> None:
    """Three contacts around a ball: the LP's internal force has zero net wrench and normal
    components (every fourth entry) that sum to one, as its normalisation says."""
    from analytic_planner.closure import positive_internal_force

    a = np.radians([90.0, 210.0, 330.0])
    P = 0.03 * np.stack([np.cos(a), np.sin(a), np.zeros(3)], axis=-1)
    N = -P / 0.03  # inward normals
    cfg = GraspConfig()
    f0 = positive_internal_force(P, N, cfg)
    assert f0 is not None and f0.shape == (12,)
    G = grasp_map(P[None], N[None], cfg.torque_reference, cfg.torque_scale)[0]
    np.testing.assert_allclose(G @ f0, 0.0, atol=1e-9)
    assert f0[2::4].sum() == pytest.approx(1.0, abs=1e-9) and np.all(f0[2::4] > 0)


def test_a_line_steep_to_both_normals_closes_with_enough_friction() -> None:
    """Normals 65 degrees off the contact line (|e.n0| + |e.n1| = 0.85, below one): with
    mu = 3 (a 71.6 degree cone) the squeeze is inside both cones; with mu = 1 it is not."""
    t = np.radians(65.0)
    p = [[0.0, -0.02, 0.0], [0.0, 0.02, 0.0]]
    n = [[np.sin(t), -np.cos(t), 0.0], [-np.sin(t), np.cos(t), 0.0]]
    assert force_closure(p, n, GraspConfig(mu=3.0))
    assert not force_closure(p, n, GraspConfig(mu=1.0))
