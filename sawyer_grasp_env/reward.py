"""The env's reward and success rule: one attempt's outcome to named reward terms.

The terms sum to the reward (``info["reward_terms"]``), as in Gymnasium's mujoco v5 envs,
where the weights are arguments; here they are :class:`RewardConfig` fields of
:class:`sawyer_grasp_env.config.EnvConfig`.
"""

from __future__ import annotations

from dataclasses import dataclass

from robot_core.outcome import AttemptOutcome, Failure


@dataclass(frozen=True)
class RewardConfig:
    """Reward weights.

    Attributes
    ----------
    lift : float
        For a lift (the object held above its start for the whole hold).
    place : float
        More for an upright placement (when the env places).
    unreachable : float
        When the arm cannot reach the pose (a penalty: negative).
    invalid : float
        For choosing an empty slot.
    collision : float
        When the open gripper hit the object on the way in, or the arm was blocked.
    """

    lift: float = 1.0
    place: float = 0.5
    unreachable: float = -0.1
    invalid: float = -0.1
    collision: float = -0.05


def reward_terms(outcome: AttemptOutcome | None, cfg: RewardConfig) -> dict[str, float]:
    """The named terms of one attempt (``None``: an empty slot was chosen, nothing ran)."""
    terms = {"lift": 0.0, "place": 0.0, "unreachable": 0.0, "invalid": 0.0, "collision": 0.0}
    if outcome is None:
        terms["invalid"] = cfg.invalid
        return terms
    terms["lift"] = cfg.lift if outcome.lifted else 0.0
    terms["place"] = cfg.place if outcome.placed_upright else 0.0
    terms["unreachable"] = cfg.unreachable if outcome.failure is Failure.UNREACHABLE else 0.0
    hit = outcome.collided_before_closing or outcome.failure is Failure.BLOCKED
    terms["collision"] = cfg.collision if hit else 0.0
    return terms


def is_success(outcome: AttemptOutcome, place: bool) -> bool:
    """The env's success: lifted, and placed upright when the env places."""
    return bool(outcome.lifted and (outcome.placed_upright or not place))
