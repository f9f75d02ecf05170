"""What the default method tries before it says ``"failed"`` (issue 25), and the status rules.

``solve(problem)`` (method ``"auto"``) runs the fast path of its models: Clarabel for convex
contacts, the sequential method for variable patches. Those end ``"failed"`` only on a
numerical breakdown (no exact-feasible start found, a restricted program Clarabel cannot
solve). :func:`rescue_failed` then tries what else the library has, in this order:

1. IPOPT (:func:`grasp.solvers.ipopt.solve_ipopt`, the exact constraints in smooth form)
   from a cold start, then from cold starts with the normal forces
   :data:`RESCUE_START_FACTORS` times larger or smaller (a grasp may need a large squeeze);
   the first verified KKT point is the answer, put through the global check of co-located
   and parallel patches (:func:`grasp.solvers.global_check.concentrate_colocated`);
2. an IPOPT point that passes the exact check but did not converge: ``"feasible"``;
3. the outer approximations (:func:`grasp.solvers.clarabel.certify_infeasible`):
   ``"infeasible"`` with their reason;
4. otherwise ``"failed"``: no method found an exact-feasible point and infeasibility is not
   proven; ``message`` names what was tried and the least violation reached (relative to
   the problem's force scale, as :meth:`Solution.verify` measures it).

Only answers that would have been ``"failed"`` pay (a handful of IPOPT solves, 0.05 to 0.5 s
each); every other answer is returned as it was. :func:`settle` also keeps the rule
"``optimal`` implies converged": an ``"optimal"`` answer whose method did not meet its
stopping test (``extras["converged"]`` False) is reported ``"feasible"``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from grasp.grasping.problem import GraspProblem
from grasp.solvers.solution import Solution, residuals

#: Cold starts of IPOPT tried by :func:`rescue_failed`, as factors of its default cold force.
RESCUE_START_FACTORS = (1.0, 10.0, 100.0, 1e3, 1e4, 0.1)


def relative_violation(problem: GraspProblem, W: Any, scale: float, tol: float) -> float:
    """Worst residual of wrenches ``W`` relative to the problem's scales (inf if not finite).

    ``max(equilibrium/force_scale, contact/force_scale, torque/torque_scale)``: the number
    :meth:`Solution.verify` compares with its ``tol``.
    """
    try:
        res = residuals(problem, W, scale, tol)
    except (ValueError, TypeError):
        return math.inf
    parts = [res.equilibrium / res.force_scale, res.contact / res.force_scale]
    if problem.torque_limits is not None:
        parts.append(res.torque / res.torque_scale)
    worst = max(parts)
    return worst if math.isfinite(worst) else math.inf


def settle(
    problem: GraspProblem, solution: Solution, check_tol: float, *, rescue: bool = True
) -> Solution:
    """``solution`` with the status rules applied (with ``rescue``, :func:`rescue_failed` first).

    Costs two comparisons for an answer that is not ``"failed"``.
    """
    status = solution.status
    # once per solve: a load solved in other force units was rescued in them already
    if status == "failed" and rescue and "fallback" not in solution.extras:
        solution = rescue_failed(problem, solution, check_tol)
        status = solution.status
    if status != "optimal":
        return solution
    if solution.extras.get("converged", True) is False:
        solution = dataclasses.replace(
            solution,
            status="feasible",
            message="a verified exact-feasible point, but the method did not meet its stopping "
            f"test ({solution.message or 'not converged'})",
        )
    return solution


def rescue_failed(problem: GraspProblem, solution: Solution, check_tol: float) -> Solution:
    """IPOPT from several starts, then the infeasibility certificate (module docstring).

    Returns a new answer for a ``"failed"`` ``solution`` (others unchanged), with
    ``extras["fallback"]``: the first answer's message, the starts tried with IPOPT's
    status at each, and the least relative violation reached.
    """
    if solution.status != "failed":
        return solution
    from grasp.solvers.clarabel import certify_infeasible
    from grasp.solvers.ipopt import solve_ipopt

    first = solution.message
    tried: list[dict[str, Any]] = []
    least, feasible = math.inf, None
    info: dict[str, Any] = {"first": first, "ipopt": tried, "least_violation": None}
    for factor in RESCUE_START_FACTORS:
        ip = solve_ipopt(problem, warm_start=False, check_tol=check_tol, cold_factor=factor)
        W, s = ip.extras.get("point", (None, 1.0))
        v = math.inf if W is None else relative_violation(problem, W, s, check_tol)
        tried.append({"cold_factor": factor, "ipopt_status": ip.extras.get("ipopt_status")})
        least = min(least, v)
        if ip.found:
            info["least_violation"] = 0.0
            return _found(problem, ip, first, factor, info, check_tol)
        if feasible is None and v <= check_tol:
            feasible = (W, s, ip)
    info["least_violation"] = least
    if feasible is not None:
        W, s, ip = feasible
        return dataclasses.replace(
            ip,
            status="feasible",
            wrenches_local=W,
            scale=s,
            message=f"the default method failed ({first}); IPOPT from a cold start reached "
            f"this exact-feasible point but did not converge ({ip.extras.get('ipopt_status')})",
            extras={**ip.extras, "converged": False, "fallback": info},
        )
    why = certify_infeasible(problem)
    if why is not None:
        return dataclasses.replace(
            solution, status="infeasible", message=why, extras={**solution.extras, "fallback": info}
        )
    statuses = sorted({str(t["ipopt_status"]) for t in tried})
    for advice in ("; try method='ipopt'", " (try method='ipopt')", " or method='ipopt'"):
        first = first.replace(advice, "")  # IPOPT was tried: no advice to try it
    return dataclasses.replace(
        solution,
        message=f"no method found an exact-feasible point and no outer approximation proves "
        f"the problem infeasible: {first}; IPOPT from {len(tried)} cold starts ended "
        f"{', '.join(statuses)}, least violation reached {least:.3g} of the force scale",
        extras={**solution.extras, "fallback": info},
    )


def _found(
    problem: GraspProblem,
    ip: Solution,
    first: str,
    factor: float,
    info: dict[str, Any],
    check_tol: float,
) -> Solution:
    """IPOPT's verified KKT point, through the global check of co-located patches."""
    sol = dataclasses.replace(
        ip,
        message=f"the default method failed ({first}); IPOPT from a cold start "
        f"(forces x{factor:g}) reached this verified KKT point "
        + ("(convex models: the optimum)" if problem.convex else "(a local certificate)"),
        extras={**ip.extras, "fallback": info},
    )
    if problem.convex:
        return sol
    from grasp.solvers.global_check import concentrate_colocated
    from grasp.solvers.sequential import solve_sequential_local

    def local(p: GraspProblem) -> Solution:
        return solve_sequential_local(p, check_tol=check_tol)

    return concentrate_colocated(problem, sol, local, check_tol)
