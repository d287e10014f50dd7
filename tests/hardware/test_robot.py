"""The pure robot layer: forward kinematics, its Jacobian and the numerical inverse kinematics."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from hardware.robot import (
    LOWER,
    NEUTRAL,
    UPPER,
    IKSettings,
    forward_kinematics,
    jacobian,
    solve_ik,
)

joint_sets = st.lists(st.floats(-1.0, 1.0), min_size=7, max_size=7).map(
    lambda u: np.asarray(NEUTRAL) + 0.6 * np.asarray(u)
)


@given(q=joint_sets)
def test_the_jacobian_is_the_derivative_of_forward_kinematics(q: np.ndarray) -> None:
    """Central differences of the tip pose against the analytic geometric Jacobian."""
    h = 1e-6
    J = jacobian(q)
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = h
        Tp, Tm = (
            forward_kinematics(q + dq, "right_gripper_tip"),
            forward_kinematics(q - dq, "right_gripper_tip"),
        )
        v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        dR = (
            (Tp[:3, :3] - Tm[:3, :3])
            / (2 * h)
            @ forward_kinematics(q, "right_gripper_tip")[:3, :3].T
        )
        w = np.array([dR[2, 1], dR[0, 2], dR[1, 0]])
        np.testing.assert_allclose(J[:3, i], v, atol=1e-6)
        np.testing.assert_allclose(J[3:, i], w, atol=1e-6)


@settings(max_examples=25, deadline=None)
@given(q=joint_sets)
def test_ik_reaches_any_pose_forward_kinematics_reaches(q: np.ndarray) -> None:
    q = np.clip(q, LOWER, UPPER)
    T = forward_kinematics(q, "right_gripper_tip")
    sol = solve_ik(T, seeds=[np.asarray(NEUTRAL)])
    assert sol.within(1e-5, 1e-5), sol
    assert np.all(sol.q >= LOWER) and np.all(sol.q <= UPPER)
    np.testing.assert_allclose(forward_kinematics(sol.q, "right_gripper_tip"), T, atol=1e-5)


def test_an_out_of_reach_pose_is_reported_not_faked() -> None:
    T = forward_kinematics(np.asarray(NEUTRAL), "right_gripper_tip")
    T[0, 3] += 2.0  # 2 m beyond the arm's 1.26 m reach
    sol = solve_ik(T, settings=IKSettings(iterations=100))
    assert sol.position_error > 0.5
    assert not sol.within(0.005, 0.05)
