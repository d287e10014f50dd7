"""Time to make a new object ready for the simulator: its collision shape and its candidates.

For random_urdfs training objects (every ``--every``-th of the split), the bundled pawn, and a
scan-like pawn (the bundled one re-meshed to 3 mm edges, 0.2 mm of normal noise, unshared
vertices, written as STL and read back through :func:`meshes.load`, as a user's scan is), in a
fresh cache: seconds for the fitted collision compound (the CoACD ladder with simplified parts,
``DecompositionConfig``), its fit and parts, seconds for the scored candidates, and lift attempts
per second (fast profile, the top five candidates by robust force closure). Target: a median of
at most 15 s for a new random_urdfs object (shape plus candidates) and at most 60 s for the scan,
whose attempts stay within 2x of the bundled pawn's time.

Run: ``python bench/bench_shapes.py [--every 30]`` (``make bench`` uses ``--every 90``).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def objects(every: int) -> list[tuple[str, object]]:
    import meshes
    from meshes.generate import scan_like
    from sawyer_grasp_env.candidates import load_object_mesh, object_files

    pawn = meshes.load("pawn").mesh
    scan = scan_like(pawn, edge=0.003, noise=2e-4, rng=np.random.default_rng(0))
    path = Path(tempfile.mkdtemp()) / "pawn-scan.stl"
    scan.export(path)
    out: list[tuple[str, object]] = [
        ("pawn", pawn),
        (f"pawn scan ({len(scan.faces)} faces)", meshes.load(path).mesh),
    ]
    files = object_files("random_urdfs:train")[::every]
    out += [(f"random_urdfs/{f.parent.name}", load_object_mesh(f)) for f in files]
    return out


def lift_rate(mesh: object, cands: object) -> float:
    from sawyer_grasp_env.sim import GraspSimulator, SimConfig
    from sawyer_grasp_env.sim.config import FAST

    order = np.argsort(-np.asarray(cands.robust_force_closure))[:5]  # type: ignore[attr-defined]
    poses = np.asarray(cands.T_obj_tip)[order]  # type: ignore[attr-defined]
    with GraspSimulator(mesh, SimConfig(physics=FAST), visuals=False) as sim:  # type: ignore[arg-type]
        sim.attempt(poses[0])
        start = time.perf_counter()
        for T in poses:
            sim.attempt(T)
        return len(poses) / (time.perf_counter() - start)


def print_scan(name: str, seconds: float, p95: float, rate_ratio: float) -> None:
    """The scan's targets beside its figures."""
    print(
        f"{name}: shape {seconds:.1f} s (target 60 s; 267 s before), fit p95 {1e3 * p95:.2f} mm "
        f"(tolerance 1 mm), lift attempts at {rate_ratio:.2f}x the bundled pawn's rate "
        "(target: at least 0.5x)",
        flush=True,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--every", type=int, default=30, help="every N-th training object")
    args = parser.parse_args()
    os.environ["SAWYER_GRASP_CACHE"] = tempfile.mkdtemp(prefix="sawyer-grasp-bench-")
    from sawyer_grasp_env.candidates import object_candidates
    from sawyer_grasp_env.sim.collision_shape import collision_shape
    from sawyer_grasp_env.sim.config import DecompositionConfig
    from sawyer_grasp_env.sim.process import cache_dir

    print("| object | recipe | fit median / p95 mm | parts | shape s | candidates s | lift/s |")
    print("|---|---|---|---:|---:|---:|---:|")
    totals = []
    rates: dict[str, float] = {}
    scan: tuple[str, float, float] | None = None
    for name, mesh in objects(args.every):
        start = time.perf_counter()
        shape = collision_shape(mesh, cache_dir(), DecompositionConfig(), announce=lambda _: None)  # type: ignore[arg-type]
        t_shape = time.perf_counter() - start
        start = time.perf_counter()
        try:
            cands = object_candidates(mesh)  # type: ignore[arg-type]
        except ValueError as err:
            print(f"| {name} | {shape.method} | - | - | {t_shape:.1f} | left out: {err} | - |")
            continue
        t_cands = time.perf_counter() - start
        rate = lift_rate(mesh, cands) if name.startswith("pawn") else float("nan")
        f = shape.fit
        print(
            f"| {name} | {shape.method} | {1e3 * f.median:.2f} / {1e3 * f.p95:.2f} | {f.parts} "
            f"| {t_shape:.1f} | {t_cands:.1f} | {'-' if np.isnan(rate) else f'{rate:.2f}'} |",
            flush=True,
        )
        if name.startswith("random_urdfs"):
            totals.append(t_shape + t_cands)
        else:
            rates[name] = rate
            scan = (name, t_shape, f.p95) if name != "pawn" else scan
    if scan is not None:
        print_scan(*scan, rates[scan[0]] / rates["pawn"])
    if totals:
        median = statistics.median(totals)
        print(
            f"new random_urdfs object (shape + candidates): median {median:.1f} s over "
            f"{len(totals)} objects (target 15 s; 37-100 s before)"
        )


if __name__ == "__main__":
    main()
