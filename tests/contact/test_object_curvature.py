"""The patch law on a curved object: Hertz effective radius, against closed forms.

Curvature of the objects (shape operators checked by finite differences of the normal),
the fingertips' laws (R* from 1/R + κ), and solved pinch forces on spheres and cylinders
against ``N = (T / (2 c_k μ c*))^(1/(1+γ))``.
"""

import math
from pathlib import Path

import numpy as np
import pytest
import tomllib
import trimesh

from grasp import material
from grasp.contact.fingertips import Hemicylinder, Hemisphere, contact_curvatures
from grasp.contact.materials import Material
from grasp.contact.patch import disk_torsion_coefficient
from grasp.contact.power_law import PowerLaw
from grasp.errors import ProblemFileError, ValidationError
from grasp.geometry import Box, Cylinder, MeshObject, Sphere
from grasp.grasping.build import build_problem, load_problem
from grasp.grasping.problem_file import parse_problem
from grasp.solvers import solve

PROBLEMS = Path(__file__).parents[2] / "problems"
RNG = np.random.default_rng(11)


def _tangent(n):
    u = np.cross(n, RNG.normal(size=3))
    return u / np.linalg.norm(u)


def _fd_normal_curvature(obj, p, u, h=1e-6):
    """``(n(p + h u) − n(p − h u))·u / 2h``: > 0 where the normal turns towards u (convex)."""
    n1 = obj.normal_at(obj.closest_point(p + h * u))
    n0 = obj.normal_at(obj.closest_point(p - h * u))
    return float((n1 - n0) @ u / (2 * h))


@pytest.mark.parametrize(
    "obj",
    [
        Sphere(0.025, position=(0.1, -0.05, 0.2), rpy=(0.3, -0.2, 0.9)),
        Cylinder(0.02, 0.08, position=(0.0, 0.1, 0.0), rpy=(0.7, 0.1, -0.4)),
    ],
    ids=["sphere", "cylinder"],
)
def test_shape_operator_is_the_derivative_of_the_normal(obj):
    """uᵀ S u equals the finite-difference turn of the exact normal along u, at many points."""
    d = RNG.normal(size=(20, 3)) * [1, 1, 0.3]
    pts = obj.surface_point(d)
    for p in pts:
        n = obj.normal_at(p)
        S = obj.curvature_tensor(p)
        assert np.allclose(S, S.T, atol=1e-12) and np.allclose(S @ n, 0.0, atol=1e-9)
        for _ in range(2):
            u = _tangent(n)
            assert u @ S @ u == pytest.approx(_fd_normal_curvature(obj, p, u), rel=1e-5, abs=1e-6)


def test_principal_curvatures_of_the_primitives_are_the_closed_forms():
    s = Sphere(0.025, rpy=(0.2, 0.4, 0.1))
    assert np.allclose(s.principal_curvatures(RNG.normal(size=(10, 3))), 40.0)
    c = Cylinder(0.02, 0.08, rpy=(0.0, np.pi / 2, 0.0))  # axis along world x
    side = c.principal_curvatures([[0.01, 0.05, 0.0], [-0.02, 0.0, -0.03]])
    assert np.allclose(side, [[50.0, 0.0]] * 2, atol=1e-9)
    axis = np.array([1.0, 0.0, 0.0])
    assert abs(axis @ c.curvature_tensor([0.0, 0.05, 0.0]) @ axis) < 1e-12
    assert np.allclose(c.principal_curvatures([[0.06, 0.0, 0.0]]), 0.0)  # a cap
    assert np.allclose(Box((0.05, 0.04, 0.03)).curvature_tensor(RNG.normal(size=(5, 3))), 0.0)


def test_meshed_sphere_curvature_tensor_matches_the_sphere():
    m = trimesh.creation.icosphere(subdivisions=4, radius=0.025)
    obj = MeshObject(m.vertices, m.faces, mass=0.1, rpy=(0.3, 0.2, 0.1))
    pts = obj.surface_point(RNG.normal(size=(50, 3)))
    k = np.array(
        [contact_curvatures("hemisphere", obj.curvature_tensor(p), _frame(p)) for p in pts]
    )
    assert np.mean(k) == pytest.approx(40.0, rel=0.015)
    assert np.allclose(k, 40.0, rtol=0.08)  # per-face estimates, as test_mesh.py


def _frame(p):
    z = -p / np.linalg.norm(p)
    x = _tangent(z)
    return np.stack([x, np.cross(z, x), z], axis=1)


# --- the fingertips' laws ---------------------------------------------------------------


