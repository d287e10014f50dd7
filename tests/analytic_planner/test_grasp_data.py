"""The course grasp-data format: reading and validation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import meshes
from analytic_planner.grasp_data import load_grasp_data


def _write(path: Path, **arrays: np.ndarray) -> Path:
    np.savez(path, **arrays)
    return path


def test_reads_all_keys(tmp_path: Path) -> None:
    gv = np.random.default_rng(0).standard_normal((4, 2, 3))
    results = np.array([[1, 0, 1], [1, 1, 1], [0, 0, 0], [1, 0, 0]])
    data = load_grasp_data(
        _write(
            tmp_path / "g.npz",
            grasp_vertices=gv,
            normals=gv,
            tip_poses=np.tile(np.eye(4), (4, 1, 1)),
            results=results,
        )
    )
    np.testing.assert_allclose(data.widths, np.linalg.norm(gv[:, 1] - gv[:, 0], axis=1))
    np.testing.assert_allclose(data.success_rates, [2 / 3, 1, 0, 1 / 3])


@pytest.mark.parametrize(
    ("arrays", "match"),
    [
        ({"normals": np.zeros((2, 2, 3))}, "missing key 'grasp_vertices'"),
        ({"grasp_vertices": np.zeros((2, 3)), "normals": np.zeros((2, 3))}, r"\(n, 2, 3\)"),
        ({"grasp_vertices": np.zeros((2, 2, 3)), "normals": np.zeros((3, 2, 3))}, "normals must"),
        ({"grasp_vertices": np.full((1, 2, 3), np.nan), "normals": np.ones((1, 2, 3))}, "NaN"),
        (
            {
                "grasp_vertices": np.ones((1, 2, 3)),
                "normals": np.ones((1, 2, 3)),
                "results": np.array([[2]]),
            },
            "0/1",
        ),
        (
            {
                "grasp_vertices": np.ones((1, 2, 3)),
                "normals": np.ones((1, 2, 3)),
                "tip_poses": np.eye(4),
            },
            "tip_poses",
        ),
    ],
)
def test_bad_files_raise(arrays: dict[str, np.ndarray], match: str, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=match):
        load_grasp_data(_write(tmp_path / "g.npz", **arrays))


def test_not_an_archive(tmp_path: Path) -> None:
    path = tmp_path / "g.npz"
    path.write_text("hello")
    with pytest.raises(ValueError, match=r"not an \.npz archive"):
        load_grasp_data(path)
    with pytest.raises(ValueError, match="not found"):
        load_grasp_data(tmp_path / "missing.npz")


def test_the_pawns_sample_grasps_are_reproduced(tmp_path: Path) -> None:
    """``python -m analytic_planner.grasp_data`` writes the bundled file again, bit for bit."""
    import shutil

    from analytic_planner.grasp_data import main

    shutil.copy(meshes.bundled_path("pawn"), tmp_path / "pawn.obj")
    main(["--out", str(tmp_path)])
    fresh = np.load(tmp_path / "pawn_grasps.npz")
    shipped = np.load(meshes.bundled_path("pawn").parent / "pawn_grasps.npz")
    assert sorted(fresh.files) == sorted(shipped.files)
    for key in shipped.files:
        assert np.array_equal(fresh[key], shipped[key])
