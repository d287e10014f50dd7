"""The electric gripper's IO device as Intera runs it, over fingers simulated elsewhere.

Pure Python: :class:`GripperIO` turns ``IOComponentCommand`` messages into a target opening and
the simulated fingers' motion into ``IODeviceStatus`` messages, with the robot's timing and
signal semantics (:mod:`hardware.intera`): the opening is beyond fully closed, a command's
time is acknowledged in the state's ``commands``, the state is published every
:data:`hardware.intera.STATE_PERIOD` s and only when something changed, ``is_moving`` while the
fingers travel and ``is_gripping`` once they have stopped short of a closing target.
"""

from __future__ import annotations

from collections import deque
from typing import Any

from hardware import intera
from hardware.intera import DEAD_ZONE, GRIPPER_OPEN

#: Finger motion slower than this (opening rate, m/s) counts as stopped: the fingers travel at
#: 0.3 m/s, while a held object's jiggle moves them by a few mm/s.
STILL_SPEED = 0.01
#: Acknowledged command times kept in the state (Rethink's simulator keeps 100).
ACKS_KEPT = 100


class GripperIO:
    """Intera's IO view of the electric gripper.

    Parameters
    ----------
    calibrated : bool
        Start calibrated (a gripper after power-up is not: position commands are then ignored
        until a ``calibrate``, as on the robot).
    calibration_time : float
        How long a calibration takes, s (the fingers open and close once).

    Notes
    -----
    The simulated fingers are driven toward :meth:`finger_target` by the caller, which
    reports their state through :meth:`observe` every physics step.
    """

    def __init__(self, calibrated: bool = True, calibration_time: float = 1.0) -> None:
        self.target = GRIPPER_OPEN
        self.calibration_time = calibration_time
        self._calibrating_until: float | None = None
        self._acks: deque[dict[str, int]] = deque(maxlen=ACKS_KEPT)
        self.signals: dict[str, Any] = {
            "calibrate": False,
            "cmd_grip": False,
            "dead_zone_m": DEAD_ZONE,
            "force_response_n": 0.0,
            "go": True,
            "has_error": False,
            "is_calibrated": calibrated,
            "is_gripping": False,
            "is_moving": False,
            "position_m": GRIPPER_OPEN,
            "position_response_m": GRIPPER_OPEN,
            "reboot": False,
            "speed_mps": 1.5,
            "right_gripper_tip_object_kg": 0.0,
        }
        self._published: dict[str, Any] | None = None
        self._changed = True
        self._next_state = 0.0
        self.latest: dict[str, Any] | None = None

    def command(self, msg: dict[str, Any], now: float) -> None:
        """Take an ``IOComponentCommand`` (a repeat of an acknowledged one is only
        acknowledged again)."""
        stamp = msg.get("time", {})
        if any(intera.same_time(a, stamp) for a in self._acks):
            return
        self._acks.append({"secs": int(stamp.get("secs", 0)), "nsecs": int(stamp.get("nsecs", 0))})
        self._changed = True
        values = intera.command_signals(msg)
        if values.get("calibrate"):
            self.signals["is_calibrated"] = False
            self._calibrating_until = now + self.calibration_time
            self.target = GRIPPER_OPEN
        if "position_m" in values and self.signals["is_calibrated"]:
            self.target = min(max(float(values["position_m"]), 0.0), GRIPPER_OPEN)
            self.signals["position_m"] = self.target
        for name in ("speed_mps", "dead_zone_m", "go", "right_gripper_tip_object_kg"):
            if name in values:
                self.signals[name] = values[name]

    def finger_target(self) -> float:
        """Where each finger should go, m of its stroke (half the opening)."""
        return self.target / 2.0

    def observe(self, opening: float, speed: float, force: float, now: float) -> None:
        """The simulated fingers now: their opening beyond closed (m), its rate of change
        (m/s) and the motors' force (N)."""
        if self._calibrating_until is not None and now >= self._calibrating_until:
            self._calibrating_until = None
            self.signals["is_calibrated"] = True
        moving = abs(speed) > STILL_SPEED
        gripping = not moving and self.target < opening - DEAD_ZONE
        self.signals["is_moving"] = moving or self._calibrating_until is not None
        self.signals["is_gripping"] = gripping
        self.signals["force_response_n"] = round(abs(force), 3) if gripping else 0.0
        self.signals["position_response_m"] = round(opening, 6)

    def due(self, now: float) -> dict[str, Any] | None:
        """The state message to publish now, if one is due (every state period, when the
        opening moved by more than the dead zone, a flag changed or a command came)."""
        if now < self._next_state:
            return None
        self._next_state = now + intera.STATE_PERIOD
        if not (self._changed or self._differs()):
            return None
        self._changed = False
        self._published = dict(self.signals)
        self.latest = intera.status_message(self._published, list(self._acks), now)
        return self.latest

    def _differs(self) -> bool:
        last = self._published
        if last is None:
            return True
        moved = abs(self.signals["position_response_m"] - last["position_response_m"])
        flags = ("is_moving", "is_gripping", "is_calibrated", "has_error")
        return moved > self.signals["dead_zone_m"] or any(last[f] != self.signals[f] for f in flags)
