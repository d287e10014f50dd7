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
from hardware.calibration import Calibration, ObjectNotSeen
from hardware.intera import GRIPPER_OPEN
from hardware.replay import (
    ConnectionLost,
    GripperReading,
    ReplayConfig,
    RunStopped,
    TrialProtocol,
    auto_judge,
    execute_on_robot,
    find_object,
    replay,
)
from robot_core.motion import SafetyConfig, StepPlan
from robot_core.outcome import AttemptOutcome, Failure
from robot_core.robot import NEUTRAL
from robot_core.sequence import GraspSequence, Phase, SequenceConfig
from robot_core.trial_log import TrialWriter, read_log, summarize, to_course_npz
from sawyer_grasp_cli import main

#: Slot 3's inner-pad gap with the fingers closed, m (GripperSpec().closed_gap)
CLOSED_GAP = 0.0345


class FakeRobot:
    """Records every primitive it is sent and answers with Intera's gripper signals: the
    opening is *beyond fully closed* (0 closed, 0.041667 open), so fingers that close on an
    object of ``width`` in slot 3 stop at ``width - 0.0345`` with ``is_gripping``; on nothing
    they close to 0 without it. ``holds`` says whether the object is between the pads when
    they close; ``stuck_open`` makes the fingers stop short of open. Can fail on the n-th
    motion."""

    def __init__(
        self,
        fail_at: int | None = None,
        error: type[BaseException] = ConnectionLost,
        width: float = 0.05,
        holds: bool = True,
    ):
        self.sent: list[tuple[str, object]] = []
        self.waypoints: list[np.ndarray] = []
        self.fail_at, self.error = fail_at, error
        self.width, self.holds = width, holds
        self.opening, self.gripping = 0.0, False  # as a lift-only trial used to leave it
        self.stuck_open = False
        self.stopped = False

    def joint_positions(self) -> np.ndarray:
        return np.asarray(NEUTRAL, dtype=np.float64)

    def follow(self, waypoints: np.ndarray, duration: float) -> None:
        if self.fail_at is not None and len(self.sent) == self.fail_at:
            raise self.error("socket closed")
        self.sent.append(("follow", len(waypoints)))
        self.waypoints.append(np.asarray(waypoints))

    def gripper(self, close: bool, min_time: float = 0.0) -> GripperReading:
        self.sent.append(("gripper", "close" if close else "open"))
        if close:
            self.gripping = self.holds
            self.opening = self.width - CLOSED_GAP if self.holds else 0.0
        else:
            self.gripping = False
            self.opening = 0.03 if self.stuck_open else GRIPPER_OPEN
        return self.reading()

    def reading(self) -> GripperReading:
        return GripperReading(self.opening, self.gripping, 12.0 if self.gripping else 0.0)

    def set_payload(self, kg: float) -> None:
        self.sent.append(("payload", kg))

    def wait(self, seconds: float) -> None:
        self.sent.append(("wait", round(seconds, 3)))

    def stop(self) -> None:
        self.stopped = True


class FakeBackend:
    """A robot whose object is found at ``T`` (each calibration counted; ``moves`` shifts the
    object by this much (m, base x) after each trial, as placing does)."""

    name = "fake"

    def __init__(
        self,
        robot: FakeRobot,
        T_base_obj: np.ndarray,
        moves: float = 0.0,
        protocol: TrialProtocol | None = None,
    ) -> None:
        self.robot, self.T = robot, T_base_obj.copy()
        self.moves, self.calibrations, self.protocol = moves, 0, protocol

    def calibrate(self) -> Calibration:
        self.calibrations += 1
        return Calibration(self.T.copy(), 5, 0, 0.0)

    def joint_positions(self) -> np.ndarray:
        return self.robot.joint_positions()

    def execute(self, plans: list[StepPlan], sequence: GraspSequence) -> AttemptOutcome:
        out = execute_on_robot(self.robot, plans, auto_judge, self.protocol)
        self.T[0, 3] += self.moves
        return out

    def stop(self) -> None:
        self.robot.stop()


def _kinds(robot: FakeRobot) -> list[str]:
    return [f"{kind} {arg}" if kind == "gripper" else kind for kind, arg in robot.sent]


def test_the_command_sequence_on_a_robot(tmp_path: Path) -> None:
    robot = FakeRobot()
    cfg = ReplayConfig(trials=1, place=True, execute=True)
    log = TrialWriter(tmp_path / "t.jsonl", {"plan_sha256": "x"})
    results = replay(cube_plan(1), FakeBackend(robot, on_table()), cfg, log, say=lambda s: None)
    assert [r[2].lifted for r in results] == [True]
    assert _kinds(robot) == [
        "follow", "gripper open",  # the safe pose, the gripper opened
        "follow", "follow", "gripper close", "follow", "wait",  # pre-grasp ... hold
        "follow", "follow", "gripper open", "follow", "wait",  # transport ... settle
    ]  # fmt: skip
    assert robot.sent[3] == ("follow", 10)  # the 10 cm approach in 1 cm waypoints
    np.testing.assert_allclose(robot.waypoints[0][-1], NEUTRAL)


