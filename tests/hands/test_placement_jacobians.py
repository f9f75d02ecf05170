"""The placement's residual/Jacobian pairs against central finite differences.

At seeded random configurations near the pre-shape, for the Allegro hand on a sphere and a
box, with hemisphere tips and with a hemicylinder tip: ``jacobian_1`` and ``jacobian_2``
(the analytic Jacobians the least-squares solves use) match the central differences of
``residual_1`` and ``residual_2``, column by column.
"""

import numpy as np
import pytest

from grasp.contact.fingertips import Hemicylinder
from grasp.geometry import Box, Sphere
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


def _setup(obj, tip=None):
    hand = load_hand("allegro_right")
    if tip is not None:
        hand = mount(hand, "index", tip)
    fingers = ("thumb", "index", "middle")
    T = default_base_pose(hand, obj)
    q0 = hand.preshape
    return hand, _Problem(hand, obj, fingers, T, q0, _targets(hand, obj, fingers, T, q0))


CASES = [
    (Sphere(radius=0.03), None),
    (Box(size=(0.05, 0.04, 0.06)), None),
    (Sphere(radius=0.03), Hemicylinder(0.0076, 0.0152, "RTV 1701")),
]


@pytest.mark.parametrize("obj,tip", CASES, ids=["sphere", "box", "sphere-hemicylinder"])
def test_jacobians_match_central_differences(obj, tip):
    hand, prob = _setup(obj, tip)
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
