"""The streaming robot against a transport that keeps Intera's time: the gripper state comes at
5 Hz and only on change, a command is acknowledged in the next state, the fingers take their
time, and an arm can be stopped short of its goal."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

from hardware import intera
from hardware.intera import GRIPPER_OPEN
from hardware.replay import Collided, ConnectionLost, GripperFault, RobotStopped, Stalled
from hardware.streaming import GOAL_SETTLE, STALE_JOINT_STATES, StreamingRobot
from robot_core.robot import JOINT_NAMES, NEUTRAL

#: the fingers' opening changes this fast, m/s (each finger at the simulator's 0.15 m/s)
OPENING_SPEED = 0.3
DT = 0.001


class FakeIntera:
    """A Sawyer transport on a simulated clock (``clock`` / ``sleep`` advance it).

    The arm follows each joint command at once, unless ``stuck`` (then it stays where it
    is). The fingers move toward the commanded opening at :data:`OPENING_SPEED` and stop on an
    object at ``object_opening`` (opening beyond closed, m) with ``is_gripping``. The state the
    client sees is published every 0.2 s, and only when a signal changed or a command came;
    it acknowledges the commands received before it, though a command reaches the fingers only
    ``delay`` s after it came (the IO node's 20 Hz update and the motor's start), so an
    acknowledging state can still show the fingers before the command. ``drop`` loses that
    many command publishes first (a busy link)."""

    def __init__(
        self, object_opening: float | None = None, drop: int = 0, delay: float = 0.1
    ) -> None:
        self.t = 0.0
        self.q = np.array(NEUTRAL, dtype=np.float64)
        self.stuck = False
        self.joint_commands: list[list[float]] = []
        self.object_opening, self.drop, self.delay = object_opening, drop, delay
        self._queued: list[tuple[float, dict[str, float | bool]]] = []
        self.opening = self.target = 0.0  # closed, as a lift-only trial used to leave it
        self.calibrated, self.error = True, False
        self.received: list[tuple[float, dict[str, float | bool]]] = []
        self.publishes = 0
        self._pending: list[dict[str, int]] = []
        self._acks: list[dict[str, int]] = []
        self._next_state = 0.2
        self.safety: dict[str, object] = {"collision": False, "enabled": True, "stopped": False}
        self.silent_since: float | None = None  # the link froze: no joint states since then
        self.state: dict[str, object] = self._signals()
        self._published = dict(self.state)

    # -- the clock
    def clock(self) -> float:
        return self.t

    def sleep(self, seconds: float) -> None:
        end = self.t + seconds
        while self.t < end - 1e-12:
            self.t = min(end, self.t + DT)
            while self._queued and self._queued[0][0] <= self.t:
                self._apply(self._queued.pop(0)[1])
            self._fingers(DT)
            if self.t >= self._next_state - 1e-12:
                self._next_state += intera.STATE_PERIOD
                self._publish_state()

    def _fingers(self, dt: float) -> None:
        step = OPENING_SPEED * dt
        self.opening += float(np.clip(self._stop() - self.opening, -step, step))

    def _signals(self) -> dict[str, object]:
        moving = abs(self.opening - self._stop()) > 1e-6
        gripping = not moving and self.target < self.opening - intera.DEAD_ZONE
        return {
            "position_response_m": round(self.opening, 6),
            "is_moving": moving,
            "is_gripping": gripping,
            "force_response_n": 20.0 if gripping else 0.0,
            "is_calibrated": self.calibrated,
            "has_error": self.error,
        }

    def _stop(self) -> float:
        if self.object_opening is not None and self.target < self.object_opening:
            return max(self.target, self.object_opening)
        return self.target

    def _publish_state(self) -> None:
        now = self._signals()
        key = "position_response_m"
        moved = abs(float(now[key]) - float(self._published[key]))  # type: ignore[arg-type]
        flags = {k: v for k, v in now.items() if k != "position_response_m"}
        was = {k: v for k, v in self._published.items() if k != "position_response_m"}
        if moved > intera.DEAD_ZONE or flags != was or self._pending:
            self._acks = (self._acks + self._pending)[-100:]
            self._pending = []
            self.state = now
            self._published = dict(now)

    # -- the transport
    def connected(self) -> bool:
        return True

    def joints(self) -> dict[str, float]:
        return dict(zip(JOINT_NAMES, self.q.tolist(), strict=True))

    def joint_state_age(self) -> float:
        """Joint states come every 10 ms while the link lives."""
        if self.silent_since is not None:
            return self.t - self.silent_since
        return self.t % 0.01

    def safety_state(self) -> dict[str, object]:
        return dict(self.safety)

    def send_joints(self, positions: list[float]) -> None:
        self.joint_commands.append(positions)
        if not self.stuck:
            self.q = np.asarray(positions, dtype=np.float64)

    def set_speed_ratio(self, ratio: float) -> None:
        pass

    def command_gripper(self, signals: dict[str, float | bool]) -> bool:
        msg = intera.set_signals(signals, 1000.0 + self.t)

        def publish() -> None:
            self.publishes += 1
            if self.publishes <= self.drop:
                return
            if not any(intera.same_time(c, msg["time"]) for c in self._pending + self._acks):
                self._receive(intera.command_signals(msg))
                self._pending.append(msg["time"])

        def acked() -> bool:
            return any(intera.same_time(a, msg["time"]) for a in self._acks)

        return intera.publish_until_acked(publish, acked, self.connected, self.clock, self.sleep)

    def _receive(self, signals: dict[str, float | bool]) -> None:
        self.received.append((self.t, signals))
        self._queued.append((self.t + self.delay, signals))

    def _apply(self, signals: dict[str, float | bool]) -> None:
        if "position_m" in signals:
            self.target = float(signals["position_m"])
        if signals.get("calibrate"):
            self.calibrated = True

    def gripper_signals(self) -> dict[str, object]:
        return dict(self.state)


def _robot(transport: FakeIntera) -> StreamingRobot:
    return StreamingRobot(transport, 0.3, clock=transport.clock, sleep=transport.sleep)


def test_a_close_is_waited_for_until_the_fingers_have_settled_on_the_object() -> None:
    """Right after the command the state still says 'open, not moving' (the next one is up
    to 0.2 s away): the reading must be the fingers stopped on the object, not that."""
    fake = FakeIntera(object_opening=0.0155)
    fake.opening = fake.target = GRIPPER_OPEN
    fake.state = fake._published = fake._signals()
    robot = _robot(fake)
    start = fake.t
    reading = robot.gripper(close=True, min_time=0.6)
    assert reading.position == pytest.approx(0.0155, abs=1e-4) and reading.gripping
    assert fake.t - start >= 0.6
    assert intera.holding(fake.gripper_signals(), 0.002)


def test_an_open_after_a_held_trial_reads_fully_open() -> None:
    """The command comes 50 ms before a state is due: that state acknowledges it but still
    shows the fingers closed and still (they start 0.1 s after the command)."""
    fake = FakeIntera(object_opening=None)
    robot = _robot(fake)
    fake.sleep(0.15 - fake.t % intera.STATE_PERIOD)
    reading = robot.gripper(close=False)
    assert reading.position == pytest.approx(GRIPPER_OPEN, abs=1e-4) and not reading.gripping


def test_a_command_is_republished_until_acknowledged() -> None:
    fake = FakeIntera(drop=2)
    times: list[float] = []
    original = fake.command_gripper

    def counted(signals: dict[str, float | bool]) -> bool:
        ok = original(signals)
        times.append(fake.t)
        return ok

    fake.command_gripper = counted  # type: ignore[method-assign]
    _robot(fake).gripper(close=False)
    assert fake.publishes >= 3 and len(fake.received) == 1  # received once, acked once
    assert fake.received[0][0] >= 2 * intera.REPUBLISH_PERIOD - 1e-9


def test_a_command_never_acknowledged_is_a_gripper_fault() -> None:
    fake = FakeIntera(drop=10**6)
    with pytest.raises(GripperFault, match="did not acknowledge"):
        _robot(fake).gripper(close=True)
    assert fake.t == pytest.approx(intera.ACK_TIMEOUT, abs=0.2)


def test_an_arm_stopped_short_of_its_goal_stalls() -> None:
    fake = FakeIntera()
    robot = _robot(fake)
    fake.stuck = True
    goal = np.asarray(NEUTRAL) + np.radians([5.0, 0, 0, 0, 0, 0, 0])
    with pytest.raises(Stalled, match=r"5\.0 degrees short"):
        robot.follow(goal[None, :], 0.5)
    assert fake.t == pytest.approx(0.5 + robot.timeout, abs=0.05)


@pytest.mark.parametrize(("short", "stalls"), [(0.4, False), (1.0, True)])
def test_joints_that_settle_within_half_a_degree_end_the_motion_at_once(
    short: float, stalls: bool
) -> None:
    """The goal tolerance is Intera's 0.5 degrees: an arm 0.4 degrees short is there, one 1
    degree short is not (and stalls)."""
    fake = FakeIntera()
    robot = _robot(fake)
    goal = np.asarray(NEUTRAL) + np.radians([0, 0, 0, 0, 0, 0, 3.0])
    original = fake.send_joints

    def short_of(positions: list[float]) -> None:
        original(positions)
        fake.q[6] = min(fake.q[6], goal[6] - math.radians(short))

    fake.send_joints = short_of  # type: ignore[method-assign]
    if stalls:
        with pytest.raises(Stalled):
            robot.follow(goal[None, :], 0.2)
    else:
        robot.follow(goal[None, :], 0.2)
        assert fake.t == pytest.approx(0.2 + GOAL_SETTLE, abs=0.02)  # the goal held a while


def test_stop_holds_the_arm_where_it_is() -> None:
    fake = FakeIntera()
    robot = _robot(fake)
    fake.q = fake.q + 0.1
    robot.stop()
    assert len(fake.joint_commands) >= 10
    np.testing.assert_allclose(fake.joint_commands[-1], fake.q)
    assert fake.t == pytest.approx(intera.COMMAND_TIMEOUT, abs=0.02)


def test_an_uncalibrated_gripper_is_calibrated_when_the_operator_agrees() -> None:
    fake = FakeIntera()
    fake.calibrated = False
    fake.state = fake._published = fake._signals()
    with pytest.raises(GripperFault, match="not calibrated"):
        _robot(fake).prepare_gripper(lambda prompt: "n")
    assert fake.received == []
    _robot(fake).prepare_gripper(lambda prompt: "y")
    assert fake.received[0][1] == {"calibrate": True} and fake.gripper_signals()["is_calibrated"]
    fake.error = True
    fake.sleep(0.3)
    with pytest.raises(GripperFault, match="reports an error"):
        _robot(fake).prepare_gripper(None)


def _stop_during_a_motion(
    fake: FakeIntera, at: float, event: Callable[[], None]
) -> tuple[StreamingRobot, np.ndarray]:
    """A 2 s motion with ``event`` happening ``at`` s into it."""
    original = fake.sleep

    def sleep(seconds: float) -> None:
        before = fake.t
        original(seconds)
        if before < at <= fake.t:
            event()

    fake.sleep = sleep  # type: ignore[method-assign]
    goal = np.asarray(NEUTRAL) + np.radians([20.0, 0, 0, 0, 0, 0, 0])
    return _robot(fake), goal


@pytest.mark.parametrize(
    ("flag", "value", "error"),
    [
        ("collision", True, Collided),
        ("stopped", True, RobotStopped),
        ("enabled", False, RobotStopped),
        ("estop_button", 1, RobotStopped),
        ("cuff", True, RobotStopped),
    ],
)
def test_a_safety_signal_stops_the_motion_within_one_tick(
    flag: str, value: object, error: type[Exception]
) -> None:
    fake = FakeIntera()
    robot, goal = _stop_during_a_motion(fake, 0.5, lambda: fake.safety.update({flag: value}))
    with pytest.raises(error):
        robot.follow(goal[None, :], 2.0)
    assert fake.t - 0.5 <= 0.011  # the next 100 Hz tick
    sent = len(fake.joint_commands)
    assert sent <= 51  # nothing streamed after it


def test_an_estop_button_released_but_not_pressed_is_not_a_stop() -> None:
    fake = FakeIntera()
    fake.safety["estop_button"] = 0
    _robot(fake).follow((np.asarray(NEUTRAL) + 0.01)[None, :], 0.1)


def test_a_silent_link_is_lost_a_quarter_second_after_its_last_joint_state() -> None:
    fake = FakeIntera()
    robot, goal = _stop_during_a_motion(fake, 0.5, lambda: setattr(fake, "silent_since", fake.t))
    with pytest.raises(ConnectionLost, match="no joint state for"):
        robot.follow(goal[None, :], 2.0)
    assert fake.t - 0.5 == pytest.approx(STALE_JOINT_STATES, abs=0.015)


def _uncalibrated(**kwargs: object) -> FakeIntera:
    fake = FakeIntera(**kwargs)  # type: ignore[arg-type]
    fake.calibrated = False
    fake.state = fake._published = fake._signals()
    return fake


def test_the_operator_is_asked_in_words_and_only_yes_calibrates() -> None:
    """The prompt says what happens; "Y", " yes" agree, "" (the default) and "no" refuse
    without a command sent."""
    asked: list[str] = []
    for answer in ("", "no", "maybe"):
        fake = _uncalibrated()
        with pytest.raises(GripperFault) as refused:
            _robot(fake).prepare_gripper(lambda prompt, a=answer: asked.append(prompt) or a)
        assert str(refused.value) == "the gripper is not calibrated" and fake.received == []
    assert asked[0] == "the gripper is not calibrated: calibrate it now (the fingers move)? [y/N] "
    for answer in ("Y", " yes"):
        fake = _uncalibrated()
        _robot(fake).prepare_gripper(lambda prompt, a=answer: a)
        assert fake.received[0][1] == {"calibrate": True}


def test_without_an_operator_an_uncalibrated_gripper_is_calibrated_at_once() -> None:
    fake = _uncalibrated()
    _robot(fake).prepare_gripper(None)
    assert fake.received[0][1] == {"calibrate": True} and fake.gripper_signals()["is_calibrated"]
    assert fake.t < 1.0


def test_a_gripper_in_error_is_refused_with_what_to_do() -> None:
    fake = FakeIntera()
    fake.error = True
    fake.state = fake._published = fake._signals()
    with pytest.raises(GripperFault) as refused:
        _robot(fake).prepare_gripper(lambda prompt: "y")
    assert str(refused.value) == "the gripper reports an error: reboot it and calibrate it"
    assert fake.received == []


def test_no_gripper_state_at_all_is_a_gripper_fault_after_the_timeout() -> None:
    """The arm answers but the gripper's IO node publishes nothing: a fault (not a lost
    connection) after the robot's 10 s timeout."""
    fake = FakeIntera()
    fake.state = {}
    robot = _robot(fake)
    start = fake.t
    with pytest.raises(GripperFault) as refused:
        robot.prepare_gripper(None)
    assert str(refused.value) == "no gripper state within 10 s"
    assert fake.t - start == pytest.approx(10.0, abs=0.05)