def test_a_held_object_narrower_than_the_open_gap_is_judged_held() -> None:
    """Intera's opening is beyond fully closed: a 5 cm cube held in slot 3 reads 15.5 mm, a
    3.6 cm one 1.5 mm (fingers stopped 1.5 mm short of closed, below the 2 mm margin: not
    holding), and fingers closed on nothing read 0."""
    cfg = ReplayConfig(execute=True)
    for width, holds, lifted in [
        (0.05, True, True),
        (0.0385, True, True),  # 4.0 mm beyond closed
        (0.0355, True, False),  # 1.0 mm: as good as closed, whatever is_gripping says
        (0.05, False, False),
    ]:
        robot = FakeRobot(width=width, holds=holds)
        out = replay(cube_plan(1), FakeBackend(robot, on_table()), cfg, None, say=lambda s: None)
        assert out[0][2].lifted is lifted, (width, holds)
        assert out[0][2].failure is (None if lifted else Failure.DROPPED)


def test_a_lift_only_trial_puts_the_object_back_and_opens_first() -> None:
    """Lift-only: after the hold the object is lowered back to 5 mm above where it was
    grasped, released, and the arm retreats; the next trial starts by opening the gripper."""
    from robot_core.robot import forward_kinematics

    robot = FakeRobot()
    cfg = ReplayConfig(trials=2, execute=True)
    out = replay(cube_plan(1), FakeBackend(robot, on_table()), cfg, None, say=lambda s: None)
    assert [o.lifted for _, _, o in out] == [True, True]
    one_trial = [
        "follow", "gripper open", "follow", "follow", "gripper close", "follow", "wait",
        "follow", "gripper open", "follow",  # lower, release, retreat
    ]  # fmt: skip
    assert _kinds(robot) == one_trial * 2
    grasp_z = forward_kinematics(robot.waypoints[2][-1], "right_gripper_tip")[2, 3]
    lowered_z = forward_kinematics(robot.waypoints[4][-1], "right_gripper_tip")[2, 3]
    retreat_z = forward_kinematics(robot.waypoints[5][-1], "right_gripper_tip")[2, 3]
    assert lowered_z - grasp_z == pytest.approx(SequenceConfig().place_clearance, abs=1e-4)
    assert retreat_z - lowered_z == pytest.approx(SequenceConfig().retreat_height, abs=1e-4)


def test_a_gripper_that_does_not_open_stops_the_run(tmp_path: Path) -> None:
    robot = FakeRobot()
    robot.stuck_open = True
    log_path = tmp_path / "t.jsonl"
    log = TrialWriter(log_path, {"plan_sha256": "x"})
    said: list[str] = []
    cfg = ReplayConfig(trials=3, execute=True)
    out = replay(cube_plan(1), FakeBackend(robot, on_table()), cfg, log, say=said.append)
    assert [o.failure for _, _, o in out] == [Failure.GRIPPER_FAULT]
    assert _kinds(robot) == ["follow", "gripper open"] and robot.stopped
    assert "did not open before the grasp" in said[0]
    assert read_log(log_path).trials[0]["failure"] == "gripper fault"


def test_when_nothing_is_held_nothing_is_carried_or_put_back() -> None:
    robot = FakeRobot(holds=False)
    cfg = ReplayConfig(execute=True, place=True)
    out = replay(cube_plan(1), FakeBackend(robot, on_table()), cfg, None, say=lambda s: None)
    assert out[0][2].failure is Failure.DROPPED
    assert _kinds(robot)[7:] == ["gripper open", "wait"]  # no transport, lower or retreat


def test_each_trial_finds_the_object_again(tmp_path: Path) -> None:
    """Placing moves the object 15 cm: the second trial re-reads the tag and grasps it where
    it now is, and the log keeps each trial's calibration."""
    from robot_core.robot import forward_kinematics

    robot = FakeRobot()
    backend = FakeBackend(robot, on_table(), moves=-0.15)
    log_path = tmp_path / "t.jsonl"
    cfg = ReplayConfig(trials=2, execute=True, place=True)
    replay(cube_plan(1), backend, cfg, TrialWriter(log_path, {"plan_sha256": "x"}), say=print)
    assert backend.calibrations == 3  # the first, and one after each place (it judges it)
    first, second = (
        forward_kinematics(robot.waypoints[k][-1], "right_gripper_tip")[:3, 3] for k in (2, 9)
    )  # the end of each approach
    np.testing.assert_allclose(second - first, [-0.15, 0.0, 0.0], atol=2e-3)
    trials = read_log(log_path).trials
    assert [t["calibration"]["T_base_obj"][0][3] for t in trials] == pytest.approx([0.65, 0.50])
    assert [t["placed_upright"] for t in trials] == [True, True]


