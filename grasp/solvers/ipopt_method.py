"""The ``"ipopt"`` method of :func:`grasp.solvers.solve`: IPOPT from the sequential answer.

:func:`grasp.solvers.ipopt.solve_ipopt` starts from a given solution or cold. The
sequential method itself calls IPOPT (to confirm a stalled answer,
:func:`grasp.solvers.global_check.confirm_stalled`), so the warm start, which needs both,
is this module's, above them: then neither imports the other's caller.
"""

from __future__ import annotations

from typing import Any

from grasp.grasping.problem import GraspProblem
from grasp.solvers import ipopt
from grasp.solvers.sequential import solve_sequential
from grasp.solvers.solution import CHECK_TOL, Solution


def solve_ipopt(
    problem: GraspProblem,
    *,
    warm_start: bool = True,
    initial: Solution | None = None,
    check_tol: float = CHECK_TOL,
    **options: Any,
) -> Solution:
    """IPOPT from ``initial``, else (``warm_start``) from the sequential solution, else cold.

    The registry's ``"ipopt"`` (named ``solve_<method>`` like every method's function);
    :func:`grasp.solvers.ipopt.solve_ipopt` is the NLP it runs.

    Args:
        problem: Any problem.
        warm_start: Start from ``initial`` or the sequential solution; False starts cold.
        initial: A solution to start from.
        check_tol: Tolerance of the exact check [N].
        options: Passed to :func:`~grasp.solvers.ipopt.solve_ipopt` (``options``,
            ``cold_factor``).
    """
    if warm_start and initial is None:
        initial = solve_sequential(problem, check_tol=check_tol)
    return ipopt.solve_ipopt(
        problem, warm_start=warm_start, initial=initial, check_tol=check_tol, **options
    )
