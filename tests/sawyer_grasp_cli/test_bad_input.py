"""Every bad input of the command line: one clear line, the right exit code, no file left behind.

Each row builds its inputs in a fresh folder, runs ``sawyer-grasp`` in-process and checks the exit
code, a fragment of stderr, that stderr has no traceback and that no output file (and no
temporary file) was left in the folder.
"""

from __future__ import annotations

import json
import os
import re
import stat
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import trimesh

import meshes
from analytic_planner.poses import tip_poses_from_contacts
from sawyer_grasp_cli import main

QUICK = ["--candidates", "120", "--mc-samples", "50", "--robust-samples", "10"]


def _cube_plan(folder: Path, name: str = "cube.json") -> Path:
    out = folder / name
    assert main(["plan", "--object", "cube", "--top", "2", *QUICK, "--out", str(out)]) == 0
    return out


def _edit_plan(folder: Path, edit: Callable[[dict], object]) -> Path:  # type: ignore[type-arg]
    path = _cube_plan(folder, "edited.json")
    doc = json.loads(path.read_text())
    doc = edit(doc) or doc
    path.write_text(json.dumps(doc))
    return path


def _set(doc: dict, keys: tuple, value: object) -> None:  # type: ignore[type-arg]
    target = doc
    for k in keys[:-1]:
        target = target[k]
    target[keys[-1]] = value


def _mm_cube(folder: Path) -> Path:
    path = folder / "cube_mm.stl"
    trimesh.creation.box((50.0, 50.0, 50.0)).export(path)
    return path


def _open_box(folder: Path) -> Path:
    box = trimesh.creation.box((0.05, 0.05, 0.05))
    keep = box.face_normals[:, 2] < 0.9
    path = folder / "open_box.obj"
    trimesh.Trimesh(box.vertices, box.faces[keep], process=False).export(path)
    return path


def _uncapped_cylinder(folder: Path) -> Path:
    """A 6 cm cylinder with its 32-edge top cap removed."""
    c = trimesh.creation.cylinder(radius=0.03, height=0.05, sections=32)
    path = folder / "open_cylinder.obj"
    trimesh.Trimesh(c.vertices, c.faces[c.face_normals[:, 2] < 0.9], process=False).export(path)
    return path


def _triangle(folder: Path) -> Path:
    path = folder / "triangle.stl"
    trimesh.Trimesh([[0, 0, 0], [0.05, 0, 0], [0, 0.05, 0]], [[0, 1, 2]]).export(path)
    return path


def _cube_grasps(folder: Path, offset: float = 0.0) -> Path:
    P = np.array([[[-0.025, 0.0, 0.0], [0.025, 0.0, 0.0]]]) + offset
    N = np.array([[[-1.0, 0, 0], [1.0, 0, 0]]])
    path = folder / "grasps.npz"
    np.savez(path, grasp_vertices=P, normals=N, tip_poses=tip_poses_from_contacts(P))
    return path


def _camera_record(folder: Path, seed: object = 3, scale: float = 1.0) -> Path:
    """A hand-edited perception record of the cube scene."""
    T = np.eye(4)
    T[:3, :3] *= scale
    T[:3, 3] = (0.65, 0.0, -0.125)
    record = {
        "scene": "cube",
        "seed": seed,
        "estimate": {"size_m": [0.05, 0.05, 0.05], "T_world_obj": T.tolist()},
    }
    return _write(folder, "seen.json", json.dumps(record))


def _log(*lines: str) -> str:
    """A trial log: the header, then ``lines``."""
    header = json.dumps({"type": "header", "schema": "sawyer-grasp/trials", "version": 1})
    return "\n".join([header, *lines, ""])


def _trial(**fields: object) -> str:
    record = {"type": "trial", "grasp": 0, "trial": 0, "lifted": True, "failure": None}
    return json.dumps({**record, **fields})


def _write(folder: Path, name: str, data: bytes | str) -> Path:
    path = folder / name
    path.write_bytes(data.encode() if isinstance(data, str) else data)
    return path


