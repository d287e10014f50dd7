"""The candidate table and its one pipeline: rows stay rows through take, concat and a change
of frame; one round with every approach holds the round with each pair's first; the scores are
those of the gripper the round is for."""

from __future__ import annotations

import numpy as np
import pytest

import meshes
from analytic_planner import candidates as pipeline
from analytic_planner import gravity_resistance
from analytic_planner.candidates import Candidates, scored_candidates
from analytic_planner.config import GraspConfig, PlannerConfig
from analytic_planner.gripper import GripperSpec

CFG = PlannerConfig(candidates=60, mc_samples=5)
GCFG = GraspConfig()


@pytest.fixture(scope="module")
def table() -> Candidates:
    mesh = meshes.load("pawn").mesh
    found, sampled = scored_candidates(mesh, CFG, GCFG, GripperSpec(), np.random.default_rng(0))
    assert found is not None and sampled == 60 and 10 < len(found) <= 60
    return found


def _rows(t: Candidates) -> list[bytes]:
    return [t.points[i].tobytes() + t.T_obj_tip[i].tobytes() for i in range(len(t))]


def test_take_and_concat_keep_rows_together(table: Candidates) -> None:
    a, b = np.array([3, 0, 5]), np.array([1, 4])
    joined = Candidates.concat([table.take(a), table.take(b)])
    direct = table.take(np.concatenate([a, b]))
    assert _rows(joined) == _rows(direct)
    for k, v in vars(direct.scores).items():
        assert np.array_equal(getattr(joined.scores, k), v, equal_nan=True)
    assert np.array_equal(
        direct.width, np.linalg.norm(direct.points[:, 1] - direct.points[:, 0], axis=1)
    )
    mask = np.asarray(table.scores.force_closure)
    assert len(table.take(mask)) == int(mask.sum())


def test_in_frame_moves_the_grasps_rigidly(table: Candidates) -> None:
    c, s = np.cos(0.7), np.sin(0.7)
    T = np.array([[c, -s, 0, 0.6], [s, c, 0, -0.1], [0, 0, 1, 0.8], [0, 0, 0, 1.0]])
    moved = table.in_frame(T)
    back = moved.in_frame(np.linalg.inv(T))
    np.testing.assert_allclose(back.points, table.points, atol=1e-12)
    np.testing.assert_allclose(back.T_obj_tip, table.T_obj_tip, atol=1e-12)
    np.testing.assert_allclose(moved.width, table.width)
    # the tip sits between the contacts in every frame, and the normals turn with the frame
    np.testing.assert_allclose(moved.T_obj_tip[:, :3, 3], moved.points.mean(axis=1), atol=1e-9)
    np.testing.assert_allclose(moved.normals[:, 0] @ T[:3, :3], table.normals[:, 0], atol=1e-12)


def test_upright_pose_gravity_is_the_score(table: Candidates) -> None:
    """Resting as in its mesh frame, gravity is the config's -z: the table's own score. Tipped
    on its side, the load is what the same grasps, turned into the world with the object, meet
    under the world's -z (the centre of mass at the origin turns with it)."""
    side = np.eye(4)
    side[:3, :3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]
    per_pose = table.pose_gravity(GCFG, np.stack([np.eye(4), side]))
    assert np.array_equal(per_pose[0], table.scores.gravity_resistance)
    turned = table.in_frame(side)
    np.testing.assert_allclose(
        per_pose[1], gravity_resistance(turned.points, turned.normals, GCFG), rtol=1e-6
    )
    assert not np.allclose(per_pose[1], per_pose[0])


def test_every_approach_holds_each_pairs_first() -> None:
    mesh = meshes.load("cube").mesh
    spec = GripperSpec()
    first, n1 = scored_candidates(mesh, CFG, GCFG, spec, np.random.default_rng(1))
    every, n2 = scored_candidates(
        mesh, CFG, GCFG, spec, np.random.default_rng(1), first_only=False, mc_samples=0
    )
    assert first is not None and every is not None and n1 == n2
    assert len(every) > len(first)
    assert set(_rows(first)) <= set(_rows(every))
    assert np.all(np.isnan(every.scores.ferrari_canny_mc))  # left out
    assert not np.any(np.isnan(first.scores.ferrari_canny_mc))


def test_the_round_scores_with_its_grippers_jaw_opening(monkeypatch: pytest.MonkeyPatch) -> None:
    """Robust force closure re-closes the jaws from the open gap of the gripper planned for
    (the environment's candidates once used the default slot's for every slot)."""
    seen: list[float] = []
    real = pipeline.score_grasps

    def spy(*args, config: GraspConfig, **kwargs):  # type: ignore[no-untyped-def]
        seen.append(config.robust.jaw_opening)
        return real(*args, config=config, **kwargs)

    monkeypatch.setattr(pipeline, "score_grasps", spy)
    mesh = meshes.load("cube").mesh
    slot = GripperSpec(slot=2)
    assert slot.open_gap != GripperSpec().open_gap
    scored_candidates(mesh, CFG, GCFG, slot, np.random.default_rng(2))
    assert seen == [slot.open_gap]
