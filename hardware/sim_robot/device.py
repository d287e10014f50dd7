"""The simulated Sawyer behind ``sawyer-grasp sim-robot``: the PyBullet robot and its object,
stepped one physics step at a time and driven as Intera drives the real arm.

The arm follows position-mode ``JointCommand`` streams: a reference moves toward the last
command at the latched speed ratio of the joint velocity limits, and the arm's motors track the
reference. When no command came for 0.2 s the arm holds where it is (Intera's command timeout).
A moving link pushing the table or an obstacle harder than ``collision_force`` is a collision:
``collision_detection_state`` turns true and the arm holds still for ``collision_pause`` s,
ignoring commands (the documented behaviour of Rethink's arms), then follows again. The
software e-stop (``/robot/set_super_stop``) stops and disables the robot (``/robot/state``:
``stopped``, not ``enabled``; the arm held where it is and commands ignored) until
``/robot/set_super_reset`` and ``/robot/set_super_enable``. The gripper
is :class:`hardware.sim_robot.gripper.GripperIO` over the simulated fingers. The object's AR
tag is reported where the tag file puts it on the object, with reading noise, while the object
is on the table.
"""

from __future__ import annotations

import math
import queue
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from hardware import intera
from hardware.calibration import TagOffset
from hardware.sim_backend import noisy_readings, on_table
from hardware.sim_robot.gripper import GripperIO
from robot_core.robot import JOINT_NAMES, MAX_VELOCITY
from sawyer_grasp_common.errors import InputError, check_numbers

JOINT_STATES = "/robot/joint_states"
GRIPPER_STATE = "/io/end_effector/right_gripper/state"
AR_MARKERS = "/ar_pose_marker"
COLLISION_STATE = "/robot/limb/right/collision_detection_state"
ROBOT_STATE = "/robot/state"
SUPER_STOP = "/robot/set_super_stop"
SUPER_RESET = "/robot/set_super_reset"
SUPER_ENABLE = "/robot/set_super_enable"
JOINT_COMMAND = "/robot/limb/right/joint_command"
SPEED_RATIO = "/robot/limb/right/set_speed_ratio"
GRIPPER_COMMAND = "/io/end_effector/right_gripper/command"
#: Topics the simulated robot publishes, with their message types.
PUBLISHED = {
    JOINT_STATES: "sensor_msgs/JointState",
    GRIPPER_STATE: "intera_core_msgs/IODeviceStatus",
    AR_MARKERS: "ar_track_alvar_msgs/AlvarMarkers",
    COLLISION_STATE: "intera_core_msgs/CollisionDetectionState",
    ROBOT_STATE: "intera_core_msgs/RobotAssemblyState",
}


@dataclass(frozen=True)
class SimRobotConfig:
    """How the simulated robot behaves.

    Attributes
    ----------
    tag_noise : float
        Standard deviation of each AR-tag reading, m per axis (and the same in radians).
    marker_rate : float
        AR-tag readings per second (ar_track_alvar's ``max_frequency`` default is 8).
    joint_state_rate : float
        ``/robot/joint_states`` (and the collision and robot states) per second (Intera's
        100).
    speed_ratio : float
        Joint speed ratio until one is latched (Intera's default 0.3).
    collision_force : float
        Normal force of a moving link on the table or an obstacle that counts as a collision, N.
    collision_pause : float
        How long the arm holds still after a collision, s.
    calibrated : bool
        The gripper starts calibrated (False: as after power-up, it must be calibrated first).
    max_lag : float
        When the physics falls further behind the wall clock than this (s), the lag is dropped
        instead of caught up.
    """

    tag_noise: float = 0.001
    marker_rate: float = 8.0
    joint_state_rate: float = 100.0
    speed_ratio: float = 0.3
    collision_force: float = 30.0
    collision_pause: float = 2.0
    calibrated: bool = True
    max_lag: float = 0.25

    def __post_init__(self) -> None:
        check_numbers(
            self,
            positive=(
                "marker_rate",
                "joint_state_rate",
                "speed_ratio",
                "collision_force",
                "max_lag",
            ),
            nonnegative=("tag_noise", "collision_pause"),
        )


