"""A hand with fingertips on it: a Pinocchio model plus one mounted tip shape per finger.

A :class:`Hand` is what kinematics and placement work on. :func:`load_hand` gives a hand with
its registry's default tips (for the Allegro hand: the URDF's 12 mm sphere); :func:`mount`
returns a copy with a :class:`~grasp.contact.fingertips.Hemisphere` or
:class:`~grasp.contact.fingertips.Hemicylinder` on one finger, its radius (and length)
replacing the default tip's.

Frames: the model's root is the hand's *base frame*; ``base_pose`` (a ``pin.SE3`` base →
world, a 4×4 matrix, or ``(position, rpy)``) places it in the world. A tip is described in
its finger's distal *tip frame*: centre ``offset`` [m], hemicylinder ``axis`` and the
``pole`` (apex direction of the hemi-shape: the finger pad is the half around it).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from grasp import _validation as check
from grasp.contact.fingertips import Hemicylinder, Hemisphere
from grasp.errors import ValidationError
from grasp.geometry import rpy_to_matrix
from grasp.hands.registry import HandDescription, hand, load_model

FloatArray = NDArray[np.float64]


def _unit(name: str, v: ArrayLike) -> FloatArray:
    arr = check.vector(name, v, 3)
    n = float(np.linalg.norm(arr))
    if n == 0.0:
        raise ValidationError(name, v, "a non-zero 3-vector")
    return arr / n


def as_pose(pose: Any) -> pin.SE3:
    """A base pose as ``pin.SE3`` (base → world).

    Accepts None (identity), a ``pin.SE3``, a 4×4 homogeneous matrix, a mapping with
    ``position`` [m] and ``rpy`` [rad] keys, or a ``(position, rpy)`` pair.
    """
    if pose is None:
        return pin.SE3.Identity()
    if isinstance(pose, pin.SE3):
        return pin.SE3(pose)
    if isinstance(pose, Mapping):
        return pin.SE3(
            rpy_to_matrix(check.vector("base_pose.rpy", pose.get("rpy", (0, 0, 0)), 3)),
            check.vector("base_pose.position", pose.get("position", (0, 0, 0)), 3),
        )
    if isinstance(pose, list | tuple) and len(pose) == 2:
        pos = check.vector("base_pose[0] (position)", pose[0], 3)
        rpy = check.vector("base_pose[1] (rpy)", pose[1], 3)
        return pin.SE3(rpy_to_matrix(rpy), pos)
    try:
        T = np.asarray(pose, dtype=float)
    except (TypeError, ValueError):
        T = None
    if T is not None and T.shape == (4, 4) and np.all(np.isfinite(T)):
        R = T[:3, :3]
        if not np.allclose(R @ R.T, np.eye(3), atol=1e-9) or np.linalg.det(R) <= 0:
            raise ValidationError("base_pose", pose, "a 4x4 matrix with a rotation block")
        return pin.SE3(R, T[:3, 3])
    raise ValidationError(
        "base_pose", pose, "None, pin.SE3, a 4x4 matrix, {'position', 'rpy'} or (position, rpy)"
    )


@dataclass(frozen=True)
class MountedTip:
    """A fingertip shape on a finger.

    Attributes:
        finger: Finger name.
        frame: Tip (distal) frame name in the model; ``frame_id`` its index.
        shape: ``"hemisphere"`` or ``"hemicylinder"``.
        radius: Tip radius R [m].
        length: Hemicylinder length L [m] (None for a hemisphere).
        offset: Tip centre in the tip frame [m].
        axis: Hemicylinder axis in the tip frame (unit).
        pole: Pad direction in the tip frame (unit).
        fingertip: The contact model (:class:`Hemisphere`/:class:`Hemicylinder`), or None for
            a geometry-only default tip.
    """

    finger: str
    frame: str
    frame_id: int
    shape: str
    radius: float
    length: float | None
    offset: FloatArray
    axis: FloatArray
    pole: FloatArray
    fingertip: Hemisphere | Hemicylinder | None = None


class Hand:
    """A hand model with a tip on each finger. Use :func:`load_hand` and :func:`mount`.

    Attributes:
        description: The registry record.
        model: The Pinocchio model (shared, do not modify).
        data: A Pinocchio data for it (scratch space of this hand object).
        tips: Finger name → :class:`MountedTip`.
    """

    def __init__(
        self, description: HandDescription, model: pin.Model, tips: Mapping[str, MountedTip]
    ) -> None:
        self.description = description
        self.model = model
        self.data = model.createData()
        self.tips = dict(tips)

    def __repr__(self) -> str:
        shapes = ", ".join(f"{f}={t.shape}(R={t.radius:g})" for f, t in self.tips.items())
        return f"Hand({self.description.name!r}, {shapes})"

    @property
    def name(self) -> str:
        """Registry name."""
        return self.description.name

    @property
    def nq(self) -> int:
        """Configuration size (= nv for these hands)."""
        return self.model.nq

    @property
    def fingers(self) -> tuple[str, ...]:
        """Finger names."""
        return tuple(self.description.fingers)

    @property
    def lower(self) -> FloatArray:
        """Lower joint limits [rad or m]."""
        return np.array(self.model.lowerPositionLimit, dtype=float)

    @property
    def upper(self) -> FloatArray:
        """Upper joint limits [rad or m]."""
        return np.array(self.model.upperPositionLimit, dtype=float)

    @property
    def preshape(self) -> FloatArray:
        """Default starting configuration, clipped to the limits (and to the couplings)."""
        q = np.array(self.description.preshape or np.zeros(self.nq), dtype=float)
        return self.couple(np.clip(q, self.lower, self.upper))

    def couple(self, q: ArrayLike) -> FloatArray:
        """``q`` with every mimicking joint set from the joint it mimics (clipped to limits).

        Without couplings (``description.mimic`` empty) ``q`` unchanged.
        """
        arr = np.asarray(q, dtype=float).copy()
        if not self.description.mimic:
            return arr
        A, b = self.description.coupling()
        idx = [self.description.joint_names.index(j) for j in self.description.actuated_joints]
        return np.clip(A @ arr[idx] + b, self.lower, self.upper)

    def tip(self, finger: str) -> MountedTip:
        """The tip mounted on ``finger`` (an unknown finger raises, listing the known)."""
        self.description.tip_frame(finger)
        return self.tips[finger]

    def check_q(self, q: ArrayLike) -> FloatArray:
        """``q`` as a float vector of the right length, else :class:`ValidationError`."""
        try:
            arr = np.asarray(q, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ValidationError("q", q, f"{self.nq} joint values") from None
        if arr.size != self.nq:
            raise ValidationError(
                "q",
                arr.tolist(),
                f"{self.nq} joint values for hand {self.name!r}, not {arr.size}",
                detail=f"joints in order: {', '.join(self.description.joint_names)}",
            )
        if not np.all(np.isfinite(arr)):
            raise ValidationError("q", q, "finite joint values")
        return arr

    def within_limits(self, q: ArrayLike, tol: float = 1e-9) -> bool:
        """Whether ``q`` respects the joint limits (to ``tol``)."""
        arr = self.check_q(q)
        return bool(np.all(arr >= self.lower - tol) and np.all(arr <= self.upper + tol))

    def forward(self, q: ArrayLike) -> FloatArray:
        """Run forward kinematics, frame placements and joint Jacobians at ``q``."""
        arr = self.check_q(q)
        pin.forwardKinematics(self.model, self.data, arr)
        pin.updateFramePlacements(self.model, self.data)
        pin.computeJointJacobians(self.model, self.data, arr)
        return arr

    def tip_pose_world(self, finger: str, base_pose: pin.SE3) -> pin.SE3:
        """World pose of ``finger``'s tip frame (after :meth:`forward`)."""
        return base_pose * self.data.oMf[self.tip(finger).frame_id]

    def tip_centre_world(self, finger: str, base_pose: pin.SE3) -> FloatArray:
        """World position of ``finger``'s tip centre [m] (after :meth:`forward`)."""
        return self.tip_pose_world(finger, base_pose).act(self.tip(finger).offset)


