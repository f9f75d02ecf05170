"""Hemicylinder synthesis on the Allegro hand: line starts, alignment rows, a line-contact grasp.

Real hand (the Allegro right hand), real solvers; each number is compared with a closed
form, a finite difference or the library's own independent line lift-off.
"""

import numpy as np
import pytest
from _fixtures import check_line_contacts

from grasp.geometry import Box, Cylinder, rpy_to_matrix
from grasp.grasping.build import mounted_hand
from grasp.hands.hand import load_hand
from grasp.synthesis import inputs, synthesize
from grasp.synthesis.kinematics import HandOnObject, rotate_rpy
from grasp.synthesis.starts import make_starts, row_direction

HAND = "allegro_right"
FINGERS = ("thumb", "index", "middle")
TIP = {
    "shape": "hemicylinder",
    "radius": 0.012,
    "length": 0.0152,
    "material": "RTV 1701",
    "friction": 0.8,
    "model": "power_law",
}
CYLINDER = Cylinder(radius=0.03, height=0.1, mass=0.1)
BOX = Box(size=(0.05, 0.05, 0.05), mass=0.1)


def _mounted(obj, tip=TIP):
    tables = inputs.tables_from_arguments(HAND, obj, FINGERS, None, tip, 0.012)
    spec = inputs.check_tables(tables)
    return mounted_hand(spec), spec


@pytest.mark.parametrize("obj", [CYLINDER, BOX], ids=["cylinder", "box"])
def test_line_starts_lay_the_finger_row_along_a_line_of_the_object(obj):
    hand, spec = _mounted(obj)
    row = row_direction(hand, FINGERS)
    assert row is not None
    palm = np.asarray(hand.description.palm_normal, dtype=float)
    starts = make_starts(hand, spec.object, 12, spec.gravity, 0, FINGERS)
    axes = spec.object.rotation
    for s in starts:
        R = rpy_to_matrix(s.rpy)
        r, n = R @ row, R @ palm
        if obj.shape == "cylinder":  # row along the axis, palm facing the side
            assert abs(r @ axes[:, 2]) == pytest.approx(1.0, abs=1e-9)
            assert n @ axes[:, 2] == pytest.approx(0.0, abs=1e-9)
        else:  # palm along a face normal, row along an edge of that face
            assert np.max(np.abs(axes.T @ n)) == pytest.approx(1.0, abs=1e-9)
            assert np.max(np.abs(axes.T @ r)) == pytest.approx(1.0, abs=1e-9)
            assert r @ n == pytest.approx(0.0, abs=1e-9)
        # turned about the object's centre: the palm still faces it
        assert (spec.object.origin_world - s.position) @ n > 0.0
    # hemisphere tips: no line starts (the starts as before)
    tip = {k: v for k, v in TIP.items() if k != "length"} | {"shape": "hemisphere"}
    hand2, spec2 = _mounted(obj, tip)
    assert row_direction(hand2, FINGERS) is None
    a = make_starts(hand2, spec2.object, 6, spec2.gravity, 0, FINGERS)
    b = make_starts(hand2, spec2.object, 6, spec2.gravity, 0)
    for s, t in zip(a, b, strict=True):
        np.testing.assert_array_equal(s.rpy, t.rpy)
        np.testing.assert_array_equal(s.position, t.position)


