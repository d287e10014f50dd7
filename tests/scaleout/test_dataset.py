"""sawyer-grasp dataset: the same rows whatever the backend and worker count, resumable, and
no row lost or doubled when a worker is killed mid-run."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sawyer_grasp_common.parallel import Backend, run_tasks
from scaleout.jobs import ROW_VERSION, row_schema, scene_rows, scene_seed
from scaleout.shards import ShardStore, read_dataset, shard_notes

pytestmark = pytest.mark.slow
ARGS = ["--objects", "bundled", "--grasps-per-object", "2", "--trials", "2", "--seed", "3"]


def _cli(out: Path, *extra: str) -> subprocess.Popen[str]:
    cmd = [sys.executable, "-m", "sawyer_grasp_cli", "dataset", *ARGS, "--out", str(out), *extra]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _run(out: Path, *extra: str) -> str:
    proc = _cli(out, *extra)
    stdout, stderr = proc.communicate(timeout=600)
    assert proc.returncode == 0, stderr
    return stdout


def _rows(folder: Path) -> list[tuple[object, ...]]:
    """Every row as a tuple, NaN replaced by a marker so that equal datasets compare equal."""
    table = read_dataset(folder)
    columns = [table[n].to_pylist() for n in table.schema.names]
    clean = [
        ["nan" if isinstance(v, float) and math.isnan(v) else v for v in col] for col in columns
    ]
    return list(zip(*clean, strict=True))


@pytest.fixture(scope="module")
def reference_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("ref") / "ds"
    _run(out, "--workers", "1")
    return out


@pytest.fixture(scope="module")
def reference(reference_folder: Path) -> list[tuple[object, ...]]:
    return _rows(reference_folder)


def test_the_geometry_of_the_rows_is_the_pads_on_the_believed_pose(
    reference_folder: Path, tmp_path: Path
) -> None:
    """``read_grasps(geometry=True)``: each row's inputs end with pad_geometry of its candidate
    under the object pose its grasp was aimed with; rows without T_obj_tip are refused."""
    import shutil

    import numpy as np
    import pyarrow.parquet as pq

    from agents.predictor import read_grasps
    from analytic_planner.learned import GEOMETRY_MODEL_FEATURES, MODEL_FEATURES
    from analytic_planner.pad_geometry import pad_geometry
    from sawyer_grasp_common.errors import InputError
    from sawyer_grasp_env.candidates import load_object_mesh, object_files

    data = read_grasps([reference_folder], geometry=True)
    plain = read_grasps([reference_folder])
    assert data.names == GEOMETRY_MODEL_FEATURES and plain.names == MODEL_FEATURES
    assert np.array_equal(data.X[:, : len(MODEL_FEATURES)], plain.X)
    table = read_dataset(reference_folder)
    n = table.num_rows
    T_obj_tip = np.asarray(table["T_obj_tip"].to_pylist()).reshape(n, 4, 4)
    T_world_tip = np.asarray(table["T_world_tip"].to_pylist()).reshape(n, 4, 4)
    files = object_files("bundled")
    for k, o in enumerate(table["object_index"].to_pylist()):
        R = (T_world_tip[k] @ np.linalg.inv(T_obj_tip[k]))[:3, :3]
        g = pad_geometry(load_object_mesh(files[o]), T_obj_tip[k : k + 1], R)[0]
        assert np.allclose(data.X[k, len(MODEL_FEATURES) :], g, atol=1e-9)
    old = tmp_path / "v1"
    shutil.copytree(reference_folder, old)
    for shard in old.glob("shard-*.parquet"):
        pq.write_table(pq.read_table(shard).drop_columns(["T_obj_tip"]), shard)
    with pytest.raises(InputError, match=r"do not carry T_obj_tip \(row version 1\)"):
        read_grasps([old], geometry=True)


def test_rows_one_per_scene_and_offered_grasp(reference: list[tuple[object, ...]]) -> None:
    names = row_schema().names
    keys = [
        (r[names.index("object")], r[names.index("trial")], r[names.index("slot")])
        for r in reference
    ]
    assert len(keys) == len(set(keys)) == 3 * 2 * 2  # bundled objects x trials x grasps
    seeds = {r[names.index("seed")] for r in reference}
    assert seeds == {scene_seed(3, i, t) for i in range(3) for t in range(2)}


def test_each_row_carries_its_candidate_in_the_object_frame(
    reference: list[tuple[object, ...]],
) -> None:
    """T_world_tip = T_believed @ T_obj_tip, with one believed object pose per scene, off the
    true pose by no more than a calibration error (the env's noise: millimetres, degrees)."""
    import numpy as np

    names = row_schema().names
    col = {n: [r[names.index(n)] for r in reference] for n in names}
    T_tip = np.asarray(col["T_world_tip"]).reshape(-1, 4, 4)
    T_obj_tip = np.asarray(col["T_obj_tip"]).reshape(-1, 4, 4)
    T_true = np.asarray(col["T_world_obj"]).reshape(-1, 4, 4)
    believed = T_tip @ np.linalg.inv(T_obj_tip)
    scenes = list(zip(col["object"], col["trial"], strict=True))
    for scene in set(scenes):
        mine = [i for i, s in enumerate(scenes) if s == scene]
        assert np.allclose(believed[mine], believed[mine[0]], atol=1e-9)
    R = believed[:, :3, :3]
    assert np.allclose(R @ R.transpose(0, 2, 1), np.eye(3), atol=1e-9)
    assert np.abs(believed[:, :3, 3] - T_true[:, :3, 3]).max() < 0.03
    assert np.abs(believed[:, :3, 3] - T_true[:, :3, 3]).max() > 0  # the error is there


def test_two_local_workers_give_the_same_rows(
    tmp_path: Path, reference: list[tuple[object, ...]]
) -> None:
    _run(tmp_path / "ds", "--workers", "2")
    assert _rows(tmp_path / "ds") == reference


@pytest.mark.xdist_group("ray")  # one local Ray cluster at a time: conftest.py
def test_ray_gives_the_same_rows(tmp_path: Path, reference: list[tuple[object, ...]]) -> None:
    pytest.importorskip("ray")
    _run(tmp_path / "ds", "--backend", "ray", "--workers", "2")
    assert _rows(tmp_path / "ds") == reference


def test_rerun_writes_only_missing_shards(
    tmp_path: Path, reference: list[tuple[object, ...]]
) -> None:
    """A re-run writes only the missing shard; the summary counts every row of the folder, its
    successes and failure kinds as the rows say, and adds up both runs' wall time."""
    import json
    from collections import Counter

    out = tmp_path / "ds"
    _run(out, "--workers", "1")
    first = json.loads((out / "summary.json").read_text())
    (out / "shard-00001.parquet").unlink()
    assert "2 shards already there, 1 written" in _run(out, "--workers", "1")
    assert _rows(out) == reference
    summary = json.loads((out / "summary.json").read_text())
    names = row_schema().names
    success = [r[names.index("success")] for r in reference]
    kinds = Counter(r[names.index("failure")] for r in reference if r[names.index("failure")])
    assert summary["rows"] == len(reference) and summary["shards"] == summary["tasks"] == 3
    assert summary["success_rate"] == sum(success) / len(success)
    assert summary["failures"] == dict(kinds) and summary["objects_with_rows"] == 3
    assert summary["runs"] == 2 and summary["wall_seconds"] > first["wall_seconds"] > 0


def test_other_settings_are_refused_not_mixed(tmp_path: Path) -> None:
    out = tmp_path / "ds"
    ShardStore(out, {"objects": "bundled", "trials": 2}, row_schema())
    proc = _cli(out, "--workers", "1")
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 2
    assert "other settings" in stderr and "Traceback" not in stderr


def test_the_physics_profile_is_part_of_the_settings(
    tmp_path: Path, reference: list[tuple[object, ...]]
) -> None:
    """--profile reference is recorded in the manifest, gives the default (fast) run's rows for
    the same scenes and offers (only outcomes may differ), and a fast re-run into its folder
    is refused rather than mixed."""
    import json

    out = tmp_path / "ds"
    _run(out, "--workers", "1", "--profile", "reference")
    assert json.loads((out / "manifest.json").read_text())["profile"] == "reference"
    names = row_schema().names
    scene = [names.index(n) for n in ("object", "trial", "slot", "candidate", "T_world_tip")]
    assert [[r[i] for i in scene] for r in _rows(out)] == [[r[i] for i in scene] for r in reference]
    proc = _cli(out, "--workers", "1", "--profile", "fast")
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 2
    assert "other settings" in stderr and "Traceback" not in stderr


def test_fitted_physics_are_part_of_the_settings(
    tmp_path: Path, reference: list[tuple[object, ...]]
) -> None:
    """--params runs the scenes with a calibration's physics: with a fitted friction of 0.04
    (2 x 0.04 x 20 N of friction against the 2.5 N weight) the same scenes and offers lift
    nothing; the fit's sha256 is in the manifest, and a run without it is refused there."""
    import json

    from sawyer_grasp_env.calibrate.params import SimParams, save_sim_params

    fit = tmp_path / "sim-params.yaml"
    save_sim_params(SimParams({"friction": 0.04}, {"friction": (0.03, 0.05)}), fit)
    out = tmp_path / "ds"
    _run(out, "--workers", "1", "--params", str(fit))
    assert len(json.loads((out / "manifest.json").read_text())["sim_params_sha256"]) == 64
    names = row_schema().names
    scene = [names.index(n) for n in ("object", "trial", "slot", "candidate")]
    rows = _rows(out)
    assert [[r[i] for i in scene] for r in rows] == [[r[i] for i in scene] for r in reference]
    lifted = names.index("lifted")
    assert not any(r[lifted] for r in rows) and any(r[lifted] for r in reference)
    proc = _cli(out, "--workers", "1")
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 2 and "other settings" in stderr


def _children(pid: int) -> list[int]:
    """Processes whose parent is ``pid`` (from /proc)."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(entry.name))
    return out


def _descendants(pid: int) -> list[int]:
    """Processes below ``pid``: its children, theirs, and so on."""
    found, frontier = [], [pid]
    while frontier:
        frontier = [c for p in frontier for c in _children(p)]
        found.extend(frontier)
    return found


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


def _kill_when_found(proc: subprocess.Popen[str], find: object, timeout: float = 300) -> int:
    """SIGKILL the first process ``find()`` returns while ``proc`` runs; its pid."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        pids = find()  # type: ignore[operator]
        if pids:
            os.kill(pids[0], signal.SIGKILL)
            return int(pids[0])
        time.sleep(0.05)
    raise AssertionError("no worker was seen running")


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="finds workers through /proc")
def test_killed_local_worker_loses_only_its_task(
    tmp_path: Path, reference: list[tuple[object, ...]]
) -> None:
    proc = _cli(tmp_path / "ds", "--workers", "2")

    def pool_workers() -> list[int]:  # children of the forkserver, itself a child of the CLI
        servers = [p for p in _children(proc.pid) if "forkserver" in _cmdline(p)]
        return [w for s in servers for w in _children(s)]

    _kill_when_found(proc, pool_workers)
    _, stderr = proc.communicate(timeout=600)
    assert proc.returncode == 0, stderr
    assert _rows(tmp_path / "ds") == reference


