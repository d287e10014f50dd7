"""Trial logs: append-only JSON Lines, flushed and synced on every write, so a crash loses nothing.

The first line is a header (the plan's sha256 and path, the calibration, versions and
settings); every other line is one trial::

    {"type": "header", "schema": "sawyer-grasp/trials", "version": 1, "plan_sha256": ..., ...}
    {"type": "trial", "grasp": 0, "trial": 0, "lifted": true, "placed_upright": null,
     "failure": null, "backend": "sim", "time": "2026-12-13T05:00:00+00:00", ...}

:func:`summarize` gives success per grasp; :func:`to_course_npz` writes the course grasp-data
format with ``results`` so ``sawyer-grasp score`` can put real outcomes beside the metrics.
"""

from __future__ import annotations

import enum
import json
import math
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from robot_core.outcome import AttemptOutcome
from sawyer_grasp_common.errors import InputError

SCHEMA = "sawyer-grasp/trials"
VERSION = 1


@dataclass(frozen=True)
class TrialLog:
    """A log's content: its header and its trial records (dicts, in the order written)."""

    header: dict[str, Any]
    trials: list[dict[str, Any]]

    def done(self) -> set[tuple[int, int]]:
        """The (grasp, trial) pairs already recorded (``--resume`` skips them)."""
        return {(int(t["grasp"]), int(t["trial"])) for t in self.trials}


