"""The disturbance program: largest ``s`` with ``Σ_i G_i λ_i + s d + w_ext = 0`` (theory §6).

One conic program per grasp: a :class:`grasp.solvers.clarabel.ClarabelProgram` of the
grasp as a 1-case ``max_margin`` problem (:func:`base_problem`), whose margin column is
``s``. The direction ``d`` (the load scaled by ``s``) and the fixed load ``w_ext`` (a
:class:`grasp.solvers.conic.Geometry` load not scaled by ``s``) are changed by value-only
updates, and so are the contact specs while their kinds stay.

Contacts enter as :class:`~grasp.solvers.conic.ContactSpec` s from :mod:`grasp.solvers`:
exact for the convex models (:func:`~grasp.solvers.clarabel.convex_spec`) or the outer
relaxation of :func:`~grasp.solvers.clarabel.frozen_spec`. The restricted programs of
variable patches are the sequential method's own (:mod:`grasp.solvers.sequential`, run
by :class:`grasp.quality.GraspEvaluator` with this program's loads). The class is not shared between
threads: each call of the public functions makes its own.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from grasp.errors import SolverError
from grasp.grasping.problem import GraspProblem
from grasp.solvers.clarabel import ClarabelProgram
from grasp.solvers.conic import ContactSpec, Geometry
from grasp.solvers.solution import residuals


@dataclass
class RawSolve:
    """One solve of the disturbance program."""

    status: str
    s: float
    wrenches_local: NDArray[np.float64]  # (k, 6)
    iterations: int
    wall_time: float
    clarabel_time: float


class DisturbanceProgram:
    """The disturbance program of one grasp, re-solvable for new directions and specs.

    Args:
        base: The grasp as a ``max_margin`` problem with one load case (its wrench is any
            non-zero direction; the budget and bounds are the quality's limits).
        specs: One :class:`ContactSpec` per contact.
        external_wrench: Fixed load ``w_ext`` [N, N·m] (world, about the origin), or None.
        settings: Clarabel settings overriding the defaults.

    Attributes:
        program: The underlying :class:`~grasp.solvers.clarabel.ClarabelProgram`.
    """

    def __init__(
        self,
        base: GraspProblem,
        specs: list[ContactSpec],
        external_wrench: NDArray[np.float64] | None = None,
        settings: dict[str, Any] | None = None,
    ) -> None:
        if base.objective != "max_margin" or base.n_cases != 1:
            raise SolverError("internal: the disturbance program needs a 1-case max_margin base")
        self.base = base
        self.direction = np.array(base.external_wrenches[0], dtype=float)
        self.external_wrench = (
            None if external_wrench is None else np.asarray(external_wrench, dtype=float)
        )
        self.program = ClarabelProgram(base, specs, settings=settings)
        if self.external_wrench is not None:
            self.program.update(geometry=self._geometry())

    @property
    def specs(self) -> list[ContactSpec]:
        """The current contact specs."""
        return self.program.specs

    def _geometry(self) -> Geometry:
        g = self.program.geometry
        fixed = None if self.external_wrench is None else self.external_wrench[None, :]
        return Geometry(g.G, g.length_scale, self.direction[None, :], fixed)

    def set_direction(self, direction: NDArray[np.float64]) -> None:
        """Change ``d`` [N, N·m] in place (a value-only update)."""
        self.direction = np.asarray(direction, dtype=float).reshape(6)
        self.program.update(geometry=self._geometry())

    def set_specs(self, specs: list[ContactSpec]) -> None:
        """Change how contacts enter, and load :attr:`direction`.

        A value-only update while the contact kinds stay the same.
        """
        self.program.update(specs=specs, geometry=self._geometry())

    def solve(self) -> RawSolve:
        """Run Clarabel on the current data."""
        raw = self.program.solve()
        x = raw.x
        # the point is returned whatever the status: an unconverged restricted program can
        # still give an exact-feasible point (the caller checks it)
        if x.size == self.program.structure.layout.n and np.all(np.isfinite(x)):
            W = self.program.wrenches(x)[0]
            s = self.program.margin(x)
        else:
            W = np.zeros((self.base.n_contacts, 6))
            s = float("nan")
        return RawSolve(raw.status, s, W, raw.iterations, raw.solve_time, raw.clarabel_time)

    def residual(self, s: float, W: NDArray[np.float64]) -> float:
        """Worst exact residual [N] of ``(s, λ)``: equilibrium, exact models, bounds, budget.

        Equilibrium ``max(‖Σ forces‖, ‖Σ moments‖/L)`` of ``Σ G_i λ_i + s d + w_ext``
        (:func:`grasp.solvers.solution.residuals`).
        """
        r = residuals(self.base, W[None], s, geometry=self.program.geometry)
        return max(r.equilibrium, r.contact, r.torque)


def base_problem(
    problem: GraspProblem,
    direction: NDArray[np.float64],
    budget: float | None,
    f_max: float | None,
    joint_torque_limits: bool = False,
) -> GraspProblem:
    """The grasp as a 1-case ``max_margin`` problem along ``direction`` within the limits.

    Contacts keep their models and lower bounds; ``f_max`` [N] caps every contact's upper
    bound; ``budget`` [N] bounds ``Σ f_z``; mass and loads are dropped. Jacobians and torque
    limits are dropped too (the quality is a property of the contacts and the force limits)
    unless ``joint_torque_limits``: then ``|Σ J_iᵀ λ_i + τ_0| ≤ τ_max`` is a constraint of
    the program, like in the grip problem (a hand that cannot push harder; τ_0 the joint
    torque offset, e.g. the links' weight, which does not scale with the disturbance).
    """
    keep = joint_torque_limits and problem.torque_limits is not None
    contacts = []
    for c in problem.contacts:
        lo, hi = c.normal_force_bounds
        if f_max is not None:
            hi = f_max if hi is None else min(hi, f_max)
        contacts.append(
            replace(
                c,
                model=c.wrench_model,
                normal_force_bounds=(min(lo, hi) if hi is not None else lo, hi),
                jacobian=c.jacobian if keep else None,
            )
        )
    return GraspProblem(
        contacts,
        origin_world=problem.origin_world,
        wrench=np.asarray(direction, dtype=float),
        mass=0.0,
        objective="max_margin",
        normal_force_budget=budget,
        torque_limits=problem.torque_limits if keep else None,
        joint_torque_offset=problem.joint_torque_offset if keep else None,
        name=problem.name,
    )
