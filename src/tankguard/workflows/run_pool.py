"""Where a battery's runs run: one after another in this process, or each as a task on a Dask
cluster, a local one of worker processes on loopback by default or a scheduler's address.

On the local cluster a run whose worker dies is run once more on another worker (Dask's
allowed-failures at 1; a scheduler of one's own keeps its own setting) and, if that one dies
too, reported by name; a run that raises is reported by name at once (its error would repeat).
Either way it loses only itself: the pool answers every other run. Runs write their recordings
where the job says, so a real cluster needs that folder on storage every worker shares.
"""

from __future__ import annotations

import contextlib
import itertools
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Final, Protocol, TypeVar

if TYPE_CHECKING:
    from distributed import Client

__all__ = ["DaskPool", "InProcessPool", "RunFailure", "RunPool", "dask_pool"]

_J = TypeVar("_J")
_R = TypeVar("_R")
_LOCAL_HOST: Final = "127.0.0.1"  # the local cluster listens on loopback only
_RESTART_WAIT_S: Final = 30.0  # a killed worker's restart, at the local cluster's close
_KEYS = itertools.count()


@dataclass(frozen=True)
class RunFailure:
    """A run that did not come back: its name and why."""

    name: str
    reason: str


class RunPool(Protocol):
    """Runs fn on every job; the results in the jobs' order, a RunFailure where one failed.
    progress is called once for each run that ends."""

    def map(
        self,
        fn: Callable[[_J], _R],
        jobs: Sequence[_J],
        names: Sequence[str],
        progress: Callable[[], None],
    ) -> list[_R | RunFailure]: ...


class InProcessPool:
    """One run after another in this process; an error ends the battery, as it ends a run."""

    def map(
        self,
        fn: Callable[[_J], _R],
        jobs: Sequence[_J],
        names: Sequence[str],
        progress: Callable[[], None],
    ) -> list[_R | RunFailure]:
        results: list[_R | RunFailure] = []
        for job in jobs:
            results.append(fn(job))
            progress()
        return results


class DaskPool:
    """Runs on a Dask cluster through a connected client (see dask_pool)."""

    def __init__(self, client: Client) -> None:
        self._client = client

    def map(
        self,
        fn: Callable[[_J], _R],
        jobs: Sequence[_J],
        names: Sequence[str],
        progress: Callable[[], None],
    ) -> list[_R | RunFailure]:
        from distributed import as_completed  # noqa: PLC0415 - only a cluster needs it
        from distributed.scheduler import KilledWorker  # noqa: PLC0415

        # pure=False: runs with the same job (a seed repeated) are still each run.
        futures = {
            self._client.submit(fn, job, key=f"{name}-{next(_KEYS)}", pure=False): i
            for i, (job, name) in enumerate(zip(jobs, names, strict=True))
        }
        results: dict[int, _R | RunFailure] = {}
        for future in as_completed(futures):
            i = futures[future]
            try:
                results[i] = future.result()
            except KilledWorker:
                results[i] = RunFailure(names[i], "its worker died, and again on another")
            except Exception as exc:  # reported by name: one run's error loses only that run
                results[i] = RunFailure(names[i], f"{type(exc).__name__}: {exc}")
            progress()
        return [results[i] for i in range(len(jobs))]


@contextmanager
def dask_pool(scheduler: str | None = None, workers: int = 2) -> Iterator[DaskPool]:
    """A pool on the cluster at scheduler (tcp://HOST:8786), or on a local cluster of workers
    processes (one thread each: a run is one Python loop) on loopback, closed at the end."""
    import dask  # noqa: PLC0415 - only a cluster needs it
    from distributed import Client, LocalCluster  # noqa: PLC0415

    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
        if scheduler is not None:
            with Client(scheduler) as client:
                yield DaskPool(client)
            return
        with (
            LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                host=_LOCAL_HOST,
                dashboard_address=None,
            ) as cluster,
            Client(cluster) as client,
        ):
            try:
                yield DaskPool(client)
            finally:
                # A worker that a run killed may still be restarting: closing the cluster in
                # the middle of it trips distributed's own assertion ("can only join a started
                # process", seen once in CI). Close once every worker is back, or given up on.
                with contextlib.suppress(TimeoutError):
                    client.wait_for_workers(workers, timeout=_RESTART_WAIT_S)
