"""Collision compounds: the decomposition's parts."""

from __future__ import annotations

import pytest


def test_decomposition_parts_without_volume_are_left_out() -> None:
    """CoACD returns slivers on some meshes (three points, or all in one plane: random_urdfs
    244 among them); their convex hull cannot be built and they cannot collide as solids."""
    import numpy as np
    import trimesh

    from sawyer_grasp_env.sim.collision_shape import part_hulls

    box = trimesh.creation.box((0.02, 0.02, 0.02))
    triangle = (np.array([[0, 0, 0], [0.01, 0, 0], [0, 0.01, 0]]), np.array([[0, 1, 2]]))
    flat = (
        np.array([[0, 0, 0], [0.01, 0, 0], [0, 0.01, 0], [0.01, 0.01, 0]]),
        np.array([[0, 1, 2], [1, 3, 2]]),
    )
    hulls = part_hulls([triangle, (box.vertices, box.faces), flat])
    assert len(hulls) == 1 and hulls[0].volume == pytest.approx(0.02**3)


def _spy_coacd(monkeypatch: pytest.MonkeyPatch) -> list[dict[str, object]]:
    """Record the keyword arguments of every CoACD run (the real CoACD still runs)."""
    import coacd

    calls: list[dict[str, object]] = []
    real = coacd.run_coacd

    def spy(mesh: object, **kwargs: object) -> object:
        calls.append(kwargs)
        return real(mesh, **kwargs)

    monkeypatch.setattr(coacd, "run_coacd", spy)
    return calls


def test_dense_meshes_are_remeshed_finer_and_the_others_as_before(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A mesh over ``dense_faces`` gets CoACD's manifold re-meshing at ``dense_resolution``
    (and its label says so); one at or under it is passed to CoACD with CoACD's own defaults."""
    import trimesh

    from sawyer_grasp_env.sim.collision_shape import _decompose
    from sawyer_grasp_env.sim.config import DecompositionConfig

    pytest.importorskip("coacd")
    calls = _spy_coacd(monkeypatch)
    # an L-shaped block is not its own hull, so the ladder runs CoACD
    a = trimesh.creation.box((0.04, 0.02, 0.02))
    a.apply_translation((0.0, -0.01, 0.0))
    b = trimesh.creation.box((0.02, 0.04, 0.02))
    b.apply_translation((-0.01, 0.0, 0.0))
    ell = trimesh.boolean.union([a, b], engine="manifold")
    fine = ell.subdivide().subdivide()
    cfg = DecompositionConfig(
        coacd_thresholds=(0.05,), dense_faces=len(fine.faces) - 1, dense_resolution=30
    )
    label, parts, _ = _decompose(fine, cfg, None)
    assert calls[-1]["preprocess_mode"] == "on" and calls[-1]["preprocess_resolution"] == 30
    assert label == "coacd threshold=0.05 remesh=30" and len(parts) >= 2
    label, _, _ = _decompose(ell, cfg, None)
    assert "preprocess_mode" not in calls[-1] and "preprocess_resolution" not in calls[-1]
    assert label == "coacd threshold=0.05"


def test_the_cache_key_names_what_builds_the_mesh() -> None:
    """The dense re-meshing's settings enter the key of a dense mesh only: the cache entries of
    the others (every random_urdfs object) stay valid when those settings change."""
    from dataclasses import replace

    import trimesh

    from sawyer_grasp_env.sim.collision_shape import _cache_key
    from sawyer_grasp_env.sim.config import DecompositionConfig

    coarse = trimesh.creation.icosphere(subdivisions=1)  # 80 faces
    dense = trimesh.creation.icosphere(subdivisions=3)  # 1,280 faces
    cfg = DecompositionConfig(dense_faces=500)
    finer = replace(cfg, dense_resolution=cfg.dense_resolution + 10)
    assert _cache_key(coarse, cfg) == _cache_key(coarse, finer)
    assert _cache_key(coarse, cfg) == _cache_key(coarse, replace(cfg, dense_faces=100))
    assert _cache_key(dense, cfg) != _cache_key(dense, finer)
    assert _cache_key(dense, cfg) != _cache_key(dense, replace(cfg, dense_faces=5_000))
    assert _cache_key(coarse, cfg) != _cache_key(coarse, replace(cfg, tolerance=0.002))
