"""The local process pool: a warning from a worker reaches the user as one line."""

from __future__ import annotations

import pytest
from worker_tasks import warn_and_return

from scaleout.backends import Backend, run_tasks


def test_a_workers_warning_is_one_warning_line(capfd: pytest.CaptureFixture[str]) -> None:
    results = dict(run_tasks(warn_and_return, [(1,), (2,)], Backend("local", 2)))
    assert sorted(results.values()) == [1, 2]
    err = capfd.readouterr().err
    assert "warning: object 1 left out: no contact pair fits" in err
    assert "UserWarning" not in err and "warnings.warn" not in err
