"""Inverse kinematics of the gripper tip, checked by forward kinematics."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from sawyer_grasp_env.robot.urdf import NEUTRAL
from sawyer_grasp_env.sim.scene import SceneIds

#: An orientation error of 1 rad counts as 0.1 m of tip error (3 degrees as 5 mm).
RAD_TO_M = 0.1


def tip_pose(client: Any, ids: SceneIds) -> np.ndarray:
    """(4, 4) float: the gripper tip frame in the world."""
    state = client.getLinkState(ids.robot, ids.tip_link, computeForwardKinematics=True)
    T = np.eye(4)
    T[:3, :3] = np.reshape(client.getMatrixFromQuaternion(state[5]), (3, 3))
    T[:3, 3] = state[4]
    return T


def _set_arm(client: Any, ids: SceneIds, q: np.ndarray) -> None:
    client.resetJointStatesMultiDof(ids.robot, ids.arm, [[float(qi)] for qi in q])


def solve_tip_ik(
    client: Any,
    ids: SceneIds,
    T_world_tip: np.ndarray,
    seed: np.ndarray,
    null_space: bool = True,
    iterations: int = 200,
) -> tuple[np.ndarray, float]:
    """Arm angles that put the tip at ``T_world_tip``, and the error they leave.

        PyBullet's damped least squares first with the null space pulled toward the neutral pose
        (that picks the arm configuration), then without it from there (that converges tightly);
        the result is checked by forward kinematics. The arm is put back as it was (angles and
    velocities). Without
        ``null_space`` (a waypoint near ``seed``, whose configuration is already chosen) only the
        refinement runs. ``iterations`` bounds each damped-least-squares call (200 reaches ~1e-7 m;
        50 ~1e-4 m from a waypoint 1-3 cm away, at a third of the cost).

        Returns
        -------
        q : (7,) float, radians, within the joint limits
        error : float
            Tip position error plus ``RAD_TO_M`` times the orientation error, m.
    """
    states = client.getJointStates(ids.robot, ids.arm)
    saved = [[s[0]] for s in states], [[s[1]] for s in states]
    pos = T_world_tip[:3, 3].tolist()
    quat = Rotation.from_matrix(T_world_tip[:3, :3]).as_quat().tolist()
    lower = [*ids.lower.tolist(), 0.0, 0.0]
    upper = [*ids.upper.tolist(), ids.finger_stroke, ids.finger_stroke]
    pull = {
        "lowerLimits": lower,
        "upperLimits": upper,
        "jointRanges": [u - lo for lo, u in zip(lower, upper, strict=True)],
        "restPoses": [*NEUTRAL, 0.0, 0.0],
    }
    q, err = np.asarray(seed, dtype=float), np.inf
    for attempt in range(6):
        _set_arm(client, ids, q)
        extra = pull if attempt == 0 and null_space else {}
        sol = client.calculateInverseKinematics(
            ids.robot,
            ids.tip_link,
            pos,
            quat,
            maxNumIterations=iterations,
            residualThreshold=1e-7,
            **extra,
        )
        q = np.clip(np.asarray(sol[:7]), ids.lower, ids.upper)
        _set_arm(client, ids, q)
        T = tip_pose(client, ids)
        cos = 0.5 * (float(np.sum(T[:3, :3] * T_world_tip[:3, :3])) - 1.0)  # trace(R1^T R2)
        angle = math.acos(min(1.0, max(-1.0, cos)))
        err = max(float(np.linalg.norm(T[:3, 3] - T_world_tip[:3, 3])), RAD_TO_M * angle)
        if err < 1e-4:
            break
    # as it was, moving as it moved: a solve during a motion (the place) leaves no trace
    client.resetJointStatesMultiDof(ids.robot, ids.arm, *saved)
    return q, err
