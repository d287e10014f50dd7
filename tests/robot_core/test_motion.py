"""The motion checks at their edges: each limit allows exactly its boundary and refuses the
smallest step past it, and each refusal says what broke, where, in which phase.

Lengths are sums of powers of two where a sum must be exact (a table at -0.125 m, a 7.8125 mm
clearance, a 3.90625 mm pad reach), so "exactly at the limit" is exact in floating point.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot_core.motion import (
    ObjectBox,
    SafetyConfig,
    UnsafeMotion,
    _check_arm,
    _check_clear_of,
    _check_jumps,
    _check_tip,
    _finger_points,
    _line,
    _on_the_way,
    describe,
    plan_motion,
)
from robot_core.robot import NEUTRAL, arm_lowest, forward_kinematics
from robot_core.sequence import GraspSequence, Motion, Phase, Step

TABLE = -0.125
CLEAR = 2.0**-7  # 7.8125 mm
REACH = 2.0**-8  # 3.90625 mm
EDGE = SafetyConfig(table_z=TABLE, table_clearance=CLEAR, pad_reach=REACH)
TIP = forward_kinematics(np.asarray(NEUTRAL), "right_gripper_tip")


def _tip_at(z: float, tip_z_axis: float = -1.0, x: float = 0.5, y: float = 0.0) -> np.ndarray:
    """A tip pose at (x, y, z) whose z axis points down (-1), up (+1) or level (0)."""
    T = np.eye(4)
    if tip_z_axis < 0:
        T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    elif tip_z_axis == 0:
        T[:3, :3] = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
    T[:3, 3] = (x, y, z)
    return T


def test_the_pads_may_touch_the_clearance_exactly_and_no_lower() -> None:
    """Pointing down, the pads reach 3.9 mm below the tip: a tip at table + clearance + reach
    is allowed, half a reach lower is refused."""
    _check_tip(_tip_at(TABLE + CLEAR + REACH), "approach", EDGE, TABLE)
    with pytest.raises(UnsafeMotion) as refused:
        _check_tip(_tip_at(TABLE + CLEAR + REACH / 2), "approach", EDGE, TABLE)
    assert str(refused.value) == "approach: the pads would come within 8 mm of the table"


def test_the_pads_reach_below_the_tip_only_when_it_points_down() -> None:
    """Pointing up or level, the pads are not below the tip: the tip itself keeps the clearance
    (exactly at it is allowed, 1 um under it is not)."""
    for axis in (1.0, 0.0):
        _check_tip(_tip_at(TABLE + CLEAR, axis), "lift", EDGE, TABLE)
        with pytest.raises(UnsafeMotion, match="within 8 mm of the table"):
            _check_tip(_tip_at(TABLE + CLEAR - 1e-6, axis), "lift", EDGE, TABLE)


def test_the_workspace_box_includes_its_faces() -> None:
    cfg = SafetyConfig(table_z=TABLE)
    lo, hi = cfg.workspace_min, cfg.workspace_max
    for corner in (lo, hi):
        _check_tip(_tip_at(0.3, x=corner[0], y=corner[1]), "move", cfg, TABLE)
    with pytest.raises(UnsafeMotion) as refused:
        _check_tip(_tip_at(0.3, x=hi[0] + 1e-6), "move", cfg, TABLE)
    assert str(refused.value) == f"move leaves the workspace box {lo}-{hi}"
    with pytest.raises(UnsafeMotion, match="leaves the workspace box"):
        _check_tip(_tip_at(0.3, y=lo[1] - 1e-6), "move", cfg, TABLE)


def test_the_arm_may_come_exactly_to_its_clearance() -> None:
    q = np.asarray(NEUTRAL)
    cfg = SafetyConfig(table_z=TABLE, arm_clearance=0.01)
    table = arm_lowest(q) - cfg.arm_clearance
    while table + cfg.arm_clearance > arm_lowest(q):  # exactly at the limit, not 1 ulp above
        table = math.nextafter(table, -math.inf)
    _check_arm(q, "ready", cfg, table)
    with pytest.raises(UnsafeMotion) as refused:
        _check_arm(q, "ready", cfg, table + 1e-6, " (note)")
    assert (
        str(refused.value) == "ready: the arm's links would come within 10 mm of the table (note)"
    )


def test_the_object_box_includes_its_faces_and_grows_by_the_margin() -> None:
    T = np.eye(4)
    T[:3, 3] = (0.5, 0.0, -0.125)
    half = np.array([2.0**-6, 2.0**-5, 2.0**-4])
    box = ObjectBox(T, tuple(-half), tuple(half))
    step, margin = 2.0**-10, 2.0**-10
    faces = T[:3, 3] + np.array([[half[0], 0, 0], [-half[0], 0, 0], [0, half[1], -half[2]]])
    assert box.contains(faces, 0.0).all()
    out = np.array([[step, 0, 0], [-step, 0, 0], [0, step, -step]])
    assert not box.contains(faces + out, 0.0).any()
    assert box.contains(faces + out, margin).all()
    assert not box.contains(faces + 1.5 * out, margin).any()


def test_the_open_fingers_are_the_tip_and_a_pad_either_side_along_y() -> None:
    q = np.asarray(NEUTRAL)
    points = _finger_points(q[None], 0.048)[0]
    tip, y = TIP[:3, 3], TIP[:3, 1]
    np.testing.assert_allclose(points, [tip, tip - 0.048 * y, tip + 0.048 * y], atol=1e-12)


def test_points_on_the_way_are_spaced_and_end_where_asked() -> None:
    """0.1 rad at 0.02 rad spacing: 4 points strictly between, 5 with the segment's end."""
    a, b = np.zeros(7), np.zeros(7)
    b[2] = 0.1
    inner = np.array(list(_on_the_way(np.array([a, b]), 0.02, ends=False)))
    np.testing.assert_allclose(inner[:, 2], [0.02, 0.04, 0.06, 0.08], atol=1e-12)
    both = np.array(list(_on_the_way(np.array([a, b]), 0.02, ends=True)))
    np.testing.assert_allclose(both[:, 2], [0.02, 0.04, 0.06, 0.08, 0.1], atol=1e-12)


