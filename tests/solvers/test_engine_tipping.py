"""Hemicylinder templates in batch (grasp.solvers.engine.tipping): the batched rows against
one-by-one ``solve`` on the benchmark's grasps (tipping limits binding on some), their
gradients against central finite differences (THEORY §8), the compiled arm against the
model's, and infeasible grasps staying infeasible.

The compiled kernel carries the coupling rows of the rectangle's contact wrench cone
(torsion against tipping): on the benchmark's grasps it certifies most rows itself (the
rest go to the reference path), and the tests below check that it does, the answers and
gradients of the batched path (kernel and reference rows together) and the kernel's own
second start directly.
"""

import sys
from pathlib import Path

import numpy as np
import pytest
from test_engine import CYL, _fd_check, _rotate

from grasp.contact import patch
from grasp.grasping.problem import pinch
from grasp.solvers import solve
from grasp.solvers.batch import solve_contact_sets

pytest.importorskip("numba")  # the grasp[engine] extra; CI installs it with grasp[test]

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from grasps import grasp_geometry, grasp_problem_hemicylinder  # noqa: E402


def _arrays(seeds):
    geo = [grasp_geometry(s) for s in seeds]
    return (np.array([g[i] for g in geo]) for i in range(3))


def _by_hand(res, P, R, W, t, tol=1e-9):
    """Equilibrium, the limit surface and the tipping limits, recomputed from the wrenches.

    Returns ``(feasible (n,), tipping_binds (n,))``: the exact constraints hold to ``tol``
    (relative to the limits' sizes), and a pressed contact has ``|m_x| = b f_z`` or
    ``|m_y| = a(f_z) f_z`` to ``tol``.
    """
    Wl = res.wrenches_local[:, 0]
    F = np.einsum("nkab,nkb->nka", R, Wl[..., :3])
    M = np.einsum("nkab,nkb->nka", R, Wl[..., 3:]) + np.cross(P - t.origin_world, F)
    eq = np.abs(np.concatenate([F.sum(axis=1), M.sum(axis=1) / 0.02], axis=1) + W / [
        1, 1, 1, 0.02, 0.02, 0.02
    ]).max(axis=1)  # fmt: skip
    m = t.models[0]
    b = m.half_length
    fz = Wl[..., 2]
    a = np.array([[m.half_width(f) for f in row] for row in fz])
    e = np.array([[m.torsion_arm(f) for f in row] for row in fz])
    lhs = np.sqrt(Wl[..., 0] ** 2 + Wl[..., 1] ** 2 + (Wl[..., 5] / e) ** 2)
    pressed = fz > 1e-9
    limit = lhs <= 0.8 * fz * (1 + tol) + tol
    tip_x = np.abs(Wl[..., 3]) <= b * fz * (1 + tol) + tol * b
    tip_y = np.abs(Wl[..., 4]) <= a * fz * (1 + tol) + tol * b
    zero = ~pressed & (np.abs(Wl).max(axis=2) <= tol)
    rows = patch.rectangle_coupling_rows(a, b, m.mu)  # the contact wrench cone's coupling
    coupling = np.max([sum(c * Wl[..., j] for j, c in enumerate(r)) for r in rows], axis=0)
    cone = coupling <= tol * b * np.maximum(fz, 1.0)
    ok = (eq <= tol) & np.all((pressed & limit & tip_x & tip_y & cone) | zero, axis=1)
    bind_x = pressed & (np.abs(Wl[..., 3]) >= b * fz * (1 - tol))
    bind_y = pressed & (np.abs(Wl[..., 4]) >= a * fz * (1 - tol))
    return ok, np.any(bind_x | bind_y, axis=1)


