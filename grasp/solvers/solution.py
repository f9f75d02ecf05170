"""Solutions of grip-force problems that check themselves against the exact contact models.

A :class:`Solution` holds, per load case and contact, the local wrench and what it means for
the patch (normal force, patch size, torsion limit and how close to it), the joint torques if
the problem has hand data, the status, and timings. :meth:`Solution.verify` recomputes the
residuals from the problem and the wrenches alone, whatever solver produced them:

- ``equilibrium`` [N]: ``max_k max(‖Σ forces‖, ‖Σ moments‖/r)``, r the problem's length
  scale (:attr:`GraspProblem.length_scale`);
- ``contact`` [N]: the largest exact-model violation
  (:meth:`grasp.contact.models.ContactModel.violation`), normal-force bound or budget excess;
- ``torque`` [N·m]: the largest ``|τ_j| - τ_max,j`` (0 without limits).

The check is relative: a residual passes when it is at most ``tol`` times the problem's
scale, :attr:`Residuals.force_scale` (the largest load force, load moment over r, or
normal force; :data:`FORCE_FLOOR` for a zero load with smaller forces) for the first two and
:attr:`Residuals.torque_scale` (the largest torque limit or joint torque) for the third,
so that a 1 mN load and a 1000 N squeeze are judged alike. A non-finite wrench or residual
never passes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from grasp import _validation as check
from grasp.contact.models import violations
from grasp.errors import ValidationError
from grasp.grasping.problem import GraspProblem
from grasp.solvers._json import json_value
from grasp.solvers.equilibrium import Geometry, largest_wrench

#: Default tolerance [N, N·m] of the exact check of an "optimal" result (every method).
CHECK_TOL = 1e-7

STATUSES = ("optimal", "feasible", "infeasible", "failed")

#: Largest relative tolerance :meth:`Solution.verify` and ``solve(check_tol=...)`` accept:
#: a residual of 0.1 % of the problem's scale. Looser "checks" (``tol = 1`` passes forces
#: twice too large, ``inf`` passes anything) are refused (issue 25).
MAX_CHECK_TOL = 1e-3

#: Force scale [N] of the relative check when the load is zero (the absolute floor of its
#: tolerance, ``tol · FORCE_FLOOR``: 1e-9 N at the default tol), unless the normal forces
#: are larger. A non-zero load, however small, is its own scale.
FORCE_FLOOR = 1e-2


def check_tolerance(name: str, tol: Any) -> float:
    """``tol`` as a relative tolerance in ``(0, MAX_CHECK_TOL]``, or a ValidationError."""
    x = check.positive(name, tol)
    if x > MAX_CHECK_TOL:
        raise ValidationError(
            name,
            tol,
            f"a relative tolerance in (0, {MAX_CHECK_TOL:g}] (the default is {CHECK_TOL:g}; "
            "a larger one would pass wrenches that do not hold the load)",
        )
    return x


@dataclass(frozen=True)
class Residuals:
    """Residuals of a solution (see the module docstring for units).

    Attributes:
        equilibrium: Worst equilibrium error [N].
        contact: Worst exact contact-model violation [N].
        torque: Worst torque-limit excess [N·m].
        tol: Relative tolerance used for :attr:`ok` (dimensionless).
        force_scale: The problem's force scale [N] (module docstring); 1 if not given.
        torque_scale: The problem's torque scale [N·m]; 1 if not given.
    """

    equilibrium: float
    contact: float
    torque: float
    tol: float = 1e-7
    force_scale: float = 1.0
    torque_scale: float = 1.0

    @property
    def ok(self) -> bool:
        """Every residual finite and ≤ ``tol`` times its scale (NaN never passes)."""
        limit = self.tol * self.force_scale
        # each compared on its own: max() would skip a NaN (NaN <= x is False, as wanted)
        return bool(
            self.equilibrium <= limit
            and self.contact <= limit
            and self.torque <= self.tol * self.torque_scale
        )

    @property
    def worst(self) -> float:
        """The largest residual relative to its scale (inf if any is not finite)."""
        vals = (
            self.equilibrium / self.force_scale,
            self.contact / self.force_scale,
            self.torque / self.torque_scale,
        )
        return max(vals) if all(math.isfinite(v) for v in vals) else math.inf

    def to_dict(self) -> dict[str, float]:
        """``{"equilibrium", "contact", "torque"}`` as plain floats."""
        return {
            "equilibrium": float(self.equilibrium),
            "contact": float(self.contact),
            "torque": float(self.torque),
        }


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


def objective_value(problem: GraspProblem, W: NDArray[np.float64], scale: float = 1.0) -> float:
    """The problem's objective at local wrenches ``W`` (K, k, 6)."""
    fz = W[:, :, 2]
    obj = problem.objective
    if obj == "min_normal_force":
        return float(fz.sum())
    if obj == "min_max_normal_force":
        return float(fz.max())
    if obj == "max_margin":
        return float(scale)
    return float(sum(np.sum(problem.joint_torques(W[k]) ** 2) for k in range(problem.n_cases)))


