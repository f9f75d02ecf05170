"""Continuous design optimisation: the radius and length that minimise the grip force.

For one shape, material and friction, :func:`optimize_design` solves with CasADi + IPOPT::

    minimise   t
    over       R, L (hemicylinders), and every task's contact wrenches
    subject to t ≥ Σ_i f_z,i                       for every task (worst task sets the grip)
               the exact power-law contact model   (theory §4-5, as grasp.contact.models)
               with c(R, b) from the size scaling  (theory §2; b = L/2)
               R, L in the envelope; footprint π R² or 2 R L ≤ max_footprint

**Robust** (``robust=True``, what a study ranked by ``robust_grip_force`` asks for): the
contact constraints of every task hold, with ONE set of wrenches per task, for every law
of the robust set (:func:`robust_laws`): ``c_own(R, b)`` and ``c_lin(R, b)``, the two size
scalings of ``c_range``, and with ``settings.law_uncertainty = (u_c, u_γ)`` the vertices
``((1 − u_c) c, γ ± u_γ)`` of the box the library's robust solve takes, with the chord law
that solve uses (:func:`_chord_laws`). The worst task's Σ f_z is then the robust grip; the
answer reported is the library's robust grip at the optimum (:func:`robust_grip`, the
solve behind ``DesignResult.robust_grip_force``).

The design variables are scaled, ``r = R/R_ref`` and ``l = L/(2 b_ref)``. The program is
non-convex; it starts from the best point of a (coarse, or given) sweep, so its answer is at
least as good as that point whenever IPOPT converges. The answer is re-checked against the
library's exact contact models (:func:`grasp.solvers.solution.residuals` on the task's
:class:`~grasp.grasping.problem.GraspProblem`) before it is called optimal, and every task
is re-solved at the optimal size with :func:`grasp.design.evaluate.solve_grip`.

**Hand tasks.** A hand's contacts move with the tip size (the tips are placed on the object
for each size). Each round places the tips for the current design, runs the NLP with that
placement fixed (the joint torque limits ``|Σ J_iᵀ λ_i| ≤ τ_max`` are rows of it), then
places the tips for the NLP's size and solves the grip there with the library. A round that
does not lower that grip ends the search (at most ``rounds``); the answer is the best design
evaluated, so it never needs more grip than the start (a sweep's best).

Why the constraints are written here and not taken from :mod:`grasp.solvers.ipopt`: there
the fingertip is a number (``c``, ``b`` fixed per contact), here ``c(R, b)`` and ``b`` are
expressions of the design variables. The torsion arm is the library's own
(:func:`grasp.contact.patch.rectangle_torsion_arm`, which takes CasADi expressions); the
grasp maps and length scale come from the task's problem.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from grasp.contact import patch
from grasp.contact.fingertips import Hemicylinder, Hemisphere
from grasp.contact.materials import material
from grasp.design.evaluate import (
    Settings,
    solve_grip,
    uncertain_problem,
    worst_case_problem,
)
from grasp.design.grip import solve_problem, task_problem
from grasp.design.space import Design, Envelope
from grasp.design.tasks import Task
from grasp.errors import ValidationError
from grasp.grasping.problem import GraspProblem
from grasp.solvers import Solution, ipopt
from grasp.solvers.robust import region_of, with_law, worst_case_violation
from grasp.solvers.solution import CHECK_TOL, residuals

#: Largest worst-case violation [N] of the robust NLP's wrenches over the (c, γ) box, as
#: :func:`grasp.solvers.robust.solve_robust` allows.
ROBUST_CHECK_TOL = 1e-6

#: IPOPT options of the design NLP (CasADi ``nlpsol``).
#: The grip solver's options (:data:`grasp.solvers.ipopt.IPOPT_OPTIONS`) with looser
#: tolerances (the design variables make the NLP harder) and a warm start.
IPOPT_OPTIONS: dict[str, Any] = {
    **ipopt.IPOPT_OPTIONS,
    "ipopt.tol": 1e-9,
    "ipopt.constr_viol_tol": 1e-10,
    "ipopt.warm_start_init_point": "yes",
}

#: Gauss-Legendre nodes of the Hertz rectangle integral (as grasp.contact.patch).


#: Hessians tried in turn: the exact one of the 96-node rectangle rule can be badly scaled
#: near the envelope's corners, where the quasi-Newton one converges.
HESSIANS = ("limited-memory", "exact")


@dataclass
class OptimizationResult:
    """Result of :func:`optimize_design`.

    Attributes:
        status: ``"optimal"`` (IPOPT converged and the answer passes the exact check),
            ``"infeasible"`` (no start point holds every task), or ``"failed"``.
        reason: Why, when not optimal.
        design: The optimal design (or the start design when IPOPT failed).
        objective: What was minimised: ``"grip_force"`` (the nominal law) or
            ``"robust_grip_force"`` (every law of the robust set, :func:`optimize_design`).
        grip_force: Largest over tasks of the total normal force [N], of the law(s) named
            by ``objective`` (robust: the library's robust grip at ``design``, as
            :attr:`grasp.design.evaluate.DesignResult.robust_grip_force`).
        task_forces: Total normal force per task name [N] (of ``objective``).
        wrenches: Local contact wrenches per task name, (k, 6) nested lists [N, N·m].
        violation: Exact-model violations per task name.
        start: The design IPOPT started from, and its grip force [N].
        start_grip_force: Grip force of ``start`` [N] (of ``objective``).
        iterations: IPOPT iterations.
        nlp_objective: IPOPT's objective t [N]; ``grip_force`` can only be lower (each task
            re-solved at the optimal size).
    """

    status: str
    reason: str = ""
    design: Design | None = None
    objective: str = "grip_force"
    grip_force: float | None = None
    task_forces: dict[str, float] = field(default_factory=dict)
    wrenches: dict[str, list[list[float]]] = field(default_factory=dict)
    violation: dict[str, dict[str, float]] = field(default_factory=dict)
    start: Design | None = None
    start_grip_force: float | None = None
    iterations: int = 0
    nlp_objective: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable summary."""
        return {
            "status": self.status,
            "reason": self.reason,
            "design": None if self.design is None else self.design.to_dict(),
            "objective": self.objective,
            "grip_force": self.grip_force,
            "task_forces": self.task_forces,
            "start": None if self.start is None else self.start.to_dict(),
            "start_grip_force": self.start_grip_force,
            "iterations": self.iterations,
            "nlp_objective": self.nlp_objective,
            "violation": self.violation,
        }


