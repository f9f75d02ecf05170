"""The batched Newton polish of the exact KKT system at an active set (theory §5, §8).

One polish for every contact kind the batched engine takes: point contacts, fixed
ellipsoidal patches and power-law disks (the exact power-law path,
:mod:`grasp.solvers.engine.exact`, and the gradients of convex templates) and
hemicylinders (:mod:`grasp.solvers.engine.tipping`); the first three are the case without
tipping rows.

An interior-point iterate stops a little inside the cones, and its multipliers carry the
error of the last step (about 1e-5 relative on the benchmark's grasps: fine for the
objective, too coarse for a gradient checked to 1e-5). Given which limits a contact
presses on (*active*), which it holds inside and which contacts let go (*released*), the
exact KKT conditions are smooth, and Newton's method from the iterate converges
quadratically. Per grasp and load case the unknowns are the six local wrench components of
every contact, ``ν`` (6) and eleven multipliers per contact (the limit surface, the two
tipping limits and the eight coupling rows of a hemicylinder's contact wrench cone,
:func:`grasp.contact.patch.rectangle_coupling_rows`); the residual, its Jacobian, the
Newton steps and the second-order test run row by row in compiled code
(:mod:`grasp.solvers.engine._kkt_nb`, whose docstring writes the constraints).

The active set: the limits the start uses to within ``active_tolerance`` (or the caller's
``active``). A row whose Newton point violates an inactive limit, or has a negative
multiplier on an active one, gets that limit added or dropped and is polished again (up to
:data:`~grasp.solvers.tolerances.KKT_ROUNDS` times). A row is accepted (``ok``) with the
KKT residual below :data:`~grasp.solvers.tolerances.KKT_TOLERANCE`, every multiplier
``≥ 0``, every inactive limit satisfied, pressed contacts with ``f_z > 0``, released
contacts at a minimum of their own (reduced cost in the dual of the feasible directions at
zero force, to within :data:`~grasp.solvers.tolerances.MULTIPLIER_TOL`, the CasADi
polish's rule), redundant free components with zero reduced cost, and, unless every
contact's limit is convex (a constant arm, no tipping), a positive definite reduced
Hessian (the second-order test of both polishes, penalty
:data:`~grasp.solvers.tolerances.SECOND_ORDER_PENALTY`: a strict local minimum).
Otherwise the caller keeps its own answer for the row.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from grasp.solvers.engine.slots import COUPLING, LIMITS
from grasp.solvers.engine.threads import available_threads, chunks
from grasp.solvers.formulations import formulation_of
from grasp.solvers.tolerances import (
    IPM_MAX_ITER,
    IPM_TOLERANCE,
    KKT_ACTIVE_TOLERANCE,
    KKT_PENALTY,
    KKT_ROUNDING,
    KKT_ROUNDS,
    KKT_STEPS,
    KKT_TOLERANCE,
    LIMIT_SLACK_ABS,
    LIMIT_SLACK_REL,
    MIN_ARM_FORCE,
    MIN_PATCH_FORCE,
    MULTIPLIER_TOL,
    REDUNDANT_COLUMN_TOLERANCE,
    REDUNDANT_TOLERANCE,
    SMALL_MULTIPLIER,
)

if TYPE_CHECKING:
    from grasp.contact.models import ContactModel

#: The polish's arm forms (:mod:`grasp.solvers.engine._kkt_nb`; compiled arms in
#: :mod:`grasp.solvers.engine._arm_nb`).
FORMS = {"power": 0, "rectangle-hertz": 1, "rectangle-uniform": 2}


class ContactArrays(NamedTuple):
    """Per-contact constants of the polish (and the hemicylinder sweeps), k entries each."""

    mu: NDArray[np.float64]  #: friction coefficients
    form: NDArray[np.int64]  #: arm forms (:data:`FORMS`)
    par: NDArray[np.float64]  #: (k, 3) the forms' parameters
    tor: NDArray[np.bool_]  #: whether the contact transmits ``m_z``
    tip: NDArray[np.bool_]  #: whether it transmits ``(m_x, m_y)`` (tipping limits)
    zero: NDArray[np.float64]  #: the zero-force arm [m]

    @property
    def convex(self) -> bool:
        """Whether every limit is convex (a constant arm, no tipping): no second-order test."""
        return bool(np.all((self.form == 0) & (self.par[:, 1] == 0.0)) and not np.any(self.tip))


class PolishedRows(NamedTuple):
    """What :func:`polish` returns: per (grasp, case) row, polished wrenches and checks."""

    wrenches: NDArray[np.float64]  #: (n, K, k, 6) local contact wrenches [N, N·m]
    multipliers: NDArray[np.float64]  #: (n, K, 6) equilibrium multipliers ν
    ok: NDArray[np.bool_]  #: (n, K) certified KKT points
    zero_multiplier: NDArray[np.bool_]  #: (n, K) an active limit with a ~zero multiplier
    tipping_active: NDArray[np.bool_]  #: (n, K) a tipping limit or coupling row binds


def contact_arrays(models: Sequence[ContactModel]) -> ContactArrays | None:
    """The polish's constants of ``models``, or None if a contact is not polished here.

    From each formulation's :meth:`~grasp.solvers.formulations.base.Formulation.polish_law`.
    """
    laws = [formulation_of(m).polish_law(m) for m in models]
    if any(law is None or law.form not in FORMS for law in laws):
        return None
    return ContactArrays(
        np.array([m.mu for m in models], dtype=float),
        np.array([FORMS[law.form] for law in laws], dtype=np.int64),
        np.array([law.params for law in laws], dtype=float),
        np.array([law.torsion for law in laws]),
        np.array([law.tipping for law in laws]),
        np.array([law.zero_arm for law in laws], dtype=float),
    )


def power_arrays(models: Sequence[ContactModel]) -> ContactArrays | None:
    """:func:`contact_arrays` when no contact has tipping limits (the power-law case), else None.

    Point contacts, fixed ellipsoidal patches and power-law disks: the exact power-law path
    (:mod:`grasp.solvers.engine.exact`) and the gradients' polish of convex templates.
    """
    C = contact_arrays(models)
    return None if C is None or np.any(C.tip) else C


def nodes() -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The 96-point Gauss rule of the Hertz rectangle's arm (nodes, weights)."""
    from grasp.contact.patch import _gauss_sine_nodes

    t, w = _gauss_sine_nodes(96)
    return np.ascontiguousarray(t), np.ascontiguousarray(w)


