"""Stalled sequential solves confirmed by IPOPT from the stalled point (issue 16).

The 3000-grasp survey of this session found 8 grasps (all with hemicylinders or power-law
patches at large forces) where the sequential steps stalled a few programs before their
stopping test and the answer was ``"feasible"``. With the polish package covering
hemicylinders, one of them (seed 2099) still stalls; IPOPT started at the stalled point
(:func:`grasp.solvers.global_check.confirm_stalled`) reaches a KKT point within 1e-6 of
it, so it is ``"optimal"`` (a local certificate), checked here by the independent NLP of
checker.py. The confirmation itself is also tested on a point stopped early on purpose.
"""

import pytest
from checker import classify
from generator import random_grasp

from grasp.contact.fingertips import Hemisphere
from grasp.grasping.problem import pinch
from grasp.solvers import solve
from grasp.solvers.global_check import CONFIRM_RTOL, confirm_stalled
from grasp.solvers.scaling import needs_rescaling, solve_rescaled
from grasp.solvers.sequential import solve_sequential_local
from grasp.solvers.solution import CHECK_TOL

pytestmark = pytest.mark.filterwarnings("ignore::grasp.errors.PlausibilityWarning")

#: Survey grasps whose sequential solve stalls before max_iter.
STALLED = (2099,)


@pytest.mark.parametrize("seed", STALLED)
def test_stalled_answers_are_confirmed_and_never_worse(seed):
    # the sequential steps alone (newton=False): with the Newton polish, which covers
    # hemicylinders since issue 13, 958 and 2911 are certified before any step can stall
    import functools

    steps = functools.partial(solve_sequential_local, newton=False)
    p = random_grasp(seed)
    if needs_rescaling(p):
        local = solve_rescaled(p, steps, CHECK_TOL)
    else:
        local = steps(p)
    assert local.status == "feasible"
    sol = solve(p, newton=False)
    assert sol.status == "optimal", sol.message
    assert sol.extras["confirmed"]["by"] == "ipopt"
    # the answer is the stalled point or a lower KKT point, never a worse one
    assert sol.objective <= local.objective * (1.0 + 1e-12)
    kkt = sol.extras["confirmed"]["kkt_objective"]
    assert kkt - sol.objective <= CONFIRM_RTOL * max(1.0, abs(sol.objective))
    v = classify(p, sol, seed=seed, starts=3)
    assert v.kind == "ok", v
    # with the polish (the default) the answer is optimal at IPOPT's KKT point too
    polished = solve(p)
    assert polished.status == "optimal", polished.message
    assert abs(polished.objective - kkt) <= CONFIRM_RTOL * max(1.0, abs(kkt))


def test_the_confirmation_never_makes_a_point_worse():
    # a point stopped after two programs (not stationary): IPOPT from it reaches a lower
    # KKT point, which is returned; the objective never rises
    tip = Hemisphere(0.0076, "RTV 23")
    for w in ([0, 0, -2, 0.01, 0, 0], [0.5, 0, -2, 0.02, 0.01, 0]):
        p = pinch(0.04, model="power_law", fingertip=tip, friction=0.8, wrench=w)
        early = solve_sequential_local(p, newton=False, max_iter=2)
        assert early.status == "feasible"
        sol = confirm_stalled(p, early, CHECK_TOL)
        assert sol.status == "optimal" and sol.verify().ok
        assert sol.objective <= early.objective
        assert sol.extras["confirmed"]["kkt_objective"] == sol.objective
        assert classify(p, sol, starts=3).kind == "ok"
    # anything but "feasible" is returned as it is
    assert confirm_stalled(p, sol, CHECK_TOL) is sol


def test_a_run_stopped_by_max_iter_stays_feasible():
    # the confirmation is for stalls only: a caller who limits the programs gets no IPOPT
    tip = Hemisphere(0.0076, "RTV 23")
    p = pinch(0.04, model="power_law", fingertip=tip, friction=0.8, wrench=[0, 0, -2, 0.01, 0, 0])
    sol = solve(p, newton=False, max_iter=2)
    assert sol.status == "feasible"
    assert "confirmed" not in sol.extras


def test_ipopt_on_a_released_contact_is_a_status_not_a_crash():
    # normal-force bounds (0, 0) (the global check's released variants): IPOPT's f_z ≥ ε
    # floor made the bounds cross and CasADi raised "Ill-posed problem"
    import dataclasses

    tip = Hemisphere(0.0076, "RTV 23")
    p = pinch(0.04, model="power_law", fingertip=tip, friction=0.8, wrench=[0, 0, -2, 0.01, 0, 0])
    c0 = p.contacts[0]
    off = dataclasses.replace(c0, model=c0.wrench_model, normal_force_bounds=(0.0, 0.0))
    q = dataclasses.replace(p, contacts=[off, p.contacts[1]])
    sol = solve(q, method="ipopt")
    assert sol.status in ("failed", "infeasible")
    assert solve(q).status == "infeasible"  # one finger cannot hold a twisted pinch
