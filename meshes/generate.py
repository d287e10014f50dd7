"""Generate the bundled objects from primitives and boolean operations (needs manifold3d).

Run ``python -m meshes.generate`` to rebuild ``meshes/data``. Shapes follow the course objects as
described in the project's reference notes (metres):

* pawn: an irregular figurine about 12.3 x 8.4 x 15.0 cm; an oval base, a leaning tapered body
  with a side bump and a collar, a ball head 4.6 cm across; base 6.4 cm below the origin.
* nozzle: a bracket about 17.1 x 5.7 x 7.4 cm; a block with a sloped top, a hollow rectangular
  channel along its length, a small tube on one side; lowest point 3.2 cm below the origin.
* cube: 5 cm, centred on the origin.

The pawn's sample grasps (``pawn_grasps.npz``) are written by ``python -m
analytic_planner.grasp_data`` (they need the planner's pose convention).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import trimesh

DATA = Path(__file__).resolve().parent / "data"


def _union(parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    return trimesh.boolean.union(parts, engine="manifold")


def make_cube() -> trimesh.Trimesh:
    """5 cm cube centred on the origin."""
    return trimesh.creation.box((0.05, 0.05, 0.05))


def make_pawn() -> trimesh.Trimesh:
    """Irregular pawn figurine, base at z = -0.064, top at z = +0.086."""
    base = trimesh.creation.cylinder(radius=1.0, height=0.015, sections=320)
    base.apply_scale((0.0615, 0.0420, 1.0))
    base.apply_translation((0.0, 0.0, -0.064 + 0.0075))
    profile = np.array(
        [
            [0.0, -0.0495],
            [0.036, -0.0495],
            [0.030, -0.030],
            [0.024, -0.005],
            [0.018, 0.025],
            [0.016, 0.040],
            [0.0, 0.040],
        ]
    )
    body = trimesh.creation.revolve(profile, sections=320)
    lean = np.eye(4)
    lean[0, 2] = np.tan(np.radians(10.0))
    lean[0, 3] = -0.0495 * -np.tan(np.radians(10.0))
    body.apply_transform(lean)
    collar = trimesh.creation.cylinder(radius=0.021, height=0.006, sections=320)
    collar.apply_translation((0.0155, 0.0, 0.0395))
    bump = trimesh.creation.icosphere(subdivisions=3, radius=0.014)
    bump.apply_translation((-0.022, 0.004, -0.022))
    head = trimesh.creation.icosphere(subdivisions=4, radius=0.023)
    head.apply_translation((0.0195, 0.0, 0.086 - 0.023))
    return _union([base, body, collar, bump, head])


def make_nozzle() -> trimesh.Trimesh:
    """Bracket with a sloped top, a rectangular channel and a side tube; bottom at z = -0.032."""
    block = trimesh.creation.box((0.140, 0.057, 0.074))
    block.apply_translation((-0.0155, 0.0, -0.032 + 0.037))
    cutter = trimesh.creation.box((0.30, 0.10, 0.10))
    tilt = trimesh.transformations.rotation_matrix(np.radians(-12.0), (0, 1, 0))
    cutter.apply_transform(tilt)
    cutter.apply_translation((0.02, 0.0, 0.042 + 0.05 / np.cos(np.radians(12.0)) - 0.004))
    channel = trimesh.creation.box((0.16, 0.033, 0.028))
    channel.apply_translation((-0.0155, 0.0, -0.032 + 0.008 + 0.014))
    outer = trimesh.creation.cylinder(radius=0.012, height=0.040, sections=64)
    outer.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, (0, 1, 0)))
    outer.apply_translation((0.0545 + 0.0155 - 0.004, 0.0, 0.0))
    bore = trimesh.creation.cylinder(radius=0.007, height=0.060, sections=64)
    bore.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, (0, 1, 0)))
    bore.apply_translation((0.070, 0.0, 0.0))
    solid = trimesh.boolean.difference([block, cutter], engine="manifold")
    solid = trimesh.boolean.difference([solid, channel], engine="manifold")
    solid = _union([solid, outer])
    return trimesh.boolean.difference([solid, bore], engine="manifold")


def make_thin_nozzle(wall: float = 0.003) -> trimesh.Trimesh:
    """The nozzle's bracket with thin walls, as 3-D printed course parts are: the channel widened
    and heightened until its side walls, its floor and (where the slope comes lowest) its roof are
    ``wall`` thick (m), and the side tube hollowed to that wall. Not bundled: the planner's tests
    and benchmarks of thin objects use it."""
    block = trimesh.creation.box((0.140, 0.057, 0.074))
    block.apply_translation((-0.0155, 0.0, -0.032 + 0.037))
    cutter = trimesh.creation.box((0.30, 0.10, 0.10))
    cutter.apply_transform(trimesh.transformations.rotation_matrix(np.radians(-12.0), (0, 1, 0)))
    cutter.apply_translation((0.02, 0.0, 0.042 + 0.05 / np.cos(np.radians(12.0)) - 0.004))
    solid = trimesh.boolean.difference([block, cutter], engine="manifold")
    ends = np.array([[solid.bounds[0, 0] + 1e-4, 0.0, 1.0], [solid.bounds[1, 0] - 1e-4, 0.0, 1.0]])
    down = np.tile([0.0, 0.0, -1.0], (2, 1))
    top, _, _ = solid.ray.intersects_location(ends, down, multiple_hits=False)
    floor, roof = -0.032 + wall, float(top[:, 2].min()) - wall
    channel = trimesh.creation.box((0.16, 0.057 - 2 * wall, roof - floor))
    channel.apply_translation((-0.0155, 0.0, (floor + roof) / 2))
    solid = trimesh.boolean.difference([solid, channel], engine="manifold")
    outer = trimesh.creation.cylinder(radius=0.012, height=0.040, sections=64)
    outer.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, (0, 1, 0)))
    outer.apply_translation((0.0545 + 0.0155 - 0.004, 0.0, 0.0))
    bore = trimesh.creation.cylinder(radius=0.012 - wall, height=0.060, sections=64)
    bore.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, (0, 1, 0)))
    bore.apply_translation((0.070, 0.0, 0.0))
    solid = _union([solid, outer])
    return trimesh.boolean.difference([solid, bore], engine="manifold")


def scan_like(
    mesh: trimesh.Trimesh, *, edge: float, noise: float, rng: np.random.Generator
) -> trimesh.Trimesh:
    """A mesh with a 3-D scan's defects, for tests and benchmarks of real-world input:
    ``mesh`` re-meshed finely (edges at most ``edge`` m), every vertex moved along its normal
    by N(0, ``noise``) m, and every face given its own three vertices (as an STL file has).

    Examples
    --------
    >>> scan = scan_like(trimesh.creation.box((0.05, 0.05, 0.05)), edge=0.01, noise=2e-4,
    ...                  rng=np.random.default_rng(0))
    >>> len(scan.vertices) == 3 * len(scan.faces), len(scan.faces) > 12 * 16
    (True, True)
    """
    fine = mesh.subdivide_to_size(edge)
    fine = trimesh.Trimesh(fine.vertices, fine.faces)  # merged, so a vertex has one normal
    moved = fine.vertices + fine.vertex_normals * rng.normal(0.0, noise, (len(fine.vertices), 1))
    triangles = moved[fine.faces].reshape(-1, 3)
    faces = np.arange(len(triangles)).reshape(-1, 3)
    return trimesh.Trimesh(triangles, faces, process=False)


def main(argv: list[str] | None = None) -> None:
    """Write the bundled meshes into ``meshes/data``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DATA, help="output directory")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    for name, make in (("cube", make_cube), ("pawn", make_pawn), ("nozzle", make_nozzle)):
        mesh = make()
        mesh.export(args.out / f"{name}.obj", digits=7)
        ext = mesh.extents * 100
        print(
            f"{name}: {len(mesh.faces)} faces, {ext[0]:.1f} x {ext[1]:.1f} x {ext[2]:.1f} cm, "
            f"z from {mesh.bounds[0, 2] * 100:.1f} cm, watertight={mesh.is_watertight}"
        )


if __name__ == "__main__":
    main()
