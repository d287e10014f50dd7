"""The analytic subcommands of ``sawyer-grasp``: score, plan, show (see :mod:`sawyer_grasp_cli`)."""

from __future__ import annotations

import argparse
import json
import math
import sys
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from analytic_planner.cli_args import (
    int_at_least,
    nonnegative_float,
    nonnegative_int,
    positive_float,
    positive_int,
)
from analytic_planner.planner import with_center_of_mass
from analytic_planner.ranking import PLAN_METRICS
from analytic_planner.tables import plan_rows, score_rows, score_table
from sawyer_grasp_common.errors import InputError

if TYPE_CHECKING:
    from analytic_planner.config import GraspConfig
    from meshes import LoadedMesh


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the analytic subcommands (score, plan, show) to the ``sawyer-grasp`` parser."""
    score = sub.add_parser(
        "score",
        help="score course-format grasps with every metric",
        description=(
            "Score grasps from a course grasp file (.npz with grasp_vertices, normals and "
            "optionally tip_poses and results) on a mesh: width, force closure, gravity "
            "resistance (N, lower is better), Ferrari-Canny (exact hull epsilon and the "
            "handout's Monte Carlo form), robust force closure with its standard error, and the "
            "recorded real success rate."
        ),
    )
    add_mesh_args(score)
    score.add_argument("--grasps", required=True, help="course grasp file (.npz)")
    score.add_argument("--json", action="store_true", help="print JSON instead of a table")
    _add_model_args(score)
    score.set_defaults(func=_cmd_score)
    _add_plan_parser(sub)
    _add_show_parser(sub)


def mesh_from_args(args: argparse.Namespace) -> LoadedMesh:
    """The mesh named by ``--object`` or ``--mesh`` (see :func:`add_mesh_args`), loaded at
    ``--units`` times ``--scale`` (holes refused under ``--strict``) and checked to be 1-50 cm
    across."""
    import meshes
    from meshes.units import check_size

    source = meshes.bundled_path(args.object) if args.object else args.mesh
    loaded = meshes.load(source, scale=mesh_scale(args), strict=args.strict)
    check_size(float(loaded.mesh.extents.max()), loaded.scale, str(source))
    return loaded


def mesh_scale(args: argparse.Namespace) -> float:
    """Metres per mesh-file unit from ``--units`` and ``--scale``."""
    from meshes.units import UNITS

    return float(UNITS[args.units or "m"] * (1.0 if args.scale is None else args.scale))


def given_scale(args: argparse.Namespace) -> float | None:
    """The scale of ``--units``/``--scale`` when either was given, else None (a plan's own)."""
    return None if args.units is None and args.scale is None else mesh_scale(args)


def add_mesh_args(parser: argparse.ArgumentParser, camera: bool = False) -> None:
    """``--mesh`` or ``--object`` (or, with ``camera``, ``--from-camera``; one required), with
    the mesh options."""
    src = parser.add_mutually_exclusive_group(required=True)
    src.add_argument("--mesh", help="mesh file (OBJ/STL/PLY/OFF/glTF), object frame")
    src.add_argument("--object", help="bundled object: pawn, nozzle or cube")
    if camera:
        src.add_argument(
            "--from-camera",
            metavar="RECORD",
            help=(
                "plan on what 'sawyer-grasp perceive --out RECORD' estimated (a box of the "
                "estimated size, written beside the plan, or the registered known mesh); "
                "'simulate --plan' then grasps the true object through the estimated pose"
            ),
        )
    add_mesh_options(parser)


def add_mesh_options(parser: argparse.ArgumentParser) -> None:
    """``--units``, ``--scale`` and ``--strict`` for a command that reads a mesh."""
    from meshes.units import UNITS

    parser.add_argument(
        "--units",
        choices=tuple(UNITS),
        default=None,
        help="length unit of the mesh file (default m, as course meshes; a plan's own unit)",
    )
    parser.add_argument(
        "--scale",
        type=positive_float,
        default=None,
        help="multiply the mesh's coordinates by this, after --units (default 1)",
    )
    parser.add_argument(
        "--strict",
        action="store_true",
        help="refuse an open mesh instead of filling its small holes",
    )


def _add_model_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--seed", type=nonnegative_int, default=0, help="seed of every random draw (0)"
    )
    parser.add_argument(
        "--mu", type=nonnegative_float, default=0.5, help="friction coefficient (0.5)"
    )
    parser.add_argument(
        "--gamma", type=nonnegative_float, default=0.1, help="torsional friction, m (0.1)"
    )
    parser.add_argument("--mass", type=positive_float, default=0.25, help="object mass, kg (0.25)")
    parser.add_argument(
        "--com",
        choices=("mesh", "origin"),
        default="mesh",
        help=(
            "centre of mass for gravity resistance: the mesh's at uniform density (default, "
            "what the simulator uses) or the object origin (the handout's assumption)"
        ),
    )
    parser.add_argument(
        "--num-facets", type=int_at_least(3), default=32, help="friction pyramid edges (32)"
    )
    parser.add_argument(
        "--mc-samples", type=positive_int, default=1000, help="Ferrari-Canny MC wrenches"
    )
    parser.add_argument(
        "--robust-samples", type=positive_int, default=100, help="robust FC draws (100)"
    )
    parser.add_argument(
        "--perturbation",
        choices=("pose", "contacts", "tangent"),
        default="pose",
        help="robust FC disturbance: gripper pose (default), contacts, tangent-plane contacts",
    )


