"""Compiled primal-dual interior-point kernel for a batch of small SOCPs (numba).

Each problem of the batch is

    min cᵀu  s.t.  A u = b,  u ∈ Q⁴ × … × Q⁴   (m Lorentz cones of dimension 4),

with ``A`` 6 × 4m (the equilibrium rows of one grasp and load case) and ``c`` (1, 4m)
shared by the batch or (n, 4m) one per problem. Dual: ``max bᵀy  s.t.  c − Aᵀy = z ∈ Q⁴ × … × Q⁴``.

The method is Mehrotra's predictor-corrector with Nesterov-Todd scaling, started from
``u = z = e`` (e = (1, 0, 0, 0) per cone) and ``y = 0`` (infeasible start; Vandenberghe,
"The CVXOPT linear and quadratic cone program solvers", 2010, §4-6). With the NT scaling
``W`` of each cone, ``W² = η²(2 w wᵀ − J)`` (``J = diag(1, −1, −1, −1)``), the Newton
step reduces to the 6 × 6 Schur complement

    M = A W² Aᵀ = Σ_i η_i² (2 a_i a_iᵀ − Q_i),   a_i = A_i w_i,   Q_i = A_i J A_iᵀ,

so one iteration costs a few hundred flops per cone plus a 6 × 6 Cholesky factorisation,
and ``Q_i`` is formed once per problem. Everything runs in one compiled loop over the
batch, with per-problem scratch arrays allocated once.

Status codes: 1 solved (relative primal and dual residuals and duality gap below ``tol``),
0 not solved within ``max_iter``, 2 numerical trouble (a non-positive Cholesky pivot, a
vanishing step, or iterates beyond ``1e10``: what an infeasible problem does). The caller
hands every row that is not solved to the reference solver (Clarabel), which decides
infeasibility with its homogeneous embedding: this kernel never claims infeasibility.
"""

from __future__ import annotations

from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numba import njit, prange
from numpy.typing import NDArray


class IpmStatus(IntEnum):
    """Status codes of :func:`solve_batch` (module docstring); the kernel writes the ints."""

    NOT_SOLVED = 0  #: not solved within ``max_iter``
    SOLVED = 1  #: residuals and gap below ``tol``
    TROUBLE = 2  #: numerical trouble (what an infeasible problem does)


#: Fraction of the largest step to the cone boundary that an iteration takes.
STEP_FRACTION = 0.99

#: Iterates beyond this size stop the kernel (status 2); infeasible problems diverge.
DIVERGENCE = 1e10

REFINE_PREDICTOR = False
REFINE_CORRECTOR = False


@njit(cache=True, inline="always", error_model="numpy")
def _max_step(x, dx, o):
    """Largest α (≤ 1e30) with ``x + α dx`` in the Lorentz cone at offset ``o``."""
    d0 = dx[o]
    dn = np.sqrt(dx[o + 1] ** 2 + dx[o + 2] ** 2 + dx[o + 3] ** 2)
    if d0 >= dn:
        return 1e30
    x0 = x[o]
    a = d0 * d0 - dn * dn
    b = 2.0 * (x0 * d0 - x[o + 1] * dx[o + 1] - x[o + 2] * dx[o + 2] - x[o + 3] * dx[o + 3])
    c = x0 * x0 - x[o + 1] ** 2 - x[o + 2] ** 2 - x[o + 3] ** 2
    if c <= 0.0:
        return 0.0
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        disc = 0.0
    den = -b + np.sqrt(disc)
    if den <= 0.0:
        return 1e30
    return 2.0 * c / den


@njit(cache=True, error_model="numpy")
def _cholesky(M, L):
    """Lower Cholesky factor ``L`` of ``M`` (SPD); False on a non-positive pivot."""
    n = M.shape[0]
    for a in range(n):
        s = M[a, a]
        for k in range(a):
            s -= L[a, k] * L[a, k]
        if not s > 1e-300:
            return False
        L[a, a] = np.sqrt(s)
        for r in range(a + 1, n):
            s = M[r, a]
            for k in range(a):
                s -= L[r, k] * L[a, k]
            L[r, a] = s / L[a, a]
    return True


