"""Synthetic recovery of ``sawyer-grasp calibrate``: outcomes simulated at known parameters
(friction 0.35, calibration noise 8 mm and 2 degrees, the rest at their defaults) for planned
grasps of the bundled pawn, nozzle and cube, 5 trials each, fitted back by the command.
Prints the fit against the truth and the fit's wall time; writes the course files, the
``sim-params.yaml`` and its picture to ``--out``.

Run: ``python bench/bench_calibrate.py [--out DIR] [--grasps 4] [--workers 2]``
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

TRUTH = {"friction": 0.35, "pose_noise": 0.008, "yaw_noise": math.radians(2.0)}


def planned(name: str, grasps: int) -> object:
    """``grasps`` of the object's 40 best-ranked distinct grasps (Ferrari-Canny), spread over
    the ranking, as a calibration object (outcomes filled in later)."""
    import meshes
    from analytic_planner.config import GraspConfig
    from analytic_planner.gripper import GripperSpec
    from analytic_planner.planner import PlannerConfig, plan_mesh, with_center_of_mass
    from sawyer_grasp_env.calibrate.design import CalibrationObject

    loaded = meshes.load(name)
    gcfg = with_center_of_mass(GraspConfig(), "mesh", loaded.mesh)
    cfg = PlannerConfig(top_k=40, metric="ferrari_canny")
    result, _ = plan_mesh(loaded, seed=0, config=cfg, grasp_config=gcfg, gripper=GripperSpec())
    pick = np.linspace(0, len(result.chosen.T_obj_tip) - 1, grasps).round().astype(int)
    points = result.chosen.points[pick]
    widths = np.linalg.norm(points[:, 1] - points[:, 0], axis=1)
    n = np.zeros(grasps, dtype=int)
    return CalibrationObject(name, 1.0, name, result.chosen.T_obj_tip[pick], widths, n, n + 1)


def main() -> None:
    from sawyer_grasp_cli import main as cli
    from sawyer_grasp_env.calibrate.design import SimSettings
    from sawyer_grasp_env.calibrate.synthetic import course_file, synthetic_outcomes

    p = argparse.ArgumentParser()
    p.add_argument("--out", default="bench/results/calibrate")
    p.add_argument("--grasps", type=int, default=4)
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    objects = [planned(name, args.grasps) for name in ("pawn", "nozzle", "cube")]
    real = synthetic_outcomes(objects, TRUTH, SimSettings(), trials=5, seed=12345)
    items = []
    for obj in real:
        course_file(obj, out / f"{obj.name}.npz")
        items += ["--grasp-data", f"{obj.name}:{out / obj.name}.npz"]
        print(obj.name, "real successes of 5:", obj.successes.tolist())
    t = time.perf_counter()
    code = cli(
        ["calibrate", *items, "--out", str(out / "sim-params.yaml"), "--workers", str(args.workers)]
    )
    print(f"calibrate exit {code}, {time.perf_counter() - t:.0f} s; truth {TRUTH}")


if __name__ == "__main__":
    main()
