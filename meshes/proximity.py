"""Closest points on a mesh surface with their outward normals (trimesh's exact search)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import trimesh

FloatArray = np.ndarray


class Projection(NamedTuple):
    """Closest surface points.

    Attributes
    ----------
    points : (q, 3) float
        Closest points on the surface, metres.
    normals : (q, 3) float
        Outward unit face normals of the triangles they lie on.
    distances : (q,) float
        Distances from the queries, metres.
    """

    points: FloatArray
    normals: FloatArray
    distances: FloatArray


class SurfaceProjector:
    """Project points onto a mesh surface (the operator pi of the handout's robust metric).

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Outward-wound mesh.

    Examples
    --------
    >>> box = trimesh.creation.box((0.1, 0.1, 0.1))
    >>> proj = SurfaceProjector(box).project(np.array([[0.0, 0.0, 0.2]]))
    >>> proj.points.round(6).tolist(), proj.normals.round(6).tolist()
    ([[0.0, 0.0, 0.05]], [[0.0, 0.0, 1.0]])
    """

    def __init__(self, mesh: trimesh.Trimesh) -> None:
        self.mesh = mesh

    def project(self, queries: FloatArray) -> Projection:
        """Closest surface point of each query.

        Parameters
        ----------
        queries : (q, 3) float, metres, mesh frame
        """
        q = np.asarray(queries, dtype=np.float64).reshape(-1, 3)
        points, distances, faces = trimesh.proximity.closest_point(self.mesh, q)
        return Projection(points, np.asarray(self.mesh.face_normals)[faces], distances)
