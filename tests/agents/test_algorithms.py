"""Where a model file's run record is found: beside it, or above a checkpoint."""

from __future__ import annotations

import json
from pathlib import Path

from agents.algorithms import run_record
from agents.evaluate import model_env


def test_a_checkpoint_is_read_with_its_runs_record(tmp_path: Path) -> None:
    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    config = {"config": {"algo": "ppo", "action_mode": "residual", "pose_cue": "camera"}}
    (run / "config.json").write_text(json.dumps(config))
    checkpoint = run / "checkpoints" / "rl_model_2048_steps.zip"
    assert run_record(run / "model.zip") == run / "config.json"
    assert run_record(checkpoint) == run / "config.json"
    assert model_env(str(checkpoint)) == {"action_mode": "residual", "pose_cue": "camera"}
    loose = tmp_path / "elsewhere" / "model.zip"  # no record beside it nor a run above it
    loose.parent.mkdir()
    (tmp_path / "config.json").write_text(json.dumps(config))  # not its run: not taken
    assert run_record(loose) is None and model_env(str(loose)) == {}
    stray = tmp_path / "checkpoints" / "rl_model_1_steps.zip"  # a checkpoint of tmp_path
    stray.parent.mkdir()
    assert run_record(stray) == tmp_path / "config.json"
    (tmp_path / "checkpoints" / "config.json").write_text(json.dumps(config))
    assert run_record(stray) == tmp_path / "checkpoints" / "config.json"  # its own first
