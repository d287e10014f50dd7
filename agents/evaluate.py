"""Evaluating a policy on SawyerGrasp-v0: success with 95% Wilson intervals, overall and per object.

Episode ``i`` is reset with seed ``seed + i``, so every policy meets the same objects, poses and
calibration errors (a paired comparison); the random policy draws from ``[seed, i]``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from agents.policies import Policy, policy_named
from analytic_planner.stats import sign_test, wilson
from sawyer_grasp_common.parallel import Backend, run_tasks


@dataclass(frozen=True)
class Evaluation:
    """Outcomes of a policy's episodes.

    Attributes
    ----------
    policy, objects : str
    seed : int
    success : list of bool
        Per episode.
    object_names : list of str
        The object of each episode.
    """

    policy: str
    objects: str
    seed: int
    success: list[bool] = field(default_factory=list)
    object_names: list[str] = field(default_factory=list)

    @property
    def success_rate(self) -> float:
        """Fraction of successful episodes."""
        return float(np.mean(self.success)) if self.success else float("nan")

    @property
    def ci95(self) -> tuple[float, float]:
        """95% Wilson interval of the success rate."""
        return wilson(sum(self.success), len(self.success))

    def per_object(self) -> dict[str, dict[str, float]]:
        """Success rate and episode count per object."""
        out: dict[str, dict[str, float]] = {}
        for name in sorted(set(self.object_names)):
            mine = [s for s, o in zip(self.success, self.object_names, strict=True) if o == name]
            out[name] = {"success_rate": float(np.mean(mine)), "episodes": len(mine)}
        return out

    def to_json(self) -> dict[str, Any]:
        """The record ``sawyer-grasp evaluate --json`` prints (with each episode's outcome and
        object, in episode order, for paired comparisons of one's own)."""
        return {
            "policy": self.policy,
            "objects": self.objects,
            "seed": self.seed,
            "episodes": len(self.success),
            "success_rate": self.success_rate,
            "ci95": list(self.ci95),
            "per_object": self.per_object(),
            "episode_success": list(self.success),
            "episode_objects": list(self.object_names),
        }


@dataclass(frozen=True)
class Paired:
    """One policy against another on the same episodes.

    Attributes
    ----------
    won, lost : int
        Episodes the first succeeds in and the second fails, and the other way round.
    p_value : float
        Two-sided exact sign test of ``won`` against ``lost`` (:func:`sign_test`).
    """

    won: int
    lost: int
    p_value: float


def same_episodes(a: Evaluation, b: Evaluation) -> bool:
    """Whether two evaluations ran the same seeded episodes (objects, seed, episode objects)."""
    return (a.objects, a.seed, a.object_names) == (b.objects, b.seed, b.object_names)


def paired(a: Evaluation, b: Evaluation) -> Paired:
    """``a`` against ``b``, episode by episode.

    Raises
    ------
    ValueError
        When the two are not the same episodes (objects, seed, episodes and each episode's
        object must agree).
    """
    if not same_episodes(a, b):
        raise ValueError(
            f"a paired comparison needs the same episodes: got {a.policy} on {a.objects} "
            f"({len(a.success)} from seed {a.seed}) and {b.policy} on {b.objects} "
            f"({len(b.success)} from seed {b.seed}), or other objects drawn"
        )
    won = sum(x and not y for x, y in zip(a.success, b.success, strict=True))
    lost = sum(y and not x for x, y in zip(a.success, b.success, strict=True))
    return Paired(won, lost, sign_test(won, lost))


def evaluate(
    policy: str,
    objects: str,
    episodes: int,
    seed: int,
    place: bool = False,
    progress: Callable[[int, int], None] | None = None,
    backend: Backend | None = None,
    **env_overrides: Any,
) -> Evaluation:
    """Run ``episodes`` seeded episodes of the named policy (see :func:`policy_named`).

    With a ``backend`` of several workers (or Ray) the episodes are split into chunks run in
    parallel; episode ``i`` is the same episode wherever it runs, so the result is identical.
    """
    policy_named(policy)  # a bad name fails here, not in a worker
    backend = backend or Backend("local", 1)
    if backend.kind == "local" and backend.local_workers == 1:
        outcomes = episode_outcomes(
            policy, objects, 0, episodes, seed, place, env_overrides, progress
        )
    else:
        outcomes = _distributed(
            policy, objects, episodes, seed, place, env_overrides, backend, progress
        )
    result = Evaluation(policy, objects, seed)
    for success, name in outcomes:
        result.success.append(success)
        result.object_names.append(name)
    return result


def _distributed(
    policy: str,
    objects: str,
    episodes: int,
    seed: int,
    place: bool,
    overrides: dict[str, Any],
    backend: Backend,
    progress: Callable[[int, int], None] | None,
) -> list[tuple[bool, str]]:
    # a few chunks per worker: enough to balance uneven episodes, few enough that each
    # worker's env and model load are paid rarely
    workers = backend.workers or backend.local_workers
    size = max(1, math.ceil(episodes / (3 * workers)))
    starts = list(range(0, episodes, size))
    tasks = [
        (policy, objects, a, min(size, episodes - a), seed, place, overrides, None) for a in starts
    ]
    chunks: dict[int, list[tuple[bool, str]]] = {}
    for k, outcomes in run_tasks(episode_outcomes, tasks, backend):
        chunks[k] = outcomes
        if progress:
            progress(sum(len(c) for c in chunks.values()), episodes)
    return [o for k in range(len(tasks)) for o in chunks[k]]


def episode_outcomes(
    policy: str,
    objects: str,
    first: int,
    count: int,
    seed: int,
    place: bool,
    env_overrides: dict[str, Any],
    progress: Callable[[int, int], None] | None = None,
) -> list[tuple[bool, str]]:
    """Success and object name of episodes ``first .. first + count - 1`` (episode ``i`` is
    reset with seed ``seed + i``; the random policy draws from ``[seed, i]``)."""
    from sawyer_grasp_env.config import EnvConfig
    from sawyer_grasp_env.env import SawyerGraspEnv

    act: Policy = policy_named(policy)
    overrides = dict(env_overrides)
    # a trained model acts in the env it was trained in, whatever the other policies get
    overrides.update(model_env(policy))
    env = SawyerGraspEnv(EnvConfig(objects=objects, place=place, **overrides))
    out = []
    try:
        for i in range(first, first + count):
            obs, info = env.reset(seed=seed + i)
            rng = np.random.default_rng([seed, i])
            done, success = False, False
            while not done:
                obs, _, terminated, truncated, step = env.step(act(env, obs, rng))
                done, success = terminated or truncated, bool(step["is_success"])
            out.append((success, str(info["object"])))
            if progress:
                progress(i + 1 - first, count)
    finally:
        env.close()
    return out


def model_env(policy: str) -> dict[str, str]:
    """The env settings a model policy was trained with, from its run's ``config.json``:
    ``action_mode``, ``pose_cue`` and, when it had one, ``slot_model`` (``{}`` for a policy
    that is not a model; a run recorded before the pose cue existed had none)."""
    import json
    from pathlib import Path

    from agents.algorithms import run_record
    from agents.policies import pretrained_path

    shipped = policy == "pretrained" or policy.startswith("pretrained:")
    if not (shipped or policy.endswith(".zip")):
        return {}
    record = run_record(pretrained_path(policy) if shipped else Path(policy))
    if record is None:
        return {}
    config = json.loads(record.read_text())["config"]
    env = {"action_mode": str(config["action_mode"]), "pose_cue": config.get("pose_cue", "none")}
    if config.get("slot_model") is not None:
        env["slot_model"] = str(config["slot_model"])
    return env


def _paired_lines(results: list[Evaluation], w: int) -> list[str]:
    """Each policy after the first against the first, on the same episodes (none when there
    is one policy)."""
    if len(results) < 2:
        return []
    first = results[0]
    lines = [
        "",
        f"paired, against {first.policy} on the same episodes:",
        f"{'policy':<{w}} {'won':>8} {'lost':>8} {'sign p':>8}",
    ]
    for r in results[1:]:
        if not same_episodes(r, first):
            lines.append(f"{r.policy:<{w}} (other episodes: not paired)")
            continue
        d = paired(r, first)
        p = f"{d.p_value:.3f}" if d.p_value >= 0.001 else "<0.001"
        lines.append(f"{r.policy:<{w}} {d.won:>8} {d.lost:>8} {p:>8}")
    return lines


#: Object sets up to this size get a row per object in :func:`table` (larger: in ``--json``).
TABLE_OBJECTS = 30


def table(results: list[Evaluation]) -> str:
    """Policies side by side: success rate, 95% interval, episodes; with several, each against
    the first on the same episodes (:func:`paired`: won, lost, sign-test p); then a row per
    object and policy (for sets of up to :data:`TABLE_OBJECTS` objects). The policy column
    is as wide as its longest name (30 at least), so the columns stay aligned."""
    w = max([30, *(len(r.policy) for r in results)])
    head = f"{'policy':<{w}} {'objects':<20} {'success':>8} {'95% CI':>13} {'episodes':>8}"
    lines = [head, "-" * len(head)]
    for r in results:
        lo, hi = r.ci95
        lines.append(
            f"{r.policy:<{w}} {r.objects:<20} {r.success_rate:>8.2f} "
            f"{f'{lo:.2f}-{hi:.2f}':>13} {len(r.success):>8}"
        )
    lines += _paired_lines(results, w)
    names = sorted({o for r in results for o in r.object_names})
    if len(names) > TABLE_OBJECTS:
        lines.append(f"({len(names)} objects: per object in --json)")
        return "\n".join(lines)
    lines += [
        "",
        f"{'per object':<{w}} {'object':<20} {'success':>8} {'95% CI':>13} {'episodes':>8}",
    ]
    for name in names:
        for r in results:
            mine = [s for s, o in zip(r.success, r.object_names, strict=True) if o == name]
            if mine:
                lo, hi = wilson(sum(mine), len(mine))
                lines.append(
                    f"{r.policy:<{w}} {name:<20} {np.mean(mine):>8.2f} "
                    f"{f'{lo:.2f}-{hi:.2f}':>13} {len(mine):>8}"
                )
    return "\n".join(lines)
