"""The batched interior-point kernel on sparse constraint rows (numba).

:mod:`grasp.solvers.engine._ipm` (whose docstring writes the method) with ``A W² Aᵀ``
summed over each cone's rows and the products with ``A`` and ``Aᵀ`` over each row's
non-zero columns: the same sums in the same order (the terms left out are zeros), so the
same numbers. For the hemicylinder sweeps (:mod:`grasp.solvers.engine.tipping`), whose
coupling rows make ``A`` 46 × 176 for four contacts with about 5 % non-zeros; measured (CPU
time of the kernel on 120 benchmark hemicylinder grasps, one thread) 10.2 ms per grasp
dense, 3.6 ms with the sparse ``A W² Aᵀ``, 2.3 ms with the sparse products too. The
dense 6-row problems of the convex and power-law paths stay on the plain kernel, which is
about 30 % faster there than these loops.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from grasp.solvers.engine._ipm import (
    DIVERGENCE,
    STEP_FRACTION,
    IpmSolution,
    _cho_solve,
    _cholesky,
    _cone_step,
    _corrector_rhs,
    _predictor_rhs,
)


def solve_batch(A_all, b_all, c, tol, max_iter, chunks) -> IpmSolution:
    """:func:`grasp.solvers.engine._ipm.solve_batch` over the sparse products (same arguments)."""
    return IpmSolution(*_solve_batch(A_all, b_all, c, tol, max_iter, chunks))


@njit(cache=True, parallel=True, error_model="numpy")
def _solve_batch(A_all, b_all, c, tol, max_iter, chunks):
    """The compiled :func:`solve_batch`: ``(u, y, z, status, iterations)``."""
    n, nr, N = A_all.shape
    U = np.empty((n, N))
    Y = np.empty((n, nr))
    Z = np.empty((n, N))
    status = np.empty(n, dtype=np.int64)
    iters = np.empty(n, dtype=np.int64)
    chunks = max(1, min(chunks, n))
    if chunks == 1:  # serial: the thread pool is not woken (grasp.solvers.engine.threads)
        _solve_range(A_all, b_all, c, tol, max_iter, 0, n, U, Y, Z, status, iters)
        return U, Y, Z, status, iters
    for ch in prange(chunks):
        g0 = (n * ch) // chunks
        g1 = (n * (ch + 1)) // chunks
        _solve_range(A_all, b_all, c, tol, max_iter, g0, g1, U, Y, Z, status, iters)
    return U, Y, Z, status, iters


@njit(cache=True, inline="always", error_model="numpy")
def _b_minus_Av(A, b, v, out, nr, cix, cnz):
    """``out = b - A v`` over the first ``nr`` rows, each over its non-zero columns.

    ``cix[r, :cnz[r]]``: row r's non-zero columns, ascending (:func:`_columns`).
    """
    for r in range(nr):
        s = b[r]
        for t in range(cnz[r]):
            j = cix[r, t]
            s -= A[r, j] * v[j]
        out[r] = s


@njit(cache=True, inline="always", error_model="numpy")
def _columns(A, cix, cnz):
    """Each row's non-zero columns ``cix[r, :cnz[r]]``, ascending, once per problem.

    The products with ``A`` and ``Aᵀ`` run over them alone, adding in the same order as
    over every column (the others add zeros): the same numbers, a fraction of the work
    where rows are sparse (a hemicylinder's coupling rows touch 7 of ``4m`` columns).
    """
    nr, N = A.shape
    for r in range(nr):
        cnt = 0
        for j in range(N):
            if A[r, j] != 0.0:
                cix[r, cnt] = j
                cnt += 1
        cnz[r] = cnt


@njit(cache=True, error_model="numpy")
def _newton_sparse(A, m, Wv, eta, rp, rd, rc, lam, dx, dy, dz, Lc, rhs, q, t1, cix, cnz):
    r"""``grasp.solvers.engine._ipm._newton`` with ``A`` over each row's non-zero columns."""
    nr = A.shape[0]
    # q = λ \ rc per cone, then t1 = W q
    for i in range(m):
        o = 4 * i
        l0 = lam[o]
        det = l0 * l0 - lam[o + 1] ** 2 - lam[o + 2] ** 2 - lam[o + 3] ** 2
        q0 = l0 * rc[o] - lam[o + 1] * rc[o + 1] - lam[o + 2] * rc[o + 2] - lam[o + 3] * rc[o + 3]
        q0 /= det
        q[o] = q0
        for j in range(1, 4):
            q[o + j] = (rc[o + j] - q0 * lam[o + j]) / l0
        w0 = Wv[o]
        wq = Wv[o + 1] * q[o + 1] + Wv[o + 2] * q[o + 2] + Wv[o + 3] * q[o + 3]
        e = eta[i]
        t1[o] = e * (w0 * q0 + wq)
        f = q0 + wq / (1.0 + w0)
        for j in range(1, 4):
            t1[o + j] = e * (q[o + j] + f * Wv[o + j])
    # t1 <- W q - W² rd  (then dx = t1 + W² Aᵀ dy)
    for i in range(m):
        o = 4 * i
        e2 = eta[i] * eta[i]
        wr = Wv[o] * rd[o] + Wv[o + 1] * rd[o + 1] + Wv[o + 2] * rd[o + 2] + Wv[o + 3] * rd[o + 3]
        t1[o] -= e2 * (2.0 * Wv[o] * wr - rd[o])
        for j in range(1, 4):
            t1[o + j] -= e2 * (2.0 * Wv[o + j] * wr + rd[o + j])
    # M dy = rp - A t1
    _b_minus_Av(A, rp, t1, rhs, nr, cix, cnz)
    _cho_solve(Lc, rhs, dy)
    # dz = rd - Aᵀ dy ; dx = t1 + W² Aᵀ dy
    for j in range(4 * m):
        q[j] = 0.0
    for r in range(nr):
        yr = dy[r]
        for t in range(cnz[r]):
            j = cix[r, t]
            q[j] += A[r, j] * yr
    for j in range(4 * m):
        dz[j] = rd[j] - q[j]
    for i in range(m):
        o = 4 * i
        e2 = eta[i] * eta[i]
        wa = Wv[o] * q[o] + Wv[o + 1] * q[o + 1] + Wv[o + 2] * q[o + 2] + Wv[o + 3] * q[o + 3]
        dx[o] = t1[o] + e2 * (2.0 * Wv[o] * wa - q[o])
        for j in range(1, 4):
            dx[o + j] = t1[o + j] + e2 * (2.0 * Wv[o + j] * wa + q[o + j])


@njit(cache=True, inline="always", error_model="numpy")
def _gram(A, Q, sgn, m, nr, rix, rn):
    """``Q_i = A_i J A_iᵀ`` per cone, once per problem, on the cone's rows only.

    ``rix[i, :rn[i]]``: the rows where cone i has a non-zero (written here); ``Q[i]`` is
    indexed by position in that list. A cone
    touches few rows (a hemicylinder's coupling rows' slack cones one each): ``M = A W² Aᵀ``
    is summed over them alone, the same numbers as over every row (the others add zeros).
    """
    for i in range(m):
        o = 4 * i
        cnt = 0
        for r in range(nr):
            nz = A[r, o] != 0.0 or A[r, o + 1] != 0.0 or A[r, o + 2] != 0.0 or A[r, o + 3] != 0.0
            if nz:
                rix[i, cnt] = r
                cnt += 1
        rn[i] = cnt
        for p in range(cnt):
            r = rix[i, p]
            for q in range(p, cnt):
                s = rix[i, q]
                v = 0.0
                for j in range(4):
                    v += sgn[j] * A[r, o + j] * A[s, o + j]
                Q[i, p, q] = v
                Q[i, q, p] = v


@njit(cache=True, inline="always", error_model="numpy")
def _residuals(A, b, c, x, y, z, rp, rd, cix, cnz):
    """``rp = b − A x``, ``rd = c − z − Aᵀy``; their max norms, the objectives and gap.

    Returns ``(‖rp‖∞, ‖rd‖∞, cᵀx, bᵀy, xᵀz, max |x|, |z|)``.
    """
    nr, N = A.shape
    _b_minus_Av(A, b, x, rp, nr, cix, cnz)
    pn = 0.0
    dobj = 0.0
    for r in range(nr):
        pn = max(pn, abs(rp[r]))
        dobj += b[r] * y[r]
    dn = 0.0
    gap = 0.0
    pobj = 0.0
    big = 0.0
    for j in range(N):
        rd[j] = c[j] - z[j]
    for r in range(nr):
        yr = y[r]
        for t in range(cnz[r]):
            j = cix[r, t]
            rd[j] -= A[r, j] * yr
    for j in range(N):
        s = rd[j]
        dn = max(dn, abs(s))
        gap += x[j] * z[j]
        pobj += c[j] * x[j]
        big = max(big, abs(x[j]), abs(z[j]))
    return pn, dn, pobj, dobj, gap, big


@njit(cache=True, inline="always", error_model="numpy")
def _scaling(A, Q, x, z, m, Wv, eta, lam, M, aw, rix, rn):
    """NT scaling ``(w̄_i, η_i)`` per cone, ``λ = W z`` and ``M = A W² Aᵀ``.

    ``M`` is summed over each cone's rows (:func:`_gram`). False if an iterate left its
    cone's interior.
    """
    nr = A.shape[0]
    for r in range(nr):
        for s in range(nr):
            M[r, s] = 0.0
    for i in range(m):
        o = 4 * i
        # x0² − ‖x1‖² as a product: no cancellation of two squares near the boundary
        nx = np.sqrt(x[o + 1] ** 2 + x[o + 2] ** 2 + x[o + 3] ** 2)
        nz = np.sqrt(z[o + 1] ** 2 + z[o + 2] ** 2 + z[o + 3] ** 2)
        xj = (x[o] - nx) * (x[o] + nx)
        zj = (z[o] - nz) * (z[o] + nz)
        if xj <= 0.0 or zj <= 0.0:
            return False
        sx = np.sqrt(xj)
        sz = np.sqrt(zj)
        dot = x[o] * z[o] + x[o + 1] * z[o + 1] + x[o + 2] * z[o + 2] + x[o + 3] * z[o + 3]
        gam = np.sqrt(0.5 * (1.0 + dot / (sx * sz)))
        Wv[o] = (x[o] / sx + z[o] / sz) / (2.0 * gam)
        for j in range(1, 4):
            Wv[o + j] = (x[o + j] / sx - z[o + j] / sz) / (2.0 * gam)
        e = np.sqrt(sx / sz)
        eta[i] = e
        w0 = Wv[o]
        wz = Wv[o + 1] * z[o + 1] + Wv[o + 2] * z[o + 2] + Wv[o + 3] * z[o + 3]
        lam[o] = e * (w0 * z[o] + wz)
        f = z[o] + wz / (1.0 + w0)
        for j in range(1, 4):
            lam[o + j] = e * (z[o + j] + f * Wv[o + j])
        # a = A_i w̄ (W² = η² (2 w̄ w̄ᵀ − J)), on the cone's rows
        e2 = e * e
        cnt = rn[i]
        for p in range(cnt):
            r = rix[i, p]
            s = 0.0
            for j in range(4):
                s += A[r, o + j] * Wv[o + j]
            aw[p] = s
        for p in range(cnt):
            r = rix[i, p]
            for q in range(cnt):
                M[r, rix[i, q]] += e2 * (2.0 * aw[p] * aw[q] - Q[i, p, q])
    return True


@njit(cache=True, error_model="numpy")
def _solve_one(A, b, c, cn, tol, max_iter, x, y, z, sc, sm, M, Q, Lc, eta, rix, rn, cix, cnz):
    """:func:`grasp.solvers.engine._ipm._solve_one` over the sparse products.

    Scratch as there, and ``rix`` (m, r), ``rn`` (m,) (:func:`_gram`), ``cix`` (r, 4m),
    ``cnz`` (r,) (:func:`_columns`).
    """
    nr, N = A.shape
    m = N // 4
    rd, rc, lam, Wv, dx, dz, dxa, dza, q, t1 = sc
    rp, dy, aw, rhs = sm
    bn = 0.0
    for r in range(nr):
        bn = max(bn, abs(b[r]))
    _columns(A, cix, cnz)
    _gram(A, Q, np.array([1.0, -1.0, -1.0, -1.0]), m, nr, rix, rn)
    for j in range(N):
        x[j] = 1.0 if j % 4 == 0 else 0.0
        z[j] = x[j]
    for r in range(nr):
        y[r] = 0.0
    it = 0
    while it < max_iter:
        pn, dn, pobj, dobj, gap, big = _residuals(A, b, c, x, y, z, rp, rd, cix, cnz)
        if (
            pn <= tol * (1.0 + bn)
            and dn <= tol * (1.0 + cn)
            and abs(pobj - dobj) <= tol * (1.0 + abs(pobj))
            and gap <= tol * (1.0 + abs(pobj))
        ):
            return 1, it
        if not (big <= DIVERGENCE and pn == pn and dn == dn):  # diverged or NaN
            return 2, it
        if not _scaling(A, Q, x, z, m, Wv, eta, lam, M, aw, rix, rn):
            return 2, it
        _predictor_rhs(lam, rc, m)
        if not _cholesky(M, Lc):
            return 2, it
        _newton_sparse(A, m, Wv, eta, rp, rd, rc, lam, dxa, dy, dza, Lc, rhs, q, t1, cix, cnz)
        alpha = _cone_step(x, dxa, z, dza, m)
        ga = 0.0
        for j in range(N):
            ga += (x[j] + alpha * dxa[j]) * (z[j] + alpha * dza[j])
        sigma = (max(ga, 0.0) / gap) ** 3
        _corrector_rhs(Wv, eta, dxa, dza, rc, m, sigma * (gap / m))
        _newton_sparse(A, m, Wv, eta, rp, rd, rc, lam, dx, dy, dz, Lc, rhs, q, t1, cix, cnz)
        alpha = min(1.0, STEP_FRACTION * _cone_step(x, dx, z, dz, m))
        if not alpha >= 1e-12:  # a vanishing step, or NaN
            return 2, it
        for j in range(N):
            x[j] += alpha * dx[j]
            z[j] += alpha * dz[j]
        for r in range(nr):
            y[r] += alpha * dy[r]
        it += 1
    return 0, it


@njit(cache=True, error_model="numpy")
def _solve_range(A_all, b_all, c, tol, max_iter, g0, g1, U, Y, Z, status, iters):
    """Problems ``g0 ≤ g < g1`` of the batch, one after the other (scratch made once)."""
    nr, N = A_all.shape[1], A_all.shape[2]
    m = N // 4
    x = np.empty(N)
    z = np.empty(N)
    y = np.empty(nr)
    sc = np.empty((10, N))
    sm = np.empty((4, nr))
    M = np.empty((nr, nr))
    Q = np.empty((m, nr, nr))
    Lc = np.zeros((nr, nr))
    eta = np.empty(m)
    rix = np.empty((m, nr), dtype=np.int64)
    rn = np.empty(m, dtype=np.int64)
    cix = np.empty((nr, N), dtype=np.int64)
    cnz = np.empty(nr, dtype=np.int64)
    for g in range(g0, g1):
        cg = c[g] if c.shape[0] > 1 else c[0]
        cn = 0.0
        for j in range(N):
            cn = max(cn, abs(cg[j]))
        st, it = _solve_one(
            A_all[g], b_all[g], cg, cn, tol, max_iter, x, y, z, sc, sm, M, Q, Lc, eta, rix, rn,
            cix, cnz,
        )  # fmt: skip
        status[g] = st
        iters[g] = it
        for j in range(N):
            U[g, j] = x[j]
            Z[g, j] = z[j]
        for r in range(nr):
            Y[g, r] = y[r]
