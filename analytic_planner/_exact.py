"""Exact second-order friction cones with cvxpy and Clarabel (slow reference paths).

Problems are built once per number of contacts with cvxpy Parameters (DPP) and re-solved, which
is about ten times faster than rebuilding them per call.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import cvxpy as cp
import numpy as np

from analytic_planner._types import FloatArray
from analytic_planner.config import GraspConfig
from analytic_planner.contacts import grasp_map


def _cone_constraints(f: Any, k: int, mu: Any, gamma: Any, margin: Any = 0.0) -> list[Any]:
    cons = []
    for i in range(k):
        fi = f[4 * i : 4 * i + 4]
        cons.append(cp.SOC(mu * fi[2] - margin, fi[0:2]))
        cons.append(cp.abs(fi[3]) <= gamma * fi[2] - margin)
    return cons


@lru_cache(maxsize=8)
def _min_norm_problem(k: int) -> tuple[Any, Any, Any, Any, Any, Any]:
    f = cp.Variable(4 * k)
    G, w = cp.Parameter((6, 4 * k)), cp.Parameter(6)
    mu, gamma = cp.Parameter(nonneg=True), cp.Parameter(nonneg=True)
    cons = [G @ f == w, *_cone_constraints(f, k, mu, gamma)]
    return cp.Problem(cp.Minimize(cp.sum_squares(f)), cons), f, G, w, mu, gamma


def min_norm_force(G: FloatArray, w: FloatArray, mu: float, gamma: float) -> FloatArray | None:
    """``argmin ||f||^2 s.t. f in FC (exact cones), G f = w``; None when infeasible.

    Parameters
    ----------
    G : (6, 4k) float
    w : (6,) float
    """
    k = G.shape[1] // 4
    prob, f, G_p, w_p, mu_p, gamma_p = _min_norm_problem(k)
    G_p.value, w_p.value, mu_p.value, gamma_p.value = G, w, mu, gamma
    try:
        prob.solve(solver=cp.CLARABEL)
    except cp.error.SolverError:
        return None
    if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or f.value is None:
        return None
    return np.asarray(f.value, dtype=np.float64)


@lru_cache(maxsize=8)
def _interior_problem(k: int) -> tuple[Any, Any, Any, Any, Any]:
    f, s = cp.Variable(4 * k), cp.Variable()
    G = cp.Parameter((6, 4 * k))
    mu, gamma = cp.Parameter(nonneg=True), cp.Parameter(nonneg=True)
    normal_sum = sum(f[4 * i + 2] for i in range(k))
    cons = [G @ f == 0, normal_sum == 1, s <= 1, *_cone_constraints(f, k, mu, gamma, s)]
    return cp.Problem(cp.Maximize(s), cons), s, G, mu, gamma


def force_closure_socp(points: FloatArray, normals: FloatArray, cfg: GraspConfig) -> bool:
    """Exact-cone force closure of one grasp: rank 6 and an internal force in the cones' interior.

    Parameters
    ----------
    points, normals : (k, 3) float
    """
    G = grasp_map(points[None], normals[None], cfg.torque_reference)[0]
    sv = np.linalg.svd(G, compute_uv=False)
    if sv[-1] <= 1e-9 * sv[0]:
        return False
    prob, s, G_p, mu_p, gamma_p = _interior_problem(points.shape[0])
    G_p.value, mu_p.value, gamma_p.value = G, cfg.mu, cfg.gamma
    try:
        prob.solve(solver=cp.CLARABEL)
    except cp.error.SolverError:
        return False
    return bool(prob.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) and s.value > 1e-7)
