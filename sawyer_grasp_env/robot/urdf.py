"""A Sawyer + Rethink electric gripper URDF, written from the published kinematics.

Joint origins, axes, limits and link masses are those of Rethink Robotics' sawyer_description
(see the project's reference notes); collision shapes are capsules and boxes that follow the link
envelopes; inertias are those of solid cylinders of the link's mass and envelope. The gripper has
two prismatic fingers with soft pads, in one of four finger slots.

``python -m sawyer_grasp_env.robot.urdf > sawyer.urdf`` prints the default robot.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from analytic_planner.gripper import GripperSpec
from robot_core import robot
from robot_core.robot import (
    ARM_JOINTS,
    GRIPPER_BASE_OFFSET,
    HAND_XYZ_RPY,
    LINK_RADIUS,
    NEUTRAL,
    SHIPPING,
)

PI = math.pi
__all__ = ["ARM_JOINTS", "HAND_XYZ_RPY", "NEUTRAL", "SHIPPING", "GripperGeometry", "sawyer_urdf"]

LINK_MASS = {
    "right_arm_base_link": 2.0687,
    "right_l0": 5.3213,
    "right_l1": 4.505,
    "right_l2": 1.745,
    "right_l3": 2.5097,
    "right_l4": 1.1136,
    "right_l5": 1.5625,
    "right_l6": 0.3292,
}
#: Travel of each finger, m (the default gripper's; see GripperSpec.finger_stroke)
FINGER_STROKE = GripperSpec().finger_stroke


@dataclass(frozen=True)
class GripperGeometry:
    """Rethink electric gripper as built into the URDF (metres, kilograms).

    Attributes
    ----------
    base_offset : float
        right_hand to gripper base along z.
    mass : float
        Whole end effector.
    finger_mass : float
        Each finger with its pad.
    finger_effort : float
        Force limit of each finger (N).
    shape : GripperSpec
        Finger slot and stroke, pad, finger, body and plate dimensions and the base-to-tip
        distance: the same description the planner's width limits and collision checks use, so
        the two never disagree.
    """

    base_offset: float = GRIPPER_BASE_OFFSET
    mass: float = 0.47
    finger_mass: float = 0.02
    finger_effort: float = 20.0
    shape: GripperSpec = field(default_factory=GripperSpec)

    @property
    def tip_offset(self) -> float:
        """Gripper base to the tip frame (right_gripper_tip) along z (m)."""
        return self.shape.tip_to_base

    @property
    def pad_size(self) -> tuple[float, float, float]:
        """Pad box (x, y thickness, z length), m."""
        return self.shape.pad_size

    @property
    def finger_size(self) -> tuple[float, float, float]:
        """Finger box (x, y thickness, z length), m."""
        return self.shape.finger_size

    @property
    def pad_tip(self) -> float:
        """How far the pads reach past the tip frame, m."""
        return self.shape.pad_tip

    @property
    def body_radius(self) -> float:
        """Gripper body cylinder radius, m."""
        return self.shape.body_radius

    @property
    def body_length(self) -> float:
        """Gripper body cylinder length, m."""
        return self.shape.body_length

    @property
    def plate_radius(self) -> float:
        """Connector plate radius, m."""
        return self.shape.plate_radius

    @property
    def min_gap(self) -> float:
        """Inner-pad gap with the fingers closed (m)."""
        return self.shape.closed_gap

    @property
    def max_gap(self) -> float:
        """Inner-pad gap with the fingers open (m)."""
        return self.shape.open_gap

    @property
    def finger_stroke(self) -> float:
        """Travel of each finger, m."""
        return self.shape.finger_stroke


Vec = Sequence[float] | np.ndarray


def _fmt(values: Vec) -> str:
    return " ".join(f"{float(v):.12g}" for v in values)


def _origin(parent: ET.Element, xyz: Vec, rpy: Vec = (0, 0, 0)) -> None:
    ET.SubElement(parent, "origin", xyz=_fmt(xyz), rpy=_fmt(rpy))


def _inertial(link: ET.Element, mass: float, inertia: Vec, xyz: Vec) -> None:
    node = ET.SubElement(link, "inertial")
    _origin(node, xyz)
    ET.SubElement(node, "mass", value=f"{mass:.12g}")
    ixx, iyy, izz = inertia
    ET.SubElement(
        node,
        "inertia",
        ixx=f"{ixx:.6g}",
        ixy="0",
        ixz="0",
        iyy=f"{iyy:.6g}",
        iyz="0",
        izz=f"{izz:.6g}",
    )


def _cylinder_inertia(mass: float, radius: float, length: float) -> tuple[float, float, float]:
    side = mass * (3 * radius**2 + length**2) / 12
    return side, side, mass * radius**2 / 2


def _box_inertia(mass: float, size: Sequence[float]) -> tuple[float, float, float]:
    x, y, z = size
    return mass * (y * y + z * z) / 12, mass * (x * x + z * z) / 12, mass * (x * x + y * y) / 12


def _shape(
    link: ET.Element,
    kind: str,
    attrs: dict[str, str],
    xyz: Vec,
    rpy: Vec = (0, 0, 0),
    material: str = "grey",
) -> None:
    """The same geometry as visual and collision."""
    for tag in ("visual", "collision"):
        node = ET.SubElement(link, tag)
        _origin(node, xyz, rpy)
        ET.SubElement(ET.SubElement(node, "geometry"), kind, attrs)
        if tag == "visual":
            ET.SubElement(node, "material", name=material)


def _capsule_to(link: ET.Element, end: np.ndarray, radius: float, material: str) -> None:
    """Capsule from the link origin to ``end`` (link frame), the envelope of the link."""
    length = float(np.linalg.norm(end))
    axis = end / length
    pitch = math.atan2(math.hypot(axis[0], axis[1]), axis[2])
    yaw = math.atan2(axis[1], axis[0])
    attrs = {"radius": f"{radius}", "length": f"{length:.12g}"}
    _shape(link, "capsule", attrs, end / 2, (0.0, pitch, yaw), material)


def _joint(
    robot: ET.Element,
    name: str,
    kind: str,
    parent: str,
    child: str,
    xyz: Sequence[float],
    rpy: Sequence[float] = (0, 0, 0),
) -> ET.Element:
    joint = ET.SubElement(robot, "joint", name=name, type=kind)
    ET.SubElement(joint, "parent", link=parent)
    ET.SubElement(joint, "child", link=child)
    _origin(joint, xyz, rpy)
    return joint


def _frame_link(robot: ET.Element, name: str) -> None:
    _inertial(ET.SubElement(robot, "link", name=name), 1e-3, (1e-6, 1e-6, 1e-6), (0, 0, 0))


def sawyer_urdf(gripper: GripperGeometry | None = None) -> str:
    """URDF text of the Sawyer on a pedestal with the electric gripper.

    Links of interest: ``right_hand``, ``right_gripper_base``, ``right_gripper_l_finger``,
    ``right_gripper_r_finger`` (prismatic joints ``right_gripper_l_finger_joint`` and
    ``..._r_finger_joint``, 0 = closed, ``FINGER_STROKE`` = open), ``right_gripper_tip``.
    """
    g = gripper or GripperGeometry()
    robot = ET.Element("robot", name="sawyer")
    for name, rgba in (
        ("grey", "0.55 0.55 0.58 1"),
        ("red", "0.75 0.12 0.1 1"),
        ("dark", "0.15 0.15 0.15 1"),
    ):
        ET.SubElement(ET.SubElement(robot, "material", name=name), "color", rgba=rgba)
    _add_arm(robot)
    _add_gripper(robot, g)
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode")


def _add_arm(robot: ET.Element) -> None:
    height = 0.9
    pedestal = ET.SubElement(robot, "link", name="pedestal")
    _inertial(pedestal, 60.864, _cylinder_inertia(60.864, 0.15, height), (0, 0, -height / 2))
    _shape(
        pedestal,
        "cylinder",
        {"radius": "0.15", "length": f"{height}"},
        (0, 0, -height / 2),
        material="dark",
    )
    _joint(robot, "pedestal_fixed", "fixed", "pedestal", "right_arm_base_link", (0, 0, 0))
    ends = {j[1]: np.asarray(j[3], dtype=float) for j in ARM_JOINTS}
    ends["right_l6"] = np.asarray(HAND_XYZ_RPY[0])
    for name, mass in LINK_MASS.items():
        link = ET.SubElement(robot, "link", name=name)
        end, radius = ends[name], LINK_RADIUS[name]
        length = float(np.linalg.norm(end))
        _inertial(link, mass, _cylinder_inertia(mass, radius, length), end / 2)
        _capsule_to(
            link, end, radius, "red" if name in ("right_l1", "right_l3", "right_l5") else "grey"
        )
    for name, parent, child, xyz, rpy, lo, hi, vel, eff in ARM_JOINTS:
        joint = _joint(robot, name, "revolute", parent, child, xyz, rpy)
        ET.SubElement(joint, "axis", xyz="0 0 1")
        ET.SubElement(
            joint, "limit", lower=f"{lo}", upper=f"{hi}", velocity=f"{vel}", effort=f"{eff}"
        )
        ET.SubElement(joint, "dynamics", damping="0.5", friction="0.0")
    _frame_link(robot, "right_hand")
    _joint(robot, "right_hand", "fixed", "right_l6", "right_hand", *HAND_XYZ_RPY)


def _add_gripper(robot: ET.Element, g: GripperGeometry) -> None:
    base = ET.SubElement(robot, "link", name="right_gripper_base")
    body_mass = g.mass - 2 * g.finger_mass
    _inertial(
        base,
        body_mass,
        _cylinder_inertia(body_mass, g.body_radius, g.body_length),
        (0, 0, g.body_length / 2),
    )
    body = {"radius": f"{g.body_radius}", "length": f"{g.body_length}"}
    _shape(base, "cylinder", body, (0, 0, g.body_length / 2), material="dark")
    _shape(
        base,
        "cylinder",
        {"radius": f"{g.plate_radius}", "length": "0.01"},
        (0, 0, -0.005),
        material="dark",
    )
    _joint(
        robot,
        "right_gripper_base",
        "fixed",
        "right_hand",
        "right_gripper_base",
        (0, 0, g.base_offset),
    )
    for side, sign in (("l", -1.0), ("r", 1.0)):
        _finger_link(robot, f"right_gripper_{side}_finger", sign, g)
        joint = _joint(
            robot,
            f"right_gripper_{side}_finger_joint",
            "prismatic",
            "right_gripper_base",
            f"right_gripper_{side}_finger",
            (0, 0, 0),
        )
        ET.SubElement(joint, "axis", xyz=f"0 {sign:g} 0")
        ET.SubElement(
            joint,
            "limit",
            lower="0",
            upper=f"{g.finger_stroke}",
            velocity="5",
            effort=f"{g.finger_effort}",
        )
        ET.SubElement(joint, "dynamics", damping="1.0")
    _frame_link(robot, "right_gripper_tip")
    _joint(
        robot,
        "right_gripper_tip",
        "fixed",
        "right_gripper_base",
        "right_gripper_tip",
        (0, 0, g.tip_offset),
    )


def _finger_link(robot: ET.Element, name: str, sign: float, g: GripperGeometry) -> None:
    """Finger with its pad; with the joint at 0 the pad's inner face is at y = sign * min_gap/2."""
    _px, py, pz = g.pad_size
    _fx, fy, fz = g.finger_size
    tip_z = g.tip_offset + g.pad_tip
    pad_c = (0.0, sign * (g.min_gap / 2 + py / 2), tip_z - pz / 2)
    fin_c = (0.0, sign * (g.min_gap / 2 + py + fy / 2), tip_z - fz / 2)
    link = ET.SubElement(robot, "link", name=name)
    _inertial(link, g.finger_mass, _box_inertia(g.finger_mass, g.finger_size), fin_c)
    _shape(link, "box", {"size": _fmt(g.finger_size)}, fin_c)
    _shape(link, "box", {"size": _fmt(g.pad_size)}, pad_c, material="dark")


def forward_kinematics(
    q: np.ndarray | tuple[float, ...],
    link: str = "right_hand",
    gripper: GripperGeometry | None = None,
) -> np.ndarray:
    """:func:`robot_core.robot.forward_kinematics` for this URDF's gripper."""
    return robot.forward_kinematics(q, link, (gripper or GripperGeometry()).tip_offset)


if __name__ == "__main__":
    print(sawyer_urdf())
