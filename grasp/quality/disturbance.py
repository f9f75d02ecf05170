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
  (theory §5). The answer is computed by the sequential conic scheme of
  :mod:`grasp.solvers.sequential` adapted to this objective: the first program holds every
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
from grasp.solvers.sequential import SEQUENTIAL_SETTINGS, point_spec, restriction_spec
from grasp.solvers.solution import CHECK_TOL

_SOLVED = SOLVED_STATUSES
_INFEASIBLE = INFEASIBLE_STATUSES
_INFEASIBLE_MESSAGE = (
    "the external wrench cannot be resisted within the limits with any multiple of the "
    "direction (certified by the convex program or its outer relaxation)"
)


#: A variable patch whose normal force is below this fraction of the force limit is held
#: as a point contact in the next restriction.
POINT_MODE_FRACTION = 1e-7

#: A variable patch shrinking below this fraction of the largest normal force is also tried
#: as a point contact.
TRIAL_POINT_RELATIVE = 0.05

#: Settings of the restricted programs (every accepted iterate is
#: checked against the exact models anyway).
RESTRICTION_SETTINGS: dict[str, Any] = SEQUENTIAL_SETTINGS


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
        rtol: Stop the sequential scheme when the estimated remaining gain is below
            ``rtol · max(|s|, s_ref)``.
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
        self.force_limit = self.budget if self.budget is not None else float(sum(tops))
        self.floor = POINT_MODE_FRACTION * self.force_limit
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
            self.restricted = DisturbanceProgram(
                self.base,
                [point_spec(m, self.floor) for m in self.models],
                self.external_wrench,
                {**RESTRICTION_SETTINGS, **(settings or {})},
            )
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
        self._point_scale = math.nan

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
        prog = self.restricted
        prog.direction = d
        starts = [[point_spec(m, self.floor) for m in self.models]]
        if up.status in _SOLVED:
            W0 = up.wrenches_local
            floor = max(self.floor, 1e-6 * float(np.max(W0[:, 2])))
            starts.append(
                [
                    restriction_spec(m, max(float(W0[i, 2]), 0.0), floor)
                    for i, m in enumerate(self.models)
                ]
            )
        best, best_res = None, math.inf
        self.last_point_scale = math.nan
        for j, specs in enumerate(starts):
            raw, res, used, secs = self._ccp(specs)
            n, t = n + used, t + secs
            if j == 0 and raw is not None:
                self.last_point_scale = self._point_scale
            if raw is not None and (best is None or raw.s > best.s):
                best, best_res = raw, res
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

    def _usable(self, raw: RawSolve) -> float:
        """Exact residual [N] of a restricted program's point (inf if it has none).

        Any status but infeasibility is accepted when the point passes the exact check:
        it is then a valid iterate even if the program was not solved to tolerance.
        """
        if raw.status in _INFEASIBLE or not math.isfinite(raw.s):
            return math.inf
        return self.restricted.residual(raw.s, raw.wrenches_local)

    def _restriction(self, W: NDArray[np.float64], point: float = 0.0) -> list:
        """Restriction specs at the normal forces of ``W``; contacts below ``point``·max held."""
        top = float(np.max(W[:, 2]))
        floor = max(self.floor, 1e-6 * top, point * top)
        return [
            restriction_spec(m, max(float(W[i, 2]), 0.0), floor) for i, m in enumerate(self.models)
        ]

    def _ccp(self, specs: list) -> tuple[RawSolve | None, float, int, float]:
        """Sequential restrictions from ``specs``: (best iterate or None, residual, programs, s).

        Each step linearises at the last accepted normal forces; a variable patch whose
        force shrinks below :data:`TRIAL_POINT_RELATIVE` of the largest is also tried as a
        point contact (the restriction only lets a force decay geometrically). A step is
        kept only if it passes the exact check and increases ``s``.
        """
        prog = self.restricted
        prog.set_specs(specs)
        raw = prog.solve()
        n, t = 1, raw.wall_time
        res = self._usable(raw)
        if res > CHECK_TOL:
            return None, math.inf, n, t
        self._point_scale = raw.s
        best, best_res = raw, res
        prev_W = None
        gains: list[float] = []
        while n < self.max_iter:
            W = best.wrenches_local
            if len(gains) >= 2 and gains[-2] > 0 and prev_W is not None:
                # Aitken-type extrapolation of the linearisation point once a linear rate is
                # visible: any point gives a valid restriction; kept only if better
                rate = gains[-1] / gains[-2]
                if 0.05 < rate < 0.95:
                    Wx = W.copy()
                    step = rate / (1.0 - rate) * (W[:, 2] - prev_W[:, 2])
                    Wx[:, 2] = np.maximum(W[:, 2] + step, 0.5 * W[:, 2])
                    prog.set_specs(self._restriction(Wx))
                    ext = prog.solve()
                    n, t = n + 1, t + ext.wall_time
                    eres = self._usable(ext)
                    if eres <= CHECK_TOL and ext.s > best.s:
                        prev_W = best.wrenches_local
                        gains.append(ext.s - best.s)
                        gains = gains[-1:]
                        best, best_res = ext, eres
                        continue
            prog.set_specs(self._restriction(W))
            raw = prog.solve()
            n, t = n + 1, t + raw.wall_time
            res = self._usable(raw)
            cand, cand_res = (raw, res) if res <= CHECK_TOL else (None, math.inf)
            if prev_W is not None and n < self.max_iter and self._shrinking(prev_W, W):
                prog.set_specs(self._restriction(W, TRIAL_POINT_RELATIVE))
                trial = prog.solve()
                n, t = n + 1, t + trial.wall_time
                tres = self._usable(trial)
                if tres <= CHECK_TOL and (cand is None or trial.s > cand.s):
                    cand, cand_res = trial, tres
            if cand is None or not cand.s > best.s:
                break
            gain = cand.s - best.s
            prev_W = best.wrenches_local
            best, best_res = cand, cand_res
            r = min(gain / gains[-1], 0.99) if gains and gains[-1] > 0 else 0.0
            gains.append(gain)
            if gain / (1.0 - r) <= self.rtol * max(abs(best.s), 1e-12):
                break
        return best, best_res, n, t

    def _shrinking(self, W_old: NDArray[np.float64], W_new: NDArray[np.float64]) -> bool:
        top = float(np.max(W_new[:, 2]))
        for i, m in enumerate(self.models):
            f0, f1 = float(W_old[i, 2]), float(W_new[i, 2])
            if not m.convex and 1e-6 * top < f1 < TRIAL_POINT_RELATIVE * top and f1 < 0.95 * f0:
                return True
        return False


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
