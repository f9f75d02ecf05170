"""grasp.synthesize: gradients, closed-form optima, the round trip, the checks, bad input.

Real hands (the built-in parallel gripper, the Allegro right hand), real solvers; every
number is compared with a closed form, a finite difference or an independent check.
"""

import math

import numpy as np
import pytest
from _fixtures import check_round_trip, fd_gap_jacobian

from grasp import resources
from grasp._tomlfile import tomllib
from grasp.errors import UnknownNameError, ValidationError
from grasp.geometry import Sphere
from grasp.grasping.build import mounted_hand
from grasp.grasping.problem_file import parse_problem
from grasp.hands.collision import link_clearances, self_clearances
from grasp.quality.closure import force_closure
from grasp.synthesis import inputs, synthesize, synthesize_tables
from grasp.synthesis.kinematics import HandOnObject, objective_gradient, rotate_rpy
from grasp.synthesis.search import Search
from grasp.synthesis.starts import make_starts

F = 1.0  # [N] the shake load of the closed-form cases


def _tip(mu):
    return {
        "shape": "hemisphere",
        "radius": 0.0076,
        "material": "RTV 1701",
        "friction": mu,
        "model": "power_law",
    }


def _shake(mu, **kw):
    """Parallel gripper, 30 mm ball, no gravity, load cases +F z and -F z on the ball."""
    loads = {"gravity": [0.0, 0.0, 0.0], "wrenches": [[0, 0, F, 0, 0, 0], [0, 0, -F, 0, 0, 0]]}
    obj = Sphere(radius=0.03, mass=0.1)
    return synthesize("parallel_gripper", obj, ("left", "right"), loads, fingertip=_tip(mu), **kw)


def _axis(g):
    d = g.points[0] - g.points[1]
    return d / np.linalg.norm(d)


# --- closed-form optima ------------------------------------------------------------------


@pytest.mark.parametrize("mu", [0.8, 1.25])
def test_parallel_gripper_finds_the_closed_form_antipodal_optimum(mu):
    # Two contacts on a line through the centre at angle phi to the load axis z, loads
    # +-F z: per case f1 + f2 = F (|cos phi| + sin phi / mu) (the difference of the squeezes
    # carries F cos phi, friction mu (f1 + f2) / 2 each carries F sin phi / 2 and balances
    # the moment). Concave in phi: the optimum is at an end, phi = 0 (sum F per case)
    # when mu < 1, phi = pi/2 (F / mu) when mu > 1.
    gs = _shake(mu, n_grasps=4, starts=8, max_iter=60)
    assert gs.found, gs.reasons
    best = gs.best
    expected = 2 * F * min(1.0, 1.0 / mu)
    assert best.objective == pytest.approx(expected, rel=1e-3)
    assert best.solution.status == "optimal" and best.solution.verify(1e-7).ok
    n = best.frames[:, :, 2]
    assert n[0] @ n[1] == pytest.approx(-1.0, abs=1e-5)  # antipodal
    np.testing.assert_allclose(best.points.mean(axis=0), np.zeros(3), atol=1e-4)  # centred
    along = abs(_axis(best)[2])
    assert along == pytest.approx(1.0 if mu < 1 else 0.0, abs=2e-3)
    # nothing returned is below the closed-form optimum (every grasp is feasible)
    assert all(g.objective >= expected * (1 - 1e-6) for g in gs)
    assert [g.objective for g in gs] == sorted(g.objective for g in gs)
    assert best.optimality.local_optimum