def arms(
    C: ContactArrays, F: NDArray[np.float64], threads: int | None = None
) -> tuple[NDArray, NDArray]:
    """``(e, de/df)`` of every contact at normal forces ``F`` (..., k) [N] (clipped > 0).

    The power law ``C f^γ`` in numpy (the same numbers as the kernel's :func:`arm`); the
    rectangles' arms compiled (``threads``: the most numba threads, default all).
    """
    f = np.maximum(F, MIN_ARM_FORCE)
    if np.all(C.form == 0):
        e = C.par[:, 0] * f ** C.par[:, 1]
        return e, C.par[:, 1] * e / f
    from grasp.solvers.engine._arm_nb import arm_table

    k = F.shape[-1]
    f = np.ascontiguousarray(f.reshape(-1, k))
    e, e1 = arm_table(C.form, C.par, f, *nodes(), chunks(f.shape[0], threads))
    return e.reshape(F.shape), e1.reshape(F.shape)


def _limits(C, v, e):
    """Constraint values (B, k, :data:`LIMITS`) [N]; ``-inf`` where a contact has none.

    ``‖(f_t, m_z/e)‖ − μ f_z``, ``|m_x|/b − f_z``, ``(|m_y| − a f_z)/b`` and the coupling
    rows over ``b`` (:func:`grasp.contact.patch.rectangle_coupling_rows`).
    """
    from grasp.contact.patch import rectangle_coupling_rows

    fz = v[..., 2]
    tor, tip, par = C.tor, C.tip, C.par
    t = np.where(tor, v[..., 5] / e, 0.0)
    r = np.sqrt(v[..., 0] ** 2 + v[..., 1] ** 2 + t * t)
    out = np.full((*v.shape[:2], LIMITS), -np.inf)
    out[..., 0] = r - C.mu * fz
    if not np.any(tip):
        return out
    b = np.where(tip, par[:, 2], 1.0)
    a = np.where(tip, par[:, 0] * np.maximum(fz, 0.0) ** par[:, 1], 0.0)
    out[..., 1] = np.where(tip, np.abs(v[..., 3]) / b - fz, -np.inf)
    out[..., 2] = np.where(tip, (np.abs(v[..., 4]) - a * fz) / b, -np.inf)
    for q, row in enumerate(rectangle_coupling_rows(a, b, C.mu)):
        val = sum(c * v[..., j] for j, c in enumerate(row)) / b
        out[..., COUPLING + q] = np.where(tip, val, -np.inf)
    return out