class Vanishing(FakeBackend):
    """The tag is seen for the first ``seen`` calibrations only."""

    def __init__(self, robot: FakeRobot, seen: int) -> None:
        super().__init__(robot, on_table())
        self.seen = seen

    def calibrate(self) -> Calibration:
        if self.calibrations >= self.seen:
            self.calibrations += 1
            raise ObjectNotSeen("saw AR tag 3 0 times in 10 s, needed 10")
        return super().calibrate()


def test_an_object_not_seen_again_stops_the_run_cleanly_without_an_operator() -> None:
    clock = iter(np.arange(0.0, 1000.0, 7.0))
    said: list[str] = []
    backend = Vanishing(FakeRobot(), seen=1)
    backend.calibrate()  # the run's first calibration; then the tag is gone
    with pytest.raises(RunStopped, match="not seen for 20 s"):
        find_object(
            backend, TrialProtocol(object_wait=20), said.append, None, lambda: next(clock), print
        )
    assert backend.calibrations == 1 + 3  # read again at t = 7, 14 and 21 s
    assert "waiting up to 20 s" in said[0]
    out = replay(
        cube_plan(1),
        Vanishing(FakeRobot(), seen=1),
        ReplayConfig(trials=3, execute=True, protocol=TrialProtocol(object_wait=0)),
        None,
        say=said.append,
    )
    assert [o.lifted for _, _, o in out] == [True]
    assert "the run stopped before grasp 0 trial 1" in said[-1]


def test_the_operator_is_asked_to_put_the_object_back() -> None:
    asked: list[str] = []
    backend = Vanishing(FakeRobot(), seen=1)
    backend.calibrate()
    answers = iter(["", "q"])  # Enter without putting it back, then stop

    def ask(prompt: str) -> str:
        asked.append(prompt)
        return next(answers)

    with pytest.raises(RunStopped, match="by the operator"):
        find_object(backend, TrialProtocol(), print, ask)
    assert len(asked) == 2 and "put the object back in view" in asked[0]

    def put_back(prompt: str) -> str:
        backend.seen = 100
        return ""

    backend = Vanishing(FakeRobot(), seen=1)
    backend.calibrate()
    assert find_object(backend, TrialProtocol(), print, put_back).used == 5
    assert backend.calibrations == 3


def test_a_dry_run_sends_nothing_and_logs_nothing(tmp_path: Path) -> None:
    robot = FakeRobot()
    said: list[str] = []
    out = replay(cube_plan(), FakeBackend(robot, on_table()), ReplayConfig(), None, say=said.append)
    assert out == [] and robot.sent == []
    assert len(said) == 2 and "dry run: nothing moves" in said[0] and "approach" in said[0]


def test_an_unsafe_pose_is_refused_before_anything_moves(tmp_path: Path) -> None:
    """The object 'seen' under the lab's measured table: the grasp would put the pads into
    it."""
    robot = FakeRobot()
    low = on_table()
    low[2, 3] = -0.16
    log = TrialWriter(tmp_path / "t.jsonl", {"plan_sha256": "x"})
    said: list[str] = []
    cfg = ReplayConfig(execute=True, safety=SafetyConfig(table_z=-0.15))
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
        if calls["n"] == 2 * 6 + 2:  # the second motion (pre-grasp) of the third trial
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
    with pytest.raises(ValueError, match="no judged trials"):
        to_course_npz(read_log(path), cube_plan(), tmp_path / "x.npz")


