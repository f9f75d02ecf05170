"""A mesh's sharp edges (creases) are its edges for the patch model (grasp.hands.edges).

Second method: a box and a finely faceted cylinder as meshes against the primitives' own
closed-form edge distances; the gradient against finite differences along the face.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from grasp.geometry import Box, Cylinder
from grasp.geometry.mesh import MeshObject
from grasp.hands.edges import edge_depth, edge_distance, edge_distance_gradient, edge_warnings

SIZE = (0.04, 0.06, 0.08)
POSE = {"position": (0.1, -0.02, 0.2), "rpy": (0.3, -0.2, 0.5)}


def _face_points(box: Box, n: int, rng: np.random.Generator) -> np.ndarray:
    """Points on the box's faces (not on an edge), world frame."""
    h = 0.5 * np.asarray(box.size)
    out = []
    for _ in range(n):
        axis, sign = rng.integers(3), rng.choice([-1.0, 1.0])
        p = rng.uniform(-0.97, 0.97, 3) * h
        p[axis] = sign * h[axis]
        out.append(box.to_world(p))
    return np.array(out)


def test_a_meshed_box_has_the_box_edge_distances_and_directions():
    rng = np.random.default_rng(3)
    tm = trimesh.creation.box(extents=SIZE)
    mesh = MeshObject(tm.vertices, tm.faces, **POSE)
    box = Box(SIZE, **POSE)
    assert len(mesh._query.creases) == 12  # the box's 12 edges, each once
    pts = _face_points(box, 100, rng)
    for p in pts:
        d_box, g_box = edge_distance_gradient(box, p)
        d_mesh, g_mesh = edge_distance_gradient(mesh, p)
        assert d_mesh == pytest.approx(d_box, abs=1e-12)
        assert edge_distance(mesh, p) == pytest.approx(d_box, abs=1e-12)
        # same direction unless two edges tie (then either is right)
        if abs(np.sort(0.5 * np.asarray(SIZE) - np.abs(box.to_object(p)))[1] - d_box) > 1e-6:
            np.testing.assert_allclose(g_mesh, g_box, atol=1e-9)
    d, g = edge_depth(mesh, pts)  # batched, as the synthesis search asks
    np.testing.assert_allclose(d, [edge_distance(box, p) for p in pts], atol=1e-12)
    assert g.shape == pts.shape


def test_a_faceted_cylinder_creases_only_at_its_rims():
    tm = trimesh.creation.cylinder(radius=0.02, height=0.08, sections=64)  # 5.6° facets
    mesh = MeshObject(tm.vertices, tm.faces)
    cyl = Cylinder(0.02, 0.08)
    assert len(mesh._query.creases) == 2 * 64  # the two rims, no side edge
    rng = np.random.default_rng(5)
    for _ in range(100):
        theta, z = rng.uniform(0, 2 * math.pi), rng.uniform(-0.039, 0.039)
        p = mesh.closest_point(np.array([0.02 * math.cos(theta), 0.02 * math.sin(theta), z]))
        # the facets' chords stand at most r (1 - cos(π/64)) = 24 µm inside the circle
        assert edge_distance(mesh, p) == pytest.approx(edge_distance(cyl, p), abs=2.5e-5)


def test_the_gradient_is_the_finite_difference_along_the_face():
    tm = trimesh.creation.box(extents=SIZE)
    mesh = MeshObject(tm.vertices, tm.faces, **POSE)
    box = Box(SIZE, **POSE)
    rng = np.random.default_rng(11)
    R = box.rotation
    for p in _face_points(box, 30, rng):
        n = mesh.normal_at(p)
        d0, g = edge_distance_gradient(mesh, p)
        assert abs(g @ n) < 1e-9 and np.linalg.norm(g) == pytest.approx(1.0)
        t = np.cross(n, R[:, 0] if abs(n @ R[:, 0]) < 0.9 else R[:, 1])
        t /= np.linalg.norm(t)
        h = 1e-7
        fd = (edge_distance(mesh, p + h * t) - edge_distance(mesh, p - h * t)) / (2 * h)
        assert fd == pytest.approx(g @ t, abs=1e-5)


def test_a_smooth_mesh_has_no_edge_and_warnings_name_a_contact_on_a_crease():
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.03)  # 1280 faces, < 30°
    mesh = MeshObject(sphere.vertices, sphere.faces)
    assert len(mesh._query.creases) == 0
    d, g = edge_distance_gradient(mesh, np.array([0.03, 0.0, 0.0]))
    assert math.isinf(d) and not np.any(g)
    tm = trimesh.creation.box(extents=SIZE)
    box = MeshObject(tm.vertices, tm.faces)
    on_edge = np.array([0.02, 0.03, 0.0])
    words = edge_warnings(["thumb"], [edge_distance(box, on_edge)], [0.002])
    assert len(words) == 1 and "thumb" in words[0] and "on an edge" in words[0]