@pytest.mark.xdist_group("ray")  # one local Ray cluster at a time: conftest.py
@pytest.mark.skipif(not Path("/proc").is_dir(), reason="finds workers through /proc")
def test_killed_ray_worker_is_retried(tmp_path: Path, reference: list[tuple[object, ...]]) -> None:
    pytest.importorskip("ray")
    proc = _cli(tmp_path / "ds", "--backend", "ray", "--workers", "2")

    def busy_ray_workers() -> list[int]:  # Ray titles a worker by the task it runs
        # this CLI's own (its raylet's children): not another Ray run's on the same machine
        return [p for p in _descendants(proc.pid) if _cmdline(p).startswith("ray::scene_rows")]

    _kill_when_found(proc, busy_ray_workers)
    _, stderr = proc.communicate(timeout=600)
    assert proc.returncode == 0, stderr
    assert _rows(tmp_path / "ds") == reference


def test_empty_object_set_member_gets_an_empty_shard_with_its_reason(tmp_path: Path) -> None:
    store = ShardStore(tmp_path / "ds", {"v": ROW_VERSION}, row_schema())
    store.write(0, {}, note="too large for the gripper")
    assert store.done(0) and not store.done(1)
    assert read_dataset(tmp_path / "ds").num_rows == 0
    assert shard_notes(tmp_path / "ds") == {0: "too large for the gripper"}


