"""Scripted policies for SawyerGrasp-v0: the baselines a learned policy has to beat.

- ``random``: a uniformly random action (from the action space, seeded).
- ``analytic:METRIC``: the best offered candidate by METRIC (gravity, ferrari_canny,
  robust_force_closure, combined), ranked by the planner's own function
  (:func:`analytic_planner.ranking.rank_order`), no residual.
- ``predictor:PATH``: the offered candidate of highest P(success) by a learned success model
  (:mod:`analytic_planner.learned`; ``predictor:shipped`` is the shipped one), no residual.
- ``corrected:METRIC`` (or ``corrected:POLICY``, e.g. ``corrected:predictor:shipped``): as
  ``analytic:METRIC`` (or the selection policy), with the residual that aims the tip where the
  wrist camera sees the object (:attr:`SawyerGraspEnv.camera_residuals`, clipped to the action's
  range): the pose cue followed in full, by hand (needs ``pose_cue="camera"`` and a residual
  action mode). What a residual policy that learned to read the cue should at least match.
- ``oracle``: tries every offered candidate in simulation from the episode's state
  (:meth:`SawyerGraspEnv.simulate_candidate`) and takes the first that succeeds: the upper bound
  of selection.
- ``oracle:residual``: as ``oracle``, and where a candidate fails as offered, also tries it with
  ``RESIDUAL_ORACLE_DRAWS`` random residuals (uniform within ``RESIDUAL_ORACLE_SCALE`` of the
  action's range, drawn from the episode's generator): in hindsight, how much small pose
  corrections could add (a lower bound of what the best residual could do, since only a few are
  tried; in the ``residual`` mode, on the top candidate alone).

``pretrained:NAME`` (one shipped in ``agents/pretrained/NAME/``; ``residual-camera`` reads the
camera's pose cue, ``select-residual-slots`` also the shipped success model's P of each slot,
``select-slots`` that P alone, ``select-residual-mlp`` neither) and ``pretrained`` (the best of
them on held-out objects, :data:`PRETRAINED_DEFAULT`) act in the env they were trained in.

A policy is a callable ``(env, obs, rng) -> action`` on the unwrapped env.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from analytic_planner.ranking import METRICS, REGISTRY, learned_order, rank_scores
from sawyer_grasp_common.errors import InputError

Policy = Callable[[Any, Any, np.random.Generator], Any]

#: Residuals ``oracle:residual`` tries on each candidate that fails as offered.
RESIDUAL_ORACLE_DRAWS = 8
#: Their size, a fraction of the action's range (0.5: up to 1 cm and 7.5 degrees per axis).
RESIDUAL_ORACLE_SCALE = 0.5


def action_for(env: Any, k: int, residual: np.ndarray | None = None) -> Any:
    """The action choosing offered candidate ``k`` with ``residual`` ((6,), action units; none
    by default), in the env's action mode (:class:`sawyer_grasp_env.actions.ActionCodec`)."""
    from sawyer_grasp_env.actions import ActionCodec

    return ActionCodec(env.config.action_mode, env.config.top_k).encode(k, residual)


def random_policy(env: Any, obs: Any, rng: np.random.Generator) -> Any:
    """A random action (the action space is seeded from ``rng``)."""
    env.action_space.seed(int(rng.integers(2**31)))
    return env.action_space.sample()


def analytic_policy(metric: str) -> Policy:
    """The best offered candidate by ``metric``, no residual."""
    if metric not in METRICS:
        raise InputError(
            f"analytic policy metric must be one of {', '.join(METRICS)}, got {metric!r}"
        )

    def act(env: Any, obs: Any, rng: np.random.Generator) -> Any:
        return action_for(env, _best_by(env, metric))

    return act


def _best_by(env: Any, metric: str) -> int:
    """The offered candidate ranked first by ``metric`` (0 when none is offered)."""
    offered = env.offered
    if not offered:
        return 0
    scores = {m.score: np.array([o[m.score] for o in offered]) for m in REGISTRY.values()}
    return int(rank_scores(scores, metric, env.config.weights)[0])


def corrected_policy(chooser: str) -> Policy:
    """The candidate ``chooser`` picks (a metric, as ``analytic:METRIC`` picks, or a selection
    policy's name such as ``predictor:shipped``), aimed where the camera sees the object."""
    from sawyer_grasp_env.actions import ActionCodec

    pick = policy_named(f"analytic:{chooser}" if chooser in METRICS else chooser)

    def act(env: Any, obs: Any, rng: np.random.Generator) -> Any:
        if env.config.action_mode == "select" or env.config.pose_cue != "camera":
            raise InputError(
                "corrected:METRIC needs the env's pose cue (--pose-cue camera) and a residual "
                "action mode (select_residual or residual)"
            )
        if not env.offered:
            return action_for(env, 0)
        codec = ActionCodec(env.config.action_mode, env.config.top_k)
        # the residual mode always takes the top slot: nothing to choose
        k = 0 if codec.mode == "residual" else codec.decode(pick(env, obs, rng))[0]
        return action_for(env, k, np.clip(env.camera_residuals[k], -1.0, 1.0))

    return act


def oracle_policy(env: Any, obs: Any, rng: np.random.Generator) -> Any:
    """The first offered candidate that succeeds in simulation from this state (else the top)."""
    return _first_success(env, rng, draws=0)


