"""Exact joint-torque limits with the links' weight: ``|Σ J_iᵀ λ_i + τ_g| ≤ τ_max``.

An Allegro hand holding a 100 g ball with its base turned 90° about the world x axis, so
that the links' weight loads the joints sideways. The problems are built from the bundled
file; the limits of one joint are lowered so that they bind. The independent checks: a
cvxpy program written here (grasp map, cones and the torque rows ``τ_lo ≤ Σ J_iᵀ λ_i ≤ τ_hi``
from the Jacobians and ``gravity_torques``), IPOPT, the sequential method with and without
its Newton polish, and the conservative symmetric bound ``τ_max − |τ_g|``.
"""

import dataclasses
import functools
import math
from pathlib import Path

import cvxpy as cp
import numpy as np
import pinocchio as pin
import pytest

from grasp.errors import KinematicsError, ValidationError
from grasp.grasping.build import build_problem, mounted_hand
from grasp.grasping.problem import GraspProblem
from grasp.grasping.problem_file import read_problem_file
from grasp.hands.gravity import contact_torque_limits, gravity_torques
from grasp.hands.placement import default_base_pose
from grasp.solvers import solve
from grasp.solvers.scaling import rescaled

PROBLEMS = Path(__file__).parents[2] / "problems"


def _allegro_sphere():
    """allegro-sphere.toml as measured here: without its friction_safety_factor (1.2, which
    the file asks for so that the grasp holds in grasp simulate)."""
    spec = read_problem_file(PROBLEMS / "allegro-sphere.toml")
    return dataclasses.replace(spec, friction_safety_factor=1.0)


@functools.cache
def tilted(gravity: bool = True) -> GraspProblem:
    """allegro-sphere.toml with the hand turned 90° about world x around the ball."""
    spec = _allegro_sphere()
    hand = mounted_hand(spec)
    base0 = default_base_pose(hand, spec.object)
    o = np.asarray(spec.object.origin_world, dtype=float)
    turn = pin.rpy.rpyToMatrix(math.pi / 2, 0.0, 0.0)
    hs = dataclasses.replace(
        spec.hand,
        position=tuple(o + turn @ (base0.translation - o)),
        rpy=tuple(pin.rpy.matrixToRpy(turn @ base0.rotation)),
        gravity_torques=gravity,
    )
    return build_problem(dataclasses.replace(spec, hand=hs))


def links_weight(problem: GraspProblem) -> np.ndarray:
    """τ_g recomputed from the placed configuration and base pose (not from the problem)."""
    h = problem.hand
    base = pin.SE3(pin.rpy.rpyToMatrix(*h["base_rpy"]), np.array(h["base_position"]))
    return gravity_torques("allegro_right", h["q"], base, (0.0, 0.0, -9.81))


@functools.cache
def free_solution():
    return solve(tilted())


def helped_joint() -> int:
    """The joint whose contact torque gravity most helps: opposite signs, |τ_c| > |τ_g|."""
    tc, tg = free_solution().joint_torques, links_weight(tilted())
    helped = np.flatnonzero((tc * tg < 0.0) & (np.abs(tc) > np.abs(tg)))
    return int(helped[np.argmax(np.abs(tg[helped]))])


def hurt_joint() -> int:
    """The joint whose contact torque the links' weight most adds to (same signs)."""
    tc, tg = free_solution().joint_torques, links_weight(tilted())
    hurt = np.flatnonzero((tc * tg > 0.0) & (np.abs(tc) <= 2.0 * np.abs(tg)))
    return int(hurt[np.argmax(np.abs(tg[hurt]))])


def with_limit(problem: GraspProblem, j: int, limit: float) -> GraspProblem:
    limits = np.array(problem.torque_limits, dtype=float)
    limits[j] = limit
    return dataclasses.replace(problem, torque_limits=limits)


def conservative(problem: GraspProblem) -> GraspProblem:
    """The symmetric bound τ_max − |τ_g| on the contact part, no offset."""
    hand = mounted_hand(_allegro_sphere())
    left = contact_torque_limits(hand, problem.torque_limits, problem.joint_torque_offset)
    return dataclasses.replace(problem, torque_limits=left, joint_torque_offset=None)


def total_torques(sol) -> np.ndarray:
    """Σ_i J_iᵀ [R_i f_i; R_i m_i] + τ_g, composed here from the contacts' data."""
    p = sol.problem
    tau = links_weight(p).copy()
    for c, w in zip(p.contacts, sol.wrenches_local[0], strict=True):
        R = c.frame_world
        tau += c.jacobian.T @ np.concatenate([R @ w[:3], R @ w[3:]])
    return tau


