"""The geometry the pads meet: golden values worked out by hand on boxes, cylinders and steps."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from analytic_planner.gripper import GripperSpec
from analytic_planner.pad_geometry import GEOMETRY_NAMES, PadProbe, pad_geometry
from sawyer_grasp_common.errors import InputError


def tip(p: tuple[float, float, float], closing: np.ndarray, approach: np.ndarray) -> np.ndarray:
    """(4, 4) tip pose with the given origin, closing (y) and approach (z) axes."""
    y, z = np.asarray(closing, float), np.asarray(approach, float)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([np.cross(y, z), y, z])
    T[:3, 3] = p
    return T


def features(mesh: trimesh.Trimesh, T: np.ndarray, R: np.ndarray | None = None) -> dict[str, float]:
    f = pad_geometry(mesh, T[None], np.eye(3) if R is None else R)[0]
    return dict(zip(GEOMETRY_NAMES, f.tolist(), strict=True))


def test_a_slab_square_on_fills_both_pads_flat() -> None:
    """A 10 x 4 x 10 cm slab closed on across its 4 cm: both pads lie wholly on its faces."""
    slab = trimesh.creation.box((0.10, 0.04, 0.10))
    f = features(slab, tip((0, 0, 0), np.array([0, 1, 0]), np.array([0, 0, -1])))
    for name in ("pad_cover_min", "pad_cover_max", "pad_patch_min", "pad_patch_max"):
        assert f[name] == pytest.approx(1.0)
    assert f["pad_normal_spread"] == pytest.approx(0.0, abs=1e-9)
    assert f["pad_tilt"] == pytest.approx(0.0, abs=1e-6)
    assert f["pad_relief"] == pytest.approx(0.0, abs=1e-9)
    # the whole pad is pressed: its centre, 15 mm behind the tip origin, is the patch's
    assert f["touch_along_min"] == pytest.approx(0.0, abs=1e-9)
    assert f["width_palmward_2"] == pytest.approx(0.0, abs=1e-9)
    assert f["width_beyond_tip"] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("degrees", [5.0, 15.0, 30.0])
def test_a_tilted_closing_axis_is_seen_as_tilt_and_relief(degrees: float) -> None:
    """The closing axis turned by theta about the approach: each face's normal is theta from
    it, and across the 16 mm pad the face recedes by 16 mm tan(theta) (a uniform spread over
    the 5 columns of the grid: standard deviation sqrt(2) * 3.2 mm * tan(theta))."""
    slab = trimesh.creation.box((0.10, 0.04, 0.10))
    a = np.radians(degrees)
    f = features(slab, tip((0, 0, 0), np.array([np.sin(a), np.cos(a), 0]), np.array([0, 0, -1])))
    assert f["pad_tilt"] == pytest.approx(degrees / 90.0, rel=1e-6)
    relief = np.sqrt(2.0) * 0.0032 * np.tan(a)
    assert f["pad_relief"] * PadProbe().relief_scale == pytest.approx(relief, rel=1e-6)
    # pressed: the columns within 1 mm of the first touch
    assert f["pad_patch_max"] < 1.0 and f["pad_cover_min"] == pytest.approx(1.0)


def test_a_cylinder_turns_under_the_pad() -> None:
    """Across a 2 cm radius cylinder's axis, the pad's columns meet the surface at
    x = -6.4 ... 6.4 mm: depths r - sqrt(r^2 - x^2) (0 to 1.04 mm) and normals turning by up
    to asin(6.4 / 20); along the axis the surface is straight."""
    cylinder = trimesh.creation.cylinder(radius=0.02, height=0.12, sections=256)
    # its axis is z: approached along the axis and closed along y, the pad's x (y x z) runs
    # around the cylinder and its z along the axis
    T = tip((0, 0, 0), np.array([0, 1, 0]), np.array([0, 0, 1]))
    f = features(cylinder, T)
    x = (np.arange(5) + 0.5) / 5 * 0.016 - 0.008
    depth = 0.02 - np.sqrt(0.02**2 - x**2)
    assert f["pad_cover_min"] == pytest.approx(1.0)
    assert f["pad_patch_min"] == pytest.approx(np.mean(depth <= 0.001), abs=1e-9)
    assert f["pad_relief"] * PadProbe().relief_scale == pytest.approx(np.std(depth), rel=0.02)
    assert f["pad_normal_spread"] > 0.0


def test_height_lever_and_offset_of_the_centre_of_mass() -> None:
    """A 4 cm cube on the table, closed on across x from above at 1 cm up and 1.5 cm off the
    centre along y: 3 cm above the lowest point; gravity's lever about the closing line (x)
    is the 1.5 cm horizontal offset; the centre of mass is 1.8 cm from the line."""
    cube = trimesh.creation.box((0.04, 0.04, 0.04))
    T = tip((0, 0.015, 0.01), np.array([1, 0, 0]), np.array([0, 0, -1]))
    f = features(cube, T)
    scale = PadProbe().length_scale
    assert f["height"] * scale == pytest.approx(0.03)
    assert f["com_lever"] * scale == pytest.approx(0.015)
    assert f["com_offset"] * scale == pytest.approx(np.hypot(0.015, 0.01))
    # the same cube turned on its side, its y up: the tip origin is 1.5 + 2 cm up
    R_world_obj = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # object y -> world z
    g = features(cube, T, R_world_obj)
    assert g["height"] * scale == pytest.approx(0.035)


def test_the_width_profile_along_the_approach() -> None:
    """A 6 cm block under a 4 cm one, grasped from above 1.5 cm into the narrow block: 1 and 2
    cm toward the palm the width is the narrow block's, except where the narrow block ends;
    1 cm beyond the fingertips it is the wide block's (6/4 - 1 = 0.5); above the top, nothing."""
    narrow = trimesh.creation.box((0.04, 0.04, 0.03))
    narrow.apply_translation((0, 0, 0.015))
    wide = trimesh.creation.box((0.06, 0.06, 0.02))
    wide.apply_translation((0, 0, -0.01))
    step = trimesh.boolean.union([narrow, wide], engine="manifold")
    T = tip((0, 0, 0.008), np.array([1, 0, 0]), np.array([0, 0, -1]))
    f = features(step, T)
    assert f["width_palmward_1"] == pytest.approx(0.0, abs=1e-9)  # z = 1.8 cm: narrow
    assert f["width_palmward_2"] == pytest.approx(0.0, abs=1e-9)  # z = 2.8 cm: narrow
    assert f["width_beyond_tip"] == pytest.approx(0.5)  # z = -0.2 cm: the wide block
    high = tip((0, 0, 0.022), np.array([1, 0, 0]), np.array([0, 0, -1]))
    assert features(step, high)["width_palmward_1"] == pytest.approx(-1.0)  # z = 3.2 cm: air