def test_scene_rows_of_one_object_match_the_cli_rows(reference: list[tuple[object, ...]]) -> None:
    columns, note = scene_rows("bundled", 2, 2, 2, 3, False)
    assert note == ""
    names = row_schema().names
    cube = [r for r in reference if r[names.index("object_index")] == 2]
    assert [r[names.index("success")] for r in cube] == columns["success"]
    assert [r[names.index("candidate")] for r in cube] == columns["candidate"]


def test_run_tasks_yields_every_index_once_in_any_backend() -> None:
    tasks = [(i,) for i in range(7)]
    for backend in (Backend("local", 1), Backend("local", 2)):
        got = dict(run_tasks(abs, [(-i,) for (i,) in tasks], backend))
        assert got == {i: i for i in range(7)}


def test_episode_rows_agree_with_evaluate_on_the_same_episodes() -> None:
    """Slot 0 is what analytic top-1 (the env's ranking) executes, and some slot succeeding is
    what the oracle finds: the dataset's outcomes are the env's outcomes."""
    from agents.evaluate import evaluate
    from scaleout.jobs import episode_rows

    columns, _ = episode_rows("bundled", 0, 6, 8, 3, False)
    by_episode: dict[int, list[bool]] = {}
    for trial, success in zip(columns["trial"], columns["success"], strict=True):
        by_episode.setdefault(trial, []).append(success)
    top = evaluate("analytic:robust_force_closure", "bundled", 6, seed=3).success
    oracle = evaluate("oracle", "bundled", 6, seed=3).success
    assert [by_episode[i][0] for i in range(6)] == top
    assert [any(by_episode[i]) for i in range(6)] == oracle


