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

#: Newton steps per call of the compiled function, calls per round, and rounds.
STEPS_PER_CALL = 4
MAX_CALLS = 3
MAX_ROUNDS = 5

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
        self.mu2 = [m.mu * m.mu for m in models]
        self.torsion = [m.has_torsion for m in models]
        self.g2 = [2.0 * m.gamma if isinstance(m, PowerLawPatch) else 0.0 for m in models]
        self.gamma = [m.gamma if isinstance(m, PowerLawPatch) else 0.0 for m in models]
        # torsion arm e(f) = coef f^γ (power law) or the fixed arm (γ = 0); 1 without torsion
        self.coef = [
            m.coefficient if isinstance(m, PowerLawPatch) else getattr(m, "arm", 1.0)
            for m in models
        ]


def polish(
    problem: GraspProblem, W0: NDArray[np.float64], geometry: Geometry | None = None
) -> Polished | None:
    """Solve the exact KKT system from the guess ``W0`` (K, k, 6) [N, N·m], or None.

    ``W0`` is any point whose released / active / inactive pattern is close to the
    solution's (e.g. the frozen-patch conic program's). None when the problem is outside
    the scope (:func:`applicable`) or no certified point was found; the caller then keeps
    its own method. Pure: safe to call from several threads.
    """
    if not applicable(problem):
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
    n, m = 4 * k, 6 + k
    rows = w0.tolist()
    f0 = [r[2] for r in rows]
    top = max(f0)
    if not top > 0.0:
        return None
    scale = max(top, float(np.abs(load[:3]).max()))
    # linearisation constants: ē at the starting force (floored), m_z = ē t
    fbar = [max(f, 1e-3 * top) for f in f0]
    ebar = [data.coef[i] * fbar[i] ** data.gamma[i] if data.torsion[i] else 0.0 for i in range(k)]
    v = np.array(
        [[r[0], r[1], r[2], r[5] / e if e > 0.0 else 0.0] for r, e in zip(rows, ebar, strict=True)]
    )
    L = geo.length_scale
    # equilibrium rows, moments over L: E v = d (no torsion column for point contacts)
    Ek = np.empty((6, k, 4))
    Ek[:, :, :3] = geo.G[:, :, :3].transpose(1, 0, 2)
    Ek[:, :, 3] = geo.G[:, :, 5].T * np.array(ebar)
    Ek[3:] /= L
    d = -np.asarray(load, dtype=float)
    d[3:] /= L
    ev = _evaluator(k)
    inp = ev.inp
    inp[ev.at_E : ev.at_E + 6 * n] = Ek.reshape(6, n).ravel(order="F")
    inp[ev.at_d : ev.at_d + 6] = d
    inp[ev.at_p : ev.at_p + k] = fbar
    inp[ev.at_p + k : ev.at_p + 2 * k] = data.g2
    inp[ev.at_p + 2 * k : ev.at_p + 3 * k] = data.mu
    point = [not t for t in data.torsion]

    # the pattern: 0 released, 1 active, 2 inactive
    state = [0 if f <= RELEASE_FRACTION * top else 1 for f in f0]
    x = v.ravel().tolist()
    steps = 0
    for round_ in range(1, MAX_ROUNDS + 1):
        R: list[float] = []
        for i in range(k):
            held = state[i] == 0
            R += (held, held, held, held or point[i])
        x = [0.0 if r else xi for xi, r in zip(x, R, strict=True)]
        inp[ev.at_R : ev.at_R + n] = R
        inp[ev.at_a : ev.at_a + k] = [s == 1 for s in state]
        err = math.inf
        low: list[int] = []
        for _ in range(MAX_CALLS):
            inp[:n] = x
            out = ev.run()
            steps += STEPS_PER_CALL
            head = out[: ev.at_checks_end].tolist()
            x = head[:n]
            if not all(map(math.isfinite, head)):
                return None
            fz = x[2::4]
            fmax = max(f for f, s in zip(fz, state, strict=True) if s != 0)
            low = [i for i in range(k) if state[i] != 0 and fz[i] <= RELEASE_FRACTION * fmax]
            if low:
                break
            e_stat, e_eq, e_q = head[n + m : n + m + 3]
            err = max(e_stat, e_eq / scale, e_q / scale)
            if err <= NEWTON_TOL:
                break
        if low:  # forces driven to zero: release them, new round
            for i in low:
                state[i] = 0
            continue
        if not err <= NEWTON_TOL:
            return None
        # --- certify, or correct the pattern --------------------------------------------
        at = n + m + 3
        sizes, over, gap = head[at : at + k], head[at + k : at + 2 * k], head[at + 2 * k :]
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
            x[4 * worst : 4 * worst + 4] = (0.0, 0.0, 0.1 * fmax, 0.0)
            continue
        # second-order sufficiency: H + ρ AᵀA positive definite on the free components
        # (then the Hessian of the Lagrangian is positive definite on the tangent space)
        _, info = lapack.dpotrf(out[ev.at_checks_end :].reshape(n, n), lower=1)
        if info != 0:
            return None
        W = np.zeros((k, 6))
        xa = np.array(x).reshape(k, 4)
        W[:, :3] = xa[:, :3]
        W[:, 5] = xa[:, 3] * np.array(ebar)
        rel = tuple(i for i in range(k) if state[i] == 0)
        W[list(rel)] = 0.0
        W[np.abs(W) < 1e-15 * scale] = 0.0  # Newton's round-off around exact zeros
        return W, steps, round_, err * scale, rel
    return None


