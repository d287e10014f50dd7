"""Row version 1 -> 2: each row's candidate pose in the object frame, checked against the rows."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sawyer_grasp_common.errors import InputError
from scaleout.jobs import row_schema
from scaleout.shards import ShardStore, read_dataset
from scaleout.upgrade import add_tip_poses


def _poses(rng: np.random.Generator, n: int) -> np.ndarray:
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = Rotation.random(n, random_state=rng).as_matrix()
    T[:, :3, 3] = rng.normal(scale=0.03, size=(n, 3))
    return T


def _v1_dataset(folder: Path, candidates: dict[int, np.ndarray], rng: np.random.Generator) -> dict:
    """Two objects x two scenes x three offered candidates, written with the version-1 columns
    (today's schema without T_obj_tip), as the dataset command of row version 1 wrote them."""
    import pyarrow as pa

    v2 = row_schema()
    v1 = pa.schema([f for f in v2 if f.name != "T_obj_tip"])
    store = ShardStore(folder, {"objects": "test", "row_version": 1}, v1)
    expected = {}
    for o, cands in candidates.items():
        cols: dict[str, list] = {n: [] for n in v1.names}
        for trial in range(2):
            T_world_obj = _poses(rng, 1)[0]
            for slot, index in enumerate(rng.choice(len(cands), 3, replace=False)):
                row = {n: None for n in v1.names}
                row.update(
                    object=f"o{o}",
                    object_index=o,
                    mesh_hash="h",
                    trial=trial,
                    seed=trial,
                    slot=slot,
                    candidate=int(index),
                    features=[0.0] * v1.field("features").type.list_size,
                    extents=[0.1, 0.1, 0.1],
                    success=bool(slot % 2),
                    lifted=True,
                    T_world_obj=T_world_obj.ravel().tolist(),
                    T_world_tip=(T_world_obj @ cands[index]).ravel().tolist(),
                )
                for n in v1.names:
                    cols[n].append(row[n])
                expected[(o, trial, slot)] = cands[index]
        store.write(o, cols, note=f"object {o}")
    return expected


def test_the_upgrade_adds_each_rows_candidate_and_the_version(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    candidates = {0: _poses(rng, 6), 1: _poses(rng, 5)}
    expected = _v1_dataset(tmp_path, candidates, rng)
    assert add_tip_poses(tmp_path, candidates.__getitem__) == 2
    table = read_dataset(tmp_path)
    assert table.schema.names == row_schema().names
    T = np.asarray(table["T_obj_tip"].to_pylist()).reshape(-1, 4, 4)
    cols = [table[n].to_pylist() for n in ("object_index", "trial", "slot")]
    keys = zip(*cols, strict=True)
    for k, key in enumerate(keys):
        assert np.array_equal(T[k], expected[key])
    assert json.loads((tmp_path / "manifest.json").read_text())["row_version"] == 2
    from scaleout.shards import shard_notes

    assert shard_notes(tmp_path) == {0: "object 0", 1: "object 1"}
    with pytest.raises(InputError, match="expected a dataset of row version 1, got 2"):
        add_tip_poses(tmp_path, candidates.__getitem__)


def test_candidates_of_another_code_are_refused_and_the_manifest_kept(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    candidates = {0: _poses(rng, 6), 1: _poses(rng, 6)}
    _v1_dataset(tmp_path, candidates, rng)
    swapped = {0: candidates[1], 1: candidates[0]}  # the right count, the wrong poses
    with pytest.raises(InputError, match="at more than one object pose"):
        add_tip_poses(tmp_path, swapped.__getitem__)
    with pytest.raises(InputError, match="name candidate 5, the poses given have 3"):
        add_tip_poses(tmp_path, lambda o: candidates[o][:3])
    assert json.loads((tmp_path / "manifest.json").read_text())["row_version"] == 1


def test_an_object_whose_candidates_are_not_known_gets_nan_poses(tmp_path: Path) -> None:
    rng = np.random.default_rng(2)
    candidates = {0: _poses(rng, 6), 1: _poses(rng, 6)}
    expected = _v1_dataset(tmp_path, candidates, rng)
    assert add_tip_poses(tmp_path, lambda o: candidates[0] if o == 0 else None) == 2
    table = read_dataset(tmp_path)
    T = np.asarray(table["T_obj_tip"].to_pylist(), dtype=float).reshape(-1, 4, 4)
    objects = np.asarray(table["object_index"].to_pylist())
    assert np.isnan(T[objects == 1]).all() and np.isfinite(T[objects == 0]).all()
    assert len(expected) == len(T)
