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
