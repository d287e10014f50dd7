"""Benchmark: perception accuracy over seeded scenes, and grasping from the estimate vs the truth.

Accuracy: ``--scenes`` seeded scenes per object (the cube, and fewer of the pawn and the
nozzle), with the D435 noise on and off: median and 95th percentile of the size, position and
yaw errors (``sawyer-grasp perceive``'s definitions). Targets for the cube with noise:
median size <= 2 mm, position <= 3 mm, yaw <= 2 deg.

Grasping: in each cube scene, the planner's best grasp (robust force closure, 300 candidate
pairs, seed 0) planned on the estimated box where the camera put it, against the best grasp
planned on the true mesh where it really rests, both executed on the true object in the
simulator (lift and place).
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np


def _accuracy(scene: str, scenes: int, noise: bool) -> dict[str, np.ndarray]:
    from sawyer_grasp_env.perceive import perceive_scene
    from sawyer_grasp_env.sim.camera import CameraConfig

    errs: dict[str, list[float]] = {"size_m": [], "position_m": [], "yaw_deg": []}
    cam = dataclasses.replace(CameraConfig(), noise=noise)
    for seed in range(scenes):
        r = perceive_scene(scene, seed, cam)
        for k in errs:
            errs[k].append(r.errors[k])
    return {k: np.asarray(v) for k, v in errs.items()}


def _top_grasp(mesh: object) -> np.ndarray:
    from analytic_planner.config import GraspConfig
    from analytic_planner.planner import PlannerConfig, plan_grasps

    cfg = PlannerConfig(candidates=300, metric="robust_force_closure", top_k=1)
    result = plan_grasps(mesh, rng=np.random.default_rng(0), config=cfg, grasp_config=GraspConfig())  # type: ignore[arg-type]
    return np.asarray(result.chosen.T_obj_tip[0])


def _grasping(scenes: int) -> tuple[float, float]:
    import trimesh

    import meshes
    from sawyer_grasp_env.candidates import object_candidates
    from sawyer_grasp_env.perceive import perceive_scene, place_scene
    from sawyer_grasp_env.sim import GraspSimulator, SimConfig

    mesh = meshes.load(meshes.bundled_path("cube")).mesh
    stable = object_candidates(mesh)
    wins = {"estimate": 0, "truth": 0}
    with GraspSimulator(mesh, SimConfig(place=True)) as sim:
        for seed in range(scenes):
            r = perceive_scene("cube", seed, sim=sim)
            estimate = trimesh.creation.box(extents=r.perception.box.size)
            estimate.apply_transform(r.perception.box.T_world_box)
            T_true = place_scene(sim, stable, np.random.default_rng(seed))
            truth = mesh.copy()
            truth.apply_transform(T_true)
            # each planned where it rests (world frame: the table is the lowest point)
            for name, body in (("estimate", estimate), ("truth", truth)):
                out = sim.execute(_top_grasp(body))
                wins[name] += bool(out.lifted and out.placed_upright)
    return wins["estimate"] / scenes, wins["truth"] / scenes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--scenes", type=int, default=50)
    parser.add_argument("--mesh-scenes", type=int, default=10)
    parser.add_argument("--grasp-scenes", type=int, default=20)
    args = parser.parse_args()
    print("| scene | noise | scenes | size mm (median / p95) | position mm | yaw deg |")
    print("|---|---|---:|---|---|---|")
    for scene, n in (
        ("cube", args.scenes),
        ("pawn", args.mesh_scenes),
        ("nozzle", args.mesh_scenes),
    ):
        for noise in (True, False):
            e = _accuracy(scene, n, noise)
            cells = [
                f"{np.median(e[k]) * s:.2f} / {np.quantile(e[k], 0.95) * s:.2f}"
                for k, s in (("size_m", 1000), ("position_m", 1000), ("yaw_deg", 1))
            ]
            print(f"| {scene} | {'on' if noise else 'off'} | {n} | " + " | ".join(cells) + " |")
    est, truth = _grasping(args.grasp_scenes)
    print(
        f"\ncube, {args.grasp_scenes} scenes, best robust-FC grasp lifted and placed: "
        f"planned on the camera estimate {est:.2f}, on the true pose and mesh {truth:.2f}"
    )


if __name__ == "__main__":
    main()
