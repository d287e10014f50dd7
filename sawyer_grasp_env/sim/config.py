"""Configuration of the grasp simulation (one frozen dataclass; units in the field comments)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

from analytic_planner.gripper import GripperSpec
from robot_core.feasibility import OBJECT_POSE, TABLE_Z
from robot_core.motion import SafetyConfig
from robot_core.outcome import REST_HEIGHT_TOLERANCE, UPRIGHT_TOLERANCE
from robot_core.sequence import SequenceConfig
from sawyer_grasp_common.errors import InputError, check_numbers

Decomposer = Literal["coacd", "vhacd"]


@dataclass(frozen=True)
class ContactPhysics:
    """Physical contact parameters of the simulated pads, object and table.

    These are properties of the materials, not of the grasp metric: the handout's mu = 0.5 and
    gamma = 0.1 m (:class:`analytic_planner.config.GraspConfig`) are the planner's model of a
    contact, chosen for the course, while these are what the simulator uses. Keep the two apart:
    a real rubber pad on a printed part has no 10 cm torsional lever.

    Bullet multiplies the Coulomb coefficients of the two bodies in contact. The pads and the
    table carry 1, so the object's coefficient (``friction``, what the environment randomizes)
    is the pair's. Bullet runs with its pyramid friction model (two friction directions, each
    limited to ``mu N``; its implicit cone resists any twist at a one-point contact).

    Torsion: Bullet 3.2.7 ignores spinning-friction coefficients at multibody contacts, so the
    simulator applies the patch law ``gamma = (2/3) mu a`` itself (uniform pressure on a disc
    of radius ``a``; Howe and Cutkosky, "Practical force-motion models for sliding
    manipulation", IJRR 1996) at pads in point contact; see :mod:`sawyer_grasp_env.sim.torsion`.
    Flat pad-on-face contacts resist twist through the spread of Bullet's contact points.

    Attributes
    ----------
    friction : float
        Coulomb friction between the object and the pads, and the object and the table. Default
        0.5, the course's value (no measured value for the printed parts and Rethink pads yet).
    pad_patch_radius : float
        Radius of a pad's contact patch on a curved object under the grip force, m. 5 mm: the
        soft pads (16 mm wide) flatten a few millimetres under 20 N.
    torsion_stiffness_ratio : float
        Numerical, not physical: the sticking patch's torsional spring as a fraction of the
        stiffest stable one, ``k = ratio * I / dt^2`` (stable below 4). 0.5 holds a twist
        within a degree on the bundled objects.
    """

    friction: float = 0.5
    pad_patch_radius: float = 0.005
    torsion_stiffness_ratio: float = 0.5

    def __post_init__(self) -> None:
        check_numbers(self, nonnegative=("friction", "pad_patch_radius"))
        if not 0 < self.torsion_stiffness_ratio < 4:
            raise InputError(
                f"torsion_stiffness_ratio must be in (0, 4), got {self.torsion_stiffness_ratio!r}"
            )

    def torsional_friction(self, friction: float | None = None) -> float:
        """Pad-object torsional friction coefficient, m: ``(2/3) mu a`` (``mu`` defaults to
        ``friction``)."""
        mu = self.friction if friction is None else friction
        return 2.0 * mu * self.pad_patch_radius / 3.0


@dataclass(frozen=True)
class DecompositionConfig:
    """How the object's collision compound is made and how well it must fit.

    Attributes
    ----------
    method : {"coacd", "vhacd"}
        CoACD (Wei et al., SIGGRAPH 2022; the ``coacd`` package) or PyBullet's V-HACD. CoACD is
        the default: on the bundled objects it meets the tolerance with fewer parts (see the
        simulator benchmark); V-HACD is the fallback when ``coacd`` is not installed.
    tolerance : float
        Largest accepted 95th percentile of the compound's distance from the mesh, m.
    coacd_thresholds : tuple of float
        CoACD concavity thresholds tried in turn, coarse to fine (relative to the mesh's size).
    coacd_mcts_iterations, coacd_mcts_depth, coacd_mcts_nodes : int
        CoACD's tree search for its cuts (its defaults are 150, 3 and 20). Smaller is faster
        and can cost parts; the fit is measured either way.
    dense_faces : int
        A mesh with more faces than this (a scan: the course's scanned pawn, a user's own
        scan) is re-meshed by CoACD's manifold pre-processing at ``dense_resolution`` voxels
        across instead of CoACD's default 50. Such a mesh carries detail finer than the
        default's voxels (its extent / 50, 3 mm on the pawn), and their re-meshing error then
        dominates the fit and sends the ladder through every threshold: on the scan-like pawn
        of ``bench/bench_shapes.py`` (237,608 faces) the default resolution ends the ladder at
        threshold 0.02 with 25 parts, p95 1.08 mm, in 47 s of CoACD; resolution 80 meets the
        1 mm tolerance at the first threshold with 9 parts, p95 0.79 mm, in 19 s. Meshes at
        or under this count (every random_urdfs object, 142-774 faces; the bundled objects)
        are built as before, with the same cache entries.
    dense_resolution : int
        CoACD's pre-processing resolution for dense meshes.
    max_part_vertices : int
        Each convex part is simplified to at most this many of its vertices
        (:func:`meshes.hull.simplify_hull`): contact cost grows with them, and parts this small
        get Bullet's separating-axis test (:data:`sawyer_grasp_env.sim.scene.SAT_MAX_VERTICES`).
    part_tolerance : float
        A part keeps fewer vertices once every dropped one is within this of its hull, m.
    vhacd_resolutions : tuple of int
        V-HACD voxel resolutions tried in turn (with ``vhacd_concavity`` and 128 vertices per
        part).
    vhacd_concavity : float
        V-HACD concavity limit (relative).
    fit_samples : int
        Surface samples of the fit measurement.
    convex_volume_ratio : float
        A watertight mesh with at least this fraction of its hull's volume is its own hull.
    """

    method: Decomposer = "coacd"
    tolerance: float = 0.001
    coacd_thresholds: tuple[float, ...] = (0.05, 0.03, 0.02)
    coacd_mcts_iterations: int = 60
    coacd_mcts_depth: int = 2
    coacd_mcts_nodes: int = 12
    dense_faces: int = 50_000
    dense_resolution: int = 80
    max_part_vertices: int = 64
    part_tolerance: float = 0.0002
    vhacd_resolutions: tuple[int, ...] = (400_000, 4_000_000)
    vhacd_concavity: float = 5e-4
    fit_samples: int = 20_000
    convex_volume_ratio: float = 0.99

    def __post_init__(self) -> None:
        if self.method not in ("coacd", "vhacd"):
            raise InputError(f"method must be coacd or vhacd, got {self.method!r}")
        if not self.tolerance > 0:
            raise InputError(f"tolerance must be > 0 m, got {self.tolerance!r}")
        if not self.coacd_thresholds or not self.vhacd_resolutions:
            raise InputError("the refinement ladders must not be empty")
        names = ("coacd_mcts_iterations", "coacd_mcts_depth", "coacd_mcts_nodes")
        for name in (*names, "dense_faces", "dense_resolution"):
            if int(getattr(self, name)) != getattr(self, name) or getattr(self, name) < 1:
                raise InputError(f"{name} must be a whole number >= 1, got {getattr(self, name)!r}")
        if int(self.max_part_vertices) != self.max_part_vertices or self.max_part_vertices < 8:
            raise InputError(f"max_part_vertices must be >= 8, got {self.max_part_vertices!r}")
        if not self.part_tolerance >= 0:
            raise InputError(f"part_tolerance must be >= 0 m, got {self.part_tolerance!r}")


@dataclass(frozen=True)
class PhysicsProfile:
    """How finely an attempt is simulated: the physics steps and what may be skipped.

    Two named profiles (:data:`PROFILES`): ``"reference"``, the faithful settings every other
    figure of the simulator was validated with (the default of :class:`SimConfig`, and so of
    ``simulate`` and the replay), and ``"fast"``, which holds the lifted object for 0.5 s
    instead of 1 s (the default of the environment, :data:`ENV_PROFILE`).
    ``bench/bench_profiles.py`` measures how often the two disagree on the same scenes and
    seeds; the closed-form checks of ``bench_fidelity`` hold in both
    (``tests/sawyer_grasp_env/test_fidelity.py`` runs them in each).

    Attributes
    ----------
    name : str
    time_step : float
        Physics step, s.
    solver_iterations : int
        Bullet's constraint-solver iterations per step.
    skip_free_space : bool
        Start the approach at its last waypoint that a collision query proves clear of the
        object and the table by ``free_space_clearance`` (the arm put there moving at the
        approach's speed), instead of simulating the motion through free space.
    free_space_clearance : float
        Distance the robot's moving links must keep from the object and the table at a
        skipped waypoint, m.
    hold_time : float or None
        Simulated hold at the top of the lift, s (None: the sequence's ``hold_time``, what the
        real robot does).
    path_step : float or None
        Waypoint spacing of the simulated straight-line motions, m (None: the sequence's).
    ik_iterations : int
        Damped-least-squares iterations per inverse-kinematics call of a straight-line
        waypoint (:func:`sawyer_grasp_env.sim.ik.solve_tip_ik`).
    move_settle_time : float
        Pause after each motion, s.
    place_settle_time : float or None
        Wait after the retreat before judging a placement, s (None: the sequence's).
    """

    name: str
    time_step: float = 1.0 / 240.0
    solver_iterations: int = 50
    skip_free_space: bool = False
    free_space_clearance: float = 0.01
    hold_time: float | None = None
    path_step: float | None = None
    ik_iterations: int = 200
    move_settle_time: float = 0.05
    place_settle_time: float | None = None

    def __post_init__(self) -> None:
        check_numbers(
            self,
            positive=("time_step", "free_space_clearance"),
            nonnegative=("move_settle_time",),
        )
        for name in ("solver_iterations", "ik_iterations"):
            value = getattr(self, name)
            if int(value) != value or value < 1:
                raise InputError(f"{name} must be a whole number >= 1, got {value!r}")
        for name in ("hold_time", "path_step", "place_settle_time"):
            value = getattr(self, name)
            if value is not None and not value >= 0:
                raise InputError(f"{name} must be None or >= 0, got {value!r}")
        if self.path_step is not None and not self.path_step > 0:
            raise InputError(f"path_step must be None or > 0 m, got {self.path_step!r}")

    def sequence(self, base: SequenceConfig) -> SequenceConfig:
        """The grasp sequence as this profile simulates it: ``base`` with the profile's hold,
        waypoint spacing and settling time where it sets them."""
        import dataclasses

        changes: dict[str, Any] = {
            "hold_time": self.hold_time,
            "path_step": self.path_step,
            "settle_time": self.place_settle_time,
        }
        return dataclasses.replace(base, **{k: v for k, v in changes.items() if v is not None})


#: The faithful settings (what every fidelity figure before the fast profile was measured with).
REFERENCE = PhysicsProfile("reference")
#: The reference dynamics with the hold at the top of the lift simulated for 0.5 s instead of
#: the sequence's 1 s (the real robot still holds 1 s): 1.26x the reference's dataset rate at
#: 98.3% of its success labels (698 paired attempts on 27 objects; README "Physics profiles").
#: Skipping the approach through free space (``skip_free_space``) is as fast but flips 7.7%.
FAST = PhysicsProfile("fast", hold_time=0.5)
PROFILES: dict[str, PhysicsProfile] = {p.name: p for p in (REFERENCE, FAST)}
#: The profile of the environment, and so of ``dataset``, ``evaluate`` and training: the fast
#: one, which agrees with the reference on 97.3% of 1,012 paired attempts on 38 objects
#: (README "Physics profiles"). ``simulate`` and the replay's simulator keep the reference.
ENV_PROFILE = FAST


def physics_profile(name: str) -> PhysicsProfile:
    """The named profile; a ``ValueError`` naming the choices for any other name."""
    if name not in PROFILES:
        raise InputError(f"physics profile must be one of {sorted(PROFILES)}, got {name!r}")
    return PROFILES[name]


@dataclass(frozen=True)
class SimConfig:
    """Scene, physics, motion and success thresholds of a simulated grasp attempt.

    Frames: the world frame is the robot's base frame (right_arm_base_link); the table top is the
    plane ``z = table_height``.

    Attributes
    ----------
    physics : PhysicsProfile
        Time step, solver iterations and what is skipped (:data:`REFERENCE` or :data:`FAST`).
    table_height : float
        Table top z, m.
    object_xy : (2,) float
        Where the object's origin rests on the table, m.
    object_yaw : float
        Object yaw about the world z axis, rad.
    object_mass : float
        kg (the handout's 0.25).
    contact : ContactPhysics
        Physical friction of pads, object and table (not the metric's mu and gamma).
    decomposition : DecompositionConfig
        How the object's collision compound is built and how closely it must fit the mesh.
    grip_force : float
        Force limit of each finger's motor, N (the URDF effort limit is 20 N).
    gripper : GripperSpec
        The gripper (finger slot included) the planner planned for; the URDF is built from it.
    sequence : SequenceConfig
        The grasp sequence's numbers (pre-grasp offset, speeds, lift height, hold, place), the
        same the real-robot replay uses (:mod:`robot_core.sequence`).
    shake : bool
        Shake (+-2 cm along world y, 2 Hz) during the hold.
    place : bool
        Also transport, lower, release and check the object stays upright.
    lift_threshold : float
        Object must stay this far above its start for the whole hold, m.
    upright_tolerance : float
        Placed object's z axis within this angle of its start, rad.
    rest_height_tolerance : float
        Placed object's origin within this height of its start, m (on the table, upright).
    pose_noise : float
        Standard deviation of the believed object position error per table axis, m.
    yaw_noise : float
        Standard deviation of the believed object yaw error, rad.
    max_speed : float
        An object faster than this (m/s) means the physics blew up.
    ik_tolerance : float
        Largest tip position error accepted from inverse kinematics, m.
    reach_tolerance : float
        After the approach the tip must be this close to the grasp pose, m; farther means the
        arm was blocked (by the table, or the object) and the attempt fails as ``"blocked"``.
    check_motion : bool
        Before anything moves, check the attempt's grasp sequence as the real robot's replay
        does (:func:`robot_core.feasibility.check_sequence` with ``safety``) and fail a refused
        one as ``"unreachable"`` or ``"blocked"`` (the outcome's ``refused`` names the limit)
        without simulating it. Off, only the simulated arm's own inverse kinematics and
        collisions decide.
    safety : SafetyConfig
        The limits of that check (its ``table_z`` is the scene's ``table_height``).
    show_collision : bool
        Draw the object as its collision parts (one colour each) instead of its mesh.
    record_tip_trace : bool
        Keep the tip position of every step of the approach (``GraspSimulator.tip_trace``).
    client_loads : int
        Object bodies a simulator's PyBullet client loads (two an episode of the env: the
        placing and the attempt) before the simulator builds a new client. Bullet frees a
        removed body's collision and visual shapes only with its client or a reset of its
        world (bullet3 issues 1807 and 3319), 0.04-0.25 MB a load measured here, so a client
        kept for a long run on a few objects would grow without end. A rebuilt client gives
        the same attempts (tested); one rebuild costs about 0.1 s.
    """

    physics: PhysicsProfile = REFERENCE
    table_height: float = TABLE_Z
    object_xy: tuple[float, float] = (OBJECT_POSE[0], OBJECT_POSE[1])
    object_yaw: float = OBJECT_POSE[2]
    object_mass: float = 0.25
    contact: ContactPhysics = field(default_factory=ContactPhysics)
    decomposition: DecompositionConfig = field(default_factory=DecompositionConfig)
    grip_force: float = 20.0
    gripper: GripperSpec = field(default_factory=GripperSpec)
    sequence: SequenceConfig = field(default_factory=SequenceConfig)
    shake: bool = False
    place: bool = False
    lift_threshold: float = 0.05
    upright_tolerance: float = UPRIGHT_TOLERANCE
    rest_height_tolerance: float = REST_HEIGHT_TOLERANCE
    pose_noise: float = 0.0
    yaw_noise: float = 0.0
    max_speed: float = 5.0
    ik_tolerance: float = 0.005
    reach_tolerance: float = 0.01
    check_motion: bool = True
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    show_collision: bool = False
    record_tip_trace: bool = False
    client_loads: int = 200

    def __post_init__(self) -> None:
        if isinstance(self.client_loads, bool) or not isinstance(self.client_loads, int):
            raise InputError(f"client_loads must be a whole number, got {self.client_loads!r}")
        check_numbers(
            self,
            positive=("object_mass", "grip_force", "client_loads"),
            nonnegative=("pose_noise", "yaw_noise"),
        )

    @property
    def time_step(self) -> float:
        """Physics step, s (the profile's)."""
        return self.physics.time_step

    @property
    def motion(self) -> SequenceConfig:
        """The grasp sequence's numbers as the profile simulates them
        (:meth:`PhysicsProfile.sequence`)."""
        return self.physics.sequence(self.sequence)
