"""The Sawyer arm and its electric gripper as numbers: the joint table, limits, named poses,
forward kinematics and a numerical inverse kinematics, in numpy alone.

This is the one description of the robot: the simulator's URDF is written from it, the planner's
gripper is :class:`analytic_planner.gripper.GripperSpec`, and a replay on the real Sawyer checks
its motions (joint limits, reach, jumps) against it without a simulator. Values are Rethink
Robotics' sawyer_description (see the project's reference notes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from sawyer_grasp_common.errors import InputError

PI = math.pi

#: (name, parent, child, xyz, rpy, lower, upper, velocity, effort) from sawyer_description.
ARM_JOINTS: tuple[
    tuple[str, str, str, tuple[float, ...], tuple[float, ...], float, float, float, float], ...
] = (
    (
        "right_j0",
        "right_arm_base_link",
        "right_l0",
        (0, 0, 0.08),
        (0, 0, 0),
        -3.0503,
        3.0503,
        1.74,
        80,
    ),
    (
        "right_j1",
        "right_l0",
        "right_l1",
        (0.081, 0.05, 0.237),
        (-PI / 2, PI / 2, 0),
        -3.8095,
        2.2736,
        1.328,
        80,
    ),
    (
        "right_j2",
        "right_l1",
        "right_l2",
        (0, -0.14, 0.1425),
        (PI / 2, 0, 0),
        -3.0426,
        3.0426,
        1.957,
        40,
    ),
    (
        "right_j3",
        "right_l2",
        "right_l3",
        (0, -0.042, 0.26),
        (-PI / 2, 0, 0),
        -3.0439,
        3.0439,
        1.957,
        40,
    ),
    (
        "right_j4",
        "right_l3",
        "right_l4",
        (0, -0.125, -0.1265),
        (PI / 2, 0, 0),
        -2.9761,
        2.9761,
        3.485,
        9,
    ),
    (
        "right_j5",
        "right_l4",
        "right_l5",
        (0, 0.031, 0.275),
        (-PI / 2, 0, 0),
        -2.9761,
        2.9761,
        3.485,
        9,
    ),
    (
        "right_j6",
        "right_l5",
        "right_l6",
        (0, -0.11, 0.1053),
        (-PI / 2, -0.17453, 3.1416),
        -4.7124,
        4.7124,
        4.545,
        9,
    ),
)
HAND_XYZ_RPY = ((0.0, 0.0, 0.0245), (0.0, 0.0, PI / 2))
NEUTRAL = (0.0, -1.18, 0.0, 2.18, 0.0, 0.57, 3.3161)
SHIPPING = (0.0, -1.57, 0.0, 2.79, 0.0, -2.79, 3.3161)
#: capsule radius of each link's collision envelope (m)
LINK_RADIUS = {
    "right_arm_base_link": 0.08,
    "right_l0": 0.07,
    "right_l1": 0.06,
    "right_l2": 0.055,
    "right_l3": 0.05,
    "right_l4": 0.045,
    "right_l5": 0.045,
    "right_l6": 0.04,
}
#: right_hand to the gripper base along z, m (the URDF's gripper mount)
GRIPPER_BASE_OFFSET = -0.005
#: Arm joint names, in order.
JOINT_NAMES = tuple(j[0] for j in ARM_JOINTS)
#: Lower and upper position limits (rad) and velocity limits (rad/s) per joint.
LOWER = np.array([j[5] for j in ARM_JOINTS])
UPPER = np.array([j[6] for j in ARM_JOINTS])
MAX_VELOCITY = np.array([j[7] for j in ARM_JOINTS])


def _rpy_matrix(rpy: tuple[float, ...]) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _transform(xyz: tuple[float, ...], rpy: tuple[float, ...]) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = _rpy_matrix(rpy)
    T[:3, 3] = xyz
    return T


def forward_kinematics(
    q: np.ndarray | tuple[float, ...] | list[float],
    link: str = "right_hand",
    tip_to_base: float | None = None,
) -> np.ndarray:
    """Pose of ``right_hand`` (or ``right_gripper_tip``) in the arm base frame (joint table).

    Parameters
    ----------
    q : (7,) float, radians
    link : {"right_hand", "right_gripper_tip"}
    tip_to_base : float, optional
        Gripper base to tip, m (default: :class:`analytic_planner.gripper.GripperSpec`'s).

    Returns
    -------
    T_base_link : (4, 4) float

    Examples
    --------
    >>> forward_kinematics(NEUTRAL)[:3, 3].round(3).tolist()
    [0.45, 0.16, 0.216]
    """
    return np.asarray(_chain_many(_angles(q)[None], link, tip_to_base)[0][0])


#: Each joint's fixed transform from its parent link (the joint table's xyz and rpy), then the
#: hand's mount: built once, the chain multiplies them with the joint rotations.
_JOINT_FIXED = tuple(_transform(j[3], j[4]) for j in ARM_JOINTS)
_JOINT_STACK = np.array(_JOINT_FIXED)
_HAND_FIXED = _transform(*HAND_XYZ_RPY)
_W = (0.0, 0.0, 0.0, 1.0)


def arm_lowest(q: np.ndarray | tuple[float, ...] | list[float]) -> float:
    """Lowest point of the arm's link envelopes (capsules from each joint origin to the next,
    and from the last to ``right_hand``, radii :data:`LINK_RADIUS`), base frame z, m. A capsule's
    lowest point is at one of its ends, so this is exact for the envelopes.

    >>> round(arm_lowest(NEUTRAL), 3)  # the shoulder's envelope at the base (table: -0.15)
    0.01
    """
    return float(arm_lowest_many(_angles(q)[None])[0])


def forward_kinematics_many(
    Q: np.ndarray, link: str = "right_hand", tip_to_base: float | None = None
) -> np.ndarray:
    """:func:`forward_kinematics` of many joint configurations at once.

    Parameters
    ----------
    Q : (n, 7) float, radians

    Returns
    -------
    T_base_link : (n, 4, 4) float
    """
    return _chain_many(Q, link, tip_to_base)[0]


def arm_lowest_many(Q: np.ndarray) -> np.ndarray:
    """:func:`arm_lowest` of many joint configurations: (n,) base frame z, m, for ``Q`` (n, 7)."""
    T, _, origins = _chain_many(Q, "right_hand", None)
    ends = np.concatenate([origins, T[:, None, :3, 3]], axis=1)[:, :, 2]  # (n, 8)
    radii = np.array([LINK_RADIUS[j[2]] for j in ARM_JOINTS])  # link i: joint i to i + 1
    return np.asarray((np.minimum(ends[:, :-1], ends[:, 1:]) - radii).min(axis=1))


def _chain_many(
    Q: np.ndarray, link: str, tip_to_base: float | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The link poses (n, 4, 4) of ``Q`` (n, 7), and each joint's axis and origin ((n, 7, 3)
    each), base frame.

    Each joint contributes its fixed transform times its turn about its z axis; the turn leaves
    that frame's z axis and origin where they were, so they are read off the product."""
    if link not in ("right_hand", "right_gripper_tip"):
        raise InputError(f"link must be right_hand or right_gripper_tip, got {link!r}")
    Q = np.asarray(Q, dtype=np.float64).reshape(-1, 7)
    cos, sin = np.cos(Q)[..., None], np.sin(Q)[..., None]
    x, y = _JOINT_STACK[:, :, 0], _JOINT_STACK[:, :, 1]  # (7, 4) each fixed frame's x and y
    steps = np.empty((len(Q), 7, 4, 4))  # each joint's transform from its parent link
    steps[..., 0] = cos * x + sin * y  # the fixed transform times the turn about its z axis
    steps[..., 1] = cos * y - sin * x
    steps[..., 2:] = _JOINT_STACK[:, :, 2:]
    frames = np.empty_like(steps)
    frames[:, 0] = steps[:, 0]
    for i in range(1, 7):
        frames[:, i] = frames[:, i - 1] @ steps[:, i]
    T = frames[:, 6] @ _HAND_FIXED
    if link == "right_gripper_tip":
        if tip_to_base is None:
            from analytic_planner.gripper import GripperSpec

            tip_to_base = GripperSpec().tip_to_base
        T[:, :3, 3] += (GRIPPER_BASE_OFFSET + tip_to_base) * T[:, :3, 2]
    return T, frames[:, :, :3, 2], frames[:, :, :3, 3]


