"""A rosbridge v2 websocket in front of :class:`hardware.sim_robot.device.SimulatedSawyer`,
with the physics in real time.

The server speaks the part of the rosbridge protocol the replay's clients use (``subscribe``,
``unsubscribe``, ``advertise``, ``unadvertise``, ``publish``; a ``call_service`` is answered
as a missing service, as rosbridge does for one it does not know). Each client gets what it
subscribed to; the gripper state is latched, as on the robot (a new subscriber gets the last
one at once). The physics runs in its own thread, one step every ``time_step`` s of wall time.
"""

from __future__ import annotations

import asyncio
import json
import threading
import time
from collections.abc import Callable
from typing import Any

from hardware.sim_robot.device import (
    GRIPPER_COMMAND,
    GRIPPER_STATE,
    JOINT_COMMAND,
    SPEED_RATIO,
    SUPER_ENABLE,
    SUPER_RESET,
    SUPER_STOP,
    SimulatedSawyer,
)
from sawyer_grasp_common.errors import InputError


class _Client:
    """One websocket: its subscriptions and its outgoing queue."""

    def __init__(self, ws: Any) -> None:
        self.ws = ws
        self.topics: set[str] = set()
        self.queue: asyncio.Queue[str] = asyncio.Queue(maxsize=2000)


class SimRobotServer:
    """The simulated Sawyer on ``ws://host:port``.

    Parameters
    ----------
    device : SimulatedSawyer
    host : str
    port : int
        0 picks a free port (see :attr:`port` once :meth:`run` has called ``on_ready``).
    """

    def __init__(self, device: SimulatedSawyer, host: str, port: int) -> None:
        self.device, self.host, self.port = device, host, port
        self._clients: set[_Client] = set()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop = threading.Event()
        #: wall-clock seconds the physics fell behind and dropped (:attr:`SimRobotConfig.max_lag`)
        self.dropped_lag = 0.0

    def run(self, on_ready: Callable[[int], None]) -> None:
        """Serve until :meth:`stop` (or Ctrl-C); ``on_ready(port)`` once listening."""
        try:
            asyncio.run(self._main(on_ready))
        finally:
            self._stop.set()

    def stop(self) -> None:
        """End :meth:`run` (from any thread)."""
        self._stop.set()

    async def _main(self, on_ready: Callable[[int], None]) -> None:
        try:
            from websockets.asyncio.server import serve
        except ImportError:
            raise InputError(
                "sim-robot serves a websocket with websockets: pip install 'sawyer-grasp[robot]'"
            ) from None

        self._loop = asyncio.get_running_loop()
        try:
            server = await serve(self._handler, self.host, self.port)
        except OSError as exc:
            raise InputError(f"cannot listen on {self.host}:{self.port} ({exc})") from None
        async with server:
            self.port = next(iter(server.sockets)).getsockname()[1]
            physics = threading.Thread(target=self._physics, name="sim-robot physics", daemon=True)
            physics.start()
            on_ready(self.port)
            while not self._stop.is_set():
                await asyncio.sleep(0.05)
            physics.join(5)

    # ------------------------------------------------------------------ physics thread
    def _physics(self) -> None:
        dt, max_lag = self.device.dt, self.device.cfg.max_lag
        start, steps = time.monotonic(), 0
        while not self._stop.is_set():
            behind = (time.monotonic() - start) / dt - steps
            if behind * dt > max_lag:  # cannot keep up: drop the lag rather than race
                skipped = int(behind) - 1
                start += skipped * dt
                self.dropped_lag += skipped * dt
                behind -= skipped
            if behind < 1:
                time.sleep(dt * (1 - behind))
                continue
            messages = self.device.advance()
            steps += 1
            if messages and self._loop is not None:
                self._loop.call_soon_threadsafe(self._broadcast, messages)

    # ------------------------------------------------------------------ the event loop
    def _broadcast(self, messages: list[tuple[str, dict[str, Any]]]) -> None:
        for topic, msg in messages:
            frame = None
            for client in self._clients:
                if topic in client.topics:
                    frame = frame or json.dumps({"op": "publish", "topic": topic, "msg": msg})
                    if not client.queue.full():
                        client.queue.put_nowait(frame)

    async def _handler(self, ws: Any) -> None:
        import websockets

        client = _Client(ws)
        self._clients.add(client)
        sender = asyncio.create_task(self._send(client))
        try:
            async for text in ws:
                try:
                    frame = json.loads(text)
                except ValueError:
                    continue
                self._on_frame(client, frame)
        except websockets.ConnectionClosed:
            pass
        finally:
            self._clients.discard(client)
            sender.cancel()

    async def _send(self, client: _Client) -> None:
        import websockets

        try:
            while True:
                await client.ws.send(await client.queue.get())
        except websockets.ConnectionClosed:
            return

    def _on_frame(self, client: _Client, frame: dict[str, Any]) -> None:
        op, topic = frame.get("op"), frame.get("topic", "")
        if op == "subscribe":
            client.topics.add(topic)
            latest = self.device.gripper.latest
            if topic == GRIPPER_STATE and latest is not None:  # latched
                frame = {"op": "publish", "topic": topic, "msg": latest}
                client.queue.put_nowait(json.dumps(frame))
        elif op == "unsubscribe":
            client.topics.discard(topic)
        elif op == "publish":
            self._on_publish(topic, frame.get("msg", {}))
        elif op == "call_service":
            reply = {
                "op": "service_response",
                "id": frame.get("id"),
                "service": frame.get("service"),
                "values": f"service [{frame.get('service')}] does not exist",
                "result": False,
            }
            client.queue.put_nowait(json.dumps(reply))

    def _on_publish(self, topic: str, msg: dict[str, Any]) -> None:
        if topic == JOINT_COMMAND:
            self.device.joint_command(msg)
        elif topic == SPEED_RATIO:
            self.device.speed_ratio_command(msg)
        elif topic == GRIPPER_COMMAND:
            self.device.gripper_command(msg)
        elif topic in (SUPER_STOP, SUPER_RESET, SUPER_ENABLE):
            self.device.robot_command(topic, msg)