def test_the_two_pads_are_interchangeable() -> None:
    """Turning the tip half a turn about its approach swaps the pads: the same features."""
    rng = np.random.default_rng(3)
    mesh = trimesh.creation.icosphere(subdivisions=3, radius=0.03)
    mesh.vertices *= [1.0, 0.7, 1.3]
    for _ in range(5):
        z = rng.normal(size=3)
        z /= np.linalg.norm(z)
        y = np.cross(z, rng.normal(size=3))
        y /= np.linalg.norm(y)
        p = rng.normal(scale=0.005, size=3)
        a, b = features(mesh, tip(p, y, z)), features(mesh, tip(p, -y, z))
        assert list(a.values()) == pytest.approx(list(b.values()), abs=1e-9)


def test_a_pad_already_inside_the_object_counts_as_touching_at_once() -> None:
    """A block wider than the open gripper: the rays start inside it (depth 0), so the pads
    are covered and pressed everywhere, and the width is at least the open gap."""
    block = trimesh.creation.box((0.20, 0.20, 0.20))
    f = features(block, tip((0, 0, 0), np.array([0, 1, 0]), np.array([0, 0, -1])))
    assert f["pad_cover_min"] == pytest.approx(1.0) and f["pad_patch_min"] == pytest.approx(1.0)
    assert GripperSpec().max_opening < 0.20


def test_bad_poses_are_refused() -> None:
    cube = trimesh.creation.box((0.04, 0.04, 0.04))
    with pytest.raises(InputError, match=r"T_obj_tip must be finite \(n, 4, 4\) poses"):
        pad_geometry(cube, np.eye(4), np.eye(3))
    with pytest.raises(InputError, match="at least 2 x 2 rays"):
        PadProbe(across=1)


def test_each_grasp_may_have_its_own_resting_pose() -> None:
    """(n, 3, 3) orientations give each grasp the features of its own, one at a time."""
    rng = np.random.default_rng(5)
    from scipy.spatial.transform import Rotation

    mesh = trimesh.creation.box((0.05, 0.04, 0.03))
    T = np.stack(
        [tip((0, 0, 0.005 * k), np.array([0, 1, 0]), np.array([0, 0, -1])) for k in range(3)]
    )
    R = Rotation.random(3, random_state=rng).as_matrix()
    together = pad_geometry(mesh, T, R)
    alone = np.concatenate([pad_geometry(mesh, T[k : k + 1], R[k]) for k in range(3)])
    assert np.allclose(together, alone)
    assert not np.allclose(together[:, 9], pad_geometry(mesh, T, np.eye(3))[:, 9])
    with pytest.raises(InputError, match=r"R_world_obj must be \(3, 3\) or \(3, 3, 3\)"):
        pad_geometry(mesh, T, R[:2])