def _sizes(C, fz):
    """Size of each limit (B, k, :data:`LIMITS`) [N].

    ``μ f_z``, ``f_z``, ``a(f_z) f_z/b`` and ``μ f_z`` for each coupling row.
    """
    f = np.maximum(fz, 0.0)
    par = C.par
    b = np.where(C.tip, par[:, 2], 1.0)
    a = np.where(C.tip, par[:, 0] * f ** par[:, 1], 0.0)
    mf = C.mu * f
    return np.stack([mf, f, a * f / b] + [mf] * (LIMITS - COUPLING), axis=-1)


def _corners(act):
    """Drop the ``m_y`` tipping limit where it is implied by three other active limits.

    At a corner of the contact wrench cone the coupling rows of signs ``(s1, s2, −1)`` and
    ``(−s1, −s2, +1)`` sum to the two tipping limits: the four gradients are dependent (a
    singular KKT system), so the ``m_y`` limit is left out (the sequential polish's rule).
    ``act`` (B, k, :data:`LIMITS`) is changed in place.
    """
    q = act[..., COUPLING : COUPLING + 4] & act[..., COUPLING + 7 : COUPLING + 3 : -1]
    act[..., 2] &= ~(act[..., 1] & np.any(q, axis=-1))


def _reduced_cost(Gc, nu):
    """``z = e_z + G_iᵀν`` (B, k, 6): each contact's reduced cost (∂J/∂v_i = e_z)."""
    z = np.matmul(nu[:, None, None, :], Gc)[..., 0, :]
    z[..., 2] += 1.0
    return z


