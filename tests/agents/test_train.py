"""Training: each algorithm for a few steps, reproducible with a seed, the run folder complete,
the model usable as a policy."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from agents.algorithms import load_model
from agents.evaluate import evaluate
from agents.train import TrainConfig, hyperparameters, train

TINY = {"objects": "bundled", "eval_objects": "bundled", "eval_episodes": 2, "n_envs": 1}


@pytest.mark.slow
@pytest.mark.parametrize(
    ("algo", "mode", "hp", "cue", "slot_model", "arch"),
    [
        (
            "ppo",
            "residual",
            {"n_steps": 32, "batch_size": 32, "n_epochs": 1},
            "camera",
            None,
            "mlp",
        ),
        ("sac", "select_residual", {"learning_starts": 16, "batch_size": 16}, "none", None, "mlp"),
        (
            "maskable_ppo",
            "select",
            {"n_steps": 32, "batch_size": 32, "n_epochs": 1},
            "none",
            "shipped",
            "slots",
        ),
        ("ppo", "select_residual", {"n_steps": 32, "batch_size": 32}, "camera", "shipped", "slots"),
    ],
)
def test_each_algorithm_trains_and_its_model_acts(
    algo: str,
    mode: str,
    hp: dict,  # type: ignore[type-arg]
    cue: str,
    slot_model: str | None,
    arch: str,
    tmp_path: Path,
) -> None:
    """... and acts in its own env: its action mode, and the pose cue and slot model it was
    trained with (a model trained with either reads a longer observation)."""
    cfg = TrainConfig(
        algo,
        mode,
        timesteps=32,
        eval_freq=32,
        overrides=hp,
        pose_cue=cue,
        slot_model=slot_model,
        policy_arch=arch,
        **TINY,  # type: ignore[arg-type]
    )
    path = train(cfg, tmp_path / "run")
    record = json.loads((tmp_path / "run" / "config.json").read_text())
    assert record["config"]["algo"] == algo and record["git_revision"]
    assert record["hyperparameters"]["n_timesteps"] == 32
    assert (tmp_path / "run" / "eval" / "evaluations.npz").is_file()
    assert any((tmp_path / "run" / "tb").iterdir())
    result = evaluate(str(path), "bundled", 2, seed=0)  # in the model's own action mode and cue
    assert len(result.success) == 2
    assert record["config"]["pose_cue"] == cue
    assert record["config"]["slot_model"] == slot_model
    if arch == "slots":  # trained with its head kept the identity: it acts as its scorer says
        from agents.slot_policy import SlotScorer

        policy = load_model(path).policy
        assert isinstance(policy.features_extractor, SlotScorer)
        head = policy.action_net.weight.detach().numpy()
        np.testing.assert_array_equal(head, np.eye(len(head)))
    # beside policies evaluated with the other cue setting, the model keeps its own env
    other = "none" if cue == "camera" else "camera"
    assert len(evaluate(str(path), "bundled", 1, seed=0, pose_cue=other).success) == 1
    expected = {"ppo": "PPO", "sac": "SAC", "maskable_ppo": "MaskablePPO"}[algo]
    assert type(load_model(path)).__name__ == expected


@pytest.mark.slow
def test_the_same_seed_trains_the_same_model(tmp_path: Path) -> None:
    """Two rollouts and updates each (the second rollout acts with the first update's policy)."""
    hp = {"n_steps": 16, "batch_size": 16, "n_epochs": 2}
    params = []
    for run in ("a", "b"):
        cfg = TrainConfig("ppo", "select", timesteps=32, eval_freq=10_000, overrides=hp, **TINY)  # type: ignore[arg-type]
        model = load_model(train(cfg, tmp_path / run))
        params.append(
            np.concatenate([p.detach().numpy().ravel() for p in model.policy.parameters()])
        )
    np.testing.assert_array_equal(params[0], params[1])


def test_hyperparameters_resolve_with_overrides() -> None:
    hp = hyperparameters(TrainConfig("ppo", "select", timesteps=500, overrides={"n_steps": 16}))
    assert hp["n_steps"] == 16 and hp["n_timesteps"] == 500 and hp["policy"] == "MlpPolicy"
    with pytest.raises(ValueError, match="sac takes action modes"):
        TrainConfig("sac", "select")


def _params(model: object) -> np.ndarray:
    return np.concatenate([p.detach().numpy().ravel() for p in model.policy.parameters()])  # type: ignore[attr-defined]


@pytest.mark.slow
def test_a_resumed_run_goes_on_from_its_steps_and_keeps_its_history(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Resuming continues the step count, the checkpoints, the held-out evaluations and the
    TensorBoard run; the same resume gives the same model; a run at its target is refused.
    Each segment records the commit its workers started with, not where HEAD is at its end."""
    import shutil

    import agents.train as train_module
    from agents.train import resume
    from sawyer_grasp_common.errors import InputError

    built = {"envs": False}  # a fake HEAD that moves once the workers exist
    real_envs = train_module._envs

    def envs(*args: object) -> object:
        built["envs"] = True
        return real_envs(*args)  # type: ignore[arg-type]

    monkeypatch.setattr(train_module, "_envs", envs)
    monkeypatch.setattr(train_module, "git_revision", lambda: "later" if built["envs"] else "first")

    hp = {"n_steps": 16, "batch_size": 16, "n_epochs": 1}
    cfg = TrainConfig(
        "ppo",
        "select",
        timesteps=32,
        eval_freq=32,
        checkpoint_freq=16,
        overrides=hp,
        **TINY,  # type: ignore[arg-type]
    )
    first = load_model(train(cfg, tmp_path / "run"))
    assert first.num_timesteps == 32
    built["envs"] = False
    shutil.copytree(tmp_path / "run", tmp_path / "again")
    models = [load_model(resume(tmp_path / r, 64)) for r in ("run", "again")]
    assert models[0].num_timesteps == 64
    np.testing.assert_array_equal(_params(models[0]), _params(models[1]))
    assert not np.array_equal(_params(models[0]), _params(first))  # it did learn on
    run = tmp_path / "run"
    steps = sorted(int(p.name.split("_")[2]) for p in (run / "checkpoints").glob("*.zip"))
    assert steps == [16, 32, 48, 64]
    with np.load(run / "eval" / "evaluations.npz") as data:
        assert list(data["timesteps"]) == [32, 64]  # the first segment's evaluation kept
    assert len(list((run / "tb").iterdir())) == 1  # one TensorBoard run, continued
    record = json.loads((run / "config.json").read_text())
    assert record["hyperparameters"]["n_timesteps"] == 64
    assert [(s["from_step"], s["to_step"]) for s in record["segments"]] == [(0, 32), (32, 64)]
    assert record["git_revision"] == "first"
    assert [s["git_revision"] for s in record["segments"]] == ["first", "first"]
    with pytest.raises(InputError, match="at 64 steps already"):
        resume(run, 64)


def test_the_furthest_snapshot_is_resumed_from(tmp_path: Path) -> None:
    """A segment stopped before its end leaves checkpoints beyond model.zip: the furthest one
    is taken; with none beyond, model.zip at its recorded steps."""
    from agents.train import latest_snapshot
    from sawyer_grasp_common.errors import InputError

    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    record = {"config": {}, "hyperparameters": {"n_timesteps": 64}}
    (run / "config.json").write_text(json.dumps(record))
    with pytest.raises(InputError, match=r"no model\.zip nor checkpoint"):
        latest_snapshot(run)
    (run / "model.zip").write_bytes(b"")
    for steps in (32, 64):
        (run / "checkpoints" / f"rl_model_{steps}_steps.zip").write_bytes(b"")
    assert latest_snapshot(run)[1] == 64
    (run / "checkpoints" / "rl_model_96_steps.zip").write_bytes(b"")
    assert latest_snapshot(run) == (run / "checkpoints" / "rl_model_96_steps.zip", 96)


@pytest.mark.slow
def test_a_sitting_stopped_by_sigterm_keeps_its_model_and_is_resumed(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A scheduler's SIGTERM mid-run: the model as its last update left it is saved and the
    sitting recorded as stopped, at the steps it reached; --resume goes on. The signal does
    not cut short what the process was doing when it came (raised there, in the middle of a
    worker's reply, it once left the close waiting forever): the step ends, then the run."""
    import os
    import signal

    from stable_baselines3.common.callbacks import BaseCallback

    import agents.train as training
    from agents.train import resume

    finished: list[int] = []

    class Stop(BaseCallback):  # type: ignore[misc]
        def _on_step(self) -> bool:
            if self.num_timesteps == 24:
                os.kill(os.getpid(), signal.SIGTERM)
                finished.append(self.num_timesteps)  # reached only if the signal let it be
            return True

    made = training._callbacks
    monkeypatch.setattr(training, "_callbacks", lambda *a: [*made(*a), Stop()])
    before = signal.getsignal(signal.SIGTERM)
    hp = {"n_steps": 16, "batch_size": 16, "n_epochs": 1}
    cfg = TrainConfig("ppo", "select", timesteps=64, eval_freq=1000, overrides=hp, **TINY)  # type: ignore[arg-type]
    stopped = load_model(train(cfg, tmp_path / "run"))
    assert finished == [24]
    assert stopped.num_timesteps == 24
    record = json.loads((tmp_path / "run" / "config.json").read_text())
    assert record["segments"][-1] | {"seconds": 0, "git_revision": ""} == {
        "from_step": 0,
        "to_step": 24,
        "stopped": True,
        "seconds": 0,
        "git_revision": "",
    }
    monkeypatch.setattr(training, "_callbacks", made)
    # PPO collects whole rollouts of 16: the sitting ends at the first at or beyond 48
    assert load_model(resume(tmp_path / "run", 48)).num_timesteps == 24 + 2 * 16
    assert signal.getsignal(signal.SIGTERM) == before  # the handler was put back
