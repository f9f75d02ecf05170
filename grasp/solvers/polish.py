"""Newton polish of the exact KKT system for power-law patches (theory §5, docs/solvers.md).

The sequential conic method (:mod:`grasp.solvers.sequential`) reaches a KKT point of the
exact non-convex problem at a linear rate, one conic program per step. Near the solution
the exact problem is smooth once it is known which contacts press on their friction limit
(*active*), which hold inside it (*inactive*) and which let go (*released*, wrench zero).
Given that guess from one conic program, this module solves the exact KKT conditions by
Newton's method, which converges quadratically, and then certifies the point:

- the KKT residual is below :data:`NEWTON_TOL` (relative to the force scale), and every
  friction and linear limit holds (the exact model is checked again by the caller);
- the multipliers have the right sign (``ν_i ≥ 0`` for active contacts, ``ρ_r ≥ 0`` for
  binding linear limits);
- a released contact is at a local minimum of its own: the reduced cost ``z = ∇L`` of its
  wrench (objective, equilibrium and binding linear limits) must lie in the dual cone of
  its feasible directions at zero force. For a power-law patch these are a point
  contact's (torsion capacity ∝ f^(1+γ)), so ``μ‖z_t‖ ≤ z_z``; a fixed patch keeps its
  torsion, so ``μ‖(z_t, z_t̃)‖ ≤ z_z`` with ``z_t̃`` the scaled torsion's component;
- second-order sufficiency: ``H + ρ AᵀA`` is positive definite (Cholesky) on the free
  components, ``H`` the Hessian of the Lagrangian and ``A`` the active constraints' rows
  scaled to unit size; then ``H`` is positive definite on the tangent space of the active
  constraints and the point is a strict local minimum.

If the guess is wrong, the set is corrected (a negative multiplier makes its contact
inactive or frees its linear limit, a violated limit becomes active, a force driven to zero
releases its contact, a released contact whose reduced cost leaves the dual cone is pressed
again) and Newton restarts; when a pattern repeats, Newton diverges, or after a few rounds
without a certificate the polish gives up and the caller goes on with the sequential
method.

Exact constraint of contact i, in the variables ``v_i = (f_x, f_y, f_z, t)`` with the torsion
scaled as ``m_z = ē_i t`` (``ē_i`` the torsion arm at the starting force):

    q_i(v) = f_x² + f_y² + t² ρ_i(f_z) − μ² f_z² ≤ 0,   ρ_i = (ē_i / e_i(f_z))²,

with ``e_i = c_k c f^γ`` (power law: ``ρ = (f̄/f)^(2γ)``), ``e_i = e`` (fixed patch: ``ρ = 1``),
or no torsion (point contact). ``q_i ≤ 0`` with ``f_z > 0`` is exactly
``‖(f_t, m_z/e(f_z))‖ ≤ μ f_z``.

The Newton iterations run in one compiled CasADi function per number of contacts and of
linear limits (built on first use, 15–80 ms, then kept for the process; each thread
evaluates it through its own buffer). The unknowns are all components and multipliers, and
the pattern enters as masks: a released contact's stationarity rows (and a point contact's
torsion row) are replaced by "this component is zero", an inactive contact's constraint
row and a free linear limit's by "its multiplier is zero"; so one function serves every
pattern. Steps are damped so that pressed normal forces stay positive (at most
:data:`BOUNDARY_FRACTION` of the way to zero).

Scope: objective ``"min_normal_force"``; contacts ``point``, ``fixed_patch`` (ellipsoid) and
``power_law``; joint torque limits, normal-force bounds and the normal-force budget enter as
linear limits ``C w ≤ h`` with their own active set (a negative multiplier frees a limit, a
violated one binds). Other objectives and models use the sequential method. Load cases are
independent (every limit applies to each case's wrenches) and polished one by one.
"""

from __future__ import annotations

import functools
import math
import threading
from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.typing import NDArray
from scipy.linalg import lapack

from grasp.grasping.problem import GraspProblem
from grasp.solvers.conic import Geometry
from grasp.solvers.formulations import formulation_of

