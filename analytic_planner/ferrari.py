"""Ferrari-Canny quality (handout section 1.2.2), in its two forms.

``method="exact"``: the epsilon of the discretized grasp wrench space. Take every cone edge of
every contact at unit normal force (``f3 = 1``), map it to a wrench, and measure the distance from
the origin to the boundary of the convex hull of those wrenches (0 when the origin is not inside,
i.e. without force closure). Torques are about ``GraspConfig.torque_reference`` and multiplied by
``GraspConfig.torque_scale``. Equivalently, epsilon = 1 / max over unit wrenches w of the least
total normal force that resists w: the L1 ("sum of normal forces <= 1") form of Ferrari and Canny.

``method="monte_carlo"``: the handout's local-quality form. For N random unit wrenches,
``LQ(w) = min ||f||^2 s.t. f in FC, G f = w`` (Euclidean norm of the stacked 4-vectors); the score
is ``min_w 1 / sqrt(LQ(w))``. It bounds the same hull from another norm, so the two numbers
differ; both are 0 without force closure and grow together with grasp quality.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Literal

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from analytic_planner._linalg import RangeSplit, least_distance, particular_and_null
from analytic_planner._types import FloatArray
from analytic_planner.closure import wrench_generators
from analytic_planner.config import GraspConfig
from analytic_planner.contact_batch import ContactBatch
from analytic_planner.contacts import block_facets, cone_facets
from sawyer_grasp_common.errors import InputError

Method = Literal["exact", "qhull", "monte_carlo"]
_CHUNK = 16  # grasps per vectorized block: small enough to stay in cache


def ferrari_canny(
    points: object,
    normals: object,
    config: GraspConfig | None = None,
    *,
    method: Method = "exact",
    n_samples: int = 1000,
    rng: np.random.Generator | None = None,
) -> FloatArray:
    """Ferrari-Canny quality of each grasp (higher is better).

    Parameters
    ----------
    points, normals : (k, 3) or (n, k, 3) array_like
        Contacts (metres) and outward normals, object frame.
    config : GraspConfig, optional
    method : {"exact", "qhull", "monte_carlo"}
        ``"exact"``: hull epsilon; closed form for two contacts (below), qhull for k > 2.
        ``"qhull"``: hull epsilon from scipy's ConvexHull for any k (the independent reference).
        ``"monte_carlo"``: the handout's LQ estimate with ``n_samples`` unit wrenches from ``rng``
        (the same wrenches for every grasp of the batch).
    n_samples : int
        Number of unit wrenches for ``"monte_carlo"``.
    rng : numpy.random.Generator
        Required for ``"monte_carlo"``.

    Returns
    -------
    Q : (n,) float (0-d for one grasp); 0 where the grasp is not in force closure.

    Notes
    -----
    Two-contact exact epsilon without a hull: the least total normal force resisting w is an LP in
    the 2-D null space of G; its dual optimum sits at a vertex of the dual polyhedron, each given
    by two active cone facets, so ``max_w`` of it over the unit ball is ``max_v ||g_v||`` over
    those vertices and epsilon is its reciprocal. For a non-force-closure grasp the Monte Carlo
    form returns 0 at once: the wrenches it cannot resist fill at least half of the sphere, so N
    samples would find one with probability at least ``1 - 2^-N``.

    Examples
    --------
    >>> pts, nrm = [[0.0, -0.02, 0], [0, 0.02, 0]], [[0.0, -1, 0], [0, 1, 0]]
    >>> eps = ferrari_canny(pts, nrm)
    >>> bool(np.isclose(eps, ferrari_canny(pts, nrm, method="qhull")))
    True
    >>> float(ferrari_canny(pts, nrm, GraspConfig(mu=0.0)))
    0.0
    """
    batch = ContactBatch(points, normals, config)
    out = batch_ferrari_canny(batch, method=method, n_samples=n_samples, rng=rng)
    return out if batch.batched else out[0]


def batch_ferrari_canny(
    batch: ContactBatch,
    *,
    method: Method = "exact",
    n_samples: int = 1000,
    rng: np.random.Generator | None = None,
) -> FloatArray:
    """:func:`ferrari_canny` of a :class:`ContactBatch`: (n,) float. Force closure and the
    grasp map's SVD come from the batch, so the exact and Monte Carlo forms share them."""
    cfg = batch.config
    if method == "exact" and batch.contacts == 2:
        return _epsilon_two(batch)
    if method in ("exact", "qhull"):
        pairs = zip(batch.points, batch.normals, strict=True)
        return np.array([_epsilon_qhull(p, n, cfg) for p, n in pairs])
    if method == "monte_carlo":
        if rng is None:
            raise InputError("method='monte_carlo' needs rng=np.random.default_rng(seed), got None")
        if int(n_samples) != n_samples or n_samples < 1:
            raise InputError(f"n_samples must be a positive integer, got {n_samples!r}")
        return _monte_carlo(batch, sample_unit_wrenches(rng, int(n_samples)))
    raise InputError(f"method must be exact, qhull or monte_carlo, got {method!r}")


