"""Mass properties of an object mesh at uniform density: centre of mass and principal inertia.

The planner's metrics and the simulator take the centre of mass from here, so both use the same
point (the handout's "centre of mass at the origin" stays available as an explicit option).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import trimesh

from sawyer_grasp_common.errors import InputError


class MassFrame(NamedTuple):
    """Where the mass of an object is, in its mesh frame.

    Attributes
    ----------
    T_obj_principal : (4, 4) float
        The principal inertia frame in the mesh frame: origin at the centre of mass (m), columns
        of the rotation along the principal axes (a right-handed frame).
    inertia : (3,) float
        Principal moments of inertia about those axes for the given mass, kg m^2.
    exact : bool
        False when the mesh is not watertight and its convex hull stood in for it.
    """

    T_obj_principal: np.ndarray
    inertia: np.ndarray
    exact: bool

    @property
    def center_of_mass(self) -> np.ndarray:
        """(3,) float: centre of mass in the mesh frame, m."""
        return np.asarray(self.T_obj_principal[:3, 3])


def require_solid(mesh: trimesh.Trimesh) -> None:
    """Refuse a mesh that cannot bound a solid: fewer than 4 vertices, or all in one plane (a
    single triangle, a flat sheet).

    Raises
    ------
    InputError
    """
    v = np.asarray(mesh.vertices, dtype=np.float64)
    spread = np.linalg.svd(v - v.mean(axis=0), compute_uv=False) if len(v) >= 4 else np.zeros(1)
    if len(v) < 4 or spread[-1] <= 1e-9 * max(float(spread[0]), 1e-12):
        raise InputError(
            f"the mesh encloses no volume ({len(mesh.faces)} face(s), all in one plane): "
            "a solid object is needed"
        )


def _solid(mesh: trimesh.Trimesh) -> tuple[trimesh.Trimesh, bool]:
    """The mesh when it is a closed solid, else its convex hull."""
    if mesh.is_watertight and mesh.volume > 0:
        return mesh, True
    require_solid(mesh)
    return mesh.convex_hull, False


def _near_identity(axes: np.ndarray, moments: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The same principal axes (columns) with their moments, ordered and signed to be as close
    to the mesh axes as possible, right-handed (principal axes have no order or sign of their
    own)."""
    order = np.argmax(np.abs(axes), axis=1)
    if len(set(order.tolist())) == 3:
        axes, moments = axes[:, order], moments[order]
    axes = axes * np.where(np.diag(axes) < 0, -1.0, 1.0)
    if np.linalg.det(axes) < 0:
        axes[:, 2] *= -1.0
    return axes, moments


def center_of_mass(mesh: trimesh.Trimesh) -> np.ndarray:
    """(3,) float: centre of mass at uniform density, mesh frame, m (the hull's when the mesh is
    not watertight).

    Examples
    --------
    >>> box = trimesh.creation.box((0.02, 0.02, 0.02))
    >>> box.apply_translation((0.01, 0.0, 0.03)) is not None
    True
    >>> center_of_mass(box).round(6).tolist()
    [0.01, 0.0, 0.03]
    """
    solid, _ = _solid(mesh)
    return np.asarray(solid.center_mass, dtype=np.float64)


def mass_frame(mesh: trimesh.Trimesh, mass: float) -> MassFrame:
    """Centre of mass and principal inertia of ``mesh`` at uniform density with total ``mass``.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Outward-wound, metres.
    mass : float
        kg.

    Examples
    --------
    A 4 x 2 x 1 cm box of 60 g: I = m (b^2 + c^2) / 12 about each axis.

    >>> frame = mass_frame(trimesh.creation.box((0.04, 0.02, 0.01)), 0.06)
    >>> sorted((frame.inertia * 1e6).round(4).tolist())
    [2.5, 8.5, 10.0]
    """
    if not mass > 0:
        raise InputError(f"mass must be > 0 kg, got {mass!r}")
    solid, exact = _solid(mesh)
    scale = mass / float(solid.mass)
    moments = np.asarray(solid.principal_inertia_components, dtype=np.float64) * scale
    axes, moments = _near_identity(
        np.array(solid.principal_inertia_vectors, dtype=np.float64).T, moments
    )
    T = np.eye(4)
    T[:3, :3] = axes
    T[:3, 3] = solid.center_mass
    return MassFrame(T, moments, exact)
