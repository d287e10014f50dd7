"""Where the object is in the robot base frame, from AR-tag readings.

An AR tag (ar_track_alvar) fixed to the object is seen several times; each reading is the tag's
pose in the base frame (``/ar_pose_marker`` with ``output_frame:=base``, or TF
``base -> ar_marker_<id>``). A small YAML file per object gives the object's mesh frame in the
tag frame. Readings farther than a tolerance from the median (translation) or from the mean
orientation are dropped; the rest are averaged (mean translation, and the quaternion mean of
Markley et al., "Averaging quaternions", J. Guidance, Control, and Dynamics 30(4), 2007: the
eigenvector of the largest eigenvalue of the sum of outer products, blind to the sign of ``q``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from analytic_planner.poses import check_rigid
from sawyer_grasp_common.errors import InputError


class ObjectNotSeen(InputError):
    """The object's tag was not seen well enough to find it (too few readings, or readings
    that disagree)."""


@dataclass(frozen=True)
class TagOffset:
    """How an object carries its tag.

    Attributes
    ----------
    object_name : str
    tag_id : int
        ar_track_alvar marker id.
    T_tag_obj : (4, 4) float
        The object's mesh frame in the tag frame (metres).
    finger_slot : int or None
        The slot the gripper's fingers are mounted in on this robot (2, 3 or 4), a lab
        setting the replay checks against the plan's; None when the file does not say.
    """

    object_name: str
    tag_id: int
    T_tag_obj: np.ndarray
    finger_slot: int | None = None


def pose_matrix(position: object, quaternion_xyzw: object) -> np.ndarray:
    """(4, 4) pose from a position (m) and a unit quaternion ``(x, y, z, w)`` (ROS order).

    >>> pose_matrix([1, 2, 3], [0, 0, 0, 1])[:3, 3].tolist()
    [1.0, 2.0, 3.0]
    """
    p = np.asarray(position, dtype=np.float64)
    q = np.asarray(quaternion_xyzw, dtype=np.float64)
    if p.shape != (3,) or q.shape != (4,) or not (np.isfinite(p).all() and np.isfinite(q).all()):
        raise InputError(f"expected a position (3) and a quaternion (4), got {p!r} and {q!r}")
    norm = float(np.linalg.norm(q))
    if abs(norm - 1.0) > 1e-3:
        raise InputError(f"quaternion must have unit length, got |q| = {norm:.4f}")
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(q / norm).as_matrix()
    T[:3, 3] = p
    return T


def load_tag_offset(path: str | Path) -> TagOffset:
    """Read an object's tag file::

        object: pawn
        tag_id: 3
        translation: [0.0, 0.0, -0.03]      # object origin in the tag frame, m
        rotation_xyzw: [0.0, 0.0, 0.0, 1.0]
        finger_slot: 3                      # where the fingers are mounted (2, 3 or 4)

    Raises
    ------
    InputError
        Missing file or key, or values that are not finite numbers.
    """
    import yaml

    path = Path(path)
    if not path.is_file():
        raise InputError(f"tag offset file not found: {path}")
    try:
        doc = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise InputError(f"{path}: not YAML ({exc})") from None
    if not isinstance(doc, dict):
        raise InputError(
            f"{path}: expected a mapping with object, tag_id, translation, rotation_xyzw"
        )
    missing = [k for k in ("object", "tag_id", "translation", "rotation_xyzw") if k not in doc]
    if missing:
        raise InputError(f"{path}: missing {', '.join(missing)}")
    if not isinstance(doc["tag_id"], int) or doc["tag_id"] < 0:
        raise InputError(f"{path}: tag_id must be a whole number >= 0, got {doc['tag_id']!r}")
    try:
        T = pose_matrix(doc["translation"], doc["rotation_xyzw"])
    except (InputError, ValueError, TypeError) as exc:
        raise InputError(f"{path}: {exc}") from None
    slot = doc.get("finger_slot")
    if slot is not None and slot not in (2, 3, 4):
        raise InputError(f"{path}: finger_slot must be 2, 3 or 4, got {slot!r}")
    return TagOffset(str(doc["object"]), int(doc["tag_id"]), T, slot)


def check_finger_slot(tag: TagOffset, plan_slot: int, source: str) -> None:
    """Refuse a plan made for another finger slot than the robot's (the tag file's
    ``finger_slot``, which a robot replay needs): its widths and clearances would be wrong.

    Raises
    ------
    InputError
        The tag file does not say the slot, or says another than ``plan_slot``.
    """
    if tag.finger_slot is None:
        raise InputError(
            f"{source}: say which slot the fingers are mounted in on this robot "
            f"('finger_slot: 2', 3 or 4; the plan is for slot {plan_slot})"
        )
    if tag.finger_slot != plan_slot:
        raise InputError(
            f"the plan is for finger slot {plan_slot} but {source} says the robot's fingers "
            f"are in slot {tag.finger_slot}: re-plan with --slot {tag.finger_slot}"
        )


@dataclass(frozen=True)
class Calibration:
    """The object's pose in the robot base frame from several tag readings.

    Attributes
    ----------
    T_base_obj : (4, 4) float
        Object mesh frame in the base frame.
    used, rejected : int
        Readings averaged and readings dropped as outliers.
    spread : float
        Largest distance of a used reading's object origin from the mean, m.
    """

    T_base_obj: np.ndarray
    used: int
    rejected: int
    spread: float

    def to_json(self) -> dict[str, object]:
        """JSON-ready record (trial-log headers keep it)."""
        return {
            "T_base_obj": self.T_base_obj.tolist(),
            "used": self.used,
            "rejected": self.rejected,
            "spread": self.spread,
        }


def average_rotations(R: np.ndarray) -> np.ndarray:
    """Mean of rotation matrices (n, 3, 3) by Markley's quaternion average (sign-blind).

    >>> Rz = lambda a: Rotation.from_euler("z", a, degrees=True).as_matrix()
    >>> mean = average_rotations(np.stack([Rz(10), Rz(20)]))
    >>> round(float(Rotation.from_matrix(mean).as_euler("xyz", degrees=True)[2]), 6)
    15.0
    """
    q = Rotation.from_matrix(R).as_quat()
    M = q.T @ q
    _, vectors = np.linalg.eigh(M)
    return np.asarray(Rotation.from_quat(vectors[:, -1]).as_matrix())


def calibrate(
    T_base_tag: list[np.ndarray] | np.ndarray,
    offset: TagOffset,
    max_translation: float = 0.01,
    max_angle: float = np.radians(5.0),
    min_readings: int = 3,
) -> Calibration:
    """The object's pose from tag readings, outliers dropped.

    Parameters
    ----------
    T_base_tag : (n, 4, 4) float
        Tag poses in the robot base frame.
    offset : TagOffset
    max_translation : float
        Readings whose object origin is farther than this (m) from the median are dropped.
    max_angle : float
        Readings whose orientation is farther than this (rad) from the mean are dropped.
    min_readings : int
        Fewer readings left than this is an error (the tag was not seen well enough).

    Raises
    ------
    InputError
        Too few readings (before or after outlier rejection), or a reading that is not a rigid
        transform.
    """
    T = np.asarray(T_base_tag, dtype=np.float64).reshape(-1, 4, 4)
    if len(T) < min_readings:
        raise ObjectNotSeen(f"need at least {min_readings} tag readings, got {len(T)}")
    check_rigid(T, "tag reading")
    T_obj = T @ offset.T_tag_obj
    p = T_obj[:, :3, 3]
    keep = np.linalg.norm(p - np.median(p, axis=0), axis=1) <= max_translation
    if keep.sum() >= 1:
        R_mean = average_rotations(T_obj[keep, :3, :3])
        angle = Rotation.from_matrix(np.einsum("ij,njk->nik", R_mean.T, T_obj[:, :3, :3]))
        keep &= angle.magnitude() <= max_angle
    if keep.sum() < min_readings:
        raise ObjectNotSeen(
            f"only {int(keep.sum())} of {len(T)} tag readings agree (within "
            f"{1000 * max_translation:.0f} mm and {np.degrees(max_angle):.0f} degrees); "
            f"need {min_readings}: is the tag steady and in view?"
        )
    out = np.eye(4)
    out[:3, :3] = average_rotations(T_obj[keep, :3, :3])
    out[:3, 3] = p[keep].mean(axis=0)
    spread = float(np.linalg.norm(p[keep] - out[:3, 3], axis=1).max())
    return Calibration(out, int(keep.sum()), int((~keep).sum()), spread)
