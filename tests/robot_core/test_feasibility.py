"""The one feasibility rule: grasps the Sawyer can and cannot carry out, each refusal with its
limit, and the planner asking it (the two grasps that failed in ``make demo`` are refused)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import meshes
from analytic_planner.config import GraspConfig
from analytic_planner.gripper import GripperSpec
from analytic_planner.planner import PlannerConfig, plan_mesh, with_center_of_mass
from robot_core.feasibility import (
    OBJECT_POSE,
    TABLE_Z,
    Feasibility,
    RobotPlacement,
    check_grasp,
    check_grasps,
    check_sequences,
    default_placement,
    object_pose,
)
from robot_core.motion import LIMITS, ObjectBox, SafetyConfig
from robot_core.sequence import grasp_sequence
from sawyer_grasp_common.errors import InputError


def top_down(x: float, y: float, z: float) -> np.ndarray:
    """A tip pose pointing straight down, closing along base y."""
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    T[:3, 3] = (x, y, z)
    return T


def level(z: float) -> np.ndarray:
    """A level approach along +y at height ``z`` in front of the robot (closing along x)."""
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2] = (0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)
    T[:3, 3] = (0.65, 0.0, z)
    return T


def test_a_top_down_grasp_in_front_of_the_robot_is_feasible_lift_and_place() -> None:
    for place in (False, True):
        verdict = check_grasp(top_down(0.65, 0.0, -0.1), table_z=TABLE_Z, place=place)
        assert verdict == Feasibility(True) and verdict.failure is None


#: A grasp refused for each of five limits, with the limit.
REFUSED = [
    (top_down(1.3, 0.0, -0.1), "workspace"),  # beyond the 1 m box
    (top_down(0.8, 0.55, -0.1), "reach"),  # inside the box, beyond the arm
    (top_down(0.8, 0.4, -0.1), "joint limit"),
    (top_down(0.65, 0.0, TABLE_Z + 0.001), "pads at table"),  # pads 1 mm above it
    (level(TABLE_Z + 0.035), "arm at table"),  # the forearm of a low level approach
]


@pytest.mark.parametrize(("T", "limit"), REFUSED)
def test_each_refusal_names_its_limit_and_how_an_attempt_fails(T: np.ndarray, limit: str) -> None:
    verdict = check_grasp(T, table_z=TABLE_Z, place=False)
    assert not verdict.ok and verdict.limit == limit, verdict
    assert verdict.failure == LIMITS[limit] and verdict.detail


def test_grasps_checked_together_get_the_answers_each_gets_alone() -> None:
    """The batched check (the offer's and the planner's) against one grasp at a time: a grid of
    top-down grasps over the workspace and one grasp per limit, lift and place, with a box in
    the way of some: the same verdict and the same message for every grasp, every limit met."""
    T_box = np.eye(4)
    T_box[:3, 3] = (0.6, 0.15, 0.1)
    box = ObjectBox(T_box, (-0.05, -0.05, -0.05), (0.05, 0.05, 0.05))
    grid = [
        top_down(x, y, z)
        for x in (0.45, 0.65, 0.85)
        for y in (-0.3, 0.0, 0.3)
        for z in (TABLE_Z + 0.001, -0.1, 0.05)
    ]
    Ts = np.array(grid + [T for T, _ in REFUSED])
    limits = set()
    for place in (False, True):
        together = check_grasps(Ts, table_z=TABLE_Z, place=place, obj=box)
        alone = [check_grasp(T, table_z=TABLE_Z, place=place, obj=box) for T in Ts]
        assert together == alone
        limits |= {v.limit for v in together}
    assert limits == {None, *LIMITS} - {"jump"}
    # sequences of both shapes in one call: each planned with its own kind
    mixed = [grasp_sequence(T, place=k % 2 == 0) for k, T in enumerate(Ts)]
    answers = check_sequences(mixed, table_z=TABLE_Z, obj=box)
    for k, T in enumerate(Ts):
        assert answers[k] == check_grasp(T, table_z=TABLE_Z, place=k % 2 == 0, obj=box)


def test_the_table_height_decides_at_the_edge() -> None:
    """The same top-down grasp with the pads 3 mm above the table passes the 2 mm clearance;
    the table 2 mm higher refuses it (the clearance is the safety config's)."""
    T = top_down(0.65, 0.0, TABLE_Z + 0.003 + SafetyConfig().pad_reach)
    assert check_grasp(T, table_z=TABLE_Z, place=False).ok
    assert check_grasp(T, table_z=TABLE_Z + 0.002, place=False).limit == "pads at table"


def test_the_place_is_checked_only_when_placing() -> None:
    """At y = -0.5 the lift is fine but the place 15 cm further out leaves the reach."""
    T = top_down(0.65, -0.5, -0.1)
    assert check_grasp(T, table_z=TABLE_Z, place=False).ok
    assert not check_grasp(T, table_z=TABLE_Z, place=True).ok


def test_the_object_pose_puts_its_lowest_point_on_the_table() -> None:
    T = object_pose(0.6, 0.1, math.radians(90), -0.064, TABLE_Z)
    np.testing.assert_allclose(T[:3, 3], (0.6, 0.1, TABLE_Z + 0.064))
    np.testing.assert_allclose(T[:3, :3] @ [1.0, 0.0, 0.0], (0.0, 1.0, 0.0), atol=1e-12)
    with pytest.raises(InputError, match="yaw must be a finite number"):
        object_pose(0.6, 0.1, math.nan, -0.064, TABLE_Z)


def test_a_placement_checks_the_object_frame_grasp_where_the_object_stands() -> None:
    """RobotPlacement.check(T_obj_tip) is check_grasp(T_base_obj @ T_obj_tip) with the object's
    box: a grasp fine at 0.65 m is refused with the object moved to 0.98 m."""
    bounds = np.array([[-0.02, -0.02, -0.02], [0.02, 0.02, 0.02]])
    T_obj_tip = top_down(0.0, 0.0, 0.0)
    near = RobotPlacement(object_pose(0.65, 0.0, 0.0, -0.02, TABLE_Z), bounds)
    far = RobotPlacement(object_pose(0.98, 0.0, 0.0, -0.02, TABLE_Z), bounds)
    assert near.check(T_obj_tip).ok and near.limit(T_obj_tip) is None
    assert (
        far.limit(T_obj_tip)
        == check_grasp(far.T_base_obj @ T_obj_tip, table_z=TABLE_Z, place=True).limit
    )
    assert far.limit(T_obj_tip) is not None
    settings = near.settings()
    assert settings["robot"] == "sawyer" and settings["place"] is True
    assert settings["table_z"] == TABLE_Z and settings["yaw_deg"] == 0.0


@pytest.fixture(scope="module")
def pawn_plans() -> dict[str, tuple[object, object]]:
    """The pawn planned by gravity and by robust force closure, top 3, with and without the
    robot check (the demo's settings)."""
    loaded = meshes.load("pawn")
    mesh = loaded.mesh
    robot = default_placement(mesh)
    np.testing.assert_array_equal(
        robot.T_base_obj, object_pose(*OBJECT_POSE, float(mesh.bounds[0, 2]), TABLE_Z)
    )
    gcfg = with_center_of_mass(GraspConfig(), "mesh", mesh)
    out = {}
    for metric in ("gravity", "robust_force_closure"):
        # the planner as it was when make demo failed: without the body's object clearance
        cfg = PlannerConfig(metric=metric, top_k=3, object_clearance=0.0)  # type: ignore[arg-type]
        args = {"seed": 0, "config": cfg, "grasp_config": gcfg, "gripper": GripperSpec()}
        plain, _ = plan_mesh(loaded, **args)  # type: ignore[arg-type]
        checked, plan = plan_mesh(loaded, **args, robot=robot)  # type: ignore[arg-type]
        out[metric] = (plain, (checked, plan, robot))
    return out


@pytest.mark.parametrize(
    ("metric", "limit"), [("gravity", "joint limit"), ("robust_force_closure", "arm at table")]
)
def test_the_two_demo_failures_are_refused_by_the_planner_with_their_reason(
    pawn_plans: dict, metric: str, limit: str
) -> None:
    """Object-only planning ranks them second (the pawn's gravity grasp 1 was unreachable 10 of
    10 in ``make demo``, its robust-FC grasp 1 blocked by the forearm 3 of 3); with the robot
    check they are refused for that limit and the next distinct grasps take their places."""
    plain, (checked, plan, robot) = pawn_plans[metric]
    second = plain.chosen.T_obj_tip[1]
    assert robot.limit(second) == limit
    assert checked.robot_rejected == {limit: 1}
    assert len(checked.chosen.T_obj_tip) == 3
    assert all(robot.limit(T) is None for T in checked.chosen.T_obj_tip)
    assert not any(np.allclose(T, second) for T in checked.chosen.T_obj_tip)
    np.testing.assert_array_equal(checked.chosen.T_obj_tip[0], plain.chosen.T_obj_tip[0])
    assert plan.settings["robot"]["T_base_obj"] == np.round(robot.T_base_obj, 9).tolist()