def robust_grip(
    design: Design, task: Task, settings: Settings, problem: GraspProblem | None = None
) -> Solution:
    """The library's robust grip of ``design`` on ``task`` (a verified Solution).

    The solve of :attr:`grasp.design.evaluate.DesignResult.robust_grip_force`: the task's
    problem with every patch at the low end of its ``c_range``, or with
    ``settings.law_uncertainty`` the ``(c, γ)`` box of
    :func:`grasp.design.evaluate.uncertain_problem`; the nominal problem at the reference
    size (one law).
    """
    if problem is None:
        problem = task_problem(design, task, settings.min_force, settings.max_force)
    worst = (
        uncertain_problem(problem, settings.law_uncertainty)
        if any(settings.law_uncertainty)
        else worst_case_problem(problem)
    )
    return solve_problem(problem if worst is None else worst, settings.polish)


def _solve(
    design: Design,
    task: Task,
    settings: Settings,
    robust: bool,
    problem: GraspProblem | None = None,
) -> tuple[Solution, float]:
    """The grip solve of the objective (robust or nominal) and its Σ f_z [N]."""
    if robust:
        sol = robust_grip(design, task, settings, problem)
        total = float(np.sum(sol.wrenches_local[0, :, 2])) if sol.found else math.inf
        return sol, total
    sol = solve_grip(design, task, settings, problem)
    return sol, float(sol.objective) if sol.found else math.inf


def _grip(
    design: Design, tasks: tuple[Task, ...], settings: Settings, robust: bool = False
) -> tuple[float, list]:
    """Worst-task grip force [N] and per-task (k, 6) wrenches, or (inf, []) if a task fails."""
    sols = [_solve(design, t, settings, robust) for t in tasks]
    if not all(s.found for s, _ in sols):
        return math.inf, []
    return max(f for _, f in sols), [s.wrenches_local[0] for s, _ in sols]


