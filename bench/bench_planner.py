"""Benchmark of the analytic-only planner on the bundled pawn (about 12,000 faces).

Sampling + collision filtering + scoring 1,000 candidate pairs with all three metrics; the target
is at most 5 s on a 2-core machine. Prints the median of three runs and its breakdown, then the
same plans with the robot check (``plan --robot sawyer``: the pawn at the default workspace
pose), as a ratio of medians against the runs without it in this process (target <= 1.5x).
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import meshes
from analytic_planner import ferrari_canny, force_closure, gravity_resistance
from analytic_planner.planner import PlannerConfig, plan_grasps
from analytic_planner.robust import robust_force_closure


def main() -> None:
    loaded = meshes.load("pawn")
    mesh = loaded.mesh
    cfg = PlannerConfig(candidates=1000)
    runs = []
    for seed in range(3):
        t = time.perf_counter()
        result = plan_grasps(mesh, rng=np.random.default_rng(seed), config=cfg)
        runs.append((time.perf_counter() - t, result))
    total, result = sorted(runs, key=lambda r: r[0])[1]
    print(
        f"pawn: {len(mesh.vertices)} vertices, {len(mesh.faces)} faces; "
        f"{result.sampled} candidate pairs, {len(result.candidates.points)} collision-free"
    )
    print(f"total (median of 3): {total:.2f} s  (target <= 5 s)")
    for stage, seconds in result.timings.items():
        print(f"  {stage:<10} {seconds:6.2f} s")
    _robot_check_ratio(mesh, cfg, [r[0] for r in runs])
    c = result.candidates
    P, N, T = c.points, c.normals, c.T_obj_tip
    parts = {
        "force closure": lambda: force_closure(P, N),
        "gravity resistance": lambda: gravity_resistance(P, N),
        "Ferrari-Canny exact": lambda: ferrari_canny(P, N),
        "Ferrari-Canny MC (N=1000)": lambda: ferrari_canny(
            P, N, method="monte_carlo", n_samples=1000, rng=np.random.default_rng(0)
        ),
        "robust FC (100, pose)": lambda: robust_force_closure(
            mesh, P, N, rng=np.random.default_rng(0), tip_poses=T
        ),
    }
    print(f"  scoring breakdown ({len(P)} grasps):")
    for name, fn in parts.items():
        times = []
        for _ in range(3):
            t = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t)
        print(f"    {name:<26} {statistics.median(times):6.3f} s")


def _robot_check_ratio(mesh: object, cfg: PlannerConfig, plain: list[float]) -> None:
    """The planner with the robot check, three seeds, against the plain runs' median."""
    from robot_core.feasibility import default_placement

    robot = default_placement(mesh)
    times, refused = [], []
    for seed in range(3):
        t = time.perf_counter()
        result = plan_grasps(
            mesh,  # type: ignore[arg-type]
            rng=np.random.default_rng(seed),
            config=cfg,
            robot_check=robot.limits,
        )
        times.append(time.perf_counter() - t)
        refused.append(sum(result.robot_rejected.values()))
    ratio = statistics.median(times) / statistics.median(plain)
    print(
        f"with the robot check (median of 3): {statistics.median(times):.2f} s, "
        f"{ratio:.2f}x the plain plan (target <= 1.5x); ranked grasps refused per plan: {refused}"
    )


if __name__ == "__main__":
    main()
