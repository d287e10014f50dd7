"""Load any OBJ/STL/PLY through trimesh and return a clean, outward-wound mesh with a report.

Real course meshes come with inverted winding, degenerate sliver components that make the whole
non-watertight, unshared per-face vertices, per-vertex colours and ``vn`` lines. :func:`load`
merges vertices (ignoring colours and normals), drops degenerate and duplicate faces and sliver
components, makes each body's winding consistent, and orients each body by its signed volume
(outward for a solid, inward for a cavity inside another body).
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from sawyer_grasp_common.errors import InputError

#: Names of the bundled objects, loadable with ``load(name)``.
BUNDLED = ("pawn", "nozzle", "cube")
_DATA = Path(__file__).resolve().parent / "data"
_SUFFIXES = (".obj", ".stl", ".ply", ".off", ".glb", ".gltf")
_FORMATS = {
    ".obj": "Wavefront OBJ mesh",
    ".stl": "STL mesh (neither binary STL with a matching triangle count nor ASCII STL)",
    ".ply": "PLY mesh",
    ".off": "OFF mesh",
    ".glb": "binary glTF mesh",
    ".gltf": "glTF mesh",
}


@dataclass(frozen=True)
class CleanTolerances:
    """Thresholds of the mesh clean-up.

    Attributes
    ----------
    merge_digits : int
        Vertices equal to this many decimals (metres) are merged.
    sliver_area_fraction : float
        A component with less than this fraction of the total area is a sliver and dropped.
    degenerate_height : float
        Faces lower than this (metres) are degenerate and dropped.
    """

    merge_digits: int = 8
    sliver_area_fraction: float = 1e-3
    degenerate_height: float = 1e-9


@dataclass(frozen=True)
class RepairReport:
    """What :func:`clean_mesh` changed.

    Attributes
    ----------
    vertices_in, faces_in : int
        Sizes as read.
    merged_vertices : int
        Vertices removed by merging duplicates (unshared per-face vertices).
    removed_faces : int
        Degenerate or duplicate faces dropped.
    dropped_components : int
        Sliver components dropped.
    inverted_bodies : int
        Bodies found wound inside-out and inverted.
    bodies : int
        Bodies kept.
    watertight : bool
        Whether the cleaned mesh is watertight.
    filled_holes : tuple of (3,) tuple
        Centres (metres, mesh frame) of the holes that were closed: trimesh fills holes of three
        or four edges, larger ones are closed with a fan of triangles around their centre, and a
        lid closed that way is a surface the object may not have.
    hole_edges : tuple of int
        The edge count of each filled hole, in the order of ``filled_holes``.
    open_holes : tuple of int
        The edge counts of holes that could not be closed (a boundary vertex with an odd number
        of boundary edges, a non-manifold corner): the mesh stays open.
    """

    vertices_in: int
    faces_in: int
    merged_vertices: int
    removed_faces: int
    dropped_components: int
    inverted_bodies: int
    bodies: int
    watertight: bool
    filled_holes: tuple[tuple[float, float, float], ...] = ()
    hole_edges: tuple[int, ...] = ()
    open_holes: tuple[int, ...] = ()

    def summary(self) -> str:
        """One line for a person: what was repaired."""
        parts = [
            f"{self.merged_vertices} duplicate vertices merged" if self.merged_vertices else "",
            f"{self.removed_faces} degenerate/duplicate faces dropped"
            if self.removed_faces
            else "",
            f"{self.dropped_components} sliver components dropped"
            if self.dropped_components
            else "",
            f"{self.inverted_bodies} inside-out bodies inverted" if self.inverted_bodies else "",
            _holes_text(self.filled_holes, self.hole_edges),
            f"{len(self.open_holes)} hole(s) left open ({_edges_text(self.open_holes)})"
            if self.open_holes
            else "",
        ]
        done = ", ".join(p for p in parts if p) or "no repairs needed"
        tight = "watertight" if self.watertight else "NOT watertight"
        return f"{done}; {self.bodies} body(ies), {tight}"


def _holes_text(
    centres: tuple[tuple[float, float, float], ...], edges: tuple[int, ...] = ()
) -> str:
    if not centres:
        return ""
    where = "; ".join("(" + ", ".join(f"{c:.3f}" for c in x) + ")" for x in centres[:3])
    more = f" and {len(centres) - 3} more" if len(centres) > 3 else ""
    sizes = f" ({_edges_text(edges)})" if edges else ""
    return f"{len(centres)} hole(s) filled{sizes} at {where}{more} m"


def _edges_text(edges: tuple[int, ...]) -> str:
    """'32 edges' or '32, 4 and 3 edges' (largest first, at most five)."""
    big = sorted(edges, reverse=True)
    shown = [str(n) for n in big[:5]] + (["..."] if len(big) > 5 else [])
    text = shown[0] if len(shown) == 1 else ", ".join(shown[:-1]) + " and " + shown[-1]
    return f"{text} edges"


@dataclass(frozen=True)
class LoadedMesh:
    """A cleaned mesh and where it came from.

    Attributes
    ----------
    mesh : trimesh.Trimesh
        Outward-wound mesh, metres, object frame of the file.
    report : RepairReport
    name : str
        Bundled name or file stem.
    path : pathlib.Path
    sha256 : str
        Hash of the file's bytes (plan files record it).
    scale : float
        Factor the file's coordinates were multiplied by to give metres.
    """

    mesh: trimesh.Trimesh
    report: RepairReport
    name: str
    path: Path
    sha256: str
    scale: float = 1.0


def bundled_path(name: str) -> Path:
    """Path of a bundled object's OBJ file."""
    if name not in BUNDLED:
        raise InputError(f"unknown bundled object {name!r}; expected one of {', '.join(BUNDLED)}")
    return _DATA / f"{name}.obj"


