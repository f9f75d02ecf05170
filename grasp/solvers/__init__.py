"""Grip-force solvers: one entry point, several methods, every result checked.

``solve(problem, method="auto")`` picks the fast Clarabel path for convex contact models
(point, fixed patch) and the sequential conic method for variable patches (power law,
hemicylinder). Whatever the method, an "optimal" :class:`Solution` has passed the exact
model check (:meth:`Solution.verify`) at ``check_tol``; infeasibility is a status with a
reason, never an exception.

| method | models | what |
|---|---|---|
| ``"clarabel"`` | convex | Clarabel called directly, prebuilt data (:mod:`.clarabel`) |
| ``"cvxpy"`` | convex | a DPP cvxpy model solved by Clarabel (:mod:`.cvxpy_model`) |
| ``"sequential"`` | all | restricted conic programs, feasible iterates (:mod:`.sequential`) |
| ``"ipopt"`` | all | CasADi + IPOPT on the exact constraints (:mod:`.ipopt`) |
"""

from __future__ import annotations

from typing import Any

from grasp.errors import ValidationError
from grasp.grasping.problem import GraspProblem
from grasp.plausibility import checks_solution
from grasp.solvers.clarabel import ClarabelProgram, solve_clarabel
from grasp.solvers.cvxpy_model import CvxpyModel, solve_cvxpy
from grasp.solvers.fallback import settle
from grasp.solvers.registry import METHODS, resolve, solver
from grasp.solvers.scaling import needs_rescaling, solve_rescaled
from grasp.solvers.sequential import solve_sequential
from grasp.solvers.solution import (
    CHECK_TOL,
    ContactResult,
    LoadCaseResult,
    Residuals,
    Solution,
    check_tolerance,
)


@checks_solution  # warns when a patch outgrows its fingertip (grasp.plausibility)
def solve(
    problem: GraspProblem, method: str = "auto", *, check_tol: float = CHECK_TOL, **options: Any
) -> Solution:
    """Solve a grip-force problem.

    Args:
        problem: A :class:`~grasp.grasping.problem.GraspProblem`.
        method: ``"auto"`` (clarabel for convex models, sequential otherwise),
            ``"clarabel"``, ``"cvxpy"`` (convex models only; a variable patch raises
            :class:`~grasp.errors.SolverError`), ``"sequential"`` or ``"ipopt"``.
        check_tol: Relative tolerance of the exact check of a result (in
            ``(0, 1e-3]``, :data:`grasp.solvers.solution.MAX_CHECK_TOL`).
        options: Passed to the method (e.g. ``warm_start=False`` for IPOPT,
            ``max_iter`` for sequential, ``settings`` for Clarabel).

    A load whose force scale is outside :data:`grasp.solvers.scaling.WELL_SCALED` is solved
    in force units where it is 1 (every model is invariant under that change) and checked
    against the original problem (:mod:`grasp.solvers.scaling`).

    With ``method="auto"``, an answer that would be ``"failed"`` is first tried by IPOPT
    from several starts and the infeasibility certificates
    (:func:`grasp.solvers.fallback.rescue_failed`); whatever the method, ``"optimal"`` implies
    that the method met its stopping test (else ``"feasible"``).

    Returns:
        A :class:`Solution` with status ``"optimal"``, ``"feasible"``, ``"infeasible"`` or
        ``"failed"`` (docs/reliability.md says what each promises).
        A problem whose ``uncertainty`` has a ``"power_law"`` box is solved for every
        (c, γ) in it (:func:`grasp.solvers.robust.solve_robust`).
    """
    if not isinstance(problem, GraspProblem):
        raise ValidationError(
            "problem", type(problem).__name__, "a GraspProblem (e.g. from grasp.load_problem)"
        )
    check_tol = check_tolerance("check_tol", check_tol)
    name = resolve(method, problem)
    if "power_law" in (problem.uncertainty or {}):  # a (c, γ) box: the robust counterpart
        from grasp.solvers.robust import solve_robust

        return solve_robust(
            problem, dict(problem.uncertainty), method=method, check_tol=check_tol, **options
        )
    run = solver(name)
    rescue = method == "auto"  # the default tries the fallbacks before "failed" (issue 25)

    def attempt(p: GraspProblem) -> Solution:
        return settle(p, run(p, check_tol=check_tol, **options), check_tol, rescue=rescue)

    if needs_rescaling(problem):  # loads far from 1 N: solve in other force units
        return settle(
            problem, solve_rescaled(problem, attempt, check_tol), check_tol, rescue=rescue
        )
    return attempt(problem)


__all__ = [
    "METHODS",
    "ClarabelProgram",
    "ContactResult",
    "CvxpyModel",
    "LoadCaseResult",
    "Residuals",
    "Solution",
    "solve",
    "solve_clarabel",
    "solve_cvxpy",
    "solve_sequential",
]
