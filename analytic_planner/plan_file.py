"""Plan files: the JSON hand-off from the planner to the simulator, the env and the robot.

Schema ``sawyer-grasp/plan`` version 1 (documented in the README)::

    {
      "schema": "sawyer-grasp/plan", "version": 1, "created_by": "sawyer-grasp 0.1.0",
      "object": {"name": ..., "mesh_path": ..., "mesh_sha256": ..., "mesh_scale": ...,
                 "table_z": ...},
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

Optional blocks: ``robot`` (``plan --robot sawyer``: ``T_base_obj``, the object's pose in the
robot base frame the grasps were checked at, ``yaw_deg``, ``table_z`` and ``place``; ``simulate``
puts the object there), ``camera`` (``plan --from-camera``) and ``learned``.

``mesh_path`` is absolute when written; a relative one (older files) is resolved against the plan
file's folder, then the working folder. ``mesh_scale`` (metres per mesh-file unit; 1 when absent)
is applied when the mesh is loaded again. Files are written atomically (a temporary file renamed
into place, with the permissions the umask gives), so a failed run never leaves a partial plan.
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from analytic_planner._types import FloatArray
from analytic_planner.outputs import atomic_outputs
from analytic_planner.poses import check_rigid
from sawyer_grasp_common.errors import InputError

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
        ``mesh_path`` as resolved when the plan was read (see the module docstring).
    table_z : float
        Table height in the object frame, metres.
    metric : str
        Ranking metric.
    seed : int or None
    settings : dict
        ``planner``, ``grasp_model`` and ``gripper`` configuration as plain values.
    grasps : list of PlannedGrasp
        Best first.
    mesh_scale : float
        Metres per unit of the mesh file.
    """

    object_name: str
    mesh_path: str
    mesh_sha256: str
    table_z: float
    metric: str
    seed: int | None
    settings: dict[str, Any]
    grasps: list[PlannedGrasp]
    mesh_scale: float = 1.0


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
            "mesh_scale": plan.mesh_scale,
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
    text = plan_text(plan)
    with atomic_outputs() as out:
        out.write_text(path, text)


def plan_text(plan: Plan) -> str:
    """The plan file's text: strict JSON (no NaN or Infinity)."""
    return json.dumps(plan_to_json(plan), indent=1, allow_nan=False) + "\n"


