"""The shared contact model: each piece equals the one built alone, and the metrics read the
piece of their own torque reference and scale."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from grasp_strategies import random_grasps

from analytic_planner import GraspConfig, ferrari_canny, force_closure, gravity_resistance
from analytic_planner._linalg import split_range
from analytic_planner.contact_batch import ContactBatch
from analytic_planner.contacts import contact_frames, grasp_map
from analytic_planner.gravity import batch_gravity_resistance


def test_pieces_equal_the_ones_built_alone() -> None:
    P, N = random_grasps(np.random.default_rng(0), 200)
    cfg = GraspConfig(torque_reference=(0.01, -0.02, 0.005), torque_scale=7.0)
    batch = ContactBatch(P, N, cfg)
    assert np.array_equal(batch.frames, contact_frames(batch.points, batch.normals))
    G = grasp_map(batch.points, batch.normals, cfg.torque_reference, 7.0)
    assert np.array_equal(batch.grasp_map(cfg.torque_reference, 7.0), G)
    assert np.array_equal(batch.split(cfg.torque_reference, 7.0).S, split_range(G).S)
    closed = force_closure(P, N, cfg, method="lp")  # the general test, not the closed form
    assert 40 < closed.sum() < 160
    assert np.array_equal(batch.force_closure, closed)


def test_each_map_is_built_once_per_reference_and_scale() -> None:
    batch = ContactBatch(*random_grasps(np.random.default_rng(1), 5))
    assert batch.grasp_map() is batch.grasp_map((0.0, 0.0, 0.0), 1.0)
    assert batch.split() is batch.split()
    scaled = batch.grasp_map(torque_scale=10.0)
    assert scaled is not batch.grasp_map()
    np.testing.assert_allclose(scaled[:, 3:], 10.0 * batch.grasp_map()[:, 3:])


def test_gravity_and_ferrari_read_their_own_torque_scale() -> None:
    """Gravity resistance balances gravity's wrench in N m (an unscaled map, whatever
    ``torque_scale`` says); the hull epsilon reads the scale. A batch that handed one metric the
    other's map would fail here."""
    P, N = random_grasps(np.random.default_rng(2), 60)
    one = GraspConfig(center_of_mass=(0.01, 0.0, 0.005))  # gravity's torque is not zero
    ten = replace(one, torque_scale=10.0)
    batch = ContactBatch(P, N, ten)
    eps = ferrari_canny(P, N, ten, method="qhull")
    np.testing.assert_allclose(ferrari_canny(P, N, ten, method="exact"), eps, rtol=1e-6, atol=1e-12)
    assert not np.allclose(eps, ferrari_canny(P, N, one, method="qhull"))
    np.testing.assert_allclose(
        batch_gravity_resistance(batch), gravity_resistance(P, N, one), rtol=1e-9
    )


@pytest.mark.parametrize("direction", [(0.0, 0.0, -1.0), (0.6, 0.0, -0.8), (0.0, 1.0, 0.0)])
def test_gravity_in_another_direction_reuses_the_map(direction: tuple[float, float, float]) -> None:
    P, N = random_grasps(np.random.default_rng(3), 80)
    cfg = GraspConfig(center_of_mass=(0.0, 0.0, 0.01))
    batch = ContactBatch(P, N, cfg)
    batch_gravity_resistance(batch)  # the upright map, built first
    alone = gravity_resistance(P, N, replace(cfg, gravity_direction=direction))
    assert np.array_equal(batch_gravity_resistance(batch, gravity_direction=direction), alone)
    if direction != (0.0, 0.0, -1.0):
        assert not np.array_equal(alone, batch_gravity_resistance(batch))
