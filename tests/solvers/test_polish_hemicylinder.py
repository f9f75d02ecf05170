"""The Newton polish on hemicylinder contacts: torsion, tipping limits in the KKT system.

Polished optima are compared with the sequential method alone (``newton=False``) and
IPOPT, and checked against the exact hemicylinder model (limit surface and centre of
pressure on the patch). Problems with a binding tipping limit must be polished with that
limit on its edge.
"""

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pytest

from grasp.contact.fingertips import Hemicylinder
from grasp.grasping.build import load_problem
from grasp.grasping.problem import pinch
from grasp.solvers import polish, solve
from grasp.solvers.conic import Geometry
from grasp.solvers.polish import active_set

ROOT = Path(__file__).resolve().parents[2]
TIP = Hemicylinder(0.0076, 0.0152, "RTV 1701")


def _pinch(wrench, objective="min_normal_force", tip=TIP):
    return pinch(
        0.04, model="hemicylinder", fingertip=tip, wrench=wrench, friction=0.8, objective=objective
    )


def _tipping(sol):
    return np.array(
        [m.tipping_ratio(sol.wrenches_local[0, i]) for i, m in enumerate(sol.problem.models)]
    )


@pytest.mark.parametrize(
    "name, objectives",
    [
        ("tripod-hemicylinder", ("min_normal_force", "min_max_normal_force", "max_margin")),
        ("allegro-cylinder-hemicylinder", ("min_normal_force", "min_max_normal_force")),
    ],
)
def test_bundled_hemicylinder_problems_are_polished(name, objectives):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        base = load_problem(ROOT / "problems" / f"{name}.toml")
    compared = 0  # answers IPOPT (a second solver) confirmed: a floor below (issue 25)
    for objective in objectives:
        kw = {"objective": objective}
        if objective == "max_margin":
            kw["normal_force_budget"] = 1.5 * solve(base, newton=False).objective
        p = dataclasses.replace(base, **kw)
        fast, slow = solve(p), solve(p, newton=False)
        ip = solve(p, method="ipopt")
        assert fast.extras["newton"] is not None, objective
        assert fast.iterations <= 2, objective
        assert fast.converged and fast.verify(1e-7).ok, objective
        assert fast.objective == pytest.approx(slow.objective, rel=1e-6), objective
        if ip.status == "optimal":
            compared += 1
            assert fast.objective == pytest.approx(ip.objective, rel=1e-6), objective
    print(f"\nIPOPT compared {compared} of {len(objectives)}")
    assert compared == len(objectives), compared  # measured: all of them


@pytest.mark.parametrize(
    "wrench",
    [
        [0.0, 0.0, 0.0, 0.01, 0.02, 0.0],  # torsion and tipping about the axis: not binding
        [0.0, 1.0, -1.0, 0.005, 0.0, 0.02],  # both tipping limits on the edge
        [0.0, 0.0, -1.0, 0.0, 0.0, 0.03],
    ],
)
def test_pinch_with_tipping_agrees_with_ipopt(wrench):
    p = _pinch(wrench)
    fast, slow = solve(p), solve(p, newton=False)
    ip = solve(p, method="ipopt")
    assert fast.extras["newton"] is not None
    assert fast.verify(1e-7).ok and fast.converged
    assert fast.objective == pytest.approx(slow.objective, rel=1e-6)
    assert ip.status == "optimal"
    assert fast.objective == pytest.approx(ip.objective, rel=1e-6)
    assert np.all(_tipping(fast) <= 1.0 + 1e-9)


def test_a_binding_tipping_limit_is_on_its_edge():
    p = _pinch([0.0, 1.0, -1.0, 0.005, 0.0, 0.02])
    sol = solve(p)
    assert sol.extras["newton"] is not None
    ratio = _tipping(sol)
    assert np.all(np.abs(ratio - 1.0) < 1e-9), ratio  # centre of pressure on the patch edge
    # the same from the model's own limits: the larger of |m_x|/(b f), |m_y|/(a(f) f) is 1
    for i, m in enumerate(p.models):
        mx, my = m.tipping_limits(sol.wrenches_local[0, i, 2])
        w = sol.wrenches_local[0, i]
        assert max(abs(w[3]) / mx, abs(w[4]) / my) == pytest.approx(1.0, abs=1e-9)


def test_uniform_pressure_hemicylinder():
    tip = Hemicylinder(0.0076, 0.0152, "RTV 1701", pressure="uniform")
    p = _pinch([0.0, 1.0, -1.0, 0.005, 0.0, 0.02], tip=tip)
    fast, slow = solve(p), solve(p, newton=False)
    assert fast.extras["newton"] is not None
    assert fast.verify(1e-7).ok
    assert fast.objective == pytest.approx(slow.objective, rel=1e-6)


def test_a_wrong_tipping_guess_is_not_certified(monkeypatch):
    # one round only: a pattern that binds a tipping limit the optimum does not bind (or
    # frees one it binds) must be refused by the certificate, not corrected
    p = _pinch([0.0, 1.0, -1.0, 0.005, 0.0, 0.02])
    # the polished answer: the sequential one alone has the same objective but other
    # internal tipping moments, where the polish's proximal term lands the right contact
    # on a coupling row (a second round binds it)
    ref = solve(p)
    assert ref.extras["newton"] is not None
    monkeypatch.setattr(active_set, "MAX_ROUNDS", 1)
    geo = Geometry.of(p)
    assert polish.polish(p, ref.wrenches_local, geo) is not None  # the right guess
    wrong = ref.wrenches_local.copy()
    wrong[0, :, 3:5] *= 0.5  # tipping moments well inside: the limits guessed free
    assert polish.polish(p, wrong, geo) is None
    released = ref.wrenches_local.copy()
    released[0, 0] = 0.0
    assert polish.polish(p, released, geo) is None


@pytest.mark.parametrize("pressure", ["hertz", "uniform"])
def test_arm_derivatives_match_automatic_differentiation(pressure):
    # the Hertz arm's hand-written node derivatives against CasADi's AD of the same rule
    import casadi as ca

    from grasp.grasping.problem import Contact
    from grasp.solvers.formulations import Formulation, formulation_of

    tip = Hemicylinder(0.0076, 0.0152, "RTV 1701", pressure=pressure)
    m = Contact("c", [0, 0, 0], np.eye(3), friction=1.0, model="power_law", fingertip=tip)
    model = m.wrench_model
    form = formulation_of(model)
    law = form.polish_law(model)
    f = ca.SX.sym("f")
    mine = ca.Function("m", [f], list(form.polish_arm_derivatives(law.form, f, law.params)))
    ad = ca.Function(
        "a", [f], list(Formulation.polish_arm_derivatives(form, law.form, f, law.params))
    )
    for force in (0.01, 0.3, 2.0, 40.0):
        for x, y in zip(mine(force), ad(force), strict=True):
            assert float(x) == pytest.approx(float(y), rel=1e-10, abs=1e-300)
        assert float(mine(force)[0]) == pytest.approx(model.torsion_arm(force), rel=1e-12)
