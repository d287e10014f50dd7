"""How closely a set of convex parts (a collision compound) follows the mesh it stands for.

A physics engine grasps the compound, not the mesh: where the compound's outer surface sits
outside the mesh, the pads touch a surface that is not there (often sloping outward, outside
the friction cone). The fit is the distance of the compound's outer surface from the mesh
surface, sampled uniformly by area: points of one part that lie inside another part are not
on the outer surface and are skipped.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import trimesh

from sawyer_grasp_common.errors import InputError


class CompoundFit(NamedTuple):
    """Distances of the compound's outer surface from the mesh surface, metres.

    Attributes
    ----------
    median, p95, max : float
        Median, 95th percentile and largest distance over the samples.
    parts : int
        Number of convex parts.
    samples : int
        Surface samples that were on the compound's outer surface.
    """

    median: float
    p95: float
    max: float
    parts: int
    samples: int

    def describe(self) -> str:
        """One line: ``"32 parts, fit median 0.31 / p95 0.92 / max 2.10 mm"``."""
        return (
            f"{self.parts} parts, fit median {1e3 * self.median:.2f} / p95 {1e3 * self.p95:.2f}"
            f" / max {1e3 * self.max:.2f} mm"
        )


#: A point this close outside another part's face counts as on it (m): decomposers cut parts
#: along shared planes, and those cut faces are inside the union, not on its surface.
_ON_FACE = 2e-5


def outer_surface_samples(
    parts: Sequence[trimesh.Trimesh],
    count: int,
    *,
    rng: np.random.Generator,
    margins: Sequence[float] | None = None,
) -> np.ndarray:
    """Points on the outer surface of the union of convex ``parts``.

    Parameters
    ----------
    parts : sequence of convex trimesh.Trimesh, metres
    count : int
        Points drawn on the parts' surfaces (by area) before the inner ones are dropped.
    margins : sequence of float, optional
        Per part, m: a point of part ``i`` within ``margins[i] + margins[j]`` outside part
        ``j`` counts as inside ``j``. A part that was simplified
        (:func:`meshes.hull.simplify_hull`) gets its simplification error: its cut face moved
        inward by up to that from its neighbour's, and both faces stay inner.

    Returns
    -------
    points : (m, 3) float, m <= count
    """
    areas = np.array([p.area for p in parts], dtype=np.float64)
    counts = rng.multinomial(count, areas / areas.sum())
    planes = [_planes(p) for p in parts]
    slack = np.zeros(len(parts)) if margins is None else np.asarray(margins, dtype=np.float64)
    kept = []
    for i, (part, n) in enumerate(zip(parts, counts, strict=True)):
        if n == 0:
            continue
        points, _ = trimesh.sample.sample_surface(part, int(n), seed=int(rng.integers(2**31)))
        outside = np.ones(len(points), dtype=bool)
        for j, (normals, offsets) in enumerate(planes):
            if j != i:  # inside another part or on its boundary (a cut face shared with it)
                near = _ON_FACE + slack[i] + slack[j]
                outside &= ~np.all(points @ normals.T - offsets < near, axis=1)
        kept.append(points[outside])
    return np.concatenate(kept) if kept else np.zeros((0, 3))


def _planes(part: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray]:
    normals = np.asarray(part.face_normals)
    offsets = np.einsum("ij,ij->i", normals, np.asarray(part.triangles)[:, 0])
    return normals, offsets


def compound_fit(
    mesh: trimesh.Trimesh,
    parts: Sequence[trimesh.Trimesh],
    *,
    samples: int = 20000,
    rng: np.random.Generator,
    margins: Sequence[float] | None = None,
) -> CompoundFit:
    """Fit of the convex ``parts`` to ``mesh`` (see the module docstring; ``margins`` as in
    :func:`outer_surface_samples`).

    Examples
    --------
    A box is its own hull (fit 0). The hull of an L-shaped block (a 2 x 2 cm notch cut from a
    4 x 4 cm square) bridges the notch with a diagonal face whose midpoint lies 1 cm from both
    notch walls; the two boxes the L is made of fit it exactly.

    >>> rng = np.random.default_rng(0)
    >>> box = trimesh.creation.box((0.04, 0.04, 0.04))
    >>> compound_fit(box, [box.convex_hull], samples=2000, rng=rng).max < 1e-9
    True
    >>> a = trimesh.creation.box((0.04, 0.02, 0.02), trimesh.transformations.translation_matrix(
    ...     (0.0, -0.01, 0.0)))
    >>> b = trimesh.creation.box((0.02, 0.04, 0.02), trimesh.transformations.translation_matrix(
    ...     (-0.01, 0.0, 0.0)))
    >>> ell = trimesh.boolean.union([a, b], engine="manifold")
    >>> round(compound_fit(ell, [ell.convex_hull], samples=4000, rng=rng).max * 1e3, 1)
    10.0
    >>> compound_fit(ell, [a, b], samples=4000, rng=rng).max < 1e-9
    True
    """
    points = outer_surface_samples(parts, samples, rng=rng, margins=margins)
    if len(points) == 0:
        raise InputError("the compound has no outer surface to measure (no parts?)")
    _, distances, _ = trimesh.proximity.closest_point(mesh, points)
    d = np.asarray(distances)
    return CompoundFit(
        float(np.median(d)), float(np.percentile(d, 95)), float(d.max()), len(parts), len(d)
    )
