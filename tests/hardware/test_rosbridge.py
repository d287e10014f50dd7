"""The rosbridge backend against a local websocket server that speaks rosbridge v2 and plays a
Sawyer: what is sent, nothing in a dry run, unsafe poses refused, a dropped connection logged."""

from __future__ import annotations

import json
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest
from fake_rosbridge import FakeSawyer, tag_on_table

from robot_core.trial_log import read_log
from sawyer_grasp_cli import main

QUICK = ["--candidates", "120", "--mc-samples", "50", "--robust-samples", "10"]
MOTION_TOPICS = (
    "/robot/limb/right/joint_command",
    "/io/end_effector/right_gripper/command",
    "/robot/limb/right/set_speed_ratio",
)


@pytest.fixture(scope="module")
def cube_plan(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("rb") / "cube.json"
    assert main(["plan", "--object", "cube", "--top", "1", *QUICK, "--out", str(out)]) == 0
    return out


@pytest.fixture
def sawyer() -> Iterator[FakeSawyer]:
    fake = FakeSawyer(tag_on_table())
    yield fake
    fake.shutdown()


def _tag(folder: Path) -> Path:
    path = folder / "cube_tag.yaml"
    path.write_text(
        "object: cube\ntag_id: 3\ntranslation: [0, 0, 0]\nrotation_xyzw: [0, 0, 0, 1]\n"
        "finger_slot: 3\n"
    )
    return path


def _argv(plan: Path, fake: FakeSawyer, folder: Path, *extra: str) -> list[str]:
    return [
        "replay", str(plan), "--backend", "rosbridge", "--host", "127.0.0.1",
        "--port", str(fake.port), "--tag", str(_tag(folder)), "--readings", "5", *extra,
    ]  # fmt: skip


def test_a_trial_streams_joint_commands_and_drives_the_gripper(
    cube_plan: Path, sawyer: FakeSawyer, tmp_path: Path
) -> None:
    log = tmp_path / "t.jsonl"
    assert main(_argv(cube_plan, sawyer, tmp_path, "--execute", "--auto", "--log", str(log))) == 0
    commands = sawyer.published("/robot/limb/right/joint_command")
    assert len(commands) > 100  # streamed at 100 Hz through the motions
    first = commands[0]
    assert first["mode"] == 1 and first["names"] == [f"right_j{i}" for i in range(7)]
    assert sawyer.published("/robot/limb/right/set_speed_ratio") == [{"data": 0.3}]
    grip = sawyer.published("/io/end_effector/right_gripper/command")
    assert all(g["op"] == "set" for g in grip)
    signals = [json.loads(g["args"])["signals"] for g in grip]

    def distinct(name: str) -> list[float]:
        values = [s[name]["data"][0] for s in signals if name in s]
        return [v for k, v in enumerate(values) if k == 0 or v != values[k - 1]]

    assert distinct("position_m") == [0.041667, 0.0, 0.041667]  # opened first, closed, released
    mass = json.loads(cube_plan.read_text())["grasp_model"]["mass"]
    assert distinct("right_gripper_tip_object_kg") == [mass, 0.0]  # the payload while held
    assert {"/robot/joint_states", "/ar_pose_marker"} <= sawyer.subscribed
    [trial] = read_log(log).trials
    assert trial["lifted"] is True and trial["backend"] == "rosbridge"  # 15.5 mm beyond closed
    header = read_log(log).header
    assert header["calibration"]["used"] == 5
    assert header["calibration"]["T_base_obj"][0][3] == pytest.approx(0.65)


def test_a_dry_run_only_listens(cube_plan: Path, sawyer: FakeSawyer, tmp_path: Path) -> None:
    assert main(_argv(cube_plan, sawyer, tmp_path)) == 0
    for topic in MOTION_TOPICS:
        assert sawyer.published(topic) == []


def test_an_object_seen_under_the_table_is_refused(cube_plan: Path, tmp_path: Path) -> None:
    fake = FakeSawyer(([0.65, 0.0, -0.16], [0.0, 0.0, 0.0, 1.0]))
    try:
        log = tmp_path / "t.jsonl"
        argv = _argv(cube_plan, fake, tmp_path, "--execute", "--auto", "--log", str(log))
        assert main([*argv, "--table-z", "-0.15"]) == 0  # the lab's measured table
        for topic in MOTION_TOPICS:
            assert fake.published(topic) == []
        assert [t["failure"] for t in read_log(log).trials] == ["unsafe"]
    finally:
        fake.shutdown()


def test_a_dropped_connection_is_logged_and_the_run_stops(
    cube_plan: Path, sawyer: FakeSawyer, tmp_path: Path
) -> None:
    log = tmp_path / "t.jsonl"

    def pull_the_cable() -> None:
        while len(sawyer.published("/robot/limb/right/joint_command")) < 50:
            threading.Event().wait(0.01)
        sawyer.drop()

    threading.Thread(target=pull_the_cable, daemon=True).start()
    argv = _argv(cube_plan, sawyer, tmp_path, "--execute", "--auto", "--log", str(log))
    assert main([*argv, "--trials", "3"]) == 0
    trials = read_log(log).trials
    assert [t["failure"] for t in trials] == ["connection lost"]


def test_a_tag_reported_in_the_camera_frame_is_refused(
    cube_plan: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """ar_track_alvar launched without output_frame:=base reports the marker in the camera's
    frame: those poses are not in the robot base frame, and nothing moves."""
    fake = FakeSawyer(tag_on_table(), marker_frame="right_hand_camera")
    try:
        log = tmp_path / "t.jsonl"
        assert main(_argv(cube_plan, fake, tmp_path, "--execute", "--auto", "--log", str(log))) == 2
        assert "frame 'right_hand_camera', not the robot's base" in capsys.readouterr().err
        for topic in MOTION_TOPICS:
            assert fake.published(topic) == []
    finally:
        fake.shutdown()


def test_a_gripper_command_to_a_hung_robot_gives_up_with_the_heartbeat() -> None:
    """The robot side stops publishing with the socket open: waiting for the gripper's
    acknowledgement ends when the joint states stop (0.25 s), not after the 5 s ack timeout."""
    import time

    from hardware.rosbridge_backend import RosbridgeTransport

    fake = FakeSawyer(tag_on_table())
    transport = RosbridgeTransport("127.0.0.1", fake.port)
    try:
        while not transport.joints():
            time.sleep(0.01)
        assert transport.command_gripper({"position_m": 0.0})  # acknowledged while alive
        fake.freeze()
        start = time.monotonic()
        assert transport.command_gripper({"position_m": 0.041667}) is False
        assert time.monotonic() - start < 1.0
    finally:
        transport.close()
        fake.shutdown()
