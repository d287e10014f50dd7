"""Behaviour pinned for the structure work (issue 27): a plan file, env episodes, dataset rows
and simulator outcomes for fixed seeds, against the digests recorded in
``tests/data/golden.json`` (``tests/helpers/golden.py`` says when and how to record them)."""

from __future__ import annotations

import json

import pytest
from golden import DIGESTS, RECORD


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(DIGESTS))
def test_behaviour_is_as_recorded(name: str) -> None:
    recorded = json.loads(RECORD.read_text())
    assert DIGESTS[name]() == recorded[name], (
        f"the {name} output changed; if that is meant, record again (tests/helpers/golden.py)"
    )
