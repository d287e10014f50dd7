"""``sawyer-grasp replay`` and ``sawyer-grasp trials``: plans on a robot, and their trial logs."""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from analytic_planner.cli_args import (
    nonnegative_float,
    nonnegative_int,
    port_number,
    port_or_any,
    positive_float,
    positive_int,
)
from robot_core.sequence import SequenceConfig
from sawyer_grasp_common.errors import InputError

if TYPE_CHECKING:
    from analytic_planner.plan_file import Plan


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``replay`` and ``trials`` to the ``sawyer-grasp`` parser."""
    r = sub.add_parser(
        "replay",
        help="replay a plan's grasps on a robot (dry run unless --execute), logging each trial",
        description=(
            "Find the object from its AR tag, then for each grasp of the plan build the grasp "
            "sequence (pre-grasp, approach, close, lift, hold, and with --place transport, "
            "lower, release, retreat), plan every motion with the robot's inverse kinematics "
            "and check it (reach, joint limits, workspace box, table clearance, joint jumps). "
            "Without --execute this is a dry run: the checked plan is printed and nothing "
            "moves. With --execute each trial is run, judged and appended to --log. Backend "
            "'sim' is the simulated Sawyer (its outcomes are measured)."
        ),
    )
    r.add_argument("plan", help="plan file written by 'sawyer-grasp plan'")
    r.add_argument(
        "--backend",
        choices=("sim", "rosbridge", "ros"),
        default="sim",
        help=(
            "the simulated Sawyer (default), the real one through a rosbridge websocket, or "
            "from inside a ROS workspace (rospy, intera_interface)"
        ),
    )
    r.add_argument("--host", default="localhost", help="rosbridge host (localhost)")
    r.add_argument("--port", type=port_number, default=9090, help="rosbridge port (9090)")
    r.add_argument("--tag", help="the object's AR-tag offset file (YAML; rosbridge)")
    r.add_argument(
        "--readings", type=positive_int, default=10, help="AR-tag readings averaged (10)"
    )
    r.add_argument(
        "--auto",
        action="store_true",
        help=(
            "no operator: take the gripper's holding guess instead of asking after each trial, "
            "judge each place upright or toppled from the tag read after it, calibrate an "
            "uncalibrated gripper without asking, and when the object's tag is not seen (or "
            "the object lies on another face than its plan's) before a trial wait "
            "--object-wait s for it instead of asking"
        ),
    )
    r.add_argument(
        "--object-wait",
        type=positive_float,
        default=60.0,
        help="--auto: seconds to wait for the object's tag to come back before stopping (60)",
    )
    r.add_argument("--trials", type=positive_int, default=1, help="attempts per grasp (1)")
    r.add_argument("--place", action="store_true", help="also place each lifted object")
    r.add_argument("--execute", action="store_true", help="move the robot (default: dry run)")
    r.add_argument("--log", help="trial log to append to (JSON Lines; required with --execute)")
    r.add_argument("--resume", action="store_true", help="skip the trials --log already has")
    r.add_argument(
        "--speed", type=positive_float, default=0.3, help="joint speed ratio (0.3, at most 0.5)"
    )
    r.add_argument(
        "--table-z",
        type=float,
        help=(
            "the table top's height in the robot base frame, m, as measured in the lab "
            "(default: from each calibration, where the object stands on the plan's table "
            "plane); every motion keeps the pads 2 mm and the arm 1 cm above it"
        ),
    )
    r.add_argument(
        "--no-moveit-scene",
        action="store_true",
        help="--backend ros: do not put the table and the object into MoveIt's planning scene "
        "(by default they are, for RViz; a failure there only warns)",
    )
    r.add_argument("--seed", type=nonnegative_int, default=0, help="seed of the sim's tag noise")
    r.set_defaults(func=_cmd_replay)
    t = sub.add_parser(
        "trials",
        help="summarize a trial log, or convert it to the course grasp format",
        description=(
            "'trials summarize LOG' prints success per grasp with the plan's metric scores; "
            "'trials to-npz LOG --plan PLAN --out FILE.npz' writes the course grasp-data format "
            "with the real outcomes as 'results', for 'sawyer-grasp score'."
        ),
    )
    t.add_argument("action", choices=("summarize", "to-npz"))
    t.add_argument("log", help="trial log (JSON Lines)")
    t.add_argument("--plan", help="the plan the log replayed (for to-npz)")
    t.add_argument("--out", help="course .npz file to write (for to-npz)")
    t.add_argument("--json", action="store_true", help="print JSON instead of a table")
    t.set_defaults(func=_cmd_trials)
    _register_sim_robot(sub)


def _register_sim_robot(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    s = sub.add_parser(
        "sim-robot",
        help="a simulated Sawyer behind a rosbridge websocket, to rehearse 'replay --backend "
        "rosbridge' on a laptop",
        description=(
            "Run the PyBullet Sawyer with the object on its table in real time, serving the "
            "topics the real robot's rosbridge serves: /robot/joint_states, JointCommand "
            "position streams driving the arm (with Intera's speed ratio and 0.2 s command "
            "timeout), the gripper's IO command and state topics (Intera's signals: the "
            "opening beyond fully closed, acknowledgements, state at 5 Hz on change, "
            "is_moving while the fingers travel), /ar_pose_marker from the object's true pose "
            "with reading noise, and collision_detection_state when the arm pushes the table "
            "or an obstacle (it then holds still for 2 s). 'sawyer-grasp replay PLAN --backend "
            "rosbridge --host localhost --port PORT --tag TAG.yaml' then runs against it. "
            "Runs until Ctrl-C."
        ),
    )
    what = s.add_mutually_exclusive_group(required=True)
    what.add_argument("--object", help="a bundled object (pawn, nozzle, cube)")
    what.add_argument("--mesh", help="a mesh file (.obj/.stl/.ply/.off)")
    s.add_argument(
        "--tag",
        required=True,
        help="the object's AR-tag file (the one 'replay --tag' reads): the marker is published "
        "where it puts the tag on the simulated object",
    )
    s.add_argument("--port", type=port_or_any, default=9090, help="port (9090; 0: any free)")
    s.add_argument("--host", default="127.0.0.1", help="address to listen on (127.0.0.1)")
    s.add_argument("--seed", type=nonnegative_int, default=0, help="seed of the tag noise (0)")
    s.add_argument(
        "--tag-noise",
        type=nonnegative_float,
        default=0.001,
        help="standard deviation of each tag reading, m per axis and rad (0.001)",
    )
    s.add_argument(
        "--obstacle",
        action="append",
        default=[],
        metavar="X,Y,Z,SX,SY,SZ",
        help="a static box (centre and size, m, robot base frame) the arm can run into; repeat "
        "for more",
    )
    s.add_argument(
        "--collision-force",
        type=positive_float,
        default=30.0,
        help="push of a moving link on the table or an obstacle that the robot reports as a "
        "collision, N (30)",
    )
    s.add_argument(
        "--uncalibrated",
        action="store_true",
        help="start with the gripper uncalibrated, as after power-up",
    )
    s.set_defaults(func=_cmd_sim_robot)


def _cmd_sim_robot(args: argparse.Namespace) -> int:
    import signal

    import meshes
    from hardware.calibration import load_tag_offset
    from hardware.sim_robot.bridge import SimRobotServer
    from hardware.sim_robot.device import Box, SimRobotConfig, SimulatedSawyer
    from sawyer_grasp_env.candidates import load_object_mesh

    tag = load_tag_offset(args.tag)
    obstacles = [Box.parse(text) for text in args.obstacle]
    if args.object:
        mesh = meshes.load(args.object).mesh
        name = args.object
    else:
        mesh = load_object_mesh(Path(args.mesh))
        name = Path(args.mesh).name
    config = SimRobotConfig(
        tag_noise=args.tag_noise,
        calibrated=not args.uncalibrated,
        collision_force=args.collision_force,
    )
    device = SimulatedSawyer(mesh, tag, config, np.random.default_rng(args.seed), obstacles)
    server = SimRobotServer(device, args.host, args.port)
    signal.signal(signal.SIGTERM, lambda *_: server.stop())

    def ready(port: int) -> None:
        p = device.object_pose()[:3, 3]
        print(
            f"sim-robot: the Sawyer with {name} on its table (at {p[0]:.3f} {p[1]:.3f} "
            f"{p[2]:.3f} m, AR tag {tag.tag_id}) on ws://{args.host}:{port}; Ctrl-C stops",
            flush=True,
        )

    try:
        server.run(ready)
    except KeyboardInterrupt:
        pass
    finally:
        device.close()
    print(f"sim-robot: stopped ({server.dropped_lag:.2f} s of physics lag dropped)", flush=True)
    return 0


def _cmd_replay(args: argparse.Namespace) -> int:
    from dataclasses import asdict, replace

    from analytic_planner import __version__
    from analytic_planner.plan_file import load_plan
    from hardware.replay import GripperFault, ReplayConfig, TrialProtocol, replay
    from robot_core.motion import SafetyConfig
    from robot_core.trial_log import TrialWriter, read_log

    if args.execute and not args.log:
        raise InputError("--execute records every trial: give --log TRIALS.jsonl")
    # refuses a speed over the cap first
    safety = SafetyConfig(speed_ratio=args.speed, table_z=args.table_z)
    plan = load_plan(args.plan)
    offsets = {g.pregrasp_offset for g in plan.grasps}
    sequence = SequenceConfig(pregrasp_offset=offsets.pop() if len(offsets) == 1 else 0.1)
    config = ReplayConfig(
        trials=args.trials,
        place=args.place,
        execute=args.execute,
        sequence=sequence,
        safety=safety,
        protocol=TrialProtocol(
            # nobody puts a simulated object back: the sim backend does not wait for it
            object_wait=0.0 if args.backend == "sim" else args.object_wait,
            payload=plan.settings.get("grasp_model", {}).get("mass"),
        ),
    )
    config = replace(config, object_bounds=_object_bounds(plan))
    ask = None if args.auto or args.backend == "sim" else input  # the sim asks nobody
    backend = _backend(args, plan, sequence, config.protocol)
    try:
        if args.execute and hasattr(backend, "prepare"):
            try:
                backend.prepare(ask)
            except GripperFault as exc:
                raise InputError(f"the gripper is not ready: {exc}") from None
        calibration = backend.calibrate()
        header = {
            "plan": str(Path(args.plan).resolve()),
            "plan_sha256": _sha256(args.plan),
            "backend": backend.name,
            "calibration": calibration.to_json(),
            "versions": {"sawyer-grasp": __version__},
            "settings": json.loads(json.dumps(asdict(config), default=float)),
            "scores": {str(i): g.scores for i, g in enumerate(plan.grasps)},
        }
        writer = TrialWriter(args.log, header, resume=args.resume) if args.execute else None
        done = read_log(args.log).done() if args.execute and args.resume else set()
        results = replay(
            plan, backend, config, writer, calibration=calibration, done=done, say=_say, ask=ask
        )
    finally:
        backend.close()
    if args.execute:
        lifted = sum(o.lifted for _, _, o in results)
        kinds = Counter(o.failure.value for _, _, o in results if o.failure is not None)
        failed = "".join(f", {n} {kind}" for kind, n in sorted(kinds.items()))
        from analytic_planner.progress import counted

        ran = counted(len(results), "trial")
        placed = ""
        if args.place:
            upright = sum(o.placed_upright is True for _, _, o in results)
            placed = f", {upright} placed upright"
        print(f"{ran} run, {lifted} lifted{placed}{failed}; logged to {args.log}")
    return 0


def _object_bounds(plan: Plan) -> Any:
    """The plan's mesh bounds (object frame), for the check that the fingers do not sweep
    through the object on the way to a grasp; None with a warning when the mesh is not here."""
    import warnings

    from analytic_planner.plan_file import load_plan_mesh

    try:
        lo, hi = load_plan_mesh(plan).mesh.bounds
    except InputError as exc:
        warnings.warn(
            f"the plan's mesh is not here ({exc}): motions are not checked against the object",
            stacklevel=2,
        )
        return None
    return (tuple(float(v) for v in lo), tuple(float(v) for v in hi))


def _backend(args: argparse.Namespace, plan: Plan, sequence: SequenceConfig, protocol: Any) -> Any:
    if args.backend in ("rosbridge", "ros"):
        from analytic_planner.gripper import GripperSpec
        from hardware.calibration import check_finger_slot, load_tag_offset
        from hardware.replay import auto_judge
        from hardware.streaming import RobotBackend, StreamingRobot

        if not args.tag:
            raise InputError(f"--backend {args.backend} finds the object by its AR tag: give --tag")
        tag = load_tag_offset(args.tag)
        check_finger_slot(tag, GripperSpec.from_settings(plan.settings["gripper"]).slot, args.tag)
        judge = auto_judge if args.auto else _ask_operator
        transport = _transport(args)
        robot = StreamingRobot(transport, args.speed)
        use_scene = args.backend == "ros" and not args.no_moveit_scene
        scene = _scene_hook(transport, plan) if use_scene else None
        return RobotBackend(
            args.backend, robot, tag, judge, protocol, args.readings, on_calibrated=scene
        )
    from analytic_planner.plan_file import load_plan_mesh
    from hardware.sim_backend import SimBackend

    mesh = load_plan_mesh(plan).mesh
    return SimBackend(mesh, sequence, args.place, np.random.default_rng(args.seed))


def _transport(args: argparse.Namespace) -> Any:
    if args.backend == "ros":
        from hardware.ros_backend import RosTransport

        return RosTransport.connect()
    from hardware.rosbridge_backend import RosbridgeTransport

    return RosbridgeTransport(args.host, args.port)


def _scene_hook(transport: Any, plan: Plan) -> Any:
    """Put the table and the calibrated object into MoveIt's planning scene."""
    from robot_core.motion import table_height

    def add(calibration: Any) -> None:
        import warnings

        table_z = table_height(calibration.T_base_obj, plan.table_z)
        try:
            transport.calls.add_scene(
                table_z, plan.mesh_path, plan.mesh_scale, calibration.T_base_obj
            )
        except Exception as exc:  # the scene is for RViz: the replay's own checks go on
            warnings.warn(
                f"MoveIt's planning scene was not updated ({type(exc).__name__}: {exc}); the "
                "replay goes on, but RViz will not show the table and the object",
                stacklevel=2,
            )

    return add


