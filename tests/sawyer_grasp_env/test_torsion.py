"""The pads' stick-slip torsion law, checked without the simulator."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sawyer_grasp_env.sim.config import ContactPhysics
from sawyer_grasp_env.sim.torsion import point_contact, spring_constants, twist_step

finite = st.floats(-10.0, 10.0, allow_nan=False)


@given(twist=finite, rate=finite, limit=st.floats(0.0, 5.0), stiffness=st.floats(0.1, 100.0))
def test_the_torque_never_exceeds_the_limit_and_opposes_the_stretch(
    twist: float, rate: float, limit: float, stiffness: float
) -> None:
    step = twist_step(twist, rate, limit, stiffness, damping=0.0, dt=0.01)
    assert abs(step.torque) <= limit + 1e-12
    stretched = twist + rate * 0.01
    assert step.torque * stretched <= 0.0
    if step.slipping:  # the anchor follows: the spring carries exactly the limit
        assert -stiffness * step.twist == pytest.approx(step.torque)
    else:
        assert step.twist == stretched


def _spin_up(applied: float, limit: float, inertia: float = 2e-4, seconds: float = 1.0) -> float:
    """A rotor of the given inertia under a constant applied torque, held by the patch:
    the angle (rad) it has turned after ``seconds``."""
    dt = 1.0 / 240.0
    k, c = spring_constants(inertia, dt, ContactPhysics().torsion_stiffness_ratio)
    angle = rate = twist = 0.0
    for _ in range(round(seconds / dt)):
        step = twist_step(twist, rate, limit, k, c, dt)
        twist = step.twist
        rate += (applied + step.torque) / inertia * dt  # semi-implicit Euler, as Bullet
        angle += rate * dt
    return angle


@pytest.mark.parametrize(("fraction", "slips"), [(0.9, False), (1.1, True)])
def test_a_patch_holds_below_its_capacity_and_slides_above(fraction: float, slips: bool) -> None:
    limit, inertia = 0.05, 2e-4  # N m, kg m^2
    one, two = (_spin_up(fraction * limit, limit, inertia, t) for t in (1.0, 2.0))
    if slips:
        # sliding at the limit, the net torque (fraction - 1) * limit accelerates the rotor:
        # over the second second it turns a t^2 (3/2) more than over the first
        accel = (fraction - 1.0) * limit / inertia
        assert two - 2 * one == pytest.approx(accel, rel=0.02)
    else:  # a small deflection of the sticking spring, and no creep
        assert abs(one) < np.radians(2.0)
        assert two == pytest.approx(one, abs=1e-9)


def test_the_sticking_spring_is_stable_for_small_and_large_objects() -> None:
    for inertia in (1e-6, 1e-4, 1e-2):
        assert abs(_spin_up(0.0, 1.0, inertia=inertia)) == 0.0
        assert abs(_spin_up(1e-3, 1.0, inertia=inertia, seconds=3.0)) < 0.1


def test_point_contact_is_the_span_of_the_points_across_the_normal() -> None:
    n = np.array([0.0, 0.0, 1.0])
    along_normal = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.05]])  # depth spread does not count
    assert point_contact(along_normal, n, 0.005)
    across = np.array([[0.0, 0.0, 0.0], [0.012, 0.0, 0.0]])  # 6 mm either side of the centre
    assert not point_contact(across, n, 0.005)
    assert point_contact(across, n, 0.007)
    assert point_contact(np.array([[1.0, 2.0, 3.0]]), n, 1e-9)
