"""Real outcomes for a calibration: course grasp-data files with ``results``, and the trial logs
of ``sawyer-grasp replay --log`` with their plans. Every check of the input happens here, before
anything is simulated."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from sawyer_grasp_common.errors import InputError
from sawyer_grasp_env.calibrate.design import CalibrationObject


def from_grasp_data(item: str, scale: float = 1.0, slot: int = 3) -> CalibrationObject:
    """``OBJECT:FILE.npz`` (as ``report --grasp-data``): OBJECT a bundled name or a mesh path,
    FILE a course grasp-data file with ``results``, tried in finger ``slot``; the contacts must
    lie on the mesh."""
    import meshes
    from analytic_planner.grasp_data import load_grasp_data, off_surface

    obj, sep, path = item.rpartition(":")
    if not sep or not obj or not path:
        raise InputError(f"--grasp-data expects OBJECT:FILE.npz, got {item!r}")
    loaded = meshes.load(obj, scale=scale)
    data = load_grasp_data(path)
    if data.results is None:
        raise InputError(f"{path}: no 'results' (the real trials' 0/1 outcomes) to calibrate on")
    if far := off_surface(data, loaded.mesh):
        raise InputError(f"{path} does not belong to {obj}: {far}")
    n = data.results.shape[1]
    return CalibrationObject(
        obj,
        scale,
        loaded.name,
        data.tips,
        data.widths,
        data.results.sum(axis=1),
        np.full(len(data.results), n),
        slot,
    )


def from_log(item: str, place: bool) -> CalibrationObject:
    """``LOG.jsonl`` or ``LOG.jsonl:PLAN.json``: a replay's trial log, with its plan (by
    default the one its header names). The plan must be the log's (sha256), its mesh the
    plan's; the object stands where the plan's robot check had it; trials cut short by the
    robot, the link or the operator are not outcomes. With
    ``place``, a trial's outcome is its place (upright), judged trials only."""
    from analytic_planner.gripper import GripperSpec
    from analytic_planner.plan_file import load_plan, load_plan_mesh
    from robot_core.feasibility import plan_object_pose
    from robot_core.outcome import INTERRUPTIONS
    from robot_core.trial_log import read_log

    log_path, sep, plan_path = item.partition(":")
    log = read_log(log_path)
    plan_file = Path(plan_path) if sep else Path(str(log.header.get("plan", "")))
    if not plan_file.is_file():
        raise InputError(f"{log_path}: its plan {plan_file} is not there (give LOG:PLAN.json)")
    digest = hashlib.sha256(plan_file.read_bytes()).hexdigest()
    if log.header.get("plan_sha256") != digest:
        raise InputError(f"{log_path} is not a log of {plan_file} (the plan's sha256 differs)")
    plan = load_plan(plan_file)
    loaded = load_plan_mesh(plan)
    if loaded.sha256 != plan.mesh_sha256:
        raise InputError(f"{plan_file}: its mesh {plan.mesh_path} is not the one it was made for")
    cut_short = {f.value for f in INTERRUPTIONS}
    wins: dict[int, list[bool]] = {}
    for t in log.trials:
        judged = t.get("failure") not in cut_short and int(t["grasp"]) < len(plan.grasps)
        if judged and (not place or t.get("placed_upright") is not None or not t["lifted"]):
            wins.setdefault(int(t["grasp"]), []).append(
                bool(t["placed_upright"]) if place else bool(t["lifted"])
            )
    if not wins:
        raise InputError(f"{log_path}: no judged trial outcomes to calibrate on")
    grasps = sorted(wins)
    return CalibrationObject(
        str(loaded.path),
        loaded.scale,
        plan.object_name,
        np.stack([plan.grasps[g].T_obj_tip for g in grasps]),
        np.array([plan.grasps[g].width for g in grasps]),
        np.array([sum(wins[g]) for g in grasps]),
        np.array([len(wins[g]) for g in grasps]),
        GripperSpec.from_settings(plan.settings.get("gripper", {})).slot,
        *plan_object_pose(plan.settings),
    )
