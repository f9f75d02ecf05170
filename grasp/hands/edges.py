"""Contacts near an object's edge: where a flat-face patch model stops being true.

The patch and torsion models (theory §4) assume the fingertip presses on one smooth face.
A patch of half-width ``a`` (a hemicylinder: half-length ``b`` along its axis, the larger
of the two counts) centred closer than ``a`` to an edge of a box, or to a cylinder's cap
rim, crosses the edge: part of it would lie in the air, and its torsion and tipping limits
are then overestimated. :func:`edge_distance` measures the distance from a contact point to
the nearest edge of its face; the solution compares it with the solved patch
(:func:`edge_warnings`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

#: A point within this distance [m] of a face's plane counts as lying on it.
ON_FACE_TOL = 1e-6


def edge_distance(obj: Any, point_world: ArrayLike) -> float:
    """Distance [m] from a surface point to the nearest edge of its face (inf: no edge).

    Box: the face whose plane the point is nearest to; the distance to that face's border
    (0 on an edge or a corner). Cylinder: on the side, the distance to the nearer cap rim
    along the axis; on a cap, ``r − ρ``. Sphere: no edge.
    """
    if obj.shape == "sphere":
        return math.inf
    p = np.asarray(obj.to_object(point_world), dtype=float).reshape(3)
    if obj.shape == "box":
        h = 0.5 * np.asarray(obj.size, dtype=float)
        gap = h - np.abs(p)  # how far inside each pair of faces
        face = int(np.argmin(np.abs(gap)))
        others = [k for k in range(3) if k != face]
        return float(max(min(gap[others]), 0.0))
    if obj.shape == "cylinder":
        rho = math.hypot(p[0], p[1])
        side = abs(rho - obj.radius)
        cap = abs(abs(p[2]) - 0.5 * obj.height)
        if side <= cap:
            return float(max(0.5 * obj.height - abs(p[2]), 0.0))
        return float(max(obj.radius - rho, 0.0))
    return math.inf


def edge_distances(obj: Any, points_world: Sequence[ArrayLike]) -> list[float | None]:
    """:func:`edge_distance` of each point [m], None where there is no edge (JSON-ready)."""
    out = [edge_distance(obj, p) for p in points_world]
    return [d if math.isfinite(d) else None for d in out]


def edge_warnings(
    names: Sequence[str],
    distances: Sequence[float | None],
    patch_sizes: Sequence[float | None],
) -> list[str]:
    """Sentences for the contacts whose patch (half-size [m]) reaches past an edge."""
    out = []
    for name, d, size in zip(names, distances, patch_sizes, strict=True):
        if size is None or d is None or not math.isfinite(d):
            continue
        if d < size:
            where = "on an edge" if d <= ON_FACE_TOL else f"{1e3 * d:.3g} mm from an edge"
            out.append(
                f"{name}: the contact is {where} of the object, inside its patch's half-size "
                f"{1e3 * size:.3g} mm: the flat-face patch, torsion and tipping limits do not "
                "hold there (move the contact away from the edge, e.g. give [hand] q)"
            )
    return out
