"""Training stable-baselines3 policies on SawyerGrasp-v0.

Hyperparameters come from ``agents/hyperparams/<algo>.yml`` (rl-zoo's layout: a section per
env id, here ``SawyerGrasp-v0-<action mode>``), overridable with ``key=value`` pairs. Training
runs ``n_envs`` workers (SubprocVecEnv when more than one), logs to TensorBoard, saves
checkpoints, evaluates on held-out objects (EvalCallback, which reads ``info["is_success"]``),
and leaves in the run folder the final model, the resolved configuration and the git revision.
The same seed and configuration give the same model on CPU.

Run as ``sawyer-grasp train ...``.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from agents.algorithms import ACTION_SPACES, SLOT_ALGOS, algorithm, require_rl
from sawyer_grasp_common.errors import InputError

HYPERPARAMS = Path(__file__).resolve().parent / "hyperparams"


@dataclass(frozen=True)
class TrainConfig:
    """One training run.

    Attributes
    ----------
    algo : {"ppo", "sac", "maskable_ppo"}
    action_mode : {"select_residual", "select", "residual"}
    timesteps : int or None
        Environment steps (None: the hyperparameter file's ``n_timesteps``).
    n_envs : int or None
        Workers (None: the file's).
    seed : int
    objects, eval_objects : str
        Training and held-out object sets.
    eval_freq, eval_episodes : int
        Evaluate every ``eval_freq`` steps (per worker) on ``eval_episodes`` episodes.
    checkpoint_freq : int
        Save a checkpoint every this many steps (per worker).
    overrides : dict
        Hyperparameters replacing the file's.
    warm_start : str or None
        A success model (file or ``shipped``), or ``corrected:METRIC`` (with the camera's pose
        cue), to behaviour-clone before RL (:mod:`agents.warm_start`), on ``bc_episodes``
        seeded training episodes.
    bc_episodes : int
    pose_cue : {"none", "camera"}
        The env's pose cue (:class:`sawyer_grasp_env.config.EnvConfig`): ``"camera"`` lets a
        residual see the calibration error.
    slot_model : str or None
        A success-model file (or ``shipped``) whose P(success) of each offered slot the
        observation carries (``EnvConfig.slot_model``), so that a policy sees what the model
        ranks with.
    policy_arch : {"mlp", "slots"}
        ``"slots"``: one network shared by the slots scores each and gives its residual
        (:mod:`agents.slot_policy`; PPO in the ``select_residual`` mode, or MaskablePPO in the
        ``select`` mode, scores alone); ``"mlp"``: SB3's MLP over the whole observation.
    """

    algo: str = "ppo"
    action_mode: str = "select_residual"
    timesteps: int | None = None
    n_envs: int | None = None
    seed: int = 0
    objects: str = "random_urdfs:train"
    eval_objects: str = "random_urdfs:test"
    eval_freq: int = 2048
    eval_episodes: int = 20
    checkpoint_freq: int = 4096
    overrides: dict[str, Any] = field(default_factory=dict)
    warm_start: str | None = None
    bc_episodes: int = 400
    pose_cue: str = "none"
    slot_model: str | None = None
    policy_arch: str = "mlp"

    def __post_init__(self) -> None:
        if self.policy_arch not in ("mlp", "slots"):
            raise InputError(f"policy_arch must be mlp or slots, got {self.policy_arch!r}")
        if self.policy_arch == "slots" and (self.algo, self.action_mode) not in SLOT_ALGOS:
            raise InputError(
                "--policy-arch slots is PPO in the select_residual action mode or maskable_ppo "
                f"in the select mode, got {self.algo} in {self.action_mode}"
            )
        if self.pose_cue not in ("none", "camera"):
            raise InputError(f"pose_cue must be none or camera, got {self.pose_cue!r}")
        corrected = (self.warm_start or "").startswith("corrected:")
        if corrected and (self.pose_cue != "camera" or self.action_mode == "select"):
            raise InputError(
                "--warm-start corrected:METRIC clones a residual from the camera's pose cue: it "
                "needs --pose-cue camera and a residual action mode"
            )
        if self.algo not in ACTION_SPACES:
            raise InputError(f"algo must be one of {', '.join(ACTION_SPACES)}, got {self.algo!r}")
        if self.action_mode not in ACTION_SPACES[self.algo]:
            raise InputError(
                f"{self.algo} takes action modes {', '.join(ACTION_SPACES[self.algo])}, "
                f"got {self.action_mode!r}"
            )


def hyperparameters(config: TrainConfig) -> dict[str, Any]:
    """The resolved hyperparameters: the file's section with the overrides applied."""
    import yaml

    path = HYPERPARAMS / f"{config.algo}.yml"
    doc = yaml.safe_load(path.read_text())
    key = f"SawyerGrasp-v0-{config.action_mode}"
    if key not in doc:
        raise InputError(f"{path} has no section {key}")
    hp = dict(doc[key])
    hp.update(config.overrides)
    if config.timesteps is not None:
        hp["n_timesteps"] = config.timesteps
    if config.n_envs is not None:
        hp["n_envs"] = config.n_envs
    return hp


def parse_overrides(pairs: list[str]) -> dict[str, Any]:
    """``key=value`` pairs, values read as YAML (``learning_rate=1e-4``, ``n_steps=64``).

    >>> parse_overrides(["learning_rate=1.0e-4", "n_steps=64"])
    {'learning_rate': 0.0001, 'n_steps': 64}
    """
    import yaml

    out = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise InputError(f"hyperparameter overrides are key=value, got {pair!r}")
        try:
            out[key] = yaml.safe_load(value)
        except yaml.YAMLError as exc:
            reason = str(exc).splitlines()[0]
            raise InputError(f"--hp {pair!r}: the value is not YAML ({reason})") from None
    return out


def check_hyperparameters(config: TrainConfig) -> dict[str, Any]:
    """The resolved hyperparameters, checked before any run folder is made: every override
    names a parameter of the algorithm, and one whose file value is a number is a number.

    Raises
    ------
    InputError
        Naming the key and what was expected.
    """
    import inspect

    hp = hyperparameters(config)
    known = set(inspect.signature(algorithm(config.algo).__init__).parameters)
    known |= {"n_timesteps", "n_envs", "policy"}
    unknown = sorted(set(config.overrides) - known)
    if unknown:
        raise InputError(
            f"--hp {', '.join(unknown)}: not a parameter of {config.algo} "
            f"(e.g. {', '.join(sorted(known - {'self', 'env', 'policy'})[:6])}, ...)"
        )
    path = HYPERPARAMS / f"{config.algo}.yml"
    import yaml

    section = yaml.safe_load(path.read_text())[f"SawyerGrasp-v0-{config.action_mode}"]
    for key, value in config.overrides.items():
        numeric = isinstance(section.get(key), int | float) and not isinstance(section[key], bool)
        if numeric and (isinstance(value, bool) or not isinstance(value, int | float)):
            raise InputError(f"--hp {key}: expected a number, got {value!r}")
    return hp


def _make_env(objects: str, config: TrainConfig) -> Any:
    def build() -> Any:
        from stable_baselines3.common.monitor import Monitor

        from sawyer_grasp_env.config import EnvConfig
        from sawyer_grasp_env.env import SawyerGraspEnv

        env = SawyerGraspEnv(
            EnvConfig(
                objects=objects,
                action_mode=config.action_mode,  # type: ignore[arg-type]
                pose_cue=config.pose_cue,  # type: ignore[arg-type]
                slot_model=config.slot_model,
            )
        )
        return Monitor(env, info_keywords=("is_success",))  # SB3 seeds worker i with seed + i

    return build


def _vec_env(objects: str, config: TrainConfig, n: int, subprocess: bool | None = None) -> Any:
    """``n`` environments of ``objects`` as ``config`` sets them, in worker processes
    (``subprocess``, default: when ``n > 1``) or in this one. The evaluation env takes the
    training env's kind, as SB3's EvalCallback wants."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    builders = [_make_env(objects, config) for _ in range(n)]
    if not (n > 1 if subprocess is None else subprocess):
        return DummyVecEnv(builders)
    return SubprocVecEnv(builders, start_method="forkserver")


def _arch(hp: dict[str, Any], config: TrainConfig) -> dict[str, Any]:
    """``hp`` with the slot policy's ``policy_kwargs`` when ``config.policy_arch`` asks."""
    if config.policy_arch != "slots":
        return hp
    from agents.slot_policy import slot_policy_kwargs
    from sawyer_grasp_env.config import EnvConfig

    kwargs = slot_policy_kwargs(
        dict(hp.get("policy_kwargs", {})),
        EnvConfig().top_k,
        config.pose_cue == "camera",
        config.slot_model is not None,
        residual=config.action_mode != "select",
    )
    return {**hp, "policy_kwargs": kwargs}


def _callbacks(config: TrainConfig, out: Path, n_envs: int, eval_env: Any) -> list[Any]:
    """Checkpoints every ``config.checkpoint_freq`` steps and held-out evaluations every
    ``config.eval_freq`` (both counted over all workers), into ``out``. The evaluations
    already in ``out/eval`` (an earlier segment of a resumed run) are kept and added to."""
    import numpy as np
    from stable_baselines3.common.callbacks import CheckpointCallback, EvalCallback

    evaluations = EvalCallback(
        eval_env,
        n_eval_episodes=config.eval_episodes,
        eval_freq=max(1, config.eval_freq // n_envs),
        log_path=str(out / "eval"),
        best_model_save_path=str(out / "best"),
        deterministic=True,
        verbose=0,
    )
    earlier = out / "eval" / "evaluations.npz"
    if earlier.is_file():  # EvalCallback rewrites the file from its own lists
        with np.load(earlier) as data:
            evaluations.evaluations_timesteps = [int(t) for t in data["timesteps"]]
            evaluations.evaluations_results = [list(r) for r in data["results"]]
            evaluations.evaluations_length = [list(n) for n in data["ep_lengths"]]
            if "successes" in data:
                evaluations.evaluations_successes = [list(s) for s in data["successes"]]
            if len(data["results"]):
                evaluations.best_mean_reward = float(np.max(np.mean(data["results"], axis=1)))
    checkpoints = CheckpointCallback(
        max(1, config.checkpoint_freq // n_envs), str(out / "checkpoints")
    )
    return [checkpoints, evaluations]


def _envs(config: TrainConfig, n_envs: int) -> tuple[Any, Any]:
    """The training workers and the held-out evaluation env (seeded apart, the same every
    run and every segment)."""
    env = _vec_env(config.objects, config, n_envs)
    eval_env = _vec_env(config.eval_objects, config, 1, subprocess=n_envs > 1)
    eval_env.seed(config.seed + 10_000)  # held-out episodes of their own, the same every run
    return env, eval_env


def train(config: TrainConfig, out: Path, progress_bar: bool = False) -> Path:
    """Train and save; returns the final model's path (``out/model.zip``)."""
    import time

    require_rl()
    from stable_baselines3.common.utils import set_random_seed

    hp = hyperparameters(config)
    n_envs, steps = int(hp.pop("n_envs")), int(hp.pop("n_timesteps"))
    revision = git_revision()  # the code the workers start with (HEAD may move meanwhile)
    out.mkdir(parents=True, exist_ok=True)
    set_random_seed(config.seed)
    env, eval_env = _envs(config, n_envs)
    policy = hp.pop("policy")
    model = algorithm(config.algo)(
        policy,
        env,
        seed=config.seed,
        tensorboard_log=str(out / "tb"),
        verbose=0,
        **_arch(hp, config),
    )
    if config.policy_arch == "slots":
        from agents.slot_policy import fix_identity_head

        fix_identity_head(model)
    facts: dict[str, Any] = {}
    if config.warm_start is not None:
        facts = _warm_start(model, config, out)
        model.save(out / "warm_start.zip")  # the cloned policy: step 0 of the learning curve
    record = {**hp, "policy": policy, "n_envs": n_envs, "n_timesteps": steps}
    _write_run_record(config, out, record, facts, revision)
    start = time.perf_counter()
    try:
        stopped = _learn(model, steps, _callbacks(config, out, n_envs, eval_env), progress_bar)
        model.save(out / "model.zip")
    finally:
        _close(env, eval_env)
    seconds = time.perf_counter() - start
    _record_segment(out, 0, int(model.num_timesteps), seconds, revision, None, stopped)
    return out / "model.zip"


def _learn(
    model: Any, steps: int, callbacks: list[Any], progress_bar: bool, resumed: bool = False
) -> bool:
    """``model.learn`` for ``steps`` more steps; whether Ctrl-C or SIGTERM (a scheduler's
    stop) ended it first. Stopped, the model is kept as its last update left it (as rl-zoo
    does), so that the sitting's work is saved and ``--resume`` goes on from it.

    SIGTERM only asks: the step in progress ends first, and a callback then stops the run.
    Raised at once, inside the vectorized env's step, it could leave a worker's reply unread,
    and closing the workers then waited forever for a reply already given. Ctrl-C at a
    terminal ends the workers too (they share its process group), so it stays an interrupt.
    """
    import signal

    from stable_baselines3.common.callbacks import BaseCallback

    asked: list[int] = []

    class StopWhenAsked(BaseCallback):
        def _on_step(self) -> bool:
            return not asked

    def ask(signum: int, frame: Any) -> None:
        asked.append(signum)

    previous = signal.signal(signal.SIGTERM, ask)
    try:
        model.learn(
            total_timesteps=steps,
            callback=[*callbacks, StopWhenAsked()],
            reset_num_timesteps=not resumed,
            progress_bar=progress_bar,
        )
    except KeyboardInterrupt:
        asked.append(signal.SIGINT)
    finally:
        signal.signal(signal.SIGTERM, previous)
    if asked:
        print(f"stopped at {model.num_timesteps} steps: model.zip kept", file=sys.stderr)
    return bool(asked)


def _close(*envs: Any) -> None:
    """Close the vectorized envs; workers that a Ctrl-C at the terminal already ended (they
    share its process group) are ended, not waited on."""
    for env in envs:
        try:
            env.close()
        except (EOFError, BrokenPipeError, ConnectionResetError):
            for process in getattr(env, "processes", []):
                process.terminate()


def checkpoints(run: Path) -> list[tuple[int, Path]]:
    """(environment steps, file) of the run's checkpoints, in step order."""
    found = []
    for path in (run / "checkpoints").glob("*_steps.zip"):
        match = re.search(r"_(\d+)_steps\.zip$", path.name)
        if match:
            found.append((int(match.group(1)), path))
    return sorted(found)


def latest_snapshot(run: Path) -> tuple[Path, int]:
    """The run's furthest saved model and its environment steps: ``model.zip`` (at the steps
    its record gives) or a later checkpoint (a segment stopped before its end).

    Raises
    ------
    InputError
        When ``run`` is not a run folder of ``sawyer-grasp train`` or holds no model yet.
    """
    record = read_run_record(run)
    found = checkpoints(run)
    if (run / "model.zip").is_file():
        found.append((int(record["hyperparameters"]["n_timesteps"]), run / "model.zip"))
    if not found:
        raise InputError(
            f"{run}: no model.zip nor checkpoint to resume from (the run stopped before its "
            "first checkpoint; start it again)"
        )
    steps, path = max(found)
    return path, steps


def read_run_record(run: Path) -> dict[str, Any]:
    """The run folder's ``config.json``.

    Raises
    ------
    InputError
        When there is none or it is not a run record.
    """
    path = run / "config.json"
    try:
        record = json.loads(path.read_text())
        record["config"], record["hyperparameters"]
    except (OSError, ValueError, KeyError, TypeError):
        raise InputError(
            f"{run}: not a run folder of 'sawyer-grasp train' (expected its config.json)"
        ) from None
    return dict(record)


def resume(
    run: Path, timesteps: int, checkpoint_freq: int | None = None, progress_bar: bool = False
) -> Path:
    """Continue a run to ``timesteps`` environment steps in all, from its furthest snapshot
    (:func:`latest_snapshot`), with the settings its record holds; returns ``run/model.zip``.

    The segment adds to the run's checkpoints, held-out evaluations and TensorBoard log, and
    appends itself to the record's ``segments``. Its workers are seeded with the run's seed
    plus the steps resumed from, so that it meets new episodes and the same resume gives the
    same model. ``checkpoint_freq`` replaces the run's own for this segment (the record keeps
    the latest). A run trained in segments is not the model an unbroken run would give: the
    workers' generators and a partly collected rollout are not part of a snapshot.

    Raises
    ------
    InputError
        When ``run`` is not a run folder, or is at ``timesteps`` already.
    """
    import time

    require_rl()
    record = read_run_record(run)
    config = TrainConfig(**record["config"])
    if checkpoint_freq is not None:
        config = replace(config, checkpoint_freq=checkpoint_freq)
    path, done = latest_snapshot(run)
    if timesteps <= done:
        raise InputError(
            f"{run} is at {done} steps already; --timesteps is the total to reach, got {timesteps}"
        )
    n_envs = int(record["hyperparameters"]["n_envs"])
    revision = git_revision()  # the code the workers start with (HEAD may move meanwhile)
    env, eval_env = _envs(config, n_envs)
    try:
        model = algorithm(config.algo).load(
            path, env=env, device="cpu", tensorboard_log=str(run / "tb")
        )
        if config.policy_arch == "slots":
            from agents.slot_policy import fix_identity_head

            fix_identity_head(model)  # not part of the saved state: kept the identity again
        done = int(model.num_timesteps)  # the snapshot's own count
        model.set_random_seed(config.seed + done)
        start = time.perf_counter()
        callbacks = _callbacks(config, run, n_envs, eval_env)
        stopped = _learn(model, timesteps - done, callbacks, progress_bar, resumed=True)
        model.save(run / "model.zip")
    finally:
        _close(env, eval_env)
    seconds = time.perf_counter() - start
    _record_segment(run, done, int(model.num_timesteps), seconds, revision, config, stopped)
    return run / "model.zip"


def _record_segment(
    run: Path,
    start: int,
    end: int,
    seconds: float,
    revision: str,
    config: TrainConfig | None = None,
    stopped: bool = False,
) -> None:
    """Add a sitting to the run record; ``n_timesteps`` becomes ``model.zip``'s (and the
    config ``config``, when a sitting changed it). ``revision``: the commit the sitting
    started from, whose code its workers ran. ``stopped``: ended by Ctrl-C or SIGTERM."""
    record = read_run_record(run)
    if config is not None:
        record["config"] = asdict(config)
    record["hyperparameters"]["n_timesteps"] = end
    segment = {"from_step": start, "to_step": end, "seconds": round(seconds, 1), "stopped": stopped}
    record["segments"] = [*record.get("segments", []), {**segment, "git_revision": revision}]
    (run / "config.json").write_text(json.dumps(record, indent=2, default=str) + "\n")


def _warm_start(model: Any, config: TrainConfig, out: Path) -> dict[str, Any]:
    """Behaviour-clone the success model's choices into ``model``; what happened, for the
    run record."""
    import time

    import numpy as np

    from agents.warm_start import clone, collect, residual_error

    assert config.warm_start is not None
    start = time.perf_counter()
    # episodes of their own seeds, apart from the RL workers' and the evaluations'
    demos = collect(
        config.objects,
        config.action_mode,
        config.warm_start,
        config.bc_episodes,
        config.seed + 20_000,
        config.pose_cue,
        config.slot_model,
    )
    # kept beside the run: cloning again (other settings) needs no new episodes
    np.savez_compressed(out / "demonstrations.npz", **asdict(demos))
    agreement = clone(model, demos)
    return {
        "warm_start": {
            "model": config.warm_start,
            "demonstrations": len(demos.choice),
            "agreement": agreement,
            "residual_error": residual_error(model, demos),
            "seconds": time.perf_counter() - start,
        }
    }


def git_revision() -> str:
    """The checkout's commit (``"unknown"`` outside a git checkout), recorded with results."""
    try:
        return subprocess.run(
            ["git", "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
            cwd=Path(__file__).resolve().parent,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _write_run_record(
    config: TrainConfig, out: Path, hp: dict[str, Any], facts: dict[str, Any], revision: str
) -> None:
    record = {"config": asdict(config), "hyperparameters": hp, "git_revision": revision, **facts}
    (out / "config.json").write_text(json.dumps(record, indent=2, default=str) + "\n")