def _add_plan_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    plan = sub.add_parser(
        "plan",
        help="plan grasps on a mesh and write a plan file",
        description=(
            "Analytic-only planning: sample contact pairs on the mesh, place the Rethink "
            "gripper along several approach directions, drop poses whose fingers, pads, body or "
            "wrist hit the object or come near the table (the plane through the mesh's lowest "
            "point), score the rest with every metric, rank by --metric, drop near-duplicates "
            "and write the top K to a JSON plan file (and a picture with --png)."
        ),
    )
    add_mesh_args(plan, camera=True)
    plan.add_argument(
        "--metric",
        choices=PLAN_METRICS,
        default="ferrari_canny",
        help=(
            "ranking metric (ferrari_canny); combined = mean percentile rank of all three; "
            "learned = P(success) by the success model of --model"
        ),
    )
    plan.add_argument(
        "--model",
        help=(
            "success model for --metric learned: a file from 'sawyer-grasp predictor', or "
            "'shipped' (the one trained on simulated random_urdfs outcomes)"
        ),
    )
    plan.add_argument(
        "--weights",
        type=nonnegative_float,
        nargs=3,
        default=(1.0, 1.0, 1.0),
        metavar=("G", "FC", "RFC"),
        help="weights of gravity, Ferrari-Canny and robust FC for --metric combined (1 1 1)",
    )
    plan.add_argument("--top", type=positive_int, default=3, help="number of grasps to keep (3)")
    plan.add_argument(
        "--candidates", type=positive_int, default=1000, help="contact pairs sampled (1000)"
    )
    plan.add_argument(
        "--sampler",
        choices=("antipodal", "surface_pairs"),
        default="antipodal",
        help="antipodal ray sampler (default) or the handout's random surface pairs",
    )
    plan.add_argument(
        "--approaches", type=positive_int, default=8, help="approach directions tried (8)"
    )
    plan.add_argument(
        "--slot",
        type=int,
        choices=(2, 3, 4),
        default=3,
        help=(
            "finger slot of the gripper: 2 grasps 1.65-5.52 cm, 3 (default) 3.55-7.42 cm, "
            "4 5.45-9.32 cm (the closed/open gap with 1 mm squeeze and 2 mm clearance); "
            "recorded in the plan file for the simulator"
        ),
    )
    plan.add_argument(
        "--robot",
        choices=("sawyer", "none"),
        default="sawyer",
        help=(
            "sawyer (default): keep only grasps the Sawyer can carry out with the object on "
            "the table at --object-pose (or the camera's estimate): the whole grasp sequence "
            "(pre-grasp, approach, lift, place) within reach and the joint limits, every arm "
            "link and the pads above the table, the open fingers clear of the object on the "
            "way; none: object-only planning"
        ),
    )
    plan.add_argument(
        "--object-pose",
        type=float,
        nargs=3,
        metavar=("X", "Y", "YAW"),
        help=(
            "where the object stands for --robot sawyer: robot base frame x and y (m) and yaw "
            "about the vertical (degrees); default 0.65 0 0, the simulator's workspace"
        ),
    )
    plan.add_argument("--out", required=True, help="plan file to write (JSON)")
    plan.add_argument("--png", help="also draw the chosen grasps into this PNG")
    _add_model_args(plan)
    plan.set_defaults(func=_cmd_plan)


