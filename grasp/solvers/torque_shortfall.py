"""Which joint's torque limit is too low, and by how much: the words of an infeasible hand.

When a hand's grasp is ``infeasible`` only because of its joint torque limits (the
certificate of :func:`grasp.solvers.clarabel.certify_infeasible` starts "torque limits too
low"), a user needs the joint, the torque it needs and the torque it may give. Found with
the same outer approximations (:func:`grasp.solvers.clarabel.outer_certificate`), so every
number here is a *proved* lower bound for the exact contact models:

1. the factor: the least ``s`` found such that raising every limit ``s`` times leaves no
   certificate (bisection to 1 %; every limit times ``s_lo`` is still certified too low);
2. each joint the contacts move is held at its own limit with every other limit raised
   ``s_hi`` times (``raised``): if that is still certified infeasible, the joint alone is
   a cause, and a bisection on its limit gives the torque it needs at least (``needed``;
   the limit ``needed`` with the others raised is still certified too low).

Only an infeasible answer pays: a few dozen small conic programs (about 20 ms each on a
three-finger Allegro grasp, 0.5–1 s in all).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from grasp.grasping.problem import GraspProblem

#: Relative width at which the bisections stop (the numbers are good to 1 %).
RTOL = 0.01
#: Largest factor on the torque limits tried before giving up (then None).
MAX_FACTOR = 1024.0


@dataclasses.dataclass(frozen=True)
class JointShortfall:
    """One joint whose limit alone keeps the grasp infeasible.

    Attributes:
        name: The joint's name (the hand's joint names).
        index: Its index in the problem's joint order.
        needed: Torque [N·m] it needs at least (the whole torque, contacts plus the links'
            weight where included), with every other limit raised.
        limit: Its torque limit [N·m].
    """

    name: str
    index: int
    needed: float
    limit: float


@dataclasses.dataclass(frozen=True)
class TorqueShortfall:
    """What the torque limits of an infeasible hand grasp lack (module docstring).

    Attributes:
        case: The load case that cannot be held within the limits.
        factor: Every limit would have to be at least this many times larger.
        joints: The joints that are a cause on their own, largest shortfall first (empty
            when only several limits together are too low).
        raised: The factor on the other limits while a joint's own was bisected (just
            above ``factor``: no certificate with every limit this many times larger).
    """

    case: int
    factor: float
    joints: tuple[JointShortfall, ...]
    raised: float

    def message(self, wrench: Any = None) -> str:
        """The shortfall in the command line's words (joints, needed and allowed torques)."""
        head = f"torque limits too low for load case {self.case}"
        if wrench is not None:
            head += f" (external wrench {np.round(np.asarray(wrench), 6).tolist()})"
        head += ": the contacts can hold the load, but not within the joints' torque limits"
        if self.joints:
            listed = "; ".join(
                f"{j.name} needs at least {j.needed:.3g} N·m, its limit is {j.limit:.3g} N·m"
                for j in self.joints
            )
            other = "the other limits" if len(self.joints) == 1 else "each with the other limits"
            tail = f"; {listed} ({other} raised)"
        else:
            tail = (
                f"; no single joint is the cause: every limit would have to be at least "
                f"{self.factor:.3g} times larger"
            )
        return (
            f"{head}{tail}; raise the limit ([hand] torque_limit), grasp with other fingers "
            "or at other places, or lighten the load"
        )


def _infeasible(problem: GraspProblem, limits: np.ndarray | None) -> bool:
    from grasp.solvers.clarabel import outer_certificate

    return outer_certificate(dataclasses.replace(problem, torque_limits=limits)) is not None


def _least(problem: GraspProblem, limits_of, lo: float, hi: float) -> float | None:
    """Least ``t`` in ``[lo, hi·…]`` with no certificate at ``limits_of(t)`` (lo certified).

    ``hi`` is doubled until it is not certified (up to :data:`MAX_FACTOR` times ``lo``);
    returns the largest certified value found below it (a proved lower bound), or None.
    """
    while _infeasible(problem, limits_of(hi)):
        lo, hi = hi, 2.0 * hi
        if hi > MAX_FACTOR * lo:
            return None
    while hi > lo * (1.0 + RTOL):
        mid = math.sqrt(lo * hi)
        if _infeasible(problem, limits_of(mid)):
            lo = mid
        else:
            hi = mid
    return lo


def torque_shortfall(problem: GraspProblem) -> TorqueShortfall | None:
    """The load case, factor and joints of a grasp infeasible only by its torque limits.

    Args:
        problem: A problem with torque limits whose answer was ``infeasible`` with a
            "torque limits too low" certificate.

    Returns:
        A :class:`TorqueShortfall`, or None when no load case is certified infeasible by
        its torque limits alone (or raising them :data:`MAX_FACTOR` times does not help).
    """
    if problem.torque_limits is None:
        return None
    lim = np.asarray(problem.torque_limits, dtype=float)
    base = dataclasses.replace(problem, objective="min_normal_force")
    J = np.array([c.jacobian for c in problem.contacts])  # (k, 6, nv)
    moved = np.flatnonzero(np.any(J != 0.0, axis=(0, 1)))
    names = list((problem.hand or {}).get("joint_names") or [])
    if len(names) != problem.n_joints:
        names = [f"joint {j}" for j in range(problem.n_joints)]
    for k in range(problem.n_cases):
        one = dataclasses.replace(base, wrench=problem.wrench[k : k + 1])
        if not _infeasible(one, lim):
            continue
        if _infeasible(one, None):
            return None  # not the torque limits: the contacts cannot hold this case at all
        factor = _least(one, lambda s: s * lim, 1.0, 2.0)
        if factor is None:
            return None
        up = factor * (1.0 + RTOL)
        while _infeasible(one, up * lim):  # the bisection's upper end, not certified
            up *= 1.0 + RTOL
        raised = up * lim
        joints = []
        for j in moved:

            def only_j(t: float, j: int = int(j), raised: np.ndarray = raised) -> np.ndarray:
                out = raised.copy()
                out[j] = t
                return out

            if not _infeasible(one, only_j(lim[j])):
                continue
            needed = _least(one, only_j, lim[j], min(2.0 * lim[j], raised[j]))
            if needed is not None:
                joints.append(JointShortfall(names[j], int(j), float(needed), float(lim[j])))
        joints.sort(key=lambda s: s.needed / s.limit, reverse=True)
        return TorqueShortfall(k, float(factor), tuple(joints), float(up))
    return None
