"""Convex parts simplified to few vertices, and the fit of compounds of such parts."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

from meshes.convex_fit import compound_fit
from meshes.hull import simplify_hull


def _outside(points: np.ndarray, part: trimesh.Trimesh) -> np.ndarray:
    """How far each point lies outside the convex ``part`` (<= 0 inside), from trimesh's
    face normals: an independent check of the module's qhull planes."""
    normals = np.asarray(part.face_normals)
    offsets = np.einsum("ij,ij->i", normals, np.asarray(part.triangles)[:, 0])
    return np.asarray((points @ normals.T - offsets).max(axis=1))


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    count=st.integers(20, 400),
    cap=st.integers(8, 64),
    stretch=st.floats(0.2, 5.0),
)
def test_a_simplified_hull_keeps_its_own_vertices_and_bounds_what_it_drops(
    seed: int, count: int, cap: int, stretch: float
) -> None:
    rng = np.random.default_rng(seed)
    cloud = rng.normal(size=(count, 3)) * np.array([0.03, 0.03 * stretch, 0.02])
    hull = trimesh.Trimesh(cloud).convex_hull
    s = simplify_hull(hull, cap)
    kept = np.asarray(s.part.vertices)
    assert len(kept) <= cap
    # every kept vertex is a vertex of the original hull (so the part is inside it)
    gaps = np.linalg.norm(kept[:, None, :] - np.asarray(hull.vertices)[None], axis=2).min(axis=1)
    assert gaps.max() < 1e-12
    # every original vertex is within the reported error of the simplified part
    assert _outside(np.asarray(hull.vertices), s.part).max() <= s.error + 1e-9
    assert (s.error == 0.0) == (len(hull.vertices) <= cap)


def test_more_vertices_fit_a_round_part_more_closely() -> None:
    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.05)
    errors = [simplify_hull(ball, n).error for n in (8, 16, 32, 64, 128)]
    assert all(b < a for a, b in itertools.pairwise(errors)), errors
    # a chord of an inscribed polytope: the error cannot beat the sphere's sag for n vertices
    assert 0.001 < errors[-1] < 0.003


def test_the_tolerance_stops_the_growth_early() -> None:
    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.05)
    loose = simplify_hull(ball, 200, tolerance=0.005)
    assert loose.error <= 0.005
    assert len(loose.part.vertices) < len(simplify_hull(ball, 200).part.vertices)


@pytest.mark.parametrize("bad", [7, 8.5, -1])
def test_bad_vertex_counts_are_refused(bad: float) -> None:
    with pytest.raises(ValueError, match="max_vertices must be a whole number >= 8"):
        simplify_hull(trimesh.creation.box((0.1, 0.1, 0.1)), bad)  # type: ignore[arg-type]


def test_margins_keep_the_cut_faces_of_simplified_parts_inner() -> None:
    """A slab cut in two along x = 0, one half shrunk by 0.3 mm (as a simplified part falls
    short of its neighbour's cut face): without margins the other half's cut face, 1 cm deep in
    the slab, counts as outer surface; with the shrunk part's margin it does not."""
    slab = trimesh.creation.box((0.08, 0.04, 0.02))
    left = trimesh.creation.box((0.04, 0.04, 0.02))
    left.apply_translation((-0.02, 0.0, 0.0))
    right = trimesh.creation.box((0.04 - 6e-4, 0.04 - 6e-4, 0.02 - 6e-4))
    right.apply_translation((0.02, 0.0, 0.0))
    rng = np.random.default_rng(0)
    plain = compound_fit(slab, [left, right], samples=6000, rng=rng)
    assert plain.max > 0.008  # the exposed cut face, up to 1 cm from the slab's surface
    kept = compound_fit(slab, [left, right], samples=6000, rng=rng, margins=[0.0, 3.5e-4])
    assert kept.max < 4e-4  # only the shrink itself remains