def test_a_calibrate_command_never_acknowledged_is_a_fault() -> None:
    fake = _uncalibrated(drop=10**6)
    with pytest.raises(GripperFault) as refused:
        _robot(fake).prepare_gripper(None)
    assert str(refused.value) == "the gripper did not acknowledge the calibrate command"
    assert fake.t == pytest.approx(intera.ACK_TIMEOUT, abs=0.3)


def test_a_calibration_that_never_finishes_is_a_fault_after_its_timeout() -> None:
    """The command is acknowledged but the gripper never reports calibrated: a fault once
    CALIBRATE_TIMEOUT has passed after the acknowledgement, not before."""
    fake = _uncalibrated()
    fake._apply = lambda signals: None  # type: ignore[method-assign]
    robot = _robot(fake)
    with pytest.raises(GripperFault) as refused:
        robot.prepare_gripper(None)
    assert str(refused.value) == "the gripper did not calibrate within 5 s"
    acked = fake.received[0][0]
    assert fake.t - acked == pytest.approx(intera.CALIBRATE_TIMEOUT, abs=0.35)


def test_the_reading_is_the_gripper_state_as_sent_and_nan_where_a_signal_is_missing() -> None:
    from hardware.replay import GripperReading

    fake = FakeIntera()
    robot = _robot(fake)
    fake.state = {"position_response_m": 0.0155, "is_gripping": True, "force_response_n": 19.5}
    assert robot.reading() == GripperReading(0.0155, True, 19.5)
    fake.state = {}
    empty = robot.reading()
    assert math.isnan(empty.position) and empty.gripping is False and math.isnan(empty.force)


