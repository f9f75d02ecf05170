"""The search's batched point evaluation against the library's own checkers (no mocks).

:meth:`HandOnObject.evaluate_many` reads Pinocchio's joint placements and ``data.J`` once
per point and builds everything else for all points together; these tests hold its
clearances, their rows and the contact Jacobians to the one-point library routines
(:class:`CollisionChecker`, :class:`SelfCollisionChecker`, ``pin.getFrameJacobian``) at
placed starts of the Allegro hand and at points around them.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from grasp.geometry import Box, Cylinder, Sphere
from grasp.grasping.build import mounted_hand
from grasp.hands.collision import CollisionChecker, SelfCollisionChecker
from grasp.synthesis import inputs
from grasp.synthesis.kinematics import SELF_ROWS_BELOW, HandOnObject, rotate_rpy
from grasp.synthesis.search import Search
from grasp.synthesis.starts import make_starts

TIP = {"shape": "hemisphere", "radius": 0.012, "material": "RTV 1701", "friction": 0.8}
FINGERS = ("thumb", "index", "middle", "ring")
OBJECTS = {
    "sphere": Sphere(radius=0.035, mass=0.1),
    "cylinder": Cylinder(radius=0.03, height=0.1, mass=0.1),
    "box": Box(size=(0.05, 0.05, 0.05), mass=0.1),
}


def _points(obj, n_starts=3, per_start=3, seed=0):
    tables = inputs.tables_from_arguments(
        "allegro_right", obj, FINGERS, {"gravity": [0.0, 0.0, -9.81]}, TIP, 0.012
    )
    spec = inputs.check_tables(tables)
    hand = mounted_hand(spec)
    hob = HandOnObject(hand, spec.object, FINGERS, np.full(len(FINGERS), 0.004))
    search = Search(hand, hob, inputs.template(spec), hand.description.torque_limits(None), None)
    rng = np.random.default_rng(seed)
    xs = []
    placed = 0
    for s in make_starts(hand, spec.object, 4 * n_starts, spec.gravity, 0):
        ev = search.place(s, FINGERS).ev
        if ev is None or placed == n_starts:  # a start out of reach: no point there
            continue
        placed += 1
        xs.append((ev.position, ev.rpy, ev.q))
        for _ in range(per_start):
            dx = rng.normal(scale=0.03, size=ev.x_size)
            q = np.clip(ev.q + dx[6:], hand.lower, hand.upper)
            xs.append((ev.position + 0.005 * dx[:3], rotate_rpy(ev.rpy, 0.2 * dx[3:6]), q))
    assert placed == n_starts
    return hand, hob, xs


@pytest.mark.parametrize("name", list(OBJECTS))
def test_batched_clearances_and_rows_are_the_library_checkers(name):
    """Distances to 1e-12 m, rows to 1e-9 (apart pairs), tip Jacobians to 1e-12."""
    hand, hob, xs = _points(OBJECTS[name])
    evs = hob.evaluate_many(xs)
    alone = [hob.evaluate(*x) for x in xs[:3]]  # one point per call: the same numbers
    for a, e in zip(alone, evs, strict=False):
        np.testing.assert_allclose(a.clear, e.clear, rtol=0, atol=1e-15)
        np.testing.assert_allclose(a.clear_jac, e.clear_jac, rtol=0, atol=1e-12)
    checker = SelfCollisionChecker(hand)
    rows_seen = {"object": 0, "self": 0}
    for (pos, _, q), e in zip(xs, evs, strict=True):
        T = e.base_pose
        hand.forward(q)
        # the contacts' Jacobians: the distal links' frame Jacobians shifted to the points
        for i, tip in enumerate(hob.tips):
            J = pin.getFrameJacobian(hand.model, hand.data, tip.frame_id, pin.LOCAL_WORLD_ALIGNED)
            p_b = T.actInv(e.points[i])
            o_b = hand.data.oMf[tip.frame_id].translation
            lin = T.rotation @ (J[:3] - pin.skew(p_b - o_b) @ J[3:])
            np.testing.assert_allclose(
                e.jac_point[i], np.vstack([lin, T.rotation @ J[3:]]), atol=1e-12
            )
        # link-object: coal's witnesses of the library checker, rows in x = (p_b, θ_b, q)
        m = e.n_object_shapes
        cc = CollisionChecker(hand, hob.obj, T, FINGERS)
        d, p, nrm = cc.witnesses()
        _, dq = cc.distances_and_jacobian()
        near = e.clear[:m] < 0.005
        np.testing.assert_allclose(e.clear[:m][near], d[near], rtol=0, atol=1e-12)
        assert np.all(e.clear[:m][~near] <= d[~near] + 1e-12)  # far shapes: a lower bound
        for j in np.flatnonzero((d < SELF_ROWS_BELOW) & (d > 1e-6)):
            row = np.concatenate([-nrm[j], -np.cross(p[j] - pos, nrm[j]), dq[j]])
            np.testing.assert_allclose(e.clear_jac[j], row, rtol=0, atol=1e-9)
            rows_seen["object"] += 1
        # self: every pair measured by the library checker (no broad phase)
        ds, dsq = checker.distances_and_jacobian(broad_phase=False)
        ours, ours_jac = e.clear[m : m + ds.size], e.clear_jac[m : m + ds.size]
        close = ours < 0.005
        np.testing.assert_allclose(ours[close], ds[close], rtol=0, atol=1e-12)
        assert np.all(ours[~close] <= ds[~close] + 1e-12)
        for k in np.flatnonzero((ds < SELF_ROWS_BELOW) & (ds > 1e-6)):
            np.testing.assert_allclose(ours_jac[k, :6], 0.0, atol=0)
            np.testing.assert_allclose(ours_jac[k, 6:], dsq[k], rtol=0, atol=1e-9)
            rows_seen["self"] += 1
        far = (ds >= SELF_ROWS_BELOW) | (ours >= SELF_ROWS_BELOW)
        assert not np.any(ours_jac[far])
    assert rows_seen["object"] > 0 and rows_seen["self"] > 0, rows_seen
