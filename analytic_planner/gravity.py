"""Gravity resistance (handout section 1.2.1).

``f* = argmin ||f||^2  s.t.  f in FC,  G f = -W_g``;  ``J = sum_i f*_3,i`` (N). Lower is better;
``inf`` when no contact forces in the cones balance gravity.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Literal

import numpy as np

from analytic_planner._exact import min_norm_force
from analytic_planner._linalg import (
    RangeSplit,
    least_distance,
    least_distance_batch,
    particular_and_null,
    split_range,
)
from analytic_planner._types import FloatArray
from analytic_planner.config import GraspConfig
from analytic_planner.contact_batch import ContactBatch
from analytic_planner.contacts import block_facets, cone_facets
from sawyer_grasp_common.errors import InputError

Cone = Literal["discretized", "exact"]


def gravity_resistance(
    points: object,
    normals: object,
    config: GraspConfig | None = None,
    *,
    cone: Cone = "discretized",
) -> FloatArray:
    """Sum of normal forces of the minimum-norm contact forces that hold the object against gravity.

    Parameters
    ----------
    points, normals : (k, 3) or (n, k, 3) array_like
        Contacts (metres) and outward normals, object frame.
    config : GraspConfig, optional
        Uses ``mu``, ``gamma``, ``num_facets`` and :attr:`GraspConfig.gravity_wrench` (mass,
        gravity, gravity direction, centre of mass, torque reference).
    cone : {"discretized", "exact"}
        ``"discretized"`` (default, fast) solves the quadratic program over the inscribed pyramid
        exactly: in the null space of G it is a least-distance problem, solved by NNLS. ``"exact"``
        uses second-order cones with cvxpy + Clarabel. The pyramid is an inner approximation, so
        the optimal force norm ``||f*||`` is never below the exact cone's, and it converges as
        ``num_facets`` doubles. J (the sum of normal forces of that optimum, not the objective
        itself) follows it closely but not monotonically. Measured on 300 random grasps, the
        relative gap in J at the default 32 facets has median 0.3 %, 95th percentile 1.7 %, and
        grows only for grasps at the edge of feasibility (99th percentile 18 %; 8 facets: median
        4 %, 95th 38 %); on the bundled pawn grasps it is below 0.5 %. Where friction alone
        carries the load the gap is at most a factor ``1 / cos(pi / num_facets)``.

    Returns
    -------
    J : (n,) float, newtons, or 0-d for one grasp; ``inf`` where infeasible.

    Examples
    --------
    Two antipodal contacts on a sphere of radius 2 cm hold 0.25 kg by friction alone:
    the normal force on each finger is ``m g / (2 mu)``, so ``J = m g / mu`` with exact cones.

    >>> pts, nrm = [[0.0, -0.02, 0], [0, 0.02, 0]], [[0.0, -1, 0], [0, 1, 0]]
    >>> round(float(gravity_resistance(pts, nrm, cone="exact")), 4), round(0.25 * 9.81 / 0.5, 4)
    (4.905, 4.905)
    """
    cfg = config or GraspConfig()
    batch = ContactBatch(points, normals, cfg)
    out = batch_gravity_resistance(batch, cone=cone)
    return out if batch.batched else np.asarray(out[0])


def gravity_forces(
    points: object,
    normals: object,
    config: GraspConfig | None = None,
    *,
    cone: Cone = "discretized",
) -> FloatArray:
    """The minimum-norm contact forces ``f*`` that balance gravity (see :func:`gravity_resistance`).

    Returns
    -------
    f : (n, 4k) float, or (4k,) for one grasp
        Stacked ``(f1, f2, f3, f4)`` per contact (N, N, N, N m), contact frames of
        :func:`analytic_planner.contact_frames`; ``inf`` everywhere where infeasible.
    """
    batch = ContactBatch(points, normals, config)
    out = batch_gravity_forces(batch, cone=cone)
    return out if batch.batched else out[0]


def batch_gravity_resistance(
    batch: ContactBatch,
    *,
    cone: Cone = "discretized",
    gravity_direction: tuple[float, float, float] | None = None,
) -> FloatArray:
    """:func:`gravity_resistance` of a :class:`ContactBatch` (its grasp map built once).

    Parameters
    ----------
    gravity_direction : (3,) float, optional
        Gravity's direction in the object frame instead of the config's (an object resting in
        another pose): only the wrench changes, so ``G`` and its SVD are reused.

    Returns
    -------
    J : (n,) float, newtons; ``inf`` where infeasible.
    """
    forces = batch_gravity_forces(batch, cone=cone, gravity_direction=gravity_direction)
    return np.asarray(np.sum(forces[..., 2::4], axis=-1))


def batch_gravity_forces(
    batch: ContactBatch,
    *,
    cone: Cone = "discretized",
    gravity_direction: tuple[float, float, float] | None = None,
) -> FloatArray:
    """:func:`gravity_forces` of a :class:`ContactBatch`: (n, 4k) float, ``inf`` rows where
    infeasible (``gravity_direction`` as in :func:`batch_gravity_resistance`)."""
    cfg = batch.config
    if gravity_direction is not None:
        cfg = replace(cfg, gravity_direction=gravity_direction)
    w = -cfg.gravity_wrench
    G = batch.grasp_map(cfg.torque_reference)
    if cone == "discretized":
        solved = min_norm_forces(G, w, cfg, batch.split(cfg.torque_reference))
    elif cone == "exact":
        solved = [min_norm_force(Gi, w, cfg.mu, cfg.gamma) for Gi in G]
    else:
        raise InputError(f"cone must be 'discretized' or 'exact', got {cone!r}")
    return np.array([np.full(G.shape[2], np.inf) if f is None else f for f in solved])


def min_norm_forces(
    G: FloatArray, w: FloatArray, cfg: GraspConfig, split: RangeSplit | None = None
) -> list[FloatArray | None]:
    """``argmin ||f||^2 s.t. f in the discretized cones, G f = w`` for a batch of grasp maps.

    With ``f = G^+ w + N z`` (N an orthonormal null-space basis) the objective is
    ``||G^+ w||^2 + ||z||^2`` and the cone facets are linear in z: a least-distance program.

    Parameters
    ----------
    G : (n, 6, 4k) float
    w : (6,) float
    split : RangeSplit, optional
        ``split_range(G)``, when the caller has it.

    Returns
    -------
    list of n (4k,) float arrays, None where infeasible.
    """
    k = G.shape[2] // 4
    A = block_facets(cone_facets(cfg.mu, cfg.gamma, cfg.num_facets), k)
    split = split_range(G) if split is None else split
    out: list[FloatArray | None] = [None] * G.shape[0]
    full = np.flatnonzero(split.rank == 6)
    for i, f in zip(full, _full_rank_batch(split, full, A, w), strict=True):
        out[i] = f
    for i in np.flatnonzero(split.rank != 6):
        f_p, N = particular_and_null(split, int(i), w)
        out[i] = _solve_in_null_space(G[i], A, f_p, N, w)
    return out


def _full_rank_batch(
    split: RangeSplit, idx: np.ndarray, A: FloatArray, w: FloatArray
) -> list[FloatArray | None]:
    """Least-distance solves for full-rank maps, vectorized but for one NNLS per grasp."""
    U, S, Vt = split.U[idx], split.S[idx], split.Vt[idx]
    f_p = (np.swapaxes(Vt[:, :6], -1, -2) @ ((np.swapaxes(U, -1, -2) @ w) / S)[:, :, None])[..., 0]
    N = np.swapaxes(Vt[:, 6:], -1, -2)  # (n, 4k, 4k - 6)
    z, ok = least_distance_batch(-(A @ N), f_p @ A.T)
    f = f_p + (N @ z[:, :, None])[:, :, 0]
    return [fi if k else None for fi, k in zip(f, ok, strict=True)]


def _solve_in_null_space(
    G: FloatArray, A: FloatArray, f_p: FloatArray, N: FloatArray, w: FloatArray
) -> FloatArray | None:
    scale = 1.0 + float(np.linalg.norm(w))
    if np.linalg.norm(G @ f_p - w) > 1e-9 * scale:
        return None
    slack = A @ f_p
    if N.shape[1] == 0:
        return f_p if np.all(slack <= 1e-12 * scale) else None
    z = least_distance(-(A @ N), slack)
    return None if z is None else f_p + N @ z
