"""Replay on a scripted robot: the exact commands, nothing in a dry run, unsafe poses refused,
Ctrl-C and lost connections logged; the trial log, resume, summary and course export; and the
sim backend end to end through the CLI."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from replay_helpers import cube_plan, on_table

from analytic_planner.plan_file import load_plan
from hardware.calibration import Calibration
from hardware.motion import SafetyConfig, StepPlan
from hardware.outcome import AttemptOutcome, Failure
from hardware.replay import (
    ConnectionLost,
    GripperReading,
    ReplayConfig,
    auto_judge,
    execute_on_robot,
    replay,
)
from hardware.robot import NEUTRAL
from hardware.sequence import GraspSequence
from hardware.trial_log import TrialWriter, read_log, summarize, to_course_npz
from sawyer_grasp_cli import main


class FakeRobot:
    """Records every primitive it is sent; can fail on the n-th motion."""

    def __init__(self, fail_at: int | None = None, error: type[BaseException] = ConnectionLost):
        self.sent: list[tuple[str, object]] = []
        self.fail_at, self.error = fail_at, error
        self.stopped = False

    def joint_positions(self) -> np.ndarray:
        return np.asarray(NEUTRAL, dtype=np.float64)

    def follow(self, waypoints: np.ndarray, duration: float) -> None:
        if self.fail_at is not None and len(self.sent) == self.fail_at:
            raise self.error("socket closed")
        self.sent.append(("follow", len(waypoints)))

    def gripper(self, close: bool) -> GripperReading:
        self.sent.append(("gripper", "close" if close else "open"))
        return GripperReading(position=0.045, gripping=True, force=12.0)

    def wait(self, seconds: float) -> None:
        self.sent.append(("wait", round(seconds, 3)))

    def stop(self) -> None:
        self.stopped = True


class FakeBackend:
    name = "fake"

    def __init__(self, robot: FakeRobot, T_base_obj: np.ndarray) -> None:
        self.robot, self.T = robot, T_base_obj

    def calibrate(self) -> Calibration:
        return Calibration(self.T, 5, 0, 0.0)

    def joint_positions(self) -> np.ndarray:
        return self.robot.joint_positions()

    def execute(self, plans: list[StepPlan], sequence: GraspSequence) -> AttemptOutcome:
        return execute_on_robot(self.robot, plans, auto_judge, closed_gap=0.0345)

    def stop(self) -> None:
        self.robot.stop()


def test_the_command_sequence_on_a_robot(tmp_path: Path) -> None:
    robot = FakeRobot()
    cfg = ReplayConfig(trials=1, place=True, execute=True)
    log = TrialWriter(tmp_path / "t.jsonl", {"plan_sha256": "x"})
    results = replay(cube_plan(1), FakeBackend(robot, on_table()), cfg, log, say=lambda s: None)
    assert [r[2].lifted for r in results] == [True]
    assert [kind for kind, _ in robot.sent] == [
        "follow", "follow", "gripper", "follow", "wait",
        "follow", "follow", "gripper", "follow", "wait",
    ]  # fmt: skip
    assert robot.sent[2] == ("gripper", "close") and robot.sent[7] == ("gripper", "open")
    assert robot.sent[1] == ("follow", 10)  # the 10 cm approach in 1 cm waypoints


def test_a_dry_run_sends_nothing_and_logs_nothing(tmp_path: Path) -> None:
    robot = FakeRobot()
    said: list[str] = []
    out = replay(cube_plan(), FakeBackend(robot, on_table()), ReplayConfig(), None, say=said.append)
    assert out == [] and robot.sent == []
    assert len(said) == 2 and "dry run: nothing moves" in said[0] and "approach" in said[0]


def test_an_unsafe_pose_is_refused_before_anything_moves(tmp_path: Path) -> None:
    """The object 'seen' under the table: the grasp would put the pads into it."""
    robot = FakeRobot()
    low = on_table()
    low[2, 3] = -0.16
    log = TrialWriter(tmp_path / "t.jsonl", {"plan_sha256": "x"})
    said: list[str] = []
    cfg = ReplayConfig(execute=True)
    out = replay(cube_plan(1), FakeBackend(robot, low), cfg, log, say=said.append)
    assert robot.sent == [] and out[0][2].failure is Failure.UNSAFE
    assert "of the table" in said[0]
    far = on_table()
    far[0, 3] = 1.5
    out = replay(cube_plan(1), FakeBackend(robot, far), cfg, None, say=said.append)
    assert robot.sent == [] and "workspace box" in said[-1]
    assert read_log(tmp_path / "t.jsonl").trials[0]["failure"] == "unsafe"


@pytest.mark.parametrize(
    ("error", "failure"),
    [(ConnectionLost, Failure.CONNECTION_LOST), (KeyboardInterrupt, Failure.ABORTED)],
)
def test_a_lost_connection_or_ctrl_c_ends_the_run_and_is_logged(
    tmp_path: Path, error: type[BaseException], failure: Failure
) -> None:
    """The first grasp's trials succeed; the second's first trial fails mid-motion: it is
    logged as such, the earlier trials are kept, and nothing more is attempted."""
    robot = FakeRobot()
    backend = FakeBackend(robot, on_table())
    log_path = tmp_path / "t.jsonl"
    log = TrialWriter(log_path, {"plan_sha256": "x"})
    cfg = ReplayConfig(trials=2, execute=True)
    original = robot.follow
    calls = {"n": 0}

    def follow(waypoints: np.ndarray, duration: float) -> None:
        calls["n"] += 1
        if calls["n"] == 2 * 3 + 2:  # the second motion of the third trial
            raise error("socket closed")
        original(waypoints, duration)

    robot.follow = follow  # type: ignore[method-assign]
    out = replay(cube_plan(2), backend, cfg, log, say=lambda s: None)
    assert [o.failure for _, _, o in out] == [None, None, failure]
    trials = read_log(log_path).trials
    assert [(t["grasp"], t["trial"], t["failure"]) for t in trials] == [
        (0, 0, None),
        (0, 1, None),
        (1, 0, failure.value),
    ]
    assert robot.stopped == (error is KeyboardInterrupt)


def test_the_log_survives_a_torn_line_and_resumes(tmp_path: Path) -> None:
    path = tmp_path / "t.jsonl"
    log = TrialWriter(path, {"plan_sha256": "abc"})
    log.record(0, 0, AttemptOutcome(True, None, None))
    log.record(0, 1, AttemptOutcome(False, None, Failure.DROPPED))
    with open(path, "a") as fh:
        fh.write('{"type": "trial", "grasp": 1, "tri')  # a crash mid-write
    read = read_log(path)
    assert read.done() == {(0, 0), (0, 1)}
    with pytest.raises(ValueError, match="already holds trials"):
        TrialWriter(path, {"plan_sha256": "abc"})
    with pytest.raises(ValueError, match="another plan"):
        TrialWriter(path, {"plan_sha256": "other"}, resume=True)
    rows = summarize(read)
    assert rows == [
        {
            "grasp": 0,
            "trials": 2,
            "lift_success_rate": 0.5,
            "place_success_rate": None,
            "failures": {"dropped": 1},
            "scores": {},
        }
    ]


def test_replay_on_the_simulator_end_to_end(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """plan -> replay --execute (sim) -> resume -> trials summarize -> to-npz -> score."""
    plan = tmp_path / "cube.json"
    quick = ["--candidates", "120", "--mc-samples", "50", "--robust-samples", "10"]
    assert main(["plan", "--object", "cube", "--top", "2", *quick, "--out", str(plan)]) == 0
    log = tmp_path / "t.jsonl"
    assert main(["replay", str(plan)]) == 0  # dry run
    assert "dry run: nothing moves" in capsys.readouterr().out and not log.exists()
    assert main(["replay", str(plan), "--execute", "--log", str(log)]) == 0
    assert main(["replay", str(plan), "--execute", "--log", str(log)]) == 2  # exists
    assert (
        main(["replay", str(plan), "--execute", "--log", str(log), "--resume", "--trials", "2"])
        == 0
    )
    trials = read_log(log).trials
    assert sorted((t["grasp"], t["trial"]) for t in trials) == [(0, 0), (0, 1), (1, 0), (1, 1)]
    assert all(t["lifted"] for t in trials)
    capsys.readouterr()
    assert main(["trials", "summarize", str(log), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["lift_success_rate"] for r in rows] == [1.0, 1.0]
    npz = tmp_path / "real.npz"
    assert main(["trials", "to-npz", str(log), "--plan", str(plan), "--out", str(npz)]) == 0
    with np.load(npz) as data:
        assert data["results"].shape == (2, 2)
        np.testing.assert_allclose(data["tip_poses"][0], load_plan(plan).grasps[0].T_obj_tip)
    capsys.readouterr()
    assert main(["score", "--object", "cube", "--grasps", str(npz), "--json"]) == 0
    scored = json.loads(capsys.readouterr().out)
    assert [r["real_success_rate"] for r in scored] == [1.0, 1.0]


def test_replay_refuses_execute_without_a_log(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["replay", "x.json", "--execute"]) == 2
    assert "give --log" in capsys.readouterr().err
    assert main(["replay", "x.json", "--speed", "0.9"]) == 2
    assert "speed ratio must be in (0, 0.5]" in capsys.readouterr().err


def test_speed_ratio_is_capped() -> None:
    with pytest.raises(ValueError, match="speed ratio"):
        SafetyConfig(speed_ratio=0.8)


def test_to_course_npz_needs_trials_of_thecube_plan(tmp_path: Path) -> None:
    path = tmp_path / "t.jsonl"
    TrialWriter(path, {"plan_sha256": "x"})
    with pytest.raises(ValueError, match="no trials"):
        to_course_npz(read_log(path), cube_plan(), tmp_path / "x.npz")


def test_the_sim_backend_gives_the_simulators_own_outcomes() -> None:
    """With an exact tag, replaying a plan on the sim backend is the simulator's attempt at the
    same pose, outcome for outcome (one sequence, one simulator)."""
    import meshes
    from hardware.sequence import SequenceConfig
    from hardware.sim_backend import SimBackend
    from sawyer_grasp_env.sim import GraspSimulator, SimConfig

    mesh = meshes.load("cube").mesh
    plan = cube_plan(1)
    T = plan.grasps[0].T_obj_tip.copy()
    T[0, 3] += 0.01  # off centre: a grasp with a measurable slip
    plan.grasps[0] = dataclasses.replace(plan.grasps[0], T_obj_tip=T)
    backend = SimBackend(mesh, SequenceConfig(), True, np.random.default_rng(0), tag_noise=0.0)
    try:
        cal = backend.calibrate()
        out = replay(plan, backend, ReplayConfig(execute=True, place=True), None, say=print)
    finally:
        backend.close()
    with GraspSimulator(mesh, SimConfig(place=True)) as sim:
        direct = sim.execute(cal.T_base_obj @ T)
    np.testing.assert_equal(dataclasses.asdict(out[0][2]), dataclasses.asdict(direct))
    assert direct.lifted and direct.placed_upright
    np.testing.assert_allclose(cal.T_base_obj, sim.T_world_obj0, atol=1e-12)


def test_robot_trials_record_each_phase(tmp_path: Path) -> None:
    robot = FakeRobot()
    out = replay(
        cube_plan(1),
        FakeBackend(robot, on_table()),
        ReplayConfig(execute=True),
        None,
        say=lambda s: None,
    )
    extra = out[0][2].extra
    assert set(extra) >= {"pregrasp_s", "approach_s", "close_s", "lift_s", "hold_s"}
    assert extra["gripper_opening_m"] == 0.045


def test_a_level_approach_near_the_table_is_refused_for_the_forearm() -> None:
    """A side grasp of the cube (approach level, tip 2.5 cm above the table) keeps the pads
    clear but not the forearm: refused before anything moves, as the simulator finds it
    'blocked'."""
    from analytic_planner.plan_file import PlannedGrasp

    plan = cube_plan(1)
    T = np.eye(4)
    T[:3, :3] = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # z along +x
    plan.grasps[0] = PlannedGrasp(
        plan.grasps[0].contacts, plan.grasps[0].normals, 0.05, T, 0.1, {"x": 1.0}
    )
    robot, said = FakeRobot(), []
    out = replay(
        plan, FakeBackend(robot, on_table()), ReplayConfig(execute=True), None, say=said.append
    )
    assert robot.sent == [] and out[0][2].failure is Failure.UNSAFE
    assert "the arm's links would come within" in said[0]
