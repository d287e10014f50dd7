"""Training runs' learning curves on held-out episodes, with baselines as lines.

``python -m agents.learning_curve RUN [RUN ...] --objects random_urdfs:test --episodes 60
--png curve.png`` evaluates each run's cloned start (``warm_start.zip``), its checkpoints and
its final model on the same seeded episodes (:func:`agents.evaluate.evaluate`), and the
``--baseline`` policies once, and draws success against environment steps with 95% Wilson
intervals, a line per run (labelled by its folder's name).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from agents.evaluate import Evaluation, evaluate
from agents.train import checkpoints, read_run_record
from sawyer_grasp_common.parallel import Backend


def run_models(run: Path, every: int | None = None) -> list[tuple[int, Path]]:
    """(environment steps, model file) of a run folder, in step order: the cloned start, the
    checkpoints (with ``every``, only those at a multiple of it) and the final model."""
    found = []
    if (run / "warm_start.zip").is_file():
        found.append((0, run / "warm_start.zip"))
    found.extend((s, p) for s, p in checkpoints(run) if every is None or s % every == 0)
    if (run / "model.zip").is_file():  # none yet while a run's first segment goes on
        steps = int(read_run_record(run)["hyperparameters"]["n_timesteps"])
        found.append((steps, run / "model.zip"))
    return sorted(dict(found).items())


def run_points(
    run: Path, objects: str, episodes: int, seed: int, backend: Backend, every: int | None = None
) -> list[tuple[int, Evaluation]]:
    """(steps, evaluation) of every model of ``run`` on the same seeded episodes."""
    import shutil
    import tempfile

    points = []
    with tempfile.TemporaryDirectory() as tmp:
        for steps, path in run_models(run, every):
            # a model is evaluated beside its run's config.json (its algorithm and action mode)
            copy = Path(tmp) / f"{steps}" / "model.zip"
            copy.parent.mkdir()
            shutil.copy(path, copy)
            shutil.copy(run / "config.json", copy.parent / "config.json")
            result = evaluate(str(copy), objects, episodes, seed, backend=backend)
            points.append((steps, result))
    return points


def curve(
    runs: list[Path],
    objects: str,
    episodes: int,
    seed: int,
    baselines: list[str],
    backend: Backend,
    pose_cue: str = "none",
    every: int | None = None,
) -> dict[str, Any]:
    """Evaluations of every model of each run and of the baselines, on the same episodes:
    ``{"runs": {folder name: [(steps, Evaluation), ...]}, "baselines": {policy: Evaluation}}``
    (the baselines in an env with ``pose_cue``, which leaves the episodes as they are; each
    model in its own run's env).
    """
    points = {run.name: run_points(run, objects, episodes, seed, backend, every) for run in runs}
    env: dict[str, Any] = {"pose_cue": pose_cue} if pose_cue != "none" else {}
    lines = {b: evaluate(b, objects, episodes, seed, backend=backend, **env) for b in baselines}
    return {"runs": points, "baselines": lines}


def draw(data: dict[str, Any], title: str, path: Path) -> None:
    """Success against steps, the baselines as horizontal lines with their intervals."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2))
    runs: dict[str, list[tuple[int, Evaluation]]] = data["runs"]
    for k, (name, points) in enumerate(runs.items()):
        steps = [s for s, _ in points]
        rates = [r.success_rate for _, r in points]
        lows = [r.success_rate - r.ci95[0] for _, r in points]
        highs = [r.ci95[1] - r.success_rate for _, r in points]
        # runs side by side a little, so that their intervals do not hide each other
        shift = [s + 60 * (k - (len(runs) - 1) / 2) for s in steps]
        ax.errorbar(shift, rates, yerr=[lows, highs], marker="o", capsize=3, label=name)
    for k, (name, r) in enumerate(data["baselines"].items()):
        color = f"C{k + len(runs)}"
        ax.axhline(
            r.success_rate, color=color, linestyle="--", label=f"{name} {r.success_rate:.2f}"
        )
        ax.axhspan(*r.ci95, color=color, alpha=0.08)
    ax.set_xlabel("environment steps (0: the behaviour-cloned start)")
    ax.set_ylabel("success rate (95% Wilson)")
    ax.set_ylim(0, 1.05)
    ax.set_title(title)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("runs", type=Path, nargs="+", metavar="RUN")
    parser.add_argument("--objects", default="random_urdfs:test")
    parser.add_argument("--episodes", type=int, default=60)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--baseline", action="append", default=[])
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument(
        "--pose-cue",
        choices=("none", "camera"),
        default="none",
        help="the baselines' env (camera: for corrected:METRIC)",
    )
    parser.add_argument(
        "--every", type=int, help="only the checkpoints at a multiple of EVERY steps (all)"
    )
    parser.add_argument("--png", type=Path, required=True)
    args = parser.parse_args(argv)
    data = curve(
        args.runs,
        args.objects,
        args.episodes,
        args.seed,
        args.baseline,
        Backend("local", args.workers),
        args.pose_cue,
        args.every,
    )
    for name, points in data["runs"].items():
        for steps, r in points:
            rate = f"{r.success_rate:.3f} ({r.ci95[0]:.2f}-{r.ci95[1]:.2f})"
            print(f"{name} {steps:>7} steps: {rate}")
    for name, r in data["baselines"].items():
        print(f"{name}: {r.success_rate:.3f} ({r.ci95[0]:.2f}-{r.ci95[1]:.2f})")
    title = f"{args.objects}, {args.episodes} seeded episodes"
    draw(data, title, args.png)
    print(f"wrote {args.png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
