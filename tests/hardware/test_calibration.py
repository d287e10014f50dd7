"""AR-tag calibration: transforms composed and inverted, rotations averaged, outliers dropped."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from hardware.calibration import (
    TagOffset,
    average_rotations,
    calibrate,
    load_tag_offset,
    pose_matrix,
)

rotvecs = st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3).map(np.asarray)
offsets = st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3).map(np.asarray)


def _pose(rotvec: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    T[:3, 3] = t
    return T


@given(a=rotvecs, ta=offsets, b=rotvecs, tb=offsets)
def test_exact_readings_give_the_composed_pose(
    a: np.ndarray, ta: np.ndarray, b: np.ndarray, tb: np.ndarray
) -> None:
    """Identical readings of T_base_tag with T_tag_obj give T_base_obj = T_base_tag T_tag_obj,
    and inverting recovers the tag: T_base_obj inv(T_tag_obj) = T_base_tag."""
    T_base_tag, T_tag_obj = _pose(a, ta), _pose(b, tb)
    cal = calibrate([T_base_tag] * 4, TagOffset("x", 0, T_tag_obj))
    np.testing.assert_allclose(cal.T_base_obj, T_base_tag @ T_tag_obj, atol=1e-9)
    np.testing.assert_allclose(cal.T_base_obj @ np.linalg.inv(T_tag_obj), T_base_tag, atol=1e-9)
    assert cal.used == 4 and cal.rejected == 0


@given(axis=rotvecs, angle=st.floats(0.0, 0.5), base=rotvecs)
def test_the_rotation_average_is_symmetric_and_sign_blind(
    axis: np.ndarray, angle: float, base: np.ndarray
) -> None:
    """Two rotations +-angle about an axis from R0 average to R0, whatever the quaternion signs."""
    n = axis / max(np.linalg.norm(axis), 1e-9)
    R0 = Rotation.from_rotvec(base)
    plus, minus = R0 * Rotation.from_rotvec(angle * n), R0 * Rotation.from_rotvec(-angle * n)
    q = np.stack([plus.as_quat(), -minus.as_quat()])  # the same rotations, opposite signs
    mean = average_rotations(Rotation.from_quat(q).as_matrix())
    assert (Rotation.from_matrix(mean) * R0.inv()).magnitude() < 1e-6


def test_an_outlier_reading_is_dropped_and_the_rest_averaged() -> None:
    rng = np.random.default_rng(4)
    truth = _pose(np.array([0.1, -0.2, 1.5]), np.array([0.65, 0.02, -0.1]))
    readings = []
    for _ in range(8):
        noise = _pose(rng.normal(0, np.radians(0.5), 3), rng.normal(0, 0.001, 3))
        readings.append(truth @ noise)
    readings.append(truth @ _pose(np.zeros(3), np.array([0.05, 0, 0])))  # a 5 cm glitch
    readings.append(truth @ _pose(np.array([0, 0, np.radians(30)]), np.zeros(3)))  # flipped
    cal = calibrate(readings, TagOffset("x", 0, np.eye(4)))
    assert cal.used == 8 and cal.rejected == 2
    assert np.linalg.norm(cal.T_base_obj[:3, 3] - truth[:3, 3]) < 0.002
    err = Rotation.from_matrix(cal.T_base_obj[:3, :3] @ truth[:3, :3].T).magnitude()
    assert err < np.radians(0.5)


def test_too_few_agreeing_readings_are_an_error() -> None:
    T = np.eye(4)
    far = _pose(np.zeros(3), np.array([0.2, 0, 0]))
    with pytest.raises(ValueError, match=r"only \d of 4 tag readings agree"):
        calibrate([T, T, far, far @ far], TagOffset("x", 0, np.eye(4)))
    with pytest.raises(ValueError, match="need at least 3 tag readings"):
        calibrate([T], TagOffset("x", 0, np.eye(4)))


def test_tag_offset_files(tmp_path: Path) -> None:
    good = tmp_path / "pawn.yaml"
    good.write_text(
        "object: pawn\ntag_id: 3\ntranslation: [0, 0, -0.03]\nrotation_xyzw: [0, 0, 0, 1]\n"
    )
    off = load_tag_offset(good)
    assert off.object_name == "pawn" and off.tag_id == 3
    np.testing.assert_allclose(off.T_tag_obj[:3, 3], [0, 0, -0.03])
    bad = tmp_path / "bad.yaml"
    bad.write_text("object: pawn\ntag_id: 3\ntranslation: [0, 0]\nrotation_xyzw: [0, 0, 0, 1]\n")
    with pytest.raises(ValueError, match="expected a position"):
        load_tag_offset(bad)
    bad.write_text("object: pawn\ntranslation: [0, 0, 0]\n")
    with pytest.raises(ValueError, match="missing tag_id, rotation_xyzw"):
        load_tag_offset(bad)
    with pytest.raises(ValueError, match="unit length"):
        pose_matrix([0, 0, 0], [0, 0, 0, 2])


def test_the_robots_finger_slot_must_match_the_plans(tmp_path: Path) -> None:
    from hardware.calibration import check_finger_slot, load_tag_offset

    path = tmp_path / "tag.yaml"
    base = "object: cube\ntag_id: 3\ntranslation: [0, 0, 0]\nrotation_xyzw: [0, 0, 0, 1]\n"
    path.write_text(base + "finger_slot: 2\n")
    tag = load_tag_offset(path)
    assert tag.finger_slot == 2
    check_finger_slot(tag, 2, str(path))
    with pytest.raises(ValueError, match=r"plan is for finger slot 3 .* re-plan with --slot 2"):
        check_finger_slot(tag, 3, str(path))
    path.write_text(base)
    with pytest.raises(ValueError, match="say which slot the fingers are mounted in"):
        check_finger_slot(load_tag_offset(path), 3, str(path))
    path.write_text(base + "finger_slot: 5\n")
    with pytest.raises(ValueError, match="finger_slot must be 2, 3 or 4"):
        load_tag_offset(path)
