"""The exact check of local contact wrenches against a problem, whatever solver made them.

:func:`residuals` (one solution) and :func:`residuals_many` (n at once, the batch path)
recompute from the problem and the wrenches alone (what
:meth:`grasp.solvers.solution.Solution.verify` reports):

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
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from grasp import _validation as check
from grasp.contact.models import violations
from grasp.errors import ValidationError
from grasp.grasping.problem import GraspProblem
from grasp.solvers.equilibrium import Geometry, largest_wrench

#: Default tolerance [N, N·m] of the exact check of an "optimal" result (every method).
CHECK_TOL = 1e-7

#: Largest relative tolerance :meth:`~grasp.solvers.solution.Solution.verify` and
#: ``solve(check_tol=...)`` accept: a residual of 0.1 % of the problem's scale. Looser
#: "checks" (``tol = 1`` passes forces twice too large, ``inf`` passes anything) are
#: refused (issue 25).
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
