"""The ``ros`` replay backend: a :class:`hardware.streaming.Transport` over intera_interface.

For a machine inside the lab's ROS workspace. Every ROS call goes through
:class:`hardware.ros_calls.RosCalls` (or any object with the same methods, as in the tests);
the tag is read through TF (``base -> ar_marker_<id>``), several times a tenth of a second
apart.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from hardware.calibration import ObjectNotSeen, pose_matrix
from hardware.replay import ConnectionLost
from robot_core.robot import JOINT_NAMES


class RosTransport:
    """Messages to the Sawyer through intera_interface (see :mod:`hardware.ros_calls`)."""

    def __init__(self, calls: Any) -> None:
        self.calls = calls

    @classmethod
    def connect(cls) -> RosTransport:
        """A transport on a new ROS node (inside a ROS workspace)."""
        from hardware.ros_calls import connect

        return cls(connect())

    def connected(self) -> bool:
        """The node is up."""
        return bool(self.calls.connected())

    def joints(self) -> dict[str, float]:
        """The arm's joint angles by name."""
        return dict(self.calls.joint_angles())

    def joint_state_age(self) -> float:
        """Seconds since the last ``/robot/joint_states``."""
        return float(self.calls.joint_state_age())

    def safety_state(self) -> dict[str, Any]:
        """Collision (``Limb.has_collided``), the robot's enabled / stopped / e-stop state and
        the cuff."""
        return dict(self.calls.safety_state())

    def send_joints(self, positions: list[float]) -> None:
        """One position command for ``right_j0..6``."""
        self.calls.set_joint_positions(dict(zip(JOINT_NAMES, positions, strict=True)))

    def set_speed_ratio(self, ratio: float) -> None:
        """Cap the joint speed."""
        self.calls.set_speed_ratio(ratio)

    def command_gripper(self, signals: dict[str, float | bool]) -> bool:
        """Set ``position_m`` or ``calibrate`` through intera_interface's Gripper (which
        republishes each command until it is acknowledged)."""
        if "calibrate" in signals:
            return bool(self.calls.calibrate_gripper())
        if "right_gripper_tip_object_kg" in signals:
            self.calls.set_payload(float(signals["right_gripper_tip_object_kg"]))
            return True
        self.calls.set_gripper(float(signals["position_m"]))
        return True

    def gripper_signals(self) -> dict[str, Any]:
        """The gripper's signals."""
        return dict(self.calls.gripper_signals())

    def tag_readings(self, tag_id: int, count: int, timeout: float) -> list[np.ndarray]:
        """``count`` distinct TF lookups of the tag (``Time(0)`` returns the latest transform
        again until a new one comes: a repeated stamp is not a new reading), 0.1 s apart."""
        readings: list[np.ndarray] = []
        stamps: set[tuple[int, int]] = set()
        end = time.monotonic() + timeout
        while len(readings) < count:
            if not self.connected():
                raise ConnectionLost("the ROS node shut down")
            if time.monotonic() > end:
                raise ObjectNotSeen(
                    f"saw AR tag {tag_id} {len(readings)} times in {timeout:.0f} s, needed {count}"
                )
            position, quaternion, stamp = self.calls.tag_pose(tag_id, timeout)
            if stamp not in stamps:
                stamps.add(stamp)
                readings.append(pose_matrix(position, quaternion))
            time.sleep(0.1)
        return readings

    def close(self) -> None:
        """Shut the node down."""
        self.calls.shutdown()
