"""Agreement of the fast physics profile with the reference profile, and their speed.

The same seeded SawyerGrasp-v0 scenes (resting pose, place, yaw, mass, friction, finger force,
calibration error) of the bundled objects and of random_urdfs training objects; in each scene
every offered candidate (top 8 by robust force closure, so grasps at the edge of success are
among them) is tried once with lift and place, under each profile. The candidates offered do
not depend on the profile, so the attempts pair up by (object, scene, slot).

Prints the agreement on the lift and on the full success (lifted and placed upright), the
disagreements by failure kind (reference -> fast), and each profile's attempts per second; writes
the rows to ``--json`` (default ``bench/results/profiles.json``).

Run: ``python bench/bench_profiles.py [--random 28] [--trials 4] [--workers 2]`` (``make bench``
runs a smaller set; the README quotes the full one).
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

from scaleout.backends import Backend, run_tasks
from scaleout.jobs import scene_rows

PROFILES = ("reference", "fast")


def tasks(random: int, trials: int) -> list[tuple[str, int, int, int, int, bool, str]]:
    """(objects, index, trials, top_k, seed, place, profile) for every object and profile."""
    from sawyer_grasp_env.candidates import object_files

    sets = [("bundled", len(object_files("bundled")))]
    if random:
        sets.append((f"random_urdfs:train:{random}", random))
    return [
        (spec, i, trials, 8, 0, True, profile)
        for profile in PROFILES
        for spec, count in sets
        for i in range(count)
    ]


def _timed(*args: Any) -> tuple[dict[str, list[Any]], float]:
    start = time.perf_counter()
    columns, _ = scene_rows(*args)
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
    parser.add_argument("--json", default=str(Path(__file__).parent / "results" / "profiles.json"))
    args = parser.parse_args()
    todo = tasks(args.random, args.trials)
    # the first pass builds collision shapes and candidates: warm both profiles' caches first
    warm = [(*t[:6], "fast") for t in todo if t[6] == "reference"]
    for _ in run_tasks(_warm, [(t[0], t[1]) for t in warm], Backend("local", args.workers)):
        pass
    outcomes: dict[str, dict[tuple[str, int, int], str]] = {p: {} for p in PROFILES}
    seconds = dict.fromkeys(PROFILES, 0.0)
    for i, (columns, spent) in run_tasks(_timed, todo, Backend("local", args.workers)):
        profile = todo[i][6]
        seconds[profile] += spent
        for k in range(len(columns["object"])):
            key = (columns["object"][k], columns["trial"][k], columns["slot"][k])
            outcomes[profile][key] = _outcome(columns, k)
    report(outcomes, seconds, Path(args.json))


def _warm(objects: str, index: int) -> None:
    from scaleout.jobs import warm_object

    warm_object(objects, index, 300)


def report(
    outcomes: dict[str, dict[tuple[str, int, int], str]], seconds: dict[str, float], out: Path
) -> None:
    ref, fast = outcomes["reference"], outcomes["fast"]
    keys = sorted(set(ref) & set(fast))
    if not keys:
        print("no paired attempts")
        return
    lift_same = sum(
        (ref[k] in ("success", "toppled")) == (fast[k] in ("success", "toppled")) for k in keys
    )
    same = sum((ref[k] == "success") == (fast[k] == "success") for k in keys)
    flips = Counter(
        f"{ref[k]} -> {fast[k]}" for k in keys if (ref[k] == "success") != (fast[k] == "success")
    )
    objects = len({k[0] for k in keys})
    print(f"paired attempts (lift and place): {len(keys)} on {objects} objects")
    print(f"agreement on the lift: {lift_same / len(keys):.1%}")
    print(f"agreement on success (lifted and placed upright): {same / len(keys):.1%} (target 97%)")
    for flip, n in flips.most_common():
        print(f"  {flip}: {n}")
    for p in PROFILES:
        print(f"{p}: {len(outcomes[p]) / seconds[p]:.2f} attempts/s (scenes included)")
    out.parent.mkdir(parents=True, exist_ok=True)
    rows = [
        {"object": k[0], "trial": k[1], "slot": k[2], "reference": ref[k], "fast": fast[k]}
        for k in keys
    ]
    out.write_text(json.dumps({"seconds": seconds, "rows": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
