"""MuJoCo assets of a mesh object (:class:`grasp.geometry.MeshObject`) for ``grasp simulate``.

MuJoCo collides a mesh geom as its convex hull. So the object is one ``<mesh>`` asset and one
``<geom type="mesh">`` per convex piece (:attr:`~grasp.geometry.MeshObject.convex_pieces`,
object frame, origin at the centre of mass): the mesh itself when it is convex, else its
CoACD pieces (read from the cache next to the mesh file), whose union contains the solid, so
a fingertip can enter a mug's handle. The geoms are named ``object``, ``object_1``, ...; each
fingertip gets a contact pair with each of them (:func:`object_geom_names`). Where a tip
touches two pieces at once (on the seam between them) MuJoCo makes a contact with each.
The body's mass and inertia are given explicitly (the mesh's), not taken from the geoms.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def _numbers(a: Any, fmt: str) -> str:
    return " ".join(format(float(x), fmt) if fmt else str(int(x)) for x in np.ravel(a))


def object_geom_names(obj: Any, name: str = "object") -> list[str]:
    """Names of the object's geoms: ``name`` for a primitive, one per convex piece of a mesh."""
    if getattr(obj, "shape", None) != "mesh":
        return [name]
    return [name] + [f"{name}_{k}" for k in range(1, len(obj.convex_pieces))]


def mesh_asset(obj: Any, name: str = "object") -> str:
    """The ``<asset>`` block: a ``<mesh>`` per convex piece (vertices [m], object frame)."""
    meshes = "".join(
        f'<mesh name="{g}" vertex="{_numbers(v, ".10g")}" face="{_numbers(f, "")}"/>'
        for g, (v, f) in zip(object_geom_names(obj, name), obj.convex_pieces, strict=True)
    )
    return f"<asset>{meshes}</asset>"


def mesh_geom(obj: Any, name: str = "object") -> str:
    """The object's ``<geom>``s: one per convex piece, each on its mesh asset."""
    return "".join(
        f'<geom name="{g}" type="mesh" mesh="{g}"/>' for g in object_geom_names(obj, name)
    )


def split_assets(bodies: str) -> tuple[str, str]:
    """``(assets, bodies)``: a leading ``<asset>…</asset>`` of the bodies moved out of them."""
    if not bodies.startswith("<asset>"):
        return "", bodies
    head, sep, rest = bodies.partition("</asset>")
    return head + sep, rest
