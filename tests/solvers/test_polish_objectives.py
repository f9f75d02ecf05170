"""The Newton polish for every objective (grasp.solvers.polish) against independent methods.

Each polished optimum is compared with the sequential conic method alone (``newton=False``)
and with IPOPT on the exact non-convex NLP (``method="ipopt"``), and checked against the
exact models. The polish must be *used* (``extras["newton"]``, one or two conic programs)
on most of these problems, and a wrong active-set guess must never be certified.
"""

import dataclasses
import re
import warnings
from pathlib import Path

import numpy as np
import pytest
from test_polish import _sphere_grasp
from test_random_grasps import random_grasp

from grasp.grasping.build import load_problem
from grasp.solvers import polish, solve
from grasp.solvers.conic import Geometry
from grasp.solvers.polish import active_set
from grasp.solvers.sequential.specs import coupling_binds

ROOT = Path(__file__).resolve().parents[2]
OBJECTIVES = ("min_normal_force", "min_max_normal_force", "min_joint_effort", "max_margin")
REL = 1e-6


def _with_objective(p, objective, budget_over=1.5):
    """``p`` with ``objective``; max_margin gets a budget of 1.5x the min-normal-force one."""
    kw = {"objective": objective}
    if objective == "max_margin":
        base = solve(dataclasses.replace(p, objective="min_normal_force"), newton=False)
        kw["normal_force_budget"] = budget_over * base.objective / p.n_cases
    return dataclasses.replace(p, **kw)


#: Answers of test_every_bundled_problem_with_every_objective that IPOPT (warm) confirmed.
BUNDLED_COMPARED = 25  # measured 25 of 25


def _agree(a, b, rel=REL):
    return abs(a.objective - b.objective) <= rel * max(abs(b.objective), 1e-12)


def _bundled():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for path in sorted((ROOT / "problems").glob("*.toml")):
            p = load_problem(path)
            if all(m.convex for m in p.models):
                continue  # convex problems: the conic program is exact
            yield path.stem, p


def test_every_bundled_problem_with_every_objective():
    used: dict[str, int] = dict.fromkeys(OBJECTIVES, 0)
    tried: dict[str, int] = dict.fromkeys(OBJECTIVES, 0)
    compared = 0  # answers IPOPT (a second solver) confirmed: a floor below (issue 25)
    for name, base in _bundled():
        for objective in OBJECTIVES:
            if objective == "min_joint_effort" and not base.has_hand:
                continue  # needs Jacobians
            p = _with_objective(base, objective)
            fast = solve(p)
            slow = solve(p, newton=False)
            ip = solve(p, method="ipopt")
            assert fast.status == slow.status == "optimal", (name, objective)
            assert fast.converged and fast.verify(1e-7).ok, (name, objective)
            assert _agree(fast, slow), (name, objective, fast.objective, slow.objective)
            if ip.status == "optimal":
                compared += 1
                assert _agree(fast, ip), (name, objective, fast.objective, ip.objective)
            tried[objective] += 1
            if fast.extras["newton"] is not None:
                used[objective] += 1
                if not coupling_binds(p, fast.wrenches_local):
                    # start (+ one step); on a hemicylinder's coupling rows the start's
                    # pattern is seldom the answer's: polished after the steps converge
                    assert fast.iterations <= 2, (name, objective)
                assert fast.extras["newton"]["kkt_residual"] < 1e-8
    # measured: 7/7, 4/7, 3/4, 7/7 polished (the min-max misses are symmetric pinches,
    # where both forces reach the max and the multipliers are not unique)
    print(f"\nIPOPT compared {compared} of {sum(tried.values())}")
    assert compared >= BUNDLED_COMPARED, compared
    # every min_normal_force and max_margin answer polished but one (allegro-stone-mesh:
    # its sweep converges before the polish starts; optimal and verified above all the same)
    assert used["min_normal_force"] >= tried["min_normal_force"] - 1, used
    assert used["min_max_normal_force"] >= 4, used
    assert used["min_joint_effort"] >= 3, used
    assert used["max_margin"] >= tried["max_margin"] - 1, used