@njit(cache=True, error_model="numpy")
def _cho_solve(L, rhs, out):
    """``out = (L Lᵀ)⁻¹ rhs``."""
    n = L.shape[0]
    for a in range(n):
        s = rhs[a]
        for k in range(a):
            s -= L[a, k] * out[k]
        out[a] = s / L[a, a]
    for a in range(n - 1, -1, -1):
        s = out[a]
        for k in range(a + 1, n):
            s -= L[k, a] * out[k]
        out[a] = s / L[a, a]


@njit(cache=True, inline="always", error_model="numpy")
def _b_minus_Av(A, b, v, out, nr, n):
    """``out = b - A v`` over the first ``nr`` rows and ``n`` columns."""
    for r in range(nr):
        s = b[r]
        for j in range(n):
            s -= A[r, j] * v[j]
        out[r] = s


@njit(cache=True, error_model="numpy")
def _newton(A, m, Wv, eta, rp, rd, rc, lam, dx, dy, dz, Lc, rhs, q, t1):
    r"""One Newton direction for the scaled complementarity right side ``rc``.

    ``W dz + W⁻¹ dx = λ \\ rc``, ``A dx = rp``, ``Aᵀdy + dz = rd``; ``Lc`` holds the
    Cholesky factor of ``A W² Aᵀ``. (A step of iterative refinement on ``A dx = rp`` was
    measured: same iterations and statuses on the benchmark's grasps, objectives within
    3e-10, 20 % more time; it was dropped.)
    """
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
    _b_minus_Av(A, rp, t1, rhs, nr, 4 * m)
    _cho_solve(Lc, rhs, dy)
    # dz = rd - Aᵀ dy ; dx = t1 + W² Aᵀ dy
    for j in range(4 * m):
        s = 0.0
        for r in range(nr):
            s += A[r, j] * dy[r]
        dz[j] = rd[j] - s
        q[j] = s
    for i in range(m):
        o = 4 * i
        e2 = eta[i] * eta[i]
        wa = Wv[o] * q[o] + Wv[o + 1] * q[o + 1] + Wv[o + 2] * q[o + 2] + Wv[o + 3] * q[o + 3]
        dx[o] = t1[o] + e2 * (2.0 * Wv[o] * wa - q[o])
        for j in range(1, 4):
            dx[o + j] = t1[o + j] + e2 * (2.0 * Wv[o + j] * wa + q[o + j])


class IpmSolution(NamedTuple):
    """What :func:`solve_batch` returns, per problem of the batch."""

    u: NDArray[np.float64]  #: (n, 4m) primal cone variables
    y: NDArray[np.float64]  #: (n, r) equality multipliers
    z: NDArray[np.float64]  #: (n, 4m) dual cone variables
    status: NDArray[np.int64]  #: (n,) :class:`IpmStatus` values
    iterations: NDArray[np.int64]  #: (n,) iterations taken


def solve_batch(
    A_all: NDArray[np.float64],
    b_all: NDArray[np.float64],
    c: NDArray[np.float64],
    tol: float,
    max_iter: int,
    chunks: int,
) -> IpmSolution:
    """Solve the batch (module docstring), in ``chunks`` parallel pieces.

    Args:
        A_all: (n, r, 4m) equality matrices (r ≤ 6 rows), C-contiguous.
        b_all: (n, r) right sides.
        c: (1, 4m) objective of every problem, or (n, 4m) one per problem.
        tol: Relative tolerance of residuals and gap.
        max_iter: Iteration limit.
        chunks: Number of pieces run on numba's threads (1: serial).

    Returns:
        :class:`IpmSolution`: ``u``, ``y``, ``z``, ``status`` and ``iterations``.
    """
    return IpmSolution(*_solve_batch(A_all, b_all, c, tol, max_iter, chunks))