def test_the_sim_backend_runs_the_checked_plan_in_the_simulator() -> None:
    """With an exact tag, replaying a plan on the sim backend is the simulator's run of the
    replay's own checked plan (its joint motions, not paths of the simulator's), outcome for
    outcome: one sequence, one plan, one simulator."""
    import meshes
    from hardware.sim_backend import SimBackend
    from robot_core.sequence import SequenceConfig
    from sawyer_grasp_env.sim import GraspSimulator, SimConfig

    mesh = meshes.load("cube").mesh
    plan = cube_plan(1)
    T = plan.grasps[0].T_obj_tip.copy()
    T[0, 3] += 0.01  # off centre: a grasp with a measurable slip
    plan.grasps[0] = dataclasses.replace(plan.grasps[0], T_obj_tip=T)
    backend = SimBackend(mesh, SequenceConfig(), True, np.random.default_rng(0), tag_noise=0.0)
    sent: list[tuple[object, object]] = []
    execute = backend.execute

    def spy(plans, sequence):  # type: ignore[no-untyped-def]
        sent.append((plans, sequence))
        return execute(plans, sequence)

    backend.execute = spy  # type: ignore[method-assign]
    try:
        out = replay(plan, backend, ReplayConfig(execute=True, place=True), None, say=print)
    finally:
        backend.close()
    [(plans, seq)] = sent
    T_grasp = seq.step(Phase.APPROACH).T_base_tip  # type: ignore[attr-defined]
    with GraspSimulator(mesh, SimConfig(place=True)) as sim:
        direct = sim.execute(T_grasp, follow_on=True, sequence=seq, plans=plans)  # type: ignore[arg-type]
    np.testing.assert_equal(dataclasses.asdict(out[0][2]), dataclasses.asdict(direct))
    assert direct.lifted and direct.placed_upright and direct.slip > 0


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
    assert set(extra) >= {"ready_s", "open_s", "pregrasp_s", "approach_s", "close_s", "hold_s"}
    assert extra["gripper_opening_m"] == pytest.approx(0.05 - CLOSED_GAP)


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


def test_the_course_export_keeps_failure_kinds_and_leaves_out_cut_short_trials(
    tmp_path: Path,
) -> None:
    """A stall or a lost link says nothing about the grasp: not a result, but counted."""
    path = tmp_path / "t.jsonl"
    log = TrialWriter(path, {"plan_sha256": "x"})
    log.record(0, 0, AttemptOutcome(True, None, None))
    log.record(0, 1, AttemptOutcome(False, None, Failure.STALLED))
    log.record(0, 2, AttemptOutcome(False, None, Failure.DROPPED))
    log.record(1, 0, AttemptOutcome(False, None, Failure.CONNECTION_LOST))
    out = tmp_path / "real.npz"
    to_course_npz(read_log(path), cube_plan(2), out)
    with np.load(out) as data:
        assert data["results"].tolist() == [[1, 0]]
        assert data["failures"].tolist() == [["", "dropped"]]
        assert data["interrupted"].tolist() == [1]
    assert summarize(read_log(path))[0]["failures"] == {"stalled": 1, "dropped": 1}


def _side_grasp_plan() -> object:
    """The cube grasped from the side: approach level along base +x, tip at the cube's centre
    (2.5 cm above its table)."""
    from analytic_planner.plan_file import PlannedGrasp

    plan = cube_plan(1)
    T = np.eye(4)
    T[:3, :3] = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # z along +x
    plan.grasps[0] = PlannedGrasp(
        plan.grasps[0].contacts, plan.grasps[0].normals, 0.05, T, 0.1, {"x": 1.0}
    )
    return plan


def test_the_table_is_where_the_object_stands() -> None:
    """On a table 10 cm higher than the default, the cube's level side approach (forearm about
    1 cm above a table at -0.15 m) would run the forearm into it: the clearances follow the
    calibration. With the lab's measured height the check uses that instead."""
    high = on_table()
    high[:3, 3] = (0.65, 0.2, -0.025)  # the cube on a table top at z = -0.05
    said: list[str] = []
    robot = FakeRobot()
    cfg = ReplayConfig(execute=True)
    out = replay(_side_grasp_plan(), FakeBackend(robot, high), cfg, None, say=said.append)
    assert out[0][2].failure is Failure.UNSAFE and robot.sent == []
    assert "within 10 mm of the table" in said[0]
    fixed = dataclasses.replace(cfg, safety=SafetyConfig(table_z=-0.15))
    out = replay(_side_grasp_plan(), FakeBackend(robot, high), fixed, None, say=print)
    assert out[0][2].failure is None  # what the fixed -0.15 m let through


def test_a_joint_space_move_through_the_table_is_refused_before_anything_moves() -> None:
    """Both ends of this move are above the table (tip at -0.039 and +0.089 m); the straight
    joint-space line between them, which the robot is streamed along, takes the tip to
    -0.185 m."""
    from robot_core.motion import UnsafeMotion, plan_motion
    from robot_core.robot import forward_kinematics
    from robot_core.sequence import Motion, Phase, Step

    a = np.array([-0.0, -0.47, -0.22, 1.75, -0.15, -0.61, 3.5])
    b = np.array([-1.27, -0.25, 1.08, 2.7, 0.57, 0.11, 3.62])
    move = Step(Phase.READY, Motion.MOVE, forward_kinematics(b, "right_gripper_tip"), 0.0, tuple(b))
    seq = GraspSequence((move,))
    with pytest.raises(UnsafeMotion, match=r"on the way.*the joint-space motion dips"):
        plan_motion(seq, a, SafetyConfig(table_z=-0.15))
    plan_motion(seq, a, SafetyConfig(table_z=-0.30))  # a lower table: the same move is fine


