"""A solved hand grasp in MuJoCo: the hand's kinematic tree, feed-forward torques, weak PD.

The hand is compiled from the same Pinocchio model the solver used (example-robot-data's
description, :func:`grasp.hands.hand.load_hand`): one MuJoCo body per joint, at the joint's
placement in its parent, with the link's mass, centre of mass and inertia, a hinge about the
joint's axis and a motor. The mounted fingertip of each finger in contact is a sphere of the
fingertip's radius at its tip centre; it is the only geometry that touches the object
(explicit contact pairs, as for pinches: :mod:`grasp.sim.scene`). MuJoCo's gravity is off, as
in the solve without finger gravity.

Control of each joint: the feed-forward torque ``S τ``, ``τ = Σ_i J_iᵀ λ_i^world`` of the
solved load case (theory §6), plus a weak PD about the solved ``q`` that keeps the fingers
in their posture where the contacts leave them free (gains :data:`PD_GAINS`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from grasp.errors import ValidationError
from grasp.sim.mesh_assets import object_geom_names
from grasp.sim.scene import (
    SimOptions,
    _object_body,
    _quat,
    _v,
    mjcf,
    torsion_coefficient,
)

#: Proportional [N·m/rad] and derivative [N·m·s/rad] gains of the weak PD about the solved q.
PD_GAINS = (0.2, 0.005)

#: Smallest link mass [kg] and principal inertia [kg·m²] given to a massless link.
MIN_LINK_MASS = 1e-4
MIN_LINK_INERTIA = 1e-8

#: Joint damping [N·m·s/rad] and armature [kg·m²] of the simulated hinges (numerical
#: stability of the light finger links at a 1 ms step).
JOINT_DAMPING = 0.01
JOINT_ARMATURE = 1e-4


def _axis(joint: Any) -> np.ndarray:
    kind = joint.shortname()
    if kind.endswith("RX"):
        return np.array([1.0, 0.0, 0.0])
    if kind.endswith("RY"):
        return np.array([0.0, 1.0, 0.0])
    if kind.endswith("RZ"):
        return np.array([0.0, 0.0, 1.0])
    if "RevoluteUnaligned" in kind:
        return np.asarray(joint.extract().axis, dtype=float).reshape(3)
    raise ValidationError("hand joint", kind, "revolute joints (RX, RY, RZ or unaligned)")


def mounted_hand_of(problem: Any) -> Any:
    """The solver's hand: the registry hand with each contact's fingertip on its finger."""
    from grasp.hands.hand import load_hand, mount

    hand = load_hand(problem.hand["name"])
    for c in problem.contacts:
        if c.fingertip is not None:
            hand = mount(hand, c.name, c.fingertip)
    return hand


def _inertial(inertia: Any) -> str:
    mass = max(float(inertia.mass), MIN_LINK_MASS)
    inr = np.asarray(inertia.inertia, dtype=float)
    w, _ = np.linalg.eigh(inr)
    if float(inertia.mass) < MIN_LINK_MASS or np.min(w) < MIN_LINK_INERTIA:
        inr = inr + MIN_LINK_INERTIA * np.eye(3)
    full = [inr[0, 0], inr[1, 1], inr[2, 2], inr[0, 1], inr[0, 2], inr[1, 2]]
    return f'<inertial pos="{_v(inertia.lever)}" mass="{mass:.10g}" fullinertia="{_v(full)}"/>'


def build_hand_scene(
    obj: Any, solution: Any, *, case: int = 0, scale: float = 1.0, options: SimOptions
) -> str:
    """The MJCF of a solved hand grasp (module docstring) for load case ``case``."""
    import pinocchio as pin

    problem = solution.problem
    info = problem.hand
    hand = mounted_hand_of(problem)
    model = hand.model
    tips: dict[int, list[str]] = {}
    pairs = []
    W = solution.wrenches_local[case]
    for i, c in enumerate(problem.contacts):
        tip = hand.tip(c.name)
        frame = model.frames[tip.frame_id]
        centre = frame.placement.act(np.asarray(tip.offset, dtype=float))
        tips.setdefault(int(frame.parentJoint), []).append(
            f'<geom name="tip{i}" type="sphere" size="{tip.radius:.10g}" pos="{_v(centre)}" '
            'mass="0"/>'
        )
        mt = torsion_coefficient(c, float(W[i, 2]))
        mu = c.friction
        friction = f"{mu:.10g} {mu:.10g} {0.0 if mt is None else mt:.10g} 0 0"
        pairs.extend(
            f'<pair geom1="{g}" geom2="tip{i}" condim="{3 if mt is None else 4}" '
            f'friction="{friction}" solref="{_v(options.solref)}"/>'
            for g in object_geom_names(obj)
        )
    children: dict[int, list[int]] = {}
    for j in range(1, model.njoints):
        children.setdefault(int(model.parents[j]), []).append(j)

    def body(j: int) -> str:
        M = model.jointPlacements[j]
        inner = "".join(body(k) for k in children.get(j, []))
        pose = f'pos="{_v(M.translation)}" quat="{_v(_quat(M.rotation))}"'
        return (
            f'<body name="{model.names[j]}" {pose}>'
            f'<joint name="{model.names[j]}" type="hinge" axis="{_v(_axis(model.joints[j]))}" '
            f'damping="{JOINT_DAMPING}" armature="{JOINT_ARMATURE}"/>'
            f"{_inertial(model.inertias[j])}{''.join(tips.get(j, []))}{inner}</body>"
        )

    base_R = pin.rpy.rpyToMatrix(np.asarray(info["base_rpy"], dtype=float))
    root = "".join(body(j) for j in children.get(0, []))
    hand_body = (
        f'<body name="hand" pos="{_v(info["base_position"])}" quat="{_v(_quat(base_R))}">'
        f"{''.join(tips.get(0, []))}{root}</body>"
    )
    motors = [
        f'<motor name="{model.names[j]}" joint="{model.names[j]}" gear="1"/>'
        for j in range(1, model.njoints)
    ]
    return mjcf(problem, options, _object_body(obj, problem, options) + hand_body, pairs, motors)


def hand_controller(problem: Any, solution: Any, case: int, scale: float, model: Any):
    """Feed-forward ``S τ`` plus the weak PD about the solved q; also sets the initial q."""
    import mujoco

    hand = mounted_hand_of(problem)
    names = [hand.model.names[j] for j in range(1, hand.model.njoints)]
    q_star = np.asarray(problem.hand["q"], dtype=float)
    tau = scale * np.asarray(problem.joint_torques(solution.wrenches_local[case]), dtype=float)
    # pinocchio's q index of each joint, MuJoCo's qpos/dof/actuator index of the same name
    pin_q = [hand.model.joints[j].idx_q for j in range(1, hand.model.njoints)]
    jid = [model.joint(n).id for n in names]
    qadr = np.array([model.jnt_qposadr[j] for j in jid])
    vadr = np.array([model.jnt_dofadr[j] for j in jid])
    act = np.array([model.actuator(n).id for n in names])
    target = q_star[pin_q]
    ff = np.zeros(len(names))
    for k, j in enumerate(range(1, hand.model.njoints)):
        ff[k] = tau[hand.model.joints[j].idx_v]
    kp, kd = PD_GAINS
    started = {"done": False}

    def control(data: Any, grow: float) -> None:
        if not started["done"]:
            data.qpos[qadr] = target
            mujoco.mj_forward(model, data)
            started["done"] = True
        data.ctrl[act] = grow * ff + kp * (target - data.qpos[qadr]) - kd * data.qvel[vadr]

    return control
