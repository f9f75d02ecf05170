"""Where the flat-face patch model stops: edges, and hemicylinders that touch at a point."""

import math
import re
from pathlib import Path

import numpy as np
import pytest
from _fixtures import CROSSED_Q, crossed_allegro_hemicylinder

from grasp.geometry.objects import Box, Cylinder, Sphere
from grasp.grasping.build import load_problem, mounted_hand
from grasp.grasping.problem_file import read_problem_file
from grasp.hands.edges import (
    edge_distance,
    edge_distance_gradient,
    edge_warnings,
    inset_from_edges,
    line_contact_warnings,
    line_lift_off,
)
from grasp.hands.kinematics import contact_kinematics
from grasp.hands.placement import default_base_pose, default_edge_clearance, place_fingertips
from grasp.solvers import solve

PROBLEMS = Path(__file__).parents[2] / "problems"


@pytest.mark.parametrize("theta_deg", [0.0, 5.0, 10.0, 24.0, 60.0])
def test_lift_off_on_a_cylinder_is_the_closed_form(theta_deg):
    # a tip of radius R on the side of a cylinder of radius r, its axis crossing the
    # cylinder's at theta: the ends sit at sqrt((r+R)^2 + (b sin theta)^2) from the axis
    r, R, b = 0.025, 0.012, 0.012
    cyl = Cylinder(radius=r, height=0.2)
    th = math.radians(theta_deg)
    centre = np.array([r + R, 0.0, 0.0])
    axis = np.array([0.0, math.sin(th), math.cos(th)])
    expected = math.hypot(r + R, b * math.sin(th)) - (r + R)
    assert line_lift_off(cyl, centre, axis, b) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("theta_deg", [0.0, 3.0, 30.0])
def test_lift_off_on_a_box_face_is_b_sin_theta(theta_deg):
    box = Box(size=(0.1, 0.1, 0.1))
    R, b = 0.01, 0.012
    th = math.radians(theta_deg)
    centre = np.array([0.0, 0.0, 0.05 + R])  # over the top face's middle
    axis = np.array([math.cos(th), 0.0, math.sin(th)])  # tilted up out of the face
    assert line_lift_off(box, centre, axis, b) == pytest.approx(b * math.sin(th), abs=1e-12)


def test_lift_off_of_a_sphere_grows_with_the_length():
    ball = Sphere(radius=0.035)
    centre = np.array([0.035 + 0.012, 0.0, 0.0])
    short = line_lift_off(ball, centre, [0.0, 0.0, 1.0], 0.005)
    long = line_lift_off(ball, centre, [0.0, 0.0, 1.0], 0.012)
    assert 0.0 < short < long
    assert long == pytest.approx(math.hypot(0.047, 0.012) - 0.047, abs=1e-12)


def test_warnings_name_the_contacts_past_their_limit():
    names = ["a", "b", "c"]
    assert line_contact_warnings(names, [1e-4, 2e-5, None], [5e-5, 5e-5, 1e-4]) == [
        line_contact_warnings(["a"], [1e-4], [5e-5])[0]
    ]
    (w,) = line_contact_warnings(["a"], [1e-4], [5e-5])
    assert w.startswith("a: the hemicylinder touches at a point") and "0.1 mm" in w
    # a contact without force has no indentation: an axis on the surface (to rounding) is
    # still a line contact, one standing a micrometre off is not
    assert line_contact_warnings(["idle"], [7e-18], [0.0]) == []
    assert len(line_contact_warnings(["idle"], [1e-6], [0.0])) == 1
    assert edge_distance(Box(size=(0.1, 0.1, 0.1)), [0.05, 0.0, 0.0]) == pytest.approx(0.05)
    assert edge_distance(Box(size=(0.1, 0.1, 0.1)), [0.05, 0.05, 0.0]) == 0.0
    assert edge_warnings(["x"], [0.001], [0.002]) and not edge_warnings(["x"], [0.003], [0.002])


def _allegro_hemicylinder_as_placed():
    """The bundled allegro-cylinder-hemicylinder with its tips crossing the cylinder
    (:func:`_fixtures.crossed_allegro_hemicylinder`), built."""
    from grasp.grasping.build import build_problem
    from grasp.grasping.problem_file import parse_problem

    return build_problem(parse_problem(*crossed_allegro_hemicylinder()))


def test_allegro_hemicylinders_that_cross_the_cylinder_are_flagged():
    problem = _allegro_hemicylinder_as_placed()
    lifts = problem.hand["line_lift_offs"]
    assert len(lifts) == 3 and all(x is not None and x >= 0.0 for x in lifts)
    sol = solve(problem)
    flagged = {w.split(":")[0] for w in sol.warnings if "touches at a point" in w}
    # each flagged contact stands off by more than its indentation a^2/R, and only those
    for c, lift, fz in zip(problem.contacts, lifts, sol.wrenches_local[0, :, 2], strict=True):
        depth = c.wrench_model.half_width(fz) ** 2 / c.fingertip.radius
        assert (c.name in flagged) == (lift > depth)
    assert {"index", "middle"} <= flagged  # 0.25 and 0.33 mm off: the tips cross
    # the bundled file's own pose lays the axes along the cylinder: no contact is flagged
    laid = load_problem(PROBLEMS / "allegro-cylinder-hemicylinder.toml")
    assert not [w for w in solve(laid).warnings if "touches at a point" in w]
    assert max(laid.hand["line_lift_offs"]) < 3e-5


