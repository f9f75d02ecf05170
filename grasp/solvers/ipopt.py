"""CasADi + IPOPT on the exact (non-convex) contact constraints (THEORY §5, approach b).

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

Hemicylinder torsion arms are evaluated symbolically for Hertz (the same 96-point
Gauss-Legendre rule as :func:`grasp.contact.patch.rectangle_torsion_ratio`) and uniform
pressure (closed form); other profiles are not supported here.
"""

from __future__ import annotations

import math
import time
from typing import Any

import casadi as ca
import numpy as np

from grasp.contact import patch
from grasp.contact.models import FixedPatch, HemicylinderPatch, PointContact, PowerLawPatch
from grasp.grasping.problem import GraspProblem
from grasp.solvers import conic
from grasp.solvers.clarabel import finish
from grasp.solvers.solution import Solution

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


def _rect_arm(model: HemicylinderPatch, f: Any) -> Any:
    """Symbolic ``e(f) = b·ratio(a(f)/b)`` [m] for Hertz or uniform pressure."""
    tip = model.fingertip
    b = tip.half_length
    a = tip.law.c * f**tip.gamma
    k = patch.pressure_exponent(tip.pressure)
    if math.isinf(k):
        d = ca.sqrt(a * a + b * b)
        return (
            d + a * a / (2 * b) * ca.log((b + d) / a) + b * b / (2 * a) * ca.log((a + d) / b)
        ) / 3.0
    if k != 2.0:
        raise NotImplementedError("IPOPT hemicylinder arms need 'hertz' or 'uniform' pressure")
    t, w = patch._gauss_sine_nodes(96)
    total = 0
    for tj, wj in zip(t, w, strict=True):
        x = a * tj
        d = ca.sqrt(x * x + b * b)
        total = total + wj * (b * d + x * x * ca.log((b + d) / x))
    return total / (2.0 * b * b * math.pi / 4.0) * b


def _arm(model: Any, f: Any) -> Any:
    if isinstance(model, PowerLawPatch):
        return model.coefficient * f**model.gamma
    if isinstance(model, HemicylinderPatch):
        return _rect_arm(model, f)
    return model.torsion_arm(1.0)


