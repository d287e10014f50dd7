"""``sawyer-grasp candidates`` and ``sawyer-grasp dataset``: per-object jobs on many workers."""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from analytic_planner.cli_args import nonnegative_int, positive_int

_BACKEND_HELP = (
    "local: this machine (--workers processes; 1 runs in this process); ray: Ray tasks on the "
    "cluster at --address, or on a Ray started here with --workers CPUs (pip install "
    "'sawyer-grasp[ray]')"
)


def backend_args(p: argparse.ArgumentParser) -> None:
    """Add --backend, --workers and --address (read by
    :class:`sawyer_grasp_common.parallel.Backend`)."""
    p.add_argument("--backend", choices=("local", "ray"), default="local", help=_BACKEND_HELP)
    p.add_argument("--workers", type=positive_int, help="worker processes (the CPU count)")
    p.add_argument("--address", help="Ray cluster address (ray://HOST:10001 or auto)")


def candidate_rounds_arg(p: argparse.ArgumentParser) -> None:
    """Add --candidate-rounds (how many rounds of contact pairs an object's candidates may
    take; :class:`sawyer_grasp_env.candidates.CandidateBudget`)."""
    from sawyer_grasp_env.candidates import CandidateBudget

    rounds = CandidateBudget.rounds
    p.add_argument(
        "--candidate-rounds",
        type=positive_int,
        default=rounds,
        help=(
            f"rounds of contact pairs an object's candidates may draw, until each likely "
            f"resting pose has {CandidateBudget.per_pose} that approach from above and clear "
            f"the table ({rounds}; 1 gives the candidates of results measured before the "
            "refill rounds, README 'Results')"
        ),
    )


