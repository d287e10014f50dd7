"""The real Sawyer through a rosbridge websocket (``roslibpy``; no ROS install on this machine).

Interfaces (Intera 5.x; see the project's ROS interface notes):

- arm state: ``/robot/joint_states`` (``sensor_msgs/JointState``, mapped by joint name);
- arm motion: ``intera_core_msgs/JointCommand`` in position mode streamed on
  ``/robot/limb/right/joint_command`` at ``rate`` Hz (the robot holds its pose when commands
  stop for 0.2 s), through the checked waypoints in the planned time; the latched
  ``/robot/limb/right/set_speed_ratio`` caps the joint speed;
- gripper: ``intera_core_msgs/IOComponentCommand`` on ``/io/end_effector/right_gripper/command``
  setting ``position_m`` (0 closed, 0.041667 open), state from
  ``/io/end_effector/right_gripper/state`` (``position_response_m``, ``is_gripping``,
  ``force_response_n``, ``is_moving``);
- the object: ``/ar_pose_marker`` (``ar_track_alvar_msgs/AlvarMarkers``; launch ar_track_alvar
  with ``output_frame:=base`` so the poses are in the robot base frame).

A dropped websocket raises :class:`hardware.replay.ConnectionLost`; :meth:`stop` stops
streaming, so the robot holds where it is.
"""

from __future__ import annotations

import contextlib
import json
import math
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from hardware.calibration import Calibration, TagOffset, calibrate, pose_matrix
from hardware.motion import StepPlan
from hardware.outcome import AttemptOutcome
from hardware.replay import ConnectionLost, GripperReading, Judge, execute_on_robot
from hardware.robot import JOINT_NAMES
from hardware.sequence import GraspSequence
from meshes.errors import InputError

GRIPPER_OPEN = 0.041667  # m, intera_interface Gripper.MAX_POSITION
JOINT_COMMAND = ("/robot/limb/right/joint_command", "intera_core_msgs/JointCommand")
SPEED_RATIO = ("/robot/limb/right/set_speed_ratio", "std_msgs/Float64")
JOINT_STATES = ("/robot/joint_states", "sensor_msgs/JointState")
GRIPPER_COMMAND = ("/io/end_effector/right_gripper/command", "intera_core_msgs/IOComponentCommand")
GRIPPER_STATE = ("/io/end_effector/right_gripper/state", "intera_core_msgs/IODeviceStatus")
AR_MARKERS = ("/ar_pose_marker", "ar_track_alvar_msgs/AlvarMarkers")


def _roslibpy() -> Any:
    try:
        import roslibpy
    except ImportError:
        raise InputError(
            "the rosbridge backend needs roslibpy: pip install 'sawyer-grasp[robot]'"
        ) from None
    return roslibpy


def gripper_command(position: float, stamp: float) -> dict[str, Any]:
    """An IOComponentCommand setting the gripper's ``position_m`` (its ``args`` is a JSON
    string, as Intera's IO framework expects).

    >>> gripper_command(0.0, 12.5)["time"]
    {'secs': 12, 'nsecs': 500000000}
    """
    args = {"signals": {"position_m": {"format": {"type": "float"}, "data": [float(position)]}}}
    secs = int(stamp)
    return {
        "time": {"secs": secs, "nsecs": round((stamp - secs) * 1e9)},
        "op": "set",
        "args": json.dumps(args),
    }


def gripper_signals(msg: dict[str, Any]) -> dict[str, Any]:
    """Signal name to value from an ``IODeviceStatus`` message (each ``data`` is a JSON array
    string)."""
    out = {}
    for s in msg.get("signals", []):
        try:
            out[s["name"]] = json.loads(s["data"])[0]
        except (KeyError, ValueError, IndexError, TypeError):
            continue
    return out


