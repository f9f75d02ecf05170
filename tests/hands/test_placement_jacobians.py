"""The placement's residual/Jacobian pairs against central finite differences.

At seeded random configurations near the pre-shape, for the Allegro hand on a sphere and a
box, with hemisphere tips and with a hemicylinder tip (on a box also with the axis-end rows
that lay its axis along the surface, and those rows alone on a cylinder): ``jacobian_1`` and
``jacobian_2``
(the analytic Jacobians the least-squares solves use) match the central differences of
``residual_1`` and ``residual_2``, column by column.
"""

import numpy as np
import pytest

from grasp.contact.fingertips import Hemicylinder
from grasp.geometry import Box, Cylinder, Sphere
from grasp.hands.hand import load_hand, mount
from grasp.hands.placement import _Problem, _targets, default_base_pose

STEP = 1e-7  # rad


def _fd(fun, q, step=STEP):
    cols = []
    for j in range(len(q)):
        dq = np.zeros_like(q)
        dq[j] = step
        cols.append((fun(q + dq) - fun(q - dq)) / (2.0 * step))
    return np.column_stack(cols)


def _setup(obj, tip=None, lines=False):
    hand = load_hand("allegro_right")
    if tip is not None:
        hand = mount(hand, "index", tip)
    fingers = ("thumb", "index", "middle")
    T = default_base_pose(hand, obj)
    q0 = hand.preshape
    targets = _targets(hand, obj, fingers, T, q0)
    return hand, _Problem(hand, obj, fingers, T, q0, targets, lines=lines)


HEMI = Hemicylinder(0.0076, 0.0152, "RTV 1701")
CASES = [
    (Sphere(radius=0.03), None, False),
    (Box(size=(0.05, 0.04, 0.06)), None, False),
    (Sphere(radius=0.03), HEMI, False),
    (Box(size=(0.05, 0.04, 0.06)), HEMI, True),
]
IDS = ["sphere", "box", "sphere-hemicylinder", "box-hemicylinder"]
#: A cylinder lying across the finger row, as in allegro-cylinder-hemicylinder.
LYING = Cylinder(0.025, 0.2, rpy=(1.5707963267948966, 0.0, 0.0))


@pytest.mark.parametrize("obj,tip,lines", CASES, ids=IDS)
def test_jacobians_match_central_differences(obj, tip, lines):
    hand, prob = _setup(obj, tip, lines)
    # the axis-end rows: two per hemicylinder where a line contact exists (box, cylinder)
    assert prob.parts(hand.preshape)["end"].size == (2 if lines else 0)
    rng = np.random.default_rng(7)
    for _ in range(3):
        q = np.clip(
            hand.preshape + rng.uniform(-0.15, 0.15, hand.preshape.size), hand.lower, hand.upper
        )
        q_ref = np.clip(q + rng.uniform(-0.05, 0.05, q.size), hand.lower, hand.upper)
        for res, jac in (
            (prob.residual_1, prob.jacobian_1(q)),
            (lambda x, q_ref=q_ref: prob.residual_2(x, q_ref), prob.jacobian_2(q, q_ref)),
        ):
            fd = _fd(res, q)
            assert jac.shape == fd.shape
            scale = np.maximum(np.abs(fd), np.abs(jac)).max(axis=1, keepdims=True) + 1e-6
            err = np.abs(jac - fd) / scale
            assert err.max() < 1e-4, (np.unravel_index(err.argmax(), err.shape), err.max())


@pytest.mark.parametrize("obj", [Box(size=(0.05, 0.04, 0.06)), LYING], ids=["box", "cylinder"])
def test_axis_end_rows_match_central_differences(obj):
    # d(c ± b u) − R of each hemicylinder's axis ends and n(end) · J_end: the rows alone
    # (on a cylinder the whole residual's gap and link-distance rows have kinks near these
    # configurations, beyond the 1e-4 the test above asks)
    hand, prob = _setup(obj, HEMI, lines=True)
    rng = np.random.default_rng(11)
    for _ in range(3):
        q = np.clip(
            hand.preshape + rng.uniform(-0.15, 0.15, hand.preshape.size), hand.lower, hand.upper
        )
        jac = prob.parts(q)["dend"].copy()
        fd = _fd(lambda x: prob.parts(x)["end"].copy(), q)
        assert jac.shape == fd.shape == (2, q.size)
        np.testing.assert_allclose(jac, fd, atol=1e-6 * np.abs(fd).max())


def test_no_axis_end_rows_on_a_sphere():
    # a sphere holds no straight line: the rows that lay the axis along the surface are
    # left out, so the placement on a sphere solves what it solved before
    hand, lines = _setup(Sphere(radius=0.03), HEMI, lines=True)
    _, plain = _setup(Sphere(radius=0.03), HEMI)
    q = hand.preshape
    assert lines.line_weight == 0.0 and lines.parts(q)["end"].size == 0
    np.testing.assert_array_equal(lines.residual_1(q), plain.residual_1(q))
    np.testing.assert_array_equal(lines.residual_2(q, q), plain.residual_2(q, q))
