"""Where runs execute: a local process pool, a Dask cluster at an address, or a Dask LocalCluster on loopback.

Each is a context manager yielding a :class:`Pool`: a ``concurrent.futures.Executor`` and how many runs it can
work on at once (the driver keeps about twice that many in flight, so a worker never waits for the next task and an
interrupt has little to cancel). Any other executor works too: :func:`stack.sweep.execute.run_all` needs only
``submit``.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import logging
import multiprocessing
from dataclasses import dataclass
from typing import Callable, Iterator

from stack.sweep.execute import ignore_sigint


@dataclass(frozen=True, slots=True)
class Pool:
    """An executor and its parallelism."""

    executor: cf.Executor
    """Where tasks are submitted."""
    slots: int
    """Runs it works on at once (worker processes, or the cluster's worker threads)."""
    description: str
    """For the report, e.g. 'process pool, 2 workers'."""
    abandon: Callable[[], None] = lambda: None
    """Stop the runs in progress now, dropping their results (a second Ctrl-C); the executor is unusable after."""


def _terminate_workers(ex: cf.ProcessPoolExecutor) -> None:
    """Stop the pool's worker processes at once, whatever they are running.

    Shutting the pool down is not enough: ``shutdown`` waits for the running tasks (and ``wait=False`` only
    defers that wait to the interpreter's exit), and the workers ignore SIGINT. Python 3.14 has
    ``terminate_workers`` for this; before it the pool's processes are only reachable through ``_processes``.
    """
    terminate = getattr(ex, "terminate_workers", None)
    if terminate is not None:
        terminate()
        return
    for p in list((getattr(ex, "_processes", None) or {}).values()):
        with contextlib.suppress(Exception):  # already gone
            p.terminate()


@contextlib.contextmanager
def process_pool(workers: int) -> Iterator[Pool]:
    """A local pool of ``workers`` processes, started with 'spawn'.

    Spawned, not forked: the driver runs threads (the pool's own, the progress bar's), and forking a threaded
    process can copy a held lock into the child; spawn also makes local workers start like Dask's.
    """
    ctx = multiprocessing.get_context("spawn")
    ex = cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=ignore_sigint)
    try:
        yield Pool(ex, workers, f"process pool, {workers} worker{'s' if workers != 1 else ''}",
                   lambda: _terminate_workers(ex))
    finally:
        ex.shutdown(wait=True, cancel_futures=True)


@contextlib.contextmanager
def dask_scheduler(address: str, timeout_s: float = 20.0) -> Iterator[Pool]:
    """The Dask cluster whose scheduler listens at ``address`` (``tcp://HOST:PORT``); the workers need this package."""
    from distributed import Client

    client = Client(address, timeout=timeout_s)
    try:
        threads = sum(client.nthreads().values()) or 1
        executor = client.get_executor(pure=False)
        # shutdown(wait=False) cancels the executor's futures on the cluster, running ones included.
        yield Pool(executor, threads, f"Dask scheduler {address}, {threads} worker threads",
                   lambda: executor.shutdown(wait=False))
    finally:
        client.close()


@contextlib.contextmanager
def dask_local(workers: int) -> Iterator[Pool]:
    """A Dask LocalCluster of ``workers`` single-threaded worker processes, listening on 127.0.0.1 only.

    One thread per worker: a run is CPU-bound, so more threads would only contend for the same core. No dashboard,
    so nothing listens beyond the scheduler and workers themselves (all on loopback, on free ports).
    """
    from distributed import Client, LocalCluster

    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                           scheduler_port=0, dashboard_address=None, silence_logs=logging.ERROR)
    try:
        client = Client(cluster)
        try:
            executor = client.get_executor(pure=False)
            yield Pool(executor, workers,
                       f"Dask LocalCluster (127.0.0.1), {workers} worker{'s' if workers != 1 else ''}",
                       lambda: executor.shutdown(wait=False))
        finally:
            client.close()
    finally:
        cluster.close()
