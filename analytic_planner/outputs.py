"""Output files written together or not at all.

A command that writes several files (a plan and its picture) checks first that it can write each
(before any long computation), writes them all to temporary files beside their targets, and
renames them into place only when every one was written. A failure leaves no file behind, and
an error names the target the user gave, never a temporary name.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path

from sawyer_grasp_common.errors import InputError


def check_writable(targets: Mapping[str, str | Path | None]) -> None:
    """Refuse before any work when an output cannot be written.

    Parameters
    ----------
    targets : mapping of flag to path
        ``{"--out": "plan.json", "--png": None}``; ``None`` entries are skipped. Missing folders
        are created (as the write would).

    Raises
    ------
    InputError
        Naming the flag and the path.
    """
    for flag, target in targets.items():
        if target is None:
            continue
        path = Path(target)
        if path.is_dir():
            raise InputError(f"{flag} {path}: is a folder; expected a file name")
        blocked = next((p for p in path.parents if p.exists() and not p.is_dir()), None)
        if blocked is not None:
            raise InputError(f"{flag} {path}: {blocked} is a file, not a folder")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, probe = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".probe")
            os.close(fd)
            os.unlink(probe)
        except OSError as exc:
            reason = exc.strerror or type(exc).__name__
            raise InputError(f"{flag} {path}: cannot write there ({reason})") from None


class Outputs:
    """Temporary files pending their rename (see :func:`atomic_outputs`)."""

    def __init__(self) -> None:
        self._pending: list[tuple[Path, Path]] = []

    def path(self, target: str | Path) -> Path:
        """A temporary file beside ``target`` (same suffix) to write into."""
        final = Path(target)
        final.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=final.parent, prefix=f".{final.name}.", suffix=final.suffix)
        os.close(fd)
        self._pending.append((Path(tmp), final))
        return Path(tmp)

    def write_text(self, target: str | Path, text: str) -> None:
        """Write ``text`` to a temporary file for ``target``."""
        self.path(target).write_text(text)

    def commit(self) -> None:
        """Give every file the umask's permissions and rename them all into place."""
        mode = _umask_mode()
        for tmp, final in self._pending:
            try:
                os.chmod(tmp, mode)
                os.replace(tmp, final)
            except OSError as exc:
                self.discard()
                raise OSError(f"cannot write {final}: {exc.strerror or exc}") from None
        self._pending.clear()

    def discard(self) -> None:
        """Remove the temporary files not yet renamed."""
        for tmp, _ in self._pending:
            tmp.unlink(missing_ok=True)
        self._pending.clear()


@contextlib.contextmanager
def atomic_outputs() -> Iterator[Outputs]:
    """Collect outputs in the block; rename them all into place when it succeeds, remove them
    all when it fails.

    Examples
    --------
    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> try:
    ...     with atomic_outputs() as out:
    ...         out.write_text(folder / "a.txt", "a")
    ...         raise RuntimeError("drawing failed")
    ... except RuntimeError:
    ...     pass
    >>> sorted(p.name for p in folder.iterdir())
    []
    """
    out = Outputs()
    try:
        yield out
    except BaseException:
        out.discard()
        raise
    out.commit()


def _umask_mode() -> int:
    """``0o666`` less the process umask (what ``open`` would give a new file)."""
    current = os.umask(0)
    os.umask(current)
    return 0o666 & ~current
