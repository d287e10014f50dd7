"""Benchmark of the grasp metrics against a per-grasp cvxpy implementation of the handout.

``make bench`` runs it. 1,000 two-contact grasps are drawn on the bundled pawn (a surface sample
and the exit point of a ray along its jittered inward normal). Each metric is timed over the whole
batch (median of repeats); the baseline is what course code does: build a cvxpy problem per grasp
(and per wrench) from the handout's formulas and solve it with Clarabel. The baseline is timed on
a subset (it is slow) with the same inputs and random draws, and the largest difference in values
on that subset is printed.
"""

from __future__ import annotations

import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial import ConvexHull

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "helpers"))

from handout_reference import force_closure_alpha, gravity_alpha, local_quality_alpha

import meshes
from analytic_planner import GraspConfig, ferrari_canny, force_closure, gravity_resistance
from analytic_planner.closure import wrench_generators
from analytic_planner.config import RobustConfig
from analytic_planner.contact_batch import ContactBatch
from analytic_planner.contacts import as_grasps
from analytic_planner.ferrari import batch_ferrari_canny, sample_unit_wrenches
from analytic_planner.gravity import batch_gravity_resistance
from analytic_planner.poses import tip_poses_from_contacts
from analytic_planner.robust import (
    _close_jaws,
    _perturb_poses,
    robust_force_closure,
)

CFG = GraspConfig()