#: A contact whose normal force is at most this fraction of the largest one of its load
#: case is taken as released in the first guess (and when Newton drives it there).
RELEASE_FRACTION = 1e-4

#: The KKT residual (stationarity dimensionless, equilibrium and friction rows in N over the
#: force scale) at which a point is accepted.
NEWTON_TOL = 1e-10

#: Newton steps per call of the compiled function, calls per round, rounds, and calls in
#: all per load case (a guess that needs more is left to the sequential steps).
STEPS_PER_CALL = 4
MAX_CALLS = 3
MAX_ROUNDS = 5
MAX_TOTAL_CALLS = 5

#: A KKT residual above this after a call means Newton is diverging from this guess: give up
#: (on the benchmark's grasps no certified solve had more than 3.4 before its last call).
DIVERGED = 100.0

#: Multipliers more negative than this (scaled to a dimensionless size) reject the point.
MULTIPLIER_TOL = 1e-9

#: Fraction of the distance to ``f_z = 0`` a damped Newton step may cover.
BOUNDARY_FRACTION = 0.9


@dataclass(frozen=True)
class Polished:
    """A certified KKT point of the exact problem.

    Attributes:
        wrenches: (K, k, 6) local contact wrenches [N, N·m].
        newton_iterations: Newton steps over all load cases and rounds.
        rounds: Active-set rounds over all load cases (1 per case when the guess was right).
        kkt_residual: Largest scaled KKT residual at the end (stationarity rows are
            dimensionless, equilibrium and friction rows in N over the force scale).
        released: Per load case, the indices of the released contacts (zero wrench).
    """

    wrenches: NDArray[np.float64]
    newton_iterations: int
    rounds: int
    kkt_residual: float
    released: tuple[tuple[int, ...], ...]


def applicable(problem: GraspProblem) -> bool:
    """Whether :func:`polish` handles ``problem`` (see the module docstring's scope)."""
    if problem.objective != "min_normal_force":
        return False
    return all(
        formulation_of(c.wrench_model).polish_constants(c.wrench_model) is not None
        for c in problem.contacts
    )


class _Contacts:
    """Per-contact constants of a problem (plain lists over the k contacts)."""

    def __init__(self, problem: GraspProblem) -> None:
        models = problem.models
        self.k = len(models)
        self.mu = [m.mu for m in models]
        self.torsion = [m.has_torsion for m in models]
        g2, coef, gamma = [], [], []
        for m in models:
            # torsion arm e(f) = coef f^γ (power law), the fixed arm (γ = 0), 1 without torsion
            gam, arm = formulation_of(m).polish_constants(m)
            g2.append(2.0 * gam)
            gamma.append(gam)
            coef.append(arm)
        self.coef, self.gamma = coef, gamma
        # the compiled function's model inputs: 2γ | μ | coefficient | γ | torsion (0/1)
        self.packed = g2 + self.mu + coef + gamma + [float(t) for t in self.torsion]
        self.rows, self.limits = _linear_rows(problem)
        self.p = len(self.limits)


