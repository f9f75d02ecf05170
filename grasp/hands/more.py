"""Real hands assembled from example-robot-data models: the Franka hand and TriFinger.

- ``panda_hand``: the Franka Emika hand, cut out of ``panda_description``'s ``panda.urdf``
  below the ``panda_hand`` frame (:func:`grasp.hands.custom.subtree`): two prismatic finger
  joints (0-40 mm each, along ±y of the hand), the second coupled to the first as in the
  URDF (``<mimic>``, ``q2 = q1``: one motor drives both), whose limit bounds the pair's
  ``τ1 + τ2`` by 2 × :data:`PANDA_FORCE_LIMIT_N` (70 N per finger). Each finger carries a
  pad frame (``panda_leftfinger_pad``, ``panda_rightfinger_pad``) at the middle of its
  rubber pad's inner face, ``z`` pointing at the other finger; the mounted fingertip's
  centre is on that face (the soft dome stands out of the flat pad by its radius).
- ``trifinger``: three ``finger_edu_description`` fingers (3 revolute joints each, 9 in all)
  hanging from above, 120° apart about the vertical axis, as on the TriFinger platform. Joint
  and link names get the finger's angle as suffix (``finger_base_to_upper_joint_120``); the
  fingers are ``f0``, ``f120``, ``f240``. The tips are the lower links' 9.5 mm spheres
  (measured on the URDF's mesh). The lower-link mesh, which carries the tip, is replaced by a
  capsule ending 2 tip radii short of the tip centre (:data:`TRIFINGER_LOWER_CAPSULE`), so a
  tip touching the object is not counted as its link entering it.

Limits (see ``hands/panda_hand/README.md`` and ``hands/trifinger/README.md``): the URDFs'
``effort`` attributes (100 N, 1000 N·m) are simulation bounds and are not used.
"""

from __future__ import annotations

import math
import re
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from grasp.errors import UnknownNameError

if TYPE_CHECKING:
    from grasp.hands.description import HandDescription

#: ``(model, collision model, visual model)``; the geometry models None unless asked.
Models = tuple[pin.Model, Any, Any]

#: Continuous gripping force of the Franka hand per finger [N] (Franka Emika's datasheet).
PANDA_FORCE_LIMIT_N = 70.0
#: Maximum joint torque of a TriFinger (finger_edu) joint [N·m] (Wüthrich et al. 2020).
TRIFINGER_TORQUE_LIMIT_NM = 0.36
#: TriFinger tip sphere radius [m] (the lower link mesh's rounded end).
TRIFINGER_TIP_RADIUS = 0.0095
#: Angles of the three fingers about the vertical axis [deg].
TRIFINGER_ANGLES = (0, 120, 240)
#: Horizontal distance of each finger's base_link origin from the centre [m].
TRIFINGER_RADIUS = 0.12
#: Height of each finger's base_link origin above the base frame [m].
TRIFINGER_HEIGHT = 0.09
#: Lower-link capsule radius [m] (the mesh's largest distance from the link's centre line
#: away from the tip, 13.3-18.8 mm near the joint: 14 mm is its stem).
TRIFINGER_LOWER_CAPSULE = 0.014

_PANDA_URDF = "robots/panda_description/urdf/panda.urdf"
_FINGER_URDF = "robots/finger_edu_description/robots/finger_edu.urdf"
#: Rubber pad of a Panda finger: centre (0, 7.58 mm, 45.25 mm), 15.2 mm thick along y.
_PANDA_PAD = (0.00758, 0.04525, 0.0152)


def _share() -> str:
    from grasp.hands.description import example_robot_data_share

    return str(example_robot_data_share())


