"""max_disturbance with a hand's joint torque limits: the largest load the motors can hold."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from grasp.grasping.build import load_problem
from grasp.quality import max_disturbance
from grasp.solvers import solve

PROBLEMS = Path(__file__).parents[2] / "problems"


def test_allegro_disturbance_with_torque_limits_is_the_feasibility_edge():
    # the file's friction_safety_factor (1.2, for grasp simulate) off: the scenario measured
    base = load_problem(PROBLEMS / "allegro-sphere.toml")
    problem = dataclasses.replace(
        base, torque_limits=0.12 * base.torque_limits, friction_safety_factor=1.0
    )
    d = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.01])
    w = problem.external_wrenches[0]
    free = max_disturbance(problem, d, budget=20.0, external_wrench=w)
    held = max_disturbance(problem, d, budget=20.0, external_wrench=w, joint_torque_limits=True)
    assert free.status == held.status == "optimal"
    assert held.scale < free.scale  # the motors, not the budget, bind
    # the limits bind on the whole torque: the contacts' part plus the links' weight
    tau = problem.joint_torques(held.wrenches_local) + problem.joint_torque_offset
    assert np.max(np.abs(tau) / problem.torque_limits) == pytest.approx(1.0, abs=1e-6)
    # the grip problem with the same torque limits and budget: held just below, not above
    for factor, status in ((0.999, "optimal"), (1.001, "infeasible")):
        at = dataclasses.replace(
            problem, wrench=w + factor * held.scale * d, mass=0.0, normal_force_budget=20.0
        )
        assert solve(at).status == status
    # a hand problem without torque limits is unchanged by the flag
    plain = dataclasses.replace(problem, torque_limits=None)
    again = max_disturbance(plain, d, budget=20.0, external_wrench=w, joint_torque_limits=True)
    assert again.scale == pytest.approx(free.scale, rel=1e-9)
