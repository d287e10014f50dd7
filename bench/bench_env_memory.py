"""Benchmark: the env's memory over a long run through many objects (one training worker).

Each object of ``--objects`` is drawn once (``reset(options={"object": i})``, seed ``i``) and
grasped once with the top-ranked candidate, as a training worker meets them; the process's
resident memory (VmRSS) is read every ``--every`` objects. What the env keeps is bounded by
``EnvConfig.max_simulators`` (PyBullet clients) and ``EnvConfig.max_cached_objects`` (meshes
and candidates in memory); the figure to look at is the growth after the first bound is
reached. ``--episodes N`` goes round the set for N episodes instead (episode i draws object
i mod n, seed i): a long run on a few objects, whose clients are never closed; what bounds it
is ``SimConfig.client_loads`` (``--client-loads``, a huge number for the unbounded case).

``--fast-shapes`` (the default) builds collision shapes with a coarse V-HACD (one voxel
resolution, any fit accepted) in a separate cache (``--cache``), so that the run measures
memory, not 25 CPU-hours of CoACD; the shapes' sizes in memory are alike. Candidates of
objects not yet in that cache are computed (about 1 s each).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from pathlib import Path


def rss_mb() -> float:
    """This process's resident set size, MB (Linux ``/proc/self/status``)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    raise RuntimeError("no VmRSS in /proc/self/status")


def run(
    objects: str,
    count: int | None,
    every: int,
    fast: bool,
    episodes: int | None = None,
    client_loads: int | None = None,
) -> list[dict[str, float]]:
    """Draw and grasp each object once (or go round them for ``episodes``); rows of (episodes,
    RSS MB, clients, cached)."""
    import numpy as np
    from tqdm import tqdm

    from sawyer_grasp_env.config import EnvConfig
    from sawyer_grasp_env.env import SawyerGraspEnv
    from sawyer_grasp_env.sim.config import DecompositionConfig, SimConfig

    sim = SimConfig()
    if client_loads is not None:
        sim = dataclasses.replace(sim, client_loads=client_loads)
    if fast:
        shapes = DecompositionConfig(method="vhacd", vhacd_resolutions=(20_000,), tolerance=1.0)
        sim = dataclasses.replace(sim, decomposition=shapes)
    env = SawyerGraspEnv(
        EnvConfig(objects=objects, action_mode="select", eager_check_limit=0, sim=sim)
    )
    n = len(env.objects.files) if count is None else min(count, len(env.objects.files))
    rows = [{"episodes": 0, "rss_mb": rss_mb(), "clients": 0, "cached": 0, "seconds": 0.0}]
    start = time.perf_counter()
    total = n if episodes is None else episodes
    for i in tqdm(range(total), desc="episodes", file=sys.stderr, disable=not sys.stderr.isatty()):
        try:
            env.reset(seed=i, options={"object": i % n})
        except ValueError:  # ungraspable: left out with a warning, as in training
            continue
        env.step(np.int64(0))
        if (i + 1) % every == 0 or i + 1 == total:
            rows.append(
                {
                    "episodes": i + 1,
                    "rss_mb": rss_mb(),
                    "clients": len(env.objects.sims),
                    "cached": len(env.objects.candidates),
                    "seconds": time.perf_counter() - start,
                }
            )
    env.close()
    return rows


def plot(rows: list[dict[str, float]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot([r["episodes"] for r in rows], [r["rss_mb"] for r in rows], marker=".")
    ax.set_xlabel("episodes (an object drawn and grasped in each)")
    ax.set_ylabel("resident memory (MB)")
    ax.set_ylim(bottom=0)
    ax.set_title("SawyerGrasp-v0: one worker's memory over the object set")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--objects", default="random_urdfs:train", help="object set")
    parser.add_argument("--count", type=int, default=None, help="first N objects (all)")
    parser.add_argument("--every", type=int, default=50, help="episodes between readings")
    parser.add_argument("--episodes", type=int, help="go round the objects this many episodes")
    parser.add_argument("--client-loads", type=int, help="SimConfig.client_loads (its default)")
    parser.add_argument("--exact-shapes", action="store_true", help="CoACD shapes (slow)")
    parser.add_argument(
        "--cache",
        default=str(Path.home() / ".cache" / "sawyer-grasp-memory-bench"),
        help="cache folder of the fast shapes",
    )
    parser.add_argument("--json", type=Path, help="write the readings here")
    parser.add_argument("--png", type=Path, help="plot memory against objects here")
    args = parser.parse_args()
    if not args.exact_shapes:
        os.environ["SAWYER_GRASP_CACHE"] = args.cache
    fast = not args.exact_shapes
    rows = run(args.objects, args.count, args.every, fast, args.episodes, args.client_loads)
    print("| episodes | RSS (MB) | PyBullet clients | objects in memory | seconds |")
    print("|---:|---:|---:|---:|---:|")
    for r in rows:
        print(
            f"| {r['episodes']:.0f} | {r['rss_mb']:.0f} | {r['clients']:.0f} | "
            f"{r['cached']:.0f} | {r['seconds']:.0f} |"
        )
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    if args.png:
        plot(rows, args.png)


if __name__ == "__main__":
    main()