def _rot_x(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def panda_hand(with_geometry: bool) -> Models:
    """The Franka hand's model (and collision, visual models), base frame ``panda_hand``."""
    from grasp.hands.custom import subtree

    share = _share()
    path = f"{share}/example-robot-data/{_PANDA_URDF}"
    model, collision, visual = pin.buildModelsFromUrdf(path, package_dirs=[share])
    model, collision, visual = subtree(model, collision, visual, "panda_hand", path)
    y_pad, z_pad, thick = _PANDA_PAD
    face = y_pad - 0.5 * thick  # inner face of the pad, y in the finger frame
    for side, sign in (("left", 1.0), ("right", -1.0)):
        link = model.getFrameId(f"panda_{side}finger")
        frame = model.frames[link]
        # z of the pad frame points at the other finger: -y for the left, +y for the right.
        R = _rot_x(sign * math.pi / 2)
        placement = frame.placement * pin.SE3(R, np.array([0.0, sign * face, z_pad]))
        model.addFrame(
            pin.Frame(
                f"panda_{side}finger_pad",
                frame.parentJoint,
                link,
                placement,
                pin.FrameType.OP_FRAME,
            ),
            False,
        )
    return model, (collision if with_geometry else None), (visual if with_geometry else None)


def _renamed(text: str, suffix: str) -> str:
    """URDF text with every link, joint and material name (and reference) suffixed."""
    return re.sub(r'(?<![\w])(name|link|joint)="([^"]+)"', rf'\1="\2{suffix}"', text)


def trifinger(with_geometry: bool) -> Models:
    """The TriFinger model: three finger_edu fingers 120° apart (and its geometry models)."""
    import coal

    share = _share()
    with open(f"{share}/example-robot-data/{_FINGER_URDF}", encoding="utf-8") as fh:
        text = fh.read()
    model = pin.Model()
    model.name = "trifinger"
    collision, visual = pin.GeometryModel(), pin.GeometryModel()
    for deg in TRIFINGER_ANGLES:
        xml = _renamed(text, f"_{deg}")
        finger = pin.buildModelFromXML(xml)
        fc = pin.buildGeomFromUrdfString(
            finger, xml, pin.GeometryType.COLLISION, package_dirs=[share]
        )
        fv = pin.buildGeomFromUrdfString(finger, xml, pin.GeometryType.VISUAL, package_dirs=[share])
        # The finger's -y (where its links hang) points at the centre.
        Rz = _rot_z(math.radians(deg))
        where = pin.SE3(Rz, Rz @ np.array([0.0, TRIFINGER_RADIUS, TRIFINGER_HEIGHT]))
        merged, collision = pin.appendModel(model, finger, collision, fc, 0, where)
        _, visual = pin.appendModel(model, finger, visual, fv, 0, where)
        model = merged
    out = pin.GeometryModel()
    for g in collision.geometryObjects:
        if "lower_link" in g.name:
            continue
        out.addGeometryObject(g)
    for deg in TRIFINGER_ANGLES:
        jid = model.getJointId(f"finger_middle_to_lower_joint_{deg}")
        tip = model.frames[model.getFrameId(f"finger_tip_link_{deg}")].placement
        end = tip.translation
        length = float(np.linalg.norm(end)) - 2.0 * TRIFINGER_TIP_RADIUS
        axis = end / np.linalg.norm(end)
        # the capsule's z (its axis) turned onto the link: the smallest such rotation
        R = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), axis).matrix()
        centre = pin.SE3(R, 0.5 * length * axis)
        fid = model.getFrameId(f"finger_lower_link_{deg}")
        out.addGeometryObject(
            pin.GeometryObject(
                f"finger_lower_link_{deg}_0",
                jid,
                fid,
                centre,
                coal.Capsule(TRIFINGER_LOWER_CAPSULE, length),
            )
        )
    return model, (out if with_geometry else None), (visual if with_geometry else None)


BUILDERS = {"panda_hand": panda_hand, "trifinger": trifinger}
#: The example-robot-data URDFs each hand is made from.
SOURCES = {"panda_hand": (_PANDA_URDF,), "trifinger": (_FINGER_URDF,)}