def test_a_straight_line_is_one_pose_per_step_and_one_when_it_has_no_length() -> None:
    end = TIP.copy()
    end[2, 3] -= 0.05
    poses = _line(TIP, end, 0.01)
    assert len(poses) == 5
    np.testing.assert_allclose([T[2, 3] for T in poses], TIP[2, 3] - [0.01, 0.02, 0.03, 0.04, 0.05])
    assert len(_line(TIP, TIP, 0.01)) == 1


def test_a_line_step_is_planned_at_the_default_spacing_and_checked_for_jumps() -> None:
    q = np.asarray(NEUTRAL)
    end = TIP.copy()
    end[2, 3] -= 0.05
    line = Step(Phase.APPROACH, Motion.LINE, end, 1.0)
    [plan] = plan_motion(GraspSequence((line,)), q, SafetyConfig(table_z=-0.5))
    assert len(plan.waypoints) == 5  # 1 cm apart
    with pytest.raises(UnsafeMotion, match=r"^approach: a joint jumps .* rad between waypoints"):
        plan_motion(GraspSequence((line,)), q, SafetyConfig(table_z=-0.5, max_joint_step=0.001))
    move = Step(Phase.PREGRASP, Motion.MOVE, end, 1.0)  # one waypoint: nothing to jump between
    plan_motion(GraspSequence((move,)), q, SafetyConfig(table_z=-0.5, max_joint_step=0.001))


def test_a_jump_is_refused_between_two_waypoints_and_allowed_at_the_limit() -> None:
    step = Step(Phase.LIFT, Motion.LINE, np.eye(4), 0.4)
    cfg = SafetyConfig(table_z=TABLE, max_joint_step=0.25)
    two = np.zeros((2, 7))
    two[1, 0] = 0.25
    _check_jumps(two, step, cfg)
    two[1, 0] = 0.375
    with pytest.raises(UnsafeMotion) as refused:
        _check_jumps(two, step, cfg)
    assert str(refused.value) == (
        "lift: a joint jumps 0.38 rad between waypoints (limit 0.25): the straight line passes "
        "near a singularity"
    )


def test_the_fingers_may_not_sweep_through_the_object_even_at_a_waypoint() -> None:
    """Small joint steps (under the check spacing) through a waypoint whose open fingers are in
    the object's box: the waypoint itself is checked. A move that ends in the box is not
    refused for getting there (as into a bowl)."""
    q0 = np.asarray(NEUTRAL)
    q1, q2 = q0.copy(), q0.copy()
    q1[5] += 0.01
    q2[5] += 0.02
    tip1 = forward_kinematics(q1, "right_gripper_tip")
    T_obj = np.eye(4)
    T_obj[:3, 3] = tip1[:3, 3]
    box = ObjectBox(T_obj, (-0.002, -0.002, -0.002), (0.002, 0.002, 0.002))
    assert not box.contains(_finger_points(q2[None], 0.048)[0], 0.0).any()
    step = Step(Phase.PREGRASP, Motion.MOVE, np.eye(4), 1.0)
    cfg = SafetyConfig(table_z=TABLE, object_margin=0.0)
    with pytest.raises(UnsafeMotion) as refused:
        _check_clear_of(box, np.array([q0, q1, q2]), step, cfg)
    where = np.round(tip1[:3, 3], 3).tolist()
    assert str(refused.value) == (
        f"pregrasp: on the way, the open fingers (tip at {where} m) would sweep through the object"
    )
    _check_clear_of(box, np.array([q0, q2, q1]), step, cfg)  # ends in the box: allowed