def _default_tip(desc: HandDescription, model: pin.Model, finger: str) -> MountedTip:
    from grasp.hands.custom import frame_id

    frame = desc.tip_frame(finger)
    t = desc.tip_default(finger)
    return MountedTip(
        finger=finger,
        frame=frame,
        frame_id=frame_id(model, frame, f"hand.tips.{finger}", desc.name),
        shape=t.shape,
        radius=float(t.radius),
        length=None if t.length is None else float(t.length),
        offset=check.vector("tip.offset", t.offset, 3),
        axis=_unit("tip.axis", t.axis),
        pole=_unit("tip.pole", t.pole),
    )


def load_hand(name: str | HandDescription) -> Hand:
    """The hand ``name`` with its default tips on every finger."""
    desc = hand(name)
    model = load_model(desc)
    return Hand(desc, model, {f: _default_tip(desc, model, f) for f in desc.fingers})


def mount(
    hand_: Hand | str,
    finger: str,
    fingertip: Hemisphere | Hemicylinder,
    *,
    offset: ArrayLike | None = None,
    axis: ArrayLike | None = None,
    pole: ArrayLike | None = None,
) -> Hand:
    """A copy of ``hand_`` with ``fingertip`` on ``finger``.

    The fingertip's radius (and a hemicylinder's length) replace the previous tip's; its
    centre stays where the previous tip's centre was unless ``offset`` is given.

    Args:
        hand_: A :class:`Hand` or a registry name.
        finger: Finger name (e.g. ``"index"``).
        fingertip: A :class:`Hemisphere` or :class:`Hemicylinder`.
        offset: Tip centre in the tip frame [m].
        axis: Hemicylinder axis direction in the tip frame (default: the registry's).
        pole: Pad direction in the tip frame (default: the registry's).
    """
    h = load_hand(hand_) if not isinstance(hand_, Hand) else hand_
    old = h.tip(finger)
    if not isinstance(fingertip, Hemisphere | Hemicylinder):
        raise ValidationError("fingertip", fingertip, "a Hemisphere or Hemicylinder")
    new = replace(
        old,
        shape=fingertip.shape,
        radius=float(fingertip.radius),
        length=float(fingertip.length) if isinstance(fingertip, Hemicylinder) else None,
        offset=old.offset if offset is None else check.vector("offset", offset, 3),
        axis=old.axis if axis is None else _unit("axis", axis),
        pole=old.pole if pole is None else _unit("pole", pole),
        fingertip=fingertip,
    )
    tips = dict(h.tips)
    tips[finger] = new
    return Hand(h.description, h.model, tips)
