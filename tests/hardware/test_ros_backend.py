"""The ros backend's logic through the same interface, with a stand-in for its ROS calls."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from replay_helpers import cube_plan

from hardware.calibration import TagOffset
from hardware.replay import ReplayConfig, TrialProtocol, auto_judge, replay
from hardware.ros_backend import RosTransport
from hardware.streaming import RobotBackend, StreamingRobot
from robot_core.robot import JOINT_NAMES, NEUTRAL
from robot_core.trial_log import TrialWriter, read_log


class FakeCalls:
    """Plays intera_interface and TF: joints follow each command at once; the gripper reports
    Intera's opening beyond fully closed and stops on a 5 cm object in slot 3 at 15.5 mm;
    the tag sits on the table."""

    def __init__(self, lose_after: int | None = None) -> None:
        self.q = dict(zip(JOINT_NAMES, NEUTRAL, strict=True))
        self.log: list[tuple[str, Any]] = []
        self.opening, self.lose_after, self.up = 0.0, lose_after, True
        self.scene: list[tuple[Any, ...]] = []
        self.lookups = 0

    def connected(self) -> bool:
        return self.up

    def joint_angles(self) -> dict[str, float]:
        return dict(self.q)

    def set_joint_positions(self, positions: dict[str, float]) -> None:
        self.log.append(("joints", positions))
        self.q.update(positions)
        if (
            self.lose_after is not None
            and sum(k == "joints" for k, _ in self.log) >= self.lose_after
        ):
            self.up = False

    def set_speed_ratio(self, ratio: float) -> None:
        self.log.append(("speed", ratio))

    def set_payload(self, kg: float) -> None:
        self.log.append(("payload", kg))

    def set_gripper(self, position: float) -> None:
        self.log.append(("gripper", position))
        on_cube = 0.05 - 0.0345
        self.opening = max(position, on_cube) if position < self.opening else position

    def calibrate_gripper(self) -> bool:
        self.log.append(("calibrate", True))
        return True

    def gripper_signals(self) -> dict[str, Any]:
        return {
            "position_response_m": self.opening,
            "is_gripping": self.opening == pytest.approx(0.0155),
            "is_moving": False,
            "force_response_n": 14.0,
            "is_calibrated": True,
            "has_error": False,
        }

    def tag_pose(
        self, tag_id: int, timeout: float
    ) -> tuple[list[float], list[float], tuple[int, int]]:
        """TF's latest transform: with ``Time(0)`` the same stamp comes back until the tracker
        publishes again, here every third lookup."""
        assert tag_id == 3
        self.lookups += 1
        return [0.65, 0.0, -0.125], [0.0, 0.0, 0.0, 1.0], (100 + self.lookups // 3, 0)

    def joint_state_age(self) -> float:
        return 0.0

    def safety_state(self) -> dict[str, Any]:
        return {"collision": False, "enabled": True, "stopped": False, "estop_button": 0}

    def add_scene(self, *args: Any) -> None:
        self.scene.append(args)

    def shutdown(self) -> None:
        self.up = False


def _backend(calls: FakeCalls) -> RobotBackend:
    transport = RosTransport(calls)
    robot = StreamingRobot(transport, speed_ratio=0.3, rate=50.0)

    def scene(cal: Any) -> None:
        calls.add_scene(float(cal.T_base_obj[2, 3] - 0.025), "cube.obj", 1.0, cal.T_base_obj)

    tag = TagOffset("cube", 3, np.eye(4), finger_slot=3)
    return RobotBackend("ros", robot, tag, auto_judge, TrialProtocol(), 3, on_calibrated=scene)


def test_a_trial_through_intera_interface(tmp_path: Path) -> None:
    calls = FakeCalls()
    backend = _backend(calls)
    log = TrialWriter(tmp_path / "t.jsonl", {"plan_sha256": "x"})
    out = replay(cube_plan(1), backend, ReplayConfig(execute=True), log, say=lambda s: None)
    assert [o.lifted for _, _, o in out] == [True]
    kinds = [k for k, _ in calls.log]
    assert kinds[0] == "speed" and calls.log[0][1] == 0.3
    grips = [v for k, v in calls.log if k == "gripper"]
    assert grips == [0.041667, 0.0, 0.041667]  # opened first, closed, released (put back)
    assert kinds.count("joints") > 50  # streamed through the motions
    assert sorted(calls.log[1][1]) == sorted(JOINT_NAMES)
    assert calls.scene and calls.scene[0][0] == pytest.approx(-0.15)  # the table under it
    assert read_log(tmp_path / "t.jsonl").trials[0]["backend"] == "ros"


def test_a_dry_run_sends_nothing() -> None:
    calls = FakeCalls()
    replay(cube_plan(2), _backend(calls), ReplayConfig(), None, say=lambda s: None)
    assert calls.log == []


def test_the_node_going_down_mid_trial_is_a_lost_connection(tmp_path: Path) -> None:
    calls = FakeCalls(lose_after=20)
    log = TrialWriter(tmp_path / "t.jsonl", {"plan_sha256": "x"})
    out = replay(cube_plan(2), _backend(calls), ReplayConfig(execute=True), log, say=lambda s: None)
    assert [o.failure.value for _, _, o in out if o.failure] == ["connection lost"]
    assert len(read_log(tmp_path / "t.jsonl").trials) == 1


def test_repeated_tf_stamps_are_not_new_readings() -> None:
    calls = FakeCalls()
    readings = RosTransport(calls).tag_readings(3, 4, timeout=10.0)
    assert len(readings) == 4 and calls.lookups == 9  # stamps 100, 101, 102, 103
