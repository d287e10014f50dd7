"""The learning-curve helper: a run folder's models in step order, and its picture."""

from __future__ import annotations

import json
from pathlib import Path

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