def test_the_held_objects_mass_is_the_robots_payload_while_it_is_held() -> None:
    cfg = ReplayConfig(execute=True, place=True)
    with_mass = TrialProtocol(payload=0.25)
    robot = FakeRobot()
    replay(cube_plan(1), FakeBackend(robot, on_table(), protocol=with_mass), cfg, None, say=print)
    assert _kinds(robot) == [
        "follow", "gripper open", "follow", "follow", "gripper close", "payload",
        "follow", "wait", "follow", "follow", "gripper open", "payload", "follow", "wait",
    ]  # fmt: skip
    assert [arg for kind, arg in robot.sent if kind == "payload"] == [0.25, 0.0]
    robot = FakeRobot(holds=False)
    replay(cube_plan(1), FakeBackend(robot, on_table(), protocol=with_mass), cfg, None, say=print)
    assert "payload" not in _kinds(robot)  # nothing held: no load


def test_the_way_to_the_grasp_keeps_the_open_fingers_out_of_the_object() -> None:
    """A box where the tip passes half-way from the safe pose to the pre-grasp is swept
    through (refused); the cube itself, where the grasp is, is not (accepted)."""
    from robot_core.motion import ObjectBox, UnsafeMotion, plan_motion
    from robot_core.robot import forward_kinematics, solve_ik
    from robot_core.sequence import Phase, grasp_sequence

    T_grasp = on_table() @ cube_plan(1).grasps[0].T_obj_tip
    seq = grasp_sequence(T_grasp, place=False)
    q_pre = solve_ik(seq.step(Phase.PREGRASP).T_base_tip, seeds=[np.asarray(NEUTRAL)]).q
    halfway = np.eye(4)
    halfway[:3, 3] = forward_kinematics((np.asarray(NEUTRAL) + q_pre) / 2, "right_gripper_tip")[
        :3, 3
    ]
    safety = SafetyConfig(table_z=-0.15)
    in_the_way = ObjectBox(halfway, (-0.01, -0.01, -0.01), (0.01, 0.01, 0.01))
    with pytest.raises(UnsafeMotion, match="pregrasp: on the way, the open fingers"):
        plan_motion(seq, np.asarray(NEUTRAL), safety, obj=in_the_way)
    cube = ObjectBox(on_table(), (-0.025, -0.025, -0.025), (0.025, 0.025, 0.025))
    plans = plan_motion(seq, np.asarray(NEUTRAL), safety, obj=cube)
    assert [p.step.phase for p in plans][-1] is Phase.RETREAT


def test_an_unknown_upright_is_not_a_topple() -> None:
    """--auto without the tag read again (recalibrate off) cannot sense upright: a placed,
    lifted trial is a success of unknown orientation (None), not `toppled` (issue 30, H3)."""
    robot = FakeRobot()
    backend = FakeBackend(robot, on_table())
    cfg = ReplayConfig(execute=True, place=True, protocol=TrialProtocol(recalibrate=False))
    out = replay(cube_plan(1), backend, cfg, None, say=print)
    assert out[0][2].failure is None and out[0][2].placed_upright is None
    assert backend.calibrations == 1


def _turned(angle: float, about: int = 0, dz: float = 0.0) -> np.ndarray:
    """The cube on the table, turned by ``angle`` (rad) about base axis ``about`` and raised
    by ``dz`` (m)."""
    from scipy.spatial.transform import Rotation

    T = on_table()
    T[:3, :3] = Rotation.from_rotvec(angle * np.eye(3)[about]).as_matrix() @ T[:3, :3]
    T[2, 3] += dz
    return T


class Toppling(FakeBackend):
    """Each place leaves the object at ``after`` (a pose); ``stand_up()`` puts it back."""

    def __init__(self, after: np.ndarray) -> None:
        super().__init__(FakeRobot(), on_table())
        self.after = after

    def execute(self, plans: list[StepPlan], sequence: GraspSequence) -> AttemptOutcome:
        out = super().execute(plans, sequence)
        self.T = self.after.copy()
        return out

    def stand_up(self, prompt: str) -> str:
        self.T = on_table()
        return ""


