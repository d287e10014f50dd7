"""``sawyer-grasp calibrate`` on the simulator: course files and trial logs in, sim-params.yaml
and its picture out, bad input one line; and a synthetic recovery of the calibration noise."""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numpy as np
import pytest

from robot_core.outcome import AttemptOutcome, Failure
from robot_core.trial_log import TrialWriter
from sawyer_grasp_cli import main
from sawyer_grasp_env.calibrate.design import CalibrationObject, SimSettings
from sawyer_grasp_env.calibrate.params import load_sim_params
from sawyer_grasp_env.calibrate.synthetic import course_file, synthetic_outcomes

QUICK = ["--candidates", "120", "--mc-samples", "50", "--robust-samples", "10"]
TINY = ["--points", "8", "--refine-points", "0", "--trials", "1", "--check-trials", "1"]


def _side_grasp(dy: float) -> np.ndarray:
    """A top-down grasp of the 5 cm cube closing along y, its centre ``dy`` off along y."""
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    T[:3, 3] = (0.0, dy, 0.0)
    return T


def _cube(grasps: int) -> CalibrationObject:
    """Grasps 0-3 mm off centre in finger slot 2, which opens to 5.72 cm: 3.6 mm of clearance
    either side of the cube when aimed true, so the tag's error decides many attempts."""
    tips = np.array([_side_grasp(dy) for dy in np.linspace(0.0, 0.003, grasps)])
    n = np.zeros(grasps, dtype=int)
    return CalibrationObject("cube", 1.0, "cube", tips, np.full(grasps, 0.05), n, n + 1, slot=2)


def _faces(obj: CalibrationObject) -> np.ndarray:
    """The contacts of the cube grasps: on the two faces at y = -+2.5 cm."""
    contacts = np.repeat(obj.tips[:, None, :3, 3], 2, axis=1)
    contacts[:, 0, 1], contacts[:, 1, 1] = -0.025, 0.025
    return contacts