def build(name: str, with_geometry: bool) -> Models:
    """``(model, collision, visual)`` of a hand of this module (geometry None unless asked)."""
    if name not in BUILDERS:
        raise UnknownNameError("built-in hand model", name, BUILDERS)
    return BUILDERS[name](with_geometry)


def descriptions() -> tuple[HandDescription, ...]:
    """The registry records of the Franka hand and TriFinger."""
    from grasp.hands.description import HandDescription, TipDefault

    panda = HandDescription(
        name="panda_hand",
        source="builtin:panda_hand",
        fingers={"left": "panda_leftfinger_pad", "right": "panda_rightfinger_pad"},
        finger_joints={"left": ("panda_finger_joint1",), "right": ("panda_finger_joint2",)},
        joint_names=("panda_finger_joint1", "panda_finger_joint2"),
        # one motor drives both fingers (URDF <mimic>: q2 = q1); its limit bounds the sum
        # tau1 + tau2 of the coupled pair (virtual work), 70 N per finger
        torque_limit_nm=(2 * PANDA_FORCE_LIMIT_N, 2 * PANDA_FORCE_LIMIT_N),
        torque_limit_source=(
            "Franka Emika, Franka hand datasheet: continuous grasping force 70 N "
            "(140 N peak); prismatic joints: limits are forces in N; one motor for both "
            "fingers: the limit is on the sum of the coupled pair, 2 x 70 N. "
            "See hands/panda_hand/README.md for the state of this citation."
        ),
        mimic=(("panda_finger_joint2", "panda_finger_joint1", 1.0, 0.0),),
        tip=TipDefault(
            "hemisphere", 0.0076, None, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)
        ),
        preshape=(0.035, 0.035),
        palm_point=(0.0, 0.0, 0.0584 + _PANDA_PAD[1]),
        palm_normal=(0.0, 0.0, 1.0),
        hold_point=(0.0, 0.0, 0.0584 + _PANDA_PAD[1]),
        opposing=None,
        licence="Apache-2.0 (Franka Emika's franka_description, via example-robot-data)",
        readme="hands/panda_hand/README.md",
    )
    tri = HandDescription(
        name="trifinger",
        source="builtin:trifinger",
        fingers={f"f{d}": f"finger_tip_link_{d}" for d in TRIFINGER_ANGLES},
        finger_joints={
            f"f{d}": (
                f"finger_base_to_upper_joint_{d}",
                f"finger_upper_to_middle_joint_{d}",
                f"finger_middle_to_lower_joint_{d}",
            )
            for d in TRIFINGER_ANGLES
        },
        joint_names=tuple(
            f"{j}_{d}"
            for d in TRIFINGER_ANGLES
            for j in (
                "finger_base_to_upper_joint",
                "finger_upper_to_middle_joint",
                "finger_middle_to_lower_joint",
            )
        ),
        torque_limit_nm=(TRIFINGER_TORQUE_LIMIT_NM,) * 9,
        torque_limit_source=(
            "Wüthrich et al., 'TriFinger: An Open-Source Robot for Learning Dexterity', "
            "CoRL 2020: 0.36 N*m per joint. See hands/trifinger/README.md."
        ),
        # The tip sphere is centred on the tip frame; the pad is the half around the
        # direction down the finger (-z) and towards the centre (-y) at q = 0.
        tip=TipDefault(
            "hemisphere",
            TRIFINGER_TIP_RADIUS,
            None,
            (0.0, 0.0, 0.0),
            (1.0, 0.0, 0.0),
            (0.0, -1.0, -1.0),
        ),
        preshape=(0.0, 0.0, 0.0) * 3,
        palm_point=(0.0, 0.0, 0.0),
        palm_normal=(0.0, 0.0, -1.0),
        hold_point=(0.0, 0.0, 0.04),
        opposing=None,
        licence="BSD-3-Clause (ODRI's finger_edu description, via example-robot-data)",
        readme="hands/trifinger/README.md",
        replaces_tips=(),
    )
    return (panda, tri)
