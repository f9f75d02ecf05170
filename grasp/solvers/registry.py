"""The solver methods by name: one table shared by :func:`grasp.solvers.solve` and the batch API.

Each method is a function ``solve_x(problem, *, check_tol, **options) -> Solution`` named by
its module and attribute, imported on first use (IPOPT loads CasADi's solver plugin only
when asked for). ``"auto"`` is not a method of its own: :func:`resolve` turns it into the
fast Clarabel path for convex contact models and the sequential method otherwise.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib import import_module
from typing import Any

from grasp.errors import UnknownNameError

#: Method name -> (module, function) of its solver.
_SOLVERS: dict[str, tuple[str, str]] = {
    "clarabel": ("grasp.solvers.clarabel", "solve_clarabel"),
    "cvxpy": ("grasp.solvers.cvxpy_model", "solve_cvxpy"),
    "sequential": ("grasp.solvers.sequential", "solve_sequential"),
    "ipopt": ("grasp.solvers.ipopt_method", "solve_ipopt"),
}

#: Every method name ``solve`` and the batch API accept, ``"auto"`` first.
METHODS: tuple[str, ...] = ("auto", *_SOLVERS)


def resolve(method: str, problem: Any) -> str:
    """The method that runs for ``method`` on ``problem`` (``"auto"`` resolved).

    Raises:
        UnknownNameError: ``method`` is not in :data:`METHODS` (the message lists them).
    """
    if method not in METHODS:
        raise UnknownNameError("solver method", method, METHODS)
    if method == "auto":
        return "clarabel" if problem.convex else "sequential"
    return method


#: Solve functions already imported, by method name.
_LOADED: dict[str, Callable[..., Any]] = {}


def solver(method: str) -> Callable[..., Any]:
    """The solve function of a method name (not ``"auto"``: :func:`resolve` it first)."""
    found = _LOADED.get(method)
    if found is not None:
        return found
    if method not in _SOLVERS:
        raise UnknownNameError("solver method", method, tuple(_SOLVERS))
    module, name = _SOLVERS[method]
    found = _LOADED[method] = getattr(import_module(module), name)
    return found