def test_parallel_gripper_cradles_a_ball_under_gravity_at_the_friction_angle():
    # Under its weight alone the two contacts go below the centre, at beta from the
    # downward vertical: each lifts f (cos beta + mu sin beta) (friction at its limit), so
    # sum f = m g / (cos beta + mu sin beta), least at tan beta = mu: m g / sqrt(1 + mu^2).
    mu, m, g0 = 1.5, 0.1, 9.81
    obj = Sphere(radius=0.03, mass=m)
    loads = {"gravity": [0.0, 0.0, -g0]}
    gs = synthesize(
        "parallel_gripper", obj, ("left", "right"), loads, fingertip=_tip(mu), n_grasps=2, starts=8
    )
    best = gs.best
    assert best.objective == pytest.approx(m * g0 / math.sqrt(1 + mu * mu), rel=1e-3)
    n = best.frames[:, :, 2]
    beta = math.atan(mu)
    assert n[0] @ n[1] == pytest.approx(math.cos(2 * beta), abs=2e-3)
    np.testing.assert_allclose(n[:, 2], math.cos(beta), atol=2e-3)  # both push up
    np.testing.assert_allclose(best.points[:, 2], -0.03 * math.cos(beta), atol=1e-4)
    # with mu = 1.5 the line between the contacts (horizontal) is 90 - beta = 33.7 deg off
    # each normal, inside the 56.3 deg friction cone: a squeeze holds, force closure
    assert force_closure(best.to_problem()).is_force_closure


def test_a_cradle_not_in_force_closure_is_rejected_with_that_reason():
    # mu = 0.8: the cradle's normals are beta = atan(mu) = 38.7 deg off the vertical, so
    # the line between the contacts is 51.3 deg off each normal, outside the 38.7 deg
    # cone: no internal force is strictly inside both cones (not force closure), and
    # a pull upwards takes the ball away whatever the squeeze.
    mu, m, g0 = 0.8, 0.1, 9.81
    obj = Sphere(radius=0.03, mass=m)
    loads = {"gravity": [0.0, 0.0, -g0]}
    kw = {"fingertip": _tip(mu), "n_grasps": 2, "starts": 8}
    fingers = ("left", "right")
    cradles = synthesize(
        "parallel_gripper", obj, fingers, loads, require_closure=False, require_six_axis=False, **kw
    )
    cradle = cradles.best
    assert cradle.objective == pytest.approx(m * g0 / math.sqrt(1 + mu * mu), rel=1e-3)
    fc = force_closure(cradle.to_problem())
    assert not fc.is_force_closure and fc.internal_margin < 0.0
    assert _counts(cradles)["not force closure"] == 0
    gs = synthesize("parallel_gripper", obj, fingers, loads, **kw)  # require_closure=True
    counts = _counts(gs)
    assert counts["not force closure"] >= 1  # the cradles' starts end with that reason
    assert "not force closure" in gs.reasons
    assert gs.found, gs.reasons
    for g in gs:
        assert force_closure(g.to_problem()).is_force_closure
        assert g.objective > cradle.objective * (1 + 1e-3)  # holding more costs more
    with pytest.raises(ValidationError, match="require_closure"):
        synthesize("parallel_gripper", obj, fingers, loads, require_closure="no", **kw)


# --- the gradient ------------------------------------------------------------------------


def _search_at_a_placed_start(tables, start=0):
    spec = inputs.check_tables(tables)
    hand = mounted_hand(spec)
    fingers = spec.hand.fingers
    hob = HandOnObject(hand, spec.object, fingers)
    search = Search(
        hand,
        hob,
        inputs.template(spec),
        hand.description.torque_limits(spec.hand.torque_limit),
        None,
    )
    s = make_starts(hand, spec.object, start + 1, spec.gravity, 0)[start]
    track = search.place(s, fingers)
    assert track.state == "active", track.reason
    return hand, hob, search, track.ev


def _J(search, hob, ev, dx):
    ev2 = hob.evaluate(ev.position + dx[:3], rotate_rpy(ev.rpy, dx[3:6]), ev.q + dx[6:])
    res = search.solve([ev2])
    assert res.status[0] == "optimal"
    return float(res.objective[0])


ALLEGRO = tomllib.loads(
    resources.problem_path("synthesize-allegro-sphere").read_text(encoding="utf-8")
)