def _add_show_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    show = sub.add_parser(
        "show",
        help="print and draw an existing plan file",
        description=(
            "Print a plan's grasps as a table and, with --png, draw them on the plan's mesh "
            "(at the plan's mesh scale) into a picture."
        ),
    )
    show.add_argument("plan", help="plan file (JSON)")
    show.add_argument("--png", help="also draw the grasps into this PNG")
    show.add_argument("--mesh", help="mesh to draw on (default: the plan's mesh_path)")
    add_mesh_options(show)
    show.set_defaults(func=_cmd_show)


def _cmd_score(args: argparse.Namespace) -> int:
    from analytic_planner.grasp_data import load_grasp_data, off_surface
    from analytic_planner.scoring import score_grasps

    loaded = mesh_from_args(args)
    data = load_grasp_data(args.grasps)
    cfg = with_center_of_mass(_grasp_config(args), args.com, loaded.mesh)
    if not args.json:
        print(f"{loaded.name}: {loaded.report.summary()}", file=sys.stderr)
    if far := off_surface(data, loaded.mesh):
        warnings.warn(far, stacklevel=1)
    scores = score_grasps(
        loaded.mesh,
        data.grasp_vertices,
        data.normals,
        rng=np.random.default_rng(args.seed),
        config=cfg,
        tip_poses=data.tip_poses,
        mc_samples=args.mc_samples,
    )
    rows = score_rows(scores, data.success_rates)
    print(json.dumps(rows, indent=2) if args.json else score_table(rows))
    return 0


def _grasp_config(args: argparse.Namespace) -> GraspConfig:
    from analytic_planner.config import GraspConfig, RobustConfig

    robust = RobustConfig(perturbation=args.perturbation, n_samples=args.robust_samples)
    return GraspConfig(
        mu=args.mu, gamma=args.gamma, mass=args.mass, num_facets=args.num_facets, robust=robust
    )


def _cmd_plan(args: argparse.Namespace) -> int:
    from analytic_planner.gripper import GripperSpec
    from analytic_planner.outputs import atomic_outputs, check_writable
    from analytic_planner.plan_file import plan_text
    from analytic_planner.planner import PLAN_STAGES, PlannerConfig, plan_mesh
    from analytic_planner.progress import stage_bar

    if args.png and not args.png.lower().endswith(".png"):
        raise InputError(f"--png must name a .png file, got {args.png!r}")
    check_writable({"--out": args.out, "--png": args.png})
    cfg = PlannerConfig(
        sampler=args.sampler,
        candidates=args.candidates,
        approaches=args.approaches,
        metric=args.metric,
        weights=tuple(args.weights),
        top_k=args.top,
        mc_samples=args.mc_samples,
        model=args.model,
    )
    if cfg.model is not None:
        from analytic_planner.learned import load_model

        load_model(cfg.model)  # a bad model file fails before the mesh is planned
    gcfg, spec = _grasp_config(args), GripperSpec(slot=args.slot)
    record, box_stl = None, None
    if args.from_camera:
        from analytic_planner.camera_plan import camera_mesh, read_record

        record = read_record(args.from_camera)
        loaded, box_stl = camera_mesh(record, Path(args.out))
    else:
        loaded = mesh_from_args(args)
    gcfg = with_center_of_mass(gcfg, args.com, loaded.mesh)
    robot = _robot_placement(args, loaded.mesh, record)
    print(f"{loaded.name}: {loaded.report.summary()}", file=sys.stderr)
    with stage_bar(PLAN_STAGES, f"planning {loaded.name}") as say:
        result, plan = plan_mesh(
            loaded,
            seed=args.seed,
            config=cfg,
            grasp_config=gcfg,
            gripper=spec,
            stage=say,
            robot=robot,
        )
    _report_planning(result, args.top, robot is not None)
    if record is not None:
        from analytic_planner.camera_plan import camera_block

        plan.settings["camera"] = camera_block(record, args.from_camera)
    with atomic_outputs() as out:  # the plan and its picture together, or neither
        if box_stl is not None:
            out.path(loaded.path).write_bytes(box_stl)
        out.write_text(args.out, plan_text(plan))
        if args.png:
            from analytic_planner.render import render_plan

            render_plan(plan, loaded.mesh, out.path(args.png))
    print(score_table(plan_rows(plan)))
    learned = plan.settings.get("learned")
    if learned:  # what the ranking was by
        ranked = ", ".join(f"#{i} {p:.2f}" for i, p in enumerate(learned["success"]))
        print(f"P(success) by the success model, the ranking: {ranked}")
    written = f"{args.out} and {args.png}" if args.png else args.out
    print(f"wrote {written}", file=sys.stderr)
    return 0