def robust_laws(
    law: Any, shape: str, r: Any, ell: Any, uncertainty: tuple[float, float]
) -> list[tuple[Any, float]]:
    """The ``(c, γ)`` laws of the robust NLP (``c`` [m·N^-γ], ``r = R/R_ref``, ``ell = b/b_ref``).

    The two size scalings of ``c_range`` (:attr:`grasp.contact.fingertips.Hemisphere.c_range`,
    ``Hemicylinder.c_range``; flat plate, as the design tasks): the law's own
    ``c_own = c_ref r^(1-2γ)`` (hemicylinder ``c_ref r^(1-γ) ell^(-γ)``) and the
    linear-elastic ``c_lin = c_ref r^(1/3)`` (hemicylinder ``c_ref (r/ell)^(1/2)``). Every
    limit grows with the patch, so holding at both is holding at ``min(c_own, c_lin)``, the
    low end of the bracket (:func:`grasp.design.evaluate.worst_case_problem`).

    With ``uncertainty = (u_c, u_γ)`` non-zero: the box of
    :func:`grasp.design.evaluate.uncertain_problem`, ``c ≥ (1 − u_c) min(c_own, c_lin)``,
    ``γ ∈ [γ − u_γ, γ + u_γ]`` clipped to [0, 1]. Its smallest patch at each force is
    :meth:`grasp.grasping.uncertainty.PowerLawRegion.min_half_width`, ``c_min N^γ_high``
    below 1 N and ``c_min N^γ_low`` above: the vertices ``((1 − u_c) c_own|lin, γ ± u_γ)``,
    which :func:`grasp.solvers.robust.worst_case_violation` checks. The library's robust
    solve uses a chord law below that minimum; :func:`_chord_laws` adds it per task.
    """
    g = law.gamma
    if shape == "hemicylinder":
        own, lin = law.c * r ** (1.0 - g) * ell ** (-g), law.c * (r / ell) ** 0.5
    else:
        own, lin = law.c * r ** (1.0 - 2.0 * g), law.c * r ** (1.0 / 3.0)
    u_c, u_g = uncertainty
    if not (u_c or u_g):
        return [(own, g), (lin, g)]
    gammas = sorted({max(0.0, g - u_g), min(1.0, g + u_g)})
    return [((1.0 - u_c) * cc, gg) for cc in (own, lin) for gg in gammas]


def torsion_arm_expr(shape: str, a: Any, b: Any, ck: Any, pressure: str) -> Any:
    """Torsion arm ``e = m_max/(μN)`` [m] of a patch (theory §4) as a CasADi expression.

    Hemisphere: ``c_k a``. Hemicylinder, Hertz across the width: ``b · ratio(a/b)`` with
    the 96-point Gauss rule in ``x = a sin θ`` of
    :func:`grasp.contact.patch.rectangle_torsion_ratio`; uniform pressure: the closed-form
    mean radius ``r̄(a, b)``.
    """
    if shape == "hemisphere":
        return ck * a
    return patch.rectangle_torsion_arm(a, b, pressure)


@dataclass
class _TaskBlock:
    """One task's exact contact constraints and equilibrium as CasADi expressions.

    Attributes:
        x: Decision variables (per contact f_x, f_y, f_z, s = m_z/e[, u_x = m_x/b, u_y = m_y/a]).
        g: Constraints with bounds ``lbg ≤ g ≤ ubg``.
        total_force: ``Σ f_z`` [N].
        wrenches: (k, 6) local wrenches as an expression of x.
        fz_index: Positions of the f_z in x.
    """

    x: Any
    g: Any
    lbg: list[float]
    ubg: list[float]
    total_force: Any
    wrenches: Any
    fz_index: list[int]


