"""Simulator fidelity: attempts independent of history, the object's mass properties, the
Cartesian approach, and closed-form mechanics (friction limit, torsional slip, rest)."""

from __future__ import annotations

from dataclasses import asdict

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

import meshes
from analytic_planner.config import STANDARD_GRAVITY
from analytic_planner.poses import tip_poses_from_contacts
from meshes.mass import mass_frame
from sawyer_grasp_common.errors import InputError
from sawyer_grasp_env.sim import GraspSimulator, SimConfig
from sawyer_grasp_env.sim.config import FAST, REFERENCE, ContactPhysics, PhysicsProfile
from sawyer_grasp_env.sim.outcome import Failure, judge_lift, judge_upright

G = STANDARD_GRAVITY
FORCE = 20.0  # N per finger (the default grip force)
#: the closed-form checks must hold in both physics profiles (issue 22)
BOTH = pytest.mark.parametrize("physics", [REFERENCE, FAST], ids=lambda p: p.name)


def _grasp_at(x: float, half_width: float, z: float = 0.0) -> np.ndarray:
    """Top-down grasp across the object's y axis at (x, 0, z), mesh frame."""
    P = np.array([[[x, -half_width, z], [x, half_width, z]]])
    return tip_poses_from_contacts(P)[0]


def _box(size: tuple[float, float, float]) -> trimesh.Trimesh:
    return trimesh.creation.box(size)


# ---------------------------------------------------------------- attempts independent of history
@BOTH
def test_attempts_do_not_depend_on_what_ran_before(physics: PhysicsProfile) -> None:
    """A box near its friction limit (at the edge of success) and a robust grasp, interleaved:
    every repeat is bit-identical to the first run and to a fresh simulator's."""
    box = _box((0.04, 0.05, 0.06))
    limit = 2 * 0.5 * FORCE / G
    cfg = SimConfig(object_mass=0.97 * limit, physics=physics)
    edge, other = _grasp_at(0.0, 0.025, 0.01), _grasp_at(0.008, 0.025, -0.01)
    with GraspSimulator(box, cfg) as sim:
        first = sim.attempt(edge)
        pose_first = sim.object_pose()
        sim.attempt(other)
        again = sim.attempt(edge)
        pose_again = sim.object_pose()
    with GraspSimulator(box, cfg) as fresh:
        fresh_out = fresh.attempt(edge)
    # assert_equal treats nan == nan (contact_error is nan without a planned width)
    np.testing.assert_equal(asdict(first), asdict(again))
    np.testing.assert_equal(asdict(first), asdict(fresh_out))
    np.testing.assert_array_equal(pose_first, pose_again)


# ---------------------------------------------------------------- mass properties
def _ell() -> trimesh.Trimesh:
    """An L-shaped block whose mesh origin is far from its centre of mass."""
    a = _box((0.08, 0.04, 0.03))
    b = _box((0.03, 0.04, 0.07))
    b.apply_translation((0.025, 0.0, 0.05))
    ell = trimesh.boolean.union([a, b], engine="manifold")
    ell.apply_translation((0.03, 0.0, 0.0))
    return ell


def test_object_body_carries_the_meshes_centre_of_mass_and_inertia() -> None:
    ell = _ell()
    mass = 0.3
    frame = mass_frame(ell, mass)
    with GraspSimulator(ell, SimConfig(object_mass=mass)) as sim:
        c, body = sim.client, sim.ids.obj
        info = c.getDynamicsInfo(body, -1)
        pos, quat = c.getBasePositionAndOrientation(body)
        T0 = sim.T_world_obj0
    assert info[0] == pytest.approx(mass)
    np.testing.assert_allclose(info[2], frame.inertia, rtol=1e-6)
    # the simulated centre of mass is the mesh's, computed independently here by trimesh
    np.testing.assert_allclose(pos, T0[:3, :3] @ ell.center_mass + T0[:3, 3], atol=1e-6)
    R_world_principal = Rotation.from_quat(quat).as_matrix()
    world_tensor = R_world_principal @ np.diag(info[2]) @ R_world_principal.T
    expected = T0[:3, :3] @ (ell.moment_inertia * mass / ell.mass) @ T0[:3, :3].T
    np.testing.assert_allclose(world_tensor, expected, atol=1e-9)


