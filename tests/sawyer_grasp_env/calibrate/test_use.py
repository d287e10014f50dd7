"""Using a fit: ``simulate --params``, ``gym.make(..., sim_params=PATH)`` and ``report``'s
cache all see the fitted physics."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sawyer_grasp_cli import main
from sawyer_grasp_env.calibrate.design import CalibrationObject
from sawyer_grasp_env.calibrate.params import SimParams, save_sim_params
from sawyer_grasp_env.calibrate.synthetic import course_file


def _fit(tmp_path: Path, **values: float) -> Path:
    path = tmp_path / "sim-params.yaml"
    intervals = {k: (0.8 * v, 1.25 * v) for k, v in values.items()}
    save_sim_params(SimParams(values, intervals, ("pad_patch_radius",)), path)
    return path


def test_simulate_runs_with_the_fitted_physics(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A centred top-down grasp of the 5 cm cube lifts it at the default friction 0.5; with a
    fitted friction of 0.04 (2 x 0.04 x 20 N = 1.6 N of friction against 2.5 N of weight) it
    drops it; a flag for a fitted parameter beside --params is refused."""
    T = np.eye(4)
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    one = np.ones(1, dtype=int)
    cube = CalibrationObject("cube", 1.0, "cube", T[None], np.array([0.05]), one, one)
    contacts = np.array([[[0.0, -0.025, 0.0], [0.0, 0.025, 0.0]]])
    course_file(cube, tmp_path / "cube.npz", contacts)
    run = [
        "simulate",
        "--object",
        "cube",
        "--grasps",
        str(tmp_path / "cube.npz"),
        "--no-place",
        "--json",
    ]
    assert main(run) == 0
    assert json.loads(capsys.readouterr().out)[0]["lift_success_rate"] == 1.0
    fit = _fit(tmp_path, friction=0.04)
    assert main([*run, "--params", str(fit)]) == 0
    out = capsys.readouterr()
    assert json.loads(out.out)[0]["lift_success_rate"] == 0.0
    assert "pad_patch_radius not identified by the fit: left at the defaults" in out.err
    assert main([*run, "--params", str(fit), "--mu", "0.4"]) != 0
    assert "give --mu or --params (which fits friction), not both" in capsys.readouterr().err


def test_the_environment_runs_with_the_fit(tmp_path: Path) -> None:
    """Physics at the fitted values, randomization over the fitted intervals, the belief's
    error the fitted tag noise; what was not fitted as before."""
    import gymnasium as gym

    import sawyer_grasp_env  # noqa: F401
    from sawyer_grasp_env.config import EnvConfig

    fit = _fit(tmp_path, friction=0.35, grip_force=16.0, pose_noise=0.008)
    env = gym.make("SawyerGrasp-v0", sim_params=str(fit))
    cfg = env.unwrapped.config  # type: ignore[attr-defined]
    env.close()
    default = EnvConfig()
    assert cfg.sim.contact.friction == 0.35 and cfg.sim.grip_force == 16.0
    assert cfg.friction_range == pytest.approx((0.28, 0.4375))
    assert cfg.grip_force_range == pytest.approx((12.8, 20.0))
    assert cfg.pose_noise == 0.008 and cfg.yaw_noise == default.yaw_noise
    assert cfg.mass_range == default.mass_range
    assert cfg.sim.physics == default.sim.physics
    assert cfg.calibrated() == cfg  # applying it again changes nothing


def test_the_reports_cache_follows_the_fits_content(tmp_path: Path) -> None:
    from sawyer_grasp_env.report import ReportConfig

    fit = _fit(tmp_path, friction=0.35)
    config = ReportConfig(sim_params=str(fit))
    before = config.key("x")
    assert before != ReportConfig().key("x")
    _fit(tmp_path, friction=0.3)  # the same path, another fit
    assert config.key("x") != before
