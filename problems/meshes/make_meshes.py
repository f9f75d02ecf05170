"""Make the bundled meshes: a mug with a handle, a bottle and an irregular stone.

Run from the repository root (needs ``pip install 'grasp[mesh,sim]' manifold3d``)::

    python problems/meshes/make_meshes.py

It writes ``mug.obj``, ``bottle.obj`` and ``stone.obj`` (metres) here, and for each non-convex
one its convex pieces ``<name>.obj.pieces.npz`` (CoACD, about a minute for the mug), which
:attr:`grasp.geometry.MeshObject.convex_pieces` reads instead of decomposing again. The
meshes are made from nothing but the numbers below (no scanned or downloaded data), so they
carry the repository's licence (BSD-3-Clause, LICENSE).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import trimesh

HERE = Path(__file__).resolve().parent


def mug() -> trimesh.Trimesh:
    """An 80 mm mug, 90 mm tall, 5 mm wall and 6 mm floor, with a ring handle (manifold3d)."""
    outer = trimesh.creation.cylinder(radius=0.040, height=0.090, sections=96)
    inner = trimesh.creation.cylinder(radius=0.035, height=0.090, sections=96)
    inner.apply_translation([0.0, 0.0, 0.006])
    cup = outer.difference(inner, engine="manifold")
    handle = trimesh.creation.torus(
        major_radius=0.026, minor_radius=0.006, major_sections=48, minor_sections=16
    )
    handle.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))
    handle.apply_translation([0.058, 0.0, 0.0])
    return cup.union(handle, engine="manifold")


def bottle() -> trimesh.Trimesh:
    """A 180 mm bottle: a 32 mm radius body, a rounded shoulder and a 13 mm radius neck."""
    profile = [
        (0.0, -0.090),
        (0.030, -0.090),
        (0.032, -0.086),
        (0.032, 0.020),
        (0.029, 0.035),
        (0.022, 0.048),
        (0.015, 0.058),
        (0.013, 0.066),
        (0.013, 0.086),
        (0.014, 0.088),
        (0.014, 0.090),
        (0.0, 0.090),
    ]
    return trimesh.creation.revolve(np.array(profile), sections=96)


def stone() -> trimesh.Trimesh:
    """A 50-60 mm pebble: a sphere whose radius varies smoothly with direction (seeded)."""
    s = trimesh.creation.icosphere(subdivisions=4, radius=1.0)
    rng = np.random.default_rng(2026)
    d = s.vertices
    r = np.ones(len(d))
    for _ in range(6):  # a few smooth bumps and dents
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        r += rng.uniform(-0.12, 0.12) * np.exp(-3.0 * (1.0 - d @ axis))
    v = d * r[:, None] * np.array([0.030, 0.024, 0.019])  # flattened like a pebble
    return trimesh.Trimesh(v, s.faces, process=True)


def main() -> int:
    """Write the meshes and the convex pieces of the non-convex ones."""
    from grasp.geometry import MeshObject

    for name, make in (("mug", mug), ("bottle", bottle), ("stone", stone)):
        mesh = make()
        if not mesh.is_watertight or mesh.volume <= 0:
            print(f"{name}: not a closed outward mesh", file=sys.stderr)
            return 1
        path = HERE / f"{name}.obj"
        mesh.export(path, digits=7)  # 0.1 µm
        cache = path.with_name(path.name + ".pieces.npz")
        cache.unlink(missing_ok=True)
        obj = MeshObject.from_file(path, density=1000.0)
        pieces = obj.convex_pieces  # CoACD for a non-convex mesh; writes the cache
        print(
            f"{name}: {len(obj.faces)} faces, {obj.volume * 1e6:.1f} cm³, "
            f"convex {obj.is_convex}, {len(pieces)} convex piece(s)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
