"""A readable cvxpy model of the convex grip-force problem, built once, re-solved with data.

For convex contact models (point, fixed patch), load case k:

    minimise    objective (Σ f_z, max f_z, Σ‖τ‖², or -s)
    subject to  Σ_i G_i λ_i^k + w_k = 0                          (equilibrium, theory §6)
                ‖(f_x, f_y)‖ ≤ μ f_z                              (point)
                ‖(f_x, f_y, ρ t)‖ ≤ μ f_z,  m_z = e₀ t            (ellipsoid, ρ = e₀/e)

(each contact's cones are its formulation's, ``Formulation.cvxpy_cones``)
                f_min ≤ f_z ≤ f_max,  |τ^k| ≤ τ_max,  τ^k = Σ_i H_i λ_i^k

Everything that can change between solves is a cvxpy ``Parameter`` (the problem is DPP):
the grasp-map blocks ``G_i``, the loads ``w_k``, the torsion-arm ratios ``ρ_i`` (so the
arms ``e_i`` enter as parameters, while the torsion variable stays scaled by the arm of the
first build, theory §7), friction, bounds, torque maps ``H_i = J_iᵀ diag(R_i, R_i)`` and
limits. :meth:`CvxpyModel.update` loads a new problem of the same structure; cvxpy then
reuses its compiled form. Solved by Clarabel.
"""

from __future__ import annotations

import time
import warnings
from typing import Any

import cvxpy as cp
import numpy as np

from grasp.errors import SolverError
from grasp.grasping.problem import GraspProblem
from grasp.solvers.clarabel import finish
from grasp.solvers.formulations import formulation_of
from grasp.solvers.solution import CHECK_TOL, Solution

#: Clarabel settings passed through cvxpy.
CVXPY_SETTINGS: dict[str, Any] = {
    "tol_gap_abs": 1e-10,
    "tol_gap_rel": 1e-10,
    "tol_feas": 1e-10,
    "max_iter": 200,
}

_STATUS = {
    cp.OPTIMAL: "Solved",
    cp.OPTIMAL_INACCURATE: "AlmostSolved",
    cp.INFEASIBLE: "PrimalInfeasible",
    cp.INFEASIBLE_INACCURATE: "AlmostPrimalInfeasible",
    cp.UNBOUNDED: "DualInfeasible",
    cp.UNBOUNDED_INACCURATE: "AlmostDualInfeasible",
}


def _structure(problem: GraspProblem) -> tuple:
    kinds = []
    for c in problem.contacts:
        m = c.wrench_model
        kind = formulation_of(m).cvxpy_kind(m)
        if kind is not None:
            kinds.append(kind)
        else:
            raise SolverError(
                f"contact {c.name!r}: model {m.name!r} is not convex; cvxpy path is for "
                "point and fixed-patch models (use method='sequential')"
            )
    return (
        tuple(kinds),
        tuple(c.normal_force_bounds[0] > 0 for c in problem.contacts),
        tuple(c.normal_force_bounds[1] is not None for c in problem.contacts),
        problem.n_cases,
        problem.objective,
        problem.n_joints,
        problem.torque_limits is not None,
        problem.normal_force_budget is not None,
    )


