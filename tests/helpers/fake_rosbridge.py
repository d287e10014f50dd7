"""A rosbridge v2 server that plays a Sawyer, for tests (``websockets``, in a thread).

It answers ``subscribe`` / ``advertise`` / ``publish`` / ``call_service`` like rosbridge, records
every frame the client sends, moves its joints to each streamed JointCommand, opens and closes
its gripper with Intera's signals (the opening is beyond fully closed: on an object of
``object_width`` in slot 3 the fingers stop at ``object_width - 0.0345``; each command's time
comes back in the state's ``commands``), and publishes joint states, gripper state and AR
markers every 10 ms to the topics the client subscribed. Commands take effect at once: the
timing of the real robot is ``sawyer-grasp sim-robot``'s (tests/hardware/test_sim_robot.py).
"""

from __future__ import annotations

import asyncio
import json
import threading
from typing import Any

import numpy as np

NEUTRAL = [0.0, -1.18, 0.0, 2.18, 0.0, 0.57, 3.3161]
NAMES = [f"right_j{i}" for i in range(7)]
OPEN = 0.041667
SLOT3_CLOSED_GAP = 0.0345


class FakeSawyer:
    def __init__(
        self,
        tag_pose: tuple[list[float], list[float]],
        object_width: float = 0.05,
        marker_frame: str = "base",
    ):
        self.q = list(NEUTRAL)
        self.opening, self.gripping, self.moving = 0.0, False, False
        self.acks: list[dict[str, int]] = []
        self.object_width = object_width
        self.tag_pose, self.marker_frame = tag_pose, marker_frame
        self.stamp = 0
        self.frames: list[dict[str, Any]] = []
        self.frozen = False
        self.subscribed: set[str] = set()
        self._ws: Any = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._ready = threading.Event()
        self.port = 0
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        self._ready.wait(10)

    # ------------------------------------------------------------------ control from the test
    def published(self, topic: str) -> list[dict[str, Any]]:
        return [f["msg"] for f in self.frames if f.get("op") == "publish" and f["topic"] == topic]

    def freeze(self) -> None:
        """Stop publishing anything, the socket left open (a robot side that hangs)."""
        self.frozen = True

    def drop(self) -> None:
        """Close the connection without a goodbye (a cable pulled)."""
        if self._loop and self._ws:
            asyncio.run_coroutine_threadsafe(self._ws.close(), self._loop)

    def shutdown(self) -> None:
        if self._loop:
            self._loop.call_soon_threadsafe(self._stop.set)
        self._thread.join(5)

    # ------------------------------------------------------------------ the server
    def _run(self) -> None:
        asyncio.run(self._main())

    async def _main(self) -> None:
        from websockets.asyncio.server import serve

        self._loop = asyncio.get_running_loop()
        self._stop = asyncio.Event()
        async with serve(self._handler, "127.0.0.1", 0) as server:
            self.port = next(iter(server.sockets)).getsockname()[1]
            self._ready.set()
            await self._stop.wait()

    async def _handler(self, ws: Any) -> None:
        import websockets

        self._ws = ws
        ticker = asyncio.create_task(self._tick(ws))
        try:
            async for text in ws:
                await self._on_frame(ws, json.loads(text))
        except websockets.ConnectionClosed:
            pass
        finally:
            ticker.cancel()

    async def _on_frame(self, ws: Any, frame: dict[str, Any]) -> None:
        self.frames.append(frame)
        op = frame.get("op")
        if op == "subscribe":
            self.subscribed.add(frame["topic"])
        elif op == "publish":
            self._on_publish(frame["topic"], frame["msg"])

    def _on_publish(self, topic: str, msg: dict[str, Any]) -> None:
        if topic == "/robot/limb/right/joint_command":
            self.q = list(msg["position"])
        elif topic == "/io/end_effector/right_gripper/command":
            self.acks.append(msg["time"])
            signals = json.loads(msg["args"])["signals"]
            if "position_m" not in signals:
                return
            target = signals["position_m"]["data"][0]
            on_object = self.object_width - SLOT3_CLOSED_GAP
            closing = target < self.opening
            self.gripping = closing and target < on_object
            self.opening = max(target, on_object) if self.gripping else target

    async def _tick(self, ws: Any) -> None:
        while True:
            await asyncio.sleep(0.01)
            if self.frozen:
                continue
            for topic, msg in self._messages():
                if topic in self.subscribed:
                    await ws.send(json.dumps({"op": "publish", "topic": topic, "msg": msg}))

    def _messages(self) -> list[tuple[str, dict[str, Any]]]:
        signals = {
            "position_response_m": self.opening,
            "is_gripping": self.gripping,
            "is_moving": False,
            "force_response_n": 15.0 if self.gripping else 0.0,
            "is_calibrated": True,
            "has_error": False,
        }
        p, o = self.tag_pose
        self.stamp += 1
        marker = {
            "header": {"frame_id": self.marker_frame, "stamp": {"secs": self.stamp, "nsecs": 0}},
            "id": 3,
            "confidence": 0,
            "pose": {
                "header": {"frame_id": ""},
                "pose": {
                    "position": dict(zip("xyz", p, strict=True)),
                    "orientation": dict(zip("xyzw", o, strict=True)),
                },
            },
        }
        return [
            ("/robot/joint_states", {"name": [*NAMES, "head_pan"], "position": [*self.q, 0.0]}),
            (
                "/io/end_effector/right_gripper/state",
                {
                    "signals": [{"name": k, "data": json.dumps([v])} for k, v in signals.items()],
                    "commands": self.acks[-100:],
                },
            ),
            ("/ar_pose_marker", {"header": {"frame_id": "base"}, "markers": [marker]}),
        ]


def tag_on_table() -> tuple[list[float], list[float]]:
    """A tag where the simulator's object rests (base frame), upright."""
    return ([0.65, 0.0, -0.125], [0.0, 0.0, 0.0, 1.0])


__all__ = ["FakeSawyer", "np", "tag_on_table"]