def test_a_settled_object_does_not_drift() -> None:
    """The L block rests on its long face with its centre of mass well inside the support (a
    flipped centre-of-mass offset would put it outside and topple it)."""
    with GraspSimulator(_ell()) as sim:
        start = sim.object_pose()
        sim.command_width(0.07, duration=2.0)  # 2 s of simulated time, the gripper far above
        end = sim.object_pose()
    assert np.linalg.norm(end[:3, 3] - start[:3, 3]) < 2e-4
    assert np.linalg.norm(Rotation.from_matrix(end[:3, :3] @ start[:3, :3].T).as_rotvec()) < 2e-3


# ---------------------------------------------------------------- the approach
@pytest.mark.parametrize("tilt_deg", [0.0, 35.0])
def test_the_approach_follows_the_straight_line_the_planner_checked(tilt_deg: float) -> None:
    cube = meshes.load("cube").mesh
    T = _grasp_at(0.0, 0.025)
    T[:3, :3] = Rotation.from_euler("y", tilt_deg, degrees=True).as_matrix() @ T[:3, :3]
    cfg = SimConfig(record_tip_trace=True)
    with GraspSimulator(cube, cfg) as sim:
        out = sim.attempt(T)
        trace = np.asarray(sim.tip_trace)
        T_world = sim.T_world_obj0 @ T
    assert out.failure is not Failure.UNREACHABLE
    start = T_world[:3, 3] - cfg.sequence.pregrasp_offset * T_world[:3, 2]
    direction = T_world[:3, 2]
    offsets = trace - start
    across = offsets - np.outer(offsets @ direction, direction)
    assert len(trace) > 50
    assert np.linalg.norm(across, axis=1).max() <= 5e-4


# ---------------------------------------------------------------- closed-form mechanics
@BOTH
@pytest.mark.parametrize(("fraction", "holds"), [(0.7, True), (1.4, False)])
def test_friction_limit_of_a_squeezed_box(
    fraction: float, holds: bool, physics: PhysicsProfile
) -> None:
    """Two pads squeezing with F each hold up to m = 2 mu F / g (2.04 kg for 0.5, 20 N)."""
    mu = 0.5
    limit = 2 * mu * FORCE / G
    cfg = SimConfig(
        object_mass=fraction * limit, contact=ContactPhysics(friction=mu), physics=physics
    )
    with GraspSimulator(_box((0.04, 0.05, 0.06)), cfg) as sim:
        out = sim.attempt(_grasp_at(0.0, 0.025, 0.01))
    assert min(out.grip_forces) > 0.9 * FORCE if holds else True
    assert out.lifted == holds, out


def _bar_with_apexes(d: float) -> trimesh.Trimesh:
    """A 24 cm bar (resting on its flat bottom) with an octahedron whose two apexes (4 cm apart,
    along y) sit at x = d: the pads touch the apexes, one contact point each, so only torsional
    friction resists turning about the grip axis."""
    bar = _box((0.24, 0.012, 0.024))
    octa = trimesh.Trimesh(
        vertices=[
            [0.02, 0, 0],
            [-0.02, 0, 0],
            [0, 0.02, 0],
            [0, -0.02, 0],
            [0, 0, 0.01],
            [0, 0, -0.01],
        ],
        faces=[
            [0, 2, 4],
            [2, 1, 4],
            [1, 3, 4],
            [3, 0, 4],
            [2, 0, 5],
            [1, 2, 5],
            [3, 1, 5],
            [0, 3, 5],
        ],
    )
    octa.fix_normals()
    octa.apply_translation((d, 0.0, 0.0))
    return trimesh.boolean.union([bar, octa], engine="manifold")