def _linear_rows(problem: GraspProblem) -> tuple[list[float], list[float]]:
    """The problem's linear limits ``C w ≤ h`` on each load case's wrenches, rows of unit size.

    ``C`` (p, k, 4) acts on each contact's ``(f_x, f_y, f_z, m_z)`` (row-major, flattened);
    the rows are the joint torques ``τ_j ≤ τ_hi,j``, ``−τ_j ≤ −τ_lo,j``
    (``τ = Σ_i J_iᵀ [R_i f_i; R_i m_i]``, :attr:`GraspProblem.torque_bounds`),
    the normal-force bounds ``-f_z ≤ -f_min``, ``f_z ≤ f_max``, and the budget ``Σ f_z ≤ B``.
    """
    k = problem.n_contacts
    rows: list[NDArray[np.float64]] = []
    limits: list[float] = []
    if problem.torque_limits is not None:
        T = np.zeros((problem.n_joints, k, 4))
        for i, c in enumerate(problem.contacts):
            J, Rf = c.jacobian, c.frame_world
            T[:, i, :3] = J[:3].T @ Rf
            T[:, i, 3] = J[3:].T @ Rf[:, 2]
        t_lo, t_hi = problem.torque_bounds  # τ_lo ≤ τ ≤ τ_hi (the offset τ_0 included)
        for j in range(problem.n_joints):
            rows += [T[j], -T[j]]
            limits += [float(t_hi[j]), -float(t_lo[j])]
    for i, c in enumerate(problem.contacts):
        lo, hi = c.normal_force_bounds
        e = np.zeros((k, 4))
        e[i, 2] = 1.0
        if lo > 0.0:
            rows.append(-e)
            limits.append(-lo)
        if hi is not None:
            rows.append(e)
            limits.append(hi)
    if problem.normal_force_budget is not None:
        e = np.zeros((k, 4))
        e[:, 2] = 1.0
        rows.append(e)
        limits.append(problem.normal_force_budget)
    flat: list[float] = []
    scaled: list[float] = []
    for r, h in zip(rows, limits, strict=True):
        size = float(np.linalg.norm(r))
        if size == 0.0:  # a joint no contact moves: its limit holds at any force, or at none
            # (an offset beyond its limit), which the conic program has found before a polish
            continue
        flat += (r / size).ravel().tolist()
        scaled.append(h / size)
    return flat, scaled


def polish(
    problem: GraspProblem,
    W0: NDArray[np.float64],
    geometry: Geometry | None = None,
    *,
    checked: bool = False,
) -> Polished | None:
    """Solve the exact KKT system from the guess ``W0`` (K, k, 6) [N, N·m], or None.

    ``W0`` is any point whose released / active / inactive pattern is close to the
    solution's (e.g. the frozen-patch conic program's). None when the problem is outside
    the scope (:func:`applicable`) or no certified point was found; the caller then keeps
    its own method. Pure: safe to call from several threads. ``checked``: the caller has
    already found the problem :func:`applicable`.
    """
    if not checked and not applicable(problem):
        return None
    geo = geometry if geometry is not None else Geometry.of(problem)
    data = _Contacts(problem)
    out = np.zeros_like(W0)
    iters = rounds = 0
    worst = 0.0
    released: list[tuple[int, ...]] = []
    for kk in range(problem.n_cases):
        res = _polish_case(data, geo, W0[kk], geo.loads[kk])
        if res is None:
            return None
        out[kk], n_it, n_rd, r, rel = res
        iters += n_it
        rounds += n_rd
        worst = max(worst, r)
        released.append(rel)
    return Polished(out, iters, rounds, worst, tuple(released))


