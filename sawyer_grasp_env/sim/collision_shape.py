"""The object's collision shape: a convex decomposition whose fit to the mesh is measured.

Bullet collides convex parts, not the mesh. A coarse decomposition puts the pads on surfaces
that are not there, so each decomposition is measured (:func:`meshes.convex_fit.compound_fit`)
and refined along a ladder of finer settings until the 95th percentile of its distance from the
mesh is within :attr:`DecompositionConfig.tolerance`. Every part is first simplified to at
most :attr:`DecompositionConfig.max_part_vertices` vertices (:func:`meshes.hull.simplify_hull`),
so the fit measured is the fit of what Bullet collides. The result is cached under a key of the
mesh, the decomposer and all its settings, with the fit in a JSON sidecar that is printed the
first time the shape is built.
"""

from __future__ import annotations

import hashlib
import json
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from meshes.convex_fit import CompoundFit, compound_fit
from meshes.hull import simplify_hull
from sawyer_grasp_common.errors import InputError
from sawyer_grasp_env.sim.config import DecompositionConfig
from sawyer_grasp_env.sim.process import atomic_write_text, quiet_stdout


@dataclass(frozen=True)
class CollisionShape:
    """A cached collision compound of one mesh.

    Attributes
    ----------
    path : Path
        OBJ with one ``o`` object per convex part (to look at, or load as one compound).
    method : str
        What made it: ``"hull"``, ``"coacd threshold=..."`` (``"... remesh=N"`` for a dense mesh)
        or ``"vhacd resolution=..."``.
    fit : CompoundFit
    seconds : float
        Time the decomposition and its measurements took.
    within_tolerance : bool
    """

    path: Path
    method: str
    fit: CompoundFit
    seconds: float
    within_tolerance: bool

    @property
    def part_paths(self) -> list[Path]:
        """One OBJ per convex part (a URDF gives each its own collision element)."""
        return sorted(self.path.parent.glob(f"{self.path.stem}-part*.obj"))

    def describe(self) -> str:
        """One line for the user."""
        verdict = "" if self.within_tolerance else " (coarser than the tolerance: best found)"
        return f"{self.method}: {self.fit.describe()}{verdict}, {self.seconds:.1f} s"


def mesh_digest(mesh: trimesh.Trimesh) -> str:
    """16 hex digits of the mesh's vertices and faces."""
    h = hashlib.sha256(np.ascontiguousarray(mesh.vertices).tobytes())
    h.update(np.ascontiguousarray(mesh.faces).tobytes())
    return h.hexdigest()[:16]


#: Bump when the way compounds are built changes, so old cache entries are not reused.
_RECIPE_VERSION = 3


def is_dense(mesh: trimesh.Trimesh, cfg: DecompositionConfig) -> bool:
    """Whether ``mesh`` gets CoACD's finer re-meshing (see ``DecompositionConfig.dense_faces``)."""
    return len(mesh.faces) > cfg.dense_faces


def _cache_key(mesh: trimesh.Trimesh, cfg: DecompositionConfig) -> str:
    """The settings that build this mesh's compound, with the mesh's digest, hashed.

    The re-meshing of dense meshes enters only the keys of dense meshes: the others are built
    exactly as before it existed, and keep their cache entries.
    """
    recipe = asdict(cfg)
    dense = {name: recipe.pop(name) for name in ("dense_faces", "dense_resolution")}
    if is_dense(mesh, cfg):
        recipe["coacd_preprocess_resolution"] = dense["dense_resolution"]
    settings = json.dumps({"v": _RECIPE_VERSION, **recipe}, sort_keys=True)
    return hashlib.sha256((mesh_digest(mesh) + settings).encode()).hexdigest()[:16]


