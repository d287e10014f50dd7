"""Per-object grasp candidates and resting poses, computed once and cached on disk.

Candidates are every collision-free (contact pair, approach) of the analytic planner in the
object frame, without the table check (the table depends on the resting pose, so the environment
applies it in the world at each reset), scored with all three metrics.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import tempfile
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import trimesh

from analytic_planner.config import GraspConfig, RobustConfig
from analytic_planner.contact_batch import ContactBatch
from analytic_planner.gravity import batch_gravity_resistance
from analytic_planner.gripper import GripperSpec
from analytic_planner.planner import (
    PLAN_STAGES,
    PlannerConfig,
    collect_pairs,
    collision_free_poses,
)
from analytic_planner.progress import stage_bar
from analytic_planner.scoring import score_grasps
from meshes.errors import InputError
from meshes.mass import center_of_mass
from sawyer_grasp_env.sim.process import cache_dir

FIELDS = (
    "points",
    "normals",
    "T_obj_tip",
    "width",
    "force_closure",
    "gravity_resistance",
    "ferrari_canny",
    "robust_force_closure",
    "stable_poses",
    "stable_probs",
    "pose_gravity_resistance",
)


@dataclass(frozen=True)
class ObjectCandidates:
    """Scored collision-free grasps of one object, object frame (arrays indexed by grasp).

    Attributes
    ----------
    points, normals : (n, 2, 3) float
    T_obj_tip : (n, 4, 4) float
    width, gravity_resistance, ferrari_canny, robust_force_closure : (n,) float
    force_closure : (n,) bool
    stable_poses : (p, 4, 4) float
        Transforms that put the object at rest on the plane z = 0 (trimesh's stable poses).
    stable_probs : (p,) float
        Their probabilities, summing to 1.
    pose_gravity_resistance : (p, n) float
        Gravity resistance of each grasp with the object resting in each stable pose: gravity
        along that pose's world -z expressed in the object frame, about the mesh's centre of
        mass (yaw on the table does not change it). ``gravity_resistance`` is the upright
        (object -z) value of the course convention.
    """

    points: np.ndarray
    normals: np.ndarray
    T_obj_tip: np.ndarray
    width: np.ndarray
    force_closure: np.ndarray
    gravity_resistance: np.ndarray
    ferrari_canny: np.ndarray
    robust_force_closure: np.ndarray
    stable_poses: np.ndarray
    stable_probs: np.ndarray
    pose_gravity_resistance: np.ndarray


def _key(mesh: trimesh.Trimesh, pairs: int, gripper: GripperSpec) -> str:
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(mesh.vertices).tobytes())
    h.update(np.ascontiguousarray(mesh.faces).tobytes())
    planner = asdict(_planner(pairs))
    del planner["refill_rounds"]  # plan_grasps' ranking loop: the candidates do not use it
    settings = {
        "pairs": pairs,
        "planner": planner,
        "grasp": asdict(_grasp_model(mesh)),
        "gripper": asdict(gripper),
        "v": 2,
    }
    h.update(json.dumps(settings, sort_keys=True, default=str).encode())
    return h.hexdigest()[:20]


def _planner(pairs: int) -> PlannerConfig:
    return PlannerConfig(candidates=pairs, table_z=-np.inf, approaches=8, mc_samples=1)


def _grasp_model(mesh: trimesh.Trimesh) -> GraspConfig:
    """The metric model of the candidates: course parameters, the mesh's centre of mass."""
    com = tuple(float(v) for v in center_of_mass(mesh))
    return GraspConfig(robust=RobustConfig(n_samples=50), center_of_mass=com)  # type: ignore[arg-type]


def candidates_cached(
    mesh: trimesh.Trimesh, pairs: int = 300, gripper: GripperSpec | None = None
) -> bool:
    """Whether :func:`object_candidates` would read this mesh's candidates from the cache."""
    key = _key(mesh, pairs, gripper or GripperSpec())
    return (cache_dir() / f"candidates-{key}.npz").exists()


def object_candidates(
    mesh: trimesh.Trimesh, pairs: int = 300, gripper: GripperSpec | None = None
) -> ObjectCandidates:
    """The object's candidates for ``gripper`` (default: slot 3), from the cache when this
    mesh, gripper and configuration were seen."""
    spec = gripper or GripperSpec()
    path = cache_dir() / f"candidates-{_key(mesh, pairs, spec)}.npz"
    if path.exists():
        with np.load(path) as data:
            return ObjectCandidates(**{k: data[k] for k in FIELDS})
    cands = _compute(mesh, pairs, spec)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".npz")
    os.close(fd)
    np.savez(tmp, **asdict(cands))
    os.replace(tmp, path)
    return cands