def jacobian(
    q: np.ndarray, link: str = "right_gripper_tip", tip_to_base: float | None = None
) -> np.ndarray:
    """(6, 7) geometric Jacobian of ``link`` in the base frame: rows linear then angular
    velocity, per unit joint rate."""
    return np.asarray(_jacobian_many(*_chain_many(_angles(q)[None], link, tip_to_base))[0])


def _jacobian_many(T: np.ndarray, axes: np.ndarray, origins: np.ndarray) -> np.ndarray:
    """(n, 6, 7) Jacobians from :func:`_chain_many`'s poses (n, 4, 4), axes and origins."""
    r = T[:, None, :3, 3] - origins  # (n, 7, 3) each joint to the link
    J = np.empty((len(T), 6, 7))
    # axes x r, written out (np.cross's axis handling costs more than the product here)
    J[:, 0] = axes[..., 1] * r[..., 2] - axes[..., 2] * r[..., 1]
    J[:, 1] = axes[..., 2] * r[..., 0] - axes[..., 0] * r[..., 2]
    J[:, 2] = axes[..., 0] * r[..., 1] - axes[..., 1] * r[..., 0]
    J[:, 3:] = axes.transpose(0, 2, 1)
    return J


def _angles(q: np.ndarray | tuple[float, ...] | list[float]) -> np.ndarray:
    """``q`` as (7,) float, or an :class:`InputError` naming what came."""
    out = np.asarray(q, dtype=np.float64)
    if out.shape != (7,):
        raise InputError(f"joint angles must be 7 values, got shape {out.shape}")
    return out


