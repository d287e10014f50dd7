"""What the pads meet: the local shape under each fingertip pad, and the grasp's place on the body.

The three grasp metrics see two contact points, their normals and the friction model. Whether a
simulated or a real grasp holds also depends on what they cannot see: how much of each soft
pad the surface fills when the jaws close (a pad over an edge or a curved patch presses a small
area), how much the surface turns within the pad, where along the pad the object first
touches, how high above the table the fingers close, how far the closing line passes from the
centre of mass (gravity's lever about it), and how the object's width changes along the
approach (a shape wider toward the palm meets the fingers on the way in). These are the
geometry features of the learned success model (issue 28; Dex-Net 2.0's GQ-CNN learns the same
from a depth patch centred on the grasp, Mahler et al., RSS 2017).

Everything is measured by casting rays at the mesh (:func:`meshes.rays.first_hits`) from a
grid over each pad's face, as the pad closes along the tip's y axis, in the tip frame of the
course convention (:mod:`analytic_planner.gripper`): origin at the midpoint of the contacts, y
the closing axis, z the approach. Pure numpy and trimesh.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from analytic_planner._types import FloatArray
from analytic_planner.gripper import GripperSpec
from meshes.rays import first_hits
from sawyer_grasp_common.errors import InputError

#: The geometry features in order (see :func:`pad_geometry`).
GEOMETRY_NAMES: tuple[str, ...] = (
    "pad_cover_min",
    "pad_cover_max",
    "pad_patch_min",
    "pad_patch_max",
    "pad_normal_spread",
    "pad_tilt",
    "pad_relief",
    "touch_along_min",
    "touch_along_max",
    "height",
    "com_lever",
    "com_offset",
    "width_palmward_2",
    "width_palmward_1",
    "width_beyond_tip",
)


@dataclass(frozen=True)
class PadProbe:
    """How the pads' footprint and the width profile are probed.

    Attributes
    ----------
    across, along : int
        Rays across the pad's face (its x, the pad's width) and along it (its z, the finger's
        length).
    patch_depth : float
        The surface within this of the first touch counts as pressed by the soft pad when the
        jaws close, m (the pad's compression under the grip force is about 1 mm).
    profile_offsets : (3,) float
        Approach offsets of the width profile, m: two toward the palm (negative z) and one
        beyond the fingertips.
    length_scale : float
        Heights and lever arms are given in units of this, m.
    relief_scale : float
        The relief (the spread of the surface's depth under a pad) is given in units of this, m.
    """

    across: int = 5
    along: int = 9
    patch_depth: float = 0.001
    profile_offsets: tuple[float, float, float] = (-0.02, -0.01, 0.01)
    length_scale: float = 0.1
    relief_scale: float = 0.005

    def __post_init__(self) -> None:
        if min(self.across, self.along) < 2:
            raise InputError(
                f"the pad grid needs at least 2 x 2 rays, got {self.across} x {self.along}"
            )
        if not self.patch_depth > 0:
            raise InputError(f"patch_depth must be > 0 m, got {self.patch_depth!r}")
        if len(self.profile_offsets) != 3:
            raise InputError(f"profile_offsets takes 3 offsets, got {self.profile_offsets!r}")


def pad_geometry(
    mesh: trimesh.Trimesh,
    T_obj_tip: FloatArray,
    R_world_obj: FloatArray,
    gripper: GripperSpec | None = None,
    probe: PadProbe | None = None,
) -> FloatArray:
    """The geometry features (:data:`GEOMETRY_NAMES`) of grasps on ``mesh``.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        The object, metres, object frame (its centre of mass is the mesh's, uniform density).
    T_obj_tip : (n, 4, 4) float
        Tip poses in the object frame.
    R_world_obj : (3, 3) or (n, 3, 3) float
        The object's orientation in the world (its resting pose: up is world +z), for all
        grasps or for each.
    gripper : GripperSpec, optional
        The pads' size and reach, and the widest opening.
    probe : PadProbe, optional

    Returns
    -------
    (n, 15) float
        Per grasp, the two pads' worse and better value where a pair is named (min, max):

        - ``pad_cover``: fraction of the pad's face over the object (its ray reaches the
          surface before the closing plane through the tip origin);
        - ``pad_patch``: fraction of the pad's face within ``patch_depth`` of the first touch;
        - ``pad_normal_spread``: 1 - |mean unit normal| of the surface under the pressed
          patch (0 flat), the larger of the two pads;
        - ``pad_tilt``: angle of the patch's mean normal from the closing axis, in right angles
          (0 square on), the larger;
        - ``pad_relief``: standard deviation of the surface's depth under the covered part of
          the pad, in ``relief_scale``, the larger;
        - ``touch_along``: where along the pad the pressed patch lies (its centre), -1 at the
          pad's palm end, +1 at the fingertip;
        - ``height``: the tip origin's height above the object's lowest point (the table) in
          ``length_scale``;
        - ``com_lever``: gravity's lever about the closing line, |y . ((c - p) x g)|, and
          ``com_offset``, the centre of mass's distance from it, both in ``length_scale``;
        - ``width_*``: the object's width along the closing axis at the three
          ``profile_offsets`` along the approach, relative to its width at the tip origin
          (0 the same, -1 nothing there).

    Examples
    --------
    A 4 cm cube closed on across z, approached along +y with the tip origin 5 mm past its
    centre. Each pad reaches from 33.5 mm behind the origin to 3.5 mm past it, so 7 of the 9
    rows of its grid lie on the cube's face (the two nearest the palm hang off it): 7/9 covered
    and pressed flat, the patch's centre 4.1 mm fingertip-ward of the pad's, 2 cm up, the
    closing line 5 mm from the centre of mass along the approach (so no lever: gravity is along
    the closing line), the same width all along.

    >>> cube = trimesh.creation.box((0.04, 0.04, 0.04))
    >>> T = np.eye(4); T[:3, :3] = [[1, 0, 0], [0, 0, 1], [0, -1, 0]]; T[1, 3] = 0.005
    >>> f = dict(zip(GEOMETRY_NAMES, pad_geometry(cube, T[None], np.eye(3))[0].round(3)))
    >>> [float(f[k]) for k in ("pad_cover_min", "pad_patch_max", "pad_tilt", "touch_along_min")]
    [0.778, 0.778, 0.0, 0.222]
    >>> [float(f[k]) for k in ("height", "com_lever", "com_offset", "width_palmward_2")]
    [0.2, 0.0, 0.05, 0.0]
    """
    spec, cfg = gripper or GripperSpec(), probe or PadProbe()
    T = _poses(T_obj_tip)
    R = np.asarray(R_world_obj, dtype=np.float64)
    if R.shape not in ((3, 3), (len(T), 3, 3)):
        raise InputError(f"R_world_obj must be (3, 3) or ({len(T)}, 3, 3), got shape {R.shape}")
    pads = [_pad_scan(mesh, T, side, spec, cfg) for side in (1.0, -1.0)]
    pad = {k: np.stack([p[k] for p in pads], axis=1) for k in pads[0]}
    body = _body(mesh, T, R, cfg)
    profile = _width_profile(mesh, T, spec, cfg)
    columns = [
        pad["cover"].min(axis=1),
        pad["cover"].max(axis=1),
        pad["patch"].min(axis=1),
        pad["patch"].max(axis=1),
        pad["spread"].max(axis=1),
        pad["tilt"].max(axis=1),
        pad["relief"].max(axis=1),
        pad["along"].min(axis=1),
        pad["along"].max(axis=1),
        *body,
        *profile.T,
    ]
    out = np.stack(columns, axis=1)
    assert out.shape == (len(T), len(GEOMETRY_NAMES))
    return out


def _poses(T_obj_tip: FloatArray) -> FloatArray:
    T = np.asarray(T_obj_tip, dtype=np.float64)
    if T.ndim != 3 or T.shape[1:] != (4, 4) or not np.isfinite(T).all():
        raise InputError(f"T_obj_tip must be finite (n, 4, 4) poses, got shape {T.shape}")
    return T


def _pad_grid(spec: GripperSpec, cfg: PadProbe) -> tuple[FloatArray, FloatArray]:
    """(m,) x and (m,) z of the ray grid over a pad's face, tip frame, m (cell centres)."""
    half_x, length = spec.pad_size[0] / 2, spec.pad_size[2]
    xs = (np.arange(cfg.across) + 0.5) / cfg.across * 2 * half_x - half_x
    zs = spec.pad_tip - length + (np.arange(cfg.along) + 0.5) / cfg.along * length
    gx, gz = np.meshgrid(xs, zs, indexing="ij")
    return gx.ravel(), gz.ravel()


def _cast_across(
    mesh: trimesh.Trimesh, T: FloatArray, x: FloatArray, z: FloatArray, side: float, reach: float
) -> tuple[FloatArray, FloatArray]:
    """Rays from the open pad at ``side`` * ``reach`` on the tip's y, closing toward the origin.

    Returns
    -------
    depth : (n, m) float
        Distance travelled to the surface, m (``inf`` where the surface is not reached before
        the closing plane y = 0; 0 where the ray starts inside the object).
    normals : (n, m, 3) float
        Unit outward normals of the surface reached, object frame (zeros where not reached).
    """
    n, m = len(T), len(x)
    local = np.stack([x, np.full(m, side * reach), z, np.ones(m)], axis=1)  # (m, 4)
    origins = np.einsum("nij,mj->nmi", T, local)[..., :3].reshape(-1, 3)
    directions = np.repeat(-side * T[:, :3, 1], m, axis=0)
    hits = first_hits(mesh, origins, directions)
    travel = np.linalg.norm(hits.points - origins, axis=1)
    normals = np.zeros((n * m, 3))
    normals[hits.hit] = mesh.face_normals[hits.faces[hits.hit]]
    exiting = hits.hit & (np.einsum("ij,ij->i", normals, directions) > 0)
    depth = np.where(hits.hit & (travel <= reach), travel, np.inf)
    depth[exiting] = 0.0  # the ray left the object: the open pad is already inside it
    normals[~np.isfinite(depth) | exiting] = 0.0
    return depth.reshape(n, m), normals.reshape(n, m, 3)


def _pad_scan(
    mesh: trimesh.Trimesh, T: FloatArray, side: float, spec: GripperSpec, cfg: PadProbe
) -> dict[str, FloatArray]:
    """One pad's cover, patch, normal spread, tilt, relief and first touch, per grasp (n,)."""
    x, z = _pad_grid(spec, cfg)
    depth, normals = _cast_across(mesh, T, x, z, side, spec.max_opening / 2 + spec.pad_size[1])
    covered = np.isfinite(depth)
    any_cover = np.asarray(covered.any(axis=1))
    first = np.where(any_cover, np.where(covered, depth, np.inf).min(axis=1), 0.0)
    pressed = covered & (depth <= first[:, None] + cfg.patch_depth)
    count = np.maximum(pressed.sum(axis=1), 1)
    mean_n = (normals * pressed[..., None]).sum(axis=1) / count[:, None]
    norm = np.linalg.norm(mean_n, axis=1)
    axis = side * T[:, :3, 1]  # the outward normal of a surface square to this pad
    cos = np.einsum("ij,ij->i", mean_n, axis) / np.maximum(norm, 1e-12)
    rel = np.where(covered, depth - first[:, None], np.nan)
    relief = np.nanstd(np.where(any_cover[:, None], rel, 0.0), axis=1)
    z_touch = (pressed * z).sum(axis=1) / count
    half = spec.pad_size[2] / 2
    return {
        "cover": covered.mean(axis=1),
        "patch": pressed.mean(axis=1),
        "spread": np.where(any_cover, 1.0 - norm, 0.0),
        "tilt": np.where(any_cover, np.arccos(np.clip(cos, -1.0, 1.0)) / (np.pi / 2), 0.0),
        "relief": relief / cfg.relief_scale,
        "along": np.where(any_cover, (z_touch - (spec.pad_tip - half)) / half, 0.0),
    }


def _body(
    mesh: trimesh.Trimesh, T: FloatArray, R_world_obj: FloatArray, cfg: PadProbe
) -> list[FloatArray]:
    """Height above the lowest point, gravity's lever about the closing line, and the centre of
    mass's distance from it, per grasp, in ``length_scale``."""
    up = np.broadcast_to(R_world_obj, (len(T), 3, 3))[:, 2, :]  # world up, object frame
    p, y = T[:, :3, 3], T[:, :3, 1]
    height = np.einsum("ij,ij->i", p, up) - (up @ np.asarray(mesh.vertices).T).min(axis=1)
    r = np.asarray(mesh.center_mass) - p
    lever = np.abs(np.einsum("ij,ij->i", y, np.cross(r, -up)))  # |y . (r x g)|, g = -up
    offset = np.linalg.norm(r - np.einsum("ij,ij->i", r, y)[:, None] * y, axis=1)
    return [height / cfg.length_scale, lever / cfg.length_scale, offset / cfg.length_scale]


def _width_profile(
    mesh: trimesh.Trimesh, T: FloatArray, spec: GripperSpec, cfg: PadProbe
) -> FloatArray:
    """(n, 3) float: the width along y at the profile offsets, relative to the width at z = 0."""
    z = np.array([0.0, *cfg.profile_offsets])
    x = np.zeros_like(z)
    reach = spec.max_opening / 2 + spec.pad_size[1]
    widths = np.zeros((len(T), len(z)))
    for side in (1.0, -1.0):
        depth, _ = _cast_across(mesh, T, x, z, side, reach)
        widths += np.where(np.isfinite(depth), reach - depth, -np.inf)
    widths = np.where(np.isfinite(widths), np.maximum(widths, 0.0), 0.0)
    base = np.maximum(widths[:, :1], 1e-6)
    return np.asarray(np.where(widths[:, :1] > 0, widths[:, 1:] / base - 1.0, -1.0))
