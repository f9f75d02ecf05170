"""Sweeps: evaluate every design × task, store each row as it comes, skip what is stored.

Evaluations are pure (:func:`grasp.design.evaluate.evaluate`), so they run anywhere:

- ``"serial"`` (default): in this process. Measured on the bundled study on 2 cores
  (docs/design.md), it is the fastest: one evaluation takes milliseconds, so a pool's
  start-up (each spawned worker imports the solvers) and its pickling cost more than they
  save, and threads share the interpreter lock. The first row is stored after about one
  evaluation;
- ``"process"`` / ``"thread"``: a :mod:`concurrent.futures` pool of ``workers``, for studies
  whose evaluations are long (hand tasks); process workers end when this process dies;
- ``"dask"``: a :class:`dask.distributed.Client` (the ``grasp[dask]`` extra), for studies
  that outgrow one machine; pass a client connected to any cluster, or let the sweep start a
  ``LocalCluster``.

Only this process writes the database, as results arrive, so an interrupted sweep keeps
every finished row and a rerun computes only the missing ones.
"""

from __future__ import annotations

import logging
import os
import sys
from collections.abc import Iterator, Sequence
from concurrent.futures import Executor, ThreadPoolExecutor, as_completed
from pathlib import Path
from typing import Any

from tqdm import tqdm

from grasp._parallel import process_pool
from grasp.design.evaluate import DesignResult, Settings, evaluate, task_key
from grasp.design.space import Design, Envelope
from grasp.design.store import ResultStore
from grasp.design.tasks import Task
from grasp.errors import UnknownNameError, ValidationError

EXECUTORS = ("serial", "process", "thread", "dask")

#: The default executor (the fastest on the bundled study, measured: see the module doc).
DEFAULT_EXECUTOR = "serial"

_log = logging.getLogger(__name__)

Job = tuple[Design, Task, Settings, "Envelope | None"]


def show_progress(progress: bool) -> bool:
    """Whether to draw the progress bar: asked for, and stderr is a terminal.

    On a pipe or a log file every redraw of a bar would be kept as text (issue 23: CI logs
    flooded with bars), so there is none; the sweep's summary is still logged (``-v``).
    """
    if not progress:
        return False
    try:
        return bool(sys.stderr.isatty())
    except (AttributeError, ValueError):  # a closed or replaced stream
        return False


def _evaluate_job(job: Job) -> DesignResult:
    return evaluate(*job)


def default_workers() -> int:
    """Worker count when none is given: the machine's CPUs, at most 8."""
    return max(1, min(8, os.cpu_count() or 1))


def _pool(kind: str, workers: int) -> Executor:
    if kind == "thread":
        return ThreadPoolExecutor(max_workers=workers)
    return process_pool(workers)


def _run_pool(jobs: Sequence[Job], kind: str, workers: int) -> Iterator[DesignResult]:
    with _pool(kind, workers) as pool:
        futures = [pool.submit(_evaluate_job, job) for job in jobs]
        try:
            for fut in as_completed(futures):
                yield fut.result()
        finally:
            for fut in futures:
                fut.cancel()


def _run_dask(jobs: Sequence[Job], client: Any, workers: int) -> Iterator[DesignResult]:
    try:
        from dask.distributed import Client, LocalCluster
        from dask.distributed import as_completed as dask_completed
    except ImportError as exn:  # pragma: no cover - depends on the install
        raise ValidationError(
            "executor", "dask", "the dask extra installed: pip install 'grasp[dask]'"
        ) from exn
    own = client is None
    cluster = None
    if own:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True)
        client = Client(cluster)
    try:
        futures = client.map(_evaluate_job, list(jobs), pure=False)
        for fut in dask_completed(futures):
            yield fut.result()
    finally:
        if own:
            client.close()
            cluster.close()


def run_sweep(
    designs: Sequence[Design],
    tasks: Sequence[Task],
    settings: Settings,
    database: str | Path,
    *,
    envelope: Envelope | None = None,
    executor: str = DEFAULT_EXECUTOR,
    workers: int | None = None,
    client: Any = None,
    batch: int = 1,
    progress: bool = True,
) -> list[DesignResult]:
    """Evaluate every ``design × task`` not yet in ``database``; return all their rows.

    Args:
        designs: Designs to evaluate.
        tasks: Tasks (each design is measured on each).
        settings: Study settings (part of every row's key).
        database: SQLite file (created if missing; rows already in it are reused).
        envelope: Size limits; designs outside come back infeasible.
        executor: ``"serial"`` (default), ``"process"``, ``"thread"`` or ``"dask"``.
        workers: Pool size (default :func:`default_workers`).
        client: A ``dask.distributed.Client`` for ``executor="dask"`` (else one is started
            on a ``LocalCluster``).
        batch: Commit every ``batch`` rows.
        progress: Show a tqdm bar on stderr, when stderr is a terminal
            (:func:`show_progress`).

    Returns:
        One result per design × task, design-major, in the input order.
    """
    if executor not in EXECUTORS:
        raise UnknownNameError("executor", executor, EXECUTORS)
    workers = default_workers() if workers is None else int(workers)
    if workers < 1:
        raise ValidationError("workers", workers, "an integer >= 1")
    keys = [(d.key, task_key(t, settings)) for d in designs for t in tasks]
    if len(set(keys)) != len(keys):
        raise ValidationError("designs", len(keys), "distinct design × task pairs")
    with ResultStore(database, batch=batch) as store:
        done = store.keys()
        jobs: list[Job] = [
            (d, t, settings, envelope)
            for d in designs
            for t in tasks
            if (d.key, task_key(t, settings)) not in done
        ]
        _log.info(
            "sweep: %d designs x %d tasks = %d rows, %d stored in %s, %d to compute (%s%s)",
            len(designs),
            len(tasks),
            len(keys),
            len(keys) - len(jobs),
            database,
            len(jobs),
            executor,
            "" if executor == "serial" else f", {workers} workers",
        )
        with tqdm(
            total=len(keys),
            initial=len(keys) - len(jobs),
            disable=not show_progress(progress),
            desc="design × task",
            unit="row",
        ) as bar:
            if executor == "serial" or not jobs:
                results: Iterator[DesignResult] = (evaluate(*job) for job in jobs)
            elif executor == "dask":
                results = _run_dask(jobs, client, workers)
            else:
                results = _run_pool(jobs, executor, workers)
            for result in results:
                store.put(result)
                bar.update(1)
                _log.debug(
                    "row %s / %s: %s, grip %s N (%.3g s)",
                    result.design_key,
                    result.task,
                    result.status,
                    result.grip_force,
                    result.seconds,
                )
        return store.get(keys)
