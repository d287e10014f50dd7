"""A box's size and pose from the points a depth camera sees of it on a table (pure numpy).

Seen from above, a box resting on a face shows its whole top face, whose outline is the box's
footprint. So: the height is the top face's distance from the table plane (the median of the
points in the highest layer); the yaw is the one minimizing the area of the top face points'
extent (a coarse-to-fine search over [0, 90) degrees); the footprint's sides are the spans of
those points along the two axes between the 0.5% and 99.5% quantiles, divided by 0.99, the
span of those quantiles of points spread uniformly over a side (so neither the extreme noisy
points nor the quantile cut bias the size).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sawyer_grasp_common.errors import InputError
from vision.segment import Plane

QUANTILE = 0.005


@dataclass(frozen=True)
class BoxEstimate:
    """A fitted box.

    Attributes
    ----------
    size : (3,) float
        Edges along the box frame's x (the longer footprint side), y and z (height), m.
    T_world_box : (4, 4) float
        Box centre and axes in the world; z along the table normal.
    top_points : int
        Points of the top face the fit used.
    """

    size: np.ndarray
    T_world_box: np.ndarray
    top_points: int

    @property
    def yaw(self) -> float:
        """Yaw of the box x axis about the world z axis, rad, in (-pi/2, pi/2]."""
        x = self.T_world_box[:3, 0]
        yaw = float(np.arctan2(x[1], x[0]))
        return yaw - np.pi if yaw > np.pi / 2 else yaw + np.pi if yaw <= -np.pi / 2 else yaw


def plane_basis(normal: np.ndarray) -> np.ndarray:
    """(3, 3): orthonormal e1, e2, normal as columns, e1 along the world x axis's projection
    (or y's when x is along the normal)."""
    n = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    ref = np.array([1.0, 0, 0]) if abs(n[0]) < 0.9 else np.array([0.0, 1, 0])
    e1 = ref - (ref @ n) * n
    e1 /= np.linalg.norm(e1)
    return np.stack([e1, np.cross(n, e1), n], axis=1)


def fit_box(points: np.ndarray, plane: Plane, top_band: float = 0.005) -> BoxEstimate:
    """Fit a box resting on ``plane`` to the points seen of it.

    Parameters
    ----------
    points : (n, 3) float
        The object's points, world frame, m.
    top_band : float
        Points within this of the top height count as the top face, m.

    Raises
    ------
    InputError
        Too few points on the top face to fit.
    """
    p = np.asarray(points, dtype=np.float64)
    h = plane.height(p)
    top = h > np.quantile(h, 0.99) - top_band
    height = float(np.median(h[top]))
    top = np.abs(h - height) < top_band
    if top.sum() < 20:
        raise InputError(f"only {int(top.sum())} points on the box's top face: too few to fit")
    B = plane_basis(plane.normal)
    uv = p[top] @ B[:, :2]
    yaw = _best_yaw(uv)
    for _ in range(3):
        yaw += _edge_correction(uv @ _rot2(yaw))
    R2 = _rot2(yaw)
    local = uv @ R2
    lo, hi = np.quantile(local, [QUANTILE, 1 - QUANTILE], axis=0)
    sides = (hi - lo) / (1 - 2 * QUANTILE)
    centre_uv = R2 @ ((lo + hi) / 2)
    if sides[1] > sides[0]:  # x along the longer side
        sides = sides[::-1]
        R2 = R2 @ np.array([[0.0, -1.0], [1.0, 0.0]])
    axes_x = B[:, :2] @ R2[:, 0]
    T = np.eye(4)
    T[:3, 0], T[:3, 2] = axes_x, B[:, 2]
    T[:3, 1] = np.cross(T[:3, 2], axes_x)
    T[:3, 3] = B[:, :2] @ centre_uv + B[:, 2] * (plane.offset + height / 2)
    return BoxEstimate(np.array([sides[0], sides[1], height]), T, int(top.sum()))


def _rot2(theta: float) -> np.ndarray:
    return np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])


def _edge_correction(local: np.ndarray, bins: int = 16) -> float:
    """The small rotation (rad) aligning the axes with the four edges of the points' outline.

    The quantile area is flat to first order near the true yaw (a slightly turned rectangle
    moves mass only inside the cut tails), so the yaw is refined on the outline: along each
    edge, the outermost point of each of ``bins`` slices of the edge's middle 80% lies on the
    edge; a line fitted through them gives the edge's direction, and the median of the four
    edges' angles is the correction.
    """
    angles = []
    for axis in (0, 1):
        along, across = local[:, 1 - axis], local[:, axis]
        lo, hi = np.quantile(along, [0.1, 0.9])
        edges = np.linspace(lo, hi, bins + 1)
        which = np.digitize(along, edges) - 1
        for sign in (1.0, -1.0):
            xs, ys = [], []
            for b in range(bins):
                mine = np.flatnonzero(which == b)
                if len(mine):
                    k = mine[np.argmax(sign * across[mine])]
                    xs.append(along[k])
                    ys.append(across[k])
            if len(xs) >= 4:
                slope = np.polyfit(xs, ys, 1)[0]
                # the edge's direction turned by a against the axis: axis 0 edges run along v
                angles.append(-np.arctan(slope) if axis == 0 else np.arctan(slope))
    return float(np.median(angles)) if angles else 0.0


def _best_yaw(uv: np.ndarray) -> float:
    """The rotation of the plane coordinates minimizing the quantile extent's area, rad."""

    def area(theta: float) -> float:
        c, s = np.cos(theta), np.sin(theta)
        local = uv @ np.array([[c, -s], [s, c]])
        lo, hi = np.quantile(local, [QUANTILE, 1 - QUANTILE], axis=0)
        return float(np.prod(hi - lo))

    best = min(np.radians(np.arange(0.0, 90.0, 1.0)), key=area)
    fine = best + np.radians(np.arange(-1.0, 1.0001, 0.05))
    return float(min(fine, key=area))