def _polish_case(data: _Contacts, geo: Geometry, w0: NDArray[np.float64], load):
    """One load case: (wrenches (k, 6), Newton steps, rounds, residual, released) or None."""
    k = data.k
    n = 4 * k
    f0 = w0[:, 2].tolist()
    top = max(f0)
    if not top > 0.0:
        return None
    scale = max(top, *map(abs, load[:3].tolist()))
    p = data.p
    ev = _evaluator(k, p)
    inp, at = ev.inp, ev.at
    # the torsion arm is linearised at the starting force (floored): m_z = ē t, ē = e(f̄)
    inp[at["fbar"] : at["fbar"] + k] = [max(f, 1e-3 * top) for f in f0]
    inp[at["G"] : at["G"] + 36 * k] = geo.G.ravel()
    inp[at["load"] : at["load"] + 6] = load
    inp[at["L"]] = geo.length_scale
    inp[at["model"] : at["model"] + 5 * k] = data.packed
    if p:
        inp[at["C"] : at["C"] + 4 * k * p] = data.rows
        inp[at["h"] : at["h"] + p] = data.limits
    W = w0.ravel().tolist()
    point = [not t for t in data.torsion]
    # the start's torsion was carried by the frozen patch: clip it to the exact limit at the
    # start's own forces (fewer Newton steps: 155 instead of 146 of the benchmark's 200
    # grasps converge in one call)
    for i in range(k):
        fx, fy, f, _, _, mz = W[6 * i : 6 * i + 6]
        if data.torsion[i] and f > 0.0:
            spare = (data.mu[i] * f) ** 2 - fx * fx - fy * fy
            if spare > 0.0:
                limit = math.sqrt(spare) * data.coef[i] * f ** data.gamma[i]
                if abs(mz) > limit:
                    W[6 * i + 5] = math.copysign(limit, mz)

    # the pattern: 0 released, 1 active, 2 inactive; and the linear limits binding at the
    # start (slack below a millionth of the force scale)
    state = [0 if f <= RELEASE_FRACTION * top else 1 for f in f0]
    binding = [False] * p
    if p:
        w4 = w0[:, [0, 1, 2, 5]].ravel()
        slack = np.asarray(data.limits) - np.asarray(data.rows).reshape(p, -1) @ w4
        binding = (slack <= 1e-6 * scale).tolist()
    seen = {(tuple(state), tuple(binding))}
    steps = calls = 0
    for round_ in range(1, MAX_ROUNDS + 1):
        if round_ > 1:
            if (tuple(state), tuple(binding)) in seen:
                return None  # the corrections cycle
            seen.add((tuple(state), tuple(binding)))
        R: list[float] = []
        for i in range(k):
            held = state[i] == 0
            R += (held, held, held, held or point[i])
            if held:
                W[6 * i : 6 * i + 6] = (0.0,) * 6
        inp[at["R"] : at["R"] + n] = R
        inp[at["a"] : at["a"] + k] = [s == 1 for s in state]
        if p:
            inp[at["ac"] : at["ac"] + p] = binding
        err = math.inf
        low: list[int] = []
        for _ in range(MAX_CALLS):
            if calls == MAX_TOTAL_CALLS:
                return None
            calls += 1
            inp[: 6 * k] = W
            out = ev.run()
            steps += STEPS_PER_CALL
            head = out[: ev.n_head].tolist()
            if not all(map(math.isfinite, head)):
                return None
            W = head[: 6 * k]
            fz = W[2::6]
            fmax = max(f for f, s in zip(fz, state, strict=True) if s != 0)
            low = [i for i in range(k) if state[i] != 0 and fz[i] <= RELEASE_FRACTION * fmax]
            if low:
                break
            e_stat, e_eq, e_q, e_rows = head[ev.at_checks : ev.at_checks + 4]
            err = max(e_stat, e_eq / scale, e_q / scale, e_rows / scale)
            if err <= NEWTON_TOL or err > DIVERGED:
                break
        if low:  # a force driven to zero: release the lowest, new round
            state[min(low, key=fz.__getitem__)] = 0
            continue
        if not err <= NEWTON_TOL:
            return None
        # --- certify, or correct the pattern --------------------------------------------
        c0 = ev.at_checks + 4
        sizes, over, gap = (
            head[c0 : c0 + k],
            head[c0 + k : c0 + 2 * k],
            head[c0 + 2 * k : c0 + 3 * k],
        )
        r0 = c0 + 3 * k
        row_sizes, row_over = head[r0 : r0 + p], head[r0 + p : r0 + 2 * p]
        worst = min(range(k), key=sizes.__getitem__)
        if sizes[worst] < -MULTIPLIER_TOL:  # a negative multiplier: that limit is not binding
            state[worst] = 2
            continue
        if p:
            r = min(range(p), key=row_sizes.__getitem__)
            if row_sizes[r] < -MULTIPLIER_TOL:  # a linear limit that is not binding
                binding[r] = False
                continue
        worst = max(range(k), key=over.__getitem__)
        if over[worst] > NEWTON_TOL * scale:  # an inactive limit is violated
            state[worst] = 1
            continue
        if p:
            r = max(range(p), key=row_over.__getitem__)
            if row_over[r] > NEWTON_TOL * scale:  # a linear limit is violated
                binding[r] = True
                continue
        worst = max(range(k), key=gap.__getitem__)
        if gap[worst] > MULTIPLIER_TOL:  # a released contact would rather press
            state[worst] = 1
            W[6 * worst : 6 * worst + 6] = (0.0, 0.0, 0.1 * fmax, 0.0, 0.0, 0.0)
            continue
        # second-order sufficiency: H + ρ AᵀA positive definite on the free components
        # (then the Hessian of the Lagrangian is positive definite on the tangent space)
        _, info = lapack.dpotrf(out[ev.n_head :].reshape(n, n), lower=1)
        if info != 0:
            return None
        Wa = np.array(W).reshape(k, 6)
        Wa[np.abs(Wa) < 1e-15 * scale] = 0.0  # Newton's round-off around exact zeros
        rel = tuple(i for i in range(k) if state[i] == 0)
        return Wa, steps, round_, err * scale, rel
    return None