@BOTH
@pytest.mark.parametrize(
    ("fraction", "friction_scale", "turns"),
    [(0.7, 1.0, False), (1.4, 1.0, True), (1.4, 2.0, False)],
)
def test_torsional_slip_about_the_grip_axis(
    fraction: float, friction_scale: float, turns: bool, physics: PhysicsProfile
) -> None:
    """Gripped at lever arm d from its centre of mass, the bar turns in the grip once m g d
    exceeds the two point contacts' torsional capacity gamma (N1 + N2), gamma = (2/3) mu a;
    doubling the object's friction (as domain randomization does) doubles the capacity.

    The normal forces N1, N2 are measured by a probe lift of a light bar (point contacts press
    with less than the motor's limit)."""
    contact = ContactPhysics()
    mesh = _bar_with_apexes(0.07)
    lever = 0.07 - float(mesh.center_mass[0])
    grasp = _grasp_at(0.07, 0.02)
    with GraspSimulator(mesh, SimConfig(object_mass=0.05, contact=contact, physics=physics)) as sim:
        probe = sim.attempt(grasp)
    assert probe.lifted, probe
    gamma = 2.0 / 3.0 * contact.friction * contact.pad_patch_radius  # uniform-pressure disc
    capacity = gamma * sum(probe.grip_forces)
    mass = fraction * capacity / (G * lever)
    with GraspSimulator(mesh, SimConfig(object_mass=mass, contact=contact, physics=physics)) as sim:
        sim.place_object(sim.T_world_obj0, lateral_friction=friction_scale * contact.friction)
        out = sim.attempt(grasp)
        rel = np.linalg.inv(sim.tip_pose()) @ sim.object_pose()
    assert out.failure is not Failure.MISSED, out
    R_turn = np.linalg.inv(grasp)[:3, :3].T @ rel[:3, :3]  # the object's turn in the grip
    turned = np.degrees(np.linalg.norm(Rotation.from_matrix(R_turn).as_rotvec()))
    assert (turned > 10.0) == turns, (turned, out)


# ---------------------------------------------------------------- success predicates
def test_lift_needs_the_height_for_the_whole_hold_and_both_fingers() -> None:
    threshold = SimConfig().lift_threshold
    assert judge_lift([0.15, 0.149, 0.148], [True] * 3, threshold)
    assert not judge_lift([0.15, 0.01, 0.15], [True] * 3, threshold)  # sagged to 1 cm
    assert not judge_lift([0.0, 0.0, 0.0], [True] * 3, threshold)  # never left the table
    assert not judge_lift([0.15, 0.15, 0.15], [True, False, True], threshold)  # one finger off
    assert not judge_lift([], [], threshold)


def test_upright_means_within_the_tolerance_and_resting() -> None:
    cfg = SimConfig()
    T0 = np.eye(4)
    tilted = np.eye(4)
    tilted[:3, :3] = Rotation.from_euler("x", 45, degrees=True).as_matrix()
    slight = np.eye(4)
    slight[:3, :3] = Rotation.from_euler("x", 5, degrees=True).as_matrix()
    high = np.eye(4)
    high[2, 3] = 0.05
    tol, rest = cfg.upright_tolerance, cfg.rest_height_tolerance
    assert judge_upright(T0, slight, tol, rest)
    assert not judge_upright(T0, tilted, tol, rest)
    assert not judge_upright(T0, high, tol, rest)


def test_believed_pose_noise_moves_the_aim_by_the_configured_sigma() -> None:
    """400 draws: the believed position's spread per table axis is ``pose_noise``, its yaw's
    spread about the table normal is ``yaw_noise``, with no height change and no tilt."""
    sigma, yaw_sigma = 0.004, np.radians(2)
    cfg = SimConfig(pose_noise=sigma, yaw_noise=yaw_sigma)
    with GraspSimulator(meshes.load("cube").mesh, cfg) as sim:
        rng = np.random.default_rng(3)
        believed = np.array([sim.believed_object_pose(rng) for _ in range(400)])
        T0 = sim.T_world_obj0
    shifts = believed[:, :3, 3] - T0[:3, 3]
    np.testing.assert_allclose(shifts[:, :2].std(axis=0), sigma, rtol=0.15)
    np.testing.assert_allclose(shifts[:, 2], 0.0, atol=1e-12)
    turns = believed[:, :3, :3] @ T0[:3, :3].T  # world-frame rotation from the true pose
    yaws = np.arctan2(turns[:, 1, 0], turns[:, 0, 0])
    assert float(yaws.std()) == pytest.approx(yaw_sigma, rel=0.15)
    np.testing.assert_allclose(turns[:, 2, 2], 1.0, atol=1e-12)  # about the table normal only


