"""The env's offer: which of an object's candidates an episode puts in its slots.

The candidates (object frame) are moved into the world under the believed object pose and ranked
by the configured metric, with gravity for the episode's resting pose. A candidate is offered
when it approaches from above, is in force closure, keeps the gripper clear of the table (the
planner's check, :func:`analytic_planner.candidates.clears_table`, each with its own width; the
three together are :func:`sawyer_grasp_env.candidates.offerable`, which the object's candidate
budget counts per resting pose), its grasp sequence passes the robot's motion check
(:mod:`robot_core.feasibility`) and the simulated arm reaches its pre-grasp: the first ``top_k``
such, best first.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from typing import Any

import numpy as np

from analytic_planner.ranking import rank_order
from sawyer_grasp_env.candidates import ObjectCandidates, offerable
from sawyer_grasp_env.config import EnvConfig
from sawyer_grasp_env.observation import candidate_features


def offer(
    c: ObjectCandidates, sim: Any, T_believed: np.ndarray, pose: int, cfg: EnvConfig
) -> list[dict[str, Any]]:
    """The offered candidates, best first: per slot ``index`` (into ``c``), the three scores
    (gravity for resting pose ``pose``, N), ``width`` (m), ``T_world_tip`` and ``T_obj_tip``
    ((4, 4)) and ``features`` (the slot's observation numbers).

    Parameters
    ----------
    c : ObjectCandidates
    sim : GraspSimulator
        The object's simulator (motion check, pre-grasp reach).
    T_believed : (4, 4) float
        The believed object pose in the world.
    pose : int
        The episode's stable resting pose (an index of ``c.stable_poses``).
    """
    T_world = c.grasps.in_frame(T_believed).T_obj_tip  # the tip poses in the world
    gravity = c.pose_gravity_resistance[pose]
    order = rank_order(gravity, c.ferrari_canny, c.robust_force_closure, cfg.metric, cfg.weights)
    chosen = first_feasible(sim, T_world, T_believed, _eligible(c, T_world, order, cfg), cfg)
    return [
        {
            "index": i,
            "gravity_resistance": float(gravity[i]),
            "ferrari_canny": float(c.ferrari_canny[i]),
            "robust_force_closure": float(c.robust_force_closure[i]),
            "width": float(c.width[i]),
            "T_world_tip": T_world[i],
            "T_obj_tip": c.T_obj_tip[i],
            "features": candidate_features(c, gravity, i, T_world[i], T_believed),
        }
        for i in chosen
    ]


def _eligible(
    c: ObjectCandidates, T_world: np.ndarray, order: np.ndarray, cfg: EnvConfig
) -> Iterator[int]:
    """The candidates of ``order`` that approach from above, are in force closure and clear
    the table (:func:`sawyer_grasp_env.candidates.offerable`); the table check is asked
    lazily, only as far as the slots need (a few dozen of the thousands of candidates)."""
    return offerable(
        T_world,
        c.width,
        c.force_closure,
        order,
        cfg.sim.gripper,  # the simulated gripper's slot, as the candidates were planned
        table_z=cfg.sim.table_height,
        travel=cfg.sim.sequence.pregrasp_offset,
    )


def first_feasible(
    sim: Any, T_world: np.ndarray, T_believed: np.ndarray, eligible: Iterator[int], cfg: EnvConfig
) -> list[int]:
    """The first ``cfg.top_k`` of ``eligible`` (candidate indices, best first) the executor
    will try: their sequences pass the motion check (under the believed object pose, as the
    attempt is aimed) and, as the attempt's first step, the simulated arm's inverse kinematics
    reaches the pre-grasp.

    The motion checks run for twice the open slots at a time (one batch, at about the cost of
    one check); the pre-grasp reach is asked, in ranking order, of those that pass until the
    slots are full: the same candidates as asking each in turn."""
    from robot_core.sequence import grasp_sequence

    need, tolerance = cfg.top_k, cfg.sim.ik_tolerance
    kept: list[int] = []
    while len(kept) < need:
        batch = list(itertools.islice(eligible, 2 * (need - len(kept))))
        if not batch:
            break
        if sim.cfg.check_motion:
            seqs = [grasp_sequence(T_world[i], sim.cfg.motion, place=sim.cfg.place) for i in batch]
            verdicts = sim.feasibility_many(seqs, T_believed)
            batch = [i for i, v in zip(batch, verdicts, strict=True) if v.ok]
        for i in batch:
            if sim.pregrasp_reach(T_world[i]) <= tolerance:
                kept.append(i)
                if len(kept) == need:
                    break
    return kept


def offer_model_inputs(
    model: Any, offered: list[dict[str, Any]], mesh: Any, gripper: Any
) -> np.ndarray:
    """(k, f) float: a success model's inputs for ``k`` offered candidates (:func:`offer`'s
    dicts), with what the pads meet under the believed object pose when the model uses
    geometry (the attempt is aimed with that pose; the features depend only on which way is
    up, which the calibration error's x, y and yaw leave as it is).

    Parameters
    ----------
    model : analytic_planner.learned.SuccessModel
    offered : list of dict
    mesh : trimesh.Trimesh
        The object, metres, object frame.
    gripper : GripperSpec
        The simulated gripper (its pads' faces).
    """
    from analytic_planner.learned import model_inputs

    features = np.array([o["features"] for o in offered])
    geometry = None
    if model.uses_geometry:
        from analytic_planner.pad_geometry import pad_geometry

        T_obj_tip = np.array([o["T_obj_tip"] for o in offered])
        T_world_tip = np.array([o["T_world_tip"] for o in offered])
        R_believed = (T_world_tip @ np.linalg.inv(T_obj_tip))[:, :3, :3]
        geometry = pad_geometry(mesh, T_obj_tip, R_believed, gripper)
    return model_inputs(features, mesh.extents, geometry)