def cvxpy_point_optimum(problem: GraspProblem, tau_lo, tau_hi) -> float:
    """min Σ f_z (or max s) of point contacts, the grasp map and torque rows written here."""
    o = problem.origin_world
    lams = [cp.Variable(3) for _ in problem.contacts]
    s = cp.Variable() if problem.objective == "max_margin" else None
    w = problem.external_wrenches[0]
    force = (s * w[:3]) if s is not None else w[:3]
    moment = (s * w[3:]) if s is not None else w[3:]
    tau = 0
    cons = []
    for c, f in zip(problem.contacts, lams, strict=True):
        R, p = c.frame_world, c.point_world
        fw = R @ f
        force = force + fw
        moment = moment + cp.hstack(
            [
                (p - o)[1] * fw[2] - (p - o)[2] * fw[1],
                (p - o)[2] * fw[0] - (p - o)[0] * fw[2],
                (p - o)[0] * fw[1] - (p - o)[1] * fw[0],
            ]
        )
        tau = tau + c.jacobian[:3].T @ fw
        cons.append(cp.SOC(c.wrench_model.mu * f[2], f[:2]))
        lo, hi = c.normal_force_bounds
        if hi is not None:
            cons.append(f[2] <= hi)
    cons += [force == 0, moment == 0, tau >= tau_lo, tau <= tau_hi]
    if s is None:
        goal = cp.Minimize(sum(f[2] for f in lams))
    else:
        cons.append(sum(f[2] for f in lams) <= problem.normal_force_budget)
        goal = cp.Maximize(s)
    prog = cp.Problem(goal, cons)
    prog.solve(solver=cp.CLARABEL)
    assert prog.status == cp.OPTIMAL
    return float(prog.value)


def as_points(problem: GraspProblem) -> GraspProblem:
    contacts = [dataclasses.replace(c, model="point") for c in problem.contacts]
    return dataclasses.replace(problem, contacts=contacts)


def test_the_problem_carries_the_links_weight_as_its_torque_offset():
    p = tilted()
    tg = links_weight(p)
    np.testing.assert_allclose(p.joint_torque_offset, tg, atol=1e-14)
    lo, hi = p.torque_bounds
    np.testing.assert_allclose(lo, -p.torque_limits - tg, atol=1e-15)
    np.testing.assert_allclose(hi, p.torque_limits - tg, atol=1e-15)
    # the weight is a sizeable part of the torques: up to 0.08 N·m, and on the helped joint
    # (whose limit is set to 1.2 |τ_g| below) a third of the contacts' part or more
    j = helped_joint()
    assert np.abs(tg).max() > 0.05
    assert abs(tg[j]) > max(5e-3, abs(free_solution().joint_torques[j]) / 3.0)


def test_exact_limits_need_no_more_grip_and_less_where_gravity_helps():
    p, j = tilted(), helped_joint()
    tg = p.joint_torque_offset
    free = free_solution()
    for factor in (1.5, 1.2):
        exact = solve(with_limit(p, j, factor * abs(tg[j])))
        safe = solve(conservative(with_limit(p, j, factor * abs(tg[j]))))
        assert exact.status == safe.status == "optimal"
        assert exact.verify(1e-7).ok and safe.verify(1e-7).ok
        assert free.objective * (1 - 1e-9) <= exact.objective <= safe.objective * (1 + 1e-9)
        # the conservative bound binds on the side gravity helps, and costs grip
        assert abs(safe.joint_torques[j]) == pytest.approx(factor * abs(tg[j]) - abs(tg[j]))
        assert exact.objective < safe.objective * (1 - 0.05)
    # at 1.2 |τ_g| the exact limit binds too: on the whole torque, not the contact part
    exact = solve(with_limit(p, j, 1.2 * abs(tg[j])))
    assert exact.objective > free.objective * (1 + 1e-3)
    total = total_torques(exact)
    assert abs(total[j]) == pytest.approx(1.2 * abs(tg[j]), rel=1e-6)
    assert abs(exact.joint_torques[j]) > 1.2 * abs(tg[j]) * 1.5  # contact part beyond τ_max
    # a limit below the weight itself: the contacts help hold the finger up
    low = with_limit(p, j, 0.9 * abs(tg[j]))
    assert solve(low).status == "optimal" and solve(low).verify(1e-7).ok
    with pytest.raises(KinematicsError):
        conservative(low)


