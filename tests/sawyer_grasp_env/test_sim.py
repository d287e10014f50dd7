"""The simulated Sawyer: kinematics, gripper, grasp outcomes, reproducibility, diagnostics."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

import meshes
from analytic_planner import force_closure
from analytic_planner.poses import tip_poses_from_contacts
from sawyer_grasp_env.robot.urdf import NEUTRAL, SHIPPING, GripperGeometry, forward_kinematics
from sawyer_grasp_env.sim import GraspSimulator, SimConfig
from sawyer_grasp_env.sim.outcome import Failure

CUBE = meshes.load("cube").mesh
CENTRE = tip_poses_from_contacts(np.array([[[0.0, -0.025, 0.0], [0.0, 0.025, 0.0]]]))[0]


def test_forward_kinematics_matches_the_published_poses() -> None:
    T = forward_kinematics(NEUTRAL)
    np.testing.assert_allclose(T[:3, 3], [0.450, 0.160, 0.216], atol=1.5e-3)
    np.testing.assert_allclose(T[:3, 2], [0.0, 0.0, -1.0], atol=2e-3)  # z axis down
    np.testing.assert_allclose(
        forward_kinematics(np.zeros(7))[:3, 3], [1.0155, 0.1603, 0.317], atol=1e-3
    )


def test_urdf_in_pybullet_agrees_with_the_joint_table() -> None:
    with GraspSimulator(CUBE) as sim:
        rng = np.random.default_rng(0)
        for q in [np.asarray(NEUTRAL), np.asarray(SHIPPING), *rng.uniform(-1.5, 1.5, (5, 7))]:
            for j, qi in zip(sim.ids.arm, q, strict=True):
                sim.client.resetJointState(sim.ids.robot, j, float(qi))
            expected = forward_kinematics(q, "right_gripper_tip")
            np.testing.assert_allclose(sim.tip_pose(), expected, atol=1e-6)


def test_gripper_closes_to_the_commanded_width_with_no_object() -> None:
    g = GripperGeometry()
    with GraspSimulator(CUBE) as sim:  # the gripper starts high above the table, far from the cube
        for width in (0.060, 0.045):
            assert abs(sim.command_width(width) - width) < 5e-4
        assert abs(sim.command_width(0.0) - g.min_gap) < 5e-4  # fully closed
        assert abs(sim.command_width(1.0) - g.max_gap) < 5e-4  # fully open: 7.62 cm in slot 3


def test_centred_cube_grasp_lifts_and_places_in_every_seeded_trial() -> None:
    cfg = SimConfig(place=True, pose_noise=0.003, yaw_noise=np.radians(2))
    with GraspSimulator(CUBE, cfg) as sim:
        outcomes = [
            sim.attempt(CENTRE, np.random.default_rng(seed), planned_width=0.05)
            for seed in range(5)
        ]
    assert all(o.lifted and o.placed_upright for o in outcomes), outcomes
    assert all(min(o.grip_forces) > 15.0 for o in outcomes)
    assert all(o.slip < 0.005 for o in outcomes)


def test_sim_contacts_match_the_planned_contacts() -> None:
    with GraspSimulator(CUBE) as sim:
        for z in (0.0, 0.012):
            T = CENTRE.copy()
            T[2, 3] = z
            out = sim.attempt(T, planned_width=0.05)
            assert out.lifted
            assert out.contact_error < 0.004  # "within a few millimetres"


def _prism(
    bottom_half: float, top_half: float, height: float = 0.05, length: float = 0.05
) -> trimesh.Trimesh:
    pts = [
        [x, y, z]
        for x in (-length / 2, length / 2)
        for y, z in (
            (-bottom_half, -height / 2),
            (bottom_half, -height / 2),
            (-top_half, height / 2),
            (top_half, height / 2),
        )
    ]
    return trimesh.convex.convex_hull(np.unique(np.array(pts), axis=0))


@pytest.mark.parametrize(("wall_deg", "holds"), [(10.0, True), (40.0, False)])
def test_contact_line_outside_the_friction_cone_slips(wall_deg: float, holds: bool) -> None:
    """Side walls leaning wall_deg from vertical: the horizontal closing line makes that angle
    with the wall normals; beyond arctan(0.5) = 26.6 deg it leaves the friction cone."""
    h, z = 0.05, -0.005
    top = 0.02 if wall_deg < 20 else 0.0
    bottom = top + h * np.tan(np.radians(wall_deg))
    mesh = _prism(bottom, top, h)
    half = top + (h / 2 - z) * np.tan(np.radians(wall_deg))
    P = np.array([[[0.0, -half, z], [0.0, half, z]]])
    n = np.array([np.cos(np.radians(wall_deg)), np.sin(np.radians(wall_deg))])
    N = np.array([[[0.0, -n[0], n[1]], [0.0, n[0], n[1]]]])
    assert bool(force_closure(P, N)[0]) == holds  # the analytic verdict
    with GraspSimulator(mesh) as sim:
        out = sim.attempt(tip_poses_from_contacts(P)[0], planned_width=2 * half)
    assert out.lifted == holds, out
    if not holds:
        assert out.failure in (Failure.DROPPED, Failure.MISSED)


def test_same_seed_same_outcomes() -> None:
    cfg = SimConfig(pose_noise=0.01, yaw_noise=np.radians(5))
    with GraspSimulator(CUBE, cfg) as sim:
        a = [sim.attempt(CENTRE, np.random.default_rng(7), planned_width=0.05) for _ in range(2)]
        b = sim.attempt(CENTRE, np.random.default_rng(8), planned_width=0.05)
    assert a[0] == a[1]
    assert a[0].slip != b.slip


def test_a_simulator_replaces_its_client_after_client_loads_and_attempts_stay_the_same() -> None:
    """Bullet frees a removed body's shapes only with its client: after ``client_loads``
    object bodies a simulator starts a new client, whose attempts are the ones the old client
    would have given, for the object where it was last placed, with its mass, friction and
    grip force."""
    from dataclasses import replace

    cfg = SimConfig(pose_noise=0.004, yaw_noise=np.radians(3))
    T_moved = np.eye(4)
    T_moved[:3, :3] = trimesh.transformations.rotation_matrix(0.4, [0, 0, 1])[:3, :3]
    T_moved[:3, 3] = [*cfg.object_xy, cfg.table_height + 0.025]
    T_moved[:2, 3] += (0.03, -0.02)
    runs, clients = [], []
    for loads in (cfg.client_loads, 2):
        with GraspSimulator(CUBE, replace(cfg, client_loads=loads)) as sim:
            clients.append([sim.client])
            out = [
                sim.attempt(CENTRE, np.random.default_rng(s), planned_width=0.05) for s in (0, 1)
            ]
            sim.place_object(T_moved, mass=0.4, lateral_friction=0.6, grip_force=12.0)
            for seed in (2, 3, 4):
                out.append(sim.attempt(CENTRE, np.random.default_rng(seed), planned_width=0.05))
                clients[-1].append(sim.client)
            runs.append(out)
    assert len({id(c) for c in clients[0]}) == 1  # 200 loads: the one client all along
    assert len({id(c) for c in clients[1]}) >= 3  # a new client at every attempt
    assert runs[0] == runs[1]
    assert any(o.lifted for o in runs[0]) and len({o.slip for o in runs[0]}) > 1
    for bad in (0, -1, 2.5, True):
        with pytest.raises(ValueError, match="client_loads must be a"):
            SimConfig(client_loads=bad)  # type: ignore[arg-type]


def test_unreachable_pose_is_reported() -> None:
    """1.6 m out the simulated arm's own inverse kinematics misses (the motion check off); with
    it on, the attempt is refused before anything moves, for the workspace box (1 m)."""
    with GraspSimulator(CUBE, SimConfig(object_xy=(1.6, 0.0), check_motion=False)) as sim:
        out = sim.attempt(CENTRE)
    assert out.failure is Failure.UNREACHABLE and not out.lifted and out.ik_error > 0.005
    assert out.refused == ""
    with GraspSimulator(CUBE, SimConfig(object_xy=(1.6, 0.0))) as sim:
        out = sim.attempt(CENTRE)
    assert out.failure is Failure.UNREACHABLE and out.refused == "workspace"


def test_noise_needs_a_generator() -> None:
    with (
        GraspSimulator(CUBE, SimConfig(pose_noise=0.01)) as sim,
        pytest.raises(ValueError, match="rng"),
    ):
        sim.attempt(CENTRE)


def test_the_frames_of_a_lifted_attempt_include_a_close_up_of_the_pads() -> None:
    import numpy as np

    import meshes
    from analytic_planner.poses import tip_poses_from_contacts
    from sawyer_grasp_env.sim import GraspSimulator

    P = np.array([[[0.0, -0.025, 0.0], [0.0, 0.025, 0.0]]])
    with GraspSimulator(meshes.load("cube").mesh) as sim:
        sim.record_frames(True)
        assert sim.attempt(tip_poses_from_contacts(P)[0]).lifted
        frames = dict(sim.frames())
    assert list(frames) == ["pre-grasp", "closed", "held", "held: the pads"]
    whole, pads = frames["held"], frames["held: the pads"]
    assert pads.shape == whole.shape == (360, 480, 3)
    # the close-up fills the view with gripper and cube: far fewer table pixels
    table = np.array([190, 168, 130])

    def share(img: np.ndarray) -> float:
        return float(np.mean(np.abs(img.astype(int) - table).sum(axis=2) < 40))

    assert share(pads) < share(whole)


def test_the_pads_torsion_puts_the_opposite_torque_on_the_finger() -> None:
    """A ball with a handle, held by the ball (point contacts at the pads) with the handle's
    weight twisting it about the closing line: every patch torque on the object comes with the
    exact opposite torque on that pad's finger link (action and reaction), and the patches work
    (nonzero torques) while the object is held."""
    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.022)
    handle = trimesh.creation.box((0.06, 0.01, 0.01))
    handle.apply_translation((0.05, 0.0, -0.017))  # its bottom level with the ball's
    with GraspSimulator(trimesh.util.concatenate([ball, handle])) as sim:
        applied: list[tuple[int, int, tuple[float, ...]]] = []
        real = sim._torsion._torque

        def record(body: int, link: int, torque: list[float], frame: int) -> None:
            applied.append((body, link, tuple(torque)))
            real(body, link, torque, frame)

        sim._torsion._torque = record
        out = sim.attempt(CENTRE, planned_width=0.044)
        ids = sim.ids
    assert out.lifted
    assert len(applied) > 100 and len(applied) % 2 == 0
    for (body, link, on_object), (robot, finger, on_pad) in zip(
        applied[::2], applied[1::2], strict=True
    ):
        assert (body, link) == (ids.obj, -1) and robot == ids.robot and finger in ids.fingers
        assert on_pad == tuple(-t for t in on_object)
    assert max(np.linalg.norm(t) for _, _, t in applied) > 1e-4


def test_a_hold_with_one_finger_out_of_contact_is_a_drop() -> None:
    """The cube is lifted, but once it is up PyBullet reports no contact on the second finger
    (the real contact query, with that finger's answers emptied): the hold is judged on both
    fingers at every sample, so the attempt is a drop, where the same attempt untouched lifts."""
    with GraspSimulator(CUBE) as sim:
        assert sim.attempt(CENTRE, planned_width=0.05).lifted
        real = sim.client.getContactPoints
        second = sim.ids.finger_links[1]

        def second_finger_lost_once_up(*args: object, **kwargs: object) -> tuple[object, ...]:
            up = sim.object_pose()[2, 3] - sim.T_world_obj0[2, 3] > sim.cfg.lift_threshold
            if up and kwargs.get("linkIndexA") == second:
                return ()
            return tuple(real(*args, **kwargs))

        sim.client.getContactPoints = second_finger_lost_once_up
        out = sim.attempt(CENTRE, planned_width=0.05)
    assert not out.lifted and out.failure is Failure.DROPPED
    assert out.min_height > sim.cfg.lift_threshold  # it was up all along: only the finger left


def _shift(dx: float) -> np.ndarray:
    """A (4, 4) array adding ``dx`` to a pose's x (m)."""
    out = np.zeros((4, 4))
    out[0, 3] = dx
    return out


def test_the_motion_check_of_a_sequence_is_answered_once() -> None:
    """The environment's offer and the attempt that follows ask about the same sequence: the
    second answer is the first (no second plan), and another object pose is asked anew."""
    from robot_core.sequence import grasp_sequence

    with GraspSimulator(CUBE) as sim:
        T = sim.T_world_obj0 @ CENTRE
        seq = grasp_sequence(T, sim.cfg.motion, place=sim.cfg.place)
        first = sim.feasibility(seq)
        assert sim.feasibility(seq) is first and first.ok
        moved = sim.T_world_obj0.copy()
        moved[0, 3] += 0.3
        assert sim.feasibility(seq, moved) is not first
        # many at once: the kept answer is read, a new sequence (twice) is planned once
        far = grasp_sequence(T + _shift(0.6), sim.cfg.motion, place=sim.cfg.place)
        kept, new, again = sim.feasibility_many([seq, far, far])
        assert kept is first and new is again and new.limit == "workspace"
        assert sim.feasibility(far) is new


def test_a_checked_plan_is_followed_as_planned() -> None:
    """Given the checked plan of a replay, the arm follows its joint angles, not paths of its
    own: the sequence's own plan lifts the cube; the plan of the same grasp 1.5 cm further along
    x ends the approach there, which the simulator judges short of the sequence's grasp
    (beyond ``reach_tolerance``, 1 cm)."""
    import dataclasses

    from robot_core.motion import plan_motion
    from robot_core.sequence import grasp_sequence

    cfg = SimConfig(record_tip_trace=True)
    with GraspSimulator(CUBE, cfg) as sim:
        T = sim.T_world_obj0 @ CENTRE
        seq = grasp_sequence(T, sim.cfg.motion, place=False)
        safety = dataclasses.replace(sim.cfg.safety, table_z=sim.cfg.table_height)

        def plans_for(T_aim: np.ndarray) -> list:  # type: ignore[type-arg]
            aimed = grasp_sequence(T_aim, sim.cfg.motion, place=False)
            return plan_motion(aimed, np.asarray(NEUTRAL), safety, sim.cfg.motion.path_step)

        own = sim.execute(T, sequence=seq, plans=plans_for(T))
        assert own.lifted, own
        np.testing.assert_allclose(sim.tip_trace[-1], T[:3, 3], atol=2e-3)
        shifted = T + _shift(0.015)
        off = sim.execute(T, sequence=seq, plans=plans_for(shifted))
        end = sim.tip_trace[-1]
        assert np.linalg.norm(end - shifted[:3, 3]) < 2e-3 < 0.01 < np.linalg.norm(end - T[:3, 3])
        assert sim.cfg.reach_tolerance < 0.015 and off.failure is Failure.BLOCKED, off
