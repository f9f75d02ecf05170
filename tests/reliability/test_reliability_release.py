"""The release certificate of a stalled answer (issue 16; grasp.solvers.global_check).

A solve whose optimum releases a contact can stall with that contact near zero force (seed
611 of the survey did: two contacts, the sequential steps 28 programs in, IPOPT from the
point not converging; since the hemicylinder's coupling rows it ends optimal).
:func:`certify_released` solves the problem with those contacts released
and certifies the original problem there when pressing a released contact does not pay to
first order (reduced costs in the dual of the zero-force cones). Checked against the
independent NLP of checker.py (IPOPT, and SLSQP where it covers the models) started with
the released contacts pressed, and on a grasp where pressing does pay, which it must reject.
"""

import dataclasses

import numpy as np
import pytest
from checker import Independent, classify
from generator import random_grasp

from grasp.contact.fingertips import Hemisphere
from grasp.grasping.problem import Contact, GraspProblem, contact_frame
from grasp.solvers import solve
from grasp.solvers.global_check import (
    RELEASE_MARGIN,
    _released,
    certify_released,
    confirm_stalled,
    near_zero,
    release_margins,
)
from grasp.solvers.scaling import load_scale, rescaled
from grasp.solvers.sequential import solve_sequential_local
from grasp.solvers.solution import CHECK_TOL

pytestmark = pytest.mark.filterwarnings("ignore::grasp.errors.PlausibilityWarning")

TIP = Hemisphere(0.0076, "RTV 23")


def _stalled(sol):
    """The same point reported as a stall (the sequential steps' status before the fix)."""
    return dataclasses.replace(sol, status="feasible", message="stalled")


def _pressed_starts(nlp, W, released, top):
    """Independent starts: the answer with each released contact pressed a little."""
    out = []
    for frac in (1e-3, 1e-2, 0.1):
        V = np.array(W, float)
        for i in released:
            V[i, :] = 0.0
            V[i, 2] = frac * top
        out.append(nlp.scaled(V))
    return out


def test_seed_611_no_longer_stalls_and_pinning_its_released_contact_costs():
    # seed 611 stalled with two contacts near zero force and the certificate answered it;
    # with the hemicylinder's coupling rows the sequential method ends optimal with one
    # contact released (c3), the independent check agrees, and the exact problem with c3
    # pinned at a small force ε (bounds (ε, ε)) has verified points only above the answer,
    # the higher the larger ε: consistent with releasing it (the certificate itself is
    # tested on the side pinches below, where releasing does and does not pay)
    p0 = random_grasp(611)
    p = rescaled(p0, 1.0 / load_scale(p0))  # the units solve() works in
    local = solve_sequential_local(p)
    assert local.status == "optimal", local.message
    assert near_zero(p, local) == [3]
    assert local.verify().ok
    assert classify(p, local, seed=611, starts=3).kind == "ok"
    top = float(local.wrenches_local[0, :, 2].max())
    last = local.objective
    for frac in (1e-4, 1e-3, 1e-2):
        contacts = list(p.contacts)
        c = contacts[3]
        contacts[3] = dataclasses.replace(
            c, model=c.wrench_model, normal_force_bounds=(frac * top, frac * top)
        )
        pinned = solve_sequential_local(dataclasses.replace(p, contacts=contacts))
        assert pinned.has_point and pinned.verify().ok
        assert pinned.objective > last
        last = pinned.objective


def test_releasing_a_pressed_contact_of_611_is_rejected():
    # c0 carries a large force at the optimum: without it the grasp holds at 3.3 times the
    # cost, and at that point pressing c0 does not fail to pay by the certificate's margin
    # (the rule certify_released applies: no margins, or the least at most RELEASE_MARGIN)
    p0 = random_grasp(611)
    p = rescaled(p0, 1.0 / load_scale(p0))
    sub = solve_sequential_local(_released(p, [0]))
    assert sub.found  # the grasp holds without c0, at a higher cost
    assert sub.objective > 3.0 * solve_sequential_local(p).objective
    margins, why = release_margins(p, sub.wrenches_local, [0])
    assert margins is None or min(margins) <= RELEASE_MARGIN, (margins, why)