@pytest.mark.parametrize(
    ("after", "upright"),
    [
        (_turned(np.radians(9.5)), True),  # the tolerance is 10 degrees
        (_turned(np.radians(10.5), about=1), False),
        (_turned(0.0, dz=0.009), True),  # the origin within 1 cm of its start height
        (_turned(0.0, dz=0.011), False),
        (_turned(np.pi, about=1), False),  # upside down
    ],
)
def test_an_auto_place_is_judged_from_the_tag_read_after_it(
    after: np.ndarray, upright: bool, tmp_path: Path
) -> None:
    """--auto: the tag read after a place (the next trial's calibration) judges it as the
    simulator does, to the tolerance's edge; a topple is logged as such with its tilt, and
    the trial after it is not grasped on the wrong face: the run waits for the object to be
    stood up and stops, saying why."""
    backend, said = Toppling(after), list[str]()
    log = TrialWriter(tmp_path / "t.jsonl", {"plan_sha256": "x"})
    cfg = ReplayConfig(trials=2, execute=True, place=True, protocol=TrialProtocol(object_wait=0))
    out = replay(cube_plan(1), backend, cfg, log, say=said.append)
    first = read_log(tmp_path / "t.jsonl").trials[0]
    assert first["placed_upright"] is upright
    assert first["failure"] == (None if upright else "toppled")
    tilt = np.degrees(np.arccos(np.clip(after[2, 2], -1, 1)))
    assert first["extra"]["placed_tilt_deg"] == pytest.approx(tilt, abs=1e-6)
    if upright or tilt <= 10.0:
        assert [o.lifted for _, _, o in out] == [True, True]
    else:
        assert len(out) == 1 and _kinds(backend.robot).count("gripper close") == 1
        assert said[-1] == (
            f"the run stopped before grasp 0 trial 1: the object was not standing for 0 s (it "
            f"lies {tilt:.0f} degrees from standing as its plan has it (its mesh's +z up)); "
            "resume with --resume once it is back"
        )


class HiddenOnce(FakeBackend):
    """The tag is not seen at the read right after the first trial (the arm, a hand), then
    again."""

    def calibrate(self) -> Calibration:
        if self.calibrations == 1:
            self.calibrations += 1
            raise ObjectNotSeen("saw AR tag 3 0 times in 10 s, needed 10")
        return super().calibrate()


def test_a_place_not_seen_at_once_is_left_unjudged() -> None:
    """A reading after a wait may follow a person's hand, so only one taken at once judges a
    place: here the first place stays unknown (None, not toppled), the next trial finds the
    object by the usual wait, and its own place is judged."""
    backend = HiddenOnce(FakeRobot(), on_table())
    cfg = ReplayConfig(trials=2, execute=True, place=True, protocol=TrialProtocol(object_wait=5))
    out = replay(cube_plan(1), backend, cfg, None, say=print)
    assert [(o.placed_upright, o.failure) for _, _, o in out] == [(None, None), (True, None)]
    assert "placed_tilt_deg" not in out[0][2].extra and backend.calibrations == 4


def test_the_operator_is_asked_to_stand_a_toppled_object_up() -> None:
    asked: list[str] = []
    backend = Toppling(_turned(np.pi / 2))  # on its side

    def ask(prompt: str) -> str:
        asked.append(prompt)
        return backend.stand_up(prompt)

    cfg = ReplayConfig(trials=2, execute=True, place=True)
    out = replay(cube_plan(1), backend, cfg, None, say=print, ask=ask)
    assert [o.failure for _, _, o in out] == [Failure.TOPPLED, Failure.TOPPLED]
    assert len(asked) == 1 and "stand the object up as its plan has it" in asked[0]
    assert "lies 90 degrees" in asked[0]


def test_a_dry_run_on_an_object_lying_on_another_face_refuses_every_grasp() -> None:
    """The plan's table plane and approaches are for the object standing as in its mesh
    file: upside down, the table it implies would be 5 cm above the real one."""
    robot, said = FakeRobot(), list[str]()
    replay(cube_plan(2), FakeBackend(robot, _turned(np.pi)), ReplayConfig(), None, say=said.append)
    assert robot.sent == [] and len(said) == 2
    assert all(
        line.endswith(
            "refused: it lies 180 degrees from standing as its plan has it (its mesh's +z up)"
        )
        for line in said
    )


def test_the_arm_clearance_is_kept_to_the_millimetre() -> None:
    """A pose whose lowest link is 5 mm above the table breaks the 10 mm arm clearance; 15 mm
    keeps it (issue 30, M1: the check was only tested far below the table)."""
    from robot_core.motion import UnsafeMotion, plan_motion
    from robot_core.robot import arm_lowest, forward_kinematics
    from robot_core.sequence import Motion, Phase, Step

    q = np.asarray(NEUTRAL)
    low = arm_lowest(q)
    move = Step(Phase.READY, Motion.MOVE, forward_kinematics(q, "right_gripper_tip"), 0.0, NEUTRAL)
    seq = GraspSequence((move,))
    with pytest.raises(UnsafeMotion, match="within 10 mm of the table"):
        plan_motion(seq, q, SafetyConfig(table_z=low - 0.005))
    plan_motion(seq, q, SafetyConfig(table_z=low - 0.015))
    # the same pose as a tip target, reached by inverse kinematics (no motion on the way)
    to_pose = Step(Phase.PREGRASP, Motion.MOVE, forward_kinematics(q, "right_gripper_tip"), 0.0)
    with pytest.raises(UnsafeMotion, match=r"pregrasp: tip at .* within 10 mm of the table"):
        plan_motion(GraspSequence((to_pose,)), q, SafetyConfig(table_z=low - 0.005))


