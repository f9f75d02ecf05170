"""The links' weight at the joints: against RNEA and the potential energy, and in problems."""

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from grasp.errors import KinematicsError
from grasp.grasping.build import build_problem, load_problem
from grasp.grasping.problem_file import read_problem_file
from grasp.hands.gravity import contact_torque_limits, gravity_torques
from grasp.hands.hand import load_hand
from grasp.solvers import solve

PROBLEMS = Path(__file__).parents[2] / "problems"
G = np.array([0.0, 0.0, -9.81])


def potential_energy(h, q, R_base):
    """V = -Σ m_i g_world · p_com,i, composed from each body's inertia by hand [J]."""
    h.forward(q)
    V = 0.0
    for j in range(1, h.model.njoints):
        inertia = h.model.inertias[j]
        p = R_base @ h.data.oMi[j].act(inertia.lever)
        V -= inertia.mass * float(G @ p)
    return V


@pytest.mark.parametrize("name", ["allegro_right", "trifinger", "panda_hand"])
def test_gravity_torques_match_rnea_and_the_potential_energy(name):
    h = load_hand(name)
    rng = np.random.default_rng(7)
    for _ in range(3):
        q = rng.uniform(h.lower, h.upper)
        rpy = rng.uniform(-math.pi, math.pi, 3)
        base = pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array([0.1, -0.2, 0.3]))
        tau = gravity_torques(h, q, base, G)
        # RNEA at zero velocity and acceleration, gravity in the base frame
        model = pin.Model(h.model)
        model.gravity = pin.Motion(base.rotation.T @ G, np.zeros(3))
        zero = np.zeros(h.nq)
        np.testing.assert_allclose(
            tau, pin.rnea(model, model.createData(), q, zero, zero), atol=1e-12
        )
        # g(q) = dV/dq, by central differences of the potential energy
        fd = np.zeros(h.nq)
        for k in range(h.nq):
            e = np.zeros(h.nq)
            e[k] = 1e-6
            fd[k] = (
                potential_energy(h, q + e, base.rotation)
                - potential_energy(h, q - e, base.rotation)
            ) / 2e-6
        np.testing.assert_allclose(tau, fd, atol=1e-7)
    # the shared model keeps its own gravity
    assert np.allclose(h.model.gravity.linear, [0.0, 0.0, -9.81])


def test_turning_the_base_upside_down_flips_the_gravity_torques():
    h = load_hand("allegro_right")
    q = h.preshape
    up = gravity_torques(h, q, None, G)
    down = gravity_torques(h, q, pin.SE3(pin.rpy.rpyToMatrix(math.pi, 0.0, 0.0), np.zeros(3)), G)
    np.testing.assert_allclose(down, -up, atol=1e-12)
    assert np.abs(up).max() > 1e-3  # the fingers' weight loads the joints


def test_problem_limits_apply_to_the_sum_of_contact_and_gravity_torques():
    problem = load_problem(PROBLEMS / "trifinger-cube.toml")
    sol = solve(problem)
    assert sol.status == "optimal" and sol.verify(1e-7).ok
    d = sol.to_dict()
    tau_c = np.array(d["joint_torques_contact"])
    tau_g = np.array(d["joint_torques_gravity"])
    hardware = np.array(problem.hand["torque_limits_hardware"])
    np.testing.assert_allclose(d["joint_torques_total"], tau_c + tau_g, atol=1e-15)
    np.testing.assert_allclose(tau_c, d["joint_torques"], atol=1e-15)
    assert np.all(np.abs(tau_c + tau_g) <= hardware + 1e-9)
    # the limits are the hardware's, applied to the sum: contact bounds shifted by -τ_g
    np.testing.assert_allclose(problem.torque_limits, hardware, atol=1e-15)
    np.testing.assert_allclose(problem.joint_torque_offset, tau_g, atol=1e-15)
    lo, hi = problem.torque_bounds
    np.testing.assert_allclose(lo, -hardware - tau_g, atol=1e-15)
    np.testing.assert_allclose(hi, hardware - tau_g, atol=1e-15)
    # recomputed independently from the placed configuration
    h = load_hand("trifinger")
    base = pin.SE3(
        pin.rpy.rpyToMatrix(*problem.hand["base_rpy"]), np.array(problem.hand["base_position"])
    )
    np.testing.assert_allclose(tau_g, gravity_torques(h, problem.hand["q"], base, G), atol=1e-12)


def test_gravity_torques_can_be_switched_off():
    spec = read_problem_file(PROBLEMS / "trifinger-cube.toml")
    from dataclasses import replace

    off = replace(spec, hand=replace(spec.hand, gravity_torques=False))
    problem = build_problem(off)
    assert problem.hand["joint_torques_gravity"] == [0.0] * 9
    assert problem.joint_torque_offset is None
    np.testing.assert_allclose(problem.torque_limits, 0.36)


def test_a_hand_that_cannot_hold_its_links_says_which_joints():
    h = load_hand("trifinger")
    tau_g = gravity_torques(h, h.preshape, None, G)
    with pytest.raises(KinematicsError) as e:
        contact_torque_limits(h, np.full(9, 0.05), tau_g)
    assert "finger_base_to_upper_joint_0" in str(e.value) and "gravity_torques" in str(e.value)
