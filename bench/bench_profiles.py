"""Agreement of the fast physics profile with the reference profile, and their speed.

The same seeded SawyerGrasp-v0 scenes (resting pose, place, yaw, mass, friction, finger force,
calibration error) of the bundled objects and of random_urdfs training objects; in each scene
every offered candidate (top 8 by robust force closure, so grasps at the edge of success are
among them) is tried once with lift and place, under each profile. The candidates offered do
not depend on the profile, so the attempts pair up by (object, scene, slot).

Prints the agreement on the lift and on the full success (lifted and placed upright), the
disagreements by failure kind (reference -> fast), and each profile's attempts per second; writes
the rows to ``--json`` (default ``bench/results/profiles.json``).

With ``--ablation`` each change of :data:`ABLATION` alone (the reference with one setting
changed) is compared with the reference in the same way: what a saving costs in agreement.

Run: ``python bench/bench_profiles.py [--random 28] [--trials 4] [--workers 2] [--ablation]``
(``make bench`` runs a smaller set; the README quotes the full one).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sawyer_grasp_common.parallel import Backend, run_tasks
from scaleout.jobs import scene_rows

#: Single changes from the reference, each measured alone with ``--ablation``.
ABLATION: dict[str, dict[str, Any]] = {
    "solver iterations 100": {"solver_iterations": 100},
    "solver iterations 35": {"solver_iterations": 35},
    "solver iterations 20": {"solver_iterations": 20},
    "hold 0.5 s": {"hold_time": 0.5},
    "waypoints 3 cm, IK 50 iterations": {"path_step": 0.03, "ik_iterations": 50},
    "settle 0.02 s after motions, 0.3 s after placing": {
        "move_settle_time": 0.02,
        "place_settle_time": 0.3,
    },
    "120 Hz": {"time_step": 1.0 / 120.0},
    "free space skipped, 1 cm clearance": {"skip_free_space": True},
    "free space skipped, 5 cm clearance": {
        "skip_free_space": True,
        "free_space_clearance": 0.05,
    },
}


def tasks(
    random: int, trials: int, variants: dict[str, dict[str, Any]]
) -> list[tuple[str, int, int, int, int, bool, str, str]]:
    """(objects, index, trials, top_k, seed, place, variant, its overrides as JSON) for every
    object, the reference and each variant."""
    from sawyer_grasp_env.candidates import object_files

    sets = [("bundled", len(object_files("bundled")))]
    if random:
        sets.append((f"random_urdfs:train:{random}", random))
    runs = {"reference": {}, **variants}
    return [
        (spec, i, trials, 8, 0, True, name, json.dumps(changes))
        for name, changes in runs.items()
        for spec, count in sets
        for i in range(count)
    ]


def _timed(*args: Any) -> tuple[dict[str, list[Any]], float]:
    """Rows of one object under a variant of the reference (registered in this process, so
    that workers of any backend build the same profile)."""
    import dataclasses

    from sawyer_grasp_env.sim import config

    *rest, name, changes = args
    if name != "reference":
        config.PROFILES[name] = dataclasses.replace(
            config.REFERENCE, name=name, **json.loads(changes)
        )
    start = time.perf_counter()
    columns, _ = scene_rows(*rest, name)
    return columns, time.perf_counter() - start


def _outcome(columns: dict[str, list[Any]], k: int) -> str:
    """One row's outcome as a failure kind (``success`` when lifted and placed upright)."""
    if columns["success"][k]:
        return "success"
    return str(columns["failure"][k])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--random", type=int, default=28, help="random_urdfs training objects")
    parser.add_argument("--trials", type=int, default=4, help="seeded scenes per object")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--ablation", action="store_true", help="each change of ABLATION alone")
    parser.add_argument(
        "--variant", action="append", choices=sorted(ABLATION), help="only these of ABLATION"
    )
    parser.add_argument("--json", help="write the paired outcomes here")
    args = parser.parse_args()
    from dataclasses import asdict

    from sawyer_grasp_env.sim.config import FAST, REFERENCE

    fast = {k: v for k, v in asdict(FAST).items() if v != getattr(REFERENCE, k) and k != "name"}
    variants = ABLATION if args.ablation else {"fast": fast}
    if args.variant:
        variants = {name: ABLATION[name] for name in args.variant}
    todo = tasks(args.random, args.trials, variants)
    # the first pass builds collision shapes and candidates: fill the caches first
    objects = sorted({(t[0], t[1]) for t in todo})
    for _ in run_tasks(_warm, objects, Backend("local", args.workers)):
        pass
    outcomes: dict[str, dict[tuple[str, int, int], str]] = {}
    seconds: dict[str, float] = {}
    for i, (columns, spent) in run_tasks(_timed, todo, Backend("local", args.workers)):
        name = todo[i][6]
        seconds[name] = seconds.get(name, 0.0) + spent
        for k in range(len(columns["object"])):
            key = (columns["object"][k], columns["trial"][k], columns["slot"][k])
            outcomes.setdefault(name, {})[key] = _outcome(columns, k)
    for name in variants:
        report(outcomes, seconds, name)
    if args.json:
        rows = [
            {
                "object": k[0],
                "trial": k[1],
                "slot": k[2],
                **{n: o.get(k) for n, o in outcomes.items()},
            }
            for k in sorted(outcomes["reference"])
        ]
        Path(args.json).write_text(json.dumps({"seconds": seconds, "rows": rows}, indent=1))


def _warm(objects: str, index: int) -> None:
    from scaleout.jobs import warm_object

    warm_object(objects, index, 300)


def report(
    outcomes: dict[str, dict[tuple[str, int, int], str]], seconds: dict[str, float], name: str
) -> None:
    """Agreement of variant ``name`` with the reference, its disagreements, its speed."""
    ref, other = outcomes.get("reference", {}), outcomes.get(name, {})
    keys = sorted(set(ref) & set(other))
    if not keys:
        print(f"{name}: no paired attempts")
        return

    def lifted(o: str) -> bool:
        return o in ("success", "toppled")

    lift = sum(lifted(ref[k]) == lifted(other[k]) for k in keys) / len(keys)
    same = sum((ref[k] == "success") == (other[k] == "success") for k in keys) / len(keys)
    flips = Counter(f"{ref[k]} -> {other[k]}" for k in keys if ref[k] != other[k])
    objects = len({k[0] for k in keys})
    speed = seconds["reference"] / seconds[name]
    print(
        f"{name}: {len(keys)} paired attempts (lift and place) on {objects} objects; agreement "
        f"on the lift {lift:.1%}, on success (lifted and placed upright) {same:.1%} (target "
        f"97%); {speed:.2f}x the reference's rows per second"
    )
    for flip, n in flips.most_common():
        print(f"  {flip}: {n}")


if __name__ == "__main__":
    main()
