"""What a residual policy learned, against the calibration error it is there to correct.

On ``--episodes`` seeded episodes of ``--objects`` (episode i reset with seed S + i, the env of
``evaluate``), in the ``residual`` action mode with the camera's pose cue: the correction each
episode calls for (the tip-frame residual, in action units, that aims the top candidate where
the object really is: :func:`sawyer_grasp_env.pose_cue.tip_offsets` of the true pose), the
camera's cue (the same toward where the camera sees it), and the policy's residual. Printed:
per axis, the correlation of the policy's residual and of the cue with the correction called
for, and their mean absolute miss (none: the miss of no residual); then the success of the top
candidate without a residual (``analytic:robust_force_closure``), with the cue followed by hand
(``corrected:robust_force_closure``) and with the policy's residual, paired, with 95% Wilson
intervals.

Run: ``python bench/bench_residual.py MODEL.zip [--objects random_urdfs:test] [--episodes 100]``
(``make bench`` does not run it: it needs a trained model).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

AXES = ("x", "y", "z", "rx", "ry", "rz")


def residual_rows(model_path: str, objects: str, episodes: int, seed: int) -> dict[str, np.ndarray]:
    """(m, 6) arrays ``called`` (the correction the true pose calls for), ``cue`` and ``policy``
    over the episodes that offered a candidate (m of them)."""
    from agents.algorithms import load_model
    from sawyer_grasp_env.config import EnvConfig
    from sawyer_grasp_env.env import SawyerGraspEnv
    from sawyer_grasp_env.pose_cue import tip_offsets

    model = load_model(model_path)
    env = SawyerGraspEnv(EnvConfig(objects=objects, action_mode="residual", pose_cue="camera"))
    rows: dict[str, list[np.ndarray]] = {"called": [], "cue": [], "policy": []}
    cfg = env.config
    try:
        for i in range(episodes):
            obs, _ = env.reset(seed=seed + i)
            if not env.offered:
                continue
            tip = env.offered[0]["T_obj_tip"][None]
            believed = env.offered[0]["T_world_tip"] @ np.linalg.inv(env.offered[0]["T_obj_tip"])
            called = tip_offsets(
                believed, env.true_object_pose, tip, cfg.residual_translation, cfg.residual_rotation
            )[0]
            action, _ = model.predict(obs, deterministic=True)
            rows["called"].append(called)
            rows["cue"].append(env.camera_residuals[0])
            rows["policy"].append(np.asarray(action, dtype=float))
    finally:
        env.close()
    return {k: np.array(v) for k, v in rows.items()}


def agreement(rows: dict[str, np.ndarray]) -> dict[str, dict[str, list[float]]]:
    """Per axis: correlation with the correction called for and mean absolute miss."""
    called = rows["called"]
    out: dict[str, dict[str, list[float]]] = {}
    for name in ("cue", "policy"):
        v = rows[name]
        corr = [float(np.corrcoef(v[:, j], called[:, j])[0, 1]) for j in range(6)]
        miss = [float(np.mean(np.abs(v[:, j] - called[:, j]))) for j in range(6)]
        out[name] = {"correlation": corr, "mean_abs_miss": miss}
    out["none"] = {"mean_abs_miss": [float(np.mean(np.abs(called[:, j]))) for j in range(6)]}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model")
    parser.add_argument("--objects", default="random_urdfs:test")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json", help="write the figures here")
    args = parser.parse_args()

    from agents.evaluate import evaluate
    from sawyer_grasp_common.parallel import Backend

    rows = residual_rows(args.model, args.objects, args.episodes, args.seed)
    fit = agreement(rows)
    print(f"{len(rows['called'])} episodes with a candidate; per tip axis (action units)")
    print(f"{'':<26}" + "".join(f"{a:>8}" for a in AXES))
    for name in ("cue", "policy"):
        print(
            f"{name + ' correlation':<26}" + "".join(f"{c:>8.2f}" for c in fit[name]["correlation"])
        )
    for name in ("none", "cue", "policy"):
        print(
            f"{name + ' mean |miss|':<26}"
            + "".join(f"{c:>8.3f}" for c in fit[name]["mean_abs_miss"])
        )
    backend = Backend("local", args.workers)
    success = {}
    for policy in ("analytic:robust_force_closure", "corrected:robust_force_closure", args.model):
        r = evaluate(
            policy,
            args.objects,
            args.episodes,
            args.seed,
            backend=backend,
            pose_cue="camera",
            action_mode="residual",
        )
        lo, hi = r.ci95
        success[policy] = {"success_rate": r.success_rate, "ci95": [lo, hi], "success": r.success}
        print(f"{policy:<40} {r.success_rate:.2f} ({lo:.2f}-{hi:.2f})")
    if args.json:
        Path(args.json).write_text(
            json.dumps({"agreement": fit, "success": success}, indent=2) + "\n"
        )


if __name__ == "__main__":
    main()
