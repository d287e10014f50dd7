"""Intera's IO view of the simulated gripper: acknowledgements, the state at 5 Hz and only on
change, is_moving while the fingers travel, is_gripping once they stop on an object, and an
uncalibrated gripper that ignores position commands."""

from __future__ import annotations

import itertools

import pytest

from hardware import intera
from hardware.intera import GRIPPER_OPEN
from hardware.sim_robot.gripper import GripperIO

DT = 1.0 / 240.0


def _run(io: GripperIO, seconds: float, start: float, opening: list[float], stop_at: float = 0.0):
    """Step simulated fingers at 0.3 m/s toward the target (stopping on an object whose
    surface is at ``stop_at`` beyond closed) and collect the states published."""
    states, t = [], start
    while t < start + seconds - 1e-9:
        t += DT
        goal = max(io.target, stop_at)
        step = 0.3 * DT
        delta = min(max(goal - opening[0], -step), step)
        opening[0] += delta
        io.observe(opening[0], delta / DT, 20.0, t)
        state = io.due(t)
        if state is not None:
            states.append((t, intera.status_signals(state), state["commands"]))
    return states, t


def test_a_close_is_acknowledged_reported_moving_then_gripping() -> None:
    io, opening = GripperIO(), [GRIPPER_OPEN]
    states, t = _run(io, 1.0, 0.0, opening)
    assert len(states) == 1  # at rest and unchanged: one state, then silence
    io.command(intera.set_signals({"position_m": 0.0}, 5.0), t)
    states, t = _run(io, 1.0, t, opening, stop_at=0.0155)
    assert states[0][2] == [{"secs": 5, "nsecs": 0}]  # acknowledged in the next state
    assert states[0][1]["is_moving"] and not states[0][1]["is_gripping"]
    times = [s[0] for s in states]
    assert all(b - a >= intera.STATE_PERIOD - DT for a, b in itertools.pairwise(times))
    last = states[-1][1]
    assert last["is_gripping"] and not last["is_moving"]
    assert last["position_response_m"] == pytest.approx(0.0155, abs=1e-6)
    assert intera.holding(last, 0.002)
    quiet, _ = _run(io, 1.0, t, opening, stop_at=0.0155)
    assert quiet == []  # nothing changed: nothing published


def test_closing_on_nothing_ends_closed_and_not_gripping() -> None:
    io, opening = GripperIO(), [GRIPPER_OPEN]
    io.command(intera.set_signals({"position_m": 0.0}, 1.0), 0.0)
    states, _ = _run(io, 1.0, 0.0, opening)
    assert states[-1][1]["position_response_m"] == 0.0 and not states[-1][1]["is_gripping"]


def test_a_repeated_command_is_taken_once_and_an_uncalibrated_gripper_ignores_moves() -> None:
    io = GripperIO(calibrated=False)
    io.command(intera.set_signals({"position_m": 0.0}, 1.0), 0.0)
    assert io.target == GRIPPER_OPEN  # not calibrated: the move is ignored, but acknowledged
    io.command(intera.set_signals({"calibrate": True}, 2.0), 0.1)
    io.command(intera.set_signals({"calibrate": True}, 2.0), 0.2)  # republished
    io.observe(GRIPPER_OPEN, 0.0, 0.0, 0.5)
    assert not io.signals["is_calibrated"] and io.signals["is_moving"]
    io.observe(GRIPPER_OPEN, 0.0, 0.0, 0.1 + io.calibration_time)
    assert io.signals["is_calibrated"] and not io.signals["is_moving"]
    state = io.due(2.0)
    assert state is not None and state["commands"] == [
        {"secs": 1, "nsecs": 0},
        {"secs": 2, "nsecs": 0},
    ]
