"""Training runs' learning curves on held-out episodes, with baselines as lines.

``python -m agents.learning_curve RUN [RUN ...] --objects random_urdfs:test --episodes 60
--png curve.png`` evaluates each run's cloned start (``warm_start.zip``), its checkpoints and
its final model on the same seeded episodes (:func:`agents.evaluate.evaluate`), and the
``--baseline`` policies once, and draws success against environment steps with 95% Wilson
intervals, a line per run (labelled by its folder's name).

Each run keeps what was measured of it in ``RUN/curve.json`` (:data:`CACHE`: every snapshot's
episodes, keyed by the model file's sha256 and the episodes' objects, count and seed, with the
commit that measured it), so a run trained on in sittings has its curve extended rather than
measured again; ``--fresh`` measures every snapshot again (after a change to the simulator).
"""

from __future__ import annotations

import argparse
import hashlib
import json
from pathlib import Path
from typing import Any

from agents.evaluate import Evaluation, evaluate
from agents.train import checkpoints, git_revision, read_run_record
from sawyer_grasp_common.parallel import Backend

#: The file in a run folder that keeps its measured snapshots.
CACHE = "curve.json"


def run_models(run: Path, every: int | None = None) -> list[tuple[int, Path]]:
    """(environment steps, model file) of a run folder, in step order: the cloned start, the
    checkpoints and the final model; with ``every``, thinned to snapshots at least ``every``
    steps after the one kept before (the final model always kept), so that a run resumed off
    its checkpoint grid is thinned as evenly as one trained in a sitting."""
    found = {}
    if (run / "warm_start.zip").is_file():
        found[0] = run / "warm_start.zip"
    found.update(checkpoints(run))
    if (run / "model.zip").is_file():  # none yet while a run's first segment goes on
        found[int(read_run_record(run)["hyperparameters"]["n_timesteps"])] = run / "model.zip"
    ordered = sorted(found.items())
    if every is None:
        return ordered
    kept: list[tuple[int, Path]] = []
    for k, (steps, path) in enumerate(ordered):
        if not kept or steps - kept[-1][0] >= every or k == len(ordered) - 1:
            kept.append((steps, path))
    return kept


def _key(model: Path, objects: str, episodes: int, seed: int) -> str:
    digest = hashlib.sha256(model.read_bytes()).hexdigest()
    return f"{digest} {objects} {episodes} {seed}"


def read_cache(run: Path) -> dict[str, Any]:
    """The run's measured snapshots by key (``{}`` when there are none, or the file is not
    one of ours)."""
    try:
        points = json.loads((run / CACHE).read_text())["points"]
    except (OSError, ValueError, KeyError, TypeError):
        return {}
    return points if isinstance(points, dict) else {}


def _write_cache(run: Path, points: dict[str, Any]) -> None:
    from sawyer_grasp_env.sim.process import atomic_write_text  # whole or not at all

    atomic_write_text(run / CACHE, json.dumps({"points": points}, indent=1) + "\n")


def run_points(
    run: Path,
    objects: str,
    episodes: int,
    seed: int,
    backend: Backend,
    every: int | None = None,
    fresh: bool = False,
) -> list[tuple[int, Evaluation]]:
    """(steps, evaluation) of every model of ``run`` on the same seeded episodes: read from
    the run's :data:`CACHE` when measured before (unless ``fresh``), else measured and added
    to it at once (a curve stopped midway keeps what it measured)."""
    cache = read_cache(run)
    points = []
    for steps, path in run_models(run, every):
        key = _key(path, objects, episodes, seed)
        if key in cache and not fresh:
            known = cache[key]
            name = f"{run.name}@{steps}"
            result = Evaluation(
                name, objects, seed, known["episode_success"], known["episode_objects"]
            )
        else:  # in its run's env (a checkpoint's record is the run's config.json)
            result = evaluate(str(path), objects, episodes, seed, backend=backend)
            record = {"steps": steps, "git_revision": git_revision(), **result.to_json()}
            cache[key] = record
            _write_cache(run, cache)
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
    fresh: bool = False,
) -> dict[str, Any]:
    """Evaluations of every model of each run and of the baselines, on the same episodes:
    ``{"runs": {folder name: [(steps, Evaluation), ...]}, "baselines": {policy: Evaluation}}``
    (the baselines in an env with ``pose_cue``, which leaves the episodes as they are; each
    model in its own run's env).
    """
    points = {
        run.name: run_points(run, objects, episodes, seed, backend, every, fresh) for run in runs
    }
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
        "--every",
        type=int,
        help="only snapshots at least EVERY steps apart, and the final model (all)",
    )
    parser.add_argument(
        "--fresh",
        action="store_true",
        help=f"measure every snapshot again instead of reading RUN/{CACHE}",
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
        args.fresh,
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
