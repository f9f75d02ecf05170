"""The compiled KKT Newton polish of the batched engine (numba), row by row: one kernel.

The polish of :mod:`grasp.solvers.engine.kkt` for every contact kind the engine takes. Per
grasp and load case the unknowns are the six local wrench components
``v_i = (f_x, f_y, f_z, m_x, m_y, m_z)`` of every contact, the equilibrium multiplier ``ν``
(6) and :data:`~grasp.solvers.engine.slots.LIMITS` multipliers per contact,
``κ_i = (κ_φ, κ_x, κ_y, κ_1 … κ_8)``, ``N = 17k + 6`` in all. The constraints of
contact i (theory §4-5), each ``≤ 0``:

- ``φ = f_x² + f_y² + (m_z/e(f_z))² − μ² f_z²`` (the limit surface; no ``m_z`` term for a
  contact without torsion);
- ``s_x m_x/b − f_z`` and ``s_y m_y/b − a(f_z) f_z/b`` (a hemicylinder's tipping limits
  ``|m_x| ≤ b f_z``, ``|m_y| ≤ a(f_z) f_z``, ``a = c f^γ``, on the side ``s = ±1`` where
  they are active);
- the eight coupling rows of the rectangle's contact wrench cone over ``b``,
  ``[s1 b f_x + s2 a f_y − μ (a + b) f_z + σ (s1 μ m_x + s2 μ m_y + m_z)]/b`` at
  ``a = a(f_z)``, one per sign ``(s1, s2, σ)`` of
  :data:`grasp.contact.patch.COUPLING_SIGNS` (:func:`grasp.contact.patch.rectangle_coupling_rows`:
  torsion against tipping; linear in the wrench but for ``a(f_z)``).

A point contact, a fixed ellipsoidal patch and a power-law disk are the case without
tipping rows: ``m_x, m_y`` are held at zero and every ``κ`` but ``κ_φ`` is zero (and a point
contact's ``m_z`` is held at zero).

Arm forms (compiled in :mod:`grasp.solvers.engine._arm_nb`): 0 the power law
``e = C f^γ`` (parameters ``(C, γ, ·)``; point contacts and fixed
patches are ``γ = 0``), 1 the Hertz rectangle ``e = b · ratio(a(f)/b)`` (parameters
``(c, γ, b)``), evaluated with the 96-point Gauss rule of
:func:`grasp.contact.patch.rectangle_torsion_arm` and its exact derivatives, 2 the
rectangle under uniform pressure, whose arm is the mean radius
``r̄ = [d + (a²/2b) ln((b+d)/a) + (b²/2a) ln((a+d)/b)]/3``, ``d = √(a² + b²)``
(:func:`grasp.contact.patch.rectangle_mean_radius_uniform`), with
``dr̄/da = [d/(2a) + (a/b) ln((b+d)/a) − (b²/2a²) ln((a+d)/b)]/3`` and
``d²r̄/da² = [ln((b+d)/a)/b − d/a² + (b²/a³) ln((a+d)/b)]/3``.

**Only the unknowns that move are solved for.** A held component's row is ``v_c = target``
and an inactive limit's is ``κ = 0``: identity rows, which a row satisfies once its held
unknowns are set (:func:`newton_rows` does that first), and which the Newton steps then
keep. The residual and Jacobian are assembled, and each step solved by Gaussian
elimination with partial pivoting, in the others only, the *live* unknowns (free
components, ``ν``, active multipliers; :func:`live_positions`); for the benchmark's
4-contact power-law rows that is at most ``4·4 + 6 + 4 = 26`` of the ``N = 42`` unknowns,
the size of the power-law kernel this one replaced. The second-order test works on the
same live system. Measured (CPU time of the polish of the benchmark's 1000 power-law rows,
one thread, best of 40, three alternating runs): 13.6-15.0 ms with the live system,
20.8-22.6 ms with the whole one (the same numbers either way).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from grasp.solvers.engine._arm_nb import arm
from grasp.solvers.engine._ipm import _cholesky
from grasp.solvers.engine.slots import COUPLING, LIMITS


@njit(cache=True, inline="always", error_model="numpy")
def _add(J, pos, r, c, v):
    """``J[r, c] += v`` in the system of ``pos`` (nothing where row or column is left out)."""
    pr = pos[r]
    pc = pos[c]
    if pr >= 0 and pc >= 0:
        J[pr, pc] += v


@njit(cache=True, inline="always", error_model="numpy")
def _coupling(grad, v, f, mu, cb, g, b, kap):
    """One contact's coupling rows over ``b`` into ``grad[COUPLING:]`` (values last).

    ``v`` its wrench, ``f`` its clipped normal force, ``a/b = cb f^g`` (``a' = γ a/f``,
    ``a'' = γ(γ−1) a/f²``), ``kap`` its multipliers. Returns the rows' second derivatives
    weighted by their multipliers, ``(∂²/∂f_z², ∂²/∂f_z∂f_y)``.
    """
    fx, fy, fz, mx, my, mz = v[0], v[1], v[2], v[3], v[4], v[5]
    ab = cb * f**g
    a1 = g * ab / f
    a2 = g * (g - 1.0) * ab / (f * f)
    hzz = 0.0
    hzy = 0.0
    for q in range(8):  # the signs of grasp.contact.patch.COUPLING_SIGNS
        s1 = 1.0 if (q % 4) < 2 else -1.0
        s2 = 1.0 if q % 2 == 0 else -1.0
        sg = -1.0 if q < 4 else 1.0
        j = COUPLING + q
        moment = sg * (s1 * mu * mx + s2 * mu * my + mz) / b
        grad[j, 6] = s1 * fx + s2 * ab * fy - mu * (ab + 1.0) * fz + moment
        grad[j, 0] = s1
        grad[j, 1] = s2 * ab
        grad[j, 2] = s2 * a1 * fy - mu * (a1 * fz + ab + 1.0)
        grad[j, 3] = sg * s1 * mu / b
        grad[j, 4] = sg * s2 * mu / b
        grad[j, 5] = sg / b
        hzz += kap[j] * (s2 * a2 * fy - mu * (a2 * fz + 2.0 * a1))
        hzy += kap[j] * s2 * a1
    return hzz, hzy


@njit(cache=True, error_model="numpy")
def assemble(
    x, Gc, w, mu, form, par, tor, tip, fix, tgt, act, sgn, k, nodes, weights, fmin, pos, F, J,
    grad,
):  # fmt: skip
    """Residual F and Jacobian J of one row, in the unknowns ``pos`` keeps.

    ``fix`` (k, 6): components held at ``tgt`` (6k) (released contacts, components a
    contact does not transmit, and free components the others make redundant); ``act``
    (k, ``LIMITS``): the active limits; ``fmin``: the smallest normal force at which an
    arm is evaluated [N]; ``grad`` (k, ``LIMITS``, 7): scratch for the constraint
    gradients (and, last, their values).
    ``pos`` (N): each unknown's index in the system, −1 to leave it out: the live system of
    :func:`live_positions`, or ``arange(N)`` for the whole one (a held component's row
    then ``v_c − target = 0``, an inactive limit's ``κ = 0``). The leading ``n`` entries of
    ``F`` and ``n`` × ``n`` block of ``J`` are written, ``n`` the unknowns kept (returned);
    ``ν`` must be kept, in one block (as both give).
    """
    N = x.shape[0]
    n = 0
    for a in range(N):
        if pos[a] >= 0:
            n += 1
    for a in range(n):
        F[a] = 0.0
        for b in range(n):
            J[a, b] = 0.0
    o_nu = 6 * k
    o_k = 6 * k + 6
    pn = pos[o_nu]  # ν is always kept, in one block
    for r in range(6):
        F[pn + r] = w[r]
    for i in range(k):
        base = 6 * i
        for c in range(6):
            xc = x[base + c]
            pc = pos[base + c]
            if pc >= 0:
                for r in range(6):
                    F[pn + r] += Gc[i, r, c] * xc
                    J[pn + r, pc] = Gc[i, r, c]
            elif xc != 0.0:  # a held component's share of equilibrium (zero ones add nothing)
                for r in range(6):
                    F[pn + r] += Gc[i, r, c] * xc
        fx, fy, fz, mx, my, mz = (
            x[base],
            x[base + 1],
            x[base + 2],
            x[base + 3],
            x[base + 4],
            x[base + 5],
        )
        f = max(fz, fmin)
        m2 = mu[i] * mu[i]
        # limits of this contact (without tipping rows, every κ but κ_φ is zero)
        nj = LIMITS if tip[i] else 1
        for j in range(nj):
            for c in range(7):
                grad[i, j, c] = 0.0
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
        grad[i, 0, 6] = phi0
        hy = 0.0
        hzz = 0.0  # the coupling rows' second derivatives, weighted by their multipliers
        hzy = 0.0
        if tip[i]:
            cb = par[i, 0] / par[i, 2]
            g = par[i, 1]
            bb = par[i, 2]
            grad[i, 1, 6] = sgn[i, 0] * mx / bb - fz
            grad[i, 1, 2] = -1.0
            grad[i, 1, 3] = sgn[i, 0] / bb
            grad[i, 2, 6] = sgn[i, 1] * my / bb - cb * f ** (1.0 + g)
            grad[i, 2, 2] = -cb * (1.0 + g) * f**g
            grad[i, 2, 4] = sgn[i, 1] / bb
            hy = -cb * (1.0 + g) * g * f ** (g - 1.0)
            hzz, hzy = _coupling(grad[i], x[base : base + 6], f, mu[i], cb, g, bb,
                                 x[o_k + LIMITS * i : o_k + LIMITS * (i + 1)])  # fmt: skip
        for c in range(6):
            row = base + c
            if pos[row] < 0:
                continue
            if fix[i, c]:
                F[pos[row]] = x[row] - tgt[row]
                J[pos[row], pos[row]] = 1.0
                continue
            pr = pos[row]
            s = 1.0 if c == 2 else 0.0
            for r in range(6):
                s += Gc[i, r, c] * x[o_nu + r]
                J[pr, pn + r] = Gc[i, r, c]
            for j in range(nj):
                s += x[o_k + LIMITS * i + j] * grad[i, j, c]
                pk = pos[o_k + LIMITS * i + j]
                if pk >= 0:
                    J[pr, pk] = grad[i, j, c]
            F[pr] = s
        k0 = x[o_k + LIMITS * i]
        ky = x[o_k + LIMITS * i + 2]
        if not fix[i, 0]:
            _add(J, pos, base, base, 2.0 * k0)
        if not fix[i, 1]:
            _add(J, pos, base + 1, base + 1, 2.0 * k0)
            if hzy != 0.0 and not fix[i, 2]:
                _add(J, pos, base + 1, base + 2, hzy)
                _add(J, pos, base + 2, base + 1, hzy)
        if not fix[i, 2]:
            _add(J, pos, base + 2, base + 2, k0 * h22 + ky * hy + hzz)
            if tor[i] and not fix[i, 5]:
                _add(J, pos, base + 2, base + 5, k0 * h25)
        if tor[i] and not fix[i, 5]:
            _add(J, pos, base + 5, base + 5, k0 * h55)
            if not fix[i, 2]:
                _add(J, pos, base + 5, base + 2, k0 * h25)
        for j in range(LIMITS):
            row = o_k + LIMITS * i + j
            if pos[row] < 0:
                continue
            if act[i, j]:
                F[pos[row]] = grad[i, j, 6]
                for c in range(6):
                    _add(J, pos, row, base + c, grad[i, j, c])
            else:
                F[pos[row]] = x[row]
                J[pos[row], pos[row]] = 1.0
    return n


@njit(cache=True, error_model="numpy")
def live_positions(fix, act, k, pos):
    """Each unknown's index in the live system (module docstring), −1 if held; their number.

    Free components first (contact by contact), then ``ν``, then the active multipliers.
    """
    n = 0
    for i in range(k):
        for c in range(6):
            if fix[i, c]:
                pos[6 * i + c] = -1
            else:
                pos[6 * i + c] = n
                n += 1
    for r in range(6):
        pos[6 * k + r] = n
        n += 1
    for i in range(k):
        for j in range(LIMITS):
            if act[i, j]:
                pos[6 * k + 6 + LIMITS * i + j] = n
                n += 1
            else:
                pos[6 * k + 6 + LIMITS * i + j] = -1
    return n


@njit(cache=True, error_model="numpy")
def held_components(Gc, keep, act, tol, FIX, FROZEN):
    """The held components ``FIX`` (B, k, 6) of every row and which are redundant ``FROZEN``.

    Not kept (``keep`` False: not transmitted, or a released contact), or *redundant*: a
    free component (no active limit involves it) whose unit column of ``G`` has a part
    below ``tol`` outside the span of the earlier free columns (Gram-Schmidt, contact by
    contact, component by component; :func:`grasp.solvers.engine.kkt._fixed_set`). In numpy
    (a loop over the 6k components of array operations) it took 4.5 ms of a 20 ms polish
    of 1000 power-law rows; compiled, 0.06 ms.
    """
    B, k = keep.shape[0], keep.shape[1]
    basis = np.zeros((6, 6))
    g = np.empty(6)
    for b in range(B):
        nb = 0
        for i in range(k):
            coupled = False  # a coupling row involves every component
            for j in range(COUPLING, LIMITS):
                coupled = coupled or act[b, i, j]
            a0 = act[b, i, 0] or coupled
            any_act = a0 or act[b, i, 1] or act[b, i, 2]
            for c in range(6):
                free = keep[b, i, c]
                if c == 2:
                    free = free and not any_act
                elif c == 3:
                    free = free and not (act[b, i, 1] or coupled)
                elif c == 4:
                    free = free and not (act[b, i, 2] or coupled)
                else:
                    free = free and not a0
                frozen = False
                if free:
                    s = 0.0
                    for r in range(6):
                        s += Gc[b, i, r, c] * Gc[b, i, r, c]
                    s = max(np.sqrt(s), 1e-300)
                    for r in range(6):
                        g[r] = Gc[b, i, r, c] / s
                    for j in range(nb):
                        p = 0.0
                        for r in range(6):
                            p += basis[j, r] * g[r]
                        for r in range(6):
                            g[r] -= p * basis[j, r]
                    nr = 0.0
                    for r in range(6):
                        nr += g[r] * g[r]
                    nr = np.sqrt(nr)
                    if nr > tol and nb < 6:
                        for r in range(6):
                            basis[nb, r] = g[r] / nr
                        nb += 1
                    else:
                        frozen = True
                FROZEN[b, i, c] = frozen
                FIX[b, i, c] = frozen or not keep[b, i, c]


@njit(cache=True, error_model="numpy")
def _gauss(J, rhs, out, nz, n):
    """Solve ``J out = rhs`` on the leading ``n`` × ``n`` block, partial pivoting.

    ``J`` and ``rhs`` are overwritten. A pivot row updates the rows below only in its
    non-zero columns (``nz``: scratch of n ints), and only rows with a non-zero in the pivot
    column: the KKT matrices are mostly zeros (a contact's rows touch its own unknowns and
    ``ν``); 14 % faster than the dense loops on the benchmark's rows, the same numbers.
    """
    for col in range(n):
        p = col
        best = abs(J[col, col])
        for r in range(col + 1, n):
            if abs(J[r, col]) > best:
                best = abs(J[r, col])
                p = r
        if not best > 1e-300:
            return False
        if p != col:
            for c in range(col, n):
                J[col, c], J[p, c] = J[p, c], J[col, c]
            rhs[col], rhs[p] = rhs[p], rhs[col]
        piv = J[col, col]
        cnt = 0
        for c in range(col + 1, n):
            if J[col, c] != 0.0:
                nz[cnt] = c
                cnt += 1
        for r in range(col + 1, n):
            if J[r, col] != 0.0:
                fac = J[r, col] / piv
                for t in range(cnt):
                    c = nz[t]
                    J[r, c] -= fac * J[col, c]
                rhs[r] -= fac * rhs[col]
    for r in range(n - 1, -1, -1):
        s = rhs[r]
        for c in range(r + 1, n):
            s -= J[r, c] * out[c]
        out[r] = s / J[r, r]
    return True


@njit(cache=True, parallel=True, error_model="numpy")
def newton_rows(
    X, Gc, W, mu, form, par, tor, tip, FIX, TGT, ACT, SGN, k, nodes, weights, fmin, steps, tol,
    chunks,
):  # fmt: skip
    """Newton on every row of ``X`` (B, N) in place; the final max |F| per row.

    Rows stop when ``max |F| ≤ tol``; a singular Jacobian (or a NaN residual) leaves NaN in
    the row and ``inf`` as its residual. The rows are cut into ``chunks`` pieces run on
    numba's threads.
    """
    B = X.shape[0]
    res = np.empty(B)
    chunks = max(1, min(chunks, B))
    if chunks == 1:  # serial: the thread pool is not woken (grasp.solvers.engine.threads)
        _newton_range(
            X, Gc, W, mu, form, par, tor, tip, FIX, TGT, ACT, SGN, k, nodes, weights, fmin, steps,
            tol, res, 0, B,
        )  # fmt: skip
        return res
    for ch in prange(chunks):
        _newton_range(
            X, Gc, W, mu, form, par, tor, tip, FIX, TGT, ACT, SGN, k, nodes, weights, fmin, steps,
            tol, res, (B * ch) // chunks, (B * (ch + 1)) // chunks,
        )  # fmt: skip
    return res


@njit(cache=True, error_model="numpy")
def _newton_range(
    X, Gc, W, mu, form, par, tor, tip, FIX, TGT, ACT, SGN, k, nodes, weights, fmin, steps, tol,
    res, b0, b1,
):  # fmt: skip
    """Rows ``b0 ≤ b < b1`` of :func:`newton_rows` (scratch made once)."""
    N = X.shape[1]
    F = np.empty(N)
    J = np.empty((N, N))
    dx = np.empty(N)
    nz = np.empty(N, dtype=np.int64)
    pos = np.empty(N, dtype=np.int64)
    grad = np.empty((k, LIMITS, 7))
    for b in range(b0, b1):
        x = X[b]
        fix = FIX[b]
        act = ACT[b]
        n = live_positions(fix, act, k, pos)
        # the held unknowns' rows are identities: they take their values at once
        for i in range(k):
            for c in range(6):
                if fix[i, c]:
                    x[6 * i + c] = TGT[b, 6 * i + c]
            for j in range(LIMITS):
                if not act[i, j]:
                    x[6 * k + 6 + LIMITS * i + j] = 0.0
        fmax = np.inf
        for step in range(steps + 1):
            assemble(
                x, Gc[b], W[b], mu, form, par, tor, tip, fix, TGT[b], act, SGN[b], k,
                nodes, weights, fmin, pos, F, J, grad,
            )  # fmt: skip
            fmax = 0.0
            finite = True
            for a in range(n):
                finite = finite and F[a] == F[a]
                fmax = max(fmax, abs(F[a]))
            if not finite:
                fmax = np.inf
                break
            if fmax <= tol or step == steps:
                break
            for a in range(n):
                F[a] = -F[a]
            if not _gauss(J, F, dx, nz, n):
                for a in range(N):
                    x[a] = np.nan
                fmax = np.inf
                break
            for a in range(N):
                if pos[a] >= 0:
                    x[a] += dx[pos[a]]
        res[b] = fmax


@njit(cache=True, parallel=True, error_model="numpy")
def second_order_rows(
    X, Gc, mu, form, par, tor, tip, FIX, ACT, SGN, k, nodes, weights, fmin, penalty, rounding,
    chunks,
):  # fmt: skip
    """``H/max|H| + ρ AᵀA ≻ 0`` on the free wrench components per row (a strict minimum).

    ``H`` the Hessian of the Lagrangian in the free components (the held ones do not move),
    ``A`` the rows of the equilibrium and the active limits in those components, each
    scaled to unit size (:func:`penalised_definite`).
    """
    B = X.shape[0]
    out = np.empty(B, dtype=np.bool_)  # (not np.zeros: a parallel loop; every row is set)
    chunks = max(1, min(chunks, B))
    if chunks == 1:  # serial: the thread pool is not woken
        _second_order_range(
            X, Gc, mu, form, par, tor, tip, FIX, ACT, SGN, k, nodes, weights, fmin, penalty,
            rounding, out, 0, B,
        )  # fmt: skip
        return out
    for ch in prange(chunks):
        _second_order_range(
            X, Gc, mu, form, par, tor, tip, FIX, ACT, SGN, k, nodes, weights, fmin, penalty,
            rounding, out, (B * ch) // chunks, (B * (ch + 1)) // chunks,
        )  # fmt: skip
    return out


@njit(cache=True, error_model="numpy")
def _second_order_range(
    X, Gc, mu, form, par, tor, tip, FIX, ACT, SGN, k, nodes, weights, fmin, penalty, rounding,
    out, b0, b1,
):  # fmt: skip
    """Rows ``b0 ≤ b < b1`` of :func:`second_order_rows` (scratch made once).

    The live system's leading block (the free components) is the Hessian of the
    Lagrangian; its rows of ``ν`` and of the active multipliers hold the constraints'
    gradients in those components.
    """
    N = X.shape[1]
    n6 = 6 * k
    F = np.empty(N)
    J = np.empty((N, N))
    w0 = np.zeros(6)
    A = np.empty((6 + LIMITS * k, n6))
    M = np.empty((n6, n6))
    L = np.zeros((n6, n6))
    pos = np.empty(N, dtype=np.int64)
    grad = np.empty((k, LIMITS, 7))
    for b in range(b0, b1):
        fix = FIX[b]
        act = ACT[b]
        n = live_positions(fix, act, k, pos)
        assemble(
            X[b], Gc[b], w0, mu, form, par, tor, tip, fix, X[b], act, SGN[b], k, nodes,
            weights, fmin, pos, F, J, grad,
        )  # fmt: skip
        nf = n - 6
        for i in range(k):
            for j in range(LIMITS):
                if act[i, j]:
                    nf -= 1
        hmax = 0.0
        for a in range(nf):
            for c in range(nf):
                M[a, c] = J[a, c]
                hmax = max(hmax, abs(J[a, c]))
        nrow = n - nf
        for r in range(nrow):
            for c in range(nf):
                A[r, c] = J[nf + r, c]
        out[b] = penalised_definite(M, A, nrow, nf, hmax, penalty, rounding, L)


@njit(cache=True, error_model="numpy")
def penalised_definite(M, A, nrow, n, hmax, penalty, rounding, L):
    """Whether ``M/‖M‖ + penalty·AᵀA`` (leading ``n`` × ``n``) is positive definite.

    ``M`` (overwritten): the Hessian of the Lagrangian in the free wrench components;
    ``hmax``: its largest entry (its scale); ``A``'s first ``nrow`` rows (normalised here in
    place): the gradients of the equality and active constraints. With a large ``penalty``
    this is positive definite exactly when the Hessian is on the constraints' null space (a
    strict local minimum). ``rounding``: the relative diagonal shift that counts rounding-
    level eigenvalues as definite (:data:`grasp.solvers.tolerances.KKT_ROUNDING`). ``L``:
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
    # positive definite up to rounding
    dmax = 0.0
    for a in range(n):
        dmax = max(dmax, M[a, a])
    for a in range(n):
        M[a, a] += rounding * dmax
    return finite and _cholesky(M[:n, :n], L[:n, :n])
