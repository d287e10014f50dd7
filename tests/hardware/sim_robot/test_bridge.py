"""The whole real-robot path (calibration, streaming, gripper, judging, logging) through
``sawyer-grasp sim-robot``: the simulated Sawyer behind a rosbridge websocket, in real time, with
Intera's signals and timing; and the safety stops (collision, e-stop, Ctrl-C, a dead link),
watched by a second client as an observer in the lab would."""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from sim_robot_helpers import OBSTACLE, TAG, WALL, Observer, SimRobot

from robot_core.trial_log import read_log
from sawyer_grasp_cli import main

QUICK = ["--candidates", "120", "--mc-samples", "50", "--robust-samples", "10"]


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("simrobot")
    (path / "tag.yaml").write_text(TAG)
    out = str(path / "cube.json")
    assert main(["plan", "--object", "cube", "--top", "1", *QUICK, "--out", out]) == 0
    return path


@pytest.fixture
def robot(folder: Path) -> Iterator[SimRobot]:
    server = SimRobot(folder / "tag.yaml")
    yield server
    server.kill()


def _replay(folder: Path, server: SimRobot, log: Path, plan: str, *extra: str) -> int:
    return main(
        [
            "replay", str(folder / plan), "--backend", "rosbridge", "--host", "127.0.0.1",
            "--port", str(server.port), "--tag", str(folder / "tag.yaml"), "--execute",
            "--auto", "--log", str(log), *extra,
        ]
    )  # fmt: skip


