"""The pure robot layer: forward kinematics, its Jacobian and the numerical inverse kinematics."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from robot_core.robot import (
    LOWER,
    NEUTRAL,
    UPPER,
    IKSettings,
    arm_lowest,
    arm_lowest_many,
    forward_kinematics,
    forward_kinematics_many,
    jacobian,
    rotation_vector,
    solve_ik,
    solve_ik_many,
)
from sawyer_grasp_common.errors import InputError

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


@settings(max_examples=15, deadline=None)
@given(targets=st.lists(joint_sets, min_size=2, max_size=6), far=st.integers(0, 5))
def test_many_targets_solved_together_get_the_answers_each_gets_alone(
    targets: list[np.ndarray], far: int
) -> None:
    """Rows converge after different numbers of iterations (one target 2 m out of reach never
    does): each row of the batch is the answer its target and seed get alone."""
    T = forward_kinematics_many(np.clip(np.array(targets), LOWER, UPPER), "right_gripper_tip")
    T[far % len(T), 0, 3] += 2.0
    seeds = np.roll(np.clip(np.array(targets), LOWER, UPPER), 1, axis=0)  # another row's angles
    cfg = IKSettings(iterations=60)
    many = solve_ik_many(T, seeds, settings=cfg)
    for k in range(len(T)):
        alone = solve_ik(T[k], seeds=[seeds[k]], settings=cfg)
        np.testing.assert_allclose(many.q[k], alone.q, atol=1e-9)
        assert many.position_error[k] == pytest.approx(alone.position_error, abs=1e-9)
        assert many.angle_error[k] == pytest.approx(alone.angle_error, abs=1e-9)
    assert not many.within(0.005, 0.05)[far % len(T)]


def test_ik_of_mismatched_targets_and_seeds_is_refused() -> None:
    with pytest.raises(InputError, match="3 targets but 2 seeds"):
        solve_ik_many(np.repeat(np.eye(4)[None], 3, axis=0), np.zeros((2, 7)))
    with pytest.raises(InputError, match=r"joint angles must be 7 values, got shape \(6,\)"):
        forward_kinematics(np.zeros(6))


@given(q=joint_sets, q2=joint_sets)
def test_many_configurations_at_once_equal_one_by_one(q: np.ndarray, q2: np.ndarray) -> None:
    """The batched chain (the motion checks' path) against the one the inverse kinematics uses."""
    Q = np.array([q, q2])
    for link in ("right_hand", "right_gripper_tip"):
        many = forward_kinematics_many(Q, link)
        for k in range(2):
            np.testing.assert_allclose(many[k], forward_kinematics(Q[k], link), atol=1e-12)
    np.testing.assert_allclose(arm_lowest_many(Q), [arm_lowest(q), arm_lowest(q2)], atol=1e-12)


@given(
    axis=st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).filter(
        lambda v: float(np.linalg.norm(v)) > 1e-3
    ),
    angle=st.one_of(
        st.floats(0.0, np.pi),
        st.floats(np.pi - 2e-3, np.pi),  # both sides of the half-turn switch
        st.floats(0.0, 1e-9),
    ),
)
def test_the_rotation_vector_is_scipys(axis: list[float], angle: float) -> None:
    """The closed form of the inverse kinematics' orientation error against scipy's."""
    rotvec = np.asarray(axis) / np.linalg.norm(axis) * angle
    R = Rotation.from_rotvec(rotvec).as_matrix()
    expected = Rotation.from_matrix(R).as_rotvec()
    got = rotation_vector(R)
    if angle > np.pi - 1e-6:  # a half turn about a and about -a are the same rotation
        assert np.isclose(np.linalg.norm(got), np.linalg.norm(expected), atol=1e-9)
        assert abs(abs(float(got @ expected)) - float(expected @ expected)) < 1e-6
    else:
        np.testing.assert_allclose(got, expected, atol=1e-9)
