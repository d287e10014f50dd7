"""The calibration error: where the robot believes the object is, against where it is.

One model for the environment (each episode's believed pose, :class:`SawyerGraspEnv`) and the
simulator (each trial's, :meth:`GraspSimulator.believed_object_pose`): a shift along the table
and a turn about the vertical through the object's origin, each term Gaussian about zero, as a
tag's pose with a calibrated camera errs (README "Calibrating the simulator" fits the two
sigmas from real trials).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from sawyer_grasp_common.errors import InputError


@dataclass(frozen=True)
class CalibrationError:
    """One draw of the error.

    Attributes
    ----------
    dx, dy : float
        Shift along the table's x and y, m.
    dyaw : float
        Turn about the vertical, rad.
    """

    dx: float = 0.0
    dy: float = 0.0
    dyaw: float = 0.0


def draw_error(
    rng: np.random.Generator | None, pose_noise: float, yaw_noise: float
) -> CalibrationError:
    """A draw with standard deviations ``pose_noise`` (m per table axis) and ``yaw_noise``
    (rad). The generator's draws, in order: x and y (only when ``pose_noise > 0``), then the
    yaw (only when ``yaw_noise > 0``); with both 0 nothing is drawn and ``rng`` may be None.

    Raises
    ------
    InputError
        Noise on and no generator.
    """
    if pose_noise == 0 and yaw_noise == 0:
        return CalibrationError()
    if rng is None:
        raise InputError("pose noise is on: pass rng=np.random.default_rng(seed)")
    dx, dy = rng.normal(0.0, pose_noise, 2) if pose_noise > 0 else (0.0, 0.0)
    dyaw = rng.normal(0.0, yaw_noise) if yaw_noise > 0 else 0.0
    return CalibrationError(float(dx), float(dy), float(dyaw))


def offset_pose(T_world_obj: np.ndarray, error: CalibrationError) -> np.ndarray:
    """(4, 4) float: the pose ``T_world_obj`` moved by ``error``: turned by ``dyaw`` about the
    vertical through its origin, then shifted by ``dx``, ``dy`` along the table.

    >>> T = offset_pose(np.eye(4), CalibrationError(0.01, 0.0, np.pi / 2))
    >>> T[:3, 3].tolist(), np.round(T[:2, 0], 6).tolist()
    ([0.01, 0.0, 0.0], [0.0, 1.0])
    """
    T = np.asarray(T_world_obj, dtype=np.float64)
    out = T.copy()
    out[:3, :3] = Rotation.from_rotvec([0.0, 0.0, error.dyaw]).as_matrix() @ T[:3, :3]
    out[:3, 3] = T[:3, 3] + [error.dx, error.dy, 0.0]
    return out
