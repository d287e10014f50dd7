"""The candidate table and the one pipeline that fills it: sample, place, filter, score.

Handout section 3.2: sample contact pairs on the mesh, place the gripper at each (several
approaches about the closing axis), drop the placements whose gripper meets the table or the
object, and score the rest with every metric. :func:`scored_candidates` is one such round;
:func:`analytic_planner.planner.plan_grasps` ranks its rounds, and the environment's per-object
candidates (``sawyer_grasp_env.candidates``) keep every clear approach of one round.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
import trimesh

from analytic_planner._types import FloatArray
from analytic_planner.collision import ObjectCollider, lowest_points
from analytic_planner.config import GraspConfig, PlannerConfig
from analytic_planner.contact_batch import ContactBatch
from analytic_planner.gravity import batch_gravity_resistance
from analytic_planner.gripper import GripperSpec, collision_parts, padded
from analytic_planner.plan_file import SCORE_KEYS, PlannedGrasp
from analytic_planner.poses import tip_poses_from_contacts
from analytic_planner.sampling import ContactPairs, antipodal_pairs, surface_pairs
from analytic_planner.scoring import Scores, score_grasps
from sawyer_grasp_common.errors import InputError


def for_gripper(gcfg: GraspConfig, spec: GripperSpec) -> GraspConfig:
    """The metric model for grasps of this gripper: the robust pose disturbance re-closes the
    jaws from ``spec``'s open gap."""
    return replace(gcfg, robust=replace(gcfg.robust, jaw_opening=spec.open_gap))


@dataclass(frozen=True)
class Candidates:
    """Scored collision-free grasps: a table whose every array is indexed by grasp.

    Attributes
    ----------
    points, normals : (n, 2, 3) float
        Contacts and outward normals, object frame.
    T_obj_tip : (n, 4, 4) float
        Tip poses, object frame.
    scores : Scores
        Every metric of each grasp (:func:`analytic_planner.scoring.score_grasps`).
    """

    points: FloatArray
    normals: FloatArray
    T_obj_tip: FloatArray
    scores: Scores

    def __len__(self) -> int:
        return int(self.points.shape[0])

    @property
    def width(self) -> FloatArray:
        """(n,) float: distance between the contacts, metres."""
        return np.asarray(self.scores.width)

    def take(self, idx: np.ndarray) -> Candidates:
        """The rows ``idx`` (an index array or a boolean mask), in that order."""
        scores = Scores(**{k: np.asarray(v)[idx] for k, v in vars(self.scores).items()})
        return Candidates(self.points[idx], self.normals[idx], self.T_obj_tip[idx], scores)

    @classmethod
    def concat(cls, parts: Sequence[Candidates]) -> Candidates:
        """The rows of every table, in order."""
        if len(parts) == 1:
            return parts[0]
        scores = {
            k: np.concatenate([np.asarray(getattr(c.scores, k)) for c in parts])
            for k in vars(parts[0].scores)
        }
        return cls(
            np.concatenate([c.points for c in parts]),
            np.concatenate([c.normals for c in parts]),
            np.concatenate([c.T_obj_tip for c in parts]),
            Scores(**scores),
        )

    def in_frame(self, T_frame_obj: FloatArray) -> Candidates:
        """The same grasps with the object at ``T_frame_obj`` (4, 4): contacts, normals and
        tip poses in that frame (``T_obj_tip`` then holds ``T_frame_tip``); scores unchanged
        (they are properties of the grasp on the object)."""
        T = np.asarray(T_frame_obj, dtype=np.float64)
        R, t = T[:3, :3], T[:3, 3]
        return Candidates(
            self.points @ R.T + t, self.normals @ R.T, T @ self.T_obj_tip, self.scores
        )

    def planned(self, i: int, pregrasp_offset: float) -> PlannedGrasp:
        """Row ``i`` as a plan file's grasp (the scores of :data:`SCORE_KEYS`)."""
        scores = {k: float(np.asarray(getattr(self.scores, k))[i]) for k in SCORE_KEYS}
        scores["force_closure"] = bool(self.scores.force_closure[i])
        return PlannedGrasp(
            contacts=self.points[i],
            normals=self.normals[i],
            width=float(self.scores.width[i]),
            T_obj_tip=self.T_obj_tip[i],
            pregrasp_offset=pregrasp_offset,
            scores=scores,
        )

    def pose_gravity(self, config: GraspConfig, poses: FloatArray) -> FloatArray:
        """(p, n) float: gravity resistance of each grasp with the object resting in each of
        ``poses`` ((p, 4, 4), object to world, gravity along world -z): the wrench changes
        with the pose, the grasp map does not, so it is built once."""
        batch = ContactBatch(self.points, self.normals, config)
        out = [
            batch_gravity_resistance(batch, gravity_direction=tuple(T[:3, :3].T @ (0, 0, -1.0)))
            for T in poses
        ]
        return np.array(out).reshape(len(poses), len(self))


