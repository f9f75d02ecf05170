"""Issue 25 items 1-2: the default method tries what the library has before "failed";
"optimal" implies converged.

The first answer is made to fail (the fast path's solver replaced by one that returns its
real answer marked failed); the rescue then runs the real IPOPT and the real certificates,
and its answer is compared with the fast path's own optimum (a second solver).
"""

from __future__ import annotations

import dataclasses
import sys
import warnings
from pathlib import Path

import pytest

import grasp.solvers as solvers
from grasp.contact.fingertips import Hemisphere
from grasp.grasping.problem import pinch
from grasp.solvers import solve
from grasp.solvers.fallback import settle

sys.path.insert(0, str(Path(__file__).resolve().parent))
from generator import random_grasp  # noqa: E402


def _twisted_pinch():
    tip = Hemisphere(7.6e-3, "RTV 23")
    return pinch(
        0.04, friction=0.8, model="power_law", fingertip=tip, mass=0.1, wrench=[0, 0, 0, 0.01, 0, 0]
    )


def _failing_fast_path(monkeypatch):
    real = solvers.solver

    def broken(name):
        run = real(name)

        def failed(p, **kw):
            sol = run(p, **kw)
            return dataclasses.replace(
                sol, status="failed", message="numerical breakdown (try method='ipopt')"
            )

        return failed

    monkeypatch.setattr(solvers, "solver", broken)


def test_a_failed_first_answer_is_rescued_by_ipopt_and_matches_the_optimum(monkeypatch):
    p = _twisted_pinch()
    reference = solve(p)
    assert reference.status == "optimal"
    _failing_fast_path(monkeypatch)
    sol = solve(p)
    assert sol.status == "optimal", sol.message
    assert sol.converged and sol.verify().ok
    assert sol.objective == pytest.approx(reference.objective, rel=1e-6)
    assert "the default method failed" in sol.message and "IPOPT" in sol.message
    assert sol.extras["fallback"]["least_violation"] == 0.0
    # an explicit method is the caller's choice: no rescue
    assert solve(p, method="sequential").status == "failed"


def test_a_certified_infeasible_first_failure_becomes_infeasible(monkeypatch):
    # a twist no point contact resists: the rescue's certificate says infeasible
    p = pinch(0.04, friction=0.8, wrench=[0, 0, 0, 0.01, 0, 0])
    assert solve(p).status == "infeasible"
    _failing_fast_path(monkeypatch)
    sol = solve(p)
    assert sol.status == "infeasible", sol.message
    assert "cannot be resisted" in sol.message and "fallback" in sol.extras


def test_optimal_without_convergence_is_feasible():
    p = _twisted_pinch()
    sol = solve(p)
    assert sol.status == "optimal" and sol.converged
    stopped = dataclasses.replace(sol, extras={**sol.extras, "converged": False})
    out = settle(p, stopped, 1e-7)
    assert out.status == "feasible" and not out.converged
    assert "did not meet its stopping test" in out.message
    assert settle(p, sol, 1e-7) is sol  # an answer that met its test is returned as it was


@pytest.mark.slow
def test_the_last_undecided_audit_grasp_is_decided_infeasible():
    # seed 9102956 of the issue-25 audit seeds (the only failed of 3000): power-law and
    # hemicylinder patches under a 0.023 N load; no method found a point and none proved it
    # infeasible. With the hemicylinder's coupling rows the frozen-patch outer
    # approximation proves it infeasible, and the independent NLP (with the rows) finds no
    # feasible point
    from checker import classify

    p = random_grasp(9102956)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sol = solve(p)
    assert sol.status == "infeasible", sol.message
    assert "cannot be resisted" in sol.message
    assert classify(p, sol, seed=9102956, starts=5).kind == "ok"


def test_a_feasible_row_of_solve_contact_sets_keeps_its_objective(monkeypatch):
    # issue 25 item 4: a verified, uncertified row had a NaN objective. The reference
    # path's first row is reported feasible (its real answer, relabelled); the row must
    # keep that answer's objective and wrenches, as solve() does
    import numpy as np

    from grasp.solvers.batch import solve_contact_sets

    p = _twisted_pinch()
    n = 3
    points = np.broadcast_to([c.point_world for c in p.contacts], (n, 2, 3)).copy()
    points[:, :, 1] += np.array([0.0, 1e-3, -1e-3])[:, None]  # three grasps, moved along y
    frames = np.broadcast_to([c.frame_world for c in p.contacts], (n, 2, 3, 3))
    loads = np.broadcast_to(p.external_wrenches[0], (n, 6))
    real = solvers.solve
    answers = []

    def first_feasible(q, *args, **kw):
        sol = real(q, *args, **kw)
        if not answers:
            sol = dataclasses.replace(sol, status="feasible")
        answers.append(sol)
        return sol

    monkeypatch.setattr(solvers, "solve", first_feasible)
    res = solve_contact_sets(p, points, frames, loads, engine="clarabel")
    assert list(res.status) == ["feasible", "optimal", "optimal"]
    assert res.has_point.all() and list(res.found) == [False, True, True]
    for g, sol in enumerate(answers):
        assert res.objective[g] == pytest.approx(sol.objective, rel=1e-12)
        assert np.allclose(res.wrenches_local[g], sol.wrenches_local, rtol=0, atol=1e-12)
    assert np.isfinite(res.residual).all()
