"""The committed dataset of random_urdfs:train (``datasets/``) and its seeded sample for tests
(``tests/data/dataset-sample``): its summary adds up, its rows are consistent, and the meshes
they were made on still load as the same meshes."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from scaleout.shards import read_dataset

ROOT = Path(__file__).resolve().parents[2]
FULL = ROOT / "datasets" / "random_urdfs-train"
SAMPLE = ROOT / "tests" / "data" / "dataset-sample"


def test_the_summary_is_the_shards() -> None:
    table = read_dataset(FULL)
    summary = json.loads((FULL / "summary.json").read_text())
    success = np.asarray(table["success"].to_numpy(), dtype=bool)
    assert summary["rows"] == table.num_rows
    assert summary["success_rate"] == pytest.approx(success.mean())
    assert summary["objects_with_rows"] == len(set(table["object"].to_pylist()))
    failures = table["failure"].to_pylist()
    assert summary["failures"] == {k: failures.count(k) for k in set(failures) if k is not None}
    manifest = json.loads((FULL / "manifest.json").read_text())
    assert summary["shards"] == summary["tasks"] == manifest["objects_count"]


def test_the_sample_is_shards_of_the_full_dataset() -> None:
    assert json.loads((SAMPLE / "manifest.json").read_text()) == json.loads(
        (FULL / "manifest.json").read_text()
    )
    shards = sorted(SAMPLE.glob("shard-*.parquet"))
    assert len(shards) >= 5
    for shard in shards:
        assert shard.read_bytes() == (FULL / shard.name).read_bytes()


def test_the_sample_rows_are_consistent_and_their_meshes_load_the_same() -> None:
    """One rigid believed object pose per scene, within a calibration error of the true pose,
    and every object's mesh file loads to the mesh its rows were made on."""
    from sawyer_grasp_env.candidates import load_object_mesh, object_files
    from sawyer_grasp_env.sim.collision_shape import mesh_digest

    table = read_dataset(SAMPLE)
    n = table.num_rows
    T_tip = np.asarray(table["T_world_tip"].to_pylist()).reshape(n, 4, 4)
    T_obj_tip = np.asarray(table["T_obj_tip"].to_pylist()).reshape(n, 4, 4)
    T_true = np.asarray(table["T_world_obj"].to_pylist()).reshape(n, 4, 4)
    believed = T_tip @ np.linalg.inv(T_obj_tip)
    objects = table["object_index"].to_pylist()
    scenes = list(zip(objects, table["trial"].to_pylist(), strict=True))
    for scene in set(scenes):
        mine = [i for i, s in enumerate(scenes) if s == scene]
        assert np.allclose(believed[mine], believed[mine[0]], atol=1e-9)
    assert np.abs(believed[:, :3, 3] - T_true[:, :3, 3]).max() < 0.03
    files = object_files("random_urdfs:train")
    hashes = table["mesh_hash"].to_pylist()
    for o in sorted(set(objects)):
        assert mesh_digest(load_object_mesh(files[o])) == hashes[objects.index(o)]


def test_a_model_with_geometry_trains_on_the_sample() -> None:
    from agents.predictor import FitConfig, fit_model, read_grasps
    from analytic_planner.learned import GEOMETRY_MODEL_FEATURES

    data = read_grasps([SAMPLE], geometry=True)
    assert data.names == GEOMETRY_MODEL_FEATURES and np.isfinite(data.X).all()
    model = fit_model(data, FitConfig(hidden=(8,), epochs=50, seed=0), {})
    p = model.predict(data.X)
    assert p.shape == data.y.shape and np.all((p > 0) & (p < 1))


TEST300 = ROOT / "datasets" / "random_urdfs-test300"


