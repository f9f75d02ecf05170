"""Force closure with soft contacts: an exact strict-interior test (theory §5-6).

A grasp is in force closure when it can resist every wrench, given enough squeezing force.
Classically (Murray, Li & Sastry, Prop. 5.2) this holds iff the grasp map restricted to
the transmitted components is onto (rank 6) and some *internal* force ``Σ_i G_i λ_i = 0``
has every ``λ_i`` strictly inside its contact's cone. Here each contact's cone is the
conic hull of what it can transmit:

- point: ``‖f_t‖ ≤ μ f_z``;
- fixed patch: ``‖(f_t, m_z/e)‖ ≤ μ f_z`` (linear coupling: both limits separately);
- power-law disk: ``‖f_t‖ ≤ μ f_z`` with ``m_z`` free, because the torsion capacity
  ``μ e(f) f`` grows faster than ``f`` (the conic hull of ``|m_z| ≤ K f^(1+γ)`` is the
  half-plane ``f > 0``);
- hemicylinder: ``‖f_t‖ ≤ μ f_z``, ``|m_x| ≤ b f_z``, ``m_y`` and ``m_z`` free (likewise).

The test is one SOCP: maximise ``t`` subject to ``Σ G_i λ_i = 0``, ``Σ f_z = 1 N`` and every
cone constraint tightened by ``t`` (``μ f_z − ‖·‖ ≥ t``, ``(b f_z − |m_x|)/b ≥ t``). Force
closure iff ``t* > tol`` and rank 6. With any positive force budget the wrench set of a
force-closure grasp then contains a ball about the origin, so the quality of
:mod:`grasp.quality.ferrari_canny` is positive, and vice versa.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import cvxpy as cp
import numpy as np
from numpy.typing import NDArray

from grasp.errors import SolverError, ValidationError
from grasp.grasping.problem import GraspProblem
from grasp.solvers.formulations import formulation_of

#: ``t*`` [N per N of total normal force] above which the grasp counts as force closure.
CLOSURE_TOL = 1e-7


@dataclass(frozen=True)
class ForceClosure:
    """Result of the force-closure test.

    Attributes:
        is_force_closure: The verdict (``internal_margin > tol`` and ``rank == 6``).
        internal_margin: ``t*``, how far the best internal force stays inside every cone,
            in N per N of total normal force (dimensionless); ≤ 0 when none is strictly
            inside.
        rank: Rank of the grasp map on the transmitted components.
        smallest_singular_value: Its 6th singular value [N per N], moments divided by the
            length scale and moment columns scaled by it.
        internal_normal_forces: (k,) normal forces [N] of the best internal force
            (``Σ = 1 N``).
        length_scale: Length [m] scaling moments.
        contact_models: Each contact's model description.
        cones: The cone used per contact (module docstring).
        tol: Tolerance on ``t*``.
    """

    is_force_closure: bool
    internal_margin: float
    rank: int
    smallest_singular_value: float
    internal_normal_forces: NDArray[np.float64]
    length_scale: float
    contact_models: tuple[str, ...]
    cones: tuple[str, ...]
    tol: float


def _free_components(model) -> tuple[int, ...]:
    """Wrench components transmitted (including the unlimited ones of the conic hull)."""
    return tuple(model.selection)


def force_closure(problem: GraspProblem, *, tol: float = CLOSURE_TOL) -> ForceClosure:
    """Exact force-closure test of the grasp's contacts (module docstring)."""
    if not isinstance(problem, GraspProblem):
        raise ValidationError("problem", type(problem).__name__, "a GraspProblem")
    L = problem.length_scale
    rows = np.array([1.0, 1.0, 1.0, 1.0 / L, 1.0 / L, 1.0 / L])
    cols_scale = np.array([1.0, 1.0, 1.0, L, L, L])
    blocks = []
    lam = []
    cons = []
    t = cp.Variable(name="t")
    fz = []
    cones = []
    for i, c in enumerate(problem.contacts):
        m = c.wrench_model
        sel = list(_free_components(m))
        G = rows[:, None] * problem.contact_map(i)[:, sel] * cols_scale[sel][None, :]
        blocks.append(G)
        v = cp.Variable(len(sel), name=f"lam_{c.name}")
        lam.append(v)
        idx = {j: n for n, j in enumerate(sel)}
        f, ft = v[idx[2]], cp.hstack([v[idx[0]], v[idx[1]]])
        fz.append(f)
        more, text = formulation_of(m).closure_cones(m, v, idx, f, ft, t, L)
        cons += more
        cones.append(text)
    total = sum(G @ v for G, v in zip(blocks, lam, strict=True))
    cons += [total == 0, sum(fz) == 1.0, t <= 1.0]
    prob = cp.Problem(cp.Maximize(t), cons)
    try:
        with warnings.catch_warnings():  # an inaccurate status is handled below
            warnings.simplefilter("ignore", UserWarning)
            prob.solve(solver=cp.CLARABEL)
    except cp.error.SolverError as exn:
        raise SolverError(f"force-closure SOCP failed: {exn}") from exn
    if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        raise SolverError(f"force-closure SOCP: status {prob.status}")
    Gall = np.hstack(blocks)
    sv = np.linalg.svd(Gall, compute_uv=False)
    rank_tol = 1e-9 * max(float(sv[0]), 1.0)
    rank = int(np.count_nonzero(sv > rank_tol))
    sigma6 = float(sv[5]) if sv.size >= 6 else 0.0
    margin = float(t.value)
    return ForceClosure(
        is_force_closure=bool(margin > tol and rank == 6),
        internal_margin=margin,
        rank=rank,
        smallest_singular_value=sigma6,
        internal_normal_forces=np.array([float(f.value) for f in fz]),
        length_scale=L,
        contact_models=tuple(m.describe() for m in problem.models),
        cones=tuple(cones),
        tol=tol,
    )
