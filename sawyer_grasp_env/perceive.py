"""Perception scenes: a bundled object at a random pose on the simulated table, seen by the
simulated RGB-D camera, estimated by :mod:`vision`, compared with the truth.

Errors: ``position_m`` (the box centre for the cube, the mesh origin for a registered mesh),
``yaw_deg`` (modulo the object's symmetry: 90 degrees for a square footprint, 180 for a box, 0
for a mesh symmetric about its table normal), ``size_m`` (the largest edge error of the fitted
box for the cube; for a registered mesh, whose size is known, the error of its height above
the table as the camera measures it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import trimesh

from sawyer_grasp_common.errors import InputError
from sawyer_grasp_env.sim.camera import CameraConfig, add_noise, camera_pose, render_depth
from vision.pipeline import Perception, perceive

SCENES = ("cube", "pawn", "nozzle")


@dataclass(frozen=True)
class SceneResult:
    """One perceived scene.

    Attributes
    ----------
    scene : str
    seed : int
    estimate, truth : dict
        ``size_m`` (3,), ``position_m`` (3,), ``yaw_deg``, and the pose ``T_world_obj``.
    errors : dict
        ``size_m``, ``position_m``, ``yaw_deg``.
    perception : Perception
    depth : (h, w) float
        The image perceived (with noise when on).
    T_world_cam : (4, 4) float
    notes : list of str
    """

    scene: str
    seed: int
    estimate: dict[str, Any]
    truth: dict[str, Any]
    errors: dict[str, float]
    perception: Perception
    depth: np.ndarray
    T_world_cam: np.ndarray
    notes: list[str] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        """The record ``perceive --json`` prints (poses as nested lists)."""

        def clean(d: dict[str, Any]) -> dict[str, Any]:
            return {
                k: np.asarray(v).tolist() if isinstance(v, np.ndarray) else v for k, v in d.items()
            }

        return {
            "scene": self.scene,
            "seed": self.seed,
            "estimate": clean(self.estimate),
            "truth": clean(self.truth),
            "errors": self.errors,
            "objects_in_view": self.perception.objects_in_view,
            "notes": self.notes,
        }


def place_scene(sim: Any, stable: Any, rng: np.random.Generator) -> np.ndarray:
    """Put the simulator's object at a random stable pose, place and yaw in the workspace (the
    env's ranges); returns its true pose."""
    from scipy.spatial.transform import Rotation

    from sawyer_grasp_env.config import EnvConfig

    env = EnvConfig()
    pose = int(rng.choice(len(stable.stable_probs), p=stable.stable_probs))
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec([0, 0, rng.uniform(-math.pi, math.pi)]).as_matrix()
    T[:3, 3] = (rng.uniform(*env.workspace_x), rng.uniform(*env.workspace_y), sim.cfg.table_height)
    return np.asarray(sim.place_object(T @ stable.stable_poses[pose], settle_time=0.3))


def workspace_centre(table_height: float) -> np.ndarray:
    """(3,) float: the centre of the env's workspace on the table, m."""
    from sawyer_grasp_env.config import EnvConfig

    env = EnvConfig()
    return np.array([np.mean(env.workspace_x), np.mean(env.workspace_y), table_height])


def perceive_scene(
    scene: str, seed: int, camera: CameraConfig | None = None, sim: Any = None
) -> SceneResult:
    """Place, render, perceive and compare one seeded scene (``sim``: reuse a simulator of the
    scene's object)."""
    import meshes
    from sawyer_grasp_env.candidates import object_candidates
    from sawyer_grasp_env.sim import GraspSimulator

    if scene not in SCENES:
        raise InputError(f"scene must be one of {', '.join(SCENES)}, got {scene!r}")
    cam = camera or CameraConfig()
    rng = np.random.default_rng(seed)
    mesh = meshes.load(meshes.bundled_path(scene)).mesh
    stable = object_candidates(mesh)
    own = sim is None
    sim = sim or GraspSimulator(mesh)
    try:
        T_true = place_scene(sim, stable, rng)
        centre = workspace_centre(sim.cfg.table_height)
        T_cam = camera_pose(cam, centre)
        depth = render_depth(sim.client, cam, T_cam)
    finally:
        if own:
            sim.close()
    if cam.noise:
        depth = add_noise(depth, cam, rng)
    is_box = scene == "cube"
    seen = perceive(
        depth,
        cam.intrinsics,
        T_cam,
        rng,
        centre=centre,
        box=is_box,
        mesh=None if is_box else mesh,
        stable_poses=None if is_box else stable.stable_poses,
    )
    estimate, truth, errors = compare(seen, mesh, T_true, is_box)
    return SceneResult(scene, seed, estimate, truth, errors, seen, depth, T_cam, seen.notes)