def test_placement_lays_the_allegro_hemicylinders_along_the_cylinder():
    # the library's own placement of the bundled problem (the file without its pose and
    # joints, at the default base pose): every tip's axis ends nearer the surface than the
    # tip is pressed in (a^2/R at the solved force), so no contact is flagged; with
    # lay_axes=False the placement is the crossed one of the tests above
    import tomllib

    from grasp.grasping.build import build_problem
    from grasp.grasping.problem_file import parse_problem
    from grasp.hands.placement import max_line_lift_off

    path = PROBLEMS / "allegro-cylinder-hemicylinder.toml"
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    for key in ("position", "rpy", "q"):
        data["hand"].pop(key)
    spec = parse_problem(data, path)
    problem = build_problem(spec)
    sol = solve(problem)
    assert sol.is_optimal()
    lifts = problem.hand["line_lift_offs"]
    for c, lift, fz in zip(problem.contacts, lifts, sol.wrenches_local[0, :, 2], strict=True):
        depth = c.wrench_model.half_width(fz) ** 2 / c.fingertip.radius
        assert lift < depth, (c.name, lift, depth)
    assert not [w for w in sol.warnings if "touches at a point" in w]
    # the index and middle stood 0.25 and 0.33 mm off when crossed: a fifth of that at most
    crossed = _allegro_hemicylinder_as_placed().hand["line_lift_offs"]
    assert lifts[1] < 0.2 * crossed[1] and lifts[2] < 0.2 * crossed[2], (lifts, crossed)
    # max_line_lift_off is line_lift_off's largest, at the placed joints
    hand = mounted_hand(spec)
    base = (problem.hand["base_position"], problem.hand["base_rpy"])
    worst = max_line_lift_off(hand, spec.object, spec.hand.fingers, base, problem.hand["q"])
    assert worst == pytest.approx(max(lifts), rel=1e-9)
    q_crossed = place_fingertips(hand, spec.object, spec.hand.fingers, lay_axes=False)
    np.testing.assert_allclose(q_crossed, CROSSED_Q, atol=1e-6)


def test_hemisphere_hands_have_no_line_contact_warning():
    problem = load_problem(PROBLEMS / "allegro-sphere.toml")
    assert problem.hand["line_lift_offs"] == [None, None, None]
    assert not [w for w in solve(problem).warnings if "touches at a point" in w]


TURNED_BOX = Box(size=(0.065, 0.05, 0.04), position=(0.01, -0.02, 0.03), rpy=(0.3, -0.2, 0.6))
TURNED_CYLINDER = Cylinder(radius=0.025, height=0.1, position=(0.0, 0.01, 0.0), rpy=(0.4, 0, 0))


@pytest.mark.parametrize(
    ("obj", "p_object", "t_object"),
    [
        # box: on the +z face, nearest the +x edge; the step is along that face
        (TURNED_BOX, [0.027, 0.005, 0.02], [0.6, 0.8, 0.0]),
        # box: on the -y face, nearest the -z edge
        (TURNED_BOX, [0.01, -0.025, -0.015], [0.0, 0.0, 1.0]),
        # cylinder side, nearer the +z rim; the step is along the axis
        (TURNED_CYLINDER, [0.025, 0.0, 0.04], [0.0, 0.0, 1.0]),
        # cylinder cap, a point 5 mm in from the rim; the step is radial
        (TURNED_CYLINDER, [0.012, 0.016, 0.05], [0.6, 0.8, 0.0]),
    ],
)
def test_edge_distance_gradient_is_its_finite_difference_along_the_face(obj, p_object, t_object):
    p = obj.to_world(p_object).reshape(3)
    t = (obj.rotation @ np.asarray(t_object, dtype=float)).reshape(3)
    d, g = edge_distance_gradient(obj, p)
    assert d == pytest.approx(edge_distance(obj, p))
    h = 1e-6
    fd = (edge_distance(obj, p + h * t) - edge_distance(obj, p - h * t)) / (2 * h)
    assert g @ t == pytest.approx(fd, abs=1e-6)
    assert np.linalg.norm(g) == pytest.approx(1.0)
    assert obj.normal_at(p) @ g == pytest.approx(0.0, abs=1e-12)  # along the face


@pytest.mark.parametrize("obj", [TURNED_BOX, TURNED_CYLINDER])
def test_inset_points_are_on_the_face_and_clear_of_its_edges(obj):
    rng = np.random.default_rng(3)
    clearance = 0.006
    for d in rng.normal(size=(40, 3)):
        p = obj.surface_point(d).reshape(3)
        q = inset_from_edges(obj, p, clearance)
        assert abs(float(obj.signed_distance(q))) < 1e-12  # still on the surface
        assert obj.normal_at(q) @ obj.normal_at(p) == pytest.approx(1.0)  # on the same face
        assert edge_distance(obj, q) >= clearance - 1e-12
        if edge_distance(obj, p) >= clearance:
            np.testing.assert_allclose(q, p, atol=1e-15)  # already clear: unmoved