def test_course_data_in_sim_params_and_picture_out(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    [real] = synthetic_outcomes([_cube(3)], {"pose_noise": 0.012}, SimSettings(), 4, seed=9)
    course_file(real, tmp_path / "cube.npz", _faces(real))
    out = tmp_path / "fit" / "sim-params.yaml"
    args = [
        "calibrate",
        "--grasp-data",
        f"cube:{tmp_path / 'cube.npz'}",
        "--out",
        str(out),
        "--slot",
        "2",
    ]
    assert main([*args, "--fit", "pose_noise", *TINY, "--workers", "1"]) == 0
    params = load_sim_params(out)
    assert out.with_suffix(".png").stat().st_size > 10_000
    assert set(params.values) | set(params.not_identified) == {"pose_noise"}
    assert params.extra["data"] == [{"object": "cube", "source": "cube", "grasps": 3, "trials": 12}]
    assert params.extra["fit"]["design_points"] == 8
    printed = capsys.readouterr().out
    assert "pose_noise" in printed and "leave one grasp out, after" in printed


@pytest.mark.slow
def test_the_calibration_noise_is_fitted_back_inside_its_interval(tmp_path: Path) -> None:
    """Synthetic recovery on the simulator: 5 cube grasps in slot 2, tried 10 times each with
    8 mm of tag error (the rest at the defaults); calibrating the tag's position error alone
    finds 8 mm inside its 95% interval, and the interval rules out the default of 3 mm. (It is
    one-sided on this little data: about 4-20 mm.)"""
    [real] = synthetic_outcomes([_cube(5)], {"pose_noise": 0.008}, SimSettings(), 10, seed=9)
    course_file(real, tmp_path / "cube.npz", _faces(real))
    out = tmp_path / "sim-params.yaml"
    code = main(
        [
            "calibrate", "--grasp-data", f"cube:{tmp_path / 'cube.npz'}", "--out", str(out),
            "--slot", "2", "--fit", "pose_noise", "--points", "16", "--refine-points", "8",
            "--trials", "2", "--check-trials", "2",
        ]
    )  # fmt: skip
    assert code == 0
    params = load_sim_params(out)
    lo, hi = params.intervals["pose_noise"]
    assert lo <= 0.008 <= hi and lo > 0.003, (lo, hi)


def _plan(tmp_path: Path, *extra: str) -> Path:
    plan = tmp_path / "cube.json"
    args = ["plan", "--object", "cube", "--top", "2", *QUICK, *extra, "--out", str(plan)]
    assert main(args) == 0
    return plan


def _log(path: Path, plan: Path, outcomes: list[AttemptOutcome]) -> Path:
    digest = hashlib.sha256(plan.read_bytes()).hexdigest()
    writer = TrialWriter(path, {"plan": str(plan), "plan_sha256": digest})
    for k, outcome in enumerate(outcomes):
        writer.record(k % 2, k // 2, outcome, backend="intera")
    return path


def test_a_trial_log_is_read_with_its_plan(tmp_path: Path) -> None:
    from sawyer_grasp_env.calibrate.inputs import from_log

    plan = _plan(tmp_path, "--object-pose", "0.6", "0.1", "30")
    lifted, dropped = AttemptOutcome(True, None, None), AttemptOutcome(False, None, Failure.DROPPED)
    aborted = AttemptOutcome(False, None, Failure.ABORTED)  # cut short: not an outcome
    log = _log(tmp_path / "t.jsonl", plan, [lifted, dropped, lifted, aborted, dropped, lifted])
    obj = from_log(str(log), place=False)
    assert obj.successes.tolist() == [2, 1] and obj.trials.tolist() == [3, 2]
    assert obj.name == "cube" and obj.tips.shape == (2, 4, 4) and obj.slot == 3
    assert obj.object_xy == pytest.approx((0.6, 0.1))  # where the trials had it
    assert obj.object_yaw == pytest.approx(math.radians(30))


def test_bad_input_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    plan = _plan(tmp_path)
    out = str(tmp_path / "p.yaml")
    no_results = tmp_path / "plain.npz"
    np.savez(no_results, grasp_vertices=np.zeros((1, 2, 3)), normals=np.zeros((1, 2, 3)))
    [real] = synthetic_outcomes([_cube(1)], {}, SimSettings(), 1, seed=1)
    course_file(real, tmp_path / "cube.npz", _faces(real))
    other = _log(tmp_path / "other.jsonl", plan, [AttemptOutcome(True, None, None)])
    plan.write_text(plan.read_text().replace('"cube"', '"cube" '))  # the plan has changed
    empty = _log(tmp_path / "empty.jsonl", plan, [])
    cases = [
        (["--grasp-data", f"cube:{no_results}"], "no 'results'"),
        (["--grasp-data", f"pawn:{tmp_path / 'cube.npz'}"], "does not belong to pawn"),
        (["--grasp-data", "cube.npz"], "expects OBJECT:FILE.npz"),
        (["--log", str(other)], "is not a log of"),
        (["--log", str(empty)], "no judged trial outcomes"),
        ([], "give the real outcomes"),
        (["--grasp-data", f"cube:{tmp_path / 'cube.npz'}", "--fit", "stiffness"], "distinct names"),
    ]
    for extra, said in cases:
        capsys.readouterr()
        assert main(["calibrate", *extra, "--out", out, *TINY]) != 0
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and said in err[0], (extra, err)
    assert not Path(out).exists()
    assert math.isfinite(real.trials.sum())


def test_a_log_whose_plan_mesh_has_changed_is_refused(tmp_path: Path) -> None:
    """The plan was made for a mesh file that has since changed: one clear error."""
    import trimesh

    from sawyer_grasp_common.errors import InputError
    from sawyer_grasp_env.calibrate.inputs import from_log

    mesh_file = tmp_path / "box.obj"
    trimesh.creation.box((0.05, 0.05, 0.05)).export(mesh_file)
    plan = tmp_path / "box.json"
    assert main(["plan", "--mesh", str(mesh_file), "--top", "1", *QUICK, "--out", str(plan)]) == 0
    log = _log(tmp_path / "t.jsonl", plan, [AttemptOutcome(True, None, None)])
    trimesh.creation.box((0.05, 0.05, 0.06)).export(mesh_file)  # the mesh is not the plan's now
    with pytest.raises(InputError, match="is not the one it was made for"):
        from_log(str(log), place=False)
