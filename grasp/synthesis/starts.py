"""Starts of the search: hand base poses around the object × pre-shapes.

Start 0 is :func:`grasp.hands.placement.default_base_pose` (the object in front of the
palm) with the hand's pre-shape. The others turn that pose about the object's centre: the
palm normal (world) goes to a direction ``u_j`` of a Fibonacci lattice on the sphere, and the
hand rolls by ``ψ_j`` about it (golden-angle steps), at a palm clearance drawn in
[:data:`CLEARANCES`]; their pre-shape is the hand's, moved by a small random amount
(``seed``). Each start's class is where the palm faces relative to gravity: ``"from above"``
(the palm normal within 60° of gravity: the hand above the object), ``"from below"``, or
``"from the side"`` (``"any"`` without gravity).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from grasp.geometry import GraspObject
from grasp.hands.hand import Hand
from grasp.hands.placement import default_base_pose

FloatArray = NDArray[np.float64]

#: Palm-object clearances [m] the starts are drawn from.
CLEARANCES = (0.01, 0.04)
#: Pre-shape perturbation of the starts after the first, as a fraction of each joint's range.
PRESHAPE_SPREAD = 0.05
#: Start classes.
CLASSES = ("from above", "from the side", "from below", "any")


@dataclass(frozen=True)
class Start:
    """A start: base pose (position [m], rpy [rad], world), pre-shape q0, class."""

    index: int
    position: FloatArray
    rpy: FloatArray
    q0: FloatArray
    klass: str


def _rotation_between(a: FloatArray, b: FloatArray) -> FloatArray:
    return pin.Quaternion.FromTwoVectors(a, b).matrix()


def start_class(hand: Hand, rotation: FloatArray, gravity: FloatArray) -> str:
    """Where the palm faces relative to gravity (module docstring)."""
    g = np.asarray(gravity, dtype=float)
    if np.linalg.norm(g) == 0.0:
        return "any"
    n = rotation @ np.asarray(hand.description.palm_normal, dtype=float)
    c = float(n @ g) / (np.linalg.norm(n) * np.linalg.norm(g))
    if c > 0.5:
        return "from above"
    if c < -0.5:
        return "from below"
    return "from the side"


def make_starts(
    hand: Hand, obj: GraspObject, n: int, gravity: FloatArray, seed: int = 0
) -> list[Start]:
    """``n`` starts around ``obj`` (module docstring)."""
    rng = np.random.default_rng(seed)
    o = obj.origin_world
    palm = np.asarray(hand.description.palm_normal, dtype=float)
    palm = palm / np.linalg.norm(palm)
    lo, hi = hand.lower, hand.upper
    golden = np.pi * (3.0 - np.sqrt(5.0))
    out = []
    for j in range(n):
        if j == 0:
            T = default_base_pose(hand, obj)
            q0 = hand.preshape
        else:
            clearance = rng.uniform(*CLEARANCES)
            T0 = default_base_pose(hand, obj, clearance)
            z = 1.0 - 2.0 * (j - 0.5) / max(n - 1, 1)
            r = np.sqrt(max(1.0 - z * z, 0.0))
            u = np.array([r * np.cos(golden * j), r * np.sin(golden * j), z])
            n0 = T0.rotation @ palm
            S = pin.AngleAxis(golden * j * 1.7, u).matrix() @ _rotation_between(n0, u)
            T = pin.SE3(S @ T0.rotation, o + S @ (T0.translation - o))
            q0 = np.clip(
                hand.preshape + rng.normal(scale=PRESHAPE_SPREAD, size=hand.nq) * (hi - lo), lo, hi
            )
        rpy = np.asarray(pin.rpy.matrixToRpy(T.rotation), dtype=float)
        klass = start_class(hand, T.rotation, gravity)
        out.append(Start(j, np.array(T.translation, dtype=float), rpy, q0, klass))
    return out
