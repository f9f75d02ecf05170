"""The Franka hand and TriFinger: kinematics against the URDF by hand, placement, problems."""

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from grasp.grasping.build import load_problem
from grasp.grasping.objects import Box, Cylinder, Sphere
from grasp.hands.collision import PENETRATION_TOLERANCE, link_clearances
from grasp.hands.hand import load_hand
from grasp.hands.kinematics import contact_kinematics
from grasp.hands.more import TRIFINGER_HEIGHT, TRIFINGER_RADIUS
from grasp.hands.placement import GAP_TOLERANCE, default_base_pose, place_fingertips
from grasp.hands.registry import description_files, hand, hands, load_models
from grasp.solvers import solve

PROBLEMS = Path(__file__).parents[2] / "problems"


def rot(axis, angle):
    c, s = math.cos(angle), math.sin(angle)
    x, y, z = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    return np.eye(3) + s * K + (1 - c) * K @ K


def hom(R=None, t=(0, 0, 0)):
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = np.eye(3) if R is None else R, t
    return T


def trifinger_tip_by_hand(theta_deg, q):
    """finger_edu.urdf's chain composed by hand (numbers read off the URDF's joints)."""
    Rz = rot((0, 0, 1), math.radians(theta_deg))
    T = hom(Rz, Rz @ np.array([0.0, TRIFINGER_RADIUS, TRIFINGER_HEIGHT]))
    T = T @ hom(t=(0, 0, 0.283))  # base_to_finger
    T = T @ hom(rot((-1, 0, 0), q[0]))  # finger_base_to_upper_joint, axis -x
    T = T @ hom(t=(0, -0.014, 0)) @ hom(rot((0, 1, 0), q[1]))  # upper_to_middle, axis y
    T = T @ hom(t=(0, -0.03745, -0.16)) @ hom(rot((0, 1, 0), q[2]))  # middle_to_lower
    return T @ hom(t=(0, -0.008, -0.16))  # lower_to_tip (fixed)


def test_new_hands_are_registered_with_their_files():
    assert {"panda_hand", "trifinger"} <= set(hands())
    for name in ("panda_hand", "trifinger"):
        files = description_files(name)
        assert any(f.suffix == ".urdf" for f in files)
        for f in files:
            assert f.is_file(), f
        text = (Path(__file__).parents[2] / hand(name).readme).read_text()
        assert "Licence" in text and "State of the citation" in text


def test_trifinger_kinematics_match_the_urdf_chain_by_hand():
    h = load_hand("trifinger")
    assert h.nq == 9
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(h.lower, h.upper)
        h.forward(q)
        for k, theta in enumerate((0, 120, 240)):
            T = trifinger_tip_by_hand(theta, q[3 * k : 3 * k + 3])
            M = h.data.oMf[h.tip(f"f{theta}").frame_id]
            np.testing.assert_allclose(M.translation, T[:3, 3], atol=1e-12)
            np.testing.assert_allclose(M.rotation, T[:3, :3], atol=1e-12)


def test_trifinger_fingers_are_120_degrees_apart():
    h = load_hand("trifinger")
    h.forward(np.zeros(9))
    tips = np.array([h.tip_centre_world(f, pin.SE3.Identity()) for f in h.fingers])
    R = rot((0, 0, 1), 2 * math.pi / 3)
    np.testing.assert_allclose(R @ tips[0], tips[1], atol=1e-12)
    np.testing.assert_allclose(R @ tips[1], tips[2], atol=1e-12)


def test_panda_pads_follow_the_prismatic_joints():
    # the pad's inner face: (0, 7.58 mm - 15.2 mm / 2, 45.25 mm) in the finger frame, which
    # sits 58.4 mm above the hand frame and moves along +y (left) or -y (right)
    h = load_hand("panda_hand")
    model, _, _ = load_models("panda_hand")
    for q in ([0.0, 0.0], [0.01, 0.03], [0.04, 0.02]):
        h.forward(q)
        left = h.data.oMf[h.tip("left").frame_id]
        right = h.data.oMf[h.tip("right").frame_id]
        face = 0.00758 - 0.0076
        np.testing.assert_allclose(left.translation, [0, q[0] + face, 0.0584 + 0.04525], atol=1e-12)
        np.testing.assert_allclose(
            right.translation, [0, -q[1] - face, 0.0584 + 0.04525], atol=1e-12
        )
        np.testing.assert_allclose(left.rotation[:, 2], [0, -1, 0], atol=1e-12)
        np.testing.assert_allclose(right.rotation[:, 2], [0, 1, 0], atol=1e-12)
    assert model.upperPositionLimit.tolist() == [0.04, 0.04]