@pytest.mark.parametrize(
    "folder",
    [
        TEST300,
        ROOT / "datasets" / "random_urdfs-test300-camera",
        ROOT / "datasets" / "random_urdfs-test100-camera",
        ROOT / "datasets" / "random_urdfs-test100-camera-k32",
        ROOT / "datasets" / "random_urdfs-test300-rounds10",
        ROOT / "datasets" / "random_urdfs-test300-rounds10-camera",
    ],
)
def test_each_episode_datasets_summary_is_its_shards(folder: Path) -> None:
    table = read_dataset(folder)
    summary = json.loads((folder / "summary.json").read_text())
    manifest = json.loads((folder / "manifest.json").read_text())
    assert summary["rows"] == table.num_rows
    assert summary["success_rate"] == pytest.approx(np.mean(table["success"].to_numpy()))
    assert summary["shards"] == -(-manifest["episodes"] // 10)
    assert ("residual" in table.schema.names) == (manifest.get("pose_cue") == "camera")


@pytest.mark.parametrize("name", ["random_urdfs-test300", "random_urdfs-test300-rounds10"])
def test_the_aimed_episodes_are_the_same_scenes_and_offers(name: str) -> None:
    """The camera's aim changes how each candidate is tried, not which scenes or candidates."""
    plain = read_dataset(ROOT / "datasets" / name)
    aimed = read_dataset(ROOT / "datasets" / f"{name}-camera")
    for name in ("object", "trial", "seed", "slot", "candidate", "T_world_tip", "T_world_obj"):
        assert plain[name].to_pylist() == aimed[name].to_pylist()
    assert aimed["success"].to_numpy().mean() > plain["success"].to_numpy().mean()


def test_a_wider_offer_begins_with_the_narrower_one() -> None:
    """The env offers the first top_k candidates that pass, in ranking order: the rows of the
    32-slot episodes' first 8 slots are the 8-slot episodes' rows, outcomes included."""
    k8 = read_dataset(ROOT / "datasets" / "random_urdfs-test100-camera")
    k32 = read_dataset(ROOT / "datasets" / "random_urdfs-test100-camera-k32")
    first = np.asarray(k32["slot"].to_numpy()) < 8
    for name in ("trial", "slot", "candidate", "T_world_tip", "success", "slip", "residual"):
        wide = [v for v, keep in zip(k32[name].to_pylist(), first, strict=True) if keep]
        narrow = k8[name].to_pylist()
        assert len(wide) == len(narrow)
        assert all(a == b or (a != a and b != b) for a, b in zip(wide, narrow, strict=True))


def test_refill_rounds_keep_the_first_round_and_every_offer() -> None:
    """The 300 episodes with one round of contact pairs per object and with the refill
    rounds: where an episode draws the same object (two objects with no collision-free
    candidate in one round join the set with the refills, which moves 9 draws), it rests the
    same way and offers something again; and a candidate index names the same grasp in both,
    the one-round table being the start of the refilled one."""
    once = read_dataset(TEST300)
    refilled = read_dataset(ROOT / "datasets" / "random_urdfs-test300-rounds10")
    manifest = json.loads(
        (ROOT / "datasets/random_urdfs-test300-rounds10/manifest.json").read_text()
    )
    assert manifest["candidate_rounds"] == 10
    assert "candidate_rounds" not in json.loads((TEST300 / "manifest.json").read_text())

    def episodes(t: Any) -> dict[int, tuple[str, list[float]]]:
        cols = (t["trial"].to_pylist(), t["object"].to_pylist(), t["T_world_obj"].to_pylist())
        return {e: (o, T) for e, o, T in zip(*cols, strict=True)}

    def grasps(t: Any) -> dict[tuple[str, int], list[float]]:
        cols = (t["object"].to_pylist(), t["candidate"].to_pylist(), t["T_obj_tip"].to_pylist())
        return {(o, c): T for o, c, T in zip(*cols, strict=True)}

    a, b = episodes(once), episodes(refilled)
    same = [e for e in a if e in b and a[e][0] == b[e][0]]
    moved = [e for e in a if e not in b]
    assert len(same) >= 230 and len(same) + len(moved) == len(a)
    assert all(np.allclose(a[e][1], b[e][1]) for e in same)
    ga, gb = grasps(once), grasps(refilled)
    shared = set(ga) & set(gb)
    assert len(shared) > 100
    assert all(np.allclose(ga[k], gb[k]) for k in shared)
    assert len(b) > len(a) + 20  # the refills' purpose: episodes that offered nothing do
