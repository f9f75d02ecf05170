"""One table of solver methods for solve() and the batch API."""

import sys
from pathlib import Path

import numpy as np
import pytest

from grasp.errors import UnknownNameError, ValidationError
from grasp.solvers import METHODS, batch, ipopt, registry, solve
from grasp.solvers.sequential import solve_sequential

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from grasps import grasp_problem  # noqa: E402


def test_solve_and_batch_share_the_table():
    assert batch.METHODS is METHODS is registry.METHODS
    assert METHODS[0] == "auto"
    for name in METHODS[1:]:
        fn = registry.solver(name)
        assert callable(fn) and fn.__name__ == f"solve_{name}"


def test_auto_resolves_by_convexity():
    assert registry.resolve("auto", grasp_problem(0, "fixed_patch")) == "clarabel"
    assert registry.resolve("auto", grasp_problem(0, "power_law")) == "sequential"
    assert registry.resolve("ipopt", grasp_problem(0, "power_law")) == "ipopt"


def test_unknown_method_names_the_known_ones():
    with pytest.raises(UnknownNameError, match="sequential"):
        solve(grasp_problem(0, "fixed_patch"), "newton")
    with pytest.raises(UnknownNameError):
        registry.solver("auto")


def test_solve_dispatches_through_the_table():
    p = grasp_problem(3, "fixed_patch")
    a = solve(p, "cvxpy")
    b = registry.solver("clarabel")(p, check_tol=1e-7)
    assert a.status == b.status == "optimal"
    assert abs(a.objective - b.objective) <= 1e-6 * abs(b.objective)


def test_the_ipopt_method_starts_from_the_sequential_solution():
    """The warm start is the method's (grasp.solvers.ipopt_method); the NLP itself needs a
    start or ``warm_start=False`` and says so."""
    p = grasp_problem(2, "power_law")
    with pytest.raises(ValidationError, match="method='ipopt'"):
        ipopt.solve_ipopt(p)
    a = registry.solver("ipopt")(p, check_tol=1e-7)
    b = ipopt.solve_ipopt(p, initial=solve_sequential(p, check_tol=1e-7), check_tol=1e-7)
    assert a.status == b.status == "optimal"
    assert a.extras["warm_start"] and b.extras["warm_start"]
    assert a.objective == b.objective
    assert np.array_equal(a.wrenches_local, b.wrenches_local)
