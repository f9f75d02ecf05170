"""Seeded random grasps, each answer checked by an independent NLP (issue 16).

The default run solves 300 grasps (seeds 0-199, and 200-299 with hemicylinders), the slow
run 3000 (seeds 200-3199) (``GRASP_RELIABILITY_SLOW=1
pytest -m slow tests/reliability``: it is too long for CI); both
assert no false optimal, no false infeasible and no failed (checker.py says what each
means). The grasps are those of generator.py, the checks scipy SLSQP from several starts
on constraints written again in checker.py (IPOPT through CasADi from several starts).
The checker itself is tested first: it must catch planted wrong answers.
"""

import collections
import os
import warnings

import pytest
from checker import classify
from generator import random_grasp

from grasp.contact.fingertips import Hemisphere
from grasp.errors import PlausibilityWarning
from grasp.grasping.problem import pinch
from grasp.solvers import Solution, solve

DEFAULT = range(200)
#: The first seeds of the slow range (hemicylinders among the power-law patches), also run
#: by default so that CI sees every contact model.
DEFAULT_HEMICYLINDERS = range(200, 300)
SLOW = range(200, 3200)

#: Grasps that came back "failed" before issue 16's fixes (frozen-patch starts up to
#: 640 N only; a load of 1.8 mN checked at an absolute 1e-7 N): each must now be answered.
REGRESSIONS = (16, 50, 61, 82, 110, 181, 329)


def _survey(seeds, explore: bool = False) -> tuple[collections.Counter, list]:
    counts: collections.Counter = collections.Counter()
    bad = []
    for s in seeds:
        p = random_grasp(s)
        with warnings.catch_warnings():
            # random grasps include extreme patches on purpose (the warnings are tested apart)
            warnings.simplefilter("ignore", PlausibilityWarning)
            sol = solve(p)
        v = classify(p, sol, seed=s, explore=explore)
        counts[v.kind] += 1
        counts[f"status {sol.status}"] += 1
        if v.better_elsewhere:
            counts["better local optimum elsewhere"] += 1
        if v.kind != "ok":
            bad.append((s, v.kind, v.status, v.detail))
    return counts, bad


def test_checker_catches_planted_wrong_answers():
    tip = Hemisphere(0.0076, "RTV 23")
    p = pinch(0.04, model="power_law", fingertip=tip, friction=0.8, wrench=[0, 0, -2, 0.01, 0, 0])
    good = solve(p)
    assert classify(p, good).kind == "ok"
    # a squeeze added to both fingers: feasible, in equilibrium, but not optimal
    W = good.wrenches_local.copy()
    W[0, :, 2] += 0.5
    assert classify(p, Solution(p, "optimal", wrenches_local=W)).kind == "false_optimal"
    # an infeasible point: the friction limit exceeded on one finger
    W = good.wrenches_local.copy()
    W[0, 0, 2] *= 0.5
    assert classify(p, Solution(p, "optimal", wrenches_local=W)).kind == "false_optimal"
    # a feasible problem called infeasible, and a failure
    assert classify(p, Solution(p, "infeasible")).kind == "false_infeasible"
    assert classify(p, Solution(p, "failed")).kind == "failed"
    # a truly infeasible one (a twist on point contacts) called infeasible
    q = pinch(0.04, friction=0.8, wrench=[0, 0, 0, 0.01, 0, 0])
    assert classify(q, solve(q)).kind == "ok" and solve(q).status == "infeasible"


def test_checker_catches_planted_wrong_hemicylinder_answers():
    from checker import rectangle_ratio

    from grasp.contact.fingertips import Hemicylinder
    from grasp.contact.patch import rectangle_torsion_ratio

    # its own quadrature of the rectangle agrees with the library's Gauss rule
    for s in (0.01, 0.2, 1.0, 7.0):
        assert rectangle_ratio(s) == pytest.approx(rectangle_torsion_ratio(s, 1.0), rel=1e-7)
    tip = Hemicylinder(0.008, 0.02, "RTV 23")
    w = [0, 0, -2, 0.01, 0, 0]
    p = pinch(0.04, model="hemicylinder", fingertip=tip, friction=0.8, wrench=w)
    good = solve(p)
    assert good.status == "optimal" and classify(p, good).kind == "ok"
    b = 0.5 * tip.length
    # a tipping moment beyond b f_z on one finger (the equilibrium then fails too)
    W = good.wrenches_local.copy()
    W[0, 0, 3] = 1.5 * b * W[0, 0, 2]
    assert classify(p, Solution(p, "optimal", wrenches_local=W)).kind == "false_optimal"
    # torsion beyond the limit surface: twice the reported twist on both fingers
    W = good.wrenches_local.copy()
    W[0, :, 5] *= 2.0
    assert classify(p, Solution(p, "optimal", wrenches_local=W)).kind == "false_optimal"
    # a squeeze added: feasible but not optimal
    W = good.wrenches_local.copy()
    W[0, :, 2] += 0.5
    assert classify(p, Solution(p, "optimal", wrenches_local=W)).kind == "false_optimal"
    assert classify(p, Solution(p, "infeasible")).kind == "false_infeasible"


def test_generator_is_seeded_and_varied():
    a, b = random_grasp(7), random_grasp(7)
    assert a.describe() == b.describe()
    assert (a.external_wrenches == b.external_wrenches).all()
    problems = [random_grasp(s) for s in range(60)]
    assert {p.n_contacts for p in problems} == {2, 3, 4, 5}
    kinds = {m.name for p in problems for m in p.models}
    assert kinds == {"point", "fixed_patch", "power_law"}
    assert any(len({m.name for m in p.models}) > 1 for p in problems)  # mixed grasps
    assert any(p.normal_force_budget is not None for p in problems)
    assert any(c.normal_force_bounds[1] is not None for p in problems for c in p.contacts)


@pytest.mark.parametrize("seed", REGRESSIONS)
def test_former_failures_are_answered(seed):
    p = random_grasp(seed)
    sol = solve(p)
    assert sol.status in ("optimal", "infeasible"), sol.message
    v = classify(p, sol, seed=seed, starts=3)
    assert v.kind == "ok", v


def test_random_grasps_default_run():
    counts, bad = _survey(DEFAULT)
    assert not bad, bad[:5]
    assert counts["ok"] == len(DEFAULT)
    # the mix is not trivial: both answers occur often
    assert counts["status optimal"] > 0.3 * len(DEFAULT)
    assert counts["status infeasible"] > 0.2 * len(DEFAULT)


def test_random_grasps_with_hemicylinders_default_run():
    problems = [random_grasp(s) for s in DEFAULT_HEMICYLINDERS]
    assert sum(any(m.name == "hemicylinder" for m in p.models) for p in problems) >= 25
    counts, bad = _survey(DEFAULT_HEMICYLINDERS)
    assert not bad, bad[:5]
    assert counts["ok"] == len(DEFAULT_HEMICYLINDERS)


@pytest.mark.slow
@pytest.mark.skipif(
    not os.environ.get("GRASP_RELIABILITY_SLOW"),
    reason="the 3000-grasp survey takes 10-80 min: set GRASP_RELIABILITY_SLOW=1 to run it",
)
def test_random_grasps_slow_run():
    counts, bad = _survey(SLOW, explore=True)
    assert not bad, bad[:5]
    assert counts["ok"] == len(SLOW)