def load(
    source: str | Path,
    tolerances: CleanTolerances | None = None,
    *,
    scale: float = 1.0,
    strict: bool = False,
) -> LoadedMesh:
    """Load a bundled object by name or a mesh file by path, and clean it.

    Parameters
    ----------
    source : str or Path
        ``"pawn"``, ``"nozzle"``, ``"cube"`` or a path to an OBJ/STL/PLY/OFF/glTF file.
    tolerances : CleanTolerances, optional
    scale : float
        Multiplies the file's coordinates to give metres (0.001 for a file in millimetres).
    strict : bool
        Refuse any open mesh (a hole filled or left open) instead of filling its holes.

    Returns
    -------
    LoadedMesh

    Raises
    ------
    InputError
        Missing file, unreadable or empty mesh, NaN/inf coordinates, nothing left after
        clean-up, a scale that is not a positive number, or (``strict``) a hole.
    """
    if not (isinstance(scale, int | float) and math.isfinite(scale) and scale > 0):
        raise InputError(f"scale must be a positive number, got {scale!r}")
    is_name = isinstance(source, str) and source in BUNDLED
    path = bundled_path(str(source)) if is_name else Path(source)
    if not path.is_file():
        raise InputError(f"mesh file not found: {path}")
    data = path.read_bytes()
    raw = _read(path)
    mesh, report = clean_mesh(np.asarray(raw.vertices) * scale, raw.faces, tolerances)
    if strict and (report.filled_holes or report.open_holes):
        holes = report.hole_edges + report.open_holes
        raise InputError(
            f"{path}: the mesh is open: {len(holes)} hole(s) ({_edges_text(holes)}) "
            "(without --strict they are filled where they can be)"
        )
    if report.open_holes or any(n > 4 for n in report.hole_edges):
        import warnings

        stands_in = (
            "its mass properties are its convex hull's, and the simulator's collision shape "
            "is convex parts of the open surface"
            if report.open_holes
            else "its mass properties and collision shape are those of the closed mesh"
        )
        warnings.warn(
            f"{path.name}: the mesh was open: {report.summary()}; {stands_in}",
            OpenMeshWarning,
            stacklevel=2,
        )
    name = str(source) if is_name else path.stem
    return LoadedMesh(mesh, report, name, path, hashlib.sha256(data).hexdigest(), float(scale))


class OpenMeshWarning(UserWarning):
    """A mesh with a hole larger than four edges was closed, or has a hole left open."""


def _read(path: Path) -> trimesh.Trimesh:
    if path.suffix.lower() not in _SUFFIXES:
        raise InputError(
            f"{path}: expected a mesh file ({', '.join(_SUFFIXES)}), got {path.suffix!r}"
        )
    try:
        loaded = trimesh.load(path, force="mesh", process=False)
    except ImportError:  # a parser's optional module: the file did not parse as the format
        raise InputError(f"{path}: not a readable {_FORMATS.get(path.suffix.lower())}") from None
    except Exception as exc:  # trimesh raises many types for malformed files
        raise InputError(
            f"{path}: not a readable {_FORMATS.get(path.suffix.lower())} ({exc})"
        ) from None
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise InputError(
            f"{path}: not a readable {_FORMATS.get(path.suffix.lower())} (no triangles found; "
            "expected a surface mesh)"
        )
    return loaded