def _ask_operator(holding: bool, placed: bool) -> tuple[bool, bool | None]:
    """The operator confirms or corrects the gripper's guess (Enter keeps it)."""
    guess = "Y/n" if holding else "y/N"
    answer = input(f"holding the object? the gripper says {'yes' if holding else 'no'} [{guess}] ")
    lifted = holding if not answer.strip() else answer.strip().lower().startswith("y")
    upright = None
    if placed:
        upright = input("placed upright? [y/n] ").strip().lower().startswith("y")
    return lifted, upright


def _say(text: str) -> None:
    """The dry run's checked plans (its result) and each trial's notes, on standard output."""
    print(text, flush=True)


def _sha256(path: str) -> str:
    import hashlib

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _cmd_trials(args: argparse.Namespace) -> int:
    from robot_core.trial_log import read_log, summarize, to_course_npz

    log = read_log(args.log)
    if args.action == "to-npz":
        if not (args.plan and args.out):
            raise InputError("to-npz needs --plan PLAN.json and --out FILE.npz")
        from analytic_planner.outputs import check_writable
        from analytic_planner.plan_file import load_plan

        check_writable({"--out": args.out})
        to_course_npz(log, load_plan(args.plan), args.out)
        print(f"wrote {args.out}", file=sys.stderr)
        return 0
    rows = summarize(log)
    print(json.dumps(rows, indent=2) if args.json else _table(rows))
    return 0


def _table(rows: list[dict[str, object]]) -> str:
    head = f"{'grasp':>5} {'trials':>6} {'lift':>6} {'place':>6}  {'robust FC':>9}  failures"
    lines = [head, "-" * len(head)]
    for r in rows:
        place = r["place_success_rate"]
        rfc = r["scores"].get("robust_force_closure") if r["scores"] else None  # type: ignore[attr-defined]
        fails = ", ".join(f"{k} {v}" for k, v in r["failures"].items()) or "-"  # type: ignore[attr-defined]
        lines.append(
            f"{r['grasp']:>5} {r['trials']:>6} {r['lift_success_rate']:>6.2f} "
            f"{'-' if place is None else f'{place:.2f}':>6}  "
            f"{'-' if rfc is None else f'{rfc:.2f}':>9}  {fails}"
        )
    return "\n".join(lines)
