"""Independent reference implementations of the handout's formulas with cvxpy (slow, per grasp).

The test suite checks the fast metrics against these, and ``bench/bench_metrics.py`` uses them as
the course-style baseline (one cvxpy problem built per call).

These are written from the handout text directly, over the edge weights alpha >= 0, and share no
code path with the package's fast solvers except the grasp map and the cone edges.
"""

from __future__ import annotations

import cvxpy as cp
import numpy as np

from analytic_planner import GraspConfig, cone_generators, grasp_map


def _maps(points: np.ndarray, normals: np.ndarray, cfg: GraspConfig, scale: float = 1.0):
    unit = normals / np.linalg.norm(normals, axis=-1, keepdims=True)
    G = grasp_map(points[None], unit[None], cfg.torque_reference, scale)[0]
    F = cone_generators(cfg.mu, cfg.gamma, cfg.num_facets)
    k = points.shape[0]
    F_blk = np.zeros((4 * k, k * F.shape[1]))
    for i in range(k):
        F_blk[4 * i : 4 * i + 4, i * F.shape[1] : (i + 1) * F.shape[1]] = F
    return G, F_blk


def force_closure_alpha(points: np.ndarray, normals: np.ndarray, cfg: GraspConfig) -> bool:
    """rank(G F) = 6 and max s s.t. G F alpha = 0, sum alpha = 1, alpha >= s has s > 0."""
    G, F = _maps(points, normals, cfg)
    W = G @ F
    if np.linalg.matrix_rank(W, tol=1e-9 * np.linalg.norm(W, 2)) < 6:
        return False
    alpha, s = cp.Variable(W.shape[1]), cp.Variable()
    prob = cp.Problem(cp.Maximize(s), [W @ alpha == 0, cp.sum(alpha) == 1, alpha >= s])
    prob.solve(solver=cp.CLARABEL)
    return bool(prob.status == cp.OPTIMAL and s.value > 1e-9 / W.shape[1])


def gravity_alpha(points: np.ndarray, normals: np.ndarray, cfg: GraspConfig) -> float:
    """min ||F alpha||^2 s.t. G F alpha = -W_g, alpha >= 0; sum of normal forces, or inf."""
    G, F = _maps(points, normals, cfg)
    alpha = cp.Variable(F.shape[1], nonneg=True)
    prob = cp.Problem(
        cp.Minimize(cp.sum_squares(F @ alpha)), [G @ F @ alpha == -cfg.gravity_wrench]
    )
    prob.solve(solver=cp.CLARABEL)
    if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        return np.inf
    return float(np.sum((F @ alpha.value)[2::4]))


def local_quality_alpha(
    points: np.ndarray, normals: np.ndarray, cfg: GraspConfig, w: np.ndarray
) -> float:
    """Handout LQ(w) = min ||F alpha||^2 s.t. G F alpha = w, alpha >= 0 (inf when infeasible)."""
    G, F = _maps(points, normals, cfg, cfg.torque_scale)
    alpha = cp.Variable(F.shape[1], nonneg=True)
    prob = cp.Problem(cp.Minimize(cp.sum_squares(F @ alpha)), [G @ F @ alpha == w])
    prob.solve(solver=cp.CLARABEL)
    if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        return np.inf
    return float(prob.value)


def hull_distance_per_facet(vertices: np.ndarray) -> float:
    """Distance from the origin to the simplex spanned by ``vertices`` (6, 6): a small QP."""
    lam = cp.Variable(vertices.shape[1], nonneg=True)
    prob = cp.Problem(cp.Minimize(cp.sum_squares(vertices @ lam)), [cp.sum(lam) == 1])
    prob.solve(solver=cp.CLARABEL)
    return float(np.sqrt(max(prob.value, 0.0)))