@pytest.mark.parametrize("sigma, yaw_sigma", [(0.004, 0.0), (0.0, np.radians(2)), (0.0, 0.0)])
def test_each_noise_term_is_drawn_alone_and_centred(sigma: float, yaw_sigma: float) -> None:
    """Position noise alone leaves the yaw exact and yaw noise alone the position; each
    spread is its sigma about a zero mean; without noise the believed pose is the true one and
    needs no generator. The draws are the generator's, in order: x and y, then the yaw."""
    cfg = SimConfig(pose_noise=sigma, yaw_noise=yaw_sigma)
    with GraspSimulator(meshes.load("cube").mesh, cfg) as sim:
        T0 = sim.T_world_obj0
        if sigma == yaw_sigma == 0:
            np.testing.assert_array_equal(sim.believed_object_pose(None), T0)
            return
        with pytest.raises(InputError, match=r"^pose noise is on: pass rng=np\.random"):
            sim.believed_object_pose(None)
        first = sim.believed_object_pose(np.random.default_rng(5))
        rngs = [np.random.default_rng(s) for s in range(400)]
        believed = np.array([sim.believed_object_pose(r) for r in rngs])
    same = np.random.default_rng(5)
    dxy = same.normal(0.0, sigma, 2) if sigma else np.zeros(2)
    dyaw = same.normal(0.0, yaw_sigma) if yaw_sigma else 0.0
    np.testing.assert_allclose(first[:2, 3] - T0[:2, 3], dxy, atol=1e-15)
    turn = first[:3, :3] @ T0[:3, :3].T
    assert np.arctan2(turn[1, 0], turn[0, 0]) == pytest.approx(dyaw, abs=1e-12)
    shifts = believed[:, :2, 3] - T0[:2, 3]
    turns = believed[:, :3, :3] @ T0[:3, :3].T
    yaws = np.arctan2(turns[:, 1, 0], turns[:, 0, 0])
    for spread, draws in ((sigma, shifts), (yaw_sigma, yaws)):
        if spread == 0:
            np.testing.assert_allclose(draws, 0.0, atol=1e-12)
        else:  # the mean of 400 draws is within 4 standard errors (0.2 sigma) of 0
            np.testing.assert_allclose(draws.std(axis=0), spread, rtol=0.15)
            assert np.all(np.abs(draws.mean(axis=0)) < 0.2 * spread)


def test_an_approach_the_table_stops_is_blocked_not_missed() -> None:
    """A level approach along +y at the cube's mid-height: the wrist meets the table before the
    tip reaches the grasp. That is reported as "blocked" with the shortfall, not as a miss."""
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2] = (0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)
    with GraspSimulator(meshes.load("cube").mesh, SimConfig(check_motion=False)) as sim:
        out = sim.attempt(T)
    assert out.failure is Failure.BLOCKED, out
    assert out.extra["shortfall"] > SimConfig().reach_tolerance
    # the motion check sees it coming: refused before anything moves, for the arm's links
    with GraspSimulator(meshes.load("cube").mesh) as sim:
        out = sim.attempt(T)
    assert out.failure is Failure.BLOCKED and out.refused == "arm at table", out
    # a top-down grasp of the same cube reaches
    with GraspSimulator(meshes.load("cube").mesh) as sim:
        assert sim.attempt(_grasp_at(0.0, 0.025)).lifted
