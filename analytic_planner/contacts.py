"""Soft-finger contacts: input validation, contact frames, friction cones and the grasp map.

Conventions (handout section 1, MLS chapter 5):

* Normals given by the user are OUTWARD surface normals (the course data convention). The contact
  frame's z axis is the INWARD normal, so a positive normal force ``f3`` pushes into the object.
* A contact force is ``f = (f1, f2, f3, f4)``: two tangential forces and the normal force (N) in
  the contact frame, and the torsional moment ``f4`` about the contact normal (N m).
* Wrenches are ordered ``(force, torque)`` in the object frame, torques about a reference point.
* The tangent x axis of each contact frame points from the contact toward the centroid of all
  contacts (projected onto the tangent plane). This choice moves with the grasp under any rigid
  transform and is the same whichever finger is listed first, so the discretized metrics are
  exactly invariant under both; a fixed world axis is used only when that projection vanishes.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from analytic_planner._types import FloatArray
from sawyer_grasp_common.errors import InputError

#: Contacts closer than this (metres) are coincident.
MIN_CONTACT_SEPARATION = 1e-6


class Grasps(NamedTuple):
    """A validated batch of grasps.

    Attributes
    ----------
    points : (n, k, 3) float
        Contact points, metres, object frame.
    normals : (n, k, 3) float
        Unit OUTWARD surface normals at the contacts, object frame.
    batched : bool
        Whether the caller passed a batch (``(n, k, 3)``) or a single grasp (``(k, 3)``).
    """

    points: FloatArray
    normals: FloatArray
    batched: bool


def as_grasps(points: object, normals: object) -> Grasps:
    """Validate contact points and normals and bring them to batch shape.

    Parameters
    ----------
    points : (k, 3) or (n, k, 3) array_like
        Contact points, metres, object frame.
    normals : same shape as ``points``
        Outward surface normals (any non-zero length; they are normalized).

    Returns
    -------
    Grasps

    Raises
    ------
    ValueError
        On wrong shapes, fewer than two contacts, non-finite values, zero normals or coincident
        contacts.

    Examples
    --------
    >>> g = as_grasps([[0, -0.02, 0], [0, 0.02, 0]], [[0, -2.0, 0], [0, 1, 0]])
    >>> g.points.shape, g.normals[0, 0].tolist(), g.batched
    ((1, 2, 3), [0.0, -1.0, 0.0], False)
    """
    p = np.asarray(points, dtype=np.float64)
    n = np.asarray(normals, dtype=np.float64)
    if p.ndim not in (2, 3) or p.shape[-1] != 3:
        raise InputError(f"points must have shape (k, 3) or (n, k, 3), got {p.shape}")
    if n.shape != p.shape:
        raise InputError(f"normals must have the shape of points {p.shape}, got {n.shape}")
    batched = p.ndim == 3
    if not batched:
        p, n = p[None], n[None]
    if p.shape[1] < 2:
        raise InputError(f"a grasp needs at least 2 contacts, got {p.shape[1]}")
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(n))):
        raise InputError("points and normals must be finite, got NaN or inf")
    length = np.linalg.norm(n, axis=-1)
    if np.any(length < 1e-12):
        raise InputError("normals must be non-zero vectors, got a zero normal")
    gaps = np.linalg.norm(p[:, :, None, :] - p[:, None, :, :], axis=-1)
    k = p.shape[1]
    gaps[:, np.arange(k), np.arange(k)] = np.inf
    if np.any(gaps < MIN_CONTACT_SEPARATION):
        raise InputError(
            f"contacts of a grasp must be at least {MIN_CONTACT_SEPARATION} m apart, "
            "got coincident contacts"
        )
    return Grasps(p, n / length[..., None], batched)


def contact_frames(points: FloatArray, normals: FloatArray) -> FloatArray:
    """Rotation of each contact frame in the object frame.

    Parameters
    ----------
    points : (n, k, 3) float
        Contact points, object frame.
    normals : (n, k, 3) float
        Outward normals (normalized here).

    Returns
    -------
    R_obj_contact : (n, k, 3, 3) float
        Columns are the contact x, y, z axes; z is the inward normal.
    """
    z = -normals / np.linalg.norm(normals, axis=-1, keepdims=True)
    to_centroid = points.mean(axis=1, keepdims=True) - points
    x = to_centroid - np.sum(to_centroid * z, axis=-1, keepdims=True) * z
    x_norm = np.linalg.norm(x, axis=-1, keepdims=True)
    fallback_axis = np.where(np.abs(z[..., :1]) < 0.9, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    fallback = fallback_axis - np.sum(fallback_axis * z, axis=-1, keepdims=True) * z
    degenerate = x_norm < 1e-9 * (1.0 + np.linalg.norm(to_centroid, axis=-1, keepdims=True))
    x = np.where(degenerate, fallback, x)
    x = x / np.linalg.norm(x, axis=-1, keepdims=True)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=-1)


def grasp_map(
    points: FloatArray,
    normals: FloatArray,
    torque_reference: FloatArray | tuple[float, float, float] = (0.0, 0.0, 0.0),
    torque_scale: float = 1.0,
    *,
    frames: FloatArray | None = None,
) -> FloatArray:
    """Grasp map ``G = [G_1 ... G_k]`` with ``G_i = Ad^T_{g_{c_i o}} B`` (soft finger).

    Parameters
    ----------
    points, normals : (n, k, 3) float
        Contacts and unit outward normals, object frame.
    torque_reference : (3,) float
        Point the torques are taken about, object frame, metres.
    torque_scale : float
        Factor applied to the torque rows (1/m).
    frames : (n, k, 3, 3) float, optional
        :func:`contact_frames` of these contacts, when the caller has them already.

    Returns
    -------
    G : (n, 6, 4k) float
        Maps stacked contact forces ``(f1, f2, f3, f4)`` per contact to the object wrench.

    Examples
    --------
    >>> G = grasp_map(np.array([[[0.0, -0.02, 0], [0, 0.02, 0]]]),
    ...               np.array([[[0.0, -1, 0], [0, 1, 0]]]))
    >>> G.shape
    (1, 6, 8)
    >>> np.round(G[0] @ np.array([0, 0, 1.0, 0, 0, 0, 1, 0]), 12).tolist()  # squeeze: no wrench
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    """
    R = contact_frames(points, normals) if frames is None else frames
    lever = points - np.asarray(torque_reference, dtype=np.float64)
    n, k = points.shape[:2]
    G = np.zeros((n, k, 6, 4))
    G[:, :, :3, :3] = R
    G[:, :, 3:, :3] = np.cross(lever[:, :, None, :], np.swapaxes(R, -1, -2)).swapaxes(-1, -2)
    G[:, :, 3:, 3] = R[..., 2]
    G[:, :, 3:, :] *= torque_scale
    return np.concatenate(list(np.moveaxis(G, 1, 0)), axis=-1)


def cone_generators(mu: float, gamma: float, num_facets: int) -> FloatArray:
    """Edges of the discretized soft-finger friction cone, at unit normal force.

    The lateral cone ``||(f1, f2)|| <= mu f3`` is replaced by the pyramid over the regular
    ``num_facets``-gon inscribed in its circle of radius ``mu`` (a conservative inner
    approximation, handout section 1.1); the torsion bound ``|f4| <= gamma f3`` is linear and kept
    exactly. The discretized cone is the product of the two, spanned by ``2 * num_facets`` edges.

    Returns
    -------
    F : (4, 2 * num_facets) float
        Columns ``(mu cos t_j, mu sin t_j, 1, +-gamma)``; every column has ``f3 = 1``, so for
        ``f = F alpha`` the normal force is ``sum(alpha)``.
    """
    theta = 2.0 * np.pi * np.arange(num_facets) / num_facets
    lateral = mu * np.stack([np.cos(theta), np.sin(theta)])
    F = np.empty((4, 2 * num_facets))
    for j, sign in enumerate((1.0, -1.0)):
        cols = slice(j * num_facets, (j + 1) * num_facets)
        F[:2, cols] = lateral
        F[2, cols] = 1.0
        F[3, cols] = sign * gamma
    return F


def cone_facets(mu: float, gamma: float, num_facets: int) -> FloatArray:
    """Half-space description of :func:`cone_generators`: ``f`` is in the cone iff ``A f <= 0``.

    Returns
    -------
    A : (num_facets + 2, 4) float
        Rows ``(cos p_j, sin p_j, -mu cos(pi/n), 0)`` with ``p_j`` the mid-edge angles, then the
        two torsion rows ``(0, 0, -gamma, +-1)``.

    Examples
    --------
    >>> F, A = cone_generators(0.5, 0.1, 8), cone_facets(0.5, 0.1, 8)
    >>> bool(np.all(A @ F <= 1e-12))
    True
    """
    phi = 2.0 * np.pi * (np.arange(num_facets) + 0.5) / num_facets
    A = np.zeros((num_facets + 2, 4))
    A[:num_facets, 0] = np.cos(phi)
    A[:num_facets, 1] = np.sin(phi)
    A[:num_facets, 2] = -mu * np.cos(np.pi / num_facets)
    A[num_facets:, 2] = -gamma
    A[num_facets:, 3] = (1.0, -1.0)
    return A


def block_facets(A: FloatArray, num_contacts: int) -> FloatArray:
    """Block-diagonal facet matrix for ``num_contacts`` stacked contact forces.

    Returns
    -------
    (num_contacts * A.shape[0], 4 * num_contacts) float
    """
    rows, cols = A.shape
    out = np.zeros((num_contacts * rows, num_contacts * cols))
    for i in range(num_contacts):
        out[i * rows : (i + 1) * rows, i * cols : (i + 1) * cols] = A
    return out
