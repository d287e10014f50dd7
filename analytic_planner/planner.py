"""The analytic-only grasp planner: sample, place the gripper, reject collisions, score, rank.

Workflow of the handout (section 3.2): sample candidate contact pairs on the mesh, compute the
gripper pose of each, drop poses whose gripper collides with the object or the table, score every
remaining grasp with all three metrics, and keep the best by the chosen metric.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np
import trimesh

from analytic_planner._types import FloatArray
from analytic_planner.candidates import PLAN_STAGES, Candidates, for_gripper, scored_candidates
from analytic_planner.config import GraspConfig, PlannerConfig
from analytic_planner.gripper import GripperSpec
from analytic_planner.plan_file import Plan, config_dict
from analytic_planner.ranking import PlanMetric, RobotCheck, RobotVerdicts, select
from sawyer_grasp_common.errors import InputError

if TYPE_CHECKING:
    from meshes import LoadedMesh
    from robot_core.feasibility import RobotPlacement

__all__ = ["PLAN_STAGES", "Candidates", "PlanResult", "PlannerConfig", "plan_grasps", "plan_mesh"]

Metric = PlanMetric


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
        (``robot_core.feasibility.RobotPlacement.limits``, which checks them together): the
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
    gcfg = for_gripper(gcfg, spec)
    rejected: dict[str, int] = {}
    timings = {"sampling": 0.0, "collision": 0.0, "scoring": 0.0}
    robot_rejected: dict[str, int] = {}
    check = None if robot_check is None else RobotVerdicts(robot_check, robot_rejected)
    rounds: list[Candidates] = []
    sampled = 0
    for _ in range(1 + cfg.refill_rounds):
        found, n_pairs = scored_candidates(
            mesh, cfg, gcfg, spec, rng, say=say, rejected=rejected, timings=timings
        )
        sampled += n_pairs
        if found is not None:
            rounds.append(found)
        if not rounds:
            continue
        candidates = Candidates.concat(rounds)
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
    chosen = candidates.take(order)
    if cfg.rescore_samples and len(order):
        chosen = _rescored(mesh, chosen, gcfg, cfg.rescore_samples, rng.spawn(1)[0])
    chosen_p = None if learned is None else np.asarray(learned)[order]
    return PlanResult(chosen, candidates, sampled, rejected, timings, chosen_p, robot_rejected)


def _rescored(
    mesh: trimesh.Trimesh,
    chosen: Candidates,
    gcfg: GraspConfig,
    samples: int,
    rng: np.random.Generator,
) -> Candidates:
    """The chosen grasps with robust force closure estimated again from ``samples`` fresh
    disturbances (see :attr:`PlannerConfig.rescore_samples`)."""
    from analytic_planner.robust import robust_force_closure

    fresh_cfg = replace(gcfg, robust=replace(gcfg.robust, n_samples=samples))
    fresh = robust_force_closure(
        mesh, chosen.points, chosen.normals, fresh_cfg, rng=rng, tip_poses=chosen.T_obj_tip
    )
    scores = replace(
        chosen.scores,
        robust_force_closure=np.asarray(fresh.probability, dtype=np.float64),
        robust_force_closure_stderr=np.asarray(fresh.stderr, dtype=np.float64),
    )
    return replace(chosen, scores=scores)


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
    grasps = [c.planned(i, config.pregrasp_offset) for i in range(len(c))]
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
