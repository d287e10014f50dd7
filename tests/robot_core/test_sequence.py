"""The grasp sequence as data, and the simulator following it."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import meshes
from analytic_planner.poses import tip_poses_from_contacts
from robot_core.sequence import Motion, Phase, SequenceConfig, grasp_sequence


def _grasp() -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", [170, 20, 35], degrees=True).as_matrix()
    T[:3, 3] = (0.6, 0.1, -0.1)
    return T


def test_the_steps_and_their_geometry() -> None:
    cfg = SequenceConfig(pregrasp_offset=0.08, lift_height=0.12, place_offset=(0.05, -0.1))
    T = _grasp()
    seq = grasp_sequence(T, cfg, place=True)
    assert [p.value for p in seq.phases] == [
        "ready", "open", "pregrasp", "approach", "close", "lift", "hold",
        "transport", "lower", "release", "retreat", "settle",
    ]  # fmt: skip
    assert seq.judged_by is Phase.SETTLE and seq.reset_steps == ()
    pose = {s.phase: s.T_base_tip for s in seq.steps[2:]}  # after the safe pose
    # every pose keeps the grasp's orientation
    for P in pose.values():
        np.testing.assert_allclose(P[:3, :3], T[:3, :3])
    approach_axis = T[:3, 2]
    np.testing.assert_allclose(pose[Phase.PREGRASP][:3, 3], T[:3, 3] - 0.08 * approach_axis)
    np.testing.assert_allclose(pose[Phase.APPROACH], T)
    np.testing.assert_allclose(pose[Phase.LIFT][:3, 3], T[:3, 3] + [0, 0, 0.12])
    np.testing.assert_allclose(pose[Phase.TRANSPORT][:3, 3], T[:3, 3] + [0.05, -0.1, 0.12])
    lowered = T[:3, 3] + [0.05, -0.1, cfg.place_clearance]
    np.testing.assert_allclose(pose[Phase.LOWER][:3, 3], lowered)
    np.testing.assert_allclose(
        pose[Phase.RETREAT][:3, 3], lowered + np.array([0, 0, cfg.retreat_height])
    )
    step = {s.phase: s for s in seq.steps}
    assert step[Phase.APPROACH].duration == pytest.approx(0.08 / cfg.approach_speed)
    assert step[Phase.LIFT].duration == pytest.approx(0.12 / cfg.lift_speed)
    assert step[Phase.TRANSPORT].duration == pytest.approx(
        np.hypot(0.05, 0.1) / cfg.transport_speed
    )
    assert step[Phase.APPROACH].motion is Motion.LINE and step[Phase.LIFT].motion is Motion.LINE
    assert step[Phase.CLOSE].motion is Motion.CLOSE and step[Phase.RELEASE].motion is Motion.OPEN


def test_without_placing_the_object_is_put_back_where_it_was_grasped() -> None:
    cfg = SequenceConfig(lift_height=0.12, place_clearance=0.004)
    T = _grasp()
    seq = grasp_sequence(T, cfg, place=False)
    assert seq.judged_by is Phase.HOLD
    assert [s.phase for s in seq.reset_steps] == [Phase.LOWER, Phase.RELEASE, Phase.RETREAT]
    lower, release, retreat = seq.reset_steps
    np.testing.assert_allclose(lower.T_base_tip[:3, 3], T[:3, 3] + [0, 0, 0.004])
    np.testing.assert_allclose(lower.T_base_tip[:3, :3], T[:3, :3])
    assert release.motion is Motion.OPEN
    np.testing.assert_allclose(retreat.T_base_tip[:3, 3], T[:3, 3] + [0, 0, 0.004 + 0.10])
    assert lower.duration == pytest.approx((0.12 - 0.004) / cfg.lift_speed)


def test_every_trial_starts_at_the_safe_pose_with_the_gripper_opened() -> None:
    from robot_core.robot import forward_kinematics

    cfg = SequenceConfig(safe_pose=(0.1, -1.0, 0.0, 2.0, 0.0, 0.6, 3.3))
    seq = grasp_sequence(_grasp(), cfg, place=False)
    ready, opened = seq.steps[:2]
    assert ready.motion is Motion.MOVE and ready.q_goal == cfg.safe_pose
    np.testing.assert_allclose(
        ready.T_base_tip, forward_kinematics(np.asarray(cfg.safe_pose), "right_gripper_tip")
    )
    assert opened.phase is Phase.OPEN and opened.motion is Motion.OPEN
    with pytest.raises(ValueError, match="safe_pose must be 7 joint angles"):
        SequenceConfig(safe_pose=(0.0, 9.0, 0.0, 0.0, 0.0, 0.0, 0.0))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"lift_speed": 0.0}, "lift_speed must be a finite number > 0"),
        ({"pregrasp_offset": float("nan")}, "pregrasp_offset"),
        ({"place_clearance": 0.2}, "place_clearance must not exceed lift_height"),
    ],
)
def test_bad_configs_are_refused(kwargs: dict, match: str) -> None:  # type: ignore[type-arg]
    with pytest.raises(ValueError, match=match):
        SequenceConfig(**kwargs)


def test_a_non_rigid_grasp_is_refused() -> None:
    T = _grasp()
    T[:3, :3] *= 2.0
    with pytest.raises(ValueError, match="rigid transform"):
        grasp_sequence(T, place=False)


def test_the_simulator_starts_the_approach_at_the_sequences_pregrasp() -> None:
    """A plan's own pre-grasp offset (5 cm here) moves where the simulated approach starts."""
    from sawyer_grasp_env.sim import GraspSimulator, SimConfig

    P = np.array([[[0.0, -0.025, 0.0], [0.0, 0.025, 0.0]]])
    T_obj_tip = tip_poses_from_contacts(P)[0]
    for offset in (0.05, 0.10):
        cfg = SimConfig(sequence=SequenceConfig(pregrasp_offset=offset), record_tip_trace=True)
        with GraspSimulator(meshes.load("cube").mesh, cfg) as sim:
            out = sim.attempt(T_obj_tip)
            T = sim.T_world_obj0 @ T_obj_tip
            first = np.asarray(sim.tip_trace[0])
        assert out.lifted
        start = grasp_sequence(T, cfg.sequence, place=False).step(Phase.PREGRASP).T_base_tip
        assert np.linalg.norm(first - start[:3, 3]) < 0.004  # the first 240 Hz step moved ~1 mm
        assert np.linalg.norm(first - T[:3, 3]) == pytest.approx(offset, abs=0.004)
