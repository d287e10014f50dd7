"""Per-object grasp candidates and resting poses, computed once and cached on disk.

Candidates are every collision-free (contact pair, approach) of rounds of the analytic planner's
pipeline (:func:`analytic_planner.candidates.scored_candidates`) in the object frame, without the
table check (the table depends on the resting pose, so the environment applies it in the world at
each reset), scored with all three metrics. Rounds are drawn (:class:`CandidateBudget`) until
each likely resting pose has enough candidates the environment could offer in it: on a bulky or
bumpy object a few hundred contact pairs can leave a resting pose with none that approaches from
above and clears the table, and every episode in that pose would offer nothing. This is the
sample-until-enough-grasps rule of antipodal samplers such as Dex-Net's (Mahler et al., 2017),
counted per resting pose.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import re
import tempfile
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np
import trimesh

from analytic_planner.candidates import (
    PLAN_STAGES,
    Candidates,
    clears_table,
    for_gripper,
    scored_candidates,
)
from analytic_planner.config import (
    PREGRASP_OFFSET,
    TABLE_MARGIN,
    GraspConfig,
    PlannerConfig,
    RobustConfig,
)
from analytic_planner.gripper import GripperSpec
from analytic_planner.progress import stage_bar
from analytic_planner.scoring import Scores
from meshes.mass import center_of_mass
from sawyer_grasp_common.errors import InputError
from sawyer_grasp_env.sim.process import atomic_write_text, cache_dir

#: The arrays of a cache file beside the table's: the resting poses and per-pose gravity.
POSE_FIELDS = ("stable_poses", "stable_probs", "pose_gravity_resistance")

#: A candidate approaches from above when its tip z axis points below this (world z).
DOWNWARD = -0.2
#: The environment sets its object down this far above the table (metres) and lets it settle.
DROP_HEIGHT = 5e-4


@dataclass(frozen=True)
class CandidateBudget:
    """How many contact pairs an object's cached candidates are drawn from.

    Attributes
    ----------
    pairs : int
        Contact pairs sampled per round.
    rounds : int
        Rounds at most. 1 is a single round of ``pairs`` (the candidates before refills).
    per_pose : int
        More rounds are drawn while a likely resting pose has fewer than this many candidates
        the environment could offer in it (:func:`offerable`); 0 never draws more than one.
    min_pose_probability : float
        Resting poses less likely than this do not ask for more rounds.
    """

    pairs: int = 300
    rounds: int = 10
    per_pose: int = 16
    min_pose_probability: float = 0.01

    def __post_init__(self) -> None:
        for name in ("pairs", "rounds"):
            value = getattr(self, name)
            if int(value) != value or value < 1:
                raise InputError(f"{name} must be a positive integer, got {value!r}")
        if int(self.per_pose) != self.per_pose or self.per_pose < 0:
            raise InputError(f"per_pose must be a whole number >= 0, got {self.per_pose!r}")
        if not 0 <= self.min_pose_probability <= 1:
            raise InputError(
                f"min_pose_probability must be in [0, 1], got {self.min_pose_probability!r}"
            )


def offerable(
    T_world_tip: np.ndarray,
    width: np.ndarray,
    force_closure: np.ndarray,
    order: Iterable[int],
    spec: GripperSpec,
    *,
    table_z: float,
    travel: float = PREGRASP_OFFSET,
) -> Iterator[int]:
    """The candidates of ``order`` the environment may offer before its robot check: those
    that approach from above, are in force closure and keep every gripper part clear of the
    table (:func:`analytic_planner.candidates.clears_table`, each with its own width), lazily,
    so that a caller wanting a few asks the table check of only as many as it takes.

    Parameters
    ----------
    T_world_tip : (n, 4, 4) float
        Tip poses in the world (or any frame with z up and the table at ``table_z``).
    width : (n,) float
        Contact distances, metres.
    force_closure : (n,) bool
    order : iterable of int
        Candidate indices, in the order asked.
    spec : GripperSpec
    table_z : float
        The table plane's height in the frame of ``T_world_tip``, metres.
    travel : float
        The approach's length from the pre-grasp pose, metres.
    """
    downward = T_world_tip[:, 2, 2] < DOWNWARD
    for i in order:
        if not (downward[i] and force_closure[i]):
            continue
        clear = clears_table(
            spec,
            float(width[i]),
            T_world_tip[i : i + 1],
            travel=travel,
            table_z=table_z,
            margin=TABLE_MARGIN,
        )
        if clear[0]:
            yield int(i)


def offerable_per_pose(
    table: Candidates, poses: np.ndarray, spec: GripperSpec, at_most: int
) -> np.ndarray:
    """(p,) int: per resting pose ((p, 4, 4), object to table frame, resting on z = 0), how
    many of ``table``'s candidates are :func:`offerable` in it, counted up to ``at_most``.

    The environment asks the same of the believed pose at each reset; yaw and position on the
    table change neither the approach's tilt nor the gripper's height, so this is the count it
    finds, up to how the object settles."""
    counts = []
    for T in poses:
        world = T @ table.T_obj_tip
        found = offerable(
            world,
            table.width,
            np.asarray(table.scores.force_closure),
            np.arange(len(table)),
            spec,
            table_z=-DROP_HEIGHT,
        )
        counts.append(sum(1 for _ in itertools.islice(found, at_most)))
    return np.array(counts, dtype=np.int64)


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


def _key(mesh: trimesh.Trimesh, budget: CandidateBudget, gripper: GripperSpec) -> str:
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(mesh.vertices).tobytes())
    h.update(np.ascontiguousarray(mesh.faces).tobytes())
    planner = asdict(_planner(budget.pairs))
    del planner["refill_rounds"]  # plan_grasps' ranking loop: the candidates do not use it
    settings = {
        "pairs": budget.pairs,
        "budget": asdict(budget),
        "planner": planner,
        "grasp": asdict(for_gripper(_grasp_model(mesh), gripper)),
        "gripper": asdict(gripper),
        "v": 4,  # 3: the whole table (every score) in the file; 4: rounds until every pose has some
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
    mesh: trimesh.Trimesh,
    budget: CandidateBudget | None = None,
    gripper: GripperSpec | None = None,
) -> bool:
    """Whether :func:`object_candidates` would answer from the cache (its candidates, or its
    refusal of an object without any)."""
    path = _cache_path(mesh, budget or CandidateBudget(), gripper or GripperSpec())
    return path.exists() or _refusal_path(path).exists()


def cached_refusal(
    mesh: trimesh.Trimesh,
    budget: CandidateBudget | None = None,
    gripper: GripperSpec | None = None,
) -> str | None:
    """Why :func:`object_candidates` refused this object before (it has no candidate for the
    gripper), or None when it did not."""
    path = _refusal_path(_cache_path(mesh, budget or CandidateBudget(), gripper or GripperSpec()))
    return path.read_text().strip() if path.exists() else None


def _cache_path(mesh: trimesh.Trimesh, budget: CandidateBudget, spec: GripperSpec) -> Path:
    return cache_dir() / f"candidates-{_key(mesh, budget, spec)}.npz"


def _refusal_path(path: Path) -> Path:
    return path.with_suffix(".refused.txt")


def object_candidates(
    mesh: trimesh.Trimesh,
    budget: CandidateBudget | None = None,
    gripper: GripperSpec | None = None,
) -> ObjectCandidates:
    """The object's candidates for ``gripper`` (default: slot 3) drawn within ``budget``
    (default :class:`CandidateBudget`), from the cache when this mesh, gripper and
    configuration were seen.

    Raises
    ------
    InputError
        When the object has no collision-free candidate for the gripper. The reason is cached
        too (the candidates are drawn with a fixed seed, so it is a property of the mesh,
        budget and gripper): every later process refuses the object at once.
    """
    spec = gripper or GripperSpec()
    budget = budget or CandidateBudget()
    path = _cache_path(mesh, budget, spec)
    if path.exists():
        with np.load(path) as data:
            return ObjectCandidates.from_arrays(data)
    refused = cached_refusal(mesh, budget, spec)
    if refused is not None:
        raise InputError(refused)
    try:
        cands = _compute(mesh, budget, spec)
    except ValueError as err:
        atomic_write_text(_refusal_path(path), f"{err}\n")
        raise
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".npz")
    os.close(fd)
    np.savez(tmp, allow_pickle=False, **cands.arrays())
    os.replace(tmp, path)
    return cands


def _compute(mesh: trimesh.Trimesh, budget: CandidateBudget, spec: GripperSpec) -> ObjectCandidates:
    """The object's candidates (first use; a progress bar on a terminal)."""
    with stage_bar(PLAN_STAGES, "SawyerGrasp-v0: grasp candidates (first use)") as say:
        return _plan_candidates(mesh, budget, spec, say)