# name: (build argv from the folder, exit code, fragment of stderr)
Case = tuple[Callable[[Path], list[str]], int, str]
CASES: dict[str, Case] = {
    # 2. units
    "mesh in millimetres": (
        lambda d: ["plan", "--mesh", str(_mm_cube(d)), "--out", str(d / "p.json")],
        2,
        "if it is in millimetres use --units mm",
    ),
    "a 2 m mesh": (
        lambda d: ["score", "--mesh", str(_mm_cube(d)), "--scale", "0.04", "--grasps", "x.npz"],
        2,
        "outside the 1-50 cm",
    ),
    "scale not positive": (
        lambda d: ["plan", "--object", "cube", "--scale", "0", "--out", str(d / "p.json")],
        2,
        "argument --scale: expected a number > 0",
    ),
    # 4. open meshes under --strict
    "large hole, strict": (
        lambda d: [
            "plan",
            "--mesh",
            str(_uncapped_cylinder(d)),
            "--strict",
            "--out",
            str(d / "p.json"),
        ],
        2,
        "the mesh is open: 1 hole(s) (32 edges)",
    ),
    "open mesh, strict": (
        lambda d: ["plan", "--mesh", str(_open_box(d)), "--strict", "--out", str(d / "p.json")],
        2,
        "the mesh is open: 1 hole(s) (4 edges)",
    ),
    # 5. malformed input
    "empty npz": (
        lambda d: ["score", "--object", "cube", "--grasps", str(_write(d, "g.npz", b""))],
        2,
        "not an .npz archive",
    ),
    "text npz": (
        lambda d: ["score", "--object", "cube", "--grasps", str(_write(d, "g.npz", "0 1 2\n"))],
        2,
        "not an .npz archive",
    ),
    "plan is an array": (
        lambda d: ["show", str(_write(d, "plan.json", "[1, 2]"))],
        2,
        "expected a JSON object, got a JSON list",
    ),
    "unknown gripper key": (
        lambda d: ["show", str(_edit_plan(d, lambda p: _set(p, ("gripper", "colour"), "red")))],
        2,
        "unknown gripper setting(s) 'colour'",
    ),
    "gripper value not a number": (
        lambda d: ["show", str(_edit_plan(d, lambda p: _set(p, ("gripper", "slot"), "three")))],
        2,
        "gripper setting 'slot' must be a finite number",
    ),
    "one-triangle mesh": (
        lambda d: ["simulate", "--mesh", str(_triangle(d)), "--grasps", str(_cube_grasps(d))],
        2,
        "the mesh encloses no volume",
    ),
    "plan with no grasps": (
        lambda d: ["simulate", "--plan", str(_edit_plan(d, lambda p: _set(p, ("grasps",), [])))],
        2,
        "the plan has no grasps",
    ),
    # 6. NaN and non-rigid poses
    "weights nan": (
        lambda d: ["plan", "--object", "cube", "--weights", "nan", "1", "1", "--out", "p.json"],
        2,
        "argument --weights: expected a number >= 0, got 'nan'",
    ),
    "pose noise nan": (
        lambda d: ["simulate", "--plan", "p.json", "--pose-noise", "nan"],
        2,
        "argument --pose-noise",
    ),
    "yaw noise inf": (
        lambda d: ["simulate", "--plan", "p.json", "--yaw-noise", "inf"],
        2,
        "argument --yaw-noise",
    ),
    "mu nan": (lambda d: ["simulate", "--plan", "p.json", "--mu", "nan"], 2, "argument --mu"),
    "robot block without a pose": (
        lambda d: ["show", str(_edit_plan(d, lambda p: _set(p, ("robot",), {"robot": "sawyer"})))],
        2,
        "the robot block needs T_base_obj, a 4x4 pose",
    ),
    "object pose nan": (
        lambda d: [
            "plan",
            "--object",
            "cube",
            "--object-pose",
            "0.65",
            "0",
            "nan",
            "--out",
            "p.json",
        ],
        2,
        "the object pose's yaw must be a finite number, got nan",
    ),
    "object pose without the robot": (
        lambda d: [
            "plan",
            "--object",
            "cube",
            "--robot",
            "none",
            "--object-pose",
            "0.6",
            "0",
            "0",
            "--out",
            "p.json",
        ],
        2,
        "--object-pose places the object for --robot sawyer, not none",
    ),
    "object out of the arm's reach": (
        lambda d: [
            "plan",
            "--object",
            "cube",
            *QUICK,
            "--object-pose",
            "1.5",
            "0",
            "0",
            "--out",
            str(d / "far.json"),
        ],
        2,
        "no candidate grasp the arm can carry out is in force closure; try more --candidates, "
        "another --object-pose, or --robot none",
    ),
    "NaN in a plan": (
        lambda d: [
            "show",
            str(
                _write(
                    d, "nan.json", _cube_plan(d).read_text().replace('"width": 0', '"width": NaN')
                )
            ),
        ],
        2,
        "NaN is not a number (the plan must be strict JSON)",
    ),
    "non-rigid pose in a plan": (
        lambda d: [
            "show",
            str(_edit_plan(d, lambda p: _set(p["grasps"][0]["T_obj_tip"], (0,), [2, 0, 0, 0]))),
        ],
        2,
        "grasp 0: T_obj_tip must be a rigid transform",
    ),
    # 8. messages
    "garbage stl": (
        lambda d: ["score", "--mesh", str(_write(d, "junk.stl", os.urandom(300))), "--grasps", "g"],
        2,
        "not a readable STL mesh",
    ),
    "seed negative": (
        lambda d: ["plan", "--object", "cube", "--seed", "-1", "--out", "p.json"],
        2,
        "argument --seed: expected a whole number >= 0, got '-1'",
    ),
    "out is a folder": (
        lambda d: ["plan", "--object", "cube", "--out", str(d)],
        2,
        "--out",
    ),
    # 9. partial output: the PNG must not stay behind when the plan cannot be written
    "out unwritable with png": (
        lambda d: [
            "plan",
            "--object",
            "cube",
            "--out",
            str(_write(d, "file", "x") / "plan.json"),
            "--png",
            str(d / "ok.png"),
        ],
        2,
        "file is a file, not a folder",
    ),
    # issue 25, item 5: trial logs
    "binary trial log": (
        lambda d: ["trials", "summarize", str(_write(d, "t.jsonl", bytes(range(256))))],
        2,
        "not a trial log (not UTF-8 text)",
    ),
    "trial log line not an object": (
        lambda d: ["trials", "summarize", str(_write(d, "t.jsonl", _log("[1, 2]")))],
        2,
        "line 2 is not a JSON object",
    ),
    "trial without lifted": (
        lambda d: [
            "trials",
            "summarize",
            str(_write(d, "t.jsonl", _log('{"type": "trial", "grasp": 0, "trial": 0}'))),
        ],
        2,
        "line 2: 'lifted' must be true or false",
    ),
    "trial grasp not a number": (
        lambda d: ["trials", "summarize", str(_write(d, "t.jsonl", _log(_trial(grasp="zero"))))],
        2,
        "line 2: 'grasp' must be a whole number >= 0, got 'zero'",
    ),
    "trial grasp negative into to-npz": (
        lambda d: [
            "trials",
            "to-npz",
            str(_write(d, "t.jsonl", _log(_trial(grasp=-1)))),
            "--plan",
            str(_cube_plan(d)),
            "--out",
            str(d / "real.npz"),
        ],
        2,
        "'grasp' must be a whole number >= 0, got -1",
    ),
    # issue 25, item 12: small things
    "perceive picture not png": (
        lambda d: ["perceive", "--scene", "cube", "--png", str(d / "x.jpg")],
        2,
        "--png must name a .png file, got",
    ),
    "predictor model not an npz": (
        lambda d: [
            "evaluate",
            "--policy",
            f"predictor:{_write(d, 'pawn.json', '{}')}",
            "--episodes",
            "1",
        ],
        2,
        "not a success-model file (expected the .npz written by 'sawyer-grasp predictor'",
    ),
    # issue 25, item 6: late validation
    "camera record seed negative": (
        lambda d: [
            "plan",
            "--from-camera",
            str(_camera_record(d, seed=-5)),
            "--out",
            str(d / "p.json"),
        ],
        2,
        "seed must be a whole number >= 0, got -5",
    ),
    "camera record pose not rigid": (
        lambda d: [
            "plan",
            "--from-camera",
            str(_camera_record(d, scale=2.0)),
            "--out",
            str(d / "p.json"),
        ],
        2,
        "the estimate's T_world_obj",
    ),
    "report grasp data missing": (
        lambda d: [
            "report",
            "--objects",
            "cube",
            "--grasp-data",
            "cube:missing.npz",
            "--out",
            str(d / "report"),
        ],
        2,
        "grasp file not found: missing.npz",
    ),
    "train hp not YAML": (
        lambda d: ["train", "--hp", "learning_rate=[1,", "--out", str(d / "run")],
        2,
        "the value is not YAML",
    ),
    "train hp unknown key": (
        lambda d: ["train", "--hp", "learnin_rate=0.001", "--out", str(d / "run")],
        2,
        "--hp learnin_rate: not a parameter of",
    ),
    "train hp not a number": (
        lambda d: ["train", "--hp", "learning_rate=abc", "--out", str(d / "run")],
        2,
        "--hp learning_rate: expected a number, got 'abc'",
    ),
    "train neither out nor resume": (
        lambda d: ["train", "--timesteps", "64"],
        2,
        "train needs --out RUN (a new run folder) or --resume RUN",
    ),
    "train resume not a run": (
        lambda d: ["train", "--resume", str(d), "--timesteps", "64"],
        2,
        "not a run folder of 'sawyer-grasp train' (expected its config.json)",
    ),
    "train resume with a setting": (
        lambda d: ["train", "--resume", str(d), "--timesteps", "64", "--seed", "3"],
        2,
        "--seed cannot be given with it",
    ),
    "train resume without timesteps": (
        lambda d: ["train", "--resume", str(d)],
        2,
        "--resume needs --timesteps",
    ),
    "replay port out of range": (
        lambda d: ["replay", "p.json", "--port", "70000"],
        2,
        "argument --port: expected a port number 1-65535",
    ),
    # 10. smaller
    "trials zero": (
        lambda d: ["simulate", "--plan", "p.json", "--trials", "0"],
        2,
        "argument --trials",
    ),
}


