"""The reward terms of an outcome, with the configured weights."""

from __future__ import annotations

import pytest

from robot_core.outcome import AttemptOutcome, Failure
from sawyer_grasp_env.reward import RewardConfig, is_success, reward_terms

WEIGHTS = RewardConfig(lift=2.0, place=0.25, unreachable=-0.3, invalid=-0.7, collision=-0.4)


@pytest.mark.parametrize(
    ("outcome", "expected"),
    [
        (AttemptOutcome(True, True, None), {"lift": 2.0, "place": 0.25}),
        (AttemptOutcome(True, False, Failure.TOPPLED), {"lift": 2.0}),
        (AttemptOutcome(False, None, Failure.UNREACHABLE), {"unreachable": -0.3}),
        (AttemptOutcome(False, None, Failure.BLOCKED), {"collision": -0.4}),
        (
            AttemptOutcome(False, None, Failure.MISSED, collided_before_closing=True),
            {"collision": -0.4},
        ),
        (None, {"invalid": -0.7}),
    ],
)
def test_each_term_takes_its_weight(outcome: AttemptOutcome | None, expected: dict) -> None:  # type: ignore[type-arg]
    terms = reward_terms(outcome, WEIGHTS)
    assert set(terms) == {"lift", "place", "unreachable", "invalid", "collision"}
    assert {k: v for k, v in terms.items() if v} == expected


def test_success_needs_the_placement_only_when_placing() -> None:
    toppled = AttemptOutcome(True, False, Failure.TOPPLED)
    assert is_success(toppled, place=False) and not is_success(toppled, place=True)
    assert not is_success(AttemptOutcome(False, None, Failure.DROPPED), place=False)


def test_the_env_pays_its_configured_weights() -> None:
    """The bundled objects' top candidate lifts (they all do on seed 0): it pays the configured
    2.0, not the default 1.0."""
    from sawyer_grasp_env.config import EnvConfig
    from sawyer_grasp_env.env import SawyerGraspEnv

    env = SawyerGraspEnv(EnvConfig(objects="bundled", action_mode="select", reward=WEIGHTS))
    env.reset(seed=0)
    _, reward, _, _, info = env.step(0)
    env.close()
    assert info["is_success"]
    assert info["reward_terms"]["lift"] == 2.0
    assert reward == pytest.approx(sum(info["reward_terms"].values()))