def test_batched_hemicylinder_rows_match_one_by_one_solves():
    """240 seeded benchmark grasps: same statuses, objectives within 1e-6 relative or the
    batch lower and exactly feasible (the problem is not convex; both are local methods),
    the coupling rows included, and the tipping limits binding on some of them. The
    compiled kernel decides almost every row itself (measured: 233 of 240), its rows
    within 1e-9 of one-by-one ``solve`` or lower (measured: 221 of 233 within 1e-9; the
    others 1.3e-9 to 9.7e-4 lower: the sequential method's converged iterates where its
    polish does not certify, and one lower local minimum)."""
    seeds = range(240)
    P, R, W = _arrays(seeds)
    t = grasp_problem_hemicylinder(0)
    res = solve_contact_sets(t, P, R, W, engine="batched")
    assert res.engine == "batched"
    assert res.fallback_rows.size <= 12, res.fallback_rows
    kernel = np.ones(240, dtype=bool)
    kernel[res.fallback_rows] = False
    ref = [solve(grasp_problem_hemicylinder(s)) for s in seeds]
    assert list(res.status) == [s.status for s in ref]
    assert np.all(res.found)
    assert np.nanmax(res.residual) <= 1e-7
    # to the exact check's tolerance: the reference path's rows are polished or the
    # sequential method's converged iterates (measured: limits to 9e-9 N)
    ok, binds = _by_hand(res, P, R, W, t, tol=1e-7)
    assert np.all(ok)
    obj = np.array([s.objective for s in ref])
    rel = (res.objective - obj) / obj
    assert np.all((np.abs(rel) <= 1e-6) | (rel < 0.0)), rel[np.abs(rel) > 1e-6]
    assert np.mean(np.abs(rel) <= 1e-6) >= 0.97
    assert np.all((np.abs(rel[kernel]) <= 1e-9) | (rel[kernel] < 0.0))
    assert np.mean(np.abs(rel[kernel]) <= 1e-9) >= 0.9
    # tipping binds on a good share of these grasps (a patch rolls onto its edge)
    assert binds.sum() >= 10, binds.sum()
    assert np.mean(np.abs(rel[binds]) <= 1e-6) >= 0.9


def test_infeasible_hemicylinder_rows_stay_infeasible():
    """Every patch pushes along the same normal as the load: no equilibrium."""
    P, R, W = _arrays(range(6))
    t = grasp_problem_hemicylinder(0)
    R[:] = R[:, :1]  # every contact of a grasp with the thumb's frame
    W[:, :3] = 5.0 * R[:, 0, :, 2]  # the load along the inward normal
    W[:, 3:] = 0.0
    res = solve_contact_sets(t, P, R, W, engine="batched")
    import dataclasses

    for g in range(3):
        contacts = [
            dataclasses.replace(c, point_world=p, frame_world=f)
            for c, p, f in zip(t.contacts, P[g], R[g], strict=True)
        ]
        single = solve(dataclasses.replace(t, contacts=contacts, wrench=W[g]))
        assert single.status == "infeasible"
    assert list(res.status) == ["infeasible"] * 6
    assert sorted(res.fallback_rows) == list(range(6))


def test_without_rescue_reference_rows_keep_the_sequential_answer():
    """rescue=False (the synthesis' trial steps): the rows the core leaves to the reference
    path are still decided by the sequential method (these infeasible ones stay infeasible,
    not "failed"), and the rows the core certifies are the same answers bit for bit."""
    P, R, W = _arrays(range(6))
    t = grasp_problem_hemicylinder(0)
    R[:] = R[:, :1]  # the infeasible rows of the test above
    W[:, :3] = 5.0 * R[:, 0, :, 2]
    W[:, 3:] = 0.0
    res = solve_contact_sets(t, P, R, W, engine="batched", rescue=False)
    assert list(res.status) == ["infeasible"] * 6
    assert sorted(res.fallback_rows) == list(range(6))
    P, R, W = _arrays(range(12))
    a = solve_contact_sets(t, P, R, W, engine="batched", gradients=True)
    b = solve_contact_sets(t, P, R, W, engine="batched", gradients=True, rescue=False)
    assert (a.status == "optimal").all() and list(a.status) == list(b.status)
    np.testing.assert_array_equal(a.objective, b.objective)
    np.testing.assert_array_equal(a.d_objective_d_points, b.d_objective_d_points)


def _pinch_rows(n, seed=3):
    rng = np.random.default_rng(seed)
    t = pinch(0.04, friction=0.8, model="power_law", fingertip=CYL, mass=0.2)
    P = np.array([[c.point_world for c in t.contacts]] * n) + rng.normal(size=(n, 2, 3)) * 1e-3
    F = _rotate(
        np.array([[c.frame_world for c in t.contacts]] * n), rng.normal(size=(n, 2, 3)) * 0.05
    )
    W = np.tile(t.external_wrenches[0], (n, 1))
    W[:, :3] += rng.normal(size=(n, 3)) * 0.3
    W[:, 3:] += rng.normal(size=(n, 3)) * 0.01
    return t, P, F, W