def _task_block(
    problem: GraspProblem,
    shape: str,
    pressure: str,
    *,
    c: Any,
    b: Any,
    gamma: float,
    ck: float,
    mu: float,
    prefix: str,
    laws: tuple[tuple[Any, float], ...] = (),
) -> _TaskBlock:
    """Exact contact constraints and equilibrium of ``problem`` for the fingertip (c, b, γ).

    ``a = c f_z^γ`` [m]; ``c`` and ``b`` are expressions of the design variables (theory §2).
    Moment rows are divided by the problem's length scale (rows in N, theory §7).

    ``laws``: further ``(c', γ')`` the same wrenches must also hold (the robust set,
    :func:`optimize_design`): per contact and law, the friction row with the torsion arm
    ``e' = e(a' = c' f_z^γ')`` and, for a hemicylinder, ``|m_y| ≤ a' f_z``, written on the
    block's variables (``m_z = e s``, ``m_y = a u_y``) divided by ``e'`` and ``a'`` (rows
    in N, as the block's own).
    """
    k = problem.n_contacts
    nv = 6 if shape == "hemicylinder" else 4
    x = ca.SX.sym(f"{prefix}x", nv * k)
    total = ca.SX(problem.external_wrenches[0].tolist())
    rows, g, lbg, ubg, fz_index = [], [], [], [], []
    for i in range(k):
        v = x[nv * i : nv * (i + 1)]
        fx, fy, fz, s = v[0], v[1], v[2], v[3]
        fz_index.append(nv * i + 2)
        a = c * fz**gamma
        e = torsion_arm_expr(shape, a, b, ck, pressure)
        if shape == "hemicylinder":
            ux, uy = v[4], v[5]
            m = ca.vertcat(b * ux, a * uy, e * s)
            g += [fz - ux, fz + ux, fz - uy, fz + uy]
            lbg += [0.0] * 4
            ubg += [ca.inf] * 4
        else:
            m = ca.vertcat(0, 0, e * s)
        lam = ca.vertcat(fx, fy, fz, m)
        rows.append(lam.T)
        total = total + ca.mtimes(ca.DM(problem.contact_map(i)), lam)
        g.append(mu**2 * fz**2 - fx**2 - fy**2 - s**2)
        lbg.append(0.0)
        ubg.append(ca.inf)
        for c2, gamma2 in laws:
            a2 = c2 * fz**gamma2
            s2 = e * s / torsion_arm_expr(shape, a2, b, ck, pressure)  # m_z / e'
            g.append(mu**2 * fz**2 - fx**2 - fy**2 - s2**2)
            lbg.append(0.0)
            ubg.append(ca.inf)
            if shape == "hemicylinder":
                uy2 = a * v[5] / a2  # m_y / a'
                g += [fz - uy2, fz + uy2]
                lbg += [0.0, 0.0]
                ubg += [ca.inf, ca.inf]
    if problem.has_hand and problem.torque_limits is not None:
        # joint torques τ = Σ J_iᵀ λ_i^world within [τ_lo, τ_hi]: |τ + τ_0| ≤ τ_max with the
        # links' weight τ_0 (hand tasks, theory §6, GraspProblem.torque_bounds)
        tau = ca.SX.zeros(problem.n_joints)
        for i, c in enumerate(problem.contacts):
            R = ca.DM(np.asarray(c.frame_world, dtype=float))
            lam = rows[i].T
            world = ca.vertcat(ca.mtimes(R, lam[:3]), ca.mtimes(R, lam[3:]))
            tau = tau + ca.mtimes(ca.DM(np.asarray(c.jacobian, dtype=float)).T, world)
        g += [tau[j] for j in range(problem.n_joints)]
        t_lo, t_hi = problem.torque_bounds
        lbg += [float(t) for t in t_lo]
        ubg += [float(t) for t in t_hi]
    ell = problem.length_scale
    scale = ca.DM([1.0, 1.0, 1.0, 1.0 / ell, 1.0 / ell, 1.0 / ell])
    return _TaskBlock(
        x=x,
        g=ca.vertcat(total * scale, *g),
        lbg=[0.0] * 6 + lbg,
        ubg=[0.0] * 6 + ubg,
        total_force=sum(x[j] for j in fz_index),
        wrenches=ca.vertcat(*rows),
        fz_index=fz_index,
    )


def _pack(tip: Hemisphere | Hemicylinder, W: np.ndarray) -> list[float]:
    """Scaled NLP variables (f, s = m_z/e, u_x = m_x/b, u_y = m_y/a) from (k, 6) wrenches."""
    fz = W[:, 2]
    e = np.atleast_1d(tip.torsion_arm(fz))
    out: list[float] = []
    for i, row in enumerate(W):
        out += [row[0], row[1], row[2], row[5] / e[i]]
        if isinstance(tip, Hemicylinder):
            a = float(tip.half_width(fz[i]))
            out += [row[3] / tip.half_length, row[4] / a]
    return out


def _candidates(
    shape: str, mat: str, mu: float, pressure: str, envelope: Envelope, num: int
) -> list[Design]:
    radii = np.geomspace(*envelope.radius, num)
    lengths = np.geomspace(*envelope.length, num)
    out = []
    for r in radii:
        for ell in lengths if shape == "hemicylinder" else [None]:
            d = Design(shape, float(r), None if ell is None else float(ell), mat, mu, pressure)
            if envelope.violation(d) is None:
                out.append(d)
    return out


