"""CasADi + IPOPT on the exact (non-convex) contact constraints (theory §5, approach b).

The second-order cones are written in smooth form, ``μ f_z - sqrt(‖f_t‖² + (m_z/e(f_z))²
+ δ²) ≥ 0`` (δ = :data:`DELTA_FRACTION` of the force scale; the squared form
``μ² f_z² - ‖·‖² ≥ 0`` was tried first and is inaccurate in newtons at small ``f_z``), with
``f_z ≥ ε`` (:data:`EPS_FRACTION` of the force scale, so that ``f_z^γ`` is
differentiable); tipping ``b f_z ∓ m_x ≥ 0``, ``a(f_z) f_z ∓ m_y ≥ 0``.
Variables are scaled as in the conic programs (``m_z/e_ref``, ``m_x/b``, ``m_y/b``).

IPOPT finds a local solution of the NLP. It is started either from the sequential solution
(``warm_start=True``, default; then it mostly confirms it) or from a cold point (all
normal forces equal, no tangential load). Where it converges it reaches the sequential
method's optimum (tests: relative 1e-6 in the objective); it does not always converge,
which is why the sequential method is the default for variable patches (docs/solvers.md
gives the rates measured by the tests).

Each contact's rows come from its formulation (:mod:`grasp.solvers.formulations`).
Hemicylinder torsion arms are :func:`grasp.contact.patch.rectangle_torsion_arm` on CasADi
symbols: Hertz (the 96-point Gauss-Legendre rule) and uniform pressure (closed form); other
profiles are not supported here.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from grasp.grasping.problem import GraspProblem
from grasp.solvers import conic
from grasp.solvers.clarabel import finish
from grasp.solvers.formulations import formulation_of
from grasp.solvers.solution import CHECK_TOL, Solution

#: Lower bound on every normal force, as a fraction of the problem's force scale.
EPS_FRACTION = 1e-9

#: Smoothing of the cones: ``μ f_z ≥ sqrt(‖·‖² + δ²)`` (conservative by δ at the apex),
#: δ this fraction of the force scale.
DELTA_FRACTION = 1e-9

#: IPOPT options used unless overridden (``ipopt.`` prefix as CasADi expects).
IPOPT_OPTIONS: dict[str, Any] = {
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "ipopt.tol": 1e-11,
    "ipopt.constr_viol_tol": 1e-11,
    "ipopt.max_iter": 500,
    "print_time": False,
}


@dataclass
class _Nlp:
    """The NLP as it is built: variables with bounds and start, constraints with bounds."""

    xs: list = field(default_factory=list)
    lbx: list = field(default_factory=list)
    ubx: list = field(default_factory=list)
    x0: list = field(default_factory=list)
    g: list = field(default_factory=list)
    lbg: list = field(default_factory=list)
    ubg: list = field(default_factory=list)

    def rows(self, expr: Any, lo: list, hi: list) -> None:
        """Add constraints ``lo ≤ expr ≤ hi``."""
        if isinstance(expr, list):
            self.g.extend(expr)
        else:
            self.g.append(expr)
        self.lbg += lo
        self.ubg += hi

    def scalar(self, name: str, guess: float) -> Any:
        """A free scalar variable started at ``guess``."""
        var = ca.SX.sym(name)
        self.lbx.append(-ca.inf)
        self.ubx.append(ca.inf)
        self.x0.append(guess)
        return var


@dataclass
class _Scales:
    """Per-contact variable scales: ``m_x = b u_x``, ``m_y = b u_y``, ``m_z = e t``."""

    e_ref: list[float]
    b_ref: list[float]
    forms: list
    eps: float
    delta: float
    f_cold: float

    @classmethod
    def of(cls, problem: GraspProblem, scale: float) -> _Scales:
        models = problem.models
        f_cold = scale / (problem.n_contacts * min(m.mu for m in models))
        forms = [formulation_of(m) for m in models]
        return cls(
            e_ref=[m.torsion_arm(f_cold) if m.has_torsion else 0.0 for m in models],
            b_ref=[m.half_length if f.tipping else 0.0 for m, f in zip(models, forms, strict=True)],
            forms=forms,
            eps=EPS_FRACTION * scale,
            delta=DELTA_FRACTION * scale,
            f_cold=f_cold,
        )

    def local(self, i: int, v: Any) -> list:
        """The local wrench of contact ``i`` from its variables ``v``."""
        b, e = self.b_ref[i], self.e_ref[i]
        return [v[0], v[1], v[2], b * v[3], b * v[4], e * v[5]]


def _contact_block(nlp: _Nlp, sc: _Scales, name: str, i: int, c: Any, w: Any) -> list:
    """Variables and exact constraints of contact ``i`` (started at wrench ``w`` or cold)."""
    m = c.wrench_model
    v = ca.SX.sym(name, 6)
    lo, hi = c.normal_force_bounds
    eps, b, e = sc.eps, sc.b_ref[i], sc.e_ref[i]
    f_lo = max(eps, lo) if hi is None else min(max(eps, lo), hi)  # an upper bound below ε
    lb = [-ca.inf, -ca.inf, f_lo, -ca.inf, -ca.inf, -ca.inf]
    ub = [ca.inf, ca.inf, hi if hi is not None else ca.inf, ca.inf, ca.inf, ca.inf]
    if w is not None:
        guess = [
            w[0],
            w[1],
            max(w[2], eps),
            w[3] / b if b else 0.0,
            w[4] / b if b else 0.0,
            w[5] / e if e else 0.0,
        ]
    else:
        guess = [0.0, 0.0, max(sc.f_cold, lo), 0.0, 0.0, 0.0]
    for j in range(6):
        if j not in m.selection:
            lb[j] = ub[j] = 0.0
            guess[j] = 0.0
    nlp.xs.append(v)
    nlp.lbx += lb
    nlp.ubx += ub
    nlp.x0 += guess
    tangential = v[0] * v[0] + v[1] * v[1] + sc.delta * sc.delta
    rows_i = sc.forms[i].casadi_rows(m, v, v[2], tangential, e)
    nlp.rows(rows_i, [0.0] * len(rows_i), [ca.inf] * len(rows_i))
    return sc.local(i, v)


def _case_rows(nlp: _Nlp, problem: GraspProblem, kk: int, lam_k: list, s_var, z_var) -> Any:
    """Equilibrium, torque limits, budget and epigraph rows of load case ``kk``; its effort."""
    L = problem.length_scale
    rows = np.array([1.0, 1.0, 1.0, 1.0 / L, 1.0 / L, 1.0 / L])
    total = ca.DM.zeros(6) * 0
    tau = ca.DM.zeros(problem.n_joints) if problem.has_hand else None
    for i, c in enumerate(problem.contacts):
        lam = ca.vertcat(*lam_k[i])
        total = total + ca.DM(rows[:, None] * problem.contact_map(i)) @ lam
        if tau is not None:
            R = c.frame_world
            B = np.zeros((6, 6))
            B[:3, :3] = R
            B[3:, 3:] = R
            tau = tau + ca.DM(c.jacobian.T @ B) @ lam
    w = ca.DM(rows * problem.external_wrenches[kk])
    total = total + (s_var * w if s_var is not None else w)
    nlp.rows(total, [0.0] * 6, [0.0] * 6)
    effort = 0
    if tau is not None:
        if problem.torque_limits is not None:
            # |τ + τ_0| ≤ τ_max as (τ + τ_0)/τ_max ∈ [−1, 1] (GraspProblem.torque_bounds)
            nj = problem.n_joints
            offset = problem.joint_torque_offset
            total = tau if offset is None else tau + ca.DM(offset)
            nlp.rows(total / ca.DM(problem.torque_limits), [-1.0] * nj, [1.0] * nj)
        effort = ca.sumsqr(tau)
    fz_case = [lam[2] for lam in lam_k]
    if problem.normal_force_budget is not None:
        nlp.rows(sum(fz_case), [-ca.inf], [problem.normal_force_budget])
    if z_var is not None:
        for fz in fz_case:
            nlp.rows(z_var - fz, [0.0], [ca.inf])
    return effort


def _status(status: str) -> str:
    """IPOPT's return status in the vocabulary of :func:`grasp.solvers.clarabel.finish`."""
    raw = {
        "Solve_Succeeded": "Solved",
        "Solved_To_Acceptable_Level": "AlmostSolved",
        "Infeasible_Problem_Detected": "IpoptInfeasible",
    }.get(status, status)
    if raw == "IpoptInfeasible":
        raw = f"IPOPT: {status} (local infeasibility, not a certificate)"
    return raw


