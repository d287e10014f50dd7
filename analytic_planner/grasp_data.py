"""The course grasp-data format (``<object>.npz``).

Keys: ``grasp_vertices`` (n, 2, 3) contact points and ``normals`` (n, 2, 3) OUTWARD normals in the
object frame (metres); optional ``tip_poses`` (n, 4, 4) gripper-tip poses in the object frame and
``results`` (n, t) 0/1 outcomes of t real trials per grasp.

``python -m analytic_planner.grasp_data`` writes the bundled pawn's sample grasps.
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from analytic_planner._types import FloatArray
from analytic_planner.poses import check_rigid, tip_poses_from_contacts
from sawyer_grasp_common.errors import InputError

#: Contacts farther than this from the mesh surface (m) are reported: the file and the mesh (or
#: its units) probably do not belong together.
SURFACE_TOLERANCE = 0.002


@dataclass(frozen=True)
class GraspData:
    """Grasps read from a course ``.npz`` file (shapes as in the module docstring)."""

    grasp_vertices: FloatArray
    normals: FloatArray
    tip_poses: FloatArray | None
    results: np.ndarray | None

    @property
    def widths(self) -> FloatArray:
        """(n,) float: distance between the two contacts, metres."""
        delta = self.grasp_vertices[:, 1] - self.grasp_vertices[:, 0]
        return np.asarray(np.linalg.norm(delta, axis=-1))

    @property
    def tips(self) -> FloatArray:
        """(n, 4, 4) float: the file's tip poses, or the course convention's from the contacts
        (:func:`analytic_planner.poses.tip_poses_from_contacts`) when it has none."""
        if self.tip_poses is not None:
            return self.tip_poses
        from analytic_planner.poses import tip_poses_from_contacts

        return tip_poses_from_contacts(self.grasp_vertices)

    @property
    def success_rates(self) -> FloatArray | None:
        """(n,) float: fraction of real trials that succeeded, or None without ``results``."""
        return None if self.results is None else np.asarray(self.results.mean(axis=1))


def load_grasp_data(path: str | Path) -> GraspData:
    """Read and validate a course grasp-data file.

    Raises
    ------
    ValueError
        Missing file, not an npz archive, missing keys, wrong shapes or non-finite values.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"grasp file not found: {path}")
    if not zipfile.is_zipfile(path):  # np.load would try it as a pickle
        raise InputError(f"{path}: not an .npz archive (expected arrays saved by numpy.savez)")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: np.asarray(data[key]) for key in data.files}
    except ValueError as exc:
        if "pickle" in str(exc):
            raise InputError(
                f"{path}: holds pickled Python objects, which are never loaded (unsafe); "
                "expected plain numeric arrays"
            ) from None
        raise InputError(f"{path}: not a readable .npz grasp file ({exc})") from None
    except (OSError, zipfile.BadZipFile, EOFError) as exc:
        raise InputError(f"{path}: not a readable .npz grasp file ({exc})") from None
    for key in ("grasp_vertices", "normals"):
        if key not in arrays:
            raise InputError(f"{path}: missing key {key!r}; found {sorted(arrays)}")
    gv = _float(arrays["grasp_vertices"], "grasp_vertices", path)
    n = gv.shape[0]
    if gv.shape != (n, 2, 3) or n == 0:
        raise InputError(f"{path}: grasp_vertices must have shape (n, 2, 3), got {gv.shape}")
    normals = _float(arrays["normals"], "normals", path)
    if normals.shape != gv.shape:
        raise InputError(f"{path}: normals must have shape {gv.shape}, got {normals.shape}")
    tips = arrays.get("tip_poses")
    if tips is not None:
        tips = _float(tips, "tip_poses", path)
        if tips.shape != (n, 4, 4):
            raise InputError(f"{path}: tip_poses must have shape ({n}, 4, 4), got {tips.shape}")
        check_rigid(tips, f"{path}: tip_poses")
    results = arrays.get("results")
    if results is not None:
        if results.ndim != 2 or results.shape[0] != n or not np.isin(results, (0, 1)).all():
            raise InputError(f"{path}: results must be ({n}, t) of 0/1, got shape {results.shape}")
        results = results.astype(np.int64)
    return GraspData(gv, normals, tips, results)