def optimize_design(
    tasks: tuple[Task, ...] | list[Task],
    settings: Settings,
    envelope: Envelope,
    *,
    shape: str,
    material_name: str,
    friction: float,
    pressure: str = "hertz",
    start: Design | None = None,
    grid: int = 4,
    rounds: int = 3,
    robust: bool | None = None,
) -> OptimizationResult:
    """Radius (and length) minimising the worst task's total normal force (module docstring).

    **Robust.** With ``robust``, every task's contact constraints hold, with one set of
    wrenches per task, for every law of :func:`robust_laws` (the size-scaling bracket,
    widened by ``settings.law_uncertainty``), so the NLP minimises the worst task's robust
    grip: the number a study ranked by ``robust_grip_force`` ranks on. The answer is the
    library's robust grip at the optimum (:func:`robust_grip`), its wrenches checked
    against the worst case of that set first; the start (scored by robust grip too) is
    kept when the NLP does not lower it.

    Args:
        tasks: The task set.
        settings: Force limits (``max_force``, ``min_force``) [N].
        envelope: Size limits, including the optional footprint.
        shape: ``"hemisphere"`` or ``"hemicylinder"``.
        material_name: Material with a law for ``shape``.
        friction: μ.
        pressure: ``"hertz"`` or ``"uniform"``.
        start: Start design (e.g. a sweep's best); default: best of a ``grid``-point sweep.
        grid: Points per size axis of the default start sweep.
        rounds: Hand tasks: the most placements (module docstring, "Hand tasks").
        robust: Minimise the robust grip (above) rather than the nominal one. Default:
            True if ``settings.law_uncertainty`` is non-zero, else False.

    Raises:
        ValidationError: no tasks, ``rounds`` not an integer >= 1, ``robust`` not a bool
            (or None), or a ``start`` of another shape, material or friction.
    """
    tasks = tuple(tasks)
    if not tasks:
        raise ValidationError("tasks", tasks, "at least one task")
    if robust is None:
        robust = any(settings.law_uncertainty)
    elif not isinstance(robust, bool):
        raise ValidationError("robust", robust, "True, False or None (from law_uncertainty)")
    objective = "robust_grip_force" if robust else "grip_force"
    has_hands = any(t.hand is not None for t in tasks)
    if not (isinstance(rounds, int) and rounds >= 1):
        raise ValidationError("rounds", rounds, "an integer >= 1")
    mat = material(material_name)
    if start is None:
        scored = [
            (d, *_grip(d, tasks, settings, robust))
            for d in _candidates(shape, mat.name, friction, pressure, envelope, grid)
        ]
        scored = [s for s in scored if math.isfinite(s[1])]
        if not scored:
            return OptimizationResult(
                "infeasible",
                f"no design of a {grid}-point start sweep in the envelope holds every task",
                objective=objective,
            )
        start, start_force, start_w = min(scored, key=lambda s: s[1])
    else:
        if (shape, mat.name, float(friction)) != (start.shape, start.material, start.friction):
            raise ValidationError("start", start.key, f"a {shape} of {mat.name}, μ = {friction}")
        start_force, start_w = _grip(start, tasks, settings, robust)
        if not math.isfinite(start_force):
            return OptimizationResult(
                "infeasible",
                "the start design does not hold every task" + (" (robust grip)" if robust else ""),
                start=start,
                objective=objective,
            )

    def nlp(design: Design, force: float, W: list) -> OptimizationResult:
        return _nlp_round(
            design, force, W, tasks, settings, envelope, shape, mat, friction, pressure, robust
        )

    if not has_hands:
        r = nlp(start, start_force, start_w)
        if robust and r.status == "optimal" and r.grip_force > r.nlp_objective * (1 + 1e-6):
            # the library's chord force range at the optimum is not the start's: once more
            # from the optimum, with its ranges (_chord_laws)
            again = nlp(r.design, r.grip_force, [np.asarray(r.wrenches[t.name]) for t in tasks])
            again.iterations += r.iterations
            if again.status == "optimal" and again.grip_force < r.grip_force:
                again.start, again.start_grip_force = start, start_force
                r = again
        if not robust or (r.status == "optimal" and r.grip_force < start_force):
            return r
        return _keep_start(r, start, start_force, tasks, settings)
    # Hand tasks: the contacts move with the tip size. Each round places the tips for the
    # current design, optimises the size with that placement fixed, and re-places the tips
    # at the new size (the library's grip decides); a round that does not lower the grip
    # ends the search, and the best design evaluated so far is the answer.
    best = OptimizationResult(
        "optimal", design=start, grip_force=start_force, start=start, objective=objective
    )
    best.start_grip_force = start_force
    best.reason = ""
    current, current_force, current_w = start, start_force, start_w
    reasons = []
    for _ in range(rounds):
        r = nlp(current, current_force, current_w)
        best.iterations += r.iterations
        if r.status != "optimal":
            reasons.append(r.reason)
            break
        force, W = _grip(r.design, tasks, settings, robust)
        if not math.isfinite(force) or force >= best.grip_force * (1.0 - 1e-9):
            break
        r.grip_force, r.start, r.start_grip_force = force, start, start_force
        r.iterations = best.iterations
        best = r
        current, current_force, current_w = r.design, force, W
    if best.design is start:
        _fill_start(
            best,
            start,
            tasks,
            settings,
            robust,
            "no round lowered the start design's grip"
            + (f" ({'; '.join(reasons)})" if reasons else ""),
        )
    return best


