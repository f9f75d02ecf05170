"""Hemicylinder templates in batch: sweeps with tipping and coupling cones, then the polish.

Frozen-patch sweeps on the batched interior-point core, with the tipping limits and the
coupling rows of the rectangle's contact wrench cone as extra cones, then the batched KKT
polish with them as inequality rows and an active set.

A hemicylinder's rectangle ``2a(f_z) × 2b`` (theory §4-5) adds to the limit surface
``‖(f_x, f_y, m_z/e(f_z))‖ ≤ μ f_z`` the tipping limits ``|m_x| ≤ b f_z`` and
``|m_y| ≤ a(f_z) f_z``, ``a = c f^γ``, and the eight coupling rows of
:func:`grasp.contact.patch.rectangle_coupling_rows` (torsion against tipping: linear in
the wrench for a given ``a``). Per grasp and load case:

1. **Sweeps.** The convex program of the frozen patch is solved by the batched
   interior-point core (:mod:`grasp.solvers.engine._ipm`, in its variant over sparse
   rows :mod:`grasp.solvers.engine._ipm_sparse`): each contact's friction cone in ``((μ
   + β) f_z − β f̄, f_x, f_y, m_z/e(f̄))`` (tilted as in
   :mod:`grasp.solvers.engine.exact`), and per hemicylinder two more cones ``(f_z,
   m_x/b)`` and ``(l_y f_z + l_0, m_y/b)`` tied to the contact's ``f_z`` by two equality
   rows, and eight slack cones, one per coupling row over ``b``, each tied to the row's
   value by an equality row (6 + 10h rows for h hemicylinders). From the second sweep
   on, the ``m_y`` limit is its tangent at ``f̄`` (``l_y = (1+γ) a(f̄)/b``, ``l_0 = −γ
   a(f̄) f̄/b``), each coupling row's ``a(f_z)(s2 f_y − μ f_z)`` its tangent plane at
   ``(f̄_y, f̄)`` and the friction cone is tilted, so that a fixed point of the sweeps
   is a KKT point of the exact problem; contacts under
   :data:`~grasp.solvers.tolerances.TILT_FRACTION` of their case's largest force keep
   the frozen (secant) limits so that they can let go. A row whose tangent program the
   kernel does not solve (near some degenerate optima ``A W² Aᵀ`` loses definiteness to
   rounding) is solved again with its coupling rows frozen at ``a(f̄)``.
2. **Polish**: the engine's one batched KKT polish (:func:`grasp.solvers.engine.kkt.polish`,
   which writes the acceptance rules) with the tipping limits and the coupling rows as
   inequality rows, first active where the sweep's point presses on its own cones (within
   :data:`~grasp.solvers.tolerances.SWEEP_ACTIVE_TOLERANCE`; a coupling row where its
   slack is under :data:`~grasp.solvers.tolerances.COUPLING_ACTIVE_TOLERANCE` of
   ``μ f_z``).

Rows that are not accepted get another sweep and polish, up to
:data:`~grasp.solvers.tolerances.MAX_SWEEPS` solves, and then go to the reference path
(:func:`grasp.solvers.solve`), which also decides infeasibility; every accepted row is
checked against the exact contact models by the caller.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from grasp.contact.patch import COUPLING_SIGNS
from grasp.grasping.problem import GraspProblem
from grasp.solvers.engine import exact, kkt
from grasp.solvers.engine.threads import chunks
from grasp.solvers.tolerances import (
    COUPLING_ACTIVE_TOLERANCE,
    FIRST_SWEEP_TOLERANCE,
    IPM_MAX_ITER,
    IPM_TOLERANCE,
    MAX_SWEEPS,
    MIN_ARM_FORCE,
    RELEASED_FRACTION,
    SECOND_START,
    SECOND_START_GAIN,
    SWEEP_ACTIVE_TOLERANCE,
    SWEEPS,
    TILT_FRACTION,
)

#: Equality rows (and extra cones) per hemicylinder in a sweep: the two tipping limits and
#: the eight coupling rows.
ROWS = 2 + len(COUPLING_SIGNS)


def unsupported(template: GraspProblem) -> str:
    """Why this path cannot take ``template`` ("" if it can)."""
    if template.objective != "min_normal_force":
        return f"objective {template.objective!r}"
    if template.has_hand or template.normal_force_budget is not None:
        return "hand data or a budget"
    if kkt.contact_arrays(template.models) is None:
        return (
            "a contact model other than point, fixed patch (ellipsoid), power law or "
            "hemicylinder (Hertz or uniform pressure)"
        )
    for c in template.contacts:
        if c.normal_force_bounds != (0.0, None):
            return f"normal-force bounds on contact {c.name!r}"
    return ""


def _sweep(C, G, lengths, loads, fbar, beta, tangent, tol, threads, e, fybar=None):
    """One frozen-patch solve of every (grasp, case) (module docstring, step 1).

    ``e`` (n, K, k): the arms at ``fbar`` (:func:`arms`); ``fybar`` (n, K, k): the last
    sweep's ``f_y`` [N], for the coupling rows' tangent (None: the rows frozen at ``a(f̄)``).
    """
    from grasp.solvers.engine._ipm_sparse import solve_batch

    n, k = G.shape[:2]
    K = loads.shape[1]
    mu, tip, par = C.mu, C.tip, C.par
    tips = np.flatnonzero(tip)
    h = tips.size
    nr, m = 6 + ROWS * h, k + ROWS * h
    St = np.where(C.tor, e, 0.0)  # (n, K, k)
    Sz = 1.0 / (mu + beta)
    off = beta * fbar * Sz
    rs = np.ones((n, 6))
    rs[:, 3:] = 1.0 / lengths[:, None]
    Gs = G * rs[:, None, :, None]  # rows in newtons (n, k, 6, 6)
    A = np.zeros((n, K, nr, m, 4))
    A[:, :, :6, :k, 0] = (Gs[..., 2].transpose(0, 2, 1))[:, None] * Sz[:, :, None, :]
    A[:, :, :6, :k, 1] = Gs[..., 0].transpose(0, 2, 1)[:, None]
    A[:, :, :6, :k, 2] = Gs[..., 1].transpose(0, 2, 1)[:, None]
    A[:, :, :6, :k, 3] = Gs[..., 5].transpose(0, 2, 1)[:, None] * St[:, :, None, :]
    b = -(rs[:, None, :] * loads) - np.einsum("nir,nKi->nKr", Gs[..., 2], off)
    b = np.concatenate([b, np.zeros((n, K, ROWS * h))], axis=2)
    fpos = np.maximum(fbar, MIN_ARM_FORCE)
    for t, i in enumerate(tips):
        c, g, bb = par[i]
        ab = c * fpos[..., i] ** g
        ly = np.where(tangent[..., i], (1.0 + g) * ab / bb, ab / bb)
        l0 = np.where(tangent[..., i], -g * ab * fpos[..., i] / bb, 0.0)
        cx, cy = k + 2 * t, k + 2 * t + 1
        A[:, :, :6, cx, 1] = Gs[:, i, :, 3][:, None] * bb
        A[:, :, :6, cy, 1] = Gs[:, i, :, 4][:, None] * bb
        A[:, :, 6 + 2 * t, cx, 0] = 1.0
        A[:, :, 6 + 2 * t, i, 0] = -Sz[..., i]
        b[:, :, 6 + 2 * t] = off[..., i]
        A[:, :, 7 + 2 * t, cy, 0] = 1.0
        A[:, :, 7 + 2 * t, i, 0] = -ly * Sz[..., i]
        b[:, :, 7 + 2 * t] = ly * off[..., i] + l0
        # the coupling rows over b, g ≤ 0: a slack cone's u₀ = −g, with a(f_z)(s2 f_y − μ f_z)
        # frozen at a(f̄) or (tangent contacts, fybar given) its tangent plane at (f̄_y, f̄)
        ar = ab / bb
        a1 = g * ar / fpos[..., i]
        tg = tangent[..., i] if fybar is not None else np.zeros_like(tangent[..., i])
        for q, (s1, s2, sg) in enumerate(COUPLING_SIGNS):
            r, cs = 6 + 2 * h + 8 * t + q, k + 2 * h + 8 * t + q
            lin = (s2 * fybar[..., i] - mu[i] * fpos[..., i]) if fybar is not None else 0.0
            cz = -mu[i] * (ar + 1.0) + np.where(tg, a1 * lin, 0.0)
            g0 = np.where(tg, -a1 * lin * fpos[..., i], 0.0)
            A[:, :, r, cs, 0] = 1.0
            A[:, :, r, i, 0] = cz * Sz[..., i]
            A[:, :, r, i, 1] = s1
            A[:, :, r, i, 2] = s2 * ar
            A[:, :, r, i, 3] = sg * St[..., i] / bb
            A[:, :, r, cx, 1] = sg * s1 * mu[i]
            A[:, :, r, cy, 1] = sg * s2 * mu[i]
            b[:, :, r] = -cz * off[..., i] - g0
    c = np.zeros((n, K, m, 4))
    c[:, :, :k, 0] = Sz
    U, Y, _, status, iters = solve_batch(
        np.ascontiguousarray(A.reshape(n * K, nr, 4 * m)),
        np.ascontiguousarray(b.reshape(n * K, nr)),
        np.ascontiguousarray(c.reshape(n * K, 4 * m)),
        tol,
        IPM_MAX_ITER,
        chunks(n * K, threads),
    )
    out = _unpack(C, U, Y, status, iters, (n, K, nr), Sz, off, St, rs, e)
    if fybar is not None:
        # a row whose tangent program the kernel does not solve: its coupling rows frozen
        bad = np.flatnonzero(~out["solved"])
        if bad.size:
            sub = (C, G[bad], lengths[bad], loads[bad], fbar[bad], beta[bad], tangent[bad])
            again = _sweep(*sub, tol, threads, e[bad])
            for key, val in again.items():
                out[key][bad] = val
            out["iterations"][bad] += iters.reshape(n, K).max(axis=1)[bad]
    return out


def _unpack(C, U, Y, status, iters, shape, Sz, off, St, rs, e):
    """:func:`_sweep`'s answer from the kernel's cone points ``U`` and multipliers ``Y``."""
    from grasp.solvers.engine._ipm import IpmStatus

    n, K, nr = shape
    k = C.mu.size
    mu, par = C.mu, C.par
    tips = np.flatnonzero(C.tip)
    h = tips.size
    U = U.reshape(n, K, -1, 4)
    W = np.zeros((n, K, k, 6))
    W[..., 2] = U[:, :, :k, 0] * Sz + off
    W[..., 0] = U[:, :, :k, 1]
    W[..., 1] = U[:, :, :k, 2]
    W[..., 5] = U[:, :, :k, 3] * St
    for t, i in enumerate(tips):
        W[:, :, i, 3] = U[:, :, k + 2 * t, 1] * par[i, 2]
        W[:, :, i, 4] = U[:, :, k + 2 * t + 1, 1] * par[i, 2]
    nu = -(rs[:, None, :] * Y.reshape(n, K, nr)[..., :6])
    # which of the sweep's own cones the point presses on: the polish's active set
    tight = np.zeros((n, K, k, kkt.LIMITS), dtype=bool)
    tight[..., 0] = _presses(U[:, :, :k])
    fz = W[..., 2]
    for t, i in enumerate(tips):
        tight[:, :, i, 1] = _presses(U[:, :, k + 2 * t])
        tight[:, :, i, 2] = _presses(U[:, :, k + 2 * t + 1])
        slack = U[:, :, k + 2 * h + 8 * t : k + 2 * h + 8 * t + 8, 0]
        size = mu[i] * np.maximum(fz[..., i], 0.0)
        tight[:, :, i, kkt.COUPLING :] = slack <= COUPLING_ACTIVE_TOLERANCE * size[..., None]
    released = fz <= RELEASED_FRACTION * np.maximum(fz.max(axis=2, keepdims=True), 1e-300)
    return {
        "wrenches": W,
        "nu": nu,
        "solved": np.all(status.reshape(n, K) == IpmStatus.SOLVED, axis=1),
        "iterations": iters.reshape(n, K).max(axis=1),
        "released": released,
        "arms": e,
        "tight": tight,
    }


def _presses(u):
    """Whether cone points ``u`` (..., 4) use at least 1 − ``SWEEP_ACTIVE_TOLERANCE`` of it."""
    return np.linalg.norm(u[..., 1:], axis=-1) >= (1.0 - SWEEP_ACTIVE_TOLERANCE) * u[..., 0]


def solve_rows(
    template: GraspProblem,
    G: NDArray[np.float64],
    lengths: NDArray[np.float64],
    loads: NDArray[np.float64],
    threads: int = 1,
) -> dict[str, NDArray]:
    """Sweeps and polish of every row from two starts, the lower certified point kept.

    The first start is the load shared equally by the contacts; every row it certifies is
    solved again from :data:`~grasp.solvers.tolerances.SECOND_START` times those forces,
    and the second point replaces the first where it is certified and lower by more than
    :data:`~grasp.solvers.tolerances.SECOND_START_GAIN` relative (the problem is not
    convex: the two starts can end at different strict local minima). Rows the first start
    does not certify are not solved again here (the reference path decides them).

    Returns ``wrenches``, ``nu``, ``solved``, ``iterations``, ``degenerate`` per grasp (as
    :func:`grasp.solvers.engine.exact.solve_rows`) and ``tipping_active`` (n,): whether an
    accepted row has an active tipping limit or coupling row.
    """
    C = kkt.contact_arrays(template.models)
    n, k = G.shape[:2]
    fbar = np.maximum(np.linalg.norm(loads[..., :3], axis=2) / k, MIN_ARM_FORCE)
    out = _solve_from(C, G, lengths, loads, fbar, threads)
    rows = np.flatnonzero(out["solved"])
    if SECOND_START is None or rows.size == 0:
        return out
    two = _solve_from(C, G[rows], lengths[rows], loads[rows], SECOND_START * fbar[rows], threads)
    J1 = out["wrenches"][rows][..., 2].sum(axis=(1, 2))
    J2 = two["wrenches"][..., 2].sum(axis=(1, 2))
    better = two["solved"] & (J2 < J1 * (1.0 - SECOND_START_GAIN))
    idx = rows[better]
    for key in ("wrenches", "nu", "degenerate", "tipping_active"):
        out[key][idx] = two[key][better]
    out["iterations"][rows] += two["iterations"]
    return out


def _solve_from(C, G, lengths, loads, fbar0, threads):
    """:func:`solve_rows` from first frozen forces ``fbar0`` (n, K) [N], one per case."""
    n, k = G.shape[:2]
    K = loads.shape[1]
    fbar = np.broadcast_to(fbar0[..., None], (n, K, k)).copy()
    beta = np.zeros((n, K, k))
    tangent = np.zeros((n, K, k), dtype=bool)
    fybar = np.zeros((n, K, k))
    arm = kkt.arms(C, fbar, threads)[0]
    iters = np.zeros(n, dtype=np.int64)
    W = np.zeros((n, K, k, 6))
    nu = np.full((n, K, 6), np.nan)
    good = np.zeros(n, dtype=bool)
    degenerate = np.ones(n, dtype=bool)
    tipping = np.zeros(n, dtype=bool)
    todo = np.arange(n)
    for sweep in range(MAX_SWEEPS):
        tol = FIRST_SWEEP_TOLERANCE if sweep == 0 else IPM_TOLERANCE
        s = (
            C,
            G[todo],
            lengths[todo],
            loads[todo],
            fbar[todo],
            beta[todo],
            tangent[todo],
        )
        rows = _sweep(*s, tol, threads, arm[todo], fybar[todo])
        iters[todo] += rows["iterations"]
        Ws = rows["wrenches"]
        fbar[todo] = Ws[..., 2]
        fybar[todo] = Ws[..., 1]
        e_new, e1 = kkt.arms(C, Ws[..., 2], threads)
        arm[todo] = e_new
        slope = np.where(C.tor, np.maximum(Ws[..., 2], MIN_ARM_FORCE) * e1 / e_new, 0.0)
        beta[todo] = exact._tilt(Ws, Ws[..., 2], rows["arms"], slope)
        fz = Ws[..., 2]
        tangent[todo] = fz >= TILT_FRACTION * fz.max(axis=2, keepdims=True)
        if sweep + 1 < SWEEPS:
            continue
        Wp, nup, ok, zero, tip_on = kkt.polish(
            C,
            G[todo],
            Ws,
            loads[todo],
            rows["released"],
            rows["nu"],
            threads,
            active=rows["tight"],
            arm=e_new,
        )
        acc = rows["solved"] & np.all(ok, axis=1)
        idx = todo[acc]
        W[idx], nu[idx], good[idx] = Wp[acc], nup[acc], True
        degenerate[idx] = np.any(zero[acc] | np.any(rows["released"][acc], axis=2), axis=1)
        tipping[idx] = np.any(tip_on[acc], axis=1)
        todo = todo[~acc & rows["solved"]]
        if todo.size == 0:
            break
    return {
        "wrenches": W,
        "nu": nu,
        "solved": good,
        "iterations": iters,
        "degenerate": degenerate,
        "tipping_active": tipping,
    }
