"""A small plan of top-down cube grasps for the replay tests (no planner run needed)."""

from __future__ import annotations

import numpy as np

from analytic_planner.plan_file import Plan, PlannedGrasp
from analytic_planner.poses import tip_poses_from_contacts


def cube_plan(n: int = 2) -> Plan:
    """``n`` copies of the top-down grasp across a 5 cm cube's y faces (object frame)."""
    P = np.array([[[0.0, -0.025, 0.0], [0.0, 0.025, 0.0]]])
    T = tip_poses_from_contacts(P)[0]
    normals = np.array([[0, -1.0, 0], [0, 1.0, 0]])
    grasps = [PlannedGrasp(P[0], normals, 0.05, T, 0.1, {"x": 1.0}) for _ in range(n)]
    return Plan("cube", "/nonexistent.obj", "0" * 64, -0.025, "ferrari_canny", 0, {}, grasps)


def on_table() -> np.ndarray:
    """The cube's pose resting on the simulator's table (robot base frame)."""
    T = np.eye(4)
    T[:3, 3] = (0.65, 0.0, -0.125)
    return T