@pytest.mark.parametrize("case", ["parallel_gripper", "allegro"])
def test_objective_gradient_matches_finite_differences_in_q_and_base_pose(case):
    if case == "allegro":
        tables = ALLEGRO
    else:
        tables = inputs.tables_from_arguments(
            "parallel_gripper",
            Sphere(radius=0.03, mass=0.1),
            ("left", "right"),
            {"gravity": [0, 0, -9.81], "wrenches": [[0, 0, 0, 0.002, 0.001, 0.004]]},
            _tip(0.8),
            0.0076,
        )
    hand, hob, search, ev = _search_at_a_placed_start(tables)
    res = search.solve([ev])
    g = objective_gradient(hob, ev, res.d_objective_d_points[0], res.d_objective_d_frames[0])
    assert np.linalg.norm(g) > 0
    h = 1e-6
    fd = np.zeros_like(g)
    inside = (ev.q > hand.lower + 2 * h) & (ev.q < hand.upper - 2 * h)
    checked = np.concatenate([np.ones(6, dtype=bool), inside])
    for j in np.flatnonzero(checked):
        e = np.zeros_like(g)
        e[j] = h
        fd[j] = (_J(search, hob, ev, e) - _J(search, hob, ev, -e)) / (2 * h)
    scale = np.linalg.norm(g[checked])
    np.testing.assert_allclose(g[checked], fd[checked], atol=2e-4 * scale)
    # the base carries part of the gradient; the Allegro's joints too (the gripper's jaws
    # at start 0 only slide the tips along the line through the centre: no change)
    assert np.linalg.norm(g[:6]) > 1e-3 * scale
    if case == "allegro":
        assert np.linalg.norm(g[6:]) > 1e-3 * scale


def test_batched_evaluation_matches_the_library_kinematics_and_finite_differences():
    """evaluate_many at several points: contacts as contact_kinematics, gap rows as FD."""
    from grasp.hands.kinematics import contact_kinematics

    hand, hob, search, ev = _search_at_a_placed_start(ALLEGRO)
    rng = np.random.default_rng(3)
    xs = []
    for _ in range(4):
        dx = rng.normal(scale=0.02, size=ev.x_size)
        q = np.clip(ev.q + dx[6:], hand.lower, hand.upper)
        xs.append((ev.position + 0.01 * dx[:3], rotate_rpy(ev.rpy, dx[3:6]), q))
    evs = hob.evaluate_many(xs)
    h = 1e-6
    for (pos, rpy, q), e in zip(xs, evs, strict=True):
        kin = contact_kinematics(hand, q, hob.obj, hob.fingers, base_pose=e.base_pose)
        np.testing.assert_allclose(e.gaps, kin.gaps, atol=1e-12)
        np.testing.assert_allclose(e.points, [c.point_world for c in kin.contacts], atol=1e-12)
        np.testing.assert_allclose(e.frames, [c.frame_world for c in kin.contacts], atol=1e-12)
        np.testing.assert_allclose(e.gap_jac, fd_gap_jacobian(hob, pos, rpy, q, h), atol=1e-6)
        one = hob.evaluate(pos, rpy, q)  # alone: the same numbers as in the batch
        np.testing.assert_allclose(one.pad_jac, e.pad_jac, atol=1e-9)
        np.testing.assert_allclose(one.clear, e.clear, atol=1e-12)


def test_self_distances_from_a_nearby_point_are_coals_below_the_bound_and_lower_bounds_above(
    monkeypatch,
):
    """evaluate(..., ref=ev): the same rows and near distances as alone, far pairs bounded.

    A pair skipped because of the motion since ``ref`` must get a value at least
    FAR_BOUND and at most its exact distance (coal on every pair), and some must be
    skipped that the bounding spheres alone would have passed to coal.
    """
    import grasp.synthesis.kinematics as kin

    hand, hob, search, ev = _search_at_a_placed_start(ALLEGRO)
    m, pairs = ev.n_object_shapes, hob.self_collision.first.size
    rng = np.random.default_rng(5)
    saved = 0
    for scale in (1e-3, 1e-2, 0.05, 0.2):
        for _ in range(3):
            x = search._move(ev, scale * rng.normal(size=ev.x_size))
            near_ref = hob.evaluate(*x, ref=ev)
            alone = hob.evaluate(*x)
            np.testing.assert_array_equal(near_ref.clear_jac, alone.clear_jac)
            close = alone.clear < kin.FAR_BOUND
            np.testing.assert_array_equal(near_ref.clear[close], alone.clear[close])
            assert np.all(near_ref.clear[~close] >= kin.FAR_BOUND)
            with monkeypatch.context() as mp:  # every pair through coal
                mp.setattr(kin, "FAR_BOUND", 1.0)
                mp.setattr(kin, "SELF_BROAD_PHASE", 1.0)
                exact, _ = hob.self_collision(near_ref.joint_poses)
            ours, theirs = near_ref.clear[m : m + pairs], alone.clear[m : m + pairs]
            assert np.all(ours <= exact + 1e-12)
            saved += int(np.sum((theirs == exact) & (ours < exact)))
    assert saved > 0


