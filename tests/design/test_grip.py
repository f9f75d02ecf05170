"""The design studies' grip forces (grasp.solvers) and disturbance scale (grasp.quality).

Closed forms, the exact check, and a second solver (IPOPT) at the budget crossing.
"""

import dataclasses
import math

import numpy as np
import pytest

from grasp.contact.fingertips import Hemisphere
from grasp.design.evaluate import Settings, evaluate, solve_grip
from grasp.design.grip import largest_disturbance, task_problem, with_load
from grasp.design.space import Design
from grasp.design.tasks import make_task
from grasp.solvers import solve

PINCH = dict(
    points=[[-0.025, 0.0, 0.0], [0.025, 0.0, 0.0]],
    normals=[[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]],
    axes=[[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]],
)
SETTINGS = Settings(min_force=1e-9)
TRIPOD = make_task(
    "tripod",
    [[0.03, 0, 0], [-0.015, 0.025980762113533, 0], [-0.015, -0.025980762113533, 0]],
    [[-1, 0, 0], [0.5, -0.866025403784439, 0], [0.5, 0.866025403784439, 0]],
    [0, 0, -1.962, 0.01, 0, 0.03],
    axes=[[0, 0, 1]] * 3,
)


def pinch(wrench):
    return make_task("pinch", PINCH["points"], PINCH["normals"], wrench, axes=PINCH["axes"])


@pytest.mark.parametrize("material", ["RTV 23", "RTV 240"])
def test_pure_torsion_pinch_matches_closed_form(material):
    # Two hemispheres share the twist m about the pinch axis: m/2 = c_k mu c f^(1+gamma).
    m, mu = 0.02, 1.0
    design = Design("hemisphere", 0.0076, None, material, mu)
    tip = Hemisphere(0.0076, material)
    f = (0.5 * m / (tip.torsion_coefficient * mu * tip.law.c)) ** (1.0 / (1.0 + tip.gamma))
    sol = solve_grip(design, pinch([0, 0, 0, m, 0, 0]), SETTINGS)
    assert sol.status == "optimal"
    assert sol.objective == pytest.approx(2.0 * f, rel=1e-6)
    assert np.max(np.abs(sol.wrenches_local[0, :, 5])) == pytest.approx(0.5 * m, rel=1e-6)


def test_weight_only_pinch_needs_weight_over_mu():
    # Gravity alone: each contact carries m g / 2 tangentially, so sum f_z = m g / mu.
    mass, mu = 0.2, 0.5
    design = Design("hemicylinder", 0.0076, 0.0152, "RTV 1701", mu)
    sol = solve_grip(design, pinch([0, 0, -mass * 9.81, 0, 0, 0]), SETTINGS)
    assert sol.status == "optimal"
    assert sol.objective == pytest.approx(mass * 9.81 / mu, rel=1e-6)


def test_problem_has_the_designs_exact_model_and_bounds():
    design = Design("hemicylinder", 0.006, 0.02, "RTV 23", 0.8)
    problem = task_problem(design, pinch([0, 0, 0, 0.01, 0, 0]), 0.01, 60.0)
    assert [m.name for m in problem.models] == ["hemicylinder", "hemicylinder"]
    assert all(c.normal_force_bounds == (0.01, 60.0) for c in problem.contacts)
    assert problem.models[0].half_length == pytest.approx(0.01, rel=1e-12)
    assert problem.external_wrenches[0].tolist() == [0, 0, 0, 0.01, 0, 0]
    sol = solve_grip(design, pinch([0, 0, 0, 0.01, 0, 0]), Settings(), problem)
    assert sol.is_optimal(1e-7)
    # the check catches a violation: 10 % more torsion (and load) breaks the limit surface
    bad = sol.wrenches_local.copy()
    bad[:, :, 5] *= 1.1
    bigger = with_load(problem, 1.1 * problem.external_wrenches[0])
    assert solve(bigger).status == "optimal"  # the bigger load can be held ...
    residual = type(sol)(bigger, "optimal", wrenches_local=bad).verify()
    assert residual.contact > 1e-3  # ... but not with the same normal forces


def test_polish_never_worse_than_sequential():
    design = Design("hemisphere", 0.005, None, "RTV 240", 0.8)
    plain = solve_grip(design, TRIPOD, Settings())
    polished = solve_grip(design, TRIPOD, Settings(polish=True))
    assert plain.status == polished.status == "optimal"
    assert polished.objective <= plain.objective * (1 + 1e-9)
    assert polished.objective == pytest.approx(plain.objective, rel=1e-6)


def test_infeasible_row_gives_the_solvers_reason():
    # 5 N·m of twist on a 60 N cap: no patch up to 60 N carries it.
    r = evaluate(
        Design("hemisphere", 0.0076, None, "RTV 23", 1.0),
        pinch([0, 0, 0, 5.0, 0, 0]),
        Settings(max_force=60.0),
    )
    assert (r.status, r.grip_force, r.disturbance_status) == ("infeasible", None, "infeasible")
    assert "frozen-patch outer approximation infeasible" in r.reason


def _disturbance(problem, d, B):
    return largest_disturbance(problem, d, B, solve(problem))