def _start(C, x, Gc, v, e, act, sgn, k):
    """Multipliers ``κ`` at the start ``x`` from the stationarity rows at ``x``'s ``ν``.

    A tipping limit's from the row of ``m_x`` or ``m_y`` (its only multiplier there), the
    limit surface's ``κ_φ`` from the row of ``f_z`` given those. (Measured on the
    benchmark's 1000 power-law rows: 980 certified from this start, 975 from least squares
    on the rows of ``f_t, m_z``; the hemicylinder rows the same answers either way.)
    """
    z = _reduced_cost(Gc, x[:, 6 * k : 6 * k + 6])
    b = np.where(C.tip, C.par[:, 2], 1.0)
    kx = np.where(act[..., 1], -b * sgn[..., 0] * z[..., 3], 0.0)
    ky = np.where(act[..., 2], -b * sgn[..., 1] * z[..., 4], 0.0)
    # (a coupling row's multiplier starts at zero: Newton's first step, linear in the
    # multipliers, sets it)
    # ∂/∂f_z of φ (−2μ²f_z − 2 m_z² e'/e³, e'/e = γ/f for the power law; a rectangle's
    # arm term is left out) and of the tipping limits (−1, −c(1+γ)f^γ/b)
    f = np.maximum(v[..., 2], MIN_PATCH_FORCE)
    power = C.tor & (C.form == 0)
    m2e2 = np.where(power, v[..., 5] ** 2 / (e * e), 0.0)
    gf = -2.0 * C.mu**2 * v[..., 2] - 2.0 * m2e2 * C.par[:, 1] / f
    ty = np.where(C.tip, -C.par[:, 0] / b * (1.0 + C.par[:, 1]) * f ** C.par[:, 1], 0.0)
    # a row without normal force has gf ~ 0 and its quotient overflows to inf (the value
    # is kept as it was; only numpy's RuntimeWarning, which reached synthesis users, is not)
    with np.errstate(over="ignore"):
        k0 = -(z[..., 2] - kx + ky * ty) / np.minimum(gf, -1e-300)
    kap = np.zeros(act.shape)
    kap[..., 0], kap[..., 1], kap[..., 2] = k0, kx, ky
    x[:, 6 * k + 6 :] = np.where(act, kap, 0.0).reshape(x.shape[0], LIMITS * k)


def _fixed_set(Gc, keep, act):
    """Components held fixed in the polish (B, k, 6), and which of them are redundant.

    Fixed: those a contact does not transmit and every component of a released contact
    (``keep`` False), held at zero; and *redundant* free components, held at their start.
    A component is free when no active limit involves it (its stationarity row is
    ``(e_z + G_iᵀν)_c = 0``, its column only in equilibrium); free columns that are linear
    combinations of earlier free ones (rank test in unit-scaled columns, contact by
    contact; compiled, :func:`grasp.solvers.engine._kkt_nb.held_components`) make the KKT
    matrix singular: the optimal wrench is then not unique (as for the tipping moments
    ``m_x`` of hemicylinders whose x axes are coplanar, or two inactive contacts), and
    holding them leaves the others' stationarity, which implies theirs.
    """
    from grasp.solvers.engine._kkt_nb import held_components

    fix = np.empty(keep.shape, dtype=bool)
    frozen = np.empty(keep.shape, dtype=bool)
    held_components(
        np.ascontiguousarray(Gc),
        np.ascontiguousarray(keep),
        np.ascontiguousarray(act),
        REDUNDANT_COLUMN_TOLERANCE,
        fix,
        frozen,
    )
    return fix, frozen


def _accept(C, x, Gc, rel, fix, frozen, act, sgn, F_max, k, threads):
    """Acceptance (module docstring) and the suggested active-set change per row."""
    from grasp.solvers.engine._kkt_nb import second_order_rows

    B = x.shape[0]
    v = x[:, : 6 * k].reshape(B, k, 6)
    kap = x[:, 6 * k + 6 :].reshape(B, k, LIMITS)
    fz = v[..., 2]
    e, _ = arms(C, fz, threads)
    lim = _limits(C, v, e)
    slack = LIMIT_SLACK_REL * _sizes(C, fz) + LIMIT_SLACK_ABS
    violated = ~act & (lim > slack) & ~rel[..., None]
    negative = act & (kap < 0.0)
    converged = np.all(np.isfinite(x), axis=1) & (F_max <= KKT_TOLERANCE)
    ok = converged & np.all(rel | (fz > 0.0), axis=1)
    ok &= ~np.any(violated | negative, axis=(1, 2))
    z = _reduced_cost(Gc, x[:, 6 * k : 6 * k + 6])
    ok &= _released_ok(C, z, rel)
    # a redundant component held at its start must have zero reduced cost
    e_c = np.ones((B, k, 6))
    e_c[..., 3:5] = np.where(C.tip, C.par[:, 2], 1.0)[:, None]
    e_c[..., 5] = e
    ok &= ~np.any(frozen & (np.abs(z) * e_c > REDUNDANT_TOLERANCE), axis=(1, 2))
    if np.any(ok) and not C.convex:
        sel = slice(None) if np.all(ok) else ok  # every row: views, not copies
        ok[sel] = second_order_rows(
            np.ascontiguousarray(x[sel]),
            np.ascontiguousarray(Gc[sel]),
            C.mu,
            C.form,
            C.par,
            C.tor,
            C.tip,
            np.ascontiguousarray(fix[sel]),
            np.ascontiguousarray(act[sel]),
            np.ascontiguousarray(sgn[sel]),
            k,
            *nodes(),
            MIN_PATCH_FORCE,
            KKT_PENALTY,
            KKT_ROUNDING,
            chunks(int(np.count_nonzero(ok)), threads),
        )
    change = converged & ~ok & np.any(violated | negative, axis=(1, 2))
    return ok, change, violated, negative