# --- the compiled Newton function ------------------------------------------------------


#: Weight of the constraint rows in the second-order test ``H + ρ AᵀA ≻ 0``, relative to
#: the largest Hessian entry (rows of A scaled to unit size).
PENALTY = 1e4


#: The compiled function's packed input, in order: name and width for k contacts and p
#: linear limits.
def _input_layout(k: int, p: int = 0) -> list[tuple[str, int]]:
    return [
        ("W", 6 * k),  # local wrenches (k, 6), row-major
        ("G", 36 * k),  # grasp maps (k, 6, 6), row-major
        ("load", 6),
        ("L", 1),
        ("fbar", k),
        ("model", 5 * k),  # 2γ | μ | coefficient | γ | torsion
        ("R", 4 * k),  # 1: component (f_x, f_y, f_z, t) held at zero
        ("a", k),  # 1: active friction limit
        ("C", 4 * k * p),  # linear limits (p, k, 4) on (f_x, f_y, f_z, m_z), row-major
        ("h", p),
        ("ac", p),  # 1: binding linear limit
    ]


@functools.lru_cache(maxsize=32)
def _newton_function(k: int, steps: int, p: int = 0, linsol: str = "qr") -> ca.Function:
    """Least-squares multipliers, then ``steps`` damped Newton steps on the masked KKT system.

    One packed input (:func:`_input_layout`). One packed output: ``W`` (k, 6) at the end |
    ``y = (λ, ν)`` | max |stationarity|, max |E v − d|, max |q_i|/(2 μ_i f_i) over active
    contacts | ``ν_i 2 μ_i f_i`` (active, else 0) | ``q_i/(2 μ_i f_i)`` (inactive, else −1) |
    ``μ‖z_t‖ − z_z`` with ``z = e_z + E_iᵀλ`` (released, else −1) | ``H + ρ AᵀA`` (4k × 4k,
    column-major; held components: identity). The variables are ``v_i = (f_x, f_y, f_z, t)``
    with ``m_z = ē_i t``, ``ē_i = e_i(f̄_i)``; equilibrium moment rows are divided by L.
    """
    n, m = 4 * k, 6 + k + p
    P = ca.SX.sym("P", sum(w for _, w in _input_layout(k, p)))
    part, at = {}, 0
    for name, width in _input_layout(k, p):
        part[name] = P[at : at + width]
        at += width
    W, G, load, L, fb = part["W"], part["G"], part["load"], part["L"], part["fbar"]
    g2, mu, coef, gam, tors = (part["model"][j * k : (j + 1) * k] for j in range(5))
    R, a = part["R"], part["a"]
    h, ac = part["h"], part["ac"]
    ebar = tors * coef * fb**gam
    inv_e = tors / (ebar + (1.0 - tors))  # 1/ē, 0 without torsion
    rows = ca.vertcat(1.0, 1.0, 1.0, 1.0 / L, 1.0 / L, 1.0 / L)  # moment rows over L
    cols = []
    v0 = []
    for i in range(k):
        Gi = ca.reshape(G[36 * i : 36 * (i + 1)], 6, 6).T  # row-major input
        cols += [Gi[:, 0] * rows, Gi[:, 1] * rows, Gi[:, 2] * rows, Gi[:, 5] * ebar[i] * rows]
        v0 += [W[6 * i], W[6 * i + 1], W[6 * i + 2], W[6 * i + 5] * inv_e[i]]
    # the linear limits in the scaled variables: the m_z column times ē
    col_scale = ca.vertcat(*[ca.vertcat(1.0, 1.0, 1.0, ebar[i]) for i in range(k)])
    Cs_value = ca.reshape(part["C"], n, p).T @ ca.diag(col_scale) if p else ca.SX(0, n)
    setup = ca.Function(
        "setup", [P], [ca.horzcat(*cols), -load * rows, ca.vertcat(*v0), ebar, Cs_value]
    )
    # the per-step functions take E, d, ē and the scaled limits as inputs (made once a call)
    E = ca.SX.sym("E", 6, n)
    d = ca.SX.sym("d", 6)
    ebar = ca.SX.sym("ebar", k)
    Cs = ca.SX.sym("Cs", p, n)

    v = ca.SX.sym("v", n)
    y = ca.SX.sym("y", m)
    c = ca.DM.zeros(n)
    c[2::4] = 1.0
    Rz = ca.vertcat(*[R[4 * i + 2] for i in range(k)])
    fz = ca.vertcat(*[v[4 * i + 2] for i in range(k)]) + Rz  # 1 where released
    qs = []
    for i in range(k):
        fx, fy, t = v[4 * i], v[4 * i + 1], v[4 * i + 3]
        qs.append(fx * fx + fy * fy + t * t * (fb[i] / fz[i]) ** g2[i] - (mu[i] * fz[i]) ** 2)
    q = ca.vertcat(*qs)
    lam, nu, rho = y[:6], y[6 : 6 + k], y[6 + k :]
    row_gap = Cs @ v - h  # ≤ 0 when the linear limits hold
    Lag = ca.dot(c, v) + ca.dot(lam, E @ v - d) + ca.dot(nu, a * q) + ca.dot(rho, ac * row_gap)
    grad = ca.gradient(Lag, v)
    F = ca.vertcat(
        (1.0 - R) * grad + R * v,
        E @ v - d,
        a * q + (1.0 - a) * nu,
        ac * row_gap + (1.0 - ac) * rho,
    )
    u = ca.vertcat(v, y)
    params = [P, E, d, Cs]
    kkt = ca.Function("kkt", [u, *params], [F, ca.jacobian(F, u)])
    # least-squares multipliers at v: min ‖(1-R)(c + Eᵀλ + Σ a_i ν_i ∇q_i + Σ ac_r ρ_r C_r)‖,
    # the multipliers of inactive limits zero
    B = (1.0 - R) * ca.horzcat(E.T, ca.jacobian(a * q, v).T, (ca.diag(ac) @ Cs).T)
    reg = ca.diag(ca.vertcat(ca.DM.zeros(6), 1.0 - a, 1.0 - ac))
    y_ls = ca.solve(B.T @ B + reg, -(B.T @ ((1.0 - R) * c)))
    init = ca.Function("init", [v, *params], [y_ls])
    # the damped step u + α du: pressed normal forces move at most BOUNDARY_FRACTION of the
    # way to zero
    du = ca.SX.sym("du", n + m)
    alpha = ca.SX(1.0)
    for i in range(k):
        f, df = u[4 * i + 2], du[4 * i + 2]
        shrink = ca.logic_and(df < 0.0, R[4 * i + 2] < 0.5)
        alpha = ca.fmin(
            alpha, ca.if_else(shrink, BOUNDARY_FRACTION * f / ca.fmax(-df, 1e-300), 1.0)
        )
    damp = ca.Function("damp", [u, du, P], [u + alpha * du])
    # the checks at the end
    two_mu_f = 2.0 * mu * fz
    free = 1.0 - R
    Hf = ca.diag(free) @ ca.hessian(Lag, v)[0] @ ca.diag(free)
    A = ca.vertcat(E, ca.diag(a / two_mu_f) @ ca.jacobian(q, v), ca.diag(ac) @ Cs)
    A = A @ ca.diag(free)
    test = Hf + PENALTY * ca.fmax(ca.mmax(ca.fabs(Hf)), 1e-300) * (A.T @ A) + ca.diag(R)
    gaps = []
    for i in range(k):
        # a released contact's reduced cost (no friction term: its limit is masked). At zero
        # force a power-law patch has no torsion capacity to first order (∝ f^(1+γ)), so
        # the feasible directions are a point contact's; a fixed patch keeps its torsion
        # (the cone ‖(f_t, t)‖ ≤ μ f_z in the scaled variables), so its torsion enters
        zx, zy, zz, zt = grad[4 * i], grad[4 * i + 1], grad[4 * i + 2], grad[4 * i + 3]
        fixed_arm = ca.if_else(g2[i] > 0.0, 0.0, tors[i])
        gaps.append(mu[i] * ca.sqrt(zx * zx + zy * zy + fixed_arm * zt * zt) - zz)
    inactive = (1.0 - a) * (1.0 - Rz)
    W_end = []
    for i in range(k):
        W_end += [v[4 * i], v[4 * i + 1], v[4 * i + 2], 0.0, 0.0, v[4 * i + 3] * ebar[i]]
    row_checks = (
        [ca.mmax(ca.fabs(ac * row_gap)), ac * rho, (1.0 - ac) * row_gap - ac] if p else [ca.SX(0.0)]
    )
    final = ca.Function(
        "final",
        [u, *params, ebar],
        [
            ca.vertcat(
                *W_end,
                y,
                ca.mmax(ca.fabs(F[:n])),
                ca.mmax(ca.fabs(F[n : n + 6])),
                ca.mmax(ca.fabs(a * q / two_mu_f)),
                row_checks[0],
                a * nu * two_mu_f,
                inactive * q / two_mu_f - (1.0 - inactive),
                Rz * ca.vertcat(*gaps) - (1.0 - Rz),
                *row_checks[1:],
                ca.vec(ca.densify(test)),
            )
        ],
    )

    PM = ca.MX.sym("P", P.shape[0])
    EM, dM, vM, eM, CM = setup(PM)
    pM = [PM, EM, dM, CM]
    uu = ca.vertcat(vM, init(vM, *pM))
    for _ in range(steps):
        Fv, Jv = kkt(uu, *pM)
        uu = damp(uu, -ca.solve(Jv, Fv, linsol), PM)
    return ca.Function("polish_newton", [PM], [final(uu, *pM, eM)])


