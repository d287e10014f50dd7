"""Physics profiles: the named settings, the free-space skip of the fast profile, and the
inverse kinematics the attempts share (memoized, side-effect free)."""

from __future__ import annotations

import dataclasses
from dataclasses import asdict

import numpy as np
import pytest

import meshes
from analytic_planner.poses import tip_poses_from_contacts
from robot_core.sequence import SequenceConfig
from sawyer_grasp_env.config import EnvConfig
from sawyer_grasp_env.sim import GraspSimulator, SimConfig
from sawyer_grasp_env.sim.config import FAST, REFERENCE, PhysicsProfile, physics_profile
from sawyer_grasp_env.sim.ik import solve_tip_ik
from sawyer_grasp_env.sim.outcome import Failure

CUBE = meshes.load("cube").mesh


def _top_down(x: float, half_width: float) -> np.ndarray:
    """A top-down grasp of the cube closing along the mesh's x axis at (x, 0, 0)."""
    P = np.array([[[x - half_width, 0.0, 0.0], [x + half_width, 0.0, 0.0]]])
    return tip_poses_from_contacts(P)[0]


def test_profiles_are_named_and_defaults_are_where_the_issue_puts_them() -> None:
    assert physics_profile("reference") is REFERENCE
    assert physics_profile("fast") is FAST
    # the fast profile (0.5 s hold) agrees with the reference on 97.3% of the labels, over the
    # 97% a default needs (README, "Physics profiles"): the environment's default; simulate
    # and the replay keep the faithful settings
    assert SimConfig().physics is REFERENCE
    assert EnvConfig().sim.physics is FAST  # the environment's, and so dataset's and evaluate's
    with pytest.raises(ValueError, match=r"physics profile must be one of \['fast', 'ref"):
        physics_profile("quick")


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("solver_iterations", 0, "solver_iterations must be a whole number >= 1"),
        ("ik_iterations", 2.5, "ik_iterations must be a whole number >= 1"),
        ("path_step", 0.0, "path_step must be None or > 0 m"),
        ("hold_time", -1.0, "hold_time must be None or >= 0"),
        ("time_step", 0.0, "time_step"),
    ],
)
def test_bad_profile_fields_are_refused(field: str, value: float, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        PhysicsProfile("bad", **{field: value})  # type: ignore[arg-type]


def test_a_profile_changes_only_the_sequence_fields_it_sets() -> None:
    base = SequenceConfig(hold_time=1.0, path_step=0.01, settle_time=0.5, lift_height=0.12)
    assert REFERENCE.sequence(base) == base
    short = PhysicsProfile("short", hold_time=0.4, place_settle_time=0.2).sequence(base)
    assert (short.hold_time, short.settle_time) == (0.4, 0.2)
    assert dataclasses.replace(short, hold_time=1.0, settle_time=0.5) == base


def test_the_fast_profile_holds_half_as_long() -> None:
    base = SequenceConfig()
    assert FAST.sequence(base) == dataclasses.replace(base, hold_time=0.5)
    assert (FAST.time_step, FAST.solver_iterations) == (REFERENCE.time_step, 50)


#: the free-space skip, measured as a profile (README: 92.3% agreement, so it is not one)
SKIP = PhysicsProfile("fast", skip_free_space=True)


def test_the_skip_simulates_the_approach_only_near_the_object() -> None:
    """A centred top-down cube grasp: skipping free space starts the approach at its last
    waypoint clear of the cube, so its first simulated tip position is below the pre-grasp
    pose, and the outcome is the reference's."""
    T = _top_down(0.0, 0.025)
    traces, outcomes = {}, {}
    for physics in (REFERENCE, SKIP):
        cfg = SimConfig(record_tip_trace=True, physics=physics)
        with GraspSimulator(CUBE, cfg, visuals=False) as sim:
            outcomes[physics.name] = sim.attempt(T)
            traces[physics.name] = np.asarray(sim.tip_trace)
            T_world = sim.T_world_obj0 @ T
    offset = SequenceConfig().pregrasp_offset
    travelled = {k: float((v[0] - T_world[:3, 3]) @ -T_world[:3, 2]) for k, v in traces.items()}
    assert travelled["reference"] > 0.9 * offset  # from the pre-grasp pose, 10 cm up
    assert travelled["fast"] < 0.6 * offset
    assert len(traces["fast"]) < 0.6 * len(traces["reference"])
    assert outcomes["fast"].lifted and outcomes["reference"].lifted


def test_the_skip_stops_before_the_first_waypoint_near_the_object() -> None:
    """Off-centre by 3 cm, one open finger lands on the cube's top face part-way down: the
    skip must still simulate that contact (the collision is seen and the tip does not reach
    the grasp), as the reference does."""
    T = _top_down(0.03, 0.025)
    out = {}
    for physics in (REFERENCE, SKIP):
        with GraspSimulator(CUBE, SimConfig(physics=physics), visuals=False) as sim:
            out[physics.name] = sim.attempt(T)
    assert out["reference"].collided_before_closing
    assert out["fast"].collided_before_closing
    assert out["fast"].failure is out["reference"].failure is Failure.BLOCKED


def test_ik_is_memoized_exactly_and_leaves_the_arm_as_it_was() -> None:
    with GraspSimulator(CUBE, visuals=False) as sim:
        c, ids = sim.client, sim.ids
        T = sim.T_world_obj0 @ _top_down(0.0, 0.025)
        seed = sim.arm_positions()
        velocity = np.linspace(-0.3, 0.3, 7)
        c.resetJointStatesMultiDof(
            ids.robot, ids.arm, [[float(q)] for q in seed], [[float(v)] for v in velocity]
        )
        q1, e1 = sim.solve_ik(T, seed)
        states = c.getJointStates(ids.robot, ids.arm)
        np.testing.assert_array_equal([s[0] for s in states], seed)
        np.testing.assert_array_equal([s[1] for s in states], velocity)
        q1[:] = 0.0  # the caller's copy: the memo keeps its own
        q2, e2 = sim.solve_ik(T, seed)
        q3, e3 = solve_tip_ik(c, ids, T, seed)
    np.testing.assert_array_equal(q2, q3)
    assert e1 == e2 == e3 < 1e-4


def test_repeated_place_attempts_are_identical_with_the_memo() -> None:
    """The place's inverse kinematics runs mid-motion; a memo hit and a fresh solve must leave
    the same dynamics (the solve restores the arm's velocities)."""
    cfg = SimConfig(place=True, physics=SKIP)
    T = _top_down(0.0, 0.025)
    with GraspSimulator(CUBE, cfg, visuals=False) as sim:
        first = sim.attempt(T)
        again = sim.attempt(T)
    with GraspSimulator(CUBE, dataclasses.replace(cfg), visuals=False) as fresh:
        fresh_out = fresh.attempt(T)
    np.testing.assert_equal(asdict(first), asdict(again))
    np.testing.assert_equal(asdict(first), asdict(fresh_out))
    assert first.placed_upright
