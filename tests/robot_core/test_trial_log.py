"""Trial logs: every line checked against the schema and named when bad, per-grasp summaries
and the course export worked out by hand."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from replay_helpers import cube_plan

from robot_core.trial_log import SCHEMA, VERSION, read_log, summarize, to_course_npz

HEADER = {"type": "header", "schema": SCHEMA, "version": VERSION, "plan_sha256": "x"}


def _trial(grasp: int, trial: int, lifted: bool, **extra: object) -> dict[str, object]:
    return {"type": "trial", "grasp": grasp, "trial": trial, "lifted": lifted, **extra}


def _log(tmp_path: Path, *lines: dict[str, object], header: dict | None = None) -> Path:
    path = tmp_path / "t.jsonl"
    rows = [header or HEADER, *lines]
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    return path


@pytest.mark.parametrize(
    ("bad", "said"),
    [
        ({"grasp": "zero"}, "'grasp' must be a whole number >= 0, got 'zero'"),
        ({"grasp": -1}, "'grasp' must be a whole number >= 0, got -1"),
        ({"trial": True}, "'trial' must be a whole number >= 0, got True"),
        ({"trial": 1.5}, "'trial' must be a whole number >= 0, got 1.5"),
        ({"lifted": None}, "'lifted' must be true or false, got None"),
        ({"lifted": 1}, "'lifted' must be true or false, got 1"),
        ({"failure": "exploded"}, "unknown failure 'exploded'"),
    ],
)
def test_a_bad_trial_line_is_named_by_its_line_number(
    tmp_path: Path, bad: dict[str, object], said: str
) -> None:
    path = _log(tmp_path, _trial(0, 0, True), {**_trial(0, 1, True), **bad}, _trial(0, 2, True))
    with pytest.raises(ValueError) as refused:
        read_log(path)
    assert str(refused.value) == f"{path}: line 3: {said}"


def test_grasp_and_trial_zero_and_known_failures_are_fine(tmp_path: Path) -> None:
    path = _log(tmp_path, _trial(0, 0, False, failure="dropped"), _trial(0, 1, True, failure=None))
    assert [t["failure"] for t in read_log(path).trials] == ["dropped", None]
    with pytest.raises(ValueError) as missing:
        read_log(tmp_path / "none.jsonl")
    assert str(missing.value) == f"trial log not found: {tmp_path / 'none.jsonl'}"


def test_the_summary_per_grasp(tmp_path: Path) -> None:
    """Grasp 0: 3 trials, 2 lifted, placed upright once, one drop (not placed: a third of all
    trials placed, as the simulator counts). Grasp 1: one toppled lift. The header's scores
    are given per grasp."""
    header = {**HEADER, "scores": {"0": {"robust_force_closure": 0.9}}}
    path = _log(
        tmp_path,
        _trial(0, 0, True, placed_upright=True),
        _trial(0, 1, True, placed_upright=False, failure="toppled"),
        _trial(0, 2, False, placed_upright=None, failure="dropped"),
        _trial(1, 0, True, placed_upright=False, failure="toppled"),
        header=header,
    )
    rows = summarize(read_log(path))
    assert rows == [
        {
            "grasp": 0,
            "trials": 3,
            "lift_success_rate": pytest.approx(2 / 3),
            "place_success_rate": pytest.approx(1 / 3),
            "failures": {"toppled": 1, "dropped": 1},
            "scores": {"robust_force_closure": 0.9},
        },
        {
            "grasp": 1,
            "trials": 1,
            "lift_success_rate": 1.0,
            "place_success_rate": 0.0,
            "failures": {"toppled": 1},
            "scores": {},
        },
    ]
    lift_only = summarize(read_log(_log(tmp_path, _trial(0, 0, True), _trial(0, 1, True))))
    assert lift_only[0]["place_success_rate"] is None and lift_only[0]["failures"] == {}


def test_the_course_export_by_hand(tmp_path: Path) -> None:
    """Grasp 0 has 3 judged trials and one stalled, grasp 1 two judged, grasp 7 is not in the
    plan: results are (2, 2), the first two judged trials of each, failures beside them, and
    the stalled trial counted as interrupted."""
    plan = cube_plan(2)
    path = _log(
        tmp_path,
        _trial(0, 0, True),
        _trial(0, 1, False, failure="stalled"),
        _trial(0, 2, False, failure="dropped"),
        _trial(0, 3, True),
        _trial(1, 0, False, failure="missed"),
        _trial(1, 1, True),
        _trial(7, 0, True),
    )
    out = tmp_path / "real.npz"
    to_course_npz(read_log(path), plan, out)
    data = np.load(out)
    assert data["results"].tolist() == [[1, 0], [0, 1]]
    assert data["failures"].tolist() == [["", "dropped"], ["missed", ""]]
    assert data["interrupted"].tolist() == [1, 0]
    np.testing.assert_allclose(data["tip_poses"], [g.T_obj_tip for g in plan.grasps[:2]])
    only_other = _log(tmp_path, _trial(2, 0, True))
    with pytest.raises(ValueError) as refused:
        to_course_npz(read_log(only_other), plan, tmp_path / "none.npz")
    assert str(refused.value) == "the log has no judged trials of this plan's grasps"
    assert not (tmp_path / "none.npz").exists()


def test_the_log_and_the_simulator_count_place_success_alike(tmp_path: Path) -> None:
    """The same outcomes, summarized as simulated trials and as a robot's trial log: the same
    lift and place success rates (one definition, of all trials)."""
    from robot_core.outcome import AttemptOutcome, Failure
    from robot_core.trial_log import TrialWriter
    from sawyer_grasp_env.sim.trials import GraspTrials

    outcomes = [
        AttemptOutcome(True, True, None),
        AttemptOutcome(True, False, Failure.TOPPLED),
        AttemptOutcome(False, None, Failure.DROPPED),
        AttemptOutcome(False, None, Failure.MISSED),
    ]
    path = tmp_path / "t.jsonl"
    writer = TrialWriter(path, {"plan_sha256": "x", "settings": {"place": True}})
    for i, o in enumerate(outcomes):
        writer.record(0, i, o)
    logged = summarize(read_log(path))[0]
    simulated = GraspTrials(0, outcomes, placing=True).summary()
    assert logged["place_success_rate"] == simulated["place_success_rate"] == 0.25
    assert logged["lift_success_rate"] == simulated["lift_success_rate"] == 0.5
