"""The learning-curve helper: a run folder's models in step order, and its picture."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from agents.evaluate import Evaluation
from agents.learning_curve import draw, run_models


def test_models_of_a_run_in_step_order(tmp_path: Path) -> None:
    (tmp_path / "checkpoints").mkdir()
    for name in ("rl_model_4096_steps.zip", "rl_model_512_steps.zip", "notes.txt"):
        (tmp_path / "checkpoints" / name).write_text("x")
    (tmp_path / "warm_start.zip").write_text("x")
    (tmp_path / "model.zip").write_text("x")
    record = {"config": {}, "hyperparameters": {"n_timesteps": 8192}}
    (tmp_path / "config.json").write_text(json.dumps(record))
    steps = [s for s, _ in run_models(tmp_path)]
    assert steps == [0, 512, 4096, 8192]
    assert run_models(tmp_path)[-1][1].name == "model.zip"
    assert [s for s, _ in run_models(tmp_path, every=2048)] == [0, 4096, 8192]
    (tmp_path / "model.zip").unlink()  # a first sitting still going on
    assert [s for s, _ in run_models(tmp_path)] == [0, 512, 4096]


def test_the_curve_is_drawn(tmp_path: Path) -> None:
    def ev(successes: list[bool]) -> Evaluation:
        return Evaluation("p", "bundled", 0, successes, ["cube"] * len(successes))

    data = {
        "runs": {
            "warm": [(0, ev([True, False])), (100, ev([True, True]))],
            "scratch": [(100, ev([False, False]))],
        },
        "baselines": {"oracle": ev([True, True])},
    }
    draw(data, "test", tmp_path / "c.png")
    assert (tmp_path / "c.png").read_bytes()[:4] == b"\x89PNG"


def test_a_resumed_runs_snapshots_are_thinned_off_the_grid(tmp_path: Path) -> None:
    """A run resumed at 18,654 steps checkpoints at 20,702, 22,750, ...: --every 4096 keeps
    snapshots at least 4,096 steps apart, and the final model."""
    (tmp_path / "checkpoints").mkdir()
    for steps in (4096, 8192, 12288, 16384, 20702, 22750, 24798, 26846):
        (tmp_path / "checkpoints" / f"rl_model_{steps}_steps.zip").write_text("x")
    (tmp_path / "model.zip").write_text("x")
    record = {"config": {}, "hyperparameters": {"n_timesteps": 27000}}
    (tmp_path / "config.json").write_text(json.dumps(record))
    kept = [s for s, _ in run_models(tmp_path, every=4096)]
    assert kept == [4096, 8192, 12288, 16384, 20702, 24798, 27000]


def test_measured_snapshots_are_read_back_not_measured_again(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The second curve of a run reads its snapshots from RUN/curve.json; a new model file,
    other episodes or --fresh measure again; a torn file is measured over, not a crash."""
    from agents import learning_curve
    from sawyer_grasp_common.parallel import Backend

    measured: list[tuple[str, int]] = []

    def fake_evaluate(policy: str, objects: str, episodes: int, seed: int, **kw: object):  # type: ignore[no-untyped-def]
        measured.append((Path(policy).read_text(), episodes))
        outcome = [k % 3 == 0 for k in range(episodes)]
        return Evaluation(policy, objects, seed, outcome, ["cube"] * episodes)

    monkeypatch.setattr(learning_curve, "evaluate", fake_evaluate)
    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    (run / "checkpoints" / "rl_model_64_steps.zip").write_text("a")
    (run / "model.zip").write_text("b")
    record = {"config": {}, "hyperparameters": {"n_timesteps": 128}}
    (run / "config.json").write_text(json.dumps(record))

    def points(episodes: int = 6, fresh: bool = False) -> list[tuple[int, list[bool]]]:
        got = learning_curve.run_points(
            run, "bundled", episodes, 0, Backend("local", 1), None, fresh
        )
        return [(s, list(r.success)) for s, r in got]

    first = points()
    pattern = [True, False, False] * 2
    assert measured == [("a", 6), ("b", 6)] and first == [(64, pattern), (128, pattern)]
    assert points() == first and len(measured) == 2  # read back
    (run / "model.zip").write_text("c")  # the next sitting's final model
    assert points() == first and measured[2:] == [("c", 6)]
    points(episodes=3)
    assert measured[3:] == [("a", 3), ("c", 3)]
    points(fresh=True)
    assert measured[5:] == [("a", 6), ("c", 6)]
    (run / "curve.json").write_text('{"points": ')  # torn
    points()
    assert measured[7:] == [("a", 6), ("c", 6)]
    points(episodes=3)  # lost with the torn file: measured again, beside the others
    assert measured[9:] == [("a", 3), ("c", 3)]
    cached = json.loads((run / "curve.json").read_text())["points"]
    assert sorted((p["steps"], p["episodes"]) for p in cached.values()) == [
        (64, 3),
        (64, 6),
        (128, 3),
        (128, 6),
    ]
