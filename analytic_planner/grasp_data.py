"""The course grasp-data format (``<object>.npz``).

Keys: ``grasp_vertices`` (n, 2, 3) contact points and ``normals`` (n, 2, 3) OUTWARD normals in the
object frame (metres); optional ``tip_poses`` (n, 4, 4) gripper-tip poses in the object frame and
``results`` (n, t) 0/1 outcomes of t real trials per grasp.
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from analytic_planner._types import FloatArray


@dataclass(frozen=True)
class GraspData:
    """Grasps read from a course ``.npz`` file (shapes as in the module docstring)."""

    grasp_vertices: FloatArray
    normals: FloatArray
    tip_poses: FloatArray | None
    results: np.ndarray | None

    @property
    def widths(self) -> FloatArray:
        """(n,) float: distance between the two contacts, metres."""
        delta = self.grasp_vertices[:, 1] - self.grasp_vertices[:, 0]
        return np.asarray(np.linalg.norm(delta, axis=-1))

    @property
    def success_rates(self) -> FloatArray | None:
        """(n,) float: fraction of real trials that succeeded, or None without ``results``."""
        return None if self.results is None else np.asarray(self.results.mean(axis=1))


def load_grasp_data(path: str | Path) -> GraspData:
    """Read and validate a course grasp-data file.

    Raises
    ------
    ValueError
        Missing file, not an npz archive, missing keys, wrong shapes or non-finite values.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"grasp file not found: {path}")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: np.asarray(data[key]) for key in data.files}
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise ValueError(f"{path}: not a readable .npz grasp file ({exc})") from None
    for key in ("grasp_vertices", "normals"):
        if key not in arrays:
            raise ValueError(f"{path}: missing key {key!r}; found {sorted(arrays)}")
    gv = _float(arrays["grasp_vertices"], "grasp_vertices", path)
    n = gv.shape[0]
    if gv.shape != (n, 2, 3) or n == 0:
        raise ValueError(f"{path}: grasp_vertices must have shape (n, 2, 3), got {gv.shape}")
    normals = _float(arrays["normals"], "normals", path)
    if normals.shape != gv.shape:
        raise ValueError(f"{path}: normals must have shape {gv.shape}, got {normals.shape}")
    tips = arrays.get("tip_poses")
    if tips is not None:
        tips = _float(tips, "tip_poses", path)
        if tips.shape != (n, 4, 4):
            raise ValueError(f"{path}: tip_poses must have shape ({n}, 4, 4), got {tips.shape}")
    results = arrays.get("results")
    if results is not None:
        if results.ndim != 2 or results.shape[0] != n or not np.isin(results, (0, 1)).all():
            raise ValueError(f"{path}: results must be ({n}, t) of 0/1, got shape {results.shape}")
        results = results.astype(np.int64)
    return GraspData(gv, normals, tips, results)


def _float(array: np.ndarray, key: str, path: Path) -> FloatArray:
    try:
        out = np.asarray(array, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{path}: {key} must be numeric, got dtype {array.dtype}") from None
    if not np.all(np.isfinite(out)):
        raise ValueError(f"{path}: {key} contains NaN or inf")
    return out
