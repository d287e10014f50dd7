"""Contact frames, grasp map, friction-cone discretization and input validation."""

from __future__ import annotations

import numpy as np
import pytest
from grasp_strategies import random_grasps

from analytic_planner.contacts import (
    as_grasps,
    cone_facets,
    cone_generators,
    contact_frames,
    grasp_map,
)

GOOD_P = [[0.0, -0.02, 0.0], [0.0, 0.02, 0.0]]
GOOD_N = [[0.0, -1.0, 0.0], [0.0, 1.0, 0.0]]


@pytest.mark.parametrize(
    ("points", "normals", "match"),
    [
        (np.zeros((2, 2)), np.zeros((2, 2)), r"shape \(k, 3\) or \(n, k, 3\)"),
        (GOOD_P, [[0, 0, 1.0]], "normals must have the shape"),
        ([[0, 0, 0.0]], [[0, 0, 1.0]], "at least 2 contacts"),
        ([[np.nan, 0, 0], [0, 0.02, 0]], GOOD_N, "finite"),
        (GOOD_P, [[0, 0, 0.0], [0, 1.0, 0]], "non-zero"),
        ([[0, 0, 0.0], [0, 0, 0.0]], GOOD_N, "coincident"),
    ],
)
def test_bad_inputs_raise_clear_errors(points: object, normals: object, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        as_grasps(points, normals)


def test_contact_frames_are_rotations_with_inward_z() -> None:
    P, N = random_grasps(np.random.default_rng(0), 50)
    g = as_grasps(P, N)
    R = contact_frames(g.points, g.normals)
    eye = np.broadcast_to(np.eye(3), R.shape)
    np.testing.assert_allclose(np.swapaxes(R, -1, -2) @ R, eye, atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
    np.testing.assert_allclose(R[..., 2], -g.normals, atol=1e-12)


def test_grasp_map_columns_match_hand_computed_wrenches() -> None:
    g = as_grasps(*random_grasps(np.random.default_rng(1), 5))
    ref = np.array([0.01, -0.02, 0.005])
    G = grasp_map(g.points, g.normals, ref)
    R = contact_frames(g.points, g.normals)
    for n in range(5):
        for i in range(2):
            for j in range(3):
                force = R[n, i, :, j]
                expected = np.concatenate([force, np.cross(g.points[n, i] - ref, force)])
                np.testing.assert_allclose(G[n, :, 4 * i + j], expected, atol=1e-15)
            torsion = np.concatenate([np.zeros(3), R[n, i, :, 2]])
            np.testing.assert_allclose(G[n, :, 4 * i + 3], torsion, atol=1e-15)


@pytest.mark.parametrize("n", [3, 4, 8, 32])
def test_discretized_cone_is_inscribed_and_tight(n: int) -> None:
    mu, gamma = 0.5, 0.1
    F, A = cone_generators(mu, gamma, n), cone_facets(mu, gamma, n)
    assert F.shape == (4, 2 * n) and A.shape == (n + 2, 4)
    np.testing.assert_allclose(F[2], 1.0)
    np.testing.assert_allclose(np.linalg.norm(F[:2], axis=0), mu)  # edges on the true cone
    np.testing.assert_allclose(np.abs(F[3]), gamma)
    slack = A @ F
    assert np.all(slack <= 1e-12)
    assert np.all(np.sum(np.abs(slack) < 1e-12, axis=1) >= 2)  # each facet holds two edges
    # a point outside the true lateral cone is outside the pyramid
    outside = np.array([mu * 1.001, 0.0, 1.0, 0.0])
    assert np.any(A @ outside > 0)
    # the inscribed radius: the worst lateral direction reaches mu cos(pi / n)
    mid = np.array([np.cos(np.pi / n), np.sin(np.pi / n)]) * mu * np.cos(np.pi / n)
    np.testing.assert_allclose((A @ np.array([*mid, 1.0, 0.0]))[0], 0.0, atol=1e-12)
