"""How many of numba's threads one call of a compiled kernel uses.

Every kernel of the batched engine cuts its rows into ``chunks`` pieces run on numba's
threads (a ``prange`` over the pieces). Waking the thread pool costs tens of microseconds
on an idle machine and up to a scheduler time slice (milliseconds) when the other cores
are busy, because the call waits for its slowest thread; a planner calling
:func:`grasp.solvers.batch.solve_contact_sets` with a handful of grasps would pay that
on every kernel call. A call with fewer than :data:`ROWS_PER_THREAD` rows per thread
therefore runs serially on the calling thread, without touching the pool. Each row is
solved by the same compiled code either way, so the answers do not depend on the
number of pieces.
"""

from __future__ import annotations

#: Fewest rows per thread of a parallel kernel call; below ``2 ×`` this a call is serial.
ROWS_PER_THREAD = 64


def available_threads() -> int:
    """The number of numba threads (``NUMBA_NUM_THREADS`` or ``numba.set_num_threads``)."""
    import numba

    return int(numba.get_num_threads())


def chunks(rows: int, threads: int | None = None) -> int:
    """Pieces for a kernel call on ``rows`` rows: 1 (serial) for small calls.

    ``threads``: the most pieces (default :func:`available_threads`).
    """
    if threads is None:
        threads = available_threads()
    return max(1, min(int(threads), int(rows) // ROWS_PER_THREAD))
