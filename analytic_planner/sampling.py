"""Candidate contact pairs on a mesh: the handout's surface pairs and an antipodal ray sampler."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import trimesh

from analytic_planner._types import FloatArray
from meshes.rays import first_hits


class ContactPairs(NamedTuple):
    """Candidate two-finger contacts.

    Attributes
    ----------
    points : (n, 2, 3) float
        Contacts on the surface, metres, object frame.
    normals : (n, 2, 3) float
        Outward unit face normals there.
    """

    points: FloatArray
    normals: FloatArray

    @property
    def widths(self) -> FloatArray:
        """(n,) float: distance between the contacts, metres."""
        return np.asarray(np.linalg.norm(self.points[:, 1] - self.points[:, 0], axis=-1))


def _surface(
    mesh: trimesh.Trimesh, count: int, rng: np.random.Generator
) -> tuple[FloatArray, FloatArray]:
    points, faces = trimesh.sample.sample_surface(mesh, count, seed=int(rng.integers(2**31)))
    return np.asarray(points), np.asarray(mesh.face_normals[faces])


def surface_pairs(mesh: trimesh.Trimesh, count: int, rng: np.random.Generator) -> ContactPairs:
    """The handout's sampler: random pairs of area-weighted surface points.

    Parameters
    ----------
    count : int
        Number of pairs drawn (before any width filter).
    """
    p, n = _surface(mesh, 2 * count, rng)
    return ContactPairs(np.stack([p[:count], p[count:]], 1), np.stack([n[:count], n[count:]], 1))


def antipodal_pairs(
    mesh: trimesh.Trimesh,
    count: int,
    rng: np.random.Generator,
    *,
    jitter: float = 0.2,
    max_angle: float | None = None,
) -> ContactPairs:
    """Antipodal sampler: surface samples shoot a line through the object along the jittered
    inward normal; the jaws closing along that line touch its outermost crossings.

    Both contacts are found by casting from outside the bounding box toward each other, so they
    are where the pads really touch first, also on concave or multi-part objects.

    Parameters
    ----------
    count : int
        Surface samples drawn (each yields at most one pair).
    jitter : float
        Standard deviation of the Gaussian added to the unit inward normal, for every other
        sample; the rest shoot exactly along the inward normal, so that flat opposite faces yield
        exactly opposite contacts.
    max_angle : float, optional
        Keep only pairs whose contact line makes at most this angle (rad) with both inward
        normals (e.g. ``arctan(mu)``: the line inside both friction cones).

    Returns
    -------
    ContactPairs
    """
    p, n = _surface(mesh, count, rng)
    scale = np.where(np.arange(len(p)) % 2 == 0, 0.0, jitter)[:, None]
    d = -n + scale * rng.standard_normal(p.shape)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    reach = float(np.linalg.norm(mesh.extents)) + 0.01
    first, first_n, hit_a = _first_hits(mesh, p - reach * d, d)
    last, last_n, hit_b = _first_hits(mesh, p + reach * d, -d)
    ok = hit_a & hit_b & (np.einsum("ij,ij->i", last - first, d) > 1e-6)
    if max_angle is not None:
        cos = np.cos(max_angle)
        line = last - first
        line /= np.maximum(np.linalg.norm(line, axis=1, keepdims=True), 1e-12)
        ok &= (np.einsum("ij,ij->i", -first_n, line) >= cos) & (
            np.einsum("ij,ij->i", last_n, line) >= cos
        )
    return ContactPairs(np.stack([first[ok], last[ok]], 1), np.stack([first_n[ok], last_n[ok]], 1))


def _first_hits(
    mesh: trimesh.Trimesh, origins: FloatArray, directions: FloatArray
) -> tuple[FloatArray, FloatArray, np.ndarray]:
    """First front-face hit of each ray: points, outward normals, hit flags."""
    hits = first_hits(mesh, origins, directions)
    found = hits.hit
    nrm = np.zeros_like(hits.points)
    nrm[found] = mesh.face_normals[hits.faces[found]]
    found &= np.einsum("ij,ij->i", nrm, directions) < 0
    return hits.points, nrm, found
