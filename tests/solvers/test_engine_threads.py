"""Serial and parallel kernel calls of the batched engine (grasp.solvers.engine.threads):
the same rows solved with every kernel call serial and with every call cut into pieces on
numba's threads give the same statuses, objectives (1e-12 relative), wrenches and
gradients, for convex, power-law and hemicylinder templates, single- and two-case; a
small call equals the same rows inside a large one."""

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest

from grasp.solvers.batch import solve_contact_sets

pytest.importorskip("numba")  # the grasp[engine] extra; CI installs it with grasp[test]

from grasp.solvers.engine import threads  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from grasps import grasp_geometry, grasp_problem, grasp_problem_hemicylinder  # noqa: E402

FIELDS = (
    "wrenches_local",
    "d_objective_d_points",
    "d_objective_d_frames",
    "d_objective_d_wrenches",
)


def _arrays(seeds):
    geo = [grasp_geometry(s) for s in seeds]
    return (np.array([g[i] for g in geo]) for i in range(3))


def _template(kind):
    return grasp_problem_hemicylinder(0) if kind == "hemicylinder" else grasp_problem(0, kind)


def _same(a, b, rows=slice(None)):
    """``a`` equals rows ``rows`` of ``b``: statuses, objectives to 1e-12, arrays to 1e-9."""
    assert a.status.tolist() == b.status[rows].tolist()
    ok = a.found
    assert np.any(ok)
    ob = b.objective[rows]
    np.testing.assert_allclose(a.objective[ok], ob[ok], rtol=1e-12, atol=0.0)
    for key in FIELDS:
        x, y = getattr(a, key), getattr(b, key)[rows]
        scale = np.nanmax(np.abs(y[ok]))
        np.testing.assert_allclose(x[ok], y[ok], rtol=0.0, atol=1e-9 * scale)
    np.testing.assert_array_equal(a.degenerate, b.degenerate[rows])


def test_chunks_rule():
    """Serial below ``ROWS_PER_THREAD`` rows per thread, at most ``threads`` pieces."""
    r = threads.ROWS_PER_THREAD
    assert threads.chunks(1, 8) == 1
    assert threads.chunks(2 * r - 1, 8) == 1
    assert threads.chunks(2 * r, 8) == 2
    assert threads.chunks(100 * r, 8) == 8
    assert threads.chunks(100 * r, 1) == 1
    assert 1 <= threads.chunks(10**6) <= threads.available_threads()


@pytest.mark.parametrize("kind", ["fixed_patch", "power_law", "hemicylinder"])
@pytest.mark.parametrize("cases", [1, 2])
def test_serial_and_parallel_kernels_give_the_same_rows(kind, cases, monkeypatch):
    if threads.available_threads() < 2:
        pytest.fail("needs at least 2 numba threads to run the parallel kernels")
    t = _template(kind)
    P, R, W = _arrays(range(24))
    if cases == 2:  # a second load case: other grasps' loads, halved
        _, _, W2 = _arrays(range(100, 124))
        W = np.stack([W, 0.5 * W2], axis=1)
        t = dataclasses.replace(t, wrench=W[0], mass=0.0)

    def run():
        return solve_contact_sets(t, P, R, W, engine="batched", gradients=True)

    monkeypatch.setattr(threads, "ROWS_PER_THREAD", 10**9)  # every call serial
    serial = run()
    monkeypatch.setattr(threads, "ROWS_PER_THREAD", 1)  # every call in pieces
    assert threads.chunks(2) == 2
    parallel = run()
    assert serial.engine == parallel.engine == "batched"
    _same(serial, parallel)
    monkeypatch.undo()  # the default rule: one small call against rows of the large one
    for rows in (slice(5, 6), slice(8, 12)):
        one = solve_contact_sets(t, P[rows], R[rows], W[rows], engine="batched", gradients=True)
        _same(one, parallel, rows)