def _float(array: np.ndarray, key: str, path: Path) -> FloatArray:
    try:
        out = np.asarray(array, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{path}: {key} must be numeric, got dtype {array.dtype}") from None
    if not np.all(np.isfinite(out)):
        raise InputError(f"{path}: {key} contains NaN or inf")
    return out


def off_surface(
    data: GraspData, mesh: trimesh.Trimesh, tolerance: float = SURFACE_TOLERANCE
) -> str:
    """A sentence naming the grasps whose contacts lie more than ``tolerance`` (m) from the
    mesh surface, or ``""`` when all are on it.

    Examples
    --------
    >>> box = trimesh.creation.box((0.05, 0.05, 0.05))
    >>> on = np.array([[[-0.025, 0, 0], [0.025, 0, 0]]])
    >>> g = GraspData(np.concatenate([on, on + 1.0]), np.zeros((2, 2, 3)), None, None)
    >>> off_surface(g, box)
    'the contacts of grasp(s) 1 lie up to 1703.3 mm from the mesh surface (more than 2 mm): \
are the grasps and the mesh (and its --units) from the same object?'
    """
    from meshes.proximity import SurfaceProjector

    points = data.grasp_vertices.reshape(-1, 3)
    distance = SurfaceProjector(mesh).project(points).distances.reshape(-1, 2).max(axis=1)
    far = np.flatnonzero(distance > tolerance)
    if len(far) == 0:
        return ""
    names = ", ".join(str(i) for i in far[:10]) + (" ..." if len(far) > 10 else "")
    return (
        f"the contacts of grasp(s) {names} lie up to {1e3 * distance.max():.1f} mm from the mesh "
        f"surface (more than {1e3 * tolerance:.0f} mm): are the grasps and the mesh (and its "
        "--units) from the same object?"
    )


def sample_grasps(mesh: trimesh.Trimesh, count: int, seed: int) -> dict[str, np.ndarray]:
    """Seeded antipodal grasps in the course data format (no ``results``: no real trials).

    A surface sample shoots a ray along its inward normal; the exit point is the second contact.
    Widths are kept within the handout's 3.0-7.5 cm and both normals within 20 deg of the line.
    """
    rng = np.random.default_rng(seed)
    pts: list[list[np.ndarray]] = []
    normals: list[list[np.ndarray]] = []
    while len(pts) < count:
        p, face = trimesh.sample.sample_surface(mesh, 400, seed=int(rng.integers(2**31)))
        n = mesh.face_normals[face]
        hit, ray, tri = mesh.ray.intersects_location(p - 1e-5 * n, -n, multiple_hits=False)
        for h, r, t in zip(hit, ray, tri, strict=True):
            width = np.linalg.norm(h - p[r])
            line = (h - p[r]) / max(width, 1e-12)
            n2 = mesh.face_normals[t]
            aligned = min(n2 @ line, -n[r] @ line) > np.cos(np.radians(20))
            if 0.03 <= width <= 0.075 and aligned:
                pts.append([p[r], h])
                normals.append([n[r], n2])
    P, N = np.array(pts[:count]), np.array(normals[:count])
    return {"grasp_vertices": P, "normals": N, "tip_poses": tip_poses_from_contacts(P)}


def main(argv: list[str] | None = None) -> None:
    """Write the pawn's 12 seeded sample grasps (``pawn_grasps.npz``) beside the bundled
    meshes (``make meshes`` runs it after ``python -m meshes.generate``)."""
    import argparse

    from meshes import bundled_path

    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("--out", type=Path, default=bundled_path("pawn").parent)
    args = parser.parse_args(argv)
    pawn = trimesh.load(args.out / "pawn.obj", force="mesh")
    grasps = sample_grasps(pawn, 12, seed=106)
    np.savez(args.out / "pawn_grasps.npz", allow_pickle=False, **grasps)


if __name__ == "__main__":
    main()
