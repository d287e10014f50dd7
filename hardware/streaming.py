"""A real Sawyer driven by streamed joint commands, over any transport (rosbridge or rospy).

:class:`StreamingRobot` holds the logic every real-robot backend shares: it streams position
commands at ``rate`` Hz through a motion's checked waypoints in the planned time (Intera drops
out of a command 0.2 s after the last one, so commands must keep coming), keeps streaming the
goal until the arm is within 0.5 degrees of it, drives the gripper and waits for it, and turns a
dead transport into :class:`hardware.replay.ConnectionLost`. A :class:`Transport` only moves
messages; :class:`RobotBackend` adds the AR-tag calibration and the judge.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from hardware import intera
from hardware.calibration import Calibration, TagOffset, calibrate
from hardware.intera import GRIPPER_OPEN, STALE_JOINT_STATES
from hardware.replay import (
    Collided,
    ConnectionLost,
    GripperFault,
    GripperReading,
    Judge,
    RobotStopped,
    Stalled,
    TrialProtocol,
    execute_on_robot,
)
from robot_core.motion import StepPlan
from robot_core.outcome import AttemptOutcome
from robot_core.robot import JOINT_NAMES
from robot_core.sequence import GraspSequence

#: After the arm is within the goal tolerance, the goal is still commanded this long, s, so
#: the last of the error settles out (0.5 degrees is up to ~6 mm at the tip).
GOAL_SETTLE = 0.2
#: The goal tolerance, rad (intera_interface's JOINT_ANGLE_TOLERANCE).
GOAL_TOLERANCE = math.radians(0.5)


class Transport(Protocol):
    """Messages to and from one Sawyer (see :mod:`hardware.rosbridge_backend`,
    :mod:`hardware.ros_backend`)."""

    def connected(self) -> bool:
        """Whether the robot is still reachable."""
        ...

    def joints(self) -> dict[str, float]:
        """The latest joint angles by name, rad."""
        ...

    def joint_state_age(self) -> float:
        """Seconds since the last joint state arrived (the link's heartbeat)."""
        ...

    def safety_state(self) -> dict[str, Any]:
        """The robot's latest safety signals: ``collision`` (``collision_detection_state``),
        ``enabled``, ``stopped``, ``estop_button`` (``/robot/state``; 1 is pressed) and
        ``cuff`` (the cuff
        squeezed); a signal never received is absent."""
        ...

    def send_joints(self, positions: list[float]) -> None:
        """One position-mode command for ``right_j0..6``."""
        ...

    def set_speed_ratio(self, ratio: float) -> None:
        """Cap the joint speed (Intera's latched speed ratio)."""
        ...

    def command_gripper(self, signals: dict[str, float | bool]) -> bool:
        """Set gripper signals (``position_m``: the opening beyond closed, m; ``calibrate``)
        and return once the gripper has acknowledged the command (False: it did not)."""
        ...

    def gripper_signals(self) -> dict[str, Any]:
        """The gripper's latest signals (``position_response_m``, ``is_gripping``, ...)."""
        ...

    def tag_readings(self, tag_id: int, count: int, timeout: float) -> list[np.ndarray]:
        """``count`` poses of AR tag ``tag_id`` in the robot base frame."""
        ...

    def close(self) -> None:
        """Disconnect."""
        ...


class StreamingRobot:
    """:class:`hardware.replay.RobotPrimitives` over a :class:`Transport`.

    Parameters
    ----------
    transport : Transport
    speed_ratio : float
        Set before the first motion (nothing is sent before one: a dry run only listens).
    rate : float
        Joint commands per second while moving (Intera's SDK streams at 100 Hz).
    timeout : float
        Seconds to wait for the first joint state, a goal and each gripper motion.
    clock : callable
        Seconds, monotonic (tests pass their own).
    sleep : callable
    """

    def __init__(
        self,
        transport: Transport,
        speed_ratio: float,
        rate: float = 100.0,
        timeout: float = 10.0,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        self.transport, self.rate, self.timeout = transport, rate, timeout
        self._clock, self._sleep = clock, sleep
        self._speed_ratio: float | None = speed_ratio
        self._wait_for(
            lambda: set(JOINT_NAMES) <= set(transport.joints()), "joint states", self._connected
        )

    def _connected(self) -> None:
        if not self.transport.connected():
            raise ConnectionLost("the connection to the robot closed")

    def _alive(self) -> None:
        """Every tick of every loop: the link, its heartbeat and the robot's safety signals.

        Raises
        ------
        ConnectionLost
            The socket closed, or no joint state for :data:`STALE_JOINT_STATES` s.
        Collided
            ``collision_detection_state`` is true.
        RobotStopped
            The robot is stopped or disabled (e-stop), or the cuff is squeezed.
        """
        self._connected()
        age = self.transport.joint_state_age()
        if age > STALE_JOINT_STATES:
            raise ConnectionLost(f"no joint state for {age:.2f} s: the link is dead")
        s = self.transport.safety_state()
        if s.get("collision"):
            raise Collided("the robot reports a collision")
        if s.get("stopped") or s.get("enabled") is False or s.get("estop_button") == 1:
            raise RobotStopped("e-stop pressed or robot disabled (/robot/state)")
        if s.get("cuff"):
            raise RobotStopped("the cuff is squeezed: someone holds the arm")

    def _wait_for(
        self, ready: Callable[[], bool], what: str, check: Callable[[], None] | None = None
    ) -> None:
        end = self._clock() + self.timeout
        while not ready():
            (check or self._alive)()
            if self._clock() > end:
                raise ConnectionLost(f"no {what} within {self.timeout:.0f} s")
            self._sleep(0.01)

    def joint_positions(self) -> np.ndarray:
        """(7,) the arm's joint angles, rad, in ``right_j0..6`` order."""
        joints = self.transport.joints()
        missing = [n for n in JOINT_NAMES if n not in joints]
        if missing:
            raise ConnectionLost(f"joint states lack {', '.join(missing)}")
        return np.array([joints[n] for n in JOINT_NAMES])

    def follow(self, waypoints: np.ndarray, duration: float) -> None:
        """Stream position commands through the waypoints in ``duration`` s (each tick at its
        deadline), then the goal until the arm has been within :data:`GOAL_TOLERANCE` of it for
        :data:`GOAL_SETTLE` s; :class:`hardware.replay.Stalled` when it is not there ``timeout``
        s later. Every tick checks the link and the robot's safety signals (:meth:`_alive`)."""
        self._alive()
        if self._speed_ratio is not None:
            self.transport.set_speed_ratio(self._speed_ratio)
            self._speed_ratio = None
        path = np.vstack([self.joint_positions(), np.asarray(waypoints, dtype=np.float64)])
        ticks = max(1, math.ceil(duration * self.rate))
        start = self._clock()
        for k in range(1, ticks + 1):
            self._send(interpolate(path, k / ticks))
            self._sleep(max(0.0, start + k / self.rate - self._clock()))
        goal, end = path[-1], self._clock() + self.timeout
        arrived: float | None = None
        while arrived is None or self._clock() - arrived < GOAL_SETTLE:
            if np.abs(self.joint_positions() - goal).max() <= GOAL_TOLERANCE:
                arrived = self._clock() if arrived is None else arrived
            else:
                arrived = None
            if arrived is None and self._clock() > end:
                off = math.degrees(float(np.abs(self.joint_positions() - goal).max()))
                raise Stalled(
                    f"the arm stopped {off:.1f} degrees short of its goal for "
                    f"{self.timeout:.0f} s (a collision, an obstacle or the e-stop?)"
                )
            self._send(goal)
            self._sleep(1.0 / self.rate)

    def _send(self, q: np.ndarray) -> None:
        self._alive()
        self.transport.send_joints([float(v) for v in q])

    def prepare_gripper(self, ask: Callable[[str], str] | None) -> None:
        """Before the first trial: the gripper must report ``is_calibrated`` and no
        ``has_error``. An uncalibrated gripper is calibrated when the operator agrees (``ask``;
        without an operator, as intera_interface's ``Gripper()`` does, at once).

        Raises
        ------
        GripperFault
            An error, a refused or failed calibration, or no gripper state at all.
        """
        try:
            self._wait_for(lambda: "is_calibrated" in self.transport.gripper_signals(), "gripper")
        except ConnectionLost:
            if not self.transport.connected():
                raise
            raise GripperFault(f"no gripper state within {self.timeout:.0f} s") from None
        g = self.transport.gripper_signals()
        if g.get("has_error"):
            raise GripperFault("the gripper reports an error: reboot it and calibrate it")
        if g.get("is_calibrated"):
            return
        if ask is not None:
            answer = ask(
                "the gripper is not calibrated: calibrate it now (the fingers move)? [y/N] "
            )
            if not answer.strip().lower().startswith("y"):
                raise GripperFault("the gripper is not calibrated")
        if not self.transport.command_gripper({"calibrate": True}):
            raise GripperFault("the gripper did not acknowledge the calibrate command")
        end = self._clock() + intera.CALIBRATE_TIMEOUT
        while not self.transport.gripper_signals().get("is_calibrated"):
            self._alive()
            if self._clock() > end:
                raise GripperFault(
                    f"the gripper did not calibrate within {intera.CALIBRATE_TIMEOUT:.0f} s"
                )
            self._sleep(0.01)

    def gripper(self, close: bool, min_time: float = 0.0) -> GripperReading:
        """Command the fingers closed (0 m) or open, republishing until the gripper acknowledges
        it; then wait at least ``min_time`` s and until ``is_moving`` is false with the opening
        steady for :data:`hardware.intera.SETTLED_TIME` s."""
        self._alive()
        if not self.transport.command_gripper({"position_m": 0.0 if close else GRIPPER_OPEN}):
            self._alive()
            raise GripperFault(
                f"the gripper did not acknowledge a command within {intera.ACK_TIMEOUT:.0f} s"
            )
        start = self._clock()
        last, changed = math.nan, start
        while True:
            self._alive()
            g = self.transport.gripper_signals()
            now = self._clock()
            opening = float(g.get("position_response_m", math.nan))
            if not abs(opening - last) <= 1e-5:
                last, changed = opening, now
            settled = not g.get("is_moving") and now - changed >= intera.SETTLED_TIME
            if now - start >= min_time and settled:
                return self.reading()
            if now - start > self.timeout:
                raise GripperFault(f"the fingers did not settle within {self.timeout:.0f} s")
            self._sleep(0.01)

    def set_payload(self, kg: float) -> None:
        """``right_gripper_tip_object_kg``: the load the robot's gravity model carries."""
        self._alive()
        if not self.transport.command_gripper({"right_gripper_tip_object_kg": float(kg)}):
            self._alive()
            raise GripperFault("the gripper did not acknowledge the payload")

    def reading(self) -> GripperReading:
        """The gripper's latest signals."""
        g = self.transport.gripper_signals()
        return GripperReading(
            float(g.get("position_response_m", math.nan)),
            bool(g.get("is_gripping", False)),
            float(g.get("force_response_n", math.nan)),
        )

    def wait(self, seconds: float) -> None:
        """Hold still (position mode keeps the last command)."""
        end = self._clock() + seconds
        while self._clock() < end:
            self._alive()
            self._sleep(0.01)

    def stop(self) -> None:
        """Stop the arm where it is: command its current joint angles for 0.2 s (what
        intera_interface's ``exit_control_mode`` does), so the last streamed target is not
        what it holds. Nothing is sent when the link is already gone."""
        if not self.transport.connected():
            return
        try:
            q = self.joint_positions()
            end = self._clock() + intera.COMMAND_TIMEOUT
            while self._clock() < end and self.transport.connected():
                self.transport.send_joints([float(v) for v in q])
                self._sleep(1.0 / self.rate)
        except ConnectionLost:
            return

    def close(self) -> None:
        """Disconnect."""
        self.transport.close()


def interpolate(path: np.ndarray, s: float) -> np.ndarray:
    """The point a fraction ``s`` (0-1) along the waypoint polyline, by waypoint count.

    >>> interpolate(np.array([[0.0], [1.0], [3.0]]), 0.75).tolist()
    [2.0]
    """
    x = s * (len(path) - 1)
    i = min(int(x), len(path) - 2)
    return np.asarray(path[i] + (x - i) * (path[i + 1] - path[i]))


class RobotBackend:
    """A :class:`hardware.replay.Backend` for a real Sawyer.

    Parameters
    ----------
    name : str
        ``"rosbridge"`` or ``"ros"`` (logged with every trial).
    robot : StreamingRobot
    tag : TagOffset
    judge : Judge
    protocol : TrialProtocol
        The holding guess's margin, the open check.
    readings : int
        AR-tag readings per calibration.
    on_calibrated : callable, optional
        Called with each calibration (the ROS backend puts the object into MoveIt's scene).
    """

    def __init__(
        self,
        name: str,
        robot: StreamingRobot,
        tag: TagOffset,
        judge: Judge,
        protocol: TrialProtocol,
        readings: int = 10,
        on_calibrated: Callable[[Calibration], None] | None = None,
    ) -> None:
        self.name, self.robot, self.tag, self.judge = name, robot, tag, judge
        self.protocol, self.readings = protocol, readings
        self._on_calibrated = on_calibrated

    def prepare(self, ask: Callable[[str], str] | None) -> None:
        """Before the first trial: a calibrated gripper without errors."""
        self.robot.prepare_gripper(ask)

    def calibrate(self) -> Calibration:
        """The object from ``readings`` poses of its AR tag."""
        transport = self.robot.transport
        poses = transport.tag_readings(self.tag.tag_id, self.readings, self.robot.timeout)
        result = calibrate(poses, self.tag)
        if self._on_calibrated is not None:
            self._on_calibrated(result)
        return result

    def joint_positions(self) -> np.ndarray:
        """The arm's joint angles now."""
        return self.robot.joint_positions()

    def execute(self, plans: list[StepPlan], sequence: GraspSequence) -> AttemptOutcome:
        """Run the checked plan; the gripper and the operator judge it."""
        return execute_on_robot(self.robot, plans, self.judge, self.protocol)

    def stop(self) -> None:
        """Stop the arm."""
        self.robot.stop()

    def close(self) -> None:
        """Disconnect."""
        self.robot.close()
