"""The hemicylinder's wrench set includes the contact wrench cone's coupling rows.

``HemicylinderPatch`` bounds torsion (the ellipsoid), tipping (``|m_x| ≤ b f_z``,
``|m_y| ≤ a f_z``) and, from Caron, Pham & Nakamura (ICRA 2015), the eight rows that couple
torsion to tipping. Checked against the closed form with absolute values, the corners'
linear program (exact for friction pyramids) and a grid of point forces with circular
friction cones (any pressure on the patch).
"""

import cvxpy as cp
import numpy as np
import pytest
from test_rectangle_wrench_cone import _corners_can_push, _patch_wrench

import grasp
from grasp import resources
from grasp.contact.fingertips import Hemicylinder
from grasp.contact.models import HemicylinderPatch, violations
from grasp.contact.patch import (
    rectangle_coupling_excess,
    rectangle_coupling_rows,
    rectangle_wrench_excess,
)

TIP = Hemicylinder(radius=0.0076, length=0.02, material="RTV 240")


def _grid_can_push(w, a, b, mu, nx=5, ny=21):
    """Point forces in circular friction cones on an nx × ny grid of the rectangle."""
    xs, ys = np.meshgrid(np.linspace(-a, a, nx), np.linspace(-b, b, ny), indexing="ij")
    x, y = xs.ravel(), ys.ravel()
    F = cp.Variable((x.size, 3))
    cons = [cp.SOC(mu * F[:, 2], F[:, :2], axis=1)]
    sums = _patch_wrench(F, x, y)
    scale = np.array([1.0, 1.0, 1.0, 1.0 / b, 1.0 / b, 1.0 / b])
    cons += [s * k == v * k for s, v, k in zip(sums, w, scale, strict=True)]
    problem = cp.Problem(cp.Minimize(0), cons)
    problem.solve(solver="CLARABEL")
    return problem.status == "optimal"


def test_the_rows_are_the_closed_form_with_absolute_values():
    rng = np.random.default_rng(11)
    for _ in range(300):
        a, b, mu = rng.uniform(1e-3, 6e-3), rng.uniform(5e-3, 15e-3), rng.uniform(0.2, 1.5)
        fx, fy, fz, mx, my, mz = rng.normal(size=6) * (1, 1, 1, b, a, mu * b)
        lo = abs(b * fx - mu * mx) + abs(a * fy - mu * my) - mu * (a + b) * fz - mz
        hi = mz + abs(b * fx + mu * mx) + abs(a * fy + mu * my) - mu * (a + b) * fz
        rows = rectangle_coupling_rows(a, b, mu)
        values = [float(np.dot(r, (fx, fy, fz, mx, my, mz))) for r in rows]
        assert len(rows) == 8
        assert max(values[:4]) == pytest.approx(lo, rel=1e-12, abs=1e-15)
        assert max(values[4:]) == pytest.approx(hi, rel=1e-12, abs=1e-15)
        excess = rectangle_coupling_excess((fx, fy, fz, mx, my, mz), a, b, mu)
        assert excess == pytest.approx(max(lo, hi), rel=1e-12, abs=1e-15)


def test_torsion_at_a_corner_is_refused_and_inside_is_accepted():
    m = HemicylinderPatch(0.8, TIP)
    f = 2.0
    a, b = m.half_width(f), m.half_length
    corner = np.array([0.0, 0.0, f, b * f, -a * f, 0.0])
    # the old bounds hold: ellipsoid, |m_x| ≤ b f, |m_y| ≤ a f (on their limits)
    assert m.utilisation(corner) <= 1.0 and m.tipping_ratio(corner) == pytest.approx(1.0)
    assert m.violation(corner) <= 1e-15  # no torsion there: a force at the corner
    for mz in (1e-3, -1e-3, 0.3):
        twisted = corner.copy()
        twisted[5] = mz * m.mu * b * f
        assert twisted[5] ** 2 < (m.mu * m.torsion_arm(f) * f) ** 2  # inside the ellipsoid
        assert m.violation(twisted) > 0.0
        # the excess over b: the corner's torsion range is the point m_z = 0
        assert m.violation(twisted) == pytest.approx(abs(twisted[5]) / b, rel=1e-9)
    # a pure twist within the ellipsoid, and a twist with a moderate tipping moment
    inside = np.array([0.1, 0.2, f, 0.0, 0.0, 0.9 * m.mu * m.torsion_arm(f) * f])
    assert m.violation(inside) == 0.0
    inside[3] = 0.1 * b * f
    assert m.violation(inside) == 0.0


