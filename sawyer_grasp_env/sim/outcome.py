"""Ground-truth judges of a simulated attempt (the outcome record is :mod:`robot_core.outcome`)."""

from __future__ import annotations

from collections.abc import Sequence

from robot_core.outcome import AttemptOutcome, Failure, judge_upright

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