def test_rows_aimed_by_the_camera_are_what_corrected_policies_execute() -> None:
    """``--pose-cue camera``: the same scenes as without it, each candidate tried with the
    residual a ``corrected:`` policy acts with, and that residual stored beside the row."""
    import numpy as np

    from agents.policies import corrected_policy
    from sawyer_grasp_env.config import EnvConfig
    from sawyer_grasp_env.env import SawyerGraspEnv
    from scaleout.jobs import episode_rows

    episodes, seed = 3, 3
    aimed, _ = episode_rows("bundled", 0, episodes, 8, seed, False, pose_cue="camera")
    plain, _ = episode_rows("bundled", 0, episodes, 8, seed, False)
    assert set(aimed) == set(row_schema("camera").names) == set(plain) | {"residual"}
    for name in ("object", "seed", "slot", "T_world_tip", "T_world_obj", "features"):
        assert aimed[name] == plain[name]
    # the aim moves the grasps: the slip checks below have teeth
    assert not np.array_equal(aimed["slip"], plain["slip"], equal_nan=True)

    act = corrected_policy("robust_force_closure")
    env = SawyerGraspEnv(EnvConfig(objects="bundled", pose_cue="camera", eager_check_limit=0))
    try:
        for i in range(episodes):
            obs, _ = env.reset(seed=seed + i)
            rows = [j for j, t in enumerate(aimed["trial"]) if t == i]
            assert len(rows) == len(env.offered) > 0
            aims = np.clip(env.camera_residuals, -1.0, 1.0).astype(np.float32)
            assert [aimed["residual"][j] for j in rows] == aims.astype(float).tolist()
            # what the policy executes, as step() decodes its action
            k, residual = env.codec.decode(act(env, obs, np.random.default_rng(0)))
            assert np.any(residual != 0.0)
            outcome = env.simulate_candidate(k, residual)
            row = rows[k]
            assert aimed["residual"][row] == residual.tolist()
            assert aimed["success"][row] == env.is_success(outcome)
            assert aimed["slip"][row] == outcome.slip or (
                math.isnan(outcome.slip) and math.isnan(aimed["slip"][row])
            )
    finally:
        env.close()


def test_one_candidate_round_is_recorded_and_the_bundled_rows_do_not_change(
    tmp_path: Path, reference: list[tuple[object, ...]]
) -> None:
    """The bundled objects' first round already gives every likely resting pose 16 offerable
    candidates, so --candidate-rounds 1 gives the default run's rows exactly. One round is not
    recorded (the datasets made before the refill rounds record none), and a re-run with the
    default rounds into that folder is refused rather than mixed."""
    import json

    out = tmp_path / "ds"
    _run(out, "--workers", "1", "--candidate-rounds", "1")
    assert "candidate_rounds" not in json.loads((out / "manifest.json").read_text())
    assert _rows(out) == reference
    proc = _cli(out, "--workers", "1")
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 2
    assert "other settings (candidate_rounds differ)" in stderr and "Traceback" not in stderr
