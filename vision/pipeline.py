"""From a depth image to the object on the table: plane, points, box, and a known mesh's pose.

Runs unchanged on a real camera's image: it needs only the depth (m), the intrinsics and the
camera's pose in the robot's frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import trimesh

from sawyer_grasp_common.errors import InputError
from vision.box import BoxEstimate, fit_box
from vision.depth import Intrinsics, backproject
from vision.register import Registration, register_on_table
from vision.segment import Plane, SegmentConfig, clusters, fit_plane

#: Clusters closer than this seen from above (along the table) touch, m.
TOUCH_DISTANCE = 0.005
#: Share of an object's points allowed outside its top face's footprint (margin below) before
#: it is called more than one box.
OUTSIDE_SHARE, OUTSIDE_MARGIN = 0.05, 0.006


@dataclass(frozen=True)
class Perception:
    """What the camera tells about the object.

    Attributes
    ----------
    plane : Plane
        The table, world frame.
    points : (n, 3) float
        The object's points, world frame, m.
    objects_in_view : int
        Clusters found on the table (the one nearest the workspace centre is used).
    registration : Registration or None
        A known mesh's fitted pose.
    notes : list of str
    """

    plane: Plane
    points: np.ndarray
    objects_in_view: int
    registration: Registration | None = None
    notes: list[str] = field(default_factory=list)

    @cached_property
    def box(self) -> BoxEstimate:
        """The box fitted to the points (the object's size and pose when it is a box).

        Fitted on first use: an object that is not a box may have too few points on a top
        face to fit one, and is not refused for it when only its points or its registration
        are asked for.

        Raises
        ------
        InputError
            Too few points on the top face (:func:`vision.box.fit_box`).
        """
        return fit_box(self.points, self.plane)


def perceive(
    depth: np.ndarray,
    K: Intrinsics,
    T_world_cam: np.ndarray,
    rng: np.random.Generator,
    *,
    centre: np.ndarray,
    box: bool = True,
    mesh: trimesh.Trimesh | None = None,
    stable_poses: np.ndarray | None = None,
    cfg: SegmentConfig | None = None,
) -> Perception:
    """Find the table and the object nearest ``centre`` (world, m) in a depth image.

    Parameters
    ----------
    box : bool
        The object is a box: refuse an object that is not one (two boxes touching).
    mesh, stable_poses : optional
        A known object's mesh and its stable poses: also register its pose.

    Raises
    ------
    InputError
        No valid pixel, no table, no object on the table, or (``box``) not one box.
    """
    cfg = cfg or SegmentConfig()
    points = backproject(depth, K, T_world_cam)
    plane = fit_plane(points, rng, cfg, toward=T_world_cam[:3, 3])
    above = points[plane.height(points) > cfg.min_height]
    groups = clusters(above, cfg)
    if not groups:
        raise InputError("no object on the table in view of the camera")
    nearest = min(groups, key=lambda g: float(np.linalg.norm(above[g].mean(axis=0) - centre)))
    # an object can show in pieces (a tube's walls from above, a side face seen edge-on):
    # clusters touching it seen from above are joined to it; for a box, the footprint check
    # below then tells a second object from a piece of the first
    touching = _touching(above, groups, nearest, plane)
    obj = above[np.concatenate([nearest, *touching])]
    objects = len(groups) - len(touching)
    notes = [] if objects == 1 else [f"{objects} objects in view; the nearest is used"]
    registration = None
    if mesh is not None:
        if stable_poses is None:
            raise InputError("registering a mesh needs its stable poses")
        registration = register_on_table(obj, mesh, plane, stable_poses, rng)
    seen = Perception(plane, obj, objects, registration, notes)
    if box:  # fitted here (and kept): otherwise only if asked for, see Perception.box
        outside = _outside_footprint(obj, seen.box)
        if outside > OUTSIDE_SHARE:
            raise InputError(
                f"two objects touching (or not a box): {100 * outside:.0f}% of the points lie "
                "outside the top face's footprint; they cannot be told apart (move them apart)"
            )
    return seen


def _touching(
    points: np.ndarray, groups: list[np.ndarray], chosen: np.ndarray, plane: Plane
) -> list[np.ndarray]:
    """The clusters joined to ``chosen`` by a chain of clusters each within
    :data:`TOUCH_DISTANCE` of the next, measured along the table (heights ignored)."""
    from scipy.spatial import cKDTree

    flat = points - np.outer(plane.height(points), plane.normal)
    joined, members = [chosen], [g for g in groups if g is not chosen]
    grew = True
    while grew and members:
        tree = cKDTree(flat[np.concatenate(joined)])
        near = [
            g
            for g in members
            if tree.query(flat[g], distance_upper_bound=TOUCH_DISTANCE)[0].min() < TOUCH_DISTANCE
        ]
        grew = bool(near)
        joined += near
        members = [g for g in members if not any(g is n for n in near)]
    return joined[1:]


def _outside_footprint(points: np.ndarray, box: BoxEstimate) -> float:
    """Share of ``points`` whose projection falls outside the box footprint by the margin."""
    local = (points - box.T_world_box[:3, 3]) @ box.T_world_box[:3, :3]
    half = box.size[:2] / 2 + OUTSIDE_MARGIN
    out = (np.abs(local[:, 0]) > half[0]) | (np.abs(local[:, 1]) > half[1])
    return float(out.mean())
