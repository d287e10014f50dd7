"""Ferrari-Canny: closed form versus qhull versus per-facet QPs; the handout's Monte Carlo form."""

from __future__ import annotations

import numpy as np
import pytest
from grasp_strategies import random_grasps, rigid, seeds
from handout_reference import hull_distance_per_facet, local_quality_alpha
from hypothesis import given
from scipy.spatial import ConvexHull

from analytic_planner import GraspConfig, ferrari_canny, force_closure
from analytic_planner.closure import wrench_generators
from analytic_planner.contacts import as_grasps
from analytic_planner.ferrari import sample_unit_wrenches


@given(seed=seeds)
def test_two_contact_closed_form_equals_qhull(seed: int) -> None:
    P, N = random_grasps(np.random.default_rng(seed), 8)
    cfg = GraspConfig(num_facets=8, torque_scale=10.0, torque_reference=(0.01, 0.0, 0.0))
    fast = ferrari_canny(P, N, cfg)
    hull = ferrari_canny(P, N, cfg, method="qhull")
    np.testing.assert_allclose(fast, hull, rtol=1e-7, atol=1e-12)


def test_epsilon_equals_independent_per_facet_qp() -> None:
    """Distance to the hull boundary = min over facets of the QP distance to that facet."""
    P, N = random_grasps(np.random.default_rng(10), 40)
    cfg = GraspConfig(num_facets=4)
    fc = force_closure(P, N, cfg)
    i = int(np.flatnonzero(fc)[0])
    g = as_grasps(P[i], N[i])
    W = wrench_generators(g.points[0], g.normals[0], cfg)
    hull = ConvexHull(W.T)
    per_facet = min(hull_distance_per_facet(W[:, simplex]) for simplex in hull.simplices)
    np.testing.assert_allclose(ferrari_canny(P[i], N[i], cfg), per_facet, rtol=1e-5)


def test_zero_without_force_closure() -> None:
    P, N = random_grasps(np.random.default_rng(11), 60)
    fc = force_closure(P, N)
    assert 0 < fc.sum() < 60
    eps = ferrari_canny(P, N)
    mc = ferrari_canny(P, N, method="monte_carlo", n_samples=50, rng=np.random.default_rng(0))
    assert np.all(eps[~fc] == 0) and np.all(eps[fc] > 0)
    assert np.all(mc[~fc] == 0) and np.all(mc[fc] > 0)


def test_monte_carlo_matches_independent_handout_qp() -> None:
    """Every LQ(w) by the handout's QP over alpha (cvxpy), no pruning, on several grasps."""
    P, N = random_grasps(np.random.default_rng(12), 30)
    cfg = GraspConfig(num_facets=8)
    chosen = np.flatnonzero(force_closure(P, N, cfg))[:4]
    # the same Gaussian draws as the sampler, normalized here (not by the code under test)
    draws = np.random.default_rng(3).standard_normal((60, 6))
    wrenches = draws / np.linalg.norm(draws, axis=1, keepdims=True)
    fast = ferrari_canny(
        P[chosen], N[chosen], cfg, method="monte_carlo", n_samples=60, rng=np.random.default_rng(3)
    )
    ref = [
        min(1.0 / np.sqrt(local_quality_alpha(P[i], N[i], cfg, w)) for w in wrenches)
        for i in chosen
    ]
    np.testing.assert_allclose(fast, ref, rtol=1e-4)


def test_monte_carlo_pruning_is_exact() -> None:
    """The bound-and-skip scan returns exactly the minimum over every sampled wrench."""
    from analytic_planner._linalg import least_distance, particular_and_null, split_range
    from analytic_planner.contacts import block_facets, cone_facets, grasp_map

    P, N = random_grasps(np.random.default_rng(16), 100)
    fc = force_closure(P, N)
    g = as_grasps(P[fc], N[fc])
    cfg = GraspConfig()
    wrenches = sample_unit_wrenches(np.random.default_rng(6), 300)
    fast = ferrari_canny(
        g.points, g.normals, method="monte_carlo", n_samples=300, rng=np.random.default_rng(6)
    )
    A = block_facets(cone_facets(cfg.mu, cfg.gamma, cfg.num_facets), 2)
    split = split_range(grasp_map(g.points, g.normals))
    for i in range(len(fast)):
        F_p, Nb = particular_and_null(split, i, wrenches.T)
        lq = []
        for j in range(len(wrenches)):
            z = least_distance(-(A @ Nb), A @ F_p[:, j])
            lq.append(F_p[:, j] @ F_p[:, j] + z @ z)
        np.testing.assert_allclose(fast[i], 1.0 / np.sqrt(max(lq)), rtol=1e-7)


def test_monte_carlo_never_increases_with_nested_samples() -> None:
    P, N = random_grasps(np.random.default_rng(13), 10)
    previous = np.full(10, np.inf)
    for n in (10, 50, 200, 1000):
        q = ferrari_canny(P, N, method="monte_carlo", n_samples=n, rng=np.random.default_rng(4))
        assert np.all(q <= previous)
        previous = q
    np.testing.assert_array_equal(
        sample_unit_wrenches(np.random.default_rng(4), 1000)[:50],
        sample_unit_wrenches(np.random.default_rng(4), 50),
    )