@pytest.mark.parametrize(
    ("signals", "kind", "said"),
    [
        ({"collision": True}, Collided, "the robot reports a collision"),
        ({"stopped": True}, RobotStopped, "e-stop pressed or robot disabled (/robot/state)"),
        ({"enabled": False}, RobotStopped, "e-stop pressed or robot disabled (/robot/state)"),
        ({"estop_button": 1}, RobotStopped, "e-stop pressed or robot disabled (/robot/state)"),
        ({"cuff": True}, RobotStopped, "the cuff is squeezed: someone holds the arm"),
    ],
)
def test_each_safety_signal_stops_with_its_own_words(
    signals: dict[str, object], kind: type[Exception], said: str
) -> None:
    fake = FakeIntera()
    robot = _robot(fake)
    fake.safety.update(signals)
    with pytest.raises(kind) as stopped:
        robot.wait(0.05)
    assert str(stopped.value) == said


def test_joint_states_exactly_at_the_stale_limit_are_still_alive() -> None:
    fake = FakeIntera()
    robot = _robot(fake)
    fake.silent_since = fake.t - STALE_JOINT_STATES
    robot._alive()
    fake.silent_since = fake.t - STALE_JOINT_STATES - 0.01
    with pytest.raises(ConnectionLost, match=r"no joint state for 0\.26 s: the link is dead"):
        robot._alive()


