"""``sawyer-grasp simulate``: execute grasps on the simulated Sawyer (PyBullet loads lazily)."""

from __future__ import annotations

import argparse
import json
import math
import sys
import warnings
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from analytic_planner.cli import add_mesh_options, given_scale
from analytic_planner.cli_args import (
    nonnegative_float,
    nonnegative_int,
    positive_float,
    positive_int,
)
from analytic_planner.gripper import GripperSpec
from analytic_planner.outputs import check_writable
from analytic_planner.progress import progress_bar
from robot_core.sequence import SequenceConfig
from sawyer_grasp_common.errors import InputError


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``simulate`` to the ``sawyer-grasp`` parser."""
    p = sub.add_parser(
        "simulate",
        help="execute grasps on the simulated Sawyer: lift, and place without toppling",
        description=(
            "Run each grasp of a plan file (or of course grasp data: --mesh/--object with "
            "--grasps) on the Sawyer with its electric gripper in PyBullet: pre-grasp, approach, "
            "close, lift 15 cm, hold 1 s, then (unless --no-place) transport, lower, release and "
            "check the object stays upright. With --pose-noise the robot aims at a perturbed "
            "object pose (as from an AR-tag calibration), so repeated --trials give success "
            "rates. Prints lift and place success per grasp with diagnostics."
        ),
    )
    p.add_argument("--plan", help="plan file written by 'sawyer-grasp plan'")
    p.add_argument("--mesh", help="mesh file (with --grasps, or to check a plan's mesh)")
    p.add_argument("--object", help="bundled object (with --grasps)")
    p.add_argument("--grasps", help="course grasp file (.npz) with tip_poses")
    add_mesh_options(p)
    p.add_argument("--trials", type=positive_int, default=1, help="attempts per grasp (1)")
    p.add_argument(
        "--pose-noise", type=nonnegative_float, default=0.0, help="object position error sigma, m"
    )
    p.add_argument(
        "--yaw-noise", type=nonnegative_float, default=0.0, help="object yaw error sigma, degrees"
    )
    p.add_argument("--no-place", action="store_true", help="stop after the hold (lift test only)")
    p.add_argument(
        "--slot",
        type=int,
        choices=(2, 3, 4),
        default=None,
        help=(
            "finger slot of the gripper: 2 opens 1.55-5.72 cm, 3 3.45-7.62 cm, 4 5.35-9.52 cm "
            "(default: the slot the plan was made for; 3 for --grasps)"
        ),
    )
    p.add_argument(
        "--mass", type=positive_float, default=0.25, help="object mass, kg (0.25, the handout's)"
    )
    p.add_argument(
        "--grip-force", type=positive_float, default=20.0, help="force of each finger, N (20)"
    )
    p.add_argument(
        "--mu",
        type=nonnegative_float,
        default=0.5,
        help="physical friction coefficient of the object against pads and table (0.5)",
    )
    p.add_argument("--shake", action="store_true", help="shake during the hold")
    p.add_argument(
        "--profile",
        choices=("reference", "fast"),
        default="reference",
        help=(
            "physics profile: reference (default: the faithful settings) or fast (the "
            "environment's: the hold simulated for 0.5 s instead of 1 s; the README's "
            "'Physics profiles' gives how often the two agree)"
        ),
    )
    p.add_argument(
        "--params",
        help=(
            "sim-params.yaml of 'sawyer-grasp calibrate': its fitted values replace the "
            "defaults of --mu, --mass, --grip-force, --pose-noise and --yaw-noise (give one or "
            "the other for a parameter) and of the pads' contact patch"
        ),
    )
    p.add_argument("--seed", type=nonnegative_int, default=0, help="seed of every random draw (0)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--gui", action="store_true", help="open the PyBullet GUI")
    p.add_argument("--frames", help="write an image strip of each grasp's first attempt here")
    p.add_argument(
        "--frames-collision",
        action="store_true",
        help="draw the object as the convex parts the simulator collides (with --frames)",
    )
    p.set_defaults(func=_cmd_simulate)
    e = sub.add_parser(
        "env",
        help="run SawyerGrasp-v0 with two scripted policies and print their success",
        description=(
            "Run the SawyerGrasp-v0 environment for --episodes episodes with two scripted "
            "policies on the same seeds: 'top' always takes the best-ranked candidate with no "
            "residual, 'random' samples the action space. Prints success rate, mean reward and "
            "episodes per second: the baselines a learned policy has to beat."
        ),
    )
    e.add_argument("--episodes", type=positive_int, default=20, help="episodes per policy (20)")
    e.add_argument("--objects", default="bundled", help="bundled, random_urdfs[:test], or a folder")
    e.add_argument("--place", action="store_true", help="also place (success needs upright)")
    e.add_argument(
        "--stop-on-bad",
        action="store_true",
        help="stop at an unreadable mesh file of the object set, naming it (default: leave it "
        "out with one warning line, as evaluate, dataset, candidates and gym.make do)",
    )
    e.add_argument("--seed", type=nonnegative_int, default=0, help="seed of the first episode (0)")
    e.set_defaults(func=_cmd_env)
    _add_report_parser(sub)


def _add_report_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    r = sub.add_parser(
        "report",
        help="the handout's experiment report: plan, draw, simulate, tabulate, plot",
        description=(
            "For each object, plan --grasps-per-metric grasps with each metric (gravity, "
            "Ferrari-Canny, robust force closure), draw them, simulate each --trials times with "
            "5 mm / 2 degree calibration noise (lift, and place upright), and write DIR/report.md "
            "and DIR/report.html: every grasp's scores and success rates with 95% intervals, "
            "pictures, frame strips, a success bar chart, each metric against success with its "
            "rank correlation and ROC AUC, and a summary. --grasp-data OBJECT:FILE.npz adds "
            "course-format grasps (with their real outcomes when the file has them). Plans and "
            "simulations are reused from DIR unless --fresh."
        ),
    )
    r.add_argument("--out", required=True, help="folder to write the report into")
    r.add_argument(
        "--objects", default="pawn,nozzle", help="bundled names or mesh paths, comma separated"
    )
    r.add_argument(
        "--grasps-per-metric", type=positive_int, default=3, help="grasps per metric (3)"
    )
    r.add_argument(
        "--trials", type=positive_int, default=10, help="simulated trials per grasp (10)"
    )
    r.add_argument(
        "--candidates", type=positive_int, default=1000, help="contact pairs sampled (1000)"
    )
    r.add_argument(
        "--seed", type=nonnegative_int, default=0, help="seed of planning and trials (0)"
    )
    r.add_argument(
        "--grasp-data",
        action="append",
        default=[],
        metavar="OBJECT:FILE",
        help="course grasps to add",
    )
    r.add_argument("--no-place", action="store_true", help="lift only")
    r.add_argument(
        "--params",
        help="sim-params.yaml of 'sawyer-grasp calibrate': simulate with the fitted physics",
    )
    r.add_argument(
        "--fresh", action="store_true", help="plan and simulate again, ignoring the cache"
    )
    r.set_defaults(func=_cmd_report)


def _cmd_report(args: argparse.Namespace) -> int:
    from sawyer_grasp_env.report import check_inputs, config_from_args, run_report
    from sawyer_grasp_env.report_pages import write_report
    from sawyer_grasp_env.sim.process import c_stdout_to_stderr

    c_stdout_to_stderr()
    config = config_from_args(
        args.objects,
        args.grasp_data,
        grasps_per_metric=args.grasps_per_metric,
        trials=args.trials,
        candidates=args.candidates,
        seed=args.seed,
        place=not args.no_place,
        sim_params=args.params,
    )
    out = Path(args.out)
    check_inputs(config)  # a bad --grasp-data file before any folder is made
    check_writable({"--out": out / "report.md"})
    report = run_report(config, out, fresh=args.fresh, say=lambda t: print(t, file=sys.stderr))
    path = write_report(report, out)
    print(f"wrote {path} and {out / 'report.html'}")
    return 0


class _Grasps(NamedTuple):
    """What ``simulate`` runs: the mesh, tip poses and widths, how the mesh differs from the
    plan's ("" when it is the same), the gripper the grasps were planned for (``--slot``
    overrides its slot) and the sequence (the plan's pre-grasp offset)."""

    loaded: Any
    poses: list[np.ndarray]
    widths: list[float]
    mismatch: str
    gripper: GripperSpec
    sequence: SequenceConfig


def _load_grasps(args: argparse.Namespace) -> _Grasps:
    """The grasps of ``--plan`` or of ``--grasps`` on ``--mesh``/``--object``."""
    import dataclasses

    import meshes

    if args.plan:
        if args.grasps:
            raise InputError("give either --plan or --grasps, not both")
        from analytic_planner.plan_file import load_plan, load_plan_mesh

        plan = load_plan(args.plan)
        override = meshes.bundled_path(args.object) if args.object else args.mesh
        loaded = load_plan_mesh(plan, override, given_scale(args))
        poses = [g.T_obj_tip for g in plan.grasps]
        spec = GripperSpec.from_settings(plan.settings.get("gripper", {}))
        if args.slot is not None and args.slot != spec.slot:
            print(
                f"warning: the plan was made for finger slot {spec.slot}, simulating slot "
                f"{args.slot}",
                file=sys.stderr,
            )
            spec = dataclasses.replace(spec, slot=args.slot)
        if loaded.sha256 != plan.mesh_sha256:
            mismatch = "sha256 differs"
        elif not math.isclose(loaded.scale, plan.mesh_scale):
            mismatch = f"scale {loaded.scale:g} instead of the plan's {plan.mesh_scale:g}"
        else:
            mismatch = ""
        offsets = {g.pregrasp_offset for g in plan.grasps}
        if len(offsets) != 1:
            raise InputError(f"the plan's grasps have different pregrasp_offset values {offsets}")
        seq = SequenceConfig(pregrasp_offset=offsets.pop())
        return _Grasps(loaded, poses, [g.width for g in plan.grasps], mismatch, spec, seq)
    if not args.grasps or not (args.mesh or args.object):
        raise InputError("give --plan PLAN.json, or --mesh/--object with --grasps FILE.npz")
    from analytic_planner.cli import mesh_from_args
    from analytic_planner.grasp_data import load_grasp_data, off_surface

    loaded = mesh_from_args(args)
    data = load_grasp_data(args.grasps)
    if far := off_surface(data, loaded.mesh):
        warnings.warn(far, stacklevel=1)
    spec = GripperSpec(slot=args.slot or 3)
    return _Grasps(loaded, list(data.tips), list(data.widths), "", spec, SequenceConfig())


def _cmd_simulate(args: argparse.Namespace) -> int:
    from sawyer_grasp_env.sim.process import c_stdout_to_stderr

    c_stdout_to_stderr()
    if args.frames_collision and not args.frames:
        raise InputError("--frames-collision draws into the --frames folder: give --frames DIR")
    if args.frames:
        check_writable({"--frames": Path(args.frames) / "probe.png"})
    loaded, poses, widths, mismatch, gripper, sequence = _load_grasps(args)
    if not poses:
        raise InputError("no grasps to simulate")
    from sawyer_grasp_env.sim import GraspSimulator, SimConfig
    from sawyer_grasp_env.sim.config import ContactPhysics, physics_profile
    from sawyer_grasp_env.sim.frames import write_frame_strips
    from sawyer_grasp_env.sim.outcome import AttemptOutcome, Failure
    from sawyer_grasp_env.sim.trials import GraspTrials, run_trials

    xy, yaw = _plan_object_pose(args)
    cfg = SimConfig(
        object_xy=xy,
        object_yaw=yaw,
        sequence=sequence,
        place=not args.no_place,
        shake=args.shake,
        pose_noise=args.pose_noise,
        yaw_noise=math.radians(args.yaw_noise),
        gripper=gripper,
        grip_force=args.grip_force,
        object_mass=args.mass,
        show_collision=args.frames_collision,
        contact=ContactPhysics(friction=args.mu),
        physics=physics_profile(args.profile),
    )
    if args.params:
        cfg = _with_params(cfg, args)
    if mismatch:
        warnings.warn(f"the mesh is not the one the plan was made for ({mismatch})", stacklevel=1)
        none = [AttemptOutcome(False, None, Failure.MESH_MISMATCH)] * args.trials
        results = [GraspTrials(i, none, cfg.place) for i in range(len(poses))]
        print(_results_text(results, args.json, cfg.place))
        return 0
    camera = _plan_camera(args)
    if camera is not None:  # planned on the camera's estimate: grasp the scene's true object
        from sawyer_grasp_env.perceive import camera_trials

        with progress_bar(len(poses) * args.trials, "simulating") as advance:
            results = camera_trials(camera, poses, widths, cfg, args.trials, advance)
        print(_results_text(results, args.json, cfg.place))
        return 0
    with GraspSimulator(loaded.mesh, cfg, gui=args.gui) as sim:
        with progress_bar(len(poses) * args.trials, "simulating") as advance:
            results = run_trials(
                sim, poses, widths, args.trials, np.random.default_rng(args.seed), advance
            )
        print(_results_text(results, args.json, cfg.place))  # before drawing: never lost
        if args.frames:
            folder = Path(args.frames)
            written = write_frame_strips(sim, poses, widths, folder, loaded.name, args.seed)
            print(f"wrote {len(written)} frame strips to {folder}", file=sys.stderr)
    return 0


#: simulate's flags a fitted parameter replaces, and their defaults.
_FITTED_FLAGS = {
    "friction": ("--mu", "mu", 0.5),
    "object_mass": ("--mass", "mass", 0.25),
    "grip_force": ("--grip-force", "grip_force", 20.0),
    "pose_noise": ("--pose-noise", "pose_noise", 0.0),
    "yaw_noise": ("--yaw-noise", "yaw_noise", 0.0),
}


def _with_params(cfg: Any, args: argparse.Namespace) -> Any:
    """``cfg`` with the fit of ``--params`` applied; a flag given for a fitted parameter is
    refused (which of the two was meant is not ours to guess)."""
    from sawyer_grasp_env.calibrate.params import load_sim_params

    fit = load_sim_params(args.params)
    for name in fit.values:
        if name in _FITTED_FLAGS:
            flag, dest, default = _FITTED_FLAGS[name]
            if getattr(args, dest) != default:
                raise InputError(f"give {flag} or --params (which fits {name}), not both")
    if fit.not_identified:
        print(
            f"--params: {', '.join(fit.not_identified)} not identified by the fit: "
            "left at the defaults",
            file=sys.stderr,
        )
    return fit.apply(cfg)


def _plan_object_pose(args: argparse.Namespace) -> tuple[tuple[float, float], float]:
    """Where the object stands: where a plan's robot check had it (``plan --object-pose``),
    else the simulator's default workspace pose."""
    from robot_core.feasibility import plan_object_pose

    settings = json.loads(Path(args.plan).read_text()) if args.plan else {}
    return plan_object_pose(settings if isinstance(settings, dict) else {})


def _plan_camera(args: argparse.Namespace) -> dict[str, Any] | None:
    """The ``camera`` block of a plan made with ``plan --from-camera`` (else None)."""
    if not getattr(args, "plan", None):
        return None
    camera = json.loads(Path(args.plan).read_text()).get("camera")
    return dict(camera) if isinstance(camera, dict) else None


def _results_text(results: list[Any], as_json: bool, place: bool) -> str:
    from sawyer_grasp_env.sim.trials import trials_table

    rows = [r.summary() for r in results]
    return json.dumps(rows, indent=2) if as_json else trials_table(rows, place)


def _cmd_env(args: argparse.Namespace) -> int:
    import time

    import gymnasium as gym

    import sawyer_grasp_env  # noqa: F401  (registration)
    from sawyer_grasp_env.sim.process import c_stdout_to_stderr

    c_stdout_to_stderr()

    env = gym.make(
        "SawyerGrasp-v0",
        objects=args.objects,
        place=args.place,
        skip_unreadable=not args.stop_on_bad,
    )
    top = env.unwrapped.codec.encode(0)  # type: ignore[attr-defined]
    env.action_space.seed(args.seed)
    print(f"{'policy':<8} {'episodes':>8} {'success':>8} {'reward':>8} {'episodes/s':>11}")
    for name in ("top", "random"):
        wins, total, start = 0, 0.0, time.perf_counter()
        with progress_bar(args.episodes, f"{name} policy") as advance:
            for ep in range(args.episodes):
                env.reset(seed=args.seed + ep)
                action = top if name == "top" else env.action_space.sample()
                _, reward, _, _, info = env.step(action)
                wins += int(info["is_success"])
                total += float(reward)
                advance(ep + 1, args.episodes)
        rate = args.episodes / (time.perf_counter() - start)
        print(
            f"{name:<8} {args.episodes:>8} {wins / args.episodes:>8.2f} "
            f"{total / args.episodes:>8.2f} {rate:>11.1f}"
        )
    env.close()
    return 0
