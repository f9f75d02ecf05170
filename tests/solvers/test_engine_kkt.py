"""The batched engine's one KKT kernel (grasp.solvers.engine._kkt_nb, engine.kkt).

The compiled assembly's Jacobian against central differences of its residual, for every
arm form; the live-unknown Newton step against ``numpy.linalg.solve`` on the full system;
the polished points against the KKT conditions written out in numpy; the second-order test
against the smallest eigenvalue of the same matrix.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

from grasp.solvers import conic
from grasp.solvers.engine import exact, kkt
from grasp.solvers.engine.kkt import LIMITS

pytest.importorskip("numba")  # the grasp[engine] extra; CI installs it with grasp[test]

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from grasps import grasp_geometry, grasp_problem  # noqa: E402
from test_engine_tipping import _mixed, _uniform  # noqa: E402


def _arrays(seeds):
    geo = [grasp_geometry(s) for s in seeds]
    return (np.array([g[i] for g in geo]) for i in range(3))


def _row(C, rng, k):
    """A random point, active set, held set and signs of one k-contact row (the coupling
    rows of hemicylinders among the active limits)."""
    x = np.zeros((6 + LIMITS) * k + 6)
    v = rng.normal(size=(k, 6)) * [1, 1, 1, 0.004, 0.002, 0.003]
    v[:, 2] = rng.uniform(0.5, 3.0, size=k)
    x[: 6 * k] = v.ravel()
    x[6 * k : 6 * k + 6] = rng.normal(size=6)
    x[6 * k + 6 :] = rng.uniform(0.1, 2.0, size=LIMITS * k)
    fix = np.zeros((k, 6), dtype=bool)
    fix[:, 5] = ~C.tor
    fix[:, 3:5] = ~C.tip[:, None]
    fix[rng.integers(k), :] = rng.random() < 0.5  # sometimes a released contact
    act = rng.random((k, LIMITS)) < 0.7
    act[:, 1:] &= C.tip[:, None]
    act &= ~np.all(fix, axis=1)[:, None]
    sgn = rng.choice([-1.0, 1.0], size=(k, 2))
    return x, fix, act, sgn


def _assemble(C, x, Gc, w, fix, tgt, act, sgn):
    from grasp.solvers.engine._kkt_nb import assemble

    k = C.mu.size
    N = x.size
    F, J, grad = np.empty(N), np.empty((N, N)), np.empty((k, LIMITS, 7))
    args = (C.mu, C.form, C.par, C.tor, C.tip)
    pos = np.arange(N)  # the whole system
    assemble(x, Gc, w, *args, fix, tgt, act, sgn, k, *kkt.nodes(), 1e-12, pos, F, J, grad)
    return F, J


def _templates():
    return {
        "power_law": grasp_problem(0, "power_law"),
        "fixed_patch": grasp_problem(0, "fixed_patch"),
        "mixed": _mixed(0),
        "uniform": _uniform(0),
    }


@pytest.mark.parametrize("name", ["power_law", "fixed_patch", "mixed", "uniform"])
def test_compiled_jacobian_equals_central_differences_of_the_residual(name):
    """Every arm form (power law, point, fixed patch, Hertz and uniform rectangles)."""
    t = _templates()[name]
    C = kkt.contact_arrays(t.models)
    P, R, W = _arrays(range(3))
    G = conic.grasp_maps(P, R, t.origin_world)
    rng = np.random.default_rng(1)
    k = len(t.models)
    for b in range(3):
        x, fix, act, sgn = _row(C, rng, k)
        tgt = np.where(fix.ravel(), x[: 6 * k], 0.0)
        Gc = np.ascontiguousarray(G[b])
        F, J = _assemble(C, x, Gc, W[b], fix, tgt, act, sgn)
        fd = np.empty_like(J)
        for c in range(x.size):
            h = 1e-6 * max(1.0, abs(x[c]))
            xp, xm = x.copy(), x.copy()
            xp[c] += h
            xm[c] -= h
            Fp = _assemble(C, xp, Gc, W[b], fix, tgt, act, sgn)[0]
            Fm = _assemble(C, xm, Gc, W[b], fix, tgt, act, sgn)[0]
            fd[:, c] = (Fp - Fm) / (2 * h)
        scale = np.maximum(np.abs(J).max(axis=1, keepdims=True), 1.0)
        np.testing.assert_allclose(J / scale, fd / scale, atol=1e-6)
        off = J - np.diag(np.diag(J))  # not a trivial system (inactive limits: identities)
        assert np.count_nonzero(off) > 4 * (6 * k + 6)


def test_live_newton_steps_equal_full_system_solves():
    """The compiled Newton (live unknowns only) against ``numpy.linalg.solve`` on the whole
    ((6 + LIMITS)k + 6)-square system from the same assembly, on the sweeps' points of 30 grasps
    (released contacts start away from their held zero: the live steps set them first)."""
    from grasp.solvers.engine._kkt_nb import newton_rows

    t = grasp_problem(0, "power_law")
    C = kkt.contact_arrays(t.models)
    P, R, W = _arrays(range(30))
    G = conic.grasp_maps(P, R, t.origin_world)
    Ls = np.sqrt(np.max(np.sum((P - t.origin_world) ** 2, axis=2), axis=1))
    coef = np.array([m.coefficient for m in t.models])
    gam = np.array([m.gamma for m in t.models])
    fbar = np.full((30, 1, 4), 1.0)
    from grasp.solvers.engine import convex

    for _ in range(3):  # frozen-patch sweeps, as grasp.solvers.engine.exact starts
        rows = convex.solve_rows(t, G, Ls, W[:, None, :], arms=coef * fbar**gam)
        fbar = np.maximum(rows["wrenches"][..., 2], 1e-6)
    v = rows["wrenches"][:, 0]
    k = 4
    N = (6 + LIMITS) * k + 6
    x0 = np.zeros((30, N))
    x0[:, :24] = v.reshape(30, 24)
    x0[:, 24:30] = rows["nu"][:, 0]
    e = kkt.arms(C, v[..., 2])[0]
    util = np.hypot(np.hypot(v[..., 0], v[..., 1]), v[..., 5] / e) / (C.mu * v[..., 2])
    act = np.zeros((30, k, LIMITS), dtype=bool)
    act[..., 0] = util >= 0.999
    x0[:, 30::LIMITS] = np.where(act[..., 0], 0.3, 0.0)
    fix = np.zeros((30, k, 6), dtype=bool)
    fix[..., 3:5] = True
    fix |= rows["released"][:, 0, :, None]
    act &= ~rows["released"][:, 0, :, None]
    tgt = np.zeros((30, 6 * k))
    sgn = np.ones((30, k, 2))
    Gc = np.ascontiguousarray(G)
    steps = 3
    a = x0.copy()
    args = (C.mu, C.form, C.par, C.tor, C.tip)
    newton_rows(a, Gc, W, *args, fix, tgt, act, sgn, k, *kkt.nodes(), 1e-12, steps, 0.0, 1)
    b = x0.copy()
    solved = np.ones(30, dtype=bool)
    for r in range(30):
        try:
            for _ in range(steps):
                F, J = _assemble(C, b[r], Gc[r], W[r], fix[r], tgt[r], act[r], sgn[r])
                b[r] -= np.linalg.solve(J, F)
        except np.linalg.LinAlgError:  # a singular system (redundant free columns)
            solved[r] = False
    assert solved.sum() >= 20
    assert np.all(np.isfinite(a[solved]))
    np.testing.assert_allclose(a[solved], b[solved], rtol=1e-8, atol=1e-10)
    assert np.abs(a - x0).max() > 1e-3  # the steps moved


def _limit_gradient(C, v):
    """``∇φ`` of the power-law limit surface in ``(f_x, f_y, f_z, m_z)``, in numpy."""
    fx, fy, fz, mz = v[..., 0], v[..., 1], v[..., 2], v[..., 5]
    c, g = C.par[:, 0], C.par[:, 1]
    e = c * fz**g
    return np.stack(
        [2 * fx, 2 * fy, -2 * g * mz**2 / (e**2 * fz) - 2 * C.mu**2 * fz, 2 * mz / e**2], axis=-1
    )


def test_polished_power_law_rows_satisfy_the_kkt_conditions_in_numpy():
    """Accepted rows of the exact path: equilibrium, stationarity of every pressed contact
    (its κ ≥ 0 by least squares), the limit surface on contacts with κ > 0."""
    t = grasp_problem(0, "power_law")
    C = kkt.power_arrays(t.models)
    P, R, W = _arrays(range(60))
    G = conic.grasp_maps(P, R, t.origin_world)
    Ls = np.sqrt(np.max(np.sum((P - t.origin_world) ** 2, axis=2), axis=1))
    rows = exact.solve_rows(t, G, Ls, W[:, None, :])
    ok = rows["solved"]
    assert ok.sum() >= 55
    v, nu, G, w = rows["wrenches"][ok, 0], rows["nu"][ok, 0], G[ok], W[ok]
    eq = np.einsum("nkrc,nkc->nr", G, v) + w
    assert np.abs(eq).max() <= 1e-9
    pressed = v[..., 2] > 1e-6 * v[..., 2].max(axis=1, keepdims=True)
    z = np.einsum("nkrc,nr->nkc", G, nu)[..., [0, 1, 2, 5]]
    z[..., 2] += 1.0
    grad = _limit_gradient(C, np.where(pressed[..., None], v, 1.0))
    kappa = -np.sum(z * grad, axis=-1) / np.sum(grad * grad, axis=-1)
    stat = np.abs(z + kappa[..., None] * grad).max(axis=-1)
    assert np.all(stat[pressed] <= 1e-8)
    assert np.all(kappa[pressed] >= -1e-9)
    on = pressed & (kappa > 1e-6)
    assert on.sum() >= 100
    fz = v[..., 2]
    arm = C.par[:, 0] * np.maximum(fz, 1e-300) ** C.par[:, 1]
    r = np.hypot(np.hypot(v[..., 0], v[..., 1]), v[..., 5] / arm)
    np.testing.assert_allclose(r[on], C.mu[np.nonzero(on)[1]] * fz[on], rtol=1e-9)


def _second_order_matrix(C, x, Gc, fix, act, sgn, k):
    """``H/max|H| + ρAᵀA`` on the free components, from the compiled assembly (numpy)."""
    from grasp.solvers.tolerances import KKT_PENALTY

    _, J = _assemble(C, x, Gc, np.zeros(6), fix, x[: 6 * k], act, sgn)
    free = np.flatnonzero(~fix.ravel())
    H = J[np.ix_(free, free)]
    rows = [6 * k + r for r in range(6)]
    rows += [6 * k + 6 + LIMITS * i + j for i in range(k) for j in range(LIMITS) if act[i, j]]
    A = J[np.ix_(rows, free)]
    norm = np.linalg.norm(A, axis=1, keepdims=True)
    A = A / np.where(norm > 0, norm, 1.0)
    return H / max(np.abs(H).max(), 1e-12) + KKT_PENALTY * A.T @ A


def test_compiled_second_order_test_equals_the_eigenvalue_reference():
    """Cholesky of ``H + ρAᵀA`` against its smallest eigenvalue, on polished rows and on
    the same rows with the multipliers' signs flipped."""
    from grasp.solvers.engine._kkt_nb import second_order_rows
    from grasp.solvers.tolerances import KKT_PENALTY, KKT_ROUNDING

    t = grasp_problem(0, "power_law")
    C = kkt.contact_arrays(t.models)
    P, R, W = _arrays(range(60))
    G = conic.grasp_maps(P, R, t.origin_world)
    Ls = np.sqrt(np.max(np.sum((P - t.origin_world) ** 2, axis=2), axis=1))
    rows = exact.solve_rows(t, G, Ls, W[:, None, :])
    k, n = 4, 60
    v = rows["wrenches"][:, 0]
    rel = v[..., 2] <= 1e-6 * v[..., 2].max(axis=1, keepdims=True)
    x = np.zeros((n, (6 + LIMITS) * k + 6))
    x[:, : 6 * k] = v.reshape(n, -1)
    x[:, 6 * k : 6 * k + 6] = rows["nu"][:, 0]
    x[:, 6 * k + 6 :: LIMITS] = 0.5  # a positive multiplier on every pressed contact's limit
    act = np.zeros((n, k, LIMITS), dtype=bool)
    act[..., 0] = ~rel
    fix = np.zeros((n, k, 6), dtype=bool)
    fix[..., 3:5] = True
    fix |= rel[..., None]
    sgn = np.ones((n, k, 2))
    Gc = np.ascontiguousarray(G)
    seen = []
    for sign in (1.0, -1.0):
        xs = x.copy()
        xs[:, 6 * k + 6 :] *= sign
        args = (C.mu, C.form, C.par, C.tor, C.tip)
        got = second_order_rows(
            xs, Gc, *args, fix, act, sgn, k, *kkt.nodes(), 1e-12, KKT_PENALTY, KKT_ROUNDING, 1
        )
        lam = np.array(
            [
                np.linalg.eigvalsh(
                    _second_order_matrix(C, xs[b], Gc[b], fix[b], act[b], sgn[b], k)
                )[0]
                for b in range(n)
            ]
        )
        # H is scaled to max |H| = 1 and ρ = 1e6: rounding in M is about 1e-10
        clear = np.abs(lam) > 1e-7
        assert clear.sum() >= 30
        assert np.array_equal(got[clear], lam[clear] > 0)
        seen += list(got[clear])
    assert any(seen) and not all(seen)  # definite and indefinite rows both occur
