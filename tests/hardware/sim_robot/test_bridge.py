"""The whole real-robot path (calibration, streaming, gripper, judging, logging) through
``sawyer-grasp sim-robot``: the simulated Sawyer behind a rosbridge websocket, in real time, with
Intera's signals and timing."""

from __future__ import annotations

import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

from hardware.trial_log import read_log
from sawyer_grasp_cli import main

QUICK = ["--candidates", "120", "--mc-samples", "50", "--robust-samples", "10"]
TAG = (
    "object: cube\ntag_id: 3\ntranslation: [0, 0, 0]\nrotation_xyzw: [0, 0, 0, 1]\nfinger_slot: 3\n"
)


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
        assert "on ws://127.0.0.1:" in self.banner, said
        self.port = int(self.banner.split("ws://127.0.0.1:")[1].split(";")[0])

    def kill(self) -> None:
        self.proc.kill()
        self.proc.wait(10)

    def stop(self) -> str:
        self.proc.terminate()
        out, _ = self.proc.communicate(timeout=20)
        return out


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("simrobot")
    (path / "tag.yaml").write_text(TAG)
    out = str(path / "cube.json")
    assert main(["plan", "--object", "cube", "--top", "1", *QUICK, "--out", out]) == 0
    return path


@pytest.fixture
def robot(folder: Path) -> Iterator[SimRobot]:
    server = SimRobot(folder / "tag.yaml")
    yield server
    server.kill()


def _replay(folder: Path, server: SimRobot, log: Path, plan: str, *extra: str) -> int:
    return main(
        [
            "replay", str(folder / plan), "--backend", "rosbridge", "--host", "127.0.0.1",
            "--port", str(server.port), "--tag", str(folder / "tag.yaml"), "--execute",
            "--auto", "--log", str(log), *extra,
        ]
    )  # fmt: skip


def test_lift_and_place_trials_are_judged_by_the_grippers_own_signals(
    folder: Path, robot: SimRobot, tmp_path: Path
) -> None:
    """Three lift-only and two place trials of a cube plan in one lab session: every one
    lifts, judged by is_gripping and the opening beyond closed (15.5 mm for the 5 cm cube in
    slot 3), as the simulator backend finds on the same seeds."""
    lifts, places = tmp_path / "lift.jsonl", tmp_path / "place.jsonl"
    assert _replay(folder, robot, lifts, "cube.json", "--trials", "3") == 0
    assert _replay(folder, robot, places, "cube.json", "--trials", "2", "--place") == 0
    real = read_log(lifts).trials + read_log(places).trials
    assert [t["lifted"] for t in real] == [True] * 5
    for t in real:
        assert t["extra"]["held_opening_m"] == pytest.approx(0.05 - 0.0345, abs=1.5e-3)
        assert t["extra"]["close_s"] >= 0.6  # the sequence's close_time at least
    # the object was found again before every trial: placing moved it 15 cm and back
    ys = [t["calibration"]["T_base_obj"][1][3] for t in read_log(places).trials]
    assert ys[0] == pytest.approx(0.0, abs=0.01) and ys[1] == pytest.approx(-0.15, abs=0.01)
    sim = tmp_path / "sim.jsonl"
    argv = ["replay", str(folder / "cube.json"), "--execute", "--log", str(sim), "--trials", "3"]
    assert main(argv) == 0
    assert [t["failure"] for t in read_log(sim).trials] == [t["failure"] for t in real[:3]]


def test_a_grasp_beside_the_object_is_judged_dropped(
    folder: Path, robot: SimRobot, tmp_path: Path
) -> None:
    import dataclasses

    from analytic_planner.plan_file import load_plan, save_plan

    plan = load_plan(folder / "cube.json")
    T = plan.grasps[0].T_obj_tip.copy()
    T[:3, 3] += T[:3, 1] * 0.09  # 9 cm along the closing axis: the pads close on air
    plan.grasps[0] = dataclasses.replace(plan.grasps[0], T_obj_tip=T)
    save_plan(plan, folder / "miss.json")
    log = tmp_path / "t.jsonl"
    assert _replay(folder, robot, log, "miss.json") == 0
    [trial] = read_log(log).trials
    assert trial["failure"] == "dropped" and trial["extra"]["held_opening_m"] < 0.002


def test_killing_the_robot_mid_trial_is_a_lost_connection(folder: Path, tmp_path: Path) -> None:
    server = SimRobot(folder / "tag.yaml")
    killer = threading.Timer(6.0, server.kill)  # calibration (~1.5 s), then mid-motion
    killer.start()
    log = tmp_path / "t.jsonl"
    try:
        assert _replay(folder, server, log, "cube.json", "--trials", "3") == 0
    finally:
        killer.cancel()
        server.kill()
    assert [t["failure"] for t in read_log(log).trials] == ["connection lost"]
    assert read_log(log).header["backend"] == "rosbridge"


def test_an_arm_blocked_by_an_obstacle_stalls(folder: Path, tmp_path: Path) -> None:
    """A box where the arm passes on its way to the pre-grasp: the arm pushes it, Intera's
    collision detection stops it, and the goal is never reached: a stall, and the run stops."""
    server = SimRobot(folder / "tag.yaml", "--obstacle", "0.56,0.06,0.06,0.08,0.08,0.12")
    log = tmp_path / "t.jsonl"
    try:
        assert _replay(folder, server, log, "cube.json", "--trials", "2") == 0
    finally:
        server.kill()
    assert [t["failure"] for t in read_log(log).trials] == ["stalled"]
