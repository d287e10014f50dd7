"""Simulator fidelity benchmark: collision-shape fit before/after, closed-form physics checks.

1. Decomposition fit (distance of the compound's outer surface from the mesh; median / p95 /
   max mm, parts, seconds) of the previous recipe (PyBullet V-HACD, resolution 2e5, default
   concavity; 128 instead of its 64 vertices per part) and of the current one (CoACD
   ladder to p95 <= 1 mm), on the bundled objects and pybullet_data's duck (scaled to 10 cm).
2. Friction limit of a squeezed box: the heaviest mass the simulated grasp lifts, found by
   bisection, against the closed form m = 2 mu F / g.
3. Torsional slip of a bar held at two point contacts: the lightest mass that turns in the
   grip, against m = gamma (N1 + N2) / (g d).

Run: ``python bench/bench_fidelity.py`` (``make bench``).
"""

from __future__ import annotations

import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pybullet_data
import trimesh

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "sawyer_grasp_env"))

import meshes
from analytic_planner.config import STANDARD_GRAVITY
from meshes.convex_fit import CompoundFit, compound_fit
from sawyer_grasp_env.sim import GraspSimulator, SimConfig
from sawyer_grasp_env.sim.collision_shape import _run_vhacd, collision_shape
from sawyer_grasp_env.sim.config import ContactPhysics, DecompositionConfig
from sawyer_grasp_env.sim.process import quiet_stdout

FORCE = 20.0


def _objects() -> dict[str, trimesh.Trimesh]:
    out = {name: meshes.load(name).mesh for name in ("pawn", "nozzle", "cube")}
    duck = trimesh.load(Path(pybullet_data.getDataPath()) / "duck.obj", force="mesh")
    duck.apply_scale(0.10 / float(duck.extents.max()))
    out["duck (10 cm)"] = duck
    return out


def decomposition_table() -> None:
    import pybullet

    with quiet_stdout():
        client = pybullet.connect(pybullet.DIRECT)

    class _Client:  # the V-HACD call as the simulator makes it
        def vhacd(self, *args: object, **kw: object) -> None:
            pybullet.vhacd(*args, physicsClientId=client, **kw)

    print("collision-shape fit to the mesh: median / p95 / max mm, parts, seconds")
    print(
        f"{'object':<14} {'recipe':<28} {'median':>7} {'p95':>7} {'max':>7} {'parts':>6} {'s':>6}"
    )
    for name, mesh in _objects().items():
        t0 = time.perf_counter()
        old = _run_vhacd(mesh, _Client(), 200_000, 0.0025)  # the previous recipe's settings
        t_old = time.perf_counter() - t0
        fit = compound_fit(mesh, old, rng=np.random.default_rng(0))
        _row(name, "before: V-HACD res 2e5", fit, t_old)
        with tempfile.TemporaryDirectory() as tmp:
            shape = collision_shape(
                mesh, Path(tmp), DecompositionConfig(), _Client(), announce=lambda _: None
            )
        _row(name, f"after: {shape.method}", shape.fit, shape.seconds)
    with quiet_stdout():
        pybullet.disconnect(client)


def _row(name: str, recipe: str, f: CompoundFit, seconds: float) -> None:
    print(
        f"{name:<14} {recipe:<28} {1e3 * f.median:>7.2f} {1e3 * f.p95:>7.2f} "
        f"{1e3 * f.max:>7.2f} {f.parts:>6d} {seconds:>6.1f}"
    )


def _lifts(mesh: trimesh.Trimesh, T: np.ndarray, mass: float) -> bool:
    with GraspSimulator(mesh, SimConfig(object_mass=mass)) as sim:
        return sim.attempt(T).lifted


def _bisect(predicate: Callable[[float], bool], lo: float, hi: float, steps: int = 8) -> float:
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        if predicate(mid):
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def friction_limit() -> None:
    from test_fidelity import _box, _grasp_at

    mu = ContactPhysics().friction
    predicted = 2 * mu * FORCE / STANDARD_GRAVITY
    box, T = _box((0.04, 0.05, 0.06)), _grasp_at(0.0, 0.025, 0.01)
    found = _bisect(lambda m: _lifts(box, T, m), 0.2 * predicted, 3.0 * predicted)
    print(
        f"friction limit (mu {mu}, F {FORCE:.0f} N): simulated {found:.3f} kg, "
        f"predicted 2 mu F / g = {predicted:.3f} kg (ratio {found / predicted:.2f})"
    )


def torsion_limit() -> None:
    from test_fidelity import _bar_with_apexes, _grasp_at

    contact = ContactPhysics()
    mesh = _bar_with_apexes(0.07)
    lever = 0.07 - float(mesh.center_mass[0])
    T = _grasp_at(0.07, 0.02)
    with GraspSimulator(mesh, SimConfig(object_mass=0.05)) as sim:
        forces = sum(sim.attempt(T).grip_forces)
    predicted = contact.torsional_friction() * forces / (STANDARD_GRAVITY * lever)

    def holds_level(mass: float) -> bool:
        with GraspSimulator(mesh, SimConfig(object_mass=mass)) as sim:
            out = sim.attempt(T)
            rel = np.linalg.inv(sim.tip_pose()) @ sim.object_pose()
        return out.lifted and float(rel[:3, 0] @ T[:3, 0]) > np.cos(np.radians(10))

    found = _bisect(holds_level, 0.2 * predicted, 3.0 * predicted)
    print(
        f"torsional slip (gamma {1e3 * contact.torsional_friction():.2f} mm, N1+N2 {forces:.1f} N,"
        f" d {1e3 * lever:.0f} mm): simulated {found:.3f} kg, predicted gamma (N1 + N2) / (g d)"
        f" = {predicted:.3f} kg (ratio {found / predicted:.2f})"
    )


if __name__ == "__main__":
    decomposition_table()
    friction_limit()
    torsion_limit()
