"""The slot policy: one rule for every slot (permuting the slots permutes the scores and leaves
the residual), empty slots never chosen, and a clone of "the slot the model rates highest"
that holds on observations it was not cloned from; in the select mode, its scores are
MaskablePPO's logits."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.slot_policy import SlotScorer, fix_identity_head, slot_policy_kwargs
from sawyer_grasp_env.observation import OBJECT_FEATURES, SLOT, state_size
from sawyer_grasp_env.pose_cue import OBJECT_CUE, SLOT_CUE

K = 8
SIZE = state_size(K, cue=True, slot_model=True)


def _space() -> gym.spaces.Box:
    return gym.spaces.Box(-10.0, 10.0, (SIZE,), np.float32)


def _observations(rng: np.random.Generator, n: int, filled: int = K) -> np.ndarray:
    """``n`` observations in the env's layout: ``filled`` valid slots, the rest empty."""
    obs = np.zeros((n, SIZE), np.float32)
    slots = rng.normal(size=(n, K, SLOT)).astype(np.float32)
    slots[:, :, 0] = 1.0
    slots[:, filled:] = 0.0
    obs[:, : K * SLOT] = slots.reshape(n, -1)
    end = K * SLOT + OBJECT_FEATURES
    obs[:, K * SLOT : end] = rng.normal(size=(n, OBJECT_FEATURES))
    cue = rng.uniform(-1, 1, (n, K, SLOT_CUE)).astype(np.float32)
    cue[:, filled:] = 0.0
    obs[:, end : end + K * SLOT_CUE] = cue.reshape(n, -1)
    end += K * SLOT_CUE
    obs[:, end : end + OBJECT_CUE] = (1.0, 1.5)
    end += OBJECT_CUE
    p = rng.uniform(0, 1, (n, K)).astype(np.float32)
    p[:, filled:] = 0.0
    obs[:, end:] = p
    return obs


def _permuted(obs: np.ndarray, order: np.ndarray) -> np.ndarray:
    """The same observation with its slots (features, cue, P) in ``order``."""
    out = obs.copy()
    n = len(obs)
    out[:, : K * SLOT] = obs[:, : K * SLOT].reshape(n, K, SLOT)[:, order].reshape(n, -1)
    a = K * SLOT + OBJECT_FEATURES
    cue = obs[:, a : a + K * SLOT_CUE].reshape(n, K, SLOT_CUE)
    out[:, a : a + K * SLOT_CUE] = cue[:, order].reshape(n, -1)
    out[:, -K:] = obs[:, -K:][:, order]
    return out


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31), filled=st.integers(1, K))
def test_permuting_the_slots_permutes_the_scores_and_keeps_the_residual(
    seed: int, filled: int
) -> None:
    rng = np.random.default_rng(seed)
    torch.manual_seed(seed % 1000)
    scorer = SlotScorer(_space(), K, cue=True, slot_model=True)
    obs = _observations(rng, 4, filled)
    order = rng.permutation(K)
    with torch.no_grad():
        a = scorer(torch.as_tensor(obs)).numpy()
        b = scorer(torch.as_tensor(_permuted(obs, order))).numpy()
    np.testing.assert_allclose(b[:, :K], a[:, :K][:, order], atol=1e-6)
    np.testing.assert_allclose(b[:, K:], a[:, K:], atol=1e-5)
    chosen = np.argmax(a[:, :K], axis=1)
    assert np.all(chosen < filled)  # an empty slot is never the argmax
    assert np.all(a[:, filled:K] == -1.0)


def test_the_residual_is_the_best_slots_when_the_scores_are_apart() -> None:
    """... and each slot's residual is its camera residual plus the network's correction."""
    rng = np.random.default_rng(0)
    scorer = SlotScorer(_space(), K, cue=True, slot_model=True, temperature=1e-3)
    obs = torch.as_tensor(_observations(rng, 16))
    with torch.no_grad():
        score, residuals = scorer.scores_and_residuals(obs)
        out = scorer(obs)
        raw = scorer.net(scorer.slot_inputs(obs))[..., 1:]
    a = K * SLOT + OBJECT_FEATURES
    cue = obs[:, a : a + K * SLOT_CUE].reshape(16, K, SLOT_CUE)
    np.testing.assert_allclose(residuals, raw + cue.clamp(-1, 1), atol=1e-6)
    top2 = score.topk(2, dim=1).values
    apart = (top2[:, 0] - top2[:, 1]) > 0.02  # the others weigh below exp(-20)
    assert int(apart.sum()) >= 4
    best = residuals[torch.arange(16), score.argmax(dim=1)]
    np.testing.assert_allclose(out[apart, K:], best[apart], atol=1e-5)


def test_an_observation_of_another_layout_is_refused() -> None:
    with pytest.raises(ValueError, match=f"expected an observation of {SIZE - K} numbers"):
        SlotScorer(_space(), K, cue=True, slot_model=False)


