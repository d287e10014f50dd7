"""``sawyer-grasp evaluate``: a policy's success on SawyerGrasp-v0 with 95% intervals."""

from __future__ import annotations

import argparse
import json

from analytic_planner.cli_args import nonnegative_int, positive_int


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add ``evaluate`` to the ``sawyer-grasp`` parser."""
    e = sub.add_parser(
        "evaluate",
        help="a policy's success on SawyerGrasp-v0, with 95% intervals, overall and per object",
        description=(
            "Run --episodes seeded episodes (episode i uses seed S + i, so every policy meets "
            "the same objects, poses and calibration errors) and print the success rate with "
            "its 95%% Wilson interval, overall and per object. Policies: random, "
            "analytic:METRIC (the best offered candidate by gravity, ferrari_canny, "
            "robust_force_closure or combined, ranked as 'plan' ranks) and oracle (tries every "
            "offered candidate in simulation and takes one that succeeds: the upper bound of "
            "selection). Give several --policy to compare them on the same episodes."
        ),
    )
    e.add_argument("--policy", action="append", required=True, help="policy (repeatable)")
    e.add_argument(
        "--objects", default="bundled", help="bundled, random_urdfs[:train|:test], or a folder"
    )
    e.add_argument("--episodes", type=positive_int, default=20, help="episodes per policy (20)")
    e.add_argument("--seed", type=nonnegative_int, default=0, help="seed of the first episode (0)")
    e.add_argument("--place", action="store_true", help="success needs placing upright too")
    e.add_argument("--json", action="store_true", help="print one JSON object per policy")
    e.set_defaults(func=_cmd_evaluate)


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from agents.evaluate import evaluate, table
    from agents.policies import policy_named
    from analytic_planner.progress import progress_bar
    from sawyer_grasp_env.sim.scene import c_stdout_to_stderr

    c_stdout_to_stderr()
    for name in args.policy:
        policy_named(name)  # refuse a bad name before any episode runs
    results = []
    for name in args.policy:
        with progress_bar(args.episodes, name) as advance:
            results.append(
                evaluate(name, args.objects, args.episodes, args.seed, args.place, advance)
            )
    if args.json:
        out = [r.to_json() for r in results]
        print(json.dumps(out[0] if len(out) == 1 else out, indent=2))
    else:
        print(table(results))
    return 0
