"""grasp._parallel: one BLAS thread inside a block (restored after), spawned pools."""

import math

import numpy as np
from threadpoolctl import threadpool_info, threadpool_limits

from grasp._parallel import completed, one_blas_thread


def _blas_threads() -> list[int]:
    return [p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"]


def test_one_blas_thread_inside_and_the_setting_restored_after():
    np.linalg.svd(np.eye(3))  # numpy's BLAS is loaded
    assert _blas_threads(), "no BLAS library found by threadpoolctl"
    with threadpool_limits(limits=2, user_api="blas"):
        before = _blas_threads()
        with one_blas_thread():
            assert _blas_threads() == [1] * len(before)
        assert _blas_threads() == before


def test_one_blas_thread_as_a_decorator_keeps_the_function():
    @one_blas_thread()
    def threads(x):
        """Doc."""
        return _blas_threads(), 2 * x

    seen, y = threads(3)
    assert y == 6 and set(seen) == {1}
    assert threads.__doc__ == "Doc." and threads.__name__ == "threads"


def test_completed_gives_every_job_once_with_its_index():
    jobs = [(2.0, 3.0), (3.0, 4.0), (5.0, 12.0)]
    got = dict(completed(math.hypot, jobs, 2))
    assert got == {0: math.hypot(2, 3), 1: 5.0, 2: 13.0}
