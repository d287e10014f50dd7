"""``sawyer-grasp score``: table and JSON output, consistency with the API, clean errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

import meshes
from analytic_planner import ferrari_canny, force_closure, gravity_resistance
from sawyer_grasp_cli import main

KEYS = {
    "index",
    "width",
    "force_closure",
    "gravity_resistance",
    "ferrari_canny",
    "ferrari_canny_mc",
    "robust_force_closure",
    "robust_force_closure_stderr",
    "real_success_rate",
}


@pytest.fixture
def cube_grasps(tmp_path: Path) -> Path:
    """Course-format file for the cube: a face-centre grasp, a near-edge one, an infeasible one."""
    gv = np.array(
        [
            [[0.0, -0.025, 0.0], [0.0, 0.025, 0.0]],
            [[0.0, -0.025, 0.02], [0.0, 0.025, 0.02]],
            [[0.0, -0.025, 0.0], [0.025, 0.0, 0.0]],
        ]
    )
    normals = np.array(
        [[[0, -1.0, 0], [0, 1.0, 0]], [[0, -1.0, 0], [0, 1.0, 0]], [[0, -1.0, 0], [1.0, 0, 0]]]
    )
    results = np.array([[1, 1, 1, 0], [1, 0, 0, 0], [0, 0, 0, 0]])
    path = tmp_path / "cube.npz"
    np.savez(path, grasp_vertices=gv, normals=normals, results=results)
    return path


def test_json_matches_the_api(cube_grasps: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert (
        main(
            [
                "score",
                "--object",
                "cube",
                "--grasps",
                str(cube_grasps),
                "--json",
                "--mc-samples",
                "200",
            ]
        )
        == 0
    )
    rows = json.loads(capsys.readouterr().out)
    assert [set(r) for r in rows] == [KEYS] * 3
    data = np.load(cube_grasps)
    gv, nrm = data["grasp_vertices"], data["normals"]
    np.testing.assert_allclose([r["width"] for r in rows], [0.05, 0.05, np.hypot(0.025, 0.025)])
    assert [r["force_closure"] for r in rows] == force_closure(gv, nrm).tolist()
    grav = gravity_resistance(gv, nrm)
    assert rows[2]["gravity_resistance"] is None and not np.isfinite(grav[2])
    np.testing.assert_allclose([r["gravity_resistance"] for r in rows[:2]], grav[:2])
    np.testing.assert_allclose([r["ferrari_canny"] for r in rows], ferrari_canny(gv, nrm))
    assert [r["real_success_rate"] for r in rows] == [0.75, 0.25, 0.0]
    assert rows[0]["robust_force_closure"] > rows[1]["robust_force_closure"]
    assert rows[2]["robust_force_closure"] == 0.0


def test_table_and_reproducible(cube_grasps: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = ["score", "--mesh", str(meshes.bundled_path("cube")), "--grasps", str(cube_grasps)]
    assert main([*args, "--seed", "5"]) == 0
    first = capsys.readouterr().out
    assert main([*args, "--seed", "5"]) == 0
    assert capsys.readouterr().out == first
    assert "gravity N" in first and "0.75" in first and "inf" in first


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--object", "cube", "--grasps", "missing.npz"], "grasp file not found"),
        (["--mesh", "missing.obj", "--grasps", "x.npz"], "mesh file not found"),
        (["--object", "queen", "--grasps", "x.npz"], "unknown bundled object"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(
    args: list[str], match: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["score", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert match in err and len(err.splitlines()) == 1 and "Traceback" not in err


def test_console_script_reports_errors_without_traceback(tmp_path: Path) -> None:
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\n")
    cmd = [
        sys.executable,
        "-m",
        "sawyer_grasp_cli",
        "score",
        "--mesh",
        str(bad),
        "--grasps",
        "x.npz",
    ]
    out = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and "Traceback" not in out.stderr


def test_unwritable_output_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    out = blocker / "plan.json"  # a path under a regular file cannot be created
    assert main(["plan", "--object", "cube", "--candidates", "50", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("sawyer-grasp plan: error:") and "Traceback" not in "".join(err)


def test_com_option_moves_the_gravity_wrench_to_the_meshes_centre(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """An off-centre block gripped at x = 2 cm: its centre of mass (x = 3 cm) is 1 cm from the
    grip axis, the origin 2 cm. With little torsional friction (gamma 1 mm) the normal forces
    must grow with that lever, so `--com mesh` (default) and `--com origin` differ, and each
    equals the metric called directly with that centre of mass."""
    from analytic_planner.config import GraspConfig

    block = trimesh.creation.box((0.04, 0.05, 0.04))
    block.apply_translation((0.03, 0.0, 0.0))
    mesh_path = tmp_path / "block.obj"
    mesh_path.write_text(trimesh.exchange.obj.export_obj(block))
    gv = np.array([[[0.02, -0.025, 0.0], [0.02, 0.025, 0.0]]])
    nrm = np.array([[[0.0, -1.0, 0.0], [0.0, 1.0, 0.0]]])
    grasps = tmp_path / "g.npz"
    np.savez(grasps, grasp_vertices=gv, normals=nrm)
    got = {}
    for com in ("mesh", "origin"):
        args = ["score", "--mesh", str(mesh_path), "--grasps", str(grasps), "--json"]
        assert main([*args, "--com", com, "--gamma", "0.001", "--mc-samples", "50"]) == 0
        got[com] = json.loads(capsys.readouterr().out)[0]["gravity_resistance"]
    at_mesh = gravity_resistance(gv, nrm, GraspConfig(gamma=0.001, center_of_mass=(0.03, 0.0, 0.0)))
    at_origin = gravity_resistance(gv, nrm, GraspConfig(gamma=0.001))
    np.testing.assert_allclose(got["mesh"], at_mesh[0], rtol=1e-9)
    np.testing.assert_allclose(got["origin"], at_origin[0], rtol=1e-9)
    assert got["origin"] > 1.5 * got["mesh"]  # twice the lever, about twice the squeeze
