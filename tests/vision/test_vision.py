"""Perception from depth images: exact answers on synthetic scenes, invariance, graceful noise,
and one clear error for each kind of bad image."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st

from sawyer_grasp_common.errors import InputError
from vision.box import fit_box
from vision.depth import Intrinsics, backproject, look_at
from vision.pipeline import perceive
from vision.segment import Plane

K = Intrinsics.d435()
TABLE_Z = -0.15


def _rz(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def box_on_table(
    size: tuple[float, float, float], xy: tuple[float, float], yaw: float
) -> np.ndarray:
    """(4, 4) pose of a box's centre resting on the table."""
    T = np.eye(4)
    T[:3, :3] = _rz(yaw)
    T[:3, 3] = (*xy, TABLE_Z + size[2] / 2)
    return T


def render(objects: list[trimesh.Trimesh], T_world_cam: np.ndarray) -> np.ndarray:
    """Depth image (z in camera axes) of the objects on a 2 m table, by ray casting."""
    table = trimesh.creation.box(extents=(2.0, 2.0, 0.02))
    table.apply_translation((0.6, 0, TABLE_Z - 0.01))
    scene = trimesh.util.concatenate([table, *objects])
    v, u = np.mgrid[0 : K.height, 0 : K.width]
    rays = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u, float)], -1)
    dirs = rays.reshape(-1, 3) @ T_world_cam[:3, :3].T
    origins = np.broadcast_to(T_world_cam[:3, 3], dirs.shape)
    hits, index, _ = scene.ray.intersects_location(origins, dirs, multiple_hits=False)
    depth = np.full(len(dirs), np.nan)
    z = (hits - T_world_cam[:3, 3]) @ T_world_cam[:3, 2]
    depth[index] = z
    return depth.reshape(K.height, K.width)


def overhead(roll: float = 0.0, height: float = 0.45) -> np.ndarray:
    """A camera straight above (0.65, 0) rolled by ``roll`` about its optical axis."""
    target = np.array([0.65, 0.0, TABLE_Z])
    up = _rz(roll) @ np.array([1.0, 0, 0])
    return look_at(target + np.array([0, 0, height]), target, up=up)


def _box(size: tuple[float, float, float], T: np.ndarray) -> trimesh.Trimesh:
    b = trimesh.creation.box(extents=size)
    b.apply_transform(T)
    return b


CENTRE = np.array([0.65, 0.0, TABLE_Z])


def _fit(depth: np.ndarray, T_cam: np.ndarray, seed: int = 0) -> object:
    return perceive(depth, K, T_cam, np.random.default_rng(seed), centre=CENTRE)


def _yaw_error(est: float, true: float, period: float) -> float:
    r = np.degrees(est - true) % period
    return float(min(r, period - r))


def test_a_box_on_a_known_plane_is_fitted_exactly() -> None:
    """Points filling a box's top face and sides: the exact size, centre and yaw."""
    rng = np.random.default_rng(0)
    size, yaw = np.array([0.08, 0.05, 0.03]), 0.4
    T = box_on_table(tuple(size), (0.6, 0.05), yaw)
    top = np.c_[rng.uniform(-0.5, 0.5, (20000, 2)) * size[:2], np.full(20000, size[2] / 2)]
    side = np.c_[
        np.full(500, size[0] / 2), rng.uniform(-0.5, 0.5, (500, 2)) * size[1:]
    ]  # one side face, seen obliquely
    points = np.r_[top, side] @ T[:3, :3].T + T[:3, 3]
    plane = Plane(np.array([0.0, 0, 1]), TABLE_Z, np.zeros(0, bool))
    fit = fit_box(points, plane)
    # the side points, all on one edge, move that edge's 99.5% quantile by under 0.4 mm
    np.testing.assert_allclose(fit.size, size, atol=4e-4)
    np.testing.assert_allclose(fit.T_world_box[:3, 3], T[:3, 3], atol=3e-4)
    assert _yaw_error(fit.yaw, yaw, 180.0) < 0.1


def test_rendered_box_size_and_pose() -> None:
    size, yaw = (0.06, 0.04, 0.05), 0.3
    T = box_on_table(size, (0.62, 0.03), yaw)
    seen = _fit(render([_box(size, T)], overhead()), overhead())
    np.testing.assert_allclose(seen.box.size, size, atol=1.5e-3)  # a pixel is 1.2 mm here
    np.testing.assert_allclose(seen.box.T_world_box[:3, 3], T[:3, 3], atol=1.5e-3)
    assert _yaw_error(seen.box.yaw, yaw, 180.0) < 1.5


