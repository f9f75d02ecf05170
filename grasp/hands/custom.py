"""Bring your own hand: a registry record for any URDF, and cutting a hand out of a robot.

:func:`describe_urdf` reads a URDF (with ``package_dirs`` for its meshes), checks the tip
frames and joints, and returns a :class:`~grasp.hands.registry.HandDescription` that works
everywhere a built-in hand does (placement, kinematics, collisions, views, design). Errors
name the missing frame, the frames and joints found, and the file.

:func:`subtree` cuts the part of a model below one frame (a gripper at the end of an arm)
into a fixed-base model whose base frame is that frame; the hand's joints keep their names,
limits and inertias, and geometry below the frame keeps its placement relative to it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from grasp.errors import ValidationError
from grasp.hands.description import HandDescription, TipDefault, read_urdf


def frame_id(model: pin.Model, name: str, key: str, path: str = "the model") -> int:
    """The index of frame ``name``: the link (BODY frame) when a joint has the same name.

    Pinocchio's ``getFrameId(name)`` raises a bare ``ValueError`` ("Several frames match
    the filter") when a fixed joint and its child link share a name (the Z1 arm's
    ``gripperStator``); the link is what a hand's root or tip means.

    Raises:
        ValidationError: no frame has that name (the message lists the links), or several
            frames of the same kind do (the message names their kinds).
    """
    found = [i for i, f in enumerate(model.frames) if f.name == name]
    if not found:
        links = [f.name for f in model.frames[1:] if f.type == pin.FrameType.BODY]
        raise ValidationError(
            key, name, f"a frame of {path}", detail=f"links found: {', '.join(links)}"
        )
    if len(found) == 1:
        return found[0]
    bodies = [i for i in found if model.frames[i].type == pin.FrameType.BODY]
    if len(bodies) == 1:
        return bodies[0]
    kinds = ", ".join(str(model.frames[i].type).rsplit(".", 1)[-1] for i in found)
    raise ValidationError(
        key,
        name,
        f"a frame name that is unique in {path} (or names one link)",
        detail=f"{len(found)} frames are called {name!r} ({kinds})",
    )


def _frame_chain_root(model: pin.Model, frame_id: int, root_id: int) -> bool:
    """Whether frame ``frame_id`` hangs (through parent frames) below frame ``root_id``."""
    seen = 0
    f = frame_id
    while seen < len(model.frames):
        if f == root_id:
            return True
        parent = int(model.frames[f].parentFrame)
        if parent == f:
            return False
        f = parent
        seen += 1
    return False


def _joint_frame(model: pin.Model, j: int) -> int:
    """The JOINT frame of joint ``j``."""
    return next(
        i
        for i, f in enumerate(model.frames)
        if f.type == pin.FrameType.JOINT and int(f.parentJoint) == j
    )


def subtree(
    model: pin.Model, collision: Any, visual: Any, root: str, path: str = "the model"
) -> tuple[pin.Model, Any, Any]:
    """The hand below frame ``root`` as a fixed-base model (base frame = ``root``).

    Joints whose support passes through ``root``'s parent joint and lie below ``root`` are
    kept, in the same order; the joint directly below gets its placement relative to
    ``root``. Frames and geometry attached to ``root``'s parent joint are kept when they hang
    below ``root`` (their placements re-expressed in it). The arm above is dropped.
    """
    rid = frame_id(model, root, "hand.root", path)
    rf = model.frames[rid]
    j_root = int(rf.parentJoint)
    M_root = pin.SE3(rf.placement)

    # The hand's first joints hang from j_root through a frame below root; the hand is them
    # and every joint below them.
    def first_below(j: int) -> int:
        support = list(model.supports[j])
        return support[support.index(j_root) + 1]

    hand_first = {
        j
        for j in range(1, model.njoints)
        if int(model.parents[j]) == j_root and _frame_chain_root(model, _joint_frame(model, j), rid)
    }
    keep = [
        j
        for j in range(1, model.njoints)
        if j != j_root and j_root in list(model.supports[j]) and first_below(j) in hand_first
    ]
    if not keep:
        raise ValidationError(
            "hand.root", root, f"a frame of {path} with moving joints below it", detail="none found"
        )
    new = pin.Model()
    new.name = f"{model.name}:{root}"
    new_id = {j_root: 0}
    for j in keep:
        parent = int(model.parents[j])
        placement = model.jointPlacements[j]
        if parent == j_root:
            placement = M_root.actInv(placement)
        iq, nq = model.idx_qs[j], model.nqs[j]
        iv, nv = model.idx_vs[j], model.nvs[j]
        jid = new.addJoint(
            new_id[parent],
            model.joints[j],
            placement,
            model.names[j],
            np.array(model.effortLimit[iv : iv + nv]),
            np.array(model.velocityLimit[iv : iv + nv]),
            np.array(model.lowerPositionLimit[iq : iq + nq]),
            np.array(model.upperPositionLimit[iq : iq + nq]),
        )
        new.appendBodyToJoint(jid, model.inertias[j], pin.SE3.Identity())
        new_id[j] = jid
    # Frames: those on kept joints, and those on j_root below root.
    frame_map = {0: 0}
    base = pin.Frame(root, 0, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME)
    frame_map[rid] = new.addFrame(base)
    for fid in range(1, len(model.frames)):
        f = model.frames[fid]
        pj = int(f.parentJoint)
        if fid == rid:
            continue
        if pj in new_id and pj != j_root:
            placement = pin.SE3(f.placement)
        elif pj == j_root and _frame_chain_root(model, fid, rid):
            placement = M_root.actInv(f.placement)
        else:
            continue
        parent_frame = frame_map.get(int(f.parentFrame), 0)
        frame_map[fid] = new.addFrame(
            pin.Frame(f.name, new_id[pj], parent_frame, placement, f.type), False
        )

    def cut(geom: Any) -> Any:
        if geom is None:
            return None
        out = pin.GeometryModel()
        for g in geom.geometryObjects:
            pj = int(g.parentJoint)
            if pj in new_id and pj != j_root:
                placement = pin.SE3(g.placement)
            elif pj == j_root and _frame_chain_root(model, int(g.parentFrame), rid):
                placement = M_root.actInv(g.placement)
            else:
                continue
            h = pin.GeometryObject(g)
            h.parentJoint = new_id[pj]
            h.parentFrame = frame_map.get(int(g.parentFrame), 0)
            h.placement = placement
            out.addGeometryObject(h)
        return out

    return new, cut(collision), cut(visual)


def _limits(
    torque_limit: float | Mapping[str, float] | Sequence[float] | None,
    model: pin.Model,
    joints: tuple[str, ...],
    path: str,
) -> tuple[tuple[float, ...], str]:
    n = len(joints)
    if torque_limit is None:
        effort = [float(model.effortLimit[model.idx_vs[model.getJointId(j)]]) for j in joints]
        bad = [j for j, e in zip(joints, effort, strict=True) if not (np.isfinite(e) and e > 0)]
        if bad:
            raise ValidationError(
                "hand.torque_limit",
                None,
                "a limit for every joint (the URDF gives no effort limit for "
                f"{', '.join(bad)} in {path})",
            )
        return tuple(effort), f"the URDF's effort limits ({path})"
    if isinstance(torque_limit, Mapping):
        unknown = [k for k in torque_limit if k not in joints]
        if unknown:
            raise ValidationError(
                "hand.torque_limit",
                unknown,
                "joint names of the hand",
                detail=f"joints found in {path}: {', '.join(joints)}",
            )
        missing = [j for j in joints if j not in torque_limit]
        if missing:
            raise ValidationError(
                "hand.torque_limit",
                sorted(torque_limit),
                "a limit for every joint",
                detail=f"missing: {', '.join(missing)}",
            )
        values = [torque_limit[j] for j in joints]
    elif isinstance(torque_limit, int | float):
        values = [torque_limit] * n
    else:
        values = list(torque_limit)
        if len(values) != n:
            raise ValidationError(
                "hand.torque_limit", len(values), f"{n} limits, one per joint ({', '.join(joints)})"
            )
    out = []
    for j, v in zip(joints, values, strict=True):
        try:
            x = float(v)
        except (TypeError, ValueError):
            raise ValidationError(f"hand.torque_limit[{j!r}]", v, "a number > 0") from None
        if not (np.isfinite(x) and x > 0):
            raise ValidationError(f"hand.torque_limit[{j!r}]", v, "a number > 0")
        out.append(x)
    return tuple(out), "given by the user"


def describe_urdf(
    urdf: str | Path,
    tips: Mapping[str, str],
    *,
    name: str | None = None,
    torque_limit: float | Mapping[str, float] | Sequence[float] | None = None,
    package_dirs: Sequence[str | Path] = (),
    root: str | None = None,
    tip: TipDefault | None = None,
    preshape: Sequence[float] | None = None,
    palm_point: Sequence[float] = (0.0, 0.0, 0.0),
    palm_normal: Sequence[float] = (0.0, 0.0, 1.0),
    hold_point: Sequence[float] | None = None,
    opposing: str | None = None,
    licence: str = "",
    readme: str = "",
    replaces_tips: Sequence[str] = (),
    finger_tips: Mapping[str, TipDefault] | None = None,
    mimic: Sequence[tuple[str, str, float, float]] | None = None,
    excluded_pairs: Sequence[tuple[str, str]] = (),
) -> HandDescription:
    """The registry record of a hand in a URDF file (register it with ``register_hand``).

    Args:
        urdf: The URDF file (absolute, or relative to the working directory).
        tips: Finger name → the frame (link) of its fingertip, e.g. ``{"thumb": "th_tip"}``.
        name: Registry name (default: the file's stem).
        torque_limit: One limit for every joint, a table joint → limit, or a sequence in
            Pinocchio order [N·m; N for prismatic joints]. None: the URDF's ``effort``
            attributes (often simulation bounds, not the hardware: check them).
        package_dirs: Folders to resolve ``package://`` URIs in.
        root: Frame whose subtree is the hand (a gripper at the end of an arm), or None.
        tip: Default fingertip geometry in each tip frame (a 10 mm hemisphere whose pad
            faces the tip frame's +z unless given).
        preshape: Starting configuration for placement (default: the middle of each joint's
            range).
        palm_point: As in :class:`~grasp.hands.registry.HandDescription`.
        palm_normal: As in :class:`~grasp.hands.registry.HandDescription`.
        hold_point: As in :class:`~grasp.hands.registry.HandDescription`.
        opposing: As in :class:`~grasp.hands.registry.HandDescription`.
        licence: As in :class:`~grasp.hands.registry.HandDescription`.
        readme: As in :class:`~grasp.hands.registry.HandDescription`.
        replaces_tips: Links whose collision geometry the mounted tips replace.
        finger_tips: Finger name → its own default tip (overrides ``tip`` for it).
        mimic: Joint couplings ``(joint, mimicked, multiplier, offset)``; None: the URDF's
            ``<mimic>`` elements between joints of the hand (:func:`urdf_mimic`).
        excluded_pairs: Pairs of links whose collisions with each other are not checked
            (SRDF ``disable_collisions``).

    Raises:
        ValidationError: the file is missing or unreadable, a tip frame is not in the model
            (the message lists the frames and joints found and names the file), a joint has
            no limit, or a limit is not a number > 0.
    """
    path = Path(urdf).expanduser()
    if not path.is_file():
        raise ValidationError("hand.urdf", str(urdf), "an existing URDF file")
    dirs = tuple(str(Path(d).expanduser().resolve()) for d in package_dirs)
    model, collision, visual = read_urdf(path, dirs)
    if root is not None:
        model, collision, visual = subtree(model, collision, visual, root, str(path))
    joints = tuple(model.names[1:])
    if not isinstance(tips, Mapping) or not tips:
        raise ValidationError("hand.tips", tips, "a table finger name -> tip frame name")
    tip_ids = {}
    for finger, frame in tips.items():
        if not isinstance(frame, str) or not model.existFrame(frame):
            frames = [f.name for f in model.frames[1:] if f.type == pin.FrameType.BODY]
            raise ValidationError(
                f"hand.tips.{finger}",
                frame,
                f"a frame of {path}",
                detail=f"links found: {', '.join(frames)}; joints found: {', '.join(joints)}",
            )
        tip_ids[finger] = frame_id(model, frame, f"hand.tips.{finger}", str(path))
    if any(model.nqs[j] != model.nvs[j] or model.nqs[j] != 1 for j in range(1, model.njoints)):
        raise ValidationError(
            "hand.urdf", str(path), "a hand of revolute and prismatic joints (nq = nv = 1 each)"
        )
    finger_joints = {}
    for finger in tips:
        j = int(model.frames[tip_ids[finger]].parentJoint)
        chain = [model.names[k] for k in list(model.supports[j])[1:]]
        finger_joints[finger] = tuple(chain)
    if mimic is None:
        mimic = [m for m in urdf_mimic(path) if m[0] in joints and m[1] in joints]
    limits, source = _limits(torque_limit, model, joints, str(path))
    lo, hi = np.array(model.lowerPositionLimit), np.array(model.upperPositionLimit)
    if preshape is None:
        mid = np.where(np.isfinite(lo) & np.isfinite(hi), 0.5 * (lo + hi), 0.0)
        pre = tuple(float(x) for x in mid)
    else:
        pre = tuple(float(x) for x in preshape)
    return HandDescription(
        name=name or path.stem,
        source=f"urdf:{path.resolve()}",
        fingers=dict(tips),
        finger_joints=finger_joints,
        joint_names=joints,
        torque_limit_nm=limits,
        torque_limit_source=source,
        tip=tip or TipDefault("hemisphere", 0.01, None, (0, 0, 0), (0, 1, 0), (0, 0, 1)),
        preshape=pre,
        palm_point=tuple(palm_point),
        palm_normal=tuple(palm_normal),
        hold_point=None if hold_point is None else tuple(hold_point),
        opposing=opposing,
        licence=licence,
        readme=readme,
        package_dirs=dirs,
        root=root,
        replaces_tips=tuple(replaces_tips),
        finger_tips=dict(finger_tips or {}),
        mimic=tuple(tuple(m) for m in mimic),
        excluded_pairs=tuple(tuple(p) for p in excluded_pairs),
    )


def urdf_mimic(urdf: str | Path) -> list[tuple[str, str, float, float]]:
    """The ``<mimic>`` couplings of a URDF: ``(joint, mimicked joint, multiplier, offset)``.

    ``q_joint = multiplier · q_mimicked + offset`` (URDF defaults: multiplier 1, offset 0).
    Couplings naming a joint the file does not have are returned too: the caller checks.
    """
    from xml.etree import ElementTree

    out = []
    for joint in ElementTree.parse(str(urdf)).getroot().iter("joint"):
        m = joint.find("mimic")
        if m is None or joint.get("name") is None:
            continue
        out.append(
            (
                str(joint.get("name")),
                str(m.get("joint")),
                float(m.get("multiplier", 1.0)),
                float(m.get("offset", 0.0)),
            )
        )
    return out