def test_a_joint_jump_over_the_limit_between_waypoints_is_refused() -> None:
    """0.2 rad between straight-line waypoints is over the 0.15 rad limit (issue 30, M2)."""
    from robot_core.motion import UnsafeMotion, _check_jumps
    from robot_core.sequence import Motion, Phase, Step

    step = Step(Phase.APPROACH, Motion.LINE, np.eye(4), 0.4)
    path = np.zeros((3, 7))
    path[2, 3] = 0.2
    with pytest.raises(UnsafeMotion, match=r"a joint jumps 0\.20 rad"):
        _check_jumps(path, step, SafetyConfig(table_z=-0.15))
    path[2, 3] = 0.14
    _check_jumps(path, step, SafetyConfig(table_z=-0.15))


class JudgingBackend(FakeBackend):
    """A fake backend whose trials are judged by ``judge`` (an operator's answers), recording
    what it was asked."""

    def __init__(self, robot: FakeRobot, answer: tuple[bool, bool | None], **kw: object) -> None:
        super().__init__(robot, on_table(), **kw)  # type: ignore[arg-type]
        self.answer, self.asked = answer, []  # type: list[tuple[bool, bool]]

    def execute(self, plans: list[StepPlan], sequence: GraspSequence) -> AttemptOutcome:
        def judge(holding: bool, placed: bool) -> tuple[bool, bool | None]:
            self.asked.append((holding, placed))
            return self.answer

        return execute_on_robot(self.robot, plans, judge, self.protocol)


def _one(backend: FakeBackend, place: bool) -> AttemptOutcome:
    cfg = ReplayConfig(execute=True, place=place)
    return replay(cube_plan(1), backend, cfg, None, say=lambda s: None)[0][2]


@pytest.mark.parametrize(
    ("answer", "failure"),
    [((True, True), None), ((True, False), Failure.TOPPLED), ((False, None), Failure.DROPPED)],
)
def test_a_place_is_judged_as_the_operator_says(
    answer: tuple[bool, bool | None], failure: Failure | None
) -> None:
    """The operator is asked with the gripper's guess (holding) and placed=True; a lifted
    object put down on its side is toppled, not a success."""
    backend = JudgingBackend(FakeRobot(), answer)
    out = _one(backend, place=True)
    assert backend.asked == [(True, True)]
    assert (out.lifted, out.placed_upright, out.failure) == (answer[0], answer[1], failure)


def test_a_lift_only_trial_asks_no_placement_and_records_the_fingers() -> None:
    """Lift-only: asked with placed=False, no upright recorded whatever the answer; the
    closed and the held opening (beyond closed, m), the force and each phase's time go into
    the outcome."""
    backend = JudgingBackend(FakeRobot(width=0.05), (True, True))
    out = _one(backend, place=False)
    assert backend.asked == [(True, False)] and out.placed_upright is None
    assert out.failure is None and out.grip_forces == (12.0, 12.0)
    assert out.extra["gripper_opening_m"] == pytest.approx(0.05 - CLOSED_GAP)
    assert out.extra["held_opening_m"] == pytest.approx(0.05 - CLOSED_GAP)
    phases = [k for k in out.extra if k.endswith("_s")]
    assert phases[:3] == ["ready_s", "open_s", "pregrasp_s"]
    assert all(0.0 <= out.extra[k] < 1.0 for k in phases)


def test_nothing_held_is_asked_as_such_and_nothing_is_placed() -> None:
    backend = JudgingBackend(FakeRobot(holds=False), (False, None))
    out = _one(backend, place=True)
    assert backend.asked == [(False, False)]
    assert out.failure is Failure.DROPPED and out.placed_upright is None
    assert out.grip_forces == (0.0, 0.0) and out.extra["gripper_opening_m"] == 0.0


def test_the_payload_is_set_while_held_and_cleared_at_release() -> None:
    robot = FakeRobot()
    _one(JudgingBackend(robot, (True, None), protocol=TrialProtocol(payload=0.25)), place=False)
    payloads = [arg for kind, arg in robot.sent if kind == "payload"]
    assert payloads == [0.25, 0.0]
    kinds = _kinds(robot)
    assert kinds.index("payload") == kinds.index("gripper close") + 1
    robot = FakeRobot(holds=False)
    _one(JudgingBackend(robot, (False, None), protocol=TrialProtocol(payload=0.25)), place=False)
    assert [k for k, _ in robot.sent if k == "payload"] == []