class _Evaluator:
    """A buffer-bound call of the compiled function (one per thread, contact and limit count)."""

    def __init__(self, k: int, p: int = 0) -> None:
        fn = _newton_function(k, STEPS_PER_CALL, p)
        self.inp = np.zeros(fn.size1_in(0))
        self._out = np.zeros(fn.size1_out(0))
        self._buf, self._trigger = fn.buffer()
        self._buf.set_arg(0, memoryview(self.inp))
        self._buf.set_res(0, memoryview(self._out))
        self.at: dict[str, int] = {}
        pos = 0
        for name, width in _input_layout(k, p):
            self.at[name] = pos
            pos += width
        self.at_checks = 6 * k + 6 + k + p  # after W and y
        self.n_head = self.at_checks + 4 + 3 * k + 2 * p  # then the (4k)² second-order test

    def run(self) -> NDArray[np.float64]:
        """Evaluate at the current input; the packed output (owned by this evaluator)."""
        self._trigger()
        return self._out


_local = threading.local()


def _evaluator(k: int, p: int = 0) -> _Evaluator:
    """The calling thread's evaluator for ``k`` contacts and ``p`` linear limits."""
    table = getattr(_local, "table", None)
    if table is None:
        table = _local.table = {}
    ev = table.get((k, p))
    if ev is None:
        ev = table[(k, p)] = _Evaluator(k, p)
    return ev