# --- what a returned grasp is ------------------------------------------------------------


@pytest.fixture(scope="module")
def allegro_set():
    return synthesize_tables(ALLEGRO, n_grasps=2, starts=4, max_iter=30)


def test_allegro_grasps_respect_limits_torques_and_clearances(allegro_set):
    gs = allegro_set
    assert gs.found, gs.reasons
    for g in gs:
        spec = parse_problem(g.tables)  # its own problem file, read as grasp solve reads it
        hand, obj = mounted_hand(spec), spec.object
        assert hand.within_limits(g.q, tol=0.0)
        links = link_clearances(hand, g.q, obj, g.base_pose, fingers=g.fingers)
        assert min(links.values()) >= -1e-6
        assert min(self_clearances(hand, g.q).values()) >= -1e-6
        sol = g.solution
        assert sol.status == "optimal" and sol.verify(1e-7).ok
        p = sol.problem
        for k, case in enumerate(sol.cases):
            tau = p.joint_torques(sol.wrenches_local[k]) + p.torque_offset
            assert np.all(np.abs(tau) <= p.torque_limits * (1 + 1e-7) + 1e-9)
            assert np.all(case.torque_margins >= -1e-9)
        # the tips touch the ball: contact points on its surface, normals through its centre
        r = np.linalg.norm(g.points - obj.position, axis=1)
        np.testing.assert_allclose(r, 0.035, atol=1e-6)


def test_to_problem_round_trips_through_toml_and_grasp_solve(allegro_set, tmp_path, capsys):
    g = allegro_set.best
    d = check_round_trip(g, tmp_path / "best.toml", capsys, atol=1e-12)
    np.testing.assert_allclose(d["hand"]["q"], g.q, rtol=0, atol=0)


# --- bad input -----------------------------------------------------------------------------


def test_unknown_finger_is_a_named_error():
    with pytest.raises(UnknownNameError, match="pinky"):
        synthesize("allegro_right", Sphere(radius=0.03, mass=0.1), ("thumb", "pinky"))


def test_zero_starts_is_a_named_error():
    with pytest.raises(ValidationError, match="starts"):
        _shake(0.8, starts=0)
    with pytest.raises(ValidationError, match="starts"):
        _shake(0.8, starts=[])


def test_nan_load_is_a_named_error():
    obj = Sphere(radius=0.03, mass=0.1)
    with pytest.raises(ValidationError, match="wrench"):
        synthesize(
            "parallel_gripper", obj, ("left", "right"), {"wrench": [0, 0, float("nan"), 0, 0, 0]}
        )


def _counts(gs):
    counts = {}
    for per_class in gs.outcomes.values():
        for what, k in per_class.items():
            counts[what] = counts.get(what, 0) + k
    return counts


def test_an_object_out_of_reach_of_every_start_is_a_no_grasp_answer():
    # a 50 cm ball: the Allegro's thumb and fingers cannot span it from any start
    gs = synthesize(
        "allegro_right",
        Sphere(radius=0.25, mass=0.1),
        ("thumb", "index", "middle"),
        starts=2,
        max_iter=5,
    )
    assert not gs.found and gs.best is None
    assert _counts(gs)["out of reach"] == 2
    assert "2 out of reach" in gs.reasons


