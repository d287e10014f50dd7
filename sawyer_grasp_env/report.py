"""The handout's experiment report: plan with each metric, picture, simulate, tabulate, plot.

:func:`run_report` plans ``grasps_per_metric`` grasps per metric on each object (through
:func:`analytic_planner.planner.plan_mesh`, as ``sawyer-grasp plan``), draws them, simulates
every grasp ``trials`` times with calibration noise (through
:func:`sawyer_grasp_env.sim.trials.run_trials`, as ``sawyer-grasp simulate``), writes a frame
strip of each grasp's first attempt, and collects the scores and success rates; course grasp
files (``OBJECT:FILE.npz``) are scored and simulated too, with their real outcomes beside.
:mod:`sawyer_grasp_env.report_pages` writes ``report.md``, ``report.html`` and the plots. Plans
and simulations are cached in the output folder, keyed by every setting.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from analytic_planner.progress import counted
from analytic_planner.ranking import REGISTRY
from analytic_planner.stats import roc_auc, spearman
from sawyer_grasp_common.errors import InputError

#: The metrics the report plans by (:data:`analytic_planner.ranking.REGISTRY`).
METRICS = tuple(REGISTRY)
#: score key of each ranking metric, and whether higher is better
SCORE_OF = {m.name: (m.score, m.higher_is_better) for m in REGISTRY.values()}


@dataclass(frozen=True)
class ReportConfig:
    """What the report runs.

    Attributes
    ----------
    objects : tuple of str
        Bundled names or mesh paths.
    grasps_per_metric : int
    trials : int
        Simulated attempts per grasp.
    seed : int
        Seed of planning and of the simulated trials (as ``plan --seed`` / ``simulate --seed``).
    pose_noise, yaw_noise_deg : float
        Calibration noise of the simulated trials, m and degrees.
    place : bool
        Also place (success rates for lifting and for lifting + placing upright).
    candidates : int
        Contact pairs sampled per plan.
    grasp_data : tuple of (str, str)
        (object, course grasp file) pairs to score and simulate beside the plans.
    sim_params : str or None
        A ``sim-params.yaml`` of ``sawyer-grasp calibrate``: simulate with the fitted physics
        (its tag noise replaces ``pose_noise`` and ``yaw_noise_deg``).
    """

    objects: tuple[str, ...] = ("pawn", "nozzle")
    grasps_per_metric: int = 3
    trials: int = 10
    seed: int = 0
    pose_noise: float = 0.005
    yaw_noise_deg: float = 2.0
    place: bool = True
    candidates: int = 1000
    grasp_data: tuple[tuple[str, str], ...] = ()
    sim_params: str | None = None

    def key(self, *parts: object) -> str:
        """A cache key over these settings (the content of ``sim_params``) and ``parts``."""
        fit = None if self.sim_params is None else Path(self.sim_params).read_bytes().hex()
        text = json.dumps([asdict(self), fit, [str(p) for p in parts]], sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass
class GraspRow:
    """One simulated grasp of the report."""

    object: str
    source: str  # the ranking metric, or "course data"
    rank: int
    scores: dict[str, Any]
    lifts: int
    places: int
    trials: int
    real_success: float | None = None
    frames: str | None = None
    failures: dict[str, int] = field(default_factory=dict)

    @property
    def lift_rate(self) -> float:
        """Simulated lift success rate."""
        return self.lifts / self.trials

    @property
    def place_rate(self) -> float:
        """Simulated lift-and-place-upright success rate."""
        return self.places / self.trials


@dataclass
class Report:
    """Everything the report shows."""

    config: ReportConfig
    rows: list[GraspRow] = field(default_factory=list)
    pictures: dict[str, str] = field(default_factory=dict)  # "object/metric" -> PNG


def check_inputs(config: ReportConfig) -> None:
    """Every object and course grasp file of ``config`` readable, before any work or file."""
    import meshes
    from analytic_planner.grasp_data import load_grasp_data

    for obj in config.objects:
        meshes.load(obj)
    for obj, path in config.grasp_data:
        meshes.load(obj)
        load_grasp_data(path)
    if config.sim_params is not None:
        from sawyer_grasp_env.calibrate.params import load_sim_params

        load_sim_params(config.sim_params)


def run_report(config: ReportConfig, out: Path, fresh: bool = False, say: Any = None) -> Report:
    """Plan, draw and simulate everything of ``config`` into ``out`` (reusing cached plans and
    simulations unless ``fresh``)."""
    import meshes

    say = say or (lambda text: None)
    check_inputs(config)
    report = Report(config)
    for obj in config.objects:
        loaded = meshes.load(obj)  # a bundled name or a path
        for metric in METRICS:
            say(f"{loaded.name}: {config.grasps_per_metric} grasps by {metric}")
            report.rows += _metric_rows(config, loaded, metric, out, fresh, report)
    for obj, path in config.grasp_data:
        say(f"{obj}: course grasps of {path}")
        report.rows += _course_rows(config, obj, Path(path), out, fresh)
    return report


def _metric_rows(
    config: ReportConfig, loaded: Any, metric: str, out: Path, fresh: bool, report: Report
) -> list[GraspRow]:
    from analytic_planner.config import GraspConfig
    from analytic_planner.gripper import GripperSpec
    from analytic_planner.plan_file import load_plan, save_plan
    from analytic_planner.planner import PlannerConfig, plan_mesh, with_center_of_mass
    from analytic_planner.render import render_plan
    from robot_core.feasibility import default_placement

    name = f"{loaded.name}-{metric}"
    key = config.key(loaded.sha256, metric, "robot check")  # plans before it are not reused
    plan_path = out / "plans" / f"{name}-{key}.json"
    picture = out / "pictures" / f"{name}.png"
    if fresh or not plan_path.exists():
        cfg = PlannerConfig(
            metric=metric, top_k=config.grasps_per_metric, candidates=config.candidates
        )
        gcfg = with_center_of_mass(GraspConfig(), "mesh", loaded.mesh)
        _, plan = plan_mesh(
            loaded,
            seed=config.seed,
            config=cfg,
            grasp_config=gcfg,
            gripper=GripperSpec(),
            robot=default_placement(loaded.mesh),  # where the report's simulator puts it
        )
        save_plan(plan, plan_path)
    plan = load_plan(plan_path)
    if fresh or not picture.exists():
        picture.parent.mkdir(parents=True, exist_ok=True)
        render_plan(plan, loaded.mesh, picture)
    report.pictures[f"{loaded.name}/{metric}"] = str(picture.relative_to(out))
    poses = [g.T_obj_tip for g in plan.grasps]
    widths = [g.width for g in plan.grasps]
    sims = _simulate(config, loaded, plan, poses, widths, name, out, fresh)
    return [
        _row(loaded.name, metric, i, dict(g.scores), sims[i]) for i, g in enumerate(plan.grasps)
    ]


def _course_rows(
    config: ReportConfig, obj: str, path: Path, out: Path, fresh: bool
) -> list[GraspRow]:
    import meshes
    from analytic_planner.config import GraspConfig
    from analytic_planner.grasp_data import load_grasp_data
    from analytic_planner.planner import with_center_of_mass
    from analytic_planner.scoring import score_grasps
    from analytic_planner.tables import score_rows

    loaded = meshes.load(obj)
    data = load_grasp_data(path)
    gcfg = with_center_of_mass(GraspConfig(), "mesh", loaded.mesh)
    tips = data.tips
    scores = score_grasps(
        loaded.mesh,
        data.grasp_vertices,
        data.normals,
        rng=np.random.default_rng(config.seed),
        config=gcfg,
        tip_poses=tips,
    )
    rows = score_rows(scores, data.success_rates)
    name = f"{loaded.name}-course"
    sims = _simulate(config, loaded, None, list(tips), list(data.widths), name, out, fresh)
    return [
        _row(loaded.name, "course data", i, r, sims[i], r["real_success_rate"])  # type: ignore[arg-type]
        for i, r in enumerate(rows)
    ]


def _row(
    obj: str,
    source: str,
    rank: int,
    scores: dict[str, Any],
    sim: tuple[int, int, int, str, dict[str, int]],
    real: float | None = None,
) -> GraspRow:
    lifts, places, trials, frames, failures = sim
    return GraspRow(obj, source, rank, scores, lifts, places, trials, real, frames, failures)


def _simulate(
    config: ReportConfig,
    loaded: Any,
    plan: Any,
    poses: list[np.ndarray],
    widths: list[float],
    name: str,
    out: Path,
    fresh: bool,
) -> list[tuple[int, int, int, str, dict[str, int]]]:
    """(lifts, places, trials, frame strip, failures by kind) per grasp, cached."""
    cache = out / "sims" / f"{name}-{config.key(loaded.sha256, [p.tolist() for p in poses])}.json"
    if not fresh and cache.exists():
        return [tuple(r) for r in json.loads(cache.read_text())]  # type: ignore[misc]
    from analytic_planner.gripper import GripperSpec
    from robot_core.sequence import SequenceConfig
    from sawyer_grasp_env.sim import GraspSimulator, SimConfig
    from sawyer_grasp_env.sim.frames import write_frame_strips
    from sawyer_grasp_env.sim.trials import run_trials

    spec = GripperSpec.from_settings(plan.settings["gripper"]) if plan else GripperSpec()
    offset = plan.grasps[0].pregrasp_offset if plan else SequenceConfig().pregrasp_offset
    cfg = SimConfig(
        place=config.place,
        pose_noise=config.pose_noise,
        yaw_noise=math.radians(config.yaw_noise_deg),
        gripper=spec,
        sequence=SequenceConfig(pregrasp_offset=offset),
    )
    if config.sim_params is not None:
        from sawyer_grasp_env.calibrate.params import load_sim_params

        cfg = load_sim_params(config.sim_params).apply(cfg)
    from analytic_planner.progress import progress_bar

    with GraspSimulator(loaded.mesh, cfg) as sim:
        with progress_bar(len(poses) * config.trials, f"simulating {name}") as advance:
            rng = np.random.default_rng(config.seed)
            results = run_trials(sim, poses, widths, config.trials, rng, advance)
        strips = write_frame_strips(sim, poses, widths, out / "frames", name, config.seed)
    rows = []
    for r, strip in zip(results, strips, strict=True):
        lifts = sum(o.lifted for o in r.outcomes)
        places = sum(bool(o.placed_upright) for o in r.outcomes) if config.place else 0
        failures = dict(r.summary()["failures"])
        rows.append((lifts, places, len(r.outcomes), str(strip.relative_to(out)), failures))
    cache.parent.mkdir(parents=True, exist_ok=True)
    cache.write_text(json.dumps(rows))
    return rows  # type: ignore[return-value]


# ---------------------------------------------------------------------- how well metrics predict
def metric_prediction(rows: list[GraspRow], outcome: str = "lift") -> dict[str, dict[str, float]]:
    """For each metric: ROC AUC of its score for per-trial success (all planned grasps pooled;
    gravity resistance negated, lower being better) and Spearman's rho against per-grasp
    success rates."""
    planned = [r for r in rows if r.source in METRICS]
    out = {}
    for metric in METRICS:
        key, higher = SCORE_OF[metric]
        score = np.array([_score(r.scores.get(key), higher) for r in planned])
        rate = np.array([r.lift_rate if outcome == "lift" else r.place_rate for r in planned])
        k = np.array([r.lifts if outcome == "lift" else r.places for r in planned])
        n = np.array([r.trials for r in planned])
        labels = np.concatenate([[1] * ki + [0] * (ni - ki) for ki, ni in zip(k, n, strict=True)])
        per_trial = np.repeat(score, n)
        out[metric] = {"auc": roc_auc(per_trial, labels), "spearman": spearman(score, rate)}
    return out


def _score(value: Any, higher_is_better: bool) -> float:
    v = math.inf if value is None else float(value)
    return v if higher_is_better else -v


def summary_text(rows: list[GraspRow]) -> str:
    """A few sentences: which metric predicted simulated success best on this run."""
    pred = metric_prediction(rows)
    usable = {m: p for m, p in pred.items() if not math.isnan(p["auc"])}
    if not usable:
        return (
            "Every planned grasp had the same simulated outcome, so no metric can be told apart "
            "on this run (run more objects or trials)."
        )
    best = max(usable, key=lambda m: usable[m]["auc"])
    parts = [
        f"{m.replace('_', ' ')} AUC {p['auc']:.2f}, Spearman {p['spearman']:.2f}"
        for m, p in pred.items()
    ]
    lifted = sum(r.lifts for r in rows if r.source in METRICS)
    total = sum(r.trials for r in rows if r.source in METRICS)
    return (
        f"Over {counted(total, 'simulated trial')} of the planned grasps ({lifted} lifted), "
        f"the score that best separated successful from failed lifts was {best.replace('_', ' ')} "
        f"(ROC AUC {usable[best]['auc']:.2f}; 0.5 is chance). Per metric: {'; '.join(parts)}. "
        "These are simulated outcomes; real trials decide."
    )


def sim_to_real(rows: list[GraspRow]) -> dict[str, float]:
    """Spearman correlations over course grasps with real outcomes: real vs simulated success,
    and real success vs each metric (empty without real outcomes)."""
    real = [r for r in rows if r.real_success is not None]
    if len(real) < 2:
        return {}
    y = np.array([r.real_success for r in real], dtype=np.float64)
    out = {"simulated": spearman(np.array([r.lift_rate for r in real]), y)}
    for metric in METRICS:
        key, higher = SCORE_OF[metric]
        out[metric] = spearman(np.array([_score(r.scores.get(key), higher) for r in real]), y)
    return out


def config_from_args(objects: str, grasp_data: list[str], **kwargs: Any) -> ReportConfig:
    """A config from the command line's comma-separated objects and ``OBJECT:FILE`` pairs."""
    pairs = []
    for item in grasp_data:
        obj, sep, path = item.partition(":")
        if not sep or not obj or not path:
            raise InputError(f"--grasp-data expects OBJECT:FILE.npz, got {item!r}")
        pairs.append((obj, path))
    names = tuple(o.strip() for o in objects.split(",") if o.strip())
    if not names:
        raise InputError("--objects must name at least one object")
    return ReportConfig(objects=names, grasp_data=tuple(pairs), **kwargs)
