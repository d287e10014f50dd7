"""Replaying a plan's grasps on a robot: calibrate, plan and check every motion, execute, judge,
log.

The same :func:`robot_core.sequence.grasp_sequence` drives every backend. A backend gives the
object's calibrated pose, the arm's joint angles, and executes a checked motion plan, returning
an :class:`robot_core.outcome.AttemptOutcome`. Real robots execute through
:func:`execute_on_robot` over a small set of primitives (:class:`RobotPrimitives`) and are judged
by the gripper's signals and the operator; the simulator is its own ground-truth judge.

Safety: nothing moves unless ``execute`` is set (the dry run prints each grasp's checked plan);
every motion is checked first (:mod:`robot_core.motion`); Ctrl-C stops the arm and the run; a lost
connection ends the trial as such. Each trial is logged as it ends (:mod:`robot_core.trial_log`).
"""

from __future__ import annotations

import datetime
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

import numpy as np

from hardware import intera
from hardware.calibration import Calibration, ObjectNotSeen
from hardware.intera import GRIPPER_OPEN
from robot_core.motion import (
    ObjectBox,
    SafetyConfig,
    StepPlan,
    UnsafeMotion,
    describe,
    plan_motion,
    table_height,
)
from robot_core.outcome import (
    REST_HEIGHT_TOLERANCE,
    UPRIGHT_TOLERANCE,
    AttemptOutcome,
    Failure,
    judge_upright,
    tilt,
)
from robot_core.runner import run_sequence
from robot_core.sequence import GraspSequence, Motion, Phase, SequenceConfig, Step, grasp_sequence
from robot_core.trial_log import TrialWriter
from sawyer_grasp_common.errors import check_numbers


class ConnectionLost(RuntimeError):
    """The robot stopped answering during an attempt."""


class Stalled(RuntimeError):
    """A motion did not reach its goal in time: the arm was stopped (a collision, an obstacle,
    the e-stop)."""


class Collided(RuntimeError):
    """The robot reported a collision during a motion."""


class RobotStopped(RuntimeError):
    """The robot was stopped: its e-stop, disabled, or the cuff squeezed."""


class GripperFault(RuntimeError):
    """The gripper did not do what it was told: no acknowledgement of a command, not
    calibrated, an error, or not open before a grasp."""


@dataclass(frozen=True)
class GripperReading:
    """What the electric gripper reports after a command.

    Attributes
    ----------
    position : float
        ``position_response_m``: the measured opening *beyond fully closed*, m (0 closed,
        :data:`hardware.intera.GRIPPER_OPEN` open), not the gap between the pads.
    gripping : bool
        The gripper's own ``is_gripping`` signal.
    force : float
        ``force_response_n``, N.
    """

    position: float
    gripping: bool
    force: float = math.nan


@dataclass(frozen=True)
class TrialProtocol:
    """How the lab runs a trial on the real robot (the numbers of its judging and resetting).

    Attributes
    ----------
    holding_margin : float
        The gripper's guess "holding" needs ``is_gripping`` and the fingers stopped more than
        this short of fully closed, m.
    open_tolerance : float
        The opening at the start of a trial must be within this of fully open, m (else the
        gripper is faulty or still holds something, and the run stops).
    object_wait : float
        Without an operator (``--auto``): how long to wait for the object's tag to come back
        into view before stopping the run, s.
    recalibrate : bool
        Re-read the tag before every trial (the object moves when placed or when it slips).
    payload : float or None
        The object's mass, kg: set as the gripper's payload (``right_gripper_tip_object_kg``)
        while it is held, so the robot's gravity model and collision detection know the load;
        None leaves the payload alone.
    upright_tolerance : float
        With ``recalibrate``, a place the judge left open (``--auto``) is judged from the tag
        read again after the trial: upright when the object's z axis is within this of its
        start's (rad), as the simulator judges (:func:`robot_core.outcome.judge_upright`). An
        object found tilted more than this from standing as its plan has it (its mesh's +z up,
        the plan's table plane under it) is not grasped.
    rest_height_tolerance : float
        ... and its origin within this of its start height, m.
    """

    holding_margin: float = 0.002
    open_tolerance: float = 0.002
    object_wait: float = 60.0
    recalibrate: bool = True
    payload: float | None = None
    upright_tolerance: float = UPRIGHT_TOLERANCE
    rest_height_tolerance: float = REST_HEIGHT_TOLERANCE

    def __post_init__(self) -> None:
        check_numbers(
            self,
            positive=(
                "holding_margin",
                "open_tolerance",
                "upright_tolerance",
                "rest_height_tolerance",
            ),
            nonnegative=("object_wait",),
        )