def test_loads_no_start_can_hold_are_a_no_grasp_answer_with_the_least_violated_case():
    # a 40 cm ball in the gripper: its tips reach it only from below (a cradle), which
    # cannot hold the push down (case 1) nor, from above, the push up
    L = {"gravity": [0, 0, 0], "wrenches": [[0, 0, F, 0, 0, 0], [0, 0, -F, 0, 0, 0]]}
    gs = synthesize(
        "parallel_gripper", Sphere(radius=0.2, mass=0.1), ("left", "right"), L, starts=4, max_iter=5
    )
    assert not gs.found
    assert _counts(gs)["infeasible under the loads"] == 4
    lv = gs.least_violated
    assert lv is not None and lv["case"] in (0, 1) and 1 <= lv["starts"] <= 4
    assert "least-violated load case" in gs.reasons


def test_a_grasp_that_cannot_resist_a_protocol_direction_is_rejected_with_that_reason():
    # mu = 1.5, the weight alone: the cheapest grasp is the cradle m g / sqrt(1 + mu^2),
    # in force closure (see above). With 0.5 N per gripper joint the squeeze that holds
    # the protocol's push upwards (m * 10 m/s^2 = 1 N, the tips under the ball) is out of
    # reach: its contacts hold the weight but not every direction.
    from grasp.sim.protocol import DIRECTIONS, disturbances
    from grasp.solvers import solve
    from grasp.synthesis.core import resists_six_directions

    mu, m, g0 = 1.5, 0.1, 9.81
    obj = Sphere(radius=0.03, mass=m)
    loads = {"gravity": [0.0, 0.0, -g0]}
    kw = {"fingertip": _tip(mu), "n_grasps": 2, "starts": 8, "torque_limit": 0.5}
    fingers = ("left", "right")
    kept = synthesize("parallel_gripper", obj, fingers, loads, require_six_axis=False, **kw)
    assert kept.found, kept.reasons
    assert _counts(kept)["cannot resist the six directions"] == 0
    cradle = kept.best
    assert cradle.objective == pytest.approx(m * g0 / math.sqrt(1 + mu * mu), rel=1e-3)
    problem = cradle.to_problem()
    assert force_closure(problem).is_force_closure
    # each direction on its own, as the protocol loads it (no gravity)
    import dataclasses

    found = {}
    for name, w in zip(DIRECTIONS, disturbances(m), strict=True):
        one = dataclasses.replace(problem, wrench=w, gravity=(0.0, 0.0, 0.0))
        found[name] = solve(one).found
    assert found["-z"]  # the weight's direction holds
    assert not found["+z"]  # a push upwards needs more squeeze than the joints give
    assert not resists_six_directions(problem)
    gs = synthesize("parallel_gripper", obj, fingers, loads, **kw)  # require_six_axis=True
    assert _counts(gs)["cannot resist the six directions"] >= 1
    assert "cannot resist the six directions" in gs.reasons
    for g in gs:
        assert resists_six_directions(g.to_problem())
    # without the torque limit the same cradle's squeeze holds every direction
    free = synthesize("parallel_gripper", obj, fingers, loads, **{**kw, "torque_limit": None})
    assert free.found and resists_six_directions(free.best.to_problem())
    assert _counts(free)["cannot resist the six directions"] == 0
    with pytest.raises(ValidationError, match="require_six_axis"):
        synthesize("parallel_gripper", obj, fingers, loads, require_six_axis=1, **kw)