def _keep_start(
    r: OptimizationResult,
    start: Design,
    start_force: float,
    tasks: tuple[Task, ...],
    settings: Settings,
) -> OptimizationResult:
    """The start (robust, explicit tasks) when the NLP's answer ``r`` does not lower it.

    The start is a sweep's best by robust grip: the answer never needs more grip than it.
    """
    kept = OptimizationResult(
        "optimal",
        design=start,
        grip_force=start_force,
        start=start,
        objective="robust_grip_force",
        start_grip_force=start_force,
        iterations=r.iterations,
        nlp_objective=r.nlp_objective,
    )
    why = (
        r.reason
        if r.status != "optimal"
        else f"the NLP's optimum needs {r.grip_force:.10g} N, the start {start_force:.10g} N"
    )
    why = f"the start is kept: the NLP does not lower its robust grip ({why})"
    _fill_start(kept, start, tasks, settings, True, why)
    return kept


def _fill_start(
    result: OptimizationResult,
    start: Design,
    tasks: tuple[Task, ...],
    settings: Settings,
    robust: bool,
    reason: str,
) -> None:
    """The start design's per-task forces, wrenches and checks into ``result`` (kept start)."""
    sols = [_solve(start, t, settings, robust) for t in tasks]
    result.task_forces = {t.name: f for t, (_, f) in zip(tasks, sols, strict=True)}
    result.wrenches = {
        t.name: s.wrenches_local[0].tolist() for t, (s, _) in zip(tasks, sols, strict=True)
    }
    result.violation = {t.name: s.verify().to_dict() for t, (s, _) in zip(tasks, sols, strict=True)}
    result.reason = reason


