"""Replaying a plan's grasps on a robot: calibrate, plan and check every motion, execute, judge,
log.

The same :func:`hardware.sequence.grasp_sequence` drives every backend. A backend gives the
object's calibrated pose, the arm's joint angles, and executes a checked motion plan, returning
an :class:`hardware.outcome.AttemptOutcome`. Real robots execute through
:func:`execute_on_robot` over a small set of primitives (:class:`RobotPrimitives`) and are judged
by the gripper's signals and the operator; the simulator is its own ground-truth judge.

Safety: nothing moves unless ``execute`` is set (the dry run prints each grasp's checked plan);
every motion is checked first (:mod:`hardware.motion`); Ctrl-C stops the arm and the run; a lost
connection ends the trial as such. Each trial is logged as it ends (:mod:`hardware.trial_log`).
"""

from __future__ import annotations

import datetime
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

import numpy as np

from hardware.calibration import Calibration
from hardware.motion import SafetyConfig, StepPlan, UnsafeMotion, describe, plan_motion
from hardware.outcome import AttemptOutcome, Failure
from hardware.sequence import GraspSequence, Motion, Phase, SequenceConfig, grasp_sequence
from hardware.trial_log import TrialWriter


class ConnectionLost(RuntimeError):
    """The robot stopped answering during an attempt."""


@dataclass(frozen=True)
class GripperReading:
    """What the electric gripper reports after a command.

    Attributes
    ----------
    position : float
        Measured opening between the fingers, m (``position_response_m``).
    gripping : bool
        The gripper's own ``is_gripping`` signal.
    force : float
        ``force_response_n``, N.
    """

    position: float
    gripping: bool
    force: float = math.nan


class RobotPrimitives(Protocol):
    """What a real-robot backend must do (rosbridge and ROS implement it)."""

    def joint_positions(self) -> np.ndarray:
        """(7,) current arm joint angles, rad."""
        ...

    def follow(self, waypoints: np.ndarray, duration: float) -> None:
        """Move through joint waypoints (m, 7) in ``duration`` s; raise ConnectionLost."""
        ...

    def gripper(self, close: bool) -> GripperReading:
        """Close or open the gripper and report it."""
        ...

    def wait(self, seconds: float) -> None:
        """Hold still."""
        ...

    def stop(self) -> None:
        """Stop the arm now (cancel the goal, stop streaming)."""
        ...


class Backend(Protocol):
    """A robot to replay on: the simulator, or a real Sawyer through :class:`RobotPrimitives`."""

    name: str

    def calibrate(self) -> Calibration:
        """The object's pose in the robot base frame."""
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
    """``--auto``: take the gripper's guess; placing upright cannot be sensed, so it is None."""
    return holding, None


def execute_on_robot(
    robot: RobotPrimitives, plans: list[StepPlan], judge: Judge, closed_gap: float
) -> AttemptOutcome:
    """Run a checked plan on a real robot's primitives and judge the result.

    The "holding" guess: after the hold the gripper reports ``is_gripping`` and its fingers
    stopped more than 2 mm short of fully closed (``closed_gap``); the operator confirms or
    corrects it (``judge``). Each phase's time (``<phase>_s``) and the fingers' opening go into
    the outcome's ``extra`` (and so into the trial log).
    """
    reading: GripperReading | None = None
    placed = False
    holding = False
    seconds: dict[str, float] = {}
    for p in plans:
        started = time.monotonic()
        motion = p.step.motion
        if motion in (Motion.MOVE, Motion.LINE):
            robot.follow(p.waypoints, p.duration)
        elif motion is Motion.CLOSE:
            reading = robot.gripper(close=True)
        elif motion is Motion.OPEN:
            robot.gripper(close=False)
            placed = True
        else:
            robot.wait(p.duration)
        if p.step.phase is Phase.HOLD and reading is not None:
            holding = reading.gripping and reading.position > closed_gap + 0.002
        seconds[f"{p.step.phase.value}_s"] = time.monotonic() - started
    lifted, upright = judge(holding, placed)
    failure = None if lifted else Failure.DROPPED
    if lifted and placed and upright is False:
        failure = Failure.TOPPLED
    force = reading.force if reading else math.nan
    seconds["gripper_opening_m"] = reading.position if reading else math.nan
    return AttemptOutcome(
        lifted, upright if placed else None, failure, grip_forces=(force, force), extra=seconds
    )


@dataclass(frozen=True)
class ReplayConfig:
    """How a replay runs.

    Attributes
    ----------
    trials : int
        Attempts per grasp.
    place : bool
        Also place each lifted object.
    execute : bool
        Move the robot (False: the dry run, which plans and checks every motion and moves
        nothing).
    sequence : SequenceConfig
        The sequence's numbers (each plan grasp's own pre-grasp offset replaces the default).
    safety : SafetyConfig
    """

    trials: int = 1
    place: bool = False
    execute: bool = False
    sequence: SequenceConfig = field(default_factory=SequenceConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)


def replay(
    plan: Any,
    backend: Backend,
    config: ReplayConfig,
    log: TrialWriter | None,
    *,
    calibration: Calibration | None = None,
    done: set[tuple[int, int]] | None = None,
    say: Callable[[str], None] = print,
) -> list[tuple[int, int, AttemptOutcome]]:
    """Replay every grasp of ``plan`` ``config.trials`` times (skipping ``done`` trials).

    Returns the (grasp, trial, outcome) of every trial run. In a dry run (``execute`` off)
    nothing moves and nothing is logged: each grasp's checked plan is printed through ``say``.
    ``calibration`` defaults to the backend's.
    """
    calibration = calibration or backend.calibrate()
    done = done or set()
    results = []
    for i, grasp in enumerate(plan.grasps):
        T_base_grasp = calibration.T_base_obj @ grasp.T_obj_tip
        seq_cfg = replace(config.sequence, pregrasp_offset=grasp.pregrasp_offset)
        seq = grasp_sequence(T_base_grasp, seq_cfg, place=config.place)
        for k in range(config.trials):
            if (i, k) in done:
                continue
            outcome = _attempt(backend, seq, seq_cfg, config, i, say)
            if outcome is None:  # dry run
                break
            results.append((i, k, outcome))
            if log is not None:
                log.record(i, k, outcome, backend=backend.name, time=_now())
            if outcome.failure in (Failure.ABORTED, Failure.CONNECTION_LOST):
                return results
    return results


def _attempt(
    backend: Backend,
    seq: GraspSequence,
    seq_cfg: SequenceConfig,
    config: ReplayConfig,
    index: int,
    say: Callable[[str], None],
) -> AttemptOutcome | None:
    try:
        plans = plan_motion(seq, backend.joint_positions(), config.safety, seq_cfg.path_step)
    except UnsafeMotion as exc:
        say(f"grasp {index}: refused: {exc}")
        return AttemptOutcome(False, None, Failure.UNSAFE) if config.execute else None
    if not config.execute:
        say(f"grasp {index}: every motion checked (dry run: nothing moves)\n{describe(plans)}")
        return None
    try:
        return backend.execute(plans, seq)
    except KeyboardInterrupt:
        backend.stop()
        say(f"grasp {index}: stopped by the operator")
        return AttemptOutcome(False, None, Failure.ABORTED)
    except ConnectionLost as exc:
        say(f"grasp {index}: connection lost ({exc}); the trial is logged as such")
        return AttemptOutcome(False, None, Failure.CONNECTION_LOST)


def _now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
