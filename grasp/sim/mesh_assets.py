"""MuJoCo assets of a mesh object (:class:`grasp.geometry.MeshObject`) for ``grasp simulate``.

The object is one ``<mesh>`` asset with its vertices and faces inline (object frame, origin at
the centre of mass) and one ``<geom type="mesh">``. MuJoCo collides a mesh geom as its
convex hull, so a non-convex object (a mug) is simulated as its hull: right for grasps on
its outside surface, which lies on the hull, wrong for a contact inside a cavity. (The
convex pieces of :attr:`~grasp.geometry.MeshObject.convex_pieces` would need a geom and a
contact pair each; the scenes name one object geom.)
"""

from __future__ import annotations

from typing import Any

import numpy as np


def _numbers(a: Any, fmt: str) -> str:
    return " ".join(format(float(x), fmt) if fmt else str(int(x)) for x in np.ravel(a))


def mesh_asset(obj: Any, name: str = "object") -> str:
    """The ``<asset>`` block with the object's mesh (vertices [m] in the object frame)."""
    return (
        f'<asset><mesh name="{name}" vertex="{_numbers(obj.vertices, ".10g")}" '
        f'face="{_numbers(obj.faces, "")}"/></asset>'
    )


def mesh_geom(name: str = "object") -> str:
    """The object's ``<geom>``: the mesh asset of the same name."""
    return f'<geom name="{name}" type="mesh" mesh="{name}"/>'


def split_assets(bodies: str) -> tuple[str, str]:
    """``(assets, bodies)``: a leading ``<asset>…</asset>`` of the bodies moved out of them."""
    if not bodies.startswith("<asset>"):
        return "", bodies
    head, sep, rest = bodies.partition("</asset>")
    return head + sep, rest