@settings(max_examples=3, deadline=None)
@given(roll=st.floats(-np.pi, np.pi))
def test_the_estimate_does_not_depend_on_the_camera_roll(roll: float) -> None:
    size, yaw = (0.05, 0.05, 0.05), 0.2
    box = _box(size, box_on_table(size, (0.66, -0.02), yaw))
    base = _fit(render([box], overhead()), overhead()).box
    turned = _fit(render([box], overhead(roll)), overhead(roll)).box
    np.testing.assert_allclose(turned.size, base.size, atol=1e-3)
    np.testing.assert_allclose(turned.T_world_box[:3, 3], base.T_world_box[:3, 3], atol=1e-3)
    assert _yaw_error(turned.yaw, base.yaw, 90.0) < 1.0


def test_noise_degrades_gracefully() -> None:
    """D435-like depth noise (RMS z^2 s / (f B)) at 1x and 3x: bounded errors, growing."""
    size, yaw = (0.05, 0.05, 0.05), 0.7
    T = box_on_table(size, (0.64, 0.01), yaw)
    clean = render([_box(size, T)], overhead())
    errors = []
    for scale in (1.0, 3.0):
        rng = np.random.default_rng(3)
        sigma = scale * clean**2 * 0.08 / (K.fx * 0.05)
        noisy = clean + rng.normal(size=clean.shape) * np.nan_to_num(sigma)
        fit = _fit(noisy, overhead()).box
        errors.append(
            (
                float(np.abs(fit.size - size).max()),
                float(np.linalg.norm(fit.T_world_box[:3, 3] - T[:3, 3])),
            )
        )
    assert errors[0][0] < 2.5e-3 and errors[0][1] < 2e-3
    assert errors[1][0] < 6e-3 and errors[1][1] < 4e-3


def test_registration_recovers_a_known_mesh_pose() -> None:
    import meshes
    from sawyer_grasp_env.candidates import object_candidates

    mesh = meshes.load(meshes.bundled_path("nozzle")).mesh
    stable = object_candidates(mesh)
    k = int(np.argmax(stable.stable_probs))
    T = np.eye(4)
    T[:3, :3] = _rz(1.1)
    T[:3, 3] = (0.63, 0.04, TABLE_Z)
    T = T @ stable.stable_poses[k]
    seen = mesh.copy()
    seen.apply_transform(T)
    depth = render([seen], overhead())
    result = perceive(
        depth,
        K,
        overhead(),
        np.random.default_rng(0),
        centre=CENTRE,
        box=False,
        mesh=mesh,
        stable_poses=stable.stable_poses,
    )
    reg = result.registration
    assert reg is not None and result.objects_in_view == 1  # its pieces seen from above join
    assert np.linalg.norm(reg.T_world_obj[:3, 3] - T[:3, 3]) < 3e-3
    R = reg.T_world_obj[:3, :3].T @ T[:3, :3]
    angle = np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1)))
    # a degree or two at this resolution; lying down, the nozzle is nearly symmetric end to end
    assert angle < 3.0 or abs(angle - 180) < 3.0


def test_an_empty_image_is_one_clear_error() -> None:
    with pytest.raises(InputError, match="no valid pixel"):
        _fit(np.full((K.height, K.width), np.nan), overhead())
    with pytest.raises(InputError, match="must be 480 x 640"):
        _fit(np.ones((10, 10)), overhead())


def test_no_object_in_view_is_said_so() -> None:
    with pytest.raises(InputError, match="no object on the table"):
        _fit(render([], overhead()), overhead())


def test_two_boxes_touching_are_not_taken_for_one() -> None:
    a = (0.05, 0.05, 0.05)
    b = (0.05, 0.05, 0.03)
    first = _box(a, box_on_table(a, (0.625, 0.0), 0.0))
    second = _box(b, box_on_table(b, (0.675, 0.0), 0.0))  # touching along x
    with pytest.raises(InputError, match="two objects touching"):
        _fit(render([first, second], overhead()), overhead())


def test_two_separate_objects_take_the_nearest_and_say_so() -> None:
    a = (0.05, 0.05, 0.05)
    near = _box(a, box_on_table(a, (0.65, 0.0), 0.0))
    far = _box(a, box_on_table(a, (0.65, 0.15), 0.0))
    seen = _fit(render([near, far], overhead()), overhead())
    assert seen.objects_in_view == 2 and "nearest" in seen.notes[0]
    assert abs(seen.box.T_world_box[1, 3]) < 2e-3


def test_backprojection_inverts_projection() -> None:
    rng = np.random.default_rng(2)
    depth = rng.uniform(0.3, 1.0, (K.height, K.width))
    T = overhead(0.3)
    points = backproject(depth, K, T)
    cam = (points - T[:3, 3]) @ T[:3, :3]
    u = cam[:, 0] / cam[:, 2] * K.fx + K.cx
    v = cam[:, 1] / cam[:, 2] * K.fy + K.cy
    vv, uu = np.mgrid[0 : K.height, 0 : K.width]
    np.testing.assert_allclose(u, uu.ravel(), atol=1e-9)
    np.testing.assert_allclose(v, vv.ravel(), atol=1e-9)
    np.testing.assert_allclose(cam[:, 2], depth.ravel(), atol=1e-12)


