"""The grasp map: contact wrenches to the wrench they put on the object (theory §6).

Contact i sits at ``p_i`` (world) with frame ``R_i`` (columns: contact x, y, z axes in world,
z the inward normal). Its wrench ``λ_i = (f_i, m_i)`` is expressed in that frame about the
contact point. On the object, about its origin ``o`` and in world axes, it is
``w_i = [R_i f_i ; (p_i - o) × R_i f_i + R_i m_i]``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasp.errors import ValidationError
from grasp.geometry.rotations import skew


def contact_wrench_map(
    point_world: ArrayLike, frame_world: ArrayLike, origin_world: ArrayLike
) -> NDArray[np.float64]:
    """The 6×6 block ``G_i`` sending a local contact wrench to the object wrench about ``o``.

    Args:
        point_world: Contact point ``p_i`` [m], world frame.
        frame_world: 3×3 rotation ``R_i`` of the contact frame in world.
        origin_world: Object origin ``o`` [m], world frame (the wrench's reference point).
    """
    p = np.asarray(point_world, dtype=float).reshape(3)
    R = np.asarray(frame_world, dtype=float).reshape(3, 3)
    o = np.asarray(origin_world, dtype=float).reshape(3)
    block = np.zeros((6, 6))
    block[:3, :3] = R
    block[3:, :3] = skew(p - o) @ R
    block[3:, 3:] = R
    return block


def grasp_map(
    points_world: ArrayLike, frames_world: ArrayLike, origin_world: ArrayLike
) -> NDArray[np.float64]:
    """The 6×6k grasp map ``G`` with ``Σ_i w_i = G λ``, ``λ`` the stacked local wrenches.

    Args:
        points_world: (k, 3) contact points [m], world frame.
        frames_world: (k, 3, 3) contact frames (columns x, y, z in world; z inward normal).
        origin_world: (3,) object origin [m], world frame.
    """
    P = np.asarray(points_world, dtype=float).reshape(-1, 3)
    R = np.asarray(frames_world, dtype=float).reshape(-1, 3, 3)
    if P.shape[0] != R.shape[0]:
        raise ValidationError("frames_world", R.shape, f"{P.shape[0]} frames, one per point")
    return np.hstack([contact_wrench_map(p, r, origin_world) for p, r in zip(P, R, strict=True)])
