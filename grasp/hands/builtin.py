"""Hands built in code: small models with closed-form kinematics, for tests and studies.

- ``parallel_gripper``: two prismatic fingers. The left pad's centre sits at
  ``(0, +q_left, L)`` and the right one's at ``(0, −q_right, L)`` in the base frame
  (``L`` = :data:`GRIPPER_FINGER_LENGTH`); each pad faces the other (tip frame ``z`` = pad
  pole, pointing to the gripper's mid-plane ``y = 0``).
- ``planar_three_finger``: three fingers in the base ``xy`` plane, equally spaced (bases at
  radius :data:`PLANAR_BASE_RADIUS`, angles 90°, 210°, 330°), each with two revolute joints
  about ``z`` and links :data:`PLANAR_LINKS`. At ``q = 0`` a finger points at the centre;
  its tip frame's ``z`` runs along the distal link (the pad pole is the fingertip's end).

Their torque limits are nominal design values of these models, not of a product.

Collision geometry (:func:`collision_model`, coal primitives, for
:mod:`grasp.hands.collision`):

- gripper: a palm box (:data:`GRIPPER_PALM_SIZE`, top face at base ``z = 0``) and one blade
  per finger, a box :data:`GRIPPER_BLADE_THICKNESS` thick and :data:`GRIPPER_BLADE_WIDTH`
  wide from ``z = 0`` to ``z = L``. Its inner face is the plane of the pad centre
  (``y = ±q``), so the pad's hemisphere stands out of it by the tip radius;
- planar hand: each link is a capsule of radius :data:`PLANAR_LINK_RADIUS` around its centre
  line (proximal: joint 1 to joint 2; distal: joint 2 to the tip centre).

The fingertips' own geometry is not here: it comes from the mounted tips.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from grasp.errors import UnknownNameError

if TYPE_CHECKING:
    from grasp.hands.description import HandDescription

GRIPPER_FINGER_LENGTH = 0.08
GRIPPER_STROKE = (0.0, 0.07)
GRIPPER_FORCE_LIMIT_N = 20.0

PLANAR_BASE_RADIUS = 0.10
PLANAR_LINKS = (0.05, 0.04)
PLANAR_ANGLES = (math.pi / 2, math.pi / 2 + 2 * math.pi / 3, math.pi / 2 + 4 * math.pi / 3)
PLANAR_JOINT_RANGE = (-math.pi / 2, math.pi / 2)
PLANAR_TORQUE_LIMIT_NM = 1.0

GRIPPER_PALM_SIZE = (0.03, 0.2, 0.02)
GRIPPER_BLADE_THICKNESS = 0.01
GRIPPER_BLADE_WIDTH = 0.02
PLANAR_LINK_RADIUS = 0.006

_NOMINAL = "nominal design value of this model built in code (grasp.hands.builtin), not a product"


def _link_inertia(mass: float, length: float) -> pin.Inertia:
    # A slender rod along the joint frame's x, centred on its middle.
    com = np.array([0.5 * length, 0.0, 0.0])
    i_t = mass * length * length / 12.0
    return pin.Inertia(mass, com, np.diag([1e-7, i_t, i_t]))


def _add_joint(model, parent, jmodel, placement, name, effort, lower, upper) -> int:
    return model.addJoint(
        parent,
        jmodel,
        placement,
        name,
        np.array([effort]),
        np.array([10.0]),
        np.array([lower]),
        np.array([upper]),
    )


def _add_frame(model: pin.Model, name: str, joint: int, placement: pin.SE3) -> int:
    parent_frame = model.getFrameId(model.names[joint])
    return model.addFrame(pin.Frame(name, joint, parent_frame, placement, pin.FrameType.OP_FRAME))


def parallel_gripper() -> pin.Model:
    """The two-finger parallel gripper (prismatic joints along ±y)."""
    model = pin.Model()
    model.name = "parallel_gripper"
    lo, hi = GRIPPER_STROKE
    # The pad pole (tip z) points at the mid-plane: −y for the left pad, +y for the right.
    for side, axis, rx in (("left", 1.0, math.pi / 2), ("right", -1.0, -math.pi / 2)):
        jmodel = pin.JointModelPrismaticUnaligned(np.array([0.0, axis, 0.0]))
        jid = _add_joint(
            model,
            0,
            jmodel,
            pin.SE3.Identity(),
            f"{side}_finger_joint",
            GRIPPER_FORCE_LIMIT_N,
            lo,
            hi,
        )
        model.appendBodyToJoint(
            jid, pin.Inertia(0.02, np.array([0, 0, 0.04]), np.eye(3) * 1e-5), pin.SE3.Identity()
        )
        model.addJointFrame(jid, 0)
        tip = pin.SE3(pin.utils.rotate("x", rx), np.array([0.0, 0.0, GRIPPER_FINGER_LENGTH]))
        _add_frame(model, f"{side}_tip", jid, tip)
    return model


def planar_three_finger() -> pin.Model:
    """The planar three-finger hand (3 fingers × 2 revolute joints about z)."""
    model = pin.Model()
    model.name = "planar_three_finger"
    l1, l2 = PLANAR_LINKS
    lo, hi = PLANAR_JOINT_RANGE
    for k, phi in enumerate(PLANAR_ANGLES, start=1):
        base = np.array([math.cos(phi), math.sin(phi), 0.0]) * PLANAR_BASE_RADIUS
        # Local x points from the finger's base to the palm centre.
        j1 = _add_joint(
            model,
            0,
            pin.JointModelRZ(),
            pin.SE3(pin.utils.rotate("z", phi + math.pi), base),
            f"f{k}_joint_1",
            PLANAR_TORQUE_LIMIT_NM,
            lo,
            hi,
        )
        model.appendBodyToJoint(j1, _link_inertia(0.03, l1), pin.SE3.Identity())
        model.addJointFrame(j1, 0)
        j2 = _add_joint(
            model,
            j1,
            pin.JointModelRZ(),
            pin.SE3(np.eye(3), np.array([l1, 0.0, 0.0])),
            f"f{k}_joint_2",
            PLANAR_TORQUE_LIMIT_NM,
            lo,
            hi,
        )
        model.appendBodyToJoint(j2, _link_inertia(0.02, l2), pin.SE3.Identity())
        model.addJointFrame(j2, 0)
        # Tip frame: z along the distal link (Ry(90°) sends z to x).
        _add_frame(
            model,
            f"f{k}_tip",
            j2,
            pin.SE3(pin.utils.rotate("y", math.pi / 2), np.array([l2, 0, 0])),
        )
    return model


def _geometry(name: str, joint: int, frame: int, placement: pin.SE3, shape) -> pin.GeometryObject:
    return pin.GeometryObject(name, joint, frame, placement, shape)


def collision_model(name: str, model: pin.Model) -> pin.GeometryModel:
    """Collision geometry (coal primitives) of the hand ``name`` built on ``model``."""
    import coal

    geom = pin.GeometryModel()
    if name == "parallel_gripper":
        lx, ly, lz = GRIPPER_PALM_SIZE
        palm = pin.SE3(np.eye(3), np.array([0.0, 0.0, -0.5 * lz]))
        geom.addGeometryObject(_geometry("palm_0", 0, 0, palm, coal.Box(lx, ly, lz)))
        t, w, L = GRIPPER_BLADE_THICKNESS, GRIPPER_BLADE_WIDTH, GRIPPER_FINGER_LENGTH
        for side, sign in (("left", 1.0), ("right", -1.0)):
            jid = model.getJointId(f"{side}_finger_joint")
            fid = model.getFrameId(f"{side}_finger_joint")
            centre = pin.SE3(np.eye(3), np.array([0.0, sign * 0.5 * t, 0.5 * L]))
            geom.addGeometryObject(
                _geometry(f"{side}_blade_0", jid, fid, centre, coal.Box(w, t, L))
            )
        return geom
    if name == "planar_three_finger":
        along_x = pin.utils.rotate("y", math.pi / 2)  # a capsule's axis is its z
        for k in (1, 2, 3):
            for j, length in zip((1, 2), PLANAR_LINKS, strict=True):
                joint = f"f{k}_joint_{j}"
                jid, fid = model.getJointId(joint), model.getFrameId(joint)
                centre = pin.SE3(along_x, np.array([0.5 * length, 0.0, 0.0]))
                shape = coal.Capsule(PLANAR_LINK_RADIUS, length)
                geom.addGeometryObject(_geometry(f"f{k}_link_{j}_0", jid, fid, centre, shape))
        return geom
    raise UnknownNameError("built-in hand model", name, BUILDERS)


BUILDERS = {"parallel_gripper": parallel_gripper, "planar_three_finger": planar_three_finger}


def build(name: str) -> pin.Model:
    """Build the model of a hand defined in code."""
    if name not in BUILDERS:
        raise UnknownNameError("built-in hand model", name, BUILDERS)
    return BUILDERS[name]()


def descriptions() -> tuple[HandDescription, ...]:
    """The registry records of the hands built in code."""
    from grasp.hands.description import HandDescription, TipDefault

    gripper = HandDescription(
        name="parallel_gripper",
        source="builtin:parallel_gripper",
        fingers={"left": "left_tip", "right": "right_tip"},
        finger_joints={"left": ("left_finger_joint",), "right": ("right_finger_joint",)},
        joint_names=("left_finger_joint", "right_finger_joint"),
        torque_limit_nm=(GRIPPER_FORCE_LIMIT_N, GRIPPER_FORCE_LIMIT_N),
        torque_limit_source=f"{_NOMINAL}; prismatic joints: limits are forces in N",
        tip=TipDefault(
            "hemisphere", 0.0076, None, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)
        ),
        preshape=(0.06, 0.06),
        palm_point=(0.0, 0.0, GRIPPER_FINGER_LENGTH),
        palm_normal=(0.0, 0.0, 1.0),
        hold_point=(0.0, 0.0, GRIPPER_FINGER_LENGTH),
        opposing=None,
        licence="BSD-3-Clause (this library)",
        readme="hands/parallel_gripper/README.md",
    )
    planar = HandDescription(
        name="planar_three_finger",
        source="builtin:planar_three_finger",
        fingers={f"f{k}": f"f{k}_tip" for k in (1, 2, 3)},
        finger_joints={f"f{k}": (f"f{k}_joint_1", f"f{k}_joint_2") for k in (1, 2, 3)},
        joint_names=tuple(f"f{k}_joint_{j}" for k in (1, 2, 3) for j in (1, 2)),
        torque_limit_nm=(PLANAR_TORQUE_LIMIT_NM,) * 6,
        torque_limit_source=_NOMINAL,
        tip=TipDefault("hemisphere", 0.01, None, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
        preshape=(0.5, -0.8) * 3,
        palm_point=(0.0, 0.0, 0.0),
        palm_normal=(0.0, 0.0, 1.0),
        hold_point=(0.0, 0.0, 0.0),
        opposing=None,
        licence="BSD-3-Clause (this library)",
        readme="hands/planar_three_finger/README.md",
    )
    return (gripper, planar)
