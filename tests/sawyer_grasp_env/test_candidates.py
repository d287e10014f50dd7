"""The env's grasp candidates: planned for the simulated gripper, cached per gripper."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import trimesh

from analytic_planner.gripper import GripperSpec
from sawyer_grasp_env.candidates import (
    CandidateBudget,
    ObjectCandidates,
    candidates_cached,
    object_candidates,
    offerable_per_pose,
)


def test_candidates_are_planned_for_the_configured_finger_slot() -> None:
    """A 6.5 x 2.4 x 2.4 cm bar: slot 3 (3.45-7.62 cm) can only grasp it across its length,
    slot 2 (1.55-5.72 cm) only across its thickness. Each slot's candidates fit its own
    opening, and are cached apart."""
    bar = trimesh.creation.box((0.065, 0.024, 0.024))
    slot2, slot3 = GripperSpec(slot=2), GripperSpec(slot=3)
    budget = CandidateBudget(pairs=200)
    assert not candidates_cached(bar, budget, slot2) and not candidates_cached(bar, budget, slot3)
    wide = object_candidates(bar, budget, slot3)
    assert candidates_cached(bar, budget, slot3) and not candidates_cached(bar, budget, slot2)
    thin = object_candidates(bar, budget, slot2)
    for spec, cands in ((slot3, wide), (slot2, thin)):
        assert len(cands.width) > 0
        assert np.all((cands.width >= spec.min_opening) & (cands.width <= spec.max_opening))
    # across the length (6.5 cm and a little more, for pairs inside the friction cone) and
    # across the thickness: neither slot could take the other's
    assert wide.width.min() > slot2.max_opening and thin.width.max() < slot3.min_opening
    assert object_candidates(bar, budget).width.tolist() == wide.width.tolist()  # default slot 3


def _offerable(c: ObjectCandidates, min_probability: float) -> np.ndarray:
    """Offerable candidates (uncapped) per resting pose at least ``min_probability`` likely."""
    likely = c.stable_poses[c.stable_probs >= min_probability]
    return offerable_per_pose(c.grasps, likely, GripperSpec(), at_most=10**9)


def test_rounds_stop_at_the_first_that_gives_every_likely_pose_enough() -> None:
    """A 5 cm cube from rounds of 20 contact pairs, asking 40 offerable candidates in each of
    its six resting poses: each budget of k rounds draws the first rounds of the next (one
    generator), and the budget of 8 stops at the first k whose every pose has 40."""
    cube = trimesh.creation.box((0.05, 0.05, 0.05))
    tables = [
        object_candidates(cube, CandidateBudget(pairs=20, rounds=k, per_pose=10**6))
        for k in range(1, 9)
    ]
    for shorter, longer in itertools.pairwise(tables):
        assert len(longer.width) > len(shorter.width)
        assert np.array_equal(longer.T_obj_tip[: len(shorter.width)], shorter.T_obj_tip)
    enough = [bool(np.all(_offerable(t, 0.01) >= 40)) for t in tables]
    first = enough.index(True)
    assert 0 < first < 7  # the rule is exercised: neither one round nor the cap
    got = object_candidates(cube, CandidateBudget(pairs=20, rounds=8, per_pose=40))
    assert np.array_equal(got.T_obj_tip, tables[first].T_obj_tip)
    assert np.array_equal(got.pose_gravity_resistance, tables[first].pose_gravity_resistance)
    one = object_candidates(cube, CandidateBudget(pairs=20, rounds=8, per_pose=0))
    assert np.array_equal(one.T_obj_tip, tables[0].T_obj_tip)


def test_only_likely_resting_poses_ask_for_more_rounds() -> None:
    """The 6.5 x 2.4 x 2.4 cm bar standing on an end is 6.5 cm tall and 2.4 cm across, too
    narrow for slot 3: no candidate is offerable in those poses, and asking for one in every
    pose draws every round. Leaving the standing poses out (by their probability) one round
    does."""
    bar = trimesh.creation.box((0.065, 0.024, 0.024))
    every = object_candidates(bar, CandidateBudget(pairs=20, rounds=3, per_pose=1))
    counts = _offerable(every, 0.0)
    standing = counts == 0
    assert standing.sum() == 2 and np.all(counts[~standing] >= 1)
    three = object_candidates(bar, CandidateBudget(pairs=20, rounds=3, per_pose=10**6))
    assert np.array_equal(every.T_obj_tip, three.T_obj_tip)
    rare = float(every.stable_probs[standing].max()) + 1e-9
    assert rare < float(every.stable_probs[~standing].min())
    lying = object_candidates(
        bar, CandidateBudget(pairs=20, rounds=3, per_pose=1, min_pose_probability=rare)
    )
    once = object_candidates(bar, CandidateBudget(pairs=20, rounds=1))
    assert np.array_equal(lying.T_obj_tip, once.T_obj_tip)


@pytest.mark.parametrize(
    "bad",
    [{"pairs": 0}, {"rounds": 0}, {"rounds": 1.5}, {"per_pose": -1}, {"min_pose_probability": 2}],
)
def test_a_bad_budget_is_refused(bad: dict[str, float]) -> None:
    with pytest.raises(ValueError, match=next(iter(bad))):
        CandidateBudget(**bad)  # type: ignore[arg-type]


def test_an_object_without_candidates_is_refused_once_and_then_from_the_cache(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A 12 cm cube has no pair the 3.6-7.4 cm opening fits: the refusal is cached with its
    reason, so a later process refuses it at once (no pair search) and with the same words."""
    import sawyer_grasp_env.candidates as candidates
    from sawyer_grasp_env.candidates import cached_refusal

    big = trimesh.creation.box((0.121, 0.122, 0.123))  # a size no other test uses
    budget = CandidateBudget(pairs=50)
    assert cached_refusal(big, budget) is None and not candidates_cached(big, budget)
    with pytest.raises(ValueError, match="apart") as first:
        object_candidates(big, budget)
    assert cached_refusal(big, budget) == str(first.value)
    assert candidates_cached(big, budget)
    assert cached_refusal(big, CandidateBudget(pairs=60)) is None  # its own budget only

    def no_search(*args: object) -> None:
        raise AssertionError("searched again")

    monkeypatch.setattr(candidates, "_compute", no_search)
    with pytest.raises(ValueError) as again:
        object_candidates(big, budget)
    assert str(again.value) == str(first.value)