def test_sequential_polish_ipopt_and_cvxpy_agree_on_the_binding_limit():
    p, j = tilted(), helped_joint()
    tg = links_weight(p)
    exact = with_limit(p, j, 1.2 * abs(tg[j]))
    polished = solve(exact, "sequential")
    plain = solve(exact, "sequential", newton=False)
    ipopt = solve(exact, "ipopt")
    for sol in (polished, plain, ipopt):
        assert sol.status == "optimal" and sol.verify(1e-7).ok, sol.solver
        assert sol.objective == pytest.approx(polished.objective, rel=1e-6), sol.solver
        assert abs(total_torques(sol)[j]) == pytest.approx(1.2 * abs(tg[j]), rel=1e-5)
    assert polished.extras.get("newton") is not None  # the polish's torque rows were used
    # point contacts: one conic program, the library's cvxpy model, IPOPT, and cvxpy here
    points = as_points(exact)
    limits = points.torque_limits
    here = cvxpy_point_optimum(points, -limits - tg, limits - tg)
    for method in ("clarabel", "cvxpy", "ipopt"):
        sol = solve(points, method)
        assert sol.status == "optimal" and sol.verify(1e-7).ok, method
        assert sol.objective == pytest.approx(here, rel=1e-6), method
    # without the offset the same program has another optimum (the limits are active)
    symmetric = cvxpy_point_optimum(points, -limits, limits)
    assert abs(symmetric - here) > 1e-3 * here


def test_max_margin_keeps_the_links_weight_unscaled():
    p, j = tilted(), helped_joint()
    tg = links_weight(p)
    points = dataclasses.replace(
        as_points(with_limit(p, j, 1.2 * abs(tg[j]))),
        objective="max_margin",
        normal_force_budget=5.0,
    )
    limits = points.torque_limits
    here = cvxpy_point_optimum(points, -limits - tg, limits - tg)
    for method in ("clarabel", "ipopt"):
        sol = solve(points, method)
        assert sol.status == "optimal" and sol.verify(1e-7).ok, method
        assert sol.scale == pytest.approx(here, rel=1e-6), method
        assert np.all(np.abs(total_torques(sol)) <= limits * (1 + 1e-7))


def test_verify_fails_when_the_sum_exceeds_a_limit_the_contact_part_meets():
    off, on = tilted(gravity=False), tilted()
    j = hurt_joint()
    tc, tg = free_solution().joint_torques, on.joint_torque_offset
    limit = abs(tg[j]) + 0.5 * abs(tc[j])
    blind = solve(with_limit(off, j, limit))  # the links' weight left out
    assert blind.status == "optimal" and blind.verify(1e-7).ok
    assert abs(blind.joint_torques[j]) <= limit
    judged = dataclasses.replace(blind, problem=with_limit(on, j, limit))
    res = judged.verify(1e-7)
    assert not res.ok
    excess = np.abs(total_torques(judged)) - judged.problem.torque_limits
    assert res.torque == pytest.approx(float(excess.max()), rel=1e-9)
    assert res.torque > 1e-3
    assert judged.cases[0].torque_margins[j] == pytest.approx(-excess[j], rel=1e-9)


@pytest.mark.parametrize("name", ["allegro-sphere.toml", "trifinger-cube.toml"])
def test_without_gravity_the_bundled_limits_are_symmetric(name):
    spec = dataclasses.replace(read_problem_file(PROBLEMS / name), friction_safety_factor=1.0)
    hand = dataclasses.replace(spec.hand, gravity_torques=False)
    off = build_problem(dataclasses.replace(spec, hand=hand))
    assert off.joint_torque_offset is None
    np.testing.assert_array_equal(off.torque_bounds[0], -off.torque_limits)
    np.testing.assert_array_equal(off.torque_bounds[1], off.torque_limits)
    zero = dataclasses.replace(off, joint_torque_offset=np.zeros(off.n_joints))
    x, y = solve(off), solve(zero)
    assert x.status == y.status == "optimal"
    assert y.objective == pytest.approx(x.objective, rel=1e-9)
    np.testing.assert_allclose(y.wrenches_local, x.wrenches_local, rtol=1e-9, atol=1e-12)


