"""Real-looking outcomes made by the simulator at known parameters: what a calibration must
fit back (the recovery tests and the README's worked example)."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from sawyer_grasp_common.errors import InputError
from sawyer_grasp_env.calibrate.design import (
    CalibrationObject,
    SimSettings,
    crn_draws,
    simulate_point,
)
from sawyer_grasp_env.calibrate.params import NAMES, ParameterSpace


def synthetic_outcomes(
    objects: list[CalibrationObject],
    truth: dict[str, float],
    settings: SimSettings,
    trials: int,
    seed: int,
) -> list[CalibrationObject]:
    """``objects`` with their outcomes replaced by ``trials`` simulated trials of each grasp at
    the parameters ``truth`` (the others at their defaults), calibration errors drawn from
    ``seed`` (use another seed than the calibration's: real trials do not share its draws)."""
    unknown = sorted(set(truth) - set(NAMES))
    if unknown:
        raise InputError(f"unknown simulator parameters {unknown}: expected among {NAMES}")
    space = ParameterSpace()
    values = {**space.values(space.centre), **truth}
    out = []
    for i, obj in enumerate(objects):
        wins = simulate_point(obj, values, settings, crn_draws(seed, i, len(obj.tips), trials))
        # (a pool of exactly ``trials`` draws: each real trial its own calibration error)
        out.append(replace(obj, successes=wins.sum(axis=1), trials=np.full(len(wins), trials)))
    return out


def course_file(obj: CalibrationObject, path: Any, contacts: np.ndarray | None = None) -> None:
    """Write ``obj``'s grasps and outcomes as a course grasp-data file: ``contacts`` (g, 2, 3),
    object frame (default: half the width either side of the tip along its closing axis, which
    is on the surface for a centred grasp), normals zero (a calibration reads ``tip_poses``
    and ``results``, and checks the contacts lie on the mesh)."""
    if contacts is None:
        contacts = np.repeat(obj.tips[:, None, :3, 3], 2, axis=1)
        y = obj.tips[:, :3, 1]
        contacts[:, 0] -= 0.5 * obj.widths[:, None] * y
        contacts[:, 1] += 0.5 * obj.widths[:, None] * y
    results = np.zeros((len(obj.tips), int(obj.trials.max())), dtype=np.int64)
    for g, (k, n) in enumerate(zip(obj.successes, obj.trials, strict=True)):
        results[g, :k] = 1
        results[g, n:] = 0
    np.savez(
        path,
        grasp_vertices=contacts,
        normals=np.zeros_like(contacts),
        tip_poses=obj.tips,
        results=results,
    )