def load_plan(path: str | Path) -> Plan:
    """Read and validate a plan file.

    Raises
    ------
    InputError
        Not JSON, another schema or version, malformed or empty grasps, a number that is not
        finite, or a ``T_obj_tip`` that is not a rigid transform.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"plan file not found: {path}")
    try:
        doc = json.loads(path.read_text(), parse_constant=_refuse_constant)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: not a JSON plan file ({exc})") from None
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None
    if not isinstance(doc, dict):
        raise InputError(f"{path}: expected a JSON object, got a JSON {type(doc).__name__}")
    if doc.get("schema") != SCHEMA:
        raise InputError(f"{path}: expected schema {SCHEMA!r}, got {doc.get('schema')!r}")
    if doc.get("version") != VERSION:
        raise InputError(f"{path}: expected plan version {VERSION}, got {doc.get('version')!r}")
    try:
        return _plan_in(doc, path)
    except InputError as exc:
        raise InputError(f"{path}: {exc}") from None
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        what = f"missing key {exc}" if isinstance(exc, KeyError) else f"{exc}"
        raise InputError(f"{path}: malformed plan ({what})") from None


def _refuse_constant(name: str) -> float:
    raise InputError(f"{name} is not a number (the plan must be strict JSON)")


def _plan_in(doc: dict[str, Any], path: Path) -> Plan:
    obj = doc["object"]
    if not isinstance(doc["grasps"], list) or not doc["grasps"]:
        raise InputError("the plan has no grasps")
    grasps = []
    for rank, g in enumerate(doc["grasps"]):
        try:
            grasps.append(_grasp_in(g))
        except InputError as exc:
            raise InputError(f"grasp {rank}: {exc}") from None
    settings = {k: doc[k] for k in ("planner", "grasp_model", "gripper")}
    settings.update({k: doc[k] for k in ("camera", "learned", "robot") if k in doc})
    for key, value in settings.items():
        if not isinstance(value, dict):
            raise InputError(f"{key!r} must be a JSON object, got {value!r}")
    if "robot" in settings:
        from analytic_planner.poses import check_rigid

        try:
            T = np.asarray(settings["robot"]["T_base_obj"], dtype=float)
        except (KeyError, TypeError, ValueError):
            T = np.zeros(0)
        if T.shape != (4, 4):
            raise InputError("the robot block needs T_base_obj, a 4x4 pose")
        try:
            check_rigid(T, "T_base_obj")
        except InputError as exc:
            raise InputError(f"the robot block's {exc}") from None
    from analytic_planner.gripper import GripperSpec

    GripperSpec.from_settings(settings["gripper"])  # refuses unknown keys and bad values
    scale = _finite(obj.get("mesh_scale", 1.0), "mesh_scale")
    if scale <= 0:
        raise InputError(f"mesh_scale must be > 0, got {scale}")
    return Plan(
        str(obj["name"]),
        _resolve_mesh_path(str(obj["mesh_path"]), path),
        str(obj["mesh_sha256"]),
        _finite(obj["table_z"], "table_z"),
        str(doc["metric"]),
        doc.get("seed"),
        settings,
        grasps,
        scale,
    )


def _resolve_mesh_path(mesh_path: str, plan_path: Path) -> str:
    p = Path(mesh_path)
    if p.is_absolute():
        return mesh_path
    beside = plan_path.resolve().parent / p
    return str(beside if beside.is_file() or not p.is_file() else p.resolve())


def _finite(value: object, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InputError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def _score_in(key: str, value: object) -> float | bool:
    """A score as written by :func:`plan_to_json`: force closure a boolean; gravity resistance
    a number or null (infeasible: inf); the rest numbers."""
    if key == "force_closure":
        if not isinstance(value, bool):
            raise InputError(f"scores.force_closure must be true or false, got {value!r}")
        return value
    if value is None and key == "gravity_resistance":
        return math.inf
    return _finite(value, f"scores.{key}")


def _grasp_in(g: dict[str, Any]) -> PlannedGrasp:
    contacts = np.asarray(g["contacts"], dtype=np.float64)
    normals = np.asarray(g["normals"], dtype=np.float64)
    T = np.asarray(g["T_obj_tip"], dtype=np.float64)
    if contacts.shape != (2, 3) or normals.shape != (2, 3) or T.shape != (4, 4):
        raise InputError("contacts and normals must be 2x3 and T_obj_tip 4x4")
    if not (np.isfinite(contacts).all() and np.isfinite(normals).all()):
        raise InputError("contacts and normals must be finite numbers")
    check_rigid(T, "T_obj_tip")
    scores = {k: _score_in(k, g["scores"][k]) for k in SCORE_KEYS}
    width = _finite(g["width"], "width")
    return PlannedGrasp(
        contacts, normals, width, T, _finite(g["pregrasp_offset"], "offset"), scores
    )


def load_plan_mesh(
    plan: Plan, override: str | Path | None = None, scale: float | None = None
) -> LoadedMesh:
    """The mesh a plan was made for: ``override`` when given, else the plan's ``mesh_path``, else
    (when that file is gone, e.g. on another machine) the bundled object of the plan's name;
    loaded at ``scale`` (default: the plan's ``mesh_scale``).

    Compare ``.sha256`` and ``.scale`` with the plan's to know whether it is the same mesh.
    """
    import meshes

    factor = plan.mesh_scale if scale is None else scale
    if override is not None:
        return meshes.load(override, scale=factor)
    source = Path(plan.mesh_path)
    if not source.is_file() and plan.object_name in meshes.BUNDLED:
        source = meshes.bundled_path(plan.object_name)
    return meshes.load(source, scale=factor)