@pytest.mark.parametrize("objective", ["min_max_normal_force", "max_margin"])
def test_sphere_grasps_coupled_objectives(objective):
    used = 0
    for seed in range(16):
        p = _with_objective(_sphere_grasp(seed), objective)
        fast, slow = solve(p), solve(p, newton=False)
        assert fast.converged and fast.verify(1e-7).ok, seed
        assert _agree(fast, slow), (seed, fast.objective, slow.objective)
        if fast.extras["newton"] is not None:
            used += 1
            if objective == "min_max_normal_force":  # the epigraph is tight
                assert fast.objective == pytest.approx(fast.normal_forces.max(), rel=1e-12)
    assert used >= 14, used  # measured 15-16 of 16 for each objective


def test_several_load_cases_with_a_coupled_objective_agree():
    # min-max and margin couple the cases (one block with all of them); a case that does
    # not reach the max (or the margin) has no unique forces, so the KKT matrix is singular
    # and the sequential steps finish: the answers must still agree
    for seed in range(4):
        g = _sphere_grasp(seed, models=("power_law", "point", "power_law", "fixed_patch"), cases=2)
        for objective in ("min_max_normal_force", "max_margin"):
            p = _with_objective(g, objective)
            fast, slow = solve(p), solve(p, newton=False)
            assert fast.converged and fast.verify(1e-7).ok, (seed, objective)
            assert _agree(fast, slow), (seed, objective, fast.objective, slow.objective)


def test_random_grasps_every_coupled_objective_agrees():
    for seed in range(10):
        g = random_grasp(seed)
        for objective in ("min_max_normal_force", "max_margin"):
            p = _with_objective(g, objective)
            fast, slow = solve(p), solve(p, newton=False)
            assert fast.converged and fast.verify(1e-7).ok, (seed, objective)
            assert _agree(fast, slow), (seed, objective, fast.objective, slow.objective)


def _trifinger_square(tmp_path):
    """trifinger-cube with its cube square to the frame and the default base pose (the file
    turns it and places the hand for the six-direction protocol): the geometry the
    binding-limit scenarios were measured on.

    Its tips as placed before placement kept contacts off the cube's edges (one is on an
    edge; ``avoid_edges=False``), given as ``[hand] q``: these tests are about the solves at
    binding torque limits, and that geometry is the one they were measured on.
    """
    from grasp.grasping.build import mounted_hand
    from grasp.grasping.problem_file import read_problem_file
    from grasp.hands.placement import default_base_pose, place_fingertips

    text = (ROOT / "problems" / "trifinger-cube.toml").read_text(encoding="utf-8")
    # the file now gives its own placement ([hand] position and q, the cube turned 0.3 rad):
    # back to the default base pose, square to the frame
    text, n = re.subn(r"^(rpy|position|q) = .*\n", "", text, flags=re.MULTILINE)
    assert n == 3
    path = tmp_path / "trifinger-cube-square.toml"
    path.write_text(text, encoding="utf-8")
    spec = read_problem_file(path)
    hand = mounted_hand(spec)
    base = default_base_pose(hand, spec.object)
    q = place_fingertips(hand, spec.object, spec.hand.fingers, base, avoid_edges=False)
    text = path.read_text(encoding="utf-8")
    path.write_text(text + f"q = [{', '.join(repr(float(x)) for x in q)}]\n", encoding="utf-8")
    return load_problem(path)


