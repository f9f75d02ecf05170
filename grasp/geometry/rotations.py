"""Rotations and frames: roll-pitch-yaw, the cross-product matrix and the contact frame.

The first two are Pinocchio's (``pin.rpy.rpyToMatrix``, ``pin.skew``) behind a boundary that
accepts any array-like; :func:`contact_frame` is the one builder of a contact frame from an
inward normal and an optional tangent axis (theory §1).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from grasp.errors import ValidationError

FloatArray = NDArray[np.float64]

#: How far from 1 the norm of a contact normal may be.
FRAME_TOLERANCE = 1e-6


def rpy_to_matrix(rpy: ArrayLike) -> FloatArray:
    """Rotation ``Rz(yaw) Ry(pitch) Rx(roll)`` of ``rpy = (roll, pitch, yaw)`` [rad] (URDF)."""
    return pin.rpy.rpyToMatrix(np.asarray(rpy, dtype=float).reshape(3))


def skew(v: ArrayLike) -> FloatArray:
    """The 3×3 matrix ``[v]×`` with ``[v]× u = v × u``."""
    return pin.skew(np.asarray(v, dtype=float).reshape(3))


def contact_frame(
    normal: ArrayLike, axis: ArrayLike | None = None, *, name: str = "normal"
) -> FloatArray:
    """Contact frame (3×3, columns x, y, z in world) from the inward unit normal (theory §1).

    ``z`` is the inward unit normal. With ``axis`` (a hemicylinder's axis), ``y`` is its
    projection on the tangent plane; without it, ``y`` comes deterministically from the
    world axis least aligned with the normal. ``x = y × z`` completes a right-handed frame.

    Raises:
        ValidationError: ``normal`` is not a unit vector (within :data:`FRAME_TOLERANCE`),
            or ``axis`` is parallel to it; the message names ``name``.
    """
    z = np.asarray(normal, dtype=float).reshape(-1)
    if z.size != 3 or not np.all(np.isfinite(z)):
        raise ValidationError(name, z.tolist(), "3 finite numbers (inward unit normal)")
    norm = float(np.linalg.norm(z))
    if abs(norm - 1.0) > FRAME_TOLERANCE:
        raise ValidationError(
            name, z.tolist(), "a unit vector (inward normal)", detail=f"norm {norm:.6g}"
        )
    z = z / norm
    seed = np.eye(3)[int(np.argmin(np.abs(z)))] if axis is None else np.asarray(axis, float)
    y = seed.reshape(3) - np.dot(seed.reshape(3), z) * z
    if not np.all(np.isfinite(y)) or np.linalg.norm(y) < 1e-9:
        raise ValidationError(
            "axis", np.asarray(seed).tolist(), "a direction not parallel to the normal"
        )
    y = y / np.linalg.norm(y)
    return np.column_stack([np.cross(y, z), y, z])
