"""The table plane and the objects on it, from a point cloud (pure numpy/scipy).

The plane: RANSAC (Fischler & Bolles 1981) over point triples, refined by a least-squares fit
(SVD) to its inliers, its normal turned toward the camera. The objects: the points above the
plane, grouped into clusters of points closer than a radius (connected components of the
radius graph, as Euclidean cluster extraction in PCL does).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sawyer_grasp_common.errors import InputError

#: Points RANSAC scores its plane hypotheses on.
RANSAC_POINTS = 5000


@dataclass(frozen=True)
class Plane:
    """The plane ``normal . p = offset``.

    Attributes
    ----------
    normal : (3,) float
        Unit normal, toward the camera (up, for a table).
    offset : float
        m.
    inliers : (n,) bool
        Which of the fitted points lie within the threshold of it.
    """

    normal: np.ndarray
    offset: float
    inliers: np.ndarray

    def height(self, points: np.ndarray) -> np.ndarray:
        """(n,) float: signed distance of each point above the plane, m."""
        return np.asarray(np.asarray(points) @ self.normal - self.offset)


@dataclass(frozen=True)
class SegmentConfig:
    """Thresholds of plane and object segmentation.

    Attributes
    ----------
    plane_threshold : float
        RANSAC inlier distance, m.
    plane_iterations : int
    min_height : float
        Points this far above the plane or more belong to objects, m.
    cluster_radius : float
        Points closer than this are in one object, m.
    min_points : int
        Smaller clusters are noise.
    """

    plane_threshold: float = 0.004
    plane_iterations: int = 300
    min_height: float = 0.006
    cluster_radius: float = 0.008
    min_points: int = 60


def fit_plane(
    points: np.ndarray, rng: np.random.Generator, cfg: SegmentConfig, toward: np.ndarray
) -> Plane:
    """The dominant plane of ``points`` (n, 3), normal toward the point ``toward`` (the camera).

    Raises
    ------
    InputError
        Fewer than 3 points, or no plane with a tenth of them as inliers.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> pts = np.c_[rng.uniform(-1, 1, (500, 2)), np.full(500, 0.3)]
    >>> plane = fit_plane(pts, rng, SegmentConfig(), toward=np.array([0.0, 0, 2]))
    >>> (np.round(plane.normal, 6) + 0.0).tolist(), round(plane.offset, 6)
    ([0.0, 0.0, 1.0], 0.3)
    """
    p = np.asarray(points, dtype=np.float64)
    if len(p) < 3:
        raise InputError(f"a plane needs at least 3 points, got {len(p)}")
    # hypotheses are scored on a random subset: the plane's share of it is the same
    sub = p[rng.choice(len(p), min(len(p), RANSAC_POINTS), replace=False)]
    best = np.zeros(len(sub), dtype=bool)
    for _ in range(cfg.plane_iterations):
        a, b, c = sub[rng.choice(len(sub), 3, replace=False)]
        n = np.cross(b - a, c - a)
        norm = np.linalg.norm(n)
        if norm < 1e-12:
            continue
        n /= norm
        inliers = np.abs((sub - a) @ n) < cfg.plane_threshold
        if inliers.sum() > best.sum():
            best = inliers
    if best.sum() < max(3, len(sub) // 10):
        raise InputError("no table plane found in the depth image")
    centre = sub[best].mean(axis=0)
    normal = np.linalg.svd(sub[best] - centre, full_matrices=False)[2][-1]
    if normal @ (np.asarray(toward) - centre) < 0:
        normal = -normal
    # refit on every point near the subset's plane
    near = np.abs((p - centre) @ normal) < cfg.plane_threshold
    centre = p[near].mean(axis=0)
    normal = np.linalg.svd(p[near] - centre, full_matrices=False)[2][-1]
    if normal @ (np.asarray(toward) - centre) < 0:
        normal = -normal
    offset = float(normal @ centre)
    inliers = np.abs(p @ normal - offset) < cfg.plane_threshold
    return Plane(normal, offset, inliers)


def clusters(points: np.ndarray, cfg: SegmentConfig) -> list[np.ndarray]:
    """Indices of each cluster of ``points`` (n, 3) with at least ``min_points``, largest
    first."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    p = np.asarray(points, dtype=np.float64)
    if len(p) == 0:
        return []
    pairs = cKDTree(p).query_pairs(cfg.cluster_radius, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(p), len(p)))
    _, labels = connected_components(graph, directed=False)
    groups = [np.flatnonzero(labels == k) for k in np.unique(labels)]
    groups = [g for g in groups if len(g) >= cfg.min_points]
    return sorted(groups, key=len, reverse=True)