def test_a_grasp_whose_protocol_grip_exceeds_the_joints_is_rejected_though_each_load_solves():
    # The protocol commands one grip for its six trials: the mean of the six answers,
    # scaled until every tip presses its hardest direction's normal force
    # (grasp.sim.protocol.one_grip). On the mu = 1.5 cradle that grip asks each jaw for
    # more than any single direction does; a torque limit between the two lets every
    # direction solve within the limits but not the grip, and the check refuses it.
    import dataclasses

    from grasp.sim.protocol import one_grip, six_axis_problem, within_torque_limits
    from grasp.solvers import solve
    from grasp.synthesis.core import resists_six_directions

    mu, m = 1.5, 0.1
    obj = Sphere(radius=0.03, mass=m)
    gs = synthesize(
        "parallel_gripper",
        obj,
        ("left", "right"),
        {"gravity": [0.0, 0.0, -9.81]},
        fingertip=_tip(mu),
        n_grasps=1,
        starts=8,
        require_six_axis=False,
    )
    problem = gs.best.to_problem()
    free = six_axis_problem(dataclasses.replace(problem, torque_limits=None), m)
    sol = solve(free)
    assert sol.found
    per_case = max(np.max(np.abs(free.joint_torques(w))) for w in sol.wrenches_local)
    grip, scale = one_grip(free, sol.wrenches_local, np.zeros(6))
    at_grip = float(np.max(np.abs(free.joint_torques(grip))))
    assert scale > 1.0 and at_grip > per_case * 1.005  # the grip needs more than any case
    tight = dataclasses.replace(problem, torque_limits=np.full(2, 0.5 * (per_case + at_grip)))
    six = six_axis_problem(tight, m)
    each = solve(six)
    assert each.found  # every direction within the limits...
    grip6, _ = one_grip(six, each.wrenches_local, np.zeros(6))
    assert not within_torque_limits(six, grip6)  # ...but not the one grip
    assert not resists_six_directions(tight)
    roomy = dataclasses.replace(problem, torque_limits=np.full(2, 1.05 * at_grip))
    assert resists_six_directions(roomy)
    # the check's compiled least-force answer gives the grip of the whole problem's solve
    six_roomy = six_axis_problem(roomy, m)
    full = solve(six_roomy, method="sequential")
    grip_full, _ = one_grip(six_roomy, full.wrenches_local, np.zeros(6))
    assert full.found and within_torque_limits(six_roomy, grip_full)
    # another objective is solved whole (no least-force shortcut), without an error
    assert resists_six_directions(dataclasses.replace(roomy, objective="min_joint_effort"))


def test_trial_solves_without_rescue_skip_ipopt_on_a_row_only_ipopt_solves(monkeypatch):
    # The search's trial steps solve with rescue=False (Search.solve): a contact set the
    # sequential method fails is a rejected trial, without IPOPT's rescue. The row is made
    # one only IPOPT solves by marking the sequential method's real answer failed (as the
    # reliability tests do); on the reference path (engine="clarabel") every row is one
    # solve. With the rescue IPOPT solves it to the sequential method's own optimum.
    import dataclasses

    import grasp.solvers as solvers
    import grasp.solvers.ipopt as ipopt

    tables = inputs.tables_from_arguments(
        "parallel_gripper",
        Sphere(radius=0.03, mass=0.1),
        ("left", "right"),
        {"gravity": [0, 0, -9.81]},
        _tip(0.8),
        0.0076,
    )
    hand, hob, search, ev = _search_at_a_placed_start(tables)
    search.engine = "clarabel"
    reference = search.solve([ev], rescue=False)
    assert reference.status[0] == "optimal"
    real_solver, real_ipopt = solvers.solver, ipopt.solve_ipopt
    calls = []

    def broken(name):
        run = real_solver(name)
        if name != "sequential":
            return run
        return lambda p, **kw: dataclasses.replace(
            run(p, **kw), status="failed", message="numerical breakdown (try method='ipopt')"
        )

    def counted(*a, **kw):
        calls.append(1)
        return real_ipopt(*a, **kw)

    monkeypatch.setattr(solvers, "solver", broken)
    monkeypatch.setattr(ipopt, "solve_ipopt", counted)
    skipped = search.solve([ev], rescue=False)
    assert skipped.status[0] == "failed" and not calls  # IPOPT never ran
    rescued = search.solve([ev], rescue=True)
    assert rescued.status[0] == "optimal" and len(calls) >= 1
    assert rescued.objective[0] == pytest.approx(reference.objective[0], rel=1e-6)
