"""Contact kinematics of a hand on an object (theory §1, §6).

For each chosen finger at configuration ``q`` this finds the fingertip's contact with the
object and returns, in the **world** frame:

- ``point_world``: the contact point on the object's surface (closest to the tip) [m];
- ``frame_world``: 3×3, columns the contact ``x, y, z`` axes; ``z`` is the *inward* normal
  (into the object). For a hemicylinder ``y`` is its axis projected on the tangent plane;
  for a hemisphere ``y`` is the mount's ``axis`` projected the same way (any tangent works);
  ``x = y × z``;
- ``gap``: signed distance between the tip and the object [m] (> 0 apart, < 0 penetrating);
- ``jacobian``: the 6×nv Jacobian of the distal link at the contact point, world axes
  (Pinocchio's ``LOCAL_WORLD_ALIGNED`` with the reference point moved to the contact
  point): ``[v_p; ω] = J q̇``.

Tip geometry: a hemisphere's centre ``c`` gives ``gap = d(c) − R`` with ``d`` the object's
signed distance and the contact at the object's point closest to ``c`` (on the tip:
``c − R n_out``). A hemicylinder uses the point of its axis segment closest to the object,
i.e. its gap is that of a capsule (rounded ends) of radius R around the axis segment.

**Hemicylinder: where along the axis.** ``axial_offset`` ``s`` [m] is the tip's contact
point ``c − R n_out`` projected on the tip axis, measured from the tip centre (the middle of
the axis): ``s = (c − R n_out − c_mid) · axis``; at contact (gap 0) it is the projection of
``point_world``. theory §4 models the patch as the rectangle ``2a × 2b`` *centred on the
contact* with ``b = L/2``, i.e. the line contact along the whole side, which is exact only
for ``s = 0``. ``on_side`` says whether the contact lies on the cylindrical side at all,
``|s| ≤ L/2``; beyond that it is on the capsule's rounded end, past the rim of the real
fingertip's flat end cap (the capsule's gap is then smaller than the real tip's: the
capsule contains it), and ``on_pad`` is False. ``patch_half_length = max(L/2 − |s|, 0)``
is the half-length of a patch centred on the contact that still fits on the fingertip; a
solver that uses ``b = L/2`` is honest only when it equals L/2, i.e. ``s ≈ 0``.

**Sign convention.** ``λ_i = (f_i, m_i)`` is the wrench the finger applies **on the object**
at the contact point. In the contact frame it enters the grasp map
(:func:`grasp.geometry.grasp_map.grasp_map`); in world axes the joint torques that balance it
are ``τ = Σ_i J_iᵀ λ_i`` (:func:`joint_torques`): the torque the motors must produce for the
fingers to push with ``λ_i``.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from grasp.errors import ValidationError
from grasp.geometry import GraspObject, contact_frame, grasp_map, skew
from grasp.hands.hand import Hand, MountedTip, as_pose, load_hand

FloatArray = NDArray[np.float64]

#: Weight [1/m] of the pull towards the middle of a hemicylinder's axis in the search for
#: its nearest point: it picks one point when the axis lies flat on a face.
_AXIS_CENTRING = 1e-3
#: A hemicylinder's axis points within this much [m] of the nearest one's distance form its
#: *touching stretch*; the contact is at the stretch's middle (see :func:`_axis_contact`).
LINE_CONTACT_DEPTH = 1e-6


@dataclass(frozen=True)
class Contact:
    """One fingertip's contact with the object, world frame.

    Attributes:
        finger: Finger name.
        point_world: Contact point on the object's surface [m].
        frame_world: 3×3 contact frame, columns ``x, y, z``; ``z`` the inward normal.
        gap: Signed tip-object distance [m].
        jacobian: 6×nv Jacobian ``[v_p; ω]`` of the distal link at ``point_world``, world axes.
        tip_centre_world: Tip centre (hemicylinder: the axis point nearest the object) [m].
        tip_point_world: The tip's surface point nearest the object, ``c − R n_out`` [m].
        on_pad: Whether the contact lies on the tip's pad half (around its pole) and, for a
            hemicylinder, on its side (``on_side``).
        axial_offset: Hemicylinder: the contact's coordinate ``s`` along the tip axis from
            the tip centre [m] (module docstring); None for a hemisphere.
        on_side: Hemicylinder: ``|s| ≤ L/2``, the contact is on the cylindrical side, not
            past the end cap's rim. Always True for a hemisphere.
        patch_half_length: Hemicylinder: ``max(L/2 − |s|, 0)`` [m], the half-length of a
            patch centred on the contact that fits on the fingertip (``L/2`` only at
            ``s = 0``); None for a hemisphere.
    """

    finger: str
    point_world: FloatArray
    frame_world: FloatArray
    gap: float
    jacobian: FloatArray
    tip_centre_world: FloatArray
    tip_point_world: FloatArray
    on_pad: bool
    axial_offset: float | None = None
    on_side: bool = True
    patch_half_length: float | None = None

    @property
    def normal_world(self) -> FloatArray:
        """Inward unit normal (into the object), the contact ``z`` axis."""
        return self.frame_world[:, 2]


@dataclass(frozen=True)
class ContactKinematics:
    """Contacts of a hand configuration on an object, and the grasp map.

    Attributes:
        q: The configuration [rad or m].
        contacts: One :class:`Contact` per finger, in the order asked.
        grasp_map: 6×6k map of the stacked local contact wrenches to the object wrench
            about the object's origin, world axes.
        base_pose: Hand base → world.
    """

    q: FloatArray
    contacts: tuple[Contact, ...]
    grasp_map: FloatArray
    base_pose: pin.SE3

    @property
    def gaps(self) -> FloatArray:
        """Signed gaps [m], one per contact."""
        return np.array([c.gap for c in self.contacts])

    @property
    def axial_offsets(self) -> tuple[float | None, ...]:
        """Hemicylinder axial offsets ``s`` [m] (None for hemispheres), one per contact."""
        return tuple(c.axial_offset for c in self.contacts)

    @property
    def fingers(self) -> tuple[str, ...]:
        """Finger names, in contact order."""
        return tuple(c.finger for c in self.contacts)


def tangent_frame(normal_in: ArrayLike, axis: ArrayLike) -> FloatArray:
    """Contact frame with ``z = normal_in`` and ``y`` = ``axis`` projected on the tangent plane.

    If ``axis`` is (nearly) parallel to the normal, ``y`` comes from a world axis instead
    (:func:`grasp.geometry.rotations.contact_frame` without an axis).
    """
    z = np.asarray(normal_in, dtype=float).reshape(3)
    z = z / np.linalg.norm(z)
    a = np.asarray(axis, dtype=float).reshape(3)
    parallel = np.linalg.norm(a - (a @ z) * z) < 1e-8
    return contact_frame(z, None if parallel else a)


def _axis_contact(
    obj: GraspObject, centre: FloatArray, axis: FloatArray, half_length: float
) -> tuple[float, float]:
    """``(t_c, d_min)`` on the segment ``centre + t axis``, |t| ≤ half_length.

    ``d_min`` is the least signed distance of the segment to the object. The signed distance
    of a convex object is convex along a line, so golden-section search on
    ``d(c + t a) + ε t²`` finds the minimiser. The points within
    :data:`LINE_CONTACT_DEPTH` of ``d_min`` form an interval, the touching stretch; ``t_c``
    is its middle, found by bisection on each side. At a point contact the stretch is short
    and centred on the minimiser (a fraction of a mm); on a line contact (the axis parallel
    to a face, or to a cylinder's axis) it is the whole length, and ``t_c`` is the middle of
    the axis whatever the round-off tilt (the minimiser alone would wander along the line).
    """
    h = half_length
    ts = np.linspace(-h, h, 9)
    pts = centre + ts[:, None] * axis
    f = obj.signed_distance(pts) + _AXIS_CENTRING * ts * ts
    k = int(np.argmin(f))
    lo, hi = ts[max(k - 1, 0)], ts[min(k + 1, len(ts) - 1)]
    g = (np.sqrt(5.0) - 1.0) / 2.0

    def dist(t: float) -> float:
        return float(obj.signed_distance(centre + t * axis))

    def cost(t: float) -> float:
        return dist(t) + _AXIS_CENTRING * t * t

    a, b = lo + (1 - g) * (hi - lo), lo + g * (hi - lo)
    fa, fb = cost(a), cost(b)
    for _ in range(60):
        if fa <= fb:
            hi, b, fb = b, a, fa
            a = lo + (1 - g) * (hi - lo)
            fa = cost(a)
        else:
            lo, a, fa = a, b, fb
            b = lo + g * (hi - lo)
            fb = cost(b)
        if hi - lo < 1e-12:
            break
    t_min = 0.5 * (lo + hi)
    d_min = dist(t_min)
    level = d_min + LINE_CONTACT_DEPTH

    def end(outer: float) -> float:
        """The stretch's end between ``t_min`` (inside) and ``outer``."""
        if dist(outer) <= level:
            return outer
        inside = t_min
        for _ in range(40):
            m = 0.5 * (inside + outer)
            if dist(m) <= level:
                inside = m
            else:
                outer = m
            if abs(outer - inside) < 1e-10:
                break
        return inside

    return 0.5 * (end(-h) + end(h)), d_min


#: Slack [m] on ``|s| ≤ L/2`` for :attr:`Contact.on_side` (round-off at the segment's ends).
_SIDE_SLACK = 1e-9


@dataclass(frozen=True)
class TipContact:
    """One tip's contact geometry (:func:`tip_contact`), world frame.

    Fields as in :class:`Contact` (``centre_world`` is its ``tip_centre_world``).
    """

    point_world: FloatArray
    frame_world: FloatArray
    gap: float
    centre_world: FloatArray
    tip_point_world: FloatArray
    on_pad: bool
    axial_offset: float | None = None
    on_side: bool = True
    patch_half_length: float | None = None


def tip_contact(tip: MountedTip, tip_pose_world: pin.SE3, obj: GraspObject) -> TipContact:
    """The contact of one mounted tip with ``obj`` (see the module docstring)."""
    R = tip_pose_world.rotation
    mid = tip_pose_world.act(tip.offset)
    axis_w = R @ tip.axis
    pole_w = R @ tip.pole
    if tip.shape == "hemicylinder":
        t_c, d_min = _axis_contact(obj, mid, axis_w, 0.5 * float(tip.length))
        centre = mid + t_c * axis_w
    else:
        centre, d_min = mid, float(obj.signed_distance(mid))
    n_out = obj.normal_at(centre)
    gap = d_min - tip.radius
    point = obj.closest_point(centre)
    frame = tangent_frame(-n_out, axis_w)
    tip_point = centre - tip.radius * n_out
    if tip.shape != "hemicylinder":
        on_pad = bool((-n_out) @ pole_w >= 0.0)
        return TipContact(point, frame, gap, centre, tip_point, on_pad)
    half = 0.5 * float(tip.length)
    s = float((tip_point - mid) @ axis_w)
    on_side = abs(s) <= half + _SIDE_SLACK
    pole_perp = pole_w - (pole_w @ axis_w) * axis_w
    on_pad = bool((-n_out) @ pole_perp >= 0.0) and on_side
    return TipContact(
        point, frame, gap, centre, tip_point, on_pad, s, on_side, max(half - abs(s), 0.0)
    )


def frame_jacobian_at_point(
    hand: Hand, frame_id: int, point_world: ArrayLike, base_pose: pin.SE3
) -> FloatArray:
    """6×nv Jacobian of the body carrying ``frame_id``, at ``point_world``, world axes.

    Call after :meth:`Hand.forward`. Pinocchio gives ``J`` at the frame's origin ``o`` in
    base axes (``LOCAL_WORLD_ALIGNED``); moving the reference point to ``p`` gives
    ``v_p = v_o + ω × (p − o) = v_o − [p − o]× ω``; then both rows are rotated to world.
    """
    J = pin.getFrameJacobian(hand.model, hand.data, frame_id, pin.LOCAL_WORLD_ALIGNED)
    o_base = hand.data.oMf[frame_id].translation
    p_base = base_pose.actInv(np.asarray(point_world, dtype=float).reshape(3))
    J = np.array(J, dtype=float).reshape(6, hand.model.nv)
    J[:3] -= skew(p_base - o_base) @ J[3:]
    Rb = base_pose.rotation
    return np.vstack([Rb @ J[:3], Rb @ J[3:]])


def _fingers(hand: Hand, fingers: Iterable[str] | str | None) -> tuple[str, ...]:
    if fingers is None:
        return hand.fingers
    if isinstance(fingers, str):
        fingers = (fingers,)
    out = tuple(fingers)
    if not out:
        raise ValidationError("fingers", out, "at least one finger")
    for f in out:
        hand.tip(f)
    if len(set(out)) != len(out):
        raise ValidationError("fingers", out, "distinct finger names")
    return out


def contact_kinematics(
    hand: Hand | str,
    q: ArrayLike,
    obj: GraspObject,
    fingers: Iterable[str] | str | None = None,
    base_pose: Any = None,
) -> ContactKinematics:
    """Contacts of ``fingers`` (default: all) at ``q`` on ``obj``, and the grasp map.

    Args:
        hand: A :class:`Hand` (or registry name: default tips).
        q: Joint configuration, Pinocchio order [rad or m].
        obj: The object (world pose inside it).
        fingers: Finger names, in the order contacts are returned.
        base_pose: Hand base → world (see :func:`grasp.hands.hand.as_pose`); default identity.
    """
    h = load_hand(hand) if isinstance(hand, str) else hand
    names = _fingers(h, fingers)
    T = as_pose(base_pose)
    qv = h.forward(q)
    out = []
    for f in names:
        tip = h.tip(f)
        tc = tip_contact(tip, h.tip_pose_world(f, T), obj)
        J = frame_jacobian_at_point(h, tip.frame_id, tc.point_world, T)
        out.append(
            Contact(
                f,
                tc.point_world,
                tc.frame_world,
                tc.gap,
                J,
                tc.centre_world,
                tc.tip_point_world,
                tc.on_pad,
                tc.axial_offset,
                tc.on_side,
                tc.patch_half_length,
            )
        )
    G = grasp_map([c.point_world for c in out], [c.frame_world for c in out], obj.origin_world)
    return ContactKinematics(qv, tuple(out), G, T)


def wrench_local_to_world(frame_world: ArrayLike, wrench_local: ArrayLike) -> FloatArray:
    """A contact wrench ``(f, m)`` from contact-frame axes to world axes (same point)."""
    R = np.asarray(frame_world, dtype=float).reshape(3, 3)
    w = np.asarray(wrench_local, dtype=float).reshape(6)
    return np.concatenate([R @ w[:3], R @ w[3:]])


def joint_torques(
    jacobians: Sequence[ArrayLike] | ArrayLike, wrenches_world: Sequence[ArrayLike] | ArrayLike
) -> FloatArray:
    """Joint torques ``τ = Σ_i J_iᵀ λ_i`` [N·m; N for prismatic joints] (theory §6).

    Args:
        jacobians: k Jacobians 6×nv at the contact points, world axes (``Contact.jacobian``).
        wrenches_world: k wrenches ``λ_i = (f [N], m [N·m])`` that the fingers apply **on
            the object**, world axes, about the contact points.
    """
    Js = [np.asarray(J, dtype=float) for J in jacobians]
    ws = [np.asarray(w, dtype=float).reshape(-1) for w in wrenches_world]
    if len(Js) != len(ws):
        raise ValidationError("wrenches_world", len(ws), f"{len(Js)} wrenches, one per Jacobian")
    if not Js:
        raise ValidationError("jacobians", 0, "at least one Jacobian")
    nv = Js[0].shape[1] if Js[0].ndim == 2 else -1
    tau = np.zeros(nv)
    for i, (J, w) in enumerate(zip(Js, ws, strict=True)):
        if J.shape != (6, nv):
            raise ValidationError(f"jacobians[{i}]", J.shape, f"shape (6, {nv})")
        if w.size != 6:
            raise ValidationError(f"wrenches_world[{i}]", w.size, "6 numbers (f, m)")
        tau += J.T @ w
    return tau