def test_the_refusals_name_the_phase_the_pose_and_the_miss() -> None:
    q = np.asarray(NEUTRAL)
    far = TIP.copy()
    far[:3, 3] = (0.99, 0.0, 0.55)  # inside the box, beyond the arm's reach pointing down
    step = Step(Phase.PREGRASP, Motion.MOVE, far, 1.0)
    with pytest.raises(UnsafeMotion) as refused:
        plan_motion(GraspSequence((step,)), q, SafetyConfig(table_z=TABLE))
    message = str(refused.value)
    assert message.startswith("pregrasp: tip at [0.99, 0.0, 0.55] m is out of reach (inverse ")
    miss = float(message.split("misses by ")[1].split(" mm")[0])
    assert 1.0 < miss < 500.0  # in millimetres
    with pytest.raises(ValueError) as no_table:
        plan_motion(GraspSequence((step,)), q, SafetyConfig())
    assert str(no_table.value) == ("plan_motion needs the table height: SafetyConfig(table_z=...)")
    bent = q.copy()
    bent[0] = 10.0
    goal = Step(Phase.READY, Motion.MOVE, TIP, 1.0, tuple(bent))
    with pytest.raises(UnsafeMotion) as at_limit:
        plan_motion(GraspSequence((goal,)), q, SafetyConfig(table_z=TABLE))
    assert str(at_limit.value) == (
        f"ready: joint angles {np.round(bent, 3).tolist()} needs a joint at its limit"
    )


@pytest.mark.parametrize(
    ("settings", "said"),
    [
        ({"speed_ratio": 0.0}, "speed ratio must be in (0, 0.5], got 0.0"),
        ({"speed_ratio": 0.6}, "speed ratio must be in (0, 0.5], got 0.6"),
        ({"speed_ratio": 0.6, "max_speed_ratio": 1.5}, "speed ratio must be in (0, 1.5], got 0.6"),
        ({"workspace_min": (0.0, 0.0), "workspace_max": (1.0, 1.0, 1.0)}, "workspace_min must"),
        ({"workspace_max": (1.0, 0.6)}, "workspace_min must be below workspace_max on every axis"),
        ({"workspace_min": (0.25, 0.6, 0.0)}, "workspace_min must be below workspace_max"),
        ({"table_z": math.inf}, "table_z must be a finite height in m, got inf"),
        ({"path_check_step": 0.0}, "path_check_step must be > 0 rad, got 0.0"),
    ],
)
def test_a_bad_safety_setting_is_refused_saying_which(settings: dict, said: str) -> None:
    with pytest.raises(ValueError) as refused:
        SafetyConfig(**settings)
    assert str(refused.value).startswith(said)


def test_the_limits_of_the_safety_settings_are_allowed() -> None:
    SafetyConfig(speed_ratio=0.5)  # at its cap
    SafetyConfig(speed_ratio=1.0, max_speed_ratio=1.0)  # full speed, when a lab allows it
    SafetyConfig(path_check_step=1e-6)


def test_the_dry_run_table() -> None:
    q = np.asarray(NEUTRAL)
    end = TIP.copy()
    end[:3, 3] = (0.5, 0.125, 0.0625)
    plans = plan_motion(
        GraspSequence((Step(Phase.PREGRASP, Motion.MOVE, end, 2.5),)), q, SafetyConfig(table_z=-0.5)
    )
    lines = describe(plans).splitlines()
    assert (
        lines[0] == f"{'phase':<10} {'motion':<6} {'tip x y z (m)':<24} {'waypoints':>9} {'s':>6}"
    )
    assert (
        lines[1]
        == f"{'pregrasp':<10} {'move':<6} {'  0.500   0.125   0.062':<24} {1:>9} {'2.50':>6}"
    )


def test_a_batch_names_each_refusals_kind_and_plans_the_rest() -> None:
    """Grasp sequences of one shape planned together: the out-of-box, out-of-reach, at-limit
    and too-low grasps come back as their UnsafeMotion with its kind; the good one as its
    plan, the same as alone."""
    from robot_core.motion import plan_motions
    from robot_core.sequence import SequenceConfig, grasp_sequence

    def down(x: float, y: float, z: float) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = np.diag([1.0, -1.0, -1.0])
        T[:3, 3] = (x, y, z)
        return T

    table = -0.15
    poses = [down(1.3, 0, -0.1), down(0.8, 0.55, -0.1), down(0.8, 0.4, -0.1),
             down(0.65, 0, table + 0.001), down(0.65, 0, -0.1)]  # fmt: skip
    seqs = [grasp_sequence(T, place=False) for T in poses]
    start = np.asarray(SequenceConfig().safe_pose)
    answers = plan_motions(seqs, start, SafetyConfig(table_z=table))
    kinds = [a.kind if isinstance(a, UnsafeMotion) else None for a in answers]
    assert kinds == ["workspace", "reach", "joint limit", "pads at table", None]
    alone = plan_motion(seqs[-1], start, SafetyConfig(table_z=table))
    good = answers[-1]
    assert isinstance(good, list) and len(good) == len(alone)
    for a, b in zip(good, alone, strict=True):
        np.testing.assert_array_equal(a.waypoints, b.waypoints)
    with pytest.raises(ValueError, match="kind must be one of reach, joint limit, workspace"):
        UnsafeMotion("no", "stuck")