#: The steps :func:`scored_candidates` reports to its ``stage`` hook, in order.
PLAN_STAGES = (
    "sampling",
    "collision checks",
    "robust force closure",
    "force closure",
    "gravity resistance",
    "Ferrari-Canny",
    "Ferrari-Canny Monte Carlo",
)


def scored_candidates(
    mesh: trimesh.Trimesh,
    cfg: PlannerConfig,
    gcfg: GraspConfig,
    spec: GripperSpec,
    rng: np.random.Generator,
    *,
    say: Callable[[str], None] | None = None,
    rejected: dict[str, int] | None = None,
    timings: dict[str, float] | None = None,
    first_only: bool = True,
    mc_samples: int | None = None,
) -> tuple[Candidates | None, int]:
    """One round of sampling, collision checks and scoring.

    Parameters
    ----------
    cfg, gcfg, spec
        The planner's settings, the contact and metric model, the gripper.
    rng : numpy.random.Generator
        Draws the pairs, then the metrics' disturbances.
    say : callable, optional
        Called with each of :data:`PLAN_STAGES` as it starts.
    rejected, timings : dict, optional
        Rejected pairs by reason, and seconds per step ("sampling", "collision", "scoring"),
        are added to these.
    first_only : bool
        Keep each pair's first clear approach (the planner), or every one (the environment's
        candidates, which the table at each reset then filters).
    mc_samples : int, optional
        Monte Carlo Ferrari-Canny wrenches instead of ``cfg.mc_samples``; 0 leaves it out.

    Returns
    -------
    candidates : Candidates or None
        The scored collision-free grasps, in pair order; None when there are none.
    sampled : int
        Contact pairs drawn within the opening range.
    """
    say = say or (lambda name: None)
    gcfg = for_gripper(gcfg, spec)
    rejected = {} if rejected is None else rejected
    timings = {} if timings is None else timings
    t0 = time.perf_counter()
    say("sampling")
    found: dict[str, int] = {}
    pairs = collect_pairs(mesh, cfg, gcfg, spec, rng, found)
    t1 = time.perf_counter()
    say("collision checks")
    idx, T, collided = collision_free_poses(mesh, pairs, cfg, gcfg, spec, first_only=first_only)
    for reason, count in (*found.items(), *collided.items()):
        rejected[reason] = rejected.get(reason, 0) + count
    t2 = time.perf_counter()
    timings["sampling"] = timings.get("sampling", 0.0) + t1 - t0
    timings["collision"] = timings.get("collision", 0.0) + t2 - t1
    if len(idx) == 0:
        return None, len(pairs.points)
    P, N = pairs.points[idx], pairs.normals[idx]
    samples = cfg.mc_samples if mc_samples is None else mc_samples
    scores = score_grasps(
        mesh, P, N, rng=rng, config=gcfg, tip_poses=T, mc_samples=samples, stage=say
    )
    timings["scoring"] = timings.get("scoring", 0.0) + time.perf_counter() - t2
    return Candidates(P, N, T, scores), len(pairs.points)


def _count_width_rejections(w: FloatArray, spec: GripperSpec, rejected: dict[str, int]) -> None:
    narrow = (
        f"narrower than slot {spec.slot}'s closed gap + squeeze ({spec.min_opening * 100:.2f} cm)"
    )
    wide = f"wider than slot {spec.slot}'s open gap - clearance ({spec.max_opening * 100:.2f} cm)"
    for reason, count in (
        (narrow, (w < spec.min_opening).sum()),
        (wide, (w > spec.max_opening).sum()),
    ):
        if count:
            rejected[reason] = rejected.get(reason, 0) + int(count)