@pytest.mark.parametrize("cases", [1, 2])
def test_gradients_of_batched_hemicylinder_rows_match_finite_differences(cases):
    """The envelope formulas at the certified KKT point (tipping multipliers included),
    against central differences of the reference path's objective: the issue's 1e-5."""
    t, P, F, W = _pinch_rows(16)
    if cases == 2:
        _, _, _, W2 = _pinch_rows(16, seed=11)
        W = np.stack([W, 0.6 * W2], axis=1)
        t = pinch(0.04, friction=0.8, model="power_law", fingertip=CYL, mass=0.2)
        import dataclasses

        t = dataclasses.replace(t, wrench=W[0], mass=0.0)
    res = solve_contact_sets(t, P, F, W, engine="batched", gradients=True)
    assert res.engine == "batched" and np.all(res.found)
    _fd_check(t, P, F, W, "batched", tol=1e-5, h=1e-6)


def test_gradients_of_rows_on_the_coupling_rows_match_finite_differences():
    """Pinches whose optimum binds a coupling row of the contact wrench cone (torsion against
    tipping) and lets no contact go: the envelope formulas with the coupling rows'
    multipliers (grasp.solvers.engine.gradients) against central differences.

    (The benchmark's four-contact grasps, where the tipping limits bound before the coupling
    rows, now release a contact on every one of 120 rows: one-sided gradients, flagged.)
    """
    t, P, F, W = _pinch_rows(40, seed=5)
    res = solve_contact_sets(t, P, F, W, engine="batched", gradients=True)
    Wl = res.wrenches_local[:, 0]
    m = t.models[0]
    b = m.half_length
    fz = Wl[..., 2]
    a = np.array([[m.half_width(f) for f in row] for row in fz])
    rows = patch.rectangle_coupling_rows(a, b, m.mu)
    coupling = np.max([sum(c * Wl[..., j] for j, c in enumerate(r)) for r in rows], axis=0)
    binds = np.any(coupling >= -1e-7 * b * fz, axis=1)
    pick = np.flatnonzero(binds & ~res.degenerate)
    assert pick.size >= 3, pick.size
    _fd_check(t, P[pick], F[pick], W[pick], "batched", tol=1e-5, h=1e-6)


def _uniform(seed):
    """Benchmark grasp ``seed`` with uniform-pressure hemicylinders."""
    from grasps import MATERIAL, TIP_RADIUS

    from grasp.contact.fingertips import Hemicylinder
    from grasp.grasping.problem import Contact, GraspProblem

    tip = Hemicylinder(TIP_RADIUS, 2 * TIP_RADIUS, MATERIAL, pressure="uniform")
    P, R, W = grasp_geometry(seed)
    cs = [
        Contact(f"c{i}", P[i], R[i], friction=0.8, model="power_law", fingertip=tip)
        for i in range(4)
    ]
    return GraspProblem(cs, wrench=W)


def test_uniform_pressure_hemicylinders_match_one_by_one_solves():
    seeds = range(60)
    P, R, W = _arrays(seeds)
    t = _uniform(0)
    res = solve_contact_sets(t, P, R, W, engine="batched")
    ref = [solve(_uniform(s)) for s in seeds]
    assert list(res.status) == [s.status for s in ref] == ["optimal"] * 60
    obj = np.array([s.objective for s in ref])
    rel = (res.objective - obj) / obj
    assert np.all((np.abs(rel) <= 1e-6) | (rel < 0.0)), rel[np.abs(rel) > 1e-6]
    assert np.mean(np.abs(rel) <= 1e-6) >= 0.95


@pytest.mark.parametrize("pressure", ["hertz", "uniform"])
def test_compiled_rectangle_arm_matches_the_model(pressure):
    """The polish's arm ``e(f)`` and its derivatives: the model's value, central differences."""
    from grasp.solvers.engine import kkt
    from grasp.solvers.engine._kkt_nb import arm

    t = grasp_problem_hemicylinder(0) if pressure == "hertz" else _uniform(0)
    m = t.models[0]
    C = kkt.contact_arrays(t.models)
    nodes, weights = kkt.nodes()
    p = C.par[0]
    form = C.form[0]
    assert form == {"hertz": 1, "uniform": 2}[pressure]
    for f in (1e-3, 0.1, 1.0, 4.0, 30.0):
        e, e1, e2 = arm(form, p[0], p[1], p[2], f, nodes, weights)
        assert e == pytest.approx(m.torsion_arm(f), rel=1e-13)
        h = 1e-4 * f
        lo, hi = (arm(form, p[0], p[1], p[2], f + s * h, nodes, weights) for s in (-1, 1))
        assert e1 == pytest.approx((hi[0] - lo[0]) / (2 * h), rel=1e-7)
        assert e2 == pytest.approx((hi[1] - lo[1]) / (2 * h), rel=1e-6)


