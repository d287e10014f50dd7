"""Plan files: the JSON hand-off from the planner to the simulator, the env and the robot.

Schema ``sawyer-grasp/plan`` version 1 (documented in the README)::

    {
      "schema": "sawyer-grasp/plan", "version": 1, "created_by": "sawyer-grasp 0.1.0",
      "object": {"name": ..., "mesh_path": ..., "mesh_sha256": ..., "table_z": ...},
      "units": {"length": "m", "force": "N", "angle": "rad"},
      "frames": {"poses": "T_obj_tip: tip pose in the object frame, 4x4 row-major"},
      "metric": ..., "seed": ..., "planner": {...}, "grasp_model": {...}, "gripper": {...},
      "grasps": [
        {"rank": 0, "contacts": [[x, y, z], [x, y, z]], "normals": [[...], [...]],
         "width": ..., "T_obj_tip": [[...] x 4], "pregrasp_offset": ...,
         "scores": {"force_closure": ..., "gravity_resistance": ... or null, "ferrari_canny": ...,
                    "ferrari_canny_mc": ..., "robust_force_closure": ...,
                    "robust_force_closure_stderr": ...}}
      ]
    }

Files are written atomically (a temporary file renamed into place), so a failed run never leaves
a partial plan.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from analytic_planner._types import FloatArray

if TYPE_CHECKING:
    from meshes import LoadedMesh

SCHEMA = "sawyer-grasp/plan"
VERSION = 1
SCORE_KEYS = (
    "force_closure",
    "gravity_resistance",
    "ferrari_canny",
    "ferrari_canny_mc",
    "robust_force_closure",
    "robust_force_closure_stderr",
)


@dataclass(frozen=True)
class PlannedGrasp:
    """One grasp of a plan.

    Attributes
    ----------
    contacts, normals : (2, 3) float
        Contacts (metres) and outward normals, object frame.
    width : float
        Contact distance, metres.
    T_obj_tip : (4, 4) float
        Tip pose in the object frame.
    pregrasp_offset : float
        Pre-grasp distance behind the grasp along the tip's z axis, metres.
    scores : dict
        The keys of :data:`SCORE_KEYS`; gravity resistance is ``inf`` when infeasible.
    """

    contacts: FloatArray
    normals: FloatArray
    width: float
    T_obj_tip: FloatArray
    pregrasp_offset: float
    scores: dict[str, float]

    @property
    def T_obj_pregrasp(self) -> FloatArray:
        """(4, 4) float: the pre-grasp pose, backed off along the approach axis."""
        T = self.T_obj_tip.copy()
        T[:3, 3] -= self.pregrasp_offset * T[:3, 2]
        return T


@dataclass(frozen=True)
class Plan:
    """A plan file's content.

    Attributes
    ----------
    object_name, mesh_path, mesh_sha256 : str
    table_z : float
        Table height in the object frame, metres.
    metric : str
        Ranking metric.
    seed : int or None
    settings : dict
        ``planner``, ``grasp_model`` and ``gripper`` configuration as plain values.
    grasps : list of PlannedGrasp
        Best first.
    """

    object_name: str
    mesh_path: str
    mesh_sha256: str
    table_z: float
    metric: str
    seed: int | None
    settings: dict[str, Any]
    grasps: list[PlannedGrasp]


def config_dict(config: object) -> dict[str, Any]:
    """A frozen dataclass config as JSON-ready values."""
    assert dataclasses.is_dataclass(config) and not isinstance(config, type)
    return json.loads(json.dumps(dataclasses.asdict(config), default=float))  # type: ignore[no-any-return]


def _score_out(value: float | bool) -> float | bool | None:
    if isinstance(value, bool | np.bool_):
        return bool(value)
    return None if not math.isfinite(float(value)) else float(value)


def plan_to_json(plan: Plan) -> dict[str, Any]:
    """The JSON document of a plan (see the module docstring)."""
    from analytic_planner import __version__

    return {
        "schema": SCHEMA,
        "version": VERSION,
        "created_by": f"sawyer-grasp {__version__}",
        "object": {
            "name": plan.object_name,
            "mesh_path": plan.mesh_path,
            "mesh_sha256": plan.mesh_sha256,
            "table_z": plan.table_z,
        },
        "units": {"length": "m", "force": "N", "angle": "rad"},
        "frames": {"poses": "T_obj_tip: tip pose in the object frame, 4x4 row-major"},
        "metric": plan.metric,
        "seed": plan.seed,
        **plan.settings,
        "grasps": [
            {
                "rank": rank,
                "contacts": g.contacts.tolist(),
                "normals": g.normals.tolist(),
                "width": g.width,
                "T_obj_tip": g.T_obj_tip.tolist(),
                "pregrasp_offset": g.pregrasp_offset,
                "scores": {k: _score_out(g.scores[k]) for k in SCORE_KEYS},
            }
            for rank, g in enumerate(plan.grasps)
        ],
    }


def save_plan(plan: Plan, path: str | Path) -> None:
    """Write a plan file atomically."""
    text = json.dumps(plan_to_json(plan), indent=1) + "\n"
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load_plan(path: str | Path) -> Plan:
    """Read and validate a plan file.

    Raises
    ------
    ValueError
        Not JSON, another schema or version, or malformed grasps.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"plan file not found: {path}")
    try:
        doc = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not a JSON plan file ({exc})") from None
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        raise ValueError(f"{path}: expected schema {SCHEMA!r}, got {doc.get('schema')!r}")
    if doc.get("version") != VERSION:
        raise ValueError(f"{path}: expected plan version {VERSION}, got {doc.get('version')!r}")
    try:
        obj = doc["object"]
        grasps = [_grasp_in(g) for g in doc["grasps"]]
        settings = {k: doc[k] for k in ("planner", "grasp_model", "gripper")}
        return Plan(
            str(obj["name"]),
            str(obj["mesh_path"]),
            str(obj["mesh_sha256"]),
            float(obj["table_z"]),
            str(doc["metric"]),
            doc.get("seed"),
            settings,
            grasps,
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"{path}: malformed plan ({type(exc).__name__}: {exc})") from None


def _grasp_in(g: dict[str, Any]) -> PlannedGrasp:
    contacts = np.asarray(g["contacts"], dtype=np.float64)
    normals = np.asarray(g["normals"], dtype=np.float64)
    T = np.asarray(g["T_obj_tip"], dtype=np.float64)
    if contacts.shape != (2, 3) or normals.shape != (2, 3) or T.shape != (4, 4):
        raise ValueError("contacts and normals must be 2x3 and T_obj_tip 4x4")
    scores = {
        k: (np.inf if g["scores"][k] is None and k == "gravity_resistance" else g["scores"][k])
        for k in SCORE_KEYS
    }
    return PlannedGrasp(
        contacts, normals, float(g["width"]), T, float(g["pregrasp_offset"]), scores
    )


def load_plan_mesh(plan: Plan, override: str | Path | None = None) -> LoadedMesh:
    """The mesh a plan was made for: ``override`` when given, else the plan's ``mesh_path``, else
    (when that file is gone, e.g. on another machine) the bundled object of the plan's name.

    Compare ``.sha256`` with ``plan.mesh_sha256`` to know whether it is the same mesh.
    """
    import meshes

    if override is not None:
        return meshes.load(override)
    source = Path(plan.mesh_path)
    if not source.is_file() and plan.object_name in meshes.BUNDLED:
        source = meshes.bundled_path(plan.object_name)
    return meshes.load(source)