def clean_mesh(
    vertices: object, faces: object, tolerances: CleanTolerances | None = None
) -> tuple[trimesh.Trimesh, RepairReport]:
    """Repair a triangle soup into an outward-wound mesh.

    Parameters
    ----------
    vertices : (v, 3) float, metres
    faces : (f, 3) int

    Returns
    -------
    mesh : trimesh.Trimesh
    report : RepairReport
    """
    tol = tolerances or CleanTolerances()
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    if v.ndim != 2 or v.shape[1] != 3 or f.ndim != 2 or f.shape[1] != 3 or len(f) == 0:
        raise InputError(f"expected (v, 3) vertices and (f, 3) faces, got {v.shape} and {f.shape}")
    if not np.all(np.isfinite(v)):
        raise InputError("mesh has NaN or inf vertex coordinates")
    if f.min() < 0 or f.max() >= len(v):
        raise InputError(f"faces index vertices 0..{len(v) - 1}, got {f.min()}..{f.max()}")
    mesh = trimesh.Trimesh(v, f, process=False)
    mesh.merge_vertices(merge_tex=True, merge_norm=True, digits_vertex=tol.merge_digits)
    merged = len(v) - len(mesh.vertices)
    faces_before = len(mesh.faces)
    keep = mesh.nondegenerate_faces(height=tol.degenerate_height) & mesh.unique_faces()
    mesh.update_faces(keep)
    mesh.remove_unreferenced_vertices()
    removed = faces_before - len(mesh.faces)
    if len(mesh.faces) == 0:
        raise InputError("mesh has no non-degenerate faces")
    # no silent repair in split: holes are filled below, and reported
    bodies, dropped = _drop_slivers(mesh.split(only_watertight=False, repair=False), tol)
    holes = [_fill_holes(body) for body in bodies]
    filled = [c for h in holes for c in h[0]]
    hole_edges = [n for h in holes for n in h[1]]
    left_open = [n for h in holes for n in h[2]]
    inverted = _orient_bodies(bodies)
    joined = trimesh.util.concatenate(bodies) if len(bodies) > 1 else bodies[0]
    # a fresh mesh: trimesh's repair steps can leave cached face normals of the old winding
    out = trimesh.Trimesh(joined.vertices.copy(), joined.faces.copy(), process=False)
    report = RepairReport(
        vertices_in=len(v),
        faces_in=len(f),
        merged_vertices=merged,
        removed_faces=removed,
        dropped_components=dropped,
        inverted_bodies=inverted,
        bodies=len(bodies),
        watertight=bool(out.is_watertight),
        filled_holes=tuple(filled),
        hole_edges=tuple(hole_edges),
        open_holes=tuple(left_open),
    )
    return out, report


def _boundary_loops(mesh: trimesh.Trimesh) -> list[np.ndarray]:
    """Each hole's boundary edges (edges used by one face only), (e, 2) vertex indices."""
    boundary = trimesh.grouping.group_rows(mesh.edges_sorted, require_count=1)
    if len(boundary) == 0:
        return []
    edges = mesh.edges_sorted[boundary]
    loops = trimesh.graph.connected_components(edges, nodes=np.unique(edges))
    out = []
    for loop in loops:
        members = set(int(v) for v in loop)
        out.append(edges[[int(a) in members for a in edges[:, 0]]])
    return out


def _centre(mesh: trimesh.Trimesh, edges: np.ndarray) -> tuple[float, float, float]:
    c = mesh.vertices[np.unique(edges)].mean(axis=0)
    return (float(c[0]), float(c[1]), float(c[2]))