def _robot_placement(args: argparse.Namespace, mesh: Any, record: dict[str, Any] | None) -> Any:
    """The robot check of ``--robot`` and ``--object-pose`` (None for ``--robot none``)."""
    if args.robot == "none":
        if args.object_pose is not None:
            raise InputError("--object-pose places the object for --robot sawyer, not none")
        return None
    from robot_core.feasibility import TABLE_Z, RobotPlacement, default_placement, object_pose

    if record is not None:
        if args.object_pose is not None:
            raise InputError("--from-camera gives the object's pose: leave out --object-pose")
        T = np.asarray(record["estimate"]["T_world_obj"], dtype=float)
    elif args.object_pose is not None:
        x, y, yaw_deg = args.object_pose
        T = object_pose(x, y, math.radians(yaw_deg), float(mesh.bounds[0, 2]), TABLE_Z)
    else:
        return default_placement(mesh)
    return RobotPlacement(T, np.asarray(mesh.bounds, dtype=float))


def _report_planning(result: object, top: int, robot: bool = False) -> None:
    from analytic_planner.planner import PlanResult

    assert isinstance(result, PlanResult)
    t = result.timings
    kept = len(result.candidates.points)
    # pairs the opening range threw away while sampling are not among the candidate pairs
    width = {k: v for k, v in result.rejected.items() if k.startswith(("narrower", "wider"))}
    among = {k: v for k, v in result.rejected.items() if k not in width}
    rejected = ", ".join(f"{k} {v}" for k, v in sorted(among.items())) or "none"
    skipped = "".join(f"; {v} sampled pairs {k}, not kept" for k, v in sorted(width.items()))
    print(
        f"{result.sampled} candidate pairs, {kept} collision-free (rejected: {rejected})"
        f"{skipped}; sampling {t['sampling']:.2f} s, collision {t['collision']:.2f} s, "
        f"scoring {t['scoring']:.2f} s",
        file=sys.stderr,
    )
    found = len(result.chosen.points)
    refused = sum(result.robot_rejected.values())
    if robot:
        limits = ", ".join(f"{k} {v}" for k, v in sorted(result.robot_rejected.items()))
        print(
            f"robot check (the Sawyer, the whole grasp sequence): {found + refused} ranked "
            f"grasps checked, {refused} refused" + (f" ({limits})" if refused else ""),
            file=sys.stderr,
        )
    arm = " the arm can carry out" if robot else ""
    if found == 0:
        raise InputError(
            f"no candidate grasp{arm} is in force closure; try more --candidates"
            + (", another --object-pose, or --robot none" if robot else "")
        )
    if found < top:
        every = {**result.rejected, **{f"robot: {k}": v for k, v in result.robot_rejected.items()}}
        worst = ", ".join(f"{k} {v}" for k, v in sorted(every.items(), key=lambda kv: -kv[1])[:2])
        warnings.warn(
            f"--top {top}: only {found} distinct grasps in force closure{arm} were found "
            f"among {result.sampled} sampled pairs (most rejected: {worst}); try more "
            "--candidates",
            stacklevel=2,
        )


def _cmd_show(args: argparse.Namespace) -> int:
    from analytic_planner.outputs import atomic_outputs, check_writable
    from analytic_planner.plan_file import load_plan, load_plan_mesh
    from analytic_planner.render import render_plan

    if args.png and not args.png.lower().endswith(".png"):
        raise InputError(f"--png must name a .png file, got {args.png!r}")
    check_writable({"--png": args.png})
    plan = load_plan(args.plan)
    print(score_table(plan_rows(plan)))
    if not args.png:
        return 0
    loaded = load_plan_mesh(plan, args.mesh, given_scale(args))
    if loaded.sha256 != plan.mesh_sha256:
        warnings.warn(
            f"{loaded.path} is not the mesh the plan was made for (sha256 differs)", stacklevel=1
        )
    with atomic_outputs() as out:
        render_plan(plan, loaded.mesh, out.path(args.png))
    print(f"wrote {args.png}", file=sys.stderr)
    return 0
