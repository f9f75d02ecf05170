"""Largest disturbance wrench a grasp resists along a direction, with soft contacts.

For a grasp (its contacts and their models), a direction ``d`` [N, N·m] (world axes, about
the object origin) and force limits, the quality along ``d`` is (theory §6)

    maximise s   s.t.  Σ_i G_i λ_i + s d + w_ext = 0,   λ_i admissible (exact model),
                       Σ_i f_z,i ≤ N_budget  and/or  f_z,i ≤ f_max,

``w_ext`` an optional fixed load. ``s d`` is the largest disturbance resisted; ``s`` is in
multiples of ``d`` (for a unit force direction, newtons; for a unit moment, N·m).

- **Convex models** (point, fixed patch): one SOCP, exact (to solver tolerance);
  ``lower_bound = upper_bound = s``.
- **Variable patches** (power law, hemicylinder): the wrench set at the budget is not convex
  (theory §5). The answer is computed by the sequential conic method of
  :mod:`grasp.solvers.sequential` itself (its restricted steps, point-contact trials,
  extrapolation and stopping test: :meth:`~grasp.solvers.sequential.SequentialMethod.refine`)
  on the disturbance program (the direction as the margin-scaled load, ``w_ext`` fixed):
  this module has no loop of its own. The first program holds every
  variable patch as a point contact (exact-feasible: a point contact's wrenches are
  admissible for every patch), and each next program is the convex restriction linearised
  at the previous normal forces, which contains the previous point. So every iterate is
  exact-feasible and ``s`` never decreases; the limit is a KKT point (convex-concave
  procedure). A second run starts from the restriction linearised at the normal forces of
  the outer relaxation below (any linearisation point gives a valid restriction), and the
  better of the two is kept, since a non-convex problem can have several stationary
  points. ``s`` is therefore a **certified lower bound** (it is resisted, checked
  against the exact models), and ``upper_bound`` comes from the convex outer relaxation
  with each patch frozen at the largest normal force it can carry
  (:func:`grasp.solvers.clarabel.frozen_spec`): the true maximum lies in
  ``[lower_bound, upper_bound]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasp import _validation as check
from grasp.errors import ValidationError
from grasp.grasping.problem import GraspProblem
from grasp.quality.directions import scaled_norm
from grasp.quality.program import DisturbanceProgram, RawSolve, base_problem
from grasp.solvers.clarabel import (
    INFEASIBLE_STATUSES,
    SOLVED_STATUSES,
    convex_spec,
    frozen_spec,
)
from grasp.solvers.equilibrium import Geometry
from grasp.solvers.sequential import ProgramCache, SequentialMethod, State, point_spec
from grasp.solvers.solution import CHECK_TOL

_SOLVED = SOLVED_STATUSES
_INFEASIBLE = INFEASIBLE_STATUSES
_INFEASIBLE_MESSAGE = (
    "the external wrench cannot be resisted within the limits with any multiple of the "
    "direction (certified by the convex program or its outer relaxation)"
)


@dataclass(frozen=True)
class DisturbanceResult:
    """The largest disturbance resisted along one direction.

    Attributes:
        status: ``"optimal"`` (a verified answer), ``"infeasible"`` (only with an external
            wrench: no multiple of ``d`` makes it resistible; certified) or ``"failed"``.
        message: Why it failed, or a note (e.g. the load alone is not resisted).
        direction: The direction ``d`` [N, N·m], world axes, about the object origin.
        scale: ``s``, the largest multiple of ``d`` resisted (dimensionless multiple of d);
            for variable patches a certified lower bound (module docstring).
        lower_bound: Certified lower bound on the true maximum ``s`` (= ``scale``).
        upper_bound: Upper bound on the true maximum ``s`` (= ``scale`` for convex models,
            the outer relaxation's value for variable patches).
        wrench: ``s d`` [N, N·m], the disturbance resisted.
        magnitude: ``‖(f, m/L)‖`` of ``s d`` [N], in the wrench space scaled by ``L``.
        length_scale: ``L`` [m] used for ``magnitude`` and the equilibrium residual.
        wrenches_local: (k, 6) contact wrenches [N, N·m], contact frames, at the answer.
        normal_force_budget: ``N_budget`` [N] on ``Σ f_z``, or None.
        max_normal_force: ``f_max`` [N] on every contact, or None.
        external_wrench: Fixed load ``w_ext`` [N, N·m] also resisted, or None.
        contact_models: Each contact's model, as :meth:`ContactModel.describe` gives it.
        model: ``"convex"`` or the variable-patch model names (e.g. ``"power_law"``).
        method: ``"socp"`` (convex, exact) or ``"sequential"`` (variable patches).
        residual: Worst exact residual [N] (equilibrium, model violation, limits).
        conic_programs: Number of conic programs solved (including the outer relaxation).
        solve_time: Seconds in Clarabel (wall clock around its ``solve``).
    """

    status: str
    message: str
    direction: NDArray[np.float64]
    scale: float
    lower_bound: float
    upper_bound: float
    wrench: NDArray[np.float64]
    magnitude: float
    length_scale: float
    wrenches_local: NDArray[np.float64]
    normal_force_budget: float | None
    max_normal_force: float | None
    external_wrench: NDArray[np.float64] | None
    contact_models: tuple[str, ...]
    model: str
    method: str
    residual: float
    conic_programs: int
    solve_time: float

    @property
    def found(self) -> bool:
        """Whether a verified answer was found."""
        return self.status == "optimal"

    @property
    def units(self) -> dict[str, str]:
        """Units of the fields."""
        return {
            "scale": "multiple of direction",
            "direction": "N, N*m",
            "wrench": "N, N*m",
            "magnitude": "N (moments divided by length_scale)",
            "length_scale": "m",
            "normal_force_budget": "N",
            "max_normal_force": "N",
            "residual": "N",
        }


def _limits(problem: GraspProblem, budget: Any, f_max: Any) -> tuple[float | None, float | None]:
    if budget is None:
        budget = problem.normal_force_budget
    budget = None if budget is None else check.positive("budget", budget, "N")
    f_max = None if f_max is None else check.positive("f_max", f_max, "N")
    if budget is None and f_max is None:
        if all(c.normal_force_bounds[1] is not None for c in problem.contacts):
            return None, None
        raise ValidationError(
            "budget",
            None,
            "a normal-force budget [N] or f_max [N] (the quality is unbounded without one)",
        )
    return budget, f_max


def _direction(direction: ArrayLike) -> NDArray[np.float64]:
    d = check.vector("direction", direction, 6)
    if not np.any(d):
        raise ValidationError("direction", d.tolist(), "a non-zero wrench direction")
    return d


class GraspEvaluator:
    """Solves the disturbance problem of one grasp for many directions (structure reused).

    Args:
        problem: The grasp; its contacts' models are used, its loads and objective are not.
        budget: ``N_budget`` [N] on ``Σ f_z`` (default: the problem's
            ``normal_force_budget``).
        f_max: ``f_max`` [N] on every contact's normal force.
        external_wrench: Fixed load [N, N·m] resisted together with the disturbance.
        max_iter: Largest number of restricted programs per direction (variable patches).
        rtol: The sequential method's stopping test: the estimated remaining gain of ``s``
            below ``rtol · max(1, |s|)``
            (:meth:`grasp.solvers.sequential.SequentialMethod.remaining_of`).
        settings: Clarabel settings.
        joint_torque_limits: Keep the hand's joint torque limits ``|Σ J_iᵀ λ_i + τ_0| ≤ τ_max``
            as constraints (hand problems; default False: the contacts' limits only).

    Not thread-safe: make one per thread.
    """

    def __init__(
        self,
        problem: GraspProblem,
        *,
        budget: float | None = None,
        f_max: float | None = None,
        external_wrench: ArrayLike | None = None,
        max_iter: int = 100,
        rtol: float = 1e-9,
        settings: dict[str, Any] | None = None,
        joint_torque_limits: bool = False,
    ) -> None:
        if not isinstance(problem, GraspProblem):
            raise ValidationError("problem", type(problem).__name__, "a GraspProblem")
        self.budget, self.f_max = _limits(problem, budget, f_max)
        self.external_wrench = (
            None if external_wrench is None else check.vector("external_wrench", external_wrench, 6)
        )
        self.max_iter = int(max_iter)
        self.rtol = check.positive("rtol", rtol)
        self.base = base_problem(
            problem,
            np.array([1.0, 0, 0, 0, 0, 0]),
            self.budget,
            self.f_max,
            joint_torque_limits=joint_torque_limits,
        )
        self.models = self.base.models
        self.convex = self.base.convex
        self.length_scale = self.base.length_scale
        k = self.base.n_contacts
        tops = []
        for c in self.base.contacts:
            hi = c.normal_force_bounds[1]
            top = min(x for x in (hi, self.budget) if x is not None)
            tops.append(top)
        self.force_tops = tops
        if self.convex:
            self.exact = DisturbanceProgram(
                self.base,
                [
                    convex_spec(m, c.name)
                    for m, c in zip(self.models, self.base.contacts, strict=True)
                ],
                self.external_wrench,
                settings,
            )
        else:
            # the restricted programs belong to the sequential method (:meth:`_refine`);
            # one program per structure is kept here between directions
            self.settings = settings
            self.cache = ProgramCache(maxsize=2)
            self._geometry = Geometry.of(self.base)
            self.outer = DisturbanceProgram(
                self.base,
                [frozen_spec(m, top) for m, top in zip(self.models, tops, strict=True)],
                self.external_wrench,
                settings,
            )
        self._k = k
        #: ``s`` of the point-contact start of the last variable-patch evaluation (the
        #: inner convex approximation: point contacts are admissible for every patch).
        self.last_point_scale = math.nan

    @property
    def model_label(self) -> str:
        """``"convex"`` or the names of the variable-patch models."""
        if self.convex:
            return "convex"
        return "+".join(sorted({m.name for m in self.models if not m.convex}))

    def _result(
        self,
        d: NDArray[np.float64],
        status: str,
        message: str,
        raw: RawSolve | None,
        upper: float,
        n: int,
        t: float,
        residual: float,
        method: str,
    ) -> DisturbanceResult:
        s = raw.s if raw is not None and status == "optimal" else math.nan
        W = raw.wrenches_local if raw is not None else np.zeros((self._k, 6))
        if status == "optimal" and s < -1e-9:
            message = (
                "s < 0: the external wrench alone is not resisted within the limits; "
                "only s d with s <= the reported value (negative) is"
            )
        wrench = s * d if math.isfinite(s) else np.full(6, math.nan)
        return DisturbanceResult(
            status=status,
            message=message,
            direction=d.copy(),
            scale=s,
            lower_bound=s,
            upper_bound=upper if status == "optimal" else math.nan,
            wrench=wrench,
            magnitude=scaled_norm(wrench, self.length_scale) if math.isfinite(s) else math.nan,
            length_scale=self.length_scale,
            wrenches_local=W.copy(),
            normal_force_budget=self.budget,
            max_normal_force=self.f_max,
            external_wrench=None if self.external_wrench is None else self.external_wrench.copy(),
            contact_models=tuple(m.describe() for m in self.models),
            model=self.model_label,
            method=method,
            residual=residual,
            conic_programs=n,
            solve_time=t,
        )

    def evaluate(self, direction: ArrayLike) -> DisturbanceResult:
        """The largest disturbance along ``direction`` [N, N·m] (module docstring)."""
        d = _direction(direction)
        if self.convex:
            self.exact.set_direction(d)
            raw = self.exact.solve()
            if raw.status in _INFEASIBLE:
                return self._result(
                    d,
                    "infeasible",
                    _INFEASIBLE_MESSAGE,
                    raw,
                    math.nan,
                    1,
                    raw.wall_time,
                    math.inf,
                    "socp",
                )
            if raw.status not in _SOLVED:
                return self._result(
                    d,
                    "failed",
                    f"solver status {raw.status}",
                    raw,
                    math.nan,
                    1,
                    raw.wall_time,
                    math.inf,
                    "socp",
                )
            res = self.exact.residual(raw.s, raw.wrenches_local)
            status = "optimal" if res <= CHECK_TOL else "failed"
            msg = "" if status == "optimal" else f"fails the exact check: residual {res:.3g} N"
            return self._result(d, status, msg, raw, raw.s, 1, raw.wall_time, res, "socp")
        return self._sequential(d)

    def _sequential(self, d: NDArray[np.float64]) -> DisturbanceResult:
        n, t = 0, 0.0
        # the outer relaxation: an upper bound, a certificate of infeasibility, and a start
        self.outer.set_direction(d)
        up = self.outer.solve()
        n, t = n + 1, t + up.wall_time
        if up.status in _INFEASIBLE:
            return self._result(
                d,
                "infeasible",
                _INFEASIBLE_MESSAGE,
                None,
                math.nan,
                n,
                t,
                math.inf,
                "sequential",
            )
        upper = up.s if up.status in _SOLVED else math.inf
        # two starts of the sequential method: every variable patch held as a point contact,
        # and the restriction at the outer relaxation's normal forces
        starts: list[NDArray[np.float64] | None] = [None]
        if up.status in _SOLVED:
            starts.append(up.wrenches_local[None])
        best, best_res = None, math.inf
        self.last_point_scale = math.nan
        for j, W_lin in enumerate(starts):
            st = self._refine(d, W_lin)
            n, t = n + st.n_solves, t + st.solve_time
            if st.W is None:
                continue
            if j == 0:
                self.last_point_scale = st.history[0]
            if best is None or st.s > best.s:
                W = st.W[0]
                best = RawSolve("Solved", st.s, W, st.n_solves, st.solve_time, st.solve_time)
                best_res = self.outer.residual(st.s, W)
        if best is None:
            return self._result(
                d,
                "failed",
                "no exact-feasible point found (restricted programs failed)",
                None,
                upper,
                n,
                t,
                math.inf,
                "sequential",
            )
        return self._result(
            d, "optimal", "", best, max(upper, best.s), n, t, best_res, "sequential"
        )

    def _refine(self, d: NDArray[np.float64], W_lin: NDArray[np.float64] | None) -> State:
        """The sequential method's restricted steps along ``d`` from one start.

        ``W_lin`` (1, k, 6): the wrenches the first restriction is linearised at, or None
        for the point-contact start. The method's own steps, trials and stopping test
        (:meth:`grasp.solvers.sequential.SequentialMethod.refine`) run on the disturbance
        program: :attr:`base` with the direction ``d`` as its margin-scaled load and the
        fixed load beside it. ``st.W`` is None when the first program had no
        exact-feasible point.
        """
        fixed = None if self.external_wrench is None else self.external_wrench[None, :]
        geometry = Geometry(self._geometry.G, self.length_scale, d[None, :], fixed)
        method = SequentialMethod(
            self.base,
            max_iter=self.max_iter,
            rtol=self.rtol,
            accelerate=True,
            check_tol=CHECK_TOL,
            settings=self.settings,
            cache=self.cache,
            # no Newton polish here: it certifies the same KKT points (s higher by at most
            # 6e-10 relative on the bundled problems and pinches, never lower) but costs
            # more than the few restricted steps it saves (52 directions: 0.24 s with the
            # steps alone, 0.32 s polishing after the first program, 0.58 s after the last)
            newton=False,
            geometry=geometry,
        )
        if W_lin is None:
            first = [[point_spec(m, method.floor) for m in self.models]]
        else:
            first = method.ccp_specs(W_lin)
        st = method.refine(first, W_lin)
        return st if st is not None else method.st


def max_disturbance(
    problem: GraspProblem,
    direction: ArrayLike,
    *,
    budget: float | None = None,
    f_max: float | None = None,
    external_wrench: ArrayLike | None = None,
    settings: dict[str, Any] | None = None,
    joint_torque_limits: bool = False,
) -> DisturbanceResult:
    """Largest disturbance ``s d`` the grasp resists along ``direction`` (module docstring).

    Args:
        problem: The grasp (contacts and models; its loads and objective are ignored).
        direction: ``d`` [N, N·m], world axes, about the object origin.
        budget: ``N_budget`` [N] on ``Σ f_z`` (default: the problem's budget).
        f_max: ``f_max`` [N] on every contact's normal force.
        external_wrench: A fixed load [N, N·m] resisted with the disturbance, or None.
        settings: Clarabel settings.
        joint_torque_limits: Also honour the hand's joint torque limits (a hand problem's
            ``torque_limits`` with its contact Jacobians).

    Returns:
        A :class:`DisturbanceResult` with units, limits and the contact models.
    """
    ev = GraspEvaluator(
        problem,
        budget=budget,
        f_max=f_max,
        external_wrench=external_wrench,
        settings=settings,
        joint_torque_limits=joint_torque_limits,
    )
    return ev.evaluate(direction)
