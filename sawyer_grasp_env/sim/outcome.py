"""The result of one simulated grasp attempt."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class AttemptOutcome:
    """Result of one simulated grasp attempt.

    Attributes
    ----------
    lifted : bool
        The object stayed ``lift_threshold`` above its start for the whole hold, touching both
        fingers.
    placed_upright : bool or None
        After transport and release it rests on the table within ``upright_tolerance`` of its
        start orientation (None when the place phase is off or never reached).
    failure : str or None
        First thing that went wrong: ``"unreachable"``, ``"blocked"`` (the approach stopped
        short of the grasp: the arm hit the table or the object; ``extra["shortfall"]`` in m),
        ``"missed"`` (the fingers closed on nothing), ``"dropped"``, ``"toppled"``,
        ``"unstable"`` (physics blew up).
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
    """

    lifted: bool
    placed_upright: bool | None
    failure: str | None
    collided_before_closing: bool = False
    ik_error: float = float("nan")
    slip: float = float("nan")
    min_height: float = float("nan")
    grip_forces: tuple[float, float] = (float("nan"), float("nan"))
    contact_error: float = float("nan")
    extra: dict[str, float] = field(default_factory=dict)


def judge_lift(heights: Sequence[float], both_touching: Sequence[bool], threshold: float) -> bool:
    """Whether a hold counts as a lift: the object stayed at least ``threshold`` (m) above its
    start at every sample of the hold, touching both fingers at every sample.

    Parameters
    ----------
    heights : sequence of float
        Object height above its start at each sample of the hold, m.
    both_touching : sequence of bool
        Whether both fingers touched the object at each sample.
    threshold : float
        :attr:`SimConfig.lift_threshold`, m.
    """
    if len(heights) == 0:
        return False
    return bool(min(heights) >= threshold and all(both_touching))


def judge_upright(
    T_start: np.ndarray, T_end: np.ndarray, tolerance: float, max_height_change: float
) -> bool:
    """Whether a placed object is upright: its z axis within ``tolerance`` (rad) of its start
    and its origin within ``max_height_change`` (m) of its start height (resting on the table,
    not on its side or fallen off).

    Parameters
    ----------
    T_start, T_end : (4, 4) float
        Object poses in the world before the grasp and after the placement.
    """
    cos = float(np.clip(T_end[:3, 2] @ T_start[:3, 2], -1.0, 1.0))
    resting = abs(float(T_end[2, 3] - T_start[2, 3])) < max_height_change
    return bool(math.acos(cos) <= tolerance and resting)
