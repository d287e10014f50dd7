"""Digests of what the code produces for fixed seeds: a plan file, env episodes, dataset rows
and simulator outcomes. ``tests/test_golden.py`` compares them with the ones recorded in
``tests/data/golden.json``, so a change meant to keep behaviour (a move, a refactor) shows at
once if it does not.

Record again only when a change is meant to alter behaviour, and say so in its commit:

    .venv/bin/python tests/helpers/golden.py --record
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

RECORD = Path(__file__).resolve().parents[1] / "data" / "golden.json"


def _digest(value: Any) -> str:
    """sha256 of a canonical JSON text of ``value`` (arrays as lists, floats as repr)."""

    def plain(v: Any) -> Any:
        if isinstance(v, np.ndarray):
            return [plain(x) for x in v.tolist()]
        if isinstance(v, np.generic):
            return plain(v.item())
        if isinstance(v, float):
            return repr(v)
        if isinstance(v, dict):
            return {str(k): plain(x) for k, x in v.items()}
        if isinstance(v, list | tuple):
            return [plain(x) for x in v]
        if dataclasses.is_dataclass(v) and not isinstance(v, type):
            return plain({f.name: getattr(v, f.name) for f in dataclasses.fields(v)})
        if hasattr(v, "value"):  # an Enum
            return plain(v.value)
        return v

    text = json.dumps(plain(value), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def plan_digest() -> str:
    """The plan file of ``plan --object pawn --candidates 100 --seed 0`` (its mesh path, which
    names the checkout, left out)."""
    from sawyer_grasp_cli import main

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "plan.json"
        assert (
            main(
                [
                    "plan",
                    "--object",
                    "pawn",
                    "--candidates",
                    "100",
                    "--seed",
                    "0",
                    "--out",
                    str(out),
                ]
            )
            == 0
        )
        doc = json.loads(out.read_text())
    del doc["object"]["mesh_path"]
    return _digest(doc)


def env_digest() -> str:
    """Three seeded episodes of the bundled set: observations, rewards and step infos, taking
    slot 1 with a small residual."""
    from sawyer_grasp_env.config import EnvConfig
    from sawyer_grasp_env.env import SawyerGraspEnv

    env = SawyerGraspEnv(EnvConfig(objects="bundled"))
    record: list[Any] = []
    try:
        for seed in (0, 1, 2):
            obs, info = env.reset(seed=seed)
            action = np.zeros(env.config.top_k + 6, dtype=np.float32)
            action[1] = 1.0
            action[env.config.top_k :] = (0.1, -0.1, 0.05, 0.0, 0.1, 0.0)
            obs2, reward, term, trunc, step = env.step(action)
            step = {k: v for k, v in step.items() if k != "scores"}
            record.append([obs, info, obs2, reward, term, trunc, step, env.offered])
    finally:
        env.close()
    return _digest(record)


def dataset_digest() -> str:
    """The rows of ``dataset --objects bundled --trials 1 --grasps-per-object 2 --seed 0``."""
    import pyarrow.parquet as pq

    from sawyer_grasp_cli import main

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "ds"
        args = ["dataset", "--objects", "bundled", "--trials", "1", "--grasps-per-object", "2"]
        assert main([*args, "--workers", "1", "--out", str(out)]) == 0
        rows = [pq.read_table(p).to_pylist() for p in sorted(out.glob("shard-*.parquet"))]
    return _digest(rows)


def simulator_digest() -> str:
    """Outcomes of the cube's and the pawn's first planned grasps executed by the simulator
    (reference and fast physics), lift and place."""
    import meshes
    from analytic_planner.config import GraspConfig
    from analytic_planner.planner import PlannerConfig, plan_grasps
    from sawyer_grasp_env.sim import GraspSimulator
    from sawyer_grasp_env.sim.config import ENV_PROFILE, SimConfig

    out: list[Any] = []
    for name in ("cube", "pawn"):
        mesh = meshes.load(meshes.bundled_path(name)).mesh
        plan = plan_grasps(
            mesh,
            rng=np.random.default_rng(0),
            config=PlannerConfig(candidates=100, top_k=2),
            grasp_config=GraspConfig(),
        )
        for cfg in (SimConfig(place=True), SimConfig(physics=ENV_PROFILE, place=True)):
            with GraspSimulator(mesh, cfg, visuals=False) as sim:
                for T_obj_tip, pts in zip(plan.chosen.T_obj_tip, plan.chosen.points, strict=True):
                    width = float(np.linalg.norm(pts[0] - pts[1]))
                    out.append(sim.execute(sim.T_world_obj0 @ T_obj_tip, planned_width=width))
    return _digest(out)


DIGESTS: dict[str, Callable[[], str]] = {
    "plan": plan_digest,
    "env": env_digest,
    "dataset": dataset_digest,
    "simulator": simulator_digest,
}


if __name__ == "__main__":
    if sys.argv[1:] != ["--record"]:
        sys.exit("usage: golden.py --record")
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    RECORD.write_text(json.dumps({k: f() for k, f in DIGESTS.items()}, indent=2) + "\n")
    print(RECORD.read_text())
