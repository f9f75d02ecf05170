import math

import numpy as np
import pytest

from grasp.errors import ProblemFileError, UnknownNameError, ValidationError
from grasp.grasping.objects import (
    Box,
    Cylinder,
    Sphere,
    object_from_dict,
    rpy_to_matrix,
)

RPY = (0.3, -0.5, 1.1)
POS = (0.02, -0.01, 0.05)


def objects():
    return [
        Sphere(0.03, mass=0.2, position=POS, rpy=RPY),
        Cylinder(0.02, 0.07, mass=0.3, position=POS, rpy=RPY),
        Box((0.04, 0.06, 0.03), mass=0.5, position=POS, rpy=RPY),
    ]


def sample_points(n=400, seed=0, scale=0.08):
    rng = np.random.default_rng(seed)
    return np.array(POS) + rng.uniform(-scale, scale, size=(n, 3))


def surface_samples(obj, n=60000, seed=1):
    """Dense points on the surface, in world, for brute-force distances."""
    rng = np.random.default_rng(seed)
    if obj.shape == "sphere":
        d = rng.normal(size=(n, 3))
        local = obj.radius * d / np.linalg.norm(d, axis=1, keepdims=True)
    elif obj.shape == "cylinder":
        r, h = obj.radius, 0.5 * obj.height
        k_side = n // 2
        th = rng.uniform(0, 2 * np.pi, k_side)
        z = rng.uniform(-h, h, k_side)
        side = np.column_stack([r * np.cos(th), r * np.sin(th), z])
        rho = r * np.sqrt(rng.uniform(0, 1, n - k_side))
        th2 = rng.uniform(0, 2 * np.pi, n - k_side)
        zz = np.where(rng.uniform(size=n - k_side) < 0.5, -h, h)
        caps = np.column_stack([rho * np.cos(th2), rho * np.sin(th2), zz])
        local = np.vstack([side, caps])
    else:
        hx = obj.half_extents
        local = rng.uniform(-hx, hx, size=(n, 3))
        axis = rng.integers(0, 3, n)
        sign = np.where(rng.uniform(size=n) < 0.5, -1.0, 1.0)
        local[np.arange(n), axis] = sign * hx[axis]
    return obj.to_world(local)


def test_rpy_matrix_is_a_rotation_and_urdf_order():
    R = rpy_to_matrix(RPY)
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-14)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)
    r, p, y = RPY

    def rx(a):
        return np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])

    def ry(a):
        return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])

    def rz(a):
        return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])

    assert np.allclose(R, rz(y) @ ry(p) @ rx(r), atol=1e-14)


def test_sphere_signed_distance_closed_form():
    s = Sphere(0.03, position=POS)
    P = sample_points()
    expected = np.linalg.norm(P - np.array(POS), axis=1) - 0.03
    assert np.allclose(s.signed_distance(P), expected, atol=1e-15)


@pytest.mark.parametrize("obj", objects(), ids=lambda o: o.shape)
def test_signed_distance_matches_brute_force_outside(obj):
    S = surface_samples(obj)
    P = sample_points(150)
    sd = obj.signed_distance(P)
    out = sd > 0
    brute = np.min(np.linalg.norm(P[out, None, :] - S[None], axis=2), axis=1)
    # Sampling makes brute force an over-estimate by at most the sample spacing (~1 mm).
    assert np.all(brute >= sd[out] - 1e-12)
    assert np.all(brute - sd[out] < 1.5e-3)


@pytest.mark.parametrize("obj", objects(), ids=lambda o: o.shape)
def test_signed_distance_inside_is_minus_distance_to_surface(obj):
    S = surface_samples(obj)
    P = sample_points(300, scale=0.03)
    sd = obj.signed_distance(P)
    inside = sd < 0
    assert inside.sum() > 10
    brute = np.min(np.linalg.norm(P[inside, None, :] - S[None], axis=2), axis=1)
    assert np.all(brute >= -sd[inside] - 1e-12)
    assert np.all(brute + sd[inside] < 1.5e-3)


@pytest.mark.parametrize("obj", objects(), ids=lambda o: o.shape)
def test_closest_point_is_on_surface_at_the_signed_distance(obj):
    P = sample_points(500)
    C = obj.closest_point(P)
    assert np.allclose(obj.signed_distance(C), 0.0, atol=1e-13)
    assert np.allclose(np.linalg.norm(P - C, axis=1), np.abs(obj.signed_distance(P)), atol=1e-13)


@pytest.mark.parametrize("obj", objects(), ids=lambda o: o.shape)
def test_normal_is_the_gradient_of_signed_distance(obj):
    P = sample_points(300, seed=3)
    sd = obj.signed_distance(P)
    # Stay away from the medial axis and edges where the gradient jumps.
    h = 1e-7
    grad = np.zeros_like(P)
    for k in range(3):
        e = np.zeros(3)
        e[k] = h
        grad[:, k] = (obj.signed_distance(P + e) - obj.signed_distance(P - e)) / (2 * h)
    N = obj.normal_at(P)
    assert np.allclose(np.linalg.norm(N, axis=1), 1.0, atol=1e-12)
    smooth = np.abs(np.linalg.norm(grad, axis=1) - 1.0) < 1e-5
    assert smooth.sum() > 200
    assert np.allclose(N[smooth & (sd > 0)], grad[smooth & (sd > 0)], atol=1e-5)
    # Inside, the gradient is the normal of the nearest face.
    assert np.allclose(N[smooth & (sd < 0)], grad[smooth & (sd < 0)], atol=1e-5)


