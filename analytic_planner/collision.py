"""Collision checks of gripper poses against an object mesh and the table (python-fcl).

The object mesh becomes one FCL bounding-volume hierarchy; each gripper part
(:func:`analytic_planner.gripper.collision_parts`) is an FCL box or cylinder placed by the tip pose.
"""

from __future__ import annotations

import fcl
import numpy as np
import trimesh

from analytic_planner._types import FloatArray
from analytic_planner.gripper import Part


class ObjectCollider:
    """Answer "does this gripper pose touch the object?" for many poses.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        The object, object frame.
    """

    def __init__(self, mesh: trimesh.Trimesh) -> None:
        self._object = fcl.CollisionObject(trimesh.collision.mesh_to_BVH(mesh), fcl.Transform())
        self._request = fcl.CollisionRequest()

    def first_collision(self, parts: list[Part], T_obj_tip: FloatArray) -> str | None:
        """Name of the first part that intersects the object, or None when all are clear.

        Parameters
        ----------
        parts : list of Part
            Shapes in the tip frame.
        T_obj_tip : (4, 4) float
            Tip pose in the object frame.
        """
        R, t = T_obj_tip[:3, :3], T_obj_tip[:3, 3]
        for part in parts:
            geom = (
                fcl.Box(*part.size)
                if part.kind == "box"
                else fcl.Cylinder(part.size[0], part.size[2])
            )
            centre = R @ np.asarray(part.center) + t
            obj = fcl.CollisionObject(geom, fcl.Transform(R, centre))
            if fcl.collide(obj, self._object, self._request, fcl.CollisionResult()):
                return part.name
        return None


def lowest_points(parts: list[Part], T_obj_tip: FloatArray) -> FloatArray:
    """Lowest object-frame z of each part at each pose.

    Parameters
    ----------
    parts : list of Part
    T_obj_tip : (n, 4, 4) float

    Returns
    -------
    (n, len(parts)) float, metres.
    """
    R, t = T_obj_tip[:, :3, :3], T_obj_tip[:, :3, 3]
    out = np.empty((len(T_obj_tip), len(parts)))
    for j, part in enumerate(parts):
        centre_z = (R @ np.asarray(part.center))[:, 2] + t[:, 2]
        rz = R[:, 2, :]  # z component of each tip axis in the object frame
        if part.kind == "box":
            half = 0.5 * np.abs(rz) @ np.asarray(part.size)
        else:
            radius, length = part.size[0], part.size[2]
            axis_z = np.abs(rz[:, 2])
            half = 0.5 * length * axis_z + radius * np.sqrt(np.clip(1 - axis_z**2, 0, 1))
        out[:, j] = centre_z - half
    return out
