"""Do the contacts surround the object? The squeeze test of a placed hand.

A grip holds an object by squeezing it: contact forces inside their friction cones that
cancel, so that pressing harder adds no net force. Contacts that all touch the object from
one side (a hand placed on a ball larger than its span) can push it but not squeeze it;
then no grip holds a load it cannot simply push against, and ``grasp solve`` reports that
the placement could not surround the object (exit code 2) instead of ``infeasible``.

The test is a convex feasibility problem in the contact forces ``f_i`` [N, world]::

    Σ_i f_i = 0,    Σ_i n_i · f_i = 1,    ‖f_i − (n_i · f_i) n_i‖ ≤ μ_i (n_i · f_i)

(``n_i`` the inward normal, ``μ_i`` the friction the contact is solved with). It is
feasible exactly when some squeeze exists (scale any squeeze to unit total normal force).
Only forces enter: torsion and moments cannot make a squeeze where the forces do not, so
"no squeeze" is a statement about the forces alone. Solved by Clarabel, a few
milliseconds for a hand.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np


def can_squeeze(contacts: Sequence[Any]) -> bool:
    """True when forces in the contacts' friction cones can cancel with a positive squeeze.

    Args:
        contacts: :class:`grasp.grasping.problem.Contact` s (their ``frame_world``, z the
            inward normal, and ``wrench_model.mu``).

    Returns:
        Whether ``Σ f_i = 0`` has a solution with the ``f_i`` in their friction cones and
        ``Σ n_i · f_i = 1`` (module docstring). False for fewer than two contacts.
    """
    import clarabel
    from scipy import sparse

    k = len(contacts)
    if k < 2:
        return False
    zero = np.zeros((4, 3 * k))
    cones = []
    for i, c in enumerate(contacts):
        R = np.asarray(c.frame_world, dtype=float)
        cols = slice(3 * i, 3 * i + 3)
        zero[:3, cols] = np.eye(3)
        zero[3, cols] = R[:, 2]
        cone = np.zeros((3, 3 * k))  # s = -A f = (μ n·f, t1·f, t2·f) in the second-order cone
        cone[0, cols] = -float(c.wrench_model.mu) * R[:, 2]
        cone[1, cols] = -R[:, 0]
        cone[2, cols] = -R[:, 1]
        cones.append(cone)
    settings = clarabel.DefaultSettings()  # Clarabel's own tolerances: a yes/no question
    settings.verbose = False
    A = sparse.csc_matrix(np.vstack([zero, *cones]))
    b = np.zeros(A.shape[0])
    b[3] = 1.0
    solver = clarabel.DefaultSolver(
        sparse.csc_matrix((3 * k, 3 * k)),
        np.zeros(3 * k),
        A,
        b,
        [clarabel.ZeroConeT(4)] + [clarabel.SecondOrderConeT(3)] * k,
        settings,
    )
    return str(solver.solve().status) in ("Solved", "AlmostSolved")


def not_surrounded_message(problem: Any, obj: Any) -> str:
    """The error of a placed hand whose contacts cannot squeeze ``obj`` (CLI words)."""
    names = ", ".join(c.name for c in problem.contacts)
    hand = (problem.hand or {}).get("name", "the hand")
    if hasattr(obj, "radius"):
        size = f" of radius {obj.radius * 1e3:g} mm"
    elif hasattr(obj, "size"):
        size = f" of {' x '.join(f'{1e3 * s:g}' for s in obj.size)} mm"
    else:
        size = ""
    return (
        f"the placement could not surround the {obj.shape}{size}: the fingertips of {names} "
        f"of hand {hand!r} touch it from one side, so they can push it but not squeeze it "
        "(no forces within their friction cones cancel), and no grip holds the load; the "
        "object is probably too large for the hand: try a smaller object, other fingers, or "
        "another [hand] position"
    )
