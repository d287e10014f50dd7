"""The place judge shared by the simulator and the real robot's replay, at its edges: a
placement exactly at the tilt tolerance, a rest height just inside and just outside its band."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot_core.outcome import judge_upright, tilt


def _tilted(angle: float, z: float = 0.0) -> np.ndarray:
    T = np.eye(4)
    c, s = math.cos(angle), math.sin(angle)
    T[:3, :3] = [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
    T[2, 3] = z
    return T


def test_upright_up_to_the_tilt_tolerance_inclusive() -> None:
    tol = 0.25
    exact = _tilted(0.0)
    exact[:3, 2] = (0.0, -math.sin(tol), math.cos(tol))
    at = math.acos(float(np.clip(exact[:3, 2] @ np.eye(3)[2], -1, 1)))
    assert judge_upright(np.eye(4), exact, at, 0.01)
    assert not judge_upright(np.eye(4), exact, math.nextafter(at, 0.0), 0.01)
    assert not judge_upright(np.eye(4), _tilted(math.pi), 3.0, 0.01)  # upside down


def test_upright_needs_the_rest_height_strictly_inside_its_band() -> None:
    band = 0.015625
    assert judge_upright(np.eye(4), _tilted(0.0, band / 2), 0.1, band)
    assert judge_upright(np.eye(4), _tilted(0.0, -band / 2), 0.1, band)
    assert not judge_upright(np.eye(4), _tilted(0.0, band), 0.1, band)
    assert not judge_upright(np.eye(4), _tilted(0.0, -band), 0.1, band)


def test_a_z_axis_whose_dot_product_rounds_past_one_is_judged() -> None:
    """A unit z axis along (1, 1, 1): z.z is 1 + 2e-16 in floating point, and against its
    opposite -1 - 2e-16; acos would fail on either without the clip."""
    T, flipped = np.eye(4), np.eye(4)
    z = np.ones(3) / math.sqrt(3.0)
    assert float(z @ z) > 1.0 and float(-z @ z) < -1.0
    T[:3, 2], flipped[:3, 2] = z, -z
    assert judge_upright(T, T, 0.0, 0.01)
    assert not judge_upright(T, flipped, 3.0, 0.01)


@pytest.mark.parametrize("start_z", [0.0, 0.3])
def test_the_rest_band_is_about_the_start_height(start_z: float) -> None:
    assert judge_upright(_tilted(0.0, start_z), _tilted(0.0, start_z + 0.004), 0.1, 0.005)
    assert not judge_upright(_tilted(0.0, start_z), _tilted(0.0, start_z + 0.006), 0.1, 0.005)


def test_the_tilt_is_the_angle_between_the_z_axes_whatever_the_yaw() -> None:
    yawed = np.eye(4)
    yawed[:3, :3] = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]  # 90 degrees of yaw
    assert tilt(np.eye(4), yawed) == 0.0
    assert tilt(np.eye(3), _tilted(0.3)[:3, :3]) == pytest.approx(0.3, abs=1e-12)
    assert tilt(_tilted(0.3), _tilted(-0.2)) == pytest.approx(0.5, abs=1e-12)