# --- the compiled Newton function ------------------------------------------------------


#: Weight of the constraint rows in the second-order test ``H + ρ AᵀA ≻ 0``, relative to
#: the largest Hessian entry (rows of A scaled to unit size).
PENALTY = 1e4


@functools.lru_cache(maxsize=16)
def _newton_function(k: int, steps: int, linsol: str = "qr") -> ca.Function:
    """Least-squares multipliers, then ``steps`` damped Newton steps on the masked KKT system.

    One packed input: ``v (4k) | E (6 × 4k, column-major) | d (6) | f̄ (k) | 2γ (k) | μ (k)
    | R (4k) | a (k)``, with ``R`` = 1 for components held at zero and ``a`` = 1 for active
    contacts. One packed output: ``v | y = (λ, ν) | max |stationarity|, max |E v − d|,
    max |q_i|/(2 μ_i f_i) over active contacts | ν_i 2 μ_i f_i (active, else 0) |
    q_i/(2 μ_i f_i) (inactive, else −1) | μ‖z_t‖ − z_z with z = e_z + E_iᵀλ (released,
    else −1) | H + ρ AᵀA (4k × 4k, column-major; held components: identity)``.
    """
    n, m = 4 * k, 6 + k
    v = ca.SX.sym("v", n)
    y = ca.SX.sym("y", m)
    E = ca.SX.sym("E", 6, n)
    d = ca.SX.sym("d", 6)
    fb, g2, mu = ca.SX.sym("fb", k), ca.SX.sym("g2", k), ca.SX.sym("mu", k)
    R = ca.SX.sym("R", n)
    a = ca.SX.sym("a", k)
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
    grad = ca.gradient(Lag, v)
    F = ca.vertcat((1.0 - R) * grad + R * v, E @ v - d, a * q + (1.0 - a) * nu)
    u = ca.vertcat(v, y)
    J = ca.jacobian(F, u)
    params = [E, d, fb, g2, mu, R, a]
    kkt = ca.Function("kkt", [u, *params], [F, J])
    # least-squares multipliers at v: min ‖(1-R)(c + Eᵀλ + Σ a_i ν_i ∇q_i)‖, ν_inactive = 0
    B = (1.0 - R) * ca.horzcat(E.T, ca.jacobian(a * q, v).T)
    reg = ca.diag(ca.vertcat(ca.DM.zeros(6), 1.0 - a))
    init = ca.Function("init", [v, *params], [ca.solve(B.T @ B + reg, -(B.T @ ((1.0 - R) * c)))])
    # the checks at the end
    two_mu_f = 2.0 * mu * fz
    free = 1.0 - R
    H = ca.hessian(Lag, v)[0]
    A = ca.vertcat(E, ca.diag(a / two_mu_f) @ ca.jacobian(q, v)) @ ca.diag(free)
    Hf = ca.diag(free) @ H @ ca.diag(free)
    rho = PENALTY * ca.fmax(ca.mmax(ca.fabs(Hf)), 1e-300)
    test = Hf + rho * (A.T @ A) + ca.diag(R)
    z_t = []
    for i in range(k):
        zx = ca.dot(E[:, 4 * i], lam)
        zy = ca.dot(E[:, 4 * i + 1], lam)
        zz = 1.0 + ca.dot(E[:, 4 * i + 2], lam)
        z_t.append(mu[i] * ca.sqrt(zx * zx + zy * zy) - zz)
    released = Rz
    inactive = (1.0 - a) * (1.0 - Rz)
    checks = ca.vertcat(
        ca.mmax(ca.fabs(F[:n])),
        ca.mmax(ca.fabs(F[n : n + 6])),
        ca.mmax(ca.fabs(a * q / two_mu_f)),
        a * nu * two_mu_f,
        inactive * q / two_mu_f - (1.0 - inactive),
        released * ca.vertcat(*z_t) - (1.0 - released),
        ca.vec(ca.densify(test)),
    )
    final = ca.Function("checks", [u, *params], [checks])

    # the damped step u + α du: pressed normal forces move at most BOUNDARY_FRACTION of the
    # way to zero
    du_s = ca.SX.sym("du", n + m)
    alpha = ca.SX(1.0)
    for i in range(k):
        f, df = u[4 * i + 2], du_s[4 * i + 2]
        shrink = ca.logic_and(df < 0.0, R[4 * i + 2] < 0.5)
        alpha = ca.fmin(
            alpha, ca.if_else(shrink, BOUNDARY_FRACTION * f / ca.fmax(-df, 1e-300), 1.0)
        )
    damp = ca.Function("damp", [u, du_s, R], [u + alpha * du_s])

    size = n + 6 * n + 6 + 3 * k + n + k
    P = ca.MX.sym("P", size)
    parts, at = [], 0
    for width in (n, 6 * n, 6, k, k, k, n, k):
        parts.append(P[at : at + width])
        at += width
    vM, EM, dM, fbM, g2M, muM, RM, aM = parts
    pM = [ca.reshape(EM, 6, n), dM, fbM, g2M, muM, RM, aM]
    uu = ca.vertcat(vM, init(vM, *pM))
    for _ in range(steps):
        Fv, Jv = kkt(uu, *pM)
        uu = damp(uu, -ca.solve(Jv, Fv, linsol), RM)
    return ca.Function("polish_newton", [P], [ca.vertcat(uu, final(uu, *pM))])


class _Evaluator:
    """A buffer-bound call of the compiled function (one per thread and contact count)."""

    def __init__(self, k: int) -> None:
        n = 4 * k
        fn = _newton_function(k, STEPS_PER_CALL)
        self.inp = np.zeros(fn.size1_in(0))
        self._out = np.zeros(fn.size1_out(0))
        self._buf, self._trigger = fn.buffer()
        self._buf.set_arg(0, memoryview(self.inp))
        self._buf.set_res(0, memoryview(self._out))
        self.at_E = n
        self.at_d = n + 6 * n
        self.at_p = self.at_d + 6
        self.at_R = self.at_p + 3 * k
        self.at_a = self.at_R + n
        self.at_checks_end = n + (6 + k) + 3 + 3 * k  # then the n x n second-order test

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