def test_an_opening_short_of_open_by_more_than_the_tolerance_stops_the_run() -> None:
    """3 mm short of open is allowed with a 3 mm tolerance (a worn finger); 11.7 mm short is
    a fault, said with both openings in millimetres."""
    from hardware.replay import GripperFault

    robot = FakeRobot()
    robot.stuck_open = True  # opens to 30 mm
    proto = TrialProtocol(open_tolerance=GRIPPER_OPEN - 0.03)
    assert _one(JudgingBackend(robot, (True, None), protocol=proto), place=False).lifted
    robot = FakeRobot()
    robot.stuck_open = True
    with pytest.raises(GripperFault) as fault:
        execute_on_robot(robot, _plans(), auto_judge, TrialProtocol())
    assert str(fault.value) == (
        "the gripper did not open before the grasp (opening 30.0 mm of 41.7 mm): is it still "
        "holding something?"
    )


def _plans() -> list[StepPlan]:
    """The checked plans of the cube plan's first grasp, lift only."""
    backend = Recording(FakeRobot())
    replay(cube_plan(1), backend, ReplayConfig(execute=True), None, say=lambda s: None)
    return backend.plans[0]


def test_waiting_for_the_object_reads_every_second_tells_once_and_stops_at_the_deadline() -> None:
    """Without an operator: one line said, the tag read again each 1 s slept, and at exactly
    the deadline the run stops, in words that say how to go on."""
    t = [0.0]
    slept: list[float] = []

    def sleep(seconds: float) -> None:
        slept.append(seconds)
        t[0] += seconds

    said: list[str] = []
    backend = Vanishing(FakeRobot(), seen=1)
    backend.calibrate()
    with pytest.raises(RunStopped) as stopped:
        find_object(backend, TrialProtocol(object_wait=3), said.append, None, lambda: t[0], sleep)
    assert slept == [1.0, 1.0, 1.0] and backend.calibrations == 1 + 4  # at t = 0, 1, 2, 3 s
    tag = "saw AR tag 3 0 times in 10 s, needed 10"
    assert said == [f"object not seen ({tag}); waiting up to 3 s"]
    assert str(stopped.value) == (
        f"the object was not seen for 3 s ({tag}); resume with --resume once it is back"
    )
    with pytest.raises(RunStopped) as by_hand:
        find_object(Vanishing(FakeRobot(), seen=0), TrialProtocol(), print, lambda p: " Q")
    assert str(by_hand.value) == "stopped by the operator"


class Recording(FakeBackend):
    """Keeps the checked plans and the sequence of every trial."""

    def __init__(self, robot: FakeRobot) -> None:
        super().__init__(robot, on_table())
        self.plans: list[list[StepPlan]] = []
        self.sequences: list[GraspSequence] = []

    def execute(self, plans: list[StepPlan], sequence: GraspSequence) -> AttemptOutcome:
        self.plans.append(plans)
        self.sequences.append(sequence)
        return super().execute(plans, sequence)


def test_places_alternate_direction_so_the_object_walks_to_and_fro() -> None:
    """Four place trials of one grasp: the transport goes place_offset, then back by it, then
    out again, then back; each from the grasp the plan gives (its own pre-grasp offset)."""
    from robot_core.sequence import Phase

    backend = Recording(FakeRobot())
    plan = cube_plan(1)
    replay(
        plan, backend, ReplayConfig(trials=4, execute=True, place=True), None, say=lambda s: None
    )
    dx, dy = SequenceConfig().place_offset
    moves = []
    for seq in backend.sequences:
        poses = {s.phase: s.T_base_tip for s in seq.steps}
        moves.append(poses[Phase.TRANSPORT][:2, 3] - poses[Phase.LIFT][:2, 3])
        above = poses[Phase.PREGRASP][:3, 3] - poses[Phase.APPROACH][:3, 3]
        assert np.linalg.norm(above) == pytest.approx(plan.grasps[0].pregrasp_offset, abs=1e-9)
    np.testing.assert_allclose(moves, [(dx, dy), (-dx, -dy), (dx, dy), (-dx, -dy)], atol=1e-9)


def test_each_log_line_names_the_backend_and_its_time(tmp_path: Path) -> None:
    from datetime import datetime

    log_path = tmp_path / "t.jsonl"
    log = TrialWriter(log_path, {"plan_sha256": "x"})
    replay(
        cube_plan(1),
        FakeBackend(FakeRobot(), on_table()),
        ReplayConfig(execute=True),
        log,
        say=lambda s: None,
    )
    [trial] = read_log(log_path).trials
    assert trial["backend"] == "fake"
    stamp = datetime.fromisoformat(trial["time"])
    assert abs((datetime.now(stamp.tzinfo) - stamp).total_seconds()) < 120