def test_placement_keeps_trifinger_cube_contacts_off_the_edges(tmp_path):
    # trifinger-cube (cube turned 0.6 rad): the placement that does not look at edges puts
    # f240 on a cube edge; the default one keeps every contact R/2 from every edge, and the
    # grasp there is optimal without an edge warning
    # the bundled file now gives its own placement (position, q; the cube turned 0.3 rad for
    # the six-direction protocol): back to the placed cube this test was measured on
    text = (PROBLEMS / "trifinger-cube.toml").read_text(encoding="utf-8")
    text, n = re.subn(r"^(position|q) = .*\n", "", text, flags=re.MULTILINE)
    text = text.replace("rpy = [0.0, 0.0, 0.3]\n", "rpy = [0.0, 0.0, 0.6]\n", 1)
    assert n == 2 and "rpy = [0.0, 0.0, 0.6]" in text
    path = tmp_path / "trifinger-cube-placed.toml"
    path.write_text(text, encoding="utf-8")
    spec = read_problem_file(path)
    hand = mounted_hand(spec)
    obj, fingers = spec.object, spec.hand.fingers
    base = default_base_pose(hand, obj)
    clearance = default_edge_clearance(hand.tip(fingers[0]))
    assert clearance == pytest.approx(0.5 * 0.0095)

    def distances(q):
        kin = contact_kinematics(hand, q, obj, fingers, base_pose=base)
        assert np.max(np.abs(kin.gaps)) <= 1e-4
        return [edge_distance(obj, c.point_world) for c in kin.contacts]

    old = distances(place_fingertips(hand, obj, fingers, base_pose=base, avoid_edges=False))
    assert min(old) < 1e-6  # the old placement: a contact on an edge
    new = distances(place_fingertips(hand, obj, fingers, base_pose=base))
    assert min(new) >= clearance - 1e-4  # the accepted hinge tolerance is 0.1 mm
    sol = solve(load_problem(path))
    assert sol.status == "optimal"
    assert not [w for w in sol.warnings if "edge of the object" in w]
    np.testing.assert_allclose(
        sol.problem.hand["edge_distances"], new, atol=1e-9
    )  # the solution's own check sees the same contacts


@pytest.mark.parametrize("obj", [TURNED_BOX, TURNED_CYLINDER])
def test_edge_distance_of_surface_points_is_the_closed_form(obj):
    """Box: the least of ``h_i − |p_i|`` over the face's two axes; cylinder side: ``H/2 − |z|``,
    cap: ``r − ρ``; the batched ``edge_depth`` of the same points gives the same numbers."""
    from grasp.hands.edges import edge_depth

    rng = np.random.default_rng(7)
    pts = np.array([obj.surface_point(d).reshape(3) for d in rng.normal(size=(60, 3))])
    depth, grad = edge_depth(obj, pts)
    for p, dd, gg in zip(pts, depth, grad, strict=True):
        c = obj.to_object(p).reshape(3)
        if obj.shape == "box":
            h = 0.5 * np.asarray(obj.size)
            face = int(np.argmin(np.abs(h - np.abs(c))))
            want = min(h[k] - abs(c[k]) for k in range(3) if k != face)
        else:
            rho = math.hypot(c[0], c[1])
            on_side = abs(rho - obj.radius) < 1e-12
            want = 0.5 * obj.height - abs(c[2]) if on_side else obj.radius - rho
        d, g = edge_distance_gradient(obj, p)
        assert d == pytest.approx(want, abs=1e-12)
        assert edge_distance(obj, p) == d
        assert dd == pytest.approx(d, abs=1e-15)
        np.testing.assert_allclose(gg, g, atol=1e-15)


def test_edge_depth_on_a_mesh_is_the_crease_distance_of_the_closest_point():
    """One closest-point query (``project``) against the two-step route: point, then crease."""
    import trimesh

    from grasp.geometry.mesh import MeshObject
    from grasp.hands.edges import edge_depth

    tm = trimesh.creation.box(extents=(0.04, 0.06, 0.08))
    mesh = MeshObject(tm.vertices, tm.faces, position=(0.1, -0.02, 0.2), rpy=(0.3, -0.2, 0.5))
    rng = np.random.default_rng(9)
    centres = mesh.to_world(rng.uniform(-0.05, 0.05, size=(40, 3)))  # inside and outside
    d, g = edge_depth(mesh, centres)
    d2, g2 = mesh.crease_distance(mesh.closest_point(centres))
    np.testing.assert_allclose(d, d2, rtol=0, atol=1e-12)
    off = d > 1e-9  # on a crease the direction is rounding noise (either route)
    np.testing.assert_allclose(g[off], g2[off], rtol=0, atol=1e-9)
    assert np.all(d >= 0) and np.sum(off) >= 10 and np.sum(~off) >= 5
