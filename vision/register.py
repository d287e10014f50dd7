"""A known object's pose on the table from the points seen of it: ICP over the table's three
degrees of freedom (pure numpy/scipy).

An object at rest on a table sits in one of its stable poses (Moll & Erdmann 2002; trimesh's
``compute_stable_poses``) at some place and yaw, so its pose has three unknowns, not six. Each
stable pose is tried from several yaws, with the model's centroid under the points' centroid,
and refined by point-to-point ICP (Besl & McKay 1992) restricted to a rotation about the table
normal and a translation along the table: every seen point is paired with its nearest model
point, the worst tenth of the pairs is dropped (the trimmed ICP of Chetverikov et al. 2002),
and the best planar rigid motion of the rest is solved in closed form. The start with the
lowest residual wins.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh

from sawyer_grasp_common.errors import InputError
from vision.box import plane_basis
from vision.segment import Plane

#: Seen points used (a random subset of larger clouds).
MAX_POINTS = 1500


@dataclass(frozen=True)
class Registration:
    """The fitted pose.

    Attributes
    ----------
    T_world_obj : (4, 4) float
        The mesh frame in the world.
    rmse : float
        Root mean square distance of the kept pairs, m.
    stable_pose : int or None
        Index of the stable pose it rests in (None: refined from a given pose,
        :func:`refine_on_table`, whose resting pose was not searched).
    """

    T_world_obj: np.ndarray
    rmse: float
    stable_pose: int | None


def register_on_table(
    points: np.ndarray,
    mesh: trimesh.Trimesh,
    plane: Plane,
    stable_poses: np.ndarray,
    rng: np.random.Generator,
    yaw_starts: int = 12,
    iterations: int = 40,
    height_tolerance: float = 0.01,
) -> Registration:
    """Fit ``mesh`` to the seen ``points`` (n, 3, world) resting on ``plane``.

    Parameters
    ----------
    stable_poses : (p, 4, 4) float
        Transforms that put the mesh at rest on z = 0 (as :class:`ObjectCandidates` holds).
    height_tolerance : float
        Stable poses whose height differs more from the seen top are not tried, m.

    Raises
    ------
    InputError
        Too few points, or no stable pose of the seen height.
    """
    from scipy.spatial import cKDTree

    seen = np.asarray(points, dtype=np.float64)
    if len(seen) < 10:
        raise InputError(f"only {len(seen)} points of the object: too few to register it")
    model = np.asarray(mesh.sample(4000, seed=int(rng.integers(2**31))))
    if len(seen) > MAX_POINTS:
        seen = seen[rng.choice(len(seen), MAX_POINTS, replace=False)]
    T_table = _table_frame(plane)  # table axes in the world: e1, e2, normal
    local = (seen - T_table[:3, 3]) @ T_table[:3, :3]  # seen points in the table frame
    top = float(np.quantile(local[:, 2], 0.995))
    best: Registration | None = None
    for s, T_rest in enumerate(np.asarray(stable_poses)):
        resting = model @ T_rest[:3, :3].T + T_rest[:3, 3]  # table frame, on z = 0
        if abs(resting[:, 2].max() - top) > height_tolerance:
            continue  # a resting pose of another height than the one seen
        tree = cKDTree(resting)
        for yaw in np.arange(yaw_starts) * 2 * np.pi / yaw_starts:
            fit = _planar_icp(local, resting, tree, yaw, iterations)
            if best is None or fit[2] < best.rmse:
                T_move = np.eye(4)
                T_move[:3, :3] = _rot_z(fit[0])
                T_move[:3, 3] = (*fit[1], 0.0)
                best = Registration(T_table @ np.linalg.inv(T_move) @ T_rest, fit[2], s)
    if best is None:
        raise InputError(
            f"no resting pose of the known mesh is {100 * top:.1f} cm tall, as the object seen "
            "(another object, or the wrong mesh?)"
        )
    return best


def refine_on_table(
    points: np.ndarray,
    mesh: trimesh.Trimesh,
    plane: Plane,
    T_world_obj: np.ndarray,
    eye: np.ndarray,
    rng: np.random.Generator,
    iterations: int = 40,
    model_points: int = 4000,
) -> Registration:
    """Refine a pose guess of ``mesh`` (an AR tag's, say) to the seen ``points`` (n, 3, world)
    over the table's three degrees of freedom: one trimmed planar ICP started at the guess.

    The local counterpart of :func:`register_on_table`: no search over resting poses and yaws,
    so it keeps the guess's resting pose and converges to the nearest fit (a guess within a
    centimetre and a few degrees of the truth, as a calibrated tag gives, is well inside the
    basin of any but a nearly symmetric shape). The model is the part of the mesh the camera
    at ``eye`` sees at the guess, and points are paired both ways (each seen point with its
    nearest model point and each model point with its nearest seen point): seen one way only,
    a flat top face slides freely within its own outline, since its inner points have near
    partners wherever it is.

    Parameters
    ----------
    T_world_obj : (4, 4) float
        The guess, world frame.
    eye : (3,) float
        The camera's position, world frame, m.
    iterations : int
        At most; it stops sooner once a step moves the pose by less than a micrometre and a
        microradian.
    model_points : int
        Points sampled on the mesh before the unseen ones are dropped.

    Returns
    -------
    Registration
        The refined pose (``stable_pose`` None) and its trimmed RMSE (seen to model), m.

    Raises
    ------
    InputError
        Too few points.
    """
    seen = np.asarray(points, dtype=np.float64)
    if len(seen) < 10:
        raise InputError(f"only {len(seen)} points of the object: too few to register it")
    if len(seen) > MAX_POINTS:
        seen = seen[rng.choice(len(seen), MAX_POINTS, replace=False)]
    guess = np.asarray(T_world_obj, dtype=np.float64)
    model = visible_points(mesh, guess, np.asarray(eye, dtype=np.float64), rng, model_points)
    if len(model) < 10:
        raise InputError("the camera sees too little of the mesh at the guessed pose")
    T_table = _table_frame(plane)
    to_table = np.linalg.inv(T_table)
    model_local = model @ to_table[:3, :3].T + to_table[:3, 3]
    local = (seen - T_table[:3, 3]) @ T_table[:3, :3]
    theta, t, rmse = _two_way_icp(local, model_local, iterations)
    T_move = np.eye(4)
    T_move[:3, :3] = _rot_z(theta)
    T_move[:3, 3] = (*t, 0.0)
    return Registration(T_table @ np.linalg.inv(T_move) @ to_table @ guess, rmse, None)


def visible_points(
    mesh: trimesh.Trimesh,
    T_world_obj: np.ndarray,
    eye: np.ndarray,
    rng: np.random.Generator,
    count: int = 4000,
) -> np.ndarray:
    """(m, 3) float, world: points sampled on ``mesh`` at ``T_world_obj`` that a camera at
    ``eye`` sees (facing it, and the ray to it clear of the mesh)."""
    surface, faces = trimesh.sample.sample_surface(mesh, count, seed=int(rng.integers(2**31)))
    p = surface @ T_world_obj[:3, :3].T + T_world_obj[:3, 3]
    n = mesh.face_normals[faces] @ T_world_obj[:3, :3].T
    to_eye = eye - p
    facing = np.einsum("ij,ij->i", n, to_eye) > 0
    p, to_eye = p[facing], to_eye[facing]
    dirs = to_eye / np.linalg.norm(to_eye, axis=1, keepdims=True)
    moved = mesh.copy()
    moved.apply_transform(T_world_obj)
    blocked = moved.ray.intersects_any(p + 1e-5 * dirs, dirs)
    return np.asarray(p[~blocked])


def _table_frame(plane: Plane) -> np.ndarray:
    """(4, 4): the table's frame in the world (axes e1, e2 along it, z its normal)."""
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = plane_basis(plane.normal), plane.normal * plane.offset
    return T


