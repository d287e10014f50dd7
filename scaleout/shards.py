"""A dataset folder of Parquet shards, one per task, written atomically and resumable.

Layout of ``DATASET/``: ``manifest.json`` (the job's settings: a re-run with other settings is
refused rather than mixed in), ``shard-NNNNN.parquet`` per task (NNNNN the task index) and
``summary.json`` (rows, objects, success rate, failure kinds, wall time of all runs so far). A
shard is written to a temporary name and renamed, so a file under its final name is complete;
a re-run skips the tasks whose shard exists. A task with no rows (an object the gripper cannot
grasp) still writes its shard, empty, with the reason in the file's metadata.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sawyer_grasp_common.errors import InputError

MANIFEST = "manifest.json"
SUMMARY = "summary.json"


def _pyarrow() -> Any:
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        raise InputError("datasets need pyarrow: pip install pyarrow") from None
    return pyarrow


class ShardStore:
    """The shards of one dataset folder.

    Parameters
    ----------
    folder : Path
    settings : mapping
        JSON-ready description of the job (object set, seeds, counts, versions); stored in the
        manifest on the first run and compared on every later one.
    schema : pyarrow.Schema
        Columns of every shard.

    Raises
    ------
    InputError
        The folder holds a dataset made with other settings, or is not a folder.
    """

    def __init__(self, folder: Path, settings: Mapping[str, Any], schema: Any) -> None:
        self.folder = Path(folder)
        self.schema = schema
        if self.folder.exists() and not self.folder.is_dir():
            raise InputError(f"--out {self.folder}: not a folder")
        self.folder.mkdir(parents=True, exist_ok=True)
        manifest = self.folder / MANIFEST
        wanted = json.loads(json.dumps(dict(settings)))
        if manifest.exists():
            found = json.loads(manifest.read_text())
            if found != wanted:
                diff = sorted(k for k in set(found) | set(wanted) if found.get(k) != wanted.get(k))
                raise InputError(
                    f"{self.folder} holds a dataset made with other settings ({', '.join(diff)} "
                    "differ): use another --out, or the same settings to resume"
                )
        else:
            _write_atomic(manifest, json.dumps(wanted, indent=2).encode())

    def path(self, index: int) -> Path:
        """Where task ``index``'s shard lives."""
        return self.folder / f"shard-{index:05d}.parquet"

    def done(self, index: int) -> bool:
        """Whether task ``index`` has its shard."""
        return self.path(index).exists()

    def write(self, index: int, columns: Mapping[str, Sequence[Any]], note: str = "") -> None:
        """Write task ``index``'s rows (column name -> values), ``note`` in the metadata."""
        pa = _pyarrow()
        table = pa.table({n: columns.get(n, []) for n in self.schema.names}, schema=self.schema)
        write_shard(table.replace_schema_metadata({"note": note}), self.path(index))


def write_shard(table: Any, path: Path) -> None:
    """Write a pyarrow ``table`` to the Parquet file ``path``: to a temporary name, renamed."""
    pa = _pyarrow()
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".shard-", suffix=".tmp")
    os.close(fd)
    try:
        pa.parquet.write_table(table, tmp)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def read_dataset(folder: Path) -> Any:
    """All shards of a dataset folder as one pyarrow Table, rows in task order.

    Raises
    ------
    InputError
        No manifest or no shard in the folder.
    """
    pa = _pyarrow()
    folder = Path(folder)
    if not (folder / MANIFEST).is_file():
        raise InputError(f"{folder}: not a dataset folder (no {MANIFEST})")
    shards = sorted(folder.glob("shard-*.parquet"))
    if not shards:
        raise InputError(f"{folder}: the dataset has no shards yet")
    return pa.concat_tables([pa.parquet.read_table(s) for s in shards])


def shard_notes(folder: Path) -> dict[int, str]:
    """The non-empty notes of a dataset's shards, by task index."""
    pa = _pyarrow()
    out = {}
    for s in sorted(Path(folder).glob("shard-*.parquet")):
        meta = pa.parquet.read_schema(s).metadata or {}
        note = meta.get(b"note", b"").decode()
        if note:
            out[int(s.stem.split("-")[1])] = note
    return out


def summarize(folder: Path, seconds: float) -> dict[str, Any]:
    """What a dataset folder holds, written to its ``summary.json``, and returned.

    Parameters
    ----------
    folder : Path
    seconds : float
        Wall time of the run that just ended, s; added to the earlier runs' (a resumed dataset
        counts every run that wrote to it).

    Returns
    -------
    dict
        ``shards`` written of ``tasks`` (from the manifest's object or episode count),
        ``objects_with_rows``, ``rows``, ``success_rate`` and ``failures`` (count per kind),
        ``wall_seconds`` and ``runs``.
    """
    pa = _pyarrow()
    folder = Path(folder)
    settings = json.loads((folder / MANIFEST).read_text())
    earlier = folder / SUMMARY
    before = json.loads(earlier.read_text()) if earlier.is_file() else {}
    shards = sorted(folder.glob("shard-*.parquet"))
    columns = ["object", "success", "failure"]
    table = pa.concat_tables([pa.parquet.read_table(s, columns=columns) for s in shards])
    success = np.asarray(table.column("success").to_numpy(zero_copy_only=False), dtype=bool)
    kinds, counts = np.unique(
        [f for f in table.column("failure").to_pylist() if f], return_counts=True
    )
    out = {
        "shards": len(shards),
        "tasks": settings.get("objects_count") if "trials" in settings else None,
        "objects_with_rows": len(set(table.column("object").to_pylist())),
        "rows": table.num_rows,
        "success_rate": float(success.mean()) if len(success) else None,
        "failures": {str(k): int(c) for k, c in zip(kinds, counts, strict=True)},
        "wall_seconds": round(float(before.get("wall_seconds", 0.0)) + seconds, 1),
        "runs": int(before.get("runs", 0)) + 1,
    }
    _write_atomic(earlier, (json.dumps(out, indent=2) + "\n").encode())
    return out


def _write_atomic(path: Path, data: bytes) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-")
    with os.fdopen(fd, "wb") as f:
        f.write(data)
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)