def bench_grasps(
    mesh: trimesh.Trimesh, n: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """Contact pairs: surface samples and the exits of rays along jittered inward normals."""
    pts, nrm = [], []
    while len(pts) < n:
        p, face = trimesh.sample.sample_surface(mesh, 2 * n, seed=int(rng.integers(2**31)))
        d = -mesh.face_normals[face] + 0.25 * rng.standard_normal((len(p), 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        hit, ray, tri = mesh.ray.intersects_location(p + 1e-5 * d, d, multiple_hits=False)
        ok = np.linalg.norm(hit - p[ray], axis=1) > 0.005
        for h, r, t in zip(hit[ok], ray[ok], tri[ok], strict=True):
            pts.append([p[r], h])
            nrm.append([mesh.face_normals[face[r]], mesh.face_normals[t]])
    return np.array(pts[:n]), np.array(nrm[:n])


def median_time(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def baseline_force_closure(p: np.ndarray, n: np.ndarray) -> bool:
    return force_closure_alpha(p, n, CFG)


def baseline_gravity(p: np.ndarray, n: np.ndarray) -> float:
    return gravity_alpha(p, n, CFG)


def baseline_epsilon_qhull(p: np.ndarray, n: np.ndarray) -> float:
    g = as_grasps(p, n)
    W = wrench_generators(g.points[0], g.normals[0], CFG)
    try:
        hull = ConvexHull(W.T)
    except Exception:
        return 0.0
    return float(max(0.0, -hull.equations[:, -1].max()))


def baseline_mc(p: np.ndarray, n: np.ndarray, wrenches: np.ndarray) -> float:
    lq = [local_quality_alpha(p, n, CFG, w) for w in wrenches]
    return float(min(1.0 / np.sqrt(v) for v in lq))


def baseline_robust(
    mesh: trimesh.Trimesh, p: np.ndarray, rc: RobustConfig, rng: np.random.Generator
) -> float:
    T = tip_poses_from_contacts(p[None])
    P, N, ok = _close_jaws(mesh, _perturb_poses(T, rc, rc.n_samples, rng), rc.jaw_opening)
    hits = [
        bool(k) and np.linalg.norm(Pi[1] - Pi[0]) > 1e-6 and baseline_force_closure(Pi, Ni)
        for Pi, Ni, k in zip(P, N, ok, strict=True)
    ]
    return float(np.mean(hits))


def main() -> None:
    mesh = meshes.load("pawn").mesh
    P, N = bench_grasps(mesh, 1000, np.random.default_rng(0))
    fc = force_closure(P, N)
    print(f"1000 grasps on the pawn ({len(mesh.faces)} faces), {fc.mean():.0%} in force closure")
    rc = RobustConfig(n_samples=100)
    rcfg = GraspConfig(robust=rc)
    wrenches = sample_unit_wrenches(np.random.default_rng(1), 1000)
    rows = []

    def row(
        name: str,
        fast: Callable[[], np.ndarray],
        base: Callable[[int], float],
        subset: np.ndarray,
        repeats: int,
        target: float,
    ) -> None:
        t_fast = median_time(fast, repeats)
        values = np.asarray(fast(), dtype=float)
        t0 = time.perf_counter()
        ref = np.array([base(int(i)) for i in subset], dtype=float)
        t_base = (time.perf_counter() - t0) / len(subset)
        a, b = values[subset], ref
        both = np.isfinite(a) & np.isfinite(b)
        agree = np.array_equal(np.isfinite(a), np.isfinite(b))
        diff = float(np.max(np.abs(a[both] - b[both]))) if both.any() else 0.0
        rate = len(values) / t_fast
        rows.append((name, rate, target, 1.0 / t_base, rate * t_base, diff, agree, len(subset)))

    fcs = np.flatnonzero(fc)
    row(
        "force closure",
        lambda: force_closure(P, N),
        lambda i: float(baseline_force_closure(P[i], N[i])),
        np.arange(100),
        5,
        1e5,
    )
    row(
        "gravity resistance",
        lambda: gravity_resistance(P, N),
        lambda i: baseline_gravity(P[i], N[i]),
        np.arange(100),
        5,
        2e4,
    )
    row(
        "Ferrari-Canny exact",
        lambda: ferrari_canny(P, N),
        lambda i: baseline_epsilon_qhull(P[i], N[i]),
        np.arange(100),
        3,
        2e3,
    )
    row(
        "Ferrari-Canny MC N=1000",
        lambda: ferrari_canny(
            P, N, method="monte_carlo", n_samples=1000, rng=np.random.default_rng(1)
        ),
        lambda i: baseline_mc(P[i], N[i], wrenches),
        fcs[:2],
        1,
        20,
    )
    Pf, Nf = P[fcs], N[fcs]
    row(
        "Ferrari-Canny exact, FC grasps only",
        lambda: ferrari_canny(Pf, Nf),
        lambda i: baseline_epsilon_qhull(Pf[i], Nf[i]),
        np.arange(50),
        3,
        2e3,
    )
    row(
        "Ferrari-Canny MC N=1000, FC grasps only",
        lambda: ferrari_canny(
            Pf, Nf, method="monte_carlo", n_samples=1000, rng=np.random.default_rng(1)
        ),
        lambda i: baseline_mc(Pf[i], Nf[i], wrenches),
        np.arange(1),
        1,
        20,
    )
    row(
        "robust FC 100 (pose)",
        lambda: robust_force_closure(mesh, P, N, rcfg, rng=np.random.default_rng(2)).probability,
        lambda i: baseline_robust(mesh, P[i], rc, np.random.default_rng(100 + i)),
        fcs[:4],
        3,
        200,
    )
    # the robust baseline draws its own poses; compare its values with the same draws
    same = [
        robust_force_closure(
            mesh, P[i], N[i], rcfg, rng=np.random.default_rng(100 + int(i))
        ).probability
        for i in fcs[:4]
    ]
    base_vals = [
        baseline_robust(mesh, P[i], rc, np.random.default_rng(100 + int(i))) for i in fcs[:4]
    ]
    robust_diff = float(np.max(np.abs(np.array(same) - np.array(base_vals))))
    name, rate, target, brate, ratio, _, agree, k = rows[-1]
    rows[-1] = (name, rate, target, brate, ratio, robust_diff, agree, k)

    print()
    print(_table(rows))
    print(
        "\nexact Ferrari-Canny baseline: scipy ConvexHull per grasp (the hull the handout "
        "describes); the others: cvxpy + Clarabel, one problem built per grasp (and per wrench)."
    )
    print()
    print(bench_contact_model(P, N))


def bench_contact_model(P: np.ndarray, N: np.ndarray, repeats: int = 5) -> str:
    """All metrics of one batch, each building its own contact model (as before issue 27)
    against one :class:`ContactBatch` shared by all (``score_grasps``); and gravity resistance
    in 5 resting poses, the grasp map rebuilt per pose against reused. Same inputs and draws;
    the values must be identical."""
    com = (0.0, 0.0, 0.01)
    cfg = GraspConfig(center_of_mass=com)
    dirs = [(0.0, 0.0, -1.0), (1.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.6, -0.8)]

    def alone() -> list[np.ndarray]:
        return [
            force_closure(P, N, cfg),
            gravity_resistance(P, N, cfg),
            ferrari_canny(P, N, cfg),
            ferrari_canny(P, N, cfg, method="monte_carlo", n_samples=100, rng=_rng()),
        ]

    def shared() -> list[np.ndarray]:
        batch = ContactBatch(P, N, cfg)
        return [
            batch.force_closure,
            batch_gravity_resistance(batch),
            batch_ferrari_canny(batch),
            batch_ferrari_canny(batch, method="monte_carlo", n_samples=100, rng=_rng()),
        ]

    def poses_alone() -> list[np.ndarray]:
        return [gravity_resistance(P, N, replace(cfg, gravity_direction=d)) for d in dirs]

    def poses_shared() -> list[np.ndarray]:
        batch = ContactBatch(P, N, cfg)
        return [batch_gravity_resistance(batch, gravity_direction=d) for d in dirs]

    lines = [
        f"| {len(P)} grasps | one model per metric, s | one ContactBatch, s | speed-up | "
        "identical |",
        "|---|---:|---:|---:|---|",
    ]
    for name, before, after in (
        ("force closure, gravity, Ferrari-Canny exact and MC N=100", alone, shared),
        ("gravity resistance in 5 resting poses", poses_alone, poses_shared),
    ):
        t0, t1 = median_time(before, repeats), median_time(after, repeats)
        same = all(
            np.array_equal(a, b, equal_nan=True) for a, b in zip(before(), after(), strict=True)
        )
        lines.append(f"| {name} | {t0:.3f} | {t1:.3f} | {t0 / t1:.2f}x | {same} |")
    return "\n".join(lines)


def _rng() -> np.random.Generator:
    return np.random.default_rng(7)


def _table(rows: list[tuple[str, float, float, float, float, float, bool, int]]) -> str:
    lines = [
        "| metric | grasps/s | target | baseline grasps/s | speed-up | max diff | baseline on |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for name, rate, target, brate, ratio, diff, agree, k in rows:
        flag = "" if rate >= target else " (below target)"
        note = "" if agree else ", inf mismatch"
        lines.append(
            f"| {name} | {rate:,.0f}{flag} | {target:,.0f} | {brate:,.2f} | {ratio:,.0f}x "
            f"| {diff:.2e}{note} | {k} grasps |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    main()