def solve_ipopt(
    problem: GraspProblem,
    *,
    warm_start: bool = True,
    initial: Solution | None = None,
    check_tol: float = 1e-7,
    options: dict[str, Any] | None = None,
) -> Solution:
    """Solve with IPOPT on the exact constraints.

    Args:
        problem: Any problem.
        warm_start: Start from the sequential solution (computed unless ``initial`` is
            given); False starts cold.
        initial: A solution to start from.
        check_tol: Tolerance of the exact check [N].
        options: CasADi/IPOPT options overriding :data:`IPOPT_OPTIONS`.
    """
    t0 = time.perf_counter()
    scale = conic.force_scale_of(problem)
    eps = EPS_FRACTION * scale
    delta = DELTA_FRACTION * scale
    K, k = problem.n_cases, problem.n_contacts
    models = problem.models
    L = problem.length_scale
    rows = np.array([1.0, 1.0, 1.0, 1.0 / L, 1.0 / L, 1.0 / L])
    mu_min = min(m.mu for m in models)
    f_cold = scale / (k * mu_min)
    e_ref = [m.torsion_arm(f_cold) if m.has_torsion else 0.0 for m in models]
    b_ref = [m.half_length if isinstance(m, HemicylinderPatch) else 0.0 for m in models]

    if warm_start and initial is None:
        from grasp.solvers.sequential import solve_sequential

        initial = solve_sequential(problem, check_tol=check_tol)
    start = initial.wrenches_local if initial is not None and initial.has_point else None

    xs, lbx, ubx, x0 = [], [], [], []
    g, lbg, ubg = [], [], []
    lam_sym = []  # [case][contact] -> 6 symbolic local wrench components
    fz_all = []
    for kk in range(K):
        case = []
        for i, (c, m) in enumerate(zip(problem.contacts, models, strict=True)):
            v = ca.SX.sym(f"x_{kk}_{i}", 6)
            lo, hi = c.normal_force_bounds
            lb = [-ca.inf, -ca.inf, max(eps, lo), -ca.inf, -ca.inf, -ca.inf]
            ub = [ca.inf, ca.inf, hi if hi is not None else ca.inf, ca.inf, ca.inf, ca.inf]
            if start is not None:
                w = start[kk, i]
                guess = [
                    w[0],
                    w[1],
                    max(w[2], eps),
                    w[3] / b_ref[i] if b_ref[i] else 0.0,
                    w[4] / b_ref[i] if b_ref[i] else 0.0,
                    w[5] / e_ref[i] if e_ref[i] else 0.0,
                ]
            else:
                guess = [0.0, 0.0, max(f_cold, lo), 0.0, 0.0, 0.0]
            for j in range(6):
                if j not in m.selection:
                    lb[j] = ub[j] = 0.0
                    guess[j] = 0.0
            xs.append(v)
            lbx += lb
            ubx += ub
            x0 += guess
            fx, fy, fz = v[0], v[1], v[2]
            lam = [fx, fy, fz, b_ref[i] * v[3], b_ref[i] * v[4], e_ref[i] * v[5]]
            case.append(lam)
            fz_all.append(fz)
            tangential = fx * fx + fy * fy + delta * delta
            if isinstance(m, PointContact):
                g.append(m.mu * fz - ca.sqrt(tangential))
                lbg.append(0.0)
                ubg.append(ca.inf)
                continue
            ratio = e_ref[i] / _arm(m, fz)  # (m_z/e)² = (ratio · t)²
            if isinstance(m, FixedPatch) and m.coupling == "linear":
                g += [
                    m.mu * fz - ca.sqrt(tangential),
                    fz * m.mu - ratio * v[5],
                    fz * m.mu + ratio * v[5],
                ]
                lbg += [0.0] * 3
                ubg += [ca.inf] * 3
                continue
            g.append(m.mu * fz - ca.sqrt(tangential + (ratio * v[5]) ** 2))
            lbg.append(0.0)
            ubg.append(ca.inf)
            if isinstance(m, HemicylinderPatch):
                a_f = m.fingertip.law.c * fz**m.gamma
                bb = m.half_length
                g += [fz - v[3], fz + v[3], a_f * fz / bb - v[4], a_f * fz / bb + v[4]]
                lbg += [0.0] * 4
                ubg += [ca.inf] * 4
        lam_sym.append(case)

    extra = []
    s_var = z_var = None
    if problem.objective == "max_margin":
        s_var = ca.SX.sym("s")
        extra.append(s_var)
        lbx.append(-ca.inf)
        ubx.append(ca.inf)
        x0.append(initial.scale if start is not None else 0.0)
    if problem.objective == "min_max_normal_force":
        z_var = ca.SX.sym("z")
        extra.append(z_var)
        lbx.append(-ca.inf)
        ubx.append(ca.inf)
        x0.append(max(x0[2::6]) if x0 else 0.0)
    effort = 0
    for kk in range(K):
        total = ca.DM.zeros(6) * 0
        tau = ca.DM.zeros(problem.n_joints) if problem.has_hand else None
        for i, c in enumerate(problem.contacts):
            lam = ca.vertcat(*lam_sym[kk][i])
            total = total + ca.DM(rows[:, None] * problem.contact_map(i)) @ lam
            if tau is not None:
                R = c.frame_world
                B = np.zeros((6, 6))
                B[:3, :3] = R
                B[3:, 3:] = R
                tau = tau + ca.DM(c.jacobian.T @ B) @ lam
        w = ca.DM(rows * problem.external_wrenches[kk])
        total = total + (s_var * w if s_var is not None else w)
        g.append(total)
        lbg += [0.0] * 6
        ubg += [0.0] * 6
        if tau is not None:
            if problem.torque_limits is not None:
                g.append(tau / ca.DM(problem.torque_limits))
                lbg += [-1.0] * problem.n_joints
                ubg += [1.0] * problem.n_joints
            effort = effort + ca.sumsqr(tau)
        fz_case = [lam_sym[kk][i][2] for i in range(k)]
        if problem.normal_force_budget is not None:
            g.append(sum(fz_case))
            lbg.append(-ca.inf)
            ubg.append(problem.normal_force_budget)
        if z_var is not None:
            for fz in fz_case:
                g.append(z_var - fz)
                lbg.append(0.0)
                ubg.append(ca.inf)
    obj = problem.objective
    if obj == "min_normal_force":
        f_obj = sum(fz_all)
    elif obj == "min_max_normal_force":
        f_obj = z_var
    elif obj == "min_joint_effort":
        f_obj = effort
    else:
        f_obj = -s_var
    x = ca.vertcat(*xs, *extra)
    solver = ca.nlpsol(
        "grasp_ipopt",
        "ipopt",
        {"x": x, "f": f_obj, "g": ca.vertcat(*g)},
        {**IPOPT_OPTIONS, **(options or {})},
    )
    build = time.perf_counter() - t0
    t1 = time.perf_counter()
    res = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    elapsed = time.perf_counter() - t1
    stats = solver.stats()
    status = str(stats.get("return_status", "unknown"))
    xv = np.asarray(res["x"]).ravel()
    W = np.zeros((K, k, 6))
    n = 0
    for kk in range(K):
        for i in range(k):
            v = xv[n : n + 6]
            n += 6
            W[kk, i] = [v[0], v[1], v[2], b_ref[i] * v[3], b_ref[i] * v[4], e_ref[i] * v[5]]
    s_val = float(xv[n]) if s_var is not None else 1.0
    raw = {
        "Solve_Succeeded": "Solved",
        "Solved_To_Acceptable_Level": "AlmostSolved",
        "Infeasible_Problem_Detected": "IpoptInfeasible",
    }.get(status, status)
    extras = {"ipopt_status": status, "warm_start": start is not None}
    if raw == "IpoptInfeasible":
        raw = f"IPOPT: {status} (local infeasibility, not a certificate)"
    return finish(
        problem,
        raw,
        W,
        s_val,
        solver="ipopt",
        iterations=int(stats.get("iter_count", 0)),
        build_time=build,
        solve_time=elapsed,
        check_tol=check_tol,
        extras=extras,
    )