def test_disturbance_scale_matches_torsion_limit_at_budget():
    # Pure twist at budget B: 2 contacts with B/2 each carry 2 m_max(B/2).
    design = Design("hemisphere", 0.0076, None, "RTV 1701", 1.0)
    B = 10.0
    settings = Settings(min_force=1e-9, force_budget=B, disturbance=(0, 0, 0, 1.0, 0, 0))
    problem = task_problem(design, pinch([0] * 6), settings.min_force, settings.max_force)
    grip = solve_grip(design, pinch([0] * 6), settings, problem)
    dist = largest_disturbance(problem, settings.disturbance, B, grip)
    assert dist.status == "optimal", dist.reason
    expected = 2.0 * Hemisphere(0.0076, "RTV 1701").torsion_limit(B / 2, 1.0)
    assert dist.scale == pytest.approx(expected, rel=1e-6)
    assert dist.scale <= dist.upper_bound
    assert dist.solution.is_optimal(1e-7)
    assert math.isclose(np.sum(dist.solution.wrenches_local[0, :, 2]), B, rel_tol=1e-6)


@pytest.mark.parametrize("model", ["point", "power_law"])
@pytest.mark.parametrize(
    ("direction", "closed_form"),
    [
        # extra weight: the pads carry (m g + α) by friction, so α = μ B - m g
        ((0, 0, -1.0, 0, 0, 0), lambda B, mu, mg: mu * B - mg),
        # a push along the pinch axis: f_1 - f_2 = α, f_1 + f_2 = B, and each pad carries
        # m g / 2 (no moment about y), so f_2 = m g / (2 μ) and α = B - m g / μ
        ((1.0, 0, 0, 0, 0, 0), lambda B, mu, mg: B - mg / mu),
    ],
)
def test_pinch_disturbance_matches_closed_forms(model, direction, closed_form):
    # point contacts: grasp.quality's exact SOCP; power-law pads: its sequential scheme
    mass, mu, B, fmin = 0.1, 0.8, 20.0, 0.01
    design = Design("hemisphere", 0.0076, None, "RTV 23", mu)
    problem = task_problem(design, pinch([0, 0, -mass * 9.81, 0, 0, 0]), fmin, 60.0)
    if model == "point":
        points = [dataclasses.replace(c, model="point", fingertip=None) for c in problem.contacts]
        problem = dataclasses.replace(problem, contacts=points)
    dist = _disturbance(problem, direction, B)
    assert dist.status == "optimal", dist.reason
    expected = closed_form(B, mu, mass * 9.81)
    assert dist.scale == pytest.approx(expected, rel=1e-6)
    assert dist.upper_bound == pytest.approx(expected, rel=1e-6)
    assert dist.solution.is_optimal(1e-7)
    assert dist.quality.method == ("socp" if model == "point" else "sequential")


def test_disturbance_is_the_budget_crossing_with_a_load():
    # w + α d with gravity and a twist: the grip at α is the budget, just above it exceeds it.
    design = Design("hemicylinder", 0.012, 0.016, "RTV 240", 0.8)
    settings = Settings(force_budget=20.0, disturbance=(0, 0, 0, 0, 0, 1.0))
    row = evaluate(design, TRIPOD, settings)
    assert row.status == row.disturbance_status == "optimal"
    assert row.reason == ""
    problem = task_problem(design, TRIPOD, settings.min_force, settings.max_force)
    w, d = problem.external_wrenches[0], np.asarray(settings.disturbance)
    at = solve(with_load(problem, w + row.disturbance_scale * d), "ipopt", warm_start=False)
    above = solve(with_load(problem, w + 1.001 * row.disturbance_scale * d))
    assert at.status == "optimal" and at.objective == pytest.approx(20.0, rel=1e-6)
    assert above.objective > 20.0 * (1 + 1e-5)
    assert row.grip_force < 20.0


def test_load_over_budget_is_infeasible_for_the_disturbance():
    design = Design("hemisphere", 0.004, None, "RTV 240", 0.8)
    task = pinch([0, 0, -2.943, 0, 0, 0])
    grip = evaluate(design, task, Settings()).grip_force
    row = evaluate(design, task, Settings(force_budget=0.9 * grip))
    assert row.status == "optimal" and row.grip_force == pytest.approx(grip, rel=1e-9)
    assert (row.disturbance_status, row.disturbance_scale) == ("infeasible", None)
    assert row.reason.startswith("disturbance: the load alone needs a grip of")


def test_disturbance_honours_joint_torque_limits_in_closed_form():
    # at B = 20 N each pad could push 10 N, but its joint's 5 N limit caps it: the largest
    # disturbance is mu (5 + 5) - m g, not the budget's mu 20 - m g.
    mass, mu = 0.1, 0.8
    design = Design("hemisphere", 0.0076, None, "RTV 23", mu)
    problem = task_problem(design, pinch([0, 0, -mass * 9.81, 0, 0, 0]), 0.01, 60.0)
    hand = []
    for i, c in enumerate(problem.contacts):  # prismatic joint i pushes pad i along its normal
        jac = np.zeros((6, 2))
        jac[:3, i] = np.asarray(c.frame_world)[:, 2]
        hand.append(dataclasses.replace(c, jacobian=jac))
    limited = dataclasses.replace(problem, contacts=hand, torque_limits=np.array([5.0, 5.0]))
    grip = solve(limited)
    assert grip.status == "optimal"
    dist = largest_disturbance(limited, (0, 0, -1.0, 0, 0, 0), 20.0, grip)
    assert dist.status == "optimal"
    assert dist.scale == pytest.approx(mu * 10.0 - mass * 9.81, rel=1e-6)
    assert np.all(np.abs(dist.solution.joint_torques) <= 5.0 + 1e-6)
    free = largest_disturbance(problem, (0, 0, -1.0, 0, 0, 0), 20.0, solve(problem))
    assert free.scale == pytest.approx(mu * 20.0 - mass * 9.81, rel=1e-6)
