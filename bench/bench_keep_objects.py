"""Benchmark of ``train --keep-objects``: one training worker's episode with the env's default
caches (4 simulators, 64 meshes) against one that keeps every object of the set built, on the
same seeded episodes in the same process, taken in turn so that both meet the same load.

Both envs are warmed first (every graspable object drawn; the keeping one builds all its
simulators), so the numbers are a long run's steady state, not its first pass. The episodes
must be the same: a kept simulator and a rebuilt one give the same observation and reward.

    python bench/bench_keep_objects.py [--objects random_urdfs:train:140] [--episodes 80]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sawyer_grasp_env.config import EnvConfig
from sawyer_grasp_env.env import SawyerGraspEnv


def _envs(objects: str) -> tuple[SawyerGraspEnv, SawyerGraspEnv, int]:
    """The default env, the keeping one (as the slot run's workers: camera cue, slot model),
    and the set's graspable object count; both warmed."""
    common = {
        "objects": objects,
        "action_mode": "select_residual",
        "pose_cue": "camera",
        "slot_model": "shipped",
    }
    default = SawyerGraspEnv(EnvConfig(**common))  # type: ignore[arg-type]
    count = len(default.objects.files)
    keep = SawyerGraspEnv(
        EnvConfig(**common, max_simulators=count, max_cached_objects=count)  # type: ignore[arg-type]
    )
    graspable = 0
    for i in range(count):
        if keep.objects.graspable(i) and default.objects.graspable(i):
            keep.objects.simulator(i)
            graspable += 1
    return default, keep, graspable


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", default="random_urdfs:train:140")
    parser.add_argument("--episodes", type=int, default=80)
    args = parser.parse_args()
    warnings.simplefilter("ignore")  # the set's ungraspable objects, named once each
    default, keep, graspable = _envs(args.objects)
    rng = np.random.default_rng(1)
    times: dict[str, list[float]] = {"default": [], "keep": []}
    same = 0
    for seed in range(1000, 1000 + args.episodes):
        action = rng.uniform(-1, 1, default.action_space.shape).astype(np.float32)
        results = []
        for name, env in (("default", default), ("keep", keep)):
            start = time.perf_counter()
            obs, _ = env.reset(seed=seed)
            reward = env.step(action)[1]
            times[name].append(time.perf_counter() - start)
            results.append((obs, reward))
        (obs_a, r_a), (obs_b, r_b) = results
        same += bool(np.array_equal(obs_a, obs_b) and r_a == r_b)
    med = {name: statistics.median(t) for name, t in times.items()}
    print(f"{args.objects}: {graspable} graspable objects, {args.episodes} seeded episodes")
    print(f"  default caches (4 simulators): median {med['default']:.3f} s an episode")
    print(f"  keeping all {graspable}: median {med['keep']:.3f} s an episode")
    print(
        f"  ratio of medians {med['default'] / med['keep']:.2f}; same episodes {same} of "
        f"{args.episodes}"
    )
    default.close()
    keep.close()


if __name__ == "__main__":
    main()