def profile_arg(p: argparse.ArgumentParser) -> None:
    """Add --profile (the physics profile of the simulated attempts)."""
    from sawyer_grasp_env.sim.config import ENV_PROFILE

    p.add_argument(
        "--profile",
        choices=("reference", "fast"),
        default=ENV_PROFILE.name,
        help=(
            "physics profile: fast (default, the environment's: a 0.5 s hold instead of 1 s, "
            "1.25x the lift rows per second, 97.3%% of the labels the reference's) or "
            "reference (the faithful settings); README, 'Physics profiles'"
        ),
    )


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``candidates`` and ``dataset`` to the ``sawyer-grasp`` parser."""
    from sawyer_grasp_env.candidates import CandidateBudget

    c = sub.add_parser(
        "candidates",
        help="fill the env's per-object caches (collision shape, candidates) for an object set",
        description=(
            "Compute what SawyerGrasp-v0 otherwise computes the first time it meets an object: "
            "its fitted collision compound (CoACD: 1-45 s for a random_urdfs object, median "
            "13 s) and its scored grasp candidates (1-15 s), for every object of --objects, in "
            "parallel, into the same on-disk cache (SAWYER_GRASP_CACHE, default "
            "~/.cache/sawyer-grasp). Objects already cached take no time."
        ),
    )
    c.add_argument("--objects", required=True, help="bundled, random_urdfs[:train|:test][:N], DIR")
    c.add_argument(
        "--pairs", type=positive_int, help=f"contact pairs per round ({CandidateBudget.pairs})"
    )
    candidate_rounds_arg(c)
    backend_args(c)
    c.set_defaults(func=_cmd_candidates)
    d = sub.add_parser(
        "dataset",
        help="simulated outcomes of every offered candidate over seeded scenes, as Parquet",
        description=(
            "For every object of --objects: --trials seeded scenes of SawyerGrasp-v0 (resting "
            "pose, place, yaw, mass, friction, finger force, calibration error), and in each "
            "the --grasps-per-object best candidates (by robust force closure, as the env "
            "offers them) tried once each from the same settled state. One row per (scene, "
            "grasp): object, mesh hash, poses, the three scores, the observation's features, "
            "the outcome. One Parquet shard per object under --out; a re-run skips finished "
            "shards. The same --seed gives the same rows whatever the backend and workers."
        ),
    )
    d.add_argument("--objects", required=True, help="bundled, random_urdfs[:train|:test][:N], DIR")
    d.add_argument("--grasps-per-object", type=positive_int, default=8, help="offered (8)")
    scenes = d.add_mutually_exclusive_group()
    scenes.add_argument("--trials", type=positive_int, help="scenes per object (4)")
    scenes.add_argument(
        "--episodes",
        type=positive_int,
        help=(
            "instead of --trials: the scenes of 'sawyer-grasp evaluate --episodes N --seed S' "
            "(episode i reset with seed S + i, its object drawn), in shards of 10 episodes"
        ),
    )
    d.add_argument("--seed", type=nonnegative_int, default=0, help="seed (0)")
    d.add_argument("--place", action="store_true", help="success needs an upright placement")
    profile_arg(d)
    candidate_rounds_arg(d)
    d.add_argument(
        "--params",
        help="sim-params.yaml of 'sawyer-grasp calibrate': simulate with the fitted physics",
    )
    d.add_argument(
        "--pose-cue",
        choices=("none", "camera"),
        default="none",
        help=(
            "camera: try each candidate aimed where the wrist camera sees the object (the "
            "residual of the corrected:POLICY policies), from the same scenes; the rows gain "
            "a residual column (none)"
        ),
    )
    d.add_argument("--out", required=True, help="dataset folder (created; resumed if it exists)")
    backend_args(d)
    d.set_defaults(func=_cmd_dataset)


def _backend(args: argparse.Namespace) -> Any:
    from sawyer_grasp_common.parallel import Backend

    return Backend(args.backend, args.workers, args.address)


def _cmd_candidates(args: argparse.Namespace) -> int:
    from analytic_planner.progress import progress_bar
    from sawyer_grasp_common.parallel import run_tasks
    from sawyer_grasp_env.candidates import CandidateBudget, object_files
    from scaleout.jobs import warm_object

    files = object_files(args.objects)
    backend = _backend(args)
    budget = CandidateBudget(rounds=args.candidate_rounds)
    if args.pairs is not None:
        budget = dataclasses.replace(budget, pairs=args.pairs)
    tasks = [(args.objects, i, budget) for i in range(len(files))]
    results: dict[int, dict[str, Any]] = {}
    start = time.perf_counter()
    with progress_bar(len(tasks), "objects") as advance:
        for i, result in run_tasks(warm_object, tasks, backend):
            results[i] = result
            advance(len(results), len(tasks))
    left_out = {r["object"]: r["excluded"] for r in results.values() if r["excluded"]}
    for name, reason in sorted(left_out.items()):
        print(f"left out {name}: {reason}", file=sys.stderr)
    built = sum(r["seconds"] > 5 for r in results.values())
    print(
        f"{len(files)} objects ready ({len(left_out)} left out, {built} newly built) in "
        f"{time.perf_counter() - start:.0f} s"
    )
    return 0


def _cmd_dataset(args: argparse.Namespace) -> int:
    from analytic_planner.progress import progress_bar
    from sawyer_grasp_common.parallel import run_tasks
    from sawyer_grasp_env.candidates import object_files
    from scaleout.jobs import EPISODES_PER_SHARD, ROW_VERSION, episode_rows, row_schema, scene_rows
    from scaleout.shards import ShardStore, summarize

    files = object_files(args.objects)
    settings = {
        "objects": args.objects,
        "objects_count": len(files),
        "grasps_per_object": args.grasps_per_object,
        "seed": args.seed,
        "place": args.place,
        "profile": args.profile,
        "row_version": ROW_VERSION,
    }
    if args.params:  # recorded by content: a resumed run must simulate the same physics
        from sawyer_grasp_env.calibrate.params import load_sim_params

        load_sim_params(args.params)
        digest = hashlib.sha256(Path(args.params).read_bytes()).hexdigest()
        settings["sim_params_sha256"] = digest
    if args.pose_cue != "none":  # only then: datasets made before the option still resume
        settings["pose_cue"] = args.pose_cue
    if args.candidate_rounds != 1:  # datasets made before the refill rounds had 1
        settings["candidate_rounds"] = args.candidate_rounds
    job: Callable[..., Any]
    if args.episodes:
        settings["episodes"] = args.episodes
        starts = range(0, args.episodes, EPISODES_PER_SHARD)
        job, tasks = (
            episode_rows,
            [(args.objects, a, min(EPISODES_PER_SHARD, args.episodes - a)) for a in starts],
        )
    else:
        settings["trials"] = args.trials or 4
        job, tasks = scene_rows, [(args.objects, i, settings["trials"]) for i in range(len(files))]
    store = ShardStore(Path(args.out), settings, row_schema(args.pose_cue))
    todo = [k for k in range(len(tasks)) if not store.done(k)]
    rest = (
        args.grasps_per_object,
        args.seed,
        args.place,
        args.profile,
        args.params,
        args.pose_cue,
        args.candidate_rounds,
    )
    pending = [(*tasks[k], *rest) for k in todo]
    start, rows, written = time.perf_counter(), 0, 0
    try:
        with progress_bar(len(pending), "shards") as advance:
            for done, (k, (columns, note)) in enumerate(run_tasks(job, pending, _backend(args))):
                store.write(todo[k], columns, note)
                rows, written = rows + len(columns["object"]), written + 1
                advance(done + 1, len(pending))
    finally:  # a stopped run still adds its time and shards to the summary
        seconds = time.perf_counter() - start
        if written or not todo:
            summary = summarize(Path(args.out), seconds)
    rate = rows / seconds if seconds > 0 else 0.0
    print(
        f"{args.out}: {len(tasks) - len(todo)} shards already there, {len(todo)} written "
        f"({rows} grasps simulated in {seconds:.0f} s, {rate:.2f} grasps/s); in all "
        f"{summary['rows']} grasps of {summary['objects_with_rows']} objects, success "
        f"{summary['success_rate'] or 0.0:.1%} (summary.json)"
    )
    return 0
