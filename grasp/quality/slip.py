"""Per-contact slip margins: how far each contact is from its friction limit (theory §4-5).

At a contact wrench ``λ = (f, m)`` the exact friction limit is the limit surface
``‖(f_t, m_z/e(f_z))‖ ≤ μ f_z`` (point contact: ``‖f_t‖ ≤ μ f_z``; the linear fixed patch:
``‖f_t‖ ≤ μ f_z`` and ``|m_z| ≤ μ e f_z``), with the arm ``e(f_z)`` of the contact's model at
its *current* normal force. The margin is ``μ f_z − ‖(f_t, m_z/e)‖`` [N]: the extra
tangential force (or torsion over ``e``) the contact takes before it slips, at this normal
force. Divided by ``√(1 + μ²)`` it is the Euclidean distance [N] to the cone's boundary in
the ``(f_z, f_t, m_z/e)`` space with the arm held.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from grasp.errors import ValidationError
from grasp.grasping.problem import GraspProblem
from grasp.solvers.formulations import formulation_of

if TYPE_CHECKING:
    from grasp.solvers.solution import Solution


@dataclass(frozen=True)
class SlipMargin:
    """How far one contact is from slipping.

    Attributes:
        name: Contact name.
        model: Model name.
        normal_force: ``f_z`` [N].
        friction_limit: ``μ f_z`` [N].
        load: ``‖(f_t, m_z/e(f_z))‖`` [N] (``‖f_t‖`` for a point contact; for the linear
            fixed patch the larger of ``‖f_t‖`` and ``|m_z|/e``).
        margin: ``friction_limit − load`` [N]; ≥ 0 when the contact holds.
        distance: ``margin/√(1 + μ²)`` [N], distance to the cone boundary at this arm.
        utilisation: ``load/friction_limit`` (1 = at the limit; inf if ``f_z ≤ 0`` with load).
        torsion_arm: ``e(f_z)`` [m] used (0 for a point contact).
        tipping_ratio: Hemicylinder: ``max(|m_x|/(b f_z), |m_y|/(a f_z))``; else None.
    """

    name: str
    model: str
    normal_force: float
    friction_limit: float
    load: float
    margin: float
    distance: float
    utilisation: float
    torsion_arm: float
    tipping_ratio: float | None


def contact_slip_margins(
    problem: GraspProblem, wrenches_local: ArrayLike
) -> tuple[SlipMargin, ...]:
    """Slip margins of local wrenches (k, 6) [N, N·m] at the problem's contacts."""
    W = np.asarray(wrenches_local, dtype=float)
    if W.shape != (problem.n_contacts, 6) or not np.all(np.isfinite(W)):
        raise ValidationError(
            "wrenches_local", W.shape, f"finite ({problem.n_contacts}, 6) local wrenches"
        )
    out = []
    for c, w in zip(problem.contacts, W, strict=True):
        m = c.wrench_model
        fz = float(w[2])
        e = float(m.torsion_arm(max(fz, 0.0))) if m.has_torsion else 0.0
        form = formulation_of(m)
        load = form.slip_load(m, w, e)
        limit = m.mu * fz
        margin = limit - load
        if limit > 0.0:
            util = load / limit
        else:
            util = 0.0 if load == 0.0 else math.inf
        out.append(
            SlipMargin(
                name=c.name,
                model=m.name,
                normal_force=fz,
                friction_limit=limit,
                load=load,
                margin=margin,
                distance=margin / math.sqrt(1.0 + m.mu**2),
                utilisation=util,
                torsion_arm=e,
                tipping_ratio=m.tipping_ratio(w) if form.tipping else None,
            )
        )
    return tuple(out)


def slip_margins(solution: Solution, case: int = 0) -> tuple[SlipMargin, ...]:
    """Slip margins of every contact of a :class:`~grasp.solvers.solution.Solution`.

    Args:
        solution: A found solution (``status == "optimal"``).
        case: Load case index.
    """
    if not getattr(solution, "found", False):
        raise ValidationError(
            "solution.status", getattr(solution, "status", None), "an optimal solution"
        )
    p = solution.problem
    if not 0 <= int(case) < p.n_cases:
        raise ValidationError("case", case, f"a load case index in [0, {p.n_cases - 1}]")
    return contact_slip_margins(p, solution.wrenches_local[int(case)])
