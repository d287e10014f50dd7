"""Gripper tip poses in the course convention.

Tip frame (handout Fig. 3): origin at the midpoint of the contacts, y the closing axis
``(v1 - v0) / |v1 - v0|``, z the approach direction (along the fingers), x = y cross z.
"""

from __future__ import annotations

import numpy as np

from analytic_planner._types import FloatArray
from sawyer_grasp_common.errors import InputError


def tip_poses_from_contacts(
    points: FloatArray, approach_hint: FloatArray | tuple[float, float, float] = (0.0, 0.0, -1.0)
) -> FloatArray:
    """Tip poses approaching along the direction nearest ``approach_hint`` normal to the jaw axis.

    Parameters
    ----------
    points : (n, 2, 3) float
        Contact pairs, metres, object frame.
    approach_hint : (3,) float
        Preferred approach direction (default straight down, object frame).

    Returns
    -------
    T_obj_tip : (n, 4, 4) float

    Examples
    --------
    >>> T = tip_poses_from_contacts(np.array([[[0.0, -0.02, 0.01], [0, 0.02, 0.01]]]))
    >>> T[0].round(6).tolist()
    [[-1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.01], [0.0, 0.0, 0.0, 1.0]]
    """
    p = np.asarray(points, dtype=np.float64)
    y = p[:, 1] - p[:, 0]
    y /= np.linalg.norm(y, axis=-1, keepdims=True)
    hint = np.broadcast_to(np.asarray(approach_hint, dtype=np.float64), y.shape)
    z = hint - np.sum(hint * y, axis=-1, keepdims=True) * y
    weak = np.linalg.norm(z, axis=-1) < 1e-6
    alt = np.where(np.abs(y[:, :1]) < 0.9, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    alt = alt - np.sum(alt * y, axis=-1, keepdims=True) * y
    z = np.where(weak[:, None], alt, z)
    z /= np.linalg.norm(z, axis=-1, keepdims=True)
    x = np.cross(y, z)
    T = np.tile(np.eye(4), (len(p), 1, 1))
    T[:, :3, 0], T[:, :3, 1], T[:, :3, 2] = x, y, z
    T[:, :3, 3] = p.mean(axis=1)
    return T


def check_rigid(T: FloatArray, name: str = "pose", tol: float = 1e-6) -> None:
    """Refuse a pose (or a stack of poses) that is not a rigid transform: finite, rotation
    orthonormal with determinant 1 (to ``tol``), last row ``0 0 0 1``.

    Parameters
    ----------
    T : (4, 4) or (n, 4, 4) float
    name : str
        What to call it in the message.

    Raises
    ------
    InputError

    Examples
    --------
    >>> check_rigid(np.eye(4))
    >>> check_rigid(np.diag([1.0, 1.0, -1.0, 1.0]), "T_obj_tip")
    Traceback (most recent call last):
    ...
    sawyer_grasp_common.errors.InputError: T_obj_tip must be a rigid transform \
(orthonormal rotation, det 1, last row 0 0 0 1)
    """
    T = np.asarray(T, dtype=np.float64)
    if T.shape[-2:] != (4, 4) or not np.isfinite(T).all():
        raise InputError(f"{name} must be 4x4 matrices of finite numbers")
    R = T[..., :3, :3]
    gram = np.swapaxes(R, -1, -2) @ R
    if (
        np.abs(gram - np.eye(3)).max(initial=0.0) > tol
        or np.abs(np.linalg.det(R) - 1).max(initial=0.0) > tol
        or np.abs(T[..., 3, :] - [0, 0, 0, 1]).max(initial=0.0) > tol
    ):
        raise InputError(
            f"{name} must be a rigid transform (orthonormal rotation, det 1, last row 0 0 0 1)"
        )
