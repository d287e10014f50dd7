"""The success-model bench's pose-error features, on a pose error worked out by hand."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pyarrow as pa

BENCH = Path(__file__).resolve().parents[2] / "bench" / "bench_success_model.py"


def _bench():
    spec = importlib.util.spec_from_file_location("bench_success_model", BENCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _rows(planned: np.ndarray, believed: np.ndarray, true: np.ndarray) -> pa.Table:
    poses = {"T_obj_tip": planned, "T_world_tip": believed @ planned, "T_world_obj": true}
    return pa.table({k: [m.reshape(-1).tolist()] for k, m in poses.items()})


def test_an_object_1_cm_further_along_x_meets_a_turned_tip_1_cm_along_its_y() -> None:
    # The tip's x is the world's y and its y the world's -x; the object is 1 cm further along
    # world x than believed, so the tip lands 1 cm back along world x from where it was
    # planned on the object: +1 cm along the tip's own y.
    planned = np.eye(4)
    planned[:3, :3] = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    planned[:3, 3] = [0.02, 0.0, 0.05]
    believed = np.eye(4)
    believed[:3, 3] = [0.6, 0.1, 0.0]
    true = believed.copy()
    true[0, 3] += 0.01
    out = _bench().pose_error_features(_rows(planned, believed, true))
    np.testing.assert_allclose(out, [[0.0, 0.01, 0.0, 0.0, 0.0, 0.0]], atol=1e-12)


def test_a_yaw_error_is_a_rotation_about_the_tips_axis_that_is_world_z() -> None:
    # The tip points down (its z is the world's -z); a true yaw of +0.1 rad about the object's
    # origin (the tip planned right above it) turns the object under the tip by +0.1 about
    # world z, so the tip meets it turned by -0.1 about world z: +0.1 about its own z.
    planned = np.eye(4)
    planned[:3, :3] = np.diag([1.0, -1.0, -1.0])
    planned[:3, 3] = [0.0, 0.0, 0.05]
    c, s = np.cos(0.1), np.sin(0.1)
    true = np.eye(4)
    true[:2, :2] = [[c, -s], [s, c]]
    out = _bench().pose_error_features(_rows(planned, np.eye(4), true))
    np.testing.assert_allclose(out, [[0.0, 0.0, 0.0, 0.0, 0.0, 0.1]], atol=1e-12)


def test_rows_without_a_planned_pose_give_nan() -> None:
    planned = np.full((4, 4), np.nan)
    out = _bench().pose_error_features(_rows(planned, np.eye(4), np.eye(4)))
    assert np.isnan(out).all()
