"""Progress bars for long steps (tqdm on stderr; silent when stderr is not a terminal)."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator

Advance = Callable[[int, int], None]


@contextlib.contextmanager
def progress_bar(total: int, desc: str) -> Iterator[Advance]:
    """A bar of ``total`` steps; the block gets ``advance(done, total)`` to move it to ``done``.

    Examples
    --------
    >>> with progress_bar(3, "working") as advance:
    ...     for k in range(3):
    ...         advance(k + 1, 3)
    """
    from tqdm import tqdm

    with tqdm(total=total, desc=desc, disable=None, leave=False, dynamic_ncols=True) as bar:

        def advance(done: int, total_now: int) -> None:
            bar.total = total_now
            bar.update(done - bar.n)

        yield advance


@contextlib.contextmanager
def stage_bar(stages: tuple[str, ...], desc: str) -> Iterator[Callable[[str], None]]:
    """A bar over named steps; the block gets ``say(name)``, called as each step starts.

    Examples
    --------
    >>> with stage_bar(("load", "solve"), "planning") as say:
    ...     say("load")
    ...     say("solve")
    """
    from tqdm import tqdm

    with tqdm(total=len(stages), desc=desc, disable=None, leave=False) as bar:

        def say(name: str) -> None:
            done = stages.index(name) if name in stages else bar.n
            bar.set_postfix_str(name, refresh=False)
            bar.update(done - bar.n)

        yield say


def counted(n: int, noun: str, plural: str | None = None) -> str:
    """``n`` and the noun, singular for one.

    >>> counted(1, "simulated trial"), counted(3, "simulated trial")
    ('1 simulated trial', '3 simulated trials')
    """
    return f"{n} {noun if n == 1 else plural or noun + 's'}"
