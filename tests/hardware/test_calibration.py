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


NO_OFFSET = TagOffset("x", 0, np.eye(4))


def _at(x: float, angle: float = 0.0) -> np.ndarray:
    return _pose(np.array([0.0, 0.0, angle]), np.array([0.5 + x, 0.0, 0.0]))


def test_exactly_the_minimum_number_of_readings_is_enough() -> None:
    assert calibrate([_at(0.0)] * 3, NO_OFFSET).used == 3
    with pytest.raises(ValueError) as few:
        calibrate([_at(0.0)] * 2, NO_OFFSET)
    assert str(few.value) == "need at least 3 tag readings, got 2"


def test_a_reading_exactly_at_the_translation_limit_is_kept() -> None:
    """Limit 2^-7 m from the median (exact in binary): at it kept, 2^-12 m beyond dropped."""
    limit = 2.0**-7
    kept = calibrate([_at(0.0)] * 4 + [_at(limit)], NO_OFFSET, max_translation=limit)
    assert (kept.used, kept.rejected) == (5, 0)
    dropped = calibrate([_at(0.0)] * 4 + [_at(limit + 2.0**-12)], NO_OFFSET, max_translation=limit)
    assert (dropped.used, dropped.rejected) == (4, 1)


def test_a_reading_turned_past_the_angle_limit_is_dropped() -> None:
    limit = np.radians(5.0)
    near = calibrate([_at(0.0)] * 4 + [_at(0.0, 0.999 * limit)], NO_OFFSET)
    assert near.rejected == 0
    far = calibrate([_at(0.0)] * 4 + [_at(0.0, 1.3 * limit)], NO_OFFSET)
    assert (far.used, far.rejected) == (4, 1)


def test_the_spread_is_the_largest_distance_from_the_mean() -> None:
    """Readings at -3, -1, +1, +3 mm along x: the mean is the middle, the spread 3 mm."""
    out = calibrate([_at(d) for d in (-0.003, -0.001, 0.001, 0.003)], NO_OFFSET)
    np.testing.assert_allclose(out.T_base_obj[:3, 3], [0.5, 0.0, 0.0], atol=1e-15)
    assert out.spread == pytest.approx(0.003, abs=1e-15)
    assert out.to_json() == {
        "T_base_obj": out.T_base_obj.tolist(),
        "used": 4,
        "rejected": 0,
        "spread": out.spread,
    }


def test_disagreeing_readings_are_refused_saying_the_limits() -> None:
    readings = [_at(0.1), _at(0.1), _at(0.0), _at(0.3), _at(0.5)]  # median 0.1
    with pytest.raises(ValueError) as refused:
        calibrate(readings, NO_OFFSET, max_translation=0.0125, max_angle=np.radians(6.0))
    assert str(refused.value) == (
        "only 2 of 5 tag readings agree (within 12 mm and 6 degrees); need 3: is the tag steady "
        "and in view?"
    )
    with pytest.raises(ValueError, match="tag reading"):
        calibrate([np.eye(4) * 2] * 3, NO_OFFSET)  # not a rigid transform


def test_a_pose_is_four_by_four_from_a_finite_position_and_quaternion() -> None:
    c = np.sqrt(0.5)
    T = pose_matrix([0.1, 0.2, 0.3], [0.0, 0.0, c, c])  # 90 degrees about z
    assert T.shape == (4, 4)
    np.testing.assert_allclose(T[:3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)
    np.testing.assert_allclose(T[3], [0, 0, 0, 1])
    for position, quaternion in (([0, 0, float("nan")], [0, 0, 0, 1]), ([0, 0, 0], [0, 0, 1])):
        with pytest.raises(ValueError, match=r"expected a position \(3\) and a quaternion \(4\)"):
            pose_matrix(position, quaternion)


def _tag_file(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "tag.yaml"
    path.write_text(text)
    return path


BODY = "object: pawn\ntranslation: [0, 0, 0]\nrotation_xyzw: [0, 0, 0, 1]\n"


@pytest.mark.parametrize("slot", [2, 3, 4])
def test_tag_zero_and_every_finger_slot_are_accepted(tmp_path: Path, slot: int) -> None:
    tag = load_tag_offset(_tag_file(tmp_path, f"{BODY}tag_id: 0\nfinger_slot: {slot}\n"))
    assert (tag.tag_id, tag.finger_slot) == (0, slot)


@pytest.mark.parametrize(
    ("text", "said"),
    [
        (BODY + "tag_id: -1\n", "tag_id must be a whole number >= 0, got -1"),
        (BODY + "tag_id: 2.5\n", "tag_id must be a whole number >= 0, got 2.5"),
        (BODY + "tag_id: 1\nfinger_slot: 5\n", "finger_slot must be 2, 3 or 4, got 5"),
        (
            "- just\n- a list\n",
            "expected a mapping with object, tag_id, translation, rotation_xyzw",
        ),
        ("object: [unclosed\n", "not YAML ("),
    ],
)
def test_a_bad_tag_file_is_refused_saying_what_is_wrong(
    tmp_path: Path, text: str, said: str
) -> None:
    path = _tag_file(tmp_path, text)
    with pytest.raises(ValueError) as refused:
        load_tag_offset(path)
    assert str(refused.value).startswith(f"{path}: {said}")
    with pytest.raises(ValueError) as missing:
        load_tag_offset(tmp_path / "nowhere.yaml")
    assert str(missing.value) == f"tag offset file not found: {tmp_path / 'nowhere.yaml'}"