def test_a_motion_streams_one_command_per_tick_along_the_path_then_holds_the_goal() -> None:
    """0.05 s at 100 Hz: the first five commands are the path at 1/5, 2/5, ... 5/5 of the
    way; then the goal is held until the arm has been on it for GOAL_SETTLE s. The speed
    ratio is set once, before the first motion."""
    ratios: list[float] = []
    fake = FakeIntera()
    fake.set_speed_ratio = ratios.append  # type: ignore[method-assign]
    robot = _robot(fake)
    start = np.asarray(NEUTRAL, dtype=np.float64)
    goal = start + 0.05
    robot.follow(goal[None, :], 0.05)
    sent = np.array(fake.joint_commands)
    expected = [start + (goal - start) * k / 5 for k in range(1, 6)]
    np.testing.assert_allclose(sent[:5], expected, atol=1e-12)
    np.testing.assert_allclose(sent[5:], np.repeat(goal[None, :], len(sent) - 5, 0), atol=1e-12)
    assert fake.t == pytest.approx(0.05 + GOAL_SETTLE, abs=0.015)
    robot.follow(start[None, :], 0.05)
    assert ratios == [0.3]


class StuckMoving(FakeIntera):
    """A gripper whose state says ``is_moving`` forever, its opening steady."""

    def _signals(self) -> dict[str, object]:
        return {**super()._signals(), "is_moving": True}


