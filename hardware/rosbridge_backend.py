"""The real Sawyer through a rosbridge websocket (``roslibpy``; no ROS install on this machine).

Interfaces (Intera 5.x; see the project's ROS interface notes):

- arm state: ``/robot/joint_states`` (``sensor_msgs/JointState``, mapped by joint name);
- arm motion: ``intera_core_msgs/JointCommand`` in position mode streamed on
  ``/robot/limb/right/joint_command`` at ``rate`` Hz (the robot holds its pose when commands
  stop for 0.2 s), through the checked waypoints in the planned time; the latched
  ``/robot/limb/right/set_speed_ratio`` caps the joint speed;
- gripper: ``intera_core_msgs/IOComponentCommand`` on ``/io/end_effector/right_gripper/command``
  setting ``position_m`` (the opening beyond closed: 0 closed, 0.041667 open) or ``calibrate``,
  republished every 0.1 s until its time is in the state's ``commands`` (the acknowledgement);
  state from ``/io/end_effector/right_gripper/state`` (``position_response_m``,
  ``is_gripping``, ``force_response_n``, ``is_moving``, ``is_calibrated``, ``has_error``;
  published on change);
- the object: ``/ar_pose_marker`` (``ar_track_alvar_msgs/AlvarMarkers``; launch ar_track_alvar
  with ``output_frame:=base`` so the poses are in the robot base frame: a marker in any other
  frame is refused, and a repeated stamp is the same reading, not a new one);
- safety: ``/robot/limb/right/collision_detection_state``, ``/robot/state`` (enabled, stopped,
  e-stop) and the cuff (``/io/robot/cuff/state``, ``right_cuff``), checked on every tick of a
  motion; the arrival time of the last joint state is the link's heartbeat.

The motion logic (streaming, settling, waiting for the gripper) is
:class:`hardware.streaming.StreamingRobot`'s; this module only moves messages.
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from hardware import intera
from hardware.calibration import ObjectNotSeen, pose_matrix
from hardware.replay import ConnectionLost
from robot_core.robot import JOINT_NAMES
from sawyer_grasp_common.errors import InputError

JOINT_COMMAND = ("/robot/limb/right/joint_command", "intera_core_msgs/JointCommand")
SPEED_RATIO = ("/robot/limb/right/set_speed_ratio", "std_msgs/Float64")
JOINT_STATES = ("/robot/joint_states", "sensor_msgs/JointState")
GRIPPER_COMMAND = ("/io/end_effector/right_gripper/command", "intera_core_msgs/IOComponentCommand")
GRIPPER_STATE = ("/io/end_effector/right_gripper/state", "intera_core_msgs/IODeviceStatus")
AR_MARKERS = ("/ar_pose_marker", "ar_track_alvar_msgs/AlvarMarkers")
COLLISION_STATE = (
    "/robot/limb/right/collision_detection_state",
    "intera_core_msgs/CollisionDetectionState",
)
ROBOT_STATE = ("/robot/state", "intera_core_msgs/RobotAssemblyState")
CUFF_STATE = ("/io/robot/cuff/state", "intera_core_msgs/IODeviceStatus")
#: The frame the tag poses must be in (ar_track_alvar's ``output_frame``).
BASE_FRAMES = ("base", "/base")


def _roslibpy() -> Any:
    try:
        import roslibpy
    except ImportError:
        raise InputError(
            "the rosbridge backend needs roslibpy: pip install 'sawyer-grasp[robot]'"
        ) from None
    return roslibpy


class RosbridgeTransport:
    """A :class:`hardware.streaming.Transport` through a rosbridge websocket.

    Parameters
    ----------
    host, port : str, int
        The rosbridge websocket (``roslaunch rosbridge_server rosbridge_websocket.launch``,
        port 9090).
    timeout : float
        Seconds to wait for the connection.
    """

    def __init__(self, host: str, port: int, timeout: float = 10.0) -> None:
        roslibpy = _roslibpy()
        self._lib = roslibpy
        self.ros = roslibpy.Ros(host=host, port=port, transport="asyncio")
        try:
            self.ros.run(timeout=timeout)
        except Exception as exc:
            raise InputError(f"no rosbridge at ws://{host}:{port} ({exc})") from None
        self._lock = threading.Lock()
        self._joints: dict[str, float] = {}
        self._gripper: dict[str, Any] = {}
        self._acks: list[dict[str, Any]] = []
        self._joints_at = -math.inf
        self._safety: dict[str, Any] = {}
        self._topics: list[Any] = []
        self._subscribe(JOINT_STATES, self._on_joints)
        self._subscribe(GRIPPER_STATE, self._on_gripper)
        self._subscribe(COLLISION_STATE, self._on_collision)
        self._subscribe(ROBOT_STATE, self._on_robot_state)
        self._subscribe(CUFF_STATE, self._on_cuff)
        self._command = self._topic(JOINT_COMMAND, queue_size=1)
        self._gripper_command = self._topic(GRIPPER_COMMAND)

    def _topic(self, spec: tuple[str, str], **kwargs: Any) -> Any:
        topic = self._lib.Topic(self.ros, spec[0], spec[1], **kwargs)
        self._topics.append(topic)
        return topic

    def _subscribe(self, spec: tuple[str, str], callback: Callable[[dict[str, Any]], None]) -> None:
        self._topic(spec).subscribe(callback)

    def _on_joints(self, msg: dict[str, Any]) -> None:
        with self._lock:
            self._joints.update(zip(msg.get("name", []), msg.get("position", []), strict=False))
            self._joints_at = time.monotonic()

    def _on_collision(self, msg: dict[str, Any]) -> None:
        with self._lock:
            self._safety["collision"] = bool(msg.get("collision_state"))

    def _on_robot_state(self, msg: dict[str, Any]) -> None:
        with self._lock:
            for key in ("enabled", "stopped", "estop_button"):
                if key in msg:
                    self._safety[key] = msg[key]

    def _on_cuff(self, msg: dict[str, Any]) -> None:
        with self._lock:
            self._safety["cuff"] = bool(intera.status_signals(msg).get("right_cuff"))

    def _on_gripper(self, msg: dict[str, Any]) -> None:
        with self._lock:
            self._gripper.update(intera.status_signals(msg))
            self._acks = list(msg.get("commands", []))

    def connected(self) -> bool:
        """Whether the websocket is open."""
        return bool(self.ros.is_connected)

    def alive(self) -> bool:
        """The websocket open and a joint state within the last
        :data:`hardware.intera.STALE_JOINT_STATES` s (once one has come)."""
        with self._lock:
            heard = self._joints_at
        fresh = heard == -math.inf or time.monotonic() - heard <= intera.STALE_JOINT_STATES
        return self.connected() and fresh

    def joints(self) -> dict[str, float]:
        """The latest ``/robot/joint_states`` by name."""
        with self._lock:
            return dict(self._joints)

    def joint_state_age(self) -> float:
        """Seconds since the last ``/robot/joint_states`` arrived."""
        with self._lock:
            return time.monotonic() - self._joints_at

    def safety_state(self) -> dict[str, Any]:
        """The latest collision, robot-state and cuff signals."""
        with self._lock:
            return dict(self._safety)

    def send_joints(self, positions: list[float]) -> None:
        """One ``JointCommand`` in position mode (never queued while the socket is down: a
        stale motion command must not be flushed on a reconnect)."""
        if not self.connected():
            raise ConnectionLost("the rosbridge websocket closed")
        msg = {
            "header": {"frame_id": ""},
            "mode": 1,
            "names": list(JOINT_NAMES),
            "position": positions,
            "velocity": [],
            "acceleration": [],
            "effort": [],
        }
        self._command.publish(self._lib.Message(msg))

    def set_speed_ratio(self, ratio: float) -> None:
        """The latched ``set_speed_ratio``."""
        self._topic(SPEED_RATIO, latch=True).publish(self._lib.Message({"data": ratio}))

    def command_gripper(self, signals: dict[str, float | bool]) -> bool:
        """Set gripper signals, republished until the gripper acknowledges the command's time
        (:func:`hardware.intera.publish_until_acked`)."""
        msg = intera.set_signals(signals, time.time())

        def acked() -> bool:
            with self._lock:
                return any(intera.same_time(a, msg["time"]) for a in self._acks)

        return intera.publish_until_acked(
            lambda: self._gripper_command.publish(self._lib.Message(msg)),
            acked,
            self.alive,
            time.monotonic,
            time.sleep,
        )

    def gripper_signals(self) -> dict[str, Any]:
        """The latest gripper signals."""
        with self._lock:
            return dict(self._gripper)

    def tag_readings(self, tag_id: int, count: int, timeout: float) -> list[np.ndarray]:
        """``count`` poses of marker ``tag_id`` from ``/ar_pose_marker`` (base frame)."""
        readings: list[np.ndarray] = []
        stamps: set[tuple[int, int]] = set()
        wrong: list[str] = []

        def on_markers(msg: dict[str, Any]) -> None:
            for m in msg.get("markers", []):
                if int(m.get("id", -1)) != tag_id or len(readings) >= count:
                    continue
                header = m.get("header", {})
                frame = header.get("frame_id", "")
                if frame not in BASE_FRAMES:
                    wrong.append(frame)
                    continue
                stamp = header.get("stamp", {})
                key = (int(stamp.get("secs", 0)), int(stamp.get("nsecs", 0)))
                if key in stamps and key != (0, 0):
                    continue  # the same reading again
                stamps.add(key)
                pose = m["pose"]["pose"]
                p, o = pose["position"], pose["orientation"]
                readings.append(
                    pose_matrix([p["x"], p["y"], p["z"]], [o["x"], o["y"], o["z"], o["w"]])
                )

        self._subscribe(AR_MARKERS, on_markers)
        end = time.monotonic() + timeout
        while len(readings) < count:
            if wrong:
                raise InputError(
                    f"AR tag {tag_id} is reported in frame {wrong[0]!r}, not the robot's base: "
                    "launch ar_track_alvar with output_frame:=base"
                )
            if not self.alive():
                raise ConnectionLost("the rosbridge link is dead (closed, or no joint states)")
            if time.monotonic() > end:
                raise ObjectNotSeen(
                    f"saw AR tag {tag_id} {len(readings)} times in {timeout:.0f} s, needed "
                    f"{count}: is it in the camera's view, and ar_track_alvar running with "
                    "output_frame base?"
                )
            time.sleep(0.01)
        return readings

    def close(self) -> None:
        """Unsubscribe and close the websocket."""
        for t in self._topics:
            if t.is_subscribed:
                with contextlib.suppress(Exception):  # closing anyway
                    t.unsubscribe()
        with contextlib.suppress(Exception):  # already gone
            self.ros.close()