def _released_ok(C, z, rel):
    """Released contacts' reduced costs ``z`` (B, k, 6) in the dual of their feasible cones.

    ``μ‖(z_x, z_y, e₀ z_mz)‖ + b |z_mx| ≤ z_fz`` (``e₀`` the zero-force arm: the fixed arm of
    a fixed patch, 0 for a power-law disk, whose torsion capacity grows as ``f^(1+γ)``;
    ``m_y``'s limit ``a(f) f`` vanishes to first order): the dual of the cone of the limit
    surface and ``|m_x| ≤ b f_z``, enough for every kind. A hemicylinder's feasible
    directions are fewer (its coupling rows at ``a = 0`` cut them): where this test fails,
    :func:`_released_cwc` decides with them.
    """
    e0 = np.where(C.tor, C.zero, 0.0)
    b = np.where(C.tip, C.par[:, 2], 0.0)
    lhs = C.mu * np.sqrt(z[..., 0] ** 2 + z[..., 1] ** 2 + (e0 * z[..., 5]) ** 2)
    lhs = lhs + b * np.abs(z[..., 3])
    good = ~rel | (lhs <= z[..., 2] + MULTIPLIER_TOL)
    ask = ~good & C.tip & np.all(good | C.tip, axis=1, keepdims=True)
    if np.any(ask):
        good[ask] = _released_cwc(C, z, ask)
    return np.all(good, axis=1)


def _released_cwc(C, z, ask):
    """Whether ``min_d zᵀd ≥ −MULTIPLIER_TOL`` over a released hemicylinder's directions.

    ``ask`` (B, k): the (row, contact) pairs. The feasible directions at zero force, with
    ``d_z = 1``: ``‖(d_x, d_y, d_mz/e₀)‖ ≤ μ``, ``|d_mx| ≤ b``, ``d_my = 0`` (its limit
    ``a(f) f`` vanishes to first order) and the coupling rows at ``a = 0``,
    ``|b d_x − μ d_mx| − μ b ≤ d_mz ≤ μ b − |b d_x + μ d_mx|``. One small conic program
    per pair on the batched interior-point core: the cones ``(μ, d_x, d_y, d_mz/e₀)``,
    ``(b, d_mx)`` and four slacks of the coupling rows; the lower of its primal and dual
    objectives decides (solved to 10 × :data:`~grasp.solvers.tolerances.IPM_TOLERANCE`: at
    the sweeps' own tolerance a few of these small degenerate programs end in numerical
    trouble, measured on 60 random reduced costs; a pair it does not solve is not accepted).
    """
    from grasp.solvers.engine._ipm import IpmStatus, solve_batch

    rows, cols = np.nonzero(ask)
    n = rows.size
    mu, b, e0 = C.mu[cols], C.par[cols, 2], C.zero[cols]
    zz = z[rows, cols]
    A = np.zeros((n, 6, 24))
    rhs = np.zeros((n, 6))
    A[:, 0, 0] = 1.0  # u₀ of the limit surface's cone = μ
    rhs[:, 0] = mu
    A[:, 1, 4] = 1.0  # u₀ of the m_x cone = b
    rhs[:, 1] = b
    for q, (s1, sg) in enumerate(((1.0, -1.0), (-1.0, -1.0), (1.0, 1.0), (-1.0, 1.0))):
        # slack = −(s1 b d_x − μ b + σ (s1 μ d_mx + d_mz)) ≥ 0
        A[:, 2 + q, 8 + 4 * q] = 1.0
        A[:, 2 + q, 1] = s1 * b
        A[:, 2 + q, 5] = sg * s1 * mu
        A[:, 2 + q, 3] = sg * e0
        rhs[:, 2 + q] = mu * b
    c = np.zeros((n, 24))
    c[:, 1], c[:, 2], c[:, 3], c[:, 5] = zz[:, 0], zz[:, 1], e0 * zz[:, 5], zz[:, 3]
    U, Y, _, status, _ = solve_batch(
        np.ascontiguousarray(A), rhs, c, 1e1 * IPM_TOLERANCE, IPM_MAX_ITER, 1
    )
    pobj = np.sum(c * U, axis=1)
    dobj = np.sum(rhs * Y, axis=1)
    low = np.minimum(pobj, dobj)
    return (status == IpmStatus.SOLVED) & (low + zz[:, 2] >= -MULTIPLIER_TOL)


