"""The result of one grasp attempt: one record for simulated and real trials."""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

#: A placed object is upright when its z axis is within this of its start's, rad (10 degrees);
#: the simulator's judge and the real robot's (from the re-read AR tag) share it.
UPRIGHT_TOLERANCE = math.radians(10.0)
#: ... and its origin within this of its start height, m (on the table, not on its side).
REST_HEIGHT_TOLERANCE = 0.01


class Failure(str, enum.Enum):
    """What went wrong first in an attempt (the value is what logs and tables print)."""

    #: inverse kinematics found no joint angles for the pre-grasp or the approach, or the motion
    #: check refused the sequence as out of reach (``refused`` names the limit)
    UNREACHABLE = "unreachable"
    #: the approach stopped short of the grasp: the arm hit the table or the object, or the
    #: motion check refused the sequence for coming too near them (``refused``)
    BLOCKED = "blocked"
    #: the fingers closed on nothing
    MISSED = "missed"
    #: the object was not held through the lift and hold
    DROPPED = "dropped"
    #: placed, but not upright
    TOPPLED = "toppled"
    #: the simulation blew up (an object faster than ``max_speed``)
    UNSTABLE = "unstable"
    #: a plan was run against another mesh than the one it was made for
    MESH_MISMATCH = "mesh mismatch"
    #: the environment's action chose no candidate
    INVALID_CANDIDATE = "invalid candidate"
    #: a motion left the workspace box, came too near the table, passed a joint limit or jumped
    UNSAFE = "unsafe"
    #: the operator stopped the arm (Ctrl-C)
    ABORTED = "aborted"
    #: the connection to the robot was lost during the attempt
    CONNECTION_LOST = "connection lost"
    #: a motion did not reach its goal in time: the arm was stopped by something the robot did
    #: not report as a collision; the run stops
    STALLED = "stalled"
    #: the robot reported a collision (``collision_detection_state``): the arm was held where
    #: it was and the run stops
    COLLISION = "collision"
    #: the robot was stopped (e-stop, disabled, or the cuff squeezed) mid-trial; the run stops
    ESTOP = "e-stop"
    #: the gripper did not do what it was told (no acknowledgement, not calibrated, or it did
    #: not confirm open before the grasp); the run stops
    GRIPPER_FAULT = "gripper fault"


#: Failures that say nothing about the grasp: the trial was cut short by the robot, the link or
#: the operator (the sim-to-real numbers leave them out; the log and the summary keep them).
INTERRUPTIONS = frozenset(
    {
        Failure.ABORTED,
        Failure.CONNECTION_LOST,
        Failure.STALLED,
        Failure.GRIPPER_FAULT,
        Failure.ESTOP,
    }
)


@dataclass(frozen=True)
class AttemptOutcome:
    """Result of one grasp attempt, simulated or on the real Sawyer (the real robot fills the
    fields it can measure and leaves the rest nan).

    Attributes
    ----------
    lifted : bool
        The object stayed ``lift_threshold`` above its start for the whole hold, touching both
        fingers.
    placed_upright : bool or None
        After transport and release it rests on the table within ``upright_tolerance`` of its
        start orientation (None when the place phase is off or never reached).
    failure : Failure or None
        First thing that went wrong (see :class:`Failure`; ``extra["shortfall"]`` in m for
        ``BLOCKED``).
    collided_before_closing : bool
        The open gripper touched the object during the approach.
    ik_error : float
        Largest tip position error of the inverse kinematics used, m.
    slip : float
        Object displacement relative to the tip from the start of the lift to the end of the
        hold, m (nan when not lifted that far).
    min_height : float
        Lowest object height above its start during the hold, m.
    grip_forces : tuple of float
        Normal force on the object from each finger at the end of the hold, N.
    contact_error : float
        Mean distance of the simulated finger contacts from the planned contacts, m (nan without
        contact).
    refused : str
        The limit (a key of :data:`robot_core.motion.LIMITS`) for which the motion check refused
        the grasp before anything moved, as the real robot's replay would (:mod:`hardware.
        feasibility`); "" when it was not refused.
    """

    lifted: bool
    placed_upright: bool | None
    failure: Failure | None
    collided_before_closing: bool = False
    ik_error: float = float("nan")
    slip: float = float("nan")
    min_height: float = float("nan")
    grip_forces: tuple[float, float] = (float("nan"), float("nan"))
    contact_error: float = float("nan")
    extra: dict[str, float] = field(default_factory=dict)
    refused: str = ""


def place_success_rate(placed: Sequence[bool | None], placing: bool) -> float | None:
    """The place success rate of a set of trials: the share of *all* of them that ended with
    the object placed upright (a trial that never reached placing, having dropped or missed
    the object, counts as not placed), or None when the trials had no place phase. The one
    definition of the simulator's trial summaries and the robot's trial logs, so that the two
    compare.

    >>> place_success_rate([True, None, False, True], placing=True)
    0.5
    >>> place_success_rate([None, None], placing=False) is None
    True
    """
    if not placing or not placed:
        return None
    return sum(p is True for p in placed) / len(placed)


def tilt(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """Angle between the z axes of two orientations, rad in [0, pi].

    Parameters
    ----------
    R_a, R_b : (3, 3) or (4, 4) float
        Rotations (or poses; only their rotation is read) in one frame.

    >>> round(tilt(np.eye(3), np.diag([1.0, -1.0, -1.0])), 6)  # upside down
    3.141593
    """
    cos = float(np.clip(np.asarray(R_a)[:3, 2] @ np.asarray(R_b)[:3, 2], -1.0, 1.0))
    return math.acos(cos)


def judge_upright(
    T_start: np.ndarray, T_end: np.ndarray, tolerance: float, max_height_change: float
) -> bool:
    """Whether a placed object is upright: its z axis within ``tolerance`` (rad) of its start
    and its origin within ``max_height_change`` (m) of its start height (resting on the table,
    not on its side or fallen off).

    The one judge of a place: the simulator applies it to the object's true poses, the real
    robot's replay to the poses its AR tag gives before and after the trial.

    Parameters
    ----------
    T_start, T_end : (4, 4) float
        Object poses in the world (or robot base) frame before the grasp and after the
        placement.
    """
    resting = abs(float(T_end[2, 3] - T_start[2, 3])) < max_height_change
    return bool(tilt(T_start, T_end) <= tolerance and resting)
