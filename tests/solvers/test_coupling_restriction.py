"""The hemicylinder's coupling rows in the conic programs and the sequential restriction.

The restriction bounds the rows' term ``κ(f) p`` (``κ = a/b``, ``p = μ f_z − s2 f_y``) from
below by ``κ̄ (1+γ) p − c_v p²/f − c_u f̄²/f`` (HemicylinderFormulation.restriction_spec):
checked here to lie below the exact term everywhere and to touch it, with the same
gradient, at the linearisation point; then on the solvers' answers.
"""

import dataclasses

import numpy as np
import pytest
from _fixtures import crossed_allegro_hemicylinder

from grasp import resources
from grasp.contact.fingertips import Hemicylinder
from grasp.contact.models import HemicylinderPatch
from grasp.contact.patch import rectangle_coupling_excess
from grasp.grasping.build import load_problem
from grasp.solvers import solve
from grasp.solvers.formulations import formulation_of

TIP = Hemicylinder(radius=0.0076, length=0.02, material="RTV 240")


def _bound(spec, f, p, sign):
    """The restriction's lower bound of ``κ(f) p`` with ``v = p²/f``, ``u = f̄²/f``."""
    k = 0 if sign > 0 else 1
    v, u = p * p / f, spec.couple_fbar**2 / f
    return spec.couple_kappa * p - spec.couple_v[k] * v - spec.couple_u[k] * u


@pytest.mark.parametrize("fy_bar", [0.0, 0.3, -0.5])
def test_the_restriction_is_below_the_exact_term_and_touches_it(fy_bar):
    m = HemicylinderPatch(0.8, TIP)
    form = formulation_of(m)
    b = m.half_length
    fbar = 1.7
    spec = form.restriction_spec(m, fbar, 1e-6, fy_bar)
    rng = np.random.default_rng(2)
    for sign in (1.0, -1.0):
        pbar = m.mu * fbar - sign * fy_bar

        def exact(f, p):
            return m.half_width(f) / b * p

        # touches at the point, with the same gradient in f and in p
        assert _bound(spec, fbar, pbar, sign) == pytest.approx(exact(fbar, pbar), rel=1e-12)
        h = 1e-6
        for df, dp in ((h, 0.0), (0.0, h)):
            d_exact = (exact(fbar + df, pbar + dp) - exact(fbar - df, pbar - dp)) / (2 * h)
            d_bound = (
                _bound(spec, fbar + df, pbar + dp, sign) - _bound(spec, fbar - df, pbar - dp, sign)
            ) / (2 * h)
            assert d_bound == pytest.approx(d_exact, rel=1e-6)
        # below it everywhere (f > 0, 0 ≤ p ≤ 2μ f)
        f = rng.uniform(0.01, 20.0, 2000)
        p = rng.uniform(0.0, 2.0 * m.mu, 2000) * f
        low = np.array([_bound(spec, fi, pi, sign) for fi, pi in zip(f, p, strict=True)])
        high = np.array([exact(fi, pi) for fi, pi in zip(f, p, strict=True)])
        assert np.all(low <= high + 1e-12 * (1.0 + np.abs(high)))


def _allegro_hemicylinder_as_placed():
    """allegro-cylinder-hemicylinder with crossed tips, without its safety factor.

    (The bundled file gives a pose that lays the tips along the cylinder; at the default
    base pose and :data:`_fixtures.CROSSED_Q`, the library's earlier placement, the optimum binds a
    coupling row.)
    """
    from grasp.grasping.build import build_problem
    from grasp.grasping.problem_file import parse_problem

    return build_problem(parse_problem(*crossed_allegro_hemicylinder()))


def test_the_sequential_iterates_and_the_polish_agree_on_a_binding_problem():
    # the bundled Allegro hemicylinder grasp binds coupling rows: the sequential method
    # alone (every iterate exact-feasible), the polish and IPOPT reach the same optimum
    p = _allegro_hemicylinder_as_placed()
    fast, slow = solve(p), solve(p, newton=False)
    ip = solve(p, method="ipopt")
    assert fast.extras["newton"] is not None and fast.status == "optimal"
    assert slow.status == "optimal" and slow.verify(1e-7).ok
    assert ip.status == "optimal"
    assert slow.objective == pytest.approx(fast.objective, rel=1e-8)
    assert ip.objective == pytest.approx(fast.objective, rel=1e-8)
    # a coupling row binds at the answer (else it would be the old optimum, 2.4488 N)
    worst = max(
        rectangle_coupling_excess(
            w, c.wrench_model.half_width(w[2]), c.wrench_model.half_length, c.wrench_model.mu
        )
        / (c.wrench_model.half_length * w[2])
        for c, w in zip(p.contacts, fast.wrenches_local[0], strict=True)
    )
    assert abs(worst) < 1e-9
    assert fast.objective > 2.4488 * 1.1


def test_answers_inside_the_cone_are_those_of_the_old_set():
    # the Franka and tripod hemicylinder grasps never reach a coupling row: the rows leave
    # them alone (the answers benchmark: the same to 1e-9); here against IPOPT, which has
    # the rows too, and the rows' slack at the answer
    for name in ("panda-cylinder-hemicylinder", "tripod-hemicylinder"):
        p = load_problem(resources.problem_path(name))
        sol = solve(p)
        assert sol.status == "optimal"
        for c, w in zip(p.contacts, sol.wrenches_local[0], strict=True):
            m = c.wrench_model
            assert rectangle_coupling_excess(w, m.half_width(w[2]), m.half_length, m.mu) < 0.0
        ip = solve(dataclasses.replace(p), method="ipopt")
        assert ip.objective == pytest.approx(sol.objective, rel=1e-7)


@pytest.mark.parametrize("pressure", ["hertz", "uniform"])
def test_the_fast_arm_is_the_models_arm_bit_for_bit(pressure):
    """The formulation's float arm and log-slope repeat the model's, to the last bit.

    Over nine decades of force, the floor ``f → 0`` and a model rewritten in other force
    units (the sequential method's scaling); uniform pressure takes the model's own path.
    """
    from grasp.solvers.formulations.base import MAX_SLOPE, power_law_in_force_units

    rng = np.random.default_rng(5)
    forces = np.concatenate([10.0 ** rng.uniform(-14.0, 3.0, 400), [0.0, 1e-12, 1.0]])
    tip = dataclasses.replace(TIP, pressure=pressure)
    base = HemicylinderPatch(0.8, tip)
    for m in (base, power_law_in_force_units(base, 3.7)):
        form = formulation_of(m)
        arm = form.arm_of_float(m)
        for f in forces:
            assert arm(float(f)) == m.torsion_arm(f)
        for fbar in forces[forces > 1e-6][:50]:
            spec = form.restriction_spec(m, float(fbar), 1e-6)
            assert spec.arm == m.torsion_arm(fbar)
            assert spec.slope == min(m.arm_log_slope(fbar), MAX_SLOPE)
