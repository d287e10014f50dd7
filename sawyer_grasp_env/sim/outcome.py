"""Ground-truth judges of a simulated attempt (the outcome record is :mod:`robot_core.outcome`)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from robot_core.outcome import AttemptOutcome, Failure

__all__ = ["AttemptOutcome", "Failure", "judge_lift", "judge_upright"]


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