def test_the_check_and_the_wrench_cone_agree_on_random_wrenches():
    rng = np.random.default_rng(5)
    m = HemicylinderPatch(0.7, TIP)
    W, refused, accepted = [], 0, 0
    for _ in range(400):
        f = rng.uniform(0.2, 10.0)
        a, b = m.half_width(f), m.half_length
        u = rng.uniform(-1.0, 1.0, 5)
        e = m.torsion_arm(f)
        # inside the old set: the ellipsoid and the tipping limits hold
        ft = rng.uniform(0.0, 1.0) * m.mu * f
        ang = rng.uniform(0.0, 2.0 * np.pi)
        room = np.sqrt(max((m.mu * f) ** 2 - ft**2, 0.0)) * e
        w = np.array(
            [ft * np.cos(ang), ft * np.sin(ang), f, u[0] * b * f, u[1] * a * f, u[2] * room]
        )
        excess = rectangle_wrench_excess(w, a, b, m.mu)
        v = m.violation(w)
        if abs(excess) < 1e-9 * b * f:
            continue
        assert (v > 0.0) == (excess > 0.0), (w, v, excess)
        if v > 0.0:
            assert v == pytest.approx(excess / b, rel=1e-9)
        refused += v > 0.0
        accepted += v == 0.0
        W.append(w)
    assert refused > 50 and accepted > 50
    W = np.array(W)
    # the vectorised check (the batch paths') is the scalar one
    batch = violations([m], W[:, None, :])[:, 0]
    np.testing.assert_allclose(batch, [m.violation(w) for w in W], rtol=1e-12, atol=1e-15)


def test_refused_means_no_pressure_and_accepted_means_the_corners_push_it():
    rng = np.random.default_rng(8)
    m = HemicylinderPatch(0.8, TIP)
    seen = {True: 0, False: 0}
    for _ in range(80):
        f = rng.uniform(0.5, 5.0)
        a, b = m.half_width(f), m.half_length
        u = rng.uniform(-1.0, 1.0, 5)
        tip = np.sign(u[2:4]) * rng.uniform(0.5, 1.0, 2)  # the pressure's centre off-centre
        w = np.array(
            [0.3 * u[0] * m.mu * f, 0.3 * u[1] * m.mu * f, f, tip[0] * b * f, tip[1] * a * f, 0.0]
        )
        w[5] = u[4] * 0.45 * m.mu * b * f
        v = m.violation(w)
        if 0.0 < v < 1e-7 or m.utilisation(w) > 1.0:  # the old set's ellipsoid holds
            continue
        ok = v == 0.0
        # inside the ellipsoid and the tipping limits, the corners with friction pyramids
        # give exactly the cone: accepted iff pushed
        assert _corners_can_push(w, a, b, m.mu) == ok
        if not ok:  # no pressure on the patch pushes it (circular cones on a grid)
            assert not _grid_can_push(w, a, b, m.mu)
        seen[ok] += 1
    assert seen[True] > 10 and seen[False] > 10


def test_the_bundled_hemicylinder_answers_are_pushed_by_pressure_on_their_patches():
    # a second method for realisability: point forces with circular cones on a grid of
    # each contact's 2a × 2b patch give every solved wrench. The model's set is an outer
    # bound of that one (the ellipsoid, and the wrench cone's friction pyramids), so the
    # grid may need a little more friction than the solve's μ: measured 1.065 μ (the
    # Allegro thumb), 1.01 μ (the tripod); the answers before the coupling rows were
    # pushed by no friction (test_rectangle_wrench_cone.py, docs/simulate.md)
    for name in ("allegro-cylinder-hemicylinder", "tripod-hemicylinder"):
        sol = grasp.solve(grasp.load_problem(resources.problem_path(name)))
        assert sol.status == "optimal"
        for k in range(sol.problem.n_cases):
            for i, c in enumerate(sol.problem.contacts):
                w = sol.wrenches_local[k, i]
                m = c.wrench_model
                if w[2] <= 1e-9:
                    continue
                a, b = m.half_width(w[2]), m.half_length
                assert m.violation(w) <= 1e-9 * w[2]
                assert rectangle_wrench_excess(w, a, b, m.mu) <= 1e-9 * b * w[2]
                assert _grid_can_push(w, a, b, 1.1 * m.mu, 9, 41)
