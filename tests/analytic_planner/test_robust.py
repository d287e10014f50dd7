"""Robust force closure: limits, reproducibility, ordering of obviously better grasps, se(3)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import trimesh

import meshes
from analytic_planner import GraspConfig, force_closure
from analytic_planner.config import RobustConfig
from analytic_planner.poses import tip_poses_from_contacts
from analytic_planner.robust import robust_force_closure, se3_exp
from meshes.proximity import Projection

CUBE = meshes.load("cube").mesh
CENTRE = (np.array([[0.0, -0.025, 0.0], [0.0, 0.025, 0.0]]), np.array([[0, -1.0, 0], [0, 1.0, 0]]))
NEAR_EDGE = (
    np.array([[0.0, -0.025, 0.022], [0.0, 0.025, 0.022]]),
    np.array([[0, -1.0, 0], [0, 1.0, 0]]),
)
ADJACENT = (
    np.array([[0.0, -0.025, 0.0], [0.025, 0.0, 0.0]]),
    np.array([[0, -1.0, 0], [1.0, 0, 0]]),
)


@pytest.mark.parametrize("mode", ["contacts", "tangent", "pose"])
def test_zero_noise_gives_the_force_closure_indicator(mode: str) -> None:
    zero = RobustConfig(
        perturbation=mode, n_samples=5, sigma_contact=0, sigma_translation=0, sigma_rotation=0
    )
    P = np.stack([CENTRE[0], ADJACENT[0]])
    N = np.stack([CENTRE[1], ADJACENT[1]])
    tips = tip_poses_from_contacts(P, approach_hint=(0.0, 0.0, -1.0))
    res = robust_force_closure(
        CUBE, P, N, GraspConfig(robust=zero), rng=np.random.default_rng(0), tip_poses=tips
    )
    expected = force_closure(P, N).astype(float)
    if mode == "pose":  # closing the jaws along y from the adjacent grasp's pose finds two faces
        expected[1] = float(force_closure(*_jaw_contacts(tips[1])))
    np.testing.assert_array_equal(res.probability, expected)
    np.testing.assert_array_equal(res.stderr, 0.0)


def _jaw_contacts(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Independent jaw closing for a convex box: intersect the y line with the slabs."""
    centre, y = T[:3, 3], T[:3, 1]
    ts = []
    for sign in (-1.0, 1.0):
        hits = [((sign * 0.025) - centre[a]) / y[a] for a in range(3) if abs(y[a]) > 1e-12]
        ts.append(hits)
    inside = [t for group in ts for t in group if np.all(np.abs(centre + t * y) <= 0.025 + 1e-9)]
    lo, hi = min(inside), max(inside)
    pts = np.array([centre + lo * y, centre + hi * y])
    normals = []
    for p in pts:
        axis = int(np.argmax(np.abs(p)))
        n = np.zeros(3)
        n[axis] = np.sign(p[axis])
        normals.append(n)
    return pts, np.array(normals)


@pytest.mark.parametrize("mode", ["contacts", "tangent", "pose"])
def test_centre_grasp_beats_edge_grasp_and_seeds_reproduce(mode: str) -> None:
    rc = RobustConfig(perturbation=mode, n_samples=300)
    P = np.stack([CENTRE[0], NEAR_EDGE[0]])
    N = np.stack([CENTRE[1], NEAR_EDGE[1]])
    a = robust_force_closure(CUBE, P, N, GraspConfig(robust=rc), rng=np.random.default_rng(1))
    b = robust_force_closure(CUBE, P, N, GraspConfig(robust=rc), rng=np.random.default_rng(1))
    np.testing.assert_array_equal(a.probability, b.probability)
    assert a.probability[0] > a.probability[1] + 3 * np.hypot(*a.stderr)
    np.testing.assert_allclose(a.stderr, np.sqrt(a.probability * (1 - a.probability) / 300))


def test_single_grasp_returns_scalars() -> None:
    res = robust_force_closure(CUBE, *CENTRE, rng=np.random.default_rng(2))
    assert res.probability.shape == () and 0.0 <= float(res.probability) <= 1.0


def test_se3_exp_matches_matrix_exponential() -> None:
    xi = np.random.default_rng(3).standard_normal((20, 6))
    xi[0, 3:] = 0.0  # pure translation
    T = se3_exp(xi)
    for x, Ti in zip(xi, T, strict=True):
        hat = np.zeros((4, 4))
        w = x[3:]
        hat[:3, :3] = [[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]]
        hat[:3, 3] = x[:3]
        np.testing.assert_allclose(Ti, scipy.linalg.expm(hat), atol=1e-12)


def test_bad_arguments_raise() -> None:
    with pytest.raises(ValueError, match="needs 2 contacts"):
        robust_force_closure(
            CUBE, np.zeros((3, 3)) + np.eye(3), np.eye(3), rng=np.random.default_rng(0)
        )
    with pytest.raises(ValueError, match="tip_poses"):
        robust_force_closure(CUBE, *CENTRE, rng=np.random.default_rng(0), tip_poses=np.eye(3))
    with pytest.raises(ValueError, match="perturbation"):
        RobustConfig(perturbation="wiggle")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="n_samples"):
        RobustConfig(n_samples=0)


def test_projector_finds_outward_surface_points() -> None:
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.04)
    q = np.random.default_rng(4).standard_normal((200, 3)) * 0.05
    proj = meshes.SurfaceProjector(sphere).project(q)
    brute = np.array([np.min(np.linalg.norm(sphere.triangles_center - p, axis=1)) for p in q])
    assert np.all(proj.distances <= brute + 1e-12)  # no worse than the nearest face centre
    assert np.all(np.sum(proj.normals * proj.points, axis=1) > 0)  # outward on a ball


