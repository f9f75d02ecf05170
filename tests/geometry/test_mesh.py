"""MeshObject: finely meshed primitives agree with the exact primitives; bad files fail by name."""

import numpy as np
import pytest
import trimesh

from grasp.errors import MeshError, MeshWarning, ValidationError
from grasp.geometry import Box, Cylinder, Sphere
from grasp.geometry.mesh import SCALAR_POINTS, MeshObject, _closest_on_triangles

R = 0.03
RNG = np.random.default_rng(7)


def _sphere_mesh(sub=4):
    return trimesh.creation.icosphere(subdivisions=sub, radius=R)


def _near_surface(n, radius, band=(-0.005, 0.02)):
    d = RNG.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return d * (radius + RNG.uniform(*band, size=(n, 1)))


def _faceting(mesh):
    """Largest gap between a sphere of radius R about the origin and the inscribed mesh."""
    tri = mesh.vertices[mesh.faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return R - float(np.min(np.einsum("ij,ij->i", n, tri[:, 0])))


def test_closest_point_is_the_brute_force_minimum_over_triangles():
    m = _sphere_mesh(3)
    obj = MeshObject(m.vertices, m.faces, mass=1.0)
    tri = obj.vertices[obj.faces]
    pts = RNG.uniform(-0.05, 0.05, size=(40, 3))
    c = obj.closest_point(pts)
    for p, ci in zip(pts, c, strict=True):
        cand, _ = _closest_on_triangles(p, tri[:, 0], tri[:, 1], tri[:, 2])
        brute = np.min(np.linalg.norm(cand - p, axis=1))
        assert np.linalg.norm(ci - p) == pytest.approx(brute, abs=1e-12)
        # and trimesh's own closest point on each triangle (an independent implementation)
        other = trimesh.triangles.closest_point(tri, np.repeat(p[None], len(tri), axis=0))
        assert np.linalg.norm(ci - p) == pytest.approx(
            np.min(np.linalg.norm(other - p, axis=1)), abs=1e-12
        )
    # The sign: inside is negative (the origin is inside, far points outside).
    assert obj.signed_distance([0.0, 0.0, 0.0]) < 0 < obj.signed_distance([0.1, 0.0, 0.0])


def test_fine_sphere_agrees_with_the_primitive():
    m = _sphere_mesh(4)
    tol = _faceting(m)  # 0.2 mm for 5120 faces
    obj = MeshObject(m.vertices, m.faces, mass=0.2, position=(0.1, -0.2, 0.3), rpy=(0.3, 0.2, 1))
    ref = Sphere(R, mass=0.2, position=(0.1, -0.2, 0.3), rpy=(0.3, 0.2, 1))
    pts = _near_surface(500, R) + ref.origin_world
    assert np.max(np.abs(obj.signed_distance(pts) - ref.signed_distance(pts))) <= tol + 1e-12
    err = np.linalg.norm(obj.closest_point(pts) - ref.closest_point(pts), axis=1)
    # A facet tilts by at most theta from the sphere's normal beneath it: the closest point
    # of a point at distance d moves sideways by up to (d + tol) theta.
    theta = np.arccos(1 - tol / R)
    assert np.all(err <= tol + (np.abs(ref.signed_distance(pts)) + tol) * theta)
    # Off the surface the closest points differ by err, so the normals by up to err / R.
    cosang = np.sum(obj.normal_at(pts) * ref.normal_at(pts), axis=1)
    assert np.all(np.arccos(np.clip(cosang, -1, 1)) <= err / R + np.radians(0.3))
    # On the mesh the interpolated normal is within 0.3 deg (neighbouring facets: ~3 deg).
    on = obj.to_world(trimesh.sample.sample_surface(m, 300, seed=1)[0])
    cosang = np.sum(obj.normal_at(on) * ref.normal_at(on), axis=1)
    assert np.degrees(np.arccos(np.clip(cosang.min(), -1, 1))) < 0.3
    dirs = RNG.normal(size=(20, 3))
    assert np.allclose(obj.support_distance(dirs), R, atol=tol)
    exits = obj.surface_point(dirs)
    assert np.allclose(np.linalg.norm(exits - ref.origin_world, axis=1), R, atol=tol)
    # Mass properties: volume ratio within the faceting; inertia as trimesh computes it.
    assert obj.volume == pytest.approx(4 / 3 * np.pi * R**3, rel=3 * tol / R)
    assert np.allclose(obj.inertia, ref.inertia, rtol=5 * tol / R, atol=1e-12 * ref.inertia.max())
    tm = m.mass_properties
    assert np.allclose(obj.inertia, tm["inertia"] * 0.2 / m.volume, rtol=1e-9, atol=1e-18)
    assert np.allclose(obj.file_com, tm["center_mass"], atol=1e-15)


def test_fine_cylinder_and_box_agree_with_the_primitives():
    c = trimesh.creation.cylinder(radius=0.02, height=0.08, sections=256)
    obj, ref = MeshObject(c.vertices, c.faces, mass=0.1), Cylinder(0.02, 0.08, mass=0.1)
    pts = RNG.uniform(-1, 1, size=(500, 3)) * [0.035, 0.035, 0.06]
    sag = 0.02 * (1 - np.cos(np.pi / 256))
    assert np.max(np.abs(obj.signed_distance(pts) - ref.signed_distance(pts))) <= sag + 1e-12
    assert np.allclose(obj.inertia, ref.inertia, rtol=1e-3, atol=1e-12 * ref.inertia.max())
    b = trimesh.creation.box((0.05, 0.04, 0.03))
    obj, ref = MeshObject(b.vertices, b.faces, mass=0.1), Box((0.05, 0.04, 0.03), mass=0.1)
    pts = RNG.uniform(-0.04, 0.04, size=(500, 3))
    assert np.allclose(obj.signed_distance(pts), ref.signed_distance(pts), atol=1e-15)
    assert np.allclose(obj.closest_point(pts), ref.closest_point(pts), atol=1e-15)
    # Outside a sharp edge the normal is the distance gradient, as the primitive's.
    assert np.allclose(obj.normal_at(pts), ref.normal_at(pts), atol=1e-12)
    assert np.allclose(obj.inertia, ref.inertia, rtol=1e-12)
    assert obj.is_convex


def test_smooth_normal_turns_continuously_across_edges():
    """Along a great circle of a faceted sphere the normal changes by far less than a facet."""
    m = _sphere_mesh(3)  # 1280 faces, facets about 5 degrees apart
    obj = MeshObject(m.vertices, m.faces, mass=1.0)
    t = np.linspace(0, 0.5, 2000)
    pts = 1.2 * R * np.stack([np.cos(t), np.sin(t), 0.1 + 0 * t], axis=1)
    n = obj.normal_at(pts)
    step = np.degrees(np.arccos(np.clip(np.sum(n[1:] * n[:-1], axis=1), -1, 1)))
    assert step.max() < 0.2  # the exact normal turns 0.014 deg per step; a facet jump ~5 deg


def test_principal_curvatures_of_meshed_sphere_and_cylinder():
    m = _sphere_mesh(4)
    obj = MeshObject(m.vertices, m.faces, mass=1.0)
    k = obj.principal_curvatures(_near_surface(200, R))
    assert np.mean(k) == pytest.approx(1 / R, rel=0.015)
    assert np.allclose(k, 1 / R, rtol=0.08)  # per-face estimates scatter by a few %
    c = trimesh.creation.cylinder(radius=0.02, height=0.08, sections=128)
    obj = MeshObject(c.vertices, c.faces, mass=1.0)
    side = obj.principal_curvatures([[0.03, 0.01, 0.01], [-0.025, 0.0, -0.03]])
    assert np.allclose(side, [[50.0, 0.0]] * 2, atol=1e-6)
    cap = obj.principal_curvatures([[0.005, 0.0, 0.05]])
    assert np.allclose(cap, 0.0, atol=1e-9)


def test_non_convex_ring_ray_exit_is_the_far_crossing():
    ring = trimesh.creation.annulus(r_min=0.02, r_max=0.03, height=0.02, sections=64)
    obj = MeshObject(ring.vertices, ring.faces, mass=0.1)
    assert not obj.is_convex
    assert obj.signed_distance([0.0, 0.0, 0.0]) == pytest.approx(0.02, rel=0.01)  # in the hole
    p = obj.surface_point([1.0, 0.0, 0.0])
    assert p[0] == pytest.approx(0.03, abs=1e-9)
    assert obj.normal_at(p) @ [1.0, 0.0, 0.0] > 0.99


# --- loading and its checks -------------------------------------------------------------


def _write(mesh, path):
    mesh.export(path)
    return path


@pytest.mark.parametrize("ext", ["obj", "stl", "ply", "glb"])
def test_from_file_reads_each_format_with_units_and_density(tmp_path, ext):
    box = trimesh.creation.box((50.0, 40.0, 30.0))  # in mm
    box.apply_translation([5.0, 0.0, 0.0])
    path = _write(box, tmp_path / f"box.{ext}")
    obj = MeshObject.from_file(path, density=1000.0, units="mm")
    assert obj.volume == pytest.approx(0.05 * 0.04 * 0.03, rel=1e-12)
    assert obj.mass == pytest.approx(1000.0 * 6e-5, rel=1e-12)
    assert np.allclose(obj.file_com, [0.005, 0.0, 0.0], atol=1e-12)
    assert np.allclose(obj.inertia, Box((0.05, 0.04, 0.03), mass=obj.mass).inertia, rtol=1e-9)
    assert MeshObject.from_file(path, mass=0.3, units="mm", scale=2.0).volume == pytest.approx(
        8 * 6e-5, rel=1e-12
    )


def test_bad_files_each_give_their_named_error(tmp_path):
    empty = tmp_path / "empty.stl"
    empty.write_bytes(b"")
    garbage = tmp_path / "garbage.ply"
    garbage.write_bytes(b"ply\nthis is not a mesh\x00\x01\x02")
    box = trimesh.creation.box((0.05, 0.04, 0.03))
    holed = trimesh.Trimesh(box.vertices, box.faces[1:], process=False)
    inverted = trimesh.Trimesh(box.vertices, box.faces[:, ::-1], process=False)
    degenerate = trimesh.Trimesh(
        np.vstack([box.vertices, box.vertices[:1]]),
        np.vstack([box.faces, [[0, 8, 1]]]),  # a zero-area sliver on a duplicate vertex
        process=False,
    )
    cases = {
        "empty": empty,
        "unreadable": garbage,
        "watertight": _write(holed, tmp_path / "holed.obj"),
        "winding": _write(inverted, tmp_path / "inverted.obj"),
        "units": _write(trimesh.creation.box((50.0, 40.0, 30.0)), tmp_path / "mm.stl"),
    }
    for check, path in cases.items():
        with pytest.raises(MeshError) as info:
            MeshObject.from_file(path, mass=0.1)
        assert info.value.check == check, (check, str(info.value))
        assert str(path) in str(info.value)
    with pytest.raises(MeshError, match="units='mm' would make it 0.05 m"):
        MeshObject.from_file(cases["units"], mass=0.1)
    with pytest.raises(MeshError) as info:
        MeshObject(degenerate.vertices, degenerate.faces, mass=0.1)
    assert info.value.check == "degenerate"
    with pytest.raises(MeshError) as info:
        MeshObject.from_file(tmp_path / "missing.obj", mass=0.1)
    assert info.value.check == "unreadable"
    ok = cases["watertight"]
    with pytest.raises(ValidationError, match="both given"):
        MeshObject.from_file(ok, mass=0.1, density=1000.0)
    with pytest.raises(ValidationError, match="neither given"):
        MeshObject.from_file(ok)


def test_repair_fixes_with_a_warning_never_silently(tmp_path):
    box = trimesh.creation.box((0.05, 0.04, 0.03))
    inverted = _write(trimesh.Trimesh(box.vertices, box.faces[:, ::-1]), tmp_path / "inv.obj")
    with pytest.warns(MeshWarning, match="winding"):
        obj = MeshObject.from_file(inverted, mass=0.1, repair=True)
    assert obj.volume == pytest.approx(6e-5, rel=1e-12)
    # An open cup-like surface that hole filling cannot close: the convex hull, with a warning.
    sphere = _sphere_mesh(2)
    keep = sphere.triangles_center[:, 2] < 0.6 * R
    cup = _write(trimesh.Trimesh(sphere.vertices, sphere.faces[keep]), tmp_path / "cup.stl")
    with pytest.warns(MeshWarning, match="convex hull|filled holes"):
        obj = MeshObject.from_file(cup, mass=0.1, repair=True)
    assert obj.volume > 0


def test_one_point_queries_agree_with_the_batch_path():
    """A few points take a Python-float path (SCALAR_POINTS); it gives the batch's answers,
    including points on vertices and edges and a box's sharp edges."""
    rng = np.random.default_rng(5)
    for m in (
        _sphere_mesh(2),
        trimesh.creation.box((0.05, 0.04, 0.03)),
        trimesh.creation.annulus(r_min=0.02, r_max=0.03, height=0.02, sections=32),
    ):
        obj = MeshObject(m.vertices, m.faces, mass=0.1)
        q = obj._query
        v, f = obj.vertices, obj.faces
        pts = np.concatenate(
            [
                rng.uniform(-0.05, 0.05, size=(150, 3)),
                v[:20] * 1.1,  # outside a vertex
                0.5 * (v[f[:20, 0]] + v[f[:20, 1]]),  # on an edge
                v[f[:20]].mean(axis=1) * 0.9,  # inside, under a face
            ]
        )
        batch = q._closest(pts)
        assert len(pts) > SCALAR_POINTS
        for i, p in enumerate(pts):
            one = q._closest(p[None])
            assert one["face"][0] == batch["face"][i]
            for key in ("sd", "point", "bary", "smooth", "normal"):
                np.testing.assert_allclose(one[key][0], batch[key][i], rtol=0, atol=1e-12)


def test_a_queried_mesh_pickles_and_copies(tmp_path):
    """Process pools and deep copies work after queries (coal's tree is rebuilt, not pickled)."""
    import copy
    import pickle

    path = tmp_path / "ball.obj"  # convex: its pieces are itself (no CoACD run here)
    _sphere_mesh(2).export(path)
    obj = MeshObject.from_file(path, mass=0.1, position=(0.1, 0.0, 0.0))
    pts = RNG.uniform(-0.05, 0.05, size=(20, 3)) + [0.1, 0.0, 0.0]
    before = obj.signed_distance(pts)
    pieces = obj.convex_pieces
    for other in (pickle.loads(pickle.dumps(obj)), copy.deepcopy(obj)):
        assert np.array_equal(other.signed_distance(pts), before)
        assert np.array_equal(other.normal_at(pts), obj.normal_at(pts))
        assert len(other.convex_pieces) == len(pieces) == 1
        assert other.mass == obj.mass and np.array_equal(other.inertia, obj.inertia)
