"""The grasp sequence as data: one list of steps that the simulator and the real Sawyer execute.

A trial is run as a lab runs it. From a grasp's tip pose in the robot base frame the sequence
is: go to the safe pose (joint angles, ``safe_pose``) and open the gripper, confirmed; move to
the pre-grasp pose (``pregrasp_offset`` behind the grasp along the tip's z axis), approach along
the straight line the planner checked for collisions, close the gripper, lift straight up, hold.
Then either the place (transport, lower to just above the start height, release, retreat upwards
and let the object settle) or, for a lift-only trial, the reset: lower the object back to where
it was grasped (``place_clearance`` above it), release and retreat, so the robot leaves its own
scene as it found it. Every number is in :class:`SequenceConfig`; the steps carry their target
poses and durations, so a backend only has to follow them.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field

import numpy as np

from analytic_planner.config import PREGRASP_OFFSET
from analytic_planner.poses import check_rigid
from robot_core.robot import LOWER, NEUTRAL, UPPER, forward_kinematics
from sawyer_grasp_common.errors import InputError, check_numbers


class Phase(str, enum.Enum):
    """The phases of a grasp attempt, in order."""

    READY = "ready"
    OPEN = "open"
    PREGRASP = "pregrasp"
    APPROACH = "approach"
    CLOSE = "close"
    LIFT = "lift"
    HOLD = "hold"
    TRANSPORT = "transport"
    LOWER = "lower"
    RELEASE = "release"
    RETREAT = "retreat"
    SETTLE = "settle"


class Motion(str, enum.Enum):
    """What a step asks of the backend.

    ``MOVE``: any collision-free joint motion to the step's pose (or to its joint angles, when
    the step gives them); ``LINE``: the tip follows the
    straight line from the previous pose to the step's pose; ``CLOSE`` / ``OPEN``: the gripper;
    ``WAIT``: hold still.
    """

    MOVE = "move"
    LINE = "line"
    CLOSE = "close"
    OPEN = "open"
    WAIT = "wait"


@dataclass(frozen=True)
class SequenceConfig:
    """Every number of the grasp sequence (metres, seconds, m/s).

    Attributes
    ----------
    safe_pose : (7,) float
        Joint angles every trial starts from (rad; Intera's neutral pose), where the gripper is
        opened before anything else.
    pregrasp_offset : float
        Start of the approach behind the grasp along the tip's z axis (a plan file's grasps
        carry their own, which the replay uses).
    approach_speed, lift_speed, transport_speed : float
        Tip speeds of the approach, of the lift / lower / retreat, and of the transport.
    path_step : float
        Spacing of the waypoints of a straight-line motion.
    close_time : float
        Longest time the fingers may take to close.
    lift_height : float
        Lift above the grasp.
    hold_time : float
        Hold at the top before judging the lift.
    place_offset : (2,) float
        Transport in the table plane (base x, y).
    place_clearance : float
        Lower to this height above where the grasp was before releasing (placing, and putting
        the object back after a lift-only trial).
    release_time : float
        Wait with the gripper opening.
    retreat_height : float
        Rise after releasing.
    settle_time : float
        Wait after the retreat before judging the placement.
    """

    safe_pose: tuple[float, ...] = NEUTRAL
    pregrasp_offset: float = PREGRASP_OFFSET
    approach_speed: float = 0.25
    lift_speed: float = 0.25
    transport_speed: float = 0.3
    path_step: float = 0.01
    close_time: float = 0.6
    lift_height: float = 0.15
    hold_time: float = 1.0
    place_offset: tuple[float, float] = (0.0, -0.15)
    place_clearance: float = 0.005
    release_time: float = 0.25
    retreat_height: float = 0.10
    settle_time: float = 0.5

    def __post_init__(self) -> None:
        check_numbers(
            self,
            positive=("approach_speed", "lift_speed", "transport_speed", "path_step", "close_time"),
            nonnegative=(
                "pregrasp_offset",
                "lift_height",
                "hold_time",
                "place_clearance",
                "release_time",
                "retreat_height",
                "settle_time",
            ),
        )
        if not all(math.isfinite(v) for v in self.place_offset) or len(self.place_offset) != 2:
            raise InputError(f"place_offset must be 2 finite numbers, got {self.place_offset!r}")
        if self.place_clearance > self.lift_height:
            raise InputError("place_clearance must not exceed lift_height")
        q = np.asarray(self.safe_pose, dtype=np.float64)
        if q.shape != (7,) or not np.all(np.isfinite(q)) or np.any((q < LOWER) | (q > UPPER)):
            raise InputError(
                f"safe_pose must be 7 joint angles within the joint limits, got {self.safe_pose!r}"
            )


@dataclass(frozen=True)
class Step:
    """One step of a grasp sequence.

    Attributes
    ----------
    phase : Phase
    motion : Motion
    T_base_tip : (4, 4) float
        The tip pose at the end of the step, robot base frame (for CLOSE / OPEN / WAIT the pose
        held).
    duration : float
        Planned time of the step, s (for CLOSE the longest allowed).
    q_goal : (7,) float or None
        For a MOVE to joint angles (the safe pose), those angles, rad; ``T_base_tip`` is then
        their forward kinematics.
    """

    phase: Phase
    motion: Motion
    T_base_tip: np.ndarray = field(repr=False)
    duration: float
    q_goal: tuple[float, ...] | None = None


@dataclass(frozen=True)
class GraspSequence:
    """The steps of one attempt, in order (see :func:`grasp_sequence`).

    Attributes
    ----------
    steps : tuple of Step
    judged_by : Phase
        The outcome is known at the end of this step (the hold for a lift-only trial, the
        settle after placing); the steps after it only reset the scene for the next trial.
    """

    steps: tuple[Step, ...]
    judged_by: Phase = Phase.HOLD

    def step(self, phase: Phase) -> Step:
        """The step of ``phase``."""
        for s in self.steps:
            if s.phase is phase:
                return s
        raise KeyError(phase)

    @property
    def phases(self) -> tuple[Phase, ...]:
        """The phases in order."""
        return tuple(s.phase for s in self.steps)

    @property
    def reset_steps(self) -> tuple[Step, ...]:
        """The steps after :attr:`judged_by`: what puts the object back after a lift-only
        trial (empty when placing)."""
        phases = self.phases
        return self.steps[phases.index(self.judged_by) + 1 :]


def grasp_sequence(
    T_base_grasp: np.ndarray, config: SequenceConfig | None = None, *, place: bool
) -> GraspSequence:
    """The steps that execute the grasp at ``T_base_grasp`` (and place the object).

    Parameters
    ----------
    T_base_grasp : (4, 4) float
        Tip pose of the grasp in the robot base frame (z along the approach).
    config : SequenceConfig, optional
    place : bool
        Transport, lower, release, retreat and settle (judged at the settle); otherwise the
        object is lowered back, released and the arm retreats (judged at the hold).

    Examples
    --------
    >>> T = np.eye(4); T[:3, :3] = np.diag([1.0, -1.0, -1.0]); T[:3, 3] = (0.6, 0.0, 0.0)
    >>> seq = grasp_sequence(T, place=False)
    >>> " ".join(p.value for p in seq.phases)
    'ready open pregrasp approach close lift hold lower release retreat'
    >>> seq.step(Phase.PREGRASP).T_base_tip[:3, 3].tolist()  # 10 cm above the grasp
    [0.6, 0.0, 0.1]
    >>> seq.step(Phase.LOWER).T_base_tip[:3, 3].round(6).tolist()  # put back 5 mm above
    [0.6, 0.0, 0.005]
    """
    cfg = config or SequenceConfig()
    check_rigid(T_base_grasp, "T_base_grasp")
    T_grasp = np.asarray(T_base_grasp, dtype=np.float64).copy()
    T_pre = T_grasp.copy()
    T_pre[:3, 3] -= cfg.pregrasp_offset * T_grasp[:3, 2]
    T_lift = T_grasp.copy()
    T_lift[2, 3] += cfg.lift_height
    T_safe = forward_kinematics(np.asarray(cfg.safe_pose), "right_gripper_tip")
    steps = [
        Step(Phase.READY, Motion.MOVE, T_safe, 0.0, q_goal=tuple(cfg.safe_pose)),
        Step(Phase.OPEN, Motion.OPEN, T_safe, cfg.release_time),
        Step(Phase.PREGRASP, Motion.MOVE, T_pre, 0.0),
        Step(Phase.APPROACH, Motion.LINE, T_grasp, cfg.pregrasp_offset / cfg.approach_speed),
        Step(Phase.CLOSE, Motion.CLOSE, T_grasp, cfg.close_time),
        Step(Phase.LIFT, Motion.LINE, T_lift, cfg.lift_height / cfg.lift_speed),
        Step(Phase.HOLD, Motion.WAIT, T_lift, cfg.hold_time),
    ]
    if place:
        steps += _place_steps(T_lift, cfg)
        return GraspSequence(tuple(steps), judged_by=Phase.SETTLE)
    return GraspSequence(tuple(steps + _put_back_steps(T_lift, cfg)), judged_by=Phase.HOLD)


def _place_steps(T_lift: np.ndarray, cfg: SequenceConfig) -> list[Step]:
    T_carry = T_lift.copy()
    T_carry[:2, 3] += np.asarray(cfg.place_offset)
    carry = float(np.linalg.norm(cfg.place_offset)) / cfg.transport_speed
    return [
        Step(Phase.TRANSPORT, Motion.MOVE, T_carry, carry),
        *_put_back_steps(T_carry, cfg),
        Step(Phase.SETTLE, Motion.WAIT, _raised(T_carry, cfg), cfg.settle_time),
    ]


def _put_back_steps(T_above: np.ndarray, cfg: SequenceConfig) -> list[Step]:
    """Lower from ``T_above`` (lift height) to ``place_clearance`` above the grasp height,
    release and retreat."""
    drop = cfg.lift_height - cfg.place_clearance
    T_down = T_above.copy()
    T_down[2, 3] -= drop
    return [
        Step(Phase.LOWER, Motion.MOVE, T_down, drop / cfg.lift_speed),
        Step(Phase.RELEASE, Motion.OPEN, T_down, cfg.release_time),
        Step(
            Phase.RETREAT, Motion.MOVE, _raised(T_above, cfg), cfg.retreat_height / cfg.lift_speed
        ),
    ]


def _raised(T_above: np.ndarray, cfg: SequenceConfig) -> np.ndarray:
    """The retreat pose: ``retreat_height`` above the release pose below ``T_above``."""
    T_up = T_above.copy()
    T_up[2, 3] += cfg.place_clearance - cfg.lift_height + cfg.retreat_height
    return T_up


def with_pregrasp_offset(config: SequenceConfig, offset: float) -> SequenceConfig:
    """``config`` with a plan grasp's own pre-grasp offset (m)."""
    import dataclasses

    return dataclasses.replace(config, pregrasp_offset=float(offset))
