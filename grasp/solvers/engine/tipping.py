"""Hemicylinder templates in batch: sweeps with tipping cones, polish with tipping rows.

Frozen-patch sweeps on the batched interior-point core, with the tipping limits as extra
cones, then the batched KKT polish with the tipping limits as inequality rows and an
active set.

A hemicylinder's rectangle ``2a(f_z) × 2b`` (theory §4-5) adds to the limit surface
``‖(f_x, f_y, m_z/e(f_z))‖ ≤ μ f_z`` the tipping limits ``|m_x| ≤ b f_z`` and
``|m_y| ≤ a(f_z) f_z``, ``a = c f^γ``. Per grasp and load case:

1. **Sweeps.** The convex program of the frozen patch is solved by the batched
   interior-point core (:mod:`grasp.solvers.engine._ipm`): each contact's friction cone in
   ``((μ + β) f_z − β f̄, f_x, f_y, m_z/e(f̄))`` (tilted as in
   :mod:`grasp.solvers.engine.exact`), and per hemicylinder two more cones
   ``(f_z, m_x/b)`` and ``(l_y f_z + l_0, m_y/b)`` tied to the contact's ``f_z`` by two
   equality rows (6 + 2h rows for h hemicylinders). From the second sweep on, the ``m_y``
   limit is its tangent at ``f̄`` (``l_y = (1+γ) a(f̄)/b``, ``l_0 = −γ a(f̄) f̄/b``) and the
   friction cone is tilted, so that a fixed point of the sweeps is a KKT point of the exact
   problem; contacts under :data:`~grasp.solvers.tolerances.TILT_FRACTION` of their
   case's largest force keep the frozen (secant) limits so that they can let go.
2. **Polish** (:mod:`grasp.solvers.engine._tip_nb`): Newton on the exact KKT system with
   the limit surface and the tipping limits active where the sweep's point uses them
   (within :data:`~grasp.solvers.tolerances.SWEEP_ACTIVE_TOLERANCE`). A row whose Newton
   point violates an inactive limit, or has a negative multiplier on an active one, gets
   that limit added or dropped and is polished again (up to :data:`ROUNDS` times). A row
   is accepted with every multiplier ``≥ 0``, every inactive limit satisfied, pressed
   contacts with ``f_z > 0``, released contacts at a minimum of their own (reduced cost in
   the dual of the feasible directions at zero force), and a positive definite reduced
   Hessian (a strict local minimum).

Rows that are not accepted get another sweep and polish, up to
:data:`~grasp.solvers.tolerances.MAX_SWEEPS` solves, and then go to the reference path
(:func:`grasp.solvers.solve`), which also decides infeasibility; every accepted row is
checked against the exact contact models by the caller.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from grasp.grasping.problem import GraspProblem
from grasp.solvers.engine import exact
from grasp.solvers.engine.threads import chunks
from grasp.solvers.formulations import formulation_of
from grasp.solvers.tolerances import (
    FIRST_SWEEP_TOLERANCE,
    IPM_MAX_ITER,
    IPM_TOLERANCE,
    KKT_PENALTY,
    KKT_STEPS,
    KKT_TOLERANCE,
    MAX_SWEEPS,
    MIN_ARM_FORCE,
    REDUNDANT_COLUMN_TOLERANCE,
    RELEASED_FRACTION,
    SWEEP_ACTIVE_TOLERANCE,
    SWEEPS,
    TILT_FRACTION,
)

if TYPE_CHECKING:
    from grasp.contact.models import ContactModel

#: Active-set changes per polish (a limit added where violated, dropped where κ < 0).
ROUNDS = 3

#: The second start's first frozen forces, as a multiple of the first start's (the load
#: shared equally); None: one start only. Measured on the benchmark's 4000 grasps
#: (the performance notes): 3 reaches every lower minimum one-by-one ``solve`` finds there.
SECOND_START: float | None = 3.0

#: The second start's point is kept only if its objective is lower by more than this
#: (relative), so that rows both starts solve alike keep the first start's answer.
SECOND_START_GAIN = 1e-9

#: The polish's arm forms (:mod:`grasp.solvers.engine._tip_nb`).
FORMS = {"power": 0, "rectangle-hertz": 1, "rectangle-uniform": 2}


class TippingRows(NamedTuple):
    """What :func:`polish` returns: :class:`~grasp.solvers.engine.kkt.PolishedRows` and more."""

    wrenches: NDArray[np.float64]  #: (n, K, k, 6) local contact wrenches [N, N·m]
    multipliers: NDArray[np.float64]  #: (n, K, 6) equilibrium multipliers ν
    ok: NDArray[np.bool_]  #: (n, K) certified KKT points
    zero_multiplier: NDArray[np.bool_]  #: (n, K) an active limit with a ~zero multiplier
    tipping_active: NDArray[np.bool_]  #: (n, K) a tipping limit binds


def contact_arrays(models: Sequence[ContactModel]) -> dict[str, NDArray] | None:
    """Per-contact constants of the sweeps and the polish, or None if a contact is unsupported.

    From each formulation's :meth:`~grasp.solvers.formulations.base.Formulation.polish_law`:
    ``mu``, ``form`` (arm form), ``par`` (k, 3) its parameters, ``tor`` / ``tip`` whether the
    contact transmits ``m_z`` / ``(m_x, m_y)``, ``zero`` the zero-force arm [m].
    """
    laws = [formulation_of(m).polish_law(m) for m in models]
    if any(law is None or law.form not in FORMS for law in laws):
        return None
    return {
        "mu": np.array([m.mu for m in models], dtype=float),
        "form": np.array([FORMS[law.form] for law in laws], dtype=np.int64),
        "par": np.array([law.params for law in laws], dtype=float),
        "tor": np.array([law.torsion for law in laws]),
        "tip": np.array([law.tipping for law in laws]),
        "zero": np.array([law.zero_arm for law in laws], dtype=float),
    }


def unsupported(template: GraspProblem) -> str:
    """Why this path cannot take ``template`` ("" if it can)."""
    if template.objective != "min_normal_force":
        return f"objective {template.objective!r}"
    if template.has_hand or template.normal_force_budget is not None:
        return "hand data or a budget"
    if contact_arrays(template.models) is None:
        return (
            "a contact model other than point, fixed patch (ellipsoid), power law or "
            "hemicylinder (Hertz or uniform pressure)"
        )
    for c in template.contacts:
        if c.normal_force_bounds != (0.0, None):
            return f"normal-force bounds on contact {c.name!r}"
    return ""


def _nodes():
    from grasp.contact.patch import _gauss_sine_nodes

    t, w = _gauss_sine_nodes(96)
    return np.ascontiguousarray(t), np.ascontiguousarray(w)


def arms(C: dict, F: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
    """``(e, de/df)`` of every contact at normal forces ``F`` (..., k) [N] (clipped > 0)."""
    from grasp.solvers.engine._tip_nb import arm_table

    k = F.shape[-1]
    f = np.ascontiguousarray(np.maximum(F, MIN_ARM_FORCE).reshape(-1, k))
    e, e1 = arm_table(C["form"], C["par"], f, *_nodes(), chunks(f.shape[0]))
    return e.reshape(F.shape), e1.reshape(F.shape)


def _sweep(C, G, lengths, loads, fbar, beta, tangent, tol, threads, e):
    """One frozen-patch solve of every (grasp, case) (module docstring, step 1).

    ``e`` (n, K, k): the arms at ``fbar`` (:func:`arms`).
    """
    from grasp.solvers.engine._ipm import IpmStatus, solve_batch

    n, k = G.shape[:2]
    K = loads.shape[1]
    mu, tip, par = C["mu"], C["tip"], C["par"]
    tips = np.flatnonzero(tip)
    h = tips.size
    nr, m = 6 + 2 * h, k + 2 * h
    St = np.where(C["tor"], e, 0.0)  # (n, K, k)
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
    b = np.concatenate([b, np.zeros((n, K, 2 * h))], axis=2)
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
    U = U.reshape(n, K, m, 4)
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
    tight = np.zeros((n, K, k, 3), dtype=bool)
    tight[..., 0] = _presses(U[:, :, :k])
    for t, i in enumerate(tips):
        tight[:, :, i, 1] = _presses(U[:, :, k + 2 * t])
        tight[:, :, i, 2] = _presses(U[:, :, k + 2 * t + 1])
    fz = W[..., 2]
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
    solved again from :data:`SECOND_START` times those forces (module docstring), and the
    second point replaces the first where it is certified and lower by more than
    :data:`SECOND_START_GAIN` relative (the problem is not convex: the two starts can end
    at different strict local minima). Rows the first start does not certify are not
    solved again here (the reference path decides them).

    Returns ``wrenches``, ``nu``, ``solved``, ``iterations``, ``degenerate`` per grasp (as
    :func:`grasp.solvers.engine.exact.solve_rows`) and ``tipping_active`` (n,): whether an
    accepted row has an active tipping limit.
    """
    C = contact_arrays(template.models)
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
    arm = arms(C, fbar)[0]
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
        rows = _sweep(*s, tol, threads, arm[todo])
        iters[todo] += rows["iterations"]
        Ws = rows["wrenches"]
        fbar[todo] = Ws[..., 2]
        e_new, e1 = arms(C, Ws[..., 2])
        arm[todo] = e_new
        slope = np.where(C["tor"], np.maximum(Ws[..., 2], MIN_ARM_FORCE) * e1 / e_new, 0.0)
        beta[todo] = exact._tilt(Ws, Ws[..., 2], rows["arms"], slope)
        fz = Ws[..., 2]
        tangent[todo] = fz >= TILT_FRACTION * fz.max(axis=2, keepdims=True)
        if sweep + 1 < SWEEPS:
            continue
        Wp, nup, ok, zero, tip_on = polish(
            C,
            G[todo],
            Ws,
            loads[todo],
            rows["released"],
            rows["nu"],
            threads,
            rows["tight"],
            e_new,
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


def _limits(C, v, e):
    """Constraint values ``(φ-utilisation excess, |m_x| − b f, |m_y| − a f)`` (B, k, 3) [N]."""
    fz = v[..., 2]
    tor, tip, par = C["tor"], C["tip"], C["par"]
    t = np.where(tor, v[..., 5] / e, 0.0)
    r = np.sqrt(v[..., 0] ** 2 + v[..., 1] ** 2 + t * t)
    out = np.zeros((*v.shape[:2], 3))
    out[..., 0] = r - C["mu"] * fz
    b = np.where(tip, par[:, 2], 1.0)
    a = np.where(tip, par[:, 0] * np.maximum(fz, 0.0) ** par[:, 1], 0.0)
    out[..., 1] = np.where(tip, np.abs(v[..., 3]) / b - fz, -np.inf)
    out[..., 2] = np.where(tip, (np.abs(v[..., 4]) - a * fz) / b, -np.inf)
    return out


def _sizes(C, fz):
    """Size of each limit (B, k, 3) [N]: ``μ f_z``, ``f_z`` and ``a(f_z) f_z/b``."""
    f = np.maximum(fz, 0.0)
    par = C["par"]
    b = np.where(C["tip"], par[:, 2], 1.0)
    a = np.where(C["tip"], par[:, 0] * f ** par[:, 1], 0.0)
    return np.stack([C["mu"] * f, f, a * f / b], axis=-1)


def _start(C, x, Gc, v, e, act, sgn, k):
    """Multipliers ``κ`` at the start ``x`` from each active limit's own components.

    Of the stationarity: ``f_t, m_z`` for the limit surface, ``m_x`` or ``m_y`` for tipping.
    """
    nu = x[:, 6 * k : 6 * k + 6]
    z = np.einsum("bkrc,br->bkc", Gc, nu)
    z[..., 2] += 1.0
    gm = np.where(C["tor"], 2.0 * v[..., 5] / (e * e), 0.0)
    gt = np.stack([2.0 * v[..., 0], 2.0 * v[..., 1], gm], axis=-1)
    zt = np.stack([z[..., 0], z[..., 1], z[..., 5]], axis=-1)
    k0 = -np.sum(zt * gt, axis=-1) / np.maximum(np.sum(gt * gt, axis=-1), 1e-300)
    b = np.where(C["tip"], C["par"][:, 2], 1.0)
    kap = np.stack([k0, -b * sgn[..., 0] * z[..., 3], -b * sgn[..., 1] * z[..., 4]], axis=-1)
    x[:, 6 * k + 6 :] = np.where(act, kap, 0.0).reshape(x.shape[0], 3 * k)


def _fixed_set(C, Gc, keep, act):
    """Components held fixed in the polish (B, k, 6), and which of them are redundant.

    Fixed: those a contact does not transmit and every component of a released contact
    (``keep`` False), held at zero; and *redundant* free components, held at their start.
    A component is free when no active limit involves it (its stationarity row is
    ``(e_z + G_iᵀν)_c = 0``, its column only in equilibrium); free columns that are linear
    combinations of earlier free ones (rank test in unit-scaled columns, contact by
    contact) make the KKT matrix singular: the optimal wrench is then not unique (as for
    the tipping moments ``m_x`` of hemicylinders whose x axes are coplanar), and holding
    them leaves the others' stationarity, which implies theirs.
    """
    B, k = keep.shape[:2]
    free = keep.copy()
    free[..., [0, 1, 5]] &= ~act[..., 0, None]
    free[..., 2] &= ~np.any(act, axis=2)
    free[..., 3] &= ~act[..., 1]
    free[..., 4] &= ~act[..., 2]
    frozen = np.zeros((B, k, 6), dtype=bool)
    basis = np.zeros((B, 6, 6))
    for i in range(k):
        for c in range(6):
            on = free[:, i, c]
            if not np.any(on):
                continue
            g = Gc[:, i, :, c]
            g = g / np.maximum(np.linalg.norm(g, axis=1, keepdims=True), 1e-300)
            r = g - np.einsum("bjr,bj->br", basis, np.einsum("bjr,br->bj", basis, g))
            nr = np.linalg.norm(r, axis=1)
            new = on & (nr > REDUNDANT_COLUMN_TOLERANCE)
            frozen[:, i, c] = on & ~new
            slot = np.argmin(np.linalg.norm(basis, axis=2) > 0.0, axis=1)
            rows = np.flatnonzero(new)
            basis[rows, slot[rows]] = r[rows] / nr[rows, None]
    return ~keep | frozen, frozen


#: Largest reduced cost of a redundant free component (dimensionless: moments times their
#: arm).
REDUNDANT_TOLERANCE = 1e-8


def _accept(C, x, Gc, rel, fix, frozen, act, sgn, F_max, k, threads):
    """Acceptance (module docstring) and the suggested active-set change per row."""
    from grasp.solvers.engine._tip_nb import second_order_rows

    B = x.shape[0]
    v = x[:, : 6 * k].reshape(B, k, 6)
    kap = x[:, 6 * k + 6 :].reshape(B, k, 3)
    fz = v[..., 2]
    e, _ = arms(C, fz)
    lim = _limits(C, v, e)
    slack = 1e-12 * _sizes(C, fz) + 1e-13
    violated = ~act & (lim > slack) & ~rel[..., None]
    negative = act & (kap < 0.0)
    converged = np.all(np.isfinite(x), axis=1) & (F_max <= KKT_TOLERANCE)
    ok = converged & np.all(rel | (fz > 0.0), axis=1)
    ok &= ~np.any(violated | negative, axis=(1, 2))
    ok &= _released_ok(C, x, Gc, rel, k)
    # a redundant component held at its start must have zero reduced cost
    z = np.einsum("bkrc,br->bkc", Gc, x[:, 6 * k : 6 * k + 6])
    z[..., 2] += 1.0
    e_c = np.ones((B, k, 6))
    e_c[..., 3:5] = np.where(C["tip"], C["par"][:, 2], 1.0)[:, None]
    e_c[..., 5] = e
    ok &= ~np.any(frozen & (np.abs(z) * e_c > REDUNDANT_TOLERANCE), axis=(1, 2))
    if np.any(ok):
        args = (C["mu"], C["form"], C["par"], C["tor"], C["tip"])
        ok[ok] = second_order_rows(
            np.ascontiguousarray(x[ok]),
            np.ascontiguousarray(Gc[ok]),
            *args,
            np.ascontiguousarray(fix[ok]),
            np.ascontiguousarray(act[ok]),
            np.ascontiguousarray(sgn[ok]),
            k,
            *_nodes(),
            KKT_PENALTY,
            chunks(int(np.count_nonzero(ok)), threads),
        )
    change = converged & ~ok & np.any(violated | negative, axis=(1, 2))
    return ok, change, violated, negative


def _released_ok(C, x, Gc, rel, k):
    """A released contact's reduced cost ``z`` in the dual of its directions at zero force.

    ``μ‖(z_x, z_y, e₀ z_mz)‖ + b |z_mx| ≤ z_fz`` (``e₀`` the zero-force arm; ``m_y``'s limit
    ``a(f) f`` vanishes to first order).
    """
    nu = x[:, 6 * k : 6 * k + 6]
    z = np.einsum("bkrc,br->bkc", Gc, nu)
    z[..., 2] += 1.0
    e0 = np.where(C["tor"], C["zero"], 0.0)
    b = np.where(C["tip"], C["par"][:, 2], 0.0)
    lhs = C["mu"] * np.sqrt(z[..., 0] ** 2 + z[..., 1] ** 2 + (e0 * z[..., 5]) ** 2)
    lhs = lhs + b * np.abs(z[..., 3])
    return np.all(~rel | (lhs <= z[..., 2] + 1e-9), axis=1)


def polish(
    C: dict[str, NDArray],
    G: NDArray[np.float64],
    W: NDArray[np.float64],
    loads: NDArray[np.float64],
    released: NDArray[np.bool_],
    nu0: NDArray[np.float64],
    threads: int = 1,
    active: NDArray[np.bool_] | None = None,
    arm: NDArray[np.float64] | None = None,
) -> TippingRows:
    """Polish (n, K) rows with an active set (module docstring, step 2).

    ``G`` (n, k, 6, 6) grasp maps, ``W`` (n, K, k, 6) starting local wrenches, ``loads``
    (n, K, 6), ``released`` (n, K, k), ``nu0`` (n, K, 6); ``active`` (n, K, k, 3): the
    limits (surface, tipping x, tipping y) first taken as active (default: those ``W``
    uses to within :data:`~grasp.solvers.tolerances.SWEEP_ACTIVE_TOLERANCE` of the exact
    limits); ``arm`` (n, K, k) the arms at ``W``'s normal forces, if the caller has them.
    Returns ``(W, ν, ok (n, K), zero_multiplier (n, K), tipping_active (n, K))``.
    """
    from grasp.solvers.engine._tip_nb import newton_rows

    n, K, k = W.shape[:3]
    B = n * K
    Gc = np.ascontiguousarray(np.repeat(G, K, axis=0) if K > 1 else G)
    w = np.ascontiguousarray(loads.reshape(B, 6))
    rel = np.ascontiguousarray(released.reshape(B, k))
    v = W.reshape(B, k, 6).copy()
    tor, tip = C["tor"], C["tip"]
    keep = np.ones((B, k, 6), dtype=bool)
    keep[..., 5] &= tor
    keep[..., 3:5] &= tip[:, None]
    keep &= ~rel[..., None]
    v = np.where(keep, v, 0.0)
    e = arms(C, v[..., 2])[0] if arm is None else arm.reshape(B, k)
    lim = _limits(C, v, e)
    if active is None:
        act = lim >= -SWEEP_ACTIVE_TOLERANCE * _sizes(C, v[..., 2])
    else:
        act = active.reshape(B, k, 3).copy()
    act &= ~rel[..., None]
    act[..., 1:] &= tip[:, None]
    sgn = np.sign(np.where(v[..., 3:5] == 0.0, 1.0, v[..., 3:5]))
    x0 = np.zeros((B, 9 * k + 6))
    x0[:, : 6 * k] = v.reshape(B, 6 * k)
    x0[:, 6 * k : 6 * k + 6] = np.nan_to_num(nu0.reshape(B, 6))
    _start(C, x0, Gc, v, e, act, sgn, k)
    fix, frozen = _fixed_set(C, Gc, keep, act)
    tgt = np.ascontiguousarray(np.where(fix, v, 0.0).reshape(B, 6 * k))
    x = x0.copy()
    ok = np.zeros(B, dtype=bool)
    todo = np.arange(B)
    args = (C["mu"], C["form"], C["par"], C["tor"], C["tip"])
    for _ in range(ROUNDS + 1):
        xs = np.ascontiguousarray(x[todo])
        ac = np.ascontiguousarray(act[todo])
        fx = np.ascontiguousarray(fix[todo])
        sg = np.ascontiguousarray(sgn[todo])
        F_max = newton_rows(
            xs, Gc[todo], w[todo], *args, fx, tgt[todo], ac, sg, k,
            *_nodes(), KKT_STEPS, KKT_TOLERANCE * 1e-2, chunks(todo.size, threads),
        )  # fmt: skip
        x[todo] = xs
        good, change, violated, negative = _accept(
            C, xs, Gc[todo], rel[todo], fx, frozen[todo], ac, sg, F_max, k, threads
        )
        ok[todo[good]] = True
        redo = todo[change]
        if redo.size == 0:
            break
        vs = xs[change, : 6 * k].reshape(-1, k, 6)
        act[redo] = (act[redo] | violated[change]) & ~negative[change]
        newly = violated[change][..., 1:]
        sgn[redo] = np.where(
            newly, np.sign(np.where(vs[..., 3:5] == 0, 1.0, vs[..., 3:5])), sgn[redo]
        )
        fix[redo], frozen[redo] = _fixed_set(C, Gc[redo], keep[redo], act[redo])
        tgt[redo] = np.where(fix[redo], v[redo], 0.0).reshape(-1, 6 * k)
        sub = x0[redo].copy()
        _start(C, sub, Gc[redo], v[redo], e[redo], act[redo], sgn[redo], k)
        x[redo] = sub
        todo = redo
    vout = x[:, : 6 * k].reshape(B, k, 6)
    kap = x[:, 6 * k + 6 :].reshape(B, k, 3)
    fz = np.maximum(vout[..., 2], 0.0)
    size = np.stack([kap[..., 0] * 2.0 * C["mu"] ** 2 * fz, kap[..., 1], kap[..., 2]], axis=-1)
    # an active limit without a multiplier, or a redundant free component (the optimal
    # wrench is not unique): the gradient is one-sided
    zero = np.any(act & (size < 1e-7), axis=(1, 2)) | np.any(frozen, axis=(1, 2))
    out = np.where(rel[..., None], 0.0, vout)
    tip_on = np.any(act[..., 1:], axis=(1, 2))
    return TippingRows(
        out.reshape(n, K, k, 6),
        x[:, 6 * k : 6 * k + 6].reshape(n, K, 6),
        ok.reshape(n, K),
        zero.reshape(n, K),
        tip_on.reshape(n, K),
    )