def collision_shape(
    mesh: trimesh.Trimesh,
    folder: Path,
    config: DecompositionConfig | None = None,
    client: Any = None,
    announce: Callable[[str], None] | None = None,
) -> CollisionShape:
    """The mesh's fitted collision compound, from ``folder``'s cache or built now.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Outward-wound, metres.
    folder : Path
        Cache folder.
    client : PyBullet client, optional
        Needed only for V-HACD.
    announce : callable, optional
        Receives one line describing a newly built shape (default: print to stderr).
    """
    cfg = config or DecompositionConfig()
    key = _cache_key(mesh, cfg)
    path, meta = folder / f"collision-{key}.obj", folder / f"collision-{key}.json"
    if path.exists() and meta.exists():
        return _read_meta(path, meta)
    start = time.perf_counter()
    method, parts, fit = _decompose(mesh, cfg, client)
    shape = CollisionShape(path, method, fit, time.perf_counter() - start, fit.p95 <= cfg.tolerance)
    _write_parts(path, parts)
    for i, part in enumerate(parts):
        _write_parts(path.with_name(f"{path.stem}-part{i:03d}.obj"), [part])
    atomic_write_text(meta, json.dumps(_meta_dict(shape), indent=2))
    (announce or _to_stderr)(f"collision shape built: {shape.describe()}")
    return shape


def is_cached(
    mesh: trimesh.Trimesh, folder: Path, config: DecompositionConfig | None = None
) -> bool:
    """Whether :func:`collision_shape` would read this mesh's compound from ``folder``."""
    key = _cache_key(mesh, config or DecompositionConfig())
    return (folder / f"collision-{key}.obj").exists() and (
        folder / f"collision-{key}.json"
    ).exists()


def _to_stderr(line: str) -> None:
    print(line, file=sys.stderr)


def _decompose(
    mesh: trimesh.Trimesh, cfg: DecompositionConfig, client: Any
) -> tuple[str, list[trimesh.Trimesh], CompoundFit]:
    """Coarse to fine until the fit is within tolerance; the best found otherwise."""
    rng = np.random.default_rng(0)  # the fit is a property of the shape: a fixed sample
    hull = mesh.convex_hull
    if mesh.is_watertight and mesh.volume >= cfg.convex_volume_ratio * hull.volume:
        parts, margins = _simplified([hull], cfg)
        fit = compound_fit(mesh, parts, samples=cfg.fit_samples, rng=rng, margins=margins)
        return "hull", parts, fit
    best: tuple[str, list[trimesh.Trimesh], CompoundFit] | None = None
    for label, run in _ladder(mesh, cfg, client):
        parts, margins = _simplified(run(), cfg)
        fit = compound_fit(mesh, parts, samples=cfg.fit_samples, rng=rng, margins=margins)
        if best is None or fit.p95 < best[2].p95:
            best = (label, parts, fit)
        if fit.p95 <= cfg.tolerance:
            break
    assert best is not None  # the ladders are not empty (checked by the config)
    return best


def _simplified(
    parts: list[trimesh.Trimesh], cfg: DecompositionConfig
) -> tuple[list[trimesh.Trimesh], list[float]]:
    """The parts simplified to the configured vertex count, and each one's error, m."""
    simple = [simplify_hull(p, cfg.max_part_vertices, cfg.part_tolerance) for p in parts]
    return [s.part for s in simple], [s.error for s in simple]


def _ladder(
    mesh: trimesh.Trimesh, cfg: DecompositionConfig, client: Any
) -> list[tuple[str, Callable[[], list[trimesh.Trimesh]]]]:
    method = cfg.method
    if method == "coacd":
        try:
            import coacd  # noqa: F401
        except ImportError:
            _to_stderr("note: coacd is not installed; using V-HACD (pip install coacd)")
            method = "vhacd"
    if method == "coacd":
        remesh = f" remesh={cfg.dense_resolution}" if is_dense(mesh, cfg) else ""
        return [
            (f"coacd threshold={t:g}{remesh}", partial(_run_coacd, mesh, t, cfg))
            for t in cfg.coacd_thresholds
        ]
    if client is None:
        raise InputError("V-HACD needs a PyBullet client")
    return [
        (f"vhacd resolution={r:g}", partial(_run_vhacd, mesh, client, r, cfg.vhacd_concavity))
        for r in cfg.vhacd_resolutions
    ]


