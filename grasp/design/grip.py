"""Grip forces of a design on a task, and its largest disturbance, from the library.

A design study asks two questions of every design × task, both of the design's
:class:`~grasp.grasping.problem.GraspProblem` (every contact a ``"power_law"`` contact
with the design's fingertip, the hemicylinder model for a hemicylinder, and
``min_force ≤ f_z ≤ max_force``):

- **grip** (:func:`solve_problem`): the least total normal force ``Σ f_z`` that holds the
  task's external wrench, by :func:`grasp.solvers.solve`;
- **disturbance** (:func:`largest_disturbance`): the largest α ≥ 0 such that
  ``w_ext + α d`` is held with ``Σ f_z ≤ force_budget``, by
  :func:`grasp.quality.max_disturbance` with ``w_ext`` as its fixed load (not the solvers'
  ``"max_margin"``, which scales the *whole* load, gravity included).

:func:`largest_disturbance` is a thin adapter: it keeps the row's semantics (α ≥ 0, the
load alone within the budget, else ``infeasible``), asks
:func:`grasp.quality.max_disturbance` to honour the hand's joint torque limits (hand tasks:
``joint_torque_limits=True``) and re-checks its answer against the design's own grip
problem.

A task either lists its contacts (points, frames) or names a hand: then the design's
fingertip is mounted on the hand's fingers, placed on the object and the contacts,
Jacobians and joint torque limits come from :func:`grasp.grasping.build.build_problem`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasp.design.space import Design
from grasp.design.tasks import Task
from grasp.grasping.problem import Contact, GraspProblem
from grasp.quality import DisturbanceResult, max_disturbance
from grasp.solvers import Solution, solve
from grasp.solvers.solution import CHECK_TOL

#: Clarabel tolerances of :func:`grasp.quality.max_disturbance` here. Its defaults (1e-8)
#: left up to 3.6e-7 (relative) of α unused on the bundled study, where α d is small
#: against the load; at 1e-10 it agrees with a budget-crossing search to 5e-8 (docs/design.md).
QUALITY_SETTINGS = {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10}


@dataclass(frozen=True)
class Disturbance:
    """The largest disturbance scale of a design on a task (:func:`largest_disturbance`).

    Attributes:
        status: ``"optimal"``, ``"infeasible"`` (the load alone needs more than the budget,
            or cannot be held) or ``"failed"``.
        reason: Why, when not optimal.
        scale: α [1] (``d`` carries the units N, N·m), or None. For power-law and
            hemicylinder patches a certified lower bound (its forces pass the exact check).
        upper_bound: The quality module's outer-relaxation bound on α [1], or None.
        solution: The forces at α as a solution of the grip problem at ``w_ext + α d``
            (with the budget), verified to :data:`CHECK_TOL`, or None.
        quality: The :class:`~grasp.quality.DisturbanceResult` behind it, or None.
    """

    status: str
    reason: str = ""
    scale: float | None = None
    upper_bound: float | None = None
    solution: Solution | None = None
    quality: DisturbanceResult | None = None


def task_problem(design: Design, task: Task, min_force: float, max_force: float) -> GraspProblem:
    """The grip problem of ``task`` with ``design``'s fingertip at every contact.

    Args:
        design: The fingertip design (``"power_law"`` model; a hemicylinder's axis is the
            contact frame's y).
        task: Explicit contacts or a hand (see the module docstring).
        min_force: Least normal force per contact [N].
        max_force: Largest normal force per contact [N].

    Returns:
        A ``"min_normal_force"`` problem whose load is ``task.external_wrench`` (world, about
        the object origin; gravity included), with Jacobians and torque limits for a hand.

    Raises:
        KinematicsError: the hand cannot put the design's fingertips on the object.
    """
    bounds = (float(min_force), float(max_force))
    if task.hand is not None:
        problem = task.hand.build(design, bounds)
        return dataclasses.replace(
            problem,
            wrench=np.asarray(task.external_wrench, dtype=float),
            mass=0.0,
            objective="min_normal_force",
            name=task.name,
        )
    tip = design.fingertip()
    contacts = [
        Contact(
            f"contact {i}",
            point,
            np.asarray(frame, dtype=float),
            friction=design.friction,
            model="power_law",
            fingertip=tip,
            normal_force_bounds=bounds,
        )
        for i, (point, frame) in enumerate(zip(task.points, task.frames, strict=True))
    ]
    return GraspProblem(
        contacts,
        origin_world=task.origin,
        wrench=np.asarray(task.external_wrench, dtype=float),
        objective="min_normal_force",
        name=task.name,
    )


def solve_problem(problem: GraspProblem, polish: bool = False) -> Solution:
    """``grasp.solvers.solve`` (sequential for the power law), IPOPT as a fallback or polish.

    ``solve`` certifies infeasibility itself (outer approximations with unlimited torsion
    and with every patch frozen at its largest size,
    :func:`grasp.solvers.clarabel.certify_infeasible`). When the sequential method fails
    otherwise, IPOPT is tried. With ``polish`` IPOPT also runs after a success (warm-started
    there). An IPOPT answer is kept only if it is verified and better.
    """
    sol = solve(problem)
    if sol.status == "infeasible" or (sol.found and not polish):
        return sol
    other = solve(problem, "ipopt", initial=sol if sol.has_point else None)
    if other.found and (not sol.found or other.objective < sol.objective):
        return other
    return sol


def with_load(problem: GraspProblem, wrench: ArrayLike) -> GraspProblem:
    """The same contacts (and hand) against another total external wrench [N, N·m]."""
    return dataclasses.replace(problem, wrench=np.asarray(wrench, dtype=float), mass=0.0)


def largest_disturbance(
    problem: GraspProblem, direction: ArrayLike, budget: float, grip: Solution
) -> Disturbance:
    """Largest α ≥ 0 with ``w + α d`` held at ``Σ f_z ≤ budget`` (module docstring).

    Args:
        problem: The grip problem of the task (:func:`task_problem`); its load is ``w``.
        direction: ``d``, world, about the object origin [N, N·m].
        budget: Total normal force budget B [N].
        grip: The grip solution of ``problem``: α = 0 is held iff its ``Σ f_z ≤ B``.
    """
    if not grip.found:
        return Disturbance(grip.status, f"no grip at α = 0: {grip.message}")
    if grip.objective > budget:
        return Disturbance(
            "infeasible",
            f"the load alone needs a grip of {grip.objective:.6g} N > the budget {budget:g} N",
        )
    w = np.asarray(problem.external_wrenches[0], dtype=float)
    d = np.asarray(direction, dtype=float)
    q = max_disturbance(
        problem,
        d,
        budget=budget,
        external_wrench=w,
        settings=QUALITY_SETTINGS,
        joint_torque_limits=True,
    )
    if not q.found:
        return Disturbance(q.status, f"grasp.quality.max_disturbance: {q.message}", quality=q)
    if q.scale < 0.0:  # α = 0 is held (the grip), so the scheme stopped at a worse point
        return Disturbance(
            "failed",
            f"grasp.quality.max_disturbance gave s = {q.scale:.6g} < 0 although the load "
            f"alone is held with {grip.objective:.6g} N <= {budget:g} N",
            quality=q,
        )
    at = dataclasses.replace(with_load(problem, w + q.scale * d), normal_force_budget=budget)
    sol = Solution(
        at, "optimal", solver=f"quality-{q.method}", wrenches_local=q.wrenches_local[None]
    )
    res = sol.verify(CHECK_TOL)
    if res.torque > CHECK_TOL:
        return Disturbance(
            "failed",
            f"grasp.quality.max_disturbance's forces at α = {q.scale:.6g} exceed the joint "
            f"torque limits by {res.torque:.3g} N·m",
            quality=q,
        )
    if not res.ok:
        return Disturbance(
            "failed",
            f"α = {q.scale:.6g} fails the exact check of the grip problem: {res.to_dict()}",
            quality=q,
        )
    return Disturbance("optimal", "", q.scale, q.upper_bound, sol, q)


def peak_joint_torque(sol: Solution) -> tuple[float | None, float | None]:
    """``max_j |τ_j|`` [N·m] at the solution and ``max_j |τ_j|/τ_max,j`` [1] (None: no hand).

    ``τ`` is the motors' whole torque, the contacts' part plus the problem's joint torque
    offset (the links' weight), which the limits apply to.
    """
    tau: NDArray[np.float64] | None = sol.joint_torques
    if tau is None or not sol.found:
        return None, None
    tau = tau + sol.problem.torque_offset
    peak = float(np.max(np.abs(tau)))
    limits = sol.problem.torque_limits
    ratio = None if limits is None else float(np.max(np.abs(tau) / limits))
    return peak, ratio
