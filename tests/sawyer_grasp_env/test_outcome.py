"""The simulator's lift judge at its edges: a lift exactly at the threshold counts, a hair
under does not (its place judge is robot_core's, tested there)."""

from __future__ import annotations

import math

from robot_core import outcome
from sawyer_grasp_env.sim.config import SimConfig
from sawyer_grasp_env.sim.outcome import judge_lift, judge_upright


def test_a_lift_exactly_at_the_threshold_counts_and_a_hair_under_does_not() -> None:
    t = 0.125
    assert judge_lift([0.2, t, 0.2], [True, True, True], t)
    assert not judge_lift([0.2, math.nextafter(t, 0.0), 0.2], [True, True, True], t)
    assert not judge_lift([0.2, 0.2], [True, False], t)
    assert not judge_lift([0.2, 0.2], [False, True], t)


def test_the_simulator_judges_a_place_with_the_robots_judge_and_tolerances() -> None:
    """One place judge for simulated and real trials (the replay judges an --auto place from
    the tag with it), with one pair of tolerances."""
    from hardware.replay import TrialProtocol

    assert judge_upright is outcome.judge_upright
    for cfg in (SimConfig(), TrialProtocol()):
        assert cfg.upright_tolerance == outcome.UPRIGHT_TOLERANCE == math.radians(10.0)
        assert cfg.rest_height_tolerance == outcome.REST_HEIGHT_TOLERANCE == 0.01
