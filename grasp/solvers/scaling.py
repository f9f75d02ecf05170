"""Solving a problem in other force units, for loads far from 1 N (issue 16).

The conic programs are solved to absolute accuracies of about 1e-10 N (Clarabel's
tolerances are relative to ``max(1, ‖data‖)``), so a load of 1 mN or less cannot meet the
relative exact check of :mod:`grasp.solvers.solution`. Every model is exactly invariant
under a change of force unit ``f' = α f`` (lengths kept, so moments scale by α too):

- point contacts and fixed patches (the arm e is a length) are unchanged;
- a power-law patch ``a = c f^γ`` becomes ``a = (c α^−γ) f'^γ``: the same fingertip with
  its coefficient scaled by ``α^−γ`` (the torsion arm and tipping limits follow it);
- loads, gravity (the mass), normal-force bounds, the budget, torque limits and the joint
  torque offset scale by α;
  ``max_margin``'s scale s is unchanged, the other objectives scale by α (α² for the
  joint effort), so the optimal wrenches are ``W = W'/α``.

:func:`solve_rescaled` solves the problem in units where its force scale is 1 and checks
the answer against the *original* problem.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from grasp.grasping.problem import GraspProblem
from grasp.solvers.equilibrium import largest_wrench
from grasp.solvers.formulations import formulation_of
from grasp.solvers.solution import Solution, residuals

#: Loads whose force scale [N] lies outside this range are solved in scaled units.
WELL_SCALED = (1e-1, 1e4)


def load_scale(problem: GraspProblem) -> float:
    """The largest load force or load moment over the length scale [N] (0 for no load)."""
    L = problem.length_scale
    return largest_wrench(problem.external_wrenches.tolist(), L)


def needs_rescaling(problem: GraspProblem) -> bool:
    """Whether the load's force scale is non-zero and outside :data:`WELL_SCALED`."""
    s = load_scale(problem)
    return s > 0.0 and math.isfinite(s) and not WELL_SCALED[0] <= s <= WELL_SCALED[1]


def _scaled_model(model, alpha: float):
    """The contact model in force units ``f' = α f`` (module docstring)."""
    return formulation_of(model).in_force_units(model, alpha)


def rescaled(problem: GraspProblem, alpha: float) -> GraspProblem:
    """``problem`` in force units ``f' = α f`` (module docstring)."""
    contacts = []
    for c in problem.contacts:
        lo, hi = c.normal_force_bounds
        contacts.append(
            dataclasses.replace(
                c,
                model=_scaled_model(c.wrench_model, alpha),
                normal_force_bounds=(alpha * lo, None if hi is None else alpha * hi),
            )
        )
    limits = problem.torque_limits
    offset = problem.joint_torque_offset  # a torque like the contacts': it scales with α
    budget = problem.normal_force_budget
    return dataclasses.replace(
        problem,
        contacts=contacts,
        wrench=alpha * np.asarray(problem.wrench),
        mass=alpha * problem.mass,
        torque_limits=None if limits is None else alpha * np.asarray(limits),
        joint_torque_offset=None if offset is None else alpha * np.asarray(offset),
        normal_force_budget=None if budget is None else alpha * budget,
    )


def solve_rescaled(
    problem: GraspProblem, solve: Callable[[GraspProblem], Solution], check_tol: float
) -> Solution:
    """Solve ``problem`` with ``solve`` in units where its load's force scale is 1 N.

    The wrenches are converted back and the status re-checked against ``problem`` itself
    (an "optimal" or "feasible" answer that fails the check there becomes "failed").
    """
    alpha = 1.0 / load_scale(problem)
    sol = solve(rescaled(problem, alpha))
    extras = {**sol.extras, "force_unit_scale": alpha}
    W = sol.wrenches_local / alpha
    status, message = sol.status, sol.message
    if sol.has_point:
        res = residuals(problem, W, sol.scale, check_tol)
        if not res.ok:
            status = "failed"
            message = (
                f"the answer in scaled force units (x{alpha:.3g}) fails the exact check of "
                f"the original problem at {check_tol:g}: {res.to_dict()}"
            )
    if status != "optimal" and message:
        message += f" (solved in force units of {1.0 / alpha:.3g} N: forces above are in them)"
    return dataclasses.replace(
        sol,
        problem=problem,
        status=status,
        message=message,
        wrenches_local=W,
        extras=extras,
    )