def test_vectorised_exact_check_of_hemicylinders_equals_the_per_wrench_check():
    """``violations`` (the batch's exact check) against ``HemicylinderPatch.violation``."""
    from grasp.contact import patch
    from grasp.contact.models import violations

    t = grasp_problem_hemicylinder(0)
    rng = np.random.default_rng(0)
    W = rng.normal(size=(300, 4, 6)) * [1, 1, 1, 0.005, 0.002, 0.003]
    W[..., 2] = np.abs(W[..., 2]) * rng.choice([1.0, -0.01, 0.0], size=(300, 4))
    fast = violations(t.models, W)
    slow = np.array([[m.violation(w) for m, w in zip(t.models, row, strict=True)] for row in W])
    np.testing.assert_allclose(fast, slow, rtol=1e-12, atol=1e-15)
    assert np.sum(slow > 0) > 100 and np.sum(slow == 0) > 10
    a = np.array([1e-5, 1e-3, 4e-3, 7.6e-3, 2e-2])
    for pressure in ("hertz", "uniform"):
        one = [patch.rectangle_torsion_ratio(x, 7.6e-3, pressure) for x in a]
        np.testing.assert_allclose(
            patch.rectangle_torsion_ratios(a, 7.6e-3, pressure), one, rtol=1e-14
        )


def _mixed(seed):
    """Benchmark grasp ``seed`` with two hemicylinders, a power-law hemisphere and a point."""
    from grasps import MATERIAL, TIP_RADIUS

    from grasp.contact.fingertips import Hemisphere
    from grasp.grasping.problem import Contact, GraspProblem

    P, R, W = grasp_geometry(seed)
    sph = Hemisphere(TIP_RADIUS, MATERIAL)
    kinds = [("power_law", CYL), ("power_law", sph), ("point", None), ("power_law", CYL)]
    cs = [
        Contact(f"c{i}", P[i], R[i], friction=0.8, model=m, fingertip=tip)
        for i, (m, tip) in enumerate(kinds)
    ]
    return GraspProblem(cs, wrench=W)


def test_mixed_templates_match_one_by_one_solves_and_finite_differences():
    """Hemicylinders beside a power-law disk and a point contact (every arm form of the
    polish but the uniform one), objectives against ``solve``, gradients of the
    non-degenerate rows against central differences of the batched objective."""
    seeds = range(60)
    P, R, W = _arrays(seeds)
    t = _mixed(0)
    res = solve_contact_sets(t, P, R, W, engine="batched")
    assert res.engine == "batched" and np.all(res.found)
    ref = [solve(_mixed(s)) for s in seeds]
    assert list(res.status) == [s.status for s in ref]
    obj = np.array([s.objective for s in ref])
    rel = (res.objective - obj) / obj
    assert np.all((np.abs(rel) <= 1e-6) | (rel < 0.0)), rel[np.abs(rel) > 1e-6]
    _fd_check(t, P, R, W, "batched", tol=1e-5, h=1e-6, ref_engine="batched")


def test_the_kernels_second_start_reaches_lower_minima(monkeypatch):
    """Seeds 195, 863 and 2773: from the first start alone the kernel certifies a higher
    strict local minimum (with the coupling rows; measured 1e-3 to 3e-3 relative, 6 of the
    benchmark's first 4000 grasps) than from two starts; with the second start
    (tipping.SECOND_START) no row is above the first start's (the lower certified point is
    kept). Seeds 1957 and 57: rows both starts solve alike. The kernel's rows, before the
    exact check."""
    from grasp.solvers import conic
    from grasp.solvers.engine import tipping

    seeds = [195, 863, 2773, 1957, 57]
    P, R, W = _arrays(seeds)
    t = grasp_problem_hemicylinder(0)
    o = t.origin_world
    G = conic.grasp_maps(P, R, o)
    Ls = np.maximum(np.sqrt(np.max(np.sum((P - o) ** 2, axis=2), axis=1)), 1e-3)
    two = tipping.solve_rows(t, G, Ls, W[:, None, :])
    assert np.all(two["solved"])
    monkeypatch.setattr(tipping, "SECOND_START", None)
    one = tipping.solve_rows(t, G, Ls, W[:, None, :])
    J1, J2 = (r["wrenches"][..., 2].sum(axis=(1, 2)) for r in (one, two))
    assert np.all(J1[:3] > J2[:3] * (1.0 + 1e-4))  # the higher minima
    assert np.all(J2 <= J1)
    np.testing.assert_array_equal(J2[3:], J1[3:])


