"""Where trials run: local worker processes (default), or a Dask distributed cluster.

Dask distributed rather than Ray: it is pure Python with small wheels that install from PyPI
next to Pinocchio and MuJoCo, runs plain functions on plain processes (no object store, no
actors needed), its ``LocalCluster`` starts in a second for tests, and a user with a cluster
gives the scheduler's address (``tcp://host:8786``). Workers must have mptc installed.

Both engines take ``submit(fn, *args)`` and ``as_completed(futures)``; every trial is a
separate task, so a worker that dies loses one trial, which the next run of the campaign
resumes.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures import as_completed as _as_completed
from typing import Any

from mptc.errors import ConfigurationError
from mptc.extras import needs


class LocalEngine:
    """``workers`` processes on this machine (default: all cores); spawned, not forked, so
    each starts clean (MuJoCo's renderer and OpenMP state are not inherited)."""

    name = "local"

    def __init__(self, workers: int | None = None) -> None:
        n = workers or os.cpu_count() or 1
        if n < 1:
            raise ConfigurationError(f"workers must be >= 1, got {n}")
        self.workers = n
        self._pool = ProcessPoolExecutor(n, mp_context=multiprocessing.get_context("spawn"))

    def submit(self, fn: Callable[..., Any], *args: Any) -> Future:
        return self._pool.submit(fn, *args)

    def as_completed(self, futures: list[Any]) -> Iterator[Any]:
        return _as_completed(futures)

    def cancel(self, futures: list[Any]) -> None:
        for f in futures:
            f.cancel()

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


class DaskEngine:
    """A Dask distributed cluster at ``address`` (``tcp://host:port``). Fails before any
    trial when the scheduler cannot be reached (ConfigurationError naming the address)."""

    name = "dask"

    def __init__(self, address: str, timeout_s: float = 10.0) -> None:
        with needs("sweep"):  # a scheduler address needs dask distributed
            from distributed import Client
        try:
            self.client = Client(address, timeout=timeout_s)
        except (OSError, TimeoutError) as exc:
            raise ConfigurationError(
                f"cannot reach the Dask scheduler at {address!r} ({exc}); start one with "
                "`dask scheduler` and `dask worker ADDRESS`, or drop --scheduler to run locally"
            ) from None
        self.address = address
        self.workers = max(1, len(self.client.scheduler_info().get("workers", {})))

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        return self.client.submit(fn, *args, pure=False)

    def as_completed(self, futures: list[Any]) -> Iterator[Any]:
        from distributed import as_completed

        return iter(as_completed(futures))

    def cancel(self, futures: list[Any]) -> None:
        self.client.cancel(futures)

    def close(self) -> None:
        self.client.close()