def test_hand_with_binding_torque_limits_each_objective(tmp_path):
    # limits on the contacts' part of the torque: the links' weight left out (no offset)
    # the file's friction_safety_factor (1.2, for grasp simulate) off: the scenario measured
    base = dataclasses.replace(
        _trifinger_square(tmp_path),
        joint_torque_offset=None,
        friction_safety_factor=1.0,
    )
    polished = compared = 0
    for objective in ("min_normal_force", "min_max_normal_force", "min_joint_effort"):
        p0 = _with_objective(base, objective)
        tau = solve(p0).joint_torques
        j = int(np.argmax(np.abs(tau)))
        limits = np.full(base.n_joints, 10.0)
        limits[j] = 0.8 * abs(tau[j])
        p = dataclasses.replace(p0, torque_limits=limits)
        fast, slow = solve(p), solve(p, newton=False)
        ip = solve(p, method="ipopt")
        assert fast.status == slow.status == "optimal", objective
        assert fast.verify(1e-7).ok and fast.converged, objective
        assert abs(fast.joint_torques[j]) == pytest.approx(limits[j], rel=1e-6), objective
        assert _agree(fast, slow), (objective, fast.objective, slow.objective)
        if ip.status == "optimal":
            compared += 1
            assert _agree(fast, ip), (objective, fast.objective, ip.objective)
        polished += fast.extras["newton"] is not None
    assert polished >= 2, polished
    print(f"\nIPOPT compared {compared} of 3")
    assert compared == 3, compared  # measured 3 of 3


def test_a_wrong_active_set_guess_is_not_certified(monkeypatch):
    # one round only: the loop cannot correct the pattern, so a wrong guess (a contact
    # released that must press) has to be refused by the certificate itself
    monkeypatch.setattr(active_set, "MAX_ROUNDS", 1)
    refused = 0
    for objective in ("min_max_normal_force", "max_margin", "min_normal_force"):
        for seed in range(6):
            p = _with_objective(_sphere_grasp(seed), objective)
            ref = solve(p, newton=False)
            geo = Geometry.of(p)
            W = ref.wrenches_local.copy()
            i = int(np.argmax(W[0, :, 2]))
            W[0, i] = 0.0  # the contact pressing hardest, released
            pol = polish.polish(p, W, geo)
            assert pol is None, (objective, seed)
            refused += 1
    assert refused == 18


def test_polished_margin_and_objective_are_consistent():
    p = _with_objective(_sphere_grasp(2), "max_margin")
    sol = solve(p)
    assert sol.extras["newton"] is not None
    # the margin scales the load: equilibrium and the budget at the returned s
    assert sol.objective > 1.0
    assert sol.normal_forces.sum() == pytest.approx(p.normal_force_budget, rel=1e-9)
    assert sol.verify(1e-7).ok


def test_binding_limit_on_the_whole_torque_with_the_links_weight(tmp_path):
    # τ_lo ≤ Σ J λ ≤ τ_hi with the gravity offset τ_0 (asymmetric bounds): the limit binds
    # on the motor's whole torque |Σ J λ + τ_0| and the polish certifies it
    # the file's friction_safety_factor (1.2, for grasp simulate) off: the scenario measured
    base = dataclasses.replace(_trifinger_square(tmp_path), friction_safety_factor=1.0)
    assert base.torque_offset is not None and np.any(base.torque_offset != 0.0)
    compared = 0
    for objective in ("min_normal_force", "min_max_normal_force", "min_joint_effort"):
        p0 = dataclasses.replace(base, objective=objective)
        tau = solve(p0).joint_torques
        j = int(np.argmax(np.abs(tau)))
        limits = np.array(base.torque_limits, dtype=float)
        limits[j] = abs(tau[j] + base.torque_offset[j]) - 0.2 * abs(tau[j])
        p = dataclasses.replace(p0, torque_limits=limits)
        fast, slow = solve(p), solve(p, newton=False)
        ip = solve(p, method="ipopt")
        assert fast.extras["newton"] is not None, objective
        assert fast.verify(1e-7).ok and fast.converged, objective
        whole = abs(fast.joint_torques[j] + base.torque_offset[j])
        assert whole == pytest.approx(limits[j], rel=1e-6), objective
        assert _agree(fast, slow), (objective, fast.objective, slow.objective)
        if ip.status == "optimal":
            compared += 1
            assert _agree(fast, ip), (objective, fast.objective, ip.objective)
    print(f"\nIPOPT compared {compared} of 3")
    assert compared == 3, compared  # measured 3 of 3