def polish(
    C: ContactArrays,
    G: NDArray[np.float64],
    W: NDArray[np.float64],
    loads: NDArray[np.float64],
    released: NDArray[np.bool_],
    nu0: NDArray[np.float64],
    threads: int | None = None,
    active: NDArray[np.bool_] | None = None,
    arm: NDArray[np.float64] | None = None,
    active_tolerance: float = KKT_ACTIVE_TOLERANCE,
) -> PolishedRows:
    """Polish (n, K) rows with an active set (module docstring).

    Args:
        C: The k contacts' constants (:func:`contact_arrays`).
        G: (n, k, 6, 6) grasp maps.
        W: (n, K, k, 6) starting local wrenches [N, N·m].
        loads: (n, K, 6) loads [N, N·m].
        released: (n, K, k) contacts treated as released.
        nu0: (n, K, 6) starting equilibrium multipliers.
        threads: The most numba threads per kernel call (default: all).
        active: (n, K, k, 3) or (n, K, k, :data:`LIMITS`) the limits (surface, tipping x,
            tipping y, then the coupling rows) first taken as active (with 3, the coupling
            rows those ``W`` uses to within ``active_tolerance``); default: every limit
            ``W`` uses to within ``active_tolerance``.
        arm: (n, K, k) the arms at ``W``'s normal forces [m], if the caller has them.
        active_tolerance: A limit ``W`` uses to at least 1 − this (relative to its size)
            is first taken as active, when ``active`` is None.

    Returns:
        :class:`PolishedRows`: polished wrenches and multipliers where ``ok``; whether an
        active limit has a ~zero multiplier or a free component is redundant (a degenerate
        optimum: the optimal wrench or active set is not unique), and whether a tipping
        limit binds.
    """
    from grasp.solvers.engine._kkt_nb import newton_rows

    if threads is None:
        threads = available_threads()
    n, K, k = W.shape[:3]
    B = n * K
    Gc = np.ascontiguousarray(np.repeat(G, K, axis=0) if K > 1 else G)
    w = np.ascontiguousarray(loads.reshape(B, 6))
    rel = np.ascontiguousarray(released.reshape(B, k))
    v = W.reshape(B, k, 6).copy()
    keep = np.ones((B, k, 6), dtype=bool)
    keep[..., 5] &= C.tor
    keep[..., 3:5] &= C.tip[:, None]
    keep &= ~rel[..., None]
    v = np.where(keep, v, 0.0)
    e = arms(C, v[..., 2], threads)[0] if arm is None else arm.reshape(B, k)
    lim = _limits(C, v, e)
    act = lim >= -active_tolerance * _sizes(C, v[..., 2])
    if active is not None:
        given = active.reshape(B, k, -1)
        act[..., : given.shape[-1]] = given
    act &= ~rel[..., None]
    act[..., 1:] &= C.tip[:, None]
    _corners(act)
    sgn = np.sign(np.where(v[..., 3:5] == 0.0, 1.0, v[..., 3:5]))
    x0 = np.zeros((B, (6 + LIMITS) * k + 6))
    x0[:, : 6 * k] = v.reshape(B, 6 * k)
    x0[:, 6 * k : 6 * k + 6] = np.nan_to_num(nu0.reshape(B, 6))
    _start(C, x0, Gc, v, e, act, sgn, k)
    fix, frozen = _fixed_set(Gc, keep, act)
    tgt = np.ascontiguousarray(np.where(fix, v, 0.0).reshape(B, 6 * k))
    x = x0.copy()
    ok = np.zeros(B, dtype=bool)
    todo = np.arange(B)
    args = (C.mu, C.form, C.par, C.tor, C.tip)
    for _ in range(KKT_ROUNDS + 1):
        sel = slice(None) if todo.size == B else todo  # every row: views, not copies
        xs = np.ascontiguousarray(x[sel])
        ac = np.ascontiguousarray(act[sel])
        fx = np.ascontiguousarray(fix[sel])
        sg = np.ascontiguousarray(sgn[sel])
        F_max = newton_rows(
            xs, Gc[sel], w[sel], *args, fx, tgt[sel], ac, sg, k,
            *nodes(), MIN_PATCH_FORCE, KKT_STEPS, KKT_TOLERANCE * 1e-2,
            chunks(todo.size, threads),
        )  # fmt: skip
        x[sel] = xs
        good, change, violated, negative = _accept(
            C, xs, Gc[sel], rel[sel], fx, frozen[sel], ac, sg, F_max, k, threads
        )
        ok[todo[good]] = True
        redo = todo[change]
        if redo.size == 0:
            break
        vs = xs[change, : 6 * k].reshape(-1, k, 6)
        sub_act = (act[redo] | violated[change]) & ~negative[change]
        _corners(sub_act)
        act[redo] = sub_act
        newly = violated[change][..., 1:3]
        sgn[redo] = np.where(
            newly, np.sign(np.where(vs[..., 3:5] == 0, 1.0, vs[..., 3:5])), sgn[redo]
        )
        fix[redo], frozen[redo] = _fixed_set(Gc[redo], keep[redo], act[redo])
        tgt[redo] = np.where(fix[redo], v[redo], 0.0).reshape(-1, 6 * k)
        sub = x0[redo].copy()
        _start(C, sub, Gc[redo], v[redo], e[redo], act[redo], sgn[redo], k)
        x[redo] = sub
        todo = redo
    vout = x[:, : 6 * k].reshape(B, k, 6)
    kap = x[:, 6 * k + 6 :].reshape(B, k, LIMITS)
    fz = np.maximum(vout[..., 2], 0.0)
    size = kap.copy()
    size[..., 0] *= 2.0 * C.mu**2 * fz
    # an active limit without a multiplier, or a redundant free component (the optimal
    # wrench is not unique): the gradient is one-sided
    zero = np.any(act & (size < SMALL_MULTIPLIER), axis=(1, 2)) | np.any(frozen, axis=(1, 2))
    out = np.where(rel[..., None], 0.0, vout)
    tip_on = np.any(act[..., 1:], axis=(1, 2))  # a tipping limit or coupling row
    return PolishedRows(
        out.reshape(n, K, k, 6),
        x[:, 6 * k : 6 * k + 6].reshape(n, K, 6),
        ok.reshape(n, K),
        zero.reshape(n, K),
        tip_on.reshape(n, K),
    )
