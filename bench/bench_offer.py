"""Does the environment offer only candidates the executor will try? Seeded episodes of an object
set; every offered candidate is simulated from the episode's state
(``SawyerGraspEnv.simulate_candidate``) and its outcome counted by kind.

With the one feasibility rule (:mod:`robot_core.feasibility`) in the offer, no offered candidate
should fail as ``unreachable`` or ``blocked`` without calibration noise (``--pose-noise 0``);
with the env's default noise (5 mm, 2 degrees) the robot aims at a believed pose the object is
not at, and an approach the displaced object stops is a physical ``blocked``. Also prints the
median reset and attempt times.

Run: ``python bench/bench_offer.py [--episodes 200] [--objects random_urdfs:test]
[--pose-noise 0] [--yaw-noise 0]``
"""

from __future__ import annotations

import argparse
import collections
import math
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sawyer_grasp_env.config import EnvConfig
from sawyer_grasp_env.env import SawyerGraspEnv


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--objects", default="random_urdfs:test")
    parser.add_argument("--pose-noise", type=float, default=0.0, help="m (env default 0.005)")
    parser.add_argument("--yaw-noise", type=float, default=0.0, help="degrees (env default 2)")
    args = parser.parse_args()
    env = SawyerGraspEnv(
        EnvConfig(
            objects=args.objects,
            pose_noise=args.pose_noise,
            yaw_noise=math.radians(args.yaw_noise),
        )
    )
    kinds: collections.Counter[str] = collections.Counter()
    resets, attempts, offered = [], [], []
    for seed in range(args.episodes):
        t = time.perf_counter()
        env.reset(seed=seed)
        resets.append(time.perf_counter() - t)
        offered.append(len(env.offered))
        for k in range(len(env.offered)):
            t = time.perf_counter()
            out = env.simulate_candidate(k)
            attempts.append(time.perf_counter() - t)
            kind = out.failure.value if out.failure else "success"
            kinds[f"{kind} (refused: {out.refused})" if out.refused else kind] += 1
    env.close()
    total = sum(kinds.values())
    bad = sum(v for k, v in kinds.items() if k.startswith(("unreachable", "blocked")))
    print(
        f"{args.objects}, {args.episodes} episodes, noise {args.pose_noise * 1000:g} mm / "
        f"{args.yaw_noise:g} deg: {total} offered candidates tried "
        f"({statistics.mean(offered):.1f} per episode)"
    )
    for kind, count in kinds.most_common():
        print(f"  {kind:<40} {count:6d}  {count / total:6.1%}")
    print(f"unreachable or blocked: {bad} of {total}")
    print(
        f"median reset {statistics.median(resets):.3f} s, "
        f"median attempt {statistics.median(attempts):.3f} s"
    )


if __name__ == "__main__":
    main()
