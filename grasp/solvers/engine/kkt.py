"""Batched Newton polish of the KKT system at a known active set (theory §5, §8).

An interior-point iterate stops a little inside the cones, and its multipliers carry the
error of the last step (about 1e-5 relative on the benchmark's grasps: fine for the
objective, too coarse for a gradient checked to 1e-5). Given which contacts press on their
limit surface (*active*), hold inside it (*inactive*) or let go (*released*), the exact
KKT conditions are smooth, and Newton's method from the iterate converges quadratically.
Per grasp and load case, the unknowns are the wrenches ``v_i = (f_x, f_y, f_z, m_z)``,
the equilibrium multiplier ``ν`` (6) and one multiplier ``κ_i`` per contact:

- stationarity ``∂J/∂v_i + G_iᵀν + κ_i ∇φ_i(v_i) = 0`` (pressed contacts),
  ``v_i = 0`` (released), ``m_z = 0`` (point contacts);
- equilibrium ``Σ_i G_i v_i + w = 0``;
- ``φ_i(v_i) = 0`` (active) or ``κ_i = 0`` (inactive, released),

with ``φ_i = f_x² + f_y² + (m_z/e_i(f_z))² − μ² f_z²`` and ``e_i = c_k c f_z^γ`` (power
law) or the fixed arm (γ = 0). The Newton iterations on the dense (5k + 6)-square
systems run row by row in compiled code (``grasp.solvers.engine._kkt_nb``; the numpy
batch ``_newton_numpy`` is the reference it is tested against). A row is accepted when
the KKT residual is below :data:`~grasp.solvers.tolerances.KKT_TOLERANCE`, every
``κ_i ≥ 0``, inactive contacts stay inside their limit and pressed ones keep a positive
normal force; otherwise the caller keeps its own answer and flags the row.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from grasp.solvers.engine.threads import chunks
from grasp.solvers.formulations import formulation_of
from grasp.solvers.tolerances import (
    KKT_ACTIVE_TOLERANCE,
    KKT_PENALTY,
    KKT_STEPS,
    KKT_TOLERANCE,
)

if TYPE_CHECKING:
    from grasp.contact.models import ContactModel


class ModelConstants(NamedTuple):
    """What :func:`model_constants` returns: per contact, ``e = C f^γ``."""

    mu: NDArray[np.float64]  #: friction coefficients
    C: NDArray[np.float64]  #: arm coefficients [m/N^γ]
    gamma: NDArray[np.float64]  #: arm exponents γ
    torsion: NDArray[np.bool_]  #: whether the contact transmits ``m_z``


class PolishedRows(NamedTuple):
    """What :func:`polish` returns: per (grasp, case) row, polished wrenches and checks."""

    wrenches: NDArray[np.float64]  #: (n, K, k, 6) local contact wrenches [N, N·m]
    multipliers: NDArray[np.float64]  #: (n, K, 6) equilibrium multipliers ν
    ok: NDArray[np.bool_]  #: (n, K) certified KKT points
    zero_multiplier: NDArray[np.bool_]  #: (n, K) an active limit with a ~zero multiplier


#: Local wrench components of the unknowns ``v_i``.
COMPONENTS = (0, 1, 2, 5)


def model_constants(
    models: Sequence[ContactModel],
) -> ModelConstants | None:
    """``(μ, C, γ, has_torsion)`` per contact with ``e = C f^γ``, or None if unsupported."""
    mu, C, gam, tor = [], [], [], []
    for m in models:
        # the Newton polish's constants: (γ, C) of e = C f^γ, None for other kinds
        constants = formulation_of(m).polish_constants(m)
        if constants is None:
            return None
        mu.append(m.mu), C.append(constants[1]), gam.append(constants[0])
        tor.append(m.has_torsion)
    return ModelConstants(np.array(mu), np.array(C), np.array(gam), np.array(tor))


def polish(
    models: Sequence[ContactModel],
    G: NDArray[np.float64],
    W: NDArray[np.float64],
    loads: NDArray[np.float64],
    released: NDArray[np.bool_],
    nu0: NDArray[np.float64],
    active_tolerance: float = KKT_ACTIVE_TOLERANCE,
) -> PolishedRows:
    """Polish (n, K) rows (module docstring).

    Args:
        models: The k contact models (point, fixed ellipsoidal patch, power law).
        G: (n, k, 6, 6) grasp maps.
        W: (n, K, k, 6) starting local wrenches [N, N·m].
        loads: (n, K, 6) loads [N, N·m].
        released: (n, K, k) contacts treated as released.
        nu0: (n, K, 6) starting equilibrium multipliers.
        active_tolerance: A contact using at least 1 − this of its limit surface at ``W``
            is treated as active.

    Returns:
        ``(W, ν (n, K, 6), ok (n, K), zero_multiplier (n, K))``: polished wrenches and
        multipliers where ``ok``, and whether an active contact has ``κ_i ≈ 0`` (a
        degenerate optimum: the active set is not unique).
    """
    consts = model_constants(models)
    if consts is None:
        raise TypeError("polish: unsupported contact model")
    mu, C, gam, tor = consts
    n, K, k = W.shape[:3]
    B = n * K
    Wf = W.reshape(B, k, 6)
    Gc = G[:, :, :, list(COMPONENTS)]  # (B, k, 6, 4)
    if K > 1:
        Gc = np.repeat(Gc, K, axis=0)
    w = loads.reshape(B, 6)
    rel = released.reshape(B, k)
    e0 = _arm(C, gam, np.maximum(Wf[..., 2], 1e-12))
    t = Wf[..., 5] / e0
    util = np.sqrt(Wf[..., 0] ** 2 + Wf[..., 1] ** 2 + t**2) / (mu * np.maximum(Wf[..., 2], 1e-300))
    active = (util >= 1.0 - active_tolerance) & ~rel
    N = 5 * k + 6
    x = np.zeros((B, N))
    x[:, : 4 * k] = Wf[..., list(COMPONENTS)].reshape(B, 4 * k)
    nu_start = np.nan_to_num(nu0.reshape(B, 6))
    x[:, 4 * k : 4 * k + 6] = nu_start
    # κ_i from the f_z row of stationarity: 1 + G_i,zᵀν + κ_i ∂φ/∂f_z = 0, ∂φ/∂f_z ≈ −2μ²f_z
    gz = np.einsum("bkr,br->bk", Gc[..., 2], nu_start)
    f0 = np.maximum(Wf[..., 2], 1e-12)
    x[:, 4 * k + 6 :] = np.where(active, (1.0 + gz) / (2.0 * mu**2 * f0), 0.0)
    # Newton, row by row in compiled code (the numpy reference is _newton_numpy)
    F_max = _newton(x, Gc, w, mu, C, gam, tor, rel, active, k)
    v = x[:, : 4 * k].reshape(B, k, 4)
    kappa = x[:, 4 * k + 6 :]
    fz = v[..., 2]
    e = _arm(C, gam, np.maximum(fz, 1e-300))
    tt = np.where(tor, v[..., 3] / e, 0.0)
    r = np.sqrt(v[..., 0] ** 2 + v[..., 1] ** 2 + tt**2)
    inside = r <= mu * fz * (1.0 + 1e-12) + 1e-13
    ok = (
        np.all(np.isfinite(x), axis=1)
        & (F_max <= KKT_TOLERANCE)
        & np.all(rel | (fz > 0.0), axis=1)
        & np.all(inside | rel, axis=1)
        & np.all(~active | (kappa >= 0.0), axis=1)
    )
    ok &= _released_ok(v, x[:, 4 * k : 4 * k + 6], Gc, mu, C, gam, tor, rel)
    if np.any(gam > 0.0) and np.any(ok):  # convex rows need no second-order test
        ok[ok] = _second_order_ok(x[ok], Gc[ok], mu, C, gam, tor, rel[ok], active[ok], k)
    # κ's scale: ∂J/∂f_z = 1 against ∇φ ~ 2 μ² f_z
    zero_kappa = np.any(active & (kappa * 2.0 * mu**2 * np.maximum(fz, 0) < 1e-7), axis=1)
    out = np.zeros((B, k, 6))
    out[..., list(COMPONENTS)] = v
    out[rel] = 0.0
    return PolishedRows(
        out.reshape(n, K, k, 6),
        x[:, 4 * k : 4 * k + 6].reshape(n, K, 6),
        ok.reshape(n, K),
        zero_kappa.reshape(n, K),
    )


def _released_ok(v, nu, Gc, mu, C, gam, tor, rel):
    """A released contact is at a minimum of its own: its reduced cost in the dual cone.

    The reduced cost ``z = ∂J/∂v_i + G_iᵀν``; the feasible directions at zero force are
    a point contact's for a power-law patch (its torsion capacity grows as f^(1+γ)), and
    ``‖(f_t, m_z/e)‖ ≤ μ f_z`` for a fixed patch, whose dual cones give the tests.
    """
    z = np.einsum("bkrc,br->bkc", Gc, nu)
    z[..., 2] += 1.0
    keep_t = tor & (gam == 0.0)
    tors = np.where(keep_t, z[..., 3] * C, 0.0)
    lhs = mu * np.sqrt(z[..., 0] ** 2 + z[..., 1] ** 2 + tors**2)
    return np.all(~rel | (lhs <= z[..., 2] + 1e-9), axis=1)


def _second_order_ok(x, Gc, mu, C, gam, tor, rel, active, k, compiled=True):
    """``H + ρ AᵀA`` positive definite on the wrench unknowns: a strict local minimum.

    ``H`` is the Hessian of the Lagrangian (``κ_i ∇²φ_i`` per contact), ``A`` the rows of
    the equilibrium, the active limit surfaces and the fixed components (released
    contacts, a point contact's m_z), each scaled to unit size. Compiled row by row
    (``_kkt_nb.second_order_rows``, a Cholesky factorisation) or, as its reference, in
    numpy (the smallest eigenvalue).
    """
    if compiled:
        from grasp.solvers.engine._kkt_nb import second_order_rows

        return second_order_rows(
            np.ascontiguousarray(x),
            np.ascontiguousarray(Gc),
            mu,
            C,
            gam,
            tor,
            np.ascontiguousarray(rel),
            np.ascontiguousarray(active),
            k,
            KKT_PENALTY,
            chunks(x.shape[0]),
        )
    M = second_order_matrix(x, Gc, mu, C, gam, tor, rel, active, k)
    finite = np.all(np.isfinite(M), axis=(1, 2))
    out = np.zeros(M.shape[0], dtype=bool)
    if np.any(finite):
        out[finite] = np.linalg.eigvalsh(M[finite])[:, 0] > 0.0
    return out


def second_order_matrix(
    x: NDArray[np.float64],
    Gc: NDArray[np.float64],
    mu: NDArray[np.float64],
    C: NDArray[np.float64],
    gam: NDArray[np.float64],
    tor: NDArray[np.bool_],
    rel: NDArray[np.bool_],
    active: NDArray[np.bool_],
    k: int,
) -> NDArray[np.float64]:
    """``H/max|H| + ρ AᵀA`` (B, 4k, 4k) of :func:`_second_order_ok` (numpy)."""
    B = x.shape[0]
    n4 = 4 * k
    _, J = _system(x, Gc, np.zeros((B, 6)), mu, C, gam, tor, rel, active, k)
    H = np.zeros((B, n4, n4))
    rows = [J[:, 4 * k : 4 * k + 6, :n4]]
    for i in range(k):
        sl = slice(4 * i, 4 * i + 4)
        fixed = rel[:, i, None] | np.broadcast_to(np.arange(4) == 3, (B, 4)) & (not tor[i])
        H[:, sl, sl] = np.where(fixed[:, :, None], 0.0, J[:, sl, sl])
        rows.append(np.where(fixed[:, :, None], J[:, sl, :n4], 0.0))
        rows.append(np.where(active[:, i, None, None], J[:, None, 4 * k + 6 + i, :n4], 0.0))
    A = np.concatenate(rows, axis=1)
    norm = np.linalg.norm(A, axis=2, keepdims=True)
    A = A / np.where(norm > 0.0, norm, 1.0)
    scale = np.maximum(np.abs(H).max(axis=(1, 2)), 1e-12)
    return H / scale[:, None, None] + KKT_PENALTY * np.einsum("brc,brd->bcd", A, A)


def _newton(x, Gc, w, mu, C, gam, tor, rel, active, k, compiled=True):
    """Newton steps on every row of ``x`` in place; the final ``max |F|`` per row."""
    if compiled:
        from grasp.solvers.engine._kkt_nb import newton_rows

        return newton_rows(
            x,
            np.ascontiguousarray(Gc),
            np.ascontiguousarray(w),
            mu,
            C,
            gam,
            tor,
            np.ascontiguousarray(rel),
            np.ascontiguousarray(active),
            k,
            KKT_STEPS,
            KKT_TOLERANCE * 1e-2,
            chunks(x.shape[0]),
        )
    return _newton_numpy(x, Gc, w, mu, C, gam, tor, rel, active, k)


def _newton_numpy(x, Gc, w, mu, C, gam, tor, rel, active, k):
    """The numpy reference of the compiled Newton loop (all rows as one batch)."""
    B, N = x.shape
    F = np.zeros((B, N))
    todo = np.arange(B)
    for step in range(KKT_STEPS + 1):
        sub = (x[todo], Gc[todo], w[todo], mu, C, gam, tor, rel[todo], active[todo], k)
        Fs, Jm = _system(*sub)
        F[todo] = Fs
        conv = np.abs(Fs).max(axis=1) <= KKT_TOLERANCE * 1e-2
        todo = todo[~conv]
        if step == KKT_STEPS or todo.size == 0:
            break
        x[todo] += _solve(Jm[~conv], -Fs[~conv])
    return np.where(np.all(np.isfinite(F), axis=1), np.abs(F).max(axis=1), np.inf)


def _solve(J, rhs):
    """``J⁻¹ rhs`` per row; NaN for a singular row (it then fails the acceptance test)."""
    try:
        return np.linalg.solve(J, rhs[..., None])[..., 0]
    except np.linalg.LinAlgError:
        out = np.full(rhs.shape, np.nan)
        for b in range(J.shape[0]):
            try:
                out[b] = np.linalg.solve(J[b], rhs[b])
            except np.linalg.LinAlgError:
                pass
        return out


def _arm(C, gam, f):
    return C * f**gam


def _system(x, Gc, w, mu, C, gam, tor, rel, active, k):
    """KKT residual F (B, N) and Jacobian (B, N, N) at x."""
    B, N = x.shape
    v = x[:, : 4 * k].reshape(B, k, 4)
    nu = x[:, 4 * k : 4 * k + 6]
    kap = x[:, 4 * k + 6 :]
    F = np.zeros((B, N))
    J = np.zeros((B, N, N))
    o_nu, o_k = 4 * k, 4 * k + 6
    eq = w.copy()
    for i in range(k):
        rows = slice(4 * i, 4 * i + 4)
        Gi = Gc[:, i]  # (B, 6, 4)
        eq += np.einsum("brc,bc->br", Gi, v[:, i])
        J[:, o_nu : o_nu + 6, rows] = Gi
        fx, fy, fz, mz = (v[:, i, c] for c in range(4))
        f = np.maximum(fz, 1e-12)  # released contacts: rows replaced below
        g, c = gam[i], C[i]
        einv2 = 1.0 / (c * c) * f ** (-2.0 * g)  # 1/e²
        # φ = fx² + fy² + mz²/e² − μ² fz² and its derivatives
        phi = fx * fx + fy * fy + mz * mz * einv2 - mu[i] ** 2 * fz * fz
        grad = np.stack(
            [2 * fx, 2 * fy, -2 * g * mz * mz * einv2 / f - 2 * mu[i] ** 2 * fz, 2 * mz * einv2],
            axis=1,
        )
        hess = np.zeros((B, 4, 4))
        hess[:, 0, 0] = 2.0
        hess[:, 1, 1] = 2.0
        hess[:, 2, 2] = 2 * g * (2 * g + 1) * mz * mz * einv2 / (f * f) - 2 * mu[i] ** 2
        hess[:, 3, 3] = 2 * einv2
        hess[:, 2, 3] = hess[:, 3, 2] = -4 * g * mz * einv2 / f
        if not tor[i]:
            grad[:, 3] = 0.0
            hess[:, 3, :] = 0.0
            hess[:, :, 3] = 0.0
        stat = np.einsum("brc,br->bc", Gi, nu) + kap[:, i, None] * grad
        stat[:, 2] += 1.0
        Jst = np.zeros((B, 4, N))
        Jst[:, :, rows] = kap[:, i, None, None] * hess
        Jst[:, :, o_nu : o_nu + 6] = Gi.transpose(0, 2, 1)
        Jst[:, :, o_k + i] = grad
        # released contacts: v_i = 0; a point contact's m_z = 0
        fixed = np.zeros((B, 4), dtype=bool)
        fixed[rel[:, i]] = True
        if not tor[i]:
            fixed[:, 3] = True
        Jfix = np.zeros((B, 4, N))
        Jfix[:, np.arange(4), 4 * i + np.arange(4)] = 1.0
        F[:, rows] = np.where(fixed, v[:, i], stat)
        J[:, rows] = np.where(fixed[..., None], Jfix, Jst)
        act = active[:, i]
        F[:, o_k + i] = np.where(act, phi, kap[:, i])
        Jk = np.zeros((B, N))
        Jk[:, rows] = grad
        Jz = np.zeros((B, N))
        Jz[:, o_k + i] = 1.0
        J[:, o_k + i] = np.where(act[:, None], Jk, Jz)
    F[:, o_nu : o_nu + 6] = eq
    return F, J