class RosbridgeRobot:
    """:class:`hardware.replay.RobotPrimitives` over rosbridge.

    Parameters
    ----------
    host, port : str, int
        The rosbridge websocket (``roslaunch rosbridge_server rosbridge_websocket.launch``,
        port 9090).
    speed_ratio : float
        Published (latched) on ``set_speed_ratio`` before the first motion (nothing is sent
        before one: a dry run only listens).
    rate : float
        Joint commands per second while moving (Intera's SDK streams at 100 Hz).
    timeout : float
        Seconds to wait for the connection, the first joint state and each gripper motion.
    """

    def __init__(
        self,
        host: str,
        port: int,
        speed_ratio: float,
        rate: float = 100.0,
        timeout: float = 10.0,
    ) -> None:
        roslibpy = _roslibpy()
        self._lib = roslibpy
        self.rate, self.timeout = rate, timeout
        self.ros = roslibpy.Ros(host=host, port=port, transport="asyncio")
        try:
            self.ros.run(timeout=timeout)
        except Exception as exc:
            raise InputError(f"no rosbridge at ws://{host}:{port} ({exc})") from None
        self._lock = threading.Lock()
        self._joints: dict[str, float] = {}
        self._gripper: dict[str, Any] = {}
        self._topics: list[Any] = []
        self._subscribe(JOINT_STATES, self._on_joints)
        self._subscribe(GRIPPER_STATE, self._on_gripper)
        self._command = self._topic(JOINT_COMMAND, queue_size=1)
        self._gripper_command = self._topic(GRIPPER_COMMAND)
        self._speed_ratio: float | None = speed_ratio  # published before the first motion
        self._wait_for(lambda: len(self._joints) >= 7, "the arm's joint states")

    # ------------------------------------------------------------------ plumbing
    def _topic(self, spec: tuple[str, str], **kwargs: Any) -> Any:
        topic = self._lib.Topic(self.ros, spec[0], spec[1], **kwargs)
        self._topics.append(topic)
        return topic

    def _subscribe(self, spec: tuple[str, str], callback: Callable[[dict[str, Any]], None]) -> None:
        self._topic(spec).subscribe(callback)

    def _on_joints(self, msg: dict[str, Any]) -> None:
        with self._lock:
            self._joints.update(zip(msg.get("name", []), msg.get("position", []), strict=False))

    def _on_gripper(self, msg: dict[str, Any]) -> None:
        with self._lock:
            self._gripper.update(gripper_signals(msg))

    def _alive(self) -> None:
        if not self.ros.is_connected:
            raise ConnectionLost("the rosbridge websocket closed")

    def _wait_for(self, ready: Callable[[], bool], what: str) -> None:
        end = time.monotonic() + self.timeout
        while not ready():
            self._alive()
            if time.monotonic() > end:
                raise ConnectionLost(f"no {what} within {self.timeout:.0f} s")
            time.sleep(0.01)

    # ------------------------------------------------------------------ primitives
    def joint_positions(self) -> np.ndarray:
        """(7,) the arm's joint angles, rad, in ``right_j0..6`` order."""
        with self._lock:
            missing = [n for n in JOINT_NAMES if n not in self._joints]
            if missing:
                raise ConnectionLost(f"joint states lack {', '.join(missing)}")
            return np.array([self._joints[n] for n in JOINT_NAMES])

    def follow(self, waypoints: np.ndarray, duration: float) -> None:
        """Stream position commands through the waypoints in ``duration`` s, then until the arm
        is within 0.5 degrees of the last (or ``timeout`` s)."""
        if self._speed_ratio is not None:
            msg = self._lib.Message({"data": self._speed_ratio})
            self._topic(SPEED_RATIO, latch=True).publish(msg)
            self._speed_ratio = None
        start = self.joint_positions()
        path = np.vstack([start, np.asarray(waypoints, dtype=np.float64)])
        ticks = max(1, math.ceil(duration * self.rate))
        for k in range(1, ticks + 1):
            self._send(_interpolate(path, k / ticks))
            time.sleep(1.0 / self.rate)
        goal = path[-1]
        end = time.monotonic() + self.timeout
        while np.abs(self.joint_positions() - goal).max() > math.radians(0.5):
            if time.monotonic() > end:
                raise ConnectionLost("the arm did not reach its goal (collision or e-stop?)")
            self._send(goal)
            time.sleep(1.0 / self.rate)

    def _send(self, q: np.ndarray) -> None:
        self._alive()
        msg = {
            "header": {"frame_id": ""},
            "mode": 1,
            "names": list(JOINT_NAMES),
            "position": [float(v) for v in q],
            "velocity": [],
            "acceleration": [],
            "effort": [],
        }
        self._command.publish(self._lib.Message(msg))

    def gripper(self, close: bool) -> GripperReading:
        """Command the fingers closed (0 m) or open and wait for them to stop."""
        self._alive()
        target = 0.0 if close else GRIPPER_OPEN
        self._gripper_command.publish(self._lib.Message(gripper_command(target, time.time())))
        time.sleep(0.1)  # let is_moving rise
        self._wait_for(lambda: not self._gripper.get("is_moving", False), "gripper stop")
        with self._lock:
            g = dict(self._gripper)
        return GripperReading(
            float(g.get("position_response_m", math.nan)),
            bool(g.get("is_gripping", False)),
            float(g.get("force_response_n", math.nan)),
        )

    def wait(self, seconds: float) -> None:
        """Hold still (position mode keeps the last command)."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self._alive()
            time.sleep(0.01)

    def stop(self) -> None:
        """Stop streaming: the robot holds its pose 0.2 s after the last command."""

    def tag_readings(self, tag_id: int, count: int) -> list[np.ndarray]:
        """``count`` poses of marker ``tag_id`` from ``/ar_pose_marker`` (base frame)."""
        readings: list[np.ndarray] = []

        def on_markers(msg: dict[str, Any]) -> None:
            for m in msg.get("markers", []):
                if int(m.get("id", -1)) == tag_id and len(readings) < count:
                    pose = m["pose"]["pose"]
                    p, o = pose["position"], pose["orientation"]
                    readings.append(
                        pose_matrix([p["x"], p["y"], p["z"]], [o["x"], o["y"], o["z"], o["w"]])
                    )

        self._subscribe(AR_MARKERS, on_markers)
        self._wait_for(lambda: len(readings) >= count, f"{count} readings of AR tag {tag_id}")
        return readings

    def close(self) -> None:
        """Unsubscribe and close the websocket."""
        for t in self._topics:
            if t.is_subscribed:
                with contextlib.suppress(Exception):  # closing anyway
                    t.unsubscribe()
        with contextlib.suppress(Exception):  # already gone
            self.ros.close()


def _interpolate(path: np.ndarray, s: float) -> np.ndarray:
    """The point a fraction ``s`` (0-1) along the waypoint polyline, by waypoint count."""
    x = s * (len(path) - 1)
    i = min(int(x), len(path) - 2)
    return np.asarray(path[i] + (x - i) * (path[i + 1] - path[i]))


class RosbridgeBackend:
    """A :class:`hardware.replay.Backend` for the real Sawyer over rosbridge."""

    name = "rosbridge"

    def __init__(
        self,
        robot: RosbridgeRobot,
        tag: TagOffset,
        judge: Judge,
        closed_gap: float,
        readings: int = 10,
    ) -> None:
        self.robot, self.tag, self.judge = robot, tag, judge
        self.closed_gap, self.readings = closed_gap, readings

    def calibrate(self) -> Calibration:
        """The object from ``readings`` poses of its AR tag."""
        return calibrate(self.robot.tag_readings(self.tag.tag_id, self.readings), self.tag)

    def joint_positions(self) -> np.ndarray:
        """The arm's joint angles now."""
        return self.robot.joint_positions()

    def execute(self, plans: list[StepPlan], sequence: GraspSequence) -> AttemptOutcome:
        """Run the checked plan on the robot; the gripper and the operator judge it."""
        return execute_on_robot(self.robot, plans, self.judge, self.closed_gap)

    def stop(self) -> None:
        """Stop the arm."""
        self.robot.stop()

    def close(self) -> None:
        """Disconnect."""
        self.robot.close()
