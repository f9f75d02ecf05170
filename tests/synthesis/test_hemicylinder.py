"""Synthesis with hemicylinder fingertips: the axis-end gap rows, a line contact, the round trip.

Real hands (the built-in parallel gripper), real solvers; each number is compared with a
closed form, a finite difference or grasp solve of the written problem file.
"""

import numpy as np
import pytest
from _fixtures import check_line_contacts, check_round_trip, fd_gap_jacobian

import grasp
from grasp.errors import ValidationError
from grasp.geometry import Box, Cylinder, Sphere
from grasp.grasping.build import build_problem, mounted_hand
from grasp.grasping.problem_file import parse_problem
from grasp.hands.edges import line_lift_off
from grasp.synthesis import inputs, synthesize
from grasp.synthesis.kinematics import HandOnObject, rotate_rpy
from grasp.synthesis.starts import make_starts

MASS, MU, G = 0.1, 0.8, 9.81
BOX = Box(size=(0.04, 0.04, 0.04), mass=MASS)
TIP = {
    "shape": "hemicylinder",
    "radius": 0.0076,
    "length": 0.0152,
    "material": "RTV 1701",
    "friction": MU,
    "model": "power_law",
}
FINGERS = ("left", "right")
CYLINDER = Cylinder(radius=0.02, height=0.08, mass=MASS)


@pytest.fixture(scope="module")
def box_set():
    return synthesize("parallel_gripper", BOX, FINGERS, None, fingertip=TIP, starts=6, max_iter=40)


def _start(obj=BOX):
    tables = inputs.tables_from_arguments("parallel_gripper", obj, FINGERS, None, TIP, 0.0076)
    spec = inputs.check_tables(tables)
    hand = mounted_hand(spec)
    hob = HandOnObject(hand, spec.object, spec.hand.fingers)
    s = make_starts(hand, spec.object, 1, spec.gravity, 0)[0]
    return hand, hob, hob.evaluate(s.position, s.rpy, s.q0)  # any x: the rows are smooth


@pytest.mark.parametrize("obj", [BOX, CYLINDER], ids=["box", "cylinder"])
def test_axis_end_gap_rows_are_the_signed_distance_and_its_finite_differences(obj):
    hand, hob, ev = _start(obj)
    k = len(FINGERS)
    assert ev.gaps.shape == (3 * k,) and ev.gap_jac.shape == (3 * k, ev.x_size)
    rng = np.random.default_rng(5)
    h = 1e-6
    for _ in range(3):
        dx = rng.normal(scale=0.05, size=ev.x_size)
        pos = ev.position + 0.01 * dx[:3]
        rpy = rotate_rpy(ev.rpy, dx[3:6])
        q = np.clip(ev.q + 0.001 * dx[6:], hand.lower, hand.upper)
        e = hob.evaluate(pos, rpy, q)
        # the end rows: d(c ± b a) − R of the tip centres and axes evaluated
        for i, t in enumerate(hob.tips):
            b = 0.5 * t.length
            for j, sign in enumerate((1.0, -1.0)):
                end = e.centres[i] + sign * b * e.axes[i]
                d = float(hob.obj.signed_distance(end)) - t.radius
                assert e.gaps[k + 2 * i + j] == pytest.approx(d, abs=1e-12)
        np.testing.assert_allclose(hob.gaps(pos, rpy, q), e.gaps, atol=1e-12)
        np.testing.assert_allclose(e.gap_jac, fd_gap_jacobian(hob, pos, rpy, q, h), atol=1e-6)
        assert np.abs(e.gap_jac[k:]).max() > 1e-3  # the end rows move with x


def test_gripper_pads_on_a_box_need_less_than_the_placed_grasp_in_a_line_contact(box_set):
    gs = box_set
    assert gs.found, gs.reasons
    best = gs.best
    sol = best.solution
    assert sol.status == "optimal" and sol.verify(1e-7).ok
    # placed from the pre-shape (pads across gravity): friction carries m g, Σ f_z = m g / μ
    tables = inputs.tables_from_arguments("parallel_gripper", BOX, FINGERS, None, TIP, 0.0076)
    placed = grasp.solve(build_problem(parse_problem(tables)))
    assert placed.status == "optimal"
    assert placed.objective == pytest.approx(MASS * G / MU, rel=1e-6)
    # chosen: the pads along gravity, the lower one carries m g, the upper one its least
    # normal force: Σ f_z = m g + 2 f_min < m g / μ (μ < 1)
    f_min = sum(c.normal_force_bounds[0] for c in sol.problem.contacts) / 2
    assert best.objective == pytest.approx(MASS * G + 2 * f_min, rel=1e-6, abs=1e-8)
    assert best.objective <= placed.objective
    n = best.frames[:, :, 2]
    assert abs(n[0, 2]) == pytest.approx(1.0, abs=1e-6)  # pads along gravity
    # a line contact: the patch's long side y on the face, the axis ends on the surface
    check_line_contacts(best, FINGERS)
    assert not [w for w in sol.warnings if "touches at a point" in w or "edge" in w]


def test_hemicylinder_grasp_round_trips_through_toml_and_grasp_solve(box_set, tmp_path, capsys):
    g = box_set.best
    assert g.tables["fingertip"]["shape"] == "hemicylinder"
    assert g.tables["fingertip"]["length"] == TIP["length"]
    check_round_trip(g, tmp_path / "best.toml", capsys, atol=1e-9)


def test_a_hemicylinder_on_a_sphere_is_refused_with_the_reason():
    with pytest.raises(ValidationError, match="straight line on the surface"):
        synthesize("parallel_gripper", Sphere(radius=0.03, mass=0.1), FINGERS, fingertip=TIP)


def test_gripper_pads_on_a_cylinder_lie_along_its_lines():
    gs = synthesize(
        "parallel_gripper", CYLINDER, FINGERS, None, fingertip=TIP, starts=6, max_iter=40
    )
    assert gs.found, gs.reasons
    for g in gs:
        sol = g.solution
        assert sol.status == "optimal" and sol.verify(1e-7).ok
        # least force: m g (pads on the caps, along gravity) or m g / μ (on the side)
        assert g.objective >= MASS * G * (1 - 1e-6)
        spec = parse_problem(g.tables)
        hand = mounted_hand(spec)
        hand.forward(g.q)
        for f in FINGERS:
            tip = hand.tip(f)
            pose = hand.tip_pose_world(f, g.base_pose)
            axis = pose.rotation @ tip.axis
            lift = line_lift_off(spec.object, pose.act(tip.offset), axis, 0.5 * tip.length)
            assert lift <= 1e-6  # the end gaps closed (GAP_TOL 1e-7, then the polish)
        assert not [w for w in sol.warnings if "touches at a point" in w]
    side = [g for g in gs if abs(g.frames[0][2, 2]) < 1e-6]  # contacts on the side
    for g in side:  # the tip axes along the cylinder's axis z (its straight lines)
        assert abs(g.frames[0][:, 1] @ np.array([0.0, 0.0, 1.0])) == pytest.approx(1.0, abs=1e-6)
        assert g.objective == pytest.approx(MASS * G / MU, rel=1e-4)
