"""Newton polish of the exact KKT system for power-law patches (THEORY §5, docs/solvers.md).

The sequential conic method (:mod:`grasp.solvers.sequential`) reaches a KKT point of the
exact non-convex problem at a linear rate, one conic program per step. Near the solution
the exact problem is smooth once it is known which contacts press on their friction limit
(*active*), which hold inside it (*inactive*) and which let go (*released*, wrench zero).
Given that guess from one conic program, this module solves the exact KKT conditions by
Newton's method, which converges quadratically, and then certifies the point:

- every friction limit holds (the exact model, checked again by the caller);
- the multipliers have the right sign (``ν_i ≥ 0`` for active contacts);
- a released contact is at a local minimum of its own: with the patch gone, its first-order
  feasible directions are those of a point contact (torsion capacity ∝ f^(1+γ)), so the
  reduced cost ``z = e_z + G_iᵀλ`` of its force must lie in the dual friction cone,
  ``μ‖z_t‖ ≤ z_f``;
- second-order sufficiency: the KKT matrix has inertia ``(n, m, 0)`` (the Hessian of the
  Lagrangian is positive definite on the tangent space of the active constraints), so the
  point is a strict local minimum.

If the guess is wrong, the set is corrected (a negative multiplier makes its contact
inactive, a violated inactive limit makes it active, a force driven to zero releases its
contact, a released contact whose reduced cost leaves the dual cone is pressed again) and
Newton restarts; after a few rounds without a certificate the polish gives up and the
caller goes on with the sequential method.

Exact constraint of contact i, in the variables ``v_i = (f_x, f_y, f_z, t)`` with the torsion
scaled as ``m_z = ē_i t`` (``ē_i`` the torsion arm at the starting force):

    q_i(v) = f_x² + f_y² + t² ρ_i(f_z) − μ² f_z² ≤ 0,   ρ_i = (ē_i / e_i(f_z))²,

with ``e_i = c_k c f^γ`` (power law: ``ρ = (f̄/f)^(2γ)``), ``e_i = e`` (fixed patch: ``ρ = 1``),
or no torsion (point contact). ``q_i ≤ 0`` with ``f_z > 0`` is exactly
``‖(f_t, m_z/e(f_z))‖ ≤ μ f_z``.

The Newton iterations run in one compiled CasADi function per number of contacts (built
on first use, about 20 ms, then kept for the process): the unknowns are all components and
multipliers, and the pattern enters as masks (a released contact's, or a point contact's
torsion, stationarity row is replaced by "this component is zero"; an inactive contact's
constraint row by "its multiplier is zero"), so one function serves every pattern. Steps
are damped so that pressed normal forces stay positive (at most :data:`BOUNDARY_FRACTION`
of the way to zero).

Scope: objective ``"min_normal_force"``; contacts ``point``, ``fixed_patch`` (ellipsoid) and
``power_law``; no torque limits, force bounds or normal-force budget (the caller uses the
sequential method for everything else). Load cases are independent and polished one by one.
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

from grasp.contact.models import FixedPatch, PointContact, PowerLawPatch
from grasp.grasping.problem import GraspProblem
from grasp.solvers.conic import Geometry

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
    if problem.torque_limits is not None or problem.normal_force_budget is not None:
        return False
    for c in problem.contacts:
        if tuple(c.normal_force_bounds) != (0.0, None):
            return False
        m = c.wrench_model
        if isinstance(m, FixedPatch):
            if m.coupling != "ellipsoid":
                return False
        elif not isinstance(m, (PointContact, PowerLawPatch)):
            return False
    return True


class _Contacts:
    """Per-contact constants of a problem (plain lists over the k contacts)."""

    def __init__(self, problem: GraspProblem) -> None:
        models = problem.models
        self.k = len(models)
        self.mu = [m.mu for m in models]
        self.torsion = [m.has_torsion for m in models]
        g2, coef, gamma = [], [], []
        for m in models:
            power = type(m) is PowerLawPatch
            gam = m.gamma if power else 0.0
            g2.append(2.0 * gam)
            gamma.append(gam)
            # torsion arm e(f) = coef f^γ (power law) or the fixed arm (γ = 0); 1 otherwise
            coef.append(m.coefficient if power else getattr(m, "arm", 1.0))
        self.coef, self.gamma = coef, gamma
        # the compiled function's model inputs: 2γ | μ | coefficient | γ | torsion (0/1)
        self.packed = g2 + self.mu + coef + gamma + [float(t) for t in self.torsion]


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
    ev = _evaluator(k)
    inp, at = ev.inp, ev.at
    # the torsion arm is linearised at the starting force (floored): m_z = ē t, ē = e(f̄)
    inp[at["fbar"] : at["fbar"] + k] = [max(f, 1e-3 * top) for f in f0]
    inp[at["G"] : at["G"] + 36 * k] = geo.G.ravel()
    inp[at["load"] : at["load"] + 6] = load
    inp[at["L"]] = geo.length_scale
    inp[at["model"] : at["model"] + 5 * k] = data.packed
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

    # the pattern: 0 released, 1 active, 2 inactive
    state = [0 if f <= RELEASE_FRACTION * top else 1 for f in f0]
    seen = {tuple(state)}
    steps = calls = 0
    for round_ in range(1, MAX_ROUNDS + 1):
        if round_ > 1:
            if tuple(state) in seen:
                return None  # the corrections cycle
            seen.add(tuple(state))
        R: list[float] = []
        for i in range(k):
            held = state[i] == 0
            R += (held, held, held, held or point[i])
            if held:
                W[6 * i : 6 * i + 6] = (0.0,) * 6
        inp[at["R"] : at["R"] + n] = R
        inp[at["a"] : at["a"] + k] = [s == 1 for s in state]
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
            e_stat, e_eq, e_q = head[ev.at_checks : ev.at_checks + 3]
            err = max(e_stat, e_eq / scale, e_q / scale)
            if err <= NEWTON_TOL or err > DIVERGED:
                break
        if low:  # a force driven to zero: release the lowest, new round
            state[min(low, key=fz.__getitem__)] = 0
            continue
        if not err <= NEWTON_TOL:
            return None
        # --- certify, or correct the pattern --------------------------------------------
        c0 = ev.at_checks + 3
        sizes, over, gap = head[c0 : c0 + k], head[c0 + k : c0 + 2 * k], head[c0 + 2 * k :]
        worst = min(range(k), key=sizes.__getitem__)
        if sizes[worst] < -MULTIPLIER_TOL:  # a negative multiplier: that limit is not binding
            state[worst] = 2
            continue
        worst = max(range(k), key=over.__getitem__)
        if over[worst] > NEWTON_TOL * scale:  # an inactive limit is violated
            state[worst] = 1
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


#: The compiled function's packed input, in order: name and width for k contacts.
def _input_layout(k: int) -> list[tuple[str, int]]:
    return [
        ("W", 6 * k),  # local wrenches (k, 6), row-major
        ("G", 36 * k),  # grasp maps (k, 6, 6), row-major
        ("load", 6),
        ("L", 1),
        ("fbar", k),
        ("model", 5 * k),  # 2γ | μ | coefficient | γ | torsion
        ("R", 4 * k),  # 1: component (f_x, f_y, f_z, t) held at zero
        ("a", k),  # 1: active friction limit
    ]


@functools.lru_cache(maxsize=16)
def _newton_function(k: int, steps: int, linsol: str = "qr") -> ca.Function:
    """Least-squares multipliers, then ``steps`` damped Newton steps on the masked KKT system.

    One packed input (:func:`_input_layout`). One packed output: ``W`` (k, 6) at the end |
    ``y = (λ, ν)`` | max |stationarity|, max |E v − d|, max |q_i|/(2 μ_i f_i) over active
    contacts | ``ν_i 2 μ_i f_i`` (active, else 0) | ``q_i/(2 μ_i f_i)`` (inactive, else −1) |
    ``μ‖z_t‖ − z_z`` with ``z = e_z + E_iᵀλ`` (released, else −1) | ``H + ρ AᵀA`` (4k × 4k,
    column-major; held components: identity). The variables are ``v_i = (f_x, f_y, f_z, t)``
    with ``m_z = ē_i t``, ``ē_i = e_i(f̄_i)``; equilibrium moment rows are divided by L.
    """
    n, m = 4 * k, 6 + k
    P = ca.SX.sym("P", sum(w for _, w in _input_layout(k)))
    part, at = {}, 0
    for name, width in _input_layout(k):
        part[name] = P[at : at + width]
        at += width
    W, G, load, L, fb = part["W"], part["G"], part["load"], part["L"], part["fbar"]
    g2, mu, coef, gam, tors = (part["model"][j * k : (j + 1) * k] for j in range(5))
    R, a = part["R"], part["a"]
    ebar = tors * coef * fb**gam
    inv_e = tors / (ebar + (1.0 - tors))  # 1/ē, 0 without torsion
    rows = ca.vertcat(1.0, 1.0, 1.0, 1.0 / L, 1.0 / L, 1.0 / L)  # moment rows over L
    cols = []
    v0 = []
    for i in range(k):
        Gi = ca.reshape(G[36 * i : 36 * (i + 1)], 6, 6).T  # row-major input
        cols += [Gi[:, 0] * rows, Gi[:, 1] * rows, Gi[:, 2] * rows, Gi[:, 5] * ebar[i] * rows]
        v0 += [W[6 * i], W[6 * i + 1], W[6 * i + 2], W[6 * i + 5] * inv_e[i]]
    setup = ca.Function("setup", [P], [ca.horzcat(*cols), -load * rows, ca.vertcat(*v0), ebar])
    # the per-step functions take E, d and ē as inputs (computed once per call)
    E = ca.SX.sym("E", 6, n)
    d = ca.SX.sym("d", 6)
    ebar = ca.SX.sym("ebar", k)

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
    lam, nu = y[:6], y[6:]
    Lag = ca.dot(c, v) + ca.dot(lam, E @ v - d) + ca.dot(nu, a * q)
    F = ca.vertcat((1.0 - R) * ca.gradient(Lag, v) + R * v, E @ v - d, a * q + (1.0 - a) * nu)
    u = ca.vertcat(v, y)
    kkt = ca.Function("kkt", [u, P, E, d], [F, ca.jacobian(F, u)])
    # least-squares multipliers at v: min ‖(1-R)(c + Eᵀλ + Σ a_i ν_i ∇q_i)‖, ν_inactive = 0
    B = (1.0 - R) * ca.horzcat(E.T, ca.jacobian(a * q, v).T)
    reg = ca.diag(ca.vertcat(ca.DM.zeros(6), 1.0 - a))
    y_ls = ca.solve(B.T @ B + reg, -(B.T @ ((1.0 - R) * c)))
    init = ca.Function("init", [v, P, E], [y_ls])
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
    A = ca.vertcat(E, ca.diag(a / two_mu_f) @ ca.jacobian(q, v)) @ ca.diag(free)
    test = Hf + PENALTY * ca.fmax(ca.mmax(ca.fabs(Hf)), 1e-300) * (A.T @ A) + ca.diag(R)
    gaps = []
    for i in range(k):
        zx, zy = ca.dot(E[:, 4 * i], lam), ca.dot(E[:, 4 * i + 1], lam)
        gaps.append(mu[i] * ca.sqrt(zx * zx + zy * zy) - (1.0 + ca.dot(E[:, 4 * i + 2], lam)))
    inactive = (1.0 - a) * (1.0 - Rz)
    W_end = []
    for i in range(k):
        W_end += [v[4 * i], v[4 * i + 1], v[4 * i + 2], 0.0, 0.0, v[4 * i + 3] * ebar[i]]
    final = ca.Function(
        "final",
        [u, P, E, d, ebar],
        [
            ca.vertcat(
                *W_end,
                y,
                ca.mmax(ca.fabs(F[:n])),
                ca.mmax(ca.fabs(F[n : n + 6])),
                ca.mmax(ca.fabs(a * q / two_mu_f)),
                a * nu * two_mu_f,
                inactive * q / two_mu_f - (1.0 - inactive),
                Rz * ca.vertcat(*gaps) - (1.0 - Rz),
                ca.vec(ca.densify(test)),
            )
        ],
    )

    PM = ca.MX.sym("P", P.shape[0])
    EM, dM, vM, eM = setup(PM)
    uu = ca.vertcat(vM, init(vM, PM, EM))
    for _ in range(steps):
        Fv, Jv = kkt(uu, PM, EM, dM)
        uu = damp(uu, -ca.solve(Jv, Fv, linsol), PM)
    return ca.Function("polish_newton", [PM], [final(uu, PM, EM, dM, eM)])


class _Evaluator:
    """A buffer-bound call of the compiled function (one per thread and contact count)."""

    def __init__(self, k: int) -> None:
        fn = _newton_function(k, STEPS_PER_CALL)
        self.inp = np.zeros(fn.size1_in(0))
        self._out = np.zeros(fn.size1_out(0))
        self._buf, self._trigger = fn.buffer()
        self._buf.set_arg(0, memoryview(self.inp))
        self._buf.set_res(0, memoryview(self._out))
        self.at: dict[str, int] = {}
        pos = 0
        for name, width in _input_layout(k):
            self.at[name] = pos
            pos += width
        self.at_checks = 6 * k + 6 + k  # after W and y
        self.n_head = self.at_checks + 3 + 3 * k  # then the (4k)² second-order test

    def run(self) -> NDArray[np.float64]:
        """Evaluate at the current input; the packed output (owned by this evaluator)."""
        self._trigger()
        return self._out


_local = threading.local()


def _evaluator(k: int) -> _Evaluator:
    """The calling thread's evaluator for ``k`` contacts."""
    table = getattr(_local, "table", None)
    if table is None:
        table = _local.table = {}
    ev = table.get(k)
    if ev is None:
        ev = table[k] = _Evaluator(k)
    return ev
