"""Force closure of soft-finger grasps: a general k-contact test and a two-contact closed form.

A grasp is in force closure when ``G(FC) = R^6`` (handout section 1). For the discretized cone,
``FC = {F alpha : alpha >= 0}``, this holds exactly when the wrench generators ``W = G F`` have rank
6 and some strictly positive ``alpha`` gives ``W alpha = 0`` (MLS, Prop. 5.2; Gordan's theorem).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from scipy.optimize import linprog

from analytic_planner._linalg import RANK_RTOL
from analytic_planner._types import BoolArray, FloatArray
from analytic_planner.config import GraspConfig
from analytic_planner.contacts import (
    as_grasps,
    block_facets,
    cone_facets,
    cone_generators,
    contact_frames,
    grasp_map,
)
from sawyer_grasp_common.errors import InputError

Method = Literal["auto", "closed_form", "lp", "socp"]

#: A strictly positive combination must have every weight above this (weights sum to 1).
_LP_MARGIN = 1e-9
#: Angular slack (rad) for the closed form's open half-plane test.
_ANGLE_SLACK = 1e-9


def force_closure(
    points: object,
    normals: object,
    config: GraspConfig | None = None,
    *,
    method: Method = "auto",
) -> BoolArray:
    """Whether each grasp is in force closure.

    Parameters
    ----------
    points, normals : (k, 3) or (n, k, 3) array_like
        Contacts (metres) and outward normals, object frame.
    config : GraspConfig, optional
        Uses ``mu``, ``gamma`` and ``num_facets``.
    method : {"auto", "closed_form", "lp", "socp"}
        ``"closed_form"`` (two contacts only) and ``"lp"`` (any k) test the discretized cone and
        agree exactly; ``"socp"`` tests the exact second-order cone with Clarabel (slow, any k).
        ``"auto"`` takes the closed form for two contacts and the LP otherwise.

    Returns
    -------
    (n,) bool, or a 0-d bool array for a single grasp.

    Examples
    --------
    >>> pts, nrm = [[0, -0.02, 0], [0, 0.02, 0]], [[0, -1, 0], [0, 1, 0]]
    >>> bool(force_closure(pts, nrm))
    True
    >>> bool(force_closure(pts, nrm, GraspConfig(gamma=0.0)))  # two hard contacts: never
    False
    """
    cfg = config or GraspConfig()
    g = as_grasps(points, normals)
    k = g.points.shape[1]
    if method == "auto":
        method = "closed_form" if k == 2 else "lp"
    if method == "closed_form":
        if k != 2:
            raise InputError(f"method='closed_form' needs exactly 2 contacts, got {k}")
        out = _closed_form_two(g.points, g.normals, cfg)
    elif method == "lp":
        out = np.array([_lp_one(p, n, cfg) for p, n in zip(g.points, g.normals, strict=True)])
    elif method == "socp":
        from analytic_planner._exact import force_closure_socp

        out = np.array(
            [force_closure_socp(p, n, cfg) for p, n in zip(g.points, g.normals, strict=True)]
        )
    else:
        raise InputError(f"method must be auto, closed_form, lp or socp, got {method!r}")
    return out if g.batched else out[0]


def internal_force_basis(
    points: FloatArray, normals: FloatArray, frames: FloatArray | None = None
) -> FloatArray:
    """Closed-form basis of the internal forces (null space of G) of two soft contacts.

    Writing ``e`` for the unit vector from contact 1 to contact 2 and ``z_i`` for the inward
    normals, every force pair with zero net wrench is ``a * squeeze + t * twist``: the squeeze
    pushes both contacts along the line, the twist applies torsions ``(-c2 t, c1 t)`` with
    ``c_i = e . z_i`` (so their moment along the line cancels) and the shear pair
    ``+-(w0 x e) t / L`` that balances the rest, ``w0 = -c2 z1 + c1 z2``.

    Parameters
    ----------
    points, normals : (n, 2, 3) float
        Contacts and unit outward normals.
    frames : (n, 2, 3, 3) float, optional
        Their :func:`analytic_planner.contacts.contact_frames`, when the caller has them.

    Returns
    -------
    N : (n, 8, 2) float
        Columns (squeeze, twist) in stacked contact coordinates ``(f1, f2, f3, f4)`` per contact.
    """
    R = contact_frames(points, normals) if frames is None else frames
    delta = points[:, 1] - points[:, 0]
    length = np.linalg.norm(delta, axis=-1, keepdims=True)
    e = delta / length
    z1, z2 = R[:, 0, :, 2], R[:, 1, :, 2]
    c1 = np.sum(e * z1, axis=-1)
    c2 = np.sum(e * z2, axis=-1)
    w0 = -c2[:, None] * z1 + c1[:, None] * z2
    shear = np.cross(w0, e) / length
    N = np.zeros((points.shape[0], 8, 2))
    forces = np.stack([e, shear], axis=-1)  # (n, 3, 2) in the object frame
    N[:, 0:3] = np.swapaxes(R[:, 0], -1, -2) @ forces
    N[:, 4:7] = -(np.swapaxes(R[:, 1], -1, -2) @ forces)
    N[:, 3, 1] = -c2
    N[:, 7, 1] = c1
    return N


def separating_direction(rows: FloatArray) -> FloatArray:
    """A unit ``x`` in R^2 with ``rows @ x < 0`` for every row, or NaN where none exists.

    Parameters
    ----------
    rows : (n, m, 2) float

    Returns
    -------
    x : (n, 2) float
        The bisector of the largest angular gap between the rows' directions, when that gap
        exceeds pi (then every row makes an angle above pi/2 with it); NaN otherwise. A zero row
        makes the strict system infeasible.
    """
    norms = np.linalg.norm(rows, axis=-1)
    scale = np.maximum(norms.max(axis=-1, keepdims=True), 1e-300)
    has_zero = np.any(norms < 1e-12 * scale, axis=-1)
    angles = np.sort(np.arctan2(rows[..., 1], rows[..., 0]), axis=-1)
    gaps = np.concatenate(
        [np.diff(angles, axis=-1), (angles[:, :1] + 2.0 * np.pi - angles[:, -1:])], axis=-1
    )
    widest = np.argmax(gaps, axis=-1)
    largest = np.take_along_axis(gaps, widest[:, None], -1)[:, 0]
    middle = np.take_along_axis(angles, widest[:, None], -1)[:, 0] + 0.5 * largest
    x = np.stack([np.cos(middle), np.sin(middle)], axis=-1)
    ok = (largest > np.pi + _ANGLE_SLACK) & ~has_zero
    return np.where(ok[:, None], x, np.nan)


def interior_internal_force(
    points: FloatArray, normals: FloatArray, cfg: GraspConfig, frames: FloatArray | None = None
) -> FloatArray:
    """An internal force strictly inside both discretized cones of two-contact grasps.

    Parameters
    ----------
    points, normals : (n, 2, 3) float
    frames : (n, 2, 3, 3) float, optional
        Their contact frames, when the caller has them.

    Returns
    -------
    f0 : (n, 8) float
        Stacked contact forces with zero net wrench and every facet inequality strict; NaN rows
        where the grasp is not in force closure.
    """
    N = internal_force_basis(points, normals, frames)
    A = block_facets(cone_facets(cfg.mu, cfg.gamma, cfg.num_facets), 2)
    x = separating_direction(A @ N)
    e = points[:, 1] - points[:, 0]
    e /= np.linalg.norm(e, axis=-1, keepdims=True)
    along = np.abs(np.sum(e * normals[:, 0], -1)) + np.abs(np.sum(e * normals[:, 1], -1))
    full_rank = (cfg.gamma > 0) & (along > 1e-9)
    x[~full_rank] = np.nan
    return np.asarray((N @ x[:, :, None])[:, :, 0])


def _closed_form_two(points: FloatArray, normals: FloatArray, cfg: GraspConfig) -> BoolArray:
    """Two soft contacts: rank 6 and an internal force strictly inside both discretized cones.

    G has rank 6 iff ``gamma > 0`` and the line is not tangent at both contacts (otherwise the
    moment about the contact line cannot be produced). The internal forces form the 2-D cone of
    :func:`internal_force_basis`; one lies strictly inside both pyramids iff the facet rows,
    expressed in that basis, fit in an open half-plane (:func:`separating_direction`).

    This is exact for the discretized cone. MLS (section 5.4) states the familiar
    condition "the contact line lies strictly inside both friction cones" (the squeeze alone);
    with large torsional friction the twist can also carry a grasp whose line lies outside a cone.
    """
    return np.asarray(~np.isnan(interior_internal_force(points, normals, cfg)[:, 0]))


def wrench_generators(points: FloatArray, normals: FloatArray, cfg: GraspConfig) -> FloatArray:
    """Wrenches of all discretized-cone edges at unit normal force.

    Parameters
    ----------
    points, normals : (k, 3) float
        One grasp.

    Returns
    -------
    W : (6, k * 2 * num_facets) float
        Torque rows about ``cfg.torque_reference``, multiplied by ``cfg.torque_scale``.
    """
    G = grasp_map(points[None], normals[None], cfg.torque_reference, cfg.torque_scale)[0]
    F = cone_generators(cfg.mu, cfg.gamma, cfg.num_facets)
    k = points.shape[0]
    return np.concatenate([G[:, 4 * i : 4 * i + 4] @ F for i in range(k)], axis=1)


def _lp_one(points: FloatArray, normals: FloatArray, cfg: GraspConfig) -> bool:
    return positive_internal_force(points, normals, cfg) is not None


def positive_internal_force(
    points: FloatArray, normals: FloatArray, cfg: GraspConfig
) -> FloatArray | None:
    """General k-contact test; returns an interior internal force, or None without force closure.

    rank(W) = 6 is checked first; then the LP ``max s s.t. W alpha = 0, sum alpha = 1,
    alpha >= s`` decides whether a strictly positive combination of the edge wrenches vanishes.

    Parameters
    ----------
    points, normals : (k, 3) float

    Returns
    -------
    f0 : (4k,) float, stacked contact forces ``F alpha`` with zero net wrench, or None.
    """
    W = wrench_generators(points, normals, cfg)
    sv = np.linalg.svd(W, compute_uv=False)
    if sv[-1] <= RANK_RTOL * sv[0]:
        return None
    m = W.shape[1]
    c = np.zeros(m + 1)
    c[-1] = -1.0
    A_eq = np.zeros((7, m + 1))
    A_eq[:6, :m] = W
    A_eq[6, :m] = 1.0
    b_eq = np.zeros(7)
    b_eq[6] = 1.0
    A_ub = np.hstack([-np.eye(m), np.ones((m, 1))])
    res = linprog(c, A_ub=A_ub, b_ub=np.zeros(m), A_eq=A_eq, b_eq=b_eq, method="highs")
    if res.status != 0 or -res.fun <= _LP_MARGIN / m:
        return None
    F = cone_generators(cfg.mu, cfg.gamma, cfg.num_facets)
    alpha = res.x[:m].reshape(points.shape[0], -1)
    return np.concatenate([F @ a for a in alpha])