def compare(
    seen: Perception, mesh: trimesh.Trimesh, T_true: np.ndarray, is_box: bool
) -> tuple[dict[str, Any], dict[str, Any], dict[str, float]]:
    """Estimate, truth and errors (see the module docstring)."""
    true_size = _resting_extents(mesh, T_true)
    true_centre = T_true[:3, :3] @ mesh.bounds.mean(axis=0) + T_true[:3, 3]
    true_yaw = _yaw(T_true[:3, :3] @ _footprint_axis(mesh, T_true))
    if is_box:
        box = seen.box
        est_pos, true_pos = box.T_world_box[:3, 3], true_centre
        period = 90.0 if abs(true_size[0] - true_size[1]) < 1e-4 else 180.0
        yaw_err = _angle_mod(np.degrees(box.yaw - true_yaw), period)
        size_err = float(np.max(np.abs(box.size - true_size)))
        # both reported within one symmetry period around 0, so that they read alike
        est_yaw, est_T = _fold(box.yaw, period), box.T_world_box
        true_yaw = _fold(true_yaw, period)
    else:
        assert seen.registration is not None
        est_T = seen.registration.T_world_obj
        est_pos, true_pos = est_T[:3, 3], T_true[:3, 3]
        R_err = est_T[:3, :3].T @ T_true[:3, :3]
        yaw_err = 0.0 if _symmetric_about_up(mesh, T_true) else _rotation_deg(R_err)
        top = float(np.quantile(seen.plane.height(seen.points), 0.995))
        size_err = abs(top - float(true_size[2]))
        est_yaw = _yaw(est_T[:3, :3] @ _footprint_axis(mesh, T_true))
    estimate = {
        "size_m": seen.box.size if is_box else _resting_extents(mesh, est_T),
        "position_m": est_pos,
        "yaw_deg": float(np.degrees(est_yaw)),
        "T_world_obj": est_T,
    }
    truth = {
        "size_m": true_size,
        "position_m": true_pos,
        "yaw_deg": float(np.degrees(true_yaw)),
        "T_world_obj": T_true,
    }
    errors = {
        "size_m": size_err,
        "position_m": float(np.linalg.norm(est_pos - true_pos)),
        "yaw_deg": float(yaw_err),
    }
    return estimate, truth, errors


def _resting_extents(mesh: trimesh.Trimesh, T: np.ndarray) -> np.ndarray:
    """(3,): the mesh's extents along its frame's axes at pose ``T``: the two lying along the
    table (longer first), then the height (for a box in its own frame, its edges)."""
    R = T[:3, :3]
    v = mesh.vertices @ R.T
    flat = [float(np.ptp(v @ R[:, k])) for k in range(3) if abs(R[2, k]) < 0.5]
    sides = sorted(flat, reverse=True)[:2] + [0.0] * (2 - len(flat))
    return np.array([sides[0], sides[1], float(np.ptp(v[:, 2]))])


def _footprint_axis(mesh: trimesh.Trimesh, T: np.ndarray) -> np.ndarray:
    """The mesh-frame direction that lies along the footprint's longer side at pose ``T``:
    for a box, one of its face normals parallel to the table."""
    R = T[:3, :3]
    candidates = [R[:, k] for k in range(3) if abs(R[2, k]) < 0.5]
    world_axis = candidates[0] if candidates else np.array([1.0, 0, 0])
    return np.asarray(R.T @ world_axis)


def _yaw(direction: np.ndarray) -> float:
    return float(math.atan2(direction[1], direction[0]))


def _fold(yaw: float, period_deg: float) -> float:
    """``yaw`` (rad) moved by whole symmetry periods into (-period / 2, period / 2]."""
    p = np.radians(period_deg)
    return float(yaw - p * np.ceil((yaw - p / 2) / p))


def _angle_mod(deg: float, period: float) -> float:
    """|deg| folded into [0, period / 2]."""
    r = deg % period
    return float(min(r, period - r))


def _rotation_deg(R: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0))))


def _symmetric_about_up(mesh: trimesh.Trimesh, T: np.ndarray) -> bool:
    """The mesh is a surface of revolution whose axis is vertical at pose ``T``."""
    if mesh.symmetry != "radial" or mesh.symmetry_axis is None:
        return False
    return bool(abs((T[:3, :3] @ mesh.symmetry_axis)[2]) > 0.99)


def camera_trials(
    camera: dict[str, Any],
    tip_poses: list[np.ndarray],
    widths: list[float],
    cfg: Any,
    trials: int,
    progress: Any = None,
) -> list[Any]:
    """Execute grasps planned on a camera estimate on the true object of its scene.

    The scene is rebuilt from its seed (the object at the pose ``perceive`` put it), and each
    grasp's tip pose goes to the world through the *estimated* object pose, as on a robot: the
    perception error is the calibration error. Every trial starts from the same settled state,
    so trials repeat the outcome unless the simulator's own pose noise is set.

    Parameters
    ----------
    camera : dict
        A plan's ``camera`` block (:func:`analytic_planner.camera_plan.camera_block`).
    tip_poses : list of (4, 4) float
        Tip poses in the estimate's frame.
    """
    import meshes
    from sawyer_grasp_env.candidates import object_candidates
    from sawyer_grasp_env.sim import GraspSimulator
    from sawyer_grasp_env.sim.trials import GraspTrials

    mesh = meshes.load(meshes.bundled_path(camera["scene"])).mesh
    stable = object_candidates(mesh)
    T_est = np.asarray(camera["T_world_obj"], dtype=float)
    rng = np.random.default_rng(int(camera["seed"]))
    out = []
    with GraspSimulator(mesh, cfg) as sim:
        place_scene(sim, stable, rng)
        noise = np.random.default_rng([int(camera["seed"]), 1])
        for i, (T, w) in enumerate(zip(tip_poses, widths, strict=True)):
            outcomes = []
            for _ in range(trials):
                T_noisy = sim.believed_object_pose(noise) @ np.linalg.inv(sim.T_world_obj0)
                T_believed = T_noisy @ T_est  # the motion check's object box is here too
                outcomes.append(
                    sim.execute(T_believed @ T, planned_width=float(w), T_world_obj=T_believed)
                )
                if progress:
                    progress(len(out) * trials + len(outcomes), len(tip_poses) * trials)
            out.append(GraspTrials(i, outcomes, sim.cfg.place))
    return out
