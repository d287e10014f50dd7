"""Warm-starting an SB3 policy from the learned success model, or from the camera-corrected
analytic choice (behaviour cloning).

Learning which candidate to pick from one reward per episode is slow; the success model
already ranks the offered candidates. Before RL, the policy is fitted to the model's choice on
observations of seeded training episodes (resets only: no grasp is simulated), and its value
head to the model's P(success) of that choice (the expected reward of a one-attempt lift
episode), so that PPO's first updates start from a sensible critic. Fine-tuning then adds what
the model cannot express: the residual pose offsets, and the cases it ranks wrong.

Discrete actions (``select``): cross-entropy of the policy's (masked) logits against the
choice. Box actions (``select_residual``): the Gaussian's mean regressed to the action
``action_for(env, k)`` (one-hot over the slots, zero residual); its spread is left as it is,
so exploration survives.

A ``corrected:METRIC`` teacher (:func:`agents.policies.corrected_policy`, in an env with the
camera's pose cue) demonstrates the residual instead: the policy's mean is regressed to the
cue-following residual, and the value head is left to RL (the teacher has no P(success)).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from agents.policies import action_for, offer_inputs


@dataclass(frozen=True)
class Demonstrations:
    """The success model's choices on seeded training episodes.

    Attributes
    ----------
    obs : (n, d) float32
    masks : (n, K) bool
        Offered slots.
    choice : (n,) int
        The slot of highest P(success).
    actions : (n, a) float32
        ``action_for`` of the choice in the env's action mode.
    value : (n,) float
        The chosen candidate's P(success) (NaN: the teacher has none).
    """

    obs: np.ndarray
    masks: np.ndarray
    choice: np.ndarray
    actions: np.ndarray
    value: np.ndarray


def collect(
    objects: str,
    action_mode: str,
    teacher: str,
    episodes: int,
    seed: int,
    pose_cue: str = "none",
    slot_model: str | None = None,
) -> Demonstrations:
    """Reset ``episodes`` seeded episodes (seed ``seed + i``) and record the teacher's action:
    a success model's choice (``teacher`` a model file or ``shipped``), or ``corrected:METRIC``'s
    candidate and residual."""
    from sawyer_grasp_env.config import EnvConfig
    from sawyer_grasp_env.env import SawyerGraspEnv

    act = _teacher(teacher)
    env = SawyerGraspEnv(
        EnvConfig(
            objects=objects,
            action_mode=action_mode,  # type: ignore[arg-type]
            pose_cue=pose_cue,  # type: ignore[arg-type]
            slot_model=slot_model,
        )
    )
    rows: dict[str, list[Any]] = {k: [] for k in ("obs", "masks", "choice", "actions", "value")}
    try:
        for i in range(episodes):
            obs, _ = env.reset(seed=seed + i)
            if not env.offered:
                continue
            k, action, value = act(env, obs)
            rows["obs"].append(obs)
            rows["masks"].append(env.action_masks())
            rows["choice"].append(k)
            rows["actions"].append(np.atleast_1d(np.asarray(action, dtype=np.float32)))
            rows["value"].append(value)
    finally:
        env.close()
    return Demonstrations(*(np.asarray(rows[k]) for k in rows))


Teacher = Callable[[Any, Any], tuple[int, Any, float]]


def _teacher(name: str) -> Teacher:
    """``(env, obs) -> (slot, action, value)`` of the named teacher."""
    if name.startswith("corrected:"):
        from agents.policies import policy_named

        policy = policy_named(name)
        rng = np.random.default_rng(0)  # the corrected policy draws nothing

        def corrected(env: Any, obs: Any) -> tuple[int, Any, float]:
            action = policy(env, obs, rng)
            a = np.atleast_1d(np.asarray(action))
            k = 0 if env.config.action_mode == "residual" else int(np.argmax(a[: env.config.top_k]))
            return k, action, float("nan")

        return corrected
    from analytic_planner.learned import load_model

    model = load_model(name)

    def chosen(env: Any, obs: Any) -> tuple[int, Any, float]:
        p = model.predict(offer_inputs(model, env))
        k = int(np.argmax(p))
        return k, action_for(env, k), float(p[k])

    return chosen


def clone(sb3_model: Any, demos: Demonstrations, epochs: int = 300, lr: float = 1e-3) -> float:
    """Fit the policy (and value) of ``sb3_model`` to the demonstrations, in place; returns the
    share of demonstrations whose choice the policy's deterministic action reproduces."""
    import torch

    policy = sb3_model.policy
    device = policy.device
    obs = torch.as_tensor(demos.obs, dtype=torch.float32, device=device)
    value = torch.as_tensor(demos.value, dtype=torch.float32, device=device)
    masks = demos.masks
    discrete = np.issubdtype(demos.actions.dtype, np.integer) or demos.actions.shape[1] == 1
    target = torch.as_tensor(
        demos.choice if discrete else demos.actions, dtype=torch.long if discrete else torch.float32
    )
    slots = hasattr(policy.features_extractor, "imitation_loss")  # agents.slot_policy
    choice = torch.as_tensor(demos.choice, dtype=torch.long, device=device)
    opt = torch.optim.Adam(_parameter_groups(policy, slots), lr=lr)
    maskable = "Maskable" in type(sb3_model).__name__
    for _ in range(epochs):
        kwargs = {"action_masks": masks} if maskable else {}
        if slots:  # the slot scorer learns the choice as an order of the slots
            residual = None if discrete else target[:, -6:]
            loss = policy.features_extractor.imitation_loss(obs, choice, residual)
        else:
            dist = policy.get_distribution(obs, **kwargs)
            if discrete:
                loss = -dist.log_prob(target).mean()
            else:
                loss = ((dist.distribution.mean - target) ** 2).mean()
        known = torch.isfinite(value)
        if bool(known.any()):
            v = policy.predict_values(obs).squeeze(1)
            loss = loss + ((v[known] - value[known]) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    return agreement(sb3_model, demos)


def _parameter_groups(policy: Any, slots: bool) -> list[dict[str, Any]]:
    """What cloning trains: every parameter; for a slot policy, the scorer with weight decay
    (:data:`agents.slot_policy.IMITATION_WEIGHT_DECAY`) and the rest but the action noise
    (which its loss does not involve, and decay would widen)."""
    if not slots:
        return [{"params": list(policy.parameters())}]
    from agents.slot_policy import IMITATION_WEIGHT_DECAY

    scorer = list(policy.features_extractor.parameters())
    mine = {id(p) for p in scorer}
    rest = [p for n, p in policy.named_parameters() if id(p) not in mine and n != "log_std"]
    return [{"params": scorer, "weight_decay": IMITATION_WEIGHT_DECAY}, {"params": rest}]


def agreement(sb3_model: Any, demos: Demonstrations) -> float:
    """Share of demonstrations whose choice the model's deterministic action reproduces (NaN
    in the ``residual`` mode, whose action chooses nothing: its actions are the 6 residual
    numbers alone, where ``select_residual``'s are K + 6 and ``select``'s one)."""
    if demos.actions.shape[1] == 6:
        return float("nan")
    maskable = "Maskable" in type(sb3_model).__name__
    hits = 0
    for obs, mask, k in zip(demos.obs, demos.masks, demos.choice, strict=True):
        kwargs = {"action_masks": mask} if maskable else {}
        action, _ = sb3_model.predict(obs, deterministic=True, **kwargs)
        a = np.atleast_1d(action)
        chosen = int(a[0]) if a.size == 1 else int(np.argmax(a[: len(mask)]))
        hits += chosen == k
    return hits / max(len(demos.choice), 1)


def residual_error(sb3_model: Any, demos: Demonstrations) -> float:
    """Mean absolute difference (action units, over the 6 residual numbers) between the
    model's deterministic residual and the demonstrated one (NaN in the ``select`` mode)."""
    if demos.actions.shape[1] < 6:
        return float("nan")
    misses = []
    for obs, demo in zip(demos.obs, demos.actions, strict=True):
        action, _ = sb3_model.predict(obs, deterministic=True)
        misses.append(np.abs(np.asarray(action, dtype=float)[-6:] - demo[-6:]))
    return float(np.mean(misses))
