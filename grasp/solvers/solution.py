"""Solutions of grip-force problems that check themselves against the exact contact models.

A :class:`Solution` holds, per load case and contact, the local wrench and what it means for
the patch (normal force, patch size, torsion limit and how close to it), the joint torques if
the problem has hand data, the status, and timings. :meth:`Solution.verify` recomputes the
residuals from the problem and the wrenches alone, whatever solver produced them
(:mod:`grasp.solvers.exact_check`: equilibrium, contact and torque residuals, each relative
to the problem's scale; a non-finite wrench or residual never passes). The check's names
(:data:`CHECK_TOL`, :class:`Residuals`, :func:`residuals`, ...) are importable from here too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from grasp.errors import ValidationError
from grasp.grasping.problem import GraspProblem
from grasp.solvers._json import json_value
from grasp.solvers.exact_check import (  # noqa: F401 (the check's public path is here too)
    CHECK_TOL,
    FORCE_FLOOR,
    MAX_CHECK_TOL,
    Residuals,
    check_tolerance,
    force_scales_many,
    joint_torques_all,
    objective_value,
    residuals,
    residuals_many,
)

STATUSES = ("optimal", "feasible", "infeasible", "failed")


@dataclass(frozen=True)
class ContactResult:
    """One contact's wrench and patch state in one load case.

    Attributes:
        name: Contact name.
        model: Model name.
        wrench_local: ``(f_x, f_y, f_z, m_x, m_y, m_z)`` [N, N·m], contact frame, about
            the contact point; what the finger applies on the object.
        wrench_world: The same in world axes about the contact point [N, N·m].
        normal_force: ``f_z`` [N].
        half_width: Patch half-width (hemisphere: radius) [m] at ``f_z``, None for a point.
        half_length: Patch half-length [m] (hemicylinder), else None.
        torsion_limit: ``m_max(f_z)`` [N·m], None without torsion.
        torsion_ratio: ``|m_z|/m_max`` (1 = at the torsion limit), None without torsion.
        friction_utilisation: ``‖f_t‖/(μ f_z)``.
        utilisation: ``‖(f_t, m_z/e)‖/(μ f_z)`` (≤ 1 admissible).
        violation: Exact-model violation [N].
    """

    name: str
    model: str
    wrench_local: NDArray[np.float64]
    wrench_world: NDArray[np.float64]
    normal_force: float
    half_width: float | None
    half_length: float | None
    torsion_limit: float | None
    torsion_ratio: float | None
    friction_utilisation: float
    utilisation: float
    violation: float


@dataclass(frozen=True)
class LoadCaseResult:
    """Results for one load case.

    Attributes:
        external_wrench: The load ``w_k`` [N, N·m], world, about the object origin (already
            multiplied by the margin scale for ``max_margin``).
        contacts: Per-contact results.
        joint_torques: The contacts' part ``τ = Σ J_iᵀ λ_i^world`` [N·m], or None without
            hand data.
        torque_margins: ``τ_max - |τ + τ_0|`` [N·m] (τ_0 the problem's joint torque offset,
            :attr:`GraspProblem.torque_bounds`), or None without limits.
    """

    external_wrench: NDArray[np.float64]
    contacts: tuple[ContactResult, ...]
    joint_torques: NDArray[np.float64] | None
    torque_margins: NDArray[np.float64] | None


#: Version of the ``grasp solve --json`` record (``grasp schema solution``); raised when a
#: key is renamed or removed, not when one is added.
SCHEMA_VERSION = 1


def _wrench(w: Any, zero: float, length: float) -> list[float]:
    """A wrench ``(f, m)`` as JSON, noise printed as 0.

    Forces below ``zero`` [N] and moments below ``zero·length`` [N·m] become 0 (the exact
    check's equilibrium test, module docstring).
    """
    return json_value(w[:3], zero) + json_value(w[3:], zero * length)


@dataclass(frozen=True)
class Solution:
    """The result of :func:`grasp.solvers.solve` (qpsolvers-style: it can verify itself).

    Attributes:
        problem: The problem solved.
        status: ``"optimal"`` (a verified exact-feasible point that met the method's
            stopping test: a KKT point, a *local* certificate for the non-convex
            variable-patch models), ``"feasible"`` (a verified exact-feasible point, but
            the method stopped before its stopping test, e.g. at ``max_iter``),
            ``"infeasible"`` (an outer approximation proves it) or ``"failed"``
            (numerical breakdown; ``message`` says which and what to try).
        message: Why (for infeasible/failed) or a short note.
        solver: Which method produced it (``"clarabel"``, ``"cvxpy"``, ``"sequential"``,
            ``"ipopt"``).
        wrenches_local: (K, k, 6) local contact wrenches [N, N·m] (zeros when not found).
        scale: Margin scale s for ``max_margin`` (1 otherwise).
        iterations: Solver iterations (conic programs for ``"sequential"``, IPOPT
            iterations for ``"ipopt"``, interior-point iterations otherwise).
        build_time: Seconds spent building the program(s).
        solve_time: Seconds spent solving.
        extras: Solver-specific data (raw statuses, histories).
    """

    problem: GraspProblem
    status: str
    message: str = ""
    solver: str = ""
    wrenches_local: NDArray[np.float64] | None = None
    scale: float = 1.0
    iterations: int = 0
    build_time: float = 0.0
    solve_time: float = 0.0
    extras: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ValueError(f"status {self.status!r} not in {STATUSES}")
        p = self.problem
        W = self.wrenches_local
        shape = (p.n_cases, p.n_contacts, 6)
        W = np.zeros(shape) if W is None else np.asarray(W, dtype=float)
        if W.size != p.n_cases * p.n_contacts * 6:  # a named error, not numpy's (issue 25)
            raise ValidationError(
                "Solution.wrenches_local",
                W.shape,
                f"an array of shape {shape} (load cases, contacts, wrench components)",
            )
        object.__setattr__(self, "wrenches_local", W.reshape(shape))

    @property
    def found(self) -> bool:
        """Whether the solver returned an optimal solution."""
        return self.status == "optimal"

    @property
    def has_point(self) -> bool:
        """Whether the wrenches are a verified exact-feasible point (optimal or feasible)."""
        return self.status in ("optimal", "feasible")

    @property
    def converged(self) -> bool:
        """Optimal, and the method met its stopping test.

        ``"optimal"`` means a point that passed the exact check at the end of the
        method's optimisation and met its stopping test. The sequential method can stop
        at ``max_iter`` (or at a restricted program it cannot solve) before its stopping
        test: the point is then exact-feasible but reported ``"feasible"``, with
        ``extras["converged"]`` False and a ``message`` saying "not converged". One-shot
        convex methods always converge.
        """
        return self.found and bool(self.extras.get("converged", True))

    @property
    def certificate(self) -> str | None:
        """What "optimal" certifies: ``"global"``, ``"local"`` or None (not optimal).

        ``"global"``: every contact model is convex, so one conic program is exact.
        ``"local"``: a variable patch makes the problem non-convex; the point is a KKT
        point of the exact problem, and other local optima may be lower.
        """
        if not self.found:
            return None
        return "global" if self.problem.convex else "local"

    # --- derived results ------------------------------------------------------------------

    @property
    def objective(self) -> float | None:
        """Objective value recomputed from the wrenches (None unless optimal or feasible)."""
        if not self.has_point:
            return None
        return objective_value(self.problem, self.wrenches_local, self.scale)

    @property
    def cases(self) -> tuple[LoadCaseResult, ...]:
        """Per load case results."""
        p = self.problem
        out = []
        for k in range(p.n_cases):
            contacts = []
            for i, c in enumerate(p.contacts):
                m = c.wrench_model
                w = self.wrenches_local[k, i]
                fz = float(w[2])
                contacts.append(
                    ContactResult(
                        name=c.name,
                        model=m.name,
                        wrench_local=w.copy(),
                        wrench_world=p.world_wrench(i, w),
                        normal_force=fz,
                        half_width=m.half_width(fz),
                        half_length=m.half_length,
                        torsion_limit=m.torsion_limit(fz) if m.has_torsion else None,
                        torsion_ratio=m.torsion_ratio(w),
                        friction_utilisation=m.friction_utilisation(w),
                        utilisation=m.utilisation(w),
                        violation=m.violation(w),
                    )
                )
            tau = p.joint_torques(self.wrenches_local[k])
            margins = None
            if tau is not None and p.torque_limits is not None:
                margins = p.torque_limits - np.abs(tau + p.torque_offset)
            out.append(
                LoadCaseResult(self.scale * p.external_wrenches[k], tuple(contacts), tau, margins)
            )
        return tuple(out)

    @property
    def contacts(self) -> tuple[ContactResult, ...]:
        """Per-contact results of the first load case."""
        return self.cases[0].contacts

    @property
    def joint_torques(self) -> NDArray[np.float64] | None:
        """Joint torques [N·m] of the first load case, None without hand data."""
        return self.problem.joint_torques(self.wrenches_local[0])

    # --- on a robot: joint impedance (grasp.hands.impedance, grasp.solvers.robot) --------

    @property
    def joint_stiffness(self) -> NDArray[np.float64] | None:
        """Joint stiffness K [N·m/rad; N/m prismatic] of the hand's impedance control, or None."""
        from grasp.solvers.robot import joint_stiffness_of

        return joint_stiffness_of(self.problem)

    @property
    def joint_targets(self) -> NDArray[np.float64] | None:
        """``q_cmd = q* + K⁻¹ (τ_c + τ_g)`` [rad; m] of the first load case, or None."""
        from grasp.solvers.robot import joint_targets_of

        return joint_targets_of(self)

    @property
    def grasp_stiffness(self) -> NDArray[np.float64] | None:
        """The object's 6×6 stiffness through fingers and contacts (first load case), or None."""
        from grasp.solvers.robot import grasp_stiffness_of

        return grasp_stiffness_of(self)

    @property
    def warnings(self) -> tuple[str, ...]:
        """What to know before sending the answer to a robot (the JSON's ``warnings``)."""
        from grasp.solvers.margin import margin_record
        from grasp.solvers.robot import robot_warnings

        return tuple(margin_record(self)["warnings"]) + tuple(robot_warnings(self))

    @property
    def normal_forces(self) -> NDArray[np.float64]:
        """(K, k) normal forces [N]."""
        return self.wrenches_local[:, :, 2].copy()

    # --- checks ---------------------------------------------------------------------------

    def verify(self, tol: float = 1e-7) -> Residuals:
        """Residuals recomputed from the problem's exact models (module docstring).

        ``tol`` is relative to the problem's force and torque scales, a number in
        ``(0, MAX_CHECK_TOL]`` (else :class:`~grasp.errors.ValidationError`); a NaN or
        infinite wrench gives infinite residuals (never ``ok``). Wrenches of another shape
        than ``(n_cases, n_contacts, 6)`` raise a ``ValidationError`` too.
        """
        tol = check_tolerance("tol", tol)
        p, W = self.problem, self.wrenches_local
        shape = (p.n_cases, p.n_contacts, 6)
        if getattr(W, "shape", None) != shape:
            raise ValidationError(
                "Solution.wrenches_local",
                getattr(W, "shape", type(W).__name__),
                f"an array of shape {shape} (load cases, contacts, wrench components)",
            )
        return residuals(p, W, self.scale, tol)

    def is_optimal(self, tol: float = 1e-7) -> bool:
        """Status optimal and every residual ≤ ``tol``."""
        return self.found and self.verify(tol).ok

    def to_dict(self, tol: float = 1e-7) -> dict[str, Any]:
        """The ``grasp solve --json`` record (plain lists, floats and None).

        Every key, type, unit and frame is in docs/formats.md and the JSON Schema
        ``grasp schema solution``. Values a result does not define are None (JSON null):
        the objective, the wrenches, patch sizes, utilisations, joint torques and residuals
        of an infeasible or failed result (a ``"feasible"`` result has its verified point).
        Solver noise below the exact check's tolerance prints as 0: forces below
        ``tol·force_scale`` [N], moments below that times the length scale [N·m], joint
        torques below ``tol·torque_scale`` [N·m], ratios below ``tol``. No value prints as
        ``-0.0``.
        """
        from grasp._version import __version__
        from grasp.solvers.margin import margin_record

        p = self.problem
        has = self.has_point
        res = self.verify(tol)
        zero_f = tol * res.force_scale if has and math.isfinite(res.force_scale) else 0.0
        zero_t = tol * res.torque_scale if has and math.isfinite(res.torque_scale) else 0.0
        case0 = self.cases[0]

        def contacts(case: LoadCaseResult) -> list[dict[str, Any]]:
            return [self._contact_dict(i, cr, tol, zero_f) for i, cr in enumerate(case.contacts)]

        def torques(tau: Any) -> Any:
            return json_value(tau, zero_t) if has and tau is not None else None

        out: dict[str, Any] = {
            "grasp_version": __version__,
            "schema_version": SCHEMA_VERSION,
            "problem": p.name or None,
            "status": self.status,
            "message": self.message,
            "objective": json_value(self.objective),
            "objective_name": p.objective,
            "certificate": self.certificate,
            "solver": self.solver,
            "object": {
                "origin": json_value(p.origin_world),
                "external_wrench": json_value(case0.external_wrench),
            },
            "contacts": contacts(case0),
            "residuals": (
                {k: json_value(v) for k, v in res.to_dict().items()}
                if has
                else dict.fromkeys(("equilibrium", "contact", "torque"))
            ),
            "iterations": int(self.iterations),
            "timings": {"build": float(self.build_time), "solve": float(self.solve_time)},
        }
        newton = self.extras.get("newton")
        if newton is not None:  # the sequential method's Newton polish ended the solve
            out["newton"] = {
                "iterations": int(newton["iterations"]),
                "rounds": int(newton["rounds"]),
                "kkt_residual": float(newton["kkt_residual"]),
                "released": [[int(i) for i in r] for r in newton["released"]],
            }
        out.update(margin_record(self))  # holding margin, warnings, fingertip parameters
        from grasp.solvers.robot import robot_record

        out.update(robot_record(self, out["warnings"]))  # joint targets, grasp stiffness
        if p.objective == "max_margin":
            out["margin"] = json_value(self.scale if has else None)
        if p.hand is not None:
            out["hand"] = {
                str(k): json_value(v) if not isinstance(v, str) else v
                for k, v in dict(p.hand).items()
            }
        if p.has_hand:
            out["joint_torques"] = torques(case0.joint_torques)
            out["torque_limits"] = json_value(p.torque_limits)
            tau_g = p.joint_torque_offset
            if tau_g is None:
                tau_g = (p.hand or {}).get("joint_torques_gravity")
            if tau_g is not None and case0.joint_torques is not None:
                # the offset the limits apply to (a hand's links' weight, grasp.hands.gravity),
                # reported beside the contact part
                tau_g = np.asarray(tau_g, dtype=float)
                out["joint_torques_contact"] = torques(case0.joint_torques)
                out["joint_torques_gravity"] = json_value(tau_g)
                out["joint_torques_total"] = torques(case0.joint_torques + tau_g)
        if p.n_cases > 1:
            out["load_cases"] = [
                {
                    "external_wrench": json_value(c.external_wrench),
                    "contacts": contacts(c),
                    "joint_torques": torques(c.joint_torques),
                }
                for c in self.cases
            ]
        return out

    def _contact_dict(
        self, i: int, cr: ContactResult, tol: float = 1e-7, zero_force: float = 0.0
    ) -> dict[str, Any]:
        """One contact's JSON record; ``zero_force`` [N] is the noise level of its forces."""
        c = self.problem.contacts[i]
        out = {
            "name": cr.name,
            "point": json_value(c.point_world),
            "frame": json_value(c.frame_world),
            "model": cr.model,
            "friction": json_value(c.friction),
            "wrench_local": None,
            "normal_force": None,
            "half_width": None,
            "half_length": json_value(cr.half_length),
            "torsion_limit": None,
            "torsion_ratio": None,
            "friction_utilisation": None,
            "utilisation": None,
        }
        if self.has_point:  # otherwise the wrench, and all that follows from it, is undefined
            out.update(
                wrench_local=_wrench(cr.wrench_local, zero_force, self.problem.length_scale),
                normal_force=json_value(cr.normal_force, zero_force),
                half_width=json_value(cr.half_width),
                torsion_limit=json_value(cr.torsion_limit),
                torsion_ratio=json_value(cr.torsion_ratio, tol),
                friction_utilisation=json_value(cr.friction_utilisation, tol),
                utilisation=json_value(cr.utilisation, tol),
            )
        return out

    def summary(self) -> str:
        """A few human-readable lines."""
        head = f"{self.solver}: {self.status}"
        if self.message:
            head += f" ({self.message})"
        if not self.has_point:
            return head
        lines = [head + f", objective {self.objective:.6g} ({self.problem.objective})"]
        for cr in self.contacts:
            lines.append(
                f"  {cr.name}: f_z = {cr.normal_force:.4g} N, utilisation {cr.utilisation:.3f}"
            )
        return "\n".join(lines)