@pytest.mark.parametrize("name", list(CASES))
def test_bad_input_is_one_line_exit_code_and_no_file(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    build, code, fragment = CASES[name]
    monkeypatch.chdir(tmp_path)
    argv = build(tmp_path)
    before = set(tmp_path.iterdir())
    capsys.readouterr()
    assert main(argv) == code
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert fragment in lines[-1], err
    assert "Traceback" not in err and ".tmp" not in err
    assert lines[-1].startswith("sawyer-grasp ")
    assert set(tmp_path.iterdir()) == before, "a file was left behind"


def test_an_unwritable_output_is_refused_before_planning(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``/proc`` takes no new files, even for root: refused in well under the planning time."""
    png = tmp_path / "ok.png"
    argv = ["plan", "--object", "pawn", "--out", "/proc/x.json", "--png", str(png)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "--out /proc/x.json: cannot write there" in err
    assert "pawn:" not in err  # the mesh was never loaded: nothing was planned
    assert not png.exists()


def test_a_library_value_error_is_an_internal_error(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """Only the project's InputError is bad input; numpy's or matplotlib's ValueError is a bug
    (exit 1), with its traceback under SAWYER_GRASP_DEBUG."""
    import analytic_planner.cli as cli

    def library_value_error(args: object) -> int:
        np.zeros(3).reshape(2, 2)  # numpy's ValueError
        return 0

    monkeypatch.setattr(cli, "_cmd_show", library_value_error)
    assert main(["show", "x.json"]) == 1
    assert "internal error: ValueError" in capsys.readouterr().err
    monkeypatch.setenv("SAWYER_GRASP_DEBUG", "1")
    with pytest.raises(ValueError, match="reshape"):
        main(["show", "x.json"])


def test_open_mesh_is_filled_and_said(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "open.json"
    assert main(["plan", "--mesh", str(_open_box(tmp_path)), *QUICK, "--out", str(out)]) == 0
    assert "1 hole(s) filled (4 edges) at (0.000, 0.000, 0.025) m" in capsys.readouterr().err


def test_units_mm_plans_the_millimetre_cube_like_the_metre_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    mm, m = tmp_path / "mm.json", tmp_path / "m.json"
    cube_m = tmp_path / "cube.stl"
    trimesh.creation.box((0.05, 0.05, 0.05)).export(cube_m)
    assert (
        main(["plan", "--mesh", str(_mm_cube(tmp_path)), "--units", "mm", *QUICK, "--out", str(mm)])
        == 0
    )
    assert main(["plan", "--mesh", str(cube_m), *QUICK, "--out", str(m)]) == 0
    a, b = json.loads(mm.read_text()), json.loads(m.read_text())
    assert a["object"]["mesh_scale"] == 0.001 and b["object"]["mesh_scale"] == 1.0
    np.testing.assert_allclose(
        [g["T_obj_tip"] for g in a["grasps"]], [g["T_obj_tip"] for g in b["grasps"]], atol=1e-9
    )
    # show and simulate load the plan's mesh at the plan's scale
    assert main(["show", str(mm), "--png", str(tmp_path / "mm.png")]) == 0
    assert (tmp_path / "mm.png").stat().st_size > 10_000


def test_plan_files_work_from_another_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """The plan is made with a relative --mesh in one folder and shown from another."""
    made, elsewhere = tmp_path / "made", tmp_path / "elsewhere"
    made.mkdir()
    elsewhere.mkdir()
    trimesh.creation.box((0.05, 0.04, 0.06)).export(made / "box.stl")
    monkeypatch.chdir(made)
    assert main(["plan", "--mesh", "box.stl", *QUICK, "--out", "box.json"]) == 0
    assert Path(json.loads((made / "box.json").read_text())["object"]["mesh_path"]).is_absolute()
    monkeypatch.chdir(elsewhere)
    assert main(["show", str(made / "box.json"), "--png", "box.png"]) == 0
    assert "sha256 differs" not in capsys.readouterr().err


def test_old_relative_mesh_paths_resolve_beside_the_plan(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    trimesh.creation.box((0.05, 0.04, 0.06)).export(tmp_path / "box.stl")
    monkeypatch.chdir(tmp_path)
    assert main(["plan", "--mesh", "box.stl", *QUICK, "--out", "box.json"]) == 0
    doc = json.loads((tmp_path / "box.json").read_text())
    doc["object"]["mesh_path"] = "box.stl"  # as plans were written before
    (tmp_path / "box.json").write_text(json.dumps(doc))
    monkeypatch.chdir("/")
    assert main(["show", str(tmp_path / "box.json"), "--png", str(tmp_path / "b.png")]) == 0
    assert "sha256 differs" not in capsys.readouterr().err


def test_show_without_png_prints_the_table(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plan = _cube_plan(tmp_path)
    capsys.readouterr()
    assert main(["show", str(plan)]) == 0
    out = capsys.readouterr().out
    assert "FC eps" in out and out.splitlines()[2].split()[0] == "0"  # numbered from 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cube.json"]


def test_plan_files_follow_the_umask(tmp_path: Path) -> None:
    old = os.umask(0o022)
    try:
        plan = _cube_plan(tmp_path)
    finally:
        os.umask(old)
    assert stat.S_IMODE(plan.stat().st_mode) == 0o644


def test_fewer_grasps_than_top_are_said(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "p.json"
    assert main(["plan", "--object", "cube", *QUICK, "--top", "1000", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    kept = len(json.loads(out.read_text())["grasps"])
    assert f"warning: --top 1000: only {kept} distinct grasps" in err


def test_contacts_off_the_mesh_are_warned(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    grasps = _cube_grasps(tmp_path, offset=1.0)
    assert main(["score", "--object", "cube", "--grasps", str(grasps)]) == 0
    assert "warning: the contacts of grasp(s) 0 lie up to" in capsys.readouterr().err
    grasps = _cube_grasps(tmp_path)
    assert main(["score", "--object", "cube", "--grasps", str(grasps)]) == 0
    assert "warning" not in capsys.readouterr().err


def test_version_and_help_list_each_subcommand_once(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.startswith("sawyer-grasp 0.")
    assert main(["--help"]) == 0
    text = capsys.readouterr().out
    for command in ("plan", "show", "score", "simulate", "env"):
        assert len(re.findall(rf"^\s+{command}\s", text, flags=re.MULTILINE)) == 1, text
    assert text.startswith("usage: sawyer-grasp [-h] [--version] COMMAND")


def test_a_failure_while_drawing_leaves_neither_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import analytic_planner.render as render

    def fail(*args: object, **kwargs: object) -> None:
        raise RuntimeError("the renderer broke")

    monkeypatch.setattr(render, "render_plan", fail)
    out, png = tmp_path / "p.json", tmp_path / "p.png"
    assert main(["plan", "--object", "cube", *QUICK, "--out", str(out), "--png", str(png)]) == 1
    assert "internal error: RuntimeError: the renderer broke" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_frames_of_an_unreachable_grasp_keep_the_results(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """The first grasp is 2 m away (unreachable: no frames); the second is fine. Every result
    is printed and both strips are written; PyBullet's banner stays out of stderr."""
    P = np.array([[[-0.025, 0.0, 0.0], [0.025, 0.0, 0.0]]] * 2)
    T = tip_poses_from_contacts(P)
    T[0, 0, 3] += 2.0
    grasps = tmp_path / "g.npz"
    np.savez(
        grasps,
        grasp_vertices=P,
        normals=np.tile([[[-1.0, 0, 0], [1.0, 0, 0]]], (2, 1, 1)),
        tip_poses=T,
    )
    frames = tmp_path / "frames"
    argv = ["simulate", "--object", "cube", "--grasps", str(grasps), "--no-place"]
    assert main([*argv, "--json", "--frames", str(frames)]) == 0
    captured = capfd.readouterr()
    rows = json.loads(captured.out)
    assert rows[0]["failures"] == {"unreachable": 1} and rows[1]["lift_success_rate"] == 1.0
    assert sorted(p.name for p in frames.iterdir()) == ["cube-grasp0.png", "cube-grasp1.png"]
    assert "pybullet build time" not in captured.err


def test_env_leaves_an_unreadable_mesh_out_as_every_command_does(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """One behaviour for a bad mesh in a set: left out with one warning line (env, evaluate,
    dataset, candidates, gym.make); --stop-on-bad stops, naming it."""
    folder = tmp_path / "objects"
    folder.mkdir()
    meshes.load("cube").mesh.export(folder / "cube.obj")
    (folder / "junk.obj").write_text("not a mesh\n")
    argv = ["env", "--objects", str(folder), "--episodes", "4"]
    assert main([*argv, "--stop-on-bad"]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "junk.obj" in err and "--stop-on-bad" in err
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert "warning: SawyerGrasp-v0: leaving out" in captured.err and "junk.obj" in captured.err
    assert "top" in captured.out and "random" in captured.out


def test_pickled_arrays_are_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "g.npz"
    np.savez(path, grasp_vertices=np.array([{"a": 1}], dtype=object), normals=np.zeros((1, 2, 3)))
    assert main(["score", "--object", "cube", "--grasps", str(path)]) == 2
    err = capsys.readouterr().err
    assert "holds pickled Python objects, which are never loaded" in err
    assert "allow_pickle" not in err


def test_same_seed_gives_byte_identical_plan_and_picture(tmp_path: Path) -> None:
    outputs = []
    for run in ("a", "b"):
        out, png = tmp_path / f"{run}.json", tmp_path / f"{run}.png"
        assert main(["plan", "--object", "cube", *QUICK, "--out", str(out), "--png", str(png)]) == 0
        outputs.append((out.read_bytes(), png.read_bytes()))
    assert outputs[0] == outputs[1]
    other = tmp_path / "c.json"
    assert main(["plan", "--object", "cube", *QUICK, "--seed", "1", "--out", str(other)]) == 0
    assert other.read_bytes() != outputs[0][0]


@pytest.mark.parametrize(
    "argv",
    [
        ["evaluate", "--policy", "pretrained", "--episodes", "1"],
        ["train", "--timesteps", "64", "--out", "run"],
    ],
)
def test_without_the_rl_extra_one_line_names_it(
    argv: list[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """A plain install (no stable-baselines3): the line says which extra, not "not a model of
    ppo" or an internal error, and no run folder is left."""
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util,
        "find_spec",
        lambda name, *a: None if name in ("stable_baselines3", "sb3_contrib") else real(name, *a),
    )
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "need stable_baselines3 and sb3_contrib: pip install 'sawyer-grasp[rl]'" in err
    assert list(tmp_path.iterdir()) == []


def test_a_large_hole_is_a_warning_line_and_the_mesh_is_closed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "open.json"
    mesh = str(_uncapped_cylinder(tmp_path))
    assert main(["plan", "--mesh", mesh, *QUICK, "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "warning: open_cylinder.obj: the mesh was open: " in err
    assert "1 hole(s) filled (32 edges)" in err and "watertight" in err
