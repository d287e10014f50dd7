"""A policy that scores each offered slot with one shared network (``train --policy-arch slots``).

The env's observation is a list of candidate slots (:mod:`sawyer_grasp_env.observation`). A
plain MLP over the flattened list has to learn the same judgement once per slot position, and
from a few hundred demonstrations it learns the training objects' lists rather than the rule: a
clone of the success model's choice agreed with every training demonstration and lost 7 and 12
points to its teacher on held-out objects (two runs, without and with the slot model's P in
the observation). Here one small network reads one slot at a time
(its 17 features, its camera residual and the slot model's P(success) when the observation has
them, and the object's numbers) and gives that slot a score and a residual (with the pose cue, a
correction to the camera's aim); the scores of all
slots are the selection part of the action, and the residual is the softmax-weighted mix of
the slots' residuals (in effect the best slot's). In the ``select`` mode (MaskablePPO's
``Discrete(top_k)``) the network gives scores alone, and they are the categorical's logits, so
that the clone's cross-entropy and the policy's distribution are one and the same. The same
rule applies to every slot, so it
cannot depend on where a candidate sits in the list, only on what it is (the slot-equivariant
scorers of pointer networks; Vinyals et al., NeurIPS 2015).

It is a stable-baselines3 features extractor whose output already is the action's mean: the
actor's head over it is the identity and is not trained (:func:`fix_identity_head`); the
critic has a scorer of its own and its layers over that one's output.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import torch
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

from sawyer_grasp_env.actions import RESIDUAL
from sawyer_grasp_env.observation import OBJECT_FEATURES, SLOT, state_size
from sawyer_grasp_env.pose_cue import OBJECT_CUE, SLOT_CUE

#: Empty slots get this score (tanh(-10) is -1 to float precision: never chosen).
EMPTY_SCORE = -10.0
#: L2 weight decay of the scorer while cloning. Cloned from 300 synthetic lists of 6 slots to
#: take the highest-P slot, its agreement on 300 other lists was 0.93 without decay and 0.96
#: with 0.1 (hidden width 32; tests/agents/test_slot_policy.py); 0.60 and 0.85 before P also
#: entered relative to the best slot (:data:`RELATIVE_SCALE`). The scorer has the inputs to
#: memorize each list, and decay leaves it the rule.
IMITATION_WEIGHT_DECAY = 0.1
#: The slot model's P(success) also enters each slot's input relative to the best offered one,
#: times this: the offered candidates' P often differ by a few hundredths, which a small
#: network with weight decay would otherwise barely tell apart.
RELATIVE_SCALE = 10.0


class SlotScorer(BaseFeaturesExtractor):
    """Per slot, a score and a residual from one shared MLP; out: ``top_k`` scores in (-1, 1)
    then the 6 residual numbers (the ``select_residual`` action's layout), or with
    ``residual=False`` the ``top_k`` raw scores alone (the ``select`` mode's logits).

    Parameters
    ----------
    observation_space : gym.spaces.Box
        The env's state observation.
    top_k : int
    cue : bool
        The observation carries the pose cue (``pose_cue="camera"``).
    slot_model : bool
        The observation carries the slot model's P(success) (``slot_model`` set).
    hidden : int
        Width of the shared network's two hidden layers.
    temperature : float
        Of the softmax that mixes the slots' residuals by their scores.
    residual : bool
        The action has a residual (``select_residual``); False: the ``select`` mode, whose
        action is the slot alone.
    """

    def __init__(
        self,
        observation_space: gym.spaces.Box,
        top_k: int,
        cue: bool,
        slot_model: bool,
        hidden: int = 32,
        temperature: float = 0.1,
        residual: bool = True,
    ) -> None:
        super().__init__(observation_space, top_k + (RESIDUAL if residual else 0))
        self.top_k, self.cue, self.slot_model = top_k, cue, slot_model
        self.temperature, self.residual = temperature, residual
        expected = state_size(top_k, cue, slot_model)
        if observation_space.shape != (expected,):
            raise ValueError(
                f"the slot policy expected an observation of {expected} numbers (top_k "
                f"{top_k}, cue {cue}, slot model {slot_model}), got {observation_space.shape}"
            )
        per_slot = SLOT + OBJECT_FEATURES + (SLOT_CUE + OBJECT_CUE if cue else 0)
        per_slot += 2 if slot_model else 0
        self.net = nn.Sequential(
            nn.Linear(per_slot, hidden),
            nn.Tanh(),
            nn.Linear(hidden, hidden),
            nn.Tanh(),
            nn.Linear(hidden, 1 + (RESIDUAL if residual else 0)),
        )

    def valid(self, obs: torch.Tensor) -> torch.Tensor:
        """(b, top_k) bool: the offered slots (each slot's first number)."""
        return obs[:, : self.top_k * SLOT : SLOT] > 0.5

    def slot_inputs(self, obs: torch.Tensor) -> torch.Tensor:
        """(b, top_k, per_slot): each slot's numbers (with the slot model, its P and its P
        minus the best offered slot's, times :data:`RELATIVE_SCALE`) beside the object's (and
        the cue's)."""
        k, b = self.top_k, obs.shape[0]
        slots = obs[:, : k * SLOT].reshape(b, k, SLOT)
        end = k * SLOT + OBJECT_FEATURES
        shared = [obs[:, k * SLOT : end]]
        parts = [slots]
        if self.cue:
            parts.append(obs[:, end : end + k * SLOT_CUE].reshape(b, k, SLOT_CUE))
            end += k * SLOT_CUE
            shared.append(obs[:, end : end + OBJECT_CUE])
            end += OBJECT_CUE
        if self.slot_model:
            p = obs[:, end : end + k].reshape(b, k, 1)
            valid = self.valid(obs).unsqueeze(2)
            best = torch.where(valid, p, torch.full_like(p, -1.0)).amax(dim=1, keepdim=True)
            parts += [p, RELATIVE_SCALE * (p - best)]
        context = torch.cat(shared, dim=1).unsqueeze(1).expand(b, k, -1)
        return torch.cat([*parts, context], dim=2)

    def scores_and_residuals(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(b, top_k) raw scores (:data:`EMPTY_SCORE` for empty slots) and (b, top_k, 6)
        residuals, one per slot: with the pose cue, the slot's camera residual (clipped to
        the action's [-1, 1]) plus the network's correction, so that the camera's aim is
        where a residual starts, not something to learn ((b, top_k, 0) with no residual)."""
        inputs = self.slot_inputs(obs)
        out = self.net(inputs)  # (b, k, 7), or (b, k, 1) with no residual
        score = torch.where(self.valid(obs), out[..., 0], torch.full_like(out[..., 0], EMPTY_SCORE))
        residual = out[..., 1:]
        if self.cue and self.residual:  # the camera's aim, within bounds, plus what is learned
            residual = residual + inputs[..., SLOT : SLOT + SLOT_CUE].clamp(-1.0, 1.0)
        return score, residual

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        score, residuals = self.scores_and_residuals(obs)
        if not self.residual:  # the select mode's logits
            return score
        weight = torch.softmax(score / self.temperature, dim=1).unsqueeze(2)
        residual = (weight * residuals).sum(dim=1)
        return torch.cat([torch.tanh(score), residual], dim=1)

    def imitation_loss(
        self, obs: torch.Tensor, choice: torch.Tensor, residual: torch.Tensor | None = None
    ) -> torch.Tensor:
        """Behaviour-cloning loss: the cross-entropy of the demonstrated slot under the softmax
        of the scores (a choice is learned as an order of the slots, whatever the scores'
        scale), plus the squared miss of that slot's residual.

        Parameters
        ----------
        obs : (b, d) float
        choice : (b,) long
            The demonstrated slot.
        residual : (b, 6) float or None
            The demonstrated residual, action units (None in the ``select`` mode).
        """
        score, residuals = self.scores_and_residuals(obs)
        ce = nn.functional.cross_entropy(score, choice)
        if residual is None or not self.residual:
            return ce
        mine = residuals[torch.arange(len(choice)), choice]
        return ce + ((mine - residual) ** 2).mean()


def slot_policy_kwargs(
    base: dict[str, Any], top_k: int, cue: bool, slot_model: bool, residual: bool = True
) -> dict[str, Any]:
    """``policy_kwargs`` for a :class:`SlotScorer` policy: ``base``'s (``log_std_init``, the
    critic's ``net_arch``) with the extractor, an actor of no layers, no orthogonal init, and a
    scorer of its own for the critic. ``residual=False``: the ``select`` mode's (MaskablePPO),
    whose scores are the logits."""
    arch = base.get("net_arch", [64, 64])
    vf = arch.get("vf", [64, 64]) if isinstance(arch, dict) else list(arch)
    kwargs = {k: v for k, v in base.items() if k != "net_arch"}
    kwargs.update(
        features_extractor_class=SlotScorer,
        features_extractor_kwargs={
            "top_k": top_k,
            "cue": cue,
            "slot_model": slot_model,
            "residual": residual,
        },
        net_arch={"pi": [], "vf": vf},
        ortho_init=False,
        share_features_extractor=False,  # the critic's loss does not move the actor's scores
    )
    return kwargs


def fix_identity_head(sb3_model: Any) -> None:
    """Make the actor's linear head the identity and keep it so (the scorer's output is the
    action's mean)."""
    head = sb3_model.policy.action_net
    with torch.no_grad():
        head.weight.copy_(torch.eye(head.weight.shape[0], head.weight.shape[1]))
        head.bias.zero_()
    head.weight.requires_grad_(False)
    head.bias.requires_grad_(False)
