"""Where independent tasks run: in this process, a local process pool, or a Ray cluster.

A job is a picklable module-level function and a list of task arguments. :func:`run_tasks`
yields ``(index, result)`` pairs as tasks finish, in completion order; the caller keys what it
writes by the index, so the output does not depend on the backend, the worker count or the
order in which tasks finish. Every random draw of a task comes from seeds inside its own
arguments (per object, per trial), never from the worker it lands on.

A worker that dies loses only its task: Ray re-runs it (``max_retries``); the local pool is
rebuilt and the unfinished tasks resubmitted, up to the same number of retries per task.
"""

from __future__ import annotations

import functools
import multiprocessing
import os
import warnings
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any, Literal

from sawyer_grasp_common.errors import InputError

BackendKind = Literal["local", "ray"]


@dataclass(frozen=True)
class Backend:
    """How to run a job's tasks.

    Attributes
    ----------
    kind : {"local", "ray"}
        ``local``: this machine (one worker runs in this process, more in a process pool);
        ``ray``: Ray tasks on the cluster at ``address`` (or a Ray started here when None).
    workers : int or None
        Local worker processes (None: the CPU count); with Ray and no ``address``, the CPUs of
        the Ray started here (None: all).
    address : str or None
        A Ray cluster (``ray://host:10001`` or ``auto``); only with ``kind="ray"``.
    max_retries : int
        Times a task whose worker died is run again before the job fails.
    """

    kind: BackendKind = "local"
    workers: int | None = None
    address: str | None = None
    max_retries: int = 3

    def __post_init__(self) -> None:
        if self.kind not in ("local", "ray"):
            raise InputError(f"backend must be local or ray, got {self.kind!r}")
        if self.workers is not None and self.workers < 1:
            raise InputError(f"workers must be >= 1, got {self.workers}")
        if self.address is not None and self.kind != "ray":
            raise InputError("--address needs --backend ray")
        if self.max_retries < 0:
            raise InputError(f"max_retries must be >= 0, got {self.max_retries}")

    @property
    def local_workers(self) -> int:
        """Processes of the local backend."""
        return self.workers or os.cpu_count() or 1


def run_tasks(
    fn: Callable[..., Any], tasks: Sequence[tuple[Any, ...]], backend: Backend
) -> Iterator[tuple[int, Any]]:
    """Run ``fn(*task)`` for every task; yield ``(index into tasks, result)`` as each finishes.

    Raises
    ------
    RuntimeError
        A task failed (an exception in ``fn`` is re-raised as is) or its worker died more than
        ``backend.max_retries`` times.
    """
    if not tasks:
        return iter(())
    if backend.kind == "ray":
        return _run_ray(fn, tasks, backend)
    if backend.local_workers == 1:
        return ((i, fn(*task)) for i, task in enumerate(tasks))
    return _run_pool(fn, tasks, backend)


def one_line_warnings() -> None:
    """In a worker process: each warning is one ``warning: ...`` line on stderr, as the CLI
    prints them, not Python's two lines with file and source."""
    import sys

    def show(
        message: Any, category: Any, filename: str, lineno: int, file: Any = None, line: Any = None
    ) -> None:
        print(f"warning: {message}", file=file or sys.stderr, flush=True)

    warnings.showwarning = show


def _run_pool(
    fn: Callable[..., Any], tasks: Sequence[tuple[Any, ...]], backend: Backend
) -> Iterator[tuple[int, Any]]:
    # forkserver: PyBullet clients and BLAS threads of this process are not forked into workers
    context = multiprocessing.get_context("forkserver")
    pending = set(range(len(tasks)))
    retries = dict.fromkeys(pending, 0)
    while pending:
        workers = min(backend.local_workers, len(pending))
        pool = ProcessPoolExecutor(workers, mp_context=context, initializer=one_line_warnings)
        broken = False
        try:
            futures: dict[Future[Any], int] = {pool.submit(fn, *tasks[i]): i for i in pending}
            while futures and not broken:
                done, _ = wait(futures, return_when=FIRST_COMPLETED)
                for future in done:
                    i = futures.pop(future)
                    try:
                        result = future.result()
                    except BrokenProcessPool:
                        broken = True
                        continue
                    pending.discard(i)
                    yield i, result
        except BaseException:
            # a task's error (or the consumer stopping): the queued tasks are dropped, not run
            # to the end before the error is seen
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        else:
            pool.shutdown(wait=not broken, cancel_futures=broken)
            if broken:
                # which task killed the pool is unknown: each unfinished one is charged a retry
                for i in pending:
                    retries[i] += 1
                    if retries[i] > backend.max_retries:
                        raise RuntimeError(
                            f"task {i} lost its worker {retries[i]} times; giving up"
                        )


def _run_ray(
    fn: Callable[..., Any], tasks: Sequence[tuple[Any, ...]], backend: Backend
) -> Iterator[tuple[int, Any]]:
    ray = ray_module()
    started_here = not ray.is_initialized()
    if started_here:
        kwargs: dict[str, Any] = {"log_to_driver": False, "include_dashboard": False}
        if backend.address is not None:
            kwargs["address"] = backend.address
        elif backend.workers is not None:
            kwargs["num_cpus"] = backend.workers
        ray.init(**kwargs)
    try:
        remote = ray.remote(max_retries=backend.max_retries, num_cpus=1)(_carrying_warnings(fn))
        refs = {remote.remote(*task): i for i, task in enumerate(tasks)}
        while refs:
            done, _ = ray.wait(list(refs), num_returns=1)
            for ref in done:
                result, said = ray.get(ref)
                for category, message in said:
                    warnings.warn(message, category, stacklevel=1)
                yield refs.pop(ref), result
    finally:
        if started_here:
            ray.shutdown()


def _carrying_warnings(fn: Callable[..., Any]) -> Callable[..., tuple[Any, list[Any]]]:
    """``fn`` returning its result with the warnings it raised, as (category, message) pairs.

    A Ray worker's own output does not reach the user (the driver is started without
    ``log_to_driver``, whose lines carry Ray's prefixes); the driver issues the carried warnings
    again, so they print as the CLI prints every warning, one ``warning:`` line each. The
    wrapper keeps ``fn``'s name: Ray titles a worker process by the function it runs.
    """

    @functools.wraps(fn)
    def run(*task: Any) -> tuple[Any, list[Any]]:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            result = fn(*task)
        return result, [(w.category, str(w.message)) for w in caught]

    return run


def ray_module() -> Any:
    """The ``ray`` module, or an InputError with the install hint."""
    try:
        import ray
    except ImportError:
        raise InputError(
            "--backend ray needs Ray: pip install 'sawyer-grasp[ray]' (or pip install ray)"
        ) from None
    return ray
