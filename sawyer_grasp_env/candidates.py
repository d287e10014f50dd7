"""Per-object grasp candidates and resting poses, computed once and cached on disk.

Candidates are every collision-free (contact pair, approach) of one round of the analytic
planner's pipeline (:func:`analytic_planner.candidates.scored_candidates`) in the object frame,
without the table check (the table depends on the resting pose, so the environment applies it in
the world at each reset), scored with all three metrics.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import tempfile
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np
import trimesh

from analytic_planner.candidates import PLAN_STAGES, Candidates, for_gripper, scored_candidates
from analytic_planner.config import GraspConfig, PlannerConfig, RobustConfig
from analytic_planner.gripper import GripperSpec
from analytic_planner.progress import stage_bar
from analytic_planner.scoring import Scores
from meshes.mass import center_of_mass
from sawyer_grasp_common.errors import InputError
from sawyer_grasp_env.sim.process import cache_dir

#: The arrays of a cache file beside the table's: the resting poses and per-pose gravity.
POSE_FIELDS = ("stable_poses", "stable_probs", "pose_gravity_resistance")


@dataclass(frozen=True)
class ObjectCandidates:
    """Scored collision-free grasps of one object, object frame: the planner's candidate
    table and the object's resting poses.

    Attributes
    ----------
    grasps : Candidates
        The table (:class:`analytic_planner.candidates.Candidates`): contacts, normals, tip
        poses and every score; the properties below are its columns.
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

    grasps: Candidates
    stable_poses: np.ndarray
    stable_probs: np.ndarray
    pose_gravity_resistance: np.ndarray

    @property
    def points(self) -> np.ndarray:
        """(n, 2, 3) float: contacts, object frame, metres."""
        return self.grasps.points

    @property
    def normals(self) -> np.ndarray:
        """(n, 2, 3) float: outward normals, object frame."""
        return self.grasps.normals

    @property
    def T_obj_tip(self) -> np.ndarray:
        """(n, 4, 4) float: tip poses, object frame."""
        return self.grasps.T_obj_tip

    @property
    def width(self) -> np.ndarray:
        """(n,) float: contact distance, metres."""
        return self.grasps.width

    @property
    def force_closure(self) -> np.ndarray:
        """(n,) bool."""
        return np.asarray(self.grasps.scores.force_closure)

    @property
    def gravity_resistance(self) -> np.ndarray:
        """(n,) float, newtons, upright."""
        return np.asarray(self.grasps.scores.gravity_resistance)

    @property
    def ferrari_canny(self) -> np.ndarray:
        """(n,) float."""
        return np.asarray(self.grasps.scores.ferrari_canny)

    @property
    def robust_force_closure(self) -> np.ndarray:
        """(n,) float."""
        return np.asarray(self.grasps.scores.robust_force_closure)

    def arrays(self) -> dict[str, np.ndarray]:
        """Every array by name (a cache file's content; :meth:`from_arrays` reads it)."""
        g = self.grasps
        out = {"points": g.points, "normals": g.normals, "T_obj_tip": g.T_obj_tip}
        out |= {f"score_{k}": np.asarray(v) for k, v in vars(g.scores).items()}
        return out | {k: getattr(self, k) for k in POSE_FIELDS}

    @classmethod
    def from_arrays(cls, data: Mapping[str, np.ndarray]) -> ObjectCandidates:
        scores = Scores(**{f.name: data[f"score_{f.name}"] for f in fields(Scores)})
        table = Candidates(data["points"], data["normals"], data["T_obj_tip"], scores)
        return cls(table, *(data[k] for k in POSE_FIELDS))


def _key(mesh: trimesh.Trimesh, pairs: int, gripper: GripperSpec) -> str:
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(mesh.vertices).tobytes())
    h.update(np.ascontiguousarray(mesh.faces).tobytes())
    planner = asdict(_planner(pairs))
    del planner["refill_rounds"]  # plan_grasps' ranking loop: the candidates do not use it
    settings = {
        "pairs": pairs,
        "planner": planner,
        "grasp": asdict(for_gripper(_grasp_model(mesh), gripper)),
        "gripper": asdict(gripper),
        "v": 3,  # 3: the whole table (every score) in the file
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
            return ObjectCandidates.from_arrays(data)
    cands = _compute(mesh, pairs, spec)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".npz")
    os.close(fd)
    np.savez(tmp, allow_pickle=False, **cands.arrays())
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
    gcfg = _grasp_model(mesh)
    table, _ = scored_candidates(
        mesh, _planner(pairs), gcfg, spec, rng, say=say, first_only=False, mc_samples=0
    )
    if table is None:
        raise InputError("no collision-free grasp candidate on this object")
    poses, probs = trimesh.poses.compute_stable_poses(mesh, n_samples=1, threshold=0.02)
    return ObjectCandidates(
        table,
        np.asarray(poses),
        np.asarray(probs) / np.sum(probs),
        table.pose_gravity(gcfg, poses),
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
