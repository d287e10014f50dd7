"""Benchmark of SawyerGrasp-v0 (episodes/s, default config, random actions), single process and
with two AsyncVectorEnv workers, side by side with pybullet's KukaDiverseObjectGrasping env.

The Kuka env needs the legacy ``gym`` package (``make bench`` installs gym 0.26.2); the
``pybullet_envs/__init__.py`` of the pybullet wheel fails on gym >= 0.22, so the module is loaded
without running that ``__init__``.
"""

from __future__ import annotations

import importlib
import importlib.util
import statistics
import sys
import time
import types
from pathlib import Path

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import sawyer_grasp_env  # noqa: F401

EPISODES = 20


def ours_single() -> float:
    env = gym.make("SawyerGrasp-v0")
    for s in range(6):  # warm up: every bundled object's candidates and scene exist
        env.reset(seed=s)
        env.step(env.action_space.sample())
    rates = []
    for b in range(3):
        t = time.perf_counter()
        for e in range(EPISODES):
            env.reset(seed=1000 * b + e)
            env.step(env.action_space.sample())
        rates.append(EPISODES / (time.perf_counter() - t))
    env.close()
    return statistics.median(rates)


def ours_two_workers() -> float:
    vec = gym.vector.AsyncVectorEnv([lambda: gym.make("sawyer_grasp_env:SawyerGrasp-v0")] * 2)
    vec.reset(seed=[0, 1])
    for _ in range(12):
        vec.step(vec.action_space.sample())
    episodes, t = 0, time.perf_counter()
    for _ in range(2 * EPISODES):
        _, _, terminated, truncated, _ = vec.step(vec.action_space.sample())
        episodes += int(np.sum(terminated | truncated))
    rate = episodes / (time.perf_counter() - t)
    vec.close()
    return rate


def kuka() -> float | None:
    try:
        import gym as legacy_gym  # noqa: F401
    except ImportError:
        return None
    spec = importlib.util.find_spec("pybullet_envs")  # locates the package without running it
    if spec is None or not spec.submodule_search_locations:
        return None
    stub = types.ModuleType("pybullet_envs")
    stub.__path__ = list(spec.submodule_search_locations)
    sys.modules["pybullet_envs"] = stub
    module = importlib.import_module("pybullet_envs.bullet.kuka_diverse_object_gym_env")
    env = module.KukaDiverseObjectEnv(renders=False, isDiscrete=False, maxSteps=8)
    rng = np.random.default_rng(0)
    env.reset()
    t, episodes = time.perf_counter(), 0
    while episodes < 5:
        _, _, done, _ = env.step(rng.uniform(-1, 1, env.action_space.shape))
        if done:
            episodes += 1
            env.reset()
    return episodes / (time.perf_counter() - t)


def main() -> None:
    single = ours_single()
    two = ours_two_workers()
    print(
        f"SawyerGrasp-v0 single process: {single:.2f} episodes/s (target 20, issue 22; "
        "2.8 before the physics profiles)"
    )
    print(f"SawyerGrasp-v0 two AsyncVectorEnv workers: {two:.2f} episodes/s")
    try:
        theirs = kuka()
    except Exception as exc:  # a legacy env: report, do not fail the benchmark
        print(f"KukaDiverseObjectGrasping: could not run ({type(exc).__name__}: {exc})")
        return
    if theirs is None:
        print("KukaDiverseObjectGrasping: legacy gym not installed (pip install gym==0.26.2)")
        return
    print(f"KukaDiverseObjectGrasping single process: {theirs:.2f} episodes/s")
    print(
        f"ratio (ours / Kuka, single process, the baseline row): {single / theirs:.1f}x "
        "(target 40x; 6.2x before the physics profiles)"
    )


if __name__ == "__main__":
    main()