def _rot_z(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _two_way_icp(
    seen: np.ndarray, model: np.ndarray, iterations: int
) -> tuple[float, np.ndarray, float]:
    """As :func:`_planar_icp` from the identity, pairing both ways: the seen-to-model pairs
    trimmed to their best nine tenths (the seen points' outliers), the model-to-seen pairs all
    kept (the model's points without a near seen partner are what pulls a face back under its
    outline). Returns (theta, t, rmse of the seen-to-model pairs)."""
    from scipy.spatial import cKDTree

    model_tree = cKDTree(model)
    theta, t, rmse = 0.0, np.zeros(2), math.inf
    for _ in range(iterations):
        moved = seen @ _rot_z(theta).T + (*t, 0.0)
        d_fwd, i_fwd = model_tree.query(moved)
        _, i_back = cKDTree(moved).query(model)
        fwd = d_fwd <= np.quantile(d_fwd, 0.9)
        a = np.concatenate([seen[fwd, :2], seen[i_back, :2]])
        b = np.concatenate([model[i_fwd[fwd], :2], model[:, :2]])
        step_theta, step_t = theta, t
        theta, t = _planar_fit(a, b)
        rmse = float(np.sqrt(np.mean(d_fwd[fwd] ** 2)))
        if abs(theta - step_theta) < 1e-6 and float(np.linalg.norm(t - step_t)) < 1e-6:
            break
    return theta, t, rmse


def _planar_fit(a: np.ndarray, b: np.ndarray) -> tuple[float, np.ndarray]:
    """The rotation angle and shift (closed form) best taking 2-D points ``a`` onto ``b``."""
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    H = (a - ca).T @ (b - cb)
    theta = float(np.arctan2(H[0, 1] - H[1, 0], H[0, 0] + H[1, 1]))
    return theta, cb - _rot_z(theta)[:2, :2] @ ca


def _planar_icp(
    seen: np.ndarray, model: np.ndarray, tree: object, yaw: float, iterations: int
) -> tuple[float, np.ndarray, float]:
    """Rotation ``theta`` about z and shift ``t`` (xy) taking the seen points (table frame) onto
    the resting model: model ~ R(theta) seen + t. Returns (theta, t, rmse)."""
    theta = yaw
    rotated = seen @ _rot_z(theta).T
    t = model[:, :2].mean(axis=0) - rotated[:, :2].mean(axis=0)
    rmse = np.inf
    for _ in range(iterations):
        moved = seen @ _rot_z(theta).T + (*t, 0.0)
        dist, idx = tree.query(moved)  # type: ignore[attr-defined]
        keep = dist <= np.quantile(dist, 0.9)
        a, b = seen[keep, :2], model[idx[keep], :2]
        ca, cb = a.mean(axis=0), b.mean(axis=0)
        H = (a - ca).T @ (b - cb)
        theta = float(np.arctan2(H[0, 1] - H[1, 0], H[0, 0] + H[1, 1]))
        R = _rot_z(theta)[:2, :2]
        t = cb - R @ ca
        new = float(np.sqrt(np.mean(dist[keep] ** 2)))
        if abs(rmse - new) < 1e-7:
            break
        rmse = new
    return theta, t, rmse