def sample_unit_wrenches(rng: np.random.Generator, n_samples: int) -> FloatArray:
    """Uniform samples on the unit sphere of R^6 (normalized Gaussians).

    The handout suggests normalizing samples from a box, which crowds them toward the box's
    corners; normalized Gaussians are uniform. Drawing more samples from the same seed extends the
    same sequence, so estimates for growing N are nested.

    Returns
    -------
    (n_samples, 6) float
    """
    w = rng.standard_normal((n_samples, 6))
    return np.asarray(w / np.linalg.norm(w, axis=1, keepdims=True))


def _epsilon_qhull(points: FloatArray, normals: FloatArray, cfg: GraspConfig) -> float:
    W = wrench_generators(points, normals, cfg)
    sv = np.linalg.svd(W, compute_uv=False)
    if sv[-1] <= 1e-9 * sv[0]:
        return 0.0
    try:
        hull = ConvexHull(W.T)
    except QhullError:
        return 0.0
    offsets = hull.equations[:, -1]
    return float(max(0.0, -offsets.max()))


def _epsilon_two(batch: ContactBatch) -> FloatArray:
    cfg = batch.config
    out = np.zeros(len(batch))
    idx = np.flatnonzero(batch.force_closure)
    A = block_facets(cone_facets(cfg.mu, cfg.gamma, cfg.num_facets), 2)
    split = batch.split(cfg.torque_reference, cfg.torque_scale)
    for start in range(0, idx.size, _CHUNK):
        sel = idx[start : start + _CHUNK]
        out[sel] = 1.0 / np.sqrt(_max_gauge_sq(split.U[sel], split.S[sel], split.Vt[sel], A))
    return out


