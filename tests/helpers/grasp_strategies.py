"""Random grasps and rigid transforms for the metric tests."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation


def random_grasps(
    rng: np.random.Generator, n: int, spread: float = 0.3
) -> tuple[np.ndarray, np.ndarray]:
    """Two-contact grasps roughly antipodal on a 3 cm ball, with noisy outward normals.

    Returns points, normals: (n, 2, 3). About half are in force closure for spread=0.3.
    """
    d = rng.standard_normal((n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    p1 = 0.03 * d + 0.01 * rng.standard_normal((n, 3))
    p2 = -0.03 * d + 0.01 * rng.standard_normal((n, 3))
    n1 = d + spread * rng.standard_normal((n, 3))
    n2 = -d + spread * rng.standard_normal((n, 3))
    return np.stack([p1, p2], 1), np.stack([n1, n2], 1)


def rigid(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A random rotation matrix and translation (metres)."""
    rng = np.random.default_rng(seed)
    return Rotation.random(random_state=seed).as_matrix(), 0.1 * rng.standard_normal(3)


seeds = st.integers(min_value=0, max_value=2**31 - 1)