def _nlp_round(
    start: Design,
    start_force: float,
    start_w: list,
    tasks: tuple[Task, ...],
    settings: Settings,
    envelope: Envelope,
    shape: str,
    mat: Any,
    friction: float,
    pressure: str,
    robust: bool = False,
) -> OptimizationResult:
    """One NLP from ``start`` (hand tasks: with the tips placed for ``start``).

    Robust: the block's own law is the first of :func:`robust_laws`, the others are its
    ``laws`` rows (:func:`_task_block`).
    """
    law = mat.law(shape)
    g = law.gamma
    R_ref, b_ref = mat.reference_radius, mat.reference_half_length
    cyl = shape == "hemicylinder"
    r = ca.SX.sym("r")
    ell = ca.SX.sym("l") if cyl else None
    t = ca.SX.sym("t")
    if cyl:
        c = law.c * r ** (1.0 - g) * ell ** (-g)
        b = ell * b_ref
    else:
        c = law.c * r ** (1.0 - 2.0 * g)
        b = 0.0
    tip0 = start.fingertip()
    ck = tip0.torsion_coefficient if not cyl else 0.0
    extra: tuple[tuple[Any, float], ...] = ()
    tip_pack: Any = tip0  # the block's own law at the start, to pack its wrenches
    if robust:
        laws = robust_laws(law, shape, r, ell, settings.law_uncertainty)
        (c, g), extra = laws[0], tuple(laws[1:])
        r0 = start.radius / R_ref
        l0 = start.length / (2 * b_ref) if cyl else None
        c0 = float(robust_laws(law, shape, r0, l0, settings.law_uncertainty)[0][0])
        tip_pack = with_law(tip0, c0, g)
    xs = [r] + ([ell] if cyl else []) + [t]
    x0 = [start.radius / R_ref] + ([start.length / (2 * b_ref)] if cyl else []) + [start_force]
    lbx = [envelope.radius[0] / R_ref] + ([envelope.length[0] / (2 * b_ref)] if cyl else [])
    ubx = [envelope.radius[1] / R_ref] + ([envelope.length[1] / (2 * b_ref)] if cyl else [])
    lbx.append(0.0)
    ubx.append(ca.inf)
    gs, lbg, ubg = [], [], []
    blocks = []
    for j, task in enumerate(tasks):
        # explicit contacts: the grasp maps do not depend on the design; hand tasks: the
        # tips placed for the round's start design, kept while the size varies
        problem = task_problem(start, task, settings.min_force, settings.max_force)
        task_laws = extra
        if robust and any(settings.law_uncertainty):
            task_laws += _chord_laws(law, shape, r, ell, start, task, settings, problem)
        blk = _task_block(
            problem,
            shape,
            pressure,
            c=c,
            b=b,
            gamma=g,
            ck=ck,
            mu=friction,
            prefix=f"t{j}_",
            laws=task_laws,
        )
        blocks.append(blk)
        x0 += _pack(tip_pack, start_w[j])
        n = int(blk.x.shape[0])
        lo, hi = [-ca.inf] * n, [ca.inf] * n
        for i in blk.fz_index:
            lo[i], hi[i] = settings.min_force, settings.max_force
        xs.append(blk.x)
        lbx += lo
        ubx += hi
        gs += [blk.g, t - blk.total_force]
        lbg += list(blk.lbg) + [0.0]
        ubg += list(blk.ubg) + [ca.inf]
    if envelope.max_footprint is not None:
        R = r * R_ref
        area = 2.0 * R * (2.0 * b) if cyl else math.pi * R * R
        gs.append(1.0 - area / envelope.max_footprint)
        lbg.append(0.0)
        ubg.append(ca.inf)
    x = ca.vertcat(*xs)
    wrench_fns = [ca.Function(f"w{j}", [x], [blk.wrenches]) for j, blk in enumerate(blocks)]
    objective = "robust_grip_force" if robust else "grip_force"
    result = OptimizationResult(
        "failed", start=start, start_grip_force=start_force, objective=objective
    )
    result.design, result.grip_force = start, start_force
    reasons = []
    for hessian in HESSIANS:
        opts = {**IPOPT_OPTIONS, "ipopt.hessian_approximation": hessian}
        solver = ca.nlpsol("design_opt", "ipopt", {"x": x, "f": t, "g": ca.vertcat(*gs)}, opts)
        try:
            sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        except RuntimeError as exn:
            reasons.append(f"IPOPT ({hessian} Hessian): {exn}")
            continue
        stats = solver.stats()
        result.iterations += int(stats.get("iter_count", 0))
        if not stats.get("success", False):
            reasons.append(f"IPOPT ({hessian} Hessian): {stats.get('return_status')}")
            continue
        xv = np.asarray(sol["x"]).reshape(-1)
        candidate = _check(
            xv,
            shape,
            mat.name,
            friction,
            pressure,
            envelope,
            tasks,
            wrench_fns,
            settings,
            R_ref,
            b_ref,
            float(sol["f"]),
            robust,
        )
        if candidate is None:
            reasons.append(f"IPOPT ({hessian} Hessian): answer fails the exact-model check")
            continue
        if result.status != "optimal" or candidate.grip_force < result.grip_force:
            candidate.start, candidate.start_grip_force = start, start_force
            candidate.iterations = result.iterations
            result = candidate
        break
    if result.status != "optimal":
        result.reason = "; ".join(reasons)
    return result


