"""One feasibility rule for a grasp: can the Sawyer carry out its whole grasp sequence?

The planner (``plan --robot sawyer``), the environment's offer and the simulator's executor ask
the same question the real-robot replay asks before anything moves
(:func:`robot_core.motion.plan_motion`; many grasps at once, with the same answers, by
:func:`robot_core.motion.plan_motions`).
Given a grasp's tip pose in the robot base frame, the grasp sequence
(:func:`robot_core.sequence.grasp_sequence`: safe pose, pre-grasp, approach line, close, lift line,
hold, then the place or the put-back) is planned in joint space by the pure inverse kinematics,
and it is feasible when every waypoint

- reaches its pose within the tolerances (the pre-grasp, the grasp and the lift pose, and every
  waypoint of the straight approach and lift lines, ``path_step`` apart);
- keeps every joint inside its limits and the tip inside the workspace box;
- keeps the pads and every arm link's capsule above the table by their clearances;
- does not jump (a straight line through a singularity);

and the joint-space moves before the gripper closes do not sweep the open fingers through the
object's bounding box. That the gripper itself clears the object at the grasp and along the
approach is the planner's collision check on the object-frame pose
(:class:`analytic_planner.collision.ObjectCollider`), which every candidate has passed.

Numpy only: the planner stays free of PyBullet.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from robot_core.motion import LIMITS, ObjectBox, SafetyConfig, UnsafeMotion, plan_motions
from robot_core.sequence import GraspSequence, SequenceConfig, grasp_sequence
from sawyer_grasp_common.errors import InputError

#: The table top's height in the robot base frame, m (the project's workspace: the pedestal's
#: table; the simulator's scene is built at it).
TABLE_Z = -0.15
#: Where the object stands on the table when no pose is given: base frame x, y (m), yaw (rad).
OBJECT_POSE = (0.65, 0.0, 0.0)


@dataclass(frozen=True)
class Feasibility:
    """The answer of :func:`check_grasp`.

    Attributes
    ----------
    ok : bool
    limit : str or None
        The first limit broken (a key of :data:`robot_core.motion.LIMITS`), None when ``ok``.
    detail : str
        The motion checker's message: the phase, where, and by how much ("" when ``ok``).
    """

    ok: bool
    limit: str | None = None
    detail: str = ""

    @property
    def failure(self) -> str | None:
        """``"unreachable"`` or ``"blocked"``: how a simulated attempt of the grasp fails."""
        return None if self.limit is None else LIMITS[self.limit]


def object_pose(x: float, y: float, yaw: float, bottom_z: float, table_z: float) -> np.ndarray:
    """The object's pose in the robot base frame, standing on the table at ``(x, y)`` turned by
    ``yaw`` about the vertical: its lowest point (object frame z ``bottom_z``, m) on the table.

    Returns
    -------
    T_base_obj : (4, 4) float

    >>> object_pose(0.65, 0.0, 0.0, -0.064, -0.15)[:3, 3].round(3).tolist()
    [0.65, 0.0, -0.086]
    """
    for name, v in (("x", x), ("y", y), ("yaw", yaw), ("bottom_z", bottom_z), ("table", table_z)):
        if not math.isfinite(v):
            raise InputError(f"the object pose's {name} must be a finite number, got {v!r}")
    T = np.eye(4)
    c, s = math.cos(yaw), math.sin(yaw)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = (x, y, table_z - bottom_z)
    return T


def object_box(T_base_obj: np.ndarray, bounds: np.ndarray) -> ObjectBox:
    """The motion checks' view of an object at ``T_base_obj`` (4, 4) with mesh ``bounds``
    (2, 3): lower and upper corners in the object frame, m."""
    lower, upper = (tuple(float(v) for v in row) for row in np.asarray(bounds, dtype=np.float64))
    return ObjectBox(np.asarray(T_base_obj, dtype=np.float64), lower, upper)  # type: ignore[arg-type]


def check_grasp(
    T_base_tip: np.ndarray,
    *,
    table_z: float,
    place: bool,
    sequence: SequenceConfig | None = None,
    safety: SafetyConfig | None = None,
    obj: ObjectBox | None = None,
) -> Feasibility:
    """Whether the Sawyer can carry out the grasp at ``T_base_tip`` (see the module notes).

    Parameters
    ----------
    T_base_tip : (4, 4) float
        The grasp's tip pose, robot base frame (z along the approach).
    table_z : float
        The table top's height, base frame, m.
    place : bool
        Check the place (transport, lower, release, retreat) or the lift-only put-back.
    sequence : SequenceConfig, optional
        The sequence's numbers (safe pose, pre-grasp offset, lift height, place offset).
    safety : SafetyConfig, optional
        The limits (its ``table_z`` is replaced by ``table_z``).
    obj : ObjectBox, optional
        The object, for the open fingers' sweep on the way to the pre-grasp.
    """
    [verdict] = check_grasps(
        np.asarray(T_base_tip)[None],
        table_z=table_z,
        place=place,
        sequence=sequence,
        safety=safety,
        obj=obj,
    )
    return verdict


def check_grasps(
    T_base_tips: np.ndarray,
    *,
    table_z: float,
    place: bool,
    sequence: SequenceConfig | None = None,
    safety: SafetyConfig | None = None,
    obj: ObjectBox | None = None,
) -> list[Feasibility]:
    """:func:`check_grasp` of many tip poses (n, 4, 4) at once, planned together
    (:func:`robot_core.motion.plan_motions`): the same answers, at about the cost of one."""
    seqs = [grasp_sequence(T, sequence, place=place) for T in np.asarray(T_base_tips)]
    return check_sequences(seqs, table_z=table_z, sequence=sequence, safety=safety, obj=obj)


def check_sequence(
    seq: GraspSequence,
    *,
    table_z: float,
    sequence: SequenceConfig | None = None,
    safety: SafetyConfig | None = None,
    obj: ObjectBox | None = None,
) -> Feasibility:
    """:func:`check_grasp` of a sequence already built (a replay's, or the simulator's), started
    from ``sequence.safe_pose``."""
    [verdict] = check_sequences([seq], table_z=table_z, sequence=sequence, safety=safety, obj=obj)
    return verdict


def check_sequences(
    seqs: list[GraspSequence],
    *,
    table_z: float,
    sequence: SequenceConfig | None = None,
    safety: SafetyConfig | None = None,
    obj: ObjectBox | None = None,
) -> list[Feasibility]:
    """:func:`check_sequence` of many sequences, planned together."""
    cfg = sequence or SequenceConfig()
    limits = dataclasses.replace(safety or SafetyConfig(), table_z=float(table_z))
    start = np.asarray(cfg.safe_pose, dtype=np.float64)
    return [
        Feasibility(False, answer.kind, str(answer))
        if isinstance(answer, UnsafeMotion)
        else Feasibility(True)
        for answer in plan_motions(seqs, start, limits, cfg.path_step, obj)
    ]


@dataclass(frozen=True)
class RobotPlacement:
    """The object standing in front of the Sawyer: what ``plan --robot sawyer`` checks its
    grasps against.

    Attributes
    ----------
    T_base_obj : (4, 4) float
        The object's pose, robot base frame (:func:`object_pose`, or a camera's estimate).
    bounds : (2, 3) float
        The mesh's lower and upper corners, object frame, m (the fingers' sweep check).
    table_z : float
        The table top's height, base frame, m.
    place : bool
        Check the place as well as the lift (what ``simulate`` and a lab trial do).
    sequence : SequenceConfig
    safety : SafetyConfig
    """

    T_base_obj: np.ndarray
    bounds: np.ndarray
    table_z: float = TABLE_Z
    place: bool = True
    sequence: SequenceConfig = dataclasses.field(default_factory=SequenceConfig)
    safety: SafetyConfig = dataclasses.field(default_factory=SafetyConfig)

    def check(self, T_obj_tip: np.ndarray) -> Feasibility:
        """The feasibility of a grasp given in the object frame."""
        return self.check_many(np.asarray(T_obj_tip)[None])[0]

    def check_many(self, T_obj_tips: np.ndarray) -> list[Feasibility]:
        """The feasibility of grasps given in the object frame ((n, 4, 4)), checked together."""
        return check_grasps(
            self.T_base_obj @ np.asarray(T_obj_tips, dtype=np.float64).reshape(-1, 4, 4),
            table_z=self.table_z,
            place=self.place,
            sequence=self.sequence,
            safety=self.safety,
            obj=object_box(self.T_base_obj, self.bounds),
        )

    def limit(self, T_obj_tip: np.ndarray) -> str | None:
        """The limit the grasp breaks, or None."""
        return self.check(T_obj_tip).limit

    def limits(self, T_obj_tips: np.ndarray) -> list[str | None]:
        """The limit each grasp ((n, 4, 4), object frame) breaks, or None: the planner's
        ``robot_check``."""
        return [verdict.limit for verdict in self.check_many(T_obj_tips)]

    def settings(self) -> dict[str, object]:
        """What a plan file records of the check."""
        T = self.T_base_obj
        return {
            "robot": "sawyer",
            "T_base_obj": np.round(T, 9).tolist(),
            "yaw_deg": round(math.degrees(math.atan2(T[1, 0], T[0, 0])), 6),
            "table_z": self.table_z,
            "place": self.place,
        }


def default_placement(mesh: object) -> RobotPlacement:
    """The robot check with ``mesh`` (a :class:`trimesh.Trimesh`) standing at
    :data:`OBJECT_POSE` on the table at :data:`TABLE_Z`, where the simulator puts it."""
    bounds = np.asarray(mesh.bounds, dtype=np.float64)  # type: ignore[attr-defined]
    T = object_pose(*OBJECT_POSE, float(bounds[0, 2]), TABLE_Z)
    return RobotPlacement(T, bounds)


def plan_object_pose(settings: dict[str, object]) -> tuple[tuple[float, float], float]:
    """Where a plan's robot check had the object (its settings' ``robot`` block, written by
    :meth:`RobotPlacement.settings`): base frame (x, y) in m and yaw in rad; the default
    :data:`OBJECT_POSE` for a plan made without the check.

    >>> plan_object_pose({})
    ((0.65, 0.0), 0.0)
    """
    robot = settings.get("robot")
    if not isinstance(robot, dict) or "T_base_obj" not in robot:
        return (OBJECT_POSE[0], OBJECT_POSE[1]), OBJECT_POSE[2]
    T = np.asarray(robot["T_base_obj"], dtype=np.float64)
    return (float(T[0, 3]), float(T[1, 3])), float(math.atan2(T[1, 0], T[0, 0]))
