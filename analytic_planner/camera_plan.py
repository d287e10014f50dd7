"""Planning on what the camera saw (``sawyer-grasp plan --from-camera RECORD``).

A ``sawyer-grasp perceive --out RECORD`` file holds an estimate of the object: for a box its
size and the pose of its centre, for a known mesh the pose of the mesh. The planner plans on
that geometry in its own frame (a box of the estimated size centred at the origin, or the known
mesh), and the plan file carries a ``camera`` block with the estimated pose, so that
``sawyer-grasp simulate --plan`` executes the grasps on the true object of the seeded scene
through the estimate, as a robot would.
"""

from __future__ import annotations

import hashlib
import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from meshes.loader import LoadedMesh
from sawyer_grasp_common.errors import InputError


def read_record(path: str | Path) -> dict[str, Any]:
    """A perception record, checked.

    Raises
    ------
    InputError
        Unreadable, or missing the scene, the estimate's size or its pose.
    """
    try:
        record = json.loads(Path(path).read_text())
        est = record["estimate"]
        size = np.asarray(est["size_m"], dtype=float)
        T = np.asarray(est["T_world_obj"], dtype=float)
        scene = str(record["scene"])
        seed = record["seed"]
    except FileNotFoundError:
        raise InputError(f"--from-camera {path}: no such file") from None
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise InputError(f"--from-camera {path}: not a perception record ({err})") from None
    if size.shape != (3,) or T.shape != (4, 4) or not (np.all(np.isfinite(T)) and scene):
        raise InputError(f"--from-camera {path}: the estimate needs size_m (3) and a 4x4 pose")
    if np.any(size <= 0):
        raise InputError(f"--from-camera {path}: the estimated size must be > 0, got {size}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError(f"--from-camera {path}: seed must be a whole number >= 0, got {seed!r}")
    from analytic_planner.poses import check_rigid

    try:
        check_rigid(T, "the estimate's T_world_obj")
    except InputError as err:
        raise InputError(f"--from-camera {path}: {err}") from None
    return dict(record)


def camera_mesh(record: dict[str, Any], out: Path) -> tuple[LoadedMesh, bytes | None]:
    """The geometry to plan on and, for a box, the STL bytes to write beside the plan (at the
    returned mesh's ``path``: ``<out>.estimate.stl``)."""
    import trimesh

    import meshes

    if record["scene"] != "cube":  # a registered known mesh
        return meshes.load(meshes.bundled_path(record["scene"])), None
    size = np.asarray(record["estimate"]["size_m"], dtype=float)
    box, report = meshes.clean_mesh(*_box_soup(trimesh.creation.box(extents=size)))
    buffer = io.BytesIO()
    box.export(buffer, file_type="stl")
    data = buffer.getvalue()
    path = out.with_suffix(".estimate.stl").resolve()
    name = f"{record['scene']} estimate"
    loaded = LoadedMesh(box, report, name, path, hashlib.sha256(data).hexdigest())
    return loaded, data


def _box_soup(box: Any) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(box.vertices), np.asarray(box.faces)


def camera_block(record: dict[str, Any], record_path: str | Path) -> dict[str, Any]:
    """The plan file's ``camera`` block: where the estimate came from and its pose."""
    return {
        "record": str(Path(record_path).resolve()),
        "scene": record["scene"],
        "seed": int(record["seed"]),
        "noise": bool(record.get("camera", {}).get("noise", True)),
        "T_world_obj": np.asarray(record["estimate"]["T_world_obj"], dtype=float).tolist(),
    }
