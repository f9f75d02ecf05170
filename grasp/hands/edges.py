"""Contacts near an object's edge: where a flat-face patch model stops being true.

The patch and torsion models (theory §4) assume the fingertip presses on one smooth face.
A patch of half-width ``a`` (a hemicylinder: half-length ``b`` along its axis, the larger
of the two counts) centred closer than ``a`` to an edge of a box, to a cylinder's cap rim
or to a mesh's crease (faces meeting at more than 30°) crosses the edge: part of it would
lie in the air, and its torsion and tipping limits are then overestimated.
:func:`edge_distance` measures the distance from a contact point to the nearest edge of
its face; the solution compares it with the solved patch (:func:`edge_warnings`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

#: A point within this distance [m] of a face's plane counts as lying on it.
ON_FACE_TOL = 1e-6


def edge_distance(obj: Any, point_world: ArrayLike) -> float:
    """Distance [m] from a surface point to the nearest edge of its face (inf: no edge).

    Box: the face whose plane the point is nearest to; the distance to that face's border
    (0 on an edge or a corner). Cylinder: on the side, the distance to the nearer cap rim
    along the axis; on a cap, ``r − ρ``. Mesh: the distance to the nearest sharp edge
    (dihedral angle above 30°, :meth:`~grasp.geometry.mesh.MeshObject.crease_distance`;
    inf on a mesh without one). Sphere: no edge. (:func:`edge_depth` of the point,
    clipped at 0.)
    """
    return edge_distance_gradient(obj, point_world)[0]


def edge_distance_gradient(obj: Any, point_world: ArrayLike) -> tuple[float, FloatArray]:
    """:func:`edge_distance` [m] of a surface point and its gradient along the surface (world).

    The gradient is the derivative of the distance as the point moves on its face (a unit
    vector in the face's plane, away from the nearest edge, also on the edge itself; zeros
    where there is no edge): the direction in which
    :func:`grasp.hands.placement.place_fingertips` moves a contact that is too near an edge.
    On a box or a cylinder, :func:`edge_depth`'s measure with the depth clipped at 0, on
    the face whose plane (or side) the point is nearest to: the face it lies on (where it
    lies on an edge, e.g. a cylinder's rim, the cap; :func:`edge_depth` takes the face a
    centre is farthest outside of).
    """
    if obj.shape == "mesh":
        d, g = obj.crease_distance(point_world)
        return float(d), g
    d, g = _face_edge(obj, np.asarray(point_world, dtype=float).reshape(3), over=False)
    return (max(d, 0.0) if math.isfinite(d) else d), g


def edge_depth(obj: Any, centre_world: ArrayLike) -> tuple[Any, FloatArray]:
    """How far [m] a tip centre lies inside its face from the face's nearest edge; gradient.

    The face is the one the centre is over (a box: the axis along which it is farthest
    outside; a cylinder: the side or a cap, whichever it is farther outside of); the depth
    is measured along the face, in the centre's own tangential coordinates: over the
    face it equals :func:`edge_distance` of the centre's closest point, beyond an edge
    (where that closest point is on the edge and :func:`edge_distance` is 0) it goes on
    negative, linearly, with the same gradient (a unit vector in the face's plane, away
    from the nearest edge; world axes). The smooth extension the synthesis search holds
    (``edge_depth(c) ≥ clearance``) and steps on; inf and zeros where there is no edge.
    The one implementation of the box and cylinder edges (:func:`edge_distance` and
    :func:`edge_distance_gradient` are this at surface points).

    On a mesh: the crease distance of the centre's closest surface point
    (:meth:`~grasp.geometry.mesh.MeshObject.crease_distance` with ``project``: one
    closest-point query per point, ≥ 0, no extension beyond).

    ``centre_world`` (3,) gives a float and a (3,) gradient; (..., 3) points give arrays
    (...) and (..., 3).
    """
    if obj.shape == "mesh":  # the distance of the closest surface point to a crease
        return obj.crease_distance(np.asarray(centre_world, dtype=float), project=True)
    return _face_edge(obj, centre_world, over=True)


def _face_edge(obj: Any, points_world: ArrayLike, over: bool) -> tuple[Any, FloatArray]:
    """The box and cylinder edges of :func:`edge_depth` (``over``) and of surface points.

    The face: with ``over``, the one a centre is farthest outside of (a box: the axis of
    the largest ``|c_i| − h_i``; a cylinder: the side where ``ρ − r ≥ |z| − H/2``);
    otherwise the one whose plane is nearest (least ``|h_i − |p_i||``; the side where
    ``|ρ − r| ≤ ||z| − H/2|``). Then the signed distance along the face to its nearest
    edge and its unit gradient (world); inf and zeros on other shapes.
    """
    pts = np.asarray(points_world, dtype=float)
    shape = pts.shape[:-1]
    g = np.zeros((int(np.prod(shape, dtype=int)), 3))
    if obj.shape not in ("box", "cylinder"):
        d = np.full(g.shape[0], np.inf)
    else:
        c = np.asarray(obj.to_object(pts), dtype=float).reshape(-1, 3)
        rows = np.arange(c.shape[0])
        if obj.shape == "box":
            h = 0.5 * np.asarray(obj.size, dtype=float)
            gap = h - np.abs(c)
            face = np.argmax(-gap, axis=1) if over else np.argmin(np.abs(gap), axis=1)
            gap[rows, face] = np.inf  # along the face only
            k = np.argmin(gap, axis=1)
            d = gap[rows, k]
            g[rows, k] = -np.copysign(1.0, c[rows, k])
        else:
            if over:
                rho = np.hypot(c[:, 0], c[:, 1])
            else:  # math.hypot: the rim's ties broken as place_fingertips always had them
                rho = np.array([math.hypot(x, y) for x, y in c[:, :2].tolist()])
            radial, axial = rho - obj.radius, np.abs(c[:, 2]) - 0.5 * obj.height
            side = radial >= axial if over else np.abs(radial) <= np.abs(axial)
            d = np.where(side, 0.5 * obj.height - np.abs(c[:, 2]), obj.radius - rho)
            g[:, 2] = np.where(side, -np.copysign(1.0, c[:, 2]), 0.0)
            cap = ~side & (rho > 0.0)
            g[cap, :2] = -c[cap, :2] / rho[cap, None]
        g = g @ np.asarray(obj.rotation, dtype=float).T
    if not shape:
        return float(d[0]), g[0]
    return d.reshape(shape), g.reshape(*shape, 3)


def inset_from_edges(obj: Any, point_world: ArrayLike, clearance: float) -> FloatArray:
    """The point of a surface point's face nearest it that is ``clearance`` [m] from its edges.

    Box: the point's coordinates along its face are clipped to ``±(h − clearance)`` (the
    face's middle line where the face is narrower than ``2 clearance``); cylinder: the side
    point's height to ``±(H/2 − clearance)``, a cap point's radius to ``r − clearance``.
    Mesh: the point stepped along the surface away from its nearest crease until it is
    ``clearance`` from every crease (a few steps, each put back on the surface; where the
    surface between creases is narrower, the best point found). Other shapes (no edge):
    the point itself.
    """
    if obj.shape == "mesh":
        return _inset_on_mesh(obj, point_world, float(clearance))
    if obj.shape not in ("box", "cylinder"):
        return np.asarray(point_world, dtype=float).reshape(3)
    p = np.asarray(obj.to_object(point_world), dtype=float).reshape(3).copy()
    c = float(clearance)
    if obj.shape == "box":
        h = 0.5 * np.asarray(obj.size, dtype=float)
        face = int(np.argmin(np.abs(h - np.abs(p))))
        for k in range(3):
            if k != face:
                lim = max(h[k] - c, 0.0)
                p[k] = min(max(p[k], -lim), lim)
    else:
        rho = math.hypot(p[0], p[1])
        if abs(rho - obj.radius) <= abs(abs(p[2]) - 0.5 * obj.height):
            lim = max(0.5 * obj.height - c, 0.0)
            p[2] = min(max(p[2], -lim), lim)
        elif rho > 0.0:
            p[:2] *= min(rho, max(obj.radius - c, 0.0)) / rho
    return np.asarray(obj.to_world(p), dtype=float).reshape(3)


#: Steps of :func:`inset_from_edges` on a mesh.
MESH_INSET_STEPS = 8


def _inset_on_mesh(obj: Any, point_world: ArrayLike, clearance: float) -> FloatArray:
    """:func:`inset_from_edges` on a mesh: steps away from the nearest crease, on the surface."""
    p = np.asarray(point_world, dtype=float).reshape(3)
    best, best_d = p, -math.inf
    for _ in range(MESH_INSET_STEPS):
        d, g = obj.crease_distance(p)
        if d > best_d:
            best, best_d = p, d
        if d >= clearance or not np.any(g):
            break
        p = np.asarray(obj.closest_point(p + (clearance - d) * g), dtype=float).reshape(3)
    return best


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


def line_lift_off(
    obj: Any, centre_world: ArrayLike, axis_world: ArrayLike, half_length: float
) -> float:
    """How much farther [m] the ends of a hemicylinder's axis are from the object than its middle.

    ``max(d(c ± b u)) − d(c)`` with ``d`` the object's signed distance, ``c`` the middle of
    the axis, ``u`` its direction and ``b`` the half-length: 0 for a line contact (the axis
    parallel to a face, or along a cylinder's length), growing with the angle between the
    axis and the surface's straight line (``≈ b² sin²θ / (2 (r + R))`` on a cylinder of
    radius r crossed at θ by a tip of radius R).
    """
    c = np.asarray(centre_world, dtype=float).reshape(3)
    u = np.asarray(axis_world, dtype=float).reshape(3)
    u = u / np.linalg.norm(u)
    ends = np.atleast_1d(obj.signed_distance(np.array([c + half_length * u, c - half_length * u])))
    return float(max(float(np.max(ends)) - float(obj.signed_distance(c)), 0.0))


#: A hemicylinder axis whose ends stand at most this far [m] off the object lies along it (a
#: line contact whatever its indentation: a contact that carries no force has none).
LINE_LIFT_TOLERANCE = 1e-9


def line_contact_warnings(
    names: Sequence[str],
    lift_offs: Sequence[float | None],
    indentations: Sequence[float | None],
) -> list[str]:
    """Sentences for the hemicylinder contacts that touch at a point, not along a line.

    A hemicylinder's patch model (theory §4: the ``2a × 2b`` rectangle, tipping up to
    ``b f_z``) needs the tip pressed along its whole length: the ends of its axis may stand
    off the surface by at most the tip's indentation ``δ`` [m] (:func:`line_lift_off`
    against the solved patch's ``δ = a²/R``), or by :data:`LINE_LIFT_TOLERANCE` where that is
    larger (a contact without force has ``δ = 0``).
    """
    out = []
    for name, lift, depth in zip(names, lift_offs, indentations, strict=True):
        if lift is None or depth is None or lift <= max(depth, LINE_LIFT_TOLERANCE):
            continue
        out.append(
            f"{name}: the hemicylinder touches at a point, not along its length: the ends of "
            f"its axis stand {1e3 * lift:.3g} mm off the object, more than its indentation "
            f"{1e3 * depth:.3g} mm, so the line patch and its tipping moments (up to b f_z) "
            "are not there (lay the tip's axis along a straight line of the surface, e.g. "
            "give [hand] q)"
        )
    return out