def _compute(mesh: trimesh.Trimesh, pairs: int, spec: GripperSpec) -> ObjectCandidates:
    """The object's candidates (first use; a progress bar on a terminal)."""
    with stage_bar(PLAN_STAGES, "SawyerGrasp-v0: grasp candidates (first use)") as say:
        return _plan_candidates(mesh, pairs, spec, say)


def _plan_candidates(
    mesh: trimesh.Trimesh, pairs: int, spec: GripperSpec, say: Callable[[str], None]
) -> ObjectCandidates:
    rng = np.random.default_rng(0)  # candidates are a property of the object: fixed seed
    cfg, gcfg = _planner(pairs), _grasp_model(mesh)
    say("sampling")
    contact_pairs = collect_pairs(mesh, cfg, gcfg, spec, rng)
    say("collision checks")
    idx, T, _ = collision_free_poses(mesh, contact_pairs, cfg, gcfg, spec, first_only=False)
    if len(idx) == 0:
        raise InputError("no collision-free grasp candidate on this object")
    P, N = contact_pairs.points[idx], contact_pairs.normals[idx]
    batch = ContactBatch(P, N, gcfg)
    s = score_grasps(
        mesh, P, N, rng=rng, config=gcfg, tip_poses=T, mc_samples=0, stage=say, contacts=batch
    )
    poses, probs = trimesh.poses.compute_stable_poses(mesh, n_samples=1, threshold=0.02)
    per_pose = np.array(
        [
            batch_gravity_resistance(batch, gravity_direction=tuple(R[:3, :3].T @ (0, 0, -1.0)))
            for R in poses
        ]
    ).reshape(len(poses), len(P))
    return ObjectCandidates(
        P,
        N,
        T,
        s.width,
        s.force_closure,
        s.gravity_resistance,
        s.ferrari_canny,
        s.robust_force_closure,
        np.asarray(poses),
        np.asarray(probs) / np.sum(probs),
        per_pose,
    )


def object_files(spec: str) -> list[Path]:
    """Mesh files of an object set (see :attr:`sawyer_grasp_env.config.EnvConfig.objects`)."""
    import meshes

    if spec == "bundled":
        return [meshes.bundled_path(n) for n in meshes.BUNDLED]
    if spec.startswith("random_urdfs"):
        import pybullet_data

        split, _, count = (spec.partition(":")[2] or "all").partition(":")
        if split not in ("all", "train", "test"):
            raise InputError(f"random_urdfs split must be train or test, got {split!r}")
        root = Path(pybullet_data.getDataPath()) / "random_urdfs"
        files = sorted(root.glob("*/*.obj"))
        files = [f for f in files if not f.stem.endswith("_coll")]
        if split == "test":
            files = [f for f in files if f.parent.name.endswith("0")]
        elif split == "train":
            files = [f for f in files if not f.parent.name.endswith("0")]
        return files[: _count(count, spec)] if count else files
    folder = Path(spec)
    if not folder.is_dir():
        raise InputError(
            f"objects must be 'bundled', 'random_urdfs[:train|:test]' or a directory, got {spec!r}"
        )
    files = sorted(
        p for p in folder.iterdir() if p.suffix.lower() in (".obj", ".stl", ".ply", ".off")
    )
    if not files:
        raise InputError(f"no mesh files (.obj/.stl/.ply/.off) in {folder}")
    return files


def _count(text: str, spec: str) -> int:
    """The N of ``random_urdfs:SPLIT:N`` (the first N objects of the split, sorted by name)."""
    if not text.isdigit() or int(text) < 1:
        raise InputError(f"random_urdfs:SPLIT:N needs a whole number N >= 1, got {spec!r}")
    return int(text)


def load_object_mesh(path: Path) -> trimesh.Trimesh:
    """A mesh of an object set; random_urdfs meshes get the scale their URDF gives them."""
    import meshes

    mesh: trimesh.Trimesh = meshes.load(path).mesh
    urdf = path.with_suffix(".urdf")
    if urdf.exists():
        match = re.search(r'scale="([\d.eE+-]+)', urdf.read_text())
        if match:
            mesh = mesh.copy()
            mesh.apply_scale(float(match.group(1)))
    return mesh
