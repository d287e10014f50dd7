"""The local process pool: a warning from a worker reaches the user as one line."""

from __future__ import annotations

from pathlib import Path

import pytest
from worker_tasks import warn_and_return

from sawyer_grasp_common.parallel import Backend, run_tasks


def test_a_workers_warning_is_one_warning_line() -> None:
    results = dict(run_tasks(warn_and_return, [(1,), (2,)], Backend("local", 2)))
    assert sorted(x for x, _ in results.values()) == [1, 2]
    for x, said in results.values():
        assert said == f"warning: object {x} left out: no contact pair fits\n"


def test_a_failing_task_ends_the_run_without_running_the_queue() -> None:
    """Twenty queued 2 s tasks on two workers would take 20 s: the first task's error comes
    back after the two running ones at most, not after the whole queue (it used to wait for
    every queued task first, and a dataset run looked hung for hours)."""
    import time

    from worker_tasks import fail_first_else_sleep

    start = time.monotonic()
    with pytest.raises(ValueError, match="task 0 fails"):
        for _ in run_tasks(fail_first_else_sleep, [(k,) for k in range(21)], Backend("local", 2)):
            pass
    assert time.monotonic() - start < 10.0


@pytest.mark.xdist_group("ray")  # one local Ray cluster at a time: conftest.py
def test_a_ray_workers_warning_reaches_the_driver_as_a_warning(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Ray's workers write nowhere the user sees (no log_to_driver): each warning a task
    raised is issued again in the driver, where the CLI prints it as one line."""
    import os
    import warnings

    import worker_tasks

    pytest.importorskip("ray")
    # Ray's workers inherit the environment of the driver that starts them
    here = os.path.dirname(worker_tasks.__file__)
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([here, os.environ.get("PYTHONPATH", "")]))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        results = dict(run_tasks(warn_and_return, [(1,), (2,)], Backend("ray", 2)))
    assert sorted(x for x, _ in results.values()) == [1, 2]
    said = sorted(str(w.message) for w in caught if w.category is UserWarning)
    assert said == [f"object {x} left out: no contact pair fits" for x in (1, 2)]


def test_a_task_that_keeps_killing_its_worker_is_given_up_after_max_retries(
    tmp_path: Path,
) -> None:
    """A task whose worker dies on its first 5 runs: with 2 retries the job fails after its
    third loss, naming the task; with 5 retries the sixth run returns its result."""
    from worker_tasks import die_the_first_times

    tally = str(tmp_path / "runs")
    with pytest.raises(RuntimeError, match="task 0 lost its worker 3 times"):
        list(run_tasks(die_the_first_times, [(7, tally, 5)], Backend("local", 2, max_retries=2)))
    tally = str(tmp_path / "runs-again")
    done = list(run_tasks(die_the_first_times, [(7, tally, 5)], Backend("local", 2, max_retries=5)))
    assert done == [(0, 7)]
