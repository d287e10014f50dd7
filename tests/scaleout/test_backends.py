"""The local process pool: a warning from a worker reaches the user as one line."""

from __future__ import annotations

from worker_tasks import warn_and_return

from scaleout.backends import Backend, run_tasks


def test_a_workers_warning_is_one_warning_line() -> None:
    results = dict(run_tasks(warn_and_return, [(1,), (2,)], Backend("local", 2)))
    assert sorted(x for x, _ in results.values()) == [1, 2]
    for x, said in results.values():
        assert said == f"warning: object {x} left out: no contact pair fits\n"
