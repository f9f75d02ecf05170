"""Starts of the search: hand base poses around the object × pre-shapes.

Start 0 is :func:`grasp.hands.placement.default_base_pose` (the object in front of the
palm) with the hand's pre-shape. The others turn that pose about the object's centre: the
palm normal (world) goes to a direction ``u_j`` of a Fibonacci lattice on the sphere, and the
hand rolls by ``ψ_j`` about it (golden-angle steps), at a palm clearance drawn in
[:data:`CLEARANCES`]; their pre-shape is the hand's, moved by a small random amount
(``seed``). Each start's class is where the palm faces relative to gravity: ``"from above"``
(the palm normal within 60° of gravity: the hand above the object), ``"from below"``, or
``"from the side"`` (``"any"`` without gravity).

**Line starts.** With hemicylinder tips on every contacting finger other than the
opposing one and a cylinder or a box (``fingers`` given), each start is turned about the
object's centre so that its tips can lie along a straight line of the surface
(:func:`line_turn`): a hemicylinder's axis is parallel to its finger's flexion axes, so
flexion does not turn it, and the fingers side by side (index, middle on the Allegro)
have their axes nearly along one line, the finger row. The palm normal goes to the
nearest direction facing the cylinder's side (normal to its axis) or a box face, and the
hand rolls about it so that the row lies along the cylinder's axis or the nearest box
edge. The Fibonacci directions and golden-angle rolls still spread the starts around the
object (round a cylinder's side; over a box's faces, both row senses).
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


def row_direction(hand: Hand, fingers: tuple[str, ...]) -> FloatArray | None:
    """The finger row [unit, base frame] of hemicylinder fingers, or None (:func:`line_turn`).

    The mean axis (signs aligned) of the hemicylinder tips at the pre-shape on the
    contacting fingers other than the opposing one; None unless all of those are
    hemicylinders (and there is at least one).
    """
    opposing = hand.description.opposing
    others = [f for f in fingers if f != opposing]
    if not others or any(hand.tip(f).shape != "hemicylinder" for f in others):
        return None
    hand.forward(hand.preshape)
    axes = [hand.data.oMf[hand.tip(f).frame_id].rotation @ hand.tip(f).axis for f in others]
    row = np.zeros(3)
    for a in axes:
        row += a if a @ axes[0] >= 0.0 else -a
    norm = float(np.linalg.norm(row))
    return row / norm if norm > 1e-9 else None


def line_turn(
    obj: GraspObject, rotation: FloatArray, palm: FloatArray, row: FloatArray
) -> FloatArray:
    """The least rotation (world) that lays a start's finger row along a line of ``obj``.

    ``rotation``: the start's base orientation; ``palm``, ``row``: the palm normal and the
    finger row (:func:`row_direction`) in the base frame. On a cylinder (axis ``w``) the
    palm normal goes to its nearest direction normal to ``w`` and the row to ``±w``; on a
    box the palm normal to the nearest face normal and the row to the nearest of the two
    edge directions of that face. Identity on other objects.
    """
    if obj.shape not in ("cylinder", "box"):
        return np.eye(3)
    n = rotation @ palm
    r = rotation @ row
    axes = obj.rotation
    if obj.shape == "cylinder":
        w = axes[:, 2]
        n_new = n - (n @ w) * w
        if np.linalg.norm(n_new) < 1e-6:  # palm along the axis: any side will do
            n_new = axes[:, 0]
        n_new = n_new / np.linalg.norm(n_new)
        lines = [w]
    else:
        i = int(np.argmax(np.abs(axes.T @ n)))
        n_new = np.sign(axes[:, i] @ n) * axes[:, i]
        lines = [axes[:, j] for j in range(3) if j != i]
    S1 = _rotation_between(n, n_new)
    r1 = S1 @ r
    r1 = r1 - (r1 @ n_new) * n_new
    best = max(lines, key=lambda v: abs(v @ r1))
    target = np.sign(best @ r1 or 1.0) * best
    # roll about the (new) palm normal: the row's in-plane part onto the target line
    ang = np.arctan2(n_new @ np.cross(r1, target), r1 @ target)
    return pin.AngleAxis(float(ang), n_new).matrix() @ S1


def make_starts(
    hand: Hand,
    obj: GraspObject,
    n: int,
    gravity: FloatArray,
    seed: int = 0,
    fingers: tuple[str, ...] | None = None,
) -> list[Start]:
    """``n`` starts around ``obj`` (module docstring; ``fingers``: the line starts)."""
    rng = np.random.default_rng(seed)
    row = row_direction(hand, tuple(fingers)) if fingers else None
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
        if row is not None:
            S = line_turn(obj, T.rotation, palm, row)
            T = pin.SE3(S @ T.rotation, o + S @ (T.translation - o))
        rpy = np.asarray(pin.rpy.matrixToRpy(T.rotation), dtype=float)
        klass = start_class(hand, T.rotation, gravity)
        out.append(Start(j, np.array(T.translation, dtype=float), rpy, q0, klass))
    return out
