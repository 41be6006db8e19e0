"""Where independent tasks run: this process, joblib's process pool, or a Dask cluster.

One small interface for the sweep's points and the fit's multi-starts::

    with open_backend(jobs=2) as be:                 # joblib (loky) process pool
        for result in be.map_unordered(fn, items):   # as they finish
            ...
    with open_backend(dask="local") as be: ...       # dask.distributed LocalCluster, 2 workers
    with open_backend(dask="tcp://host:8786") as be: # an existing scheduler

``fn`` and the items must be picklable (module-level functions); the results
come back in completion order. The pool and Dask backends start the work when
``map_unordered`` is called, not when its results are first asked for. Nothing here schedules, serialises or talks to
workers itself: joblib and dask.distributed do (the only importers of both).

``jobs=1`` runs in this process, one item after the other (no pool).
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from smarig.errors import SmarigError

log = logging.getLogger(__name__)

LOCAL_DASK_WORKERS = 2


class BackendError(SmarigError):
    """A backend could not be started or reached (message names it)."""


class Backend:
    """Runs ``fn(item)`` for many items; subclasses say where."""

    name = "serial"

    def __init__(self) -> None:
        self.workers = 1

    def map_unordered(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Any]:
        for it in items:
            yield fn(it)

    def describe(self) -> str:
        return "this process"

    def close(self) -> None:
        pass

    def __enter__(self) -> Backend:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


class JoblibBackend(Backend):
    """joblib's loky process pool of ``jobs`` processes (kept for the ``with`` block)."""

    name = "joblib"

    def __init__(self, jobs: int) -> None:
        super().__init__()
        from joblib import Parallel

        self.workers = jobs
        self._parallel = Parallel(n_jobs=jobs, return_as="generator_unordered", batch_size=1)
        self._parallel.__enter__()

    def map_unordered(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Any]:
        from joblib import delayed

        # not a generator function: joblib starts dispatching here, at the call, so the
        # caller may work meanwhile (the fit runs its first start while the pool runs
        # the others)
        return iter(self._parallel(delayed(fn)(it) for it in items))

    def describe(self) -> str:
        return f"joblib process pool, {self.workers} processes"

    def close(self) -> None:
        self._parallel.__exit__(None, None, None)


class DaskBackend(Backend):
    """A dask.distributed client: of a LocalCluster (``"local"``) or of a scheduler address."""

    name = "dask"

    def __init__(self, address: str, timeout_s: float = 30.0) -> None:
        super().__init__()
        try:
            from distributed import Client, LocalCluster
        except ImportError as exc:  # pragma: no cover - a dependency of smarig
            raise BackendError(f"--dask: dask.distributed is not installed ({exc})") from None
        self.address = address
        self._cluster = None
        if not logging.getLogger().isEnabledFor(logging.INFO):
            logging.getLogger("distributed").setLevel(logging.WARNING)  # no start/stop chatter
        try:
            if address == "local":
                self._cluster = LocalCluster(
                    n_workers=LOCAL_DASK_WORKERS,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                )
                self._client = Client(self._cluster)
            else:
                self._client = Client(address, timeout=timeout_s)
        except (OSError, TimeoutError) as exc:
            self.close()
            raise BackendError(
                f"--dask {address}: cannot reach the scheduler ({exc}); expected "
                "tcp://HOST:8786 of a running dask scheduler, or 'local'"
            ) from None
        self.workers = max(1, len(self._client.scheduler_info().get("workers", {})))

    def map_unordered(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Any]:
        # submitted here, at the call (as JoblibBackend): the results come as they finish
        return self._results([self._client.submit(fn, it, pure=False) for it in items])

    @staticmethod
    def _results(futures: list[Any]) -> Iterator[Any]:
        from distributed import as_completed

        try:
            for fut in as_completed(futures):
                yield fut.result()
        finally:
            for f in futures:
                if not f.done():
                    f.cancel()

    def describe(self) -> str:
        where = "LocalCluster" if self._cluster is not None else self.address
        return f"dask.distributed {where}, {self.workers} workers"

    def close(self) -> None:
        client = getattr(self, "_client", None)
        if client is not None:
            client.close()
        if self._cluster is not None:
            self._cluster.close()


def default_jobs() -> int:
    """The core count (``--jobs`` default)."""
    return os.cpu_count() or 1


def check_dask_address(dask: str | None) -> None:
    """BackendError for a ``--dask`` value that is not an address or ``local`` (before any work)."""
    if dask and not (dask == "local" or "://" in dask):
        raise BackendError(
            f"--dask {dask}: expected tcp://HOST:8786 (a scheduler's address) or 'local'"
        )


def open_backend(jobs: int | None = None, dask: str | None = None) -> Backend:
    """The backend for ``--jobs N`` / ``--dask ADDRESS`` (``dask`` wins when both are given).

    Raises
    ------
    BackendError
        ``jobs`` below 1, or a Dask scheduler that cannot be reached.
    """
    if dask:
        check_dask_address(dask)
        return DaskBackend(dask)
    n = default_jobs() if jobs is None else jobs
    if n < 1:
        raise BackendError(f"--jobs: expected at least 1 process, got {n}")
    if n == 1:
        return Backend()
    return JoblibBackend(n)


__all__ = [
    "Backend",
    "BackendError",
    "DaskBackend",
    "JoblibBackend",
    "check_dask_address",
    "default_jobs",
    "open_backend",
]
