"""``sawyer-grasp simulate``: plan files and course data, JSON output, mesh mismatch, frames."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import meshes
from analytic_planner.poses import tip_poses_from_contacts
from sawyer_grasp_cli import main

KEYS = {
    "index",
    "trials",
    "lift_success_rate",
    "place_success_rate",
    "failures",
    "collided_before_closing",
    "mean_slip",
    "mean_contact_error",
    "mean_grip_force",
    "max_ik_error",
}


@pytest.fixture(scope="module")
def cube_plan(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sim") / "cube.json"
    assert (
        main(
            [
                "plan",
                "--object",
                "cube",
                "--top",
                "2",
                "--candidates",
                "200",
                "--mc-samples",
                "50",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    return out


def test_simulate_a_plan_as_json(cube_plan: Path, capsys: pytest.CaptureFixture[str]) -> None:
    capsys.readouterr()
    assert (
        main(
            [
                "simulate",
                "--plan",
                str(cube_plan),
                "--trials",
                "2",
                "--pose-noise",
                "0.003",
                "--json",
            ]
        )
        == 0
    )
    rows = json.loads(capsys.readouterr().out)
    assert len(rows) == 2 and all(set(r) == KEYS for r in rows)
    assert all(r["trials"] == 2 and r["lift_success_rate"] == 1.0 for r in rows)
    assert all(r["place_success_rate"] == 1.0 for r in rows)


def test_course_grasp_data_and_frames(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    P = np.array(
        [[[0.0, -0.025, 0.0], [0.0, 0.025, 0.0]], [[-0.025, 0.0, 0.005], [0.025, 0.0, 0.005]]]
    )
    N = np.array([[[0, -1.0, 0], [0, 1.0, 0]], [[-1.0, 0, 0], [1.0, 0, 0]]])
    grasps = tmp_path / "cube.npz"
    np.savez(grasps, grasp_vertices=P, normals=N, tip_poses=tip_poses_from_contacts(P))
    frames = tmp_path / "frames"
    args = [
        "simulate",
        "--object",
        "cube",
        "--grasps",
        str(grasps),
        "--no-place",
        "--frames",
        str(frames),
    ]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "lift" in out and out.count("1.00") >= 2
    assert sorted(p.name for p in frames.iterdir()) == ["cube-grasp0.png", "cube-grasp1.png"]


def test_plan_for_another_mesh_is_reported_not_simulated(
    cube_plan: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    capsys.readouterr()
    assert (
        main(
            [
                "simulate",
                "--plan",
                str(cube_plan),
                "--mesh",
                str(meshes.bundled_path("nozzle")),
                "--json",
            ]
        )
        == 0
    )
    captured = capsys.readouterr()
    rows = json.loads(captured.out)
    assert all(
        r["failures"] == {"mesh mismatch": 1} and r["lift_success_rate"] == 0.0 for r in rows
    )
    assert "sha256 differs" in captured.err


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--trials", "1"], "give --plan"),
        (["--plan", "missing.json"], "plan file not found"),
        (["--object", "cube", "--grasps", "missing.npz"], "grasp file not found"),
    ],
)
def test_bad_input_is_one_line(
    args: list[str], match: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["simulate", *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and match in err[0]


def test_json_on_stdout_is_clean_in_a_real_process(cube_plan: Path) -> None:
    """PyBullet prints from C; the command keeps that off standard output."""
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "sawyer_grasp_cli", "simulate", "--plan", str(cube_plan), "--json"]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True)
    rows = json.loads(out.stdout)
    assert len(rows) == 2 and "pybullet" not in out.stdout


def test_env_command_prints_both_baselines(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["env", "--episodes", "2"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].split()[:3] == ["policy", "episodes", "success"]
    assert [row.split()[0] for row in lines[1:]] == ["top", "random"]
    assert main(["env", "--episodes", "0"]) == 2


def test_frames_can_show_the_collision_parts(tmp_path: Path) -> None:
    """With --frames-collision the object is drawn as its convex parts: the object URDF's
    visuals are the collision part files (a compound of two boxes here)."""
    import xml.etree.ElementTree as ET

    import trimesh

    from sawyer_grasp_env.sim import GraspSimulator, SimConfig

    a = trimesh.creation.box((0.06, 0.05, 0.02))
    b = trimesh.creation.box((0.02, 0.05, 0.05))
    b.apply_translation((0.02, 0.0, 0.03))
    ell = trimesh.boolean.union([a, b], engine="manifold")
    for show in (False, True):
        with GraspSimulator(ell, SimConfig(show_collision=show)) as sim:
            root = ET.parse(sim.ids.obj_shapes.urdf).getroot()
        parts = [m.get("filename") for m in root.iterfind(".//collision/geometry/mesh")]
        visuals = [m.get("filename") for m in root.iterfind(".//visual/geometry/mesh")]
        assert len(parts) >= 2
        assert (visuals == parts) == show and len(visuals) == (len(parts) if show else 1)


def test_frames_collision_needs_frames(capsys: pytest.CaptureFixture[str]) -> None:
    args = ["simulate", "--object", "cube", "--grasps", "x.npz", "--frames-collision"]
    assert main(args) == 2
    assert "--frames DIR" in capsys.readouterr().err


def test_env_command_names_left_out_objects_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import trimesh

    for name, edge in (("cube", 0.05), ("huge", 0.4)):
        box = trimesh.creation.box((edge, edge, edge))
        (tmp_path / f"{name}.obj").write_text(trimesh.exchange.obj.export_obj(box))
    assert main(["env", "--objects", str(tmp_path), "--episodes", "1"]) == 0
    err = capsys.readouterr().err.splitlines()
    notes = [line for line in err if "leaving out" in line]
    assert len(notes) == 1 and notes[0].startswith("warning: SawyerGrasp-v0: leaving out")
    assert "huge.obj" in notes[0] and "too large or too small" in notes[0]