def test_hemisphere_law_uses_the_effective_radius():
    R, Ro = 0.0076, 0.02
    flat = Hemisphere(R, "RTV 23")
    curved = Hemisphere(R, "RTV 23", object_curvature=(1 / Ro, 1 / Ro))
    r_star = R * Ro / (R + Ro)
    assert curved.effective_radius == pytest.approx(r_star, rel=1e-14)
    g = flat.gamma
    assert curved.law.c == pytest.approx(flat.law.c * (r_star / R) ** (1 - 2 * g), rel=1e-14)
    # The patch is that of a flat-plate tip of radius R* (the size scaling with R -> R*).
    assert curved.law.c == pytest.approx(Hemisphere(r_star, "RTV 23").law.c, rel=1e-14)
    # A cylinder of radius Rc: 1/R*² = (1/R + 1/Rc)(1/R), in either order.
    cyl = Hemisphere(R, "RTV 23", object_curvature=(0.0, 1 / Ro))
    assert cyl.effective_radius == pytest.approx(1 / math.sqrt((1 / R + 1 / Ro) / R), rel=1e-14)
    # A hollow is taken as flat: never more patch than the flat plate.
    hollow = Hemisphere(R, "RTV 23", object_curvature=(-30.0, -30.0))
    assert hollow.law.c == flat.law.c and hollow.effective_radius == R


def test_hemisphere_law_is_hertz_at_linear_elasticity():
    """γ = 1/3: a = (3 N R* / (4 E*))^(1/3), so a(curved)/a(flat) = (R*/R)^(1/3) at any N."""
    R, Ro, E = 0.01, 0.03, 1e6
    c_flat = (3 * R / (4 * E)) ** (1 / 3)
    mat = Material("hertz", hemisphere=PowerLaw(c_flat, 1 / 3, "hemisphere"), reference_radius=R)
    tip = Hemisphere(R, mat, object_curvature=(1 / Ro, 1 / Ro))
    r_star = 1 / (1 / R + 1 / Ro)
    for N in (0.1, 1.0, 10.0):
        assert tip.half_width(N) == pytest.approx((3 * N * r_star / (4 * E)) ** (1 / 3), rel=1e-12)


def test_hemicylinder_width_uses_the_curvature_across_its_axis():
    R, L, Rc = 0.0076, 0.02, 0.03
    flat = Hemicylinder(R, L, "RTV 240")
    tip = Hemicylinder(R, L, "RTV 240", object_curvature=(1 / Rc, 0.0))
    r_star = 1 / (1 / R + 1 / Rc)
    assert tip.law.c == pytest.approx(flat.law.c * (r_star / R) ** (1 - flat.gamma), rel=1e-14)
    assert tip.half_length == flat.half_length  # the length is kept (not shortened)
    along = Hemicylinder(R, L, "RTV 240", object_curvature=(0.0, 1 / Rc))
    assert along.law.c == flat.law.c  # κ_y is recorded, not used, but flagged:
    assert along.axial_bend == pytest.approx(0.01 / Rc)
    assert "full length" in along.extrapolation_warning
    assert tip.extrapolation_warning is None and flat.extrapolation_warning is None


def test_bad_curvature_is_refused_by_name():
    with pytest.raises(ValidationError, match="object_curvature"):
        Hemisphere(0.0076, "RTV 23", object_curvature=(1.0, float("nan")))
    with pytest.raises(ValidationError, match="object_curvature"):
        Hemisphere(0.0076, "RTV 23", object_curvature=(1.0,))


# --- solved forces against the closed form ----------------------------------------------

PINCH = """
[fingertip]
shape = "hemisphere"
radius = 0.0076
material = "RTV 23"
friction = 1.0
model = "power_law"
{switch}

[object]
{object}

[load]
wrench = [0.0, 0.0, 0.0, 0.02, 0.0, 0.0]

[[contacts]]
name = "left"
point = [-{r}, 0.0, 0.0]
normal = [1.0, 0.0, 0.0]

[[contacts]]
name = "right"
point = [{r}, 0.0, 0.0]
normal = [-1.0, 0.0, 0.0]
"""


def _pinch(obj_table, r, switch=True):
    text = PINCH.format(object=obj_table, r=r, switch="object_curvature = true" if switch else "")
    sol = solve(build_problem(parse_problem(tomllib.loads(text))))
    assert sol.status == "optimal" and sol.verify(1e-7).ok
    return np.array([c.normal_force for c in sol.cases[0].contacts]), sol


def _closed_form(r_star):
    """Two contacts share T = 0.02 N·m: N = (T / (2 c_k μ c(R*)))^(1/(1+γ))."""
    law = material("RTV 23").hemisphere
    c = law.c * (r_star / 0.0076) ** (1 - 2 * law.gamma)
    return (0.02 / (2 * disk_torsion_coefficient(2) * c)) ** (1 / (1 + law.gamma))


