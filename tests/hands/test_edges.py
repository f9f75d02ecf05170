"""Where the flat-face patch model stops: edges, and hemicylinders that touch at a point."""

import math
from pathlib import Path

import numpy as np
import pytest

from grasp.geometry.objects import Box, Cylinder, Sphere
from grasp.grasping.build import load_problem
from grasp.hands.edges import (
    edge_distance,
    edge_warnings,
    line_contact_warnings,
    line_lift_off,
)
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
    assert edge_distance(Box(size=(0.1, 0.1, 0.1)), [0.05, 0.0, 0.0]) == pytest.approx(0.05)
    assert edge_distance(Box(size=(0.1, 0.1, 0.1)), [0.05, 0.05, 0.0]) == 0.0
    assert edge_warnings(["x"], [0.001], [0.002]) and not edge_warnings(["x"], [0.003], [0.002])


def test_allegro_hemicylinders_that_cross_the_cylinder_are_flagged():
    problem = load_problem(PROBLEMS / "allegro-cylinder-hemicylinder.toml")
    lifts = problem.hand["line_lift_offs"]
    assert len(lifts) == 3 and all(x is not None and x >= 0.0 for x in lifts)
    sol = solve(problem)
    flagged = {w.split(":")[0] for w in sol.warnings if "touches at a point" in w}
    # each flagged contact stands off by more than its indentation a^2/R, and only those
    for c, lift, fz in zip(problem.contacts, lifts, sol.wrenches_local[0, :, 2], strict=True):
        depth = c.wrench_model.half_width(fz) ** 2 / c.fingertip.radius
        assert (c.name in flagged) == (lift > depth)
    assert {"index", "middle"} <= flagged  # 0.25 and 0.33 mm off: the placement crosses


def test_hemisphere_hands_have_no_line_contact_warning():
    problem = load_problem(PROBLEMS / "allegro-sphere.toml")
    assert problem.hand["line_lift_offs"] == [None, None, None]
    assert not [w for w in solve(problem).warnings if "touches at a point" in w]