@dataclass(frozen=True)
class IKSolution:
    """A numerical inverse-kinematics answer.

    Attributes
    ----------
    q : (7,) float
        Joint angles, rad, within the joint limits.
    position_error : float
        Distance of the reached tip from the target, m.
    angle_error : float
        Rotation between the reached and the target orientation, rad.
    """

    q: np.ndarray
    position_error: float
    angle_error: float

    def within(self, position: float, angle: float) -> bool:
        """Whether the answer reaches the target to ``position`` m and ``angle`` rad."""
        return self.position_error <= position and self.angle_error <= angle


@dataclass(frozen=True)
class IKSettings:
    """Damped least squares (Levenberg-Marquardt style) with the joint limits enforced.

    Attributes
    ----------
    damping : float
        Damping of the least-squares step (m).
    iterations : int
        Iterations per seed.
    tolerance : float
        Stop when the position error (m) and the angle error (rad) are both below it.
    max_step : float
        Largest change of any joint per iteration, rad.
    """

    damping: float = 0.01
    iterations: int = 200
    tolerance: float = 1e-6
    max_step: float = 0.2


def solve_ik(
    T_base_target: np.ndarray,
    seeds: list[np.ndarray] | tuple[tuple[float, ...], ...] = (NEUTRAL,),
    link: str = "right_gripper_tip",
    settings: IKSettings | None = None,
    tip_to_base: float | None = None,
) -> IKSolution:
    """Joint angles putting ``link`` at ``T_base_target``, within the joint limits; the best
    answer over the seeds (tried in order; stops at the first that converges).

    Parameters
    ----------
    T_base_target : (4, 4) float
        Target pose of the link in the arm base frame.
    seeds : sequence of (7,) float
        Starting joint angles, rad (the current arm angles first, for a continuous motion).

    Examples
    --------
    >>> T = forward_kinematics(np.array([0.1, -0.9, 0.2, 1.8, -0.1, 0.6, 3.0]), "right_gripper_tip")
    >>> sol = solve_ik(T)
    >>> sol.within(1e-5, 1e-5)
    True
    """
    cfg = settings or IKSettings()
    T_goal = np.asarray(T_base_target, dtype=np.float64)[None]
    best: IKSolution | None = None
    for seed in seeds:
        many = solve_ik_many(T_goal, _angles(seed)[None], link, cfg, tip_to_base)
        sol = IKSolution(many.q[0], float(many.position_error[0]), float(many.angle_error[0]))
        if (
            best is None
            or sol.position_error + 0.1 * sol.angle_error
            < best.position_error + 0.1 * best.angle_error
        ):
            best = sol
        if best.within(cfg.tolerance, cfg.tolerance):
            break
    assert best is not None, "no seeds"
    return best


@dataclass(frozen=True)
class IKSolutions:
    """:class:`IKSolution` of many targets at once (:func:`solve_ik_many`).

    Attributes
    ----------
    q : (n, 7) float
        Joint angles, rad, within the joint limits.
    position_error : (n,) float
        Distance of each reached tip from its target, m.
    angle_error : (n,) float
        Rotation between each reached and target orientation, rad.
    """

    q: np.ndarray
    position_error: np.ndarray
    angle_error: np.ndarray

    def within(self, position: float, angle: float) -> np.ndarray:
        """(n,) bool: which answers reach their target to ``position`` m and ``angle`` rad."""
        return np.asarray((self.position_error <= position) & (self.angle_error <= angle))


