"""``sawyer-grasp plan`` / ``show`` and the plan file format."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh

from analytic_planner.plan_file import SCHEMA, load_plan, save_plan
from sawyer_grasp_cli import main


@pytest.fixture(scope="module")
def cube_plan(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("plan") / "cube.json"
    args = ["plan", "--object", "cube", "--candidates", "200", "--mc-samples", "100"]
    assert main([*args, "--out", str(out), "--png", str(out.with_suffix(".png"))]) == 0
    return out


def test_plan_file_schema(cube_plan: Path) -> None:
    doc = json.loads(cube_plan.read_text())
    assert doc["schema"] == SCHEMA and doc["version"] == 1
    assert doc["object"]["name"] == "cube" and len(doc["object"]["mesh_sha256"]) == 64
    assert doc["planner"]["metric"] == doc["metric"] == "ferrari_canny"
    assert doc["grasp_model"]["mu"] == 0.5 and doc["gripper"]["slot"] == 3
    assert abs(doc["gripper"]["max_opening"] - (0.0345 + 2 * 0.020833 - 0.002)) < 1e-12
    assert len(doc["grasps"]) == 3
    g = doc["grasps"][0]
    assert set(g) == {
        "rank",
        "contacts",
        "normals",
        "width",
        "T_obj_tip",
        "pregrasp_offset",
        "scores",
    }
    assert np.asarray(g["T_obj_tip"]).shape == (4, 4)
    assert g["scores"]["force_closure"] is True
    assert cube_plan.with_suffix(".png").stat().st_size > 10_000


def test_round_trip(cube_plan: Path, tmp_path: Path) -> None:
    plan = load_plan(cube_plan)
    save_plan(plan, tmp_path / "again.json")
    again = load_plan(tmp_path / "again.json")
    for a, b in zip(plan.grasps, again.grasps, strict=True):
        np.testing.assert_array_equal(a.T_obj_tip, b.T_obj_tip)
        assert a.scores == b.scores
    pre = plan.grasps[0].T_obj_pregrasp
    T = plan.grasps[0].T_obj_tip
    np.testing.assert_allclose(pre[:3, 3], T[:3, 3] - plan.grasps[0].pregrasp_offset * T[:3, 2])


def test_show_draws_an_existing_plan(
    cube_plan: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    png = tmp_path / "shown.png"
    assert main(["show", str(cube_plan), "--png", str(png)]) == 0
    assert png.stat().st_size > 10_000
    assert "FC eps" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("content", "match"),
    [
        ("{not json", "not a JSON plan"),
        ('{"schema": "other"}', "expected schema"),
        ('{"schema": "sawyer-grasp/plan", "version": 9}', "version"),
    ],
)
def test_bad_plan_files(content: str, match: str, tmp_path: Path) -> None:
    path = tmp_path / "bad.json"
    path.write_text(content)
    with pytest.raises(ValueError, match=match):
        load_plan(path)


def test_failures_leave_no_plan_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    big = trimesh.creation.box((0.5, 0.5, 0.5))
    mesh = tmp_path / "big.stl"
    big.export(mesh)
    out = tmp_path / "plan.json"
    assert main(["plan", "--mesh", str(mesh), "--candidates", "50", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("sawyer-grasp plan: error: no feasible candidates")
    assert not out.exists() and list(tmp_path.iterdir()) == [mesh]
    assert main(["plan", "--object", "cube", "--out", str(out), "--png", "x.jpg"]) == 2
    assert not out.exists()
    unreadable = tmp_path / "junk.obj"
    unreadable.write_text("garbage\n")
    assert main(["plan", "--mesh", str(unreadable), "--out", str(out)]) == 2
    assert "junk.obj" in capsys.readouterr().err and not out.exists()


def test_the_rejection_counts_add_up_to_the_candidate_pairs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The nozzle throws sampled pairs away for width while sampling: those are said apart, and
    the rejections among the candidate pairs add up to those not kept."""
    import re

    assert (
        main(["plan", "--object", "nozzle", "--top", "1", "--out", str(tmp_path / "n.json")]) == 0
    )
    line = next(x for x in capsys.readouterr().err.splitlines() if "candidate pairs" in x)
    pairs, kept = (
        int(v) for v in re.match(r"(\d+) candidate pairs, (\d+) collision-free", line).groups()
    )
    among = re.search(r"\(rejected: ([^)]*)\)", line).group(1)
    assert sum(int(n) for n in re.findall(r" (\d+)(?:,|$)", among)) == pairs - kept
    assert "sampled pairs narrower than slot 3" in line and "not kept" in line


def test_a_learned_plan_prints_the_success_it_ranked_by(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "learned.json"
    argv = ["plan", "--object", "cube", "--metric", "learned", "--model", "shipped", "--top", "2"]
    assert main([*argv, "--candidates", "120", "--out", str(out)]) == 0
    said = capsys.readouterr().out
    ranked = load_plan(out).settings["learned"]["success"]
    assert len(ranked) == 2 and ranked[0] >= ranked[1]
    line = next(x for x in said.splitlines() if x.startswith("P(success) by the success model"))
    assert line.endswith(f"#0 {ranked[0]:.2f}, #1 {ranked[1]:.2f}")


def test_the_robot_check_is_on_by_default_and_follows_the_object_pose(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """By default the plan records the robot check (the object at 0.65 0 0) and says how many
    ranked grasps it refused; --object-pose turned 90 degrees moves it, and simulate puts the
    object there; --robot none plans the object alone."""
    import math

    quick = ["--candidates", "120", "--mc-samples", "50", "--robust-samples", "10", "--top", "2"]
    default, turned, alone = (tmp_path / f"{n}.json" for n in ("default", "turned", "alone"))
    assert main(["plan", "--object", "cube", *quick, "--out", str(default)]) == 0
    line = next(x for x in capsys.readouterr().err.splitlines() if x.startswith("robot check"))
    assert " ranked grasps checked, " in line and " refused" in line
    robot = load_plan(default).settings["robot"]
    assert robot["robot"] == "sawyer" and robot["T_base_obj"][0][3] == 0.65
    argv = ["plan", "--object", "cube", *quick, "--object-pose", "0.6", "0.1", "90"]
    assert main([*argv, "--out", str(turned)]) == 0
    capsys.readouterr()
    T = np.asarray(load_plan(turned).settings["robot"]["T_base_obj"])
    assert T[:2, 3].tolist() == [0.6, 0.1] and math.isclose(
        math.atan2(T[1, 0], T[0, 0]), math.pi / 2
    )
    assert main(["plan", "--object", "cube", *quick, "--robot", "none", "--out", str(alone)]) == 0
    assert "robot" not in load_plan(alone).settings
    assert not any(x.startswith("robot check") for x in capsys.readouterr().err.splitlines())
    from sawyer_grasp_env.cli import _plan_object_pose

    class Args:
        plan = str(turned)

    xy, yaw = _plan_object_pose(Args())  # type: ignore[arg-type]
    assert xy == (0.6, 0.1) and math.isclose(yaw, math.pi / 2)