class RobotPrimitives(Protocol):
    """What a real-robot backend must do (rosbridge and ROS implement it)."""

    def joint_positions(self) -> np.ndarray:
        """(7,) current arm joint angles, rad."""
        ...

    def follow(self, waypoints: np.ndarray, duration: float) -> None:
        """Move through joint waypoints (m, 7) in ``duration`` s; raise ConnectionLost or
        Stalled."""
        ...

    def gripper(self, close: bool, min_time: float = 0.0) -> GripperReading:
        """Close or open the gripper, wait (at least ``min_time`` s) until it has stopped, and
        report it; raise GripperFault."""
        ...

    def reading(self) -> GripperReading:
        """The gripper's latest state, without commanding it."""
        ...

    def set_payload(self, kg: float) -> None:
        """The mass held at the gripper's tip, kg (0: none)."""
        ...

    def wait(self, seconds: float) -> None:
        """Hold still."""
        ...

    def stop(self) -> None:
        """Stop the arm now (command the angles it is at)."""
        ...


class Backend(Protocol):
    """A robot to replay on: the simulator, or a real Sawyer through :class:`RobotPrimitives`."""

    name: str

    def calibrate(self) -> Calibration:
        """The object's pose in the robot base frame; raise
        :class:`hardware.calibration.ObjectNotSeen` when its tag is not seen."""
        ...

    def joint_positions(self) -> np.ndarray:
        """(7,) the arm's joint angles before an attempt, rad."""
        ...

    def execute(self, plans: list[StepPlan], sequence: GraspSequence) -> AttemptOutcome:
        """Execute a checked plan and judge it."""
        ...

    def stop(self) -> None:
        """Stop the arm (Ctrl-C)."""
        ...


#: The operator's answer: given the gripper's guess and whether the grasp was placed, the
#: outcome (lifted, placed upright or None).
Judge = Callable[[bool, bool], tuple[bool, bool | None]]


def auto_judge(holding: bool, placed: bool) -> tuple[bool, bool | None]:
    """``--auto``: take the gripper's guess; the fingers cannot tell whether a place stood, so
    it is None here (:func:`replay` judges it from the tag read after the trial)."""
    return holding, None


def execute_on_robot(
    robot: RobotPrimitives,
    plans: list[StepPlan],
    judge: Judge,
    protocol: TrialProtocol | None = None,
) -> AttemptOutcome:
    """Run a checked plan on a real robot's primitives and judge the result.

    The trial starts at the safe pose with the gripper opened and confirmed open (else
    :class:`GripperFault`). The "holding" guess after the hold is Intera's: ``is_gripping``
    and the fingers stopped more than ``holding_margin`` short of fully closed
    (:func:`hardware.intera.holding`); the operator confirms or corrects it (``judge``) when
    the trial has ended. When the gripper holds nothing after the hold, the motions that
    would carry or put back the object are skipped and the fingers open where they are. Each
    phase's time (``<phase>_s``) and the fingers' opening go into the outcome's ``extra``
    (and so into the trial log).
    """
    run = _RobotSteps(robot, plans, protocol or TrialProtocol())
    run_sequence(run, [p.step for p in plans])
    return run.outcome(judge)