def solve_ik_many(
    T_base_targets: np.ndarray,
    seeds: np.ndarray,
    link: str = "right_gripper_tip",
    settings: IKSettings | None = None,
    tip_to_base: float | None = None,
) -> IKSolutions:
    """:func:`solve_ik` of many targets, one seed each, iterated together: each row follows
    exactly the iterations it would alone and stops when it converges (the batch costs about
    what one solve costs in Python).

    Parameters
    ----------
    T_base_targets : (n, 4, 4) float
        Target poses of the link, arm base frame.
    seeds : (n, 7) float
        Starting joint angles of each, rad (clipped into the joint limits).
    """
    cfg = settings or IKSettings()
    T_goal = np.asarray(T_base_targets, dtype=np.float64).reshape(-1, 4, 4)
    q = np.clip(np.asarray(seeds, dtype=np.float64).reshape(-1, 7), LOWER, UPPER)
    if len(q) != len(T_goal):
        raise InputError(f"solve_ik_many: {len(T_goal)} targets but {len(q)} seeds")
    lam2, tol2 = cfg.damping**2 * np.eye(6), cfg.tolerance**2
    error = np.zeros((len(q), 6))
    active = np.arange(len(q))
    for _ in range(cfg.iterations):
        T, axes, origins = _chain_many(q[active], link, tip_to_base)
        e = _pose_error_many(T, T_goal[active])
        error[active] = e
        squared = e * e
        going = np.maximum(squared[:, :3].sum(axis=1), squared[:, 3:].sum(axis=1)) >= tol2
        active, e = active[going], e[going]
        if not len(active):
            break
        J = _jacobian_many(T[going], axes[going], origins[going])
        Jt = J.transpose(0, 2, 1)
        dq = (Jt @ np.linalg.solve(J @ Jt + lam2, e[:, :, None]))[:, :, 0]
        largest = np.abs(dq).max(axis=1)
        # far from the goal the linearization misleads: short steps
        dq *= np.where(largest > cfg.max_step, cfg.max_step / largest, 1.0)[:, None]
        q[active] = np.clip(q[active] + dq, LOWER, UPPER)
    else:  # out of iterations: the error of the last step's angles
        if len(active):
            error[active] = _pose_error_many(
                _chain_many(q[active], link, tip_to_base)[0], T_goal[active]
            )
    return IKSolutions(
        q, np.linalg.norm(error[:, :3], axis=1), np.linalg.norm(error[:, 3:], axis=1)
    )


def _pose_error_many(T: np.ndarray, T_goal: np.ndarray) -> np.ndarray:
    """(n, 6) twists from ``T`` to ``T_goal`` (n, 4, 4 each): position differences and rotation
    vectors (base frame)."""
    w = rotation_vector_many(T_goal[:, :3, :3] @ T[:, :3, :3].transpose(0, 2, 1))
    return np.concatenate([T_goal[:, :3, 3] - T[:, :3, 3], w], axis=1)


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """(3,) axis times angle (rad, in [0, pi]) of the rotation matrix ``R`` (3, 3).

    The closed form from the trace and the skew part; within 1e-3 rad of a half turn, where the
    skew part vanishes, scipy's quaternion route. Agrees with
    ``scipy.spatial.transform.Rotation.from_matrix(R).as_rotvec()`` (tested).

    >>> rotation_vector(np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])).round(6).tolist()
    [0.0, 0.0, 1.570796]
    """
    return np.asarray(rotation_vector_many(np.asarray(R, dtype=np.float64)[None])[0])


_SKEW_ROW, _SKEW_COL = np.array([2, 0, 1]), np.array([1, 2, 0])


def rotation_vector_many(R: np.ndarray) -> np.ndarray:
    """:func:`rotation_vector` of (n, 3, 3) rotation matrices: (n, 3)."""
    skew = 0.5 * (R[:, _SKEW_ROW, _SKEW_COL] - R[:, _SKEW_COL, _SKEW_ROW])
    sin = np.sqrt((skew * skew).sum(axis=1))
    angle = np.arctan2(sin, 0.5 * (R[:, 0, 0] + R[:, 1, 1] + R[:, 2, 2] - 1.0))
    out = skew * np.where(sin > 1e-12, angle / np.maximum(sin, 1e-300), 1.0)[:, None]
    half = angle > PI - 1e-3
    if half.any():
        out[half] = Rotation.from_matrix(R[half]).as_rotvec()
    return np.asarray(out)