@dataclass(frozen=True)
class Box:
    """A static box obstacle on the table: centre and full size, m, robot base frame."""

    center: tuple[float, float, float]
    size: tuple[float, float, float]

    @classmethod
    def parse(cls, text: str) -> Box:
        """``"X,Y,Z,SX,SY,SZ"`` (m)."""
        try:
            v = [float(x) for x in text.split(",")]
        except ValueError:
            v = []
        if len(v) != 6 or not all(math.isfinite(x) for x in v) or min(v[3:]) <= 0:
            raise InputError(
                f"an obstacle is X,Y,Z,SX,SY,SZ (centre and size in m, sizes > 0), got {text!r}"
            )
        return cls((v[0], v[1], v[2]), (v[3], v[4], v[5]))


class SimulatedSawyer:
    """The robot, its gripper, the object and the tag, one physics step at a time.

    Commands (:meth:`joint_command`, :meth:`speed_ratio_command`, :meth:`gripper_command`) may
    come from another thread; :meth:`advance` runs the physics (in one thread) and returns the
    messages that are due.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        The object; it rests where the simulator puts it.
    tag : TagOffset
        The object's tag file: the marker ``tag_id`` is reported at the object's pose times
        the inverse of ``T_tag_obj``.
    config : SimRobotConfig
    rng : numpy.random.Generator
        Tag-reading noise.
    obstacles : sequence of Box
    """

    def __init__(
        self,
        mesh: Any,
        tag: TagOffset,
        config: SimRobotConfig,
        rng: np.random.Generator,
        obstacles: Sequence[Box] = (),
    ) -> None:
        from sawyer_grasp_env.sim import GraspSimulator, SimConfig

        self.cfg, self.tag, self.rng = config, tag, rng
        self.sim = GraspSimulator(mesh, SimConfig(), visuals=False)
        self.dt = self.sim.cfg.time_step
        self.obstacles = [self._add_box(b) for b in obstacles]
        self.gripper = GripperIO(calibrated=config.calibrated)
        self.t = 0.0
        q = self.sim.arm_positions()
        self._q_cmd, self._q_ref = q.copy(), q.copy()
        self._last_command = -math.inf
        self._holding_still = True
        self._speed_ratio = config.speed_ratio
        self._collided_until = -math.inf
        self.stopped, self.enabled = False, True
        self._pending: queue.SimpleQueue[tuple[str, Any]] = queue.SimpleQueue()
        self._next_joints = 0.0
        self._next_marker = 0.0
        self._steps = 0

    def _add_box(self, box: Box) -> int:
        c = self.sim.client
        half = [s / 2 for s in box.size]
        shape = c.createCollisionShape(c.GEOM_BOX, halfExtents=half)
        return int(c.createMultiBody(0, shape, -1, list(box.center)))

    # ------------------------------------------------------------------ commands
    def joint_command(self, msg: dict[str, Any]) -> None:
        """A ``JointCommand``: position mode (1) only; joints matched by name."""
        if int(msg.get("mode", 0)) != 1:
            return
        named = dict(zip(msg.get("names", []), msg.get("position", []), strict=False))
        self._pending.put(("joints", named))

    def speed_ratio_command(self, msg: dict[str, Any]) -> None:
        """The latched ``set_speed_ratio`` (clipped to [0, 1], as Intera does)."""
        self._pending.put(("speed", float(msg.get("data", self.cfg.speed_ratio))))

    def gripper_command(self, msg: dict[str, Any]) -> None:
        """An ``IOComponentCommand`` for the gripper."""
        self._pending.put(("gripper", msg))

    def robot_command(self, topic: str, msg: dict[str, Any]) -> None:
        """``set_super_stop`` (the software e-stop), ``set_super_reset``, ``set_super_enable``."""
        self._pending.put((topic, msg))

    # ------------------------------------------------------------------ physics
    def advance(self) -> list[tuple[str, dict[str, Any]]]:
        """One physics step; the messages due after it, as (topic, message)."""
        self._take_commands()
        self._arm_step()
        self.sim.drive(self._q_ref, self.gripper.finger_target())
        self.sim.step()
        self._steps += 1
        self.t = self._steps * self.dt
        positions, velocities, forces = self.sim.finger_states()
        self.gripper.observe(
            float(positions.sum()), float(velocities.sum()), float(np.mean(forces)), self.t
        )
        if self._steps % 4 == 0:
            self._watch_collisions()
        return self._due()

    def _take_commands(self) -> None:
        while True:
            try:
                kind, value = self._pending.get_nowait()
            except queue.Empty:
                return
            if kind == "speed":
                self._speed_ratio = min(max(value, 0.0), 1.0)
            elif kind == "gripper":
                self.gripper.command(value, self.t)
            elif kind == SUPER_STOP:
                self.stopped, self.enabled = True, False
                self._hold_here()
            elif kind == SUPER_RESET:
                self.stopped = False
            elif kind == SUPER_ENABLE:
                self.enabled = bool(value.get("data")) and not self.stopped
            elif self.t >= self._collided_until and self.enabled:
                for k, name in enumerate(JOINT_NAMES):
                    if name in value:
                        self._q_cmd[k] = float(value[name])
                self._last_command, self._holding_still = self.t, False

    def _arm_step(self) -> None:
        if not self._holding_still and self.t - self._last_command > intera.COMMAND_TIMEOUT:
            self._hold_here()  # no command for 0.2 s: hold the joint angles it is at
        step = self._speed_ratio * MAX_VELOCITY * self.dt
        self._q_ref += np.clip(self._q_cmd - self._q_ref, -step, step)

    def _hold_here(self) -> None:
        q = self.sim.arm_positions()
        self._q_cmd, self._q_ref = q.copy(), q.copy()
        self._holding_still = True

    def _watch_collisions(self) -> None:
        if self.t < self._collided_until:
            return
        bodies = [self.sim.ids.table, *self.obstacles]
        if max(self.sim.push_force(b) for b in bodies) > self.cfg.collision_force:
            self._collided_until = self.t + self.cfg.collision_pause
            self._hold_here()

    @property
    def collided(self) -> bool:
        """Whether the arm is in its pause after a collision."""
        return self.t < self._collided_until

    def _due(self) -> list[tuple[str, dict[str, Any]]]:
        out = []
        if self.t >= self._next_joints:
            self._next_joints += 1.0 / self.cfg.joint_state_rate
            out.append((JOINT_STATES, self._joint_states()))
            out.append((COLLISION_STATE, {"header": _header(), "collision_state": self.collided}))
            out.append((ROBOT_STATE, self._robot_state()))
        state = self.gripper.due(self.t)
        if state is not None:
            out.append((GRIPPER_STATE, state))
        if self.t >= self._next_marker:
            self._next_marker += 1.0 / self.cfg.marker_rate
            out.append((AR_MARKERS, self._markers()))
        return out

    def _robot_state(self) -> dict[str, Any]:
        """``intera_core_msgs/RobotAssemblyState``."""
        return {
            "homed": True,
            "ready": self.enabled,
            "enabled": self.enabled,
            "stopped": self.stopped,
            "error": False,
            "lowVoltage": False,
            # a software stop: ESTOP_BUTTON_UNKNOWN (asserted by a non-user source) and
            # ESTOP_SOURCE_UNKNOWN; running: ESTOP_BUTTON_UNPRESSED, ESTOP_SOURCE_NONE
            "estop_button": 2 if self.stopped else 0,
            "estop_source": 2 if self.stopped else 0,
        }

    def _joint_states(self) -> dict[str, Any]:
        states = self.sim.client.getJointStates(self.sim.ids.robot, self.sim.ids.arm)
        return {
            "header": _header(),
            "name": [*JOINT_NAMES, "head_pan"],
            "position": [float(s[0]) for s in states] + [0.0],
            "velocity": [float(s[1]) for s in states] + [0.0],
            "effort": [float(s[3]) for s in states] + [0.0],
        }

    def _markers(self) -> dict[str, Any]:
        T_obj = self.sim.object_pose()
        markers = []
        if on_table(T_obj, self.sim.cfg.table_height):
            T_tag = T_obj @ np.linalg.inv(self.tag.T_tag_obj)
            [reading] = noisy_readings(T_tag, 1, self.cfg.tag_noise, self.rng)
            x, y, z, w = Rotation.from_matrix(reading[:3, :3]).as_quat()
            p = reading[:3, 3]
            pose = {
                "position": {"x": float(p[0]), "y": float(p[1]), "z": float(p[2])},
                "orientation": {"x": float(x), "y": float(y), "z": float(z), "w": float(w)},
            }
            markers.append(
                {
                    "header": _header("base"),
                    "id": self.tag.tag_id,
                    "confidence": 0,
                    "pose": {"header": {"frame_id": ""}, "pose": pose},
                }
            )
        return {"header": _header("base"), "markers": markers}

    def object_pose(self) -> np.ndarray:
        """(4, 4) the object's true pose, robot base frame."""
        return self.sim.object_pose()

    def close(self) -> None:
        """Disconnect the physics."""
        self.sim.close()


def _header(frame: str = "") -> dict[str, Any]:
    return {"stamp": intera.command_time(time.time()), "frame_id": frame}