def residual_oracle_policy(env: Any, obs: Any, rng: np.random.Generator) -> Any:
    """The first (candidate, residual) that succeeds in simulation from this state: each
    offered candidate as offered, then with ``RESIDUAL_ORACLE_DRAWS`` random residuals; else
    the top candidate as offered."""
    if env.config.action_mode == "select":
        raise InputError("oracle:residual needs the select_residual or residual action mode")
    return _first_success(env, rng, draws=RESIDUAL_ORACLE_DRAWS)


def _first_success(env: Any, rng: np.random.Generator, draws: int) -> Any:
    """Try each offered candidate (the top one alone in the ``residual`` mode) as offered,
    then with ``draws`` random residuals, and act on the first success (else the top)."""
    n = len(env.offered)
    for k in range(min(1, n) if env.config.action_mode == "residual" else n):
        # float32 as in the action, so that step() meets exactly the residual tried here
        tries = rng.uniform(-RESIDUAL_ORACLE_SCALE, RESIDUAL_ORACLE_SCALE, (draws, 6))
        for residual in (None, *tries.astype(np.float32)):
            if env.is_success(env.simulate_candidate(k, residual)):
                return action_for(env, k, residual)
    return action_for(env, 0)


def predictor_policy(path: str) -> Policy:
    """The offered candidate the success model rates highest (``path``: a model file or
    ``shipped``), no residual."""
    from analytic_planner.learned import load_model

    model = load_model(path)

    def act(env: Any, obs: Any, rng: np.random.Generator) -> Any:
        offered = env.offered
        if not offered:
            return action_for(env, 0)
        p = model.predict(offer_inputs(model, env))
        fc = np.array([o["ferrari_canny"] for o in offered])
        rfc = np.array([o["robust_force_closure"] for o in offered])
        return action_for(env, int(learned_order(p, fc, rfc)[0]))

    return act


def offer_inputs(model: Any, env: Any) -> np.ndarray:
    """(k, f) float: the success model's inputs for the env's ``k`` offered candidates
    (:func:`sawyer_grasp_env.offer.offer_model_inputs`)."""
    from sawyer_grasp_env.offer import offer_model_inputs

    return offer_model_inputs(model, env.offered, env.simulator.mesh, env.config.sim.gripper)


def model_policy(path: str) -> Policy:
    """A trained model's deterministic action (masked for MaskablePPO)."""
    from agents.algorithms import load_model

    model = load_model(path)

    def act(env: Any, obs: Any, rng: np.random.Generator) -> Any:
        kwargs = {"action_masks": env.action_masks()} if "Maskable" in type(model).__name__ else {}
        action, _ = model.predict(obs, deterministic=True, **kwargs)
        return action

    return act


#: The shipped policies, each in its folder with its run record (agents/pretrained/README.md).
PRETRAINED_DIR = Path(__file__).resolve().parent / "pretrained"
#: What ``pretrained`` names: the shipped policy that does best on held-out objects (README
#: Results: 0.83 on 300 seeded ``random_urdfs:test`` episodes, where the first shipped policy,
#: now ``pretrained:select-residual-mlp``, scores 0.63).
PRETRAINED_DEFAULT = "select-residual-slots"


def pretrained_path(name: str) -> Path:
    """The model file of ``pretrained`` (:data:`PRETRAINED_DEFAULT`) or ``pretrained:NAME``
    (the one shipped in ``agents/pretrained/NAME/``).

    Raises
    ------
    InputError
        No such policy shipped, naming those that are.
    """
    folder = PRETRAINED_DEFAULT if name == "pretrained" else name.split(":", 1)[1]
    path = PRETRAINED_DIR / folder / "model.zip"
    if not path.is_file():
        shipped = sorted(p.parent.name for p in PRETRAINED_DIR.glob("*/model.zip"))
        raise InputError(
            f"no pretrained policy shipped at {path} (shipped: pretrained"
            + "".join(f", pretrained:{s}" for s in shipped)
            + ")"
        )
    return path


def policy_named(name: str) -> Policy:
    """``random``, ``oracle``, ``oracle:residual``, ``analytic:METRIC``, ``corrected:METRIC``,
    ``predictor:PATH``, ``pretrained:NAME``,
    ``pretrained`` or a model file (.zip).

    Raises
    ------
    InputError
        Any other name, with the choices.
    """
    if name == "random":
        return random_policy
    if name == "oracle":
        return oracle_policy
    if name == "oracle:residual":
        return residual_oracle_policy
    if name.startswith("analytic:"):
        return analytic_policy(name.split(":", 1)[1])
    if name.startswith("corrected:"):
        return corrected_policy(name.split(":", 1)[1])
    if name.startswith("predictor:"):
        return predictor_policy(name.split(":", 1)[1])
    if name == "pretrained" or name.startswith("pretrained:"):
        return model_policy(str(pretrained_path(name)))
    if name.endswith(".zip"):
        return model_policy(name)
    raise InputError(
        f"unknown policy {name!r}; expected random, oracle, oracle:residual, analytic:METRIC, "
        "corrected:METRIC "
        f"({', '.join(METRICS)}), predictor:PATH|shipped, pretrained[:NAME] or a model file "
        "(.zip)"
    )
