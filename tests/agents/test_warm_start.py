"""Behaviour cloning of the success model's choice into an SB3 policy."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from analytic_planner.learned import MODEL_FEATURES, SuccessModel, save_model

pytestmark = pytest.mark.slow


def _widest_first(path: Path) -> str:
    """A model whose P(success) grows with the width feature: its choice is the widest
    offered candidate, which is rarely the env's top slot."""
    f = len(MODEL_FEATURES)
    w = np.zeros((f, 1))
    w[MODEL_FEATURES.index("width"), 0] = 20.0
    save_model(SuccessModel([w], [np.zeros(1)], np.zeros(f), np.ones(f)), path)
    return str(path)


@pytest.mark.parametrize(("algo", "mode"), [("maskable_ppo", "select"), ("ppo", "select_residual")])
def test_cloning_reproduces_the_models_choice(tmp_path: Path, algo: str, mode: str) -> None:
    from agents.algorithms import algorithm as _algorithm
    from agents.warm_start import agreement, clone, collect
    from sawyer_grasp_env.config import EnvConfig
    from sawyer_grasp_env.env import SawyerGraspEnv

    demos = collect("bundled", mode, _widest_first(tmp_path / "m.npz"), 40, seed=5)
    assert len(demos.choice) == 40
    assert (demos.choice != 0).mean() > 0.3  # not what the top-1 baseline would pick anyway
    env = SawyerGraspEnv(EnvConfig(objects="bundled", action_mode=mode))  # type: ignore[arg-type]
    model = _algorithm(algo)("MlpPolicy", env, seed=0, n_steps=64, batch_size=32)
    before = agreement(model, demos)
    after = clone(model, demos)
    env.close()
    assert after >= 0.9 > before


def test_cloning_the_camera_corrected_residual() -> None:
    """The corrected teacher's residuals are the env's camera residuals of the top slot; after
    cloning, the policy's residual misses them by far less than the untrained policy's."""
    from agents.algorithms import algorithm as _algorithm
    from agents.warm_start import clone, collect, residual_error
    from sawyer_grasp_env.config import EnvConfig
    from sawyer_grasp_env.env import SawyerGraspEnv

    teacher = "corrected:robust_force_closure"
    demos = collect("bundled", "residual", teacher, 30, seed=5, pose_cue="camera")
    assert np.isnan(demos.value).all() and (demos.choice == 0).all()
    assert np.abs(demos.actions).max() > 0.05  # the calibration error asks for a correction
    env = SawyerGraspEnv(EnvConfig(objects="bundled", action_mode="residual", pose_cue="camera"))
    model = _algorithm("ppo")("MlpPolicy", env, seed=0, n_steps=64, batch_size=32)
    obs, _ = env.reset(seed=5)
    np.testing.assert_allclose(demos.obs[0], obs)
    np.testing.assert_allclose(demos.actions[0], np.clip(env.camera_residuals[0], -1, 1), atol=1e-6)
    before = residual_error(model, demos)
    clone(model, demos, epochs=400)
    env.close()
    assert residual_error(model, demos) < 0.3 * before
