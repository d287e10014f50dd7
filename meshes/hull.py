"""Convex parts with few vertices: a hull simplified to at most ``n`` of its own vertices.

A physics engine's contact cost grows with the vertices of a convex part (Bullet's GJK support
search is linear in them, and its separating-axis test, which gives a flat pad its full patch,
is only affordable for small parts). Convex decomposers return hulls of re-meshed pieces with
hundreds to thousands of vertices. :func:`simplify_hull` keeps the ``n`` vertices that matter
most, chosen greedily: start from the extreme points along the axes, then repeatedly add the
vertex farthest outside the hull of those kept (farthest-point insertion, the step Quickhull
repeats). The result is inside the original hull, and every dropped vertex is within the
returned ``error`` of it, a bound on how far the simplified surface moved inward.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import trimesh
from scipy.spatial import ConvexHull, QhullError

from sawyer_grasp_common.errors import InputError


class SimplifiedHull(NamedTuple):
    """A convex part with at most the asked number of vertices.

    Attributes
    ----------
    part : trimesh.Trimesh
        The convex hull of the kept vertices, metres.
    error : float
        Largest distance of a dropped vertex outside ``part``, m (a lower bound of the
        Hausdorff distance from the original hull to ``part`` that is exact at the vertices).
    """

    part: trimesh.Trimesh
    error: float


def simplify_hull(
    part: trimesh.Trimesh, max_vertices: int, tolerance: float = 0.0
) -> SimplifiedHull:
    """The hull of at most ``max_vertices`` of ``part``'s vertices, or of fewer once every
    dropped vertex is within ``tolerance`` of it (see the module docstring).

    Parameters
    ----------
    part : trimesh.Trimesh
        A convex mesh (its hull is taken), metres.
    max_vertices : int
        At least 8 (a box keeps its corners).
    tolerance : float
        Stop adding vertices once none lies farther than this outside the kept hull, m.

    Returns
    -------
    SimplifiedHull

    Examples
    --------
    A 5 cm ball's hull of 642 vertices kept to 64: the octahedron of its axis extremes grows
    by the farthest vertices until 64 are kept, inside the ball and within 3 mm of it; with a
    2 mm tolerance fewer vertices do.

    >>> ball = trimesh.creation.icosphere(subdivisions=3, radius=0.05)
    >>> s = simplify_hull(ball, 64)
    >>> len(s.part.vertices), bool(s.part.volume < ball.volume), round(s.error * 1e3, 1)
    (64, True, 2.9)
    >>> coarse = simplify_hull(ball, 64, tolerance=0.004)
    >>> len(coarse.part.vertices) < 64 and coarse.error <= 0.004
    True
    >>> simplify_hull(trimesh.creation.box((0.1, 0.1, 0.1)), 32).error  # 8 vertices: as is
    0.0
    """
    if int(max_vertices) != max_vertices or max_vertices < 8:
        raise InputError(f"max_vertices must be a whole number >= 8, got {max_vertices!r}")
    hull = part.convex_hull
    V = np.asarray(hull.vertices, dtype=np.float64)
    if len(V) <= max_vertices:
        return SimplifiedHull(hull, 0.0)
    kept = _axis_extremes(V)
    error = np.inf
    while True:
        outside = _outside_distance(V, V[kept])
        outside[kept] = -np.inf
        j = int(np.argmax(outside))
        error = float(max(outside[j], 0.0))
        if len(kept) >= max_vertices or error <= tolerance:
            break
        kept.append(j)
    return SimplifiedHull(trimesh.Trimesh(V[kept]).convex_hull, error)


def _axis_extremes(V: np.ndarray) -> list[int]:
    """Indices of the vertices extreme along +-x, +-y and +-z (a start with volume for any
    part that is not flat)."""
    picks: list[int] = []
    for d in np.vstack([np.eye(3), -np.eye(3)]):
        i = int(np.argmax(V @ d))
        if i not in picks:
            picks.append(i)
    return picks


def _outside_distance(V: np.ndarray, kept: np.ndarray) -> np.ndarray:
    """(n,) float: how far each of ``V`` lies outside the hull of ``kept`` (<= 0 inside): the
    largest signed distance to the hull's facet planes. A flat or tiny ``kept`` (no hull with
    volume yet) measures the distance from its centroid instead, so the growth goes on."""
    try:
        eq = ConvexHull(kept).equations  # rows (n, d): n . x + d <= 0 inside
    except (QhullError, ValueError):
        return np.asarray(np.linalg.norm(V - kept.mean(axis=0), axis=1))
    return np.asarray((V @ eq[:, :3].T + eq[:, 3]).max(axis=1))