def test_pose_disturbance_is_invariant_under_a_rigid_move_of_everything() -> None:
    """Noise lives in the tip frame, so moving mesh, contacts and tip poses together changes
    nothing (same seed, same draws)."""
    from grasp_strategies import rigid

    R, t = rigid(7)
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    pawn = meshes.load("pawn").mesh
    data = np.load(meshes.bundled_path("pawn").with_name("pawn_grasps.npz"))
    P, N, tips = data["grasp_vertices"][:4], data["normals"][:4], data["tip_poses"][:4]
    cfg = GraspConfig(robust=RobustConfig(n_samples=200))
    base = robust_force_closure(pawn, P, N, cfg, rng=np.random.default_rng(8), tip_poses=tips)
    moved_mesh = pawn.copy()
    moved_mesh.apply_transform(T)
    moved = robust_force_closure(
        moved_mesh, P @ R.T + t, N @ R.T, cfg, rng=np.random.default_rng(8), tip_poses=T @ tips
    )
    np.testing.assert_allclose(moved.probability, base.probability, atol=2 / 200)
    assert 0 < base.probability.mean() < 1


def test_contact_disturbance_takes_three_contacts() -> None:
    """Three contacts on the cube's side faces: robust under small noise, none without friction."""
    P = np.array([[0.025, 0.0, 0.0], [-0.025, 0.01, 0.0], [-0.025, -0.01, 0.0]])
    N = np.array([[1.0, 0, 0], [-1.0, 0, 0], [-1.0, 0, 0]])
    rc = RobustConfig(perturbation="contacts", n_samples=40, sigma_contact=0.002)
    res = robust_force_closure(CUBE, P, N, GraspConfig(robust=rc), rng=np.random.default_rng(3))
    assert res.probability > 0.9
    frictionless = GraspConfig(mu=0.0, robust=rc)
    res0 = robust_force_closure(CUBE, P, N, frictionless, rng=np.random.default_rng(3))
    assert res0.probability == 0.0


class _RecordingProjector:
    """Stands in for the surface projector and keeps the perturbed points it is asked about."""

    def __init__(self) -> None:
        self.queries = np.zeros((0, 3))

    def project(self, queries: np.ndarray) -> Projection:
        self.queries = np.asarray(queries)
        n = len(self.queries)
        return Projection(self.queries, np.tile([0.0, 0.0, 1.0], (n, 1)), np.zeros(n))


@pytest.mark.parametrize("mode", ["tangent", "contacts"])
def test_tangent_noise_lies_in_each_contacts_tangent_plane(mode: str) -> None:
    """Before projection, "tangent" moves each contact only within its tangent plane (with
    the configured sigma there); "contacts" moves it along the normal as well."""
    from analytic_planner.robust import _perturb_contacts

    normals = np.array([[[0.0, -1.0, 0.0], [0.6, 0.8, 0.0]]])
    points = np.array([[[0.0, -0.02, 0.0], [0.012, 0.016, 0.0]]])
    rc = RobustConfig(perturbation=mode, n_samples=4000, sigma_contact=0.004)  # type: ignore[arg-type]
    rec = _RecordingProjector()
    _perturb_contacts(rec, points, normals, rc, np.random.default_rng(0))  # type: ignore[arg-type]
    moved = rec.queries.reshape(rc.n_samples, 2, 3) - points[0]
    along = np.einsum("skj,kj->sk", moved, normals[0])
    across = np.linalg.norm(moved - along[..., None] * normals[0], axis=-1)
    if mode == "tangent":
        np.testing.assert_allclose(along, 0.0, atol=1e-15)
    else:
        np.testing.assert_allclose(along.std(axis=0), 0.004, rtol=0.05)
    # in-plane: two axes of sigma each, so E|d|^2 = 2 sigma^2
    np.testing.assert_allclose(np.sqrt((across**2).mean(axis=0)), np.sqrt(2) * 0.004, rtol=0.05)


def _plates(inward: bool) -> trimesh.Trimesh:
    """Two 4 x 4 cm square plates at y = -+2 cm, their normals toward the centre or away."""
    quads = []
    for y in (-0.02, 0.02):
        v = [[-0.02, y, -0.02], [0.02, y, -0.02], [0.02, y, 0.02], [-0.02, y, 0.02]]
        faces = [[0, 1, 2], [0, 2, 3]]  # normal -y as written
        quad = trimesh.Trimesh(v, faces, process=False)
        if (y > 0) != inward:
            quad.invert()
        quads.append(quad)
    return trimesh.util.concatenate(quads)


def test_pose_mode_takes_only_front_faces_as_contacts() -> None:
    """Fingers closing from 7.5 cm onto two plates: with outward normals the plates' faces are
    contacts; with the normals turned toward the centre the fingers meet them from behind, and
    those back-face hits are not contacts."""
    from analytic_planner.robust import _close_jaws

    T = tip_poses_from_contacts(np.array([[[0.0, -0.02, 0.0], [0.0, 0.02, 0.0]]]))
    _, N, outward = _close_jaws(_plates(inward=False), T, 0.075)
    _, _, inward = _close_jaws(_plates(inward=True), T, 0.075)
    assert outward.all() and not inward.any()
    np.testing.assert_allclose(N[0], [[0.0, -1.0, 0.0], [0.0, 1.0, 0.0]], atol=1e-12)
