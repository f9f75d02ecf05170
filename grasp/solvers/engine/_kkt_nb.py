"""Compiled Newton iterations of the KKT polish (numba), row by row.

The same residual and Jacobian as :func:`grasp.solvers.engine.kkt._system` (the numpy
reference, which the tests compare with this), assembled per row in scratch arrays and
solved by Gaussian elimination with partial pivoting: measured on 4000 4-contact rows,
the numpy version spent 0.2 ms per row in assembly and ``numpy.linalg.solve`` (the
batched arrays are (B, 26, 26) and mostly zeros), this one a few µs.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from grasp.solvers.engine._ipm import _cholesky

#: Relative diagonal shift of the second-order test (rounding level of ``M``).
ROUNDING = 1e-13


@njit(cache=True, error_model="numpy")
def _assemble(x, Gc, w, mu, C, gam, tor, rel, active, k, F, J):
    """Residual F and Jacobian J of one row (see kkt._system)."""
    N = x.shape[0]
    o_nu = 4 * k
    o_k = 4 * k + 6
    for a in range(N):
        F[a] = 0.0
        for b in range(N):
            J[a, b] = 0.0
    for r in range(6):
        F[o_nu + r] = w[r]
    for i in range(k):
        base = 4 * i
        fx, fy, fz, mz = x[base], x[base + 1], x[base + 2], x[base + 3]
        for r in range(6):
            for c in range(4):
                F[o_nu + r] += Gc[i, r, c] * x[base + c]
                J[o_nu + r, base + c] = Gc[i, r, c]
        f = max(fz, 1e-12)
        g = gam[i]
        einv2 = 1.0 / (C[i] * C[i]) * f ** (-2.0 * g)
        m2 = mu[i] * mu[i]
        phi = fx * fx + fy * fy + mz * mz * einv2 - m2 * fz * fz
        gr0 = 2.0 * fx
        gr1 = 2.0 * fy
        gr2 = -2.0 * g * mz * mz * einv2 / f - 2.0 * m2 * fz
        gr3 = 2.0 * mz * einv2
        h22 = 2.0 * g * (2.0 * g + 1.0) * mz * mz * einv2 / (f * f) - 2.0 * m2
        h33 = 2.0 * einv2
        h23 = -4.0 * g * mz * einv2 / f
        if not tor[i]:
            gr3 = 0.0
            h33 = 0.0
            h23 = 0.0
        grad = (gr0, gr1, gr2, gr3)
        kap = x[o_k + i]
        for c in range(4):
            row = base + c
            fixed = rel[i] or (c == 3 and not tor[i])
            if fixed:
                F[row] = x[row]
                J[row, row] = 1.0
                continue
            s = 1.0 if c == 2 else 0.0
            for r in range(6):
                s += Gc[i, r, c] * x[o_nu + r]
                J[row, o_nu + r] = Gc[i, r, c]
            s += kap * grad[c]
            F[row] = s
            J[row, o_k + i] = grad[c]
        # κ Hessian block (free rows only)
        if not rel[i]:
            J[base, base] += 2.0 * kap
            J[base + 1, base + 1] += 2.0 * kap
            J[base + 2, base + 2] += kap * h22
            if tor[i]:
                J[base + 2, base + 3] += kap * h23
                J[base + 3, base + 2] += kap * h23
                J[base + 3, base + 3] += kap * h33
        if active[i]:
            F[o_k + i] = phi
            for c in range(4):
                J[o_k + i, base + c] = grad[c]
        else:
            F[o_k + i] = kap
            J[o_k + i, o_k + i] = 1.0


@njit(cache=True, error_model="numpy")
def _gauss(J, rhs, out, nz):
    """Solve ``J out = rhs`` by elimination with partial pivoting (J, rhs overwritten).

    A pivot row updates the rows below only in its non-zero columns (``nz``: scratch of N
    ints), and only rows with a non-zero in the pivot column: the KKT matrices are mostly
    zeros (a contact's rows touch its own 5 unknowns and ν). 14 % faster than the dense
    loops on the benchmark's rows, the same numbers.
    """
    N = J.shape[0]
    for col in range(N):
        p = col
        best = abs(J[col, col])
        for r in range(col + 1, N):
            if abs(J[r, col]) > best:
                best = abs(J[r, col])
                p = r
        if not best > 1e-300:
            return False
        if p != col:
            for c in range(col, N):
                J[col, c], J[p, c] = J[p, c], J[col, c]
            rhs[col], rhs[p] = rhs[p], rhs[col]
        piv = J[col, col]
        cnt = 0
        for c in range(col + 1, N):
            if J[col, c] != 0.0:
                nz[cnt] = c
                cnt += 1
        for r in range(col + 1, N):
            if J[r, col] != 0.0:
                fac = J[r, col] / piv
                for t in range(cnt):
                    c = nz[t]
                    J[r, c] -= fac * J[col, c]
                rhs[r] -= fac * rhs[col]
    for r in range(N - 1, -1, -1):
        s = rhs[r]
        for c in range(r + 1, N):
            s -= J[r, c] * out[c]
        out[r] = s / J[r, r]
    return True


@njit(cache=True, error_model="numpy")
def newton_update(F, J, x, dx, nz, tol, last):
    """One Newton step on ``x`` from the assembled residual ``F`` and Jacobian ``J``.

    Returns ``(residual, done)``: the residual's largest entry (``inf`` if it is NaN or
    the step is singular, ``x`` then NaN), and whether to stop (converged to ``tol``,
    ``last`` step, or failed). Otherwise ``x`` moves by ``−J⁻¹F`` (``F`` is overwritten;
    ``dx``, ``nz``: scratch of :func:`_gauss`).
    """
    n = F.shape[0]
    fmax = 0.0
    for a in range(n):
        fmax = max(fmax, abs(F[a]))
    if not fmax == fmax:  # NaN
        return np.inf, True
    if fmax <= tol or last:
        return fmax, True
    for a in range(n):
        F[a] = -F[a]
    if not _gauss(J, F, dx, nz):
        for a in range(n):
            x[a] = np.nan
        return np.inf, True
    for a in range(n):
        x[a] += dx[a]
    return fmax, False


@njit(cache=True, parallel=True, error_model="numpy")
def newton_rows(X, Gc, W, mu, C, gam, tor, REL, ACT, k, steps, tol, chunks):
    """Newton on every row of ``X`` (B, N) in place; returns the final max |F| per row.

    Rows stop when ``max |F| ≤ tol``; a singular Jacobian leaves NaN in the row. The rows
    are cut into ``chunks`` pieces run on numba's threads.
    """
    B = X.shape[0]
    res = np.empty(B)
    chunks = max(1, min(chunks, B))
    if chunks == 1:  # serial: the thread pool is not woken (grasp.solvers.engine.threads)
        _newton_range(X, Gc, W, mu, C, gam, tor, REL, ACT, k, steps, tol, res, 0, B)
        return res
    for ch in prange(chunks):
        _newton_range(
            X,
            Gc,
            W,
            mu,
            C,
            gam,
            tor,
            REL,
            ACT,
            k,
            steps,
            tol,
            res,
            (B * ch) // chunks,
            (B * (ch + 1)) // chunks,
        )
    return res


@njit(cache=True, error_model="numpy")
def _newton_range(X, Gc, W, mu, C, gam, tor, REL, ACT, k, steps, tol, res, b0, b1):
    """Rows ``b0 ≤ b < b1`` of :func:`newton_rows` (scratch made once)."""
    N = X.shape[1]
    F = np.empty(N)
    J = np.empty((N, N))
    dx = np.empty(N)
    nz = np.empty(N, dtype=np.int64)
    for b in range(b0, b1):
        x = X[b]
        for step in range(steps + 1):
            _assemble(x, Gc[b], W[b], mu, C, gam, tor, REL[b], ACT[b], k, F, J)
            fmax, done = newton_update(F, J, x, dx, nz, tol, step == steps)
            if done:
                break
        res[b] = fmax


@njit(cache=True, parallel=True, error_model="numpy")
def second_order_rows(X, Gc, mu, C, gam, tor, REL, ACT, k, penalty, chunks):
    """``H + ρ AᵀA ≻ 0`` per row (see ``kkt._second_order_ok``, the numpy reference).

    Positive definiteness is decided by a Cholesky factorisation of ``M + δ I`` (a positive
    pivot at every step), ``δ`` = :data:`ROUNDING` times M's largest diagonal entry,
    instead of the smallest eigenvalue.
    """
    B = X.shape[0]
    out = np.empty(B, dtype=np.bool_)  # (not np.zeros: a parallel loop; every row is set)
    chunks = max(1, min(chunks, B))
    if chunks == 1:  # serial: the thread pool is not woken
        _second_order_range(X, Gc, mu, C, gam, tor, REL, ACT, k, penalty, out, 0, B)
        return out
    for ch in prange(chunks):
        _second_order_range(
            X,
            Gc,
            mu,
            C,
            gam,
            tor,
            REL,
            ACT,
            k,
            penalty,
            out,
            (B * ch) // chunks,
            (B * (ch + 1)) // chunks,
        )
    return out


@njit(cache=True, error_model="numpy")
def _second_order_range(X, Gc, mu, C, gam, tor, REL, ACT, k, penalty, out, b0, b1):
    """Rows ``b0 ≤ b < b1`` of :func:`second_order_rows` (scratch made once)."""
    N = X.shape[1]
    n4 = 4 * k
    F = np.empty(N)
    J = np.empty((N, N))
    w0 = np.zeros(6)
    A = np.empty((6 + 5 * k, n4))
    M = np.empty((n4, n4))
    L = np.zeros((n4, n4))
    for b in range(b0, b1):
        rel = REL[b]
        act = ACT[b]
        _assemble(X[b], Gc[b], w0, mu, C, gam, tor, rel, act, k, F, J)
        # constraint rows: equilibrium, fixed components, active limit surfaces
        nrow = 0
        for r in range(6):
            nrow = copy_row(A, nrow, J, n4 + r, n4)
        hmax = 0.0
        for i in range(k):
            for a in range(4):
                fixed = rel[i] or (a == 3 and not tor[i])
                nrow, hmax = hessian_row(M, A, nrow, J, 4 * i + a, n4, fixed, hmax)
            if act[i]:
                nrow = copy_row(A, nrow, J, n4 + 6 + i, n4)
        out[b] = penalised_definite(M, A, nrow, n4, hmax, penalty, L)


@njit(cache=True, inline="always", error_model="numpy")
def copy_row(A, nrow, J, src, n):
    """Row ``src`` of ``J`` (its first ``n`` columns) as row ``nrow`` of ``A``; ``nrow + 1``.

    The second-order tests' constraint rows (:func:`penalised_definite`): equilibrium and
    active limits, in the power-law and hemicylinder kernels alike.
    """
    for c in range(n):
        A[nrow, c] = J[src, c]
    return nrow + 1


@njit(cache=True, inline="always", error_model="numpy")
def hessian_row(M, A, nrow, J, row, n, fixed, hmax):
    """Row ``row`` of the Hessian into ``M``; ``(nrow, hmax)`` updated.

    A ``fixed`` component's row is zero and its gradient becomes a constraint row of ``A``;
    ``hmax``: ``M``'s largest entry so far.
    """
    for c in range(n):
        M[row, c] = 0.0 if fixed else J[row, c]
        hmax = max(hmax, abs(M[row, c]))
    if fixed:
        nrow = copy_row(A, nrow, J, row, n)
    return nrow, hmax


@njit(cache=True, error_model="numpy")
def penalised_definite(M, A, nrow, n, hmax, penalty, L):
    """Whether ``M/‖M‖ + penalty·AᵀA`` is positive definite (the second-order test).

    ``M`` (n × n, overwritten): the Hessian of the Lagrangian in the wrench unknowns, with
    the rows of fixed components zeroed; ``hmax``: its largest entry (its scale); ``A``'s
    first ``nrow`` rows (normalised here in place): the gradients of the equality and
    active constraints. With a large ``penalty`` this is positive definite exactly when
    the Hessian is on the constraints' null space (a strict local minimum). ``L``: n × n
    scratch for the Cholesky factor.
    """
    for r in range(nrow):
        s = 0.0
        for c in range(n):
            s += A[r, c] * A[r, c]
        s = np.sqrt(s) if s > 0.0 else 1.0
        for c in range(n):
            A[r, c] /= s
    scale = max(hmax, 1e-12)
    finite = True
    for a in range(n):
        for c in range(n):
            s = 0.0
            for r in range(nrow):
                s += A[r, a] * A[r, c]
            v = M[a, c] / scale + penalty * s
            finite = finite and np.isfinite(v)
            M[a, c] = v
    # positive definite up to rounding: on a flat face of the optimum (an inactive
    # contact whose moves equilibrium balances) M has eigenvalues ~1e-16 of its size,
    # positive or negative by rounding alone; both count as definite, as they did for
    # the numpy reference's eigenvalue test in practice
    dmax = 0.0
    for a in range(n):
        dmax = max(dmax, M[a, a])
    for a in range(n):
        M[a, a] += ROUNDING * dmax
    return finite and _cholesky(M, L)
