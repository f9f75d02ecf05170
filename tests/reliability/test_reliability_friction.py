"""Friction coefficients from 1e-3 to 1e6 end optimal or infeasible, and right (issue 16).

The sequential method's restricted cones carried μ² (``w ≤ μ² f``, ``w f ≥ ‖f_t‖²``): at
μ = 1e6 their legs were 1e12 apart and a power-law pinch ended ``failed``; at μ = 1e-3 a
hemicylinder pinch did too. The legs are now balanced by μ (``grasp.solvers.spec.
leg_scale``). Every answer here is checked by the independent NLP of checker.py, and the
untwisted pinch against its closed form ``Σ f_z = |load| / μ``.
"""

import math

import numpy as np
import pytest
from checker import classify

from grasp.contact.fingertips import Hemicylinder, Hemisphere
from grasp.grasping.grasp_map import contact_frame
from grasp.grasping.problem import Contact, GraspProblem, pinch
from grasp.solvers import solve
from grasp.solvers.spec import PLAIN_MU_RANGE, leg_scale

TIP = Hemisphere(0.0076, "RTV 23")
CYL = Hemicylinder(0.008, 0.02, "RTV 23")
MODELS = ("point", "fixed_patch", "power_law", "hemicylinder")
MUS = (1e-3, 0.1, 30.0, 1e3, 1e6)

pytestmark = pytest.mark.filterwarnings("ignore::grasp.errors.PlausibilityWarning")


def _kw(model: str) -> dict:
    if model == "point":
        return {"model": "point"}
    if model == "fixed_patch":
        return {"model": "fixed_patch", "fingertip": TIP, "patch_force": 5.0}
    if model == "power_law":
        return {"model": "power_law", "fingertip": TIP}
    return {"model": "hemicylinder", "fingertip": CYL}


def _three(model: str, mu: float) -> GraspProblem:
    """Three fingers 120° apart on a 3 cm sphere, a load with a moment."""
    contacts = []
    for i in range(3):
        a = 2.0 * math.pi * i / 3.0 + 0.3
        d = np.array([math.cos(a), math.sin(a), 0.2])
        d /= np.linalg.norm(d)
        kw = _kw(model)
        contacts.append(
            Contact(
                f"c{i}",
                0.03 * d,
                contact_frame(-d),
                friction=mu,
                model=kw.pop("model"),
                **kw,
            )
        )
    return GraspProblem(contacts, wrench=[0.3, -0.2, -2.0, 0.004, 0.002, 0.006])


def test_leg_scale_is_plain_near_one_and_mu_far_from_it():
    lo, hi = PLAIN_MU_RANGE
    assert leg_scale(1.0) == leg_scale(lo) == leg_scale(hi) == 1.0
    assert leg_scale(1e6) == 1e6 and leg_scale(1e-3) == 1e-3


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("mu", MUS)
def test_pinch_over_six_decades_of_friction(model, mu):
    # no twist: every model needs Σ f_z = 2 N / μ (each finger at its friction limit)
    p = pinch(0.04, friction=mu, wrench=[0, 0, -2, 0, 0, 0], **_kw(model))
    sol = solve(p)
    assert sol.status == "optimal", sol.message
    assert sol.objective == pytest.approx(2.0 / mu, rel=1e-6)
    assert classify(p, sol).kind == "ok"
    # a twist: carried by torsion (patches) or infeasible (point contacts)
    q = pinch(0.04, friction=mu, wrench=[0, 0, -2, 0.01, 0, 0], **_kw(model))
    sol = solve(q)
    assert sol.status == ("infeasible" if model == "point" else "optimal"), sol.message
    v = classify(q, sol, starts=3)
    assert v.kind == "ok", v


@pytest.mark.parametrize("model", MODELS)
@pytest.mark.parametrize("mu", MUS)
def test_three_finger_grasp_over_six_decades_of_friction(model, mu):
    p = _three(model, mu)
    sol = solve(p)
    assert sol.status in ("optimal", "infeasible"), sol.message
    v = classify(p, sol, starts=3)
    assert v.kind == "ok", v


def test_the_polish_never_returns_the_previous_problems_answer():
    # the compiled Newton function leaves its output buffer untouched when an evaluation
    # fails; a power-law pinch at μ = 1e5 solved after one at μ = 7 came back "optimal"
    # with the μ = 7 wrenches (feasible, 3000 times too large)
    first = solve(pinch(0.04, friction=7.0, wrench=[0, 0, -2, 0.01, 0, 0], **_kw("power_law")))
    q = pinch(0.04, friction=1e5, wrench=[0, 0, -2, 0.01, 0, 0], **_kw("power_law"))
    sol = solve(q)
    assert sol.status == "optimal"
    assert sol.objective < 1e-3 * first.objective
    assert classify(q, sol, starts=3).kind == "ok"
