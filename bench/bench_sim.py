"""Benchmark of simulated grasp attempts (PyBullet, 240 Hz, one process), per physics profile.

Attempts per second from restoring the settled scene to the end of the hold (the lift test), and
with the full place sequence; on the cube (one convex hull) and the pawn (CoACD parts), in the
reference and the fast profile (no visual mesh, as the environment runs them), batches taken in
turn in one process, so the ratio column is measured side by side; "lifted" is the reference's.
Targets (issue 22): 20 lift and 10 place attempts per second on the pawn; before the profiles
(same machine): cube 5.7 / 3.5, pawn 3.5 / 2.1. Medians of repeated batches.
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
from sawyer_grasp_env.sim.config import FAST, REFERENCE


def rates(
    sims: dict[str, GraspSimulator], poses: list[np.ndarray], batches: int = 5
) -> dict[str, float]:
    """Attempts per second of each simulator, median of ``batches`` batches taken in turn (the
    machine's speed drifts: interleaving makes the ratio fair)."""
    out: dict[str, list[float]] = {name: [] for name in sims}
    for b in range(batches):
        for name, sim in sims.items():
            t = time.perf_counter()
            for i, T in enumerate(poses):
                sim.attempt(T, np.random.default_rng(100 * b + i))
            out[name].append(len(poses) / (time.perf_counter() - t))
    return {name: statistics.median(r) for name, r in out.items()}


def rate(sim: GraspSimulator, poses: list[np.ndarray], batches: int = 3) -> float:
    return rates({"sim": sim}, poses, batches)["sim"]


BEFORE = {("cube", False): 5.7, ("cube", True): 3.5, ("pawn", False): 3.5, ("pawn", True): 2.1}
TARGET = {("pawn", False): 20.0, ("pawn", True): 10.0}


def main() -> None:
    print("| object | phase | before | reference | fast | fast / reference | target | lifted |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for name in ("cube", "pawn"):
        mesh = meshes.load(name).mesh
        plan = plan_grasps(
            mesh,
            rng=np.random.default_rng(0),
            config=PlannerConfig(top_k=5, candidates=300, mc_samples=100),
        )
        poses = list(plan.chosen.T_obj_tip)
        for place in (False, True):
            sims = {
                p.name: GraspSimulator(
                    mesh,
                    SimConfig(place=place, pose_noise=0.003, yaw_noise=np.radians(2), physics=p),
                    visuals=False,  # as the environment runs them
                )
                for p in (REFERENCE, FAST)
            }
            outs = [
                sims["reference"].attempt(T, np.random.default_rng(i)) for i, T in enumerate(poses)
            ]
            lifted = float(np.mean([o.lifted for o in outs]))
            measured = rates(sims, poses)
            for sim in sims.values():
                sim.close()
            phase = "lift + hold 1 s" if not place else "lift, hold, transport, place"
            target = TARGET.get((name, place))
            print(
                f"| {name} | {phase} | {BEFORE[(name, place)]:.1f} | {measured['reference']:.1f} "
                f"| {measured['fast']:.1f} | {measured['fast'] / measured['reference']:.2f} "
                f"| {'-' if target is None else f'{target:.0f}'} | {lifted:.0%} |"
            )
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