@given(seed=seeds)
def test_invariant_under_rigid_transform_and_finger_order(seed: int) -> None:
    P, N = random_grasps(np.random.default_rng(seed), 10)
    R, t = rigid(seed)
    ref = np.array([0.002, -0.001, 0.003])
    cfg = GraspConfig(torque_reference=ref)
    moved = GraspConfig(torque_reference=R @ ref + t)
    base = ferrari_canny(P, N, cfg)
    np.testing.assert_allclose(
        ferrari_canny(P @ R.T + t, N @ R.T, moved), base, rtol=1e-7, atol=1e-12
    )
    np.testing.assert_allclose(
        ferrari_canny(P[:, ::-1], N[:, ::-1], cfg), base, rtol=1e-7, atol=1e-12
    )


def test_grows_with_friction() -> None:
    P, N = random_grasps(np.random.default_rng(14), 40)
    previous = np.zeros(40)
    for mu in (0.2, 0.4, 0.6, 1.0):
        eps = ferrari_canny(P, N, GraspConfig(mu=mu))
        assert np.all(eps >= previous - 1e-12)
        previous = eps


def test_antipodal_sphere_grasp_is_better_than_an_off_axis_one() -> None:
    good = ferrari_canny([[0.0, -0.03, 0], [0, 0.03, 0]], [[0, -1.0, 0], [0, 1, 0]])
    tilt = np.array([0.0, 1.0, 0.3]) / np.linalg.norm([0.0, 1.0, 0.3])
    worse = ferrari_canny([[0.0, -0.03, 0], [0, 0.03, 0]], [[0, -1.0, 0], tilt])
    assert good > worse > 0


def test_three_contacts_use_the_hull() -> None:
    angles = 2 * np.pi * np.arange(3) / 3
    P = 0.03 * np.stack([np.cos(angles), np.sin(angles), np.zeros(3)], 1)
    eps = ferrari_canny(P, P, GraspConfig(num_facets=8))
    mc = ferrari_canny(
        P,
        P,
        GraspConfig(num_facets=8),
        method="monte_carlo",
        n_samples=30,
        rng=np.random.default_rng(0),
    )
    assert eps > 0 and mc > 0


def test_monte_carlo_needs_a_generator() -> None:
    with pytest.raises(ValueError, match=r"rng=np\.random\.default_rng"):
        ferrari_canny(
            [[0.0, -0.03, 0], [0, 0.03, 0]], [[0, -1.0, 0], [0, 1, 0]], method="monte_carlo"
        )


@pytest.mark.parametrize("r", [0.02, 0.03])
def test_antipodal_golden_friction_limited(r: float) -> None:
    """Hand derivation for contacts at +-r on the y axis, torque about their midpoint.

    With circular cones and a wrench (F_t, F_y, tau_t) (tangential force, squeeze-axis force,
    torque normal to the jaw axis), the tangential forces are t1,2 = (F_t -+ D) / 2 with
    |D| = |tau_t| / r. For F_t parallel to D the least total normal force is
    (|F_t| + |tau_t| / r) / mu + F_y, whose maximum on the unit sphere is
    sqrt(1 + 1/mu^2 + 1/(mu r)^2) (Cauchy-Schwarz); epsilon is its reciprocal. Torsion is not the
    bottleneck while r mu < gamma. Inscribed pyramids give a smaller epsilon converging to it.
    """
    pts, nrm = [[0.0, -r, 0.0], [0.0, r, 0.0]], [[0.0, -1.0, 0.0], [0.0, 1.0, 0.0]]
    mu = 0.5
    circle = 1.0 / np.sqrt(1.0 + mu**-2 + (mu * r) ** -2)
    for n in (8, 32, 64):
        assert ferrari_canny(pts, nrm, GraspConfig(num_facets=n)) <= circle
    np.testing.assert_allclose(
        ferrari_canny(pts, nrm, GraspConfig(num_facets=256)), circle, rtol=2e-4
    )


def test_antipodal_golden_torsion_limited() -> None:
    """Wide grasp (r mu > gamma): the torque about the jaw axis costs 1/gamma; epsilon = gamma."""
    pts, nrm = [[0.0, -0.3, 0.0], [0.0, 0.3, 0.0]], [[0.0, -1.0, 0.0], [0.0, 1.0, 0.0]]
    for gamma in (0.05, 0.1):
        eps = ferrari_canny(pts, nrm, GraspConfig(gamma=gamma, num_facets=16))
        np.testing.assert_allclose(eps, gamma, rtol=1e-9)


def test_monte_carlo_invariant_under_translation_and_finger_order() -> None:
    """The wrench samples live in the object frame: translating contacts and torque reference
    together, or swapping fingers, leaves the grasp wrench set and so the estimate unchanged."""
    P, N = random_grasps(np.random.default_rng(15), 8)
    shift = np.array([0.03, -0.01, 0.02])
    kw = {"method": "monte_carlo", "n_samples": 200}
    base = ferrari_canny(P, N, rng=np.random.default_rng(5), **kw)
    moved = ferrari_canny(
        P + shift, N, GraspConfig(torque_reference=shift), rng=np.random.default_rng(5), **kw
    )
    swapped = ferrari_canny(P[:, ::-1], N[:, ::-1], rng=np.random.default_rng(5), **kw)
    np.testing.assert_allclose(moved, base, rtol=1e-7)
    np.testing.assert_allclose(swapped, base, rtol=1e-7)
