"""Executing one planned grasp on the simulated Sawyer: approach, close, lift, hold, (place).

Every :class:`GraspSimulator` owns its own PyBullet client (DIRECT unless a GUI is asked for). The
scene is built and settled once; each attempt starts from that settled state (the robot sent
home with its fingers open, the object body recreated at its settled pose: see
``_reset_world``), so attempts are independent and cheap.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from meshes.mass import require_solid
from robot_core.feasibility import Feasibility, check_sequences, object_box
from robot_core.motion import LIMITS, StepPlan
from robot_core.runner import run_sequence
from robot_core.sequence import GraspSequence, Phase, grasp_sequence
from sawyer_grasp_env.belief import CalibrationError, draw_error, offset_pose
from sawyer_grasp_env.robot.urdf import NEUTRAL
from sawyer_grasp_env.sim.camera import close_up, side_view
from sawyer_grasp_env.sim.config import SimConfig
from sawyer_grasp_env.sim.ik import solve_tip_ik, tip_pose
from sawyer_grasp_env.sim.outcome import AttemptOutcome, Failure
from sawyer_grasp_env.sim.scene import SceneIds, build_scene, create_object_body
from sawyer_grasp_env.sim.steps import SimSteps
from sawyer_grasp_env.sim.torsion import PadTorsion

ARM_EFFORT = np.array([80.0, 80.0, 40.0, 40.0, 9.0, 9.0, 9.0])
_ARM_FORCES = ARM_EFFORT.tolist()
#: the arm's position-control gains (Bullet's motor kp and kd)
_ARM_KP, _ARM_KD = [0.3] * 7, [1.0] * 7
#: Links of the robot from this index on move with the arm (-1 is the pedestal, 0 the base)
MOVING_LINKS_FROM = 1
#: Inverse-kinematics solutions a simulator remembers (:meth:`GraspSimulator.solve_ik`)
IK_MEMO = 64
#: Finger speed while opening and closing, m/s (the URDF allows 5; the real gripper is slower)
FINGER_SPEED = 0.15
#: After a follow-on attempt (:meth:`GraspSimulator.execute`) the object is left this long to
#: come to rest, s (the real robot's move back to the safe pose takes longer)
CONTINUE_SETTLE_TIME = 0.3


def _pose(position: np.ndarray, quat: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(quat).as_matrix()
    T[:3, 3] = position
    return T


class GraspSimulator:
    """A settled scene of one object on the table, ready to run grasp attempts.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        The object, outward-wound, metres; it rests with its lowest point on the table.
    config : SimConfig, optional
    gui : bool
        Open the PyBullet GUI instead of running headless.
    visuals : bool
        Give the object its visual mesh (cameras see it); without, each attempt's new object
        body is cheaper.
    """

    def __init__(
        self,
        mesh: trimesh.Trimesh,
        config: SimConfig | None = None,
        gui: bool = False,
        visuals: bool = True,
    ) -> None:
        from sawyer_grasp_env.sim.process import silence_stdout_at_exit

        require_solid(mesh)  # before connecting: a refused mesh leaves no client behind
        silence_stdout_at_exit()
        self.cfg = config or SimConfig()
        self.mesh = mesh
        self.grip_force = self.cfg.grip_force
        self._gui, self._visuals = gui, visuals or gui
        self._connect()
        self._torsion.reset(
            self.ids.obj,
            self.cfg.object_mass * self.ids.obj_shapes.inertia,
            self.cfg.contact.friction,
        )
        self._ik_memo: dict[bytes, tuple[np.ndarray, float]] = {}
        self._feasible: dict[bytes, Feasibility] = {}
        #: tip positions (world, m) of each physics step of the last approach (when
        #: ``record_tip_trace`` is set)
        self.tip_trace: list[np.ndarray] = []
        self._min_gap = self.cfg.gripper.closed_gap
        self._stroke = self.cfg.gripper.finger_stroke
        self._open_fingers(reset=True)
        self._steps(int(0.3 / self.cfg.time_step))  # let the object settle
        self._dynamics = (self.cfg.object_mass, self.cfg.contact.friction)
        self.T_world_obj0 = self.object_pose()
        self._reset_world()

    def place_object(
        self,
        T_world_obj: np.ndarray,
        *,
        mass: float | None = None,
        lateral_friction: float | None = None,
        grip_force: float | None = None,
        settle_time: float = 0.0,
    ) -> np.ndarray:
        """Put the object at a new pose, optionally let it settle, and make that the start of
        every following attempt. Returns the start pose.

        Parameters
        ----------
        T_world_obj : (4, 4) float
            Pose of the object's mesh frame; it should rest on (or just above) the table.
        mass, lateral_friction, grip_force : float, optional
            Domain randomization of the object's mass (kg) and friction, and the finger force (N).
        settle_time : float
            Simulated time to let it settle first, s (0 for an exact resting pose).
        """
        cfg = self.cfg
        self._dynamics = (
            cfg.object_mass if mass is None else mass,
            cfg.contact.friction if lateral_friction is None else lateral_friction,
        )
        self.grip_force = cfg.grip_force if grip_force is None else grip_force
        self.T_world_obj0 = np.asarray(T_world_obj, dtype=float)
        self._reset_world()
        if settle_time > 0:
            self._steps(int(settle_time / cfg.time_step))
            self.T_world_obj0 = self.object_pose()
            self._reset_world()
        return self.T_world_obj0

    def _connect(self) -> None:
        """A new PyBullet client with the scene built (its object not yet where the attempts
        start), the pad torsion model and the per-step calls bound."""
        from sawyer_grasp_env.sim.process import quiet_stdout

        with quiet_stdout(stderr=True):  # PyBullet prints its build time and argv from C
            import pybullet
            from pybullet_utils.bullet_client import BulletClient

            mode = pybullet.GUI if self._gui else pybullet.DIRECT
            self.client = BulletClient(connection_mode=mode)
        self.p = pybullet
        self.ids: SceneIds = build_scene(self.client, self.mesh, self.cfg, self._visuals)
        self._loads = 1  # object bodies this client has loaded
        ids = self.ids
        #: the arm's position-control target, rad (moved by every motion)
        self._target = np.asarray(NEUTRAL, dtype=float)
        self._torsion = PadTorsion(
            self.client, ids.robot, ids.finger_links, self.cfg.contact, self.cfg.time_step
        )
        # bound once: BulletClient builds a new partial on every attribute access, and these
        # run every physics step
        self._step_simulation = self.client.stepSimulation
        self._motor_array = self.client.setJointMotorControlArray
        self._position_control = self.client.POSITION_CONTROL

    def _reset_world(self) -> None:
        """Robot home with the fingers open, the object recreated at its start pose.

        Recreating the object body (instead of restoring a saved state) drops Bullet's cached
        contact manifolds, so an attempt's outcome never depends on earlier attempts. Bullet
        keeps every removed body's shapes until its client goes, so after
        ``cfg.client_loads`` loads the client is replaced by a new one (not with a GUI, whose
        window would close).
        """
        if self._loads >= self.cfg.client_loads and not self._gui:
            self._disconnect()
            self._connect()
        c, ids = self.client, self.ids
        c.removeBody(ids.obj)
        self._loads += 1
        ids.obj = create_object_body(c, ids.obj_shapes, self.T_world_obj0, *self._dynamics)
        mass, friction = self._dynamics
        self._torsion.reset(ids.obj, mass * ids.obj_shapes.inertia, friction)
        self._reset_arm(np.asarray(NEUTRAL))
        self._open_fingers(reset=True)

    # ----------------------------------------------------------------- state access
    def object_pose(self) -> np.ndarray:
        """(4, 4) float: pose of the object's mesh frame in the world."""
        pos, quat = self.client.getBasePositionAndOrientation(self.ids.obj)
        T_world_body = _pose(np.asarray(pos), np.asarray(quat))
        return np.asarray(T_world_body @ np.linalg.inv(self.ids.obj_shapes.T_obj_body))

    def tip_pose(self) -> np.ndarray:
        """(4, 4) float: pose of the gripper tip frame in the world."""
        return tip_pose(self.client, self.ids)

    def arm_positions(self) -> np.ndarray:
        """(7,) float: current arm joint angles, rad."""
        return np.array([s[0] for s in self.client.getJointStates(self.ids.robot, self.ids.arm)])

    def finger_positions(self) -> np.ndarray:
        """(2,) float: finger joint positions, m (0 closed)."""
        return np.array(
            [s[0] for s in self.client.getJointStates(self.ids.robot, self.ids.fingers)]
        )

    # ----------------------------------------------------------------- the attempt
    def attempt(
        self,
        T_obj_tip: np.ndarray,
        rng: np.random.Generator | None = None,
        planned_width: float | None = None,
    ) -> AttemptOutcome:
        """Execute one grasp given as a tip pose in the object frame.

        With ``pose_noise`` or ``yaw_noise`` set, the robot aims at an object pose perturbed by
        draws from ``rng`` (as from an AR-tag calibration), while the object stays where it is.
        ``planned_width`` (m) gives the outcome's ``contact_error`` diagnostic.
        """
        T_believed = self.believed_object_pose(rng)
        T_grasp = T_believed @ np.asarray(T_obj_tip, dtype=float)
        return self.execute(T_grasp, planned_width, T_world_obj=T_believed)

    def execute(
        self,
        T_grasp: np.ndarray,
        planned_width: float | None = None,
        *,
        follow_on: bool = False,
        sequence: GraspSequence | None = None,
        T_world_obj: np.ndarray | None = None,
        plans: Sequence[StepPlan] | None = None,
    ) -> AttemptOutcome:
        """Execute one grasp given as a tip pose in the world, from the saved settled state.

        With ``follow_on`` the attempt runs as trials on the robot do, one after the other: it
        starts from the world as the last one left it (the object where it was put back,
        placed or dropped becomes the start; the arm at the safe pose with the fingers open,
        the sequence's first two steps), and it ends by putting a lifted object of a lift-only
        attempt back (the sequence's reset steps), opening the fingers and letting the object
        settle. The outcome is judged as without it. ``sequence`` gives the steps to run (a
        replay's, with its own place offset); by default they are built from ``T_grasp`` and
        the configured sequence. ``T_world_obj`` is where the robot believes the object is,
        for the motion check (``check_motion``; default: where it starts). ``plans`` are the
        sequence's checked joint motions (:func:`robot_core.motion.plan_motion`, what a replay
        sends the robot): the arm follows them instead of paths of its own, and they are not
        checked again."""
        if follow_on:
            self._continue_world()
        else:
            self._reset_world()
        seq = sequence or grasp_sequence(T_grasp, self.cfg.motion, place=self.cfg.place)
        check = self.cfg.check_motion and plans is None
        verdict = self.feasibility(seq, T_world_obj) if check else None
        if verdict is not None and not verdict.ok:
            assert verdict.limit is not None
            failure = Failure(LIMITS[verdict.limit])
            return AttemptOutcome(False, None, failure, refused=verdict.limit)
        by_phase = None if plans is None else {p.step.phase: p for p in plans}
        out = self._run_attempt(seq, T_grasp, planned_width, by_phase)
        if follow_on:
            if out.lifted and seq.reset_steps:  # put the object back, as the robot does
                back = SimSteps(self, seq, T_grasp, self._target.copy(), plans=by_phase)
                run_sequence(back, seq.reset_steps)
            self._open_fingers()
            self._steps(int(CONTINUE_SETTLE_TIME / self.cfg.time_step))
        return out

    def _run_attempt(
        self,
        seq: GraspSequence,
        T_grasp: np.ndarray,
        planned_width: float | None,
        plans: dict[Phase, StepPlan] | None = None,
    ) -> AttemptOutcome:
        """The attempt's joint paths (PyBullet's IK, or the checked ``plans``), then its steps
        up to the one that judges it, run by :func:`robot_core.runner.run_sequence` on this
        simulator (:class:`SimSteps`)."""
        judged = seq.phases.index(seq.judged_by)
        if plans is not None:
            run = SimSteps(self, seq, T_grasp, np.asarray(NEUTRAL), planned_width, plans)
            q_pre = plans[Phase.PREGRASP].waypoints[-1]
            approach = np.vstack([q_pre, plans[Phase.APPROACH].waypoints])
            lift = np.vstack([approach[-1:], plans[Phase.LIFT].waypoints])
            run.paths(approach, lift, math.nan, math.nan)  # solved by the plan's own IK
            out = run_sequence(run, seq.steps[: judged + 1])
            assert out is not None, "the judging step always gives an outcome"
            return out
        T_pre = seq.step(Phase.PREGRASP).T_base_tip
        q_pre, err_pre = self.solve_ik(T_pre, seed=np.asarray(NEUTRAL))
        approach, err_grasp = self.cartesian_path(T_pre, T_grasp, q_pre)
        lift, err_lift = self.cartesian_path(T_grasp, seq.step(Phase.LIFT).T_base_tip, approach[-1])
        ik_error = max(err_pre, err_grasp)
        if ik_error > self.cfg.ik_tolerance:
            return AttemptOutcome(False, None, Failure.UNREACHABLE, ik_error=ik_error)
        run = SimSteps(self, seq, T_grasp, approach[0], planned_width)
        run.paths(approach, lift, ik_error, err_lift)
        out = run_sequence(run, seq.steps[: judged + 1])
        assert out is not None, "the judging step always gives an outcome"
        return out

    def _continue_world(self) -> None:
        """The start of a follow-on attempt: the object where it is now, the arm at the safe
        pose with the fingers open."""
        self.T_world_obj0 = self.object_pose()
        mass, friction = self._dynamics
        self._torsion.reset(self.ids.obj, mass * self.ids.obj_shapes.inertia, friction)
        self._reset_arm(np.asarray(self.cfg.motion.safe_pose))
        self._open_fingers(reset=True)

    def _close(self) -> None:
        cfg = self.cfg
        c = self.client
        self._drive_fingers(0.0)
        self._hold_arm()  # the arm's target stays put while the fingers close
        still = 0
        for _ in range(int(cfg.sequence.close_time / cfg.time_step)):
            self._step()
            v = [abs(s[1]) for s in c.getJointStates(self.ids.robot, self.ids.fingers)]
            still = still + 1 if max(v) < 2e-3 else 0
            if still >= 10:
                break

    def _open_fingers(self, reset: bool = False) -> None:
        if reset:
            for j in self.ids.fingers:
                self.client.resetJointState(self.ids.robot, j, self._stroke)
        self._drive_fingers(self._stroke)

    def _drive_fingers(self, target: float) -> None:
        """Position-control both fingers toward ``target`` (m of stroke) with the grip force."""
        c = self.client
        for j in self.ids.fingers:
            c.setJointMotorControl2(
                self.ids.robot,
                j,
                c.POSITION_CONTROL,
                targetPosition=target,
                force=self.grip_force,
                maxVelocity=FINGER_SPEED,
            )

    def _reset_arm(self, q: np.ndarray, velocity: np.ndarray | None = None) -> None:
        """Put the arm at ``q`` (rad), at rest or moving with joint ``velocity`` (rad/s)."""
        dq = np.zeros(len(q)) if velocity is None else velocity
        for j, qi, vi in zip(self.ids.arm, q, dq, strict=True):
            self.client.resetJointState(self.ids.robot, j, float(qi), float(vi))
        self._target = np.asarray(q, dtype=float)
        self._hold_arm()

    def _skip_free_space(self, path: np.ndarray, duration: float) -> tuple[np.ndarray, float]:
        """The part of an approach ``path`` (joint waypoints, uniform in time over ``duration``
        s) from its last waypoint whose robot pose a collision query proves clear of the
        object and the table by the profile's clearance, and that part's duration. The first
        waypoint that is not clear, and all after it, are simulated."""
        c, ids = self.client, self.ids
        clearance = self.cfg.physics.free_space_clearance
        start = 0
        for k in range(len(path) - 1):
            for j, qk in zip(ids.arm, path[k + 1], strict=True):
                c.resetJointState(ids.robot, j, float(qk))
            near_table = c.getClosestPoints(ids.robot, ids.table, clearance)
            # the pedestal and the fixed base link stand on the table: the moving links count
            if c.getClosestPoints(ids.robot, ids.obj, clearance) or any(
                pt[3] >= MOVING_LINKS_FROM for pt in near_table
            ):
                break
            start = k + 1
        start = min(start, len(path) - 2)  # at least one segment is simulated
        rest = path[start:]
        return rest, duration * (len(rest) - 1) / (len(path) - 1)

    def _hold_arm(self) -> None:
        """Position-control the arm toward :attr:`_target` (runs every step of a motion)."""
        self._motor_array(
            self.ids.robot,
            self.ids.arm,
            self._position_control,
            targetPositions=self._target.tolist(),
            forces=_ARM_FORCES,
            positionGains=_ARM_KP,
            velocityGains=_ARM_KD,
        )

    def cartesian_path(
        self, T_start: np.ndarray, T_goal: np.ndarray, q_start: np.ndarray
    ) -> tuple[np.ndarray, float]:
        """Joint waypoints along the straight tip line from ``T_start`` to ``T_goal`` (same
        orientation), ``path_step`` apart, each solved from the one before.

        Returns
        -------
        path : (m, 7) float, radians; the first row is ``q_start``
        error : float
            Largest inverse-kinematics error along the way, m.
        """
        length = float(np.linalg.norm(T_goal[:3, 3] - T_start[:3, 3]))
        n = max(1, math.ceil(length / self.cfg.motion.path_step))
        path, worst, q = [np.asarray(q_start, dtype=float)], 0.0, np.asarray(q_start, dtype=float)
        for k in range(1, n + 1):
            T = T_goal.copy()
            T[:3, 3] = T_start[:3, 3] + (T_goal[:3, 3] - T_start[:3, 3]) * (k / n)
            q, err = solve_tip_ik(
                self.client,
                self.ids,
                T,
                q,
                null_space=False,
                iterations=self.cfg.physics.ik_iterations,
            )
            path.append(q)
            worst = max(worst, err)
        return np.asarray(path), worst

    def _follow(
        self, path: np.ndarray, duration: float, watch_contact: bool = False, trace: bool = False
    ) -> bool:
        """Track joint waypoints at a uniform rate over ``duration`` s (joint-linear between
        them); True if the robot touched the object before the fingers closed (when watched).
        With ``trace``, the tip position of every step is appended to :attr:`tip_trace`."""
        n = max(1, round(duration / self.cfg.time_step))
        segments = len(path) - 1
        touched = False
        for k in range(1, n + 1):
            s = segments * k / n
            i = min(int(s), segments - 1)
            self._target = path[i] + (path[i + 1] - path[i]) * (s - i)
            self._hold_arm()
            self._step()
            if trace:
                self.tip_trace.append(self.tip_pose()[:3, 3])
            if watch_contact and k % 4 == 0 and not touched:
                touched = len(self.client.getContactPoints(self.ids.robot, self.ids.obj)) > 0
        self._steps(int(self.cfg.physics.move_settle_time / self.cfg.time_step))
        return touched

    def _move(self, q_goal: np.ndarray, duration: float, watch_contact: bool = False) -> bool:
        """Joint-space straight line to ``q_goal`` over ``duration`` s; True if the robot touched
        the object before the fingers closed (when watched)."""
        start = self._target.copy()
        n = max(1, round(duration / self.cfg.time_step))
        touched = False
        for k in range(1, n + 1):
            self._target = start + (q_goal - start) * (k / n)
            self._hold_arm()
            self._step()
            if watch_contact and k % 4 == 0 and not touched:
                touched = len(self.client.getContactPoints(self.ids.robot, self.ids.obj)) > 0
        self._steps(int(self.cfg.physics.move_settle_time / self.cfg.time_step))
        return touched

    def _shake_step(self, q_lift: np.ndarray, k: int) -> None:
        t = k * self.cfg.time_step
        self._target = q_lift + np.array([0.04 * math.sin(2 * math.pi * 2.0 * t), 0, 0, 0, 0, 0, 0])
        self._hold_arm()

    def _steps(self, n: int) -> None:
        for _ in range(n):
            self._step()

    def _step(self) -> None:
        """One physics step, with the pads' torsional friction (Bullet lacks it)."""
        self._torsion.apply()
        self._step_simulation()

    # ----------------------------------------------------------------- driven step by step
    def drive(self, q_arm: np.ndarray, finger_target: float) -> None:
        """Position-control the arm toward ``q_arm`` (7, rad) and each finger toward
        ``finger_target`` (m of its stroke, 0 closed) with the grip force, for the following
        :meth:`step` calls (a robot driven from outside, as ``sawyer-grasp sim-robot`` does)."""
        self._target = np.asarray(q_arm, dtype=float)
        self._hold_arm()
        self._drive_fingers(float(np.clip(finger_target, 0.0, self._stroke)))

    def step(self) -> None:
        """One physics step (with the pads' torsional friction)."""
        self._step()

    def finger_states(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(2,) each: the fingers' positions (m, 0 closed), velocities (m/s) and motor forces
        (N)."""
        states = self.client.getJointStates(self.ids.robot, self.ids.fingers)
        return (
            np.array([s[0] for s in states]),
            np.array([s[1] for s in states]),
            np.array([s[3] for s in states]),
        )

    def push_force(self, body: int) -> float:
        """Total normal force between the robot's moving links and ``body``, N."""
        points = self.client.getContactPoints(self.ids.robot, body)
        return float(sum(pt[9] for pt in points if pt[3] >= MOVING_LINKS_FROM))

    # ----------------------------------------------------------------- helpers
    def solve_ik(self, T_world_tip: np.ndarray, seed: np.ndarray) -> tuple[np.ndarray, float]:
        """Arm angles reaching ``T_world_tip`` and the tip error they leave (see
        :func:`sawyer_grasp_env.sim.ik.solve_tip_ik`); the arm is left as it was.

        The solution is a function of the pose and the seed alone (the solver starts from the
        seed), so the last :data:`IK_MEMO` results are kept: the environment's reachability
        check at reset and the attempt that follows solve the same pre-grasp pose once."""
        key = np.asarray(T_world_tip, dtype=float).tobytes() + np.asarray(seed, float).tobytes()
        if key not in self._ik_memo:
            if len(self._ik_memo) >= IK_MEMO:
                self._ik_memo.pop(next(iter(self._ik_memo)))
            self._ik_memo[key] = solve_tip_ik(self.client, self.ids, T_world_tip, seed)
        q, err = self._ik_memo[key]
        return q.copy(), err

    def feasibility(self, seq: GraspSequence, T_world_obj: np.ndarray | None = None) -> Feasibility:
        """The motion check of a grasp sequence (:func:`robot_core.feasibility.check_sequence`)
        from the safe pose, with this scene's table and the object's box at ``T_world_obj``
        (default: where it starts). The last :data:`IK_MEMO` answers are kept: the
        environment's offer and the attempt that follows check the same sequence once."""
        return self.feasibility_many([seq], T_world_obj)[0]

    def feasibility_many(
        self, seqs: list[GraspSequence], T_world_obj: np.ndarray | None = None
    ) -> list[Feasibility]:
        """:meth:`feasibility` of many sequences; those not kept are checked together
        (:func:`robot_core.feasibility.check_sequences`, at about the cost of one)."""
        T_obj = self.T_world_obj0 if T_world_obj is None else np.asarray(T_world_obj, float)
        keys = [
            b"".join(s.T_base_tip.tobytes() for s in seq.steps) + T_obj.tobytes() for seq in seqs
        ]
        new = {k: seq for k, seq in zip(keys, seqs, strict=True) if k not in self._feasible}
        verdicts = (
            check_sequences(
                list(new.values()),
                table_z=self.cfg.table_height,
                sequence=self.cfg.motion,
                safety=self.cfg.safety,
                obj=object_box(T_obj, self.mesh.bounds),
            )
            if new
            else []
        )
        answers = {
            **{k: self._feasible[k] for k in keys if k not in new},
            **dict(zip(new, verdicts, strict=True)),
        }
        for k, verdict in zip(new, verdicts, strict=True):
            if len(self._feasible) >= IK_MEMO:
                self._feasible.pop(next(iter(self._feasible)))
            self._feasible[k] = verdict
        return [answers[k] for k in keys]

    def pregrasp_reach(self, T_grasp: np.ndarray) -> float:
        """The inverse-kinematics error of the grasp's pre-grasp pose from the neutral arm, m:
        the first check of :meth:`execute` (an attempt above ``ik_tolerance`` is unreachable)."""
        T_pre = grasp_sequence(T_grasp, self.cfg.motion, place=False).step(Phase.PREGRASP)
        return self.solve_ik(T_pre.T_base_tip, seed=np.asarray(NEUTRAL))[1]

    def believed_object_pose(self, rng: np.random.Generator | None) -> np.ndarray:
        """Where the robot believes the object is: its start pose with the configured
        calibration error (``pose_noise`` per table axis, ``yaw_noise``) drawn from ``rng``
        (:func:`sawyer_grasp_env.belief.draw_error`, the env's model too)."""
        error = draw_error(rng, self.cfg.pose_noise, self.cfg.yaw_noise)
        return offset_pose(self.T_world_obj0, error)

    def object_pose_off_by(self, dx: float, dy: float, dyaw: float) -> np.ndarray:
        """The object's start pose moved by a calibration error: ``dx``, ``dy`` along the
        table (m) and ``dyaw`` about the vertical (rad, about the object's origin)."""
        return offset_pose(self.T_world_obj0, CalibrationError(dx, dy, dyaw))

    def _finger_contacts(self) -> list[list[tuple]]:  # type: ignore[type-arg]
        return [
            list(self.client.getContactPoints(self.ids.robot, self.ids.obj, linkIndexA=link))
            for link in self.ids.finger_links
        ]

    def _grip_forces(self) -> tuple[float, float]:
        f = [sum(pt[9] for pt in contacts) for contacts in self._finger_contacts()]
        return (float(f[0]), float(f[1]))

    def _contact_error(
        self,
        contacts: list[list[tuple]],  # type: ignore[type-arg]
        T_grasp: np.ndarray,
        planned_width: float | None,
    ) -> float:
        """Mean distance of each planned contact from its finger's simulated contact patch, m.

        The planned contacts are ``T_grasp @ (0, -+w/2, 0)`` for the planned width w. A flat pad
        on a flat face touches along a patch, not a point: the patch is the rectangle (in the
        pad's plane, tip-frame x and z) spanned by the finger's contact points, and the distance
        is measured to that rectangle (0 inside it) plus the offset across the pad.
        """
        if planned_width is None or any(len(c) == 0 for c in contacts):
            return float("nan")
        w = planned_width
        R, t = T_grasp[:3, :3], T_grasp[:3, 3]
        errs = []
        for side, c in zip((-1.0, 1.0), contacts, strict=True):
            local = (np.array([pt[6] for pt in c]) - t) @ R  # tip frame
            planned = np.array([0.0, side * w / 2, 0.0])
            lo, hi = local.min(axis=0), local.max(axis=0)
            outside = np.maximum(0.0, np.maximum(lo - planned, planned - hi))
            across = abs(float(np.mean(local[:, 1])) - planned[1])
            errs.append(float(np.hypot(np.hypot(outside[0], outside[2]), across)))
        return float(np.mean(errs))

    def _unstable(self) -> bool:
        lin, _ang = self.client.getBaseVelocity(self.ids.obj)
        pos = self.object_pose()[:3, 3]
        return bool(
            np.linalg.norm(lin) > self.cfg.max_speed
            or np.linalg.norm(pos) > 3.0
            or not np.all(np.isfinite(pos))
        )

    def gripper_width(self) -> float:
        """Current inner-pad gap, m."""
        return float(self._min_gap + self.finger_positions().sum())

    def command_width(self, width: float, duration: float = 0.5) -> float:
        """Drive the fingers toward an inner-pad gap of ``width`` (m) for ``duration`` s; returns
        the gap reached."""
        q = float(np.clip((width - self._min_gap) / 2, 0.0, self._stroke))
        self._drive_fingers(q)
        self._hold_arm()
        self._steps(int(duration / self.cfg.time_step))
        return self.gripper_width()

    def record_frames(self, enabled: bool = True) -> None:
        """Capture a camera image at the end of each phase of the next attempts."""
        self._frames: list[tuple[str, np.ndarray]] | None = [] if enabled else None

    def frames(self) -> list[tuple[str, np.ndarray]]:
        """(label, (h, w, 3) uint8 image) pairs captured since :meth:`record_frames`."""
        return list(getattr(self, "_frames", None) or [])

    def _capture(self, label: str) -> None:
        if getattr(self, "_frames", None) is not None:
            self._frames.append((label, side_view(self.client, self.T_world_obj0[:3, 3])))  # type: ignore[union-attr]
            if label == "held":  # where the pads touch the object, close up
                tip = self.tip_pose()[:3, 3]
                self._frames.append(("held: the pads", close_up(self.client, tip)))  # type: ignore[union-attr]

    def close(self) -> None:
        """Disconnect the physics client and return its freed memory to the system."""
        self._disconnect()

    def _disconnect(self) -> None:
        from sawyer_grasp_env.sim.process import quiet_stdout, release_freed_memory

        with quiet_stdout(stderr=True):  # disconnecting prints PyBullet's build time again
            self.client.disconnect()
        release_freed_memory()

    def __enter__(self) -> GraspSimulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
