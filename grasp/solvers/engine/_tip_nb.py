"""Compiled KKT Newton polish with tipping limits (numba), row by row.

The polish of :mod:`grasp.solvers.engine.tipping`: per grasp and load case the unknowns are
the six local wrench components ``v_i = (f_x, f_y, f_z, m_x, m_y, m_z)`` of every contact,
the equilibrium multiplier ``ν`` (6) and three multipliers ``κ_i = (κ_φ, κ_x, κ_y)`` per
contact, ``N = 9k + 6`` in all. The constraints of contact i (theory §4-5), each ``≤ 0``:

- ``φ = f_x² + f_y² + (m_z/e(f_z))² − μ² f_z²`` (the limit surface; no ``m_z`` term for a
  contact without torsion);
- ``s_x m_x/b − f_z`` and ``s_y m_y/b − a(f_z) f_z/b`` (a hemicylinder's tipping limits
  ``|m_x| ≤ b f_z``, ``|m_y| ≤ a(f_z) f_z``, ``a = c f^γ``, on the side ``s = ±1`` where
  they are active).

Arm forms: 0 the power law ``e = C f^γ`` (parameters ``(C, γ, ·)``; point contacts and fixed
patches are ``γ = 0``), 1 the Hertz rectangle ``e = b · ratio(a(f)/b)`` (parameters
``(c, γ, b)``), evaluated with the 96-point Gauss rule of
:func:`grasp.contact.patch.rectangle_torsion_arm` and its exact derivatives, 2 the
rectangle under uniform pressure, whose arm is the mean radius
``r̄ = [d + (a²/2b) ln((b+d)/a) + (b²/2a) ln((a+d)/b)]/3``, ``d = √(a² + b²)``
(:func:`grasp.contact.patch.rectangle_mean_radius_uniform`), with
``dr̄/da = [d/(2a) + (a/b) ln((b+d)/a) − (b²/2a²) ln((a+d)/b)]/3`` and
``d²r̄/da² = [ln((b+d)/a)/b − d/a² + (b²/a³) ln((a+d)/b)]/3``.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from grasp.solvers.engine._kkt_nb import copy_row, hessian_row, newton_update, penalised_definite


@njit(cache=True, error_model="numpy")
def arm(form, p0, p1, p2, f, nodes, weights):
    """``(e, de/df, d²e/df²)`` [m, m/N, m/N²] of one contact at ``f > 0`` (module docstring)."""
    if form == 0:
        e = p0 * f**p1
        return e, p1 * e / f, p1 * (p1 - 1.0) * e / (f * f)
    a = p0 * f**p1
    b = p2
    a_f = p1 * a / f
    a_ff = p1 * (p1 - 1.0) * a / (f * f)
    if form == 2:  # uniform pressure: the mean radius r̄(a, b) in closed form
        d = np.sqrt(a * a + b * b)
        l1 = np.log((b + d) / a)
        l2 = np.log((a + d) / b)
        e = (d + a * a / (2.0 * b) * l1 + b * b / (2.0 * a) * l2) / 3.0
        e_a = (d / (2.0 * a) + a / b * l1 - b * b / (2.0 * a * a) * l2) / 3.0
        e_aa = (l1 / b - d / (a * a) + b * b / (a * a * a) * l2) / 3.0
        return e, e_a * a_f, e_aa * a_f * a_f + e_a * a_ff
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    for j in range(nodes.shape[0]):
        tj = nodes[j]
        wj = weights[j]
        x = a * tj
        d = np.sqrt(x * x + b * b)
        lg = np.log((b + d) / x)
        s0 += wj * (b * d + x * x * lg)
        s1 += wj * tj * (2.0 * x * lg)
        s2 += wj * tj * tj * (2.0 * lg - 2.0 * b / d)
    norm = b * np.pi / 2.0
    return s0 / norm, s1 / norm * a_f, s2 / norm * a_f * a_f + s1 / norm * a_ff


@njit(cache=True, parallel=True, error_model="numpy")
def arm_table(form, par, Fz, nodes, weights, chunks):
    """``(e, de/df)`` of every contact at forces ``Fz`` (B, k) > 0 (sweeps' frozen arms).

    The rows are cut into ``chunks`` pieces run on numba's threads (1: serial).
    """
    B, k = Fz.shape
    E = np.empty((B, k))
    E1 = np.empty((B, k))
    chunks = max(1, min(chunks, B))
    if chunks == 1:  # serial: the thread pool is not woken (grasp.solvers.engine.threads)
        _arm_range(form, par, Fz, nodes, weights, E, E1, 0, B)
        return E, E1
    for ch in prange(chunks):
        b0, b1 = (B * ch) // chunks, (B * (ch + 1)) // chunks
        _arm_range(form, par, Fz, nodes, weights, E, E1, b0, b1)
    return E, E1


@njit(cache=True, error_model="numpy")
def _arm_range(form, par, Fz, nodes, weights, E, E1, b0, b1):
    """Rows ``b0 ≤ b < b1`` of :func:`arm_table`."""
    k = Fz.shape[1]
    for b in range(b0, b1):
        for i in range(k):
            e, e1, _ = arm(form[i], par[i, 0], par[i, 1], par[i, 2], Fz[b, i], nodes, weights)
            E[b, i] = e
            E1[b, i] = e1


@njit(cache=True, error_model="numpy")
def _assemble(x, Gc, w, mu, form, par, tor, tip, fix, tgt, act, sgn, k, nodes, weights, F, J, grad):
    """Residual F and Jacobian J of one row; ``grad`` (k, 3, 6) the constraint gradients.

    ``fix`` (k, 6): components held at ``tgt`` (6k) (released contacts, components a contact
    does not transmit, and free components the others make redundant).
    """
    N = x.shape[0]
    o_nu = 6 * k
    o_k = 6 * k + 6
    for a in range(N):
        F[a] = 0.0
        for b in range(N):
            J[a, b] = 0.0
    for r in range(6):
        F[o_nu + r] = w[r]
    for i in range(k):
        base = 6 * i
        for r in range(6):
            for c in range(6):
                F[o_nu + r] += Gc[i, r, c] * x[base + c]
                J[o_nu + r, base + c] = Gc[i, r, c]
        fx, fy, fz, mx, my, mz = (
            x[base],
            x[base + 1],
            x[base + 2],
            x[base + 3],
            x[base + 4],
            x[base + 5],
        )
        f = max(fz, 1e-12)
        m2 = mu[i] * mu[i]
        for j in range(3):
            for c in range(6):
                grad[i, j, c] = 0.0
        phi0 = 0.0
        phi1 = 0.0
        phi2 = 0.0
        h22 = 0.0
        h25 = 0.0
        h55 = 0.0
        grad[i, 0, 0] = 2.0 * fx
        grad[i, 0, 1] = 2.0 * fy
        grad[i, 0, 2] = -2.0 * m2 * fz
        phi0 = fx * fx + fy * fy - m2 * fz * fz
        h22 = -2.0 * m2
        if tor[i]:
            e, e1, e2 = arm(form[i], par[i, 0], par[i, 1], par[i, 2], f, nodes, weights)
            Ei = 1.0 / (e * e)
            E1 = -2.0 * e1 / (e * e * e)
            E2 = 6.0 * e1 * e1 / (e * e * e * e) - 2.0 * e2 / (e * e * e)
            phi0 += mz * mz * Ei
            grad[i, 0, 2] += mz * mz * E1
            grad[i, 0, 5] = 2.0 * mz * Ei
            h22 += mz * mz * E2
            h25 = 2.0 * mz * E1
            h55 = 2.0 * Ei
        hy = 0.0
        if tip[i]:
            cb = par[i, 0] / par[i, 2]
            g = par[i, 1]
            phi1 = sgn[i, 0] * mx / par[i, 2] - fz
            grad[i, 1, 2] = -1.0
            grad[i, 1, 3] = sgn[i, 0] / par[i, 2]
            phi2 = sgn[i, 1] * my / par[i, 2] - cb * f ** (1.0 + g)
            grad[i, 2, 2] = -cb * (1.0 + g) * f**g
            grad[i, 2, 4] = sgn[i, 1] / par[i, 2]
            hy = -cb * (1.0 + g) * g * f ** (g - 1.0)
        for c in range(6):
            row = base + c
            if fix[i, c]:
                F[row] = x[row] - tgt[row]
                J[row, row] = 1.0
                continue
            s = 1.0 if c == 2 else 0.0
            for r in range(6):
                s += Gc[i, r, c] * x[o_nu + r]
                J[row, o_nu + r] = Gc[i, r, c]
            for j in range(3):
                s += x[o_k + 3 * i + j] * grad[i, j, c]
                J[row, o_k + 3 * i + j] = grad[i, j, c]
            F[row] = s
        k0 = x[o_k + 3 * i]
        ky = x[o_k + 3 * i + 2]
        if not fix[i, 0]:
            J[base, base] += 2.0 * k0
        if not fix[i, 1]:
            J[base + 1, base + 1] += 2.0 * k0
        if not fix[i, 2]:
            J[base + 2, base + 2] += k0 * h22 + ky * hy
            if tor[i] and not fix[i, 5]:
                J[base + 2, base + 5] += k0 * h25
        if tor[i] and not fix[i, 5]:
            J[base + 5, base + 5] += k0 * h55
            if not fix[i, 2]:
                J[base + 5, base + 2] += k0 * h25
        for j in range(3):
            row = o_k + 3 * i + j
            if act[i, j]:
                F[row] = phi0 if j == 0 else (phi1 if j == 1 else phi2)
                for c in range(6):
                    J[row, base + c] = grad[i, j, c]
            else:
                F[row] = x[row]
                J[row, row] = 1.0


@njit(cache=True, parallel=True, error_model="numpy")
def newton_rows(
    X, Gc, W, mu, form, par, tor, tip, FIX, TGT, ACT, SGN, k, nodes, weights, steps, tol, chunks
):
    """Newton on every row of ``X`` (B, N) in place; the final max |F| per row.

    Rows stop when ``max |F| ≤ tol``; a singular Jacobian leaves NaN in the row.
    """
    B = X.shape[0]
    res = np.empty(B)
    chunks = max(1, min(chunks, B))
    if chunks == 1:  # serial: the thread pool is not woken (grasp.solvers.engine.threads)
        _newton_range(
            X, Gc, W, mu, form, par, tor, tip, FIX, TGT, ACT, SGN, k, nodes, weights, steps, tol,
            res, 0, B,
        )  # fmt: skip
        return res
    for ch in prange(chunks):
        _newton_range(
            X, Gc, W, mu, form, par, tor, tip, FIX, TGT, ACT, SGN, k, nodes, weights, steps, tol,
            res, (B * ch) // chunks, (B * (ch + 1)) // chunks,
        )  # fmt: skip
    return res


@njit(cache=True, error_model="numpy")
def _newton_range(
    X, Gc, W, mu, form, par, tor, tip, FIX, TGT, ACT, SGN, k, nodes, weights, steps, tol, res,
    b0, b1,
):  # fmt: skip
    """Rows ``b0 ≤ b < b1`` of :func:`newton_rows` (scratch made once)."""
    N = X.shape[1]
    F = np.empty(N)
    J = np.empty((N, N))
    dx = np.empty(N)
    nz = np.empty(N, dtype=np.int64)
    grad = np.empty((k, 3, 6))
    for b in range(b0, b1):
        x = X[b]
        fmax = np.inf
        for step in range(steps + 1):
            _assemble(
                x, Gc[b], W[b], mu, form, par, tor, tip, FIX[b], TGT[b], ACT[b], SGN[b], k,
                nodes, weights, F, J, grad,
            )  # fmt: skip
            fmax, done = newton_update(F, J, x, dx, nz, tol, step == steps)
            if done:
                break
        res[b] = fmax


@njit(cache=True, parallel=True, error_model="numpy")
def second_order_rows(
    X, Gc, mu, form, par, tor, tip, FIX, ACT, SGN, k, nodes, weights, penalty, chunks
):
    """``H/max|H| + ρ AᵀA ≻ 0`` on the wrench unknowns per row (a strict local minimum).

    ``H`` the Hessian of the Lagrangian, ``A`` the rows of the equilibrium, the fixed
    components and the active limits, each scaled to unit size; positive definiteness by a
    Cholesky factorisation with a relative diagonal shift of ``ROUNDING`` (as
    :func:`grasp.solvers.engine._kkt_nb.second_order_rows`).
    """
    B = X.shape[0]
    out = np.empty(B, dtype=np.bool_)  # (not np.zeros: a parallel loop; every row is set)
    chunks = max(1, min(chunks, B))
    if chunks == 1:  # serial: the thread pool is not woken
        _second_order_range(
            X, Gc, mu, form, par, tor, tip, FIX, ACT, SGN, k, nodes, weights, penalty, out, 0, B
        )
        return out
    for ch in prange(chunks):
        _second_order_range(
            X, Gc, mu, form, par, tor, tip, FIX, ACT, SGN, k, nodes, weights, penalty, out,
            (B * ch) // chunks, (B * (ch + 1)) // chunks,
        )  # fmt: skip
    return out


@njit(cache=True, error_model="numpy")
def _second_order_range(
    X, Gc, mu, form, par, tor, tip, FIX, ACT, SGN, k, nodes, weights, penalty, out, b0, b1
):
    """Rows ``b0 ≤ b < b1`` of :func:`second_order_rows` (scratch made once)."""
    N = X.shape[1]
    n6 = 6 * k
    F = np.empty(N)
    J = np.empty((N, N))
    w0 = np.zeros(6)
    A = np.empty((6 + 9 * k, n6))
    M = np.empty((n6, n6))
    L = np.zeros((n6, n6))
    grad = np.empty((k, 3, 6))
    for b in range(b0, b1):
        fix = FIX[b]
        act = ACT[b]
        _assemble(
            X[b], Gc[b], w0, mu, form, par, tor, tip, fix, X[b], act, SGN[b], k, nodes,
            weights, F, J, grad,
        )  # fmt: skip
        nrow = 0
        for r in range(6):
            nrow = copy_row(A, nrow, J, n6 + r, n6)
        hmax = 0.0
        for i in range(k):
            for a in range(6):
                nrow, hmax = hessian_row(M, A, nrow, J, 6 * i + a, n6, fix[i, a], hmax)
            for j in range(3):
                if act[i, j]:
                    nrow = copy_row(A, nrow, J, n6 + 6 + 3 * i + j, n6)
        # M's stationarity rows hold G_iᵀ and ∇g_i in the ν and κ columns; only the
        # wrench block (the Hessian of the Lagrangian) is kept
        out[b] = penalised_definite(M, A, nrow, n6, hmax, penalty, L)
