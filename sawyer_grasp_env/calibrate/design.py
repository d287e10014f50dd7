"""The simulated experiment a calibration is fitted on: every real grasp attempted in the
simulator at many parameter settings, with common random numbers.

Every grasp has a fixed pool of calibration errors, drawn once as standard normals ``z``
(:func:`crn_draws`, ``pool`` of them); at parameters ``theta`` the robot aims at the object moved
by ``pose_noise * z_xy`` and turned by ``yaw_noise * z_yaw``. Design point ``m``'s ``r``-th trial
takes the pool's draw ``(m * trials + r) mod pool``: the settings share their random numbers, so
the simulated success is smooth in the parameters (no fresh luck at every point), and across
the design each draw of the pool is used about equally, so the surrogate estimates the success
averaged over the pool, not over the one or two draws a point has. (Reusing the same two draws
at every point would fit their outcome, a step function, instead of the success probability.)
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from robot_core.feasibility import OBJECT_POSE
from sawyer_grasp_common.errors import InputError
from sawyer_grasp_env.calibrate.params import ParameterSpace, SimParams


@dataclass(frozen=True)
class CalibrationObject:
    """One object's real grasps and their outcomes.

    Attributes
    ----------
    source : str
        A bundled object's name or a mesh path (:func:`meshes.load`).
    scale : float
        The mesh file's unit in metres.
    name : str
        The object's name in tables (the leave-one-object-out folds).
    tips : (g, 4, 4) float
        The grasps' tip poses, object frame.
    widths : (g,) float
        Planned contact widths, m.
    successes, trials : (g,) int
        Real successes and judged trials of each grasp.
    slot : int
        The gripper's finger slot the grasps were tried with.
    object_xy : (2,) float
        Where the object stood in the trials, robot base frame, m.
    object_yaw : float
        Its yaw there, rad.
    """

    source: str
    scale: float
    name: str
    tips: np.ndarray
    widths: np.ndarray
    successes: np.ndarray
    trials: np.ndarray
    slot: int = 3
    object_xy: tuple[float, float] = (OBJECT_POSE[0], OBJECT_POSE[1])
    object_yaw: float = OBJECT_POSE[2]


@dataclass(frozen=True)
class SimSettings:
    """What every simulated attempt of a calibration shares (the parameters aside).

    Attributes
    ----------
    profile : {"fast", "reference"}
        The physics profile.
    place : bool
        Success is a place without toppling (else a lift).
    pregrasp_offset : float
        The sequence's pre-grasp offset, m.
    """

    profile: str = "fast"
    place: bool = False
    pregrasp_offset: float = 0.1

    def config(self, values: dict[str, float], obj: CalibrationObject) -> Any:
        """The :class:`sawyer_grasp_env.sim.SimConfig` at parameter ``values`` for ``obj``'s
        trials (its finger slot, where it stood)."""
        from analytic_planner.gripper import GripperSpec
        from robot_core.sequence import SequenceConfig
        from sawyer_grasp_env.sim.config import SimConfig, physics_profile

        base = SimConfig(
            physics=physics_profile(self.profile),
            place=self.place,
            gripper=GripperSpec(slot=obj.slot),
            object_xy=obj.object_xy,
            object_yaw=obj.object_yaw,
            sequence=SequenceConfig(pregrasp_offset=self.pregrasp_offset),
        )
        return SimParams(values).apply(base)


def crn_draws(seed: int, index: int, grasps: int, pool: int) -> np.ndarray:
    """(grasps, pool, 3) standard normals: the pool of calibration errors (x, y, yaw) of object
    ``index``'s grasps, shared by every parameter setting."""
    return np.random.default_rng([seed, index]).standard_normal((grasps, pool, 3))


def pool_indices(point: int, trials: int, pool: int) -> np.ndarray:
    """(trials,) int: the pool draws of design point ``point``'s trials.

    >>> pool_indices(3, 2, 4).tolist()
    [2, 3]
    """
    return np.asarray((point * trials + np.arange(trials)) % pool)


def simulate_point(
    obj: CalibrationObject, values: dict[str, float], settings: SimSettings, draws: np.ndarray
) -> np.ndarray:
    """(g, r) bool: each trial of each grasp of ``obj`` at parameter ``values``, its
    calibration error ``draws`` (g, r, 3) scaled by the values' ``pose_noise`` and
    ``yaw_noise``. A module-level function: a worker process runs it."""
    import meshes
    from sawyer_grasp_env.sim import GraspSimulator

    loaded = meshes.load(obj.source, scale=obj.scale)
    cfg = settings.config(values, obj)
    out = np.zeros(draws.shape[:2], dtype=bool)
    with GraspSimulator(loaded.mesh, cfg, visuals=False) as sim:
        for g, (T_obj_tip, width) in enumerate(zip(obj.tips, obj.widths, strict=True)):
            for r, (zx, zy, zyaw) in enumerate(draws[g]):
                T_believed = sim.object_pose_off_by(
                    cfg.pose_noise * zx, cfg.pose_noise * zy, cfg.yaw_noise * zyaw
                )
                outcome = sim.execute(T_believed @ T_obj_tip, float(width), T_world_obj=T_believed)
                out[g, r] = bool(outcome.placed_upright) if cfg.place else outcome.lifted
    return out


def run_design(
    objects: list[CalibrationObject],
    space: ParameterSpace,
    theta: np.ndarray,
    settings: SimSettings,
    trials: int,
    seed: int,
    backend: Any,
    progress: Callable[[int], None] | None = None,
    pool: int = 128,
    first: int = 0,
) -> np.ndarray:
    """(m, G, r) bool: every grasp (all objects' in order) at every design point ``theta``
    (m, d), ``trials`` trials each from the grasps' pools of ``pool`` common draws (see the
    module notes); one task per (point, object) on ``backend``
    (:class:`sawyer_grasp_common.parallel.Backend`). ``progress`` is called with the attempts each
    finished task ran. ``first`` numbers the points from there (a later stage of the same
    design continues through the pools)."""
    from sawyer_grasp_common.parallel import run_tasks

    if trials < 1:
        raise InputError(f"trials per design point must be >= 1, got {trials}")
    sizes = [len(o.tips) for o in objects]
    starts = np.concatenate([[0], np.cumsum(sizes)])
    draws = [crn_draws(seed, i, n, pool) for i, n in enumerate(sizes)]
    tasks = [
        (obj, space.values(t), settings, draws[i][:, pool_indices(first + m, trials, pool)])
        for m, t in enumerate(np.atleast_2d(theta))
        for i, obj in enumerate(objects)
    ]
    out = np.zeros((len(tasks) // len(objects), starts[-1], trials), dtype=bool)
    for k, result in run_tasks(simulate_point, tasks, backend):
        m, i = divmod(k, len(objects))
        out[m, starts[i] : starts[i + 1]] = result
        if progress:
            progress(result.size)
    return out
