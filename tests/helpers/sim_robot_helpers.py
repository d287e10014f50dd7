"""``sawyer-grasp sim-robot`` for tests and benchmarks: the server in a child process, and an
observer client that watches the arm as a person in the lab would."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

#: The cube's tag file: the tag at the cube's mesh frame, the fingers in slot 3.
TAG = (
    "object: cube\ntag_id: 3\ntranslation: [0, 0, 0]\nrotation_xyzw: [0, 0, 0, 1]\nfinger_slot: 3\n"
)
#: a box where the arm passes on its way from the safe pose to the cube's pre-grasp
OBSTACLE = "0.56,0.06,0.06,0.08,0.08,0.12"
#: a wall across the way (x = 0.55 m, 60 cm wide, from the table up 50 cm): no way around it
WALL = "0.55,0.0,0.1,0.04,0.6,0.5"


class SimRobot:
    """``sawyer-grasp sim-robot`` in a child process, on a free port."""

    def __init__(self, tag: Path, *extra: str) -> None:
        argv = [sys.executable, "-m", "sawyer_grasp_cli", "sim-robot", "--object", "cube"]
        self.proc = subprocess.Popen(
            [*argv, "--tag", str(tag), "--port", "0", *extra],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        assert self.proc.stdout is not None
        said = []
        while not said or ("on ws://127.0.0.1:" not in said[-1] and said[-1]):
            said.append(self.proc.stdout.readline())  # the shape's build line, then the banner
        self.banner = said[-1]
        if "on ws://127.0.0.1:" not in self.banner:
            self.kill()  # no server left behind when it did not start
            raise AssertionError(f"sim-robot did not start: {said}")
        self.port = int(self.banner.split("ws://127.0.0.1:")[1].split(";")[0])

    def kill(self) -> None:
        self.proc.kill()
        self.proc.wait(10)

    def stop(self) -> str:
        self.proc.terminate()
        out, _ = self.proc.communicate(timeout=20)
        return out


class Observer:
    """A second rosbridge client: records (time, joint angles, collision, stopped) of every
    joint state, and can publish (the software e-stop)."""

    def __init__(self, port: int) -> None:
        from websockets.sync.client import connect

        self._connection = connect(f"ws://127.0.0.1:{port}")
        self.ws = self._connection.__enter__()
        for topic in ("/robot/joint_states", "/robot/limb/right/collision_detection_state"):
            self.ws.send(json.dumps({"op": "subscribe", "topic": topic}))
        self.ws.send(json.dumps({"op": "subscribe", "topic": "/robot/state"}))
        self.samples: list[tuple[float, np.ndarray, bool, bool]] = []
        self._collision, self._stopped = False, False
        self._thread = threading.Thread(target=self._listen, daemon=True)
        self._thread.start()

    def _listen(self) -> None:
        try:
            for text in self.ws:
                frame = json.loads(text)
                msg = frame.get("msg", {})
                if frame.get("topic") == "/robot/limb/right/collision_detection_state":
                    self._collision = bool(msg["collision_state"])
                elif frame.get("topic") == "/robot/state":
                    self._stopped = bool(msg["stopped"])
                elif frame.get("topic") == "/robot/joint_states":
                    q = np.array(msg["position"][:7])
                    self.samples.append((time.monotonic(), q, self._collision, self._stopped))
        except Exception:
            return

    def publish(self, topic: str, msg: dict[str, object]) -> None:
        self.ws.send(json.dumps({"op": "publish", "topic": topic, "msg": msg}))

    def first(self, index: int) -> float:
        """When the collision (2) or stopped (3) flag was first seen."""
        return next(s[0] for s in self.samples if s[index])

    def moved(self, start: float, end: float) -> float:
        """Largest joint change between ``start`` and ``end``, rad."""
        qs = [s[1] for s in self.samples if start <= s[0] <= end]
        return float(np.abs(np.array(qs) - qs[0]).max()) if qs else float("nan")

    def close(self) -> None:
        self._connection.__exit__(None, None, None)
