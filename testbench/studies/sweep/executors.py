"""Where the runs of a sweep execute: in this process, on local processes, or on Dask.

Every executor has one method that matters, ``map_unordered(fn, items)``: it runs
``fn(item)`` for every item and yields ``(item, result)`` pairs as runs finish, where
``result`` is what ``fn`` returned or the exception that stopped it (the caller turns that
into a failed row). Items are taken from the iterable only as workers need them (a window
of twice the workers, plus two), so the parent's per-point work (the sweep checks each
point before it is dispatched) overlaps the runs, and a huge sweep never floods the
scheduler. If taking the next item raises, nothing more is submitted, the runs in flight
are finished and yielded, and then the error is raised. Executors own no distribution
logic of their own: the local one is a ``concurrent.futures.ProcessPoolExecutor``, the
Dask one a ``distributed.Client``.
"""

from __future__ import annotations

import logging
import multiprocessing
import multiprocessing.connection
import os
import signal
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Sized
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Generic, Protocol, TypeVar

from testbench.core.errors import RunError, ScenarioError
from testbench.studies.sweep.worker import warm_up

T = TypeVar("T")
R = TypeVar("R")


class WorkerDied(RuntimeError):
    """The worker process running a point died (a crash in an FMU's C code, say)."""


class Executor(Protocol):
    """What a sweep needs from an executor."""

    description: str

    def start(self) -> None: ...

    def map_unordered(self, fn: Callable[[T], R],
                      items: Iterable[T]) -> Iterator[tuple[T, R | BaseException]]: ...

    def close(self) -> None: ...


