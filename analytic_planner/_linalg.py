"""Small linear-algebra helpers of the metric core: range/null-space split and least distance."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.optimize import nnls

from analytic_planner._types import BoolArray, FloatArray

#: Relative singular-value cut-off deciding the rank of a grasp map.
RANK_RTOL = 1e-9


class RangeSplit(NamedTuple):
    """SVD split of a batch of grasp maps ``G`` (n, 6, m).

    Attributes
    ----------
    U, S, Vt : SVD factors, shapes (n, 6, 6), (n, 6), (n, m, m).
    rank : (n,) int
        Numerical rank of each map.
    """

    U: FloatArray
    S: FloatArray
    Vt: FloatArray
    rank: np.ndarray


def split_range(G: FloatArray) -> RangeSplit:
    """Batched SVD of grasp maps with a numerical rank per map."""
    U, S, Vt = np.linalg.svd(G, full_matrices=True)
    scale = np.maximum(S[:, :1], 1e-300)
    rank = np.sum(RANK_RTOL * scale < S, axis=1)
    return RangeSplit(U, S, Vt, rank)


def particular_and_null(split: RangeSplit, i: int, w: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Minimum-norm solution of ``G_i f = w`` (least squares) and an orthonormal null basis.

    Returns
    -------
    f_p : (m,) or (m, q) float
        ``G_i^+ w`` (for a (6, q) block of wrenches, one column each).
    N : (m, m - rank) float
        Orthonormal basis of the null space of ``G_i``.
    """
    r = int(split.rank[i])
    U, S, Vt = split.U[i, :, :r], split.S[i, :r], split.Vt[i]
    f_p = Vt[:r].T @ ((U.T @ w) / (S if w.ndim == 1 else S[:, None]))
    return f_p, Vt[r:].T


def least_distance(G_l: FloatArray, h: FloatArray) -> FloatArray | None:
    """Least-distance programming: ``min ||z|| s.t. G_l z >= h``.

    Solved through the non-negative least-squares dual of Lawson and Hanson (Solving Least
    Squares Problems, 1974, ch. 23): NNLS on ``E = [G_l^T; h^T]``, ``e = (0, ..., 0, 1)``.

    Parameters
    ----------
    G_l : (m, d) float
    h : (m,) float

    Returns
    -------
    z : (d,) float, or None when the constraints are inconsistent.

    Examples
    --------
    >>> least_distance(np.array([[1.0, 0.0]]), np.array([2.0])).round(9).tolist()
    [2.0, 0.0]
    >>> least_distance(np.array([[1.0], [-1.0]]), np.array([1.0, 1.0])) is None
    True
    """
    z, ok = least_distance_batch(G_l[None], h[None])
    return z[0] if ok[0] else None


def least_distance_batch(G_l: FloatArray, h: FloatArray) -> tuple[FloatArray, BoolArray]:
    """:func:`least_distance` for a batch: set-up and recovery vectorized, one NNLS per problem.

    Parameters
    ----------
    G_l : (n, m, d) float
    h : (n, m) float

    Returns
    -------
    z : (n, d) float
        Solutions (meaningless where not ``ok``).
    ok : (n,) bool
        False where the constraints are inconsistent.
    """
    n, m, d = G_l.shape
    E = np.concatenate([np.swapaxes(G_l, -1, -2), h[:, None, :]], axis=1)  # (n, d + 1, m)
    e = np.zeros(d + 1)
    e[d] = 1.0
    u = np.zeros((n, m))
    for i in range(n):
        u[i] = nnls(E[i], e, maxiter=50 * m)[0]
    r = (E @ u[:, :, None])[:, :, 0] - e
    ok = (np.abs(r[:, d]) >= 1e-12) & (np.linalg.norm(r, axis=1) >= 1e-10)
    z = -r[:, :d] / np.where(ok, r[:, d], 1.0)[:, None]
    return z, ok
