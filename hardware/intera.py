"""Intera 5.x's electric gripper and arm as numbers and signals: what the real Sawyer reports and
how it expects to be driven (intera_interface ``gripper.py``, ``io_interface.py``,
``limb.py``; the project's ROS interface notes, section 2).

The gripper's ``position_m`` and ``position_response_m`` are the opening *beyond fully closed*:
0 m closed, :data:`GRIPPER_OPEN` open, each finger moving half of it. The gap between the pads is
the finger slot's closed gap plus this opening, so a 5 cm cube held in slot 3 (closed gap
3.45 cm) reads 0.0155 m. Pure Python: the client (:mod:`hardware.streaming`) and the simulated
robot (:mod:`hardware.sim_robot`) both read these.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from typing import Any

#: Fully open, m (intera_interface ``Gripper.MAX_POSITION``); fully closed is 0.
GRIPPER_OPEN = 0.041667
#: Position error the gripper counts as "arrived", m (the ``dead_zone_m`` signal's default).
DEAD_ZONE = 0.002
#: The arm holds its pose when no JointCommand came for this long, s (Intera's default).
COMMAND_TIMEOUT = 0.2
#: Joint states older than this mean a dead link, s (the robot publishes them at 100 Hz).
STALE_JOINT_STATES = 0.25
#: ``IOInterface.publish_command`` republishes a command this often until it is acknowledged, s.
REPUBLISH_PERIOD = 0.1
#: ... and gives up after this long, s (the Gripper's timeout).
ACK_TIMEOUT = 5.0
#: ``Gripper.calibrate`` waits this long for ``is_calibrated``, s.
CALIBRATE_TIMEOUT = 5.0
#: The gripper's state topic is published at 5 Hz, and only when a signal changed (the opening
#: by more than the dead zone) or a command came (Rethink's sawyer_simulator, whose
#: electric-gripper controller mirrors the robot's IO node).
STATE_PERIOD = 0.2
#: A gripper motion is over when ``is_moving`` is false and the opening has not changed for
#: this long, s (longer than one state period, so a silent topic means "no change").
SETTLED_TIME = 0.3


def publish_until_acked(
    publish: Callable[[], None],
    acked: Callable[[], bool],
    alive: Callable[[], bool],
    clock: Callable[[], float],
    sleep: Callable[[float], None],
) -> bool:
    """Publish a command every :data:`REPUBLISH_PERIOD` s until ``acked()`` (its time is in the
    state's ``commands``), as intera_interface's ``IOInterface.publish_command`` does; False
    after :data:`ACK_TIMEOUT` s or when the link dies."""
    end = clock() + ACK_TIMEOUT
    while alive():
        publish()
        next_send = clock() + REPUBLISH_PERIOD
        while clock() < next_send:
            if acked():
                return True
            sleep(0.01)
        if clock() > end:
            return False
    return False


def holding(signals: dict[str, Any], margin: float) -> bool:
    """The gripper's own guess that it holds something: ``is_gripping`` and the fingers stopped
    more than ``margin`` (m) short of fully closed.

    >>> holding({"is_gripping": True, "position_response_m": 0.0155}, 0.002)
    True
    >>> holding({"is_gripping": True, "position_response_m": 0.001}, 0.002)  # closed on nothing
    False
    """
    opening = float(signals.get("position_response_m", math.nan))
    return bool(signals.get("is_gripping")) and opening > margin


def command_time(stamp: float) -> dict[str, int]:
    """A ROS ``time`` for a command's stamp (s): the key its acknowledgement comes back under.

    >>> command_time(12.5)
    {'secs': 12, 'nsecs': 500000000}
    """
    secs = math.floor(stamp)
    nsecs = round((stamp - secs) * 1e9)
    if nsecs >= 1_000_000_000:
        secs, nsecs = secs + 1, nsecs - 1_000_000_000
    return {"secs": int(secs), "nsecs": int(nsecs)}


def set_signals(values: dict[str, float | bool], stamp: float) -> dict[str, Any]:
    """An ``IOComponentCommand`` setting gripper signals (its ``args`` is a JSON string, as
    Intera's IO framework expects; floats and bools typed as such).

    >>> msg = set_signals({"position_m": 0.0}, 12.5)
    >>> msg["op"], json.loads(msg["args"])["signals"]["position_m"]
    ('set', {'format': {'type': 'float'}, 'data': [0.0]})
    """
    signals = {
        name: {
            "format": {"type": "bool" if isinstance(v, bool) else "float"},
            "data": [v if isinstance(v, bool) else float(v)],
        }
        for name, v in values.items()
    }
    return {"time": command_time(stamp), "op": "set", "args": json.dumps({"signals": signals})}


def command_signals(msg: dict[str, Any]) -> dict[str, Any]:
    """The signal values an ``IOComponentCommand`` sets (``{}`` for another op or bad args).

    >>> command_signals(set_signals({"calibrate": True}, 1.0))
    {'calibrate': True}
    """
    if msg.get("op") != "set":
        return {}
    try:
        signals = json.loads(msg.get("args", "{}")).get("signals", {})
        return {name: s["data"][0] for name, s in signals.items()}
    except (ValueError, AttributeError, KeyError, IndexError, TypeError):
        return {}


def status_signals(msg: dict[str, Any]) -> dict[str, Any]:
    """Signal name to value from an ``IODeviceStatus`` message (each ``data`` is a JSON array
    string).

    >>> status_signals({"signals": [{"name": "is_moving", "data": "[true]"}]})
    {'is_moving': True}
    """
    out = {}
    for s in msg.get("signals", []):
        try:
            out[s["name"]] = json.loads(s["data"])[0]
        except (KeyError, ValueError, IndexError, TypeError):
            continue
    return out


def status_message(
    signals: dict[str, Any], commands: list[dict[str, int]], stamp: float
) -> dict[str, Any]:
    """An ``IODeviceStatus`` of the gripper: every signal with its format, and the recent command
    times (the acknowledgements ``IOInterface`` waits for).

    >>> msg = status_message({"is_moving": False}, [command_time(1.0)], 2.0)
    >>> status_signals(msg), msg["commands"]
    ({'is_moving': False}, [{'secs': 1, 'nsecs': 0}])
    """
    ready = {"tag": "ready", "id": "", "detail": "{}"}
    rows = []
    for name, value in signals.items():
        kind = "bool" if isinstance(value, bool) else "float"
        rows.append(
            {
                "name": name,
                "format": json.dumps({"role": "output", "type": kind}),
                "data": json.dumps([value]),
                "status": ready,
            }
        )
    return {
        "time": command_time(stamp),
        "device": {"name": "right_gripper", "status": ready},
        "ports": [],
        "signals": rows,
        "commands": list(commands),
        "responses": ["" for _ in commands],
    }


def same_time(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Whether two ROS times are the same instant."""
    return int(a.get("secs", -1)) == int(b.get("secs", -2)) and int(a.get("nsecs", -1)) == int(
        b.get("nsecs", -2)
    )