def usable_cores() -> int:
    """Cores this process may run on (the affinity mask, not the machine's count)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def make_executor(workers: int | None = None, dask: str | None = None) -> Executor:
    """``dask`` None: local processes (``workers`` 0: this process); 'local': a Dask
    LocalCluster of ``workers`` processes; an address (tcp://HOST:PORT): that cluster."""
    n = usable_cores() if workers is None else workers
    if n < 0 or (n == 0 and dask is not None):
        raise ScenarioError(f"--workers {n}: need at least 1 (0 runs in this process, "
                            f"without --dask)")
    if dask is None:
        return InlineExecutor() if n == 0 else LocalExecutor(n)
    return DaskExecutor(dask, n)


def init_local_worker() -> None:
    """Initializer of a local worker process: leave Ctrl-C to the parent, exit with the
    parent, import early.

    The parent catches Ctrl-C, saves the table and shuts the pool down; workers that also
    took the SIGINT (they share the terminal's process group) would each print a traceback.
    A parent killed outright (SIGKILL) cannot shut the pool down, and its workers would
    wait for work forever: a thread watches the parent and ends the worker with it.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = multiprocessing.parent_process()
    if parent is not None:
        threading.Thread(target=_exit_with, args=(parent.sentinel,), daemon=True,
                         name="testbench-parent-watch").start()
    warm_up()


def _exit_with(sentinel: int) -> None:
    multiprocessing.connection.wait([sentinel])
    os._exit(1)


def _pid_after(seconds: float) -> int:
    time.sleep(seconds)
    return os.getpid()


class _Source(Generic[T]):
    """The items, taken one at a time; an error taking one is kept for after the drain."""

    def __init__(self, items: Iterable[T]) -> None:
        self._total = len(items) if isinstance(items, Sized) else None
        self._taken = 0
        self._items = iter(items)
        self._front: list[T] = []
        self.error: Exception | None = None

    def remaining(self) -> int | None:
        """Items not taken yet, if the iterable had a length."""
        if self._total is None:
            return None
        return self._total - self._taken + len(self._front)

    def take(self) -> tuple[bool, T | None]:
        """(True, item), or (False, None) when the items are done or one failed."""
        if self._front:
            return True, self._front.pop(0)
        if self.error is not None:
            return False, None
        try:
            item = next(self._items)
            self._taken += 1
            return True, item
        except StopIteration:
            return False, None
        except Exception as error:  # noqa: BLE001 - re-raised once the runs in flight are in
            self.error = error
            return False, None

    def put_back(self, items: list[T]) -> None:
        """Items to take again before the rest, in this order."""
        self._front[:0] = items

    def raise_error(self) -> None:
        if self.error is not None:
            raise self.error


def window(workers: int) -> int:
    """Runs submitted ahead: enough to keep every worker busy while results travel."""
    return 2 * max(workers, 1) + 2


class InlineExecutor:
    """Runs every item in this process, one after the other: for debugging and profiling."""

    description = "this process"

    def start(self) -> None:
        pass

    def map_unordered(self, fn: Callable[[T], R],
                      items: Iterable[T]) -> Iterator[tuple[T, R | BaseException]]:
        for item in items:
            yield item, fn(item)

    def close(self) -> None:
        pass


class LocalExecutor:
    """A pool of ``workers`` processes on this machine (started with 'spawn').

    'spawn' gives every worker a fresh interpreter, so no thread of the parent (Rerun's,
    say) is forked half-way. If a worker process dies, the pool breaks and every pending
    run fails with it; the pool is then restarted and the runs that may have been in
    flight (the oldest unfinished ones: the pool hands out work in order) run again one at
    a time, so the one that kills its worker is found and reported, and the rest continue.
    """

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self.description = f"{workers} local process{'es' if workers != 1 else ''}"
        self._pool: ProcessPoolExecutor | None = None

    def start(self) -> None:
        """Start every worker process and wait until each has imported what a run needs.

        A few short tasks per round until as many distinct processes answered as there
        are workers (a worker answers only after its initializer finished).
        """
        pool = self._ensure_pool()
        seen: set[int] = set()
        try:
            for _ in range(50):
                seen.update(f.result() for f in [pool.submit(_pid_after, 0.02)
                                                  for _ in range(self.workers)])
                if len(seen) >= self.workers:
                    return
        except BrokenProcessPool as error:
            self._restart()
            raise RunError(
                f"the worker processes could not start ({error}); when sweeping from a "
                f"script, guard the call with `if __name__ == '__main__':` (workers are "
                f"spawned and import the main module), or use workers=0") from None

    def _ensure_pool(self) -> ProcessPoolExecutor:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(self.workers, multiprocessing.get_context("spawn"),
                                             initializer=init_local_worker)
        return self._pool

    def _restart(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def map_unordered(self, fn: Callable[[T], R],
                      items: Iterable[T]) -> Iterator[tuple[T, R | BaseException]]:
        source: _Source[T] = _Source(items)
        pending: dict[Future, tuple[int, T]] = {}  # future -> (submission number, item)
        submitted = 0
        try:
            while True:
                while len(pending) < window(self.workers):
                    more, item = source.take()
                    if not more:
                        break
                    pending[self._ensure_pool().submit(fn, item)] = (submitted, item)
                    submitted += 1
                if not pending:
                    break
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                broken = False
                for future in sorted(done, key=lambda f: pending[f][0]):
                    error = future.exception()
                    if isinstance(error, BrokenProcessPool):
                        broken = True
                        continue
                    _, item = pending.pop(future)
                    yield item, error if error is not None else future.result()
                if broken:
                    # The pool hands out work in order: the oldest unfinished runs were the
                    # ones in flight. Each of those runs again alone; the rest go back.
                    rest = [item for _, item in sorted(pending.values(), key=lambda p: p[0])]
                    pending.clear()
                    self._restart()
                    yield from self._alone(fn, rest[: self.workers + 1])
                    source.put_back(rest[self.workers + 1:])
        finally:
            for future in pending:  # interrupted, or the consumer stopped early
                future.cancel()
        source.raise_error()

    def _alone(self, fn: Callable[[T], R],
               items: list[T]) -> Iterator[tuple[T, R | BaseException]]:
        """Run each item by itself, so a worker's death can only be that item's."""
        for item in items:
            future = self._ensure_pool().submit(fn, item)
            try:
                yield item, future.result()
            except BrokenProcessPool:
                self._restart()
                yield item, WorkerDied("the worker process died while running this point")
            except Exception as error:  # noqa: BLE001 - reported as the item's failure
                yield item, error

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


LOCAL_CLUSTER_CONFIG: dict[str, Any] = {
    "distributed.scheduler.worker-saturation": float("inf"),
    "distributed.worker.profile.enabled": False,
}
"""Dask settings of the LocalCluster a sweep starts (an existing cluster keeps its own).

No scheduler-side queuing: every submitted run (the window) goes to a worker at once, so
a worker that finishes starts its next run without a round trip through the scheduler,
which runs in the sweep's own busy process. No statistical profiler: it samples the run's
thread every 10 ms for a dashboard this cluster does not have (about 3 % of a run's time
here, benchmarks/README.md)."""


CHUNK_SECONDS = 0.2
"""Dask: the run time a task of several runs aims at (s); results arrive that often."""
MAX_CHUNK = 16
"""Dask: the most runs in one task."""


def run_chunk(fn: Callable[[T], R], items: list[T]) -> tuple[list[R | Exception], float]:
    """Run several items in one Dask task: each one's result or exception, and the time."""
    start = time.perf_counter()
    outcomes: list[R | Exception] = []
    for item in items:
        try:
            outcomes.append(fn(item))
        except Exception as error:  # noqa: BLE001 - one item's failure, not the task's
            outcomes.append(error)
    return outcomes, time.perf_counter() - start


class DaskExecutor:
    """A Dask cluster: a new LocalCluster ('local') or an existing one (its address).

    Runs are submitted with ``Client.submit(..., pure=False)`` (every call a task of its
    own; no result is reused by key) and collected with ``distributed.as_completed``. A
    Dask task costs a few milliseconds in the scheduler and the worker, as much as a short
    run, so short runs go several to a task: once the first results tell how long a run
    takes, each task holds about ``CHUNK_SECONDS`` of runs (at most ``MAX_CHUNK``, and at
    most the runs left over twice the workers, so the last tasks are small and the workers
    finish together); a long run is a task of its own.

    A worker that dies is Dask's to handle: it retries the task elsewhere and, after
    ``distributed.scheduler.allowed-failures`` deaths, fails it with ``KilledWorker``; the
    runs of a failed task are then tried again one at a time with nothing beside them, so
    the failure lands on the run that caused it, as its row. Workers of an existing cluster
    need testbench installed, and ``--keep-rrd`` writes recordings on the workers' file
    systems.
    """

    def __init__(self, address: str, workers: int) -> None:
        self.address = address
        self.workers = workers
        where = "a local Dask cluster" if address == "local" else f"Dask at {address}"
        self.description = f"{workers} workers of {where}" if address == "local" else where
        self._cluster: Any = None
        self._client: Any = None

    def start(self) -> None:
        """Start (or connect to) the cluster and import what a run needs on every worker."""
        import dask
        from distributed import Client, LocalCluster

        if self._client is not None:
            return
        if self.address != "local":
            _check_address(self.address)
        try:
            if self.address == "local":
                with dask.config.set(LOCAL_CLUSTER_CONFIG):
                    # No dashboard; the scheduler's own HTTP routes on a free local port
                    # (its default, 8787, clashes with any other cluster on the machine).
                    self._cluster = LocalCluster(
                        n_workers=self.workers, threads_per_worker=1, processes=True,
                        dashboard_address=None, silence_logs=logging.ERROR,
                        scheduler_kwargs={"dashboard_address": "127.0.0.1:0"})
                self._client = Client(self._cluster, set_as_default=False)
            else:
                self._client = Client(self.address, timeout="10s", set_as_default=False)
        except OSError as error:  # unreachable: OSError (TimeoutError is one)
            self.close()
            raise ScenarioError(f"--dask {self.address}: cannot reach the scheduler: "
                                f"{error}") from None
        if self.address != "local":
            self.workers = len(self._client.scheduler_info().get("workers", {}))
            self.description = f"{self.workers} workers of Dask at {self.address}"
        self._client.run(warm_up)

    def map_unordered(self, fn: Callable[[T], R],
                      items: Iterable[T]) -> Iterator[tuple[T, R | BaseException]]:
        from distributed import as_completed

        self.start()
        source: _Source[T] = _Source(items)
        alone: list[T] = []  # runs of a failed task, to try one at a time, nothing beside
        pending: dict[str, tuple[Any, list[T], bool]] = {}  # key -> (future, items, alone)
        running = as_completed(loop=self._client.loop)
        per_run: float | None = None  # seconds, a moving average over finished tasks

        def submit() -> None:
            while len(pending) < window(self.workers):
                if alone:
                    if pending:  # a death is only telling with nothing else running
                        return
                    chunk, by_itself = [alone.pop(0)], True
                else:
                    size = 1 if per_run is None else int(CHUNK_SECONDS / per_run)
                    left = source.remaining()
                    if left is not None:  # smaller tasks towards the end: an even finish
                        size = min(size, left // (2 * max(self.workers, 1)))
                    chunk, by_itself = [], False
                    while len(chunk) < max(1, min(MAX_CHUNK, size)):
                        more, item = source.take()
                        if not more:
                            break
                        chunk.append(item)
                if not chunk:
                    return
                future = self._client.submit(run_chunk, fn, chunk, pure=False)
                pending[future.key] = (future, chunk, by_itself)
                running.add(future)
                if by_itself:
                    return

        try:
            submit()
            for future in running:
                _, chunk, by_itself = pending.pop(future.key)
                try:
                    outcomes, seconds = future.result()
                except Exception as error:  # noqa: BLE001 - the task failed, not one run
                    future.release()
                    if by_itself:
                        yield chunk[0], error
                    else:  # a worker died under it (or beside it): find out which run
                        alone.extend(chunk)
                else:
                    future.release()
                    mean = seconds / len(chunk)
                    per_run = mean if per_run is None else 0.7 * per_run + 0.3 * mean
                    yield from zip(chunk, outcomes, strict=True)
                submit()
        finally:
            self._client.cancel([f for f, _, _ in pending.values() if not f.done()])
        source.raise_error()

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None


def _check_address(address: str) -> None:
    """A scheduler address Dask can parse, before a Client tries (and lingers) on it."""
    from distributed.comm import parse_address
    from distributed.comm.addressing import parse_host_port

    try:
        scheme, location = parse_address(address)
        if scheme in ("tcp", "tls"):
            parse_host_port(location)
    except ValueError as error:
        raise ScenarioError(f"--dask {address}: {error}; use 'local' or an address like "
                            f"tcp://HOST:8786") from None
