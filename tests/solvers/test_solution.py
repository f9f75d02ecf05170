"""Solution records: self-verification and the grasp solve --json fields (docs/formats.md)."""

import dataclasses
import json

import numpy as np
import pytest

from grasp.contact.fingertips import Hemicylinder, Hemisphere
from grasp.grasping.problem import Contact, GraspProblem, pinch
from grasp.solvers import solve

TIP = Hemisphere(0.0076, "RTV 23")
CONTACT_KEYS = {
    "name",
    "point",
    "frame",
    "model",
    "friction",
    "wrench_local",
    "normal_force",
    "half_width",
    "half_length",
    "torsion_limit",
}


def _plain(x):
    if isinstance(x, dict):
        return all(isinstance(k, str) and _plain(v) for k, v in x.items())
    if isinstance(x, list):
        return all(_plain(v) for v in x)
    return x is None or type(x) in (bool, int, float, str)


def test_to_dict_has_interface_fields_and_plain_types():
    p = pinch(0.04, model="power_law", fingertip=TIP, mass=0.05, wrench=[0, 0, 0, 0.01, 0, 0])
    d = solve(p).to_dict()
    assert {"status", "message", "objective", "object", "contacts", "residuals"} <= set(d)
    assert set(d["object"]) == {"origin", "external_wrench"}
    assert set(d["residuals"]) == {"equilibrium", "contact", "torque"}
    for c in d["contacts"]:
        assert CONTACT_KEYS <= set(c)
        assert len(c["wrench_local"]) == 6 and len(c["frame"]) == 3
        assert c["half_length"] is None
        assert c["torsion_limit"] > 0
    assert _plain(d)
    assert json.loads(json.dumps(d)) == d


def test_hand_fields_and_hemicylinder_half_length():
    cyl = Hemicylinder(0.0076, 0.0152, "RTV 23")
    base = pinch(0.04, model="power_law", fingertip=cyl)
    rng = np.random.default_rng(0)
    contacts = [
        Contact(
            c.name,
            c.point_world,
            c.frame_world,
            1.0,
            model="power_law",
            fingertip=cyl,
            jacobian=rng.normal(0, 0.05, (6, 3)),
        )
        for c in base.contacts
    ]
    p = GraspProblem(
        contacts, mass=0.05, torque_limits=[1.0, 1.0, 1.0], hand={"name": "test", "q": np.zeros(3)}
    )
    sol = solve(p)
    assert sol.status == "optimal", sol.message
    d = sol.to_dict()
    assert len(d["joint_torques"]) == 3 and d["torque_limits"] == [1.0, 1.0, 1.0]
    assert d["hand"]["q"] == [0.0, 0.0, 0.0]
    assert d["contacts"][0]["half_length"] == pytest.approx(0.0076)
    tau = sum(
        c.jacobian.T @ p.world_wrench(i, sol.wrenches_local[0, i]) for i, c in enumerate(p.contacts)
    )
    np.testing.assert_allclose(sol.joint_torques, tau, atol=1e-14)
    assert _plain(d)


def test_verify_catches_a_tampered_solution():
    p = pinch(0.04, friction=0.5, mass=0.1)
    sol = solve(p)
    assert sol.is_optimal(1e-7)
    W = sol.wrenches_local.copy()
    W[0, 0, 2] *= 0.99  # less squeeze than friction needs, and out of equilibrium
    bad = dataclasses.replace(sol, wrenches_local=W)
    res = bad.verify(1e-7)
    assert res.contact > 1e-4 and res.equilibrium > 1e-4
    assert not bad.is_optimal(1e-7)


def test_timings_and_iterations_are_reported():
    p = pinch(0.04, model="power_law", fingertip=TIP, wrench=[0, 0, 0, 0.02, 0, 0])
    sol = solve(p, newton=False)
    assert sol.solver == "sequential" and sol.iterations >= 2
    assert sol.build_time > 0 and sol.solve_time > 0
    assert len(sol.extras["objective_history"]) >= 1
    assert sol.extras["newton"] is None
    # with the Newton polish (default): one conic program, then Newton steps
    fast = solve(p)
    assert fast.iterations == 1 and fast.extras["newton"]["iterations"] >= 1
    assert fast.build_time > 0 and fast.solve_time > 0


def test_not_converged_is_feasible_not_optimal_and_says_so():
    # a hard power-law twist stopped after 3 programs: exact-feasible, not stationary;
    # issue 16: a program reading only the status must not take it for an optimum
    p = pinch(0.04, model="power_law", fingertip=TIP, wrench=[0, 0, 0, 0.02, 0, 0.01])
    full = solve(p, newton=False)
    assert full.converged and "not converged" not in full.message
    assert full.status == "optimal" and full.certificate == "local"
    short = solve(p, max_iter=3, newton=False)
    assert short.status == "feasible" and short.verify(1e-7).ok
    assert short.has_point and not short.found and not short.is_optimal(1e-7)
    assert short.certificate is None and short.to_dict()["status"] == "feasible"
    assert not short.converged and not short.extras["converged"]
    assert "not converged" in short.message
    assert short.objective >= full.objective - 1e-9
