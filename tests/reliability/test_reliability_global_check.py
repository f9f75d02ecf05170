"""The co-located twin case of issue 16: concentrating force beats sharing it (closed forms)."""

import numpy as np
import pytest

from grasp.contact.fingertips import Hemisphere
from grasp.grasping.problem import Contact, GraspProblem, contact_frame
from grasp.solvers import solve
from grasp.solvers.global_check import colocated_groups
from grasp.solvers.sequential import solve_sequential_local

TIP = Hemisphere(0.0076, "RTV 23")
TWIST = 0.03  # N·m about x, the common normal axis


def _twins(model: str = "power_law") -> GraspProblem:
    n = np.array([1.0, 0.0, 0.0])
    kw = {"friction": 1.0, "model": model, "fingertip": TIP}
    if model == "fixed_patch":
        kw["patch_force"] = 5.0
    contacts = [
        Contact("a", [-0.02, 0.0, 0.0], contact_frame(n), **kw),
        Contact("b", [-0.02, 0.0, 0.0], contact_frame(n), **kw),
        Contact("c", [0.02, 0.0, 0.0], contact_frame(-n), **kw),
    ]
    return GraspProblem(contacts, wrench=[0.0, 0.0, 0.0, TWIST, 0.0, 0.0])


def test_twins_concentrate_the_force():
    # m_max = K N^(1+γ), K = c_k μ c (THEORY §4). Concentrated: a and c carry m/2 each,
    # N = (m/(2K))^(1/(1+γ)), total 2N. Shared: a, b at N_s and c at 2 N_s with
    # 2 K N_s^(1+γ) + K (2 N_s)^(1+γ) = m, total 4 N_s.
    K = TIP.torsion_coefficient * 1.0 * TIP.law.c
    g = TIP.gamma
    concentrated = 2.0 * (TWIST / (2.0 * K)) ** (1.0 / (1.0 + g))
    shared = 4.0 * (TWIST / (K * (2.0 + 2.0 ** (1.0 + g)))) ** (1.0 / (1.0 + g))
    p = _twins()
    assert colocated_groups(p) == [[0, 1]]
    local = solve_sequential_local(p)
    assert local.status == "optimal" and local.objective == pytest.approx(shared, rel=1e-6)
    sol = solve(p)
    assert sol.status == "optimal" and sol.verify().ok
    assert sol.objective == pytest.approx(concentrated, rel=1e-6)
    assert sol.objective < 0.95 * local.objective  # 5.4 % lower
    assert sol.certificate == "local"
    info = sol.extras["global_check"]
    assert info["improved"] and info["groups"] == [["a", "b"]] and info["solves"] == 2
    assert "concentrated" in sol.message
    f = sol.normal_forces[0]
    assert min(f[0], f[1]) <= 1e-7 * max(f) and f[2] == pytest.approx(concentrated / 2, rel=1e-6)


def test_convex_twins_are_not_rechecked():
    # a fixed patch is convex: sharing is optimal, no global check runs
    p = _twins("fixed_patch")
    assert colocated_groups(p) == []
    sol = solve(p)
    assert sol.status == "optimal" and sol.certificate == "global"
    assert "global_check" not in sol.extras
