"""Statuses a planner can trust (issue 16): NaN never verifies, relative checks, frames.

Each test compares with a closed form or a second, independent computation.
"""

import dataclasses
import math

import numpy as np
import pytest

from grasp.cli.solve import EXIT_CODES
from grasp.contact.fingertips import Hemisphere
from grasp.errors import ValidationError
from grasp.grasping.problem import Contact, GraspProblem, contact_frame, pinch
from grasp.solvers import Residuals, Solution, solve
from grasp.solvers.batch import solve_contact_sets

# loads from 1e-12 to 1e8 N and fingertips down to 1e-30 m on purpose: their plausibility
# warnings are expected here (tests/test_plausibility.py tests the warnings themselves)
pytestmark = pytest.mark.filterwarnings("ignore::grasp.errors.PlausibilityWarning")

TIP = Hemisphere(0.0076, "RTV 23")


def _weight_pinch(weight: float, mu: float = 0.5):
    """Two point contacts holding a weight [N]: closed form f_z = W/(2μ) per finger."""
    return pinch(0.04, friction=mu, wrench=[0.0, 0.0, -weight, 0.0, 0.0, 0.0])


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_verify_rejects_nan_and_inf_wrenches(bad):
    p = _weight_pinch(1.0)
    W = np.zeros((1, 2, 6))
    W[0, :, 2] = 1.0
    W[0, 0, 0] = bad
    sol = Solution(p, "optimal", wrenches_local=W)
    res = sol.verify()
    assert not res.ok and not sol.is_optimal()
    assert math.isinf(res.worst)
    # the scalar class itself: NaN in any field never passes
    assert not Residuals(math.nan, 0.0, 0.0).ok
    assert not Residuals(0.0, 0.0, math.nan).ok
    assert not Residuals(0.0, math.nan, 0.0).ok


@pytest.mark.parametrize("weight", [1e-12, 1e-6, 1e-3, 1.0, 1e3, 1e5, 1e8])
def test_check_is_relative_to_the_load(weight):
    # the exact optimum of the closed form, and the same with a relative error of 1e-5
    # (fails at tol 1e-7) and 1e-9 (passes) in one normal force: judged alike at any scale
    p = _weight_pinch(weight)
    sol = solve(p)
    assert sol.status == "optimal"
    assert sol.objective == pytest.approx(weight / 0.5, rel=1e-7)
    for err, ok in ((1e-5, False), (1e-9, True)):
        W = sol.wrenches_local.copy()
        W[0, 0, 1] += err * weight  # a tangential error: equilibrium off by err·W
        res = Solution(p, "optimal", wrenches_local=W).verify(1e-7)
        assert res.ok is ok, (weight, err, res)
        assert res.equilibrium == pytest.approx(err * weight, rel=1e-3)


def test_zero_load_has_an_absolute_floor():
    p = pinch(0.04, friction=0.5)
    W = np.zeros((1, 2, 6))
    assert Solution(p, "optimal", wrenches_local=W).verify().ok
    W[0, 0, 2] = W[0, 1, 2] = 1e-12  # below the floor (1e-9 N at tol 1e-7)
    W[0, 0, 0] = 1e-11  # outside the cone by 1e-11 N - μ·1e-12 N
    assert Solution(p, "optimal", wrenches_local=W).verify().ok
    W[0, 0, 0] = 1e-6
    assert not Solution(p, "optimal", wrenches_local=W).verify().ok


def test_contact_sets_reject_non_orthonormal_frames():
    template = pinch(0.04, friction=0.5, wrench=[0, 0, -1.0, 0, 0, 0])
    P = np.array([[c.point_world for c in template.contacts]])
    R = np.array([[c.frame_world for c in template.contacts]])
    ok = solve_contact_sets(template, P, R)
    assert ok.status[0] == "optimal"
    assert ok.objective[0] == pytest.approx(solve(template).objective, rel=1e-7)
    for what in ("long", "skew", "mirror"):
        bad = R.copy()
        if what == "long":
            bad[0, 1, :, :2] *= 2.0  # tangent axes of length 2: would halve the objective
        elif what == "skew":
            bad[0, 1, :, 0] = (bad[0, 1, :, 0] + 0.1 * bad[0, 1, :, 1]) / math.hypot(1, 0.1)
        else:
            bad[0, 1, :, 0] *= -1.0  # left-handed
        with pytest.raises(ValidationError, match=r"frames_world\[0, 1\]"):
            solve_contact_sets(template, P, bad)