def _check(
    xv: np.ndarray,
    shape: str,
    mat: str,
    friction: float,
    pressure: str,
    envelope: Envelope,
    tasks: tuple[Task, ...],
    wrench_fns: list[Any],
    settings: Settings,
    R_ref: float,
    b_ref: float,
    objective: float,
    robust: bool = False,
) -> OptimizationResult | None:
    """The IPOPT point as a result if it passes the exact check (None otherwise).

    R and L are clipped to the envelope (IPOPT relaxes bounds by ~1e-8), the NLP's wrenches
    are checked against the library's exact models at the clipped size
    (:func:`grasp.solvers.solution.residuals`), and each task is re-solved with the sweep's
    evaluator so that the reported forces are the same kind of number as a sweep row's.
    """
    cyl = shape == "hemicylinder"
    R = float(np.clip(xv[0] * R_ref, *envelope.radius))
    L = float(np.clip(xv[1] * 2 * b_ref, *envelope.length)) if cyl else None
    design = Design(shape, R, L, mat, friction, pressure)
    if envelope.violation(design) is not None:
        return None
    out = OptimizationResult(
        "optimal",
        design=design,
        nlp_objective=objective,
        objective="robust_grip_force" if robust else "grip_force",
    )
    for task, fn in zip(tasks, wrench_fns, strict=True):
        W = np.asarray(fn(xv))
        problem = task_problem(design, task, settings.min_force, settings.max_force)
        if task.hand is None:
            res = residuals(problem, W[None], 1.0, CHECK_TOL)
            if not res.ok:
                return None
            out.violation[task.name] = res.to_dict()
            # robust: the NLP's wrenches hold at the worst case of the robust set
            if robust and _robust_violation(problem, W, settings) > ROBUST_CHECK_TOL:
                return None
        if task.hand is not None or robust:
            # a hand task's wrenches belong to the placement of the round's start (at the
            # new size the tips are placed again); a robust answer is the library's robust
            # grip there (the number a study ranks by): the library's grip is the answer
            resolved, force = _solve(design, task, settings, robust, problem)
            if not resolved.found:
                return None
            out.wrenches[task.name] = resolved.wrenches_local[0].tolist()
            out.violation[task.name] = resolved.verify().to_dict()
            out.task_forces[task.name] = force
            continue
        out.wrenches[task.name] = W.tolist()
        resolved = solve_grip(design, task, settings, problem)
        total = float(np.sum(W[:, 2]))
        if resolved.found and resolved.objective < total:
            total = float(resolved.objective)
            out.wrenches[task.name] = resolved.wrenches_local[0].tolist()
            out.violation[task.name] = resolved.verify().to_dict()
        out.task_forces[task.name] = total
    out.grip_force = max(out.task_forces.values())
    return out


def _chord_laws(
    law: Any,
    shape: str,
    r: Any,
    ell: Any,
    design: Design,
    task: Task,
    settings: Settings,
    problem: GraspProblem,
) -> tuple[tuple[Any, float], ...]:
    """The library's chord law of ``task`` at ``design``, at both size scalings.

    :func:`grasp.solvers.robust.solve_robust` does not solve at the box's vertices: it
    solves with the log-log chord of the smallest patch ``a_min(N)`` over its final force
    range ``[f_lo, f_hi]`` (:meth:`~grasp.grasping.uncertainty.PowerLawRegion.conservative_law`),
    which lies below ``a_min`` inside the range when it straddles 1 N (``u_γ > 0``). The
    chord is ``k c_min N^γ_ch`` with ``k`` and ``γ_ch`` set by the range and the γ interval
    alone; holding it too (with the range of the library's robust solve at ``design``) makes
    the NLP's robust grip the library's. Empty when that solve fails.
    """
    sol = robust_grip(design, task, settings, problem)
    record = (sol.problem.uncertainty or {}).get("power_law_worst_case", {}) if sol.found else {}
    chord = record.get("worst_case_law")
    if chord is None:
        return ()
    u_c, u_g = settings.law_uncertainty
    g = law.gamma
    unit = region_of(
        {
            "c": {"min": 1.0, "max": 1.0},
            "gamma": {"min": max(0.0, g - u_g), "max": min(1.0, g + u_g)},
        }
    )
    k, gamma = unit.conservative_law(*chord["force_range"])
    # the box's low c at both scalings: (1 − u_c) c_own, (1 − u_c) c_lin
    lows = robust_laws(law, shape, r, ell, (u_c, 0.0))
    return tuple((k * cc, gamma) for cc, _ in lows)


def _robust_violation(problem: GraspProblem, W: np.ndarray, settings: Settings) -> float:
    """Largest exact violation [N] of the (k, 6) wrenches ``W`` over the robust set.

    The bracket's low end (:func:`grasp.design.evaluate.worst_case_problem`, by the
    library's residuals) or, with a law uncertainty, the box's smallest patch at each
    force (:func:`grasp.solvers.robust.worst_case_violation`).
    """
    if any(settings.law_uncertainty):
        record = uncertain_problem(problem, settings.law_uncertainty).uncertainty
        if record is None or "power_law" not in record:
            return 0.0
        return worst_case_violation(problem, W[None], region_of(record["power_law"]))
    worst = worst_case_problem(problem)
    if worst is None:
        return 0.0
    res = residuals(worst, W[None], 1.0, CHECK_TOL)
    return 0.0 if res.ok else math.inf
