"""Benchmark of simulated grasp attempts (PyBullet, 240 Hz, one process).

Attempts per second from restoring the settled scene to the end of the hold (the lift test), and
with the full place sequence; on the cube (one convex hull) and the pawn (CoACD parts). Target:
at least 10 lift attempts per second. Medians of repeated batches.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np
import trimesh

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import meshes
from analytic_planner.planner import PlannerConfig, plan_grasps
from sawyer_grasp_env.sim import GraspSimulator, SimConfig


def rate(sim: GraspSimulator, poses: list[np.ndarray], batches: int = 3) -> float:
    rates = []
    for b in range(batches):
        t = time.perf_counter()
        for i, T in enumerate(poses):
            sim.attempt(T, np.random.default_rng(100 * b + i))
        rates.append(len(poses) / (time.perf_counter() - t))
    return statistics.median(rates)


def main() -> None:
    print("| object | phase | attempts/s | lifted |")
    print("|---|---|---:|---:|")
    for name in ("cube", "pawn"):
        mesh = meshes.load(name).mesh
        plan = plan_grasps(
            mesh,
            rng=np.random.default_rng(0),
            config=PlannerConfig(top_k=5, candidates=300, mc_samples=100),
        )
        poses = list(plan.chosen.T_obj_tip)
        for place in (False, True):
            cfg = SimConfig(place=place, pose_noise=0.003, yaw_noise=np.radians(2))
            with GraspSimulator(mesh, cfg) as sim:
                lifted = np.mean(
                    [sim.attempt(T, np.random.default_rng(i)).lifted for i, T in enumerate(poses)]
                )
                r = rate(sim, poses)
            phase = "lift + hold 1 s" if not place else "lift, hold, transport, place"
            print(f"| {name} | {phase} | {r:.1f} | {lifted:.0%} |")
        if name == "pawn":
            torsion_cost(mesh, poses)


def torsion_cost(mesh: trimesh.Trimesh, poses: list[np.ndarray]) -> None:
    """Lift attempts per second with the pads' torsion law against Bullet alone, same process."""

    cfg = SimConfig(place=False, pose_noise=0.003, yaw_noise=np.radians(2))
    with GraspSimulator(mesh, cfg) as sim:
        law = sim._torsion.apply
        with_law = rate(sim, poses)
        sim._torsion.apply = lambda: None  # type: ignore[method-assign]
        without = rate(sim, poses)
        sim._torsion.apply = law  # type: ignore[method-assign]
    print(
        f"(pawn lift: {with_law:.1f} attempts/s with the pads' torsion law, {without:.1f} with "
        f"Bullet alone: ratio {with_law / without:.2f})"
    )


if __name__ == "__main__":
    main()
