"""The slot model: the success model's P(success) of each offered slot in the observation,
computed independently here from the model's own inputs, and the episodes it leaves alone."""

from __future__ import annotations

import numpy as np
import pytest

from analytic_planner.learned import load_model, model_inputs
from analytic_planner.pad_geometry import pad_geometry
from sawyer_grasp_common.errors import InputError
from sawyer_grasp_env.config import EnvConfig
from sawyer_grasp_env.env import SawyerGraspEnv

pytestmark = pytest.mark.slow
TOP_K = 72  # more slots than the nozzle fills (49 and 64 here), so that empty slots are seen too


@pytest.fixture(scope="module")
def envs():  # type: ignore[no-untyped-def]
    plain = SawyerGraspEnv(EnvConfig(objects="bundled", top_k=TOP_K))
    rated = SawyerGraspEnv(EnvConfig(objects="bundled", top_k=TOP_K, slot_model="shipped"))
    yield plain, rated
    plain.close()
    rated.close()


def _expected(env: SawyerGraspEnv) -> np.ndarray:
    """The shipped model's P(success) of each offered slot, from the candidate's features and
    what the pads meet with the object's believed orientation."""
    model = load_model("shipped")
    offered = env.offered
    T_obj_tip = np.array([o["T_obj_tip"] for o in offered])
    geometry = pad_geometry(
        env.simulator.mesh, T_obj_tip, env._T_believed[:3, :3], env.config.sim.gripper
    )
    features = np.array([o["features"] for o in offered])
    return model.predict(model_inputs(features, env.simulator.mesh.extents, geometry))


@pytest.mark.parametrize("seed", [1, 6])  # the nozzle; in 6 on its side (geometry knows up)
def test_each_slot_carries_the_models_success_probability(envs, seed: int) -> None:  # type: ignore[no-untyped-def]
    plain, rated = envs
    a, _ = plain.reset(seed=seed)
    b, _ = rated.reset(seed=seed)
    assert rated.observation_space.shape == (len(a) + TOP_K,)
    assert rated.observation_space.contains(b)
    np.testing.assert_array_equal(a, b[: len(a)])  # the rest of the observation as without it
    n = len(rated.offered)
    assert 0 < n < TOP_K
    p = _expected(rated)
    np.testing.assert_allclose(b[len(a) : len(a) + n], p, atol=1e-6)
    np.testing.assert_allclose(rated.slot_success, p, atol=1e-12)
    assert np.all(b[len(a) + n :] == 0.0)  # empty slots
    assert np.ptp(p) > 0.01  # the numbers tell the slots apart


def test_the_predictor_policy_takes_the_slot_with_the_highest_probability(envs) -> None:  # type: ignore[no-untyped-def]
    from agents.policies import policy_named

    _, rated = envs
    for seed in (1, 2):
        rated.reset(seed=seed)
        action = policy_named("predictor:shipped")(rated, None, np.random.default_rng(0))
        assert int(np.argmax(action[:TOP_K])) == int(np.argmax(rated.slot_success))


def test_a_missing_model_file_is_refused_by_name(tmp_path) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(InputError, match="no such model file"):
        SawyerGraspEnv(EnvConfig(objects="bundled", slot_model=str(tmp_path / "none.npz")))
