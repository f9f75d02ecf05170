"""Link-link and finger-palm collisions: closed forms, Pinocchio's own distances, placement."""

import numpy as np
import pinocchio as pin
import pytest

from grasp.grasping.objects import Box
from grasp.hands import builtin
from grasp.hands.collision import PENETRATION_TOLERANCE, SelfCollisionChecker, self_clearances
from grasp.hands.hand import load_hand
from grasp.hands.placement import (
    _colliding,
    _Problem,
    _targets,
    default_base_pose,
    place_fingertips,
)
from grasp.hands.registry import hands, load_models


def test_gripper_blades_and_tips_meet_in_closed_form():
    h = load_hand("parallel_gripper")
    R = h.tip("left").radius
    t = builtin.GRIPPER_BLADE_THICKNESS
    for a, b in ([0.03, 0.02], [0.005, 0.004]):
        c = self_clearances(h, [a, b])
        # blade inner faces at y = +a and y = -b: the blades are a + b apart; each tip stands
        # R out of its blade's face, so tip-blade is a + b - R and tip-tip a + b - 2R
        assert c[("left_blade", "right_blade")] == pytest.approx(a + b, abs=1e-9)
        assert c[("left_blade", "right_tip")] == pytest.approx(a + b - R, abs=1e-9)
        assert c[("left_tip", "right_tip")] == pytest.approx(a + b - 2 * R, abs=1e-9)
        # the palm and a blade meet at the joint: never a pair
        assert ("palm", "left_blade") not in c
    assert t > 0


@pytest.mark.parametrize("name", ["allegro_right", "trifinger"])
def test_self_distances_match_pinocchios_geometry_pipeline(name):
    h = load_hand(name)
    model, geom, _ = load_models(name)
    checker = SelfCollisionChecker(h)
    link_pieces = [k for k, s in enumerate(checker.shapes) if s.finger is None]
    # the same pieces through pin.computeDistances (its own placements and coal calls)
    gm = pin.GeometryModel()
    index = {}
    for k in link_pieces:
        s = checker.shapes[k]
        index[k] = gm.addGeometryObject(
            pin.GeometryObject(f"g{k}", s.joint_id, s.placement, s.geometry)
        )
    pairs = [(i, j) for i, j in checker.pairs if i in index and j in index]
    for i, j in pairs:
        gm.addCollisionPair(pin.CollisionPair(index[i], index[j]))
    gd = gm.createData()
    for req in gd.distanceRequests:
        req.enable_signed_distance = True
    rng = np.random.default_rng(1)
    for _ in range(3):
        q = rng.uniform(h.lower, h.upper)
        h.forward(q)
        ours = dict(zip(checker.pairs, checker.distances(), strict=True))
        exact = dict(zip(checker.pairs, checker.distances(broad_phase=False), strict=True))
        data = model.createData()
        pin.computeDistances(model, data, gm, gd, q)
        for p, (i, j) in enumerate(pairs):
            ref = gd.distanceResults[p].min_distance
            assert exact[(i, j)] == pytest.approx(ref, abs=1e-6)  # GJK's tolerance
            # the broad phase measures the close pairs and bounds the others from below
            assert ours[(i, j)] <= ref + 1e-6
            if ref < 0.005:
                assert ours[(i, j)] == pytest.approx(ref, abs=1e-6)


def test_self_distance_jacobian_matches_finite_differences():
    h = load_hand("allegro_right")
    checker = SelfCollisionChecker(h)
    # a generic configuration: no two boxes with parallel faces (a kink of the distance)
    q = h.preshape + np.random.default_rng(5).uniform(-0.1, 0.1, h.nq)
    h.forward(q)
    d0, J = checker.distances_and_jacobian()
    measured = np.flatnonzero(np.abs(J).sum(axis=1) > 0)
    assert measured.size > 10
    for k in range(h.nq):
        e = np.zeros(h.nq)
        e[k] = 1e-7
        h.forward(q + e)
        dp = checker.distances(broad_phase=False)
        h.forward(q - e)
        dm = checker.distances(broad_phase=False)
        fd = (dp - dm) / 2e-7
        np.testing.assert_allclose(J[measured, k], fd[measured], atol=2e-5)


def test_placed_grasps_keep_the_hand_apart_from_itself():
    h = load_hand("allegro_right")
    obj = Box((0.05, 0.05, 0.05), position=(0.3, -0.1, 0.5))
    fingers = ("thumb", "index", "middle", "ring")
    T = default_base_pose(h, obj)
    q = place_fingertips(h, obj, fingers, base_pose=T)
    c = self_clearances(h, q)
    worst = min(c, key=c.get)
    assert c[worst] >= -PENETRATION_TOLERANCE, (worst, c[worst])


def test_a_self_collision_is_named_pair_by_pair():
    # the gripper closed on nothing: its tips overlap each other and the other blade
    h = load_hand("parallel_gripper")
    obj = Box((0.01, 0.01, 0.01), position=(0.0, 0.0, builtin.GRIPPER_FINGER_LENGTH))
    fingers = ("left", "right")
    T = default_base_pose(h, obj)
    q0 = np.zeros(2)
    problem = _Problem(h, obj, fingers, T, q0, _targets(h, obj, fingers, T, q0))
    listed = _colliding(problem, problem.parts(q0)["dist"], PENETRATION_TOLERANCE)
    R = h.tip("left").radius
    assert f"left_tip and right_tip (with each other) by {2 * R * 1e3:.2f} mm" in listed
    assert f"left_blade and right_tip (with each other) by {R * 1e3:.2f} mm" in listed


def test_a_mesh_with_interior_vertices_gets_its_true_hull():
    # a 20 mm cube's corners plus 200 points inside it: the hull is the cube, so the
    # distance to a sphere is closed form, in either order (coal's own convex
    # representation keeps the interior points and its support search stalls on them)
    import coal

    from grasp.hands.collision import _convex

    rng = np.random.default_rng(0)
    corners = np.array(
        [[x, y, z] for x in (-0.01, 0.01) for y in (-0.01, 0.01) for z in (-0.01, 0.01)]
    )
    inside = rng.uniform(-0.009, 0.009, (200, 3))
    vertices = np.vstack([inside, corners])
    mesh = coal.BVHModelOBBRSS()
    mesh.beginModel(0, len(vertices))
    mesh.addVertices(vertices)
    mesh.endModel()
    hull = _convex(mesh)
    assert hull.num_points == 8
    req = coal.DistanceRequest()
    req.enable_signed_distance = True
    for _ in range(20):
        R = pin.SE3.Random().rotation
        c = rng.normal(size=3)
        c *= 0.05 / np.linalg.norm(c)
        # the sphere's distance to the cube: |c - clamp(c)| (c in the cube's frame) - r
        local = R.T @ c
        expected = np.linalg.norm(local - np.clip(local, -0.01, 0.01)) - 0.005
        tf, ts = coal.Transform3s(R, np.zeros(3)), coal.Transform3s(np.eye(3), c)
        d1 = coal.distance(hull, tf, coal.Sphere(0.005), ts, req, coal.DistanceResult())
        d2 = coal.distance(coal.Sphere(0.005), ts, hull, tf, req, coal.DistanceResult())
        assert d1 == pytest.approx(expected, abs=1e-7) and d2 == pytest.approx(expected, abs=1e-7)


@pytest.mark.parametrize("name", sorted(hands()))
def test_no_registered_hand_collides_with_itself_at_its_preshape(name):
    h = load_hand(name)
    c = self_clearances(h, h.preshape)
    assert min(c.values()) > 0.0, min(c, key=c.get)