def collect_pairs(
    mesh: trimesh.Trimesh,
    cfg: PlannerConfig,
    gcfg: GraspConfig,
    spec: GripperSpec,
    rng: np.random.Generator,
    rejected: dict[str, int] | None = None,
) -> ContactPairs:
    """Draw contact pairs until ``cfg.candidates`` fit the opening range (or give up).

    Pairs outside the range are counted in ``rejected`` (when given) under their reason.
    """
    got_p: list[FloatArray] = []
    got_n: list[FloatArray] = []
    total = 0
    for _ in range(20):
        batch = 2 * cfg.candidates
        if cfg.sampler == "antipodal":
            angle = float(np.arctan(gcfg.mu)) if cfg.friction_cone_filter else None
            pairs = antipodal_pairs(mesh, batch, rng, jitter=cfg.antipodal_jitter, max_angle=angle)
        else:
            pairs = surface_pairs(mesh, batch, rng)
        w = pairs.widths
        fit = (w >= spec.min_opening) & (w <= spec.max_opening)
        if rejected is not None:
            _count_width_rejections(w, spec, rejected)
        got_p.append(pairs.points[fit])
        got_n.append(pairs.normals[fit])
        total += int(fit.sum())
        if total >= cfg.candidates:
            break
    if total == 0:
        lo, hi = mesh.extents.min(), mesh.extents.max()
        raise InputError(
            f"no feasible candidates: no contact pair is {spec.min_opening * 100:.1f}-"
            f"{spec.max_opening * 100:.1f} cm apart (object extents {lo * 100:.1f}-"
            f"{hi * 100:.1f} cm); the object is too large or too small for the gripper"
        )
    P = np.concatenate(got_p)[: cfg.candidates]
    N = np.concatenate(got_n)[: cfg.candidates]
    return ContactPairs(P, N)


def approach_poses(points: FloatArray, count: int, gravity: FloatArray) -> FloatArray:
    """Tip poses for ``count`` approach directions about each pair's closing axis.

    Ordered by preference: the approach nearest the gravity direction (from above) first, then
    alternately either side of it.

    Returns
    -------
    T_obj_tip : (n, count, 4, 4) float
    """
    base = tip_poses_from_contacts(points, approach_hint=gravity)
    steps = np.arange(count)
    offsets = np.where(steps % 2 == 1, (steps + 1) // 2, -(steps // 2)) * (2 * np.pi / count)
    out = np.repeat(base[:, None], count, axis=1)
    for j, theta in enumerate(offsets):
        c, s = np.cos(theta), np.sin(theta)
        # rotate about the tip's own y axis: x' = c x - s z, z' = s x + c z
        x, z = base[:, :3, 0], base[:, :3, 2]
        out[:, j, :3, 0] = c * x - s * z
        out[:, j, :3, 2] = s * x + c * z
    return out


def collision_free_poses(
    mesh: trimesh.Trimesh,
    pairs: ContactPairs,
    cfg: PlannerConfig,
    gcfg: GraspConfig,
    spec: GripperSpec,
    *,
    first_only: bool = True,
) -> tuple[np.ndarray, FloatArray, dict[str, int]]:
    """Approaches that clear the table and the object, for every pair.

    Parameters
    ----------
    first_only : bool
        Keep only each pair's first clear approach (in preference order), or all of them.

    Returns
    -------
    pair_index : (m,) int
        The pair of each kept pose.
    T_obj_tip : (m, 4, 4) float
    rejected : dict of str to int
        Pairs without any valid approach, by the reason of their last tried approach.
    """
    table_z = float(mesh.bounds[0, 2]) if cfg.table_z is None else cfg.table_z
    poses = approach_poses(pairs.points, cfg.approaches, np.asarray(gcfg.gravity_direction))
    collider = ObjectCollider(mesh)
    kept_i: list[int] = []
    kept_T: list[FloatArray] = []
    rejected: dict[str, int] = {}
    widths = pairs.widths
    for i in range(len(pairs.points)):
        above = clears_table(
            spec,
            float(widths[i]),
            poses[i],
            travel=cfg.pregrasp_offset,
            table_z=table_z,
            margin=cfg.table_margin,
        )
        parts = padded(
            collision_parts(spec, float(widths[i]), cfg.pregrasp_offset), cfg.object_clearance
        )
        reason, found = "table", False
        for j in np.flatnonzero(above):
            hit = collider.first_collision(parts, poses[i, j])
            if hit is None:
                kept_i.append(i)
                kept_T.append(poses[i, j])
                found = True
                if first_only:
                    break
            else:
                reason = hit.split(" (")[0]
        if not found:
            rejected[reason] = rejected.get(reason, 0) + 1
    T = np.array(kept_T).reshape(-1, 4, 4)
    return np.asarray(kept_i, dtype=np.int64), T, rejected


def clears_table(
    spec: GripperSpec,
    width: float,
    T_frame_tip: FloatArray,
    *,
    travel: float,
    table_z: float,
    margin: float,
) -> np.ndarray:
    """(m,) bool: whether every gripper part of a grasp of ``width`` (metres), swept back over
    ``travel`` along the approach (:func:`analytic_planner.gripper.collision_parts`), stays
    ``margin`` above the table plane ``z = table_z`` at each tip pose (m, 4, 4) of the table's
    frame. The planner's check, and the environment's at each reset under the believed pose."""
    parts = collision_parts(spec, float(width), travel)
    return np.asarray(lowest_points(parts, T_frame_tip).min(axis=1) >= table_z + margin)