def _plan_candidates(
    mesh: trimesh.Trimesh, budget: CandidateBudget, spec: GripperSpec, say: Callable[[str], None]
) -> ObjectCandidates:
    """Rounds of the planner's pipeline, one generator through them all (so the first round is
    the same whatever the budget), until every resting pose at least
    ``budget.min_pose_probability`` likely has ``budget.per_pose`` offerable candidates, or
    ``budget.rounds`` are drawn."""
    rng = np.random.default_rng(0)  # candidates are a property of the object: fixed seed
    gcfg = _grasp_model(mesh)
    poses, probs = trimesh.poses.compute_stable_poses(mesh, n_samples=1, threshold=0.02)
    poses, probs = np.asarray(poses), np.asarray(probs) / np.sum(probs)
    likely = poses[probs >= budget.min_pose_probability]
    rounds: list[Candidates] = []
    counts = np.zeros(len(likely), dtype=np.int64)
    for _ in range(budget.rounds):
        found, _ = scored_candidates(
            mesh, _planner(budget.pairs), gcfg, spec, rng, say=say, first_only=False, mc_samples=0
        )
        if found is not None:
            rounds.append(found)
            counts += offerable_per_pose(found, likely, spec, budget.per_pose)
        if rounds and np.all(counts >= budget.per_pose):
            break
    if not rounds:
        raise InputError("no collision-free grasp candidate on this object")
    table = Candidates.concat(rounds)
    return ObjectCandidates(table, poses, probs, table.pose_gravity(gcfg, poses))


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