@njit(cache=True, parallel=True, error_model="numpy")
def _solve_batch(A_all, b_all, c, tol, max_iter, chunks):
    """The compiled :func:`solve_batch`: ``(u, y, z, status, iterations)``."""
    n, nr, N = A_all.shape
    # np.empty, not np.zeros: in a parallel kernel np.zeros is itself a parallel loop that
    # wakes the thread pool; _solve_range writes every entry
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
def _gram(A, Q, sgn, m, nr):
    """``Q_i = A_i J A_iᵀ`` per cone, once per problem."""
    for i in range(m):
        o = 4 * i
        for r in range(nr):
            for s in range(r, nr):
                v = 0.0
                for j in range(4):
                    v += sgn[j] * A[r, o + j] * A[s, o + j]
                Q[i, r, s] = v
                Q[i, s, r] = v


@njit(cache=True, inline="always", error_model="numpy")
def _residuals(A, b, c, x, y, z, rp, rd):
    """``rp = b − A x``, ``rd = c − z − Aᵀy``; their max norms, the objectives and gap.

    Returns ``(‖rp‖∞, ‖rd‖∞, cᵀx, bᵀy, xᵀz, max |x|, |z|)``.
    """
    nr, N = A.shape
    pn = 0.0
    dobj = 0.0
    for r in range(nr):
        s = b[r]
        for j in range(N):
            s -= A[r, j] * x[j]
        rp[r] = s
        pn = max(pn, abs(s))
        dobj += b[r] * y[r]
    dn = 0.0
    gap = 0.0
    pobj = 0.0
    big = 0.0
    for j in range(N):
        s = c[j] - z[j]
        for r in range(nr):
            s -= A[r, j] * y[r]
        rd[j] = s
        dn = max(dn, abs(s))
        gap += x[j] * z[j]
        pobj += c[j] * x[j]
        big = max(big, abs(x[j]), abs(z[j]))
    return pn, dn, pobj, dobj, gap, big


