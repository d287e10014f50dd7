"""The learned success model cross-validated by object, without and with what the pads meet.

The objects of a dataset folder (row version 2) are split into ``--folds`` seeded folds; for
each fold, a model is trained (``agents.predictor.fit_model``, its default configuration, its
own held-out fifth for early stopping and calibration) on the others' rows and predicts the
fold's. Over the out-of-fold predictions: per-candidate AUC and Brier score, and the top-1
success per scene (the candidate of highest P(success) among those offered together) beside
each analytic metric's top-1 and the oracle's, with 95% Wilson intervals. ``base`` is the
shipped layout (the 17 observation features and the object's extents), ``geometry`` adds the
15 of :mod:`analytic_planner.pad_geometry`.

With ``--pose-error`` it measures instead how much a perfect view of the scene's calibration
error could lift the choice: ``base`` against ``base`` plus the true error as each candidate
meets it (:func:`pose_error_features`, from the rows' true object pose, which no policy sees).
That is an upper bound for any observation of the pose error (a camera's estimate of it, a
depth patch at the grasp), since none can tell more than the truth.

Run: ``python bench/bench_success_model.py DATASET [--folds 5] [--seed 0] [--pose-error]``
(``make bench`` does not run it: it needs a dataset and takes about five minutes on 20,000 rows
on an idle 2-core machine).
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def folds_of(objects: np.ndarray, folds: int, seed: int) -> np.ndarray:
    """(n,) int: each row's fold, whole objects per fold, seeded."""
    names = np.unique(objects)
    order = np.random.default_rng(seed).permutation(names)
    fold = dict(zip(order, np.arange(len(names)) % folds, strict=True))
    return np.array([fold[o] for o in objects])


def pose_error_features(table: object) -> np.ndarray:
    """(n, 6) float: where each row's tip met the true object, in the tip frame it was planned as.

    The grasp was aimed at ``T_world_tip`` under the believed object pose
    ``T_world_tip @ inv(T_obj_tip)``; on the true object (``T_world_obj``) the tip sits off the
    planned ``T_obj_tip`` by the residual that would move it from the true pose to the believed
    one (:func:`sawyer_grasp_env.pose_cue.tip_offsets`, in m and rad: translation along the tip
    axes x, y, z, then the rotation vector). NaN where ``T_obj_tip`` or ``T_world_tip`` is (a
    changed mesh's rows).
    """
    from sawyer_grasp_env.pose_cue import tip_offsets

    t = table  # a pyarrow Table of dataset rows (row version 2)
    n = t.num_rows  # type: ignore[attr-defined]

    def poses(column: str) -> np.ndarray:
        return np.asarray(t[column].to_pylist(), dtype=float).reshape(n, 4, 4)  # type: ignore[index]

    planned, aimed, true = poses("T_obj_tip"), poses("T_world_tip"), poses("T_world_obj")
    known = np.isfinite(planned).all(axis=(1, 2)) & np.isfinite(aimed).all(axis=(1, 2))
    out = np.full((n, 6), np.nan)
    for i in np.flatnonzero(known):
        believed = aimed[i] @ np.linalg.inv(planned[i])
        out[i] = tip_offsets(true[i], believed, planned[i][None], 1.0, 1.0)[0]
    return out


def out_of_fold(data: object, folds: np.ndarray, seed: int) -> np.ndarray:
    """(n,) float: each row's P(success) from the model trained without its fold."""
    from agents.predictor import FitConfig, fit_model

    p = np.zeros(len(folds))
    for k in np.unique(folds):
        mine = folds == k
        model = fit_model(data.take(~mine), FitConfig(seed=seed), {})  # type: ignore[attr-defined]
        p[mine] = model.predict(data.X[mine])  # type: ignore[attr-defined]
    return p


def with_pose_error(folder: Path) -> tuple[object, object]:
    """The base table of a dataset's rows with a planned pose, and the same with
    :func:`pose_error_features` appended to its inputs."""
    from agents.predictor import read_grasps
    from scaleout.shards import read_dataset

    error = pose_error_features(read_dataset(folder))
    known = np.flatnonzero(np.isfinite(error).all(axis=1))
    base = read_grasps([folder]).take(known)
    names = tuple(f"pose_error_{a}" for a in ("x", "y", "z", "rx", "ry", "rz"))
    X = np.concatenate([base.X, error[known]], axis=1)
    return base, base._replace(X=X, names=base.names + names)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("data", type=Path, help="dataset folder (row version 2)")
    parser.add_argument("--folds", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--pose-error",
        action="store_true",
        help="compare base with base plus the true calibration error (an upper bound)",
    )
    args = parser.parse_args()
    from agents import offline
    from agents.predictor import brier, read_grasps
    from analytic_planner.learned import MODEL_FEATURES

    if args.pose_error:
        base, full = with_pose_error(args.data)
        labels = ("base", "base + true pose error")
    else:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            full = read_grasps([args.data], geometry=True)
        for w in caught:
            print(f"note: {w.message}")
        base = full._replace(X=full.X[:, : len(MODEL_FEATURES)], names=MODEL_FEATURES)
        labels = ("base", "geometry")
    folds = folds_of(full.objects, args.folds, args.seed)
    print(
        f"{len(full.y)} candidates of {len(np.unique(full.objects))} objects, "
        f"{len(np.unique(full.scenes))} scenes, success {full.y.mean():.3f}; {args.folds} folds"
    )
    rows = []
    for name, data in zip(labels, (base, full), strict=True):
        start = time.perf_counter()
        p = out_of_fold(data, folds, args.seed)
        result = offline.by_probability(full, p, f"success model, {name}")
        rows.append((result, brier(p, full.y), time.perf_counter() - start))
    print("| policy | top-1 success (95% CI) | AUC | Brier | train s |")
    print("|---|---|---:|---:|---:|")
    results = offline.compare(full, {})
    for r in [*results[:-1], *(row[0] for row in rows), results[-1]]:
        extra = next(((b, s) for res, b, s in rows if res is r), None)
        lo, hi = r.ci95
        auc = "-" if r.auc is None else f"{r.auc:.3f}"
        tail = "- | -" if extra is None else f"{extra[0]:.4f} | {extra[1]:.0f}"
        print(f"| {r.policy} | {r.rate:.3f} ({lo:.3f}-{hi:.3f}) | {auc} | {tail} |")
    diff = rows[1][0].success.astype(int) - rows[0][0].success.astype(int)
    se = diff.std(ddof=1) / np.sqrt(len(diff))
    print(f"{labels[1]} - base, top-1: {diff.mean():+.4f} (paired, +-{1.96 * se:.4f}, 95%)")


if __name__ == "__main__":
    main()
