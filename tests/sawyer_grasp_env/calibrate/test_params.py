"""sim-params.yaml: written and read back, applied to the simulator's config, bad files
refused in one line."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from sawyer_grasp_common.errors import InputError
from sawyer_grasp_env.calibrate.params import (
    NAMES,
    Parameter,
    ParameterSpace,
    SimParams,
    load_sim_params,
    save_sim_params,
)
from sawyer_grasp_env.sim import SimConfig

FITTED = SimParams(
    {"friction": 0.35, "pose_noise": 0.008, "grip_force": 14.0},
    {"friction": (0.3, 0.42), "pose_noise": (0.005, 0.011), "grip_force": (10.0, 19.0)},
    ("object_mass",),
)


def test_a_fit_is_written_read_back_and_applied(tmp_path: Path) -> None:
    path = tmp_path / "sim-params.yaml"
    save_sim_params(FITTED, path)
    back = load_sim_params(path)
    assert back.values == FITTED.values and back.intervals == FITTED.intervals
    assert back.not_identified == ("object_mass",)
    cfg = back.apply(SimConfig())
    assert cfg.contact.friction == 0.35 and cfg.pose_noise == 0.008 and cfg.grip_force == 14.0
    default = SimConfig()
    assert cfg.object_mass == default.object_mass  # not identified: left at the default
    assert cfg.contact.pad_patch_radius == default.contact.pad_patch_radius
    assert cfg.yaw_noise == default.yaw_noise


@pytest.mark.parametrize(
    ("text", "said"),
    [
        ("schema: other\n", "not a sawyer-grasp simulator parameter file"),
        ("schema: sawyer-grasp/sim-params\nversion: 9\nvalues: {}\n", "version 9"),
        (
            "schema: sawyer-grasp/sim-params\nversion: 1\nvalues: {friction: -1}\n",
            "friction must be a finite number >= 0",
        ),
        (
            "schema: sawyer-grasp/sim-params\nversion: 1\nvalues: {stiffness: 1}\n",
            "unknown simulator parameter 'stiffness'",
        ),
        (
            "schema: sawyer-grasp/sim-params\nversion: 1\nvalues: {friction: 0.5}\n"
            "intervals_95: {friction: [0.1, 0.2]}\n",
            r"its interval \[0.1, 0.2\] must hold its value",
        ),
        ("[unclosed", "not a YAML file"),
    ],
)
def test_bad_files_are_one_clear_error(tmp_path: Path, text: str, said: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(InputError, match=said):
        load_sim_params(path)
    with pytest.raises(InputError, match="simulator parameters not found"):
        load_sim_params(tmp_path / "missing.yaml")


def test_the_parameter_space() -> None:
    space = ParameterSpace(fit=("pose_noise", "friction"))
    assert [p.name for p in space.varied] == ["pose_noise", "friction"]
    values = space.values(space.centre)
    assert values["friction"] == 0.5 and values["grip_force"] == 20.0
    assert values["yaw_noise"] == pytest.approx(math.radians(2.0))
    assert space.log_prior(space.centre) == 0.0
    assert space.log_prior([0.003, 0.5 * math.e**0.5]) == pytest.approx(-0.5)  # one sd
    u = space.theta_to_unit(space.unit_to_theta([[0.25, 0.75]]))
    assert u[0].tolist() == pytest.approx([0.25, 0.75])
    assert set(NAMES) == {p.name for p in ParameterSpace().parameters}
    with pytest.raises(InputError, match="distinct names among friction"):
        ParameterSpace(fit=("friction", "friction"))
    with pytest.raises(InputError, match="the prior's median 2 is outside its bounds"):
        Parameter("friction", 0.1, 1.5, 2, 0.5, "")
