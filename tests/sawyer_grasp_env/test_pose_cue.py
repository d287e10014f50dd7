"""The pose cue: the residual that follows the camera, checked against the env's own way of
applying a residual; the camera's estimate against the truth; the episodes it leaves alone."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from sawyer_grasp_env.pose_cue import tip_offsets

REACH, TURN = 0.02, 0.26


def _pose(rotvec: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    T[:3, 3] = t
    return T


def _residual(r: np.ndarray) -> np.ndarray:
    """The env's residual transform, as its docstring states it (tip frame)."""
    return _pose(r[3:] * TURN, r[:3] * REACH)


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**31),
    dx=st.floats(-0.02, 0.02),
    dy=st.floats(-0.02, 0.02),
    dyaw=st.floats(-0.2, 0.2),
)
def test_the_offset_aims_each_tip_where_the_camera_sees_the_object(
    seed: int, dx: float, dy: float, dyaw: float
) -> None:
    rng = np.random.default_rng(seed)
    T_believed = _pose(rng.normal(size=3), rng.uniform(-0.5, 0.5, 3))
    T_seen = _pose(np.array([0, 0, dyaw]), np.array([dx, dy, 0.0]))
    T_seen[:3, 3] += T_believed[:3, 3]
    T_seen[:3, :3] = T_seen[:3, :3] @ T_believed[:3, :3]
    tips = np.array([_pose(rng.normal(size=3), rng.uniform(-0.05, 0.05, 3)) for _ in range(3)])
    r = tip_offsets(T_believed, T_seen, tips, REACH, TURN)
    for tip, ri in zip(tips, r, strict=True):
        np.testing.assert_allclose(T_believed @ tip @ _residual(ri), T_seen @ tip, atol=1e-9)


def test_a_table_shift_seen_from_a_turned_tip() -> None:
    """Worked by hand: the object 1 cm further along world x than believed; a tip turned 90
    degrees about z (its y axis along world -x) moves 1 cm along its -y: -0.5 of the reach."""
    seen = np.eye(4)
    seen[0, 3] = 0.01
    tip = _pose(np.array([0, 0, np.pi / 2]), np.zeros(3))[None]
    np.testing.assert_allclose(
        tip_offsets(np.eye(4), seen, tip, REACH, TURN), [[0, -0.5, 0, 0, 0, 0]], atol=1e-12
    )


def test_no_error_no_offset() -> None:
    T = _pose(np.array([0.3, -0.2, 1.0]), np.array([0.6, 0.1, 0.0]))
    tips = np.array([_pose(np.array([1.0, 0, 0]), np.array([0.0, 0.02, 0.03]))])
    np.testing.assert_allclose(tip_offsets(T, T, tips, REACH, TURN), 0.0, atol=1e-12)


@pytest.fixture(scope="module")
def envs() -> tuple:  # type: ignore[type-arg]
    from sawyer_grasp_env.config import EnvConfig
    from sawyer_grasp_env.env import SawyerGraspEnv

    plain = SawyerGraspEnv(EnvConfig(objects="bundled"))
    cued = SawyerGraspEnv(EnvConfig(objects="bundled", pose_cue="camera"))
    yield plain, cued
    plain.close()
    cued.close()


def test_the_camera_sees_the_calibration_error(envs: tuple) -> None:  # type: ignore[type-arg]
    """Over seeded episodes of the bundled objects, the camera's estimate is nearer the true
    pose than the tag's belief, and the cue is in the observation's tail."""
    from sawyer_grasp_env.observation import OBJECT_FEATURES, SLOT
    from sawyer_grasp_env.pose_cue import OBJECT_CUE, SLOT_CUE

    _, env = envs
    k = env.config.top_k
    belief, camera = [], []
    for seed in range(6):
        obs, _ = env.reset(seed=seed)
        assert obs.shape == (k * SLOT + OBJECT_FEATURES + k * SLOT_CUE + OBJECT_CUE,)
        assert env.observation_space.contains(obs)
        seen = env._seen
        assert seen.valid, seen.note
        truth = env.true_object_pose
        belief.append(np.linalg.norm(env._T_believed[:2, 3] - truth[:2, 3]))
        camera.append(np.linalg.norm(seen.T_world_obj[:2, 3] - truth[:2, 3]))
        cue = obs[k * SLOT + OBJECT_FEATURES :]
        n = len(env.offered)
        np.testing.assert_allclose(
            cue[: n * SLOT_CUE], np.clip(env.camera_residuals, -3, 3).ravel(), atol=1e-5
        )
        assert cue[-2] == 1.0 and 0 < cue[-1] < 3.0  # trusted; RMSE in mm
    assert np.median(camera) < 0.5 * np.median(belief)
    assert np.median(camera) < 3e-3


def test_the_cue_leaves_the_episodes_as_they_are(envs: tuple) -> None:  # type: ignore[type-arg]
    """The camera draws from a child generator: the same seeds give the same objects, beliefs,
    offers and outcomes with and without the cue, so policies compare on paired episodes."""
    plain, cued = envs
    for seed in (3, 4):
        a, _ = plain.reset(seed=seed)
        b, _ = cued.reset(seed=seed)
        np.testing.assert_array_equal(a, b[: len(a)])
        np.testing.assert_array_equal(plain._T_believed, cued._T_believed)
        assert [o["index"] for o in plain.offered] == [o["index"] for o in cued.offered]
        _, _, _, _, ia = plain.step(plain.action_space.sample() * 0)
        _, _, _, _, ib = cued.step(cued.action_space.sample() * 0)
        assert ia["is_success"] == ib["is_success"] and ia["lift_height"] == ib["lift_height"]


def test_the_corrected_policy_follows_the_cue(envs: tuple) -> None:  # type: ignore[type-arg]
    from agents.policies import policy_named

    _, env = envs
    env.reset(seed=5)
    action = policy_named("corrected:robust_force_closure")(env, None, np.random.default_rng(0))
    k = int(np.argmax(action[: env.config.top_k]))
    np.testing.assert_allclose(
        action[env.config.top_k :], np.clip(env.camera_residuals[k], -1, 1), atol=1e-6
    )
    # aimed where the camera sees it: the executed tip pose is the seen object's tip pose
    T_aimed = env._slots[k] @ env._residual_transform(np.asarray(action[env.config.top_k :], float))
    T_wanted = env._seen.T_world_obj @ env.offered[k]["T_obj_tip"]
    if np.all(np.abs(env.camera_residuals[k]) <= 1):
        np.testing.assert_allclose(T_aimed, T_wanted, atol=1e-6)


def test_corrected_needs_the_cue(envs: tuple) -> None:  # type: ignore[type-arg]
    from agents.policies import policy_named
    from sawyer_grasp_common.errors import InputError

    plain, _ = envs
    plain.reset(seed=0)
    with pytest.raises(InputError, match="pose cue"):
        policy_named("corrected:gravity")(plain, None, np.random.default_rng(0))
    with pytest.raises(InputError, match="camera_residuals needs"):
        _ = plain.camera_residuals
