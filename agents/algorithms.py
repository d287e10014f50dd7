"""The reinforcement-learning algorithms: their action modes, their classes, and loading a trained
model, for training (:mod:`agents.train`) and for the policies that act with one
(:mod:`agents.policies`) alike, so that neither imports the other.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from sawyer_grasp_common.errors import InputError

#: The action modes each algorithm can learn.
ACTION_SPACES = {
    "ppo": ("select_residual", "select", "residual"),
    "sac": ("select_residual", "residual"),
    "maskable_ppo": ("select",),
}
#: The (algorithm, action mode) pairs the slot policy (``--policy-arch slots``) serves.
SLOT_ALGOS = (("ppo", "select_residual"), ("maskable_ppo", "select"))


def require_rl() -> None:
    """One clear line when stable-baselines3 (the ``rl`` extra) is not installed.

    Raises
    ------
    InputError
        Naming the extra and the CPU-torch step.
    """
    import importlib.util

    wanted = ("stable_baselines3", "sb3_contrib")
    missing = [m for m in wanted if importlib.util.find_spec(m) is None]
    if missing:
        raise InputError(
            f"training and trained policies need {' and '.join(missing)}: pip install "
            "'sawyer-grasp[rl]' (install torch's CPU build first to avoid a CUDA download: "
            "README, 'Install')"
        )


def algorithm(algo: str) -> Any:
    """The stable-baselines3 (or sb3-contrib) class of ``algo`` (a key of :data:`ACTION_SPACES`)."""
    require_rl()
    try:
        if algo == "maskable_ppo":
            from sb3_contrib import MaskablePPO

            return MaskablePPO
        from stable_baselines3 import PPO, SAC
    except ImportError:
        raise InputError(
            "training and trained policies need stable-baselines3 and sb3-contrib: pip install "
            "'sawyer-grasp[rl]' (install torch's CPU build first to avoid a CUDA download)"
        ) from None
    return {"ppo": PPO, "sac": SAC}[algo]


def run_record(model: str | Path) -> Path | None:
    """The run record (``config.json``) of a model file: beside it (a run's ``model.zip``), or
    in the run folder above a checkpoint (``RUN/checkpoints/rl_model_N_steps.zip``); None
    when there is none."""
    model = Path(model)
    for folder in (model.parent, model.parent.parent):
        if (folder / "config.json").is_file():
            return folder / "config.json"
        if model.parent.name != "checkpoints":
            break
    return None


def load_model(path: str | Path) -> Any:
    """A trained model from its run folder's ``model.zip`` or one of its checkpoints (the
    algorithm from the run's ``config.json``, :func:`run_record`, else tried in turn)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"model file not found: {path}")
    record = run_record(path)
    algos = list(ACTION_SPACES)
    if record is not None:
        algos = [json.loads(record.read_text())["config"]["algo"]]
    for algo in algos:
        cls = algorithm(algo)  # a missing stable-baselines3 is said as such, not as a bad file
        try:
            return cls.load(path, device="cpu")
        except (ValueError, KeyError, RuntimeError):
            continue
    raise InputError(f"{path}: not a model of {', '.join(algos)}")