def _run_coacd(
    mesh: trimesh.Trimesh, threshold: float, cfg: DecompositionConfig
) -> list[trimesh.Trimesh]:
    import coacd

    coacd.set_log_level("error")
    remesh = {"preprocess_mode": "on", "preprocess_resolution": cfg.dense_resolution}
    result = coacd.run_coacd(
        coacd.Mesh(np.asarray(mesh.vertices), np.asarray(mesh.faces)),
        threshold=threshold,
        mcts_iterations=cfg.coacd_mcts_iterations,
        mcts_max_depth=cfg.coacd_mcts_depth,
        mcts_nodes=cfg.coacd_mcts_nodes,
        seed=0,
        **(remesh if is_dense(mesh, cfg) else {}),
    )
    return part_hulls(result)


def part_hulls(parts: list[tuple[np.ndarray, np.ndarray]]) -> list[trimesh.Trimesh]:
    """The convex hull of each decomposition part (vertices (v, 3), faces (f, 3)); a part with
    no volume (fewer than four points off one plane: CoACD returns such slivers on some meshes,
    random_urdfs 244 among them) is left out, as it cannot collide as a solid."""
    hulls = []
    for v, f in parts:
        points = np.unique(np.asarray(v, dtype=np.float64), axis=0)
        if len(points) < 4:
            continue
        spread = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
        if spread[-1] <= 1e-9 * max(float(spread[0]), 1e-12):
            continue
        hulls.append(trimesh.Trimesh(np.asarray(v), np.asarray(f)).convex_hull)
    return hulls


def _run_vhacd(
    mesh: trimesh.Trimesh, client: Any, resolution: int, concavity: float
) -> list[trimesh.Trimesh]:

    with tempfile.TemporaryDirectory() as tmp:
        src, out = Path(tmp) / "source.obj", Path(tmp) / "parts.obj"
        src.write_text(trimesh.exchange.obj.export_obj(mesh))
        with quiet_stdout():  # V-HACD prints its progress from C
            client.vhacd(
                str(src),
                str(out),
                str(Path(tmp) / "log.txt"),
                resolution=resolution,
                concavity=concavity,
                maxNumVerticesPerCH=128,
            )
        return read_parts(out)


def read_parts(path: Path) -> list[trimesh.Trimesh]:
    """Convex parts of an OBJ with one ``o`` object per part (V-HACD's and our format)."""
    groups: list[list[int]] = []
    vertices: list[list[float]] = []
    for line in Path(path).read_text().splitlines():
        if line.startswith("o ") or (line.startswith("v ") and not groups):
            groups.append([])
        if line.startswith("v "):
            vertices.append([float(x) for x in line.split()[1:4]])
            groups[-1].append(len(vertices) - 1)
    V = np.asarray(vertices, dtype=np.float64)
    return [trimesh.Trimesh(V[g]).convex_hull for g in groups if len(g) >= 4]


def _write_parts(path: Path, parts: list[trimesh.Trimesh]) -> None:
    lines, offset = [], 1
    for i, part in enumerate(parts):
        lines.append(f"o part_{i}")
        lines.extend(f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in part.vertices)
        lines.extend(f"f {a + offset} {b + offset} {c + offset}" for a, b, c in part.faces)
        offset += len(part.vertices)
    atomic_write_text(path, "\n".join(lines) + "\n")


def _meta_dict(shape: CollisionShape) -> dict[str, object]:
    return {
        "method": shape.method,
        "fit_m": shape.fit._asdict(),
        "seconds": shape.seconds,
        "within_tolerance": shape.within_tolerance,
    }


def _read_meta(path: Path, meta: Path) -> CollisionShape:
    data = json.loads(meta.read_text())
    fit = CompoundFit(**data["fit_m"])
    return CollisionShape(
        path, data["method"], fit, float(data["seconds"]), bool(data["within_tolerance"])
    )