def test_contact_sets_agree_with_solve_on_status_and_objective():
    # random convex grasps, some infeasible, some with tiny loads: the array path and
    # one-by-one solve give the same status, and the same objective when optimal
    rng = np.random.default_rng(16)
    n, k = 60, 3
    tips = {"friction": 0.6, "model": "fixed_patch", "fingertip": TIP, "patch_force": 2.0}
    contacts = [
        Contact(f"c{i}", 0.02 * d, contact_frame(-d), **tips)
        for i, d in enumerate(np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0]]))
    ]
    template = GraspProblem(contacts)
    P = np.zeros((n, k, 3))
    R = np.zeros((n, k, 3, 3))
    loads = np.zeros((n, 6))
    for g in range(n):
        for i in range(k):
            d = rng.normal(size=3)
            d /= np.linalg.norm(d)
            P[g, i] = 0.02 * d
            R[g, i] = contact_frame(-d)
        loads[g] = rng.normal(size=6) * np.array([1, 1, 1, 0.02, 0.02, 0.02])
        loads[g] *= 10.0 ** rng.uniform(-3, 2)
    batch = solve_contact_sets(template, P, R, loads)
    for g in range(n):
        contacts = [
            dataclasses.replace(c, model=c.wrench_model, point_world=P[g, i], frame_world=R[g, i])
            for i, c in enumerate(template.contacts)
        ]
        one = solve(dataclasses.replace(template, contacts=contacts, wrench=loads[g]))
        assert one.status == batch.status[g], g
        if one.found:
            assert batch.objective[g] == pytest.approx(one.objective, rel=1e-6, abs=1e-9)
    assert {"optimal", "infeasible"} <= set(batch.status.tolist())


def test_feasible_status_has_its_own_exit_code():
    assert EXIT_CODES["optimal"] == 0
    assert EXIT_CODES["feasible"] not in (0, 1, 2)
    assert EXIT_CODES["infeasible"] == EXIT_CODES["failed"] == 1


@pytest.mark.parametrize("twist", [1e-10, 1e-6, 0.02, 50.0])
def test_power_law_twist_matches_closed_form_at_any_scale(twist):
    # two opposing power-law patches carry a pure twist m: each N = (m/(2 c_k μ c))^(1/(1+γ))
    # (THEORY §4); tiny and huge twists are solved in scaled force units and checked here
    p = pinch(0.04, model="power_law", fingertip=TIP, wrench=[0, 0, 0, twist, 0, 0])
    sol = solve(p)
    c, g, ck = TIP.law.c, TIP.gamma, TIP.torsion_coefficient
    N = (twist / (2.0 * ck * 1.0 * c)) ** (1.0 / (1.0 + g))
    assert sol.status == "optimal", sol.message
    assert sol.normal_forces[0] == pytest.approx([N, N], rel=1e-6)
    assert sol.verify(1e-7).ok


def test_fixed_patch_objective_is_homogeneous_in_the_load():
    # point and fixed-patch models are invariant under a change of force unit: the
    # optimum scales exactly with the load, from 1e-12 N to 1e6 N
    base = [0.0, 0.0, -1.0, 0.002, 0.0, 0.003]
    ref = None
    for s in (1e-12, 1e-6, 1e-3, 1.0, 1e3, 1e6):
        p = pinch(
            0.04,
            model="fixed_patch",
            fingertip=TIP,
            patch_force=1.0,
            friction=0.5,
            wrench=np.array(base) * s,
        )
        sol = solve(p)
        assert sol.status == "optimal" and sol.verify().ok, (s, sol.message)
        ref = sol.objective / s if ref is None else ref
        assert sol.objective / s == pytest.approx(ref, rel=1e-7)


@pytest.mark.parametrize("radius", [1e-30, 1e-12, 1e-6, 0.0076])
def test_tiny_fingertips_meet_the_closed_form_or_the_stated_cap(radius):
    # a pure twist m on two opposing power-law patches: N = (m/(2K))^(1/(1+γ)) each,
    # K = c_k μ c(R). Either the solver finds it, or it needs more than the force cap and
    # "infeasible" says "up to <cap> N" (a tiny patch once gave a false certificate)
    tip = Hemisphere(radius, "RTV 23")
    p = pinch(0.04, model="power_law", fingertip=tip, wrench=[0, 0, 0, 0.02, 0, 0])
    K = tip.torsion_coefficient * tip.law.c
    N = (0.02 / (2.0 * K)) ** (1.0 / (1.0 + tip.gamma))
    sol = solve(p)
    if N < 1e6:  # the cap: 1e6 times the force scale (0.02 N·m / 0.02 m = 1 N)
        assert sol.status == "optimal", sol.message
        assert sol.normal_forces[0] == pytest.approx([N, N], rel=1e-6)
    else:
        assert sol.status == "infeasible" and "up to 1e+06 N" in sol.message
