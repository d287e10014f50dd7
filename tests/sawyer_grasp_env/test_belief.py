"""The one calibration-error model of the env and the simulator."""

from __future__ import annotations

import numpy as np
import pytest

from sawyer_grasp_common.errors import InputError
from sawyer_grasp_env.belief import CalibrationError, draw_error, offset_pose


def test_a_turn_is_about_the_objects_origin_and_the_shift_along_the_table() -> None:
    T = np.eye(4)
    T[:3, 3] = (0.6, 0.1, -0.1)
    out = offset_pose(T, CalibrationError(0.002, -0.003, 0.1))
    np.testing.assert_allclose(out[:3, 3], (0.602, 0.097, -0.1))
    assert out[2, 2] == pytest.approx(1.0)
    assert np.arctan2(out[1, 0], out[0, 0]) == pytest.approx(0.1)


def test_draws_skip_the_terms_that_are_off() -> None:
    assert draw_error(None, 0.0, 0.0) == CalibrationError()
    with pytest.raises(InputError, match="pose noise is on"):
        draw_error(None, 0.01, 0.0)
    yaw_only = draw_error(np.random.default_rng(1), 0.0, 0.05)
    assert yaw_only.dx == yaw_only.dy == 0.0
    assert yaw_only.dyaw == np.random.default_rng(1).normal(0.0, 0.05)


def test_the_env_believes_the_truth_without_noise() -> None:
    from sawyer_grasp_env.config import EnvConfig
    from sawyer_grasp_env.env import SawyerGraspEnv

    env = SawyerGraspEnv(EnvConfig(objects="bundled", pose_noise=0.0, yaw_noise=0.0))
    env.reset(seed=2)
    np.testing.assert_array_equal(env._T_believed, env.true_object_pose)
    env.close()
