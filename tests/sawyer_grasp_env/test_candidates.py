"""The env's grasp candidates: planned for the simulated gripper, cached per gripper."""

from __future__ import annotations

import numpy as np
import trimesh

from analytic_planner.gripper import GripperSpec
from sawyer_grasp_env.candidates import candidates_cached, object_candidates


def test_candidates_are_planned_for_the_configured_finger_slot() -> None:
    """A 6.5 x 2.4 x 2.4 cm bar: slot 3 (3.45-7.62 cm) can only grasp it across its length,
    slot 2 (1.55-5.72 cm) only across its thickness. Each slot's candidates fit its own
    opening, and are cached apart."""
    bar = trimesh.creation.box((0.065, 0.024, 0.024))
    slot2, slot3 = GripperSpec(slot=2), GripperSpec(slot=3)
    assert not candidates_cached(bar, 200, slot2) and not candidates_cached(bar, 200, slot3)
    wide = object_candidates(bar, 200, slot3)
    assert candidates_cached(bar, 200, slot3) and not candidates_cached(bar, 200, slot2)
    thin = object_candidates(bar, 200, slot2)
    for spec, cands in ((slot3, wide), (slot2, thin)):
        assert len(cands.width) > 0
        assert np.all((cands.width >= spec.min_opening) & (cands.width <= spec.max_opening))
    # across the length (6.5 cm and a little more, for pairs inside the friction cone) and
    # across the thickness: neither slot could take the other's
    assert wide.width.min() > slot2.max_opening and thin.width.max() < slot3.min_opening
    assert object_candidates(bar, 200).width.tolist() == wide.width.tolist()  # default slot 3