@njit(cache=True, inline="always", error_model="numpy")
def _scaling(A, Q, x, z, m, Wv, eta, lam, M, aw):
    """NT scaling ``(w̄_i, η_i)`` per cone, ``λ = W z`` and ``M = A W² Aᵀ``.

    False if an iterate left its cone's interior.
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
        # a = A_i w̄ (W² = η² (2 w̄ w̄ᵀ − J))
        for r in range(nr):
            s = 0.0
            for j in range(4):
                s += A[r, o + j] * Wv[o + j]
            aw[r] = s
        e2 = e * e
        for r in range(nr):
            for s in range(nr):
                M[r, s] += e2 * (2.0 * aw[r] * aw[s] - Q[i, r, s])
    return True


@njit(cache=True, inline="always", error_model="numpy")
def _predictor_rhs(lam, rc, m):
    """``rc = −λ∘λ`` (the affine-scaling direction's right side)."""
    for i in range(m):
        o = 4 * i
        l0 = lam[o]
        rc[o] = -(l0 * l0 + lam[o + 1] ** 2 + lam[o + 2] ** 2 + lam[o + 3] ** 2)
        for j in range(1, 4):
            rc[o + j] = -2.0 * l0 * lam[o + j]


@njit(cache=True, inline="always", error_model="numpy")
def _corrector_rhs(Wv, eta, dxa, dza, rc, m, smu):
    """``rc += σμe − (W⁻¹dxa)∘(W dza)`` (Mehrotra's corrector, ``smu = σμ``)."""
    for i in range(m):
        o = 4 * i
        e = eta[i]
        w0 = Wv[o]
        wx = Wv[o + 1] * dxa[o + 1] + Wv[o + 2] * dxa[o + 2] + Wv[o + 3] * dxa[o + 3]
        wz = Wv[o + 1] * dza[o + 1] + Wv[o + 2] * dza[o + 2] + Wv[o + 3] * dza[o + 3]
        p0 = (w0 * dxa[o] - wx) / e
        s0 = e * (w0 * dza[o] + wz)
        fp = -dxa[o] + wx / (1.0 + w0)
        fs = dza[o] + wz / (1.0 + w0)
        pv1 = (dxa[o + 1] + fp * Wv[o + 1]) / e
        pv2 = (dxa[o + 2] + fp * Wv[o + 2]) / e
        pv3 = (dxa[o + 3] + fp * Wv[o + 3]) / e
        sv1 = e * (dza[o + 1] + fs * Wv[o + 1])
        sv2 = e * (dza[o + 2] + fs * Wv[o + 2])
        sv3 = e * (dza[o + 3] + fs * Wv[o + 3])
        rc[o] += smu - (p0 * s0 + pv1 * sv1 + pv2 * sv2 + pv3 * sv3)
        rc[o + 1] -= p0 * sv1 + s0 * pv1
        rc[o + 2] -= p0 * sv2 + s0 * pv2
        rc[o + 3] -= p0 * sv3 + s0 * pv3


@njit(cache=True, inline="always", error_model="numpy")
def _cone_step(x, dx, z, dz, m):
    """Largest step ≤ 1 keeping every cone of ``x`` and ``z`` (before the fraction)."""
    alpha = 1.0
    for i in range(m):
        alpha = min(alpha, _max_step(x, dx, 4 * i), _max_step(z, dz, 4 * i))
    return alpha


@njit(cache=True, error_model="numpy")
def _solve_one(A, b, c, cn, tol, max_iter, x, y, z, sc, sm, M, Q, Lc, eta):
    """One problem from the standard start into ``x, y, z``; ``(status, iterations)``.

    ``cn = max |c|``; scratch: ``sc`` (10, 4m), ``sm`` (4, r), ``M``, ``Lc`` (r, r),
    ``Q`` (m, r, r), ``eta`` (m,).
    """
    nr, N = A.shape
    m = N // 4
    rd, rc, lam, Wv, dx, dz, dxa, dza, q, t1 = sc
    rp, dy, aw, rhs = sm
    bn = 0.0
    for r in range(nr):
        bn = max(bn, abs(b[r]))
    _gram(A, Q, np.array([1.0, -1.0, -1.0, -1.0]), m, nr)
    for j in range(N):
        x[j] = 1.0 if j % 4 == 0 else 0.0
        z[j] = x[j]
    for r in range(nr):
        y[r] = 0.0
    it = 0
    while it < max_iter:
        pn, dn, pobj, dobj, gap, big = _residuals(A, b, c, x, y, z, rp, rd)
        if (
            pn <= tol * (1.0 + bn)
            and dn <= tol * (1.0 + cn)
            and abs(pobj - dobj) <= tol * (1.0 + abs(pobj))
            and gap <= tol * (1.0 + abs(pobj))
        ):
            return 1, it
        if not (big <= DIVERGENCE and pn == pn and dn == dn):  # diverged or NaN
            return 2, it
        if not _scaling(A, Q, x, z, m, Wv, eta, lam, M, aw):
            return 2, it
        _predictor_rhs(lam, rc, m)
        if not _cholesky(M, Lc):
            return 2, it
        _newton(A, m, Wv, eta, rp, rd, rc, lam, dxa, dy, dza, Lc, rhs, q, t1)
        alpha = _cone_step(x, dxa, z, dza, m)
        ga = 0.0
        for j in range(N):
            ga += (x[j] + alpha * dxa[j]) * (z[j] + alpha * dza[j])
        sigma = (max(ga, 0.0) / gap) ** 3
        _corrector_rhs(Wv, eta, dxa, dza, rc, m, sigma * (gap / m))
        _newton(A, m, Wv, eta, rp, rd, rc, lam, dx, dy, dz, Lc, rhs, q, t1)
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
    for g in range(g0, g1):
        cg = c[g] if c.shape[0] > 1 else c[0]
        cn = 0.0
        for j in range(N):
            cn = max(cn, abs(cg[j]))
        st, it = _solve_one(
            A_all[g], b_all[g], cg, cn, tol, max_iter, x, y, z, sc, sm, M, Q, Lc, eta
        )
        status[g] = st
        iters[g] = it
        for j in range(N):
            U[g, j] = x[j]
            Z[g, j] = z[j]
        for r in range(nr):
            Y[g, r] = y[r]