def residuals_many(
    problem: GraspProblem,
    W: NDArray[np.float64],
    scales: NDArray[np.float64],
    G: NDArray[np.float64],
    lengths: NDArray[np.float64],
    loads: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Worst residual of n solutions at once, for problems without hand data: (n,).

    ``W`` (n, K, k, 6) local wrenches, ``scales`` (n,) margin scales, ``G`` (n, k, 6, 6)
    grasp maps, ``lengths`` (n,) length scales [m], ``loads`` (n, K, 6). Element g is
    ``max(equilibrium, contact)`` of :func:`residuals` for solution g (the batch path).
    """
    if problem.torque_limits is not None:
        raise ValueError("residuals_many is for problems without torque limits")
    eq = scales[:, None, None] * loads + np.einsum("nirc,nkic->nkr", G, W)
    sq = eq * eq
    force = np.sqrt(sq[..., :3].sum(axis=2)).max(axis=1)
    moment = np.sqrt(sq[..., 3:].sum(axis=2)).max(axis=1) / lengths
    con = np.maximum(violations(problem.models, W).max(axis=(1, 2)), 0.0)
    fz = W[..., 2]
    for i, c in enumerate(problem.contacts):
        lo, hi = c.normal_force_bounds
        if lo > 0.0:
            con = np.maximum(con, lo - fz[:, :, i].min(axis=1))
        if hi is not None:
            con = np.maximum(con, fz[:, :, i].max(axis=1) - hi)
    if problem.normal_force_budget is not None:
        con = np.maximum(con, fz.sum(axis=2).max(axis=1) - problem.normal_force_budget)
    out = np.maximum(np.maximum(force, moment), con)
    out[~np.isfinite(W).all(axis=(1, 2, 3)) | np.isnan(out)] = np.inf
    return out


def force_scales_many(
    W: NDArray[np.float64],
    scales: NDArray[np.float64],
    lengths: NDArray[np.float64],
    loads: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Force scale [N] of n solutions (:attr:`Residuals.force_scale`, the batch path): (n,).

    The largest load force, load moment over the length scale, or normal force
    (:data:`FORCE_FLOOR` for a zero load with smaller forces); arguments as
    :func:`residuals_many`.
    """
    sw = scales[:, None, None] * loads
    force = np.sqrt((sw[..., :3] ** 2).sum(axis=2)).max(axis=1)
    moment = np.sqrt((sw[..., 3:] ** 2).sum(axis=2)).max(axis=1) / lengths
    fz = np.abs(np.nan_to_num(W[..., 2], nan=0.0, posinf=0.0, neginf=0.0)).max(axis=(1, 2))
    load = np.maximum(force, moment)
    return np.maximum(np.maximum(load, fz), np.where(load == 0.0, FORCE_FLOOR, 0.0))


def residuals(
    problem: GraspProblem,
    W: NDArray[np.float64],
    scale: float = 1.0,
    tol: float = 1e-7,
    geometry: Any = None,
) -> Residuals:
    """Residuals of local wrenches ``W`` (K, k, 6) against ``problem`` (module docstring).

    Vectorised over load cases and contacts (one ``einsum`` for equilibrium and one for
    the joint torques); the cones are each model's own exact ``violation``. ``geometry``
    (a :class:`grasp.solvers.equilibrium.Geometry`: grasp maps, length scale, loads) replaces the
    problem's own when given: the array path of :mod:`grasp.solvers.batch` uses it.
    """
    if geometry is None:
        geometry = Geometry.of(problem)
    W = np.asarray(W, dtype=float)
    L = geometry.length_scale
    K = W.shape[0]
    # one sum sees every NaN and infinity (math.isfinite of it; Python's max skips NaN)
    if not (math.isfinite(float(W.sum())) and math.isfinite(scale)):
        inf = math.inf
        return Residuals(inf, inf, inf if problem.torque_limits is not None else 0.0, tol)
    # Σ_i G_i λ_i^k for every load case k, as one product: (K, 6k) @ (6k, 6)
    Gt = geometry.G.transpose(0, 2, 1).reshape(-1, 6)
    sw = scale * geometry.loads
    eq = sw + W.reshape(K, -1) @ Gt
    if getattr(geometry, "fixed", None) is not None:
        eq = eq + geometry.fixed
    eqv = largest_wrench(eq.tolist(), L)
    con = 0.0
    f_top = 0.0  # largest |f_z|, for the force scale
    rows = W.tolist()
    for i, c in enumerate(problem.contacts):
        model = c.wrench_model
        lo, hi = c.normal_force_bounds
        for case in rows:
            w = case[i]
            fz = w[2]
            con = max(con, model._violation(w), lo - fz)
            f_top = max(f_top, fz, -fz)
            if hi is not None:
                con = max(con, fz - hi)
    if problem.normal_force_budget is not None:
        con = max(con, max(sum(w[2] for w in case) for case in rows) - problem.normal_force_budget)
    tq = 0.0
    t_scale = 1.0
    if problem.torque_limits is not None:
        # the whole torque |τ + τ_0| against τ_max (GraspProblem.torque_bounds)
        tau = joint_torques_all(problem, W)
        if problem.joint_torque_offset is not None:
            tau = tau + problem.joint_torque_offset[None, :]
        tq = float(np.max(np.abs(tau) - problem.torque_limits[None, :]))
        t_scale = max(float(np.max(problem.torque_limits)), float(np.max(np.abs(tau))))
    load = largest_wrench(sw.tolist(), L)
    f_scale = max(load, f_top, FORCE_FLOOR if load == 0.0 else 0.0)
    return Residuals(float(eqv), float(max(con, 0.0)), float(max(tq, 0.0)), tol, f_scale, t_scale)


def joint_torques_all(problem: GraspProblem, W: NDArray[np.float64]) -> NDArray[np.float64]:
    """(K, nv) joint torques ``τ^k = Σ_i J_iᵀ [R_i f_i; R_i m_i]`` [N·m] of (K, k, 6) wrenches."""
    J = np.array([c.jacobian for c in problem.contacts])  # (k, 6, nv)
    R = np.array([c.frame_world for c in problem.contacts])  # (k, 3, 3)
    fw = np.einsum("iab,kib->kia", R, W[:, :, :3])
    mw = np.einsum("iab,kib->kia", R, W[:, :, 3:])
    return np.einsum("iav,kia->kv", J[:, :3], fw) + np.einsum("iav,kia->kv", J[:, 3:], mw)