def _max_gauge_sq(U: FloatArray, S: FloatArray, Vt: FloatArray, A: FloatArray) -> FloatArray:
    """``max ||g_v||^2`` over the dual vertices, for full-rank two-contact grasp maps (n, 6, 8)
    given by their full SVDs ``U (n, 6, 6)``, ``S (n, 6)``, ``Vt (n, 8, 8)``.

    With ``f = G^+ w + N z`` the least total normal force resisting w is
    ``s.G^+ w + min {c.z : D z <= -A G^+ w}`` (``s`` selects the normal forces, ``c = N^T s``,
    ``D = A N``). Its LP dual is ``max lambda.(A G^+ w)`` over ``lambda >= 0, D^T lambda = -c``,
    whose vertices have two non-zeros ``(j, k)``; each gives the linear piece
    ``g_v = G^{+T} (s + lambda_j a_j + lambda_k a_k)`` of the gauge.
    """
    pinv_T = (U / S[:, None, :]) @ Vt[:, :6, :]  # (G^+)^T, (n, 6, 8)
    N = np.swapaxes(Vt[:, 6:, :], -1, -2)  # (n, 8, 2)
    s = np.zeros(8)
    s[[2, 6]] = 1.0
    q0 = pinv_T @ s  # (n, 6)
    Q = pinv_T @ A.T  # (n, 6, m)
    d = A @ N  # (n, m, 2)
    c = s @ N  # (n, 2)
    M = np.swapaxes(Q, -1, -2) @ Q  # (n, m, m)
    r = (q0[:, None, :] @ Q)[:, 0]  # (n, m)
    m = A.shape[0]
    J, K = _pairs(m)
    dx, dy = np.ascontiguousarray(d[..., 0]), np.ascontiguousarray(d[..., 1])
    djx, djy, dkx, dky = dx[:, J], dy[:, J], dx[:, K], dy[:, K]  # (n, P) each
    det = djx * dky - djy * dkx
    cx, cy = c[:, :1], c[:, 1:]
    num_j = cy * dkx - cx * dky
    num_k = cx * djy - cy * djx
    tiny = 1e-12 * np.max(dx * dx + dy * dy, axis=1, keepdims=True)
    # lambda_j = num_j / det >= 0 and lambda_k = num_k / det >= 0, with det away from zero
    ok = (
        (np.abs(det) > tiny)
        & (num_j * det >= -tiny * np.abs(det))
        & (num_k * det >= -tiny * np.abs(det))
    )
    rows, cols = np.nonzero(ok)
    dv = det[rows, cols]
    lj, lk = num_j[rows, cols] / dv, num_k[rows, cols] / dv
    j, k = J[cols], K[cols]
    Mflat = M.reshape(len(M), m * m)
    val = (
        np.sum(q0 * q0, axis=-1)[rows]
        + lj * (lj * Mflat[rows, j * (m + 1)] + 2.0 * (r[rows, j] + lk * Mflat[rows, j * m + k]))
        + lk * (lk * Mflat[rows, k * (m + 1)] + 2.0 * r[rows, k])
    )
    out = np.full(len(U), -np.inf)
    np.maximum.at(out, rows, val)
    return out


@lru_cache(maxsize=16)
def _pairs(m: int) -> tuple[np.ndarray, np.ndarray]:
    J, K = np.triu_indices(m, k=1)
    return J, K


def _monte_carlo(batch: ContactBatch, wrenches: FloatArray) -> FloatArray:
    cfg = batch.config
    A = block_facets(cone_facets(cfg.mu, cfg.gamma, cfg.num_facets), batch.contacts)
    split = batch.split(cfg.torque_reference, cfg.torque_scale)
    interior = batch.interior
    out = np.zeros(len(batch))
    for row in np.flatnonzero(~np.isnan(interior[:, 0])):
        lq = _max_local_quality(split, int(row), A, interior[row], wrenches)
        out[row] = 1.0 / np.sqrt(lq)
    return out


def _max_local_quality(
    split: RangeSplit, i: int, A: FloatArray, f0: FloatArray, wrenches: FloatArray
) -> float:
    """``max_w LQ(w)`` over the sample wrenches, exactly, visiting only those that can matter.

    ``LQ(w) <= U(w) = ||G^+ w + s f0||^2`` for the least ``s >= 0`` that puts that force inside the
    cones (``f0`` an interior internal force). Wrenches are solved in decreasing ``U`` and the scan
    stops once ``U`` falls below the best exact value found.
    """
    F_p, N = particular_and_null(split, i, wrenches.T)
    slack = A @ F_p
    inward = A @ f0
    s_min = np.maximum(0.0, (slack / -inward[:, None]).max(axis=0))
    upper = np.sum((F_p + s_min[None, :] * f0[:, None]) ** 2, axis=0)
    base = np.sum(F_p**2, axis=0)
    best = 0.0
    for j in np.argsort(-upper):
        if upper[j] <= best:
            break
        z = least_distance(-(A @ N), slack[:, j])
        value = upper[j] if z is None else base[j] + float(z @ z)
        best = max(best, min(value, upper[j]))
    return best