@pytest.mark.parametrize(
    "obj", [Box((0.04, 0.04, 0.04)), Cylinder(0.015, 0.06, rpy=(0.0, 0.0, 0.0))], ids=str
)
def test_panda_closes_on_the_object_in_closed_form(obj):
    h = load_hand("panda_hand")
    T = default_base_pose(h, obj)
    q = place_fingertips(h, obj, ("left", "right"), base_pose=T)
    half = obj.support_distance(np.array([0.0, 1.0, 0.0]))
    R = h.tip("left").radius
    face = 0.00758 - 0.0076
    np.testing.assert_allclose(q, half + R - face, atol=GAP_TOLERANCE)
    ck = contact_kinematics(h, q, obj, ("left", "right"), T)
    assert np.all(np.abs(ck.gaps) <= GAP_TOLERANCE)
    clear = link_clearances(h, q, obj, T, fingers=("left", "right"))
    assert min(clear.values()) >= -PENETRATION_TOLERANCE


@pytest.mark.parametrize("obj", [Box((0.065, 0.065, 0.065)), Sphere(0.035)], ids=str)
def test_trifinger_places_three_tips_on_the_object(obj):
    h = load_hand("trifinger")
    fingers = ("f0", "f120", "f240")
    T = default_base_pose(h, obj)
    q = place_fingertips(h, obj, fingers, base_pose=T)
    assert h.within_limits(q)
    ck = contact_kinematics(h, q, obj, fingers, T)
    assert np.all(np.abs(ck.gaps) <= GAP_TOLERANCE)
    assert all(c.on_pad for c in ck.contacts)
    clear = link_clearances(h, q, obj, T, fingers=fingers)
    assert min(clear.values()) >= -PENETRATION_TOLERANCE
    # each tip touches the object on its own side: horizontal normals spread around
    n = np.array([c.normal_world for c in ck.contacts])
    horizontal = n[:, :2] / np.linalg.norm(n[:, :2], axis=1)[:, None]
    cosines = horizontal @ horizontal.T
    assert np.all(cosines[np.triu_indices(3, 1)] < 0.1)


@pytest.mark.parametrize("name", ["panda-box.toml", "trifinger-cube.toml"])
def test_bundled_problems_of_the_new_hands_hold_the_object(name):
    problem = load_problem(PROBLEMS / name)
    sol = solve(problem)
    assert sol.status == "optimal" and sol.verify(1e-7).ok
    # the grip carries the weight: a second method agrees on the optimum
    check = solve(problem, method="ipopt")
    assert check.status == "optimal"
    assert check.objective == pytest.approx(sol.objective, rel=1e-4)
    assert np.all(np.abs(sol.joint_torques) <= problem.torque_limits + 1e-9)


def test_panda_fingers_are_coupled_as_in_the_urdf():
    """One motor drives both fingers (URDF <mimic>): q2 = q1 and one actuator torque τ1 + τ2."""
    h = load_hand("panda_hand")
    assert h.description.mimic == (("panda_finger_joint2", "panda_finger_joint1", 1.0, 0.0),)
    assert h.description.actuated_joints == ("panda_finger_joint1",)
    # an object off the hand's centre plane: placement still keeps the fingers symmetric
    obj = Box((0.04, 0.04, 0.04), position=(0.0, 0.004, 0.0))
    q = place_fingertips(h, obj, ("left", "right"), base_pose=default_base_pose(h, obj))
    assert q[1] == pytest.approx(q[0], abs=1e-12)
    problem = load_problem(PROBLEMS / "panda-box.toml")
    sol = solve(problem)
    assert sol.status == "optimal"
    assert problem.torque_limits.tolist() == [140.0]  # 2 x 70 N on the pair
    # closed form: each prismatic finger joint carries its contact's normal force (the
    # tangential forces are across its axis), and the one actuator carries their sum
    assert len(sol.joint_torques) == 1
    assert sol.joint_torques[0] == pytest.approx(-sol.objective, rel=1e-9)