def _demos(rng: np.random.Generator, n: int):  # type: ignore[no-untyped-def]
    """Lists of 6 offered slots; the teacher takes the slot of highest P with its residual."""
    from agents.warm_start import Demonstrations

    obs = _observations(rng, n, filled=6)
    choice = np.argmax(obs[:, -K:], axis=1)
    actions = np.zeros((n, K + 6), np.float32)
    actions[np.arange(n), choice] = 1.0
    a = K * SLOT + OBJECT_FEATURES
    cue = obs[:, a : a + K * SLOT_CUE].reshape(n, K, SLOT_CUE)
    actions[:, K:] = cue[np.arange(n), choice]
    masks = np.zeros((n, K), bool)
    masks[:, :6] = True
    return Demonstrations(obs, masks, choice, actions, np.full(n, np.nan))


class _Env(gym.Env):  # type: ignore[type-arg]
    observation_space = _space()
    action_space = gym.spaces.Box(-1.0, 1.0, (K + 6,), np.float32)


def _cloned_agreement(policy_kwargs: dict | None) -> tuple[float, float, object]:  # type: ignore[type-arg]
    """(agreement on the 300 cloned lists, on 300 others, the model)."""
    from stable_baselines3 import PPO

    from agents.warm_start import agreement, clone

    model = PPO("MlpPolicy", _Env(), seed=0, n_steps=64, batch_size=32, policy_kwargs=policy_kwargs)
    if policy_kwargs and "features_extractor_class" in policy_kwargs:
        fix_identity_head(model)
    rng = np.random.default_rng(1)
    train, held = _demos(rng, 300), _demos(rng, 300)
    clone(model, train, epochs=300, lr=3e-3)
    return agreement(model, train), agreement(model, held), (model, held)


def test_a_clone_of_the_highest_rated_slot_holds_on_new_lists() -> None:
    """Cloned to take the slot of highest P (and that slot's camera residual), the slot policy
    chooses so on lists it was not cloned from; a plain MLP clone of the same demonstrations
    learns the 300 lists, not the rule (it must learn it once per slot position)."""
    kwargs = slot_policy_kwargs({"log_std_init": -1.6}, K, cue=True, slot_model=True)
    seen, new, (model, held) = _cloned_agreement(kwargs)
    mlp_seen, mlp_new, _ = _cloned_agreement({"net_arch": [64, 64], "log_std_init": -1.6})
    assert seen >= 0.9 and mlp_seen >= 0.9
    assert new >= 0.9 > mlp_new + 0.2
    action, _ = model.predict(held.obs, deterministic=True)  # type: ignore[attr-defined]
    right = np.argmax(action[:, :K], axis=1) == held.choice  # type: ignore[attr-defined]
    miss = np.abs(action[right, K:] - held.actions[right, K:])  # type: ignore[attr-defined]
    assert miss.mean() < 0.05  # the chosen slot's camera residual
    policy = model.policy  # type: ignore[attr-defined]
    assert torch.equal(policy.action_net.weight, torch.eye(K + 6))  # still the identity
    assert float(policy.log_std.detach().mean()) == pytest.approx(-1.6)  # the noise left alone


class _SelectEnv(gym.Env):  # type: ignore[type-arg]
    observation_space = _space()
    action_space = gym.spaces.Discrete(K)


def test_in_the_select_mode_the_scores_are_the_logits_and_the_clone_holds() -> None:
    """MaskablePPO with the scorer: its categorical is the softmax of the slots' scores
    (permuted with the slots, nothing on an empty slot), and cloned to take the slot of
    highest P it does so on lists it was not cloned from."""
    from sb3_contrib import MaskablePPO

    from agents.warm_start import Demonstrations, agreement, clone

    kwargs = slot_policy_kwargs({}, K, cue=True, slot_model=True, residual=False)
    model = MaskablePPO("MlpPolicy", _SelectEnv(), seed=0, n_steps=64, policy_kwargs=kwargs)
    fix_identity_head(model)
    rng = np.random.default_rng(2)

    def demos(n: int) -> Demonstrations:
        d = _demos(rng, n)
        return Demonstrations(d.obs, d.masks, d.choice, d.choice[:, None], d.value)

    train, held = demos(300), demos(300)
    clone(model, train, epochs=300, lr=3e-3)
    assert agreement(model, held) >= 0.9
    policy = model.policy
    obs = torch.as_tensor(held.obs[:8])
    with torch.no_grad():
        score, _ = policy.features_extractor.scores_and_residuals(obs)
        dist = policy.get_distribution(obs, action_masks=held.masks[:8])
        probs = dist.distribution.probs
        order = rng.permutation(K)
        permuted = policy.features_extractor(torch.as_tensor(_permuted(held.obs[:8], order)))
    offered = torch.where(torch.as_tensor(held.masks[:8]), score, torch.tensor(-torch.inf))
    np.testing.assert_allclose(probs, torch.softmax(offered, dim=1), atol=1e-6)
    assert float(probs[:, 6:].max()) == 0.0  # the two empty slots
    np.testing.assert_allclose(permuted, score[:, order], atol=1e-5)
    assert torch.equal(policy.action_net.weight, torch.eye(K))
