"""One table of solver methods for solve() and the batch API."""

import sys
from pathlib import Path

import pytest

from grasp.errors import UnknownNameError
from grasp.solvers import METHODS, batch, registry, solve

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
