"""Infeasibility is a status with a reason; cvxpy and the fast Clarabel path agree."""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from grasp.contact.fingertips import Hemisphere
from grasp.errors import SolverError
from grasp.grasping.problem import Contact, GraspProblem, contact_frame, pinch
from grasp.solvers import ClarabelProgram, CvxpyModel, solve

TIP = Hemisphere(0.0076, "RTV 23")


def one_sided(model="point"):
    # both contacts push along +x: nothing can balance their sum with a lateral load
    contacts = [
        Contact(n, [-0.02, y, 0], contact_frame([1.0, 0, 0]), model=model, fingertip=TIP)
        for n, y in (("a", -0.01), ("b", 0.01))
    ]
    return GraspProblem(contacts, wrench=[1.0, 0, 0, 0, 0, 0])


@pytest.mark.parametrize("model", ["point", "power_law"])
def test_unresistable_load_is_infeasible_with_reason(model):
    sol = solve(one_sided(model))
    assert sol.status == "infeasible"
    assert "load case 0" in sol.message and "cannot be resisted" in sol.message
    assert sol.objective is None
    json.dumps(sol.to_dict())


def test_normal_force_bounds_make_weight_infeasible():
    p = pinch(0.04, friction=0.5, mass=1.0)
    p = GraspProblem(
        [
            Contact(c.name, c.point_world, c.frame_world, 0.5, normal_force_bounds=(0, 2.0))
            for c in p.contacts
        ],
        mass=1.0,
    )
    sol = solve(p)
    assert sol.status == "infeasible"
    assert "normal-force bounds" in sol.message


def _hand_pinch(tau_max, model="point", wrench=(0, 0, 0, 0, 0, 0), mass=0.2, **kw):
    base = pinch(0.04, friction=0.8, model=model, fingertip=TIP)
    rng = np.random.default_rng(3)
    contacts = []
    for c in base.contacts:
        J = rng.normal(0, 0.05, (6, 4))
        contacts.append(
            Contact(
                c.name,
                c.point_world,
                c.frame_world,
                0.8,
                model=model,
                fingertip=TIP,
                patch_force=2.0,
                jacobian=J,
            )
        )
    return GraspProblem(contacts, mass=mass, wrench=wrench, torque_limits=[tau_max] * 4, **kw)


@pytest.mark.parametrize("model", ["point", "power_law"])
def test_torque_limits_too_low_is_infeasible_with_reason(model):
    ok = solve(_hand_pinch(10.0, model))
    assert ok.status == "optimal", ok.message
    need = float(np.max(np.abs(ok.joint_torques)))
    sol = solve(_hand_pinch(1e-4 * need, model))
    assert sol.status == "infeasible"
    assert "torque limits" in sol.message


def _random_convex(seed, objective):
    rng = np.random.default_rng(seed)
    k = 3 + seed % 2
    contacts = []
    for i in range(k):
        az = 2 * np.pi * i / k + rng.uniform(-0.3, 0.3)
        p = 0.02 * np.array([np.cos(az), np.sin(az), rng.uniform(-0.3, 0.3)])
        p = 0.02 * p / np.linalg.norm(p)
        model = ("point", "fixed_patch", "fixed_patch_linear")[(i + seed) % 3]
        contacts.append(
            Contact(
                f"c{i}",
                p,
                contact_frame(-p / 0.02),
                rng.uniform(0.5, 1.2),
                model=model,
                fingertip=TIP,
                patch_force=rng.uniform(0.5, 5),
                normal_force_bounds=(0.0, 50.0),
                jacobian=rng.normal(0, 0.05, (6, 5)),
            )
        )
    W = np.concatenate([rng.normal(0, 1, (2, 3)), rng.normal(0, 0.005, (2, 3))], axis=1)
    kw = {"torque_limits": [5.0] * 5}
    if objective == "max_margin":
        kw["normal_force_budget"] = 20.0
    return GraspProblem(contacts, mass=0.1, wrench=W, objective=objective, **kw)


@pytest.mark.parametrize(
    "objective", ["min_normal_force", "min_max_normal_force", "min_joint_effort", "max_margin"]
)
@pytest.mark.parametrize("seed", range(6))
def test_cvxpy_and_clarabel_agree_on_convex_models(objective, seed):
    p = _random_convex(seed, objective)
    a = solve(p, method="clarabel")
    b = solve(p, method="cvxpy")
    assert a.status == b.status
    if a.status != "optimal":
        return
    assert a.verify(1e-7).ok and b.verify(1e-7).ok
    assert a.objective == pytest.approx(b.objective, rel=1e-7, abs=1e-9)
    if objective == "min_normal_force":  # other optima need not be unique in the forces
        np.testing.assert_allclose(a.normal_forces, b.normal_forces, rtol=1e-6, atol=1e-6)


