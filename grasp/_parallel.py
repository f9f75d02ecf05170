"""Threads and processes: one BLAS thread for small linear algebra, and process pools.

:func:`one_blas_thread` runs a block with BLAS on one thread: hand placement and grasp
synthesis make thousands of small SVDs and least squares (tens of unknowns), where BLAS
threads only cost, and on a machine whose cores are busy OpenBLAS's waiting threads made
them up to 100 times slower (docs/performance.md); one thread also makes their last bits
independent of the machine's thread count (the command line sets the same before numpy
loads).

Process pools for long jobs (design sweeps, ``grasp simulate DIR``, ``grasp synthesize``):
workers are spawned (they start clean: no inherited threads, solver or kinematics state)
and end as soon as the process that started them dies, so an interrupted run leaves no
process behind. Results come back as they finish, for the caller to store as it goes.
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.connection
import os
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from typing import Any

from threadpoolctl import threadpool_limits


@contextmanager
def one_blas_thread() -> Iterator[None]:
    """BLAS (OpenBLAS, MKL, BLIS) on one thread inside the block, as before after it.

    Also a decorator (``@one_blas_thread()``). Costs about 0.5 ms a block.
    """
    with threadpool_limits(limits=1, user_api="blas"):
        yield


def _exit_with_parent() -> None:
    """Worker initializer: end this worker as soon as the starting process dies.

    A pool's workers hold both ends of their job queue, so a parent killed by SIGKILL
    leaves them waiting forever. A daemon thread waits on the parent's sentinel (readable
    once the parent is gone) and ends the worker.
    """
    parent = multiprocessing.parent_process()
    if parent is None:  # pragma: no cover - not started by multiprocessing
        return

    def watch() -> None:
        multiprocessing.connection.wait([parent.sentinel])
        os._exit(1)

    threading.Thread(target=watch, name="grasp-parent-watch", daemon=True).start()


def process_pool(workers: int) -> ProcessPoolExecutor:
    """A pool of ``workers`` spawned processes that end with this one."""
    return ProcessPoolExecutor(
        max_workers=workers,
        mp_context=multiprocessing.get_context("spawn"),
        initializer=_exit_with_parent,
    )


def completed(
    fn: Callable[..., Any], jobs: Sequence[tuple], workers: int
) -> Iterator[tuple[int, Any]]:
    """``(i, fn(*jobs[i]))`` for every job, in the order they finish, on ``workers`` processes.

    The jobs not yet started are cancelled when the caller stops iterating (or raises).
    """
    with process_pool(min(workers, max(len(jobs), 1))) as pool:
        futures = {pool.submit(fn, *job): i for i, job in enumerate(jobs)}
        try:
            for fut in as_completed(futures):
                yield futures[fut], fut.result()
        finally:
            for fut in futures:
                fut.cancel()
