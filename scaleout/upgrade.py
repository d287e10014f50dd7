"""Bringing a dataset of row version 1 to version 2: each row's candidate in the object frame.

Version 2 rows carry ``T_obj_tip``, the offered candidate's tip pose in the object frame, so that
what the pads meet (:mod:`analytic_planner.pad_geometry`) can be computed from the rows alone.
Version 1 rows name the candidate by its index into the object's cached candidates, which are
a property of the code that made them (a later planner may sample others). The upgrade takes
those candidates from the caller, checks them against the rows (every row of a scene must give
the same rigid believed object pose, ``T_world_tip @ inv(T_obj_tip)``), adds the column shard
by shard (atomically; an interrupted upgrade resumes) and sets the manifest's version last.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from sawyer_grasp_common.errors import InputError
from scaleout.jobs import row_schema
from scaleout.shards import MANIFEST, _pyarrow, _write_atomic, write_shard

#: The version this upgrade writes (the current :data:`scaleout.jobs.ROW_VERSION` when written).
UPGRADED_VERSION = 2
#: Largest disagreement of one scene's believed object poses, m (and unitless in rotation).
POSE_TOLERANCE = 1e-6


def add_tip_poses(folder: Path, poses_of: Callable[[int], np.ndarray | None]) -> int:
    """Upgrade the version-1 dataset in ``folder`` in place; the number of shards rewritten.

    Parameters
    ----------
    folder : Path
        A dataset folder whose manifest says ``row_version`` 1.
    poses_of : callable
        ``poses_of(object_index)`` -> (k, 4, 4) float: that object's candidates' tip poses in
        the object frame, as the code that made the dataset cached them; or None where they
        are not known (an object whose mesh now loads differently): its rows get NaN.

    Raises
    ------
    InputError
        The folder is not a version-1 dataset, or the poses given are not the rows' candidates.
    """
    folder = Path(folder)
    manifest = json.loads((folder / MANIFEST).read_text())
    if manifest.get("row_version") != 1:
        raise InputError(
            f"{folder}: expected a dataset of row version 1, got {manifest.get('row_version')!r}"
        )
    pa, schema, rewritten = _pyarrow(), row_schema(), 0
    for shard in sorted(folder.glob("shard-*.parquet")):
        table = pa.parquet.read_table(shard)
        if "T_obj_tip" in table.schema.names:
            continue  # done by an interrupted upgrade
        poses = _tip_poses(table, poses_of, shard.name)
        columns = {n: table[n] for n in table.schema.names}
        columns["T_obj_tip"] = pa.array(
            poses.reshape(-1, 16).tolist(), schema.field("T_obj_tip").type
        )
        new = pa.table({n: columns[n] for n in schema.names}, schema=schema)
        note = (table.schema.metadata or {}).get(b"note", b"").decode()
        write_shard(new.replace_schema_metadata({"note": note}), shard)
        rewritten += 1
    upgraded = {**manifest, "row_version": UPGRADED_VERSION}
    _write_atomic(folder / MANIFEST, json.dumps(upgraded, indent=2).encode())
    return rewritten


def _tip_poses(table: Any, poses_of: Callable[[int], np.ndarray | None], name: str) -> np.ndarray:
    """(n, 4, 4) float: each row's candidate pose, checked against its scene's other rows."""
    n = table.num_rows
    objects = np.asarray(table["object_index"].to_numpy(), dtype=np.int64)
    trials = np.asarray(table["trial"].to_numpy(), dtype=np.int64)
    index = np.asarray(table["candidate"].to_numpy(), dtype=np.int64)
    T_world_tip = np.asarray(table["T_world_tip"].to_pylist(), dtype=float).reshape(n, 4, 4)
    out = np.zeros((n, 4, 4))
    for o in np.unique(objects):
        rows = np.flatnonzero(objects == o)
        given = poses_of(int(o))
        if given is None:
            out[rows] = np.nan
            continue
        cands = np.asarray(given, dtype=float)
        if index[rows].max() >= len(cands):
            raise InputError(
                f"{name}: object {o}'s rows name candidate {index[rows].max()}, the poses given "
                f"have {len(cands)}: not the candidates the dataset was made with"
            )
        out[rows] = cands[index[rows]]
    known = np.isfinite(out).all(axis=(1, 2))
    believed = np.full_like(out, np.nan)
    believed[known] = T_world_tip[known] @ np.linalg.inv(out[known])
    for key in set(zip(objects[known].tolist(), trials[known].tolist(), strict=True)):
        rows = np.flatnonzero((objects == key[0]) & (trials == key[1]))
        if np.abs(believed[rows] - believed[rows[0]]).max() > POSE_TOLERANCE:
            raise InputError(
                f"{name}: the poses given put scene {key} of the rows at more than one object "
                "pose: not the candidates the dataset was made with"
            )
    return out
