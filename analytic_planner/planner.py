"""The analytic-only grasp planner: sample, place the gripper, reject collisions, score, rank.

Workflow of the handout (section 3.2): sample candidate contact pairs on the mesh, compute the
gripper pose of each, drop poses whose gripper collides with the object or the table, score every
remaining grasp with all three metrics, and keep the best by the chosen metric.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Literal

import numpy as np
import trimesh

from analytic_planner._types import FloatArray
from analytic_planner.collision import ObjectCollider, lowest_points
from analytic_planner.config import PREGRASP_OFFSET, GraspConfig
from analytic_planner.gripper import GripperSpec, collision_parts, padded
from analytic_planner.plan_file import SCORE_KEYS, Plan, PlannedGrasp, config_dict
from analytic_planner.poses import tip_poses_from_contacts
from analytic_planner.ranking import (
    PLAN_METRICS,
    PlanMetric,
    learned_order,
    rank_order,
    ranking_key,
)
from analytic_planner.sampling import ContactPairs, antipodal_pairs, surface_pairs
from analytic_planner.scoring import Scores, score_grasps
from meshes.errors import InputError

if TYPE_CHECKING:
    from hardware.feasibility import RobotPlacement
    from meshes import LoadedMesh

Metric = PlanMetric
#: A robot check: the limit each of the grasps' object-frame tip poses (n, 4, 4) breaks, or None.
RobotCheck = Callable[[FloatArray], list[str | None]]


@dataclass(frozen=True)
class PlannerConfig:
    """How the planner samples, filters and ranks.

    Attributes
    ----------
    sampler : {"antipodal", "surface_pairs"}
        Antipodal ray sampler, or the handout's random surface pairs.
    candidates : int
        Contact pairs to collect within the gripper's opening range.
    approaches : int
        Approach directions tried per pair, evenly spaced about the closing axis, from the one
        nearest straight down; the first collision-free one is kept.
    metric : {"gravity", "ferrari_canny", "robust_force_closure", "combined"}
        Ranking metric; ``"combined"`` is the weighted mean of the three metrics' percentile ranks.
    weights : (3,) float
        Weights of gravity, Ferrari-Canny and robust force closure for ``"combined"``.
    top_k : int
        Grasps returned.
    pregrasp_offset : float
        Distance of the pre-grasp pose behind the grasp along the approach axis, metres.
    table_margin : float
        Every gripper part, along the whole approach, stays this far above the table, metres.
    object_clearance : float
        The gripper's body, connector plate and wrist, along the whole approach, stay this far
        from the object, metres (:func:`analytic_planner.gripper.padded`): the object is never
        quite where the calibration says (the simulator's and the demo's calibration noise is
        5 mm per table axis and 2 degrees), and a deep grasp whose body passes closer hits a
        sloped top when the object is off. The fingers keep the slot's own clearance.
    table_z : float, optional
        Table height in the object frame; default: the mesh's lowest point (its resting pose).
    antipodal_jitter : float
        Direction noise of the antipodal sampler.
    friction_cone_filter : bool
        Antipodal sampler keeps only lines inside both friction cones (``arctan(mu)``).
    dedupe_distance : float
        Grasps whose contacts are all within this distance (metres) ...
    dedupe_angle : float
        ... and whose approaches are within this angle (rad) are duplicates; the better is kept.
    mc_samples : int
        Unit wrenches of the Monte Carlo Ferrari-Canny score.
    rescore_samples : int
        The chosen grasps' robust force closure is estimated again from this many fresh
        disturbances before it is shown or written (0: not). The ranking picks the best of
        noisy estimates, so the winners' first estimates are biased upward (the winner's
        curse); the fresh estimate is not. The ranking itself keeps the first estimate.
    model : str or None
        Success model file of ``metric="learned"`` (:mod:`analytic_planner.learned`).
    refill_rounds : int
        When fewer than ``top_k`` distinct grasps survive every check (the width, the
        collisions, force closure, the robot check), up to this many more rounds of
        ``candidates`` pairs are drawn (from the same generator: the same seed, the same
        plan), checked and scored, and the ranking is made again over all of them.
    """

    sampler: Literal["antipodal", "surface_pairs"] = "antipodal"
    candidates: int = 1000
    approaches: int = 8
    metric: Metric = "ferrari_canny"
    weights: tuple[float, float, float] = (1.0, 1.0, 1.0)
    top_k: int = 3
    pregrasp_offset: float = PREGRASP_OFFSET
    table_margin: float = 0.005
    object_clearance: float = 0.005
    table_z: float | None = None
    antipodal_jitter: float = 0.2
    friction_cone_filter: bool = True
    dedupe_distance: float = 0.01
    dedupe_angle: float = float(np.radians(20.0))
    mc_samples: int = 1000
    rescore_samples: int = 1000
    model: str | None = None
    refill_rounds: int = 3

    def __post_init__(self) -> None:
        if self.sampler not in ("antipodal", "surface_pairs"):
            raise InputError(f"sampler must be antipodal or surface_pairs, got {self.sampler!r}")
        if self.metric not in PLAN_METRICS:
            raise InputError(
                f"metric must be one of {', '.join(PLAN_METRICS)}, got {self.metric!r}"
            )
        if (self.metric == "learned") != (self.model is not None):
            raise InputError(
                "--metric learned needs --model PATH (a success model from 'sawyer-grasp "
                "predictor', or 'shipped'), and --model needs --metric learned"
            )
        for name in ("candidates", "approaches", "top_k", "mc_samples"):
            value = getattr(self, name)
            if int(value) != value or value < 1:
                raise InputError(f"{name} must be a positive integer, got {value!r}")
        for name in ("rescore_samples", "refill_rounds"):
            value = getattr(self, name)
            if int(value) != value or value < 0:
                raise InputError(f"{name} must be a whole number >= 0, got {value!r}")
        finite = all(math.isfinite(w) and w >= 0 for w in self.weights)
        if len(self.weights) != 3 or not finite or sum(self.weights) <= 0:
            raise InputError(
                f"weights must be 3 non-negative numbers, not all 0, got {self.weights}"
            )
        margins = (self.pregrasp_offset, self.table_margin, self.object_clearance)
        if not all(0 <= v < math.inf for v in margins):
            raise InputError("pregrasp_offset, table_margin and object_clearance must be >= 0")


@dataclass(frozen=True)
class Candidates:
    """Collision-free grasps with their scores (every array indexed by grasp).

    Attributes
    ----------
    points, normals : (n, 2, 3) float
        Contacts and outward normals, object frame.
    T_obj_tip : (n, 4, 4) float
        Tip poses, object frame.
    scores : Scores
    """

    points: FloatArray
    normals: FloatArray
    T_obj_tip: FloatArray
    scores: Scores


@dataclass(frozen=True)
class PlanResult:
    """Output of :func:`plan_grasps`.

    Attributes
    ----------
    chosen : Candidates
        The top-K grasps, best first.
    candidates : Candidates
        Every scored collision-free grasp.
    sampled : int
        Contact pairs within the opening range.
    rejected : dict of str to int
        Pairs dropped, by reason.
    timings : dict of str to float
        Seconds spent in sampling, collision filtering and scoring.
    learned : (k,) float or None
        The chosen grasps' P(success) by the success model (``metric="learned"`` only).
    robot_rejected : dict of str to int
        Ranked grasps the robot check refused (``robot_check`` only), by the limit broken.
    """

    chosen: Candidates
    candidates: Candidates
    sampled: int
    rejected: dict[str, int] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)
    learned: FloatArray | None = None
    robot_rejected: dict[str, int] = field(default_factory=dict)


#: The steps :func:`plan_grasps` reports to its ``stage`` hook, in order.
PLAN_STAGES = (
    "sampling",
    "collision checks",
    "robust force closure",
    "force closure",
    "gravity resistance",
    "Ferrari-Canny",
    "Ferrari-Canny Monte Carlo",
)


def plan_grasps(
    mesh: trimesh.Trimesh,
    *,
    rng: np.random.Generator,
    config: PlannerConfig | None = None,
    grasp_config: GraspConfig | None = None,
    gripper: GripperSpec | None = None,
    stage: Callable[[str], None] | None = None,
    robot_check: RobotCheck | None = None,
) -> PlanResult:
    """Plan the best ``top_k`` parallel-jaw grasps on ``mesh``.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        The object (see :func:`meshes.load`), object frame, resting with its lowest point on the
        table unless ``config.table_z`` says otherwise; gravity along ``grasp_config``'s direction.
    rng : numpy.random.Generator
        Source of every random draw.
    stage : callable, optional
        Called with the name of each step (sampling, collision checks, each metric) as it
        starts: :data:`PLAN_STAGES` in order.
    robot_check : callable, optional
        Given tip poses in the object frame ((n, 4, 4)), the limit the robot would break
        carrying out each grasp, or None when it can
        (``hardware.feasibility.RobotPlacement.limits``, which checks them together): the
        ranking skips what it refuses and counts it in ``robot_rejected``.

    Raises
    ------
    InputError
        When no candidate fits the gripper, or none has a collision-free approach.
    """
    say = stage or (lambda name: None)
    cfg = config or PlannerConfig()
    gcfg = grasp_config or GraspConfig()
    spec = gripper or GripperSpec()
    # the pose disturbance re-closes the jaws from this gripper's open gap
    gcfg = replace(gcfg, robust=replace(gcfg.robust, jaw_opening=spec.open_gap))
    rejected: dict[str, int] = {}
    timings = {"sampling": 0.0, "collision": 0.0, "scoring": 0.0}
    robot_rejected: dict[str, int] = {}
    check = None if robot_check is None else _RobotVerdicts(robot_check, robot_rejected)
    rounds: list[Candidates] = []
    sampled = 0
    for _ in range(1 + cfg.refill_rounds):
        found, n_pairs = _scored_round(mesh, cfg, gcfg, spec, rng, say, rejected, timings)
        sampled += n_pairs
        if found is not None:
            rounds.append(found)
        if not rounds:
            continue
        candidates = _joined(rounds)
        learned = (
            learned_success(mesh, candidates, cfg, gcfg, spec) if cfg.metric == "learned" else None
        )
        order = select(candidates, cfg, learned, check)
        if len(order) == cfg.top_k:
            break
    if not rounds:
        raise InputError(
            f"no collision-free approach for any of {sampled} candidate grasps "
            f"(rejected: {_reasons(rejected)})"
        )
    P, N, T = candidates.points[order], candidates.normals[order], candidates.T_obj_tip[order]
    chosen_scores = _take(candidates.scores, order)
    if cfg.rescore_samples and len(order):
        from analytic_planner.robust import robust_force_closure

        fresh_cfg = replace(gcfg, robust=replace(gcfg.robust, n_samples=cfg.rescore_samples))
        fresh = robust_force_closure(mesh, P, N, fresh_cfg, rng=rng.spawn(1)[0], tip_poses=T)
        chosen_scores = replace(
            chosen_scores,
            robust_force_closure=np.asarray(fresh.probability, dtype=np.float64),
            robust_force_closure_stderr=np.asarray(fresh.stderr, dtype=np.float64),
        )
    chosen = Candidates(P, N, T, chosen_scores)
    chosen_p = None if learned is None else np.asarray(learned)[order]
    return PlanResult(chosen, candidates, sampled, rejected, timings, chosen_p, robot_rejected)


def _scored_round(
    mesh: trimesh.Trimesh,
    cfg: PlannerConfig,
    gcfg: GraspConfig,
    spec: GripperSpec,
    rng: np.random.Generator,
    say: Callable[[str], None],
    rejected: dict[str, int],
    timings: dict[str, float],
) -> tuple[Candidates | None, int]:
    """One round of sampling, collision checks and scoring: the scored collision-free
    candidates (None when there are none) and the number of pairs sampled. Rejections and
    timings are added to ``rejected`` and ``timings``."""
    t0 = time.perf_counter()
    say("sampling")
    found: dict[str, int] = {}
    pairs = collect_pairs(mesh, cfg, gcfg, spec, rng, found)
    t1 = time.perf_counter()
    say("collision checks")
    keep, T, collided = filter_collisions(mesh, pairs, cfg, gcfg, spec)
    for reason, count in (*found.items(), *collided.items()):
        rejected[reason] = rejected.get(reason, 0) + count
    t2 = time.perf_counter()
    timings["sampling"] += t1 - t0
    timings["collision"] += t2 - t1
    if not np.any(keep):
        return None, len(pairs.points)
    P, N = pairs.points[keep], pairs.normals[keep]
    scores = score_grasps(
        mesh, P, N, rng=rng, config=gcfg, tip_poses=T[keep], mc_samples=cfg.mc_samples, stage=say
    )
    timings["scoring"] += time.perf_counter() - t2
    return Candidates(P, N, T[keep], scores), len(pairs.points)


def _joined(rounds: list[Candidates]) -> Candidates:
    """The candidates of every round, in round order."""
    if len(rounds) == 1:
        return rounds[0]
    scores = {
        k: np.concatenate([np.asarray(getattr(c.scores, k)) for c in rounds])
        for k in vars(rounds[0].scores)
    }
    return Candidates(
        np.concatenate([c.points for c in rounds]),
        np.concatenate([c.normals for c in rounds]),
        np.concatenate([c.T_obj_tip for c in rounds]),
        Scores(**scores),
    )


class _RobotVerdicts:
    """A robot check's verdicts: each pose asked once (a refill round ranks the earlier
    candidates again), many at a time, and the refusals the ranking meets counted by limit in
    ``rejected`` (a pose asked ahead that the ranking never reaches is not counted)."""

    def __init__(self, check: RobotCheck, rejected: dict[str, int]) -> None:
        self.check, self.rejected = check, rejected
        self.known: dict[bytes, str | None] = {}
        self.counted: set[bytes] = set()

    def ask(self, T: FloatArray) -> None:
        """Check the poses (n, 4, 4) not asked yet, together."""
        T = np.asarray(T, dtype=np.float64).reshape(-1, 4, 4)
        new = {t.tobytes(): t for t in T if t.tobytes() not in self.known}
        if new:
            limits = self.check(np.array(list(new.values())))
            self.known.update(zip(new, limits, strict=True))

    def met(self, T: FloatArray) -> str | None:
        """The verdict of a pose the ranking has reached (asked now if it was not)."""
        key = np.asarray(T, dtype=np.float64).tobytes()
        if key not in self.known:
            self.ask(T)
        limit = self.known[key]
        if limit is not None and key not in self.counted:
            self.counted.add(key)
            self.rejected[limit] = self.rejected.get(limit, 0) + 1
        return limit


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
        parts = collision_parts(spec, float(widths[i]), cfg.pregrasp_offset)
        above = lowest_points(parts, poses[i]).min(axis=1) >= table_z + cfg.table_margin
        parts = padded(parts, cfg.object_clearance)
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


def filter_collisions(
    mesh: trimesh.Trimesh,
    pairs: ContactPairs,
    cfg: PlannerConfig,
    gcfg: GraspConfig,
    spec: GripperSpec,
) -> tuple[np.ndarray, FloatArray, dict[str, int]]:
    """First approach of each pair that clears the table and the object.

    Returns
    -------
    keep : (n,) bool
    T_obj_tip : (n, 4, 4) float
        The chosen pose (identity where not kept).
    rejected : dict of str to int
    """
    idx, T, rejected = collision_free_poses(mesh, pairs, cfg, gcfg, spec)
    keep = np.zeros(len(pairs.points), dtype=bool)
    keep[idx] = True
    chosen = np.repeat(np.eye(4)[None], len(pairs.points), axis=0)
    chosen[idx] = T
    return keep, chosen, rejected


def ranking_values(scores: Scores, cfg: PlannerConfig) -> FloatArray:
    """Sort key per grasp: smaller is better (see :func:`ranking_key`)."""
    return ranking_key(
        scores.gravity_resistance,
        scores.ferrari_canny,
        scores.robust_force_closure,
        cfg.metric,
        cfg.weights,
    )


def learned_success(
    mesh: trimesh.Trimesh,
    candidates: Candidates,
    cfg: PlannerConfig,
    gcfg: GraspConfig,
    spec: GripperSpec,
) -> FloatArray:
    """(n,) float: the success model's P(success) of each candidate, the object upright as in
    its mesh frame (the world of the features is the object frame; a model with geometry also
    sees what ``spec``'s pads meet)."""
    from analytic_planner.features import MODEL_MASS, grasp_features
    from analytic_planner.learned import load_model, model_inputs

    assert cfg.model is not None
    model = load_model(cfg.model)
    s = candidates.scores
    # the features' load ratio m g / J is for the model mass: J scales with the mass
    J = np.asarray(s.gravity_resistance) * (MODEL_MASS / gcfg.mass)
    rows = [
        grasp_features(
            float(J[i]),
            float(s.ferrari_canny[i]),
            float(s.robust_force_closure[i]),
            float(s.width[i]),
            candidates.points[i],
            candidates.T_obj_tip[i],
            np.eye(3),
        )
        for i in range(len(J))
    ]
    features = np.asarray(rows).reshape(len(J), -1)
    geometry = None
    if model.uses_geometry:
        from analytic_planner.pad_geometry import pad_geometry

        geometry = pad_geometry(mesh, candidates.T_obj_tip, np.eye(3), spec)
    return model.predict(model_inputs(features, mesh.extents, geometry))


def select(
    candidates: Candidates,
    cfg: PlannerConfig,
    learned: FloatArray | None = None,
    robot_check: RobotCheck | _RobotVerdicts | None = None,
) -> np.ndarray:
    """Indices of the top-K grasps, best first, skipping near-duplicates of better ones and,
    with ``robot_check``, the grasps the robot cannot carry out (met in ranking order, until K
    are kept; checked ahead in batches of twice the open places, among the grasps that are not
    duplicates of those kept).

    Values of the ranking metric equal to 6 significant digits are ties (solver noise is not a
    preference: on a cube with the course's gamma = 0.1 m every perpendicular side grasp holds the
    weight with exactly ``m g / mu``); ties are broken by robust force closure, then Ferrari-Canny.
    ``metric="learned"`` ranks by ``learned`` (P(success) per candidate), ties broken likewise.
    """
    s = candidates.scores
    if cfg.metric == "learned":
        if learned is None:
            raise InputError("metric learned needs the candidates' P(success)")
        order = learned_order(learned, s.ferrari_canny, s.robust_force_closure)
    else:
        order = rank_order(
            s.gravity_resistance, s.ferrari_canny, s.robust_force_closure, cfg.metric, cfg.weights
        )
    order = order[s.force_closure[order] | (cfg.metric == "combined")]
    robot = (
        None
        if robot_check is None
        else robot_check
        if isinstance(robot_check, _RobotVerdicts)
        else _RobotVerdicts(robot_check, {})
    )
    picked: list[int] = []
    for n, i in enumerate(order):
        if any(_duplicate(candidates, int(i), j, cfg) for j in picked):
            continue
        if robot is not None:
            if candidates.T_obj_tip[i].tobytes() not in robot.known:
                robot.ask(candidates.T_obj_tip[_ahead(candidates, order[n:], picked, cfg)])
            if robot.met(candidates.T_obj_tip[i]) is not None:
                continue
        picked.append(int(i))
        if len(picked) == cfg.top_k:
            break
    return np.asarray(picked, dtype=np.int64)


def _ahead(
    candidates: Candidates, order: np.ndarray, picked: list[int], cfg: PlannerConfig
) -> np.ndarray:
    """The next ``2 (top_k - kept)`` grasps of ``order`` that are not duplicates of those kept:
    the robot check's next batch."""
    want = 2 * (cfg.top_k - len(picked))
    out: list[int] = []
    for i in order:
        if not any(_duplicate(candidates, int(i), j, cfg) for j in picked):
            out.append(int(i))
            if len(out) == want:
                break
    return np.asarray(out, dtype=np.int64)


def _duplicate(c: Candidates, i: int, j: int, cfg: PlannerConfig) -> bool:
    a, b = c.points[i], c.points[j]
    same = max(np.linalg.norm(a - b, axis=1))
    swapped = max(np.linalg.norm(a - b[::-1], axis=1))
    cos = float(c.T_obj_tip[i, :3, 2] @ c.T_obj_tip[j, :3, 2])
    return bool(min(same, swapped) <= cfg.dedupe_distance and cos >= np.cos(cfg.dedupe_angle))


def _take(scores: Scores, idx: np.ndarray) -> Scores:
    return Scores(**{k: np.asarray(v)[idx] for k, v in vars(scores).items()})


def _reasons(rejected: dict[str, int]) -> str:
    return ", ".join(f"{k}: {v}" for k, v in sorted(rejected.items())) or "none"


def build_plan(
    result: PlanResult,
    *,
    object_name: str,
    mesh_path: str,
    mesh_sha256: str,
    table_z: float,
    seed: int | None,
    config: PlannerConfig,
    grasp_config: GraspConfig,
    gripper: GripperSpec,
    mesh_scale: float = 1.0,
) -> Plan:
    """The plan-file content of a planning result (see :mod:`analytic_planner.plan_file`)."""
    c = result.chosen
    grasps = []
    for i in range(len(c.points)):
        scores = {k: float(np.asarray(getattr(c.scores, k))[i]) for k in SCORE_KEYS}
        scores["force_closure"] = bool(c.scores.force_closure[i])
        grasps.append(
            PlannedGrasp(
                contacts=c.points[i],
                normals=c.normals[i],
                width=float(c.scores.width[i]),
                T_obj_tip=c.T_obj_tip[i],
                pregrasp_offset=config.pregrasp_offset,
                scores=scores,
            )
        )
    settings = {
        "planner": config_dict(config),
        "grasp_model": config_dict(grasp_config),
        "gripper": gripper.settings(),
    }
    if result.learned is not None:  # the ranking's numbers, best first
        settings["learned"] = {
            "model": str(config.model),
            "success": [float(p) for p in result.learned],
        }
    return Plan(
        object_name,
        mesh_path,
        mesh_sha256,
        table_z,
        config.metric,
        seed,
        settings,
        grasps,
        mesh_scale,
    )


def with_center_of_mass(config: GraspConfig, com: str, mesh: trimesh.Trimesh) -> GraspConfig:
    """``config`` with the centre of mass of ``com``: ``"mesh"`` (uniform density; what the
    simulator uses) or ``"origin"`` (the handout's assumption)."""
    if com == "origin":
        return replace(config, center_of_mass=(0.0, 0.0, 0.0))
    if com != "mesh":
        raise InputError(f"com must be mesh or origin, got {com!r}")
    from meshes.mass import center_of_mass

    x, y, z = (float(v) for v in center_of_mass(mesh))
    return replace(config, center_of_mass=(x, y, z))


def plan_mesh(
    loaded: LoadedMesh,
    *,
    seed: int,
    config: PlannerConfig,
    grasp_config: GraspConfig,
    gripper: GripperSpec,
    stage: Callable[[str], None] | None = None,
    robot: RobotPlacement | None = None,
) -> tuple[PlanResult, Plan]:
    """Plan a loaded mesh and make its plan file's content (what ``sawyer-grasp plan`` writes;
    the report plans through here too). With ``robot``, only grasps the Sawyer can carry out
    with the object there are kept, and the plan's settings record where that was."""
    result = plan_grasps(
        loaded.mesh,
        rng=np.random.default_rng(seed),
        config=config,
        grasp_config=grasp_config,
        gripper=gripper,
        stage=stage,
        robot_check=None if robot is None else robot.limits,
    )
    plan = build_plan(
        result,
        object_name=loaded.name,
        mesh_path=str(loaded.path.resolve()),
        mesh_sha256=loaded.sha256,
        mesh_scale=loaded.scale,
        table_z=float(loaded.mesh.bounds[0, 2]),
        seed=seed,
        config=config,
        grasp_config=grasp_config,
        gripper=gripper,
    )
    if robot is not None:
        plan.settings["robot"] = robot.settings()
    return result, plan
