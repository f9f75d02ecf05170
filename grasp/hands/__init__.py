"""Hands: the registry, fingertips on hands, contact kinematics and fingertip placement.

Depends only on :mod:`grasp.contact` and :mod:`grasp.geometry` (never on the grasp problem).
Public modules: :mod:`.registry` (its records in :mod:`.description`), :mod:`.hand`,
:mod:`.kinematics`, :mod:`.placement`, :mod:`.collision`, :mod:`.casadi_fk`, :mod:`.plotting`;
:mod:`.builtin` holds the hands built in code (internal). The names below load their module
on first use, so that importing one module (the registry, say) does not load collision
checking or matplotlib.
"""

from importlib import import_module
from typing import Any

_HOME = {
    "CollisionChecker": "collision",
    "ContactKinematics": "kinematics",
    "Hand": "hand",
    "HandDescription": "description",
    "MountedTip": "hand",
    "contact_kinematics": "kinematics",
    "default_base_pose": "placement",
    "frames_fk": "casadi_fk",
    "hands": "registry",
    "joint_torques": "kinematics",
    "load_hand": "hand",
    "mount": "hand",
    "place_fingertips": "placement",
    "plot_grasp": "plotting",
    "register_hand": "registry",
}

__all__ = sorted(_HOME)


def __getattr__(name: str) -> Any:
    if name in _HOME:
        return getattr(import_module(f"grasp.hands.{_HOME[name]}"), name)
    raise AttributeError(f"module 'grasp.hands' has no attribute {name!r}")
