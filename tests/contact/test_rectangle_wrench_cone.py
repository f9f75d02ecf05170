"""The rectangle's contact wrench cone (Caron, Pham & Nakamura 2015) in closed form.

Checked against a second method: a linear program that looks for friction-pyramid forces
at the rectangle's four corners with the wrench as their sum (every pressure on a
rectangle gives a wrench its corners give, so the corners are the whole set).
"""

import dataclasses

import cvxpy as cp
import numpy as np
import pytest

import grasp
from grasp import resources
from grasp.contact.patch import rectangle_wrench_excess


def _patch_wrench(F, x, y):
    """The contact-frame wrench (f, m about the patch centre) of point forces ``F`` (n, 3)
    at patch points ``(x, y)`` [m] (cvxpy expressions)."""
    return [
        cp.sum(F[:, 0]),
        cp.sum(F[:, 1]),
        cp.sum(F[:, 2]),
        y @ F[:, 2],
        -(x @ F[:, 2]),
        x @ F[:, 1] - y @ F[:, 0],
    ]


def _corners_can_push(w, a, b, mu):
    corners = [(x, y) for x in (-a, a) for y in (-b, b)]
    F = cp.Variable((4, 3))
    rows = []
    for i in range(4):
        rows += [cp.abs(F[i, 0]) <= mu * F[i, 2], cp.abs(F[i, 1]) <= mu * F[i, 2]]
    x = np.array([c[0] for c in corners])
    y = np.array([c[1] for c in corners])
    sums = _patch_wrench(F, x, y)
    problem = cp.Problem(cp.Minimize(0), rows + [s == v for s, v in zip(sums, w, strict=True)])
    problem.solve(solver="CLARABEL")
    return problem.status == "optimal"


def test_the_closed_form_is_the_corners_linear_program():
    rng = np.random.default_rng(7)
    inside = outside = 0
    for _ in range(150):
        a, b, mu = rng.uniform(1e-3, 5e-3), rng.uniform(5e-3, 15e-3), rng.uniform(0.3, 1.2)
        u = rng.uniform(-1.0, 1.0, 4)
        w = [u[0] * mu, u[1] * mu, 1.0, u[2] * b, u[3] * a, rng.uniform(-1, 1) * mu * (a + b)]
        excess = rectangle_wrench_excess(w, a, b, mu)
        if abs(excess) < 1e-7:  # on the boundary: either answer is right
            continue
        pushed = _corners_can_push(w, a, b, mu)
        assert (excess < 0.0) == pushed, (w, a, b, mu, excess)
        inside += pushed
        outside += not pushed
    assert inside > 20 and outside > 20  # both sides were tested


def test_torsion_at_a_tipping_limit_is_outside_and_pure_twist_inside():
    a, b, mu = 2e-3, 12e-3, 0.8
    # centre of pressure on the end edge of the line (m_x = b f_z): only that edge, 2a
    # long, turns, which gives at most μ a f_z (its two ends pushing opposite ways)
    assert rectangle_wrench_excess([0, 0, 1, b, 0, 1.1 * mu * a], a, b, mu) > 0.0
    assert rectangle_wrench_excess([0, 0, 1, b, 0, 0.9 * mu * a], a, b, mu) <= 1e-15
    # a pure twist within μ(a+b)f_z·(the corners' reach) is inside
    assert rectangle_wrench_excess([0, 0, 1, 0, 0, 0.5 * mu * b], a, b, mu) < 0.0


@pytest.mark.parametrize(
    "name", ["allegro-cylinder-hemicylinder", "panda-cylinder-hemicylinder", "tripod-hemicylinder"]
)
def test_a_solution_names_the_contacts_whose_wrench_no_pressure_gives(name):
    # the solvers keep every hemicylinder inside the rectangle's contact wrench cone: no
    # bundled answer is flagged; a wrench moved onto a corner of its patch with torsion is
    sol = grasp.solve(grasp.load_problem(resources.problem_path(name)))
    assert sol.found
    assert not [w for w in sol.warnings if "no pressure on its patch" in w]
    W = sol.wrenches_local.copy()
    c = sol.problem.contacts[0]
    m = c.wrench_model
    f = W[0, 0, 2]
    a, b = m.half_width(f), m.half_length
    W[0, 0, 3:] = (b * f, -a * f, 0.2 * m.mu * b * f)
    moved = dataclasses.replace(sol, wrenches_local=W)
    said = {w.split(" ")[0] for w in moved.warnings if "no pressure on its patch" in w}
    assert said == {c.name}
    assert m.violation(W[0, 0]) > 0.0  # and the exact check refuses it