def test_normals_of_known_faces():
    b = Box((0.02, 0.04, 0.06))
    assert np.allclose(b.normal_at([0.5, 0.0, 0.0]), [1, 0, 0])
    assert np.allclose(b.normal_at([0.0, 0.0, -0.029]), [0, 0, -1])  # inside, near -z face
    c = Cylinder(0.02, 0.1)
    assert np.allclose(c.normal_at([0.0, 0.03, 0.0]), [0, 1, 0])
    assert np.allclose(c.normal_at([0.001, 0.0, 0.2]), [0, 0, 1])


@pytest.mark.parametrize("obj", objects(), ids=lambda o: o.shape)
def test_surface_point_is_on_surface_along_the_direction(obj):
    rng = np.random.default_rng(5)
    D = rng.normal(size=(200, 3))
    S = obj.surface_point(D)
    assert np.allclose(obj.signed_distance(S), 0.0, atol=1e-13)
    rel = S - obj.origin_world
    cos = np.sum(rel * D, axis=1) / (np.linalg.norm(rel, axis=1) * np.linalg.norm(D, axis=1))
    assert np.allclose(cos, 1.0, atol=1e-12)


@pytest.mark.parametrize("obj", objects(), ids=lambda o: o.shape)
def test_support_distance_bounds_the_surface(obj):
    S = surface_samples(obj, n=20000)
    rng = np.random.default_rng(6)
    for d in rng.normal(size=(10, 3)):
        d = d / np.linalg.norm(d)
        h = obj.support_distance(d)
        proj = (S - obj.origin_world) @ d
        assert proj.max() <= h + 1e-12
        assert proj.max() > h - 2e-3


def _mc_inertia(obj, n=400000, seed=7):
    rng = np.random.default_rng(seed)
    R = obj.bounding_radius
    P = rng.uniform(-R, R, size=(n, 3))
    inside = obj._signed_distance_local(P) < 0
    X = P[inside]
    m = obj.mass
    inertia = m * (np.eye(3) * np.mean(np.sum(X * X, axis=1)) - (X.T @ X) / len(X))
    return inertia


@pytest.mark.parametrize("obj", objects(), ids=lambda o: o.shape)
def test_inertia_closed_forms_match_monte_carlo(obj):
    inertia = obj.inertia
    assert np.allclose(inertia, inertia.T)
    assert np.allclose(_mc_inertia(obj), inertia, rtol=0.02, atol=5e-3 * np.trace(inertia))


def test_inertia_closed_forms():
    assert np.allclose(Sphere(0.1, mass=2.0).inertia, np.eye(3) * 0.4 * 2 * 0.01)
    c = Cylinder(0.1, 0.3, mass=2.0).inertia
    assert c[0, 0] == pytest.approx(2.0 * (3 * 0.01 + 0.09) / 12)
    assert c[2, 2] == pytest.approx(0.5 * 2.0 * 0.01)
    b = Box((0.1, 0.2, 0.3), mass=1.2).inertia
    assert np.allclose(np.diag(b), 0.1 * np.array([0.13, 0.10, 0.05]))
    rotated = Box((0.1, 0.2, 0.3), mass=1.2, rpy=RPY)
    Rm = rotated.rotation
    assert np.allclose(rotated.inertia_world, Rm @ b @ Rm.T)


@pytest.mark.parametrize(
    "bad",
    [
        lambda: Sphere(0.0),
        lambda: Sphere(-0.01),
        lambda: Sphere(0.01, mass=-1.0),
        lambda: Cylinder(0.01, 0.0),
        lambda: Box((0.01, -0.02, 0.03)),
        lambda: Box((0.01, 0.02)),
        lambda: Sphere(0.01, position=(0, 0)),
        lambda: Sphere(float("nan")),
    ],
)
def test_bad_sizes_raise_validation_error(bad):
    with pytest.raises(ValidationError):
        bad()


def test_object_from_dict_builds_each_shape():
    b = object_from_dict({"shape": "box", "size": [0.05, 0.04, 0.03], "mass": 0.1, "rpy": RPY})
    assert isinstance(b, Box) and b.size == (0.05, 0.04, 0.03) and b.mass == 0.1
    s = object_from_dict({"shape": "sphere", "radius": 0.02, "position": [1, 2, 3]})
    assert isinstance(s, Sphere) and s.position == (1.0, 2.0, 3.0)
    c = object_from_dict({"shape": "Cylinder", "radius": 0.02, "height": 0.1})
    assert isinstance(c, Cylinder) and c.height == 0.1


def test_object_from_dict_errors_name_the_key():
    with pytest.raises(ProblemFileError) as e:
        object_from_dict({"shape": "sphere", "radius": -0.02})
    assert e.value.key == "object.radius" and "-0.02" in str(e.value)
    with pytest.raises(ProblemFileError) as e:
        object_from_dict({"shape": "cylinder", "radius": 0.02}, key_prefix="scene.object")
    assert e.value.key == "scene.object.height"
    with pytest.raises(ProblemFileError) as e:
        object_from_dict({"shape": "box", "size": [1, 1, 1], "radius": 2})
    assert e.value.key == "object.radius"
    with pytest.raises(ProblemFileError) as e:
        object_from_dict({"shape": "box", "size": [1, 1, 0]})
    assert e.value.key == "object.size"
    with pytest.raises(ProblemFileError) as e:
        object_from_dict({"radius": 0.02})
    assert e.value.key == "object.shape"


def test_unknown_shape_lists_known():
    with pytest.raises(UnknownNameError) as e:
        object_from_dict({"shape": "cone", "radius": 0.02})
    assert set(e.value.known) == {"sphere", "cylinder", "box", "mesh"}
    assert "cone" in str(e.value) and "'box'" in str(e.value)


def test_objects_are_frozen():
    s = Sphere(0.02)
    with pytest.raises(AttributeError):
        s.radius = 0.03