def test_resolving_with_new_data_matches_fresh_solves():
    p0 = _random_convex(0, "min_normal_force")
    prog = ClarabelProgram(p0)
    model = CvxpyModel(p0)
    for seed in range(1, 5):
        rng = np.random.default_rng(seed)
        p = GraspProblem(
            p0.contacts,
            mass=0.1,
            wrench=p0.wrench + rng.normal(0, 0.2, (2, 6)),
            torque_limits=p0.torque_limits,
        )
        assert prog.update(p)  # in place: same sparsity pattern
        fast = prog.to_solution(prog.solve())
        model.update(p)
        slow = model.solve()
        fresh = solve(p)
        assert fast.status == slow.status == fresh.status
        if fresh.found:
            assert fast.objective == pytest.approx(fresh.objective, rel=1e-8)
            assert slow.objective == pytest.approx(fresh.objective, rel=1e-7)
    assert prog.updates == 4


def test_convex_methods_refuse_variable_patches():
    p = pinch(0.04, model="power_law", fingertip=TIP, mass=0.1)
    with pytest.raises(SolverError, match="sequential"):
        solve(p, method="clarabel")
    with pytest.raises(SolverError, match="sequential"):
        solve(p, method="cvxpy")


# --- certified infeasibility with force caps and torque limits (outer approximations) -----


def _capped_twist_pinch(fraction):
    """Power-law pinch along x, f_max = 2 N per finger, twisted about the pinch axis by
    ``fraction`` of the largest torsion the capped patches carry (2 μ e(2 N) 2 N)."""
    base = pinch(0.04, friction=0.8, model="power_law", fingertip=TIP)
    m = base.contacts[0].wrench_model
    cap = 2.0 * m.torsion_limit(2.0)
    contacts = [
        Contact(
            c.name,
            c.point_world,
            c.frame_world,
            0.8,
            model="power_law",
            fingertip=TIP,
            normal_force_bounds=(0.0, 2.0),
        )
        for c in base.contacts
    ]
    return GraspProblem(contacts, wrench=[0, 0, 0, fraction * cap, 0, 0])


@pytest.mark.parametrize("fraction", [0.9, 1.2, 3.0])
def test_force_caps_certify_a_twist_too_large(fraction):
    # unlimited torsion would hold any twist: only the frozen patch at f_max proves it
    p = _capped_twist_pinch(fraction)
    sol = solve(p)
    if fraction < 1.0:
        assert sol.status == "optimal", sol.message
        assert sol.is_optimal(1e-7)
        assert "not converged" not in sol.message
    else:
        assert sol.status == "infeasible", sol.message
        assert "cannot be resisted" in sol.message and "normal-force bounds" in sol.message


ALLEGRO = Path(__file__).resolve().parents[2] / "problems" / "allegro-sphere.toml"


@pytest.mark.parametrize("limit", [0.03, 0.045, 0.05, 0.06, 0.065, 0.08])
def test_allegro_torque_limits_are_optimal_or_certified_infeasible(limit):
    # 0.045-0.06 N·m were "failed: no starting point": the relaxation with unlimited
    # torsion is feasible there, the frozen-patch outer approximation is not
    from grasp.grasping.build import load_problem

    p0 = load_problem(ALLEGRO)
    # symmetric limits on the contacts' part: the links' weight left out (no offset)
    p = dataclasses.replace(p0, torque_limits=np.full(p0.n_joints, limit), joint_torque_offset=None)
    sol = solve(p)
    cold = solve(p, method="ipopt", warm_start=False)
    if limit >= 0.065:
        assert sol.status == "optimal", sol.message
        assert sol.is_optimal(1e-7) and "not converged" not in sol.message
        warm = solve(p, method="ipopt", initial=sol)
        assert warm.status == "optimal"
        assert warm.objective == pytest.approx(sol.objective, rel=1e-6)
    else:
        assert sol.status == "infeasible", sol.message
        assert "torque limits too low" in sol.message
        assert cold.status != "optimal"  # a certificate: no exact-feasible point exists
