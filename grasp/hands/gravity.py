"""The links' own weight at the joints, and what is left of the torque limits for the grip.

A hand holding an object at rest needs, at each joint, the torque of the contacts plus the
torque that holds its own links up (theory §6 with the links' weight):

    τ = τ_contact + τ_gravity,   τ_contact = Σ_i J_iᵀ λ_i,   τ_gravity = g(q),

with ``g(q)`` the generalized gravity of the hand's model (``pin.computeGeneralizedGravity``,
the torques that balance the links' weight at zero velocity and acceleration) for gravity
expressed in the hand's base frame, ``g_base = R_baseᵀ g_world``: the base orientation
decides which joints carry the links' weight.

The hardware limits apply to the sum, ``|τ_contact + τ_gravity| ≤ τ_max``. A hand problem
carries ``τ_gravity`` as its :attr:`~grasp.grasping.problem.GraspProblem.joint_torque_offset`,
so every solver bounds the contact part exactly by the asymmetric interval

    −τ_max − τ_gravity ≤ τ_contact ≤ τ_max − τ_gravity

(:attr:`~grasp.grasping.problem.GraspProblem.torque_bounds`): on the side where gravity
helps, the contacts may use more than ``τ_max``. :func:`contact_torque_limits` gives the
older, conservative symmetric bound ``τ_max − |τ_gravity|`` (a sufficient condition that
gives up ``2 |τ_gravity|`` on the helped side), kept for comparisons.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from grasp import _validation as check
from grasp.errors import KinematicsError
from grasp.hands.hand import Hand, as_pose, load_hand

FloatArray = NDArray[np.float64]


def gravity_torques(
    hand: Hand | str, q: ArrayLike, base_pose: Any = None, gravity: ArrayLike = (0.0, 0.0, -9.81)
) -> FloatArray:
    """Joint torques [N·m; N for prismatic joints] that hold the links up at ``q``.

    Args:
        hand: A :class:`Hand` or a registry name.
        q: Joint configuration, Pinocchio order [rad or m].
        base_pose: Hand base → world (see :func:`grasp.hands.hand.as_pose`).
        gravity: Gravity acceleration in the world frame [m/s²].

    Returns:
        ``g(q)`` of ``pin.computeGeneralizedGravity`` for gravity in the base frame: the
        torques the motors add so the links do not fall (the weight of the links only; the
        mounted fingertips are not part of the model's inertias).
    """
    h = load_hand(hand) if isinstance(hand, str) else hand
    qv = h.check_q(q)
    T = as_pose(base_pose)
    g_world = check.vector("gravity", gravity, 3)
    model = h.model
    saved = pin.Motion(model.gravity)
    try:
        model.gravity = pin.Motion(T.rotation.T @ g_world, np.zeros(3))
        tau = np.array(pin.computeGeneralizedGravity(model, h.data, qv), dtype=float)
    finally:
        model.gravity = saved
    return tau


def contact_torque_limits(hand: Hand, hardware: ArrayLike, tau_gravity: ArrayLike) -> FloatArray:
    """Symmetric limits on the contact torques that keep ``|τ_contact + τ_gravity| ≤ τ_max``.

    Returns ``τ_max − |τ_gravity|`` per joint: a sufficient, conservative bound (the
    problems themselves use the exact interval, module docstring).

    Raises:
        KinematicsError: a joint needs its whole limit (or more) to hold the links up; the
            message names the joints, their gravity torques and limits.
    """
    tmax = np.asarray(hardware, dtype=float).reshape(-1)
    tg = np.asarray(tau_gravity, dtype=float).reshape(-1)
    left = tmax - np.abs(tg)
    bad = np.flatnonzero(left <= 0.0)
    if bad.size:
        names = hand.description.joint_names
        listed = ", ".join(
            f"{names[j]}: |tau_gravity| = {abs(tg[j]):.4g} >= limit {tmax[j]:.4g}" for j in bad
        )
        raise KinematicsError(
            f"hand {hand.name!r} cannot hold its own links up at this configuration "
            f"({listed}); turn the base or set [hand] gravity_torques = false to leave the "
            f"links' weight out"
        )
    return left
