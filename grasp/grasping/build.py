"""From a problem file to the solver's problem: contacts, frames, hand kinematics.

:func:`build_problem` turns a validated :class:`~grasp.grasping.problem_file.ProblemSpec`
into a :class:`~grasp.grasping.problem.GraspProblem`. For a hand it mounts the fingertips,
places them on the object when the file gives no ``q`` (:func:`place_fingertips`), and
takes each contact's point, frame and world-aligned Jacobian from the kinematics.
:func:`load_problem` does both steps for a file; :func:`problems_from_hand` makes one problem
per hand configuration from a template (for :func:`grasp.solvers.batch.solve_batch`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from grasp.errors import KinematicsError, ProblemFileError, UnknownNameError, ValidationError
from grasp.geometry import contact_frame
from grasp.grasping.problem import Contact, GraspProblem
from grasp.grasping.problem_file import ContactSpec, FingertipSpec, ProblemSpec, read_problem_file
from grasp.plausibility import object_mm_hint

if TYPE_CHECKING:
    from grasp.hands.description import HandDescription
    from grasp.hands.hand import Hand


def object_curvature_at(
    obj: Any, shape: str, point: ArrayLike, frame: ArrayLike
) -> tuple[float, float]:
    """The fingertip's ``object_curvature`` [1/m] at a contact on ``obj``.

    The object's shape operator at the surface point closest to ``point``, read in the
    contact frame (:func:`grasp.contact.fingertips.contact_curvatures`).
    """
    from grasp.contact.fingertips import contact_curvatures

    tensor = obj.curvature_tensor(np.asarray(point, dtype=float))
    return contact_curvatures(shape, tensor, frame)


def _contact(
    name: str, point, frame, tip: FingertipSpec, jacobian=None, obj: Any = None
) -> Contact:
    fingertip = None
    if tip.model != "point":
        curvature = None
        if tip.object_curvature and obj is not None:
            curvature = object_curvature_at(obj, tip.shape, point, frame)
        fingertip = tip.fingertip(curvature)
    return Contact(
        name=name,
        point_world=point,
        frame_world=frame,
        friction=tip.friction,
        model=tip.model,
        fingertip=fingertip,
        patch_force=tip.patch_force,
        parameters=dict(tip.parameters),
        normal_force_bounds=(tip.min_force, tip.max_force),
        jacobian=jacobian,
    )


def _uncertainty(spec: ProblemSpec) -> dict | None:
    """What the file made the problem robust to (reported with the solution)."""
    out: dict = {}
    tips = [spec.fingertip] + [c.fingertip for c in spec.contacts]
    ranges = {tuple(t.friction_range) for t in tips if t.friction_range is not None}
    if ranges:
        out["friction"] = [{"min": lo, "max": hi} for lo, hi in sorted(ranges)]
    if spec.mass_range is not None:
        out["mass"] = spec.mass_range.to_dict()
    if spec.center_of_mass is not None:
        out["center_of_mass"] = [r.to_dict() for r in spec.center_of_mass]
    if spec.has_load_set:
        out["load_vertices"] = int(spec.external_wrenches().shape[0])
    if spec.power_law_region is not None:
        out["power_law"] = spec.power_law_region.to_dict()  # the solve is robust to it
    return out or None


def _explicit(spec: ProblemSpec) -> list[Contact]:
    def one(c: ContactSpec) -> Contact:
        frame = contact_frame(c.normal, c.axis)
        return _contact(c.name, c.point, frame, c.fingertip, obj=spec.object)

    return [one(c) for c in spec.contacts]


def hand_description(spec: ProblemSpec) -> HandDescription:
    """The registry record of the file's hand: a registered name, or the file's own URDF.

    A ``[hand]`` with ``urdf`` is described by :func:`grasp.hands.custom.describe_urdf` and
    registered under its name (which must not be a built-in hand's).
    """
    from grasp.hands import registry

    hs = spec.hand
    if hs.urdf is None:
        return registry.hand(hs.name)
    from dataclasses import replace as _replace

    from grasp.errors import ValidationError
    from grasp.hands.custom import describe_urdf

    known = registry.hand(hs.name) if hs.name in registry.hands() else None
    if known is not None and not known.source.startswith("urdf:"):
        raise ValidationError(
            "hand.name",
            hs.name,
            "a name that is not a built-in hand's (give the URDF hand its own)",
        )
    desc = describe_urdf(
        hs.urdf,
        hs.tips,
        name=hs.name,
        package_dirs=hs.package_dirs,
        root=hs.root,
        preshape=None if hs.preshape is None else hs.preshape.tolist(),
        torque_limit=hs.torque_limit,
        hold_point=None if hs.hold_point is None else hs.hold_point.tolist(),
        opposing=hs.opposing,
        excluded_pairs=hs.exclude_collisions,
    )

    def per_finger(value, finger, default):
        if value is None:
            return default
        if isinstance(value, dict):
            return tuple(value[finger]) if finger in value else default
        return tuple(value)

    if hs.tip_offset is not None or hs.tip_pole is not None:
        tips = {
            f: _replace(
                desc.tip,
                offset=per_finger(hs.tip_offset, f, desc.tip.offset),
                pole=per_finger(hs.tip_pole, f, desc.tip.pole),
            )
            for f in desc.fingers
        }
        desc = _replace(desc, finger_tips=tips)
    return registry.register_hand(desc)


def mounted_hand(spec: ProblemSpec) -> Hand:
    """The file's hand with its ``[fingertip]`` mounted on every finger it uses."""
    from grasp.hands.hand import load_hand, mount

    hand = load_hand(hand_description(spec))
    for i, finger in enumerate(spec.hand.fingers):
        try:
            hand.description.tip_frame(finger)
        except UnknownNameError as exn:  # named at its key, before any placement
            raise exn.at(key=f"hand.fingers[{i}]") from None
        hand = mount(hand, finger, spec.fingertip.fingertip())
    return hand


def _line_lift_offs(hand, kin, obj, base) -> list[float | None]:
    from grasp.hands.edges import line_lift_off

    hand.forward(kin.q)
    out: list[float | None] = []
    for c in kin.contacts:
        tip = hand.tip(c.finger)
        if tip.shape != "hemicylinder":
            out.append(None)
            continue
        pose = hand.tip_pose_world(c.finger, base)
        centre = pose.act(np.asarray(tip.offset, dtype=float))
        out.append(line_lift_off(obj, centre, pose.rotation @ tip.axis, 0.5 * tip.length))
    return out


def _hand(spec: ProblemSpec) -> tuple[list[Contact], np.ndarray, dict]:
    from grasp.hands.hand import as_pose
    from grasp.hands.kinematics import contact_kinematics
    from grasp.hands.placement import default_base_pose, place_fingertips

    hs = spec.hand
    tip_spec = spec.fingertip
    hand = mounted_hand(spec)
    if hs.q is not None:
        try:
            hand.check_q(hs.q)
        except ValidationError as exn:
            raise ProblemFileError(str(exn).removeprefix("q = "), key="hand.q") from None
    if hs.position is None:
        base = default_base_pose(hand, spec.object)
    else:
        base = as_pose((hs.position, hs.rpy))
    if hs.q is None:
        q = place_fingertips(hand, spec.object, hs.fingers, base_pose=base, q0=hs.q0)
    else:
        q = hand.check_q(hs.q)
    kin = contact_kinematics(hand, q, spec.object, hs.fingers, base_pose=base)
    desc = hand.description
    # coupled joints (URDF <mimic>): the torques are the actuators', A^T tau (virtual work)
    A = desc.coupling()[0] if desc.mimic else None
    contacts = [
        _contact(
            c.finger,
            c.point_world,
            c.frame_world,
            tip_spec,
            c.jacobian if A is None else c.jacobian @ A,
            spec.object,
        )
        for c in kin.contacts
    ]
    hardware = desc.torque_limits(hs.torque_limit)
    from grasp.hands.gravity import gravity_torques

    # the links' weight at q: what a position-controlled hand compensates in any case; the
    # torque limits carry it only when [hand] gravity_torques asks (the default)
    compensation = gravity_torques(hand, kin.q, base, spec.gravity)
    tau_g = compensation if hs.gravity_torques else np.zeros(hand.nq)
    from grasp.hands.edges import edge_distances
    from grasp.hands.impedance import joint_stiffness, prismatic_joints, stiffness_source

    stiffness = joint_stiffness(
        hand.name,
        prismatic_joints(hand.model),
        hs.joint_stiffness,
        list(hand.description.joint_names),
    )
    names = list(desc.joint_names)
    if A is not None:
        keep = [names.index(j) for j in desc.actuated_joints]
        hardware, tau_g, names = hardware[keep], A.T @ tau_g, list(desc.actuated_joints)
        # an actuator drives its coupled joints: its stiffness is Aᵀ K A (diagonal, one
        # actuator per joint row of A) and its weight torque Aᵀ τ_g (virtual work)
        stiffness = np.diag(A.T @ np.diag(stiffness) @ A)
        compensation = A.T @ compensation
    info = {
        "name": hand.name,
        "q": np.asarray(kin.q, dtype=float).tolist(),
        "base_position": np.asarray(base.translation, dtype=float).tolist(),
        "base_rpy": np.asarray(pin.rpy.matrixToRpy(base.rotation), dtype=float).tolist(),
        "gaps": np.asarray(kin.gaps, dtype=float).tolist(),
        # the torque rows' joints (the actuated ones when joints are coupled); q is over
        # q_joint_names
        "joint_names": names,
        "q_joint_names": list(desc.joint_names),
        "gravity_torques": bool(hs.gravity_torques),
        "joint_torques_gravity": np.asarray(tau_g, dtype=float).tolist(),
        "torque_limits_hardware": np.asarray(hardware, dtype=float).tolist(),
        # joint impedance (grasp.hands.impedance): K, where it comes from, and the links'
        # weight a position-controlled hand compensates whatever gravity_torques says
        "joint_stiffness": stiffness.tolist(),
        "joint_stiffness_source": (
            "[hand] joint_stiffness"
            if hs.joint_stiffness is not None
            else stiffness_source(hand.name)
        ),
        # per contact, distance to the nearest edge of its face [m] (grasp.hands.edges)
        "edge_distances": edge_distances(spec.object, [c.point_world for c in kin.contacts]),
        "gravity_compensation": np.asarray(compensation, dtype=float).tolist(),
        # per contact, in contact order: the distal link the wrench acts through and the
        # fingertip centre [m, world]
        "tip_links": [hand.description.tip_frame(c.finger) for c in kin.contacts],
        "tip_centres": [np.asarray(c.tip_centre_world, dtype=float).tolist() for c in kin.contacts],
        # per contact, hemicylinders only: how far the ends of the tip's axis stand off the
        # object beyond its middle [m] (grasp.hands.edges.line_lift_off; None: a hemisphere)
        "line_lift_offs": _line_lift_offs(hand, kin, spec.object, base),
    }
    # the limits apply to the sum τ_contact + τ_gravity (GraspProblem.torque_bounds)
    return contacts, hardware, tau_g if hs.gravity_torques else None, info


def build_problem(spec: ProblemSpec, path: str | Path | None = None) -> GraspProblem:
    """The :class:`GraspProblem` of a problem file (``path``, named in its errors).

    Raises:
        KinematicsError: the hand cannot put the chosen fingertips on the object.
        UnknownNameError: unknown hand or finger (known names listed).
        ProblemFileError: a value the hand refuses (``q`` of the wrong length).
    """
    if path is None:
        return _build(spec)
    try:
        return _build(spec)
    except UnknownNameError as exn:  # e.g. a hand not in the registry: name the file
        raise exn.at(path=path) from exn
    except ProblemFileError as exn:
        if exn.path is not None:
            raise
        raise ProblemFileError(exn.reason, path=path, key=exn.key) from exn


def _build(spec: ProblemSpec) -> GraspProblem:
    limits, offset, info = None, None, None
    if spec.hand is None:
        contacts = _explicit(spec)
    else:
        try:
            contacts, limits, offset, info = _hand(spec)
        except KinematicsError as exn:
            hint = object_mm_hint(spec.object)  # an object typed in millimetres (issue 23)
            if not hint:
                raise
            raise KinematicsError(f"{exn}{hint}") from exn
    # a load set: its vertices as load cases, gravity included in each (mass 0 here)
    wrench = spec.external_wrenches() if spec.has_load_set else spec.wrenches
    return GraspProblem(
        contacts=contacts,
        origin_world=spec.object.origin_world,
        wrench=wrench,
        mass=0.0 if spec.has_load_set else spec.object.mass,
        gravity=spec.gravity,
        objective=spec.objective,
        torque_limits=limits,
        joint_torque_offset=offset,
        name=spec.name,
        hand=info,
        friction_safety_factor=spec.friction_safety_factor,
        uncertainty=_uncertainty(spec),
    )


def load_problem(path: str | Path) -> GraspProblem:
    """Read, validate and build the problem in a TOML file (format in docs/formats.md).

    ``path`` is a problem file or the name of a bundled problem (``"allegro-sphere"``,
    ``grasp solve --list``; a file of that name in the working folder wins).

    Raises:
        ProblemFileError: Neither a file nor a bundled problem (the bundled names listed),
            or a bad file (the message names the file and the key).
    """
    from grasp.resources import find_problem

    path = find_problem(path)
    return build_problem(read_problem_file(path), path)


def problems_from_hand(
    template: GraspProblem,
    hand: Any,
    qs: ArrayLike,
    obj: Any,
    fingers: Sequence[str],
    *,
    base_pose: Any = None,
) -> list[GraspProblem]:
    """One problem per hand configuration ``q`` (contact kinematics on ``obj``).

    Each problem has the template's loads, objective, budget and torque limits, and per
    finger the template's contact of the same index (its model, friction, bounds), with
    the point, frame and Jacobian of :func:`grasp.hands.kinematics.contact_kinematics`.
    A template built with the links' weight (``hand["gravity_torques"]``) gets the weight
    at each ``q`` as its joint torque offset (:func:`grasp.hands.gravity.gravity_torques`,
    gravity the template's); any other offset is kept.

    Args:
        template: A problem whose contacts are, in order, those of ``fingers``.
        hand: A :class:`grasp.hands.hand.Hand` with the fingertips mounted.
        qs: (n, nq) joint configurations.
        obj: The :class:`grasp.geometry.objects.GraspObject`.
        fingers: Finger names, one per template contact.
        base_pose: Hand base pose (default: the hand's).
    """
    from grasp.hands.gravity import gravity_torques
    from grasp.hands.kinematics import contact_kinematics

    # a template that counts its links' weight gets each configuration's own (it moves with q)
    weight = template.joint_torque_offset is not None and bool(
        (template.hand or {}).get("gravity_torques")
    )
    fingers = tuple(fingers)
    if len(fingers) != template.n_contacts:
        raise ValidationError(
            "fingers", fingers, f"{template.n_contacts} finger names, one per template contact"
        )
    Q = np.atleast_2d(np.asarray(qs, dtype=float))
    out = []
    for q in Q:
        kin = contact_kinematics(hand, q, obj, fingers, base_pose=base_pose)
        contacts = [
            _moved(c, kc, obj) for c, kc in zip(template.contacts, kin.contacts, strict=True)
        ]
        offset = (
            gravity_torques(hand, kin.q, base_pose, template.gravity)
            if weight
            else template.joint_torque_offset
        )
        out.append(dataclasses.replace(template, contacts=contacts, joint_torque_offset=offset))
    return out


def _moved(c: Contact, kc: Any, obj: Any) -> Contact:
    """The template contact ``c`` at the kinematics' contact ``kc``.

    A fingertip on a curved object (``object_curvature`` set) takes the curvature at the new
    point; otherwise the template's model is kept as it is.
    """
    fields: dict[str, Any] = {
        "name": kc.finger,
        "model": c.wrench_model,
        "point_world": kc.point_world,
        "frame_world": kc.frame_world,
        "jacobian": kc.jacobian,
    }
    tip = c.fingertip
    if tip is not None and getattr(tip, "object_curvature", None) is not None:
        k = object_curvature_at(obj, tip.shape, kc.point_world, kc.frame_world)
        fields["fingertip"] = dataclasses.replace(tip, object_curvature=k)
        fields["model"] = c.wrench_model.name
    return dataclasses.replace(c, **fields)