def _side_pinch(mu: float) -> GraspProblem:
    """Two power-law fingers pinching along x, a third on the +y face; a +y load, a twist.

    The twist is about the third finger's normal (its torsion is o(N) near zero force).
    Without the third finger friction holds the 2 N load (``Σ N ≥ 2/μ``); the third finger
    pushes against it directly (``N = 2``). For μ = 1.5 friction is cheaper and the third
    finger is released at the optimum; for μ = 0.5 pressing it pays.
    """
    kw = {"friction": mu, "model": "power_law", "fingertip": TIP}
    contacts = [
        Contact("a", [-0.02, 0.0, 0.0], contact_frame([1.0, 0.0, 0.0]), **kw),
        Contact("b", [0.02, 0.0, 0.0], contact_frame([-1.0, 0.0, 0.0]), **kw),
        Contact("c", [0.0, 0.02, 0.0], contact_frame([0.0, -1.0, 0.0]), **kw),
    ]
    return GraspProblem(contacts, wrench=[0.0, 2.0, 0.0, 0.0, 0.004, 0.0])


def test_a_released_finger_that_does_not_pay_is_certified():
    p = _side_pinch(1.5)
    sub = solve_sequential_local(_released(p, [2]))
    assert sub.found
    sol = certify_released(p, _stalled(sub), solve_sequential_local, CHECK_TOL)
    info = sol.extras["release_certificate"]
    assert sol.status == "optimal" and info["certified"], info
    assert min(info["margins"]) > RELEASE_MARGIN
    assert sol.verify().ok
    # the default solve reaches the same point; the independent NLP from the third finger
    # pressed comes back to it: IPOPT lets the finger go (to 1e-11 N, where its product-form
    # cone admits a torsion the exact check refuses, so its point is read unchecked) and
    # SLSQP ends there or no lower
    assert abs(solve(p).objective - sol.objective) <= 1e-7 * sol.objective
    import checker

    nlp = Independent(p)
    W = sol.wrenches_local[0]
    top = float(W[:, 2].max())
    starts = _pressed_starts(nlp, W, [2], top)
    for y0 in starts:
        V = nlp.wrenches(nlp._run_ipopt(y0, False)[: nlp.n])
        assert V[2, 2] <= 1e-9 * top
        assert np.sum(V[:, 2]) >= sol.objective * (1.0 - 1e-8)
    checker.ENGINE = "slsqp"
    try:
        found = [got[1] for got in map(nlp.local, starts) if got is not None]
    finally:
        checker.ENGINE = "ipopt"
    assert found
    assert min(found) >= sol.objective * (1.0 - 1e-8)


def test_a_released_finger_that_pays_is_rejected():
    p = _side_pinch(0.5)
    sub = solve_sequential_local(_released(p, [2]))
    assert sub.found  # friction alone holds it: Σ N ≥ 2/μ = 4 N
    stalled = _stalled(sub)
    sol = certify_released(p, stalled, solve_sequential_local, CHECK_TOL)
    info = sol.extras["release_certificate"]
    assert sol.status == "feasible" and not info["certified"], info
    assert "pays" in info["why"]
    # it does pay: the optimum presses the third finger and is lower
    best = solve(p)
    assert best.status == "optimal"
    assert best.wrenches_local[0, 2, 2] > 0.5
    assert best.objective < 0.9 * sub.objective
    # the stall confirmation (the release tried first, then IPOPT) moves to the lower point
    confirmed = confirm_stalled(p, stalled, CHECK_TOL, solve_sequential_local)
    assert confirmed.objective <= stalled.objective * (1.0 + 1e-12)
    assert (
        "release_certificate" not in confirmed.extras
        or not (confirmed.extras["release_certificate"]["certified"])
    )