class Creeping(FakeIntera):
    """A gripper that says it stopped while the opening it reports creeps 1 mm per reading."""

    reads = 0

    def gripper_signals(self) -> dict[str, object]:
        self.reads += 1
        state = super().gripper_signals()
        return {**state, "is_moving": False, "position_response_m": 0.001 * self.reads}


def test_fingers_that_never_stop_moving_are_a_fault_after_the_timeout() -> None:
    for fake in (StuckMoving(), Creeping()):
        robot = _robot(fake)
        start = fake.t
        with pytest.raises(GripperFault) as fault:
            robot.gripper(close=True)
        assert str(fault.value) == "the fingers did not settle within 10 s"
        assert 10.0 < fake.t - start < 10.25  # counted from the acknowledgement (5 Hz states)


def test_a_steady_gripper_is_read_once_steady_for_the_settle_time_and_the_minimum() -> None:
    """Already open and still, an open command returns SETTLED_TIME after it was acknowledged
    (the opening must be seen unchanged that long), or after min_time when that is longer."""
    fake = FakeIntera()
    fake.opening = fake.target = GRIPPER_OPEN
    fake.state = fake._published = fake._signals()
    robot = _robot(fake)
    start = fake.t
    robot.gripper(close=False)
    acked = fake.t - start
    assert 0.0 < acked - intera.SETTLED_TIME < 0.25  # the ack comes with the next 5 Hz state
    start = fake.t
    robot.gripper(close=False, min_time=1.5)
    assert 1.5 <= fake.t - start < 1.5 + 0.25


def test_the_payload_is_sent_as_intera_names_it_and_a_lost_one_is_a_fault() -> None:
    fake = FakeIntera()
    robot = _robot(fake)
    robot.set_payload(0.25)
    assert fake.received[-1][1] == {"right_gripper_tip_object_kg": 0.25}
    fake.drop = 10**6
    fake.publishes = 0
    with pytest.raises(GripperFault) as fault:
        robot.set_payload(0.0)
    assert str(fault.value) == "the gripper did not acknowledge the payload"