def test_cylinder_alignment_rows_are_b_a_dot_e_theta_and_their_finite_differences():
    hand, spec = _mounted(CYLINDER)
    hob = HandOnObject(hand, spec.object, FINGERS)
    s = make_starts(hand, spec.object, 3, spec.gravity, 0, FINGERS)[1]
    ev = hob.evaluate(s.position, s.rpy, s.q0)
    w = spec.object.rotation[:, 2]
    k = len(FINGERS)
    for j, i in enumerate(hob.cylinders):  # closed form from the evaluated frames
        n = ev.normals[i]
        e = np.cross(w, n)
        e /= np.linalg.norm(e)
        assert ev.line[j] == pytest.approx(0.5 * TIP["length"] * ev.axes[i] @ e, abs=1e-12)
    rows, jac = ev.gap_system()
    assert rows.shape == (k + 2 * hob.cylinders.size,)
    ends = ev.gaps[k:]
    np.testing.assert_allclose(rows[:k], ev.gaps[:k], atol=0)
    np.testing.assert_allclose(rows[k : 2 * k], 0.5 * (ends[0::2] - ends[1::2]), atol=1e-15)
    # the gradient by central differences
    h = 1e-6
    fd = np.zeros_like(ev.line_jac)
    for j in range(ev.x_size):
        d = np.zeros(ev.x_size)
        d[j] = h
        up = hob.evaluate(ev.position + d[:3], rotate_rpy(ev.rpy, d[3:6]), ev.q + d[6:])
        down = hob.evaluate(ev.position - d[:3], rotate_rpy(ev.rpy, -d[3:6]), ev.q - d[6:])
        fd[:, j] = (up.line - down.line) / (2 * h)
    scale = np.abs(fd).max()
    assert scale > 1e-3
    np.testing.assert_allclose(ev.line_jac, fd, atol=1e-7)


def test_allegro_index_and_middle_axes_are_never_parallel():
    """Why no line contact of both on a cylinder's side: their axes stay 4.46° apart.

    Each tip's axis is its flexion axes' direction, turned only by the abduction (about
    the finger's own axis; the index is mounted 5° off the middle): the least angle δ
    between the two, over a grid of both abductions (the other joints do not turn them),
    is 4.46° (both at their lower limit), so one of them is at least δ/2 off a cylinder's
    axis and its ends ``√((r + R)² + b² sin²(δ/2)) − (r + R)`` off the side: more than
    the 1 µm a verified grasp may leave (and ten times the search's 0.1 µm).
    """
    hand = load_hand(HAND)
    model = hand.model
    idx = {model.names[j]: model.joints[j].idx_q for j in range(1, model.njoints)}
    ti, tm = hand.tip("index"), hand.tip("middle")

    def angle(q):
        hand.forward(q)
        ai = hand.data.oMf[ti.frame_id].rotation @ ti.axis
        am = hand.data.oMf[tm.frame_id].rotation @ tm.axis
        return float(np.degrees(np.arccos(min(abs(ai @ am), 1.0))))

    i0, i4 = idx["joint_0.0"], idx["joint_4.0"]
    grid_i = np.linspace(hand.lower[i0], hand.upper[i0], 95)
    grid_m = np.linspace(hand.lower[i4], hand.upper[i4], 95)
    least = np.inf
    for x in grid_i:
        for y in grid_m:
            q = hand.preshape.copy()
            q[i0], q[i4] = x, y
            least = min(least, angle(q))
    assert 4.4 < least < 5.0
    rng = np.random.default_rng(3)  # the flexions (and the other fingers) do not turn them
    for _ in range(20):
        q = rng.uniform(hand.lower, hand.upper)
        p = hand.preshape.copy()
        p[i0], p[i4] = q[i0], q[i4]
        assert angle(q) == pytest.approx(angle(p), abs=1e-9)
    b, r, R = 0.5 * TIP["length"], CYLINDER.radius, TIP["radius"]
    lift = np.hypot(r + R, b * np.sin(np.radians(0.5 * least))) - (r + R)
    assert lift > 1e-6


def test_allegro_hemicylinders_on_a_box_give_a_verified_line_contact_grasp():
    gs = synthesize(
        HAND, BOX, FINGERS, {"gravity": [0, 0, -9.81]}, fingertip=TIP, n_grasps=1, starts=6
    )
    assert gs.found, gs.outcomes
    g = gs.best
    sol = g.solution
    assert sol.status == "optimal" and sol.verify(1e-7).ok
    assert g.objective >= BOX.mass * 9.81 * (1 - 1e-6)  # Σ f_z carries the weight at least
    check_line_contacts(g, FINGERS)  # both axis ends on the face: line contacts
    assert not [w for w in sol.warnings if "touches at a point" in w]