def test_without_gravity_a_binding_limit_gives_the_symmetric_answer():
    off, j = tilted(gravity=False), helped_joint()
    tight = with_limit(off, j, 0.5 * abs(free_solution().joint_torques[j]))
    zero = dataclasses.replace(tight, joint_torque_offset=np.zeros(off.n_joints))
    for method in ("sequential", "ipopt"):
        x, y = solve(tight, method), solve(zero, method)
        assert x.status == y.status == "optimal", method
        assert x.objective > free_solution().objective * (1 + 1e-3)  # the limit binds
        assert abs(x.joint_torques[j]) == pytest.approx(tight.torque_limits[j], rel=1e-6)
        assert y.objective == pytest.approx(x.objective, rel=1e-9), method
    # and the exact answer is the symmetric program's (point contacts, cvxpy here)
    points = as_points(tight)
    here = cvxpy_point_optimum(points, -points.torque_limits, points.torque_limits)
    assert solve(points).objective == pytest.approx(here, rel=1e-6)


def test_rescaled_units_scale_the_offset_with_the_forces():
    p, j = tilted(), helped_joint()
    exact = with_limit(p, j, 1.2 * abs(p.joint_torque_offset[j]))
    alpha = 1e-3
    small = rescaled(exact, alpha)
    np.testing.assert_allclose(small.joint_torque_offset, alpha * exact.joint_torque_offset)
    a, b = solve(exact), solve(small)
    assert b.status == "optimal"
    assert b.objective == pytest.approx(alpha * a.objective, rel=1e-6)


def test_bad_offsets_are_named():
    p = tilted()
    with pytest.raises(ValidationError, match="joint_torque_offset"):
        dataclasses.replace(p, joint_torque_offset=[0.0, 1.0])
    with pytest.raises(ValidationError, match="joint_torque_offset"):
        dataclasses.replace(p, joint_torque_offset=[math.nan] * p.n_joints)
    bare = [dataclasses.replace(c, jacobian=None) for c in p.contacts]
    with pytest.raises(ValidationError, match="joint_torque_offset"):
        GraspProblem(bare, joint_torque_offset=np.zeros(p.n_joints))


def test_problems_from_hand_take_the_weight_at_each_configuration():
    from grasp.grasping.build import problems_from_hand

    p = tilted()
    spec = _allegro_sphere()
    hand = mounted_hand(spec)
    h = p.hand
    base = pin.SE3(pin.rpy.rpyToMatrix(*h["base_rpy"]), np.array(h["base_position"]))
    q0 = np.array(h["q"])
    q1 = q0 + 0.05 * (np.arange(q0.size) % 3 == 0)  # a few joints moved by 0.05 rad
    out = problems_from_hand(p, hand, [q0, q1], spec.object, spec.hand.fingers, base_pose=base)
    for q, one in zip((q0, q1), out, strict=True):
        model = pin.Model(hand.model)
        model.gravity = pin.Motion(base.rotation.T @ np.array([0.0, 0.0, -9.81]), np.zeros(3))
        zero = np.zeros(q.size)
        expected = pin.rnea(model, model.createData(), q, zero, zero)
        np.testing.assert_allclose(one.joint_torque_offset, expected, atol=1e-12)
    np.testing.assert_allclose(out[0].joint_torque_offset, p.joint_torque_offset, atol=1e-12)
    assert np.abs(out[1].joint_torque_offset - out[0].joint_torque_offset).max() > 1e-4


def test_a_joint_no_contact_moves_below_its_weight_is_certified_infeasible():
    p = tilted()
    J = np.array([c.jacobian for c in p.contacts])
    untouched = np.flatnonzero(~np.any(J != 0.0, axis=(0, 1)))  # the ring finger's joints
    tg = links_weight(p)
    j = int(untouched[np.argmax(np.abs(tg[untouched]))])
    assert abs(tg[j]) > 1e-3
    sol = solve(with_limit(p, j, 0.9 * abs(tg[j])))
    assert sol.status == "infeasible"
    assert "torque limits too low" in sol.message and p.hand["joint_names"][j] in sol.message
    # just above its weight the same joint is no obstacle
    assert solve(with_limit(p, j, 1.1 * abs(tg[j]))).status == "optimal"


def test_design_peak_torque_is_of_the_whole_torque():
    from grasp.design.grip import peak_joint_torque

    p, j = tilted(), helped_joint()
    sol = solve(with_limit(p, j, 1.2 * abs(p.joint_torque_offset[j])))
    peak, ratio = peak_joint_torque(sol)
    total = total_torques(sol)
    assert peak == pytest.approx(float(np.abs(total).max()), rel=1e-12)
    assert ratio == pytest.approx(
        float(np.max(np.abs(total) / sol.problem.torque_limits)), rel=1e-12
    )
    assert ratio == pytest.approx(1.0, abs=1e-6)  # the lowered limit binds