def test_released_hemicylinders_minimum_over_coupled_directions_matches_cvxpy():
    """The released-contact test with the coupling rows (engine.kkt._released_cwc) against
    the same minimum of ``zᵀd`` over the feasible directions at zero force written in
    cvxpy (Clarabel): ``‖(d_x, d_y, d_mz/e₀)‖ ≤ μ``, ``|d_mx| ≤ b``, ``d_my = 0`` and the
    coupling rows at ``a = 0``, ``d_z = 1``. Random reduced costs on both sides of the
    boundary; decided alike wherever the margin is clear."""
    import cvxpy as cp

    from grasp.solvers.engine import kkt

    t = grasp_problem_hemicylinder(0)
    C = kkt.contact_arrays(t.models)
    mu, b, e0 = C.mu[0], C.par[0, 2], C.zero[0]
    rng = np.random.default_rng(4)
    n = 60
    z = rng.normal(size=(n, 4, 6)) * [1, 1, 0, 40, 40, 60]
    z[..., 2] = rng.uniform(0.2, 2.0, size=(n, 4))
    ask = np.zeros((n, 4), dtype=bool)
    ask[np.arange(n), rng.integers(4, size=n)] = True
    got = kkt._released_cwc(C, z, ask)
    want, margin = [], []
    for zz in z[ask]:
        d = cp.Variable(4)  # d_x, d_y, d_mx, d_mz
        cons = [cp.norm(cp.hstack([d[0], d[1], d[3] / e0])) <= mu, cp.abs(d[2]) <= b]
        cons += [cp.abs(b * d[0] - mu * d[2]) - mu * b <= d[3]]
        cons += [d[3] <= mu * b - cp.abs(b * d[0] + mu * d[2])]
        obj = zz[0] * d[0] + zz[1] * d[1] + zz[3] * d[2] + zz[5] * d[3]
        value = cp.Problem(cp.Minimize(obj), cons).solve(solver=cp.CLARABEL) + zz[2]
        want.append(value >= 0.0)
        margin.append(abs(value))
    want, margin = np.array(want), np.array(margin)
    clear = margin > 1e-6
    assert clear.sum() >= 50 and 10 <= want[clear].sum() <= clear.sum() - 10
    np.testing.assert_array_equal(got[clear], want[clear])
    # the test without the coupling rows is the weaker one: what it accepts is accepted
    lhs = mu * np.hypot(np.hypot(z[ask][:, 0], z[ask][:, 1]), e0 * z[ask][:, 5])
    old = lhs + b * np.abs(z[ask][:, 3]) <= z[ask][:, 2]
    assert np.all(got[old]) and np.any(got & ~old)


def test_sparse_interior_point_kernel_gives_the_dense_kernels_numbers(monkeypatch):
    """The hemicylinder sweeps' programs (coupling rows: 46 sparse rows for four contacts)
    solved by engine._ipm_sparse and by the plain engine._ipm: the same sums in the same
    order, so the same iterates bit for bit; and the programs are sparse."""
    from grasp.solvers import conic
    from grasp.solvers.engine import _ipm, _ipm_sparse, tipping

    P, R, W = _arrays(range(24))
    t = grasp_problem_hemicylinder(0)
    o = t.origin_world
    G = conic.grasp_maps(P, R, o)
    Ls = np.maximum(np.sqrt(np.max(np.sum((P - o) ** 2, axis=2), axis=1)), 1e-3)
    seen = []
    kernel = _ipm_sparse.solve_batch

    def capture(A, b, c, *rest):  # the sweeps' programs, solved as they are
        seen.append((A, b, c, rest))
        return kernel(A, b, c, *rest)

    monkeypatch.setattr(_ipm_sparse, "solve_batch", capture)
    tipping.solve_rows(t, G, Ls, W[:, None, :])
    monkeypatch.undo()
    assert len(seen) >= 2
    for A, b, c, (tol, max_iter, _) in seen[:2]:
        assert A.shape[1:] == (46, 176) and np.count_nonzero(A) < 0.1 * A.size
        sparse = _ipm_sparse.solve_batch(A, b, c, tol, max_iter, 1)
        dense = _ipm.solve_batch(A, b, c, tol, max_iter, 1)
        assert np.mean(dense.status == 1) >= 0.8  # (some tangent programs: trouble)
        for x, y in zip(sparse, dense, strict=True):
            np.testing.assert_array_equal(x, y)