def _jsonable(value: object) -> object:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, tuple | list):
        return [_jsonable(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, enum.Enum):  # Failure: its value
        return value.value
    return value


class TrialWriter:
    """Appends to a log; every record is one line, flushed and fsynced before returning."""

    def __init__(self, path: str | Path, header: dict[str, Any], resume: bool = False) -> None:
        self.path = Path(path)
        if self.path.exists() and self.path.stat().st_size > 0:
            if not resume:
                raise InputError(
                    f"{self.path} already holds trials: give --resume to add to it, or another "
                    "--log"
                )
            old = read_log(self.path).header
            if old.get("plan_sha256") != header.get("plan_sha256"):
                raise InputError(f"{self.path} is the log of another plan (plan_sha256 differs)")
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._append({"type": "header", "schema": SCHEMA, "version": VERSION, **header})

    def record(self, grasp: int, trial: int, outcome: AttemptOutcome, **extra: object) -> None:
        """One trial's outcome (and any extra fields: backend, operator answer, time)."""
        self._append({"type": "trial", "grasp": grasp, "trial": trial, **asdict(outcome), **extra})

    def _append(self, record: dict[str, Any]) -> None:
        line = json.dumps(_jsonable(record), allow_nan=False)
        with open(self.path, "a", encoding="utf-8") as fh:
            fh.write(line + "\n")
            fh.flush()
            os.fsync(fh.fileno())


def read_log(path: str | Path) -> TrialLog:
    """Read a trial log; a torn last line (a crash mid-write) is ignored.

    Raises
    ------
    InputError
        Missing file, no header, another schema, or a malformed line before the last.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"trial log not found: {path}")
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a trial log (not UTF-8 text)") from None
    records = []
    for i, line in enumerate(lines):
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            if i == len(lines) - 1 and i > 0:
                break  # the write a crash interrupted
            raise InputError(f"{path}: line {i + 1} is not JSON") from None
        if not isinstance(record, dict):
            raise InputError(f"{path}: line {i + 1} is not a JSON object")
        records.append(record)
    if not records or records[0].get("type") != "header" or records[0].get("schema") != SCHEMA:
        raise InputError(f"{path}: not a sawyer-grasp trial log (no {SCHEMA} header)")
    trials = [r for r in records[1:] if r.get("type") == "trial"]
    for n, r in enumerate(records[1:], start=2):
        if r.get("type") == "trial":
            _check_trial(r, f"{path}: line {n}")
    return TrialLog(records[0], trials)


def _check_trial(record: dict[str, Any], where: str) -> None:
    """A trial line: whole-number ``grasp`` and ``trial`` >= 0, boolean ``lifted``, a known or
    empty ``failure``."""
    from robot_core.outcome import Failure

    for key in ("grasp", "trial"):
        value = record.get(key)
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise InputError(f"{where}: {key!r} must be a whole number >= 0, got {value!r}")
    if not isinstance(record.get("lifted"), bool):
        raise InputError(f"{where}: 'lifted' must be true or false, got {record.get('lifted')!r}")
    known = {f.value for f in Failure}
    if record.get("failure") is not None and record["failure"] not in known:
        raise InputError(f"{where}: unknown failure {record['failure']!r}")


def summarize(log: TrialLog) -> list[dict[str, Any]]:
    """Per grasp: trials, lift and place success (of all trials, as the simulator counts it:
    :func:`robot_core.outcome.place_success_rate`), failures by kind (and the plan's metric
    scores when the header has them)."""
    from robot_core.outcome import place_success_rate

    scores = log.header.get("scores", {})
    placing = log.header.get("settings", {}).get("place")
    rows = []
    for g in sorted({int(t["grasp"]) for t in log.trials}):
        mine = [t for t in log.trials if int(t["grasp"]) == g]
        placed = [t.get("placed_upright") for t in mine]
        # a log without the replay's settings: placing when some trial reached it
        phase = bool(placing) if placing is not None else any(p is not None for p in placed)
        failures: dict[str, int] = {}
        for t in mine:
            if t.get("failure"):
                failures[t["failure"]] = failures.get(t["failure"], 0) + 1
        rows.append(
            {
                "grasp": g,
                "trials": len(mine),
                "lift_success_rate": float(np.mean([bool(t["lifted"]) for t in mine])),
                "place_success_rate": place_success_rate(placed, phase),
                "failures": failures,
                "scores": scores.get(str(g), {}),
            }
        )
    return rows


def to_course_npz(log: TrialLog, plan: Any, out: str | Path) -> None:
    """The plan's grasps in the course format with the log's lift outcomes as ``results``.

    ``results`` is (n, t): grasp ``i``'s first ``t`` judged trials (``t`` = the fewest any
    grasp has, so the array is rectangular); grasps without judged trials are left out.
    Trials cut short by the robot, the link or the operator (stalled, connection lost,
    aborted, gripper fault: :data:`robot_core.outcome.INTERRUPTIONS`) say nothing about the grasp
    and are not in ``results``. Beside it, ``failures`` (n, t) gives each result's failure
    kind ("" for a success) and ``interrupted`` (n,) how many of each grasp's trials were cut
    short.
    """
    from analytic_planner.outputs import atomic_outputs
    from robot_core.outcome import INTERRUPTIONS

    cut_short = {f.value for f in INTERRUPTIONS}
    by_grasp: dict[int, list[tuple[int, str]]] = {}
    interrupted: dict[int, int] = {}
    for t in log.trials:
        g = int(t["grasp"])
        if t.get("failure") in cut_short:
            interrupted[g] = interrupted.get(g, 0) + 1
            continue
        by_grasp.setdefault(g, []).append((int(bool(t["lifted"])), t.get("failure") or ""))
    grasps = sorted(g for g in by_grasp if g < len(plan.grasps))
    if not grasps:
        raise InputError("the log has no judged trials of this plan's grasps")
    n_trials = min(len(by_grasp[g]) for g in grasps)
    with atomic_outputs() as outputs:
        tmp = outputs.path(out)
        np.savez(
            tmp,
            grasp_vertices=np.stack([plan.grasps[g].contacts for g in grasps]),
            normals=np.stack([plan.grasps[g].normals for g in grasps]),
            tip_poses=np.stack([plan.grasps[g].T_obj_tip for g in grasps]),
            results=np.array(
                [[r for r, _ in by_grasp[g][:n_trials]] for g in grasps], dtype=np.int64
            ),
            failures=np.array([[f for _, f in by_grasp[g][:n_trials]] for g in grasps], dtype=str),
            interrupted=np.array([interrupted.get(g, 0) for g in grasps], dtype=np.int64),
        )
