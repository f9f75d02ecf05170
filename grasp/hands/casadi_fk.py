"""Symbolic forward kinematics of a Pinocchio model as a ``casadi.Function``.

pin 4.1 from pip has no ``pinocchio.casadi`` module, so the kinematics is composed here from
the model's own data: for the chain from the root to a frame's parent joint,
``oMi = oMparent · jointPlacement · M_joint(q)``, then ``oMf = oMi · frame.placement``.
Supported joints (all the registry's hands use only these): revolute about x, y, z or an
unaligned axis, prismatic along x, y, z or an unaligned axis. Fixed URDF joints are frames
in Pinocchio and need nothing. The result matches ``pin.framesForwardKinematics`` to
rounding (tests check 1e-10).
"""

from __future__ import annotations

from collections.abc import Iterable

import casadi as ca
import numpy as np
import pinocchio as pin

from grasp.errors import UnknownNameError, ValidationError

_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}


def _joint_kind(jmodel) -> tuple[str, np.ndarray]:
    """``("revolute" | "prismatic", axis)`` of a 1-DoF joint, or raise."""
    short = jmodel.shortname()
    concrete = jmodel.extract() if hasattr(jmodel, "extract") else jmodel
    if short in ("JointModelRX", "JointModelRY", "JointModelRZ"):
        return "revolute", np.array(_AXES[short[-1]])
    if short in ("JointModelPX", "JointModelPY", "JointModelPZ"):
        return "prismatic", np.array(_AXES[short[-1]])
    if short == "JointModelRevoluteUnaligned":
        return "revolute", np.asarray(concrete.axis, dtype=float).reshape(3)
    if short == "JointModelPrismaticUnaligned":
        return "prismatic", np.asarray(concrete.axis, dtype=float).reshape(3)
    raise ValidationError(
        "joint type", short, "revolute (RX/RY/RZ/unaligned) or prismatic (PX/PY/PZ/unaligned)"
    )


def _rotation(axis: np.ndarray, angle) -> ca.SX:
    """Rotation about the (numeric) ``axis`` by a symbolic ``angle`` [rad] (Rodrigues).

    ``exp([a]× θ) = I + sin θ [a]× + (1 − cos θ) [a]×²``, ``[a]×`` Pinocchio's ``pin.skew``.
    Written here because the angle is a CasADi symbol: this Pinocchio build has no CasADi
    bindings (``pinocchio.casadi``), so ``pin.exp3`` / ``pin.rpy.rpyToMatrix`` take numbers
    only; tests/hands/test_arch_frames.py checks it against both.
    """
    a = np.asarray(axis, dtype=float).reshape(3)
    K = ca.SX(pin.skew(a / np.linalg.norm(a)))
    return ca.SX.eye(3) + ca.sin(angle) * K + (1.0 - ca.cos(angle)) * (K @ K)


def joint_chain(model: pin.Model, joint_id: int) -> list[int]:
    """Joint indices from the root (excluded) to ``joint_id`` (included)."""
    chain = []
    j = int(joint_id)
    while j > 0:
        chain.append(j)
        j = int(model.parents[j])
    return chain[::-1]


def _placements(model: pin.Model, q: ca.SX, joint_id: int) -> tuple[ca.SX, ca.SX]:
    R = ca.SX.eye(3)
    p = ca.SX.zeros(3)
    for j in joint_chain(model, joint_id):
        jm = model.joints[j]
        if jm.nq != 1 or jm.nv != 1:
            raise ValidationError("joint nq", jm.nq, "1-DoF joints")
        kind, axis = _joint_kind(jm)
        M = model.jointPlacements[j]
        # oMi = oMparent * placement * M_joint(q)
        p = p + R @ ca.SX(M.translation)
        R = R @ ca.SX(M.rotation)
        qi = q[jm.idx_q]
        if kind == "revolute":
            R = R @ _rotation(axis, qi)
        else:
            p = p + R @ (ca.SX(axis / np.linalg.norm(axis)) * qi)
    return R, p


def frame_fk(model: pin.Model, frame: str | int, name: str | None = None) -> ca.Function:
    """``f(q) -> (p, R)``: the world position (3) [m] and rotation (3×3) of ``frame``.

    Args:
        model: A Pinocchio model with 1-DoF revolute/prismatic joints.
        frame: Frame name or index.
        name: Name of the CasADi function (default ``"fk_<frame>"``).
    """
    if isinstance(frame, str):
        if not model.existFrame(frame):
            raise UnknownNameError("frame", frame, [f.name for f in model.frames])
        fid = model.getFrameId(frame)
    else:
        fid = int(frame)
        if not 0 <= fid < model.nframes:
            raise ValidationError("frame", frame, f"a frame index in [0, {model.nframes})")
    fr = model.frames[fid]
    q = ca.SX.sym("q", model.nq)
    R, p = _placements(model, q, fr.parentJoint)
    M = fr.placement
    p_f = p + R @ ca.SX(M.translation)
    R_f = R @ ca.SX(M.rotation)
    label = name or f"fk_{fr.name}".replace(".", "_")
    return ca.Function(label, [q], [p_f, R_f], ["q"], ["p", "R"])


def frames_fk(model: pin.Model, frames: Iterable[str], name: str = "fk") -> ca.Function:
    """``f(q) -> (P, R_1, …, R_k)``: positions (3×k, one column per frame) and rotations."""
    names = list(frames)
    q = ca.SX.sym("q", model.nq)
    ps, Rs = [], []
    for fname in names:
        p, R = frame_fk(model, fname)(q)
        ps.append(p)
        Rs.append(R)
    outs = [ca.horzcat(*ps), *Rs]
    labels = ["P"] + [f"R_{n}".replace(".", "_") for n in names]
    return ca.Function(name, [q], outs, ["q"], labels)


def point_jacobian(
    model: pin.Model, frame: str | int, point_in_frame: Iterable[float] = (0.0, 0.0, 0.0)
) -> ca.Function:
    """``J(q)``: 3×nq Jacobian of a point fixed in ``frame`` (world axes), by CasADi AD."""
    q = ca.SX.sym("q", model.nq)
    p, R = frame_fk(model, frame)(q)
    x = p + R @ ca.DM(np.asarray(point_in_frame, dtype=float).reshape(3))
    return ca.Function("point_jacobian", [q], [ca.jacobian(x, q)], ["q"], ["J"])
