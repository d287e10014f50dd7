"""Every ROS call of the ``ros`` replay backend, in one thin module (inside a ROS workspace).

Only this module imports rospy, intera_interface, tf2_ros and moveit_commander (lazily, with an
install hint when they are missing); :class:`hardware.ros_backend.RosTransport` holds the logic
and is tested with a stand-in for :class:`RosCalls`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sawyer_grasp_common.errors import InputError


def connect() -> RosCalls:
    """Start a ROS node and the Intera limb, gripper and TF listener.

    Raises
    ------
    InputError
        Outside a ROS workspace (no rospy or intera_interface).
    """
    try:
        import intera_interface
        import rospy
        import tf2_ros
    except ImportError:
        raise InputError(
            "the ros backend runs inside a ROS workspace with rospy and intera_interface "
            "(source the workspace's devel/setup.bash); from any other machine use --backend "
            "rosbridge"
        ) from None
    rospy.init_node("sawyer_grasp_replay", anonymous=True, disable_signals=True)
    limb = intera_interface.Limb("right")
    gripper = intera_interface.Gripper("right_gripper")
    enable = intera_interface.RobotEnable()
    cuff = intera_interface.Cuff()
    tf_buffer = tf2_ros.Buffer()
    listener = tf2_ros.TransformListener(tf_buffer)
    calls = RosCalls(rospy, limb, gripper, tf_buffer, listener, enable, cuff)
    from sensor_msgs.msg import JointState

    calls.heartbeat = rospy.Subscriber("/robot/joint_states", JointState, calls.on_joint_states)
    return calls


class RosCalls:
    """The calls themselves (intera_interface.Limb / Gripper, tf2, MoveIt's planning scene)."""

    def __init__(
        self,
        rospy: Any,
        limb: Any,
        gripper: Any,
        tf_buffer: Any,
        listener: Any,
        enable: Any = None,
        cuff: Any = None,
    ):
        import time

        self.rospy, self.limb, self.gripper, self.tf = rospy, limb, gripper, tf_buffer
        self._listener = listener  # kept alive: it fills the buffer
        self.enable, self.cuff = enable, cuff
        self._clock = time.monotonic
        self._joints_at = self._clock()
        self.heartbeat: Any = None

    def on_joint_states(self, msg: Any) -> None:
        """Each ``/robot/joint_states``: the link's heartbeat."""
        self._joints_at = self._clock()

    def joint_state_age(self) -> float:
        """Seconds since the last joint state."""
        return self._clock() - self._joints_at

    def safety_state(self) -> dict[str, Any]:
        """``Limb.has_collided``, ``RobotEnable.state()`` and the cuff's squeeze."""
        out: dict[str, Any] = {"collision": bool(self.limb.has_collided())}
        if self.enable is not None:
            state = self.enable.state()
            out.update(
                enabled=bool(state.enabled),
                stopped=bool(state.stopped),
                estop_button=int(state.estop_button),
            )
        if self.cuff is not None:
            out["cuff"] = bool(self.cuff.cuff_button())
        return out

    def connected(self) -> bool:
        """The node is up."""
        return not self.rospy.is_shutdown()

    def joint_angles(self) -> dict[str, float]:
        """``Limb.joint_angles()``."""
        return dict(self.limb.joint_angles())

    def set_joint_positions(self, positions: dict[str, float]) -> None:
        """One position-mode command (``Limb.set_joint_positions``)."""
        self.limb.set_joint_positions(positions)

    def set_speed_ratio(self, ratio: float) -> None:
        """``Limb.set_joint_position_speed``."""
        self.limb.set_joint_position_speed(ratio)

    def set_gripper(self, position: float) -> None:
        """``Gripper.set_position`` (m beyond closed)."""
        self.gripper.set_position(position)

    def set_payload(self, kg: float) -> None:
        """``Gripper.set_object_weight`` (kg at the tip)."""
        self.gripper.set_object_weight(kg)

    def calibrate_gripper(self) -> bool:
        """``Gripper.calibrate`` (waits up to 5 s for ``is_calibrated``)."""
        return bool(self.gripper.calibrate())

    def gripper_signals(self) -> dict[str, Any]:
        """The gripper's state through intera_interface."""
        g = self.gripper
        return {
            "position_response_m": g.get_position(),
            "is_gripping": g.is_gripping(),
            "is_moving": g.is_moving(),
            "force_response_n": g.get_force(),
            "is_calibrated": g.is_calibrated(),
            "has_error": g.has_error(),
        }

    def tag_pose(
        self, tag_id: int, timeout: float
    ) -> tuple[list[float], list[float], tuple[int, int]]:
        """The latest ``base -> ar_marker_<id>`` transform: position, quaternion (x, y, z, w)
        and its stamp (secs, nsecs)."""
        stamped = self.tf.lookup_transform(
            "base", f"ar_marker_{tag_id}", self.rospy.Time(0), self.rospy.Duration(timeout)
        )
        t, stamp = stamped.transform, stamped.header.stamp
        p, q = t.translation, t.rotation
        return [p.x, p.y, p.z], [q.x, q.y, q.z, q.w], (int(stamp.secs), int(stamp.nsecs))

    def add_scene(
        self, table_z: float, mesh_path: str, scale: float, T_base_obj: np.ndarray
    ) -> None:
        """The table (a box under ``table_z``) and the object's mesh in MoveIt's planning scene,
        so RViz and any MoveIt motion see them."""
        import moveit_commander
        from geometry_msgs.msg import PoseStamped
        from scipy.spatial.transform import Rotation

        try:  # Melodic and Noetic: wait for the scene to take each object
            scene = moveit_commander.PlanningSceneInterface(synchronous=True)
        except TypeError:  # Kinetic: asynchronous only
            scene = moveit_commander.PlanningSceneInterface()
        table = PoseStamped()
        table.header.frame_id = "base"
        table.pose.position.x, table.pose.position.z = 0.75, table_z - 0.05
        table.pose.orientation.w = 1.0
        scene.add_box("table", table, size=(1.2, 1.6, 0.1))
        obj = PoseStamped()
        obj.header.frame_id = "base"
        (obj.pose.position.x, obj.pose.position.y, obj.pose.position.z) = T_base_obj[:3, 3]
        x, y, z, w = Rotation.from_matrix(T_base_obj[:3, :3]).as_quat()
        obj.pose.orientation.x, obj.pose.orientation.y = x, y
        obj.pose.orientation.z, obj.pose.orientation.w = z, w
        scene.add_mesh("object", obj, mesh_path, size=(scale, scale, scale))

    def sleep(self, seconds: float) -> None:
        """``rospy.sleep``."""
        self.rospy.sleep(seconds)

    def shutdown(self) -> None:
        """Stop the node."""
        self.rospy.signal_shutdown("sawyer-grasp replay finished")
