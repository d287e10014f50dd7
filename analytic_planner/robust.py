"""Robust force closure (handout section 1.2.3; Dex-Net 1.0): P(force closure) under disturbance.

Three disturbance models, each a Monte Carlo estimate over ``n_samples`` draws per grasp:

* ``"contacts"``: each contact moves by N(0, sigma^2 I) and is projected back to the nearest
  surface point (normal = that face's outward normal).
* ``"tangent"``: the same, but the noise lies in each contact's tangent plane.
* ``"pose"``: the gripper tip pose is perturbed, ``T' = T exp(delta^)`` with
  ``delta = (v, w)``, ``v ~ N(0, sigma_t^2 I)``, ``w ~ N(0, sigma_r^2 I)`` (the Dex-Net way), and
  the contacts are found again by closing the jaws: each finger moves from half the opening along
  the tip's y axis toward the centre, and touches at the first surface crossing.

The default is ``"pose"``: it models what actually goes wrong on the robot (the whole gripper is
misplaced relative to the object and the fingers then close wherever they land). Default sigmas
(:class:`analytic_planner.config.RobustConfig`): 5 mm per contact and 5 mm / 0.05 rad for the pose.
The calibration the handout uses (an AR tag seen by a wrist or head camera, then MoveIt
execution) misplaces the object by a few millimetres and a few degrees; Dex-Net uses 5 mm for
grasp translation. Larger sigmas push every grasp toward 0, smaller ones make the metric binary.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from analytic_planner._types import FloatArray
from analytic_planner.closure import force_closure
from analytic_planner.config import GraspConfig, RobustConfig
from analytic_planner.contacts import MIN_CONTACT_SEPARATION, as_grasps
from analytic_planner.poses import tip_poses_from_contacts
from meshes.proximity import SurfaceProjector
from meshes.rays import first_hits
from sawyer_grasp_common.errors import InputError


class RobustResult(NamedTuple):
    """Monte Carlo estimate of P(force closure).

    Attributes
    ----------
    probability : (n,) float
        Fraction of perturbed grasps in force closure.
    stderr : (n,) float
        Its standard error ``sqrt(p (1 - p) / n_samples)``.
    """

    probability: FloatArray
    stderr: FloatArray


def robust_force_closure(
    mesh: trimesh.Trimesh,
    points: object,
    normals: object,
    config: GraspConfig | None = None,
    *,
    rng: np.random.Generator,
    tip_poses: object | None = None,
) -> RobustResult:
    """Probability that a grasp stays in force closure under the disturbance of ``robust``.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        The object, outward-wound, object frame (see :func:`meshes.load`).
    points, normals : (k, 3) or (n, k, 3) array_like
        Contacts (metres) and outward normals, object frame; ``"pose"`` (closing parallel jaws)
        needs k = 2, the contact disturbances take any k.
    config : GraspConfig, optional
        Contact model for the force-closure test; ``config.robust`` is the disturbance model.
    rng : numpy.random.Generator
        Source of every draw.
    tip_poses : (4, 4) or (n, 4, 4) array_like, optional
        Tip poses for ``"pose"``; by default the course convention with a downward approach.

    Returns
    -------
    RobustResult
        Arrays of shape (n,), or 0-d for one grasp.
    """
    cfg = config or GraspConfig()
    rc = cfg.robust
    g = as_grasps(points, normals)
    k = g.points.shape[1]
    if rc.perturbation == "pose" and k != 2:
        raise InputError(f"the pose disturbance closes two jaws: it needs 2 contacts, got {k}")
    n, s = g.points.shape[0], rc.n_samples
    if rc.perturbation == "pose":
        T = _tip_poses(tip_poses, g.points)
        P, N, ok = _close_jaws(mesh, _perturb_poses(T, rc, s, rng), rc.jaw_opening)
    else:
        P, N = _perturb_contacts(SurfaceProjector(mesh), g.points, g.normals, rc, rng)
        ok = np.ones(P.shape[0], dtype=bool)
    gaps = np.linalg.norm(P[:, :, None] - P[:, None, :], axis=-1)
    gaps[:, np.arange(k), np.arange(k)] = np.inf
    ok &= gaps.min(axis=(1, 2)) > MIN_CONTACT_SEPARATION
    closed = np.zeros(P.shape[0], dtype=bool)
    if np.any(ok):
        closed[ok] = force_closure(P[ok], N[ok], cfg)
    p = closed.reshape(n, s).mean(axis=1)
    se = np.sqrt(p * (1.0 - p) / s)
    return RobustResult(p, se) if g.batched else RobustResult(p[0], se[0])


def _tip_poses(tip_poses: object | None, points: FloatArray) -> FloatArray:
    if tip_poses is None:
        return tip_poses_from_contacts(points)
    T = np.asarray(tip_poses, dtype=np.float64)
    T = T[None] if T.ndim == 2 else T
    if T.shape != (points.shape[0], 4, 4) or not np.all(np.isfinite(T)):
        raise InputError(f"tip_poses must be finite ({points.shape[0]}, 4, 4), got {T.shape}")
    return T


def _perturb_contacts(
    projector: SurfaceProjector,
    points: FloatArray,
    normals: FloatArray,
    rc: RobustConfig,
    rng: np.random.Generator,
) -> tuple[FloatArray, FloatArray]:
    n, s = points.shape[0], rc.n_samples
    k = points.shape[1]
    noise = rng.standard_normal((n, s, k, 3)) * rc.sigma_contact
    if rc.perturbation == "tangent":
        nrm = normals[:, None]
        noise -= np.sum(noise * nrm, axis=-1, keepdims=True) * nrm
    moved = (points[:, None] + noise).reshape(-1, 3)
    proj = projector.project(moved)
    return proj.points.reshape(n * s, k, 3), proj.normals.reshape(n * s, k, 3)


def se3_exp(xi: FloatArray) -> FloatArray:
    """Exponential map of twists ``xi = (v, w)`` (n, 6) to poses (n, 4, 4)."""
    v, w = xi[:, :3], xi[:, 3:]
    theta = np.linalg.norm(w, axis=-1)[:, None, None]
    W = np.zeros((len(xi), 3, 3))
    W[:, 0, 1], W[:, 0, 2], W[:, 1, 2] = -w[:, 2], w[:, 1], -w[:, 0]
    W -= W.transpose(0, 2, 1)
    small = theta < 1e-8
    t = np.where(small, 1.0, theta)
    a = np.where(small, 0.5, (1.0 - np.cos(t)) / t**2)
    b = np.where(small, 1.0 / 6.0, (t - np.sin(t)) / t**3)
    V = np.eye(3) + a * W + b * (W @ W)
    T = np.tile(np.eye(4), (len(xi), 1, 1))
    T[:, :3, :3] = Rotation.from_rotvec(w).as_matrix()
    T[:, :3, 3] = np.einsum("nij,nj->ni", V, v)
    return T


def _perturb_poses(T: FloatArray, rc: RobustConfig, s: int, rng: np.random.Generator) -> FloatArray:
    xi = rng.standard_normal((T.shape[0], s, 6))
    xi[..., :3] *= rc.sigma_translation
    xi[..., 3:] *= rc.sigma_rotation
    delta = se3_exp(xi.reshape(-1, 6)).reshape(T.shape[0], s, 4, 4)
    return np.asarray((T[:, None] @ delta).reshape(-1, 4, 4))


def _close_jaws(
    mesh: trimesh.Trimesh, T: FloatArray, opening: float
) -> tuple[FloatArray, FloatArray, np.ndarray]:
    """Contacts of two fingers closing along each pose's y axis from ``opening`` apart.

    Returns points, outward normals (m, 2, 3) and whether both fingers found a front face.
    """
    centre, y = T[:, :3, 3], T[:, :3, 1]
    P = np.zeros((len(T), 2, 3))
    N = np.zeros((len(T), 2, 3))
    ok = np.ones(len(T), dtype=bool)
    for finger, sign in enumerate((-1.0, 1.0)):
        origins = centre + sign * 0.5 * opening * y
        dirs = -sign * y
        hits = first_hits(mesh, origins, dirs)
        found = hits.hit
        P[found, finger] = hits.points[found]
        N[found, finger] = mesh.face_normals[hits.faces[found]]
        along = np.einsum("ni,ni->n", P[:, finger] - origins, dirs)
        front = np.einsum("ni,ni->n", N[:, finger], dirs) < 0
        ok &= found & front & (along <= opening)
    return P, N, ok