def test_speckle_nearer_the_centre_does_not_win_over_the_object() -> None:
    """Three 3 x 3 pixel specks (flying pixels, 2 cm above the table) right under the camera,
    where the object is looked for first, and a box 12 cm away: specks smaller than
    ``min_points`` are not objects, so the box is found, and alone."""
    a = (0.05, 0.05, 0.05)
    box = _box(a, box_on_table(a, (0.65, 0.12), 0.0))
    T_cam = overhead()
    depth = render([box], T_cam)
    v0, u0 = int(K.cy), int(K.cx)
    for du in (-40, 0, 40):
        depth[v0 - 1 : v0 + 2, u0 + du - 1 : u0 + du + 2] -= 0.02
    seen = _fit(depth, T_cam)
    assert seen.objects_in_view == 1 and not seen.notes
    np.testing.assert_allclose(seen.box.T_world_box[:2, 3], (0.65, 0.12), atol=2e-3)


def test_refinement_from_a_tag_guess_recovers_the_pose() -> None:
    """A pawn rendered where it rests; the guess off by 7 mm and 2.5 degrees (a tag's error):
    the refined pose is within a millimetre and half a degree, and it keeps the resting pose."""
    import meshes
    from sawyer_grasp_env.candidates import object_candidates
    from vision.register import refine_on_table

    mesh = meshes.load(meshes.bundled_path("pawn")).mesh
    stable = object_candidates(mesh)
    k = int(np.argmax(stable.stable_probs))
    T = np.eye(4)
    T[:3, :3] = _rz(0.4)
    T[:3, 3] = (0.66, -0.02, TABLE_Z)
    T = T @ stable.stable_poses[k]
    guess = T.copy()
    guess[:3, :3] = _rz(np.radians(2.5)) @ T[:3, :3]
    guess[:3, 3] += (0.005, -0.005, 0.0)
    seen = mesh.copy()
    seen.apply_transform(T)
    depth = render([seen], overhead())
    result = perceive(depth, K, overhead(), np.random.default_rng(0), centre=CENTRE, box=False)
    reg = refine_on_table(
        result.points, mesh, result.plane, guess, overhead()[:3, 3], np.random.default_rng(1)
    )
    assert reg.stable_pose is None
    assert np.linalg.norm(reg.T_world_obj[:3, 3] - T[:3, 3]) < 1e-3
    # the pawn is nearly a solid of revolution: its yaw is told by the points off its axis, so
    # compare the surface where it is, not the angle: the model's points at the two poses
    p = mesh.vertices
    moved = np.linalg.norm(
        (p @ reg.T_world_obj[:3, :3].T + reg.T_world_obj[:3, 3]) - (p @ T[:3, :3].T + T[:3, 3]),
        axis=1,
    )
    guessed = np.linalg.norm(
        (p @ guess[:3, :3].T + guess[:3, 3]) - (p @ T[:3, :3].T + T[:3, 3]), axis=1
    )
    assert np.median(moved) < 1.5e-3 < np.median(guessed)
    assert reg.rmse < 2.5e-3  # about the spacing of the 4000 model points on the pawn


def test_refinement_needs_points() -> None:
    from vision.register import refine_on_table

    plane = Plane(np.array([0, 0, 1.0]), TABLE_Z, np.ones(0, bool))
    rng = np.random.default_rng(0)
    with pytest.raises(InputError, match="too few"):
        refine_on_table(np.zeros((3, 3)), trimesh.creation.box(), plane, np.eye(4), np.ones(3), rng)


def test_an_object_with_no_top_face_is_seen_and_refined_but_not_taken_for_a_box() -> None:
    """A narrow cone from above: too little of it near its top height for a box's top face.
    It is no box (``box=True`` says so), but its points are found and its pose refined from
    a tag's guess; the box is fitted only when asked for, and then refused."""
    from vision.register import refine_on_table

    cone = trimesh.creation.cone(radius=0.015, height=0.08, sections=64)  # apex up, base z=0
    T = np.eye(4)
    T[:3, 3] = (0.65, 0.0, TABLE_Z)
    seen_cone = cone.copy()
    seen_cone.apply_transform(T)
    depth = render([seen_cone], overhead())
    with pytest.raises(InputError, match="top face: too few"):
        perceive(depth, K, overhead(), np.random.default_rng(0), centre=CENTRE)
    result = perceive(depth, K, overhead(), np.random.default_rng(0), centre=CENTRE, box=False)
    assert len(result.points) > 200
    guess = T.copy()
    guess[:3, 3] += (0.004, -0.003, 0.0)
    reg = refine_on_table(
        result.points, cone, result.plane, guess, overhead()[:3, 3], np.random.default_rng(1)
    )
    assert np.linalg.norm(reg.T_world_obj[:3, 3] - T[:3, 3]) < 1e-3  # from 5 mm off
    with pytest.raises(InputError, match="top face: too few"):
        _ = result.box
