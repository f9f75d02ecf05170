"""The sequential method's phases on their own (grasp.solvers.sequential.method)."""

import sys
from pathlib import Path

import numpy as np

from grasp.solvers.sequential import SequentialMethod, solve_sequential
from grasp.solvers.solution import residuals

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from grasps import grasp_problem  # noqa: E402

OPTS = dict(max_iter=100, rtol=1e-9, accelerate=True, check_tol=1e-7, settings=None, cache=None)


def test_start_balances_the_load_and_first_step_is_exact_feasible():
    p = grasp_problem(2, "power_law")
    sm = SequentialMethod(p, newton=False, **OPTS)
    W0, f_ref, cap, prog = sm.start()
    assert W0.shape == (1, 4, 6) and f_ref > 0 and cap >= f_ref
    assert residuals(p, W0, 1.0, 1e-6).equilibrium < 1e-6  # a frozen patch: balanced, not exact
    prog, raw, y_first = sm.first_step(W0, f_ref, cap, prog)
    W1 = prog.wrenches(raw.x)
    res = residuals(p, W1, 1.0, 1e-7)
    assert res.ok, res  # every restricted iterate is exact-feasible
    np.testing.assert_array_equal(y_first, W0[:, :, 2])
    assert sm.st.n_solves == 2


def test_stopping_test_is_the_geometric_tail():
    sm = SequentialMethod(grasp_problem(2, "power_law"), newton=False, **OPTS)
    assert sm.remaining_of(0.3, np.ones(3)) == 0.3  # no previous residual: the decrease
    sm.st.g_cur = np.array([2.0, 0.0])
    r = 1.0 / 4.0  # ‖g_new‖² / ‖g_cur‖²
    assert np.isclose(sm.remaining_of(0.3, np.array([1.0, 0.0])), 0.3 * r / (1 - r))
    sm.st.last_dec = 0.5  # the ratio of the last two decreases bounds r from below
    assert np.isclose(sm.remaining_of(0.3, np.array([1.0, 0.0])), 0.3 * 0.6 / 0.4)


def test_the_class_is_what_solve_sequential_runs():
    p = grasp_problem(4, "power_law")
    a = solve_sequential(p, newton=False)
    b = SequentialMethod(p, newton=False, **OPTS).solve()
    assert a.status == b.status == "optimal"
    assert a.objective == b.objective and a.iterations == b.iterations
