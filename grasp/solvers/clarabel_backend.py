"""Clarabel itself: its settings and statuses, cones, and making and updating a solver.

The layer under :class:`grasp.solvers.clarabel.ClarabelProgram` that talks to the
``clarabel`` package: :data:`DEFAULT_SETTINGS` (tight: results are verified to 1e-7 N), the
status sets, :class:`RawResult` of one solve, the cone objects of a conic structure, and a
``clarabel.DefaultSolver`` made from a structure's pattern and values (as plain lists when
Clarabel takes them) and updated in place. Everything here is importable from
:mod:`grasp.solvers.clarabel` too.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import clarabel
import numpy as np
from numpy.typing import NDArray
from scipy import sparse

from grasp.errors import SolverError

if TYPE_CHECKING:
    from grasp.solvers.conic import Values
    from grasp.solvers.conic_structure import Structure

#: Clarabel settings used unless overridden (tight: results are verified to 1e-7 N).
DEFAULT_SETTINGS: dict[str, Any] = {
    "tol_gap_abs": 1e-10,
    "tol_gap_rel": 1e-10,
    "tol_feas": 1e-10,
    "tol_infeas_abs": 1e-9,
    "tol_infeas_rel": 1e-9,
    "reduced_tol_gap_abs": 1e-7,
    "reduced_tol_gap_rel": 1e-7,
    "reduced_tol_feas": 1e-7,
    "max_iter": 200,
    "presolve_enable": False,
    "input_sparse_dropzeros": False,
    "verbose": False,
}

#: Clarabel statuses that certify (primal) infeasibility of the program solved.
INFEASIBLE_STATUSES = frozenset({"PrimalInfeasible", "AlmostPrimalInfeasible"})

#: Clarabel statuses of an unbounded program (dual infeasible).
UNBOUNDED_STATUSES = frozenset({"DualInfeasible", "AlmostDualInfeasible"})

#: Clarabel statuses of a solved program.
SOLVED_STATUSES = frozenset({"Solved", "AlmostSolved"})


@dataclass
class RawResult:
    """What one Clarabel solve returned.

    Attributes:
        status: Clarabel's status string.
        x: Primal solution.
        iterations: Interior-point iterations.
        solve_time: Wall time of ``DefaultSolver.solve`` [s].
        objective: Clarabel's objective value.
        clarabel_time: Clarabel's own reported ``solve_time`` [s] (in clarabel 0.11 it
            includes the setup timer of the solver's construction).
    """

    status: str
    x: NDArray[np.float64]
    iterations: int
    solve_time: float
    objective: float
    clarabel_time: float = 0.0


def clarabel_settings(overrides: dict[str, Any] | None = None) -> clarabel.DefaultSettings:
    """Clarabel settings: :data:`DEFAULT_SETTINGS` with ``overrides``.

    A new object each call (the caller may change it); the solvers of this module use
    :func:`_shared_settings`, which makes each distinct set once.
    """
    s = clarabel.DefaultSettings()
    for key, value in {**DEFAULT_SETTINGS, **(overrides or {})}.items():
        if not hasattr(s, key):
            raise SolverError(f"unknown Clarabel setting {key!r}")
        setattr(s, key, value)
    return s


@functools.lru_cache(maxsize=64)
def _settings_for(items: tuple) -> clarabel.DefaultSettings:
    return clarabel_settings(dict(items))


def _shared_settings(overrides: dict[str, Any] | None) -> clarabel.DefaultSettings:
    """:func:`clarabel_settings`, made once per distinct set.

    The shared objects are never modified; Clarabel copies the settings into each solver.
    """
    try:
        return _settings_for(tuple(sorted((overrides or {}).items())))
    except TypeError:  # an unhashable value
        return clarabel_settings(overrides)


def clarabel_cones(cones: list[tuple]) -> list[Any]:
    """Clarabel cone objects from the ``(kind, size)`` list of a conic structure."""
    make = {
        "zero": clarabel.ZeroConeT,
        "nonneg": clarabel.NonnegativeConeT,
        "soc": clarabel.SecondOrderConeT,
    }
    out = []
    for kind, arg in cones:
        if kind not in make:
            raise SolverError(f"internal: unknown cone kind {kind!r}")
        out.append(make[kind](arg))
    return out


class _CscLists:
    """A CSC matrix as plain lists, the attributes Clarabel's Python interface reads.

    Clarabel copies ``data``, ``indices``, ``indptr``, ``nnz`` and ``shape`` into its own
    matrix when a solver is made; from Python lists that copy is cheaper than from numpy
    arrays, and it skips building a checked ``scipy.sparse.csc_matrix`` (about 40 % of
    the cost of making a solver for a 4-contact program). The pattern comes from a
    :class:`~grasp.solvers.conic.Structure`, which is canonical (sorted, no duplicates).
    If a Clarabel version refuses it, :func:`_default_solver` falls back to scipy.
    """

    has_canonical_format = True
    has_sorted_indices = True

    def __init__(self, data: list, indices: list, indptr: list, shape: tuple) -> None:
        self.data, self.indices, self.indptr, self.shape = data, indices, indptr, shape
        self.nnz = len(data)


#: Whether Clarabel took :class:`_CscLists` (None: not tried yet in this process).
_LISTS_ACCEPTED: list[bool | None] = [None]


def _default_solver(
    structure: Structure,
    values: Values,
    q: NDArray[np.float64],
    cones: list[Any],
    settings: clarabel.DefaultSettings,
) -> Any:
    """``clarabel.DefaultSolver`` for a structure's pattern and values (lists, or scipy)."""
    (a_ptr, a_ind, a_shape), (p_ptr, p_ind, p_shape) = structure.A_pattern, structure.P_pattern
    if _LISTS_ACCEPTED[0] is not False:
        (a_ptr_l, a_ind_l), (p_ptr_l, p_ind_l) = structure.pattern_lists
        try:
            solver = clarabel.DefaultSolver(
                _CscLists(values.P.tolist(), p_ind_l, p_ptr_l, p_shape),
                q.tolist(),
                _CscLists(values.A.tolist(), a_ind_l, a_ptr_l, a_shape),
                values.b.tolist(),
                cones,
                settings,
            )
        except (TypeError, AttributeError, ValueError):
            _LISTS_ACCEPTED[0] = False
        else:
            _LISTS_ACCEPTED[0] = True
            return solver
    A = sparse.csc_matrix((values.A, a_ind, a_ptr), shape=a_shape)
    P = sparse.csc_matrix((values.P, p_ind, p_ptr), shape=p_shape)
    return clarabel.DefaultSolver(P, q, A, values.b, cones, settings)


def _update_values(solver: Any, new: Values, old: Values) -> None:
    """``DefaultSolver.update`` with the new values of ``A``, ``b`` (and ``P`` if changed).

    As lists when Clarabel takes them (half the cost of numpy arrays for a 4-contact program).
    """
    lists = _LISTS_ACCEPTED[0] is not False
    kw: dict[str, Any] = (
        {"A": new.A.tolist(), "b": new.b.tolist()} if lists else {"A": new.A, "b": new.b}
    )
    if new.P.size and not np.array_equal(new.P, old.P):
        kw["P"] = new.P.tolist() if lists else new.P
    solver.update(**kw)