def test_pinch_on_a_sphere_matches_the_closed_form():
    R, Ro = 0.0076, 0.025
    N, sol = _pinch(f'shape = "sphere"\nradius = {Ro}', Ro)
    np.testing.assert_allclose(N, _closed_form(R * Ro / (R + Ro)), rtol=1e-6)
    # the solution says which radius the law was scaled with
    for record in sol.to_dict()["fingertips"]:
        assert record["effective_radius"] == pytest.approx(R * Ro / (R + Ro), rel=1e-12)
    flat, sol = _pinch(f'shape = "sphere"\nradius = {Ro}', Ro, switch=False)
    np.testing.assert_allclose(flat, _closed_form(R), rtol=1e-6)  # off: the flat law
    assert sol.to_dict()["fingertips"][0]["effective_radius"] == R
    assert np.all(N > flat)  # a smaller patch needs more squeeze for the same twist


def test_pinch_on_a_cylinder_side_matches_the_closed_form():
    """Contacts on the side, twist about the pinch axis: R* from (1/R + 1/Rc)(1/R)."""
    R, Rc = 0.0076, 0.02
    N, _ = _pinch(f'shape = "cylinder"\nradius = {Rc}\nheight = 0.08', Rc)
    np.testing.assert_allclose(N, _closed_form(1 / math.sqrt((1 / R + 1 / Rc) / R)), rtol=1e-6)


def test_pinch_on_a_meshed_sphere_agrees_with_the_sphere_within_1_percent():
    Ro = 0.025
    m = trimesh.creation.icosphere(subdivisions=4, radius=Ro)
    ref, _ = _pinch(f'shape = "sphere"\nradius = {Ro}', Ro)
    obj = MeshObject(m.vertices, m.faces, mass=0.0)
    contacts = [(-1.0, "left"), (1.0, "right")]
    pts = [obj.surface_point([s, 0.0, 0.0]) for s, _ in contacts]
    forces = []
    for p in pts:
        k = contact_curvatures("hemisphere", obj.curvature_tensor(p), _frame(p))
        tip = Hemisphere(0.0076, "RTV 23", object_curvature=k)
        c, g = tip.law.c, tip.gamma
        forces.append((0.02 / (2 * disk_torsion_coefficient(2) * c)) ** (1 / (1 + g)))
    np.testing.assert_allclose(forces, ref, rtol=0.01)


def test_tripod_hemicylinders_on_the_cylinder_take_its_curvature():
    """Axes along the cylinder's axis: κ_x = 1/Rc across, 0 along; the answer still checks."""
    text = (PROBLEMS / "tripod-hemicylinder.toml").read_text(encoding="utf-8")
    data = tomllib.loads(text)
    data["fingertip"]["object_curvature"] = True
    problem = build_problem(parse_problem(data))
    flat = load_problem(PROBLEMS / "tripod-hemicylinder.toml")
    for c, f in zip(problem.contacts, flat.contacts, strict=True):
        assert c.fingertip.object_curvature == pytest.approx((1 / 0.03, 0.0), abs=1e-9)
        g = f.fingertip.gamma
        ratio = (1 / (1 / 0.0076 + 1 / 0.03) / 0.0076) ** (1 - g)
        assert c.fingertip.law.c == pytest.approx(f.fingertip.law.c * ratio, rel=1e-12)
    sol = solve(problem)
    assert sol.status == "optimal" and sol.verify(1e-7).ok


def test_the_switch_is_a_boolean_in_the_file():
    data = tomllib.loads(
        PINCH.format(object='shape = "box"\nsize = [0.05, 0.05, 0.05]', r=0.025, switch="")
    )
    data["fingertip"]["object_curvature"] = "yes"
    with pytest.raises(ProblemFileError) as info:
        parse_problem(data)
    assert info.value.key == "fingertip.object_curvature"
    # On a box the switch changes nothing (flat faces).
    on, _ = _pinch('shape = "box"\nsize = [0.05, 0.05, 0.05]', 0.025)
    np.testing.assert_allclose(on, _closed_form(0.0076), rtol=1e-6)


@pytest.mark.slow
def test_problems_from_hand_take_the_curvature_at_each_configuration():
    """A template with the switch on: each configuration's contacts get their own curvature
    (here at the template's q: the same fingertips and the same answer)."""
    from grasp.grasping.build import mounted_hand, problems_from_hand
    from grasp.hands.hand import as_pose

    path = PROBLEMS / "allegro-cylinder-hemicylinder.toml"
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    data["fingertip"]["object_curvature"] = True
    spec = parse_problem(data, path)
    template = build_problem(spec)
    base = as_pose((template.hand["base_position"], template.hand["base_rpy"]))
    hand = mounted_hand(spec)
    (again,) = problems_from_hand(
        template, hand, [template.hand["q"]], spec.object, spec.hand.fingers, base_pose=base
    )
    for a, b in zip(again.contacts, template.contacts, strict=True):
        assert a.fingertip.object_curvature == pytest.approx(b.fingertip.object_curvature, abs=1e-9)
        assert a.fingertip.effective_radius < a.fingertip.radius  # the cylinder is curved
    assert solve(again).objective == pytest.approx(solve(template).objective, rel=1e-9)
