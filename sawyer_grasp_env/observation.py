"""The env's state observation from the episode's offer and belief (pure numpy).

Layout (:mod:`sawyer_grasp_env.env` documents each number): ``top_k`` slots of
:data:`SLOT` candidate features, best first (zeros for an empty slot), then
:data:`OBJECT_FEATURES` object numbers, then with the pose cue ``top_k`` times
:data:`~sawyer_grasp_env.pose_cue.SLOT_CUE` and :data:`~sawyer_grasp_env.pose_cue.OBJECT_CUE`
numbers, then with a slot model ``top_k`` success probabilities; everything clipped to
[-10, 10].
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from analytic_planner.features import FEATURE_NAMES, grasp_features
from sawyer_grasp_env.candidates import ObjectCandidates
from sawyer_grasp_env.pose_cue import OBJECT_CUE, SLOT_CUE

#: Numbers per candidate slot.
SLOT = len(FEATURE_NAMES)
#: Numbers about the object.
OBJECT_FEATURES = 8
#: The observation's bound (each number is clipped to it).
BOUND = 10.0


def state_size(top_k: int, cue: bool, slot_model: bool = False) -> int:
    """Length of the state observation."""
    cue_size = top_k * SLOT_CUE + OBJECT_CUE if cue else 0
    return top_k * SLOT + OBJECT_FEATURES + cue_size + (top_k if slot_model else 0)


def object_numbers(
    extents: np.ndarray, T_believed: np.ndarray, workspace_centre: np.ndarray
) -> np.ndarray:
    """(8,) float: the object's extents (decimetres), its believed position relative to
    ``workspace_centre`` (decimetres, world frame), cos and sin of its believed yaw."""
    yaw = math.atan2(T_believed[1, 0], T_believed[0, 0])
    return np.concatenate(
        [
            np.asarray(extents) * 10,
            (T_believed[:3, 3] - workspace_centre) * 10,
            [math.cos(yaw), math.sin(yaw)],
        ]
    )


def cue_numbers(
    offsets: np.ndarray, valid: bool, rmse: float, top_k: int, clip: float
) -> np.ndarray:
    """(6 top_k + 2,) float: the pose cue block: the offered slots' camera residuals
    ((n, 6), clipped to ``clip``), zeros for the empty slots, then whether the fit is trusted
    and its RMSE (m in, mm out; 0 without a fit)."""
    block = np.zeros(top_k * SLOT_CUE + OBJECT_CUE)
    flat = np.clip(offsets, -clip, clip).ravel()
    block[: flat.size] = flat
    block[-2:] = (float(valid), 1000 * rmse if math.isfinite(rmse) else 0.0)
    return block


def state_observation(
    slots: Sequence[np.ndarray],
    top_k: int,
    objects: np.ndarray,
    cue: np.ndarray | None,
    success: np.ndarray | None = None,
) -> np.ndarray:
    """(state_size,) float32: the offered slots' features ((17,) each, best first), the
    object numbers, the cue block (None: no pose cue) and the slot model's P(success) of each
    offered slot ((n,); 0 for the empty slots; None: no slot model), clipped to [-10, 10]."""
    obs = np.zeros(state_size(top_k, cue is not None, success is not None), dtype=np.float32)
    for k, features in enumerate(slots):
        obs[k * SLOT : (k + 1) * SLOT] = features
    end = top_k * SLOT + OBJECT_FEATURES
    obs[top_k * SLOT : end] = objects
    if cue is not None:
        obs[end : end + cue.size] = cue
        end += cue.size
    if success is not None:
        obs[end : end + len(success)] = success
    return np.clip(obs, -BOUND, BOUND)


def candidate_features(
    c: ObjectCandidates,
    gravity: np.ndarray,
    i: int,
    T_world_tip: np.ndarray,
    T_world_obj: np.ndarray,
) -> np.ndarray:
    """The observation slot of candidate ``i``: :func:`analytic_planner.features.grasp_features`
    (the module docstring's table), the one definition shared with datasets and learned models.

    Parameters
    ----------
    c : ObjectCandidates
    gravity : (n,) float
        Each candidate's gravity resistance for the episode's resting pose, N.
    i : int
    T_world_tip : (4, 4) float
        The candidate's tip pose in the world (believed object pose).
    T_world_obj : (4, 4) float
        The believed object pose.

    Returns
    -------
    (17,) float32
    """
    return grasp_features(
        float(gravity[i]),
        float(c.ferrari_canny[i]),
        float(c.robust_force_closure[i]),
        float(c.width[i]),
        c.points[i],
        T_world_tip,
        T_world_obj[:3, :3],
    )
