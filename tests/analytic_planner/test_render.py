"""Plan pictures: what a panel shows."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import meshes
from analytic_planner.gripper import GripperSpec
from analytic_planner.plan_file import load_plan
from analytic_planner.render import _gripper_lines, panel_limits
from sawyer_grasp_cli import main

QUICK = ["--candidates", "120", "--mc-samples", "50", "--robust-samples", "10"]


def test_a_panel_shows_the_whole_gripper_and_the_object(tmp_path: Path) -> None:
    """The panel cube contains the object's bounds and every drawn gripper point (the body
    reaches 14 cm behind the tip: framed on the object alone it was cut off)."""
    out = tmp_path / "pawn.json"
    assert main(["plan", "--object", "pawn", "--top", "3", *QUICK, "--out", str(out)]) == 0
    plan = load_plan(out)
    mesh = meshes.load("pawn").mesh
    spec = GripperSpec.from_settings(plan.settings["gripper"])
    for g in plan.grasps:
        R, t = g.T_obj_tip[:3, :3], g.T_obj_tip[:3, 3]
        points = np.concatenate([seg @ R.T + t for seg in _gripper_lines(g, spec)])
        centre, radius = panel_limits(np.asarray(mesh.bounds), points)
        for p in (*mesh.bounds, *points):
            assert np.all(np.abs(p - centre) <= radius + 1e-12)
        span = np.vstack([points, mesh.bounds])
        assert radius < 0.6 * float(np.max(span.max(axis=0) - span.min(axis=0)))  # no waste
