"""One runner of a grasp sequence, for every robot: the steps in their order, each by its motion.

The sequence (:mod:`robot_core.sequence`) says what happens and in which order; a robot says how
it does each kind of step. The real backends (:func:`hardware.replay.execute_on_robot`, over
rosbridge or ROS) follow the checked joint waypoints of each step; the simulator
(``sawyer_grasp_env.sim``) runs each step in PyBullet. Both go through :func:`run_sequence`, so
neither has its own list of phases.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Protocol

from robot_core.outcome import AttemptOutcome
from robot_core.sequence import Motion, Step


class StepRobot(Protocol):
    """The primitives a robot runs a grasp sequence with (one attempt's worth of state)."""

    def move(self, step: Step) -> None:
        """Carry out a ``MOVE`` (any safe joint motion to the step's pose) or a ``LINE`` (the
        tip along the straight line from the previous pose) step."""
        ...

    def gripper(self, step: Step, close: bool) -> None:
        """Close or open the gripper (a ``CLOSE`` or ``OPEN`` step)."""
        ...

    def wait(self, step: Step) -> None:
        """Hold still for the step's duration (a ``WAIT`` step)."""
        ...

    def judge(self, step: Step) -> AttemptOutcome | None:
        """After each step: the attempt's outcome when it is known there (a failure seen, or
        the step that judges the attempt), which ends the run; None to go on."""
        ...


def run_sequence(robot: StepRobot, steps: Iterable[Step]) -> AttemptOutcome | None:
    """Run ``steps`` on ``robot`` in their order, judging after each.

    Returns
    -------
    AttemptOutcome or None
        The first outcome :meth:`StepRobot.judge` gives (the run stops there), or None when
        every step ran without one.

    Examples
    --------
    >>> import numpy as np
    >>> from robot_core.sequence import grasp_sequence
    >>> class Log:
    ...     def __init__(self): self.done = []
    ...     def move(self, step): self.done.append(step.phase.value)
    ...     def gripper(self, step, close): self.done.append("close" if close else "open")
    ...     def wait(self, step): self.done.append("wait")
    ...     def judge(self, step):
    ...         return AttemptOutcome(True, None, None) if step.phase.value == "hold" else None
    >>> T = np.eye(4); T[:3, :3] = np.diag([1.0, -1.0, -1.0]); T[:3, 3] = (0.6, 0.0, 0.0)
    >>> robot = Log()
    >>> run_sequence(robot, grasp_sequence(T, place=False).steps).lifted, " ".join(robot.done)
    (True, 'ready open pregrasp approach close lift wait')
    """
    for step in steps:
        if step.motion in (Motion.MOVE, Motion.LINE):
            robot.move(step)
        elif step.motion in (Motion.CLOSE, Motion.OPEN):
            robot.gripper(step, close=step.motion is Motion.CLOSE)
        else:
            robot.wait(step)
        outcome = robot.judge(step)
        if outcome is not None:
            return outcome
    return None