class _RobotSteps:
    """A real robot's primitives running one checked plan (:class:`robot_core.runner.StepRobot`):
    each step follows its plan's joint waypoints; the gripper's signals are read as Intera gives
    them, and each phase is timed."""

    def __init__(
        self, robot: RobotPrimitives, plans: list[StepPlan], protocol: TrialProtocol
    ) -> None:
        self.robot, self.proto = robot, protocol
        self.plans = {p.step.phase: p for p in plans}  # a sequence has each phase once
        self.placing = Phase.TRANSPORT in self.plans
        self.closed: GripperReading | None = None
        self.holding, self.hold_done, self.loaded = False, False, False
        self.seconds: dict[str, float] = {}
        self.started = time.monotonic()
        self.skipped = False

    def move(self, step: Step) -> None:
        self.started = time.monotonic()
        if self.hold_done and not self.holding and step.motion is Motion.MOVE:
            self.skipped = True  # nothing in the hand to carry or put back
            return
        plan = self.plans[step.phase]
        self.robot.follow(plan.waypoints, plan.duration)

    def gripper(self, step: Step, close: bool) -> None:
        self.started = time.monotonic()
        robot, duration = self.robot, self.plans[step.phase].duration
        if close:
            self.closed = robot.gripper(close=True, min_time=duration)
            if self.proto.payload and self.closed.gripping:
                robot.set_payload(self.proto.payload)
                self.loaded = True
            return
        opened = robot.gripper(close=False)
        if self.loaded:
            robot.set_payload(0.0)
            self.loaded = False
        if step.phase is Phase.OPEN and opened.position < GRIPPER_OPEN - self.proto.open_tolerance:
            raise GripperFault(
                f"the gripper did not open before the grasp (opening "
                f"{opened.position * 1000:.1f} mm of {GRIPPER_OPEN * 1000:.1f} mm): is it "
                "still holding something?"
            )

    def wait(self, step: Step) -> None:
        self.started = time.monotonic()
        self.robot.wait(self.plans[step.phase].duration)

    def judge(self, step: Step) -> None:
        """The robot's trial runs to its end (it puts back what it holds); the "holding" guess
        after the hold decides what the remaining steps carry."""
        if self.skipped:  # a skipped move is not timed
            self.skipped = False
            return
        if step.phase is Phase.HOLD:  # what the fingers say after the lift and the hold
            self.hold_done, held = True, self.robot.reading()
            self.holding = self.closed is not None and intera.holding(
                {"is_gripping": held.gripping, "position_response_m": held.position},
                self.proto.holding_margin,
            )
            self.seconds["held_opening_m"] = held.position
        self.seconds[f"{step.phase.value}_s"] = time.monotonic() - self.started

    def outcome(self, judge: Judge) -> AttemptOutcome:
        """The attempt's outcome: the gripper's guess, confirmed or corrected by ``judge``."""
        placed = self.placing and self.holding
        lifted, upright = judge(self.holding, placed)
        failure = None if lifted else Failure.DROPPED
        if lifted and placed and upright is False:
            failure = Failure.TOPPLED
        force = self.closed.force if self.closed else math.nan
        self.seconds["gripper_opening_m"] = self.closed.position if self.closed else math.nan
        return AttemptOutcome(
            lifted,
            upright if placed else None,
            failure,
            grip_forces=(force, force),
            extra=self.seconds,
        )


