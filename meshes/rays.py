"""First ray hits on a mesh, cast in bounded chunks, with Embree when it is installed.

trimesh casts rays with Intel Embree (the ``embreex`` package, a default dependency where wheels
exist) or a pure numpy/rtree fallback. The fallback pairs each ray with every triangle its
bounding box overlaps, so one call with many long rays grows without bound (a robust-force-
closure batch on a 12k-face mesh passed 20 GB). :func:`first_hits` casts at most
:attr:`RayLimits.fallback_pairs` ray-triangle pairs at a time there, and large chunks with
Embree; the answers are the same either way.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import trimesh

FloatArray = np.ndarray


@dataclass(frozen=True)
class RayLimits:
    """Chunk sizes of :func:`first_hits`.

    Attributes
    ----------
    fallback_pairs : int
        Ray-triangle pairs per chunk with the pure fallback (about 100 bytes each at peak).
    embree_rays : int
        Rays per chunk with Embree.
    """

    fallback_pairs: int = 2_000_000
    embree_rays: int = 1 << 16


class RayHits(NamedTuple):
    """First hit of each ray.

    Attributes
    ----------
    points : (n, 3) float
        Hit points, metres, mesh frame (zeros where a ray missed).
    faces : (n,) int
        Index of the triangle hit, -1 where a ray missed.
    """

    points: FloatArray
    faces: np.ndarray

    @property
    def hit(self) -> np.ndarray:
        """(n,) bool: whether each ray hit the mesh."""
        return np.asarray(self.faces >= 0)


def uses_embree(mesh: trimesh.Trimesh) -> bool:
    """Whether ``mesh`` casts its rays with Embree."""
    return type(mesh.ray).__module__.endswith("ray_pyembree")


def first_hits(
    mesh: trimesh.Trimesh,
    origins: FloatArray,
    directions: FloatArray,
    limits: RayLimits | None = None,
) -> RayHits:
    """First intersection of each ray with the mesh (front or back face).

    Parameters
    ----------
    mesh : trimesh.Trimesh
    origins, directions : (n, 3) float
        Ray origins (metres, mesh frame) and directions (any length but zero).
    limits : RayLimits, optional

    Returns
    -------
    RayHits

    Examples
    --------
    >>> box = trimesh.creation.box((0.1, 0.1, 0.1))
    >>> h = first_hits(box, np.array([[0.0, 0, 1], [1.0, 1, 1]]), np.array([[0.0, 0, -1]] * 2))
    >>> h.points[0].round(6).tolist(), h.hit.tolist()
    ([0.0, 0.0, 0.05], [True, False])
    """
    lim = limits or RayLimits()
    o = np.asarray(origins, dtype=np.float64).reshape(-1, 3)
    d = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
    points = np.zeros_like(o)
    faces = np.full(len(o), -1, dtype=np.int64)
    if uses_embree(mesh):
        chunk = lim.embree_rays
    else:
        _notice_fallback()
        chunk = max(1, lim.fallback_pairs // max(1, len(mesh.faces)))
    for start in range(0, len(o), chunk):
        stop = min(start + chunk, len(o))
        loc, ray, tri = mesh.ray.intersects_location(
            o[start:stop], d[start:stop], multiple_hits=False
        )
        points[start + ray], faces[start + ray] = loc, tri
    return RayHits(points, faces)


_NOTICED = False


def _notice_fallback() -> None:
    global _NOTICED
    if not _NOTICED:
        _NOTICED = True
        warnings.warn(
            "embreex is not installed: rays are cast by trimesh's pure-Python fallback "
            "(correct, but 100-200x slower; pip install embreex)",
            RuntimeWarning,
            stacklevel=3,
        )