def test_lift_and_place_trials_are_judged_by_the_grippers_own_signals(
    folder: Path, robot: SimRobot, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Three lift-only and two place trials of a cube plan in one lab session: every one
    lifts, judged by is_gripping and the opening beyond closed (15.5 mm for the 5 cm cube in
    slot 3), as the simulator backend finds on the same seeds."""
    lifts, places = tmp_path / "lift.jsonl", tmp_path / "place.jsonl"
    assert _replay(folder, robot, lifts, "cube.json", "--trials", "3") == 0
    capsys.readouterr()
    assert _replay(folder, robot, places, "cube.json", "--trials", "2", "--place") == 0
    assert "2 trials run, 2 lifted, 2 placed upright; logged to" in capsys.readouterr().out
    real = read_log(lifts).trials + read_log(places).trials
    assert [t["lifted"] for t in real] == [True] * 5
    for t in real:
        assert t["extra"]["held_opening_m"] == pytest.approx(0.05 - 0.0345, abs=1.5e-3)
        assert t["extra"]["close_s"] >= 0.6  # the sequence's close_time at least
    # the object was found again before every trial: placing moved it 15 cm and back
    ys = [t["calibration"]["T_base_obj"][1][3] for t in read_log(places).trials]
    assert ys[0] == pytest.approx(0.0, abs=0.01) and ys[1] == pytest.approx(-0.15, abs=0.01)
    # --auto: each place judged from the tag read after it (the cube lands within a degree)
    assert [t["placed_upright"] for t in read_log(places).trials] == [True, True]
    assert all(t["extra"]["placed_tilt_deg"] < 2.0 for t in read_log(places).trials)
    sim = tmp_path / "sim.jsonl"
    argv = ["replay", str(folder / "cube.json"), "--execute", "--log", str(sim), "--trials", "3"]
    assert main(argv) == 0
    assert [t["failure"] for t in read_log(sim).trials] == [t["failure"] for t in real[:3]]


def test_a_grasp_beside_the_object_is_judged_dropped(
    folder: Path, robot: SimRobot, tmp_path: Path
) -> None:
    import dataclasses

    from analytic_planner.plan_file import load_plan, save_plan

    plan = load_plan(folder / "cube.json")
    T = plan.grasps[0].T_obj_tip.copy()
    T[:3, 3] += T[:3, 1] * 0.09  # 9 cm along the closing axis: the pads close on air
    plan.grasps[0] = dataclasses.replace(plan.grasps[0], T_obj_tip=T)
    save_plan(plan, folder / "miss.json")
    log = tmp_path / "t.jsonl"
    assert _replay(folder, robot, log, "miss.json") == 0
    [trial] = read_log(log).trials
    assert trial["failure"] == "dropped" and trial["extra"]["held_opening_m"] < 0.002


def test_killing_the_robot_mid_trial_is_a_lost_connection(folder: Path, tmp_path: Path) -> None:
    server = SimRobot(folder / "tag.yaml")
    killer = threading.Timer(6.0, server.kill)  # calibration (~1.5 s), then mid-motion
    killer.start()
    log = tmp_path / "t.jsonl"
    try:
        assert _replay(folder, server, log, "cube.json", "--trials", "3") == 0
    finally:
        killer.cancel()
        server.kill()
    assert [t["failure"] for t in read_log(log).trials] == ["connection lost"]
    assert read_log(log).header["backend"] == "rosbridge"


def test_an_arm_blocked_without_a_collision_report_stalls(folder: Path, tmp_path: Path) -> None:
    """The arm pushes against a wall but the robot does not call it a collision (detection set
    insensitive): the goal is never reached, a stall, and the run stops."""
    server = SimRobot(folder / "tag.yaml", "--obstacle", WALL, "--collision-force", "1e6")
    log = tmp_path / "t.jsonl"
    try:
        assert _replay(folder, server, log, "cube.json", "--trials", "2") == 0
    finally:
        server.kill()
    assert [t["failure"] for t in read_log(log).trials] == ["stalled"]


def test_a_collision_stops_the_arm_for_good_and_ends_the_trial_as_a_collision(
    folder: Path, tmp_path: Path
) -> None:
    """The robot reports the push on the box and holds still for 2 s; the replay must stop
    streaming at once, or the arm resumes toward the old target when the pause ends."""
    server = SimRobot(folder / "tag.yaml", "--obstacle", OBSTACLE)
    watch = Observer(server.port)
    log = tmp_path / "t.jsonl"
    try:
        assert _replay(folder, server, log, "cube.json", "--trials", "2") == 0
        ended = time.monotonic()
        time.sleep(4.0)  # past the robot's 2 s pause
    finally:
        watch.close()
        server.kill()
    assert [t["failure"] for t in read_log(log).trials] == ["collision"]
    hit = watch.first(2)
    assert ended - hit < 1.0  # the trial ended (the hold commanded) within a second
    assert watch.moved(hit + 0.3, hit + 4.0) < 0.01  # and the arm never moved again


def test_an_e_stop_mid_trial_ends_it_as_such(folder: Path, tmp_path: Path) -> None:
    server = SimRobot(folder / "tag.yaml")
    watch = Observer(server.port)
    stop = threading.Timer(5.0, watch.publish, ("/robot/set_super_stop", {}))
    stop.start()
    log = tmp_path / "t.jsonl"
    try:
        assert _replay(folder, server, log, "cube.json", "--trials", "3") == 0
        ended = time.monotonic()
    finally:
        stop.cancel()
        watch.close()
        server.kill()
    assert [t["failure"] for t in read_log(log).trials] == ["e-stop"]
    assert ended - watch.first(3) < 1.0


@pytest.mark.parametrize("at", [5.0, 7.5])
def test_a_link_that_stops_answering_stops_the_run(folder: Path, tmp_path: Path, at: float) -> None:
    """The robot's side freezes with the socket open (SIGSTOP): no more joint states. The
    replay must notice from the heartbeat, not wait for the socket to close, whether it is
    streaming a motion or waiting for the gripper (``at`` s into the run)."""
    server = SimRobot(folder / "tag.yaml")
    log = tmp_path / "t.jsonl"
    frozen: list[float] = []

    def freeze() -> None:
        server.proc.send_signal(signal.SIGSTOP)
        frozen.append(time.monotonic())

    timer = threading.Timer(at, freeze)
    timer.start()
    try:
        assert _replay(folder, server, log, "cube.json", "--trials", "3") == 0
        ended = time.monotonic()
    finally:
        timer.cancel()
        server.proc.send_signal(signal.SIGCONT)
        server.kill()
    assert [t["failure"] for t in read_log(log).trials] == ["connection lost"]
    assert ended - frozen[0] < 1.0


def _wait_until_moving(watch: Observer, timeout: float) -> None:
    """Return once the observed arm has moved more than 0.01 rad within the last 0.5 s (the
    replay calibrates first, ~1.5 s on an idle machine and several times that on a loaded
    one); fail after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        now = time.monotonic()
        if watch.moved(now - 0.5, now) > 0.01:
            return
        time.sleep(0.05)
    pytest.fail(f"the arm did not start moving within {timeout} s")


def _as_in_a_terminal() -> None:
    """Ctrl-C's default action, as in the operator's terminal. A suite run as a background job
    (``make test &``) starts its children with SIGINT ignored, and a Python started so never
    raises KeyboardInterrupt: the replay would run its trial to the end."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_holds_the_arm_where_it_is(folder: Path, tmp_path: Path) -> None:
    """Ctrl-C in the replay's terminal: the replay commands the angles the arm is at (as
    intera_interface's exit_control_mode does) and the arm stays there. (Intera's own 0.2 s
    command timeout would stop it too, a few mrad further on; tests/hardware/test_streaming.py
    checks the commanded hold itself.)"""
    server = SimRobot(folder / "tag.yaml")
    watch = Observer(server.port)
    log = tmp_path / "t.jsonl"
    argv = [
        sys.executable, "-m", "sawyer_grasp_cli", "replay", str(folder / "cube.json"),
        "--backend", "rosbridge", "--host", "127.0.0.1", "--port", str(server.port),
        "--tag", str(folder / "tag.yaml"), "--execute", "--auto", "--log", str(log),
    ]  # fmt: skip
    try:
        replay = subprocess.Popen(
            argv,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            preexec_fn=_as_in_a_terminal,
        )
        _wait_until_moving(watch, timeout=60.0)  # mid-motion to the pre-grasp, however loaded
        replay.send_signal(signal.SIGINT)
        pressed = time.monotonic()
        out, _ = replay.communicate(timeout=30)
        time.sleep(3.0)
    finally:
        watch.close()
        server.kill()
    assert "stopped by the operator" in out
    assert [t["failure"] for t in read_log(log).trials] == ["aborted"]
    assert watch.moved(pressed - 0.5, pressed) > 0.005  # it was moving
    assert watch.moved(pressed + 0.5, pressed + 3.0) < 0.005  # and then held still


def test_a_table_higher_than_the_lab_said_is_hit_and_stops_the_arm(
    folder: Path, tmp_path: Path
) -> None:
    """The cube taken from the side, its tip 2.5 cm above the table: the forearm passes ~1 cm
    over a table at -0.15 m, which the checks refuse. Told the table is at -0.30 m (a wrong
    --table-z), they let it through, the forearm hits the real table, the robot reports it and
    the trial ends as a collision with the arm held."""
    import dataclasses

    import numpy as np

    from analytic_planner.plan_file import load_plan, save_plan

    plan = load_plan(folder / "cube.json")
    T = np.eye(4)
    T[:3, :3] = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # along +x
    plan.grasps[0] = dataclasses.replace(plan.grasps[0], T_obj_tip=T)
    save_plan(plan, folder / "side.json")
    server = SimRobot(folder / "tag.yaml")
    watch = Observer(server.port)
    log = tmp_path / "t.jsonl"
    try:
        assert _replay(folder, server, log, "side.json", "--table-z", "-0.3") == 0
        ended = time.monotonic()
        time.sleep(3.0)
    finally:
        watch.close()
        server.kill()
    assert [t["failure"] for t in read_log(log).trials] == ["collision"]
    hit = watch.first(2)
    assert ended - hit < 1.0 and watch.moved(hit + 0.3, hit + 3.0) < 0.01