class CvxpyModel:
    """The convex grip-force problem as a DPP cvxpy ``Problem``.

    Attributes:
        cvx: The ``cvxpy.Problem`` (inspectable).
        params: The parameters by name.
        build_time: Seconds spent building (first solve compiles; that counts as solve).
    """

    def __init__(self, problem: GraspProblem) -> None:
        t0 = time.perf_counter()
        self.structure = _structure(problem)
        kinds = self.structure[0]
        forms = [formulation_of(c.wrench_model) for c in problem.contacts]
        k, K, nv = problem.n_contacts, problem.n_cases, problem.n_joints
        self.e0 = np.array(
            [
                c.wrench_model.torsion_arm(1.0) if kd != "point" else 0.0
                for c, kd in zip(problem.contacts, kinds, strict=True)
            ]
        )
        P = self.params = {
            "G": [cp.Parameter((6, 6), name=f"G_{i}") for i in range(k)],
            "w": cp.Parameter((K, 6), name="w"),
            "mu": cp.Parameter(k, nonneg=True, name="mu"),
            "rho": cp.Parameter(k, nonneg=True, name="rho"),
            "f_min": cp.Parameter(k, nonneg=True, name="f_min"),
            "f_max": cp.Parameter(k, name="f_max"),
        }
        if nv:
            P["H"] = [cp.Parameter((nv, 6), name=f"H_{i}") for i in range(k)]
        if problem.torque_limits is not None:
            P["tau_max"] = cp.Parameter(nv, pos=True, name="tau_max")
            # the limits bound the sum with the offset τ_0 (GraspProblem.torque_bounds)
            P["tau_0"] = cp.Parameter(nv, name="tau_0")
        if problem.normal_force_budget is not None:
            P["budget"] = cp.Parameter(pos=True, name="budget")
        self.f = [cp.Variable((k, 3), name=f"f_case{kk}") for kk in range(K)]
        self.t = [cp.Variable(k, name=f"t_case{kk}") for kk in range(K)]
        self.s = cp.Variable(name="margin") if problem.objective == "max_margin" else None
        cons = []
        efforts = []
        for kk in range(K):
            f, t = self.f[kk], self.t[kk]
            wrench_total = 0
            tau = 0
            for i in range(k):
                lam = cp.hstack([f[i, 0], f[i, 1], f[i, 2], 0.0, 0.0, self.e0[i] * t[i]])
                wrench_total = wrench_total + P["G"][i] @ lam
                if nv:
                    tau = tau + P["H"][i] @ lam
                fz = f[i, 2]
                cons += forms[i].cvxpy_cones(P["mu"][i], P["rho"][i], f, t, i)
                if self.structure[1][i]:
                    cons.append(fz >= P["f_min"][i])
                if self.structure[2][i]:
                    cons.append(fz <= P["f_max"][i])
            load = P["w"][kk] if self.s is None else self.s * P["w"][kk]
            cons.append(wrench_total + load == 0)
            if "tau_max" in P:
                cons.append(cp.abs(tau + P["tau_0"]) <= P["tau_max"])
            if "budget" in P:
                cons.append(cp.sum(f[:, 2]) <= P["budget"])
            if nv:
                efforts.append(cp.sum_squares(tau))
        obj = problem.objective
        if obj == "min_normal_force":
            goal = cp.Minimize(sum(cp.sum(f[:, 2]) for f in self.f))
        elif obj == "min_max_normal_force":
            goal = cp.Minimize(cp.max(cp.hstack([cp.max(f[:, 2]) for f in self.f])))
        elif obj == "min_joint_effort":
            goal = cp.Minimize(sum(efforts))
        else:
            goal = cp.Maximize(self.s)
        self.cvx = cp.Problem(goal, cons)
        if not self.cvx.is_dcp(dpp=True):
            raise SolverError("internal: the cvxpy model is not DPP")
        self.update(problem)
        self.build_time = time.perf_counter() - t0

    def update(self, problem: GraspProblem) -> None:
        """Load the data of ``problem`` (same structure as the one built for)."""
        if _structure(problem) != self.structure:
            raise SolverError("update: the problem's structure differs from the built model")
        self.problem = problem
        P = self.params
        L = problem.length_scale
        rows = np.array([1.0, 1.0, 1.0, 1.0 / L, 1.0 / L, 1.0 / L])
        for i in range(problem.n_contacts):
            P["G"][i].value = rows[:, None] * problem.contact_map(i)
        P["w"].value = rows * problem.external_wrenches
        P["mu"].value = np.array([c.wrench_model.mu for c in problem.contacts])
        arms = np.array([c.wrench_model.torsion_arm(1.0) for c in problem.contacts])
        P["rho"].value = np.where(arms > 0, self.e0 / np.where(arms > 0, arms, 1.0), 0.0)
        P["f_min"].value = np.array([c.normal_force_bounds[0] for c in problem.contacts])
        P["f_max"].value = np.array(
            [
                c.normal_force_bounds[1] if c.normal_force_bounds[1] is not None else 0.0
                for c in problem.contacts
            ]
        )
        if "H" in P:
            for i, c in enumerate(problem.contacts):
                R = c.frame_world
                B = np.zeros((6, 6))
                B[:3, :3] = R
                B[3:, 3:] = R
                P["H"][i].value = c.jacobian.T @ B
        if "tau_max" in P:
            P["tau_max"].value = problem.torque_limits
            P["tau_0"].value = problem.torque_offset
        if "budget" in P:
            P["budget"].value = problem.normal_force_budget

    def solve(self, *, check_tol: float = CHECK_TOL, **settings: Any) -> Solution:
        """Solve with Clarabel through cvxpy and return a checked :class:`Solution`."""
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings():  # "inaccurate" is reported in the Solution
                warnings.simplefilter("ignore", UserWarning)
                self.cvx.solve(solver=cp.CLARABEL, **{**CVXPY_SETTINGS, **settings})
            status = _STATUS.get(self.cvx.status, str(self.cvx.status))
        except cp.error.SolverError as exn:
            status = f"SolverError: {exn}"
        elapsed = time.perf_counter() - t0
        p = self.problem
        W = np.zeros((p.n_cases, p.n_contacts, 6))
        if status in ("Solved", "AlmostSolved"):
            for kk in range(p.n_cases):
                W[kk, :, :3] = self.f[kk].value
                W[kk, :, 5] = self.e0 * self.t[kk].value
        scale = float(self.s.value) if self.s is not None and self.s.value is not None else 1.0
        stats = self.cvx.solver_stats
        iters = int(stats.num_iters) if stats is not None and stats.num_iters else 0
        return finish(
            p,
            status,
            W,
            scale,
            solver="cvxpy",
            iterations=iters,
            build_time=self.build_time,
            solve_time=elapsed,
            check_tol=check_tol,
            extras={"cvxpy_status": self.cvx.status},
        )


def solve_cvxpy(
    problem: GraspProblem, *, check_tol: float = CHECK_TOL, **settings: Any
) -> Solution:
    """Build the cvxpy model and solve it once."""
    return CvxpyModel(problem).solve(check_tol=check_tol, **settings)