def solve_ipopt(
    problem: GraspProblem,
    *,
    warm_start: bool = True,
    initial: Solution | None = None,
    check_tol: float = CHECK_TOL,
    options: dict[str, Any] | None = None,
    cold_factor: float = 1.0,
) -> Solution:
    """Solve with IPOPT on the exact constraints.

    Args:
        problem: Any problem.
        warm_start: Start from the sequential solution (computed unless ``initial`` is
            given); False starts cold.
        initial: A solution to start from.
        check_tol: Tolerance of the exact check [N].
        options: CasADi/IPOPT options overriding :data:`IPOPT_OPTIONS`.
        cold_factor: A cold start's normal forces are this times the default cold force
            (the force scale over the number of contacts and the least μ): the starts of
            :func:`grasp.solvers.fallback.rescue_failed`.

    ``extras["point"]`` holds IPOPT's last point ``(wrenches (K, k, 6), scale)`` whatever
    its status (a failed run's least violation is read from it).
    """
    t0 = time.perf_counter()
    sc = _Scales.of(problem, conic.force_scale_of(problem))
    sc.f_cold *= float(cold_factor)
    K, k = problem.n_cases, problem.n_contacts
    if warm_start and initial is None:
        from grasp.solvers.sequential import solve_sequential

        initial = solve_sequential(problem, check_tol=check_tol)
    start = initial.wrenches_local if initial is not None and initial.has_point else None

    nlp = _Nlp()
    lam_sym = [  # [case][contact] -> 6 symbolic local wrench components
        [
            _contact_block(nlp, sc, f"x_{kk}_{i}", i, c, None if start is None else start[kk, i])
            for i, c in enumerate(problem.contacts)
        ]
        for kk in range(K)
    ]
    s_var = z_var = None
    if problem.objective == "max_margin":
        s_var = nlp.scalar("s", initial.scale if start is not None else 0.0)
    if problem.objective == "min_max_normal_force":
        z_var = nlp.scalar("z", max(nlp.x0[2::6]) if nlp.x0 else 0.0)
    effort = sum(_case_rows(nlp, problem, kk, lam_sym[kk], s_var, z_var) for kk in range(K))
    f_obj = {
        "min_normal_force": lambda: sum(lam[2] for case in lam_sym for lam in case),
        "min_max_normal_force": lambda: z_var,
        "min_joint_effort": lambda: effort,
    }.get(problem.objective, lambda: -s_var)()
    x = ca.vertcat(*nlp.xs, *[v for v in (s_var, z_var) if v is not None])
    solver = ca.nlpsol(
        "grasp_ipopt",
        "ipopt",
        {"x": x, "f": f_obj, "g": ca.vertcat(*nlp.g)},
        {**IPOPT_OPTIONS, **(options or {})},
    )
    build = time.perf_counter() - t0
    t1 = time.perf_counter()
    res = solver(x0=nlp.x0, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg)
    elapsed = time.perf_counter() - t1
    stats = solver.stats()
    status = str(stats.get("return_status", "unknown"))
    xv = np.asarray(res["x"]).ravel()
    V = xv[: 6 * K * k].reshape(K, k, 6)
    W = np.array([[sc.local(i, V[kk, i]) for i in range(k)] for kk in range(K)], dtype=float)
    s_val = float(xv[6 * K * k]) if s_var is not None else 1.0
    return finish(
        problem,
        _status(status),
        W,
        s_val,
        solver="ipopt",
        iterations=int(stats.get("iter_count", 0)),
        build_time=build,
        solve_time=elapsed,
        check_tol=check_tol,
        extras={"ipopt_status": status, "warm_start": start is not None, "point": (W, s_val)},
    )