@dataclass(frozen=True)
class ReplayConfig:
    """How a replay runs.

    Attributes
    ----------
    trials : int
        Attempts per grasp.
    place : bool
        Also place each lifted object (otherwise each lift-only trial puts it back).
    execute : bool
        Move the robot (False: the dry run, which plans and checks every motion and moves
        nothing).
    sequence : SequenceConfig
        The sequence's numbers (each plan grasp's own pre-grasp offset replaces the default).
    safety : SafetyConfig
    protocol : TrialProtocol
    object_bounds : ((3,) float, (3,) float) or None
        The object mesh's bounds in its frame, m: on the way to each grasp the open fingers are
        kept out of that box where the calibration puts it (None: not checked).
    """

    trials: int = 1
    place: bool = False
    execute: bool = False
    sequence: SequenceConfig = field(default_factory=SequenceConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    protocol: TrialProtocol = field(default_factory=TrialProtocol)
    object_bounds: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None


#: Failures after which the run stops: the robot, the link or the operator needs a person.
STOPS_THE_RUN = frozenset(
    {
        Failure.ABORTED,
        Failure.CONNECTION_LOST,
        Failure.STALLED,
        Failure.GRIPPER_FAULT,
        Failure.COLLISION,
        Failure.ESTOP,
    }
)


class RunStopped(RuntimeError):
    """The run ended before its last trial for a reason that is not a trial's (the object was
    not seen again)."""


def replay(
    plan: Any,
    backend: Backend,
    config: ReplayConfig,
    log: TrialWriter | None,
    *,
    calibration: Calibration | None = None,
    done: set[tuple[int, int]] | None = None,
    say: Callable[[str], None] = print,
    ask: Callable[[str], str] | None = None,
) -> list[tuple[int, int, AttemptOutcome]]:
    """Replay every grasp of ``plan`` ``config.trials`` times (skipping ``done`` trials).

    Returns the (grasp, trial, outcome) of every trial run. In a dry run (``execute`` off)
    nothing moves and nothing is logged: each grasp's checked plan is printed through ``say``.
    ``calibration`` (default: the backend's) places the first trial; every later trial re-reads
    the tag first (``protocol.recalibrate``). Placing moves the object by the sequence's
    ``place_offset``, and every other trial of the run by its opposite, so a run of places
    keeps the object near where it started. When the tag is not seen, ``ask`` (the operator)
    is asked to put the object back; without an operator (``ask`` None) the replay waits up to
    ``protocol.object_wait`` s for it and then stops the run, saying so. Each trial is logged
    with the calibration it used.
    """
    calibration = calibration or backend.calibrate()
    done = done or set()
    proto = config.protocol
    results: list[tuple[int, int, AttemptOutcome]] = []
    fresh = True  # the calibration has not been used by a trial yet
    for i, grasp in enumerate(plan.grasps):
        seq_cfg = replace(config.sequence, pregrasp_offset=grasp.pregrasp_offset)
        for k in range(config.trials):
            if len(results) % 2 == 1:  # every other place goes back: the object walks to and fro
                dx, dy = config.sequence.place_offset
                seq_cfg = replace(seq_cfg, place_offset=(-dx, -dy))
            else:
                seq_cfg = replace(seq_cfg, place_offset=config.sequence.place_offset)
            if (i, k) in done:
                continue
            lying = lying_down(calibration.T_base_obj, proto.upright_tolerance)
            if not config.execute and lying is not None:
                say(f"grasp {i}: refused: {lying}")
                break
            if config.execute and ((proto.recalibrate and not fresh) or lying is not None):
                try:
                    calibration = find_object(backend, proto, say, ask)
                except RunStopped as exc:
                    say(f"the run stopped before grasp {i} trial {k}: {exc}")
                    return results
            fresh = False
            used = calibration
            seq = grasp_sequence(used.T_base_obj @ grasp.T_obj_tip, seq_cfg, place=config.place)
            safety = config.safety
            if safety.table_z is None:  # the table where the object stands
                safety = replace(safety, table_z=table_height(used.T_base_obj, plan.table_z))
            obj = None
            if config.object_bounds is not None:
                obj = ObjectBox(used.T_base_obj, *config.object_bounds)
            trial_cfg = replace(config, safety=safety)
            outcome = _attempt(backend, seq, seq_cfg, trial_cfg, i, say, obj)
            if outcome is None:  # dry run
                break
            if _place_unjudged(outcome, config):  # the tag, read at once, tells if it stood
                try:
                    calibration = backend.calibrate()
                    outcome, fresh = judge_place(outcome, used, calibration, proto), True
                except ObjectNotSeen:
                    pass  # turned tag-down, fallen or hidden: unjudged (the next trial waits)
            results.append((i, k, outcome))
            if log is not None:
                log.record(
                    i, k, outcome, backend=backend.name, time=_now(), calibration=used.to_json()
                )
            if outcome.failure in STOPS_THE_RUN:
                return results
    return results


def lying_down(T_base_obj: np.ndarray, tolerance: float) -> str | None:
    """Why the object, found at ``T_base_obj`` (4, 4; robot base frame), cannot be grasped as
    its plan has it, or None when it stands within ``tolerance`` (rad) of upright.

    A plan's grasps, their collision checks and its table plane (``table_z`` in the object
    frame) are for the object standing on the table with its mesh's +z up; one found on
    another face (a place that toppled it) would put the table, and every approach, elsewhere.

    >>> lying_down(np.diag([1.0, -1.0, -1.0, 1.0]), 0.17)
    "it lies 180 degrees from standing as its plan has it (its mesh's +z up)"
    >>> lying_down(np.eye(4), 0.17) is None
    True
    """
    angle = tilt(np.eye(3), T_base_obj)
    if angle <= tolerance:
        return None
    degrees = math.degrees(angle)
    return f"it lies {degrees:.0f} degrees from standing as its plan has it (its mesh's +z up)"


def _place_unjudged(outcome: AttemptOutcome, config: ReplayConfig) -> bool:
    """A lifted and placed trial whose judge could not say whether it stood (``--auto``), with
    the tag to be read again anyway (``recalibrate``). Only a reading taken at once judges it:
    one after a wait may follow a person's hand."""
    return (
        config.execute
        and config.place
        and config.protocol.recalibrate
        and outcome.lifted
        and outcome.failure is None
        and outcome.placed_upright is None
    )


def judge_place(
    outcome: AttemptOutcome, before: Calibration, after: Calibration, protocol: TrialProtocol
) -> AttemptOutcome:
    """A placed trial's outcome with its upright judged from the tag's poses of the object
    before the trial and after it (:func:`robot_core.outcome.judge_upright`, the simulator's
    judge): toppled when it does not stand; ``extra["placed_tilt_deg"]`` is the angle between
    the two z axes."""
    T0, T1 = before.T_base_obj, after.T_base_obj
    upright = judge_upright(T0, T1, protocol.upright_tolerance, protocol.rest_height_tolerance)
    extra = {**outcome.extra, "placed_tilt_deg": math.degrees(tilt(T0, T1))}
    failure = None if upright else Failure.TOPPLED
    return replace(outcome, placed_upright=upright, failure=failure, extra=extra)


def find_object(
    backend: Backend,
    protocol: TrialProtocol,
    say: Callable[[str], None],
    ask: Callable[[str], str] | None,
    clock: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
) -> Calibration:
    """The object's calibration, read again; while its tag is not seen (or the object lies on
    another face than its plan's: :func:`lying_down`), the operator (``ask``) is asked to put
    it back or stand it up (``q`` stops), or without one the tag is read again until
    ``protocol.object_wait`` s have passed.

    Raises
    ------
    RunStopped
        The operator stopped, or the object did not come back (or stand) in time.
    """
    end = clock() + protocol.object_wait
    told = False
    while True:
        try:
            found = backend.calibrate()
        except ObjectNotSeen as exc:
            why, fix, state = str(exc), "put the object back in view", "seen"
        else:
            lying = lying_down(found.T_base_obj, protocol.upright_tolerance)
            if lying is None:
                return found
            why, fix, state = lying, "stand the object up as its plan has it", "standing"
        if ask is not None:
            answer = ask(f"{why}\n{fix} and press Enter (q stops) ")
            if answer.strip().lower().startswith("q"):
                raise RunStopped("stopped by the operator") from None
            continue
        if clock() >= end:
            raise RunStopped(
                f"the object was not {state} for {protocol.object_wait:.0f} s ({why}); "
                "resume with --resume once it is back"
            ) from None
        if not told:
            say(f"object not {state} ({why}); waiting up to {protocol.object_wait:.0f} s")
            told = True
        sleep(1.0)


def _attempt(
    backend: Backend,
    seq: GraspSequence,
    seq_cfg: SequenceConfig,
    config: ReplayConfig,
    index: int,
    say: Callable[[str], None],
    obj: ObjectBox | None = None,
) -> AttemptOutcome | None:
    try:
        q = backend.joint_positions()
        plans = plan_motion(seq, q, config.safety, seq_cfg.path_step, obj)
    except UnsafeMotion as exc:
        say(f"grasp {index}: refused: {exc}")
        return AttemptOutcome(False, None, Failure.UNSAFE) if config.execute else None
    if not config.execute:
        say(f"grasp {index}: every motion checked (dry run: nothing moves)\n{describe(plans)}")
        return None
    try:
        return backend.execute(plans, seq)
    except _CUT_SHORT_KINDS as exc:
        failure, text, hold = next(CUT_SHORT[k] for k in type(exc).__mro__ if k in CUT_SHORT)
        if hold:
            backend.stop()
        say(f"grasp {index}: " + text.format(exc=exc))
        return AttemptOutcome(False, None, failure)


#: What cuts a trial short: the failure it is logged as, what is said, and whether the arm is
#: told to hold where it is (not over a dead link).
CUT_SHORT: dict[type[BaseException], tuple[Failure, str, bool]] = {
    KeyboardInterrupt: (Failure.ABORTED, "stopped by the operator", True),
    ConnectionLost: (
        Failure.CONNECTION_LOST,
        "connection lost ({exc}); the trial is logged",
        False,
    ),
    Collided: (Failure.COLLISION, "collision ({exc}); the arm holds still, the run stops", True),
    RobotStopped: (Failure.ESTOP, "the robot stopped ({exc}); the run stops", True),
    Stalled: (Failure.STALLED, "the arm stalled ({exc}); the run stops: check its path", True),
    GripperFault: (Failure.GRIPPER_FAULT, "gripper fault ({exc}); the run stops", True),
}
_CUT_SHORT_KINDS = tuple(CUT_SHORT)


def _now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
