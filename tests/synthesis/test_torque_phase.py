"""The search's phase 1: starts over the joint torque limits move towards them (issue 26).

TriFinger (0.36 N·m joints) on the bundled 65 mm, 94 g cube under the six protocol loads:
the limits bind from the start, so the least-force search alone keeps no grasp.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

import grasp
from grasp import resources
from grasp._tomlfile import tomllib
from grasp.grasping.build import mounted_hand
from grasp.hands.gravity import gravity_torques
from grasp.sim.protocol import disturbances
from grasp.synthesis import inputs, synthesize_tables
from grasp.synthesis.core import _six_direction_cases, edge_clearances, resists_six_directions
from grasp.synthesis.kinematics import HandOnObject
from grasp.synthesis.search import Search
from grasp.synthesis.starts import make_starts


def _trifinger_tables(load: str = "six") -> dict:
    """``problems/trifinger-cube.toml`` without its placement; ``six``: the protocol loads."""
    text = resources.problem_path("trifinger-cube").read_text()
    t = copy.deepcopy(tomllib.loads(text))
    t["hand"].pop("q")
    t["hand"].pop("position")
    if load == "six":
        mass = t["object"]["mass"]
        t["load"] = {"gravity": [0.0, 0.0, 0.0], "wrenches": disturbances(mass).tolist()}
    return t


def _search(tables, n_starts=24):
    spec = inputs.check_tables(tables)
    hand = mounted_hand(spec)
    fingers = spec.hand.fingers
    hob = HandOnObject(hand, spec.object, fingers, edge_clearances(hand, fingers, None))
    tau_max = hand.description.torque_limits(spec.hand.torque_limit)
    gravity = spec.gravity if spec.hand.gravity_torques else None
    search = Search(hand, hob, inputs.template(spec), tau_max, gravity, grip=True)
    starts = make_starts(hand, spec.object, n_starts, spec.gravity, 0)
    tracks = search.place_many(starts, fingers)
    placed = [t for t in tracks if t.state == "active"]
    search.take(placed, [t.ev for t in placed], first=True)
    return spec, hand, search, [t for t in placed if t.state == "active"]


@pytest.fixture(scope="module")
def six_search():
    return _search(_trifinger_tables("six"))


def test_the_six_protocol_loads_are_recognised_as_the_protocol_cases():
    spec = inputs.check_tables(_trifinger_tables("six"))
    assert _six_direction_cases(spec)
    assert not _six_direction_cases(inputs.check_tables(_trifinger_tables("weight")))
    t = _trifinger_tables("six")
    t["load"]["wrenches"][0][0] *= 1.01  # not the protocol's magnitude
    assert not _six_direction_cases(inputs.check_tables(t))


def test_contacts_at_gives_the_evaluations_points_frames_jacobians_and_weight_torques():
    spec, hand, search, tracks = _search(_trifinger_tables("weight"), n_starts=8)
    rng = np.random.default_rng(1)
    evs = [t.ev for t in tracks[:3]]
    assert evs
    xs = [
        search._move_x(e.position, e.rpy, e.q, rng.normal(scale=1e-2, size=e.x_size)) for e in evs
    ]
    P, R, Jp, tau_g = search.contacts_at(xs)
    for b, e in enumerate(search.hob.evaluate_many(xs)):
        np.testing.assert_allclose(P[b], e.points, atol=1e-12)
        np.testing.assert_allclose(R[b], e.frames, atol=1e-12)
        np.testing.assert_allclose(Jp[b], e.jac_point, atol=1e-12)
        g = gravity_torques(hand, e.q, e.base_pose, spec.gravity)
        np.testing.assert_allclose(tau_g[b], g, atol=1e-12)
        assert np.abs(g).max() > 1e-4  # the links' weight is there, not zeros on both sides


def test_violation_gradient_matches_finite_differences_of_the_full_evaluation(six_search):
    """``∂V/∂x`` (solves of the kinematics-only points) against V from evaluate + solve.

    V is piecewise smooth (the least-force answer has kinks where a force reaches zero),
    so the coordinates are compared one by one, at another step, through the search's own
    evaluation path (:meth:`HandOnObject.evaluate`, :meth:`Search.solve`,
    :meth:`Search.torque_violation`).
    """
    _, _, search, tracks = six_search
    over = [t for t in tracks if t.violation > 1e-3]
    assert over, "no start over the torque limits: nothing to test"
    t = over[0]
    ev = t.ev
    g = search.violation_gradients([ev])[0]
    eps = 2e-5

    def V(j, s):
        du = np.zeros(ev.x_size)
        du[j] = s * eps
        position, rpy, q = search._move_x(ev.position, ev.rpy, ev.q, du)
        if j >= 6:
            q = ev.q.copy()
            q[j - 6] += s * eps * search.D[j]
        e = search.evaluate(position, rpy, q)
        res = search.solve([e])
        assert res.status[0] == "optimal"
        return search.torque_violation(e, res.wrenches_local[0])

    fd = np.array([(V(j, 1.0) - V(j, -1.0)) / (2 * eps * search.D[j]) for j in range(ev.x_size)])
    fd_scaled, g_scaled = fd * search.D, g * search.D
    assert np.linalg.norm(g_scaled) > 0.0
    np.testing.assert_allclose(g_scaled, fd_scaled, atol=2e-2 * np.linalg.norm(fd_scaled))


def test_phase_one_steps_lower_the_torque_violation(six_search):
    spec, hand, search, tracks = six_search
    over = [t for t in tracks if t.violation > 0.0]
    before = {id(t): t.violation for t in over}
    for _ in range(60):
        search.step(over)
    halved = [t for t in over if t.violation < 0.5 * before[id(t)]]
    assert all(t.violation < before[id(t)] for t in over)
    assert len(halved) >= len(over) // 2
    # the iterates stay feasible placements, their torques re-evaluated from scratch
    for t in over:
        assert search.feasible(t.ev)
        res = search.solve([t.ev])
        assert t.violation == pytest.approx(
            search.torque_violation(t.ev, res.wrenches_local[0]), rel=1e-6, abs=1e-9
        )


def test_trifinger_six_load_synthesis_returns_grasps_within_the_torque_limits():
    tables = _trifinger_tables("six")
    gs = synthesize_tables(tables, n_grasps=4, starts=24)
    assert gs.found, gs.reasons
    for g in gs:
        problem = g.to_problem()
        sol = grasp.solve(problem)  # the library's own solve of the grasp's problem
        assert sol.status == "optimal" and sol.verify(1e-7).ok
        assert sol.objective == pytest.approx(g.objective, rel=1e-9)
        p = sol.problem
        assert p.torque_limits is not None
        np.testing.assert_allclose(p.torque_limits, 0.36)
        for k in range(p.n_cases):
            tau = p.joint_torques(sol.wrenches_local[k]) + p.torque_offset
            assert np.all(np.abs(tau) <= p.torque_limits * (1 + 1e-7) + 1e-9)
        assert resists_six_directions(problem)  # and the protocol's one grip is pressable
        assert g.optimality.local_optimum


def test_trifinger_weight_synthesis_searches_refused_end_points_again_within_six_loads():
    """Under the weight alone, the end points the six-direction check refuses are searched
    again with the six protocol loads' torques as a constraint (Search.repair)."""
    gs = synthesize_tables(_trifinger_tables("weight"), n_grasps=4, starts=24)
    assert gs.found, gs.reasons
    for g in gs:
        problem = g.to_problem()
        assert problem.n_cases == 1 and problem.mass > 0.0
        sol = grasp.solve(problem)
        assert sol.status == "optimal" and sol.verify(1e-7).ok
        p = sol.problem
        tau = p.joint_torques(sol.wrenches_local[0]) + p.torque_offset
        assert np.all(np.abs(tau) <= p.torque_limits * (1 + 1e-7) + 1e-9)
        assert resists_six_directions(problem)
