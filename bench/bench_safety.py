"""How fast a replay on the (simulated) Sawyer stops: a collision the robot reports, the
software e-stop, and a link that goes silent with its socket open.

Each scenario runs the cube's plan through ``sawyer-grasp sim-robot`` (real time) and measures
the seconds from the event (the collision flag as an observing client sees it, the e-stop
published, the robot's process frozen) to the replay's trial being logged and the run over;
for the collision and the e-stop that includes the 0.2 s hold the replay commands. Medians of
``--repeats`` runs.

Run: ``python bench/bench_safety.py [--repeats 3]``
"""

from __future__ import annotations

import argparse
import signal
import statistics
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "helpers"))

from sim_robot_helpers import OBSTACLE, TAG, Observer, SimRobot

from robot_core.trial_log import read_log
from sawyer_grasp_cli import main


def _replay(folder: Path, server: SimRobot, log: Path) -> None:
    argv = [
        "replay", str(folder / "cube.json"), "--backend", "rosbridge", "--host", "127.0.0.1",
        "--port", str(server.port), "--tag", str(folder / "tag.yaml"), "--execute", "--auto",
        "--log", str(log), "--trials", "3",
    ]  # fmt: skip
    main(argv)


def collision(folder: Path, log: Path) -> tuple[float, str]:
    server = SimRobot(folder / "tag.yaml", "--obstacle", OBSTACLE)
    watch = Observer(server.port)
    try:
        _replay(folder, server, log)
        ended = time.monotonic()
    finally:
        watch.close()
        server.kill()
    return ended - watch.first(2), read_log(log).trials[-1]["failure"]


def _event_at(
    folder: Path,
    log: Path,
    server: SimRobot,
    event: Callable[[], None],
    cleanup: Callable[[], None],
) -> tuple[float, str]:
    """Run the replay with ``event`` 5 s in; seconds from it to the run's end, and the kind."""
    when: list[float] = []

    def fire() -> None:
        event()
        when.append(time.monotonic())

    timer = threading.Timer(5.0, fire)
    timer.start()
    try:
        _replay(folder, server, log)
        ended = time.monotonic()
    finally:
        timer.cancel()
        cleanup()
        server.kill()
    return ended - when[0], read_log(log).trials[-1]["failure"]


def e_stop(folder: Path, log: Path) -> tuple[float, str]:
    server = SimRobot(folder / "tag.yaml")
    watch = Observer(server.port)
    return _event_at(
        folder, log, server, lambda: watch.publish("/robot/set_super_stop", {}), watch.close
    )


def silent_link(folder: Path, log: Path) -> tuple[float, str]:
    server = SimRobot(folder / "tag.yaml")
    return _event_at(
        folder,
        log,
        server,
        lambda: server.proc.send_signal(signal.SIGSTOP),
        lambda: server.proc.send_signal(signal.SIGCONT),
    )


def main_() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        (folder / "tag.yaml").write_text(TAG)
        plan = ["plan", "--object", "cube", "--top", "1", "--out", str(folder / "cube.json")]
        assert main(plan) == 0
        print("| event | seconds to the run's end (median) | runs | trials ended as |")
        print("|---|---:|---:|---|")
        for name, scenario in (
            ("collision reported", collision),
            ("software e-stop", e_stop),
            ("link silent (socket open)", silent_link),
        ):
            seconds, kinds = [], set()
            for k in range(args.repeats):
                latency, kind = scenario(folder, folder / f"{name}-{k}.jsonl")
                seconds.append(latency)
                kinds.add(kind)
            print(
                f"| {name} | {statistics.median(seconds):.3f} (max {max(seconds):.3f}) | "
                f"{args.repeats} | {', '.join(sorted(kinds))} |"
            )


if __name__ == "__main__":
    main_()