def _fill_holes(
    body: trimesh.Trimesh,
) -> tuple[list[tuple[float, float, float]], list[int], list[int]]:
    """Close the body's holes: trimesh's for three or four edges, a fan of triangles around
    the centre of each simple loop of a larger hole's boundary. Returns the centres and edge
    counts of the loops closed, and the edge counts of the holes left open."""
    before = _boundary_loops(body)
    if not before:
        return [], [], []
    trimesh.repair.fill_holes(body)
    still = {frozenset(map(tuple, e.tolist())) for e in _boundary_loops(body)}
    small = [e for e in before if frozenset(map(tuple, e.tolist())) not in still]
    centres, sizes = [_centre(body, e) for e in small], [len(e) for e in small]
    left: list[int] = []
    for edges in _boundary_loops(body):
        cycles = _simple_cycles(edges)
        if cycles is None:
            left.append(len(edges))
            continue
        for cycle in cycles:
            centres.append(_centre(body, np.array([cycle])))
            sizes.append(len(cycle))
            _fan(body, cycle)
    return centres, sizes, left


def _simple_cycles(edges: np.ndarray) -> list[list[int]] | None:
    """A hole's boundary split into simple loops of vertices, in order; None when it cannot be.

    A boundary that passes twice through one vertex (a figure of eight, two holes touching at a
    corner) is two loops, each closed by its own fan. Every vertex of a closable boundary has an
    even number of boundary edges; one with an odd number (a non-manifold corner) cannot be.
    """
    neighbours: dict[int, list[tuple[int, int]]] = {}
    for k, (a, b) in enumerate(edges.tolist()):
        neighbours.setdefault(a, []).append((b, k))
        neighbours.setdefault(b, []).append((a, k))
    if any(len(n) % 2 for n in neighbours.values()):
        return None
    used = [False] * len(edges)
    cycles: list[list[int]] = []
    for start in neighbours:
        path, at = [start], {start: 0}
        while True:
            step = next(((b, k) for b, k in neighbours[path[-1]] if not used[k]), None)
            if step is None:  # even degrees: the walk is stuck only back at its start
                break
            b, k = step
            used[k] = True
            if b not in at:
                at[b] = len(path)
                path.append(b)
                continue
            cut = at[b]
            cycles.append(path[cut:])
            for v in path[cut + 1 :]:
                del at[v]
            path = path[: cut + 1]
    return cycles


def _fan(body: trimesh.Trimesh, cycle: list[int]) -> None:
    """Close a hole with triangles from its boundary to a new vertex at its centre (winding
    fixed afterwards with the rest of the body)."""
    v = np.asarray(body.vertices)
    centre = v[cycle].mean(axis=0)
    k = len(v)
    faces = [[cycle[i], cycle[(i + 1) % len(cycle)], k] for i in range(len(cycle))]
    body.vertices = np.vstack([v, centre])
    body.faces = np.vstack([np.asarray(body.faces), np.asarray(faces)])


def _drop_slivers(
    parts: list[trimesh.Trimesh], tol: CleanTolerances
) -> tuple[list[trimesh.Trimesh], int]:
    areas = np.array([p.area for p in parts])
    keep = areas >= tol.sliver_area_fraction * areas.sum()
    keep[int(np.argmax(areas))] = True
    return [p for p, k in zip(parts, keep, strict=True) if k], int(np.sum(~keep))


def _orient_bodies(bodies: list[trimesh.Trimesh]) -> int:
    """Make winding consistent per body; solids get positive volume, cavities negative."""
    with np.errstate(invalid="ignore", divide="ignore"):  # a flat body's centre of mass is 0/0
        return _orient(bodies)


def _orient(bodies: list[trimesh.Trimesh]) -> int:
    inverted = 0
    for body in bodies:
        trimesh.repair.fix_winding(body)
    for i, body in enumerate(bodies):
        inside = sum(
            1
            for j, other in enumerate(bodies)
            if j != i and other.is_watertight and _encloses(other, body)
        )
        want_positive = inside % 2 == 0
        if (body.volume > 0) != want_positive and abs(body.volume) > 0:
            body.invert()
            inverted += 1
    return inverted


def _encloses(outer: trimesh.Trimesh, body: trimesh.Trimesh) -> bool:
    """Whether ``body`` lies wholly inside ``outer`` (a cavity), not merely overlapping it.

    CAD exports often leave parts as separate, interpenetrating shells; only a shell whose every
    sampled vertex is inside another is a cavity.
    """
    lo, hi = outer.bounds
    if np.any(body.bounds[0] < lo) or np.any(body.bounds[1] > hi):
        return False
    step = max(1, len(body.vertices) // 32)
    return bool(np.all(outer.contains(body.vertices[::step])))
